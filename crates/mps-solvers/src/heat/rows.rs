//! The heat rates of a step: each row's conduction rate, its fixed-neighbour terms and its
//! coupling (one pass over the pairs), the implicit stencil, and the explicit stability rate.

use super::{HeatSolver, ThermalParticles};
use crate::linear::StencilRows;
use mps_kernels::{harmonic_mean, OperatorContext, WeightFunction};
use rayon::prelude::*;

/// Per-row results of the rate evaluation.
#[derive(Clone, Copy, Default)]
pub(super) struct RowRate {
    /// `R_i(T^n)`, W/m^3.
    pub(super) rate: f64,
    /// `sum_{j fixed} a_ij (T_j - T_i)`, W/m^3.
    pub(super) fixed: f64,
    /// `sum_{j fixed} a_ij`, W/(m^3 K).
    pub(super) fixed_coeff: f64,
    /// `S_i = sum_j a_ij`, W/(m^3 K).
    pub(super) coupling: f64,
    /// For a tallied row: `sum_{j not tallied} a_ij (T_j - T_i)`, W/m^3 (else 0).
    pub(super) tally_inflow: f64,
}

/// The heat stencil of the implicit schemes for the increment `dT`:
/// `d_i = C_i / dt + theta g_i`, `c_ij = theta a_ij` with `a_ij = (2d/(lambda n0)) k_ij w_ij`.
pub(super) struct HeatRows<'a, const D: usize, W: WeightFunction> {
    pub(super) ctx: &'a OperatorContext<'a, D, W>,
    pub(super) p: &'a ThermalParticles,
    pub(super) dt: f64,
    pub(super) theta: f64,
    pub(super) g_scale: f64,
    pub(super) factor: f64,
}

impl<const D: usize, W: WeightFunction> StencilRows for HeatRows<'_, D, W> {
    #[inline]
    fn diagonal(&self, i: usize) -> f64 {
        self.p.heat_capacity[i] / self.dt + self.theta * self.p.convection[i] * self.g_scale
    }
    #[inline]
    fn participates(&self, _j: usize) -> bool {
        true
    }
    #[inline]
    fn coefficient(&self, i: usize, j: usize, r: f64) -> f64 {
        let k = &self.p.conductivity;
        self.theta * self.factor * harmonic_mean(k[i], k[j]) * self.ctx.pair_weight(r)
    }
}

impl HeatSolver {
    /// `R_i(T)`, the fixed-neighbour terms, `S_i` and the tally of every row into
    /// `self.rows` (zero for fixed rows), in one pass over the pairs with the harmonic-mean
    /// conductivity `a_ij = (2d/(lambda n0)) k_ij w_ij`.
    pub(super) fn fill_rows<const D: usize, W: WeightFunction>(
        &mut self,
        ctx: &OperatorContext<'_, D, W>,
        t: &[f64],
    ) {
        let p = &self.particles;
        let g_scale = 1.0 / self.l0;
        let factor = 2.0 * D as f64 / (ctx.lambda() * ctx.n0());
        let tally = &self.tally;
        self.rows.clear();
        self.rows.resize(t.len(), RowRate::default());
        self.rows
            .par_iter_mut()
            .with_min_len(256)
            .enumerate()
            .for_each(|(i, out)| {
                if p.fixed[i] {
                    return;
                }
                let (ti, ki) = (t[i], p.conductivity[i]);
                let tallied = tally.get(i).copied().unwrap_or(false);
                let mut r = RowRate::default();
                let mut cond = 0.0;
                for pair in ctx.pairs(i) {
                    if pair.w <= 0.0 {
                        continue;
                    }
                    let j = pair.j;
                    let a = factor * harmonic_mean(ki, p.conductivity[j]) * pair.w;
                    let flux = a * (t[j] - ti);
                    cond += flux;
                    r.coupling += a;
                    if p.fixed[j] {
                        r.fixed += flux;
                        r.fixed_coeff += a;
                    }
                    if tallied && !tally[j] {
                        r.tally_inflow += flux;
                    }
                }
                r.rate =
                    cond + p.source[i] - p.convection[i] * g_scale * (ti - p.ambient_temperature);
                *out = r;
            });
    }

    /// `max_i (S_i + g_i) / C_i` over unknown particles (1/s) of the rows in `self.rows`.
    pub(super) fn max_rate(&self) -> f64 {
        let p = &self.particles;
        let g_scale = 1.0 / self.l0;
        self.rows
            .par_iter()
            .enumerate()
            .map(|(i, r)| {
                if p.fixed[i] {
                    0.0
                } else {
                    (r.coupling + p.convection[i] * g_scale) / p.heat_capacity[i]
                }
            })
            .reduce(|| 0.0, f64::max)
    }

    /// [`max_rate`](Self::max_rate) of a configuration, without touching the solver's state
    /// (the temperature does not enter the coupling).
    pub(super) fn max_rate_of<const D: usize, W: WeightFunction>(
        &self,
        ctx: &OperatorContext<'_, D, W>,
    ) -> f64 {
        let p = &self.particles;
        let g_scale = 1.0 / self.l0;
        let factor = 2.0 * D as f64 / (ctx.lambda() * ctx.n0());
        (0..ctx.len())
            .into_par_iter()
            .map(|i| {
                if p.fixed[i] {
                    return 0.0;
                }
                let ki = p.conductivity[i];
                let s: f64 = ctx
                    .pairs(i)
                    .filter(|q| q.w > 0.0)
                    .map(|q| factor * harmonic_mean(ki, p.conductivity[q.j]) * q.w)
                    .sum();
                (s + p.convection[i] * g_scale) / p.heat_capacity[i]
            })
            .reduce(|| 0.0, f64::max)
    }
}
