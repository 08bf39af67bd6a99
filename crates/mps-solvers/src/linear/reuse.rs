//! One preconditioner set-up shared by consecutive time steps.
//!
//! The IC(0) factorisation of a step's matrix is about a quarter of the cost of its implicit
//! solve (Model 1, viscous: 22 of 85 ms on one thread), while the matrix changes little from one
//! step to the next. A solve that keeps the factor of an earlier step, and the unknown numbering
//! that factor was made for, still converges to its own tolerance on its own matrix (any
//! symmetric positive definite preconditioner does); it only may need more iterations.

use super::UnknownMap;

/// Whether a solve may keep the set-up of the last one: it has one, the caller allowed it
/// for this solve (a one-shot permission, so that a solver used on its own sets up every time),
/// the unknowns are unchanged, and the last solve on it was not slow (more than
/// [`SLOW_FACTOR`] times the iterations of the solve that set it up, plus 2: the matrix has
/// moved away from the factor's, as in the first steps of an FSW run, where the viscosity
/// falls by orders of magnitude).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct SetupReuse {
    ready: bool,
    allowed: bool,
    slow: bool,
    fresh_iterations: usize,
}

/// A solve on a kept set-up that takes more than `SLOW_FACTOR` times the iterations of the
/// solve that made it (plus 2) ends the set-up's use.
pub(crate) const SLOW_FACTOR: f64 = 1.5;

impl SetupReuse {
    /// Allows (or forbids) the next solve to keep the last set-up.
    pub(crate) fn allow(&mut self, allow: bool) {
        self.allowed = allow;
    }

    /// Whether the next solve keeps the numbering `map` and its preconditioner (see the type's
    /// docs; `map` must number exactly the particles `active` of `n`). Withdraws the
    /// permission.
    pub(crate) fn take(
        &mut self,
        map: &UnknownMap,
        n: usize,
        active: impl Fn(usize) -> bool,
    ) -> bool {
        self.take_if(|| map.numbers_exactly(n, active))
    }

    /// [`take`](Self::take) for a caller that keeps a numbering while some of its particles
    /// are held at known values (held rows of
    /// [`assemble_stencil`](super::assemble_stencil)): every particle `active` of `n` must be
    /// numbered, and the numbering may hold more. Withdraws the permission.
    pub(crate) fn take_covering(
        &mut self,
        map: &UnknownMap,
        n: usize,
        active: impl Fn(usize) -> bool,
    ) -> bool {
        self.take_if(|| map.numbers_all(n, active))
    }

    /// The permission, a set-up, no slow solve on it, and `numbering_fits()`; withdraws the
    /// permission.
    fn take_if(&mut self, numbering_fits: impl FnOnce() -> bool) -> bool {
        let allowed = std::mem::take(&mut self.allowed);
        allowed && self.ready && !self.slow && numbering_fits()
    }

    /// Marks the set-up as missing (before a new one, which may fail).
    pub(crate) fn forget(&mut self) {
        self.ready = false;
    }

    /// Records a completed solve of `iterations` on a new set-up (`reused == false`, which
    /// makes the set-up reusable) or on a kept one.
    pub(crate) fn solved(&mut self, reused: bool, iterations: usize) {
        if reused {
            self.slow = iterations as f64 > SLOW_FACTOR * self.fresh_iterations as f64 + 2.0;
        } else {
            self.ready = true;
            self.slow = false;
            self.fresh_iterations = iterations;
        }
    }
}
