//! Heat conduction on MPS particles: `rho c_p DT/Dt = div(k grad T) + Q` (the paper, eq. 9; docs/thermal.md).
//!
//! # Discretisation
//!
//! Per particle `i` (volume `V = l0^D`, `C_i = rho_i c_p,i`, `g_i = h_i / l0`):
//!
//! ```text
//! C_i dT_i/dt = R_i(T) = sum_j a_ij (T_j - T_i) + Q_i - g_i (T_i - T_inf)
//! a_ij = (2 D / (lambda n0)) k_ij w_ij,   k_ij = 2 k_i k_j / (k_i + k_j)
//! ```
//!
//! `a_ij` are the coefficients of [`VariableCoefficientLaplacian`](mps_kernels::VariableCoefficientLaplacian) with the particle
//! conductivities, so tool and workpiece particles exchange heat through the harmonic mean,
//! which is the series resistance of two half-spacings and conserves the flux across the
//! contact. `a_ij = a_ji` (bitwise: the weight depends on `|r_ij|` and the harmonic mean is
//! symmetric), so the conduction terms cancel in pairs and conduction alone conserves
//! `E = sum_i C_i T_i V` exactly.
//!
//! The convective loss `h (T - T_inf)` per unit area on a surface particle becomes the
//! volumetric sink `h (T - T_inf) / l0` (face `l0^(D-1)` over volume `l0^D`). Fixed-temperature
//! (Dirichlet) particles are not unknowns: they only feed their neighbours.
//!
//! # Adiabatic boundaries
//!
//! A boundary with nothing behind it is adiabatic by construction: particle `i` near it simply
//! has no neighbour beyond the body, so no pair term carries heat across it and the total
//! energy is conserved (exactly for the explicit scheme, to the solver tolerance for the
//! implicit ones). The price is consistency, not conservation: a boundary row sees a truncated
//! stencil, so its `sum_j a_ij (T_j - T_i)` is not `div(k grad T)` of the field but about
//! `f k d2T/dx_t^2` along the wall (with `f < 1` the missing share of `sum_j w_ij x_ij^2`) plus a
//! spurious `O(l0 d2T/dn^2)` normal term. The error is confined to a layer of width `r_e`, is
//! first order in `l0` in the boundary layer and shows up as a slight lag of the temperature
//! there; `docs/thermal.md` (example `thermal_validation`) measures it against the image
//! solution of an insulated end.
//!
//! # Time schemes ([`TimeScheme`])
//!
//! With `dT = T^{n+1} - T^n` and `theta = 0` (forward Euler), `1/2` (Crank-Nicolson) or `1`
//! (backward Euler), every scheme solves for the increment
//!
//! ```text
//! (C_i / dt) dT_i + theta [ (S_i + g_i) dT_i - sum_{j unknown} a_ij dT_j ] = R_i(T^n),
//! S_i = sum_j a_ij  (all neighbours, fixed ones included)
//! ```
//!
//! The matrix is symmetric positive definite (diagonally dominant with a positive diagonal), so
//! it is solved with the [`linear`](crate::linear) layer (default [`Pcg`](crate::linear::Pcg) with IC(0)); fixed
//! particles have `dT_j = 0`, so nothing is moved to the right-hand side beyond `R_i(T^n)`,
//! which already holds their coupling. Solving for the increment rather than for `T^{n+1}` keeps
//! the energy error of an inexact solve relative to the change per step, not to the stored
//! energy. Forward Euler needs no solve.
//!
//! # Explicit stability limit
//!
//! Forward Euler reads
//! `T_i^{n+1} = (1 - dt (S_i + g_i)/C_i) T_i + (dt/C_i) (sum_j a_ij T_j + g_i T_inf + Q_i)`.
//! With the step number
//!
//! ```text
//! nu = dt max_i (S_i + g_i) / C_i          (over unknown particles)
//! ```
//!
//! - `nu <= 1` makes every coefficient non-negative: `T^{n+1}` is a convex combination of old
//!   temperatures, the ambient and the source, so the scheme obeys the discrete maximum
//!   principle (no new extrema, no oscillation) and is stable in the max norm;
//! - the iteration matrix `I - dt C^{-1}(L + G)` has real eigenvalues (it is similar to a
//!   symmetric matrix), which by Gershgorin lie in `[1 - dt max_i (2 S_i + g_i)/C_i, 1]`, so
//!   `dt max_i (2 S_i + g_i)/C_i <= 2`, i.e. about `nu <= 1` again, is a sufficient L2-stability
//!   bound on any particle distribution. The true threshold `dt lambda_max = 2` lies between
//!   `nu = 1` and `nu = 2` (on the full 2-D lattice with `r_e = 2.1 l0` just below 1.5, see
//!   `docs/thermal.md`); between 1 and it the shortest wavelengths decay with a sign flip every
//!   step (overshoot near steep fronts), beyond it the step blows up.
//!
//! The default limit is therefore the monotone one, `nu <= 1`
//! ([`HeatSettings::stability_limit`]); a step beyond it is refused with
//! [`HeatError::StabilityLimit`] unless [`HeatSettings::enforce_stability`] is off. On a full
//! lattice `S_i = 2 D k / lambda`, so `nu = 2 D alpha dt / lambda` (`alpha = k / C`): for
//! `r_e = 2.1 l0` and the inverse-distance weight (`lambda = 1.39 l0^2` in 2-D, `1.70 l0^2` in
//! 3-D) that is `2.88 alpha dt / l0^2` in 2-D and `3.53 alpha dt / l0^2` in 3-D.
//!
//! # Energy accounting
//!
//! [`HeatStats::energy`] reports, per step, the heat brought in by the source
//! `dt V sum Q_i`, the heat lost to air `dt V sum g_i (T_i^theta - T_inf)`, the heat that entered
//! through fixed-temperature particles `dt V sum_{i unknown, j fixed} a_ij (T_j - T_i^theta)`,
//! with `T^theta = T^n + theta dT`, and the change of the stored energy `V sum C_i dT_i`; the
//! first three balance the last exactly up to the linear-solver residual
//! ([`StepEnergy::imbalance`]). [`HeatSolver::ledger`] accumulates them. All energies use `V = l0^D`: in 2-D they are per
//! metre of depth (J/m).
//!
//! Every row is computed by one rayon task in a fixed order and the sums use the fixed-tree
//! reductions of [`linear::dot`](crate::linear::dot), so results do not depend on the number
//! of threads.
//!
//! ```
//! use mps_kernels::*;
//! use mps_solvers::heat::{HeatSettings, HeatSolver, ThermalParticles, TimeScheme};
//! use nalgebra::Vector2;
//!
//! let l0 = 1e-3;
//! let pos = regular_lattice::<2>([10, 10], l0, Vector2::zeros()).unwrap();
//! let re = 2.1 * l0;
//! let list = NeighborSearch::<2>::new(re).unwrap().build(&pos).unwrap();
//! let consts = LatticeConstants::compute::<2, _>(&InverseDistance, re, l0).unwrap();
//! let ctx = OperatorContext::new(&pos, &list, InverseDistance, re, consts).unwrap();
//! // Aluminium-like block, left column held at 400 K, the rest starting at 300 K.
//! let mut particles = ThermalParticles::uniform(pos.len(), 234.0, 2710.0 * 900.0, 293.0).unwrap();
//! let mut t = vec![300.0; pos.len()];
//! for (i, p) in pos.iter().enumerate() {
//!     if p.x < 0.5 * l0 {
//!         particles.fixed[i] = true;
//!         t[i] = 400.0;
//!     }
//! }
//! let settings = HeatSettings::new(TimeScheme::BackwardEuler);
//! let mut solver = HeatSolver::new(particles, l0, settings).unwrap();
//! let stats = solver.step(&ctx, 1e-3, &mut t).unwrap();
//! assert!(t.iter().all(|&x| (300.0..=400.0).contains(&x)));
//! assert!(stats.energy.fixed_inflow > 0.0);
//! assert!(stats.energy.imbalance().abs() < 1e-8 * stats.energy.change.abs());
//! ```

