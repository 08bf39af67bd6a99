//! Solver settings and per-solve statistics.

use super::SolverError;

/// Stopping criteria shared by all solvers.
///
/// An iterative solve stops at the first iterate with
/// `||b - A x||_2 <= max(relative_tolerance * ||b||_2, absolute_tolerance)`
/// (the recursively updated residual is used inside the loop and confirmed against the true residual
/// `b - A x` before returning). The direct solver applies the same test after its triangular solves
/// and does iterative refinement until it passes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverSettings {
    /// Relative tolerance on `||r|| / ||b||`. Default `1e-8`.
    pub relative_tolerance: f64,
    /// Absolute floor on `||r||`: the solve also stops once `||r|| <= absolute_tolerance`, so a tiny
    /// right-hand side does not make the iteration chase rounding errors. Default `0`.
    pub absolute_tolerance: f64,
    /// Iteration cap (for the direct solver: cap on refinement steps). Default `10 000`.
    pub max_iterations: usize,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            relative_tolerance: 1e-8,
            absolute_tolerance: 0.0,
            max_iterations: 10_000,
        }
    }
}

impl SolverSettings {
    /// Settings with the given relative tolerance and the other fields at their defaults.
    pub fn with_relative_tolerance(relative_tolerance: f64) -> Self {
        Self {
            relative_tolerance,
            ..Self::default()
        }
    }

    /// Checks that both tolerances are finite and non-negative.
    pub fn validate(&self) -> Result<(), SolverError> {
        if !(self.relative_tolerance.is_finite() && self.relative_tolerance >= 0.0) {
            return Err(SolverError::InvalidSettings {
                reason: "relative_tolerance must be finite and >= 0",
            });
        }
        if !(self.absolute_tolerance.is_finite() && self.absolute_tolerance >= 0.0) {
            return Err(SolverError::InvalidSettings {
                reason: "absolute_tolerance must be finite and >= 0",
            });
        }
        Ok(())
    }

    /// The absolute stopping threshold `max(relative_tolerance * b_norm, absolute_tolerance)`.
    pub fn threshold(&self, b_norm: f64) -> f64 {
        (self.relative_tolerance * b_norm).max(self.absolute_tolerance)
    }
}

/// Statistics of one successful solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveStats {
    /// Iterations performed (0 when the initial guess already satisfied the tolerance or `b = 0`;
    /// for the direct solver, the number of iterative-refinement steps).
    pub iterations: usize,
    /// Final true relative residual `||b - A x||_2 / ||b||_2` (0 when `b = 0`).
    pub relative_residual: f64,
    /// Wall-clock seconds spent in the call (including preconditioner set-up or factorisation when
    /// [`LinearSolver::solve`](super::LinearSolver::solve) did it).
    pub seconds: f64,
}

impl SolveStats {
    /// The statistics of a solve that needed no iteration (`b = 0`), timed from `start`.
    pub(crate) fn trivial(start: std::time::Instant) -> Self {
        Self {
            iterations: 0,
            relative_residual: 0.0,
            seconds: start.elapsed().as_secs_f64(),
        }
    }
}
