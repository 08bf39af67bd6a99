//! The strain-rate stage of the FSW step: the corrected velocity gradient, the equivalent
//! strain rate `epsdot = sqrt(2/3 D:D)` and the viscosity from them (the paper, eqs. 9-11), and
//! the dissipation of the viscous prediction `u*` the series reports beside that of `u^{k+1}`.

use super::{FswSimulation, Step};
use mps_kernels::{equivalent_strain_rates, velocity_gradient_where, CorrectedGradient};
use mps_solvers::{ParticleKind, Particles, StepError};
use nalgebra::{SMatrix, SVector};
use rayon::prelude::*;

impl<const D: usize> FswSimulation<D> {
    /// Velocity gradient, equivalent strain rate and viscosity at the current state (one task
    /// per particle). The gradient is computed on the workpiece and on the fixed particles with
    /// a workpiece neighbour; the viscosity of the others is read by no pair of the viscous
    /// solve and their dissipation share is zero, so their gradient is left zero.
    pub(super) fn update_viscosity(&mut self) -> Result<(), StepError> {
        velocity_gradient_of(
            &self.step,
            &self.particles,
            &self.particles.velocity,
            &mut self.grad,
        )?;
        equivalent_strain_rates(&self.grad, &mut self.epsdot)?;
        let model = &self.materials.viscosity;
        let (eps, temp) = (&self.epsdot, &self.temperature);
        let eta = &mut self.step.viscous.eta;
        eta.par_iter_mut()
            .enumerate()
            .for_each(|(i, e)| *e = model.eta(eps[i], temp[i]));
        if let Some(i) = eta.iter().position(|e| !(e.is_finite() && *e > 0.0)) {
            return Err(StepError::NonFinite {
                step: Some(self.step.steps()),
                particle: i,
                quantity: "viscosity",
            });
        }
        Ok(())
    }

    /// The continuum dissipation `sum_i s_i 3 eta_i epsdot_i(u*)^2 V` (W) of the viscous
    /// prediction `u*` of the last step, evaluated like
    /// [`FswStepReport::dissipation`] (the same shares, viscosity and positions) but with the
    /// strain rate of `u*` instead of that of `u^{k+1} = u* + du`: the field the step's
    /// viscous forces act on, without the pressure correction's particle-scale roughness.
    /// `None` before the first implicit prediction. Costs one velocity-gradient pass, so the
    /// step computes it only with the energy audit on ([`set_energy_audit`](Self::set_energy_audit)).
    pub(super) fn prediction_dissipation(&mut self) -> Result<Option<f64>, StepError> {
        let flat = self.step.viscous.last_prediction();
        let n = self.particles.len();
        if flat.len() != n * D {
            return Ok(None);
        }
        let vol = self.particle_volume();
        let scratch = &mut self.prediction;
        scratch.velocity.clear();
        scratch.velocity.extend(
            flat.chunks_exact(D)
                .map(SVector::<f64, D>::from_column_slice),
        );
        scratch.grad.resize(n, SMatrix::zeros());
        scratch.epsdot.resize(n, 0.0);
        velocity_gradient_of(
            &self.step,
            &self.particles,
            &scratch.velocity,
            &mut scratch.grad,
        )?;
        equivalent_strain_rates(&scratch.grad, &mut scratch.epsdot)?;
        let eta = &self.step.viscous.eta;
        Ok(Some(
            (0..n)
                .map(|i| cell_dissipation(self.share[i], eta[i], scratch.epsdot[i], vol))
                .sum(),
        ))
    }
}

/// The buffers of [`FswSimulation::prediction_dissipation`], kept between output steps.
#[derive(Debug, Clone, Default)]
pub(super) struct PredictionScratch<const D: usize> {
    velocity: Vec<SVector<f64, D>>,
    grad: Vec<SMatrix<f64, D, D>>,
    epsdot: Vec<f64>,
}

/// The corrected velocity gradient of `u` (1/s) at the particles' current positions, on the
/// workpiece and on the fixed particles with a workpiece neighbour (zero elsewhere: no pair of
/// the viscous solve reads the viscosity there, and their dissipation share is zero), on the
/// step's neighbour list, which must already be the one of those positions
/// ([`StepError::InvalidInput`] otherwise, from `contexts_at`).
fn velocity_gradient_of<const D: usize>(
    step: &Step<D>,
    particles: &Particles<D>,
    u: &[SVector<f64, D>],
    out: &mut [SMatrix<f64, D, D>],
) -> Result<(), StepError> {
    let ctx = step.contexts_at(&particles.position)?.gradient;
    let kind = &particles.kind;
    let list = ctx.list();
    let fluid = |i: usize| kind[i] == ParticleKind::Fluid;
    let needed = |i: usize| fluid(i) || list.neighbors(i).iter().any(|&j| fluid(j as usize));
    velocity_gradient_where(&ctx, &CorrectedGradient, u, needed, out)?;
    Ok(())
}

/// The dissipation `s 3 eta epsdot^2 V` (W) of one particle's cell: share `s` (1 on the
/// workpiece, 1/2 on the first wall layer), dynamic viscosity `eta` (Pa s), equivalent strain
/// rate `epsdot` (1/s), cell volume `vol` (m^D). One expression for the step's dissipation and
/// that of the prediction, so both round alike.
pub(super) fn cell_dissipation(s: f64, eta: f64, epsdot: f64, vol: f64) -> f64 {
    s * 3.0 * eta * epsdot * epsdot * vol
}
