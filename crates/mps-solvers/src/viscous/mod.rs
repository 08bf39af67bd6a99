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
//! Morris, Fox & Zhu 1997) and its series solutions.

pub mod channel;

use crate::error::{check_len, StepError};
use crate::linear::{
    assemble_central_stencil, assemble_stencil, make_solver, CsrMatrix, KnownValues, LinearSolver,
    SlabPartition, SolveStats, SolverError, SolverKind, SolverSettings, StencilRows, UnknownMap,
};
use crate::timestep::check_explicit_viscous;
use mps_kernels::{
    filter_within, harmonic_mean, LaplacianScheme, OperatorContext, VariableCoefficientLaplacian,
    WeightFunction,
};
use nalgebra::SVector;
use rayon::prelude::*;
use std::time::Instant;

/// Statistics of one viscous prediction.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ViscousStats {
    /// Which model ran (`"none"`, `"explicit"`, `"implicit pcg-jacobi"`, ...).
    pub method: String,
    /// Linear-solver iterations, one entry per velocity component (one entry for the coupled
    /// system of [`ViscousForm::CentralForce`]; empty for explicit models).
    pub iterations: Vec<usize>,
    /// Largest final relative residual `||b - A x|| / ||b||` over the components (0 for explicit).
    pub relative_residual: f64,
    /// Number of unknowns of the implicit system (free, non-image particles); 0 for explicit.
    pub unknowns: usize,
    /// Explicit viscous number `dt max_i sum_j a_ij / rho_i` of this step (dimensionless; the
    /// explicit update is guaranteed stable when it is at most 1); 0 for [`NoViscosity`].
    pub viscous_number: f64,
    /// Seconds spent on assembly and preconditioner set-up / factorisation (implicit only).
    pub setup_seconds: f64,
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
}

/// Marker for "not an image" in [`PeriodicImages`].
const NOT_IMAGE: u32 = u32::MAX;

/// Periodic images: particle `image` is a translated copy of particle `source` (both in the
/// positions and the neighbour list). A free (non-fixed) image carries its source's velocity: the
/// viscous models read `u[source]` through it, never compute a row for it, and write
/// `u[image] = u[source]` after the prediction. A fixed image is ordinary Dirichlet data.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PeriodicImages {
    source: Vec<u32>,
    images: Vec<(u32, u32)>,
}

impl PeriodicImages {
    /// Images over `n_particles` particles from `(image, source)` pairs. A source may not itself
    /// be an image, an image may appear once, and an image may not be its own source.
    pub fn new(n_particles: usize, pairs: &[(usize, usize)]) -> Result<Self, StepError> {
        if n_particles >= NOT_IMAGE as usize {
            return Err(StepError::Solver(SolverError::IndexOverflow {
                n: n_particles,
            }));
        }
        let mut source = vec![NOT_IMAGE; n_particles];
        let bad = |index: usize, reason: &'static str| StepError::InvalidInput {
            what: "periodic image pair",
            index,
            value: index as f64,
            reason,
        };
        for (k, &(im, src)) in pairs.iter().enumerate() {
            if im >= n_particles || src >= n_particles {
                return Err(bad(k, "image and source must be particle indices"));
            }
            if im == src {
                return Err(bad(k, "an image cannot be its own source"));
            }
            if source[im] != NOT_IMAGE {
                return Err(bad(k, "an image may appear only once"));
            }
            source[im] = src as u32;
        }
        for (k, &(_, src)) in pairs.iter().enumerate() {
            if source[src] != NOT_IMAGE {
                return Err(bad(k, "a source may not itself be an image"));
            }
        }
        Ok(Self {
            source,
            images: pairs.iter().map(|&(i, s)| (i as u32, s as u32)).collect(),
        })
    }

    /// Number of particles the table covers.
    pub fn n_particles(&self) -> usize {
        self.source.len()
    }

    /// Source of particle `i` if it is an image.
    pub fn source_of(&self, i: usize) -> Option<usize> {
        match self.source.get(i) {
            Some(&s) if s != NOT_IMAGE => Some(s as usize),
            _ => None,
        }
    }

    /// `(image, source)` pairs.
    pub fn pairs(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.images.iter().map(|&(i, s)| (i as usize, s as usize))
    }

    /// Copies `u[source]` into every free image (`fixed[image] == false`).
    pub fn refresh<T: Copy>(&self, fixed: &[bool], u: &mut [T]) {
        for &(im, src) in &self.images {
            if !fixed[im as usize] {
                u[im as usize] = u[src as usize];
            }
        }
    }
}

