//! Implicit (theta-scheme) viscosity in its two pair forms, the Laplacian and the central force.

use super::*;
use crate::linear::SetupReuse;
use mps_kernels::pieces::resize_with_headroom;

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
    /// The factor on the Laplacian's pair coefficient `a_ij`: 1 for the Laplacian, `d + 2`
    /// for the central form (`d` the dimension).
    pub fn coefficient_factor(self, d: usize) -> f64 {
        match self {
            Self::Laplacian => 1.0,
            Self::CentralForce => (d + 2) as f64,
        }
    }

    /// The velocity difference `du = u_j - u_i` of a pair as the form's pair force acts on it:
    /// `du` for the Laplacian, `e_ij (e_ij . du)` for the central form, with
    /// `e_ij = r_ij / r`, `r_ij = x_j - x_i` and `r = |r_ij|` (m; zero for coincident
    /// particles, `r = 0`). The viscous pair force is this times
    /// [`coefficient_factor`](Self::coefficient_factor)` a_ij`, its work rate that force dotted
    /// with `du`.
    pub fn pair_projection<const D: usize>(
        self,
        r_ij: &SVector<f64, D>,
        r: f64,
        du: &SVector<f64, D>,
    ) -> SVector<f64, D> {
        match self {
            Self::Laplacian => *du,
            Self::CentralForce if r > 0.0 => {
                let e = r_ij / r;
                e * e.dot(du)
            }
            Self::CentralForce => SVector::zeros(),
        }
    }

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
    /// Whether each prediction also computes its energy figures at `u*`
    /// ([`ViscousStats::pair_dissipation`], [`ViscousStats::wall_power`]): one more pass over
    /// the pairs. Off by default.
    pub energy_audit: bool,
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

/// The pair dissipation and the walls' power of a prediction's own pair forces at `u*` (W per
/// m^D of particle volume, see [`ViscousStats::pair_dissipation`]) over the unknown
/// `particles`; per unknown in parallel into `energy`, summed in particle order.
#[allow(clippy::too_many_arguments)]
fn energy_at_prediction<const D: usize, W: WeightFunction>(
    energy: &mut Vec<[f64; 2]>,
    particles: &[u32],
    (images, form, theta): (Option<&PeriodicImages>, ViscousForm, f64),
    ctx: &OperatorContext<'_, D, W>,
    list: &mps_kernels::NeighborList,
    rows: &ViscousRows<'_, D, W>,
    fixed: &[bool],
    u: &[SVector<f64, D>],
) -> (f64, f64) {
    let (r_e, x) = (ctx.r_e(), ctx.positions());
    energy.resize(particles.len(), [0.0; 2]);
    energy
        .par_iter_mut()
        .zip(particles.par_iter())
        .for_each(|(e, &p)| {
            let i = p as usize;
            let (mut phi, mut wall) = (0.0, 0.0);
            for (&j, &r) in list.neighbors(i).iter().zip(list.neighbor_distances(i)) {
                let j = j as usize;
                if r >= r_e {
                    continue;
                }
                let src = resolve(images, fixed, j);
                let du = u[src] - u[i];
                // The coefficients carry theta; the pair force on i is c proj(du).
                let c = rows.coefficient(i, j, r) / theta;
                let f = form.pair_projection(&(x[j] - x[i]), r, &du) * c;
                if is_active(images, fixed, src) {
                    // A pair of unknowns is visited from both ends.
                    phi += 0.5 * f.dot(&du);
                } else {
                    phi += f.dot(&du);
                    wall += f.dot(&u[src]);
                }
            }
            *e = [phi, wall];
        });
    energy
        .iter()
        .fold((0.0, 0.0), |(a, b), e| (a + e[0], b + e[1]))
}

impl<const D: usize> ViscousTerm<D> for ImplicitViscosity {
    /// With `allow`, the next prediction keeps the unknown numbering and the IC(0) factor of
    /// the last one when its unknowns are the same (a stale preconditioner only slows the iteration; the
    /// solve still meets its tolerance on its own matrix).
    fn allow_preconditioner_reuse(&mut self, allow: bool) {
        self.reuse.allow(allow);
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
        let list = if ctx.uses_stored_distances() {
            ctx.list()
        } else {
            filter_within(ctx.list(), ctx.positions(), ctx.r_e(), &mut self.current);
            &self.current
        };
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
        let form_factor = self.form.coefficient_factor(D);
        let rows = ViscousRows {
            ctx,
            eta: &self.eta,
            rho,
            dt,
            factor: theta * form_factor * 2.0 * D as f64 / (ctx.lambda() * ctx.n0()),
        };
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
        let (pair_dissipation, wall_power) = if self.energy_audit {
            energy_at_prediction(
                &mut self.energy,
                map.particles(),
                (images, self.form, theta),
                ctx,
                list,
                &rows,
                fixed,
                u,
            )
        } else {
            (0.0, 0.0)
        };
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
