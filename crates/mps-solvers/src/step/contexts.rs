//! The operator contexts of a step's three effective radii, sharing one neighbour list.

use super::StepConfig;
use crate::error::StepError;
use mps_kernels::{LatticeConstants, NeighborList, OperatorContext, WeightFunction};
use nalgebra::SVector;

/// The three contexts of `config`'s radii with their lattice constants `[density, gradient,
/// Laplacian]` on `list`, whose stored distances are those of `pos`.
pub(super) fn contexts_on<'a, const D: usize, W: WeightFunction>(
    pos: &'a [SVector<f64, D>],
    list: &'a NeighborList,
    w: W,
    config: &StepConfig<D>,
    [c_n, c_g, c_l]: [LatticeConstants; 3],
) -> Result<StepContexts<'a, D, W>, StepError> {
    let (re_n, re_g, re_l) = (
        config.r_e_density,
        config.r_e_gradient,
        config.r_e_laplacian,
    );
    Ok(StepContexts {
        density: OperatorContext::with_current_distances(pos, list, w, re_n, c_n)?,
        gradient: OperatorContext::with_current_distances(pos, list, w, re_g, c_g)?,
        laplacian: OperatorContext::with_current_distances(pos, list, w, re_l, c_l)?,
    })
}

/// The operator contexts of a step's three effective radii at one set of positions, sharing
/// one neighbour list ([`SemiImplicitStep::contexts`](crate::SemiImplicitStep::contexts)).
#[derive(Debug, Clone, Copy)]
pub struct StepContexts<'a, const D: usize, W: WeightFunction> {
    /// The number-density radius `r_e,n` with its lattice constants.
    pub density: OperatorContext<'a, D, W>,
    /// The gradient radius `r_e,grad` with its lattice constants.
    pub gradient: OperatorContext<'a, D, W>,
    /// The Laplacian radius `r_e,lap` with its lattice constants.
    pub laplacian: OperatorContext<'a, D, W>,
}
