//! Incomplete Cholesky factorisation without fill, IC(0), scheduled in parallel over the row
//! groups of a domain-decomposition ordering ([`RowGroups`](super::partition::RowGroups)).
//!
//! `A ~ L L^T` with `L` lower triangular on the sparsity pattern of the lower triangle of `A`
//! (Meijerink & van der Vorst 1977). Row-wise, for `i = 0..n` and the stored columns `k < i` of
//! row `i` in increasing order:
//!
//! ```text
//! l_ik = (a_ik - sum_{m < k, m in P(i) ∩ P(k)} l_im l_km) / l_kk
//! l_ii = sqrt(a_ii (1 + alpha) - sum_{k < i, k in P(i)} l_ik^2)
//! ```
//!
//! where `P(i)` is the stored pattern of row `i` and `alpha` is the diagonal shift (0 at first).
//!
//! **Parallel schedule.** When the matrix carries row groups in which no two interior groups
//! couple and no two separator groups couple (checked at set-up), the factorisation and the
//! forward sweep `L y = r` run over the interiors in parallel and then over the separators in
//! parallel; the backward sweep `L^T z = y` runs over the separators and then over the
//! interiors, each interior row gathering the separator entries of its column before its own
//! group's. The factorisation and the forward sweep do exactly the arithmetic of the sequential
//! algorithm; the backward sweep sums the separator terms of an interior row in a fixed order of
//! its own. Which schedule runs depends only on the matrix and its groups, so the result is
//! bitwise the same for any number of threads. Without groups, or when the check fails,
//! everything runs sequentially.
//!
//! **Fallback (Manteuffel shift).** IC(0) exists for M-matrices (such as the MPS Laplacian with
//! positive weights) but can meet a non-positive pivot on a general SPD matrix. When a pivot is
//! `<= 1e-12 a_ii (1 + alpha)` or not finite, the factorisation restarts on `A + alpha diag(A)`
//! with `alpha = initial_shift`, doubling `alpha` up to `max_shift_attempts` times;
//! [`shift`](Ic0::shift) reports the value used. If every attempt fails (or some `a_ii <= 0`) the
//! set-up returns [`SolverError::Ic0Breakdown`].
//!
//! **Storage.** The off-diagonal values of `L` are stored in single precision (the sweeps, which
//! dominate a PCG iteration with the product, then read 8 instead of 12 bytes per entry); every
//! operation is done in double precision, and the factorisation itself uses the rounded values,
//! so `M = L L^T` is exactly the preconditioner applied.
//!
//! Unsorted matrices ([`CsrMatrix::is_sorted`] false) are accepted: the lower part of each row is
//! sorted while it is copied into `L`.

use super::partition::RowGroups;
use super::precond::Preconditioner;
use super::{CsrMatrix, LinearOperator, SolverError};
use mps_kernels::pieces::{for_each_piece, resize_with_headroom, try_for_each_piece};
use rayon::prelude::*;

mod sweeps;

use super::row_dot::sparse_dot;

/// Relative threshold below which an IC(0) pivot counts as failed.
const PIVOT_EPS: f64 = 1e-12;

/// Rows per parallel task when copying the pattern.
const ROWS_PER_TASK: usize = 512;

/// IC(0) preconditioner `M = L L^T` (see the module docs of `linear::ic0`).
#[derive(Clone, Debug)]
pub struct Ic0 {
    /// First relative diagonal shift tried after a failed pivot. Default `1e-3`.
    pub initial_shift: f64,
    /// How many shifted factorisations are tried (the shift doubles each time). Default 20.
    pub max_shift_attempts: usize,
    n: usize,
    ready: bool,
    shift: f64,
    /// Groups used for the parallel schedule (a single group when sequential).
    groups: RowGroups,
    /// Row `i` of `L`: `l_ptr[i]..l_ptr[i + 1]`, strictly lower columns sorted, diagonal last.
    l_ptr: Vec<usize>,
    l_col: Vec<u32>,
    /// Values of `L` in single precision (the preconditioner needs no more; the sweeps read
    /// 8 instead of 12 bytes per entry). Arithmetic is in double precision.
    l_val: Vec<f32>,
    inv_diag: Vec<f64>,
    /// Lower-triangle values of `A` in the layout of `L`, kept to restart shifted attempts.
    a_low: Vec<f64>,
    /// For every interior row `i`: the separator entries `l_ji` (row `j`, position `p` in `L`)
    /// of its column, `sep_ptr[i]..sep_ptr[i + 1]` of `sep_entry`, for the gather-only backward
    /// sweep of the interiors.
    sep_ptr: Vec<usize>,
    sep_entry: Vec<(u32, usize)>,
}

