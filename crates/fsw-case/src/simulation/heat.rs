//! The heat step of the coupled FSW step: plastic heat sources, convection flags and conduction (tool and workpiece).

use super::{FswSimulation, SimError};
use mps_solvers::heat::HeatStats;

impl<const D: usize> FswSimulation<D> {
    /// Heat step at the current positions: sources, convection flags, conduction into the tool.
    /// Returns the statistics, plastic heat (W), heat into the tool (W), convective loss (W).
    pub(super) fn heat_step(
        &mut self,
        t0: f64,
        dt: f64,
    ) -> Result<(Option<HeatStats>, f64, f64, f64), SimError> {
        let heat_err = |source| SimError::Heat { time: t0, source };
        let Some(heat) = self.heat.as_mut() else {
            return Ok((None, 0.0, 0.0, 0.0));
        };
        let vol = self.l0.powi(D as i32);
        let kind = &self.particles.kind;
        let surface = self.step.surface();
        {
            let th = heat.particles_mut();
            let gen = &self.materials.heat_generation;
            for i in 0..kind.len() {
                th.source[i] = self.share[i]
                    * gen.rate_from_viscosity(self.step.viscous.eta[i], self.epsdot[i]);
                th.convection[i] = if self.bottom[i] {
                    self.physics.backing_h
                } else if surface.get(i).copied().unwrap_or(false) {
                    self.physics.air_h
                } else {
                    0.0
                };
            }
        }
        let plastic: f64 = heat.particles().source.iter().map(|q| q * vol).sum();
        self.extras.add_friction_sources(heat.particles_mut());
        let ctx = self
            .step
            .contexts_at(&self.particles.position)
            .map_err(|source| SimError::Step { time: t0, source })?
            .laplacian;
        // The heat solver tallies the conduction into the tool at T^n (`set_tally`).
        let stats = heat
            .step(&ctx, dt, &mut self.temperature)
            .map_err(heat_err)?;
        let heat_into_tool = stats.tally_inflow;
        let to_air = stats.energy.convection_loss / dt;
        Ok((Some(stats), plastic, heat_into_tool, to_air))
    }
}
