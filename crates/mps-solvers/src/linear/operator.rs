//! The linear-operator abstraction the iterative solvers work on.

use super::CsrMatrix;

/// A square linear operator `x -> A x` on `R^n`.
///
/// Implemented by [`CsrMatrix`] (assembled) and [`MatrixFreeOperator`] (a closure), so a
/// matrix-free MPS stencil can be plugged into the Krylov solvers. Solvers check that every vector
/// they pass has length [`dim`](Self::dim) before calling [`apply`](Self::apply).
pub trait LinearOperator {
    /// Dimension `n` (number of rows = number of columns).
    fn dim(&self) -> usize;

    /// Computes `y = A x`. The caller guarantees `x.len() == y.len() == self.dim()`.
    /// Implementations should be deterministic (same bits for the same input, whatever the number
    /// of rayon threads).
    fn apply(&self, x: &[f64], y: &mut [f64]);

    /// Writes the diagonal `a_ii` into `out` (length `dim()`) and returns `true`, or returns `false`
    /// when the operator does not know its diagonal (Jacobi preconditioning then is unavailable).
    fn diagonal(&self, out: &mut [f64]) -> bool {
        let _ = out;
        false
    }

    /// The assembled matrix behind the operator, if any (needed by IC(0) and the direct solver).
    fn as_csr(&self) -> Option<&CsrMatrix> {
        None
    }

    /// `Y = A X` for `k` interleaved vectors (`x[i * k + c]`; lengths `k dim()`). The default
    /// applies [`apply`](Self::apply) component by component (allocating two buffers).
    fn apply_multi(&self, x: &[f64], y: &mut [f64], k: usize) {
        if k == 1 {
            return self.apply(x, y);
        }
        let n = self.dim();
        let (mut xc, mut yc) = (vec![0.0; n], vec![0.0; n]);
        for c in 0..k {
            for (v, row) in xc.iter_mut().zip(x.chunks_exact(k)) {
                *v = row[c];
            }
            self.apply(&xc, &mut yc);
            for (v, row) in yc.iter().zip(y.chunks_exact_mut(k)) {
                row[c] = *v;
            }
        }
    }
}

impl LinearOperator for CsrMatrix {
    fn dim(&self) -> usize {
        CsrMatrix::dim(self)
    }

    fn apply(&self, x: &[f64], y: &mut [f64]) {
        self.spmv_unchecked(x, y);
    }

    fn diagonal(&self, out: &mut [f64]) -> bool {
        self.diagonal_into(out).is_ok()
    }

    fn as_csr(&self) -> Option<&CsrMatrix> {
        Some(self)
    }

    fn apply_multi(&self, x: &[f64], y: &mut [f64], k: usize) {
        self.spmv_multi_unchecked(x, y, k);
    }
}

/// A matrix-free operator: `y = A x` is computed by a closure `f(x, y)` (which must overwrite all
/// of `y`), with an optional known diagonal for Jacobi preconditioning.
pub struct MatrixFreeOperator<F> {
    n: usize,
    f: F,
    diag: Option<Vec<f64>>,
}

impl<F: Fn(&[f64], &mut [f64])> MatrixFreeOperator<F> {
    /// An `n x n` operator applying `f(x, y)`: `y = A x`.
    pub fn new(n: usize, f: F) -> Self {
        Self { n, f, diag: None }
    }

    /// Attaches the diagonal `a_ii` (enables Jacobi preconditioning). Returns `Err(self)`
    /// unchanged when `diagonal.len() != n`.
    pub fn with_diagonal(mut self, diagonal: Vec<f64>) -> Result<Self, Self> {
        if diagonal.len() != self.n {
            return Err(self);
        }
        self.diag = Some(diagonal);
        Ok(self)
    }
}

impl<F: Fn(&[f64], &mut [f64])> LinearOperator for MatrixFreeOperator<F> {
    fn dim(&self) -> usize {
        self.n
    }

    fn apply(&self, x: &[f64], y: &mut [f64]) {
        (self.f)(x, y)
    }

    fn diagonal(&self, out: &mut [f64]) -> bool {
        match &self.diag {
            Some(d) if d.len() == out.len() => {
                out.copy_from_slice(d);
                true
            }
            _ => false,
        }
    }
}
