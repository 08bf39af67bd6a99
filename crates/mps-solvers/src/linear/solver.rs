//! The [`LinearSolver`] trait and the input checks shared by its implementations.

use super::{LinearOperator, SolveStats, SolverError, SolverSettings};
use mps_kernels::pieces::resize_with_headroom;
use std::time::Instant;

/// A solver for `A x = b` with a square operator `A`.
///
/// `x` is both the initial guess (warm start; iterative solvers start from it, the direct solver
/// ignores it) and the output. Work is split into [`prepare`](Self::prepare) (preconditioner
/// set-up or numeric factorisation for the current values of `A`) and
/// [`solve_prepared`](Self::solve_prepared) (the iteration or the triangular solves), so several
/// right-hand sides with the same matrix (e.g. the three velocity components of an implicit
/// viscous step) pay the set-up once; [`solve`](Self::solve) does both.
///
/// Conventions shared by all implementations:
/// - `b = 0` returns `x = 0` at once with 0 iterations;
/// - convergence means `||b - A x||_2 <= max(rtol ||b||_2, atol)` ([`SolverSettings`]);
/// - running out of iterations is [`SolverError::NotConverged`] (with the statistics), a
///   breakdown is [`SolverError::Breakdown`], a length mismatch
///   [`SolverError::DimensionMismatch`]; `x` then holds the last (finite) iterate;
/// - workspaces are allocated on the first solve and reused while the dimension is unchanged.
pub trait LinearSolver {
    /// Short name for reports ("pcg-jacobi", "direct-cholesky", ...).
    fn name(&self) -> &'static str;

    /// Sets the solver up for the current values of `op` (preconditioner, factorisation).
    fn prepare(&mut self, op: &dyn LinearOperator) -> Result<(), SolverError>;

    /// Solves `op x = b` with the set-up of the last [`prepare`](Self::prepare) (which is run first
    /// if the solver was never prepared or was prepared for another dimension). If the values of
    /// `op` changed since, an iterative solver still converges (to the new system, with a stale
    /// preconditioner) and the direct solver's residual check reports the mismatch as
    /// [`SolverError::NotConverged`].
    fn solve_prepared(
        &mut self,
        op: &dyn LinearOperator,
        b: &[f64],
        x: &mut [f64],
    ) -> Result<SolveStats, SolverError>;

    /// Solves `A X = B` for `k` right-hand sides stored interleaved (`b[i * k + c]` is row `i`
    /// of right-hand side `c`; `x` likewise, holding the warm starts), with the matrix of the last
    /// [`prepare`](Self::prepare); `stats[c]` receives the statistics of component `c`
    /// (`stats.len() >= k`). Each component meets the tolerance on its own. The default solves
    /// the components one after the other; [`Pcg`](super::Pcg) reads the matrix and applies the
    /// preconditioner once per iteration for all of them.
    fn solve_prepared_multi(
        &mut self,
        op: &dyn LinearOperator,
        b: &[f64],
        x: &mut [f64],
        k: usize,
        stats: &mut [SolveStats],
    ) -> Result<(), SolverError> {
        check_multi_dims(op, b, x, k, stats.len())?;
        let n = op.dim();
        let (mut bc, mut xc) = (vec![0.0; n], vec![0.0; n]);
        for c in 0..k {
            for (i, (bv, xv)) in bc.iter_mut().zip(xc.iter_mut()).enumerate() {
                *bv = b[i * k + c];
                *xv = x[i * k + c];
            }
            stats[c] = self.solve_prepared(op, &bc, &mut xc)?;
            for (i, xv) in xc.iter().enumerate() {
                x[i * k + c] = *xv;
            }
        }
        Ok(())
    }

    /// The solver's convergence settings, for a caller that solves one system of several to
    /// another tolerance (the density part of a split projection); `None` for a solver without
    /// settings. Default `None`.
    fn settings_mut(&mut self) -> Option<&mut SolverSettings> {
        None
    }

