//! A Verlet (skin) neighbour list: built with radius `cutoff + skin` and reused while no
//! particle has moved more than `skin / 2` since the build, so that most time steps pay only a
//! displacement check instead of a search.
//!
//! Correctness: two particles closer than `cutoff` now were closer than `cutoff + skin` at the
//! build if each moved at most `skin / 2`, so the list still contains every pair within
//! `cutoff`. Operators recompute distances from the current positions and the weight vanishes
//! beyond `r_e <= cutoff`, so the extra pairs cost time, not accuracy. The stored
//! [`NeighborList::distances`] are those of the last build.
//!
//! In a periodic box ([`VerletNeighbors::with_periodic`]) displacements are minimum-image
//! displacements, so a particle wrapped back into the box does not count as having moved `L`.

use crate::error::{check_radius, KernelError, Result};
use crate::neighbor::{fill_offsets, NeighborList, NeighborSearch};
use crate::periodic::PeriodicBox;
use crate::pieces::{copy_into, equal_slices, for_each_piece, resize_with_headroom};
use crate::select::select_within;
use nalgebra::SVector;
use rayon::prelude::*;

/// A neighbour list kept valid for `cutoff` (m) under motion, rebuilt only when needed.
#[derive(Debug, Clone)]
pub struct VerletNeighbors<const D: usize> {
    search: NeighborSearch<D>,
    cutoff: f64,
    skin: f64,
    reference: Vec<SVector<f64, D>>,
    list: NeighborList,
    rebuilds: usize,
    /// The pairs within `cutoff` at `current_for`, with their current distances.
    current: NeighborList,
    current_for: Vec<SVector<f64, D>>,
    chunks: FilterChunks,
}

impl<const D: usize> VerletNeighbors<D> {
    /// A list valid for pairs within `cutoff` (m), with a `skin` (m, >= 0) of slack.
    pub fn new(cutoff: f64, skin: f64) -> Result<Self> {
        check_radius("cutoff", cutoff)?;
        if !(skin.is_finite() && skin >= 0.0) {
            return Err(KernelError::InvalidParameter {
                name: "skin",
                value: format!("{skin}"),
                hint: "the skin must be finite and >= 0 m (0 rebuilds at every update)",
            });
        }
        Ok(Self {
            search: NeighborSearch::new(cutoff + skin)?,
            cutoff,
            skin,
            reference: Vec::new(),
            list: NeighborList::default(),
            rebuilds: 0,
            current: NeighborList::default(),
            current_for: Vec::new(),
            chunks: FilterChunks::default(),
        })
    }

    /// The same list in the periodic box `b` (see [`NeighborSearch::with_periodic`]; every
    /// periodic length must be at least 3 times `cutoff + skin`).
    pub fn with_periodic(mut self, b: PeriodicBox<D>) -> Result<Self> {
        self.search = self.search.with_periodic(b)?;
        Ok(self)
    }

    /// Makes the list valid for `positions`; returns `true` when it had to rebuild.
    pub fn update(&mut self, positions: &[SVector<f64, D>]) -> Result<bool> {
        let periodic = self.search.periodic().copied();
        let stale = positions.len() != self.reference.len() || {
            let pairs = positions.par_iter().zip(self.reference.par_iter());
            let max2 = match &periodic {
                None => pairs
                    .map(|(p, q)| (p - q).norm_squared())
                    .reduce(|| 0.0, f64::max),
                Some(b) => pairs
                    .map(|(p, q)| b.minimum_image(&(p - q)).norm_squared())
                    .reduce(|| 0.0, f64::max),
            };
            // NaN positions must force a rebuild, which reports them.
            max2.is_nan() || 2.0 * max2.sqrt() > self.skin
        };
        if stale {
            self.search.rebuild(positions, &mut self.list)?;
            copy_into(&mut self.reference, positions);
            self.rebuilds += 1;
        }
        Ok(stale)
    }

    /// The current list (radius `cutoff + skin`).
    pub fn list(&self) -> &NeighborList {
        &self.list
    }

    /// The pairs within `cutoff` at `positions`, with their distances at `positions` (radius
    /// `cutoff`): the Verlet list made valid first ([`update`](Self::update)), then filtered.
    /// Cached: a second call with the same positions (bitwise) returns the stored list. Row order
    /// is that of the Verlet list. Operators over it can read the stored distances
    /// ([`OperatorContext::with_current_distances`](crate::OperatorContext::with_current_distances))
    /// and visit only the pairs within `cutoff` (about 32 of the 56 of a 3-D Verlet row at
    /// `r_e = 2.1 l0` with a skin of `0.3 l0`).
    pub fn current(&mut self, positions: &[SVector<f64, D>]) -> Result<&NeighborList> {
        let rebuilt = self.update(positions)?;
        if rebuilt || !equal_slices(&self.current_for, positions) {
            filter_with(
                &self.list,
                positions,
                self.cutoff,
                &mut self.current,
                &mut self.chunks,
            );
            copy_into(&mut self.current_for, positions);
        }
        Ok(&self.current)
    }

    /// The list of the last [`current`](Self::current) call (empty before the first), without
    /// any check: valid for the positions passed then.
    pub fn last_current(&self) -> &NeighborList {
        &self.current
    }
    /// The list [`current`](Self::current) last returned, if it was for exactly `positions`
    /// (and `None` otherwise): read-only access for callers that already updated it.
    pub fn current_for(&self, positions: &[SVector<f64, D>]) -> Option<&NeighborList> {
        equal_slices(&self.current_for, positions).then_some(&self.current)
    }
    /// Radius within which the list is guaranteed complete (m).
    pub fn cutoff(&self) -> f64 {
        self.cutoff
    }
    /// Skin (m).
    pub fn skin(&self) -> f64 {
        self.skin
    }
    /// Number of rebuilds so far.
    pub fn rebuilds(&self) -> usize {
        self.rebuilds
    }