impl Default for Ic0 {
    fn default() -> Self {
        Self {
            initial_shift: 1e-3,
            max_shift_attempts: 20,
            n: 0,
            ready: false,
            shift: 0.0,
            groups: RowGroups::single(0),
            l_ptr: Vec::new(),
            l_col: Vec::new(),
            l_val: Vec::new(),
            inv_diag: Vec::new(),
            a_low: Vec::new(),
            sep_ptr: Vec::new(),
            sep_entry: Vec::new(),
        }
    }
}

/// Mutable slices of `L`'s values and inverse diagonal for the rows of one group.
struct GroupSlice<'a> {
    rows: std::ops::Range<usize>,
    vals: &'a mut [f32],
    inv_diag: &'a mut [f64],
}

impl Ic0 {
    /// An IC(0) preconditioner with default shift settings (set up by the solver).
    pub fn new() -> Self {
        Self::default()
    }

    /// The relative diagonal shift `alpha` of the last successful set-up (0 when none was needed).
    pub fn shift(&self) -> f64 {
        self.shift
    }

    /// Number of stored entries of `L` (diagonal included).
    pub fn nnz(&self) -> usize {
        self.l_col.len()
    }

    /// Number of row groups of the parallel schedule (1 when sequential).
    pub fn parallel_groups(&self) -> usize {
        self.groups.len()
    }

    /// Copies the lower triangle of `csr` into the layout of `L` (sorted, diagonal last).
    fn copy_pattern(&mut self, csr: &CsrMatrix) -> Result<(), SolverError> {
        let n = csr.dim();
        let (rp, ci, va, dp) = (
            csr.row_ptr(),
            csr.col_idx(),
            csr.values(),
            csr.diag_positions(),
        );
        for (i, &d) in dp.iter().enumerate() {
            let aii = va[d];
            if aii.is_nan() || aii <= 0.0 || aii.is_infinite() {
                return Err(SolverError::Ic0Breakdown {
                    row: i,
                    pivot: aii,
                    shift: 0.0,
                });
            }
        }
        self.l_ptr.clear();
        self.l_ptr.resize(n + 1, 0);
        if csr.is_sorted() {
            for i in 0..n {
                self.l_ptr[i + 1] = self.l_ptr[i] + (dp[i] - rp[i] + 1);
            }
        } else {
            self.l_ptr[1..]
                .par_iter_mut()
                .enumerate()
                .with_min_len(ROWS_PER_TASK)
                .for_each(|(i, c)| {
                    *c = ci[rp[i]..rp[i + 1]]
                        .iter()
                        .filter(|&&j| (j as usize) < i)
                        .count()
                        + 1;
                });
            for i in 0..n {
                self.l_ptr[i + 1] += self.l_ptr[i];
            }
        }
        let nnz = self.l_ptr[n];
        resize_with_headroom(&mut self.l_col, nnz, 0);
        resize_with_headroom(&mut self.a_low, nnz, 0.0);
        resize_with_headroom(&mut self.l_val, nnz, 0.0);
        resize_with_headroom(&mut self.inv_diag, n, 0.0);
        // Fill row by row: disjoint slices of l_col / a_low per chunk of rows.
        let l_ptr = &self.l_ptr;
        let sorted = csr.is_sorted();
        let lo = |t: usize| (t * ROWS_PER_TASK).min(n);
        let tasks = n.div_ceil(ROWS_PER_TASK);
        let storage = (self.l_col.as_mut_slice(), self.a_low.as_mut_slice());
        let start = |t: usize| (l_ptr[lo(t)], l_ptr[lo(t)]);
        for_each_piece(0..tasks, storage, &start, &|t,
                                                    (c, v): (
            &mut [u32],
            &mut [f64],
        )| {
            let rows = lo(t)..lo(t + 1);
            let base = l_ptr[rows.start];
            for i in rows {
                let (s, e) = (l_ptr[i] - base, l_ptr[i + 1] - base);
                let (rc, rv) = (&mut c[s..e], &mut v[s..e]);
                let last = e - s - 1;
                if sorted {
                    let s_a = rp[i];
                    rc.copy_from_slice(&ci[s_a..=dp[i]]);
                    rv.copy_from_slice(&va[s_a..=dp[i]]);
                } else {
                    let mut k = 0;
                    for p in rp[i]..rp[i + 1] {
                        if (ci[p] as usize) < i {
                            rc[k] = ci[p];
                            rv[k] = va[p];
                            k += 1;
                        }
                    }
                    // Insertion sort of the strict lower part (about 15 entries).
                    for a in 1..last {
                        let (cc, vv) = (rc[a], rv[a]);
                        let mut b = a;
                        while b > 0 && rc[b - 1] > cc {
                            rc[b] = rc[b - 1];
                            rv[b] = rv[b - 1];
                            b -= 1;
                        }
                        rc[b] = cc;
                        rv[b] = vv;
                    }
                    rc[last] = i as u32;
                    rv[last] = va[dp[i]];
                }
            }
        });
        Ok(())
    }

