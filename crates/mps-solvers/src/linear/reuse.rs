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
/// and the unknowns are unchanged.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct SetupReuse {
    ready: bool,
    allowed: bool,
}

impl SetupReuse {
    /// Allows (or forbids) the next solve to keep the last set-up.
    pub(crate) fn allow(&mut self, allow: bool) {
        self.allowed = allow;
    }

    /// Whether the next solve keeps the numbering `map` and its preconditioner: allowed, set up
    /// before, and `map` numbers exactly the particles `active` of `n`. Withdraws the permission.
    pub(crate) fn take(
        &mut self,
        map: &UnknownMap,
        n: usize,
        active: impl Fn(usize) -> bool,
    ) -> bool {
        let allowed = std::mem::take(&mut self.allowed);
        allowed && self.ready && map.numbers_exactly(n, active)
    }

    /// Marks the set-up as missing (before a new one, which may fail).
    pub(crate) fn forget(&mut self) {
        self.ready = false;
    }

    /// Marks a completed solve's set-up as reusable.
    pub(crate) fn done(&mut self) {
        self.ready = true;
    }
}
