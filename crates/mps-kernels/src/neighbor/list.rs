//! The compact (CSR) neighbour list that the searches produce and the operators read.

use crate::error::{check_len, check_radius, KernelError, Result};

/// A compact neighbour list: for particle `i`, its neighbours `j != i` with `|x_j - x_i| <= radius`
/// are `indices[offsets[i]..offsets[i + 1]]`, and `distances[k] = |x_j - x_i|` (m) for the same `k`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NeighborList {
    pub(super) radius: f64,
    pub(super) offsets: Vec<usize>,
    pub(super) indices: Vec<u32>,
    pub(super) distances: Vec<f64>,
    /// Periods (m) of a periodic search, one per axis (0 = not periodic); empty otherwise.
    pub(super) periods: Vec<f64>,
}

impl NeighborList {
    /// Search radius the list was built with (m).
    pub fn radius(&self) -> f64 {
        self.radius
    }
    /// Number of particles (rows).
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }
    /// `true` when the list has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Total number of stored (directed) pairs `i -> j`.
    pub fn num_pairs(&self) -> usize {
        self.indices.len()
    }
    /// Row offsets, length `len() + 1`.
    pub fn offsets(&self) -> &[usize] {
        &self.offsets
    }
    /// Neighbour indices of all rows, concatenated.
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }
    /// Pair distances (m), aligned with [`indices`](Self::indices).
    pub fn distances(&self) -> &[f64] {
        &self.distances
    }
    /// Range of row `i` in [`indices`](Self::indices) and [`distances`](Self::distances).
    #[inline]
    pub fn row_range(&self, i: usize) -> std::ops::Range<usize> {
        self.offsets[i]..self.offsets[i + 1]
    }
    /// Neighbours of particle `i`.
    #[inline]
    pub fn neighbors(&self, i: usize) -> &[u32] {
        &self.indices[self.row_range(i)]
    }
    /// Distances (m) from particle `i` to each of its neighbours.
    #[inline]
    pub fn neighbor_distances(&self, i: usize) -> &[f64] {
        &self.distances[self.row_range(i)]
    }
    /// The periods `L_k` (m, 0 on non-periodic axes) when the list was built in a periodic box
    /// ([`NeighborSearch::with_periodic`](crate::NeighborSearch::with_periodic)): its distances are minimum-image distances, and
    /// [`OperatorContext`](crate::OperatorContext) uses minimum-image displacements on it.
    /// `None` for a non-periodic list.
    pub fn periods(&self) -> Option<&[f64]> {
        (!self.periods.is_empty()).then_some(&self.periods[..])
    }
    /// Largest neighbour count of any row.
    pub fn max_row_len(&self) -> usize {
        self.offsets
            .windows(2)
            .map(|w| w[1] - w[0])
            .max()
            .unwrap_or(0)
    }
    /// Takes the storage out (leaving an empty list), for reuse by a rebuild.
    pub(crate) fn take_parts(&mut self) -> (Vec<usize>, Vec<u32>, Vec<f64>, Vec<f64>) {
        (
            std::mem::take(&mut self.offsets),
            std::mem::take(&mut self.indices),
            std::mem::take(&mut self.distances),
            std::mem::take(&mut self.periods),
        )
    }

    /// A list from parts built consistently by this crate (no checks).
    pub(crate) fn from_trusted_parts(
        radius: f64,
        offsets: Vec<usize>,
        indices: Vec<u32>,
        distances: Vec<f64>,
        periods: Vec<f64>,
    ) -> Self {
        Self {
            radius,
            offsets,
            indices,
            distances,
            periods,
        }
    }

    /// Builds a list from raw CSR parts, checking their consistency.
    pub fn from_parts(
        radius: f64,
        offsets: Vec<usize>,
        indices: Vec<u32>,
        distances: Vec<f64>,
    ) -> Result<Self> {
        check_radius("search radius", radius)?;
        let n = offsets.len().saturating_sub(1);
        let ok = !offsets.is_empty()
            && offsets[0] == 0
            && offsets.windows(2).all(|w| w[0] <= w[1])
            && offsets[n] == indices.len()
            && indices.iter().all(|&j| (j as usize) < n);
        if !ok {
            return Err(KernelError::InvalidParameter {
                name: "offsets/indices",
                value: format!("{} offsets, {} indices", offsets.len(), indices.len()),
                hint: "offsets must start at 0, be non-decreasing, end at indices.len(), and every index must be < the row count",
            });
        }
        check_len("distances", indices.len(), distances.len())?;
        Ok(Self {
            radius,
            offsets,
            indices,
            distances,
            periods: Vec::new(),
        })
    }
}
