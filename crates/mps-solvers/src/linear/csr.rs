//! Square compressed-sparse-row matrix with `u32` column indices.
//!
//! Storage: row `i` owns the entries `row_ptr[i]..row_ptr[i + 1]` of `col_idx` (column indices)
//! and `values`. Every row stores its diagonal entry (possibly zero), and its position is cached,
//! so the diagonal is available in `O(n)` for Jacobi and IC(0). Matrices built by
//! [`CsrMatrix::try_from_raw`], [`CsrBuilder`] and the row-function assemblers have strictly
//! increasing columns within each row ([`is_sorted`](CsrMatrix::is_sorted)); the stencil
//! assembler ([`assemble_stencil`](super::assemble_stencil)) stores each row as the diagonal
//! followed by the couplings in neighbour-list order, which costs no sort. Every operation works
//! on both layouts. A matrix may carry [`RowGroups`] (a domain-decomposition ordering) that the
//! IC(0) preconditioner uses for parallel work.
//!
//! The product `y = A x` ([`CsrMatrix::spmv`]) is row-parallel with rayon: each `y_i =
//! sum_k a_{i,c_k} x_{c_k}` is computed by one thread, summing the row's entries in storage order,
//! so the result does not depend on the number of threads.

use super::partition::RowGroups;
use super::SolverError;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use rayon::prelude::*;

/// Rows per rayon task in the row-parallel kernels.
const ROW_CHUNK: usize = 256;

/// Square sparse matrix in CSR form (`usize` row offsets, `u32` column indices, `f64` values),
/// with the diagonal stored in every row.
#[derive(Clone, Debug, PartialEq)]
pub struct CsrMatrix {
    n: usize,
    row_ptr: Vec<usize>,
    col_idx: Vec<u32>,
    values: Vec<f64>,
    diag_pos: Vec<usize>,
    sorted: bool,
    groups: RowGroups,
}

impl Default for CsrMatrix {
    fn default() -> Self {
        Self {
            n: 0,
            row_ptr: vec![0],
            col_idx: Vec::new(),
            values: Vec::new(),
            diag_pos: Vec::new(),
            sorted: true,
            groups: RowGroups::single(0),
        }
    }
}

/// Position of column `j` in the columns `cols` of a row: binary search on sorted rows, a linear
/// scan otherwise.
#[inline]
fn find_col(cols: &[u32], j: u32, sorted: bool) -> Option<usize> {
    if sorted {
        cols.binary_search(&j).ok()
    } else {
        cols.iter().position(|&c| c == j)
    }
}

/// Sorts one row's entries by column, sums duplicates (in their order of appearance), folds
/// entries on the diagonal into `diag` and appends the row, diagonal included, to `cols`/`vals`.
/// Returns the position of the diagonal entry in `cols`.
pub(crate) fn push_normalised_row(
    row: usize,
    n: usize,
    diag: f64,
    entries: &mut [(usize, f64)],
    cols: &mut Vec<u32>,
    vals: &mut Vec<f64>,
) -> Result<usize, SolverError> {
    if !diag.is_finite() {
        return Err(SolverError::NonFinite {
            what: "matrix diagonal",
            index: row,
        });
    }
    for &(c, v) in entries.iter() {
        if c >= n {
            return Err(SolverError::IndexOutOfRange { row, col: c, n });
        }
        if !v.is_finite() {
            return Err(SolverError::NonFinite {
                what: "matrix entry",
                index: row,
            });
        }
    }
    entries.sort_by_key(|e| e.0);
    let mut d = diag;
    let mut diag_pos = None;
    let mut k = 0;
    while k < entries.len() {
        let c = entries[k].0;
        let mut v = entries[k].1;
        k += 1;
        while k < entries.len() && entries[k].0 == c {
            v += entries[k].1;
            k += 1;
        }
        if c == row {
            d += v;
            continue;
        }
        if c > row && diag_pos.is_none() {
            diag_pos = Some(cols.len());
            cols.push(row as u32);
            vals.push(0.0);
        }
        cols.push(c as u32);
        vals.push(v);
    }
    let pos = match diag_pos {
        Some(p) => p,
        None => {
            cols.push(row as u32);
            vals.push(0.0);
            cols.len() - 1
        }
    };
    vals[pos] = d;
    Ok(pos)
}

/// Checks that `n` fits the `u32` column indices.
pub(crate) fn check_index_range(n: usize) -> Result<(), SolverError> {
    if n > u32::MAX as usize {
        Err(SolverError::IndexOverflow { n })
    } else {
        Ok(())
    }
}

