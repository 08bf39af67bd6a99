//! The operator context: positions, neighbour list, weight function and lattice constants.
//!
//! On a list built in a periodic box ([`NeighborList::periods`]) every displacement is the
//! minimum image (see [`crate::periodic`]); a non-periodic list costs one predictable branch per
//! pair.

use crate::error::{check_len, check_radius, KernelError, Result};
use crate::lattice::LatticeConstants;
use crate::neighbor::NeighborList;
use crate::periodic::minimum_image;
use crate::weight::WeightFunction;
use nalgebra::SVector;

/// Everything an MPS operator needs at one instant: particle positions (m), a neighbour list
/// built with a radius of at least `r_e`, the weight function with its effective radius `r_e`
/// (m), and the reference constants `n0` and `lambda` (m^2) of the initial lattice.
///
/// One neighbour list serves operators of different radii: the weight vanishes beyond `r_e`.
#[derive(Debug, Clone, Copy)]
pub struct OperatorContext<'a, const D: usize, W: WeightFunction> {
    positions: &'a [SVector<f64, D>],
    list: &'a NeighborList,
    weight: W,
    r_e: f64,
    n0: f64,
    lambda: f64,
    /// Periods of a periodic list (0 on non-periodic axes).
    periods: Option<SVector<f64, D>>,
    /// The list's distances are those of `positions` (no recomputation in [`pairs`](Self::pairs)).
    current: bool,
}

/// One neighbour pair seen from particle `i`.
#[derive(Debug, Clone, Copy)]
pub struct Pair<const D: usize> {
    /// Neighbour index `j`.
    pub j: usize,
    /// Displacement `r_ij = x_j - x_i` (m).
    pub r_ij: SVector<f64, D>,
    /// Distance `|r_ij|` (m).
    pub r: f64,
    /// Weight `w(|r_ij|)`; zero beyond `r_e` and for coincident particles.
    pub w: f64,
}

impl<'a, const D: usize, W: WeightFunction> OperatorContext<'a, D, W> {
    /// Builds a context, checking that the list matches the positions and covers `r_e`.
    pub fn new(
        positions: &'a [SVector<f64, D>],
        list: &'a NeighborList,
        weight: W,
        r_e: f64,
        constants: LatticeConstants,
    ) -> Result<Self> {
        if positions.is_empty() {
            return Err(KernelError::EmptyParticleSet);
        }
        check_len("neighbour list rows", positions.len(), list.len())?;
        check_radius("r_e", r_e)?;
        if list.radius() < r_e * (1.0 - 1e-12) {
            return Err(KernelError::RadiusTooLarge {
                list_radius: list.radius(),
                r_e,
            });
        }
        if !(constants.n0 > 0.0 && constants.lambda > 0.0) {
            return Err(KernelError::InvalidParameter {
                name: "n0/lambda",
                value: format!("{}/{}", constants.n0, constants.lambda),
                hint: "use LatticeConstants::compute for the weight, r_e and l0 of the scene",
            });
        }
        let periods = match list.periods() {
            None => None,
            Some(p) if p.len() == D => Some(SVector::<f64, D>::from_fn(|k, _| p[k])),
            Some(p) => {
                return Err(KernelError::InvalidParameter {
                    name: "neighbour list periods",
                    value: format!("{p:?}"),
                    hint: "the list was built in a box of another dimension",
                })
            }
        };
        Ok(Self {
            positions,
            list,
            weight,
            r_e,
            n0: constants.n0,
            lambda: constants.lambda,
            periods,
            current: false,
        })
    }

    /// As [`new`](Self::new), for a `list` whose stored distances are those of `positions` (a
    /// list just built for them, or filtered from a Verlet list at them, as
    /// [`VerletNeighbors::current`](crate::VerletNeighbors::current) returns): [`pairs`](Self::pairs)
    /// then reads the distances instead of recomputing them. With stale distances (a Verlet list
    /// after the particles moved) the operators would be wrong: use [`new`](Self::new) there.
    pub fn with_current_distances(
        positions: &'a [SVector<f64, D>],
        list: &'a NeighborList,
        weight: W,
        r_e: f64,
        constants: LatticeConstants,
    ) -> Result<Self> {
        let mut ctx = Self::new(positions, list, weight, r_e, constants)?;
        ctx.current = true;
        Ok(ctx)
    }

    /// Whether [`pairs`](Self::pairs) uses the list's stored distances.
    pub fn uses_stored_distances(&self) -> bool {
        self.current
    }

    /// The pairs within `r_e` with their distances at the context's positions: the context's
    /// own list when it stores them ([`uses_stored_distances`](Self::uses_stored_distances)),
    /// else `scratch`, filled by [`filter_within`](crate::filter_within) (its storage reused).
    /// For the passes that read the list's rows directly (matrix assembly).
    pub fn pairs_within<'s>(&'s self, scratch: &'s mut NeighborList) -> &'s NeighborList {
        if self.current {
            self.list
        } else {
            crate::filter_within(self.list, self.positions, self.r_e, scratch);
            scratch
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }
    /// Always `false`: a context has at least one particle.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
    /// Particle positions (m).
    pub fn positions(&self) -> &'a [SVector<f64, D>] {
        self.positions
    }
    /// The neighbour list.
    pub fn list(&self) -> &'a NeighborList {
        self.list
    }
    /// The weight function.
    pub fn weight(&self) -> W {
        self.weight
    }
    /// Effective radius `r_e` (m).
    pub fn r_e(&self) -> f64 {
        self.r_e
    }
    /// Reference number density `n0`.
    pub fn n0(&self) -> f64 {
        self.n0
    }
    /// Laplacian constant `lambda` (m^2).
    pub fn lambda(&self) -> f64 {
        self.lambda
    }
    /// Periods `L_k` (m, 0 on non-periodic axes) of a periodic list, `None` otherwise.
    pub fn periods(&self) -> Option<&SVector<f64, D>> {
        self.periods.as_ref()
    }

    /// Displacement `r_ij = x_j - x_i` (m), the minimum image on a periodic list.
    #[inline]
    pub fn displacement(&self, i: usize, j: usize) -> SVector<f64, D> {
        let r_ij = self.positions[j] - self.positions[i];
        match &self.periods {
            None => r_ij,
            Some(l) => minimum_image(&r_ij, l),
        }
    }

    /// Weight of a pair at distance `r` (m): `w(r)` for `0 < r <= r_e`, zero otherwise
    /// (coincident particles carry no weight: their direction is undefined).
    #[inline]
    pub fn pair_weight(&self, r: f64) -> f64 {
        if r > 0.0 {
            self.weight.value(r, self.r_e)
        } else {
            0.0
        }
    }

    /// The pairs of row `i`, in neighbour-list order (one item per list entry).
    #[inline]
    pub fn pairs(&self, i: usize) -> impl Iterator<Item = Pair<D>> + '_ {
        let xi = self.positions[i];
        // Copies in the closure: the tests below are loop-invariant (predictable, and hoisted by
        // the optimiser where it can).
        let periods = self.periods;
        let current = self.current;
        let range = self.list.row_range(i);
        let stored = if current {
            &self.list.distances()[range.clone()]
        } else {
            &[][..]
        };
        self.list.indices()[range]
            .iter()
            .enumerate()
            .map(move |(k, &j)| {
                let j = j as usize;
                let mut r_ij = self.positions[j] - xi;
                if let Some(l) = &periods {
                    r_ij = minimum_image(&r_ij, l);
                }
                let r = if current { stored[k] } else { r_ij.norm() };
                Pair {
                    j,
                    r_ij,
                    r,
                    w: self.pair_weight(r),
                }
            })
    }
}
