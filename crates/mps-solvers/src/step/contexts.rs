//! The operator contexts of a step's three effective radii, sharing one neighbour list.

use super::{SemiImplicitStep, StepConfig};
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

impl<const D: usize, W: WeightFunction, V, S, G, L, M> SemiImplicitStep<D, W, V, S, G, L, M> {
    /// The step's neighbour list at `pos`: every pair within the largest effective radius,
    /// with its distance at `pos` (filtered from the Verlet list, which is rebuilt first if some
    /// particle moved more than half the skin since the last build; cached while `pos` is
    /// unchanged). Callers evaluating operators after a step (strain rate, heat, diagnostics)
    /// share it, with [`OperatorContext::with_current_distances`](mps_kernels::OperatorContext::with_current_distances).
    pub fn neighbor_list(&mut self, pos: &[SVector<f64, D>]) -> Result<&NeighborList, StepError> {
        Ok(self.neighbors.current(pos)?)
    }

    /// The operator contexts of the step's three effective radii at `pos`, on the step's
    /// neighbour list ([`neighbor_list`](Self::neighbor_list)) with its stored distances: what
    /// an operator evaluated after a step (strain rate, heat, loads, diagnostics) uses, named
    /// by radius rather than by position in [`lattice_constants`](Self::lattice_constants).
    /// Updates the list for `pos` first; [`contexts_at`](Self::contexts_at) is the read-only
    /// form for a list already updated.
    pub fn contexts<'s>(
        &'s mut self,
        pos: &'s [SVector<f64, D>],
    ) -> Result<StepContexts<'s, D, W>, StepError> {
        self.neighbors.current(pos)?;
        let step: &'s Self = self;
        step.contexts_on_list(pos, step.neighbors.last_current())
    }

    /// As [`contexts`](Self::contexts) without updating the neighbour list, so that the step
    /// can be borrowed alongside (its viscosity field, say).
    ///
    /// # Errors
    /// [`StepError::InvalidInput`] when the list was last updated for other positions: call
    /// [`neighbor_list`](Self::neighbor_list) with `pos` first.
    pub fn contexts_at<'s>(
        &'s self,
        pos: &'s [SVector<f64, D>],
    ) -> Result<StepContexts<'s, D, W>, StepError> {
        let list = self
            .neighbors
            .current_for(pos)
            .ok_or(StepError::InvalidInput {
            what: "positions of contexts_at",
            index: 0,
            value: f64::NAN,
            reason:
                "the neighbour list was updated for other positions: call neighbor_list(pos) first",
        })?;
        self.contexts_on_list(pos, list)
    }

    /// The three contexts at `pos` on `list`, whose stored distances are those of `pos`.
    fn contexts_on_list<'s>(
        &'s self,
        pos: &'s [SVector<f64, D>],
        list: &'s NeighborList,
    ) -> Result<StepContexts<'s, D, W>, StepError> {
        contexts_on(
            pos,
            list,
            self.weight,
            &self.config,
            [self.c_density, self.c_gradient, self.c_laplacian],
        )
    }
}