/// Output of one chunk of rows built in parallel.
struct ChunkRows {
    lens: Vec<usize>,
    diag_local: Vec<usize>,
    cols: Vec<u32>,
    vals: Vec<f64>,
    rhs: Vec<f64>,
}

/// Row-parallel construction: `fill(row, buf)` pushes row `row`'s off-diagonal entries (column,
/// value) into the empty `buf` and returns `(diagonal, rhs_row)`. Rows are built in chunks of
/// [`ROW_CHUNK`] on the rayon pool and concatenated in order, so the result is deterministic; the
/// first error in row order is returned.
pub(crate) fn build_rows<F>(n: usize, fill: F) -> Result<(CsrMatrix, Vec<f64>), SolverError>
where
    F: Fn(usize, &mut Vec<(usize, f64)>) -> Result<(f64, f64), SolverError> + Sync,
{
    check_index_range(n)?;
    let n_chunks = n.div_ceil(ROW_CHUNK);
    let chunks: Vec<Result<ChunkRows, SolverError>> = (0..n_chunks)
        .into_par_iter()
        .map(|c| {
            let lo = c * ROW_CHUNK;
            let hi = (lo + ROW_CHUNK).min(n);
            let mut out = ChunkRows {
                lens: Vec::with_capacity(hi - lo),
                diag_local: Vec::with_capacity(hi - lo),
                cols: Vec::new(),
                vals: Vec::new(),
                rhs: Vec::with_capacity(hi - lo),
            };
            let mut buf = Vec::new();
            for row in lo..hi {
                buf.clear();
                let (diag, rhs) = fill(row, &mut buf)?;
                let before = out.cols.len();
                let pos =
                    push_normalised_row(row, n, diag, &mut buf, &mut out.cols, &mut out.vals)?;
                out.lens.push(out.cols.len() - before);
                out.diag_local.push(pos);
                out.rhs.push(rhs);
            }
            Ok(out)
        })
        .collect();
    let mut nnz = 0;
    for c in &chunks {
        match c {
            Ok(c) => nnz += c.cols.len(),
            Err(e) => return Err(e.clone()),
        }
    }
    let mut row_ptr = Vec::with_capacity(n + 1);
    row_ptr.push(0);
    let mut col_idx = Vec::with_capacity(nnz);
    let mut values = Vec::with_capacity(nnz);
    let mut diag_pos = Vec::with_capacity(n);
    let mut rhs = Vec::with_capacity(n);
    for c in chunks.into_iter().flatten() {
        let offset = col_idx.len();
        let mut end = offset;
        for (len, d) in c.lens.iter().zip(&c.diag_local) {
            end += len;
            row_ptr.push(end);
            diag_pos.push(offset + d);
        }
        col_idx.extend_from_slice(&c.cols);
        values.extend_from_slice(&c.vals);
        rhs.extend_from_slice(&c.rhs);
    }
    Ok((
        CsrMatrix {
            n,
            row_ptr,
            col_idx,
            values,
            diag_pos,
            sorted: true,
            groups: RowGroups::single(n),
        },
        rhs,
    ))
}

/// Row-by-row builder of a [`CsrMatrix`]: push the rows `0, 1, ..., n-1` in order, each as a
/// diagonal value plus off-diagonal `(column, value)` pairs in any order.
///
/// Duplicated columns are summed, a pair whose column equals the row is added to the diagonal,
/// and the diagonal is always stored.
#[derive(Clone, Debug)]
pub struct CsrBuilder {
    n: usize,
    row_ptr: Vec<usize>,
    col_idx: Vec<u32>,
    values: Vec<f64>,
    diag_pos: Vec<usize>,
    buf: Vec<(usize, f64)>,
}

impl CsrBuilder {
    /// A builder for an `n x n` matrix.
    pub fn new(n: usize) -> Self {
        Self::with_capacity(n, 0)
    }

    /// A builder for an `n x n` matrix with room for `nnz` stored entries.
    pub fn with_capacity(n: usize, nnz: usize) -> Self {
        let mut row_ptr = Vec::with_capacity(n + 1);
        row_ptr.push(0);
        Self {
            n,
            row_ptr,
            col_idx: Vec::with_capacity(nnz),
            values: Vec::with_capacity(nnz),
            diag_pos: Vec::with_capacity(n),
            buf: Vec::new(),
        }
    }