    /// Whether `groups` allows the parallel schedule for the pattern of `L` (see the module
    /// docs); if so, builds the separator-entry table of the interiors' backward sweep.
    fn check_groups(&mut self, groups: &RowGroups) -> bool {
        let n = self.n;
        if groups.len() < 2 || groups.rows() != n {
            return false;
        }
        let m = groups.n_interior();
        let sep_start = groups.bounds()[m];
        let l_ptr = &self.l_ptr;
        let l_col = &self.l_col;
        // Interior rows: lower columns in their own group; separator rows: in the interiors or in
        // their own group.
        let ok = (0..groups.len()).into_par_iter().all(|g| {
            let start = groups.bounds()[g];
            groups.range(g).all(|i| {
                l_col[l_ptr[i]..l_ptr[i + 1] - 1].iter().all(|&c| {
                    let c = c as usize;
                    c >= start || (g >= m && c < sep_start)
                })
            })
        });
        if !ok {
            return false;
        }
        // The separator entries of each interior column, for the interiors' gather.
        self.sep_ptr.clear();
        resize_with_headroom(&mut self.sep_ptr, sep_start + 1, 0);
        for i in sep_start..n {
            for &c in &l_col[l_ptr[i]..l_ptr[i + 1] - 1] {
                if (c as usize) < sep_start {
                    self.sep_ptr[c as usize + 1] += 1;
                }
            }
        }
        for i in 0..sep_start {
            self.sep_ptr[i + 1] += self.sep_ptr[i];
        }
        self.sep_entry.clear();
        resize_with_headroom(&mut self.sep_entry, self.sep_ptr[sep_start], (0, 0));
        let mut next = self.sep_ptr[..sep_start].to_vec();
        for i in sep_start..n {
            let row = l_ptr[i]..l_ptr[i + 1] - 1;
            for (p, &c) in row.clone().zip(&l_col[row]) {
                let c = c as usize;
                if c < sep_start {
                    self.sep_entry[next[c]] = (i as u32, p);
                    next[c] += 1;
                }
            }
        }
        true
    }

    /// Factorises the rows of one group; `done` holds the values and inverse diagonal of every
    /// earlier group's rows (read-only, indexed from row 0 / entry 0), `own` this group's.
    ///
    /// Row `i` is scattered into the dense work row `w` (zero outside the row's columns), so
    /// that `sum_{m < k} l_im l_km` is a gather over row `k` only: `sum_m w[m] l_km`.
    fn factor_rows(
        l_ptr: &[usize],
        l_col: &[u32],
        a_low: &[f64],
        alpha: f64,
        done: (&[f32], &[f64]),
        own: &mut GroupSlice<'_>,
        w: &mut [f64],
    ) -> Result<(), (usize, f64)> {
        let (done_vals, done_inv) = done;
        let base = l_ptr[own.rows.start];
        let row0 = own.rows.start;
        for i in own.rows.clone() {
            let s = l_ptr[i];
            let d = l_ptr[i + 1] - 1;
            let aii = a_low[d] * (1.0 + alpha);
            for p in s..d {
                let k = l_col[p] as usize;
                let (ks, kd) = (l_ptr[k], l_ptr[k + 1] - 1);
                // Columns of row k are all < k: w holds l_im for the columns m < k of row i
                // computed so far (and 0 elsewhere).
                let vals = if k >= row0 {
                    &own.vals[ks - base..kd - base]
                } else {
                    &done_vals[ks..kd]
                };
                let acc = sparse_dot(&l_col[ks..kd], vals, |c| w[c]);
                let inv_k = if k >= row0 {
                    own.inv_diag[k - row0]
                } else {
                    done_inv[k]
                };
                // Stored in single precision; the work row keeps the stored (rounded) value so
                // that later rows see exactly what the sweeps apply.
                let l = f64::from(((a_low[p] - acc) * inv_k) as f32);
                own.vals[p - base] = l as f32;
                w[k] = l;
            }
            let mut t = aii;
            for p in s..d {
                let v = f64::from(own.vals[p - base]);
                t -= v * v;
                w[l_col[p] as usize] = 0.0;
            }
            let min_pivot = PIVOT_EPS * aii;
            if t.is_nan() || t <= min_pivot || t.is_infinite() {
                return Err((i, t));
            }
            let l = t.sqrt();
            own.vals[d - base] = l as f32;
            own.inv_diag[i - row0] = 1.0 / l;
        }
        Ok(())
    }

