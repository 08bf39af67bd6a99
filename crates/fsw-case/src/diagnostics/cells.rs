//! The lattice measures of the continuum diagnostics: the plate envelope, void and hole cells,
//! the low-density share, the flash volume and the spike indicator.

use super::*;

/// The plate's initial envelope as a lattice of cells of edge `l0`: cell `c` spans
/// `origin + c l0 .. origin + (c + 1) l0` (m) for `c < cells` on every axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Envelope<const D: usize> {
    /// Lower corner (m).
    pub origin: SVector<f64, D>,
    /// Cells per axis.
    pub cells: [usize; D],
    /// Cell edge `l0` (m).
    pub l0: f64,
}

impl<const D: usize> Envelope<D> {
    /// The envelope with lower corner `origin` (m), `cells` cells per axis of edge `l0` (m).
    ///
    /// # Errors
    /// [`FswError::OutOfRange`] for a non-positive `l0`, an empty axis or a non-finite origin.
    pub fn new(origin: SVector<f64, D>, cells: [usize; D], l0: f64) -> Result<Self, FswError> {
        crate::error::positive("void lattice spacing", l0, "m")?;
        if cells.contains(&0) || !origin.iter().all(|v| v.is_finite()) {
            return Err(FswError::OutOfRange {
                name: "void lattice",
                value: cells.iter().product::<usize>() as f64,
                hint: "the envelope needs at least one cell per axis and a finite origin",
            });
        }
        Ok(Self { origin, cells, l0 })
    }

    /// The workpiece region of `plate`'s cell-centred lattice (inside its `edge_layers` on
    /// the sides and, in 3-D, the bottom; up to the top surface), as the scene builders lay it
    /// out from the origin.
    ///
    /// # Errors
    /// As [`new`](Self::new), when the edge layers leave no workpiece cell.
    pub fn of_plate(plate: &PlateSpec) -> Result<Self, FswError> {
        let l0 = plate.spacing;
        let count = |len: f64| (len / l0).round() as i64;
        let layers = plate.edge_layers as i64;
        let full = [
            count(plate.length),
            count(plate.width),
            count(plate.thickness),
        ];
        let mut cells = [0usize; D];
        let mut origin = SVector::<f64, D>::zeros();
        for k in 0..D {
            // Sides on x and y; in 3-D the bottom only on z (the top is free).
            let lo = layers;
            let hi = if k == 2 { full[k] } else { full[k] - layers };
            cells[k] = (hi - lo).max(0) as usize;
            origin[k] = lo as f64 * l0;
        }
        Self::new(origin, cells, l0)
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.cells.iter().product()
    }
    /// Whether the envelope has no cell (never, once built).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Volume of one cell `l0^D` (m^D).
    pub fn cell_volume(&self) -> f64 {
        self.l0.powi(D as i32)
    }
    /// The cell holding `x` (m), `None` outside.
    pub fn cell_of(&self, x: &SVector<f64, D>) -> Option<[usize; D]> {
        let mut c = [0usize; D];
        for k in 0..D {
            let f = ((x[k] - self.origin[k]) / self.l0).floor();
            if !(f >= 0.0 && f < self.cells[k] as f64) {
                return None;
            }
            c[k] = f as usize;
        }
        Some(c)
    }
    /// Centre of cell `c` (m).
    pub fn centre(&self, c: &[usize; D]) -> SVector<f64, D> {
        let mut x = self.origin;
        for k in 0..D {
            x[k] += (c[k] as f64 + 0.5) * self.l0;
        }
        x
    }
    /// Linear index of cell `c` (axis 0 fastest).
    fn linear(&self, c: &[usize; D]) -> usize {
        let mut idx = 0;
        for k in (0..D).rev() {
            idx = idx * self.cells[k] + c[k];
        }
        idx
    }
    /// The cell coordinates of the column holding `x` (the last coordinate left 0), or `None`
    /// outside the envelope's columns (the height is not checked).
    fn column_cell(&self, x: &SVector<f64, D>) -> Option<[usize; D]> {
        let mut c = [0usize; D];
        for k in 0..D - 1 {
            let f = ((x[k] - self.origin[k]) / self.l0).floor();
            if !(f >= 0.0 && f < self.cells[k] as f64) {
                return None;
            }
            c[k] = f as usize;
        }
        Some(c)
    }
    /// Linear index of the column of cell `c` (the cell with its last coordinate dropped).
    fn column(&self, c: &[usize; D]) -> usize {
        let mut idx = 0;
        for k in (0..D - 1).rev() {
            idx = idx * self.cells[k] + c[k];
        }
        idx
    }
    /// The cell of linear index `idx`.
    pub(super) fn unlinear(&self, mut idx: usize) -> [usize; D] {
        let mut c = [0usize; D];
        for (ck, &n) in c.iter_mut().zip(&self.cells) {
            *ck = idx % n;
            idx /= n;
        }
        c
    }
}

