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

    /// Forward sweep `L y = r` over the rows `rows` for `K` interleaved vectors; `y` holds the
    /// earlier groups' results (read) and receives this group's rows.
    #[inline]
    fn forward_rows<const K: usize>(&self, rows: std::ops::Range<usize>, r: &[f64], y: &mut [f64]) {
        for i in rows {
            let s = self.l_ptr[i];
            let d = self.l_ptr[i + 1] - 1;
            let sum = sparse_dot_k::<K>(&self.l_col[s..d], &self.l_val[s..d], |c| {
                &y[c * K..c * K + K]
            });
            let inv = self.inv_diag[i];
            for q in 0..K {
                y[i * K + q] = (r[i * K + q] - sum[q]) * inv;
            }
        }
    }

    /// Backward sweep `L^T z = y` (column-oriented) over `rows` in reverse for `K` vectors; `z`
    /// holds `y` on entry. Scatters into the rows' lower columns.
    #[inline]
    fn backward_rows<const K: usize>(&self, rows: std::ops::Range<usize>, z: &mut [f64]) {
        for i in rows.rev() {
            let s = self.l_ptr[i];
            let d = self.l_ptr[i + 1] - 1;
            let inv = self.inv_diag[i];
            let mut zi = [0.0f64; K];
            for q in 0..K {
                zi[q] = z[i * K + q] * inv;
                z[i * K + q] = zi[q];
            }
            for p in s..d {
                let (l, j) = (f64::from(self.l_val[p]), self.l_col[p] as usize * K);
                for q in 0..K {
                    z[j + q] -= l * zi[q];
                }
            }
        }
    }

    /// `z = (L L^T)^{-1} r` for `K` interleaved vectors.
    fn apply_k<const K: usize>(&self, r: &[f64], z: &mut [f64]) {
        let groups = &self.groups;
        if groups.len() < 2 {
            self.forward_rows::<K>(0..self.n, r, z);
            self.backward_rows::<K>(0..self.n, z);
            return;
        }
        let m = groups.n_interior();
        let sep_row = groups.bounds()[m];
        // Group g's K interleaved values start at K bounds[g].
        let start = |g: usize| groups.bounds()[g] * K;
        // Forward: interiors in parallel (each reads only its own rows), then separators (read
        // the interiors and their own rows).
        {
            let (zi, zs) = z.split_at_mut(sep_row * K);
            for_each_piece(0..m, &mut *zi, &start, &|g, zg: &mut [f64]| {
                self.forward_local::<K>(groups.range(g), r, &[], zg)
            });
            let zi = &*zi;
            for_each_piece(m..groups.len(), zs, &start, &|g, zg: &mut [f64]| {
                self.forward_local::<K>(groups.range(g), r, zi, zg)
            });
        }
        // Backward: separators (their lower columns in the interiors are left to the interiors'
        // gather), then interiors with the separator entries of their columns gathered.
        {
            let (zi, zs) = z.split_at_mut(sep_row * K);
            for_each_piece(m..groups.len(), &mut *zs, &start, &|g, zg: &mut [f64]| {
                self.backward_local::<K>(groups.range(g), zg)
            });
            let zs = &*zs;
            for_each_piece(0..m, zi, &start, &|g, zg: &mut [f64]| {
                let rows = groups.range(g);
                let start = rows.start;
                for i in rows.clone() {
                    let mut acc = [0.0f64; K];
                    for &(j, p) in &self.sep_entry[self.sep_ptr[i]..self.sep_ptr[i + 1]] {
                        let (l, j) = (f64::from(self.l_val[p]), (j as usize - sep_row) * K);
                        for q in 0..K {
                            acc[q] += l * zs[j + q];
                        }
                    }
                    for q in 0..K {
                        zg[(i - start) * K + q] -= acc[q];
                    }
                }
                self.backward_local::<K>(rows, zg);
            });
        }
    }

    /// Forward sweep of one group whose values live in `own` (rows from `rows.start`); columns
    /// below `rows.start` are read from `done` (rows from 0).
    fn forward_local<const K: usize>(
        &self,
        rows: std::ops::Range<usize>,
        r: &[f64],
        done: &[f64],
        own: &mut [f64],
    ) {
        let start = rows.start;
        for i in rows {
            let s = self.l_ptr[i];
            let d = self.l_ptr[i + 1] - 1;
            let y = |c: usize| {
                if c >= start {
                    &own[(c - start) * K..(c - start) * K + K]
                } else {
                    &done[c * K..c * K + K]
                }
            };
            let sum = sparse_dot_k::<K>(&self.l_col[s..d], &self.l_val[s..d], y);
            let mut acc = [0.0f64; K];
            for q in 0..K {
                acc[q] = r[i * K + q] - sum[q];
            }
            let inv = self.inv_diag[i];
            for q in 0..K {
                own[(i - start) * K + q] = acc[q] * inv;
            }
        }
    }

    /// Backward sweep of one group in its own slice (rows from the group's first), scattering
    /// only into columns of the group itself (columns below the group's first row are skipped:
    /// the interiors gather them).
    fn backward_local<const K: usize>(&self, rows: std::ops::Range<usize>, own: &mut [f64]) {
        let start = rows.start;
        let offset = start;
        for i in rows.rev() {
            let s = self.l_ptr[i];
            let d = self.l_ptr[i + 1] - 1;
            let inv = self.inv_diag[i];
            let at = (i - offset) * K;
            let mut zi = [0.0f64; K];
            for q in 0..K {
                zi[q] = own[at + q] * inv;
                own[at + q] = zi[q];
            }
            for p in s..d {
                let c = self.l_col[p] as usize;
                if c < start {
                    continue;
                }
                let l = f64::from(self.l_val[p]);
                let j = (c - offset) * K;
                for q in 0..K {
                    own[j + q] -= l * zi[q];
                }
            }
        }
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

/// `sum_q vals[q] x(cols[q])` for `K` interleaved vectors (`x(c)` the `K` values of column
/// `c`), with four partial sums per vector added in the order of [`sparse_dot`] (so one vector
/// of a `K`-vector sweep equals the single-vector sweep bitwise).
#[inline]
fn sparse_dot_k<'a, const K: usize>(
    cols: &[u32],
    vals: &[f32],
    x: impl Fn(usize) -> &'a [f64],
) -> [f64; K] {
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

/// `sum_q x(cols[q]) vals[q]` with four partial sums (independent chains of additions, so that
/// the products of a row do not wait on each other: the IC(0) factorisation's row-times-row
/// products and the one-vector forward sweep), added in a fixed order.
#[inline]
fn sparse_dot(cols: &[u32], vals: &[f32], x: impl Fn(usize) -> f64) -> f64 {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linear::partition::SlabPartition;
    use crate::linear::{CsrBuilder, UnknownMap};

    #[test]
    fn ic0_is_exact_for_tridiagonal() {
        // IC(0) of a tridiagonal SPD matrix has no dropped fill: M = A up to the single-precision
        // storage of L.
        let n = 50;
        let mut b = CsrBuilder::new(n);
        for i in 0..n {
            let mut e = Vec::new();
            if i > 0 {
                e.push((i - 1, -1.0));
            }
            if i + 1 < n {
                e.push((i + 1, -1.0));
            }
            b.push_row(2.5, e).expect("row");
        }
        let a = b.finish().expect("matrix");
        let mut ic = Ic0::new();
        ic.setup(&a).expect("ic0");
        assert_eq!(ic.shift(), 0.0);
        let x: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let mut r = vec![0.0; n];
        a.spmv(&x, &mut r).expect("spmv");
        let mut z = vec![0.0; n];
        ic.apply(&r, &mut z);
        for i in 0..n {
            assert!((z[i] - x[i]).abs() < 1e-6, "{} vs {}", z[i], x[i]);
        }
    }

    /// A 2-D 9-point Laplacian on an `nx x ny` grid, unknowns numbered by `map`.
    fn grid_matrix(nx: usize, ny: usize, map: &UnknownMap) -> CsrMatrix {
        let at = |i: usize| (i % nx, i / nx);
        let unknown = |x: isize, y: isize| {
            (x >= 0 && y >= 0 && (x as usize) < nx && (y as usize) < ny)
                .then(|| map.unknown(y as usize * nx + x as usize))
                .flatten()
        };
        CsrMatrix::from_row_fn(map.n_unknowns(), |u| {
            let (x, y) = at(map.particle(u).expect("particle"));
            let mut e = Vec::new();
            for dy in -1..=1isize {
                for dx in -1..=1isize {
                    if (dx, dy) != (0, 0) {
                        if let Some(v) = unknown(x as isize + dx, y as isize + dy) {
                            e.push((v, -1.0));
                        }
                    }
                }
            }
            (8.5, e)
        })
        .expect("matrix")
        .with_groups(map.groups().clone())
        .expect("groups")
    }

    fn apply_on_threads(p: &Ic0, r: &[f64], k: usize, threads: usize) -> Vec<f64> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        let mut z = vec![0.0; r.len()];
        pool.install(|| p.apply_multi(r, &mut z, k));
        z
    }

    #[test]
    fn grouped_schedule_matches_sequential_and_any_thread_count() {
        let (nx, ny) = (160, 12);
        let pos: Vec<nalgebra::Vector2<f64>> = (0..nx * ny)
            .map(|i| nalgebra::Vector2::new((i % nx) as f64, (i / nx) as f64))
            .collect();
        let part = SlabPartition::slabs_of_size(&pos, |_| true, 1.5, 300);
        let map = UnknownMap::partitioned(&part, |_| true).expect("map");
        let a = grid_matrix(nx, ny, &map);
        assert!(a.groups().len() >= 3, "{:?}", a.groups());
        let seq = a
            .clone()
            .with_groups(RowGroups::single(a.dim()))
            .expect("groups");
        let (mut p_par, mut p_seq) = (Ic0::new(), Ic0::new());
        p_par.setup(&a).expect("grouped");
        p_seq.setup(&seq).expect("sequential");
        assert_eq!(p_par.parallel_groups(), a.groups().len());
        assert_eq!(p_seq.parallel_groups(), 1);
        // The factorisation is the sequential one, bitwise.
        assert_eq!(p_par.l_val, p_seq.l_val);
        let r: Vec<f64> = (0..a.dim() * 3)
            .map(|i| ((i * 7) % 13) as f64 - 6.0)
            .collect();
        let z1 = apply_on_threads(&p_par, &r, 3, 1);
        let z2 = apply_on_threads(&p_par, &r, 3, 2);
        let z_seq = apply_on_threads(&p_seq, &r, 3, 2);
        assert_eq!(z1, z2, "thread count changed the result");
        let scale = z_seq.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (a, b) in z1.iter().zip(&z_seq) {
            assert!((a - b).abs() <= 1e-12 * scale, "{a} vs {b}");
        }
        // One component of the multi-vector apply equals the single-vector apply.
        let r0: Vec<f64> = r.chunks(3).map(|c| c[1]).collect();
        let y = apply_on_threads(&p_par, &r0, 1, 2);
        for (u, v) in y.iter().zip(z1.chunks(3)) {
            assert_eq!(*u, v[1]);
        }
    }
}
