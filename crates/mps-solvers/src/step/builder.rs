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

/// A typestate setter of [`StepBuilder`] with the doc line `$doc`: `$part` is replaced by a value
/// of the new type parameter `$new`; the `$keep` parts move over unchanged.
macro_rules! part_setter {
    ($doc:literal $part:ident<$new:ident: $bound:path> -> <$($ty:ident),*> keeps $($keep:ident),*) => {
        #[doc = $doc]
        pub fn $part<$new: $bound>(self, $part: $new) -> StepBuilder<D, $($ty),*> {
            let Self { $($keep,)* .. } = self;
            StepBuilder { $part, $($keep),* }
        }
    };
}

#[rustfmt::skip]
impl<const D: usize, W, V, S, G, L, M> StepBuilder<D, W, V, S, G, L, M> {
    part_setter!("With another weight function." weight<W2: WeightFunction> -> <W2, V, S, G, L, M> keeps config, viscous, source, gradient, solver, walls);
    part_setter!("With a viscous term (explicit or implicit)." viscous<V2: ViscousTerm<D>> -> <W, V2, S, G, L, M> keeps config, weight, source, gradient, solver, walls);
    part_setter!("With another pressure source (a `Box<dyn PressureSource + Send>` chooses at run time)." source<S2: PressureSource> -> <W, V, S2, G, L, M> keeps config, weight, viscous, gradient, solver, walls);
    part_setter!("With another gradient scheme for the pressure correction." gradient<G2: GradientScheme<D>> -> <W, V, S, G2, L, M> keeps config, weight, viscous, source, solver, walls);
    part_setter!("With another linear solver for the pressure equation (e.g. [`make_solver`](crate::linear::make_solver)'s boxed one)." solver<L2: LinearSolver> -> <W, V, S, G, L2, M> keeps config, weight, viscous, source, gradient, walls);
    part_setter!("With moving walls." walls<M2: WallMotion<D>> -> <W, V, S, G, L, M2> keeps config, weight, viscous, source, gradient, solver);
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
