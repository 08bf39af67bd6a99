//! Assembly of particle stencils into a system over the true unknowns only.
//!
//! An MPS implicit step has, per particle `i`, an equation `d_i phi_i + sum_j a_ij phi_j = f_i`
//! (pressure Poisson, implicit viscosity, implicit heat). Some particles carry known values
//! (Dirichlet): free-surface particles with `P = 0`, wall and tool particles with prescribed
//! velocity. Instead of identity rows, the system is reduced to the unknowns: with `U` the unknown
//! particles and `K` the known ones,
//!
//! ```text
//! A_UU phi_U = f_U - A_UK phi_K
//! ```
//!
//! so the matrix keeps the symmetry and definiteness of the stencil restricted to `U`, and the
//! Dirichlet couplings `a_ij phi_j` (j in K) are subtracted on the right-hand side.

use super::csr::{build_rows, check_index_range};
use super::partition::{RowGroups, SlabPartition, MAX_SLABS};
use super::{CsrMatrix, SolverError};
use mps_kernels::pieces::resize_with_headroom;
use rayon::prelude::*;

/// Marker for "no unknown" in [`UnknownMap`]'s particle table.
const NONE: u32 = u32::MAX;

/// Bijection between the unknown particles and the unknown indices `0..n_unknowns`; particles
/// without an unknown are known (Dirichlet) particles. The unknowns are numbered in increasing
/// particle order ([`from_fn`](Self::from_fn)), or group by group of a [`SlabPartition`]
/// ([`partitioned`](Self::partitioned), increasing particle order inside each group), which
/// lets the IC(0) preconditioner work on the groups in parallel.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct UnknownMap {
    to_unknown: Vec<u32>,
    to_particle: Vec<u32>,
    groups: RowGroups,
}

impl UnknownMap {
    /// Map from a mask: particle `i` is an unknown iff `is_unknown[i]`.
    pub fn from_mask(is_unknown: &[bool]) -> Result<Self, SolverError> {
        Self::from_fn(is_unknown.len(), |i| is_unknown[i])
    }

    /// Map over `n_particles` particles where particle `i` is an unknown iff `is_unknown(i)`.
    pub fn from_fn(
        n_particles: usize,
        is_unknown: impl Fn(usize) -> bool,
    ) -> Result<Self, SolverError> {
        if n_particles >= NONE as usize {
            return Err(SolverError::IndexOverflow { n: n_particles });
        }
        let mut to_unknown = vec![NONE; n_particles];
        let mut to_particle = Vec::new();
        for (i, t) in to_unknown.iter_mut().enumerate() {
            if is_unknown(i) {
                *t = to_particle.len() as u32;
                to_particle.push(i as u32);
            }
        }
        let groups = RowGroups::single(to_particle.len());
        Ok(Self {
            to_unknown,
            to_particle,
            groups,
        })
    }

    /// Map over the particles of `partition` where particle `i` is an unknown iff
    /// `is_unknown(i)`, numbered group by group (interiors, then separators; increasing particle
    /// order inside a group). The groups are recorded in [`groups`](Self::groups).
    pub fn partitioned(
        partition: &SlabPartition,
        is_unknown: impl Fn(usize) -> bool,
    ) -> Result<Self, SolverError> {
        let mut map = Self::default();
        map.repartition(partition, is_unknown)?;
        Ok(map)
    }

