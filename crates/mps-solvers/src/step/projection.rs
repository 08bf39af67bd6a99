//! Stage 6 of the step: the pressure Poisson equation, once, or twice for a split projection
//! ([`PressureSource::splits_projection`]): the velocities' pressure `P` from the divergence
//! part of the source, then the density part `P_d` of the positions' pressure `P + P_d` on the
//! same matrix and preconditioner (docs/theory.md, "Split projection").

use crate::error::StepError;
use crate::linear::LinearSolver;
use crate::particles::ParticleKind;
use crate::pressure::{PressureSource, PressureStats, PressureSystem, SourceInput};
use mps_kernels::{OperatorContext, WeightFunction};

/// The buffers of a split projection, kept between steps.
#[derive(Debug, Default)]
pub(super) struct ProjectionWork {
    /// The density part `P_d` (Pa), the next step's warm start.
    density_pressure: Vec<f64>,
    /// The positions' pressure `P + P_d` (Pa).
    position_pressure: Vec<f64>,
}

/// What the pressure equation is assembled on: the Laplacian context at `r*`, the particle
/// kinds, the free-surface flags and the source data.
pub(super) type PressureState<'a, 'c, const D: usize, W> = (
    &'a OperatorContext<'c, D, W>,
    &'a [ParticleKind],
    &'a [bool],
    &'a SourceInput<'a>,
);

impl ProjectionWork {
    /// Solves the step's pressure equation into `pressure` (Pa, warm-started from it) and,
    /// for a split projection, its density part; returns the statistics of the first solve
    /// and, split, of the second. `share`: the step may keep the set-up of the step before
    /// (the density part then starts from the last step's, else from 0, so that a run resumed
    /// at a new set-up is bitwise the uninterrupted one).
    pub(super) fn solve<const D: usize, W, S, L>(
        &mut self,
        system: &mut PressureSystem,
        source: &S,
        solver: &mut L,
        (ctx, kind, surface, input): PressureState<'_, '_, D, W>,
        share: bool,
        pressure: &mut [f64],
    ) -> Result<(PressureStats, Option<PressureStats>), StepError>
    where
        W: WeightFunction,
        S: PressureSource,
        L: LinearSolver,
    {
        if !source.splits_projection() {
            let stats = system.solve(ctx, kind, surface, source, input, solver, pressure)?;
            return Ok((stats, None));
        }
        // The velocities' pressure from the divergence part; its set-up serves both solves.
        let velocity = system.solve(
            ctx,
            kind,
            surface,
            &VelocityPart(source),
            input,
            solver,
            pressure,
        )?;
        if !share {
            self.density_pressure.clear();
        }
        self.density_pressure.resize(pressure.len(), 0.0);
        let density = system.solve_again(
            |i| source.source(i, input) - source.velocity_source(i, input),
            source.density_tolerance(),
            solver,
            &mut self.density_pressure,
        )?;
        Ok((velocity, Some(density)))
    }

    /// The positions' pressure `P + P_d` (Pa) of the last split [`solve`](Self::solve), with
    /// `pressure` its `P`; negative values set to zero with `clamp`.
    pub(super) fn position_pressure(&mut self, pressure: &[f64], clamp: bool) -> &[f64] {
        self.position_pressure.clear();
        self.position_pressure
            .extend(pressure.iter().zip(&self.density_pressure).map(|(&a, &b)| {
                if clamp {
                    (a + b).max(0.0)
                } else {
                    a + b
                }
            }));
        &self.position_pressure
    }
}

/// The velocities' part of a split projection's source ([`PressureSource::velocity_source`])
/// as a source of its own.
struct VelocityPart<'a, S>(&'a S);

impl<S: PressureSource> PressureSource for VelocityPart<'_, S> {
    fn needs_divergence(&self) -> bool {
        self.0.needs_divergence()
    }
    #[inline]
    fn source(&self, i: usize, input: &SourceInput<'_>) -> f64 {
        self.0.velocity_source(i, input)
    }
    fn name(&self) -> &'static str {
        self.0.name()
    }
    fn validate(&self) -> Result<(), StepError> {
        self.0.validate()
    }
}
