//! The pressure Poisson equation (PPE) of the semi-implicit step (Koshizuka & Oka 1996; docs/theory.md).
//!
//! With the standard MPS Laplacian `<lap P>_i = (2d/(lambda n0)) sum_j (P_j - P_i) w_ij` the PPE
//! of particle `i` reads
//!
//! ```text
//! <lap P>_i - alpha_c (rho/dt^2) P_i = b_i
//! ```
//!
//! where `b_i` (Pa/m^2) is the **source** ([`PressureSource`]) and `alpha_c >= 0` (1/Pa) an
//! optional artificial compressibility (Ikeda et al. 2001; MPS-Basic uses 0.45e-9 1/Pa), which
//! makes the matrix strictly diagonally dominant. Multiplied by -1 the system is symmetric
//! positive definite:
//!
//! ```text
//! (sum_j a_ij + alpha_c rho/dt^2) P_i - sum_j a_ij P_j = -b_i,   a_ij = (2d/(lambda n0)) w_ij
//! ```
//!
//! Unknowns are the fluid and wall particles that are not on the free surface; free-surface
//! particles are Dirichlet `P = 0` (moved to the right-hand side; those kept in the numbering
//! for a shared preconditioner, [`PressureSettings::reserve_ratio`], get a held row); dummy
//! particles take no part at all (they only complete the number density). Without
//! compressibility a cluster of unknowns that touches no surface particle would make the matrix
//! singular (pressure defined up to a constant): such clusters are detected and set to `P = 0`,
//! as MPS-Basic does. Negative pressures can be clamped to zero after the solve (default on).

use crate::error::{check_len, StepError};
use crate::linear::partition::ROWS_PER_SLAB;
use crate::linear::SetupReuse;
use crate::linear::{
    assemble_stencil, CsrMatrix, KnownValues, LinearSolver, SlabPartition, StencilRows, UnknownMap,
};
use crate::particles::ParticleKind;
use mps_kernels::pieces::resize_with_headroom;
use mps_kernels::{NeighborList, OperatorContext, WeightFunction};
use std::time::Instant;

mod source;
pub use source::{
    MixedSource, NumberDensitySource, PressureSource, SourceInput, SplitSource,
    VelocityDivergenceSource,
};

/// Settings of the pressure solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PressureSettings {
    /// Artificial compressibility `alpha_c` (1/Pa); adds `alpha_c rho/dt^2` to the diagonal.
    /// Default 0.
    pub compressibility: f64,
    /// Set negative pressures to zero after the solve. Default `true`.
    pub clamp_negative: bool,
    /// Free-surface particles kept in the numbering at a new preconditioner set-up, so that
    /// the set-up can serve the following steps while particles join or leave the surface
    /// ([`StepConfig::preconditioner_steps`](crate::StepConfig::preconditioner_steps) `> 1`):
    /// the non-dummy surface particles whose number density is at least this ratio times `n0`
    /// are numbered with a held row (`P = 0` exactly, see
    /// [`assemble_stencil`]); a particle that leaves the
    /// surface while not numbered forces a new set-up. `None`: only the unknowns are numbered,
    /// and any change of the surface forces a new set-up. Default `Some(0.9)` (`beta = 0.97` is
    /// the usual surface threshold). The solution does not depend on it beyond the solver
    /// tolerance; only the iterations do.
    pub reserve_ratio: Option<f64>,
}

impl Default for PressureSettings {
    fn default() -> Self {
        Self {
            compressibility: 0.0,
            clamp_negative: true,
            reserve_ratio: Some(0.9),
        }
    }
}

/// Statistics of one pressure solve.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PressureStats {
    /// Number of unknowns of the system.
    pub unknowns: usize,
    /// Surface particles numbered with a held row (`P = 0`) beside the unknowns, for a shared
    /// preconditioner ([`PressureSettings::reserve_ratio`]).
    pub held: usize,
    /// Number of free-surface (Dirichlet) particles.
    pub surface: usize,
    /// Unknown candidates set to `P = 0` because their cluster touches no surface particle.
    pub isolated: usize,
    /// Solver iterations.
    pub iterations: usize,
    /// Final relative residual.
    pub relative_residual: f64,
    /// Seconds spent assembling (stencil, matrix, right-hand side).
    pub assemble_seconds: f64,
    /// Seconds spent in the linear solver.
    pub solve_seconds: f64,
    /// Whether the solve kept the unknown numbering and preconditioner of an earlier step
    /// ([`StepConfig::preconditioner_steps`](crate::StepConfig::preconditioner_steps)).
    pub preconditioner_reused: bool,
}

