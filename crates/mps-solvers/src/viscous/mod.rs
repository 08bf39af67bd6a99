//! The viscous + body-force prediction of the semi-implicit MPS step (Koshizuka & Oka 1996; docs/theory.md).
//!
//! Every implementation of [`ViscousTerm`] overwrites the free particles' velocity `u^k` with the
//! predicted velocity `u*`:
//!
//! - [`NoViscosity`]: `u*_i = u_i + dt g` (inviscid, body force only);
//! - [`ExplicitViscosity`]: `u*_i = u_i + dt ( (1/rho_i) <div(eta grad u)>_i + g )`;
//! - [`ImplicitViscosity`]: per velocity component, backward Euler
//!   `(rho_i/dt) u*_i - <div(eta grad u*)>_i = (rho_i/dt) u_i + rho_i g`.
//!
//! The viscous operator is the variable-coefficient MPS Laplacian (docs/theory.md)
//! `<div(eta grad u)>_i = sum_j a_ij (u_j - u_i)`, `a_ij = (2d/(lambda n0)) eta_ij w_ij`, with the
//! harmonic mean `eta_ij = 2 eta_i eta_j / (eta_i + eta_j)` of the per-particle dynamic viscosity
//! (Pa s), so `a_ij = a_ji` and the implicit matrix (diagonal `rho_i/dt + sum_j a_ij`, off-diagonal
//! `-a_ij` between free particles) is symmetric positive definite. Particles with prescribed
//! velocity (`fixed[i]`: walls, tool) are Dirichlet data moved to the right-hand side; they are
//! never unknowns. Constant viscosity is the uniform field.
//!
//! Periodic boundaries are supported through [`PeriodicImages`]: an image particle (a translated
//! copy of a source particle, present in the positions and the neighbour list) carries its source's
//! velocity; couplings to it are couplings to the source (implicitly: to the source's unknown).
//!
//! ```
//! use mps_solvers::viscous::channel::{couette_startup, PeriodicChannel};
//! use mps_solvers::viscous::{ImplicitViscosity, ViscousTerm};
//! use nalgebra::Vector2;
//! // Couette flow, H = 1 mm, 20 spacings, water-like: one huge implicit step per call.
//! let ch = PeriodicChannel::new(1e-3, 20, 4, 2.1)?;
//! let ctx = ch.context()?;
//! let rho = vec![1000.0; ch.len()];
//! let mut model = ImplicitViscosity::uniform(ch.len(), 1e-3).with_images(ch.images.clone());
//! let mut u = ch.initial_velocity(0.0, 2.5e-5); // top wall moves at 2.5e-5 m/s
//! for _ in 0..3 {
//!     let stats = model.predict(&ctx, &rho, &ch.fixed, Vector2::zeros(), 1e3, &mut u)?;
//!     assert!(stats.relative_residual <= 1e-8);
//! }
//! let err = ch.relative_l2(&u, |y| couette_startup(y, f64::INFINITY, 1e-3, 1e-6, 2.5e-5));
//! assert!(err < 0.01);
//! # Ok::<(), mps_solvers::error::StepError>(())
//! ```
//!
//! [`channel`] holds the plane-channel validation scene (start-up Couette and Poiseuille flow of
//! Morris, Fox & Zhu 1997) and its series solutions; [`morris`] the two start-up flows on it with
//! their parameters, tables and march.

pub mod channel;
pub mod morris;
/// The methods that the viscous terms with a per-particle dynamic viscosity field `eta` (Pa s)
/// and optional periodic `images` share: `uniform`, `set_viscosity` and `with_images`.
macro_rules! viscosity_field_methods {
    () => {
        /// Uniform dynamic viscosity `eta` (Pa s) on `n` particles.
        pub fn uniform(n: usize, eta: f64) -> Self {
            Self::new(vec![eta; n])
        }

        /// Replaces the viscosity field (Pa s, one per particle).
        pub fn set_viscosity(&mut self, eta: &[f64]) {
            self.eta.clear();
            self.eta.extend_from_slice(eta);
        }

        /// With periodic images.
        pub fn with_images(mut self, images: PeriodicImages) -> Self {
            self.images = Some(images);
            self
        }
    };
}

