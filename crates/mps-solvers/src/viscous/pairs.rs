//! The pair forces of an implicit viscous prediction at its solution `u*`: the energy audit
//! (pair dissipation, walls' power) and the forces of recorded wall particles.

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
