//! Orderings of the unknowns that let the IC(0) factorisation and its triangular sweeps run in
//! parallel: a one-level domain decomposition into slabs.
//!
//! The unknowns are cut along the longest axis of their bounding box into `m` **interior**
//! slabs of about equal count, separated by `m - 1` **separator** slabs of width `w` (at least
//! the coupling range `r_e` of the matrix). Ordered as
//!
//! ```text
//! [ interior 0 | interior 1 | ... | interior m-1 | separator 0 | ... | separator m-2 ]
//! ```
//!
//! (each group in increasing particle order), two interiors never couple (their particles are
//! more than `w >= r_e` apart), nor do two separators (an interior slab lies between them), so
//! the rows of the interiors can be factorised and swept concurrently, and then those of the
//! separators. The result is the IC(0) of one fixed ordering: the same arithmetic in the same
//! order for any number of threads, only scheduled differently (George & Liu 1981 for nested
//! dissection; here one level, which keeps the IC(0) quality of the natural ordering: on the FSW
//! viscous system with 35 536 unknowns 18 iterations with 1, 4 or 8 slabs).
//!
//! The number of slabs depends only on the problem (the number of unknowns and the extent), never
//! on the thread count, so results stay bitwise reproducible.

use nalgebra::SVector;

/// Target number of unknowns per interior slab.
pub const ROWS_PER_SLAB: usize = 4096;

/// Largest number of interior slabs.
pub const MAX_SLABS: usize = 16;

/// Row groups of an ordered system: `bounds[g]..bounds[g + 1]` are the rows of group `g`; groups
/// `0..n_interior` are the interiors, the rest the separators (see the [module docs](self)).
#[derive(Debug, PartialEq, Eq, Default)]
pub struct RowGroups {
    bounds: Vec<usize>,
    n_interior: usize,
}

impl Clone for RowGroups {
    fn clone(&self) -> Self {
        Self {
            bounds: self.bounds.clone(),
            n_interior: self.n_interior,
        }
    }
    /// Reuses `self`'s storage (the step copies a matrix's groups every solve).
    fn clone_from(&mut self, source: &Self) {
        self.bounds.clone_from(&source.bounds);
        self.n_interior = source.n_interior;
    }
}

impl RowGroups {
    /// One group holding all `n` rows (the natural, sequential ordering).
    pub fn single(n: usize) -> Self {
        Self {
            bounds: vec![0, n],
            n_interior: 1,
        }
    }

    /// Makes `self` one group of `n` rows ([`single`](Self::single)) in its own storage.
    pub fn set_single(&mut self, n: usize) {
        self.bounds.clear();
        self.bounds.extend_from_slice(&[0, n]);
        self.n_interior = 1;
    }

    /// Makes `self` the groups of `bounds` ([`new`](Self::new)) in its own storage; `false`
    /// (and `self` unchanged) when they are not a valid partition.
    pub fn set_bounds(&mut self, bounds: &[usize], n_interior: usize) -> bool {
        let ok = Self::valid(bounds, n_interior);
        if ok {
            self.bounds.clear();
            self.bounds.extend_from_slice(bounds);
            self.n_interior = n_interior;
        }
        ok
    }

    /// Makes `self` the groups of `source` with every bound times `scale` (each unknown `scale`
    /// rows), in its own storage; one group of `n` rows when the result is not valid.
    pub fn set_scaled(&mut self, source: &RowGroups, scale: usize, n: usize) {
        self.bounds.clear();
        self.bounds.extend(source.bounds.iter().map(|&b| b * scale));
        self.n_interior = source.n_interior;
        if !Self::valid(&self.bounds, self.n_interior) {
            self.set_single(n);
        }
    }

    fn valid(bounds: &[usize], n_interior: usize) -> bool {
        bounds.len() >= 2
            && bounds[0] == 0
            && bounds.windows(2).all(|w| w[0] <= w[1])
            && n_interior >= 1
            && n_interior < bounds.len()
    }

