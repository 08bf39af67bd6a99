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
use crate::neighbor::{NeighborList, NeighborSearch};
use crate::periodic::PeriodicBox;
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
            self.reference.clear();
            self.reference.extend_from_slice(positions);
            self.rebuilds += 1;
        }
        Ok(stale)
    }

    /// The current list (radius `cutoff + skin`).
    pub fn list(&self) -> &NeighborList {
        &self.list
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
}
