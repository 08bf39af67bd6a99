//! Deterministic parallel reductions and vector kernels.
//!
//! A parallel sum whose grouping depends on how rayon happens to split the work gives results that
//! change in the last bits with the thread count. Here every reduction uses one fixed binary tree
//! that depends only on the vector length: the index range is cut into blocks of [`BLOCK`]
//! elements, each block is summed sequentially (four interleaved accumulators, combined in a fixed
//! order), and a range of `k > 1` blocks is split after `floor(k / 2)` blocks, its two halves being
//! summed recursively and added `left + right`. Halves of at least [`PAR_BLOCKS`] blocks run through
//! `rayon::join`, smaller ones sequentially; the arithmetic is the same either way, so results are
//! bitwise identical for any number of threads (and the pairwise tree is also more accurate than a
//! running sum). The tree recursion needs no heap allocation.

use super::SolverError;

/// Number of elements summed sequentially at a leaf of the reduction tree.
pub const BLOCK: usize = 1024;

/// Ranges of at least this many blocks are split across rayon threads.
pub const PAR_BLOCKS: usize = 8;

/// A bundle of equally long slices that can be cut at the same index (used to walk several vectors
/// through the same reduction tree).
pub(crate) trait Split: Sized + Send {
    /// Cuts every slice at `mid`.
    fn split(self, mid: usize) -> (Self, Self);
}

impl Split for &[f64] {
    fn split(self, mid: usize) -> (Self, Self) {
        self.split_at(mid)
    }
}

impl Split for &mut [f64] {
    fn split(self, mid: usize) -> (Self, Self) {
        self.split_at_mut(mid)
    }
}

impl<A: Split, B: Split> Split for (A, B) {
    fn split(self, mid: usize) -> (Self, Self) {
        let (a0, a1) = self.0.split(mid);
        let (b0, b1) = self.1.split(mid);
        ((a0, b0), (a1, b1))
    }
}

impl<A: Split, B: Split, C: Split> Split for (A, B, C) {
    fn split(self, mid: usize) -> (Self, Self) {
        let (a0, a1) = self.0.split(mid);
        let (b0, b1) = self.1.split(mid);
        let (c0, c1) = self.2.split(mid);
        ((a0, b0, c0), (a1, b1, c1))
    }
}

impl<A: Split, B: Split, C: Split, D: Split> Split for (A, B, C, D) {
    fn split(self, mid: usize) -> (Self, Self) {
        let (a0, a1) = self.0.split(mid);
        let (b0, b1) = self.1.split(mid);
        let (c0, c1) = self.2.split(mid);
        let (d0, d1) = self.3.split(mid);
        ((a0, b0, c0, d0), (a1, b1, c1, d1))
    }
}

/// Fixed-tree reduction: `leaf` is applied to every block of the bundle `s` (all slices of length
/// `len`) and the block results are added along the tree described in the module docs.
pub(crate) fn reduce<S: Split, F: Fn(S) -> f64 + Sync>(len: usize, s: S, leaf: &F) -> f64 {
    if len <= BLOCK {
        return leaf(s);
    }
    let blocks = len.div_ceil(BLOCK);
    let mid = (blocks / 2) * BLOCK;
    let (a, b) = s.split(mid);
    if blocks >= 2 * PAR_BLOCKS {
        let (x, y) = rayon::join(|| reduce(mid, a, leaf), || reduce(len - mid, b, leaf));
        x + y
    } else {
        reduce(mid, a, leaf) + reduce(len - mid, b, leaf)
    }
}

/// Element-wise kernel over the same tree (no result): `leaf` is applied to every block.
pub(crate) fn for_each<S: Split, F: Fn(S) + Sync>(len: usize, s: S, leaf: &F) {
    reduce(len, s, &|block| {
        leaf(block);
        0.0
    });
}