/// Whether a particle of `kind`, on the free surface or not, is a candidate unknown of the
/// pressure equation: every particle but dummies and free-surface ones (`P = 0` there). A
/// candidate cut off from the surface without compressibility is dropped later
/// ([`PressureStats::isolated`]). The step reads the velocity divergence of these rows only.
pub(crate) fn may_be_unknown(kind: ParticleKind, surface: bool) -> bool {
    kind != ParticleKind::Dummy && !surface
}

/// Assembles and solves the PPE; keeps its buffers between steps.
#[derive(Debug, Clone, Default)]
pub struct PressureSystem {
    /// Settings.
    pub settings: PressureSettings,
    candidate: Vec<bool>,
    numbered: Vec<bool>,
    columns: Vec<u32>,
    reached: Vec<bool>,
    queue: Vec<usize>,
    known: Vec<f64>,
    x: Vec<f64>,
    rhs: Vec<f64>,
    matrix: CsrMatrix,
    current: NeighborList,
    partition: SlabPartition,
    map: UnknownMap,
    reuse: SetupReuse,
}

/// The PPE stencil (times -1): `d_i = alpha_c rho / dt^2`, `c_ij = (2d/(lambda n0)) w_ij`
/// between particles that are not dummies.
struct PressureRows<'a, const D: usize, W: WeightFunction> {
    ctx: &'a OperatorContext<'a, D, W>,
    kind: &'a [ParticleKind],
    factor: f64,
    diagonal: f64,
}

impl<const D: usize, W: WeightFunction> StencilRows for PressureRows<'_, D, W> {
    #[inline]
    fn diagonal(&self, _i: usize) -> f64 {
        self.diagonal
    }
    #[inline]
    fn participates(&self, j: usize) -> bool {
        self.kind[j] != ParticleKind::Dummy
    }
    #[inline]
    fn coefficient(&self, _i: usize, _j: usize, r: f64) -> f64 {
        self.factor * self.ctx.pair_weight(r)
    }
}

impl PressureSystem {
    /// Allows (`true`) or forbids the next solve (only) to keep the unknown numbering and
    /// preconditioner of the last one when that numbering holds every unknown (particles that
    /// left the free surface are held at `P = 0`; one that joins the unknowns from outside the
    /// numbering forces a new set-up, see [`PressureSettings::reserve_ratio`]); see
    /// [`StepConfig::preconditioner_steps`](crate::StepConfig::preconditioner_steps).
    pub fn allow_preconditioner_reuse(&mut self, allow: bool) {
        self.reuse.allow(allow);
    }

    /// A system with the given settings.
    pub fn new(settings: PressureSettings) -> Self {
        Self {
            settings,
            ..Self::default()
        }
    }