/// Highest workpiece position (m, last axis) of every column of `env` (3-D), `-inf` for a
/// column without workpiece particle; empty in 2-D.
fn column_tops<const D: usize>(
    env: &Envelope<D>,
    positions: &[SVector<f64, D>],
    workpiece: &[bool],
) -> Vec<f64> {
    if D < 3 {
        return Vec::new();
    }
    let columns: usize = env.cells[..D - 1].iter().product();
    let mut top = vec![f64::NEG_INFINITY; columns];
    for (x, _) in positions.iter().zip(workpiece).filter(|(_, w)| **w) {
        // The column only: the height may be above the envelope (flash, a raised surface).
        if let Some(c) = env.column_cell(x) {
            let col = env.column(&c);
            top[col] = top[col].max(x[D - 1]);
        }
    }
    top
}

/// The void cells of `env` (module docs): cells holding no particle (`positions`, all kinds),
/// below the local free surface (3-D: centre below the highest `workpiece` particle of the
/// column), and not `excluded` (their centre inside or next to the tool). In linear order.
pub fn void_cells<const D: usize>(
    env: &Envelope<D>,
    positions: &[SVector<f64, D>],
    workpiece: &[bool],
    excluded: &dyn Fn(&SVector<f64, D>) -> bool,
) -> Vec<[usize; D]> {
    let mut occupied = vec![false; env.len()];
    for x in positions {
        if let Some(c) = env.cell_of(x) {
            occupied[env.linear(&c)] = true;
        }
    }
    let top = column_tops(env, positions, workpiece);
    let mut out = Vec::new();
    for (idx, _) in occupied.iter().enumerate().filter(|(_, o)| !**o) {
        let c = env.unlinear(idx);
        let centre = env.centre(&c);
        if D >= 3 && centre[D - 1] >= top[env.column(&c)] {
            continue;
        }
        if excluded(&centre) {
            continue;
        }
        out.push(c);
    }
    out
}

/// The void cells of `voids` (from [`void_cells`]) whose centre is farther than
/// [`HOLE_RADIUS_OVER_L0`]` env.l0` from every one of `positions` (module docs): the true
/// holes.
pub fn hole_cells<const D: usize>(
    env: &Envelope<D>,
    positions: &[SVector<f64, D>],
    voids: &[[usize; D]],
) -> Vec<[usize; D]> {
    use std::collections::HashMap;
    let l0 = env.l0;
    let key = |x: &SVector<f64, D>| -> [i64; D] {
        std::array::from_fn(|k| ((x[k] - env.origin[k]) / l0).floor() as i64)
    };
    let mut bins: HashMap<[i64; D], Vec<usize>> = HashMap::new();
    for (i, x) in positions.iter().enumerate() {
        if x.iter().all(|v| v.is_finite()) {
            bins.entry(key(x)).or_default().push(i);
        }
    }
    let reach = (HOLE_RADIUS_OVER_L0 * l0).powi(2);
    voids
        .iter()
        .filter(|c| {
            let centre = env.centre(c);
            let base: [i64; D] = std::array::from_fn(|k| c[k] as i64);
            // The 3^D cells around the void cell hold every particle within l0 of its centre.
            (0..3usize.pow(D as u32)).all(|m| {
                let mut q = base;
                let mut r = m;
                for v in q.iter_mut() {
                    *v += (r % 3) as i64 - 1;
                    r /= 3;
                }
                bins.get(&q).is_none_or(|list| {
                    list.iter()
                        .all(|&i| (positions[i] - centre).norm_squared() > reach)
                })
            })
        })
        .copied()
        .collect()
}