    /// [`partitioned`](Self::partitioned) into `self`, reusing its storage (the implicit solves
    /// renumber their unknowns every step and allocate nothing for it).
    pub fn repartition(
        &mut self,
        partition: &SlabPartition,
        is_unknown: impl Fn(usize) -> bool,
    ) -> Result<(), SolverError> {
        let n_particles = partition.len();
        if n_particles >= NONE as usize {
            return Err(SolverError::IndexOverflow { n: n_particles });
        }
        let ng = partition.n_groups();
        // Group sizes, then their bounds (at most 2 MAX_SLABS - 1 groups).
        let mut bounds = [0usize; 2 * MAX_SLABS];
        for i in (0..n_particles).filter(|&i| is_unknown(i)) {
            bounds[partition.group(i) + 1] += 1;
        }
        for g in 0..ng {
            bounds[g + 1] += bounds[g];
        }
        let mut next = bounds;
        self.to_unknown.clear();
        self.to_unknown.resize(n_particles, NONE);
        self.to_particle.clear();
        resize_with_headroom(&mut self.to_particle, bounds[ng], 0);
        for (i, t) in self.to_unknown.iter_mut().enumerate() {
            if is_unknown(i) {
                let slot = &mut next[partition.group(i)];
                *t = *slot as u32;
                self.to_particle[*slot] = i as u32;
                *slot += 1;
            }
        }
        if !self
            .groups
            .set_bounds(&bounds[..=ng], partition.n_interior())
        {
            self.groups.set_single(self.to_particle.len());
        }
        Ok(())
    }

    /// Row groups of the unknowns (one group unless built by [`partitioned`](Self::partitioned)).
    pub fn groups(&self) -> &RowGroups {
        &self.groups
    }

    /// Unknown index of every particle, `u32::MAX` for known particles.
    pub fn unknown_table(&self) -> &[u32] {
        &self.to_unknown
    }

    /// Whether the unknowns are exactly the particles `active` of `n` (in whatever order).
    pub fn numbers_exactly(&self, n: usize, active: impl Fn(usize) -> bool) -> bool {
        self.to_unknown.len() == n && (0..n).all(|i| (self.to_unknown[i] != NONE) == active(i))
    }

    /// Whether every particle `active` of `n` is an unknown (others may be too).
    pub fn numbers_all(&self, n: usize, active: impl Fn(usize) -> bool) -> bool {
        self.to_unknown.len() == n && (0..n).all(|i| !active(i) || self.to_unknown[i] != NONE)
    }

    /// Every particle is an unknown.
    pub fn all(n_particles: usize) -> Result<Self, SolverError> {
        Self::from_fn(n_particles, |_| true)
    }

    /// Number of particles.
    pub fn n_particles(&self) -> usize {
        self.to_unknown.len()
    }

    /// Number of unknowns (the dimension of the assembled system).
    pub fn n_unknowns(&self) -> usize {
        self.to_particle.len()
    }

    /// Unknown index of particle `i`, `None` if it is known (Dirichlet) or out of range.
    pub fn unknown(&self, particle: usize) -> Option<usize> {
        match self.to_unknown.get(particle) {
            Some(&u) if u != NONE => Some(u as usize),
            _ => None,
        }
    }

    /// Particle of unknown `u`, `None` if out of range.
    pub fn particle(&self, unknown: usize) -> Option<usize> {
        self.to_particle.get(unknown).map(|&p| p as usize)
    }

    /// Particle indices of the unknowns, in unknown order.
    pub fn particles(&self) -> &[u32] {
        &self.to_particle
    }

    /// `unknowns[u] = particle_values[particle(u)]`, e.g. the previous step's field as warm start.
    pub fn gather(&self, particle_values: &[f64], unknowns: &mut [f64]) -> Result<(), SolverError> {
        self.check_lengths(particle_values.len(), unknowns.len())?;
        for (x, &p) in unknowns.iter_mut().zip(&self.to_particle) {
            *x = particle_values[p as usize];
        }
        Ok(())
    }

    /// `particle_values[particle(u)] = unknowns[u]` (known particles are left untouched).
    pub fn scatter(
        &self,
        unknowns: &[f64],
        particle_values: &mut [f64],
    ) -> Result<(), SolverError> {
        self.check_lengths(particle_values.len(), unknowns.len())?;
        for (x, &p) in unknowns.iter().zip(&self.to_particle) {
            particle_values[p as usize] = *x;
        }
        Ok(())
    }

