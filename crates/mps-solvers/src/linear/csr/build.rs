//! Building and refilling a [`CsrMatrix`]: the row-by-row [`CsrBuilder`], the row-parallel
//! constructors, the raw-array constructor with its checks, the in-place refill of an unchanged
//! pattern, and the normalisations (sorted rows, merged duplicate columns).

use super::{find_col, CsrMatrix, ROW_CHUNK};
use crate::linear::partition::RowGroups;
use crate::linear::SolverError;
use rayon::prelude::*;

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
    check_diagonal(row, diag)?;
    for &(c, v) in entries.iter() {
        check_entry(row, n, c, v)?;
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

/// A finite diagonal value `diag` of row `row`, else [`SolverError::NonFinite`].
fn check_diagonal(row: usize, diag: f64) -> Result<(), SolverError> {
    if diag.is_finite() {
        Ok(())
    } else {
        Err(SolverError::NonFinite {
            what: "matrix diagonal",
            index: row,
        })
    }
}

/// An off-diagonal entry `(c, v)` of row `row` in an `n x n` matrix: a column below `n`
/// ([`SolverError::IndexOutOfRange`]) and a finite value ([`SolverError::NonFinite`]).
fn check_entry(row: usize, n: usize, c: usize, v: f64) -> Result<(), SolverError> {
    if c >= n {
        return Err(SolverError::IndexOutOfRange { row, col: c, n });
    }
    if !v.is_finite() {
        return Err(SolverError::NonFinite {
            what: "matrix entry",
            index: row,
        });
    }
    Ok(())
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
        CsrMatrix::sorted_from_parts(n, row_ptr, col_idx, values, diag_pos),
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
        SolverError::check_dimension("rows pushed to CsrBuilder", self.n, self.rows_pushed())?;
        Ok(CsrMatrix::sorted_from_parts(
            self.n,
            self.row_ptr,
            self.col_idx,
            self.values,
            self.diag_pos,
        ))
    }
}

impl CsrMatrix {
    /// A matrix with sorted rows and one row group from its checked parts.
    fn sorted_from_parts(
        n: usize,
        row_ptr: Vec<usize>,
        col_idx: Vec<u32>,
        values: Vec<f64>,
        diag_pos: Vec<usize>,
    ) -> Self {
        Self {
            n,
            row_ptr,
            col_idx,
            values,
            diag_pos,
            sorted: true,
            groups: RowGroups::single(n),
        }
    }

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
        SolverError::check_dimension("row_ptr length (n + 1)", n + 1, row_ptr.len())?;
        SolverError::check_dimension(
            "values length (= col_idx length)",
            col_idx.len(),
            values.len(),
        )?;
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
        Ok(Self::sorted_from_parts(
            n, row_ptr, col_idx, values, diag_pos,
        ))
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
        SolverError::check_dimension("right-hand side", self.n, rhs.len())?;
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
                    check_diagonal(row, diag)?;
                    rv[diag_pos[row] - s] += diag;
                    for &(c, v) in buf.iter() {
                        check_entry(row, n, c, v)?;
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
}