pub mod analytic;
mod error;
mod implicit;
mod particles;
mod rows;
mod settings;

use implicit::MatrixKey;
use rows::RowRate;

pub use error::HeatError;
pub use particles::ThermalParticles;
pub use settings::{EnergyLedger, HeatSettings, HeatStats, StepEnergy, TimeScheme};

use crate::linear::{dot, make_solver, CsrMatrix, LinearSolver, SolverKind, SolverSettings};
use mps_kernels::{OperatorContext, WeightFunction};
use rayon::prelude::*;
use std::time::Instant;

/// Heat-conduction solver over a fixed set of particles (whose positions may move between
/// steps: every step re-evaluates the stencil on the context it is given).
pub struct HeatSolver {
    particles: ThermalParticles,
    l0: f64,
    settings: HeatSettings,
    linear: Box<dyn LinearSolver + Send>,
    ledger: EnergyLedger,
    increment: Vec<f64>,
    rows: Vec<RowRate>,
    tally: Vec<bool>,
    sums: Vec<[f64; 4]>,
    matrix: CsrMatrix,
    rhs: Vec<f64>,
    x: Vec<f64>,
    zeros: Vec<f64>,
    key: MatrixKey,
}

impl std::fmt::Debug for HeatSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HeatSolver")
            .field("n_particles", &self.particles.len())
            .field("l0", &self.l0)
            .field("settings", &self.settings)
            .field("linear", &self.linear.name())
            .field("ledger", &self.ledger)
            .finish()
    }
}