/// Sequential dot product of one block with four interleaved accumulators, combined as
/// `(a0 + a1) + (a2 + a3)` and then the remainder in order.
#[inline]
fn block_dot(x: &[f64], y: &[f64]) -> f64 {
    let xc = x.chunks_exact(4);
    let yc = y.chunks_exact(4);
    let (xr, yr) = (xc.remainder(), yc.remainder());
    let mut acc = [0.0f64; 4];
    for (a, b) in xc.zip(yc) {
        acc[0] += a[0] * b[0];
        acc[1] += a[1] * b[1];
        acc[2] += a[2] * b[2];
        acc[3] += a[3] * b[3];
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (a, b) in xr.iter().zip(yr) {
        s += a * b;
    }
    s
}

/// Sequential sum of one block (four interleaved accumulators, as [`block_dot`]).
#[inline]
fn block_sum(x: &[f64]) -> f64 {
    let xc = x.chunks_exact(4);
    let xr = xc.remainder();
    let mut acc = [0.0f64; 4];
    for a in xc {
        acc[0] += a[0];
        acc[1] += a[1];
        acc[2] += a[2];
        acc[3] += a[3];
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for a in xr {
        s += a;
    }
    s
}

/// `x^T y` for slices the caller guarantees to be equally long.
pub(crate) fn dot_unchecked(x: &[f64], y: &[f64]) -> f64 {
    debug_assert_eq!(x.len(), y.len());
    reduce(x.len(), (x, y), &|(a, b): (&[f64], &[f64])| block_dot(a, b))
}

/// Deterministic dot product `sum_i x_i y_i` (fixed reduction tree, see the module docs).
///
/// Returns [`SolverError::DimensionMismatch`] when the lengths differ.
pub fn dot(x: &[f64], y: &[f64]) -> Result<f64, SolverError> {
    SolverError::check_dimension("dot product operands", x.len(), y.len())?;
    Ok(dot_unchecked(x, y))
}

/// Deterministic Euclidean norm `sqrt(sum_i x_i^2)`.
pub fn norm2(x: &[f64]) -> f64 {
    dot_unchecked(x, x).sqrt()
}

/// Deterministic sum `sum_i x_i`.
pub fn sum(x: &[f64]) -> f64 {
    reduce(x.len(), x, &|a: &[f64]| block_sum(a))
}

/// `y <- y + alpha x` (element-wise, parallel; equal lengths guaranteed by the caller).
pub(crate) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    debug_assert_eq!(x.len(), y.len());
    for_each(y.len(), (y, x), &|(y, x): (&mut [f64], &[f64])| {
        for (yi, xi) in y.iter_mut().zip(x) {
            *yi += alpha * xi;
        }
    });
}

/// `p <- z + beta p` (the CG search-direction update).
pub(crate) fn xpby(z: &[f64], beta: f64, p: &mut [f64]) {
    debug_assert_eq!(z.len(), p.len());
    for_each(p.len(), (p, z), &|(p, z): (&mut [f64], &[f64])| {
        for (pi, zi) in p.iter_mut().zip(z) {
            *pi = zi + beta * *pi;
        }
    });
}

/// `r <- b - r` (turns `r = A x` into the residual `b - A x`) and returns `||r||^2`.
pub(crate) fn residual_from_product(b: &[f64], r: &mut [f64]) -> f64 {
    debug_assert_eq!(b.len(), r.len());
    reduce(r.len(), (r, b), &|(r, b): (&mut [f64], &[f64])| {
        for (ri, bi) in r.iter_mut().zip(b) {
            *ri = bi - *ri;
        }
        block_dot(r, r)
    })
}

/// CG update `x <- x + alpha p`, `r <- r - alpha q`; returns the new `||r||^2`.
pub(crate) fn cg_update(alpha: f64, p: &[f64], q: &[f64], x: &mut [f64], r: &mut [f64]) -> f64 {
    debug_assert!(p.len() == x.len() && q.len() == x.len() && r.len() == x.len());
    reduce(x.len(), (x, r, p, q), &|(x, r, p, q): (
        &mut [f64],
        &mut [f64],
        &[f64],
        &[f64],
    )| {
        for (xi, pi) in x.iter_mut().zip(p) {
            *xi += alpha * pi;
        }
        for (ri, qi) in r.iter_mut().zip(q) {
            *ri -= alpha * qi;
        }
        block_dot(r, r)
    })
}

/// `y <- y + alpha x`; returns the new `||y||^2` (BiCGStab's `s = r - alpha v`, `r = s - omega t`).
pub(crate) fn axpy_norm2(alpha: f64, x: &[f64], y: &mut [f64]) -> f64 {
    debug_assert_eq!(x.len(), y.len());
    reduce(y.len(), (y, x), &|(y, x): (&mut [f64], &[f64])| {
        for (yi, xi) in y.iter_mut().zip(x) {
            *yi += alpha * xi;
        }
        block_dot(y, y)
    })
}

/// BiCGStab direction update `p <- r + beta (p - omega v)`.
pub(crate) fn bicgstab_direction(r: &[f64], beta: f64, omega: f64, v: &[f64], p: &mut [f64]) {
    for_each(p.len(), (p, r, v), &|(p, r, v): (
        &mut [f64],
        &[f64],
        &[f64],
    )| {
        for ((pi, ri), vi) in p.iter_mut().zip(r).zip(v) {
            *pi = ri + beta * (*pi - omega * vi);
        }
    });
}

/// Element-wise product `z <- d .* r` (Jacobi preconditioner application).
pub(crate) fn hadamard(d: &[f64], r: &[f64], z: &mut [f64]) {
    for_each(z.len(), (z, d, r), &|(z, d, r): (
        &mut [f64],
        &[f64],
        &[f64],
    )| {
        for ((zi, di), ri) in z.iter_mut().zip(d).zip(r) {
            *zi = di * ri;
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| ((i * 7919) % 1000) as f64 * 1e-3 - 0.37)
            .collect()
    }

    #[test]
    fn dot_matches_naive_sum_closely() {
        for n in [0, 1, 3, 4, 5, 1023, 1024, 1025, 5000, 40_000] {
            let x = data(n);
            let y: Vec<f64> = x.iter().map(|v| v * 0.5 + 1.0).collect();
            let naive: f64 = x.iter().zip(&y).map(|(a, b)| a * b).sum();
            let d = dot(&x, &y).expect("same length");
            assert!((d - naive).abs() <= 1e-9 * (1.0 + naive.abs()), "n = {n}");
        }
    }

    #[test]
    fn dot_is_independent_of_thread_count() {
        let x = data(100_003);
        let y: Vec<f64> = x.iter().map(|v| v.sin()).collect();
        let run = |k: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(k)
                .build()
                .expect("pool")
                .install(|| (dot_unchecked(&x, &y), sum(&x)))
        };
        let (a1, s1) = run(1);
        for k in [2, 3, 4] {
            let (ak, sk) = run(k);
            assert_eq!(a1.to_bits(), ak.to_bits());
            assert_eq!(s1.to_bits(), sk.to_bits());
        }
    }

    #[test]
    fn dot_rejects_mismatched_lengths() {
        assert!(matches!(
            dot(&[1.0, 2.0], &[1.0]),
            Err(SolverError::DimensionMismatch { .. })
        ));
    }

    #[test]
    fn fused_kernels() {
        let n = 3000;
        let p = data(n);
        let q: Vec<f64> = p.iter().map(|v| 2.0 * v).collect();
        let mut x = vec![1.0; n];
        let mut r = p.clone();
        let rr = cg_update(0.25, &p, &q, &mut x, &mut r);
        for i in 0..n {
            assert_eq!(x[i], 1.0 + 0.25 * p[i]);
            assert_eq!(r[i], p[i] - 0.25 * q[i]);
        }
        assert!((rr - r.iter().map(|v| v * v).sum::<f64>()).abs() < 1e-10);
    }
}
