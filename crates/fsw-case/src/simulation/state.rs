//! The complete state of an [`FswSimulation`] between two steps, for checkpoints (saved and
//! restored bitwise) and for the blow-up check (the state before a failed step is kept).
//!
//! What decides the next steps, and is therefore saved: the particle arrays (positions,
//! velocities, pressures, which warm-start the next pressure solve, number density, kinds),
//! the temperatures, the viscosity field `eta` (the next viscous solve uses it; it is computed
//! at the end of a step), the strain rates and velocity gradients (outputs of the last step),
//! the energy totals, time and step count, the positions of the last neighbour-list build
//! (the Verlet list is rebuilt only when a particle has moved more than half its skin since
//! then, and the order of its rows, fixed at that build, is the order of every floating-point
//! sum), the implicit viscosity's warm start (the previous step's predicted velocity, from
//! which its solve starts), the contact state of a slip or Coulomb contact (it evolves from
//! step to step) and the heat split's totals.
//! Everything else (roles, joint sides, the tool and edge flags, material fields, solver
//! buffers, the dissipation shares) is rebuilt from the scene or
//! recomputed within every step before it is read.

use super::{EnergyTotals, FswSimulation, HeatSplit, SimError};
use crate::error::FswError;
use mps_solvers::Particles;
use nalgebra::{SMatrix, SVector};

/// Everything an [`FswSimulation`] carries from one step to the next (see the
/// [module docs](self)).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SimulationState<const D: usize> {
    /// Simulated time (s).
    pub time: f64,
    /// Completed steps.
    pub steps: u64,
    /// Positions (m), velocities (m/s), pressures (Pa), number density, kinds.
    pub particles: Particles<D>,
    /// Temperature (K).
    pub temperature: Vec<f64>,
    /// Dynamic viscosity `eta` (Pa s) for the next step.
    pub viscosity: Vec<f64>,
    /// Equivalent strain rate (1/s) of the last step.
    pub strain_rate: Vec<f64>,
    /// Velocity gradient (1/s) of the last step.
    pub velocity_gradient: Vec<SMatrix<f64, D, D>>,
    /// Energy integrals since the start.
    pub totals: EnergyTotals,
    /// Positions (m) of the last neighbour-list build.
    pub neighbor_reference: Vec<SVector<f64, D>>,
    /// The implicit viscosity's warm start: the last predicted velocity, `D` values per particle
    /// (empty before the first step).
    pub viscous_warm_start: Vec<f64>,
    /// Contact state `delta_i` of every particle (empty for the sticking contact).
    pub contact_state: Vec<f64>,
    /// Heat split totals (J) since the start (its `air` part is derived, saved as 0).
    pub heat_split: HeatSplit,
}

/// A non-finite value found by [`FswSimulation::find_non_finite`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NonFiniteValue {
    /// The field: `"position"`, `"velocity"`, `"pressure"`, `"temperature"` or `"viscosity"`.
    pub field: &'static str,
    /// The first particle holding one.
    pub particle: usize,
}

impl<const D: usize> FswSimulation<D> {
    /// Copies the state into `into`, reusing its storage (no allocation once sized).
    pub fn save_state(&self, into: &mut SimulationState<D>) {
        fn copy<T: Clone>(to: &mut Vec<T>, from: &[T]) {
            to.clear();
            to.extend_from_slice(from);
        }
        into.time = self.time();
        into.steps = self.steps();
        let (p, q) = (&mut into.particles, &self.particles);
        copy(&mut p.position, &q.position);
        copy(&mut p.velocity, &q.velocity);
        copy(&mut p.pressure, &q.pressure);
        copy(&mut p.number_density, &q.number_density);
        copy(&mut p.kind, &q.kind);
        copy(&mut into.temperature, &self.temperature);
        copy(&mut into.viscosity, &self.step.viscous.eta);
        copy(&mut into.strain_rate, &self.epsdot);
        copy(&mut into.velocity_gradient, &self.grad);
        into.totals = self.totals;
        copy(&mut into.neighbor_reference, self.step.neighbor_reference());
        copy(
            &mut into.viscous_warm_start,
            self.step.viscous.last_prediction(),
        );
        copy(&mut into.contact_state, &self.extras.delta);
        into.heat_split = self.extras.split;
    }

    /// The state now (see [`save_state`](Self::save_state)).
    pub fn state(&self) -> SimulationState<D> {
        let mut s = SimulationState::default();
        self.save_state(&mut s);
        s
    }

    /// Restores a state saved from a simulation of the same scene: the next steps are then
    /// bitwise those the saved simulation would have taken.
    ///
    /// # Errors
    /// [`SimError::Setup`] when the state has another particle count or other particle kinds
    /// (it belongs to another scene); [`SimError::Step`] for a non-finite time or reference.
    pub fn restore_state(&mut self, state: &SimulationState<D>) -> Result<(), SimError> {
        let n = self.particles.len();
        let s = &state.particles;
        let lengths = [
            s.position.len(),
            s.velocity.len(),
            s.pressure.len(),
            s.number_density.len(),
            s.kind.len(),
            state.temperature.len(),
            state.viscosity.len(),
            state.strain_rate.len(),
            state.velocity_gradient.len(),
        ];
        let reference_ok =
            state.neighbor_reference.is_empty() || state.neighbor_reference.len() == n;
        let warm_ok =
            state.viscous_warm_start.is_empty() || state.viscous_warm_start.len() == n * D;
        let contact_ok = state.contact_state.len() == self.extras.delta.len();
        if lengths.iter().any(|&l| l != n)
            || !reference_ok
            || !warm_ok
            || !contact_ok
            || s.kind != self.particles.kind
        {
            return Err(FswError::OutOfRange {
                name: "checkpoint particles",
                value: s.position.len() as f64,
                hint: "the saved state has other particles than this scene builds: it belongs to another scene",
            }
            .into());
        }
        self.step
            .restore(state.time, state.steps, &state.neighbor_reference)
            .map_err(|source| SimError::Step {
                time: state.time,
                source,
            })?;
        self.particles.clone_from(s);
        self.temperature.clone_from(&state.temperature);
        self.step.viscous.eta.clone_from(&state.viscosity);
        self.epsdot.clone_from(&state.strain_rate);
        self.grad.clone_from(&state.velocity_gradient);
        self.totals = state.totals;
        self.step
            .viscous
            .set_last_prediction(&state.viscous_warm_start);
        self.extras.delta.clone_from(&state.contact_state);
        self.step.walls.set_contact_state(&self.extras.delta);
        self.extras.split = state.heat_split;
        Ok(())
    }

    /// The first non-finite value of the fields that carry the run (positions, velocities,
    /// pressures, temperatures, viscosities), or `None` when all are finite.
    pub fn find_non_finite(&self) -> Option<NonFiniteValue> {
        let p = &self.particles;
        let vec_field = |field, v: &[SVector<f64, D>]| {
            v.iter()
                .position(|x| !x.iter().all(|c| c.is_finite()))
                .map(|particle| NonFiniteValue { field, particle })
        };
        let scalar_field = |field, v: &[f64]| {
            v.iter()
                .position(|x| !x.is_finite())
                .map(|particle| NonFiniteValue { field, particle })
        };
        vec_field("position", &p.position)
            .or_else(|| vec_field("velocity", &p.velocity))
            .or_else(|| scalar_field("pressure", &p.pressure))
            .or_else(|| scalar_field("temperature", &self.temperature))
            .or_else(|| scalar_field("viscosity", &self.step.viscous.eta))
    }
}