/// The number density of the workpiece away from the free surface ([`interior_density`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InteriorDensity {
    /// Share of those particles whose number density is below [`LOW_DENSITY`]` n0`.
    pub low_share: f64,
    /// Their mean number density in `n0` (above 1: the workpiece is compressed, it holds less
    /// volume than it started with).
    pub mean_ratio: f64,
}

/// The number density of the workpiece particles away from the free surface (3-D: at least
/// `r_e` (m) below the highest workpiece particle of their column of `env`; 2-D: all): the
/// share below [`LOW_DENSITY`]` n0` and the mean in `n0`, summed in index order; both 0 when
/// there is no such particle.
pub fn interior_density<const D: usize>(
    env: &Envelope<D>,
    positions: &[SVector<f64, D>],
    workpiece: &[bool],
    number_density: &[f64],
    n0: f64,
    r_e: f64,
) -> InteriorDensity {
    let top = column_tops(env, positions, workpiece);
    let (mut interior, mut low, mut sum) = (0usize, 0usize, 0.0);
    for i in 0..positions.len() {
        if !workpiece[i] {
            continue;
        }
        if D >= 3 {
            let x = &positions[i];
            let below = env
                .column_cell(x)
                .is_some_and(|c| x[D - 1] <= top[env.column(&c)] - r_e);
            if !below {
                continue;
            }
        }
        interior += 1;
        low += usize::from(number_density[i] < LOW_DENSITY * n0);
        sum += number_density[i] / n0;
    }
    if interior == 0 {
        InteriorDensity {
            low_share: 0.0,
            mean_ratio: 0.0,
        }
    } else {
        InteriorDensity {
            low_share: low as f64 / interior as f64,
            mean_ratio: sum / interior as f64,
        }
    }
}

/// Volume (m^3) of the workpiece particles (`positions`, m) with centre above `top` (m) and
/// horizontally farther than `shoulder_radius` (m) from the vertical line through `axis`
/// (m), each standing for `l0^3`. 0 in 2-D.
pub fn flash_volume<const D: usize>(
    positions: &[SVector<f64, D>],
    workpiece: &[bool],
    top: f64,
    axis: &Vector3<f64>,
    shoulder_radius: f64,
    l0: f64,
) -> f64 {
    if D < 3 {
        return 0.0;
    }
    let count = positions
        .iter()
        .zip(workpiece)
        .filter(|(x, w)| {
            **w && x[D - 1] > top && (x[0] - axis.x).hypot(x[1] - axis.y) > shoulder_radius
        })
        .count();
    count as f64 * l0.powi(3)
}

/// `(highest, percentile, highest - percentile)` of `temperatures` (K): the percentile is the
/// [`SPIKE_PERCENTILE`] nearest-rank value. `(NaN, NaN, NaN)` for no value.
pub fn spike_indicator(temperatures: impl Iterator<Item = f64>) -> (f64, f64, f64) {
    let mut t: Vec<f64> = temperatures.collect();
    if t.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    t.sort_by(f64::total_cmp);
    let rank = ((SPIKE_PERCENTILE * t.len() as f64).ceil() as usize).clamp(1, t.len());
    let (max, p) = (t[t.len() - 1], t[rank - 1]);
    (max, p, max - p)
}