    /// Number of rows pushed so far (the index of the next row).
    pub fn rows_pushed(&self) -> usize {
        self.diag_pos.len()
    }

    /// Appends the next row: `a_ii = diagonal` plus the off-diagonal entries `a_ij`.
    ///
    /// Errors: more than `n` rows, a column `>= n`, a non-finite value.
    pub fn push_row<I>(&mut self, diagonal: f64, entries: I) -> Result<(), SolverError>
    where
        I: IntoIterator<Item = (usize, f64)>,
    {
        let row = self.rows_pushed();
        if row >= self.n {
            return Err(SolverError::DimensionMismatch {
                what: "rows pushed to CsrBuilder",
                expected: self.n,
                found: row + 1,
            });
        }
        check_index_range(self.n)?;
        self.buf.clear();
        self.buf.extend(entries);
        let pos = push_normalised_row(
            row,
            self.n,
            diagonal,
            &mut self.buf,
            &mut self.col_idx,
            &mut self.values,
        )?;
        self.diag_pos.push(pos);
        self.row_ptr.push(self.col_idx.len());
        Ok(())
    }

    /// Finishes the matrix; errors if fewer than `n` rows were pushed.
    pub fn finish(self) -> Result<CsrMatrix, SolverError> {
        if self.rows_pushed() != self.n {
            return Err(SolverError::DimensionMismatch {
                what: "rows pushed to CsrBuilder",
                expected: self.n,
                found: self.rows_pushed(),
            });
        }
        Ok(CsrMatrix {
            n: self.n,
            row_ptr: self.row_ptr,
            col_idx: self.col_idx,
            values: self.values,
            diag_pos: self.diag_pos,
            sorted: true,
            groups: RowGroups::single(self.n),
        })
    }
}

impl CsrMatrix {
    /// Builds an `n x n` matrix in parallel from a row function: `row_fn(i)` returns the diagonal
    /// `a_ii` and the off-diagonal pairs `(j, a_ij)` of row `i` (any order; duplicates summed,
    /// `j == i` added to the diagonal). The rows are computed on the rayon pool and concatenated in
    /// order, so the result is deterministic.
    pub fn from_row_fn<F, I>(n: usize, row_fn: F) -> Result<Self, SolverError>
    where
        F: Fn(usize) -> (f64, I) + Sync,
        I: IntoIterator<Item = (usize, f64)>,
    {
        build_rows(n, |row, buf| {
            let (diag, entries) = row_fn(row);
            buf.extend(entries);
            Ok((diag, 0.0))
        })
        .map(|(m, _)| m)
    }

    /// Builds a matrix from raw CSR arrays, checking every invariant: `row_ptr` has `n + 1`
    /// non-decreasing entries from 0 to `col_idx.len() == values.len()`, columns are `< n` and
    /// strictly increasing within each row, every row contains its diagonal, values are finite.
    pub fn try_from_raw(
        n: usize,
        row_ptr: Vec<usize>,
        col_idx: Vec<u32>,
        values: Vec<f64>,
    ) -> Result<Self, SolverError> {
        check_index_range(n)?;
        if row_ptr.len() != n + 1 {
            return Err(SolverError::DimensionMismatch {
                what: "row_ptr length (n + 1)",
                expected: n + 1,
                found: row_ptr.len(),
            });
        }
        if col_idx.len() != values.len() {
            return Err(SolverError::DimensionMismatch {
                what: "values length (= col_idx length)",
                expected: col_idx.len(),
                found: values.len(),
            });
        }
        if row_ptr[0] != 0 || row_ptr[n] != col_idx.len() {
            return Err(SolverError::InvalidStructure {
                reason: "row_ptr must start at 0 and end at nnz",
                row: 0,
            });
        }
        let mut diag_pos = Vec::with_capacity(n);
        for i in 0..n {
            let (s, e) = (row_ptr[i], row_ptr[i + 1]);
            if s > e || e > col_idx.len() {
                return Err(SolverError::InvalidStructure {
                    reason: "row_ptr must be non-decreasing",
                    row: i,
                });
            }
            let cols = &col_idx[s..e];
            if cols.windows(2).any(|w| w[0] >= w[1]) {
                return Err(SolverError::InvalidStructure {
                    reason: "column indices must be strictly increasing within a row",
                    row: i,
                });
            }
            if let Some(&c) = cols.last() {
                if c as usize >= n {
                    return Err(SolverError::IndexOutOfRange {
                        row: i,
                        col: c as usize,
                        n,
                    });
                }
            }
            match cols.binary_search(&(i as u32)) {
                Ok(p) => diag_pos.push(s + p),
                Err(_) => {
                    return Err(SolverError::InvalidStructure {
                        reason: "every row must store its diagonal entry",
                        row: i,
                    })
                }
            }
            if let Some(k) = values[s..e].iter().position(|v| !v.is_finite()) {
                return Err(SolverError::NonFinite {
                    what: "matrix entry",
                    index: s + k,
                });
            }
        }
        Ok(Self {
            n,
            row_ptr,
            col_idx,
            values,
            diag_pos,
            sorted: true,
            groups: RowGroups::single(n),
        })
    }