/// The particle whose velocity particle `j` carries: its source for a free image, else `j`.
#[inline]
fn resolve(images: Option<&PeriodicImages>, fixed: &[bool], j: usize) -> usize {
    match images {
        Some(p) if !fixed[j] => p.source_of(j).unwrap_or(j),
        _ => j,
    }
}

/// Whether particle `i` gets a viscous row: free and not a (free) image.
#[inline]
fn is_active(images: Option<&PeriodicImages>, fixed: &[bool], i: usize) -> bool {
    !fixed[i] && images.is_none_or(|p| p.source_of(i).is_none())
}

fn check_scalar(what: &'static str, v: f64, allow_zero: bool) -> Result<(), StepError> {
    if v.is_finite() && (v > 0.0 || (allow_zero && v == 0.0)) {
        Ok(())
    } else {
        Err(StepError::InvalidInput {
            what,
            index: 0,
            value: v,
            reason: if allow_zero {
                "must be finite and >= 0"
            } else {
                "must be finite and > 0"
            },
        })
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
    check_scalar("time step dt", dt, false)?;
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
            method: "none".into(),
            iterations: Vec::new(),
            relative_residual: 0.0,
            unknowns: 0,
            viscous_number: 0.0,
            setup_seconds: 0.0,
            seconds: start.elapsed().as_secs_f64(),
        })
    }
}

/// Explicit (forward Euler) viscosity:
/// `u*_i = u_i + dt ( (1/rho_i) sum_j a_ij (u_j - u_i) + g )` on free particles, with the
/// harmonic-mean coefficients of the module docs.
///
/// Before updating, the step is checked against the Gershgorin bound of
/// [`timestep`](crate::timestep): `dt max_i sum_j a_ij / rho_i <= max_viscous_number` (default 1,
/// the bound under which the update is stable and monotone); a violation is
/// [`StepError::StabilityLimit`] naming the limit and the largest admissible `dt`. `force = true`
/// skips the check (to demonstrate the instability); the prediction then still returns
/// [`StepError::NonFinite`] if the velocity overflows.
#[derive(Clone, Debug)]
pub struct ExplicitViscosity {
    /// Dynamic viscosity per particle (Pa s); walls need a value too (it enters the harmonic mean).
    pub eta: Vec<f64>,
    /// Periodic images, if any.
    pub images: Option<PeriodicImages>,
    /// Largest accepted explicit viscous number (default 1, the Gershgorin bound).
    pub max_viscous_number: f64,
    /// Skip the stability check (default `false`).
    pub force: bool,
    coeffs: Vec<f64>,
    old: Vec<f64>,
}

impl ExplicitViscosity {
    /// Explicit viscosity with the per-particle dynamic viscosity `eta` (Pa s).
    pub fn new(eta: Vec<f64>) -> Self {
        Self {
            eta,
            images: None,
            max_viscous_number: 1.0,
            force: false,
            coeffs: Vec::new(),
            old: Vec::new(),
        }
    }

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

    /// With the stability check switched off (`force = true`) or on.
    pub fn forced(mut self, force: bool) -> Self {
        self.force = force;
        self
    }
}

impl<const D: usize> ViscousTerm<D> for ExplicitViscosity {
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
        let n = ctx.len();
        let images = self.images.as_ref();
        check_common(n, rho, fixed, &g, dt, u, images)?;
        check_viscosity(n, &self.eta)?;
        let active = |i: usize| is_active(images, fixed, i);
        let rate = viscous_coefficients(ctx, &self.eta, rho, active, &mut self.coeffs);
        let number = dt * rate;
        if !self.force {
            check_explicit_viscous(dt, rate, self.max_viscous_number)?;
        }
        // Old velocities, flattened (component-major per particle), read through the images.
        self.old.clear();
        self.old.extend(u.iter().flat_map(|v| v.iter().copied()));
        let old = &self.old;
        let coeffs = &self.coeffs;
        let list = ctx.list();
        u.par_iter_mut().enumerate().for_each(|(i, ui)| {
            if !active(i) {
                return;
            }
            let range = list.row_range(i);
            let a = &coeffs[range];
            let mut lap = SVector::<f64, D>::zeros();
            for (&j, &aij) in list.neighbors(i).iter().zip(a) {
                let s = resolve(images, fixed, j as usize);
                for c in 0..D {
                    lap[c] += aij * (old[s * D + c] - old[i * D + c]);
                }
            }
            *ui += (lap / rho[i] + g) * dt;
        });
        if let Some(p) = images {
            p.refresh(fixed, u);
        }
        check_output(u)?;
        Ok(ViscousStats {
            method: "explicit".into(),
            iterations: Vec::new(),
            relative_residual: 0.0,
            unknowns: 0,
            viscous_number: number,
            setup_seconds: 0.0,
            seconds: start.elapsed().as_secs_f64(),
        })
    }
}