    /// Positions of the last build (empty before the first): with the same positions, the
    /// next [`update`](Self::update) decides a rebuild exactly as this list would.
    pub fn reference(&self) -> &[SVector<f64, D>] {
        &self.reference
    }

    /// Restores the list of a saved state: rebuilds it from `reference`, the positions of the
    /// saved list's last build ([`reference`](Self::reference)), so that the rows, their order
    /// and the next rebuild decision are those of the saved list (a resumed run then sums in
    /// the same order, bitwise). An empty `reference` forgets the list (rebuilt at the next
    /// update).
    pub fn restore(&mut self, reference: &[SVector<f64, D>]) -> Result<()> {
        self.reference.clear();
        self.list = NeighborList::default();
        if reference.is_empty() {
            return Ok(());
        }
        self.search.rebuild(reference, &mut self.list)?;
        self.reference.extend_from_slice(reference);
        Ok(())
    }
}

/// Rows per parallel task of [`filter_within`].
const FILTER_ROWS: usize = 512;

/// Per-task output buffers of [`filter_within`], kept between calls.
#[derive(Debug, Clone, Default)]
pub(crate) struct FilterChunks {
    counts: Vec<Vec<usize>>,
    /// Written entries per task (`indices[t][..lens[t]]`; the vectors may be longer).
    lens: Vec<usize>,
    indices: Vec<Vec<u32>>,
    distances: Vec<Vec<f64>>,
}

/// `out` = the pairs of `list` within `radius` at `positions`, with their distances at
/// `positions` (rows in the order of `list`; `list` must contain every pair within `radius`, e.g.
/// a valid Verlet list). Reuses `out`'s storage.
pub fn filter_within<const D: usize>(
    list: &NeighborList,
    positions: &[SVector<f64, D>],
    radius: f64,
    out: &mut NeighborList,
) {
    filter_with(list, positions, radius, out, &mut FilterChunks::default());
}

/// [`filter_within`] with reusable task buffers: one pass computes the distances into per-task
/// buffers (fixed row chunks, so the result does not depend on the thread count), a second one
/// copies them into place.
pub(crate) fn filter_with<const D: usize>(
    list: &NeighborList,
    positions: &[SVector<f64, D>],
    radius: f64,
    out: &mut NeighborList,
    chunks: &mut FilterChunks,
) {
    let n = list.len();
    let r2 = radius * radius;
    // Minimum-image distances on a periodic list (its periods are carried over).
    let periods: Option<SVector<f64, D>> = list
        .periods()
        .map(|l| SVector::<f64, D>::from_iterator(l.iter().copied()));
    let tasks = n.div_ceil(FILTER_ROWS);
    chunks.counts.resize_with(tasks, Vec::new);
    chunks.lens.resize(tasks, 0);
    chunks.indices.resize_with(tasks, Vec::new);
    chunks.distances.resize_with(tasks, Vec::new);
    chunks
        .counts
        .par_iter_mut()
        .zip(chunks.lens.par_iter_mut())
        .zip(chunks.indices.par_iter_mut())
        .zip(chunks.distances.par_iter_mut())
        .enumerate()
        .for_each(|(t, (((counts, len), idx), dist))| {
            let rows = t * FILTER_ROWS..((t + 1) * FILTER_ROWS).min(n);
            // Room for every candidate (grown, never shrunk: nothing is cleared per call).
            let most = list.offsets()[rows.end] - list.offsets()[rows.start];
            if idx.len() < most {
                resize_with_headroom(idx, most, 0);
                resize_with_headroom(dist, most, 0.0);
            }
            counts.clear();
            let mut k = 0;
            for i in rows {
                let xi = positions[i];
                let before = k;
                k += select_within(
                    list.neighbors(i),
                    |_, j| {
                        let d = positions[j as usize] - xi;
                        match &periods {
                            Some(l) => crate::periodic::minimum_image(&d, l),
                            None => d,
                        }
                    },
                    r2,
                    u32::MAX,
                    &mut idx[k..],
                    &mut dist[k..],
                );
                counts.push(k - before);
            }
            for d in &mut dist[..k] {
                *d = d.sqrt();
            }
            *len = k;
        });
    let (mut offsets, mut indices, mut distances, mut periods_out) = out.take_parts();
    let acc = fill_offsets(
        &mut offsets,
        &chunks.counts,
        FILTER_ROWS,
        |c| c.as_slice(),
        |t| chunks.lens[t],
    );
    resize_with_headroom(&mut indices, acc, 0);
    resize_with_headroom(&mut distances, acc, 0.0);
    // Each task's rows start at the offset of its first row.
    let first = |t: usize| offsets[(t * FILTER_ROWS).min(n)];
    for_each_piece(
        0..tasks,
        (indices.as_mut_slice(), distances.as_mut_slice()),
        &|t| (first(t), first(t)),
        &|t, (a, b): (&mut [u32], &mut [f64])| {
            let len = chunks.lens[t];
            a.copy_from_slice(&chunks.indices[t][..len]);
            b.copy_from_slice(&chunks.distances[t][..len]);
        },
    );
    periods_out.clear();
    periods_out.extend_from_slice(list.periods().unwrap_or(&[]));
    *out = NeighborList::from_trusted_parts(radius, offsets, indices, distances, periods_out);
}