    /// Whether the columns of every row are strictly increasing (else each row is its diagonal
    /// followed by the couplings in neighbour order).
    pub fn is_sorted(&self) -> bool {
        self.sorted
    }

    /// The row groups of the ordering (one group unless assembled over a partitioned
    /// [`UnknownMap`](super::UnknownMap)).
    pub fn groups(&self) -> &RowGroups {
        &self.groups
    }

    /// Sums the entries of equal columns within each row (the couplings of a particle and a
    /// periodic image of the same unknown), keeping the first occurrence's position order.
    /// Sequential; only needed after assemblies whose column map is not one-to-one.
    pub fn merge_duplicate_columns(&mut self) {
        let mut out = 0;
        let mut start = 0;
        for i in 0..self.n {
            let end = self.row_ptr[i + 1];
            let row_start = out;
            for p in start..end {
                let (c, v) = (self.col_idx[p], self.values[p]);
                match self.col_idx[row_start..out].iter().position(|&x| x == c) {
                    Some(q) => self.values[row_start + q] += v,
                    None => {
                        self.col_idx[out] = c;
                        self.values[out] = v;
                        if c as usize == i {
                            self.diag_pos[i] = out;
                        }
                        out += 1;
                    }
                }
            }
            start = end;
            self.row_ptr[i + 1] = out;
        }
        self.col_idx.truncate(out);
        self.values.truncate(out);
    }

    /// A copy with the columns of every row sorted (the matrix itself when already sorted), for
    /// consumers that need sorted rows (faer's sparse Cholesky).
    pub fn to_sorted(&self) -> CsrMatrix {
        let mut m = self.clone();
        if self.sorted {
            return m;
        }
        let mut row: Vec<(u32, f64)> = Vec::new();
        for i in 0..self.n {
            let (s, e) = (self.row_ptr[i], self.row_ptr[i + 1]);
            row.clear();
            row.extend(
                self.col_idx[s..e]
                    .iter()
                    .copied()
                    .zip(self.values[s..e].iter().copied()),
            );
            row.sort_unstable_by_key(|e| e.0);
            for (k, (c, v)) in row.iter().enumerate() {
                m.col_idx[s + k] = *c;
                m.values[s + k] = *v;
                if *c as usize == i {
                    m.diag_pos[i] = s + k;
                }
            }
        }
        m.sorted = true;
        m
    }

    /// The same matrix with the row groups `groups` of its ordering (see
    /// [`RowGroups`]); [`SolverError::DimensionMismatch`] when they do not cover the `n` rows.
    pub fn with_groups(mut self, groups: RowGroups) -> Result<Self, SolverError> {
        if groups.rows() != self.n {
            return Err(SolverError::DimensionMismatch {
                what: "row groups",
                expected: self.n,
                found: groups.rows(),
            });
        }
        self.groups = groups;
        Ok(self)
    }

    /// The storage for in-place assembly of an unsorted matrix: dimension, row offsets, columns,
    /// values, diagonal positions and the row groups; sets the layout to unsorted. The caller
    /// must leave every invariant but the column order intact.
    #[allow(clippy::type_complexity)]
    pub(crate) fn unsorted_storage(
        &mut self,
        n: usize,
        groups: &RowGroups,
        scale: usize,
    ) -> (
        &mut Vec<usize>,
        &mut Vec<u32>,
        &mut Vec<f64>,
        &mut Vec<usize>,
    ) {
        self.n = n;
        self.sorted = false;
        self.groups.set_scaled(groups, scale, n);
        (
            &mut self.row_ptr,
            &mut self.col_idx,
            &mut self.values,
            &mut self.diag_pos,
        )
    }