/// Default relative tolerance of the implicit viscous solve. The right-hand side is
/// `(rho/dt) u^k + rho g` plus wall terms, so a relative residual of 1e-8 bounds the velocity error
/// to about 1e-8 times the condition number (at most about `1 + dt max_i sum_j a_ij/rho_i`) of
/// the velocity scale: far below the discretisation error (percent level) and the 1e-6 level at
/// which a pressure projection would notice.
pub const DEFAULT_VISCOUS_TOLERANCE: f64 = 1e-8;

/// Initial guess of the implicit viscous solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ViscousWarmStart {
    /// The current velocity `u^k`.
    Current,
    /// The previous step's predicted velocity `u*^{k-1}` of each particle (the current velocity
    /// on the first step or when the particle count changed). The default: at large
    /// `nu dt / l0^2` the prediction is a nearly steady viscous flow that changes little from
    /// step to step, while `u^k` carries the last pressure correction; on the FSW case this
    /// saves about 35 % of the iterations (56.6 to 36.7 per step over the first 60 steps of
    /// Model 1) with the same results.
    #[default]
    PreviousPrediction,
}

/// Discretisation of the viscous term `div(sigma_visc)` of the implicit prediction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum ViscousForm {
    /// The MPS Laplacian of every component (Koshizuka & Oka 1996; the paper's scheme):
    /// `sum_j a_ij (u_j - u_i)`, which approximates `div(eta grad u)`. Pair forces along
    /// `u_j - u_i` conserve linear momentum but not angular momentum (a rigidly rotating
    /// neighbourhood is "sheared"), and with a variable viscosity the term
    /// `grad(u)^T grad(eta)` of the Newtonian stress is missing.
    #[default]
    Laplacian,
    /// The central-force (pair-projected) form
    /// `(d + 2) sum_j a_ij e_ij (e_ij . (u_j - u_i))`, `e_ij = (x_j - x_i)/|x_j - x_i|`
    /// (the pair viscous force of Espanol & Revenga 2003 and Monaghan 2005): every pair force acts
    /// along the line of centres, so angular momentum is conserved and a rigid rotation exerts no
    /// force. For a smooth field it approximates `div(eta (grad u + grad u^T + (div u) I))`
    /// (isotropic averages of `e e^T` against `(e . grad u . e) e`: a factor `1/(d+2)` times
    /// `lap u + 2 grad div u`), i.e. `div(2 eta D)` for incompressible flow: the full Newtonian
    /// stress with a variable viscosity. The `D` components are coupled: one system of `D n`
    /// unknowns with `D x D` pair blocks, still symmetric positive definite.
    CentralForce,
}

impl ViscousForm {
    /// The form's name as a scene file spells it (`"laplacian"`, `"central_force"`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Laplacian => "laplacian",
            Self::CentralForce => "central_force",
        }
    }
}

