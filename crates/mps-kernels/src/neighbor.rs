//! Cell-linked-list neighbour search producing a compact (CSR) neighbour list.
//!
//! Space is binned into cubic cells of edge `h >= radius`; the neighbours of a particle within
//! `radius` then lie in its own cell and the `3^D - 1` adjacent ones. Particles are counting-sorted
//! by cell (stable, so the order is deterministic), their positions copied into cell order for
//! cache-friendly traversal, and rows are filled in parallel in fixed-size chunks whose layout does
//! not depend on the thread count: the same input gives the same list on any number of threads.
//!
//! **Periodic boxes** ([`NeighborSearch::with_periodic`]): along a periodic axis the grid spans
//! the period exactly (`floor(L / radius)` cells, at least 3), positions are wrapped into the box
//! for binning, the stencil's cells wrap around, and pair distances are minimum-image distances
//! (see [`crate::periodic`]). The list records its periods so that operators use the same
//! convention. Non-periodic searches take the original code path (one branch per row).

use crate::error::{check_radius, KernelError, Result};
use crate::periodic::PeriodicBox;
use crate::permutation::Permutation;
use crate::pieces::{for_each_piece, resize_with_headroom};
use crate::select::select_within;
use nalgebra::SVector;

mod list;

pub(crate) use list::fill_offsets;
pub use list::NeighborList;
use rayon::prelude::*;

/// Rows filled per parallel task (independent of the thread count, for determinism).
const CHUNK_ROWS: usize = 512;

/// Cell grid of one build: particles binned by cell, in cell order.
#[derive(Debug, Clone)]
struct CellGrid<const D: usize> {
    min: [f64; D],
    /// Inverse cell edge per axis (1/m).
    inv_h: [f64; D],
    dims: [usize; D],
    /// Periodic box, if any.
    periodic: Option<PeriodicBox<D>>,
    /// `cell_start[c]..cell_start[c + 1]` are the sorted slots of cell `c`.
    cell_start: Vec<u32>,
    /// Original particle index of each sorted slot.
    sorted: Vec<u32>,
    /// Positions in sorted (cell) order.
    sorted_pos: Vec<SVector<f64, D>>,
    cell_of: Vec<u32>,
    /// Counting-sort cursors, one per cell (kept between rebuilds).
    fill: Vec<u32>,
}

impl<const D: usize> Default for CellGrid<D> {
    fn default() -> Self {
        Self {
            min: [0.0; D],
            inv_h: [1.0; D],
            dims: [1; D],
            periodic: None,
            cell_start: Vec::new(),
            sorted: Vec::new(),
            sorted_pos: Vec::new(),
            cell_of: Vec::new(),
            fill: Vec::new(),
        }
    }
}

impl<const D: usize> CellGrid<D> {
    #[inline]
    fn coords(&self, p: &SVector<f64, D>) -> [usize; D] {
        let mut c = [0usize; D];
        for k in 0..D {
            let v = ((p[k] - self.min[k]) * self.inv_h[k]).max(0.0) as usize;
            c[k] = v.min(self.dims[k] - 1);
        }
        c
    }

    #[inline]
    fn linear(&self, c: &[usize; D]) -> usize {
        let mut id = 0;
        for k in (0..D).rev() {
            id = id * self.dims[k] + c[k];
        }
        id
    }

