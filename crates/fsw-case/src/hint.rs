//! The scene key most likely to fix a failure inside the step: the solvers report what failed
//! in their own terms (a matrix row, a particle, a stability number); [`RunError::hint`]
//! translates that into the scene file's keys.

use crate::simulation::SimError;
use crate::RunError;
use mps_solvers::heat::HeatError;
use mps_solvers::linear::SolverError;
use mps_solvers::StepError;

const DT: &str = "reduce time.dt_s (e.g. halve it): the flow outran the step; if physics.pressure_source.relaxation or physics.compressibility_1_pa differ from their defaults, move them back toward them";

impl RunError {
    /// What to change in the scene file, naming its key, for failures of the step (and
    /// `None` for errors that already say so, such as a refused scene value).
    pub fn hint(&self) -> Option<&'static str> {
        match self {
            RunError::Sim(e) => e.hint(),
            _ => None,
        }
    }
}

impl SimError {
    /// What to change in the scene file, naming its key, for failures of the step (and
    /// `None` for errors that already say so, such as a refused scene value).
    pub fn hint(&self) -> Option<&'static str> {
        match self {
            SimError::Step { source, .. } => Some(step_hint(source)),
            SimError::Heat { source, .. } => Some(heat_hint(source)),
            SimError::BlowUp { field, .. } => Some(match *field {
                "temperature" => "reduce time.dt_s, or choose physics.heat_scheme = \"backward_euler\"; check physics.air_h_w_m2k and physics.backing_h_w_m2k",
                "viscosity" => "reduce time.dt_s; check physics.ambient_k (the viscosity law needs a temperature between room temperature and the solidus)",
                _ => DT,
            }),
            _ => None,
        }
    }
}

fn step_hint(e: &StepError) -> &'static str {
    match e {
        StepError::NonFinite { quantity, .. } if *quantity == "viscosity" => {
            "reduce time.dt_s; check physics.ambient_k (the viscosity law needs a temperature between room temperature and the solidus)"
        }
        StepError::NonFinite { .. } | StepError::Runaway { .. } | StepError::StabilityLimit { .. } => DT,
        StepError::InvalidParameter { name, .. } => parameter_key(name),
        StepError::Solver(s) => solver_hint(s),
        StepError::Kernel(_) => DT,
        _ => "check the [physics] table: physics.compressibility_1_pa, physics.pressure_source.relaxation, physics.gravity_m_s2, then time.dt_s",
    }
}

fn heat_hint(e: &HeatError) -> &'static str {
    match e {
        HeatError::StabilityLimit { .. } => {
            "reduce time.dt_s, or choose physics.heat_scheme = \"backward_euler\" (no step limit)"
        }
        HeatError::InvalidParameter { .. } | HeatError::NonFinite { .. } => {
            "check physics.air_h_w_m2k, physics.backing_h_w_m2k and physics.ambient_k, then reduce time.dt_s"
        }
        HeatError::Solver(_) => {
            "reduce time.dt_s, or choose physics.heat_scheme = \"forward_euler\" within its step limit"
        }
        _ => "reduce time.dt_s",
    }
}

fn solver_hint(e: &SolverError) -> &'static str {
    match e {
        SolverError::NotConverged { .. } => {
            "raise physics.pressure_tolerance or physics.viscous_tolerance (e.g. 1e-5), or reduce time.dt_s"
        }
        SolverError::Ic0Breakdown { .. } | SolverError::NotPositiveDefinite { .. } => {
            "choose physics.pressure_solver = \"pcg_jacobi\" and physics.viscous_solver = \"pcg_jacobi\", or reduce time.dt_s"
        }
        _ => "check physics.compressibility_1_pa and physics.pressure_source.relaxation, then reduce time.dt_s",
    }
}

/// The scene key behind a step parameter's internal name.
fn parameter_key(name: &str) -> &'static str {
    match name {
        "compressibility" => "check physics.compressibility_1_pa",
        "gravity" => "check physics.gravity_m_s2",
        "relaxation" | "gamma" => "check physics.pressure_source.relaxation",
        "dt" => "check time.dt_s",
        _ => "check the [physics] table and time.dt_s",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_failures_name_a_scene_key() {
        let e = RunError::Sim(SimError::Heat {
            time: 0.0,
            source: HeatError::StabilityLimit {
                limit: 1.0,
                value: 2.0,
                max: 1e-4,
                hint: "",
            },
        });
        assert!(e.hint().unwrap().contains("time.dt_s"));
        let e = SimError::Step {
            time: 0.0,
            source: StepError::Runaway {
                step: 3,
                particle: 1,
                speed: 1.0,
                limit: 0.5,
                predicted_speed: 0.1,
                correction_speed: 0.9,
                nearest_over_l0: 0.3,
                free_surface: false,
            },
        };
        assert!(e.hint().unwrap().contains("time.dt_s"));
        let e = SimError::BlowUp {
            step: 1,
            time: 0.0,
            field: "temperature",
            particle: 0,
        };
        assert!(e.hint().unwrap().contains("physics.heat_scheme"));
    }
}