    /// Groups from their row bounds (`bounds[0] = 0`, non-decreasing) and the number of interior
    /// groups; `None` when the bounds are not a valid partition.
    pub fn new(bounds: Vec<usize>, n_interior: usize) -> Option<Self> {
        Self::valid(&bounds, n_interior).then_some(Self { bounds, n_interior })
    }

    /// Number of rows covered.
    pub fn rows(&self) -> usize {
        self.bounds.last().copied().unwrap_or(0)
    }

    /// Number of groups.
    pub fn len(&self) -> usize {
        self.bounds.len() - 1
    }

    /// Whether there are no groups (never, for a constructed value).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of interior groups (the first ones).
    pub fn n_interior(&self) -> usize {
        self.n_interior
    }

    /// Rows of group `g`.
    pub fn range(&self, g: usize) -> std::ops::Range<usize> {
        self.bounds[g]..self.bounds[g + 1]
    }

    /// The row bounds (`len() + 1` entries).
    pub fn bounds(&self) -> &[usize] {
        &self.bounds
    }

    /// Group of row `r` (binary search; `r < rows()`).
    pub fn group_of(&self, r: usize) -> usize {
        self.bounds.partition_point(|&b| b <= r) - 1
    }
}

/// Group of every particle in the slab decomposition (see the [module docs](self)): `0..m` are
/// interiors, `m..2m-1` separators.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct SlabPartition {
    group: Vec<u16>,
    n_interior: usize,
}

impl SlabPartition {
    /// All particles in one group (sequential IC(0)).
    pub fn single(n: usize) -> Self {
        Self {
            group: vec![0; n],
            n_interior: 1,
        }
    }

    /// Slabs of the particles `selected` (others get group 0 and are ignored by the caller)
    /// along the longest axis of their bounding box, separators of width `width` (m, at least the
    /// coupling range), about [`ROWS_PER_SLAB`] selected particles per interior, at most
    /// [`MAX_SLABS`], a power of two, and only as many as keep every interior at least
    /// `4 width` thick.
    pub fn slabs<const D: usize>(
        positions: &[SVector<f64, D>],
        selected: impl Fn(usize) -> bool + Sync,
        width: f64,
    ) -> Self {
        Self::slabs_of_size(positions, selected, width, ROWS_PER_SLAB)
    }

    /// [`slabs`](Self::slabs) with about `rows_per_slab` selected particles per interior.
    pub fn slabs_of_size<const D: usize>(
        positions: &[SVector<f64, D>],
        selected: impl Fn(usize) -> bool + Sync,
        width: f64,
        rows_per_slab: usize,
    ) -> Self {
        let mut partition = Self::default();
        partition.rebuild(positions, selected, width, rows_per_slab);
        partition
    }