    /// Solves the PPE and writes `pressure` (Pa) of every particle: unknowns from the solve
    /// (warm-started from the incoming `pressure`), surface, dummy and isolated particles 0.
    ///
    /// `ctx` is the Laplacian context at `r*`, `surface` the free-surface flags, `input` the
    /// source data (its `rho` and `dt` also enter the compressibility term).
    #[allow(clippy::too_many_arguments)]
    pub fn solve<const D: usize, W: WeightFunction, S: PressureSource + ?Sized, L>(
        &mut self,
        ctx: &OperatorContext<'_, D, W>,
        kind: &[ParticleKind],
        surface: &[bool],
        source: &S,
        input: &SourceInput<'_>,
        solver: &mut L,
        pressure: &mut [f64],
    ) -> Result<PressureStats, StepError>
    where
        L: LinearSolver + ?Sized,
    {
        let t0 = Instant::now();
        let n = ctx.len();
        check_len("kind", n, kind.len())?;
        check_len("surface flags", n, surface.len())?;
        check_len("pressure", n, pressure.len())?;
        check_len("number density n*", n, input.n_star.len())?;
        if let Some(d) = input.div_u {
            check_len("velocity divergence", n, d.len())?;
        }
        source.validate()?;
        let alpha = self.settings.compressibility;
        if !(alpha.is_finite() && alpha >= 0.0) {
            return Err(StepError::InvalidParameter {
                name: "compressibility",
                value: format!("{alpha}"),
                hint: "alpha_c must be finite and >= 0 (1/Pa)",
            });
        }
        if let Some(r) = self.settings.reserve_ratio {
            if !(r.is_finite() && r > 0.0) {
                return Err(StepError::InvalidParameter {
                    name: "reserve_ratio",
                    value: format!("{r}"),
                    hint: "the reserve's number-density ratio must be finite and > 0 (0.9 is usual), or None",
                });
            }
        }
        // Pairs with their current distances (the step passes such a list; otherwise filter).
        let list = ctx.pairs_within(&mut self.current);
        let r_e = ctx.r_e();
        let indices = list.indices();
        let distances = list.distances();
        // A pair couples when both take part (no dummy) and lies inside r_e (w > 0).
        let couples = |k: usize| {
            let j = indices[k] as usize;
            distances[k] < r_e && distances[k] > 0.0 && kind[j] != ParticleKind::Dummy
        };

        // Unknown candidates and, without compressibility, their connection to the surface.
        self.candidate.clear();
        self.candidate
            .extend((0..n).map(|i| may_be_unknown(kind[i], surface[i])));
        let mut isolated = 0;
        if alpha == 0.0 {
            self.reached.clear();
            self.reached.resize(n, false);
            self.queue.clear();
            for i in 0..n {
                if !self.candidate[i] {
                    continue;
                }
                let touches = list
                    .row_range(i)
                    .any(|k| couples(k) && surface[indices[k] as usize]);
                if touches {
                    self.reached[i] = true;
                    self.queue.push(i);
                }
            }
            while let Some(i) = self.queue.pop() {
                for k in list.row_range(i) {
                    let j = indices[k] as usize;
                    if couples(k) && self.candidate[j] && !self.reached[j] {
                        self.reached[j] = true;
                        self.queue.push(j);
                    }
                }
            }
            for i in 0..n {
                if self.candidate[i] && !self.reached[i] {
                    self.candidate[i] = false;
                    isolated += 1;
                }
            }
            // Every fluid particle cut off from the surface: an incompressible closed domain has
            // no pressure reference, and P = 0 everywhere would silently drop the projection.
            let any_surface = surface
                .iter()
                .zip(kind)
                .any(|(&s, &k)| s && k != ParticleKind::Dummy);
            if isolated > 0 && !any_surface && !self.candidate.iter().any(|&c| c) {
                return Err(StepError::ClosedDomain { unknowns: isolated });
            }
        }
        let candidate = &self.candidate;
        let reuse = self.reuse.take_covering(&self.map, n, |i| candidate[i]);
        if !reuse {
            // The unknowns and the reserve of surface particles that may join them.
            let reserve = self.settings.reserve_ratio.map(|r| r * input.n0);
            self.numbered.clear();
            self.numbered.extend((0..n).map(|i| {
                candidate[i]
                    || reserve.is_some_and(|floor| {
                        may_be_unknown(kind[i], false) && input.n_star[i] >= floor
                    })
            }));
            let numbered = &self.numbered;
            let width = r_e * (1.0 + 1e-9);
            let partition = &mut self.partition;
            partition.rebuild(ctx.positions(), |i| numbered[i], width, ROWS_PER_SLAB);
            self.map.repartition(partition, |i| numbered[i])?;
        }
        let map = &self.map;
        // Numbered particles that are not unknowns now are held at P = 0.
        self.columns.clear();
        self.columns
            .extend(
                map.unknown_table()
                    .iter()
                    .zip(candidate)
                    .map(|(&u, &c)| if c { u } else { u32::MAX }),
            );
        let rows = PressureRows {
            ctx,
            kind,
            factor: 2.0 * D as f64 / (ctx.lambda() * ctx.n0()),
            diagonal: alpha * input.rho / (input.dt * input.dt),
        };
        self.known.clear();
        self.known.resize(n, 0.0);
        let known = KnownValues {
            values: &self.known,
            components: 1,
        };
        assemble_stencil(
            (map, Some(&self.columns)),
            (list, r_e),
            &rows,
            known,
            &mut self.matrix,
            &mut self.rhs,
        )?;
        for (r, &p) in self.rhs.iter_mut().zip(map.particles()) {
            if candidate[p as usize] {
                *r -= source.source(p as usize, input);
            }
        }
        self.load_warm_start(pressure)?;
        let assemble_seconds = t0.elapsed().as_secs_f64();
        let mut stats = self.finish(solver, reuse, true, pressure)?;
        stats.isolated = isolated;
        stats.surface = surface.iter().filter(|&&s| s).count();
        stats.assemble_seconds = assemble_seconds;
        Ok(stats)
    }

