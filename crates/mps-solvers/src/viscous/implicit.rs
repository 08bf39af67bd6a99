//! Implicit (theta-scheme) viscosity in its two pair forms, the Laplacian and the central force.

use super::pairs::PredictionPairs;
use super::*;
use crate::linear::SetupReuse;
use mps_kernels::pieces::resize_with_headroom;

/// Default relative tolerance of the implicit viscous solve. The right-hand side is
/// `(rho/dt) u^k + rho g` plus wall terms, so a relative residual of 1e-8 bounds the velocity error
/// to about 1e-8 times the condition number (at most about `1 + dt max_i sum_j a_ij/rho_i`) of
/// the velocity scale: far below the discretisation error (percent level) and the 1e-6 level at
/// which a pressure projection would notice.
pub const DEFAULT_VISCOUS_TOLERANCE: f64 = 1e-8;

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
    /// Whether each prediction also computes its energy figures at `u*`
    /// ([`ViscousStats::pair_dissipation`], [`ViscousStats::wall_power`]): one more pass over
    /// the pairs. Off by default.
    pub energy_audit: bool,
    /// Which fixed particles' pair forces a prediction records (empty: none).
    wall_tally: Vec<bool>,
    /// The recorded pair forces (N/m^3), `D` per particle.
    wall_force: Vec<f64>,
    /// Whether the next prediction may keep the unknown numbering and factorisation of the
    /// last ([`ViscousTerm::allow_preconditioner_reuse`]).
    reuse: SetupReuse,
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
    energy: Vec<[f64; 2]>,
    partition: SlabPartition,
    map: UnknownMap,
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
                &self.images.as_ref().map(|p| p.pairs().count()),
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
            energy_audit: false,
            wall_tally: Vec::new(),
            wall_force: Vec::new(),
            reuse: SetupReuse::default(),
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
            energy: Vec::new(),
            partition: SlabPartition::default(),
            map: UnknownMap::default(),
            last_prediction: Vec::new(),
        }
    }

    viscosity_field_methods!();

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

/// The viscous stencil: `d_i = rho_i / dt`, `c_ij = theta k (2d/(lambda n0)) eta_ij w_ij`
/// (`k` the form's [`coefficient_factor`](ViscousForm::coefficient_factor)).
pub(super) struct ViscousRows<'a, const D: usize, W: WeightFunction> {
    ctx: &'a OperatorContext<'a, D, W>,
    eta: &'a [f64],
    rho: &'a [f64],
    dt: f64,
    factor: f64,
}

impl<'a, const D: usize, W: WeightFunction> ViscousRows<'a, D, W> {
    /// The stencil of `form` on `ctx` with viscosity `eta`, density `rho`, step `dt` and
    /// time-weighting `theta`.
    pub(super) fn new(
        ctx: &'a OperatorContext<'a, D, W>,
        eta: &'a [f64],
        rho: &'a [f64],
        dt: f64,
        theta: f64,
        form: ViscousForm,
    ) -> Self {
        let factor =
            theta * form.coefficient_factor(D) * 2.0 * D as f64 / (ctx.lambda() * ctx.n0());
        Self {
            ctx,
            eta,
            rho,
            dt,
            factor,
        }
    }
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
    /// With `allow`, the next prediction keeps the unknown numbering and the IC(0) factor of
    /// the last one when its unknowns are the same (a stale preconditioner only slows the iteration; the
    /// solve still meets its tolerance on its own matrix).
    fn allow_preconditioner_reuse(&mut self, allow: bool) {
        self.reuse.allow(allow);
    }

    fn record_wall_forces(&mut self, tally: Option<&[bool]>) {
        self.wall_tally.clear();
        self.wall_tally.extend_from_slice(tally.unwrap_or(&[]));
        self.wall_force.clear();
    }

    fn wall_forces(&self) -> &[f64] {
        &self.wall_force
    }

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
        let list = ctx.pairs_within(&mut self.current);
        // A fresh numbering (slabs at the current positions) with each preconditioner set-up;
        // between set-ups the numbering of the last one, which its factor was made for.
        let reuse = self.reuse.take(&self.map, n, active);
        if !reuse {
            let width = ctx.r_e() * (1.0 + 1e-9);
            self.partition
                .rebuild(ctx.positions(), active, width, ROWS_PER_SLAB);
            self.map.repartition(&self.partition, active)?;
        }
        let map = &self.map;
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
        let rows = ViscousRows::new(ctx, &self.eta, rho, dt, theta, self.form);
        if central {
            assemble_central_stencil(
                (map, Some(&self.columns)),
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
                (map, Some(&self.columns)),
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
                method: ViscousMethod::Implicit {
                    solver: self.solver.name(),
                },
                iterations: ComponentIterations::from_slice(&[0; D]),
                relative_residual: 0.0,
                unknowns: 0,
                viscous_number: dt * rate,
                damping_per_mass: 0.0,
                pair_dissipation: 0.0,
                wall_power: 0.0,
                setup_seconds: 0.0,
                preconditioner_reused: false,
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
                        let rij = ctx.positions()[j] - ctx.positions()[i];
                        b += self.form.pair_projection(&rij, r, &du) * aij;
                    }
                }
            }
            for (c, bc) in b.iter().enumerate() {
                self.rhs[k * D + c] += bc;
            }
        }
        if !reuse {
            self.reuse.forget();
            self.solver.prepare(&self.matrix)?;
        }
        let setup_seconds = start.elapsed().as_secs_f64();
        // Initial guess, interleaved.
        let previous = self.warm_start == ViscousWarmStart::PreviousPrediction
            && self.last_prediction.len() == n * D;
        self.x.clear();
        resize_with_headroom(&mut self.x, nu * D, 0.0);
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
        let total: usize = stats[..solves].iter().map(|s| s.iterations).sum();
        self.reuse.solved(reuse, total);
        // Backward Euler's own dissipation, sum_i |u*_i - u^k_i|^2 / (2 dt) per unit mass (in
        // particle order: deterministic).
        let mut damping = 0.0;
        for (x, &p) in self.x.chunks_exact(D).zip(map.particles()) {
            let ui = &mut u[p as usize];
            let new = SVector::<f64, D>::from_column_slice(x);
            damping += (new - *ui).norm_squared();
            *ui = new;
        }
        let damping = damping / (2.0 * dt);
        let pairs = PredictionPairs {
            images,
            form: self.form,
            theta,
            ctx,
            list,
            rows: &rows,
            fixed,
            u,
        };
        let (pair_dissipation, wall_power) = if self.energy_audit {
            pairs.energy(&mut self.energy, map.particles())
        } else {
            (0.0, 0.0)
        };
        if !self.wall_tally.is_empty() {
            pairs.wall_forces(&mut self.wall_force, &self.wall_tally)?;
        }
        if let Some(p) = images {
            p.refresh(fixed, u);
        }
        check_output(u)?;
        self.last_prediction.clear();
        self.last_prediction
            .extend(u.iter().flat_map(|v| v.iter().copied()));
        Ok(ViscousStats {
            method: ViscousMethod::Implicit {
                solver: self.solver.name(),
            },
            iterations: ComponentIterations::from_fn(solves, |c| stats[c].iterations),
            relative_residual: stats[..solves]
                .iter()
                .map(|s| s.relative_residual)
                .fold(0.0, f64::max),
            unknowns: nu,
            viscous_number: dt * rate,
            damping_per_mass: damping,
            pair_dissipation,
            wall_power,
            setup_seconds,
            preconditioner_reused: reuse,
            seconds: start.elapsed().as_secs_f64(),
        })
    }
}