    /// Number of rows (= number of columns).
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Number of stored entries (diagonal included).
    pub fn nnz(&self) -> usize {
        self.col_idx.len()
    }

    /// Row offsets (`n + 1` entries).
    pub fn row_ptr(&self) -> &[usize] {
        &self.row_ptr
    }

    /// Column indices of all stored entries, row by row.
    pub fn col_idx(&self) -> &[u32] {
        &self.col_idx
    }

    /// Values of all stored entries, row by row.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Mutable values, for refilling an unchanged pattern in place (the pattern stays fixed).
    pub fn values_mut(&mut self) -> &mut [f64] {
        &mut self.values
    }

    /// Position of each row's diagonal entry in [`values`](Self::values).
    pub fn diag_positions(&self) -> &[usize] {
        &self.diag_pos
    }

    /// Columns and values of row `i`, or `None` if `i >= n`.
    pub fn row(&self, i: usize) -> Option<(&[u32], &[f64])> {
        if i >= self.n {
            return None;
        }
        let (s, e) = (self.row_ptr[i], self.row_ptr[i + 1]);
        Some((&self.col_idx[s..e], &self.values[s..e]))
    }

    /// The entry `a_ij` (0 when not stored, `None` when out of range).
    pub fn get(&self, i: usize, j: usize) -> Option<f64> {
        let (cols, vals) = self.row(i)?;
        if j >= self.n {
            return None;
        }
        Some(match find_col(cols, j as u32, self.sorted) {
            Some(p) => vals[p],
            None => 0.0,
        })
    }

    /// Writes the diagonal `a_ii` into `out` (length `n`).
    pub fn diagonal_into(&self, out: &mut [f64]) -> Result<(), SolverError> {
        if out.len() != self.n {
            return Err(SolverError::DimensionMismatch {
                what: "diagonal output",
                expected: self.n,
                found: out.len(),
            });
        }
        for (o, &p) in out.iter_mut().zip(&self.diag_pos) {
            *o = self.values[p];
        }
        Ok(())
    }

    /// `y = A x`, row-parallel and deterministic (see the module docs).
    pub fn spmv(&self, x: &[f64], y: &mut [f64]) -> Result<(), SolverError> {
        if x.len() != self.n {
            return Err(SolverError::DimensionMismatch {
                what: "spmv input x",
                expected: self.n,
                found: x.len(),
            });
        }
        if y.len() != self.n {
            return Err(SolverError::DimensionMismatch {
                what: "spmv output y",
                expected: self.n,
                found: y.len(),
            });
        }
        self.spmv_unchecked(x, y);
        Ok(())
    }

    /// `y = A x` for `x`, `y` of length `n` (guaranteed by the caller; a shorter `x` panics).
    pub(crate) fn spmv_unchecked(&self, x: &[f64], y: &mut [f64]) {
        let rp = &self.row_ptr;
        let ci = &self.col_idx;
        let va = &self.values;
        let kernel = |i0: usize, ys: &mut [f64]| {
            for (k, yi) in ys.iter_mut().enumerate() {
                let i = i0 + k;
                let (s, e) = (rp[i], rp[i + 1]);
                let mut acc = 0.0;
                for (c, v) in ci[s..e].iter().zip(&va[s..e]) {
                    acc += v * x[*c as usize];
                }
                *yi = acc;
            }
        };
        if self.n < 4 * ROW_CHUNK {
            kernel(0, y);
        } else {
            y.par_chunks_mut(ROW_CHUNK)
                .enumerate()
                .for_each(|(c, ys)| kernel(c * ROW_CHUNK, ys));
        }
    }

    /// `Y = A X` for `k` interleaved vectors (`x[i * k + c]` is component `c` of row `i`), reading
    /// the matrix once for all of them; `k` from 1 to 4 use unrolled kernels. Row-parallel and
    /// deterministic like [`spmv`](Self::spmv).
    pub fn spmv_multi(&self, x: &[f64], y: &mut [f64], k: usize) -> Result<(), SolverError> {
        for (what, len) in [("spmv input X", x.len()), ("spmv output Y", y.len())] {
            if len != self.n * k {
                return Err(SolverError::DimensionMismatch {
                    what,
                    expected: self.n * k,
                    found: len,
                });
            }
        }
        self.spmv_multi_unchecked(x, y, k);
        Ok(())
    }