mod explicit;
mod form;
mod images;
mod implicit;
mod pairs;

pub use explicit::ExplicitViscosity;
pub use form::{ViscousForm, ViscousWarmStart};
pub use images::PeriodicImages;
use images::{is_active, resolve};
pub use implicit::{ImplicitViscosity, DEFAULT_VISCOUS_TOLERANCE};
pub use pairs::pair_dissipation_density;

use crate::error::{check_input_scalar, check_len, StepError};
use crate::linear::partition::ROWS_PER_SLAB;
use crate::linear::{
    assemble_central_stencil, assemble_stencil, make_solver, CsrMatrix, KnownValues, LinearSolver,
    SlabPartition, SolveStats, SolverError, SolverKind, SolverSettings, StencilRows, UnknownMap,
};
use crate::timestep::check_explicit_viscous;
use mps_kernels::{
    harmonic_mean, LaplacianScheme, OperatorContext, VariableCoefficientLaplacian, WeightFunction,
};
use nalgebra::SVector;
use rayon::prelude::*;
use std::time::Instant;

/// Which viscous model ran in a prediction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ViscousMethod {
    /// No viscosity (body force only).
    #[default]
    None,
    /// The explicit MPS Laplacian.
    Explicit,
    /// The implicit solve, with the name of its linear solver (`"pcg-ic0"`, ...).
    Implicit {
        /// [`LinearSolver::name`] of the solver.
        solver: &'static str,
    },
}

impl std::fmt::Display for ViscousMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::None => f.write_str("none"),
            Self::Explicit => f.write_str("explicit"),
            Self::Implicit { solver } => write!(f, "implicit {solver}"),
        }
    }
}

/// Linear-solver iterations of one prediction, one count per solve (at most three: one per
/// velocity component, or one for a coupled system); a slice through `Deref`. Kept inline, so
/// that a step report allocates nothing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct ComponentIterations {
    counts: [usize; 3],
    len: usize,
}

impl ComponentIterations {
    /// The counts of `counts` (at most three; any further ones are dropped).
    pub fn from_slice(counts: &[usize]) -> Self {
        Self::from_fn(counts.len(), |c| counts[c])
    }

    /// `len` counts (at most three), count `c` from `count(c)`.
    pub fn from_fn(len: usize, count: impl Fn(usize) -> usize) -> Self {
        let len = len.min(3);
        let mut counts = [0; 3];
        for (c, n) in counts.iter_mut().enumerate().take(len) {
            *n = count(c);
        }
        Self { counts, len }
    }
}

impl std::ops::Deref for ComponentIterations {
    type Target = [usize];
    fn deref(&self) -> &[usize] {
        &self.counts[..self.len]
    }
}

/// Statistics of one viscous prediction.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ViscousStats {
    /// Which model ran.
    pub method: ViscousMethod,
    /// Linear-solver iterations, one entry per velocity component (one entry for the coupled
    /// system of [`ViscousForm::CentralForce`]; empty for explicit models).
    pub iterations: ComponentIterations,
    /// Largest final relative residual `||b - A x|| / ||b||` over the components (0 for explicit).
    pub relative_residual: f64,
    /// Number of unknowns of the implicit system (free, non-image particles); 0 for explicit.
    pub unknowns: usize,
    /// Explicit viscous number `dt max_i sum_j a_ij / rho_i` of this step (dimensionless; the
    /// explicit update is guaranteed stable when it is at most 1); 0 for [`NoViscosity`].
    pub viscous_number: f64,
    /// Backward Euler's own dissipation per unit mass, `sum_i |u*_i - u^k_i|^2 / (2 dt)`
    /// (W/kg summed over the unknowns; times the particle mass `rho l0^D` it is W): with the
    /// implicit pair forces `F(u*)`, `KE(u*) - KE(u^k) = dt (W_walls - Phi_pair(u*)) -
    /// sum_i m_i |u*_i - u^k_i|^2 / 2`, so this is the energy the implicit step removes
    /// besides the pair dissipation (large where the velocity is rough at the particle scale,
    /// small for a smooth flow). 0 for the explicit models.
    pub damping_per_mass: f64,
    /// The prediction's own pair dissipation at `u*`, `sum_{pairs} c_ij proj_ij(u*_j - u*_i) .
    /// (u*_j - u*_i)` over the pairs with a free particle (W per m^3 of particle volume in
    /// 3-D; times `l0^D` it is W), with the coefficients and positions the solve used; 0 unless
    /// [`ImplicitViscosity::energy_audit`] is on.
    pub pair_dissipation: f64,
    /// The power the prescribed (wall, tool) particles put into the free ones through the same
    /// pair forces, `sum_{i free, j fixed} c_ij proj_ij(u_j - u*_i) . u_j` (same units; 0 unless
    /// [`ImplicitViscosity::energy_audit`] is on). With the damping term,
    /// `KE(u*) - KE(u^k) = dt (wall_power - pair_dissipation) V - sum m |u* - u^k|^2 / 2`
    /// (plus the work of gravity): the energy balance of the implicit step.
    pub wall_power: f64,
    /// Seconds spent on assembly and preconditioner set-up / factorisation (implicit only).
    pub setup_seconds: f64,
    /// Whether the solve kept the unknown numbering and preconditioner of an earlier step
    /// ([`StepConfig::preconditioner_steps`](crate::StepConfig::preconditioner_steps);
    /// implicit only).
    pub preconditioner_reused: bool,
    /// Wall-clock seconds of the whole prediction.
    pub seconds: f64,
}

