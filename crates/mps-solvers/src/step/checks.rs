//! Stage 9 of the step: the state checks after the step (non-finite values, runaway speeds).

use crate::error::StepError;
use crate::particles::{ParticleKind, Particles};
use mps_kernels::NeighborList;
use nalgebra::SVector;

/// What a runaway report needs besides the particles.
pub(super) struct CheckInput<'a, const D: usize> {
    /// The step number of the report.
    pub step: u64,
    /// The highest fluid speed allowed (m/s), `runaway_courant * l0 / dt`.
    pub limit: f64,
    /// The particle spacing (m).
    pub l0: f64,
    /// The correction `u'` of the step (m/s).
    pub du: &'a [SVector<f64, D>],
    /// The free-surface flags of the step.
    pub surface: &'a [bool],
    /// The neighbour list with the current distances.
    pub list: &'a NeighborList,
}

/// Checks every particle in index order (so the first offending particle is reported): a
/// non-finite velocity, position or pressure is [`StepError::NonFinite`], a fluid speed above
/// `limit` is [`StepError::Runaway`]. Returns the highest fluid speed (m/s).
pub(super) fn check_state<const D: usize>(
    p: &Particles<D>,
    c: &CheckInput<'_, D>,
) -> Result<f64, StepError> {
    let mut max_speed: f64 = 0.0;
    for i in 0..p.len() {
        let quantity = if !p.velocity[i].iter().all(|v| v.is_finite()) {
            Some("velocity")
        } else if !p.position[i].iter().all(|v| v.is_finite()) {
            Some("position")
        } else if !p.pressure[i].is_finite() {
            Some("pressure")
        } else {
            None
        };
        if let Some(quantity) = quantity {
            return Err(StepError::NonFinite {
                step: Some(c.step),
                particle: i,
                quantity,
            });
        }
        if p.kind[i] == ParticleKind::Fluid {
            let speed = p.velocity[i].norm();
            if speed > c.limit {
                let nearest = c
                    .list
                    .neighbor_distances(i)
                    .iter()
                    .copied()
                    .fold(f64::INFINITY, f64::min);
                return Err(StepError::Runaway {
                    step: c.step,
                    particle: i,
                    speed,
                    limit: c.limit,
                    predicted_speed: (p.velocity[i] - c.du[i]).norm(),
                    correction_speed: c.du[i].norm(),
                    nearest_over_l0: nearest / c.l0,
                    free_surface: c.surface.get(i).copied().unwrap_or(false),
                });
            }
            max_speed = max_speed.max(speed);
        }
    }
    Ok(max_speed)
}