    /// [`spmv_multi`](Self::spmv_multi) for lengths guaranteed by the caller.
    pub(crate) fn spmv_multi_unchecked(&self, x: &[f64], y: &mut [f64], k: usize) {
        match k {
            1 => self.spmv_unchecked(x, y),
            2 => self.spmv_k::<2>(x, y),
            3 => self.spmv_k::<3>(x, y),
            4 => self.spmv_k::<4>(x, y),
            _ => {
                // Generic width: one pass per row over the k components.
                let (rp, ci, va) = (&self.row_ptr, &self.col_idx, &self.values);
                y.par_chunks_mut(ROW_CHUNK * k)
                    .enumerate()
                    .for_each(|(c, ys)| {
                        for (r, yr) in ys.chunks_mut(k).enumerate() {
                            let i = c * ROW_CHUNK + r;
                            yr.fill(0.0);
                            for p in rp[i]..rp[i + 1] {
                                let (v, j) = (va[p], ci[p] as usize * k);
                                for (q, yq) in yr.iter_mut().enumerate() {
                                    *yq += v * x[j + q];
                                }
                            }
                        }
                    });
            }
        }
    }

    fn spmv_k<const K: usize>(&self, x: &[f64], y: &mut [f64]) {
        let (rp, ci, va) = (&self.row_ptr, &self.col_idx, &self.values);
        let kernel = |i0: usize, ys: &mut [f64]| {
            for (r, yr) in ys.chunks_exact_mut(K).enumerate() {
                let i = i0 + r;
                let mut acc = [0.0f64; K];
                for p in rp[i]..rp[i + 1] {
                    let v = va[p];
                    let j = ci[p] as usize * K;
                    let xj = &x[j..j + K];
                    for q in 0..K {
                        acc[q] += v * xj[q];
                    }
                }
                yr.copy_from_slice(&acc);
            }
        };
        if self.n < 4 * ROW_CHUNK {
            kernel(0, y);
        } else {
            y.par_chunks_mut(ROW_CHUNK * K)
                .enumerate()
                .for_each(|(c, ys)| kernel(c * ROW_CHUNK, ys));
        }
    }

    /// Refills the values of an unchanged pattern in parallel: row `i` is zeroed and then gets
    /// `a_ii = diagonal` plus the pairs `(j, a_ij)` from `row_fn(i)` (duplicates summed, `j == i`
    /// added to the diagonal). A column not in the stored pattern is
    /// [`SolverError::PatternMismatch`]; after an error the values are unspecified (rebuild the
    /// matrix).
    pub fn refill<F, I>(&mut self, row_fn: F) -> Result<(), SolverError>
    where
        F: Fn(usize) -> (f64, I) + Sync,
        I: IntoIterator<Item = (usize, f64)>,
    {
        let mut rhs = vec![0.0; self.n];
        self.refill_rows(&mut rhs, |row, buf| {
            let (diag, entries) = row_fn(row);
            buf.extend(entries);
            Ok((diag, 0.0))
        })
    }

