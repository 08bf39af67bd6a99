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
use mps_kernels::pieces::{resize_with_headroom, try_for_each_piece};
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

/// The neighbours `j` of row `i` that take part (`couples(j, r)`), with their distance and
/// finite coefficient `c_ij`; a non-finite coefficient is an error.
fn coupled_pairs<'a, S: StencilRows>(
    rows: &'a S,
    list: &'a NeighborList,
    i: usize,
    couples: &'a (impl Fn(usize, f64) -> bool + Sync),
) -> impl Iterator<Item = Result<(usize, f64, f64), SolverError>> + 'a {
    list.neighbors(i)
        .iter()
        .zip(list.neighbor_distances(i))
        .map(|(&j, &r)| (j as usize, r))
        .filter(move |&(j, r)| couples(j, r))
        .map(move |(j, r)| {
            let cij = rows.coefficient(i, j, r);
            if cij.is_finite() {
                Ok((j, r, cij))
            } else {
                Err(SolverError::NonFinite {
                    what: "stencil coefficient",
                    index: i,
                })
            }
        })
}

/// The storage of a task's rows: column indices, values, right-hand side.
type RowStorage<'a> = (&'a mut [u32], &'a mut [f64], &'a mut [f64]);

/// Runs `fill(rows, storage)` in parallel over the unknowns `0..nu` cut into tasks of
/// [`ROWS_PER_TASK`]: unknown `u` owns the `block` matrix rows from `row_ptr[u * block]` and `k`
/// right-hand-side values. The first error in row order is returned; nothing is allocated.
fn fill_tasks<F>(
    row_ptr: &[usize],
    (nu, block, k): (usize, usize, usize),
    storage: RowStorage<'_>,
    fill: &F,
) -> Result<(), SolverError>
where
    F: Fn(std::ops::Range<usize>, RowStorage<'_>) -> Result<(), SolverError> + Sync,
{
    let lo = |t: usize| (t * ROWS_PER_TASK).min(nu);
    try_for_each_piece(
        0..nu.div_ceil(ROWS_PER_TASK),
        storage,
        &|t| {
            let u = lo(t);
            (row_ptr[u * block], row_ptr[u * block], u * k)
        },
        &|t, piece| fill(lo(t)..lo(t + 1), piece),
    )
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
/// A particle that the map numbers but whose `columns` entry is `u32::MAX` gets a **held row**:
/// `(d_i + sum_j c_ij) phi_i = (d_i + sum_j c_ij) phi_known_i`, its diagonal alone (scaled as
/// its full row would be), so the solve returns its known value; the other rows treat it as
/// known. A caller keeps one numbering (and the preconditioner made for it) while particles
/// pass between unknown and known, as the pressure equation does when particles join or leave
/// the free surface.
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
    SolverError::check_dimension("column table", n, columns.len())?;
    SolverError::check_dimension("neighbour list rows", n, list.len())?;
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
    let (row_ptr, col_idx, values, diag_pos) = matrix.unsorted_storage(nu, map.groups(), 1);
    // Pass 1: row lengths (the diagonal plus the couplings to unknowns).
    row_ptr.clear();
    resize_with_headroom(row_ptr, nu + 1, 0);
    row_ptr[1..]
        .par_iter_mut()
        .with_min_len(ROWS_PER_TASK)
        .enumerate()
        .for_each(|(u, len)| {
            let i = to_particle[u] as usize;
            if to_unknown[i] == u32::MAX {
                *len = 1;
                return;
            }
            let range = list.row_range(i);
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
    resize_with_headroom(col_idx, nnz, 0);
    resize_with_headroom(values, nnz, 0.0);
    diag_pos.clear();
    diag_pos.extend_from_slice(&row_ptr[..nu]);
    rhs.clear();
    resize_with_headroom(rhs, nu * k, 0.0);
    // Pass 2: fill disjoint slices of rows.
    let row_ptr = &*row_ptr;
    fill_tasks(
        row_ptr,
        (nu, 1, k),
        (col_idx, values, rhs),
        &|urange, (c, v, r)| {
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
                let held = to_unknown[i] == u32::MAX;
                if held {
                    for pair in coupled_pairs(rows, list, i, &couples) {
                        diag += pair?.2;
                    }
                    for (q, &x) in known[i * k..(i + 1) * k].iter().enumerate() {
                        if !x.is_finite() {
                            return Err(SolverError::NonFinite {
                                what: "known (Dirichlet) value",
                                index: i,
                            });
                        }
                        rr[q] = diag * x;
                    }
                } else {
                    for pair in coupled_pairs(rows, list, i, &couples) {
                        let (j, _, cij) = pair?;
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
                }
                c[diag_at] = u as u32;
                v[diag_at] = diag;
            }
            Ok(())
        },
    )
}

/// Assembles the **pair-projected (central-force) block stencil** of `D` coupled components:
/// for every unknown particle `i` and component `a`,
///
/// ```text
/// d_i phi_i,a + sum_j c_ij e_ij,a (e_ij . (phi_i - phi_j)) = f_i,a
/// ```
///
/// with `e_ij = (x_j - x_i) / |x_j - x_i|`, i.e. the `D x D` pair block `c_ij e_ij e_ij^T` in
/// place of the scalar `c_ij` of [`assemble_stencil`]. The matrix keeps its symmetry and
/// (for `d_i > 0`) its definiteness. Row `u * D + a` is component `a` of unknown `u`; its
/// entries are the diagonal, the other components of the same particle, then `D` entries per
/// coupled unknown neighbour in neighbour-list order (unsorted). The row groups of the map are
/// scaled by `D`. `known` holds the `D` components of every particle (the Dirichlet values);
/// `rhs` receives `sum_{j known} c_ij e_ij (e_ij . phi_j)`, `n_unknowns * D` values. Arguments
/// and errors as [`assemble_stencil`].
pub fn assemble_central_stencil<S: StencilRows, const D: usize>(
    (map, columns): (&UnknownMap, Option<&[u32]>),
    (list, r_max): (&NeighborList, f64),
    positions: &[nalgebra::SVector<f64, D>],
    rows: &S,
    known: &[f64],
    matrix: &mut CsrMatrix,
    rhs: &mut Vec<f64>,
) -> Result<(), SolverError> {
    let columns = columns.unwrap_or(map.unknown_table());
    let n = map.n_particles();
    for (what, expected, found) in [
        ("column table", n, columns.len()),
        ("neighbour list rows", n, list.len()),
        ("positions", n, positions.len()),
        (
            "known (Dirichlet) values, D per particle",
            n * D,
            known.len(),
        ),
    ] {
        if expected != found {
            return Err(SolverError::DimensionMismatch {
                what,
                expected,
                found,
            });
        }
    }
    let nu = map.n_unknowns();
    let to_particle = map.particles();
    let (indices, distances) = (list.indices(), list.distances());
    let couples = |j: usize, r: f64| r < r_max && r > 0.0 && rows.participates(j);
    let (row_ptr, col_idx, values, diag_pos) = matrix.unsorted_storage(nu * D, map.groups(), D);
    // Pass 1: the coupled unknown neighbours of every unknown (each of its D rows holds
    // D (1 + m) entries), counted in the diagonal-position storage (overwritten below).
    let coupled = diag_pos;
    coupled.clear();
    resize_with_headroom(coupled, nu + 1, 0);
    coupled[1..]
        .par_iter_mut()
        .with_min_len(ROWS_PER_TASK)
        .enumerate()
        .for_each(|(u, m)| {
            let range = list.row_range(to_particle[u] as usize);
            *m = indices[range.clone()]
                .iter()
                .zip(&distances[range])
                .filter(|&(&j, &r)| columns[j as usize] != u32::MAX && couples(j as usize, r))
                .count();
        });
    row_ptr.clear();
    resize_with_headroom(row_ptr, nu * D + 1, 0);
    for u in 0..nu {
        let len = D * (1 + coupled[u + 1]);
        for a in 0..D {
            row_ptr[u * D + a + 1] = row_ptr[u * D + a] + len;
        }
    }
    let nnz = row_ptr[nu * D];
    resize_with_headroom(col_idx, nnz, 0);
    resize_with_headroom(values, nnz, 0.0);
    coupled.clear();
    coupled.extend_from_slice(&row_ptr[..nu * D]);
    rhs.clear();
    resize_with_headroom(rhs, nu * D, 0.0);
    // Pass 2: fill the D rows of disjoint groups of unknowns.
    let row_ptr = &*row_ptr;
    fill_tasks(
        row_ptr,
        (nu, D, D),
        (col_idx, values, rhs),
        &|urange, (c, v, r)| {
            let base = row_ptr[urange.start * D];
            for u in urange.clone() {
                let i = to_particle[u] as usize;
                let d = rows.diagonal(i);
                if !d.is_finite() {
                    return Err(SolverError::NonFinite {
                        what: "matrix diagonal",
                        index: i,
                    });
                }
                let first = row_ptr[u * D] - base;
                let len = row_ptr[u * D + 1] - row_ptr[u * D];
                // Entries past the diagonal block, the same in every row of this unknown.
                let mut at = D;
                let mut block = nalgebra::SMatrix::<f64, D, D>::zeros();
                let rr = &mut r[(u - urange.start) * D..(u - urange.start + 1) * D];
                for pair in coupled_pairs(rows, list, i, &couples) {
                    let (j, dist, cij) = pair?;
                    let e = (positions[j] - positions[i]) / dist;
                    let pair = (e * e.transpose()) * cij;
                    block += pair;
                    match columns[j] {
                        u32::MAX => {
                            let uj = nalgebra::SVector::<f64, D>::from_column_slice(
                                &known[j * D..(j + 1) * D],
                            );
                            if !uj.iter().all(|x| x.is_finite()) {
                                return Err(SolverError::NonFinite {
                                    what: "known (Dirichlet) value",
                                    index: j,
                                });
                            }
                            let f = pair * uj;
                            for a in 0..D {
                                rr[a] += f[a];
                            }
                        }
                        col => {
                            for a in 0..D {
                                let row = first + a * len;
                                for b in 0..D {
                                    c[row + at + b] = col * D as u32 + b as u32;
                                    v[row + at + b] = -pair[(a, b)];
                                }
                            }
                            at += D;
                        }
                    }
                }
                for a in 0..D {
                    let row = first + a * len;
                    let own = (u * D + a) as u32;
                    c[row] = own;
                    v[row] = d + block[(a, a)];
                    for (k, b) in (1..).zip((0..D).filter(|&b| b != a)) {
                        c[row + k] = (u * D + b) as u32;
                        v[row + k] = block[(a, b)];
                    }
                }
            }
            Ok(())
        },
    )
}

#[cfg(test)]
mod tests;