    /// Bins `positions` into cells of edge at least `radius` (wrapped into the periodic box, if
    /// any: the sorted positions are then the wrapped ones).
    fn bin(&mut self, positions: &[SVector<f64, D>], radius: f64) -> Result<()> {
        let n = positions.len();
        let (mut min, mut max) = positions
            .par_iter()
            .fold(
                || ([f64::INFINITY; D], [f64::NEG_INFINITY; D]),
                |(mut lo, mut hi), p| {
                    for k in 0..D {
                        lo[k] = lo[k].min(p[k]);
                        hi[k] = hi[k].max(p[k]);
                    }
                    (lo, hi)
                },
            )
            .reduce(
                || ([f64::INFINITY; D], [f64::NEG_INFINITY; D]),
                |(mut lo, mut hi), (a, b)| {
                    for k in 0..D {
                        lo[k] = lo[k].min(a[k]);
                        hi[k] = hi[k].max(b[k]);
                    }
                    (lo, hi)
                },
            );
        if let Some(b) = &self.periodic {
            for k in (0..D).filter(|&k| b.is_periodic(k)) {
                min[k] = b.lower()[k];
                max[k] = b.lower()[k] + b.lengths()[k];
            }
        }
        // Cell edge: the radius, enlarged for very sparse clouds so that the number of cells
        // stays proportional to the number of particles (any edge >= radius is correct).
        let max_cells = (4 * n + 64) as f64;
        let mut h = radius;
        loop {
            let cells: f64 = (0..D)
                .map(|k| ((max[k] - min[k]) / h).floor() + 1.0)
                .product();
            if cells <= max_cells || !h.is_finite() {
                break;
            }
            h *= (cells / max_cells).powf(1.0 / D as f64).max(1.01);
        }
        self.min = min;
        let inv_h = 1.0 / h;
        for k in 0..D {
            self.inv_h[k] = inv_h;
            self.dims[k] = (((max[k] - min[k]) * inv_h).floor() as usize + 1).max(1);
        }
        if let Some(b) = &self.periodic {
            // A periodic axis holds a whole number of cells (at least 3, so that the stencil's
            // wrapped cells are distinct) of edge L / dims >= h >= radius.
            for k in (0..D).filter(|&k| b.is_periodic(k)) {
                let l = b.lengths()[k];
                self.dims[k] = ((l / h).floor() as usize).max(3);
                self.inv_h[k] = self.dims[k] as f64 / l;
            }
        }
        let ncells: usize = self.dims.iter().product();

        // Cell of each particle (parallel), then a stable counting sort (sequential, O(n)).
        let mut cell_of = std::mem::take(&mut self.cell_of);
        cell_of.resize(n, 0);
        let grid = &*self;
        match &self.periodic {
            None => cell_of
                .par_iter_mut()
                .zip(positions.par_iter())
                .for_each(|(c, p)| *c = grid.linear(&grid.coords(p)) as u32),
            Some(b) => cell_of
                .par_iter_mut()
                .zip(positions.par_iter())
                .for_each(|(c, p)| *c = grid.linear(&grid.coords(&b.wrap(p))) as u32),
        }
        self.cell_of = cell_of;

        self.cell_start.clear();
        self.cell_start.resize(ncells + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..ncells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.sorted.resize(n, 0);
        let mut fill = std::mem::take(&mut self.fill);
        fill.clear();
        fill.extend_from_slice(&self.cell_start[..ncells]);
        for (i, &c) in self.cell_of.iter().enumerate() {
            let slot = &mut fill[c as usize];
            self.sorted[*slot as usize] = i as u32;
            *slot += 1;
        }
        self.fill = fill;
        self.sorted_pos.clear();
        match &self.periodic {
            None => self
                .sorted_pos
                .par_extend(self.sorted.par_iter().map(|&i| positions[i as usize])),
            Some(b) => self.sorted_pos.par_extend(
                self.sorted
                    .par_iter()
                    .map(|&i| b.wrap(&positions[i as usize])),
            ),
        }
        Ok(())
    }

    /// [`append_row`](Self::append_row) in a periodic box: `p` is the wrapped position, the
    /// `3^D` stencil cells wrap around the periodic axes (visited one by one), and distances are
    /// minimum-image distances. Same buffer convention as `append_row`.
    fn append_row_periodic(
        &self,
        b: &PeriodicBox<D>,
        i: u32,
        p: &SVector<f64, D>,
        r2max: f64,
        buf: &mut ChunkBuf,
    ) {
        let c = self.coords(p);
        let lengths = b.lengths();
        'cell: for m in 0..3usize.pow(D as u32) {
            let mut rem = m;
            let mut cc = c;
            for k in 0..D {
                let off = (rem % 3) as isize - 1;
                rem /= 3;
                let dim = self.dims[k] as isize;
                let mut v = c[k] as isize + off;
                if lengths[k] > 0.0 {
                    v = v.rem_euclid(dim);
                } else if v < 0 || v >= dim {
                    continue 'cell;
                }
                cc[k] = v as usize;
            }
            let cell = self.linear(&cc);
            let (start, end) = (
                self.cell_start[cell] as usize,
                self.cell_start[cell + 1] as usize,
            );
            let pos = &self.sorted_pos[start..end];
            buf.append_within(&self.sorted[start..end], r2max, i, |q, _| {
                crate::periodic::minimum_image(&(pos[q] - p), &lengths)
            });
        }
    }