    /// Row-parallel refill used by [`refill`](Self::refill) and re-assembly: `fill(row, buf)` pushes
    /// the off-diagonal pairs into the empty `buf` and returns `(diagonal, rhs_row)`; `rhs_row` is
    /// written to `rhs[row]`.
    pub(crate) fn refill_rows<F>(&mut self, rhs: &mut [f64], fill: F) -> Result<(), SolverError>
    where
        F: Fn(usize, &mut Vec<(usize, f64)>) -> Result<(f64, f64), SolverError> + Sync,
    {
        if rhs.len() != self.n {
            return Err(SolverError::DimensionMismatch {
                what: "right-hand side",
                expected: self.n,
                found: rhs.len(),
            });
        }
        let n = self.n;
        let row_ptr = &self.row_ptr;
        let col_idx = &self.col_idx;
        let diag_pos = &self.diag_pos;
        let sorted = self.sorted;
        // Cut `values` and `rhs` into the disjoint pieces owned by each chunk of rows.
        let n_chunks = n.div_ceil(ROW_CHUNK);
        let mut pieces: Vec<(usize, &mut [f64], &mut [f64])> = Vec::with_capacity(n_chunks);
        let mut rest_v: &mut [f64] = &mut self.values;
        let mut rest_r: &mut [f64] = rhs;
        for c in 0..n_chunks {
            let lo = c * ROW_CHUNK;
            let hi = (lo + ROW_CHUNK).min(n);
            let (v, tail_v) = std::mem::take(&mut rest_v).split_at_mut(row_ptr[hi] - row_ptr[lo]);
            let (r, tail_r) = std::mem::take(&mut rest_r).split_at_mut(hi - lo);
            rest_v = tail_v;
            rest_r = tail_r;
            pieces.push((lo, v, r));
        }
        let results: Vec<Result<(), SolverError>> = pieces
            .into_par_iter()
            .map(|(lo, vals, rhs)| {
                let base = row_ptr[lo];
                let mut buf = Vec::new();
                for (k, rhs_k) in rhs.iter_mut().enumerate() {
                    let row = lo + k;
                    let (s, e) = (row_ptr[row], row_ptr[row + 1]);
                    let cols = &col_idx[s..e];
                    let rv = &mut vals[s - base..e - base];
                    rv.fill(0.0);
                    buf.clear();
                    let (diag, r) = fill(row, &mut buf)?;
                    if !diag.is_finite() {
                        return Err(SolverError::NonFinite {
                            what: "matrix diagonal",
                            index: row,
                        });
                    }
                    rv[diag_pos[row] - s] += diag;
                    for &(c, v) in buf.iter() {
                        if c >= n {
                            return Err(SolverError::IndexOutOfRange { row, col: c, n });
                        }
                        if !v.is_finite() {
                            return Err(SolverError::NonFinite {
                                what: "matrix entry",
                                index: row,
                            });
                        }
                        match find_col(cols, c as u32, sorted) {
                            Some(p) => rv[p] += v,
                            None => return Err(SolverError::PatternMismatch { row, col: c }),
                        }
                    }
                    *rhs_k = r;
                }
                Ok(())
            })
            .collect();
        results.into_iter().collect()
    }

    /// Largest asymmetry `max_ij |a_ij - a_ji|` (an entry missing on one side counts as 0).
    pub fn max_asymmetry(&self) -> f64 {
        (0..self.n)
            .into_par_iter()
            .with_min_len(ROW_CHUNK)
            .map(|i| {
                let (s, e) = (self.row_ptr[i], self.row_ptr[i + 1]);
                let mut worst = 0.0f64;
                for (c, v) in self.col_idx[s..e].iter().zip(&self.values[s..e]) {
                    let j = *c as usize;
                    if j == i {
                        continue;
                    }
                    let (sj, ej) = (self.row_ptr[j], self.row_ptr[j + 1]);
                    let t = match find_col(&self.col_idx[sj..ej], i as u32, self.sorted) {
                        Some(p) => self.values[sj + p],
                        None => 0.0,
                    };
                    worst = worst.max((v - t).abs());
                }
                worst
            })
            .reduce(|| 0.0, f64::max)
    }

    /// Largest absolute stored value `max_ij |a_ij|`.
    pub fn max_abs(&self) -> f64 {
        self.values.iter().fold(0.0f64, |m, v| m.max(v.abs()))
    }

    /// Whether `|a_ij - a_ji| <= rel_tol * max |a|` for all `i, j`.
    pub fn is_symmetric(&self, rel_tol: f64) -> bool {
        self.max_asymmetry() <= rel_tol * self.max_abs()
    }