    /// [`prepare`](Self::prepare) then [`solve_prepared`](Self::solve_prepared); the reported
    /// seconds include the set-up.
    fn solve(
        &mut self,
        op: &dyn LinearOperator,
        b: &[f64],
        x: &mut [f64],
    ) -> Result<SolveStats, SolverError> {
        let start = Instant::now();
        check_dims(op, b, x)?;
        self.prepare(op)?;
        match self.solve_prepared(op, b, x) {
            Ok(mut stats) => {
                stats.seconds = start.elapsed().as_secs_f64();
                Ok(stats)
            }
            Err(SolverError::NotConverged {
                iterations,
                relative_residual,
                tolerance,
                ..
            }) => Err(SolverError::NotConverged {
                iterations,
                relative_residual,
                tolerance,
                seconds: start.elapsed().as_secs_f64(),
            }),
            Err(e) => Err(e),
        }
    }
}

/// Checks `b.len() == x.len() == op.dim()`.
pub(crate) fn check_dims(
    op: &dyn LinearOperator,
    b: &[f64],
    x: &[f64],
) -> Result<usize, SolverError> {
    let n = op.dim();
    SolverError::check_dimension("right-hand side b", n, b.len())?;
    SolverError::check_dimension("solution vector x", n, x.len())?;
    Ok(n)
}

/// Checks the lengths of a `k`-component solve; returns the dimension.
pub(crate) fn check_multi_dims(
    op: &dyn LinearOperator,
    b: &[f64],
    x: &[f64],
    k: usize,
    n_stats: usize,
) -> Result<usize, SolverError> {
    let n = op.dim();
    if k == 0 || k > super::multi::MAX_K || n_stats < k {
        return Err(SolverError::InvalidSettings {
            reason: "a multi-vector solve needs 1 to 4 components and a statistics slot for each",
        });
    }
    for (what, len) in [("right-hand sides B", b.len()), ("solutions X", x.len())] {
        if len != n * k {
            return Err(SolverError::DimensionMismatch {
                what,
                expected: n * k,
                found: len,
            });
        }
    }
    Ok(n)
}

/// What every preconditioned Krylov solve does before its first iteration, once the lengths
/// are checked: validates `settings` and sets `precond` up for `op` when it was set up for
/// another dimension (or never).
pub(crate) fn ready_preconditioner<P: super::Preconditioner>(
    op: &dyn LinearOperator,
    n: usize,
    settings: &SolverSettings,
    precond: &mut P,
) -> Result<(), SolverError> {
    settings.validate()?;
    if precond.dim() != Some(n) {
        precond.setup(op)?;
    }
    Ok(())
}

/// A single-vector Krylov solve past its input checks ([`begin_krylov`]).
pub(crate) struct KrylovStart {
    /// When the solve started.
    pub start: Instant,
    /// The dimension.
    pub n: usize,
    /// `||b||_2` (0 when `b = 0`: then the solve is done, see [`KrylovStart::done`]).
    pub b_norm: f64,
    /// The stopping threshold `max(rtol ||b||_2, atol)` on `||r||_2`.
    pub threshold: f64,
}

impl KrylovStart {
    /// The statistics after `iterations` iterations at the squared residual norm `rr`.
    pub(crate) fn stats(&self, iterations: usize, rr: f64) -> SolveStats {
        SolveStats {
            iterations,
            relative_residual: rr.sqrt() / self.b_norm,
            seconds: self.start.elapsed().as_secs_f64(),
        }
    }

    /// The statistics of a solve that is already done: `b = 0`, with `x = 0` the exact
    /// solution (0 iterations); `None` when there is something to iterate.
    pub(crate) fn done(&self) -> Option<SolveStats> {
        (self.b_norm == 0.0).then(|| SolveStats::trivial(self.start))
    }
}

