//! Saving and restoring the cross-step state of [`SemiImplicitStep`] for checkpoints: the
//! time, the step counter and the Verlet neighbour list (whose row order, fixed at its last
//! build, decides the order of every floating-point sum). Everything else the step keeps
//! between calls (buffers, the PPE system, the surface flags) is rebuilt from the particles at
//! every step, and the warm starts come from the particle pressures and velocities.

use super::SemiImplicitStep;
use crate::error::StepError;
use nalgebra::SVector;

impl<const D: usize, W, V, S, G, L, M> SemiImplicitStep<D, W, V, S, G, L, M> {
    /// Positions at the last neighbour-list build (see
    /// [`VerletNeighbors::reference`](mps_kernels::VerletNeighbors::reference)).
    pub fn neighbor_reference(&self) -> &[SVector<f64, D>] {
        self.neighbors.reference()
    }

    /// Restores a saved state: simulated time `time` (s), completed steps `steps`, and the
    /// neighbour list rebuilt from `reference`, the positions of its last build
    /// ([`neighbor_reference`](Self::neighbor_reference) of the saved step). The particle
    /// arrays are the caller's.
    ///
    /// # Errors
    /// [`StepError::InvalidInput`] for a non-finite or negative time; a kernel error for
    /// non-finite reference positions.
    pub fn restore(
        &mut self,
        time: f64,
        steps: u64,
        reference: &[SVector<f64, D>],
    ) -> Result<(), StepError> {
        if !(time.is_finite() && time >= 0.0) {
            return Err(StepError::InvalidInput {
                what: "restored time",
                index: 0,
                value: time,
                reason: "must be finite and >= 0 s",
            });
        }
        self.neighbors.restore(reference)?;
        self.time = time;
        self.step = steps;
        Ok(())
    }
}