impl HeatSolver {
    /// A solver for `particles` of spacing `l0` (m) with the linear solver `settings.solver`
    /// and `settings.linear`.
    ///
    /// # Errors
    /// [`HeatError::InvalidParameter`] for `l0` not finite and `> 0`, a stability limit outside
    /// `(0, 2]`, or invalid particle fields ([`ThermalParticles::validate`]).
    pub fn new(
        particles: ThermalParticles,
        l0: f64,
        settings: HeatSettings,
    ) -> Result<Self, HeatError> {
        let linear = make_solver(settings.solver, settings.linear);
        Self::with_linear_solver(particles, l0, settings, linear)
    }

    /// As [`new`](Self::new) with a caller-chosen linear solver for the implicit schemes (e.g.
    /// a preconditioner of one's own); `settings.solver` and `settings.linear` are then unused.
    pub fn with_linear_solver(
        particles: ThermalParticles,
        l0: f64,
        settings: HeatSettings,
        linear: Box<dyn LinearSolver + Send>,
    ) -> Result<Self, HeatError> {
        if !(l0.is_finite() && l0 > 0.0) {
            return Err(HeatError::InvalidParameter {
                name: "l0",
                value: l0,
                index: None,
                reason: "particle spacing must be finite and > 0 m",
            });
        }
        let lim = settings.stability_limit;
        if !(lim.is_finite() && lim > 0.0 && lim <= 2.0) {
            return Err(HeatError::InvalidParameter {
                name: "stability_limit",
                value: lim,
                index: None,
                reason: "must lie in (0, 2]: 1 is the monotone and Gershgorin-stable limit, 2 an upper bound of the true stability threshold",
            });
        }
        particles.validate()?;
        Ok(Self {
            particles,
            l0,
            settings,
            linear,
            ledger: EnergyLedger::default(),
            increment: Vec::new(),
            rows: Vec::new(),
            tally: Vec::new(),
            sums: Vec::new(),
            matrix: CsrMatrix::default(),
            rhs: Vec::new(),
            x: Vec::new(),
            zeros: Vec::new(),
            key: MatrixKey::default(),
        })
    }

    /// Marks the particles whose conductive inflow from the unmarked ones is reported in
    /// [`HeatStats::tally_inflow`] (e.g. the tool of an FSW run: the heat conducted from the
    /// workpiece into it); an empty mask switches the tally off.
    ///
    /// # Errors
    /// [`HeatError::LengthMismatch`] for a non-empty mask of another length than the particles.
    pub fn set_tally(&mut self, mask: &[bool]) -> Result<(), HeatError> {
        if !mask.is_empty() && mask.len() != self.particles.len() {
            return Err(HeatError::LengthMismatch {
                what: "tally mask",
                expected: self.particles.len(),
                found: mask.len(),
            });
        }
        self.tally.clear();
        self.tally.extend_from_slice(mask);
        Ok(())
    }

    /// The particle description.
    pub fn particles(&self) -> &ThermalParticles {
        &self.particles
    }

    /// Mutable particle description (update sources, surface flags, materials between steps;
    /// it is validated at every step).
    pub fn particles_mut(&mut self) -> &mut ThermalParticles {
        &mut self.particles
    }

    /// The settings.
    pub fn settings(&self) -> &HeatSettings {
        &self.settings
    }

