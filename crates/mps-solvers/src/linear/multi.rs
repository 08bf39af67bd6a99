//! Deterministic kernels on `k` interleaved vectors (`v[i * k + c]` is component `c` of row
//! `i`, `k <= MAX_K`), for solving several right-hand sides with one pass over the matrix (the
//! `D` velocity components of the implicit viscous step).
//!
//! Every reduction follows the fixed tree of [`dot`](super::dot): blocks of
//! [`BLOCK`](super::dot::BLOCK) rows summed sequentially, blocks combined by halving, so the
//! result of each component is bitwise the same for any number of threads.

use super::dot::{Split, BLOCK, PAR_BLOCKS};

/// Largest number of interleaved components.
pub const MAX_K: usize = 4;

/// One value per component.
pub type PerComponent = [f64; MAX_K];

fn add(a: PerComponent, b: PerComponent) -> PerComponent {
    let mut s = a;
    for (x, y) in s.iter_mut().zip(b) {
        *x += y;
    }
    s
}

/// Fixed-tree reduction over `rows` rows of `k` interleaved components: the bundle `s` (slices
/// of `rows * k` values) is cut at block boundaries and `leaf` handles one block, returning a
/// value per component.
fn reduce_rows<S: Split, F: Fn(S) -> PerComponent + Sync>(
    rows: usize,
    k: usize,
    s: S,
    leaf: &F,
) -> PerComponent {
    if rows <= BLOCK {
        return leaf(s);
    }
    let blocks = rows.div_ceil(BLOCK);
    let mid = (blocks / 2) * BLOCK;
    let (a, b) = s.split(mid * k);
    if blocks >= 2 * PAR_BLOCKS {
        let (x, y) = rayon::join(
            || reduce_rows(mid, k, a, leaf),
            || reduce_rows(rows - mid, k, b, leaf),
        );
        add(x, y)
    } else {
        add(
            reduce_rows(mid, k, a, leaf),
            reduce_rows(rows - mid, k, b, leaf),
        )
    }
}

/// Per-component dot product of one block, accumulated in row order.
#[inline]
fn block_dots(x: &[f64], y: &[f64], k: usize) -> PerComponent {
    let mut acc = [0.0; MAX_K];
    for (xr, yr) in x.chunks_exact(k).zip(y.chunks_exact(k)) {
        for c in 0..k {
            acc[c] += xr[c] * yr[c];
        }
    }
    acc
}

/// Per-component `x_c . y_c`.
pub(crate) fn dots(x: &[f64], y: &[f64], k: usize) -> PerComponent {
    reduce_rows(x.len() / k, k, (x, y), &|(x, y): (&[f64], &[f64])| {
        block_dots(x, y, k)
    })
}

/// `r <- b - r` (turns `r = A x` into the residual) and returns `||r_c||^2` per component.
pub(crate) fn residual_from_product(b: &[f64], r: &mut [f64], k: usize) -> PerComponent {
    reduce_rows(r.len() / k, k, (r, b), &|(r, b): (&mut [f64], &[f64])| {
        for (ri, bi) in r.iter_mut().zip(b) {
            *ri = bi - *ri;
        }
        block_dots(r, r, k)
    })
}

/// `||b_c - q_c||^2` per component, `q` unchanged (the true residual norm of `q = A x`).
pub(crate) fn dots_residual(b: &[f64], q: &[f64], k: usize) -> PerComponent {
    reduce_rows(q.len() / k, k, (q, b), &|(q, b): (&[f64], &[f64])| {
        let mut acc = [0.0; MAX_K];
        for (qr, br) in q.chunks_exact(k).zip(b.chunks_exact(k)) {
            for c in 0..k {
                let d = br[c] - qr[c];
                acc[c] += d * d;
            }
        }
        acc
    })
}

/// CG update `x_c <- x_c + alpha_c p_c`, `r_c <- r_c - alpha_c q_c`; returns `||r_c||^2`.
pub(crate) fn cg_update(
    alpha: &PerComponent,
    p: &[f64],
    q: &[f64],
    x: &mut [f64],
    r: &mut [f64],
    k: usize,
) -> PerComponent {
    reduce_rows(x.len() / k, k, (x, r, p, q), &|(x, r, p, q): (
        &mut [f64],
        &mut [f64],
        &[f64],
        &[f64],
    )| {
        for (xr, pr) in x.chunks_exact_mut(k).zip(p.chunks_exact(k)) {
            for c in 0..k {
                xr[c] += alpha[c] * pr[c];
            }
        }
        for (rr, qr) in r.chunks_exact_mut(k).zip(q.chunks_exact(k)) {
            for c in 0..k {
                rr[c] -= alpha[c] * qr[c];
            }
        }
        block_dots(r, r, k)
    })
}

/// `p_c <- z_c + beta_c p_c`.
pub(crate) fn xpby(z: &[f64], beta: &PerComponent, p: &mut [f64], k: usize) {
    reduce_rows(p.len() / k, k, (p, z), &|(p, z): (&mut [f64], &[f64])| {
        for (pr, zr) in p.chunks_exact_mut(k).zip(z.chunks_exact(k)) {
            for c in 0..k {
                pr[c] = zr[c] + beta[c] * pr[c];
            }
        }
        [0.0; MAX_K]
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn component_dots_match_separate_sums() {
        let n = 10_000;
        let k = 3;
        let x: Vec<f64> = (0..n * k).map(|i| ((i * 37) % 101) as f64 * 0.01).collect();
        let y: Vec<f64> = (0..n * k).map(|i| ((i * 17) % 89) as f64 * 0.02).collect();
        let d = dots(&x, &y, k);
        for c in 0..k {
            let s: f64 = (0..n).map(|i| x[i * k + c] * y[i * k + c]).sum();
            assert!((d[c] - s).abs() <= 1e-9 * s.abs());
        }
        assert_eq!(d[3], 0.0);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("pool");
        assert_eq!(pool.install(|| dots(&x, &y, k)), d);
    }
}
