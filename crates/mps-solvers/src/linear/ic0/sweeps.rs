//! The triangular sweeps of [`Ic0`]: forward `L y = r` and backward `L^T z = y`, by row groups
//! in parallel (each group's own rows, then the separator rows in order), for one vector or `K`
//! interleaved vectors, with the partial-sum dot products that keep every vector bitwise equal to
//! its single-vector sweep.

use super::super::row_dot::sparse_dot_k;
use super::Ic0;
use mps_kernels::pieces::for_each_piece;

impl Ic0 {
    /// Forward sweep `L y = r` over the rows `rows` for `K` interleaved vectors; `y` holds the
    /// earlier groups' results (read) and receives this group's rows.
    #[inline]
    pub(super) fn forward_rows<const K: usize>(
        &self,
        rows: std::ops::Range<usize>,
        r: &[f64],
        y: &mut [f64],
    ) {
        for i in rows {
            let s = self.l_ptr[i];
            let d = self.l_ptr[i + 1] - 1;
            let sum = sparse_dot_k::<K, f32>(&self.l_col[s..d], &self.l_val[s..d], |c| {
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
    pub(super) fn backward_rows<const K: usize>(
        &self,
        rows: std::ops::Range<usize>,
        z: &mut [f64],
    ) {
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
    pub(super) fn apply_k<const K: usize>(&self, r: &[f64], z: &mut [f64]) {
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
    pub(super) fn forward_local<const K: usize>(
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
            let sum = sparse_dot_k::<K, f32>(&self.l_col[s..d], &self.l_val[s..d], y);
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
    pub(super) fn backward_local<const K: usize>(
        &self,
        rows: std::ops::Range<usize>,
        own: &mut [f64],
    ) {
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
