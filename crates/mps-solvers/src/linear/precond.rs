//! Preconditioners `M ~ A` for the Krylov solvers: the trait, identity and Jacobi (incomplete
//! Cholesky IC(0) is in [`ic0`](super::ic0)).
//!
//! A preconditioner is set up once per matrix ([`Preconditioner::setup`]) and then applied as
//! `z = M^{-1} r` in every iteration, without allocating.

use super::dot::hadamard;
use super::{LinearOperator, SolverError};
use mps_kernels::pieces::resize_with_headroom;
use rayon::prelude::*;

/// A preconditioner: an approximation `M` of `A` whose inverse is cheap to apply.
pub trait Preconditioner {
    /// Short name for reports ("jacobi", "ic0", ...).
    fn name(&self) -> &'static str;

    /// Builds `M` from the operator (allocations happen here, and only when the dimension or
    /// pattern changes).
    fn setup(&mut self, op: &dyn LinearOperator) -> Result<(), SolverError>;

    /// The dimension the preconditioner was last set up for (`None` before the first set-up).
    fn dim(&self) -> Option<usize>;

    /// `z = M^{-1} r`; the caller guarantees `r.len() == z.len() == dim()`. Must be deterministic.
    fn apply(&self, r: &[f64], z: &mut [f64]);

    /// `Z = M^{-1} R` for `k` interleaved vectors (`r[i * k + c]`, lengths `k dim()`). The
    /// default applies [`apply`](Self::apply) component by component (allocating two buffers);
    /// the preconditioners of this module override it with one pass for all components.
    fn apply_multi(&self, r: &[f64], z: &mut [f64], k: usize) {
        apply_multi_by_component(self, r, z, k);
    }
}

/// [`Preconditioner::apply_multi`] through `k` single-vector applications.
pub(crate) fn apply_multi_by_component<P: Preconditioner + ?Sized>(
    p: &P,
    r: &[f64],
    z: &mut [f64],
    k: usize,
) {
    if k == 1 {
        return p.apply(r, z);
    }
    let n = r.len() / k.max(1);
    let (mut rc, mut zc) = (vec![0.0; n], vec![0.0; n]);
    for c in 0..k {
        for (v, row) in rc.iter_mut().zip(r.chunks_exact(k)) {
            *v = row[c];
        }
        p.apply(&rc, &mut zc);
        for (v, row) in zc.iter().zip(z.chunks_exact_mut(k)) {
            row[c] = *v;
        }
    }
}

/// No preconditioning, `M = I` (`z = r`): plain conjugate gradient / BiCGStab.
#[derive(Clone, Debug, Default)]
pub struct Identity {
    n: Option<usize>,
}

impl Preconditioner for Identity {
    fn name(&self) -> &'static str {
        "identity"
    }

    fn setup(&mut self, op: &dyn LinearOperator) -> Result<(), SolverError> {
        self.n = Some(op.dim());
        Ok(())
    }

    fn dim(&self) -> Option<usize> {
        self.n
    }

    fn apply(&self, r: &[f64], z: &mut [f64]) {
        z.copy_from_slice(r);
    }

    fn apply_multi(&self, r: &[f64], z: &mut [f64], _k: usize) {
        z.copy_from_slice(r);
    }
}

/// Jacobi (diagonal) preconditioner `M = diag(A)`: `z_i = r_i / a_ii`.
///
/// Needs the operator's diagonal ([`LinearOperator::diagonal`]); a zero or non-finite `a_ii` is
/// [`SolverError::ZeroDiagonal`]. Application is element-wise parallel and deterministic.
#[derive(Clone, Debug, Default)]
pub struct Jacobi {
    inv_diag: Vec<f64>,
    ready: bool,
}

impl Jacobi {
    /// An empty Jacobi preconditioner (set up by the solver).
    pub fn new() -> Self {
        Self::default()
    }

    /// The inverse diagonal `1 / a_ii` of the last set-up.
    pub fn inverse_diagonal(&self) -> &[f64] {
        &self.inv_diag
    }
}

impl Preconditioner for Jacobi {
    fn name(&self) -> &'static str {
        "jacobi"
    }

    fn setup(&mut self, op: &dyn LinearOperator) -> Result<(), SolverError> {
        self.ready = false;
        let n = op.dim();
        resize_with_headroom(&mut self.inv_diag, n, 0.0);
        if !op.diagonal(&mut self.inv_diag) {
            return Err(SolverError::RequiresDiagonal { who: "Jacobi" });
        }
        for (row, d) in self.inv_diag.iter_mut().enumerate() {
            if *d == 0.0 || !d.is_finite() {
                return Err(SolverError::ZeroDiagonal { row, value: *d });
            }
            *d = 1.0 / *d;
        }
        self.ready = true;
        Ok(())
    }

    fn dim(&self) -> Option<usize> {
        self.ready.then_some(self.inv_diag.len())
    }

    fn apply(&self, r: &[f64], z: &mut [f64]) {
        hadamard(&self.inv_diag, r, z);
    }

    fn apply_multi(&self, r: &[f64], z: &mut [f64], k: usize) {
        if k == 1 {
            return hadamard(&self.inv_diag, r, z);
        }
        z.par_chunks_mut(1024 * k)
            .zip(r.par_chunks(1024 * k))
            .enumerate()
            .for_each(|(c, (zs, rs))| {
                for ((zr, rr), d) in zs
                    .chunks_exact_mut(k)
                    .zip(rs.chunks_exact(k))
                    .zip(&self.inv_diag[c * 1024..])
                {
                    for (a, b) in zr.iter_mut().zip(rr) {
                        *a = b * d;
                    }
                }
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linear::CsrBuilder;

    #[test]
    fn jacobi_rejects_zero_diagonal() {
        let mut b = CsrBuilder::new(2);
        b.push_row(1.0, [(1, 0.5)]).expect("row");
        b.push_row(0.0, [(0, 0.5)]).expect("row");
        let a = b.finish().expect("matrix");
        let mut j = Jacobi::new();
        assert_eq!(
            j.setup(&a),
            Err(SolverError::ZeroDiagonal { row: 1, value: 0.0 })
        );
        assert_eq!(j.dim(), None);
    }
}