/// Viscous + body-force prediction u* from u^k (docs/theory.md, the projection step).
pub trait ViscousTerm<const D: usize> {
    /// Overwrites `u` (m/s, one per particle) with the predicted velocity u*. `fixed[i] == true`
    /// marks particles whose velocity is prescribed (walls, tool): their `u[i]` is the prescribed
    /// value and must be left unchanged; they enter as Dirichlet data. `rho` in kg/m^3 per particle,
    /// `g` body acceleration m/s^2, `dt` in s.
    fn predict<W: mps_kernels::WeightFunction>(
        &mut self,
        ctx: &mps_kernels::OperatorContext<'_, D, W>,
        rho: &[f64],
        fixed: &[bool],
        g: nalgebra::SVector<f64, D>,
        dt: f64,
        u: &mut [nalgebra::SVector<f64, D>],
    ) -> Result<ViscousStats, StepError>;

    /// Allows (`true`) or forbids the next prediction (only) to keep the solver set-up of the
    /// last one
    /// ([`StepConfig::preconditioner_steps`](crate::StepConfig::preconditioner_steps); implicit
    /// terms only, nothing by default).
    fn allow_preconditioner_reuse(&mut self, allow: bool) {
        let _ = allow;
    }

    /// Sets which fixed particles the next predictions record the viscous pair forces of
    /// ([`wall_forces`](Self::wall_forces)): `tally[j]` for particle `j`; `None` records
    /// nothing (the default). Terms without pair forces, and the explicit term, record nothing.
    fn record_wall_forces(&mut self, tally: Option<&[bool]>) {
        let _ = tally;
    }

    /// The viscous pair forces of the last prediction that each recorded fixed particle `j`
    /// exerted on its free neighbours, as force densities (N/m^3 in 3-D: multiply by the
    /// particle volume `l0^D` for newtons), `D` values per particle, zero elsewhere:
    /// `f_j = sum_{i free} a_ij (u*_j - u*_i)` (the central form: its pair force), with the
    /// coefficients and the positions of the solve and its solution `u*`. Empty when nothing
    /// is recorded.
    fn wall_forces(&self) -> &[f64] {
        &[]
    }
}

/// Input checks shared by the models: lengths, `dt > 0`, finite `g`, `rho > 0` on free particles,
/// finite velocities.
fn check_common<const D: usize>(
    n: usize,
    rho: &[f64],
    fixed: &[bool],
    g: &SVector<f64, D>,
    dt: f64,
    u: &[SVector<f64, D>],
    images: Option<&PeriodicImages>,
) -> Result<(), StepError> {
    check_len("density rho", n, rho.len())?;
    check_len("fixed-velocity mask", n, fixed.len())?;
    check_len("velocity u", n, u.len())?;
    if let Some(p) = images {
        check_len("periodic image table", n, p.n_particles())?;
    }
    check_input_scalar("time step dt", dt, false)?;
    if let Some(k) = g.iter().position(|x| !x.is_finite()) {
        return Err(StepError::InvalidInput {
            what: "body acceleration g",
            index: k,
            value: g[k],
            reason: "must be finite",
        });
    }
    for i in 0..n {
        let rho_ok = rho[i].is_finite() && rho[i] > 0.0;
        if !fixed[i] && !rho_ok {
            return Err(StepError::InvalidInput {
                what: "density rho",
                index: i,
                value: rho[i],
                reason: "must be finite and > 0 on free particles",
            });
        }
        if u[i].iter().any(|x| !x.is_finite()) {
            return Err(StepError::NonFinite {
                step: None,
                particle: i,
                quantity: "input velocity u^k",
            });
        }
    }
    Ok(())
}

