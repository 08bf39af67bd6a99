//! The pair forces of an implicit viscous prediction at its solution `u*`: the energy audit
//! (pair dissipation, walls' power), its per-particle dissipation density and the forces of
//! recorded wall particles.

use super::check_viscosity;
use super::images::{is_active, resolve};
use super::implicit::ViscousRows;
use super::{PeriodicImages, ViscousForm};
use crate::error::StepError;
use crate::linear::StencilRows;
use mps_kernels::pieces::resize_with_headroom;
use mps_kernels::{OperatorContext, WeightFunction};
use nalgebra::SVector;
use rayon::prelude::*;

/// The pair forces of a prediction: its coefficients and positions, and its solution `u*`.
pub(super) struct PredictionPairs<'a, const D: usize, W: WeightFunction> {
    pub(super) images: Option<&'a PeriodicImages>,
    pub(super) form: ViscousForm,
    pub(super) theta: f64,
    pub(super) ctx: &'a OperatorContext<'a, D, W>,
    pub(super) list: &'a mps_kernels::NeighborList,
    pub(super) rows: &'a ViscousRows<'a, D, W>,
    pub(super) fixed: &'a [bool],
    pub(super) u: &'a [SVector<f64, D>],
}

impl<const D: usize, W: WeightFunction> PredictionPairs<'_, D, W> {
    /// The neighbours `(j, r)` of `i` inside `r_e`.
    fn pairs(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r_e = self.ctx.r_e();
        self.list
            .neighbors(i)
            .iter()
            .zip(self.list.neighbor_distances(i))
            .filter(move |(_, &r)| r < r_e)
            .map(|(&j, &r)| (j as usize, r))
    }

    /// The force density (N/m^3) on `i` from `j` at distance `r` whose velocity is that of
    /// `src` (`j` itself or the source of a periodic image): `c_ij proj(u_src - u_i)`, the
    /// coefficients carrying theta divided out.
    fn force_on(&self, i: usize, j: usize, src: usize, r: f64) -> SVector<f64, D> {
        let x = self.ctx.positions();
        let c = self.rows.coefficient(i, j, r) / self.theta;
        self.form
            .pair_projection(&(x[j] - x[i]), r, &(self.u[src] - self.u[i]))
            * c
    }

    /// The pair dissipation and the walls' power of the pair forces at `u*` (W per m^D of
    /// particle volume, see [`ViscousStats::pair_dissipation`]) over the unknown `particles`;
    /// per unknown in parallel into `energy`, summed in particle order.
    pub(super) fn energy(&self, energy: &mut Vec<[f64; 2]>, particles: &[u32]) -> (f64, f64) {
        let (images, fixed, u) = (self.images, self.fixed, self.u);
        energy.resize(particles.len(), [0.0; 2]);
        energy
            .par_iter_mut()
            .zip(particles.par_iter())
            .for_each(|(e, &p)| {
                let i = p as usize;
                let (mut phi, mut wall) = (0.0, 0.0);
                for (j, r) in self.pairs(i) {
                    let src = resolve(images, fixed, j);
                    let f = self.force_on(i, j, src, r);
                    let du = u[src] - u[i];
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

    /// The dissipation density of the pair forces at `u*` per particle (W/m^3, one per particle
    /// into `out`): a pair of free particles splits its `c_ij proj_ij(u*_j - u*_i) .
    /// (u*_j - u*_i)` equally, a pair with a prescribed (wall, tool) particle gives all of it to
    /// the free one; prescribed particles and periodic images hold none. The field sums to
    /// [`ViscousStats::pair_dissipation`]. One task per particle over its own row, so the
    /// result does not depend on the thread count.
    pub(super) fn dissipation_density(&self, out: &mut Vec<f64>) {
        let n = self.ctx.len();
        let (images, fixed, u) = (self.images, self.fixed, self.u);
        out.clear();
        resize_with_headroom(out, n, 0.0);
        out.par_iter_mut().enumerate().for_each(|(i, q)| {
            if !is_active(images, fixed, i) {
                *q = 0.0;
                return;
            }
            *q = self.pairs(i).fold(0.0, |acc, (j, r)| {
                let src = resolve(images, fixed, j);
                let share = if is_active(images, fixed, src) {
                    0.5
                } else {
                    1.0
                };
                acc + share * self.force_on(i, j, src, r).dot(&(u[src] - u[i]))
            });
        });
    }

    /// The force densities (N/m^3, `D` per particle into `out`) that each fixed particle `j`
    /// with `tally[j]` exerted on its free neighbours: one task per particle over its own row
    /// (no scatter, so the result does not depend on the thread count).
    pub(super) fn wall_forces(&self, out: &mut Vec<f64>, tally: &[bool]) -> Result<(), StepError> {
        let n = self.ctx.len();
        crate::error::check_len("wall-force tally", n, tally.len())?;
        let (images, fixed) = (self.images, self.fixed);
        out.clear();
        resize_with_headroom(out, n * D, 0.0);
        out.par_chunks_mut(D).enumerate().for_each(|(j, f)| {
            if !(tally[j] && fixed[j]) {
                return;
            }
            let sum = self
                .pairs(j)
                .filter(|&(i, _)| is_active(images, fixed, i))
                .fold(SVector::<f64, D>::zeros(), |acc, (i, r)| {
                    acc + self.force_on(i, j, j, r)
                });
            f.copy_from_slice(sum.as_slice());
        });
        Ok(())
    }
}

/// The viscous dissipation density (W/m^3, one per particle into `out`) of the velocity field
/// `u` under the viscosity `eta` (Pa s) by the pair terms of the viscous `form` on `ctx`:
///
/// ```text
/// q_i = sum_j s_ij c_ij proj_ij(u_j - u_i) . (u_j - u_i),   c_ij = k (2d / (lambda n0)) eta_ij w_ij
/// ```
///
/// over the pairs inside `r_e` of each particle that is not `fixed`, with `s_ij = 1/2` for a
/// free `j` (a pair's dissipation shared by its two particles) and 1 for a fixed one (a wall or
/// tool particle does no plastic work, so the contact pair's dissipation is the free
/// particle's); 0 on fixed particles. `eta_ij` is the harmonic mean, `k` and `proj` those of
/// the form ([`ViscousForm::coefficient_factor`], [`ViscousForm::pair_projection`]). For the
/// `u*` and viscosity of an implicit prediction, `sum_i q_i` is that prediction's
/// [`ViscousStats::pair_dissipation`](super::ViscousStats::pair_dissipation): the discrete
/// counterpart of `2 eta eps:eps`, the energy the momentum equation's viscous forces
/// dissipate. With the MPS Laplacian the pair terms `|u_j - u_i|^2` also count a rigid
/// rotation (`omega^2 |r_ij|^2`; the sum over a domain is right, the distribution is not);
/// the central-force form sees only the stretching of each pair. One task per particle over
/// its own row (deterministic for any thread count). A context without stored pair distances
/// is filtered into a temporary list.
///
/// # Errors
/// [`StepError::LengthMismatch`] for `eta`, `fixed` or `u` not of the context's length;
/// [`StepError::InvalidInput`] for a viscosity that is not finite and `>= 0`.
pub fn pair_dissipation_density<const D: usize, W: WeightFunction>(
    ctx: &OperatorContext<'_, D, W>,
    form: ViscousForm,
    eta: &[f64],
    fixed: &[bool],
    u: &[SVector<f64, D>],
    out: &mut Vec<f64>,
) -> Result<(), StepError> {
    let n = ctx.len();
    crate::error::check_len("fixed flags", n, fixed.len())?;
    crate::error::check_len("velocity", n, u.len())?;
    check_viscosity(n, eta)?;
    let mut filtered = mps_kernels::NeighborList::default();
    let list = ctx.pairs_within(&mut filtered);
    // Only the pair coefficients are read: no density, unit step, theta 1.
    let rows = ViscousRows::new(ctx, eta, &[], 1.0, 1.0, form);
    PredictionPairs {
        images: None,
        form,
        theta: 1.0,
        ctx,
        list,
        rows: &rows,
        fixed,
        u,
    }
    .dissipation_density(out);
    Ok(())
}
