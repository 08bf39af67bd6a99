//! The compact (CSR) neighbour list that the searches produce and the operators read.

use crate::error::{check_len, check_radius, KernelError, Result};
use crate::pieces::resize_with_headroom;
use rayon::prelude::*;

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

/// Fills `offsets` (reused; length `rows + 1`) from row counts gathered in chunks: chunk `c`
/// covers rows `c * chunk_rows..` (every chunk but the last exactly `chunk_rows` of them),
/// `counts(chunk)` are its rows' entry counts and `total(c)` their sum. Returns the number
/// of entries. The chunks are filled in parallel, each from the totals of the chunks before it,
/// so the serial part is one pass over the chunks, not over the rows.
pub(crate) fn fill_offsets<C: Sync>(
    offsets: &mut Vec<usize>,
    chunks: &[C],
    chunk_rows: usize,
    counts: impl Fn(&C) -> &[usize] + Sync,
    total: impl Fn(usize) -> usize + Sync,
) -> usize {
    let rows: usize = chunks.iter().map(|c| counts(c).len()).sum();
    resize_with_headroom(offsets, rows + 1, 0);
    offsets[0] = 0;
    offsets[1..]
        .par_chunks_mut(chunk_rows.max(1))
        .zip(chunks.par_iter())
        .enumerate()
        .for_each(|(c, (out, chunk))| {
            let mut acc: usize = (0..c).map(&total).sum();
            for (o, &k) in out.iter_mut().zip(counts(chunk)) {
                acc += k;
                *o = acc;
            }
        });
    (0..chunks.len()).map(total).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunked_offsets_equal_the_serial_prefix_sum() {
        // 3 chunks of 4 rows and a last one of 2, with uneven counts.
        let chunks: Vec<Vec<usize>> = vec![
            vec![3, 0, 5, 1],
            vec![0, 0, 0, 0],
            vec![7, 2, 2, 9],
            vec![4, 1],
        ];
        let totals: Vec<usize> = chunks.iter().map(|c| c.iter().sum()).collect();
        let mut offsets = vec![99; 3];
        let total = fill_offsets(&mut offsets, &chunks, 4, |c| c.as_slice(), |c| totals[c]);
        let mut want = vec![0];
        for &c in chunks.iter().flatten() {
            want.push(want.last().unwrap() + c);
        }
        assert_eq!(offsets, want);
        assert_eq!(total, 34);
    }
}