    /// One factorisation attempt with shift `alpha` over the groups; on failure the first failed
    /// row in group order and its pivot.
    fn factor(&mut self, alpha: f64) -> Result<(), (usize, f64)> {
        let groups = &self.groups;
        let m = groups.n_interior();
        let (l_ptr, l_col, a_low) = (&self.l_ptr, &self.l_col, &self.a_low);
        let sep_row = groups.bounds()[m];
        let sep_entry = l_ptr[sep_row];
        let (int_vals, sep_vals) = self.l_val.split_at_mut(sep_entry);
        let (int_inv, sep_inv) = self.inv_diag.split_at_mut(sep_row);
        let n = self.n;
        // Group g's values and inverse diagonal start at entry l_ptr[bounds[g]], row bounds[g].
        let start = |g: usize| (l_ptr[groups.bounds()[g]], groups.bounds()[g]);
        let factor_group =
            |g: usize, vals: &mut [f32], inv_diag: &mut [f64], done: (&[f32], &[f64])| {
                let mut own = GroupSlice {
                    rows: groups.range(g),
                    vals,
                    inv_diag,
                };
                with_work_row(n, |w| {
                    Self::factor_rows(l_ptr, l_col, a_low, alpha, done, &mut own, w)
                })
            };
        // The interiors at once, then the separators (which read the interiors).
        try_for_each_piece(
            0..m,
            (&mut *int_vals, &mut *int_inv),
            &start,
            &|g, (v, d): (&mut [f32], &mut [f64])| factor_group(g, v, d, (&[], &[])),
        )?;
        let done = (&*int_vals, &*int_inv);
        try_for_each_piece(m..groups.len(), (sep_vals, sep_inv), &start, &|g,
                                                                           (v, d): (
            &mut [f32],
            &mut [f64],
        )| {
            factor_group(g, v, d, done)
        })
    }
}

thread_local! {
    /// Dense work row of the factorisation, one per thread (zero between rows).
    static WORK_ROW: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Runs `f` with this thread's dense work row of length at least `n`, all zero.
fn with_work_row<T>(n: usize, f: impl FnOnce(&mut [f64]) -> T) -> T {
    WORK_ROW.with(|cell| {
        let mut w = cell.borrow_mut();
        if w.len() < n {
            w.clear();
            w.resize(n, 0.0);
        }
        // `factor_rows` clears every entry it scatters before it returns, on success and on a
        // failed pivot alike.
        f(&mut w[..n])
    })
}

impl Preconditioner for Ic0 {
    fn name(&self) -> &'static str {
        "ic0"
    }

    fn setup(&mut self, op: &dyn LinearOperator) -> Result<(), SolverError> {
        self.ready = false;
        let csr = op
            .as_csr()
            .ok_or(SolverError::RequiresAssembledMatrix { who: "IC(0)" })?;
        self.n = csr.dim();
        self.copy_pattern(csr)?;
        if self.check_groups(csr.groups()) {
            self.groups.clone_from(csr.groups());
        } else {
            self.groups.set_single(self.n);
        }
        let mut alpha = 0.0;
        let mut attempt = 0;
        loop {
            match self.factor(alpha) {
                Ok(()) => break,
                Err((row, pivot)) => {
                    if attempt >= self.max_shift_attempts {
                        return Err(SolverError::Ic0Breakdown {
                            row,
                            pivot,
                            shift: alpha,
                        });
                    }
                    attempt += 1;
                    alpha = if alpha == 0.0 {
                        self.initial_shift.max(f64::EPSILON)
                    } else {
                        2.0 * alpha
                    };
                }
            }
        }
        self.shift = alpha;
        self.ready = true;
        Ok(())
    }

    fn dim(&self) -> Option<usize> {
        self.ready.then_some(self.n)
    }

    fn apply(&self, r: &[f64], z: &mut [f64]) {
        self.apply_k::<1>(r, z);
    }

    fn apply_multi(&self, r: &[f64], z: &mut [f64], k: usize) {
        match k {
            1 => self.apply_k::<1>(r, z),
            2 => self.apply_k::<2>(r, z),
            3 => self.apply_k::<3>(r, z),
            4 => self.apply_k::<4>(r, z),
            _ => super::precond::apply_multi_by_component(self, r, z, k),
        }
    }
}

#[cfg(test)]
mod tests;