/// Implicit (backward Euler) viscosity, the paper's scheme (docs/theory.md, the projection step): for every velocity
/// component `c`,
///
/// ```text
/// (rho_i/dt) u*_i - sum_j a_ij (u*_j - u*_i) = (rho_i/dt) u^k_i + rho_i g
/// ```
///
/// over the free (non-image) particles `i`; fixed particles `j` contribute `a_ij u_j` to the
/// right-hand side (only the true unknowns are rows, no identity rows). The matrix
/// `diag(rho_i/dt + sum_j a_ij) - [a_ij]` is symmetric positive definite for any `dt > 0`
/// (harmonic-mean `a_ij = a_ji >= 0`, strictly dominant diagonal), so the scheme is
/// unconditionally stable; it is L-stable (stiff modes are damped, not reflected), so large
/// `nu dt / l0^2` goes straight to the steady state.
///
/// One matrix serves all `D` components: assembled straight from the neighbour list
/// ([`assemble_stencil`]) with the unknowns ordered by a [`SlabPartition`] (so IC(0) runs in
/// parallel), prepared once, and solved for the `D` components together
/// ([`LinearSolver::solve_prepared_multi`]: one pass over the matrix per iteration for all
/// components), warm-started as [`ViscousWarmStart`] says.
pub struct ImplicitViscosity {
    /// Dynamic viscosity per particle (Pa s); walls need a value too (it enters the harmonic mean).
    pub eta: Vec<f64>,
    /// Periodic images, if any.
    pub images: Option<PeriodicImages>,
    /// Initial guess of the solve.
    pub warm_start: ViscousWarmStart,
    /// Discretisation of the viscous term (default: the MPS Laplacian).
    pub form: ViscousForm,
    kind: SolverKind,
    theta: f64,
    settings: SolverSettings,
    solver: Box<dyn LinearSolver + Send>,
    matrix: CsrMatrix,
    columns: Vec<u32>,
    known: Vec<f64>,
    rhs: Vec<f64>,
    x: Vec<f64>,
    current: mps_kernels::NeighborList,
    /// `u*` of the last prediction, `D` values per particle (empty before the first).
    last_prediction: Vec<f64>,
}

impl std::fmt::Debug for ImplicitViscosity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ImplicitViscosity")
            .field("particles", &self.eta.len())
            .field("solver", &self.kind)
            .field("settings", &self.settings)
            .field("warm_start", &self.warm_start)
            .field("form", &self.form)
            .field(
                "periodic images",
                &self.images.as_ref().map(|p| p.images.len()),
            )
            .finish()
    }
}

impl ImplicitViscosity {
    /// Implicit viscosity with the per-particle dynamic viscosity `eta` (Pa s), Jacobi-PCG and
    /// relative tolerance [`DEFAULT_VISCOUS_TOLERANCE`].
    pub fn new(eta: Vec<f64>) -> Self {
        let settings = SolverSettings::with_relative_tolerance(DEFAULT_VISCOUS_TOLERANCE);
        Self {
            eta,
            images: None,
            warm_start: ViscousWarmStart::default(),
            form: ViscousForm::default(),
            kind: SolverKind::default(),
            theta: 1.0,
            settings,
            solver: make_solver(SolverKind::default(), settings),
            matrix: CsrMatrix::default(),
            columns: Vec::new(),
            known: Vec::new(),
            rhs: Vec::new(),
            x: Vec::new(),
            current: mps_kernels::NeighborList::default(),
            last_prediction: Vec::new(),
        }
    }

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

    /// With another linear solver.
    pub fn with_solver(mut self, kind: SolverKind) -> Self {
        self.kind = kind;
        self.solver = make_solver(kind, self.settings);
        self
    }

    /// With other solver settings (relative tolerance, iteration cap).
    pub fn with_settings(mut self, settings: SolverSettings) -> Self {
        self.settings = settings;
        self.solver = make_solver(self.kind, settings);
        self
    }

    /// With another discretisation of the viscous term.
    pub fn with_form(mut self, form: ViscousForm) -> Self {
        self.form = form;
        self
    }

    /// With another initial guess.
    pub fn with_warm_start(mut self, warm_start: ViscousWarmStart) -> Self {
        self.warm_start = warm_start;
        self
    }

    /// With the time-weighting `theta` in `(0, 1]` (default 1, backward Euler):
    /// `(rho_i/dt) u*_i - theta <div(eta grad u*)>_i = (rho_i/dt) u_i + (1 - theta)
    /// <div(eta grad u)>_i + rho_i g`. `theta = 1/2` is Crank-Nicolson (second order in time, but
    /// not L-stable: stiff modes at large `nu dt / l0^2` are reflected with factor -1 instead of
    /// damped, so it does not jump to the steady state). For `theta < 1` the prescribed particles'
    /// old value is taken equal to the current (prescribed) one. A value outside `(0, 1]` is
    /// reported by [`predict`](ViscousTerm::predict) as [`StepError::InvalidInput`].
    pub fn with_theta(mut self, theta: f64) -> Self {
        self.theta = theta;
        self
    }

