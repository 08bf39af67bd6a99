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
use super::row_dot::{sparse_dot, sparse_dot_k};
use super::SolverError;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use rayon::prelude::*;

mod build;

pub use build::CsrBuilder;
pub(crate) use build::{build_rows, check_index_range};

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

impl CsrMatrix {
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

    /// The same matrix with the row groups `groups` of its ordering (see
    /// [`RowGroups`]); [`SolverError::DimensionMismatch`] when they do not cover the `n` rows.
    pub fn with_groups(mut self, groups: RowGroups) -> Result<Self, SolverError> {
        SolverError::check_dimension("row groups", self.n, groups.rows())?;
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
        SolverError::check_dimension("diagonal output", self.n, out.len())?;
        for (o, &p) in out.iter_mut().zip(&self.diag_pos) {
            *o = self.values[p];
        }
        Ok(())
    }

    /// `y = A x`, row-parallel and deterministic (see the module docs).
    pub fn spmv(&self, x: &[f64], y: &mut [f64]) -> Result<(), SolverError> {
        SolverError::check_dimension("spmv input x", self.n, x.len())?;
        SolverError::check_dimension("spmv output y", self.n, y.len())?;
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
                *yi = sparse_dot(&ci[s..e], &va[s..e], |c| x[c]);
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
                // Generic width: each component's row product on its own, in the order of the
                // single-vector product (so this width too equals k single products bitwise).
                let (rp, ci, va) = (&self.row_ptr, &self.col_idx, &self.values);
                y.par_chunks_mut(ROW_CHUNK * k)
                    .enumerate()
                    .for_each(|(c, ys)| {
                        for (r, yr) in ys.chunks_mut(k).enumerate() {
                            let i = c * ROW_CHUNK + r;
                            let (s, e) = (rp[i], rp[i + 1]);
                            for (q, yq) in yr.iter_mut().enumerate() {
                                *yq = sparse_dot(&ci[s..e], &va[s..e], |j| x[j * k + q]);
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
                let (s, e) = (rp[i], rp[i + 1]);
                let acc = sparse_dot_k::<K, f64>(&ci[s..e], &va[s..e], |c| &x[c * K..c * K + K]);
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
mod tests;
