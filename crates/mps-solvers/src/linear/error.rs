//! Typed errors of the linear-solver layer.
//!
//! Every failure of assembly, preconditioner set-up or a solve is reported as a [`SolverError`];
//! nothing in this layer panics on user input or calls `exit`.

/// Why an iterative method broke down (a scalar it divides by vanished or had the wrong sign).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BreakdownKind {
    /// Conjugate gradient: the curvature `p^T A p` was zero or negative, so the operator is not
    /// symmetric positive definite (or the system is singular).
    IndefiniteOperator,
    /// Preconditioned CG: `r^T M^{-1} r` was zero or negative although `r != 0`, so the
    /// preconditioner is not symmetric positive definite.
    IndefinitePreconditioner,
    /// BiCGStab: `rho = r_hat^T r` vanished (the shadow residual became orthogonal to the residual).
    RhoZero,
    /// BiCGStab: `r_hat^T v` vanished, so the step length `alpha` is undefined.
    AlphaDenominatorZero,
    /// BiCGStab: `t^T t` or the stabilisation parameter `omega` vanished.
    OmegaZero,
    /// A NaN or infinity appeared in a scalar of the iteration.
    NonFinite,
}

impl std::fmt::Display for BreakdownKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = match self {
            Self::IndefiniteOperator => "p^T A p <= 0: operator not symmetric positive definite",
            Self::IndefinitePreconditioner => {
                "r^T M^-1 r <= 0: preconditioner not symmetric positive definite"
            }
            Self::RhoZero => "r_hat^T r = 0",
            Self::AlphaDenominatorZero => "r_hat^T v = 0",
            Self::OmegaZero => "omega = 0 or t^T t = 0",
            Self::NonFinite => "NaN or infinity in the iteration",
        };
        f.write_str(s)
    }
}

/// Error of the linear-solver layer (assembly, preconditioning, iterative and direct solves).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SolverError {
    /// A vector or matrix had the wrong length or dimension.
    #[error("dimension mismatch in {what}: expected {expected}, found {found}")]
    DimensionMismatch {
        /// Which argument was wrong.
        what: &'static str,
        /// The length the operation required.
        expected: usize,
        /// The length it was given.
        found: usize,
    },
    /// The iteration reached `max_iterations` without meeting the tolerance. The caller's `x`
    /// holds the last iterate.
    #[error(
        "not converged after {iterations} iterations: relative residual {relative_residual:.3e} \
         above tolerance {tolerance:.3e} ({seconds:.3e} s)"
    )]
    NotConverged {
        /// Iterations performed.
        iterations: usize,
        /// Final `||b - A x|| / ||b||`.
        relative_residual: f64,
        /// The relative tolerance that was asked for, `max(rtol, atol / ||b||)`.
        tolerance: f64,
        /// Wall-clock seconds spent in the call.
        seconds: f64,
    },
    /// The iterative method broke down (see [`BreakdownKind`]). The caller's `x` holds the last
    /// finite iterate.
    #[error(
        "breakdown at iteration {iterations} ({kind}); relative residual {relative_residual:.3e}"
    )]
    Breakdown {
        /// What vanished or went wrong.
        kind: BreakdownKind,
        /// Iteration at which it happened.
        iterations: usize,
        /// Relative residual `||r|| / ||b||` before the breakdown.
        relative_residual: f64,
    },
    /// An input (right-hand side, initial guess, matrix entry) was NaN or infinite.
    #[error("non-finite value in {what} (index {index})")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Row, entry or vector index of the offending value (0 when only a norm was seen).
        index: usize,
    },
    /// Jacobi preconditioner: a diagonal entry is zero or not finite, so `1 / a_ii` does not exist.
    #[error("diagonal entry a[{row}][{row}] = {value} cannot be inverted")]
    ZeroDiagonal {
        /// Row of the diagonal entry.
        row: usize,
        /// Its value.
        value: f64,
    },
    /// IC(0): a pivot stayed non-positive even after the largest diagonal shift was tried.
    #[error(
        "IC(0) pivot {pivot:.3e} at row {row} not positive even with diagonal shift {shift:.3e}"
    )]
    Ic0Breakdown {
        /// Row whose pivot failed.
        row: usize,
        /// The pivot value `a_ii (1 + shift) - sum_k l_ik^2`.
        pivot: f64,
        /// The last relative diagonal shift tried.
        shift: f64,
    },
    /// Direct sparse Cholesky: the matrix is not numerically positive definite.
    #[error("sparse Cholesky: pivot {pivot} (in the fill-reducing order) is not positive")]
    NotPositiveDefinite {
        /// Index of the failing pivot in the permuted (fill-reducing) order used by faer.
        pivot: usize,
    },
    /// The solver or preconditioner needs an assembled [`CsrMatrix`](super::CsrMatrix) but was given
    /// a matrix-free operator.
    #[error("{who} needs an assembled CSR matrix, got a matrix-free operator")]
    RequiresAssembledMatrix {
        /// The solver or preconditioner that asked.
        who: &'static str,
    },
    /// The Jacobi preconditioner was given an operator that does not expose its diagonal.
    #[error("the operator does not provide its diagonal (needed by {who})")]
    RequiresDiagonal {
        /// The solver or preconditioner that asked.
        who: &'static str,
    },
    /// A setting is out of range (negative or NaN tolerance, ...).
    #[error("invalid solver settings: {reason}")]
    InvalidSettings {
        /// What is wrong.
        reason: &'static str,
    },
    /// Assembly or matrix construction: a column index is outside `0..n`.
    #[error("column index {col} in row {row} is out of range (n = {n})")]
    IndexOutOfRange {
        /// Row being built.
        row: usize,
        /// Offending column (or particle) index.
        col: usize,
        /// Number of columns (or particles).
        n: usize,
    },
    /// Refilling values: the row contains a column that is not in the stored sparsity pattern.
    #[error("entry ({row}, {col}) is not in the stored sparsity pattern")]
    PatternMismatch {
        /// Row (unknown index).
        row: usize,
        /// Column (unknown index).
        col: usize,
    },
    /// Raw CSR arrays violate an invariant (offsets not monotone, columns unsorted, missing diagonal...).
    #[error("invalid CSR structure: {reason} (row {row})")]
    InvalidStructure {
        /// Which invariant failed.
        reason: &'static str,
        /// First row where it failed.
        row: usize,
    },
    /// More unknowns or columns than fit the `u32` column indices.
    #[error("{n} exceeds the u32 index range")]
    IndexOverflow {
        /// The size that did not fit.
        n: usize,
    },
    /// Error reported by the faer backend (allocation failure, index overflow).
    #[error("faer backend: {message}")]
    Backend {
        /// faer's message.
        message: String,
    },
}

impl SolverError {
    /// `Ok` when `found == expected`, else [`SolverError::DimensionMismatch`] naming `what`.
    pub(crate) fn check_dimension(
        what: &'static str,
        expected: usize,
        found: usize,
    ) -> Result<(), SolverError> {
        if found == expected {
            Ok(())
        } else {
            Err(SolverError::DimensionMismatch {
                what,
                expected,
                found,
            })
        }
    }
}