fn check_viscosity(n: usize, eta: &[f64]) -> Result<(), StepError> {
    check_len("viscosity eta", n, eta.len())?;
    if let Some(i) = eta.iter().position(|e| !(e.is_finite() && *e >= 0.0)) {
        return Err(StepError::InvalidInput {
            what: "dynamic viscosity eta (Pa s)",
            index: i,
            value: eta[i],
            reason: "must be finite and >= 0",
        });
    }
    Ok(())
}

fn check_output<const D: usize>(u: &[SVector<f64, D>]) -> Result<(), StepError> {
    match u.iter().position(|v| v.iter().any(|x| !x.is_finite())) {
        Some(i) => Err(StepError::NonFinite {
            step: None,
            particle: i,
            quantity: "predicted velocity u*",
        }),
        None => Ok(()),
    }
}

/// Coefficients `a_ij` (aligned with the neighbour list, Pa s / m^2) of the active rows; other
/// rows are left empty (zero). Returns the viscous rate `max_i sum_j a_ij / rho_i` (1/s).
fn viscous_coefficients<const D: usize, W: WeightFunction>(
    ctx: &OperatorContext<'_, D, W>,
    eta: &[f64],
    rho: &[f64],
    active: impl Fn(usize) -> bool + Sync,
    values: &mut Vec<f64>,
) -> f64 {
    let list = ctx.list();
    values.clear();
    values.resize(list.num_pairs(), 0.0);
    let scheme = VariableCoefficientLaplacian { coefficient: eta };
    let mut rows: Vec<(usize, &mut [f64])> = Vec::with_capacity(ctx.len());
    let mut rest = values.as_mut_slice();
    for i in 0..ctx.len() {
        let (row, tail) = std::mem::take(&mut rest).split_at_mut(list.row_range(i).len());
        rows.push((i, row));
        rest = tail;
    }
    rows.into_par_iter()
        .filter(|(i, _)| active(*i))
        .map_init(Vec::new, |a, (i, row)| {
            scheme.row_coefficients(ctx, i, a);
            row.copy_from_slice(a);
            a.iter().sum::<f64>() / rho[i]
        })
        .reduce(|| 0.0, f64::max)
}

/// No viscosity: `u*_i = u_i + dt g` on every free particle (body force only).
#[derive(Clone, Copy, Debug, Default)]
pub struct NoViscosity;

impl<const D: usize> ViscousTerm<D> for NoViscosity {
    fn predict<W: WeightFunction>(
        &mut self,
        ctx: &OperatorContext<'_, D, W>,
        rho: &[f64],
        fixed: &[bool],
        g: SVector<f64, D>,
        dt: f64,
        u: &mut [SVector<f64, D>],
    ) -> Result<ViscousStats, StepError> {
        let start = Instant::now();
        check_common(ctx.len(), rho, fixed, &g, dt, u, None)?;
        u.par_iter_mut()
            .zip(fixed.par_iter())
            .filter(|(_, &f)| !f)
            .for_each(|(v, _)| *v += g * dt);
        check_output(u)?;
        Ok(ViscousStats {
            method: ViscousMethod::None,
            iterations: ComponentIterations::default(),
            relative_residual: 0.0,
            unknowns: 0,
            viscous_number: 0.0,
            damping_per_mass: 0.0,
            pair_dissipation: 0.0,
            wall_power: 0.0,
            setup_seconds: 0.0,
            preconditioner_reused: false,
            seconds: start.elapsed().as_secs_f64(),
        })
    }
}