/// What every preconditioned single-vector Krylov solve does before its first iteration:
/// checks the lengths ([`check_dims`]), readies the preconditioner ([`ready_preconditioner`]),
/// takes the norm of `b` ([`rhs_norm`], which sets `x = 0` when `b = 0`) and the stopping
/// threshold.
pub(crate) fn begin_krylov<P: super::Preconditioner>(
    op: &dyn LinearOperator,
    b: &[f64],
    x: &mut [f64],
    settings: &SolverSettings,
    precond: &mut P,
) -> Result<KrylovStart, SolverError> {
    let start = Instant::now();
    let n = check_dims(op, b, x)?;
    ready_preconditioner(op, n, settings, precond)?;
    let b_norm = rhs_norm(b, x)?.unwrap_or(0.0);
    Ok(KrylovStart {
        start,
        n,
        b_norm,
        threshold: settings.threshold(b_norm),
    })
}

/// The report name of a Krylov method by its preconditioner's name: `names` are those with
/// Jacobi, IC(0), none, and any other preconditioner.
pub(crate) fn preconditioned_name(names: [&'static str; 4], precond: &str) -> &'static str {
    match precond {
        "jacobi" => names[0],
        "ic0" => names[1],
        "identity" => names[2],
        _ => names[3],
    }
}

/// Resizes a workspace vector to `n` (allocating only when `n` grows beyond its capacity).
pub(crate) fn ensure_len(v: &mut Vec<f64>, n: usize) {
    if v.len() != n {
        v.clear();
        resize_with_headroom(v, n, 0.0);
    }
}

/// Relative tolerance reported in [`SolverError::NotConverged`]: `threshold / ||b||`.
pub(crate) fn reported_tolerance(settings: &SolverSettings, b_norm: f64) -> f64 {
    settings.threshold(b_norm) / b_norm
}

/// Index of the first non-finite entry (0 if all are finite, e.g. after an overflowing norm).
pub(crate) fn first_non_finite(v: &[f64]) -> usize {
    v.iter().position(|x| !x.is_finite()).unwrap_or(0)
}

/// The norm of the right-hand side `b` of a solve: a typed error when `b` is not finite, and
/// `None` (with `x = 0`, the exact solution) when `b = 0`.
pub(crate) fn rhs_norm(b: &[f64], x: &mut [f64]) -> Result<Option<f64>, SolverError> {
    let b_norm = super::dot::norm2(b);
    if !b_norm.is_finite() {
        return Err(SolverError::NonFinite {
            what: "right-hand side b",
            index: first_non_finite(b),
        });
    }
    if b_norm == 0.0 {
        x.fill(0.0);
        return Ok(None);
    }
    Ok(Some(b_norm))
}

/// A boxed solver is a solver, so the choice can be made at run time (from a scene file) without
/// giving up the static dispatch of the step pipeline elsewhere.
impl<S: LinearSolver + ?Sized> LinearSolver for Box<S> {
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn prepare(&mut self, op: &dyn LinearOperator) -> Result<(), SolverError> {
        (**self).prepare(op)
    }
    fn solve_prepared(
        &mut self,
        op: &dyn LinearOperator,
        b: &[f64],
        x: &mut [f64],
    ) -> Result<SolveStats, SolverError> {
        (**self).solve_prepared(op, b, x)
    }
    fn solve_prepared_multi(
        &mut self,
        op: &dyn LinearOperator,
        b: &[f64],
        x: &mut [f64],
        k: usize,
        stats: &mut [SolveStats],
    ) -> Result<(), SolverError> {
        (**self).solve_prepared_multi(op, b, x, k, stats)
    }
    fn settings_mut(&mut self) -> Option<&mut SolverSettings> {
        (**self).settings_mut()
    }
    fn solve(
        &mut self,
        op: &dyn LinearOperator,
        b: &[f64],
        x: &mut [f64],
    ) -> Result<SolveStats, SolverError> {
        (**self).solve(op, b, x)
    }
}
