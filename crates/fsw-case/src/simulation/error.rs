//! What can fail inside the coupled FSW step (set-up, the MPS step, the heat step, a blow-up).

use crate::error::FswError;
use mps_solvers::heat::HeatError;
use mps_solvers::StepError;

/// Failures of the coupled simulation, each naming the simulated time where it happened.
/// Failures of a whole run (scene files, outputs, checkpoints, run directories) are
/// [`RunError`](crate::RunError)s, which wrap this one.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The set-up is invalid.
    #[error("invalid FSW set-up: {0}")]
    Setup(#[from] FswError),
    /// The MPS step (viscous, pressure, correction, checks) failed.
    #[error("MPS step failed at t = {time:.6} s: {source}")]
    Step {
        /// Simulated time at the start of the failed step (s).
        time: f64,
        /// What failed.
        source: StepError,
    },
    /// The heat step failed.
    #[error("heat step failed at t = {time:.6} s: {source}")]
    Heat {
        /// Simulated time at the start of the failed step (s).
        time: f64,
        /// What failed.
        source: HeatError,
    },
    /// A field became non-finite (the run blew up); the state before the step is kept.
    #[error("the run blew up in step {step} (t = {time:.6} s): non-finite {field} at particle {particle}")]
    BlowUp {
        /// The step that produced it (1-based).
        step: u64,
        /// Simulated time at the start of that step (s).
        time: f64,
        /// The field (position, velocity, pressure, temperature, viscosity).
        field: &'static str,
        /// The first particle holding a non-finite value.
        particle: usize,
    },
}
