//! The heat step of the coupled FSW step: plastic heat sources, convection flags and conduction (tool and workpiece).

use super::{FswSimulation, PlasticHeatSource, SimError};
use mps_kernels::{OperatorContext, WeightFunction};
use mps_solvers::heat::HeatStats;
use mps_solvers::{ParticleKind, StepError, ViscousForm};
use nalgebra::SVector;

/// The buffers of [`PlasticHeatSource::Normalised`], kept between steps.
#[derive(Debug, Default)]
pub(super) struct PairHeat<const D: usize> {
    /// The prescribed particles of the viscous solve.
    fixed: Vec<bool>,
    /// The step's prediction `u*` (m/s).
    u_star: Vec<SVector<f64, D>>,
    /// Its pair dissipation density (W/m^3).
    density: Vec<f64>,
}

impl<const D: usize> PairHeat<D> {
    /// `sum_i q_i` (W/m^3 summed over the particles, in particle order): the pair dissipation
    /// density ([`mps_solvers::pair_dissipation_density`]) of the prediction `u*`
    /// (`prediction`, `D` values per particle) under the viscosity `eta` on `ctx`. `u*`, not
    /// the corrected `u^{k+1}`, whose pressure correction adds particle-scale roughness (26 %
    /// more than `omega M` in the plan view).
    fn total<W: WeightFunction>(
        &mut self,
        ctx: &OperatorContext<'_, D, W>,
        form: ViscousForm,
        eta: &[f64],
        kind: &[ParticleKind],
        prediction: &[f64],
    ) -> Result<f64, StepError> {
        self.fixed.clear();
        self.fixed.extend(kind.iter().map(|k| k.is_fixed()));
        self.u_star.clear();
        self.u_star.extend(
            prediction
                .chunks_exact(D)
                .map(SVector::<f64, D>::from_column_slice),
        );
        mps_solvers::pair_dissipation_density(
            ctx,
            form,
            eta,
            &self.fixed,
            &self.u_star,
            &mut self.density,
        )?;
        Ok(self.density.iter().sum())
    }
}

impl<const D: usize> FswSimulation<D> {
    /// Heat step at the current positions: sources ([`PlasticHeatSource`]), convection flags,
    /// conduction into the tool. Returns the statistics, plastic heat (W), heat into the tool
    /// (W), convective loss (W).
    pub(super) fn heat_step(
        &mut self,
        t0: f64,
        dt: f64,
    ) -> Result<(Option<HeatStats>, f64, f64, f64), SimError> {
        let heat_err = |source| SimError::Heat { time: t0, source };
        let Some(heat) = self.heat.as_mut() else {
            return Ok((None, 0.0, 0.0, 0.0));
        };
        let step_err = |source| SimError::Step { time: t0, source };
        let ctx = self
            .step
            .contexts_at(&self.particles.position)
            .map_err(step_err)?
            .laplacian;
        let vol = self.l0.powi(D as i32);
        let kind = &self.particles.kind;
        let n = kind.len();
        let surface = self.step.surface();
        {
            let th = heat.particles_mut();
            let gen = &self.materials.heat_generation;
            let eta = &self.step.viscous.eta;
            let rows = th.source[..n].iter_mut().zip(&mut th.convection[..n]);
            for (i, (q, h)) in rows.enumerate() {
                *q = self.share[i] * gen.rate_from_viscosity(eta[i], self.epsdot[i]);
                *h = if self.bottom[i] {
                    self.physics.backing_h
                } else if surface.get(i).copied().unwrap_or(false) {
                    self.physics.air_h
                } else {
                    0.0
                };
            }
            if self.physics.plastic_heat_source == PlasticHeatSource::Normalised {
                let pairs = self
                    .pair_heat
                    .total(
                        &ctx,
                        self.physics.viscous_form,
                        eta,
                        kind,
                        self.step.viscous.last_prediction(),
                    )
                    .map_err(step_err)?;
                let paper: f64 = th.source[..n].iter().sum();
                if paper > 0.0 {
                    let scale = gen.beta() * pairs / paper;
                    th.source[..n].iter_mut().for_each(|q| *q *= scale);
                }
            }
        }
        let plastic: f64 = heat.particles().source.iter().map(|q| q * vol).sum();
        self.extras.add_friction_sources(heat.particles_mut());
        // The heat solver tallies the conduction into the tool at T^n (`set_tally`).
        let stats = heat
            .step(&ctx, dt, &mut self.temperature)
            .map_err(heat_err)?;
        let heat_into_tool = stats.tally_inflow;
        let to_air = stats.energy.convection_loss / dt;
        Ok((Some(stats), plastic, heat_into_tool, to_air))
    }
}