    fn check_lengths(&self, n_particles: usize, n_unknowns: usize) -> Result<(), SolverError> {
        SolverError::check_dimension("particle field", self.n_particles(), n_particles)?;
        SolverError::check_dimension("unknown vector", self.n_unknowns(), n_unknowns)?;
        Ok(())
    }
}

/// Checks the particle count and the known-value field.
fn check_inputs(n_particles: usize, map: &UnknownMap, known: &[f64]) -> Result<(), SolverError> {
    SolverError::check_dimension("UnknownMap particle count", n_particles, map.n_particles())?;
    SolverError::check_dimension("known (Dirichlet) values", n_particles, known.len())?;
    check_index_range(map.n_unknowns())
}

/// Evaluates the stencil of unknown `u`: pushes the couplings to unknowns (unknown indexing) into
/// `buf` and returns `(diagonal, -sum_{j known} a_ij known_j)`.
fn fill_row<F, I>(
    map: &UnknownMap,
    known: &[f64],
    row_fn: &F,
    u: usize,
    buf: &mut Vec<(usize, f64)>,
) -> Result<(f64, f64), SolverError>
where
    F: Fn(usize) -> (f64, I),
    I: IntoIterator<Item = (usize, f64)>,
{
    let n = map.n_particles();
    let i = map.to_particle[u] as usize;
    let (diag, entries) = row_fn(i);
    let mut rhs = 0.0;
    for (j, a) in entries {
        if j >= n {
            return Err(SolverError::IndexOutOfRange { row: i, col: j, n });
        }
        if !a.is_finite() {
            return Err(SolverError::NonFinite {
                what: "stencil coefficient",
                index: i,
            });
        }
        match map.to_unknown[j] {
            NONE => {
                let k = known[j];
                if !k.is_finite() {
                    return Err(SolverError::NonFinite {
                        what: "known (Dirichlet) value",
                        index: j,
                    });
                }
                rhs -= a * k;
            }
            uj => buf.push((uj as usize, a)),
        }
    }
    Ok((diag, rhs))
}

/// Assembles the reduced system `A_UU phi_U = f_U - A_UK phi_K` of a particle stencil.
///
/// `row_fn(i)` is called (in parallel, on the rayon pool) for every unknown particle `i` and returns
/// the diagonal coefficient `d_i` and the couplings `(j, a_ij)` in **particle** indexing (any order,
/// duplicates summed; `j == i` is added to the diagonal). Couplings to unknowns become matrix
/// entries; a coupling to a known particle `j` contributes `-a_ij * known_values[j]` to the
/// right-hand side. `known_values` has one entry per particle (entries of unknown particles are
/// ignored). Returns the matrix over the unknowns (row/column `u` = unknown `u` of `map`) and the
/// right-hand-side contribution `-A_UK phi_K` (add the source term `f_U` to it). No identity rows
/// are created. The result is deterministic.
pub fn assemble<F, I>(
    n_particles: usize,
    map: &UnknownMap,
    row_fn: F,
    known_values: &[f64],
) -> Result<(CsrMatrix, Vec<f64>), SolverError>
where
    F: Fn(usize) -> (f64, I) + Sync,
    I: IntoIterator<Item = (usize, f64)>,
{
    check_inputs(n_particles, map, known_values)?;
    build_rows(map.n_unknowns(), |u, buf| {
        fill_row(map, known_values, &row_fn, u, buf)
    })
}

/// Re-assembles into an existing matrix whose pattern is unchanged (same map and same couplings,
/// e.g. another time step of a fixed-neighbour problem): the values are refilled in place and the
/// Dirichlet contribution is written to `rhs` (length `n_unknowns`). A coupling outside the stored
/// pattern is [`SolverError::PatternMismatch`] (then call [`assemble`] again).
pub fn reassemble<F, I>(
    matrix: &mut CsrMatrix,
    map: &UnknownMap,
    row_fn: F,
    known_values: &[f64],
    rhs: &mut [f64],
) -> Result<(), SolverError>
where
    F: Fn(usize) -> (f64, I) + Sync,
    I: IntoIterator<Item = (usize, f64)>,
{
    check_inputs(map.n_particles(), map, known_values)?;
    SolverError::check_dimension(
        "matrix dimension (n_unknowns)",
        map.n_unknowns(),
        matrix.dim(),
    )?;
    matrix.refill_rows(rhs, |u, buf| fill_row(map, known_values, &row_fn, u, buf))
}

