//! Stage 7 of the step: the pressure correction `u'_i = -(dt / rho) <grad P>_i` on fluid particles
//! and its application, `u^{k+1} = u* + u'`, `r^{k+1} = r* + dt u'` (or, in a split
//! projection, `r^{k+1} = r* + dt u'_r` with the positions' own pressure).

use crate::particles::{ParticleKind, Particles};
use mps_kernels::{GradientScheme, OperatorContext, WeightFunction};
use nalgebra::SVector;
use rayon::prelude::*;

/// Rows per parallel task of the pressure correction.
const CORRECTION_ROWS: usize = 512;

/// The buffers of the correction, kept between steps.
#[derive(Debug, Default)]
pub(super) struct CorrectionWork<const D: usize> {
    /// The pressures the gradient sees: `+inf` on dummy particles (which the gradient skips).
    p_grad: Vec<f64>,
    /// The same for a split projection's positions' pressure.
    p_grad_r: Vec<f64>,
    /// The correction `u'` (m/s) of every particle, zero off the fluid.
    pub(super) du: Vec<SVector<f64, D>>,
    /// The positions' correction (as a velocity, m/s) of a split projection (stale otherwise).
    position_du: Vec<SVector<f64, D>>,
    /// Pressure-gradient stencil buffers, one per chunk of [`CORRECTION_ROWS`] rows.
    row_scratch: Vec<Vec<SVector<f64, D>>>,
    /// Kinetic-energy change of the correction per unit mass, per particle (m^2/s^2).
    ke_change: Vec<f64>,
    /// Per chunk of rows: the pressure pair forces `(j, f_ij)` (N/m^3) on its fluid particles
    /// from recorded fixed particles `j`, in row and list order.
    contributions: Vec<Vec<(u32, SVector<f64, D>)>>,
    /// The pressure pair forces (N/m^3) each recorded fixed particle exerted on the fluid.
    pub(super) wall_force: Vec<SVector<f64, D>>,
}

impl<const D: usize> CorrectionWork<D> {
    /// Computes `u'_i = factor <grad P>_i` (with `factor = -dt / rho`) into [`Self::du`] for the
    /// fluid particles of `p`, by the gradient `scheme` on `ctx` (dummy particles excluded from
    /// the stencil); other particles get zero. Row-parallel, each row summed in list order.
    /// With `position_pressure` (a split projection's `P^r`, Pa, one per particle), also the
    /// positions' correction `factor <grad P^r>_i` in the same pass, for
    /// [`apply`](Self::apply) with `split`.
    ///
    /// With a non-empty `tally`, also records into [`Self::wall_force`] the pair forces
    /// `-g_ij (P_j - P^_i)` (N/m^3) that each fixed particle `j` with `tally[j]` exerts on its
    /// fluid neighbours `i`, summed per `j` in row order (deterministic).
    pub(super) fn compute<W: WeightFunction, G: GradientScheme<D>>(
        &mut self,
        ctx: &OperatorContext<'_, D, W>,
        scheme: &G,
        p: &Particles<D>,
        factor: f64,
        tally: &[bool],
        position_pressure: Option<&[f64]>,
    ) {
        let n = p.len();
        let seen = |pr: &[f64], out: &mut Vec<f64>| {
            out.clear();
            out.extend(pr.iter().zip(&p.kind).map(|(&pr, &k)| {
                if k == ParticleKind::Dummy {
                    f64::INFINITY
                } else {
                    pr
                }
            }));
        };
        seen(&p.pressure, &mut self.p_grad);
        let split = position_pressure.is_some();
        if let Some(pr) = position_pressure {
            seen(pr, &mut self.p_grad_r);
        }
        // Written only with a split (kept at n rows so that the chunks pair up).
        self.position_du.resize(n, SVector::zeros());
        self.du.resize(n, SVector::zeros());
        let (pg, pgr) = (&self.p_grad, &self.p_grad_r);
        let kind = &p.kind;
        let list = ctx.list();
        let chunks = n.div_ceil(CORRECTION_ROWS);
        self.row_scratch.resize_with(chunks, Vec::new);
        self.contributions.resize_with(chunks, Vec::new);
        let record = !tally.is_empty();
        let recorded = |j: usize| record && tally.get(j).copied().unwrap_or(false);
        self.du
            .par_chunks_mut(CORRECTION_ROWS)
            .zip(self.position_du.par_chunks_mut(CORRECTION_ROWS))
            .zip(self.row_scratch.par_iter_mut())
            .zip(self.contributions.par_iter_mut())
            .enumerate()
            .for_each(|(t, (((chunk, dr_chunk), g), walls))| {
                walls.clear();
                for (k, (i, du)) in (t * CORRECTION_ROWS..).zip(chunk.iter_mut()).enumerate() {
                    if kind[i] != ParticleKind::Fluid {
                        *du = SVector::zeros();
                        if split {
                            dr_chunk[k] = SVector::zeros();
                        }
                        continue;
                    }
                    scheme.row_weights(ctx, i, g);
                    let hat = scheme.reference_value(ctx, i, pg);
                    let pairs = list
                        .neighbors(i)
                        .iter()
                        .zip(g.iter())
                        .filter(|(&j, _)| kind[j as usize] != ParticleKind::Dummy);
                    let grad = pairs
                        .clone()
                        .fold(SVector::<f64, D>::zeros(), |acc, (&j, gk)| {
                            let term = gk * (pg[j as usize] - hat);
                            if recorded(j as usize) && kind[j as usize] == ParticleKind::Wall {
                                walls.push((j, -term));
                            }
                            acc + term
                        });
                    *du = grad * factor;
                    if split {
                        let hat_r = scheme.reference_value(ctx, i, pgr);
                        let grad_r = pairs.fold(SVector::<f64, D>::zeros(), |acc, (&j, gk)| {
                            acc + gk * (pgr[j as usize] - hat_r)
                        });
                        dr_chunk[k] = grad_r * factor;
                    }
                }
            });
        self.wall_force.clear();
        if record {
            self.wall_force.resize(n, SVector::zeros());
            for &(j, f) in self.contributions.iter().flatten() {
                self.wall_force[j as usize] += f;
            }
        }
    }

    /// Applies the correction: `u += u'`, `x += dt u'` (with `split`, `x += dt u'_r`, the
    /// positions' correction of the last [`compute`](Self::compute)); returns the
    /// kinetic energy it adds per unit mass and time step, `sum_i (u*_i . u'_i + |u'_i|^2 / 2)`
    /// (m^2/s^2), summed in a fixed order.
    pub(super) fn apply(&mut self, p: &mut Particles<D>, dt: f64, split: bool) -> f64 {
        self.ke_change.resize(p.len(), 0.0);
        let moves = if split { &self.position_du } else { &self.du };
        p.velocity
            .par_iter_mut()
            .zip(p.position.par_iter_mut())
            .zip(self.du.par_iter().zip(moves.par_iter()))
            .zip(self.ke_change.par_iter_mut())
            .for_each(|(((u, x), (du, dr)), e)| {
                *e = u.dot(du) + 0.5 * du.norm_squared();
                *u += du;
                *x += dr * dt;
            });
        crate::linear::dot::sum(&self.ke_change)
    }
}
