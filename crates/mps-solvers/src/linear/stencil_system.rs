//! Assembly of an MPS M-matrix stencil straight from a neighbour list, in place, without sorting.
//!
//! The implicit MPS systems (viscous prediction, pressure Poisson equation, implicit heat) share
//! one form: for every unknown particle `i`,
//!
//! ```text
//! (d_i + sum_j c_ij) phi_i - sum_{j unknown} c_ij phi_j = f_i + sum_{j known} c_ij phi_j
//! ```
//!
//! with pair coefficients `c_ij = c_ji >= 0` (the Laplacian weights times a harmonic-mean
//! coefficient) over the neighbours `j` that take part, and a diagonal term `d_i >= 0` (mass,
//! compressibility). [`assemble_stencil`] evaluates the coefficients once per pair and writes
//! each row as its diagonal followed by the couplings in neighbour-list order (an unsorted
//! [`CsrMatrix`], which every solver accepts), together with the Dirichlet contributions
//! `sum_{j known} c_ij phi_j` of `k` interleaved known fields (the `D` velocity components at
//! once). Rows are numbered by the [`UnknownMap`], whose row groups the matrix inherits. Two
//! parallel passes (count, fill); storage is reused between calls.

use super::{CsrMatrix, SolverError, UnknownMap};
use mps_kernels::NeighborList;
use rayon::prelude::*;

/// Rows per parallel task.
const ROWS_PER_TASK: usize = 256;

/// What a stencil row needs to know about the particles (see [`assemble_stencil`]).
pub trait StencilRows: Sync {
    /// Diagonal term `d_i >= 0` of particle `i` (e.g. `rho_i / dt`, or a compressibility term).
    fn diagonal(&self, i: usize) -> f64;
    /// Whether neighbour `j` takes part in the stencil at all (neither diagonal nor coupling
    /// otherwise; e.g. dummy particles in the pressure equation).
    fn participates(&self, j: usize) -> bool;
    /// Pair coefficient `c_ij >= 0` of particles `i`, `j` at distance `r` (m), `r < r_max`.
    fn coefficient(&self, i: usize, j: usize, r: f64) -> f64;
}

/// Known (Dirichlet) values: `components` values per particle, interleaved (`values[j * k + c]`).
#[derive(Debug, Clone, Copy)]
pub struct KnownValues<'a> {
    /// The values, `components` per particle.
    pub values: &'a [f64],
    /// Number of components `k` (1 for a scalar, `D` for the velocity).
    pub components: usize,
}