    /// [`slabs_of_size`](Self::slabs_of_size) into `self`, reusing its storage (the implicit
    /// solves repartition every step and allocate nothing for it).
    pub fn rebuild<const D: usize>(
        &mut self,
        positions: &[SVector<f64, D>],
        selected: impl Fn(usize) -> bool + Sync,
        width: f64,
        rows_per_slab: usize,
    ) {
        let n = positions.len();
        let mut lo = [f64::INFINITY; D];
        let mut hi = [f64::NEG_INFINITY; D];
        let mut count = 0usize;
        for (i, p) in positions.iter().enumerate() {
            if !selected(i) {
                continue;
            }
            count += 1;
            for k in 0..D {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let axis = (0..D)
            .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
            .unwrap_or(0);
        let extent = hi[axis] - lo[axis];
        let by_size = count / rows_per_slab.max(1);
        // m slabs of thickness t and m - 1 separators: t >= 4 w  <=>  m <= (extent + w) / (5 w)
        // (separators then hold at most about a fifth of the rows).
        let by_extent = if width > 0.0 && extent.is_finite() {
            ((extent + width) / (5.0 * width)).floor() as usize
        } else {
            1
        };
        // A power of two, so that 2, 4, 8 or 16 threads share the interiors evenly (the count
        // never depends on the thread count itself).
        let m = prev_power_of_two(by_size.min(by_extent).clamp(1, MAX_SLABS));
        self.group.clear();
        if m == 1 || width.is_nan() || width <= 0.0 {
            self.group.resize(n, 0);
            self.n_interior = 1;
            return;
        }
        // Cut coordinates at the count quantiles, from a fine histogram (O(n), deterministic).
        const BINS: usize = 4096;
        let scale = BINS as f64 / extent;
        let bin = |x: f64| (((x - lo[axis]) * scale) as usize).min(BINS - 1);
        let mut hist = [0usize; BINS];
        for (i, p) in positions.iter().enumerate() {
            if selected(i) {
                hist[bin(p[axis])] += 1;
            }
        }
        let mut cuts = [0.0f64; MAX_SLABS - 1];
        let mut n_cuts = 0;
        let mut acc = 0usize;
        let mut next = 1;
        for (b, &h) in hist.iter().enumerate() {
            acc += h;
            while next < m && acc * m >= next * count {
                cuts[n_cuts] = lo[axis] + (b + 1) as f64 / scale;
                n_cuts += 1;
                next += 1;
            }
        }
        let cuts = &cuts[..n_cuts];
        let half = 0.5 * width;
        self.group.extend(positions.iter().map(|p| {
            let x = p[axis];
            let mut g = 0usize;
            for (k, &c) in cuts.iter().enumerate() {
                if (x - c).abs() < half {
                    return (m + k) as u16;
                }
                if x >= c {
                    g = k + 1;
                }
            }
            g as u16
        }));
        self.n_interior = m;
    }

    /// Number of groups (interiors and separators).
    pub fn n_groups(&self) -> usize {
        2 * self.n_interior - 1
    }

    /// Number of interior groups.
    pub fn n_interior(&self) -> usize {
        self.n_interior
    }

    /// Group of particle `i`.
    pub fn group(&self, i: usize) -> usize {
        self.group[i] as usize
    }

    /// Number of particles covered.
    pub fn len(&self) -> usize {
        self.group.len()
    }

    /// Whether no particle is covered.
    pub fn is_empty(&self) -> bool {
        self.group.is_empty()
    }
}

/// The largest power of two `<= m` (`m >= 1`).
fn prev_power_of_two(m: usize) -> usize {
    1 << (usize::BITS - 1 - m.leading_zeros())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn lattice(nx: usize, ny: usize, nz: usize) -> Vec<Vector3<f64>> {
        let mut v = Vec::new();
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    v.push(Vector3::new(i as f64, j as f64, k as f64));
                }
            }
        }
        v
    }

    #[test]
    fn slabs_separate_interiors_by_the_width() {
        let pos = lattice(80, 30, 12);
        let part = SlabPartition::slabs(&pos, |_| true, 2.1);
        assert!(part.n_interior() > 1, "{}", part.n_interior());
        for i in 0..pos.len() {
            for j in 0..pos.len() {
                let (gi, gj) = (part.group(i), part.group(j));
                let interiors = gi < part.n_interior() && gj < part.n_interior();
                let separators = gi >= part.n_interior() && gj >= part.n_interior();
                if gi != gj && (interiors || separators) {
                    assert!((pos[i] - pos[j]).norm() > 2.1, "{i} {j} {gi} {gj}");
                }
            }
            if i > 400 {
                break; // the first slab's rows already cover every pair type
            }
        }
    }

    #[test]
    fn small_or_thin_sets_stay_in_one_group() {
        let pos = lattice(10, 10, 10);
        assert_eq!(SlabPartition::slabs(&pos, |_| true, 2.1).n_interior(), 1);
        let thin = lattice(200, 2, 100);
        let part = SlabPartition::slabs(&thin, |_| true, 2.1);
        assert!(part.n_interior() >= 2);
        let row_groups = RowGroups::new(vec![0, 3, 3, 7], 2).expect("valid");
        assert_eq!(row_groups.group_of(0), 0);
        assert_eq!(row_groups.group_of(3), 2);
        assert_eq!(row_groups.group_of(6), 2);
        assert!(RowGroups::new(vec![1, 3], 1).is_none());
    }
}