    /// Writes every particle `j != i` with `|x_j - p|^2 <= r2max` and its squared distance at
    /// `buf.len` onwards, in cell order, and advances `buf.len` (the selection is the shared
    /// branch-free kernel of the `select` module).
    #[inline]
    fn append_row(&self, i: u32, p: &SVector<f64, D>, r2max: f64, buf: &mut ChunkBuf) {
        let c = self.coords(p);
        let lo0 = c[0].saturating_sub(1);
        let hi0 = (c[0] + 1).min(self.dims[0] - 1);
        // The 3^(D-1) neighbouring cell rows; along axis 0 a row of cells is contiguous.
        let combos = 3usize.pow(D as u32 - 1);
        'combo: for m in 0..combos {
            let mut rem = m;
            let mut cc = c;
            for k in 1..D {
                let off = (rem % 3) as isize - 1;
                rem /= 3;
                let v = c[k] as isize + off;
                if v < 0 || v as usize >= self.dims[k] {
                    continue 'combo;
                }
                cc[k] = v as usize;
            }
            cc[0] = lo0;
            let start = self.cell_start[self.linear(&cc)] as usize;
            cc[0] = hi0;
            let end = self.cell_start[self.linear(&cc) + 1] as usize;
            let pos = &self.sorted_pos[start..end];
            buf.append_within(&self.sorted[start..end], r2max, i, |q, _| pos[q] - p);
        }
    }
}

/// Per-chunk output buffers, kept between rebuilds.
#[derive(Debug, Clone, Default)]
struct ChunkBuf {
    counts: Vec<usize>,
    /// Written entries: `indices[..len]`, `distances[..len]` (the vectors may be longer).
    len: usize,
    indices: Vec<u32>,
    distances: Vec<f64>,
}

impl ChunkBuf {
    /// Appends the candidates `cand` other than `i` within `sqrt(r2max)` of the row's particle
    /// (`disp(q, j)`: the displacement of candidate `q`) with their squared distances, growing
    /// the buffers to hold every candidate first (grown, never shrunk).
    #[inline]
    fn append_within<const D: usize>(
        &mut self,
        cand: &[u32],
        r2max: f64,
        i: u32,
        disp: impl Fn(usize, u32) -> SVector<f64, D>,
    ) {
        let need = self.len + cand.len();
        if self.indices.len() < need {
            self.indices.resize(need.next_power_of_two(), 0);
            self.distances.resize(need.next_power_of_two(), 0.0);
        }
        self.len += select_within(
            cand,
            disp,
            r2max,
            i,
            &mut self.indices[self.len..],
            &mut self.distances[self.len..],
        );
    }
}

/// A reusable cell-linked-list neighbour search in `D` dimensions.
///
/// Keeps its cell grid and buffers between calls, so that a rebuild every time step allocates
/// only when the problem grows.
///
/// ```
/// use mps_kernels::{NeighborSearch, regular_lattice};
/// use nalgebra::Vector2;
/// let pos = regular_lattice::<2>([10, 10], 1.0, Vector2::zeros()).unwrap();
/// let mut search = NeighborSearch::<2>::new(2.1).unwrap();
/// let list = search.build(&pos).unwrap();
/// assert_eq!(list.neighbors(55).len(), 12);
/// ```
#[derive(Debug, Clone)]
pub struct NeighborSearch<const D: usize> {
    radius: f64,
    grid: CellGrid<D>,
    chunks: Vec<ChunkBuf>,
}

impl<const D: usize> NeighborSearch<D> {
    /// A search for neighbours within `radius` (m, finite and > 0).
    pub fn new(radius: f64) -> Result<Self> {
        check_radius("search radius", radius)?;
        Ok(Self {
            radius,
            grid: CellGrid::default(),
            chunks: Vec::new(),
        })
    }

    /// The same search in the periodic box `b` (module docs). Every periodic length must be at
    /// least 3 search radii.
    pub fn with_periodic(mut self, b: PeriodicBox<D>) -> Result<Self> {
        for k in (0..D).filter(|&k| b.is_periodic(k)) {
            if b.lengths()[k] < 3.0 * self.radius {
                return Err(KernelError::InvalidParameter {
                    name: "periodic length",
                    value: format!("{} m (axis {k})", b.lengths()[k]),
                    hint: "each periodic length must be at least 3 times the search radius",
                });
            }
        }
        self.grid.periodic = Some(b);
        Ok(self)
    }

    /// The periodic box, if any.
    pub fn periodic(&self) -> Option<&PeriodicBox<D>> {
        self.grid.periodic.as_ref()
    }

    /// Search radius (m).
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Builds a new neighbour list of `positions`.
    pub fn build(&mut self, positions: &[SVector<f64, D>]) -> Result<NeighborList> {
        let mut list = NeighborList::default();
        self.rebuild(positions, &mut list)?;
        Ok(list)
    }