    /// The time-weighting `theta` (1 = backward Euler).
    pub fn theta(&self) -> f64 {
        self.theta
    }

    /// The solver kind.
    pub fn solver(&self) -> SolverKind {
        self.kind
    }

    /// The solver settings.
    pub fn settings(&self) -> SolverSettings {
        self.settings
    }

    /// The last predicted velocity `u*` (`D` values per particle, empty before the first
    /// prediction): the state [`ViscousWarmStart::PreviousPrediction`] starts from, which a
    /// checkpoint must keep for a bitwise-identical resume.
    pub fn last_prediction(&self) -> &[f64] {
        &self.last_prediction
    }

    /// Restores [`last_prediction`](Self::last_prediction) (from a checkpoint).
    pub fn set_last_prediction(&mut self, values: &[f64]) {
        self.last_prediction.clear();
        self.last_prediction.extend_from_slice(values);
    }
}

/// The viscous stencil: `d_i = rho_i / dt`, `c_ij = theta (2d/(lambda n0)) eta_ij w_ij`.
struct ViscousRows<'a, const D: usize, W: WeightFunction> {
    ctx: &'a OperatorContext<'a, D, W>,
    eta: &'a [f64],
    rho: &'a [f64],
    dt: f64,
    factor: f64,
}

impl<const D: usize, W: WeightFunction> StencilRows for ViscousRows<'_, D, W> {
    #[inline]
    fn diagonal(&self, i: usize) -> f64 {
        self.rho[i] / self.dt
    }
    #[inline]
    fn participates(&self, _j: usize) -> bool {
        true
    }
    #[inline]
    fn coefficient(&self, i: usize, j: usize, r: f64) -> f64 {
        self.factor * harmonic_mean(self.eta[i], self.eta[j]) * self.ctx.pair_weight(r)
    }
}