/// Assembles the reduced system of the module docs into `matrix` and the Dirichlet part of the
/// right-hand side into `rhs` (`n_unknowns * k` values, component `c` of row `u` at `u * k + c`).
///
/// `list` must hold the current pair distances (an exact list, e.g. filtered from a Verlet list
/// at the current positions); pairs at `r >= r_max` are skipped. `columns[j]` is the unknown a
/// coupling to particle `j` goes to (`u32::MAX`: `j` is known); `None` takes
/// [`map.unknown_table()`](UnknownMap::unknown_table), but a periodic image couples to its
/// source's unknown. `known` holds `k` values per particle (entries of particles with a column
/// are ignored).
///
/// # Errors
/// [`SolverError::DimensionMismatch`] for inconsistent lengths, [`SolverError::NonFinite`] for
/// a non-finite diagonal, coefficient or known value (the first in row order).
pub fn assemble_stencil<S: StencilRows>(
    (map, columns): (&UnknownMap, Option<&[u32]>),
    (list, r_max): (&NeighborList, f64),
    rows: &S,
    known: KnownValues<'_>,
    matrix: &mut CsrMatrix,
    rhs: &mut Vec<f64>,
) -> Result<(), SolverError> {
    let (known, k) = (known.values, known.components);
    let columns = columns.unwrap_or(map.unknown_table());
    let n = map.n_particles();
    if columns.len() != n {
        return Err(SolverError::DimensionMismatch {
            what: "column table",
            expected: n,
            found: columns.len(),
        });
    }
    if list.len() != n {
        return Err(SolverError::DimensionMismatch {
            what: "neighbour list rows",
            expected: n,
            found: list.len(),
        });
    }
    if k == 0 || known.len() != n * k {
        return Err(SolverError::DimensionMismatch {
            what: "known (Dirichlet) values, k per particle",
            expected: n * k.max(1),
            found: known.len(),
        });
    }
    let nu = map.n_unknowns();
    let to_unknown = columns;
    let to_particle = map.particles();
    let (indices, distances) = (list.indices(), list.distances());
    let couples = |j: usize, r: f64| r < r_max && rows.participates(j);
    let (row_ptr, col_idx, values, diag_pos) = matrix.unsorted_storage(nu, map.groups().clone());
    // Pass 1: row lengths (the diagonal plus the couplings to unknowns).
    row_ptr.clear();
    row_ptr.resize(nu + 1, 0);
    row_ptr[1..]
        .par_iter_mut()
        .with_min_len(ROWS_PER_TASK)
        .enumerate()
        .for_each(|(u, len)| {
            let range = list.row_range(to_particle[u] as usize);
            *len = 1 + indices[range.clone()]
                .iter()
                .zip(&distances[range])
                .filter(|&(&j, &r)| to_unknown[j as usize] != u32::MAX && couples(j as usize, r))
                .count();
        });
    for u in 0..nu {
        row_ptr[u + 1] += row_ptr[u];
    }
    let nnz = row_ptr[nu];
    col_idx.resize(nnz, 0);
    values.resize(nnz, 0.0);
    diag_pos.clear();
    diag_pos.extend_from_slice(&row_ptr[..nu]);
    rhs.clear();
    rhs.resize(nu * k, 0.0);
    // Pass 2: fill disjoint slices of rows.
    let row_ptr = &*row_ptr;
    let mut pieces = Vec::with_capacity(nu.div_ceil(ROWS_PER_TASK));
    let (mut cols, mut vals, mut rh) = (
        col_idx.as_mut_slice(),
        values.as_mut_slice(),
        rhs.as_mut_slice(),
    );
    for lo in (0..nu).step_by(ROWS_PER_TASK) {
        let hi = (lo + ROWS_PER_TASK).min(nu);
        let len = row_ptr[hi] - row_ptr[lo];
        let (c, c_rest) = std::mem::take(&mut cols).split_at_mut(len);
        let (v, v_rest) = std::mem::take(&mut vals).split_at_mut(len);
        let (r, r_rest) = std::mem::take(&mut rh).split_at_mut((hi - lo) * k);
        cols = c_rest;
        vals = v_rest;
        rh = r_rest;
        pieces.push((lo..hi, c, v, r));
    }
    let results: Vec<Result<(), SolverError>> = pieces
        .into_par_iter()
        .map(|(urange, c, v, r)| {
            let base = row_ptr[urange.start];
            for u in urange.clone() {
                let i = to_particle[u] as usize;
                let mut at = row_ptr[u] - base;
                let diag_at = at;
                at += 1;
                let mut diag = rows.diagonal(i);
                if !diag.is_finite() {
                    return Err(SolverError::NonFinite {
                        what: "matrix diagonal",
                        index: i,
                    });
                }
                let rr = &mut r[(u - urange.start) * k..(u - urange.start + 1) * k];
                let range = list.row_range(i);
                for (&j, &dist) in indices[range.clone()].iter().zip(&distances[range]) {
                    let j = j as usize;
                    if !couples(j, dist) {
                        continue;
                    }
                    let cij = rows.coefficient(i, j, dist);
                    if !cij.is_finite() {
                        return Err(SolverError::NonFinite {
                            what: "stencil coefficient",
                            index: i,
                        });
                    }
                    diag += cij;
                    match to_unknown[j] {
                        u32::MAX => {
                            let kv = &known[j * k..(j + 1) * k];
                            for (q, &x) in kv.iter().enumerate() {
                                if !x.is_finite() {
                                    return Err(SolverError::NonFinite {
                                        what: "known (Dirichlet) value",
                                        index: j,
                                    });
                                }
                                rr[q] += cij * x;
                            }
                        }
                        uj => {
                            c[at] = uj;
                            v[at] = -cij;
                            at += 1;
                        }
                    }
                }
                c[diag_at] = u as u32;
                v[diag_at] = diag;
            }
            Ok(())
        })
        .collect();
    results.into_iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linear::{assemble, UnknownMap};
    use mps_kernels::{regular_lattice, NeighborSearch};
    use nalgebra::Vector2;

    struct Unit<'a> {
        dummy: &'a [bool],
    }
    impl StencilRows for Unit<'_> {
        fn diagonal(&self, i: usize) -> f64 {
            0.5 + (i % 3) as f64
        }
        fn participates(&self, j: usize) -> bool {
            !self.dummy[j]
        }
        fn coefficient(&self, i: usize, j: usize, r: f64) -> f64 {
            (2.1 / r - 1.0) * (1.0 + ((i + j) % 5) as f64)
        }
    }

    #[test]
    fn matches_the_row_function_assembly() {
        let pos = regular_lattice::<2>([12, 9], 1.0, Vector2::zeros()).expect("lattice");
        let list = NeighborSearch::<2>::new(2.1)
            .expect("search")
            .build(&pos)
            .expect("list");
        let n = pos.len();
        let dummy: Vec<bool> = (0..n).map(|i| i % 17 == 0).collect();
        let unknown: Vec<bool> = (0..n).map(|i| !dummy[i] && i % 7 != 0).collect();
        let map = UnknownMap::from_mask(&unknown).expect("map");
        let rows = Unit { dummy: &dummy };
        let known: Vec<f64> = (0..n * 2).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut m = CsrMatrix::default();
        let mut rhs = Vec::new();
        let known_values = KnownValues {
            values: &known,
            components: 2,
        };
        assemble_stencil(
            (&map, None),
            (&list, 2.1),
            &rows,
            known_values,
            &mut m,
            &mut rhs,
        )
        .expect("fast");
        for c in 0..2 {
            let known_c: Vec<f64> = (0..n).map(|i| known[i * 2 + c]).collect();
            let (reference, rhs_ref) = assemble(
                n,
                &map,
                |i| {
                    let mut d = rows.diagonal(i);
                    let mut e = Vec::new();
                    for (&j, &r) in list.neighbors(i).iter().zip(list.neighbor_distances(i)) {
                        let j = j as usize;
                        if r < 2.1 && rows.participates(j) {
                            let cij = rows.coefficient(i, j, r);
                            d += cij;
                            e.push((j, -cij));
                        }
                    }
                    (d, e)
                },
                &known_c,
            )
            .expect("reference");
            assert!(!m.is_sorted());
            for u in 0..map.n_unknowns() {
                for v in 0..map.n_unknowns() {
                    let (a, b) = (m.get(u, v).expect("in"), reference.get(u, v).expect("in"));
                    assert!(
                        (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                        "{u} {v}: {a} {b}"
                    );
                }
                assert!((rhs[u * 2 + c] - rhs_ref[u]).abs() <= 1e-12 * rhs_ref[u].abs().max(1.0));
            }
        }
    }
}
