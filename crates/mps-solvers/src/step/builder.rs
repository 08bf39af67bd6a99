//! A builder for [`SemiImplicitStep`] with defaults for every part, so that a user names only
//! the parts that differ from them.

use super::{SemiImplicitStep, StaticWalls, StepConfig, WallMotion};
use crate::error::StepError;
use crate::linear::{Ic0, LinearSolver, Pcg, SolverSettings};
use crate::pressure::{NumberDensitySource, PressureSource};
use crate::viscous::{NoViscosity, ViscousTerm};
use mps_kernels::{
    GradientScheme, InverseDistance, MinimumValue, StandardGradient, WeightFunction,
};

/// The parts of a [`SemiImplicitStep`] being put together ([`SemiImplicitStep::builder`]).
/// Defaults: the inverse-distance weight `w = r_e/r - 1`, no viscosity, the number-density
/// pressure source of Koshizuka & Oka (`gamma = 1`, [`NumberDensitySource::default`]),
/// the minimum-value pressure gradient, PCG with IC(0) at the default tolerance for the
/// pressure equation, walls at rest. Each setter replaces one part (and its type).
#[derive(Debug, Clone)]
pub struct StepBuilder<const D: usize, W, V, S, G, L, M> {
    config: StepConfig<D>,
    weight: W,
    viscous: V,
    source: S,
    gradient: G,
    solver: L,
    walls: M,
}

/// The step [`SemiImplicitStep::builder`] builds when no part is replaced.
pub type DefaultStep<const D: usize> = SemiImplicitStep<
    D,
    InverseDistance,
    NoViscosity,
    NumberDensitySource,
    MinimumValue<StandardGradient>,
    Pcg<Ic0>,
    StaticWalls,
>;

impl<const D: usize> DefaultStep<D> {
    /// A builder with `config` and the default parts ([`StepBuilder`]).
    ///
    /// ```
    /// use mps_solvers::{ImplicitViscosity, Particles, SemiImplicitStep, StepConfig, TimeStepControl};
    /// use nalgebra::Vector2;
    ///
    /// let l0 = 0.025;
    /// let mut p = Particles::<2>::tank(l0, [20, 12], [6, 10], 2, 2)?;
    /// let config =
    ///     StepConfig::new(l0, 1000.0, Vector2::new(0.0, -9.81), TimeStepControl::Fixed(1e-3));
    /// // Only the viscosity differs from the defaults.
    /// let mut step = SemiImplicitStep::builder(config)
    ///     .viscous(ImplicitViscosity::uniform(p.len(), 1.0e-3))
    ///     .build()?;
    /// step.step(&mut p)?;
    /// # Ok::<(), mps_solvers::StepError>(())
    /// ```
    pub fn builder(
        config: StepConfig<D>,
    ) -> StepBuilder<
        D,
        InverseDistance,
        NoViscosity,
        NumberDensitySource,
        MinimumValue<StandardGradient>,
        Pcg<Ic0>,
        StaticWalls,
    > {
        StepBuilder {
            config,
            weight: InverseDistance,
            viscous: NoViscosity,
            source: NumberDensitySource::default(),
            gradient: MinimumValue(StandardGradient),
            solver: Pcg::ic0(SolverSettings::default()),
            walls: StaticWalls,
        }
    }
}

impl<const D: usize, W, V, S, G, L, M> StepBuilder<D, W, V, S, G, L, M> {
    /// With another weight function.
    pub fn weight<W2: WeightFunction>(self, weight: W2) -> StepBuilder<D, W2, V, S, G, L, M> {
        let Self {
            config,
            viscous,
            source,
            gradient,
            solver,
            walls,
            ..
        } = self;
        StepBuilder {
            config,
            weight,
            viscous,
            source,
            gradient,
            solver,
            walls,
        }
    }
    /// With a viscous term (explicit or implicit).
    pub fn viscous<V2: ViscousTerm<D>>(self, viscous: V2) -> StepBuilder<D, W, V2, S, G, L, M> {
        let Self {
            config,
            weight,
            source,
            gradient,
            solver,
            walls,
            ..
        } = self;
        StepBuilder {
            config,
            weight,
            viscous,
            source,
            gradient,
            solver,
            walls,
        }
    }
    /// With another pressure source (a `Box<dyn PressureSource + Send>` chooses at run time).
    pub fn source<S2: PressureSource>(self, source: S2) -> StepBuilder<D, W, V, S2, G, L, M> {
        let Self {
            config,
            weight,
            viscous,
            gradient,
            solver,
            walls,
            ..
        } = self;
        StepBuilder {
            config,
            weight,
            viscous,
            source,
            gradient,
            solver,
            walls,
        }
    }
    /// With another gradient scheme for the pressure correction.
    pub fn gradient<G2: GradientScheme<D>>(
        self,
        gradient: G2,
    ) -> StepBuilder<D, W, V, S, G2, L, M> {
        let Self {
            config,
            weight,
            viscous,
            source,
            solver,
            walls,
            ..
        } = self;
        StepBuilder {
            config,
            weight,
            viscous,
            source,
            gradient,
            solver,
            walls,
        }
    }
    /// With another linear solver for the pressure equation (e.g.
    /// [`make_solver`](crate::linear::make_solver)'s boxed one).
    pub fn solver<L2: LinearSolver>(self, solver: L2) -> StepBuilder<D, W, V, S, G, L2, M> {
        let Self {
            config,
            weight,
            viscous,
            source,
            gradient,
            walls,
            ..
        } = self;
        StepBuilder {
            config,
            weight,
            viscous,
            source,
            gradient,
            solver,
            walls,
        }
    }
    /// With moving walls.
    pub fn walls<M2: WallMotion<D>>(self, walls: M2) -> StepBuilder<D, W, V, S, G, L, M2> {
        let Self {
            config,
            weight,
            viscous,
            source,
            gradient,
            solver,
            ..
        } = self;
        StepBuilder {
            config,
            weight,
            viscous,
            source,
            gradient,
            solver,
            walls,
        }
    }
}

impl<const D: usize, W, V, S, G, L, M> StepBuilder<D, W, V, S, G, L, M>
where
    W: WeightFunction,
    V: ViscousTerm<D>,
    S: PressureSource,
    G: GradientScheme<D>,
    L: LinearSolver,
    M: WallMotion<D>,
{
    /// The step ([`SemiImplicitStep::new`] with these parts).
    ///
    /// # Errors
    /// Those of [`SemiImplicitStep::new`]: an invalid configuration or source parameter.
    pub fn build(self) -> Result<SemiImplicitStep<D, W, V, S, G, L, M>, StepError> {
        SemiImplicitStep::new(
            self.config,
            self.weight,
            self.viscous,
            self.source,
            self.gradient,
            self.solver,
            self.walls,
        )
    }
}