    /// Mutable settings (e.g. switch scheme between steps).
    pub fn settings_mut(&mut self) -> &mut HeatSettings {
        &mut self.settings
    }

    /// Particle spacing `l0`, m.
    pub fn l0(&self) -> f64 {
        self.l0
    }

    /// Particle volume `V = l0^D`, m^D.
    pub fn particle_volume<const D: usize>(&self) -> f64 {
        self.l0.powi(D as i32)
    }

    /// Cumulative energy terms.
    pub fn ledger(&self) -> &EnergyLedger {
        &self.ledger
    }

    /// Clears the cumulative energy terms.
    pub fn reset_ledger(&mut self) {
        self.ledger = EnergyLedger::default();
    }

    /// Stored thermal energy `E = sum_i C_i T_i V` over all particles (J, reference 0 K),
    /// with `V = l0^D`.
    ///
    /// # Errors
    /// [`HeatError::LengthMismatch`] if `temperature` does not have one entry per particle.
    pub fn thermal_energy<const D: usize>(&self, temperature: &[f64]) -> Result<f64, HeatError> {
        thermal_energy(
            &self.particles,
            temperature,
            self.particle_volume::<D>(),
            true,
        )
    }

    /// Largest time step (s) that the explicit scheme accepts for the current particles and
    /// context: `stability_limit / max_i ((S_i + g_i) / C_i)` (infinite if nothing conducts).
    pub fn max_explicit_dt<const D: usize, W: WeightFunction>(
        &self,
        ctx: &OperatorContext<'_, D, W>,
    ) -> Result<f64, HeatError> {
        self.check_lengths(ctx.len(), ctx.len())?;
        let rate = self.max_rate_of(ctx);
        Ok(if rate > 0.0 {
            self.settings.stability_limit / rate
        } else {
            f64::INFINITY
        })
    }

    /// Step number `nu = dt max_i (S_i + g_i)/C_i` of a step of size `dt` (s).
    pub fn stability_number<const D: usize, W: WeightFunction>(
        &self,
        ctx: &OperatorContext<'_, D, W>,
        dt: f64,
    ) -> Result<f64, HeatError> {
        self.check_lengths(ctx.len(), ctx.len())?;
        Ok(dt * self.max_rate_of(ctx))
    }