/// Only the Dirichlet right-hand-side contribution `rhs_u = -sum_{j known} a_ij known_values[j]`
/// (e.g. for the second and third velocity component with the same matrix).
pub fn dirichlet_rhs<F, I>(
    map: &UnknownMap,
    row_fn: F,
    known_values: &[f64],
    rhs: &mut [f64],
) -> Result<(), SolverError>
where
    F: Fn(usize) -> (f64, I) + Sync,
    I: IntoIterator<Item = (usize, f64)>,
{
    check_inputs(map.n_particles(), map, known_values)?;
    SolverError::check_dimension("right-hand side", map.n_unknowns(), rhs.len())?;
    rhs.par_iter_mut()
        .with_min_len(256)
        .enumerate()
        .try_for_each_init(Vec::new, |buf, (u, r)| {
            buf.clear();
            *r = fill_row(map, known_values, &row_fn, u, buf)?.1;
            Ok(())
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_roundtrip() {
        let map = UnknownMap::from_mask(&[true, false, true, true, false]).expect("map");
        assert_eq!(map.n_unknowns(), 3);
        assert_eq!(map.unknown(1), None);
        assert_eq!(map.unknown(3), Some(2));
        assert_eq!(map.particle(1), Some(2));
        assert_eq!(map.unknown(9), None);
        let field = [1.0, 2.0, 3.0, 4.0, 5.0];
        let mut u = [0.0; 3];
        map.gather(&field, &mut u).expect("gather");
        assert_eq!(u, [1.0, 3.0, 4.0]);
        let mut out = [0.0; 5];
        map.scatter(&u, &mut out).expect("scatter");
        assert_eq!(out, [1.0, 0.0, 3.0, 4.0, 0.0]);
        assert!(map.gather(&field[..4], &mut u).is_err());
    }

    #[test]
    fn dirichlet_moves_to_rhs() {
        // 1-D chain 0-1-2-3-4, particles 0 and 4 known.
        let map = UnknownMap::from_fn(5, |i| i != 0 && i != 4).expect("map");
        let row = |i: usize| {
            let mut e = Vec::new();
            if i > 0 {
                e.push((i - 1, -1.0));
            }
            if i < 4 {
                e.push((i + 1, -1.0));
            }
            (2.0, e)
        };
        let known = [3.0, 0.0, 0.0, 0.0, 5.0];
        let (a, rhs) = assemble(5, &map, row, &known).expect("assemble");
        assert_eq!(a.dim(), 3);
        assert_eq!(rhs, vec![3.0, 0.0, 5.0]);
        assert_eq!(a.get(0, 0), Some(2.0));
        assert_eq!(a.get(0, 1), Some(-1.0));
        assert_eq!(a.get(0, 2), Some(0.0));
        let mut a2 = a.clone();
        let mut rhs2 = vec![0.0; 3];
        reassemble(&mut a2, &map, row, &[1.0, 0.0, 0.0, 0.0, 1.0], &mut rhs2).expect("re");
        assert_eq!(a2, a);
        assert_eq!(rhs2, vec![1.0, 0.0, 1.0]);
        let mut rhs3 = vec![0.0; 3];
        dirichlet_rhs(&map, row, &known, &mut rhs3).expect("rhs");
        assert_eq!(rhs3, rhs);
        assert!(matches!(
            assemble(5, &map, |_| (1.0, vec![(7, 1.0)]), &known),
            Err(SolverError::IndexOutOfRange { .. })
        ));
        assert!(assemble(4, &map, row, &known).is_err());
    }
}