    /// Converts to a faer column-major sparse matrix (a transposition of the CSR arrays, columns
    /// sorted), e.g. for faer's direct solvers or other faer algorithms.
    pub fn to_faer(&self) -> SparseColMat<usize, f64> {
        let n = self.n;
        let nnz = self.nnz();
        let mut col_ptr = vec![0usize; n + 1];
        for &c in &self.col_idx {
            col_ptr[c as usize + 1] += 1;
        }
        for j in 0..n {
            col_ptr[j + 1] += col_ptr[j];
        }
        let mut next = col_ptr.clone();
        let mut row_idx = vec![0usize; nnz];
        let mut vals = vec![0.0; nnz];
        for i in 0..n {
            for p in self.row_ptr[i]..self.row_ptr[i + 1] {
                let j = self.col_idx[p] as usize;
                row_idx[next[j]] = i;
                vals[next[j]] = self.values[p];
                next[j] += 1;
            }
        }
        // Rows were visited in increasing order, so each column's row indices are sorted: the
        // invariants checked by `new_checked` hold by construction.
        SparseColMat::new(
            SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx),
            vals,
        )
    }

    /// Dense copy (for tests and small systems).
    pub fn to_dense(&self) -> nalgebra::DMatrix<f64> {
        let mut m = nalgebra::DMatrix::zeros(self.n, self.n);
        for i in 0..self.n {
            for p in self.row_ptr[i]..self.row_ptr[i + 1] {
                m[(i, self.col_idx[p] as usize)] += self.values[p];
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> CsrMatrix {
        let mut b = CsrBuilder::new(3);
        b.push_row(4.0, [(1, -1.0), (2, -0.5), (1, -1.0)])
            .expect("row 0");
        b.push_row(4.0, [(0, -2.0), (1, 1.0)]).expect("row 1");
        b.push_row(3.0, [(0, -0.5)]).expect("row 2");
        b.finish().expect("matrix")
    }

    #[test]
    fn builder_sorts_merges_and_stores_diagonal() {
        let a = small();
        assert_eq!(a.row_ptr(), &[0, 3, 5, 7]);
        assert_eq!(a.col_idx(), &[0, 1, 2, 0, 1, 0, 2]);
        assert_eq!(a.values(), &[4.0, -2.0, -0.5, -2.0, 5.0, -0.5, 3.0]);
        assert_eq!(a.get(1, 1), Some(5.0));
        assert_eq!(a.get(2, 1), Some(0.0));
        assert_eq!(a.get(3, 1), None);
        assert!(a.is_symmetric(0.0));
        let mut y = vec![0.0; 3];
        a.spmv(&[1.0, 2.0, 3.0], &mut y).expect("spmv");
        assert_eq!(y, vec![4.0 - 4.0 - 1.5, -2.0 + 10.0, -0.5 + 9.0]);
        assert!(a.spmv(&[1.0], &mut y).is_err());
    }

    #[test]
    fn builder_errors() {
        let mut b = CsrBuilder::new(2);
        assert!(matches!(
            b.push_row(1.0, [(2, 1.0)]),
            Err(SolverError::IndexOutOfRange { .. })
        ));
        assert!(matches!(
            b.push_row(f64::NAN, []),
            Err(SolverError::NonFinite { .. })
        ));
        b.push_row(1.0, []).expect("row");
        assert!(b.clone().finish().is_err());
        b.push_row(1.0, []).expect("row");
        assert!(b.push_row(1.0, []).is_err());
    }

    #[test]
    fn raw_roundtrip_and_validation() {
        let a = small();
        let b = CsrMatrix::try_from_raw(
            3,
            a.row_ptr().to_vec(),
            a.col_idx().to_vec(),
            a.values().to_vec(),
        )
        .expect("valid");
        assert_eq!(a, b);
        assert!(CsrMatrix::try_from_raw(2, vec![0, 1, 2], vec![1, 0], vec![1.0, 1.0]).is_err());
        assert!(CsrMatrix::try_from_raw(2, vec![0, 1, 2], vec![0, 2], vec![1.0, 1.0]).is_err());
    }

    #[test]
    fn refill_keeps_pattern() {
        let mut a = small();
        a.refill(|i| {
            (
                10.0 + i as f64,
                if i == 0 { vec![(2, 7.0)] } else { vec![] },
            )
        })
        .expect("refill");
        assert_eq!(a.get(0, 0), Some(10.0));
        assert_eq!(a.get(0, 2), Some(7.0));
        assert_eq!(a.get(0, 1), Some(0.0));
        assert_eq!(a.get(2, 2), Some(12.0));
        let err = a.refill(|i| (1.0, if i == 1 { vec![(2, 1.0)] } else { vec![] }));
        assert_eq!(err, Err(SolverError::PatternMismatch { row: 1, col: 2 }));
    }

    #[test]
    fn faer_conversion_matches_dense() {
        let a = small();
        let f = a.to_faer();
        let dense = a.to_dense();
        let fd = f.to_dense();
        for i in 0..3 {
            for j in 0..3 {
                assert_eq!(fd[(i, j)], dense[(i, j)]);
            }
        }
    }

    #[test]
    fn parallel_build_equals_sequential() {
        let n = 5000;
        let row = |i: usize| {
            let mut e = Vec::new();
            if i > 0 {
                e.push((i - 1, -1.0));
            }
            if i + 1 < n {
                e.push((i + 1, -1.0));
            }
            (2.5, e)
        };
        let a = CsrMatrix::from_row_fn(n, row).expect("parallel");
        let mut b = CsrBuilder::new(n);
        for i in 0..n {
            let (d, e) = row(i);
            b.push_row(d, e).expect("row");
        }
        assert_eq!(a, b.finish().expect("sequential"));
    }
}