    /// Advances `temperature` (K, one entry per particle; fixed particles hold their prescribed
    /// value) by one step `dt` (s) on the particle configuration `ctx`.
    ///
    /// # Errors
    /// - [`HeatError::StabilityLimit`] (forward Euler beyond the limit; `temperature` untouched);
    /// - [`HeatError::LengthMismatch`], [`HeatError::InvalidParameter`] (bad fields, `dt`);
    /// - [`HeatError::NonFinite`] for a non-finite input or result temperature;
    /// - [`HeatError::Solver`] / [`HeatError::Kernel`] from the linear solve and the operators.
    ///
    /// On an error after the solve (non-finite result) `temperature` holds the new values.
    pub fn step<const D: usize, W: WeightFunction>(
        &mut self,
        ctx: &OperatorContext<'_, D, W>,
        dt: f64,
        temperature: &mut [f64],
    ) -> Result<HeatStats, HeatError> {
        let start = Instant::now();
        if !(dt.is_finite() && dt > 0.0) {
            return Err(HeatError::InvalidParameter {
                name: "dt",
                value: dt,
                index: None,
                reason: "time step must be finite and > 0 s",
            });
        }
        self.check_lengths(ctx.len(), temperature.len())?;
        self.particles.validate()?;
        check_finite(temperature)?;
        self.fill_rows(ctx, temperature);
        let nu = dt * self.max_rate();
        let scheme = self.settings.scheme;
        if scheme == TimeScheme::ForwardEuler
            && self.settings.enforce_stability
            && nu > self.settings.stability_limit
        {
            return Err(HeatError::StabilityLimit {
                limit: self.settings.stability_limit,
                value: nu,
                max: dt * self.settings.stability_limit / nu,
                hint: "reduce dt, or use TimeScheme::BackwardEuler / CrankNicolson",
            });
        }
        let n = ctx.len();
        let theta = scheme.theta();
        let (iterations, relative_residual, matrix_reused) = if scheme == TimeScheme::ForwardEuler {
            let p = &self.particles;
            let rows = &self.rows;
            self.increment.clear();
            self.increment.extend(rows.iter().enumerate().map(|(i, r)| {
                if p.fixed[i] {
                    0.0
                } else {
                    dt * r.rate / p.heat_capacity[i]
                }
            }));
            (0, 0.0, false)
        } else {
            self.implicit_increment(ctx, dt, theta)?
        };
        // Energy terms with T^theta = T^n + theta dT, then the update.
        let p = &self.particles;
        let g_scale = 1.0 / self.l0;
        let vol = self.l0.powi(D as i32);
        let dtt: &[f64] = &self.increment;
        let rows = &self.rows;
        self.sums.clear();
        self.sums.resize(n, [0.0; 4]);
        self.sums.par_iter_mut().enumerate().for_each(|(i, e)| {
            if p.fixed[i] {
                return;
            }
            let t_theta = temperature[i] + theta * dtt[i];
            *e = [
                p.source[i],
                p.convection[i] * g_scale * (t_theta - p.ambient_temperature),
                rows[i].fixed - theta * dtt[i] * rows[i].fixed_coeff,
                p.heat_capacity[i] * dtt[i],
            ];
        });
        let total = |k: usize| ordered_sum(self.sums.iter().map(|e| e[k]));
        let energy = StepEnergy {
            source: dt * vol * total(0),
            convection_loss: dt * vol * total(1),
            fixed_inflow: dt * vol * total(2),
            change: vol * total(3),
        };
        let tally_inflow = if self.tally.is_empty() {
            0.0
        } else {
            vol * ordered_sum(rows.iter().map(|r| r.tally_inflow))
        };
        for (t, (d, &f)) in temperature.iter_mut().zip(dtt.iter().zip(&p.fixed)) {
            if !f {
                *t += d;
            }
        }
        check_finite(temperature)?;
        self.ledger.steps += 1;
        self.ledger.time += dt;
        let e = &mut self.ledger.energy;
        e.source += energy.source;
        e.convection_loss += energy.convection_loss;
        e.fixed_inflow += energy.fixed_inflow;
        e.change += energy.change;
        Ok(HeatStats {
            scheme,
            stability_number: nu,
            iterations,
            relative_residual,
            seconds: start.elapsed().as_secs_f64(),
            energy,
            tally_inflow,
            matrix_reused,
        })
    }

    fn check_lengths(&self, n_ctx: usize, n_t: usize) -> Result<(), HeatError> {
        if self.particles.len() != n_ctx {
            return Err(HeatError::LengthMismatch {
                what: "thermal particle description",
                expected: n_ctx,
                found: self.particles.len(),
            });
        }
        if n_t != n_ctx {
            return Err(HeatError::LengthMismatch {
                what: "temperature field",
                expected: n_ctx,
                found: n_t,
            });
        }
        Ok(())
    }
}

/// `sum` of the values in their order (sequential, deterministic).
fn ordered_sum(values: impl Iterator<Item = f64>) -> f64 {
    values.fold(0.0, |a, b| a + b)
}

/// Stored thermal energy `sum_i C_i T_i V` (J, reference 0 K) of `particles` at `temperature`
/// (K) with particle volume `volume = l0^D` (m^D); fixed particles are included when
/// `include_fixed`.
///
/// # Errors
/// [`HeatError::LengthMismatch`] if the lengths differ.
pub fn thermal_energy(
    particles: &ThermalParticles,
    temperature: &[f64],
    volume: f64,
    include_fixed: bool,
) -> Result<f64, HeatError> {
    if temperature.len() != particles.len() || particles.heat_capacity.len() != particles.len() {
        return Err(HeatError::LengthMismatch {
            what: "temperature field",
            expected: particles.len(),
            found: temperature.len(),
        });
    }
    let e: Vec<f64> = temperature
        .iter()
        .zip(&particles.heat_capacity)
        .zip(&particles.fixed)
        .map(|((t, c), &f)| if f && !include_fixed { 0.0 } else { c * t })
        .collect();
    Ok(volume * dot::sum(&e))
}

fn check_finite(t: &[f64]) -> Result<(), HeatError> {
    match t.iter().position(|x| !x.is_finite()) {
        Some(particle) => Err(HeatError::NonFinite { particle }),
        None => Ok(()),
    }
}
