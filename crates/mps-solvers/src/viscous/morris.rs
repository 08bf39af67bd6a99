//! The start-up flows of Morris, Fox & Zhu (1997, J. Comput. Phys. 136:214-226, sec. 4.1-4.2)
//! on the [`PeriodicChannel`]: their parameters, their published series solutions as tables,
//! and the march through the tabulated times. The one set-up behind the viscous tests and the
//! `couette_poiseuille` and `stability_map` examples, with the Poiseuille flow whose viscosity
//! varies across the channel ([`variable_viscosity_poiseuille_run`]).
//!
//! Parameters (Morris et al. 1997): channel height `H = 1e-3 m`, kinematic viscosity
//! `nu = 1e-6 m^2/s`, density `rho = 1000 kg/m^3` (dynamic `eta = 1e-3 Pa s`); Poiseuille flow
//! driven by the body acceleration `F = 2e-4 m/s^2` between fixed plates, Couette flow by the
//! top plate moving at `V0 = 2.5e-5 m/s`. The tables are the series solutions
//! ([`poiseuille_startup`], [`couette_startup`]) at `t = 0.0225, 0.045, 0.1125, 0.225 s` and the
//! steady profile (`t = inf`), in `tests/integration/data/morris1997_*.csv` of this crate.

use super::channel::{
    couette_startup, parse_profile_table, poiseuille_startup, table_times,
    variable_viscosity_poiseuille, PeriodicChannel, ProfileSample, RunSummary,
};
use super::{ImplicitViscosity, ViscousTerm};
use crate::error::StepError;
use crate::linear::SolverKind;
use nalgebra::Vector2;

/// Channel height `H` (m).
pub const HEIGHT: f64 = 1e-3;
/// Kinematic viscosity `nu` (m^2/s).
pub const NU: f64 = 1e-6;
/// Density `rho` (kg/m^3).
pub const RHO: f64 = 1000.0;
/// Body acceleration `F` driving the Poiseuille flow (m/s^2).
pub const BODY_ACCELERATION: f64 = 2e-4;
/// Speed `V0` of the top plate in the Couette flow (m/s).
pub const PLATE_SPEED: f64 = 2.5e-5;

/// The time (s) at which a run is taken as steady: `2 H^2 / nu` (the slowest mode has decayed
/// by `exp(-2 pi^2)`, 3e-9).
pub const STEADY_TIME: f64 = 2.0 * HEIGHT * HEIGHT / NU;

/// One of the two start-up flows, from rest at `t = 0`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MorrisFlow {
    /// Plates fixed, driven by the body acceleration [`BODY_ACCELERATION`] along `x`.
    Poiseuille,
    /// Bottom plate fixed, top plate moving at [`PLATE_SPEED`] along `x`.
    Couette,
}

impl MorrisFlow {
    /// Both flows, Poiseuille first.
    pub const BOTH: [MorrisFlow; 2] = [MorrisFlow::Poiseuille, MorrisFlow::Couette];

    /// The published series solution as a table of `(t, y, u_x)` rows (s, m, m/s), parsed
    /// from the CSV shipped with the crate ([`parse_profile_table`]'s errors if it were
    /// malformed).
    pub fn table(self) -> Result<Vec<ProfileSample>, StepError> {
        parse_profile_table(match self {
            MorrisFlow::Poiseuille => {
                include_str!(
                    "../../tests/integration/data/morris1997_poiseuille_startup_series.csv"
                )
            }
            MorrisFlow::Couette => {
                include_str!("../../tests/integration/data/morris1997_couette_startup_series.csv")
            }
        })
    }

    /// Body acceleration along `x` (m/s^2).
    pub fn body_acceleration(self) -> f64 {
        match self {
            MorrisFlow::Poiseuille => BODY_ACCELERATION,
            MorrisFlow::Couette => 0.0,
        }
    }

    /// Speed of the top plate along `x` (m/s); the bottom plate is at rest in both flows.
    pub fn top_speed(self) -> f64 {
        match self {
            MorrisFlow::Poiseuille => 0.0,
            MorrisFlow::Couette => PLATE_SPEED,
        }
    }

    /// Exact `u_x(y, t)` (m/s) at height `y` (m) and time `t` (s; `f64::INFINITY` for the
    /// steady profile).
    pub fn exact(self, y: f64, t: f64) -> f64 {
        match self {
            MorrisFlow::Poiseuille => poiseuille_startup(y, t, HEIGHT, NU, BODY_ACCELERATION),
            MorrisFlow::Couette => couette_startup(y, t, HEIGHT, NU, PLATE_SPEED),
        }
    }

    /// Largest speed of the steady profile (m/s): `F H^2 / (8 nu)` or `V0`.
    pub fn steady_max_speed(self) -> f64 {
        match self {
            MorrisFlow::Poiseuille => BODY_ACCELERATION * HEIGHT * HEIGHT / (8.0 * NU),
            MorrisFlow::Couette => PLATE_SPEED,
        }
    }

