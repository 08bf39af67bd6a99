//! The product of one sparse row with a vector, `sum_q vals[q] x(cols[q])`, with four partial
//! sums: independent chains of additions, so that the products of a row do not wait on each
//! other (one chain costs the latency of an addition per entry, about four cycles). Used by the
//! sparse matrix-vector product ([`CsrMatrix::spmv`](super::CsrMatrix::spmv)) and by the IC(0)
//! factorisation and sweeps. The partial sums are added in one fixed order, `(p0 + p1) +
//! (p2 + p3) + tail`, the same for one vector and for each of `K` interleaved vectors, so a
//! `K`-vector product equals `K` single ones bitwise.

/// `sum_q x(cols[q]) vals[q]` with four partial sums added in the module's fixed order; `vals`
/// are `f64` (matrix values) or `f32` (the IC(0) factor), widened before the product.
#[inline]
pub(super) fn sparse_dot<V: Copy>(cols: &[u32], vals: &[V], x: impl Fn(usize) -> f64) -> f64
where
    f64: From<V>,
{
    let mut part = [0.0f64; 4];
    let whole = cols.len() / 4 * 4;
    for (c, v) in cols[..whole]
        .chunks_exact(4)
        .zip(vals[..whole].chunks_exact(4))
    {
        for t in 0..4 {
            part[t] += x(c[t] as usize) * f64::from(v[t]);
        }
    }
    let mut tail = 0.0;
    for (&c, &v) in cols[whole..].iter().zip(&vals[whole..]) {
        tail += x(c as usize) * f64::from(v);
    }
    (part[0] + part[1]) + (part[2] + part[3]) + tail
}

/// [`sparse_dot`] for `K` interleaved vectors (`x(c)` the `K` values of column `c`): each vector
/// summed in the order of [`sparse_dot`], so each equals its single-vector product bitwise.
#[inline]
pub(super) fn sparse_dot_k<'a, const K: usize, V: Copy>(
    cols: &[u32],
    vals: &[V],
    x: impl Fn(usize) -> &'a [f64],
) -> [f64; K]
where
    f64: From<V>,
{
    let mut part = [[0.0f64; K]; 4];
    let whole = cols.len() / 4 * 4;
    for (c, v) in cols[..whole]
        .chunks_exact(4)
        .zip(vals[..whole].chunks_exact(4))
    {
        for t in 0..4 {
            let (xv, l) = (x(c[t] as usize), f64::from(v[t]));
            for q in 0..K {
                part[t][q] += xv[q] * l;
            }
        }
    }
    let mut sum = [0.0f64; K];
    let mut tail = [0.0f64; K];
    for (&c, &v) in cols[whole..].iter().zip(&vals[whole..]) {
        let (xv, l) = (x(c as usize), f64::from(v));
        for q in 0..K {
            tail[q] += xv[q] * l;
        }
    }
    for q in 0..K {
        sum[q] = (part[0][q] + part[1][q]) + (part[2][q] + part[3][q]) + tail[q];
    }
    sum
}