    /// Rebuilds `list` for new `positions`, reusing its storage.
    pub fn rebuild(
        &mut self,
        positions: &[SVector<f64, D>],
        list: &mut NeighborList,
    ) -> Result<()> {
        validate_positions(positions)?;
        let n = positions.len();
        self.grid.bin(positions, self.radius)?;
        let r2max = self.radius * self.radius;
        let nchunks = n.div_ceil(CHUNK_ROWS);
        self.chunks.resize_with(nchunks, ChunkBuf::default);
        let grid = &self.grid;
        self.chunks.par_iter_mut().enumerate().for_each(|(c, buf)| {
            buf.counts.clear();
            buf.len = 0;
            let rows = c * CHUNK_ROWS..((c + 1) * CHUNK_ROWS).min(n);
            for i in rows {
                let before = buf.len;
                match &grid.periodic {
                    None => grid.append_row(i as u32, &positions[i], r2max, buf),
                    Some(b) => {
                        grid.append_row_periodic(b, i as u32, &b.wrap(&positions[i]), r2max, buf)
                    }
                }
                buf.counts.push(buf.len - before);
            }
            for d in &mut buf.distances[..buf.len] {
                *d = d.sqrt();
            }
        });

        let total: usize = self.chunks.iter().map(|b| b.len).sum();
        if total > u32::MAX as usize {
            return Err(KernelError::IndexOverflow("the number of neighbour pairs"));
        }
        list.radius = self.radius;
        list.periods.clear();
        if let Some(b) = &self.grid.periodic {
            list.periods.extend(b.lengths().iter());
        }
        let chunks = &self.chunks;
        fill_offsets(
            &mut list.offsets,
            chunks,
            CHUNK_ROWS,
            |b| b.counts.as_slice(),
            |c| chunks[c].len,
        );
        resize_with_headroom(&mut list.indices, total, 0);
        resize_with_headroom(&mut list.distances, total, 0.0);
        // Chunk c's entries start at the offset of its first row.
        let first = |c: usize| list.offsets[(c * CHUNK_ROWS).min(n)];
        for_each_piece(
            0..nchunks,
            (list.indices.as_mut_slice(), list.distances.as_mut_slice()),
            &|c| (first(c), first(c)),
            &|c, (idx, dist): (&mut [u32], &mut [f64])| {
                let buf = &self.chunks[c];
                idx.copy_from_slice(&buf.indices[..buf.len]);
                dist.copy_from_slice(&buf.distances[..buf.len]);
            },
        );
        Ok(())
    }

    /// A locality-improving ordering of `positions`: particles sorted by cell (cells in
    /// lexicographic order, axis 0 fastest; stable within a cell). Apply it to every per-particle
    /// field with [`Permutation::apply`] before building neighbour lists.
    pub fn cell_order(&mut self, positions: &[SVector<f64, D>]) -> Result<Permutation> {
        validate_positions(positions)?;
        self.grid.bin(positions, self.radius)?;
        Permutation::from_new_to_old(self.grid.sorted.clone())
    }
}

/// Checks that `positions` is non-empty, finite and addressable with 32-bit indices.
pub(crate) fn validate_positions<const D: usize>(positions: &[SVector<f64, D>]) -> Result<()> {
    if positions.is_empty() {
        return Err(KernelError::EmptyParticleSet);
    }
    if positions.len() >= u32::MAX as usize {
        return Err(KernelError::IndexOverflow("the number of particles"));
    }
    if let Some((index, p)) = positions
        .par_iter()
        .enumerate()
        .find_first(|(_, p)| p.iter().any(|v| !v.is_finite()))
    {
        let component = p.iter().position(|v| !v.is_finite()).unwrap_or(0);
        return Err(KernelError::NonFinitePosition {
            index,
            component,
            value: p[component],
        });
    }
    Ok(())
}

/// Reference `O(n^2)` neighbour search with the same distance test, for tests and tiny sets.
/// Rows are sorted by neighbour index.
pub fn brute_force_neighbors<const D: usize>(
    positions: &[SVector<f64, D>],
    radius: f64,
) -> Result<NeighborList> {
    check_radius("search radius", radius)?;
    validate_positions(positions)?;
    let r2max = radius * radius;
    let mut offsets = vec![0];
    let mut indices = Vec::new();
    let mut distances = Vec::new();
    for (i, p) in positions.iter().enumerate() {
        for (j, q) in positions.iter().enumerate() {
            if i == j {
                continue;
            }
            let mut r2 = 0.0;
            for k in 0..D {
                let d = q[k] - p[k];
                r2 += d * d;
            }
            if r2 <= r2max {
                indices.push(j as u32);
                distances.push(r2.sqrt());
            }
        }
        offsets.push(indices.len());
    }
    NeighborList::from_parts(radius, offsets, indices, distances)
}