    /// Marches `model` from rest on `channel` with step `dt` (s) through the tabulated times
    /// (the steady one taken at [`STEADY_TIME`]), each reached by a whole number of steps
    /// (rounded), and returns the relative L2 error against the table at each time
    /// ([`PeriodicChannel::table_error`]) with the totals of the run.
    pub fn startup<V: ViscousTerm<2>>(
        self,
        channel: &PeriodicChannel,
        model: &mut V,
        dt: f64,
    ) -> Result<Startup, StepError> {
        let table = self.table()?;
        let mut u = channel.initial_velocity(0.0, self.top_speed());
        let mut t_now = 0.0;
        let mut errors = Vec::new();
        let mut total = RunSummary::default();
        for t in table_times(&table) {
            let target = if t.is_infinite() { STEADY_TIME } else { t };
            let steps = ((target - t_now) / dt).round() as usize;
            let s = channel.advance(model, RHO, self.body_acceleration(), dt, steps, &mut u)?;
            total.steps += s.steps;
            total.iterations += s.iterations;
            total.max_iterations = total.max_iterations.max(s.max_iterations);
            total.relative_residual = total.relative_residual.max(s.relative_residual);
            total.seconds += s.seconds;
            total.viscous_number = s.viscous_number;
            t_now += steps as f64 * dt;
            errors.push((t, channel.table_error(&u, self.top_speed(), &table, t)));
        }
        Ok(Startup {
            errors,
            summary: total,
        })
    }
}

impl MorrisFlow {
    /// The steps from rest to the steady state at step `dt` (s): `ceil(STEADY_TIME / dt)`, at
    /// least 5.
    pub fn steady_steps(dt: f64) -> usize {
        ((STEADY_TIME / dt).ceil() as usize).max(5)
    }

    /// Marches `model` from rest on `channel` for [`steady_steps`](Self::steady_steps)`(dt)`
    /// steps of `dt` (s) and returns the velocities with the relative L2 error against the
    /// steady profile ([`PeriodicChannel::relative_l2`]) and the totals of the run.
    pub fn steady<V: ViscousTerm<2>>(
        self,
        channel: &PeriodicChannel,
        model: &mut V,
        dt: f64,
    ) -> Result<Steady, StepError> {
        let mut velocity = channel.initial_velocity(0.0, self.top_speed());
        let summary = channel.advance(
            model,
            RHO,
            self.body_acceleration(),
            dt,
            Self::steady_steps(dt),
            &mut velocity,
        )?;
        let error = channel.relative_l2(&velocity, |y| self.exact(y, f64::INFINITY));
        Ok(Steady {
            velocity,
            error,
            summary,
        })
    }
}

/// The result of [`MorrisFlow::steady`] and [`variable_viscosity_poiseuille_run`].
#[derive(Clone, Debug, PartialEq)]
pub struct Steady {
    /// The velocities at the end (m/s).
    pub velocity: Vec<Vector2<f64>>,
    /// Relative L2 error of `u_x` against the steady profile over the fluid particles of the
    /// first column.
    pub error: f64,
    /// Totals over the run.
    pub summary: RunSummary,
}

/// Poiseuille flow with the dynamic viscosity varying by `10^decades` across the channel,
/// `eta(y) = eta0 10^(decades y / H)` with `eta0 = rho nu` (wall particles carry the profile's
/// extension: they enter the harmonic mean), driven by [`BODY_ACCELERATION`]: five
/// backward-Euler steps of implicit viscosity solved by `solver` with
/// `dt = 1e3 H^2 / nu` from rest (steady), against the exact steady profile
/// ([`variable_viscosity_poiseuille`]).
pub fn variable_viscosity_poiseuille_run(
    channel: &PeriodicChannel,
    decades: f64,
    solver: SolverKind,
) -> Result<Steady, StepError> {
    let eta0 = RHO * NU;
    let eta = channel.field(|y| eta0 * 10f64.powf(decades * y / HEIGHT));
    let mut model = ImplicitViscosity::new(eta)
        .with_images(channel.images.clone())
        .with_solver(solver);
    let mut velocity = channel.initial_velocity(0.0, 0.0);
    let dt = 1e3 * HEIGHT * HEIGHT / NU;
    let summary = channel.advance(&mut model, RHO, BODY_ACCELERATION, dt, 5, &mut velocity)?;
    let error = channel.relative_l2(&velocity, |y| {
        variable_viscosity_poiseuille(y, HEIGHT, RHO, BODY_ACCELERATION, eta0, decades)
    });
    Ok(Steady {
        velocity,
        error,
        summary,
    })
}

/// The result of [`MorrisFlow::startup`].
#[derive(Clone, Debug, PartialEq)]
pub struct Startup {
    /// `(t, relative L2 error)` at each tabulated time (s; `inf` for the steady profile).
    pub errors: Vec<(f64, f64)>,
    /// Totals over the whole march.
    pub summary: RunSummary,
}

/// The largest `dt` (s) that divides the first tabulated time `0.0225 s` into whole steps and
/// keeps the explicit viscous number `dt max_i sum_j a_ij / rho_i` at or below `0.9` on
/// `channel` (`timestep::lattice_viscous_rate`): the step of the start-up comparisons, the same
/// for explicit and implicit viscosity.
pub fn startup_dt(channel: &PeriodicChannel) -> f64 {
    let rate = crate::timestep::lattice_viscous_rate(2, NU, channel.constants.lambda);
    0.0225 / (0.0225 * rate / 0.9).ceil()
}