impl<const D: usize> ViscousTerm<D> for ImplicitViscosity {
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
        let n = ctx.len();
        let images = self.images.as_ref();
        check_common(n, rho, fixed, &g, dt, u, images)?;
        check_viscosity(n, &self.eta)?;
        self.settings.validate()?;
        let theta = self.theta;
        if !(theta > 0.0 && theta <= 1.0) {
            return Err(StepError::InvalidInput {
                what: "implicit viscosity theta",
                index: 0,
                value: theta,
                reason: "must lie in (0, 1]",
            });
        }
        let active = |i: usize| is_active(images, fixed, i);
        // Pairs with their current distances (the step passes such a list; otherwise filter).
        let list = if ctx.uses_stored_distances() {
            ctx.list()
        } else {
            filter_within(ctx.list(), ctx.positions(), ctx.r_e(), &mut self.current);
            &self.current
        };
        let partition = SlabPartition::slabs(ctx.positions(), active, ctx.r_e() * (1.0 + 1e-9));
        let map = UnknownMap::partitioned(&partition, active)?;
        let nu = map.n_unknowns();
        // Couplings to a free image go to its source's unknown.
        self.columns.clear();
        self.columns.extend_from_slice(map.unknown_table());
        if let Some(p) = images {
            for (im, src) in p.pairs() {
                if !fixed[im] {
                    self.columns[im] = self.columns[src];
                }
            }
        }
        self.known.clear();
        self.known.extend(u.iter().flat_map(|v| v.iter().copied()));
        let central = self.form == ViscousForm::CentralForce;
        // Rows of the matrix per unknown: D coupled rows for the central form, one scalar row
        // (shared by the D components) for the Laplacian.
        let block = if central { D } else { 1 };
        let form_factor = if central { (D + 2) as f64 } else { 1.0 };
        let rows = ViscousRows {
            ctx,
            eta: &self.eta,
            rho,
            dt,
            factor: theta * form_factor * 2.0 * D as f64 / (ctx.lambda() * ctx.n0()),
        };
        if central {
            assemble_central_stencil(
                (&map, Some(&self.columns)),
                (list, ctx.r_e()),
                ctx.positions(),
                &rows,
                &self.known,
                &mut self.matrix,
                &mut self.rhs,
            )?;
        } else {
            let known = KnownValues {
                values: &self.known,
                components: D,
            };
            assemble_stencil(
                (&map, Some(&self.columns)),
                (list, ctx.r_e()),
                &rows,
                known,
                &mut self.matrix,
                &mut self.rhs,
            )?;
        }
        if images.is_some() {
            // A particle and an image of the same source are one column.
            self.matrix.merge_duplicate_columns();
        }
        // Explicit viscous number max_i dt sum_j a_ij / rho_i, from the diagonal.
        let (values, diag_pos) = (self.matrix.values(), self.matrix.diag_positions());
        let particles = map.particles();
        let rate = diag_pos
            .iter()
            .enumerate()
            .map(|(row, &d)| {
                let i = particles[row / block] as usize;
                (values[d] - rho[i] / dt) / (theta * rho[i])
            })
            .fold(0.0, f64::max);
        if nu == 0 {
            // Every particle is prescribed (or an image of one): nothing to solve.
            if let Some(p) = images {
                p.refresh(fixed, u);
            }
            return Ok(ViscousStats {
                method: format!("implicit {}", self.solver.name()),
                iterations: vec![0; D],
                relative_residual: 0.0,
                unknowns: 0,
                viscous_number: dt * rate,
                setup_seconds: 0.0,
                seconds: start.elapsed().as_secs_f64(),
            });
        }
        // Right-hand sides: (rho/dt) u^k + rho g (+ the explicit part for theta < 1).
        for (k, &p) in map.particles().iter().enumerate() {
            let i = p as usize;
            let mut b = (u[i] * (1.0 / dt) + g) * rho[i];
            if theta < 1.0 {
                // (1 - theta) sum_j a_ij (u_j - u_i) at u^k (the coefficients carry theta).
                let base = (1.0 - theta) / theta;
                for (&j, &r) in list.neighbors(i).iter().zip(list.neighbor_distances(i)) {
                    let j = j as usize;
                    if r < ctx.r_e() {
                        let aij = base * rows.coefficient(i, j, r);
                        let du = u[resolve(images, fixed, j)] - u[i];
                        if central {
                            if r > 0.0 {
                                let e = (ctx.positions()[j] - ctx.positions()[i]) / r;
                                b += e * (e.dot(&du) * aij);
                            }
                        } else {
                            b += du * aij;
                        }
                    }
                }
            }
            for (c, bc) in b.iter().enumerate() {
                self.rhs[k * D + c] += bc;
            }
        }
        self.solver.prepare(&self.matrix)?;
        let setup_seconds = start.elapsed().as_secs_f64();
        // Initial guess, interleaved.
        let previous = self.warm_start == ViscousWarmStart::PreviousPrediction
            && self.last_prediction.len() == n * D;
        self.x.clear();
        self.x.resize(nu * D, 0.0);
        for (x, &p) in self.x.chunks_exact_mut(D).zip(map.particles()) {
            let i = p as usize;
            if previous {
                x.copy_from_slice(&self.last_prediction[i * D..(i + 1) * D]);
            } else {
                x.copy_from_slice(u[i].as_slice());
            }
        }
        let mut stats = [SolveStats {
            iterations: 0,
            relative_residual: 0.0,
            seconds: 0.0,
        }; 4];
        // The coupled central-force system is one solve; the Laplacian's D components share
        // one matrix and are solved together.
        let solves = if central {
            stats[0] = self
                .solver
                .solve_prepared(&self.matrix, &self.rhs, &mut self.x)?;
            1
        } else {
            self.solver.solve_prepared_multi(
                &self.matrix,
                &self.rhs,
                &mut self.x,
                D,
                &mut stats,
            )?;
            D
        };
        for (x, &p) in self.x.chunks_exact(D).zip(map.particles()) {
            u[p as usize].as_mut_slice().copy_from_slice(x);
        }
        if let Some(p) = images {
            p.refresh(fixed, u);
        }
        check_output(u)?;
        self.last_prediction.clear();
        self.last_prediction
            .extend(u.iter().flat_map(|v| v.iter().copied()));
        Ok(ViscousStats {
            method: format!("implicit {}", self.solver.name()),
            iterations: stats[..solves].iter().map(|s| s.iterations).collect(),
            relative_residual: stats[..solves]
                .iter()
                .map(|s| s.relative_residual)
                .fold(0.0, f64::max),
            unknowns: nu,
            viscous_number: dt * rate,
            setup_seconds,
            seconds: start.elapsed().as_secs_f64(),
        })
    }
}