    /// Solves the system of the last [`solve`](Self::solve) again for another source `b_i =
    /// source(i)` (Pa/m^2, read on that solve's unknowns), with the same matrix and
    /// preconditioner, warm-started from the incoming `pressure` (Pa), which it overwrites as
    /// [`solve`](Self::solve) does but without clamping (by linearity the solution adds to the
    /// first one: a split projection solves the density part of its source this way), to the
    /// relative `tolerance` where given (the solver's own otherwise, and for a solver without
    /// [`settings`](LinearSolver::settings_mut)). Call it right after [`solve`](Self::solve)
    /// on the same state.
    pub fn solve_again<F, L>(
        &mut self,
        source: F,
        tolerance: Option<f64>,
        solver: &mut L,
        pressure: &mut [f64],
    ) -> Result<PressureStats, StepError>
    where
        F: Fn(usize) -> f64,
        L: LinearSolver + ?Sized,
    {
        let t0 = Instant::now();
        check_len("pressure", self.candidate.len(), pressure.len())?;
        let candidate = &self.candidate;
        // The Dirichlet values of the pressure equation are zero: the right-hand side is the
        // source alone (held rows 0).
        for (r, &p) in self.rhs.iter_mut().zip(self.map.particles()) {
            *r = if candidate[p as usize] {
                -source(p as usize)
            } else {
                0.0
            };
        }
        self.load_warm_start(pressure)?;
        let assemble_seconds = t0.elapsed().as_secs_f64();
        let own = tolerance.and_then(|t| {
            solver
                .settings_mut()
                .map(|s| std::mem::replace(&mut s.relative_tolerance, t))
        });
        let stats = self.finish(solver, true, false, pressure);
        if let (Some(own), Some(s)) = (own, solver.settings_mut()) {
            s.relative_tolerance = own;
        }
        let mut stats = stats?;
        stats.assemble_seconds = assemble_seconds;
        Ok(stats)
    }

    /// Gathers the warm start of the numbered particles from `pressure` (Pa) into `self.x`,
    /// held rows at 0.
    fn load_warm_start(&mut self, pressure: &[f64]) -> Result<(), StepError> {
        self.x.clear();
        resize_with_headroom(&mut self.x, self.map.n_unknowns(), 0.0);
        self.map.gather(pressure, &mut self.x)?;
        for (x, &p) in self.x.iter_mut().zip(self.map.particles()) {
            if !self.candidate[p as usize] {
                *x = 0.0;
            }
        }
        Ok(())
    }

    /// Solves the assembled system from the warm start in `self.x` (with the set-up of the
    /// last solve when `reuse`), scatters it into `pressure` (surface, dummy and held particles
    /// 0). `first`: the solve of [`solve`](Self::solve), whose iterations count in the
    /// bookkeeping that decides on reusing the set-up and whose negative values are clamped
    /// if asked. The statistics' counts of surface and isolated particles and the assembly
    /// seconds are left 0 for the caller.
    fn finish<L>(
        &mut self,
        solver: &mut L,
        reuse: bool,
        first: bool,
        pressure: &mut [f64],
    ) -> Result<PressureStats, StepError>
    where
        L: LinearSolver + ?Sized,
    {
        let map = &self.map;
        let candidate = &self.candidate;
        let matrix = &self.matrix;
        let t1 = Instant::now();
        let stats = if map.n_unknowns() > 0 {
            let stats = if reuse {
                solver.solve_prepared(matrix, &self.rhs, &mut self.x)?
            } else {
                self.reuse.forget();
                solver.solve(matrix, &self.rhs, &mut self.x)?
            };
            if first {
                self.reuse.solved(reuse, stats.iterations);
            }
            stats
        } else {
            crate::linear::SolveStats {
                iterations: 0,
                relative_residual: 0.0,
                seconds: 0.0,
            }
        };
        let solve_seconds = t1.elapsed().as_secs_f64();
        pressure.iter_mut().for_each(|p| *p = 0.0);
        map.scatter(&self.x, pressure)?;
        // Held rows solve to 0 within the tolerance; the Dirichlet value is exact.
        let held = map
            .particles()
            .iter()
            .filter(|&&p| !candidate[p as usize])
            .count();
        for (p, &c) in pressure.iter_mut().zip(candidate) {
            if !c {
                *p = 0.0;
            }
        }
        if first && self.settings.clamp_negative {
            pressure.iter_mut().for_each(|p| *p = p.max(0.0));
        }
        Ok(PressureStats {
            unknowns: map.n_unknowns() - held,
            held,
            iterations: stats.iterations,
            relative_residual: stats.relative_residual,
            solve_seconds,
            preconditioner_reused: reuse && map.n_unknowns() > 0,
            ..PressureStats::default()
        })
    }
}
