//! The implicit (theta) heat step: the increment system, assembled, factorised and solved,
//! reused unchanged while nothing it depends on has moved.

use super::rows::HeatRows;
use super::{HeatError, HeatSolver, ThermalParticles};
use crate::linear::{assemble_stencil, KnownValues, UnknownMap};
use mps_kernels::{NeighborList, OperatorContext, WeightFunction};

/// What the implicit matrix of a step depends on, kept to detect a step that can reuse it.
#[derive(Debug, Clone, Default, PartialEq)]
pub(super) struct MatrixKey {
    pub(super) positions: Vec<f64>,
    pub(super) offsets: Vec<usize>,
    pub(super) indices: Vec<u32>,
    pub(super) scalars: [f64; 5],
    pub(super) conductivity: Vec<f64>,
    pub(super) heat_capacity: Vec<f64>,
    pub(super) convection: Vec<f64>,
    pub(super) fixed: Vec<bool>,
}

impl MatrixKey {
    /// Whether the key equals the one of `ctx`, `p` and `(dt, theta, r_e, lambda, n0)`; when it
    /// does not,
    /// it becomes that key (reusing its buffers).
    fn matches_or_update<const D: usize, W: WeightFunction>(
        &mut self,
        ctx: &OperatorContext<'_, D, W>,
        p: &ThermalParticles,
        scalars: [f64; 5],
    ) -> bool {
        let pos = ctx.positions();
        let list = ctx.list();
        let same = self.scalars == scalars
            && self.positions.len() == pos.len() * D
            && self
                .positions
                .chunks_exact(D)
                .zip(pos)
                .all(|(a, x)| a.iter().zip(x.iter()).all(|(u, v)| u == v))
            && self.offsets == list.offsets()
            && self.indices == list.indices()
            && self.conductivity == p.conductivity
            && self.heat_capacity == p.heat_capacity
            && self.convection == p.convection
            && self.fixed == p.fixed;
        if !same {
            self.scalars = scalars;
            self.positions.clear();
            self.positions
                .extend(pos.iter().flat_map(|x| x.iter().copied()));
            self.offsets.clear();
            self.offsets.extend_from_slice(list.offsets());
            self.indices.clear();
            self.indices.extend_from_slice(list.indices());
            self.conductivity.clone_from(&p.conductivity);
            self.heat_capacity.clone_from(&p.heat_capacity);
            self.convection.clone_from(&p.convection);
            self.fixed.clone_from(&p.fixed);
        }
        same
    }
}

impl HeatSolver {
    /// Solves the increment system of the theta scheme into `self.increment` (zero for fixed
    /// particles); returns (iterations, relative residual).
    pub(super) fn implicit_increment<const D: usize, W: WeightFunction>(
        &mut self,
        ctx: &OperatorContext<'_, D, W>,
        dt: f64,
        theta: f64,
    ) -> Result<(usize, f64, bool), HeatError> {
        let p = &self.particles;
        let n = p.len();
        let map = UnknownMap::from_fn(n, |i| !p.fixed[i])?;
        // Nothing the matrix depends on changed: keep it and the solver's set-up.
        let scalars = [dt, theta, ctx.r_e(), ctx.lambda(), ctx.n0()];
        let same = self.key.matches_or_update(ctx, p, scalars);
        let reuse = same && self.matrix.dim() == map.n_unknowns() && self.matrix.dim() > 0;
        if reuse {
            self.rhs.clear();
            self.rhs
                .extend(map.particles().iter().map(|&i| self.rows[i as usize].rate));
            self.x.clear();
            self.x.resize(map.n_unknowns(), 0.0);
            if self.increment.len() == n {
                map.gather(&self.increment, &mut self.x)?;
            }
            let stats = self
                .linear
                .solve_prepared(&self.matrix, &self.rhs, &mut self.x)?;
            self.increment.clear();
            self.increment.resize(n, 0.0);
            map.scatter(&self.x, &mut self.increment)?;
            return Ok((stats.iterations, stats.relative_residual, true));
        }
        let rows = HeatRows {
            ctx,
            p,
            dt,
            theta,
            g_scale: 1.0 / self.l0,
            factor: 2.0 * D as f64 / (ctx.lambda() * ctx.n0()),
        };
        // Pairs with their current distances (filtered here when the context recomputes them).
        let mut filtered = NeighborList::default();
        let list = ctx.pairs_within(&mut filtered);
        self.zeros.clear();
        self.zeros.resize(n, 0.0);
        let known = KnownValues {
            values: &self.zeros,
            components: 1,
        };
        if let Err(e) = assemble_stencil(
            (&map, None),
            (list, ctx.r_e()),
            &rows,
            known,
            &mut self.matrix,
            &mut self.rhs,
        ) {
            // The matrix no longer belongs to the key: the next step assembles again.
            self.key = MatrixKey::default();
            return Err(e.into());
        }
        for (b, &i) in self.rhs.iter_mut().zip(map.particles()) {
            *b = self.rows[i as usize].rate;
        }
        self.x.clear();
        self.x.resize(map.n_unknowns(), 0.0);
        // Warm start from the previous increment where the unknown set is unchanged in size.
        if self.increment.len() == n {
            map.gather(&self.increment, &mut self.x)?;
        }
        let stats = match self.linear.solve(&self.matrix, &self.rhs, &mut self.x) {
            Ok(stats) => stats,
            Err(e) => {
                self.key = MatrixKey::default();
                return Err(e.into());
            }
        };
        self.increment.clear();
        self.increment.resize(n, 0.0);
        map.scatter(&self.x, &mut self.increment)?;
        Ok((stats.iterations, stats.relative_residual, false))
    }
}
