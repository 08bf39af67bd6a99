//! Sparse implicit solves for the MPS particle method.
//!
//! [`linear`] holds the linear-solver layer: CSR matrices assembled from MPS stencils with only
//! the true unknowns (Dirichlet particles moved to the right-hand side), the [`linear::LinearSolver`]
//! trait with preconditioned conjugate gradient (Jacobi, IC(0)), BiCGStab and faer's sparse
//! Cholesky, deterministic parallel reductions, and typed errors with solve statistics.
//!
//! The semi-implicit MPS step (Koshizuka & Oka 1996; docs/theory.md) is composed from:
//! - [`particles`]: struct-of-arrays particle state ([`Particles`], [`ParticleKind`]: fluid,
//!   wall, dummy) and a tank-scene builder;
//! - [`surface`]: free-surface detection (`n*_i < beta n0`, optional neighbour-count or
//!   asymmetry criterion);
//! - [`pressure`]: the pressure Poisson equation over the true unknowns with a swappable
//!   [`PressureSource`] (number density, velocity divergence, Tanaka-Masunaga mixed), optional
//!   artificial compressibility and negative-pressure clamping;
//! - [`step`]: [`SemiImplicitStep`], the pipeline prediction -> `r*` -> `n*` -> PPE ->
//!   correction -> regularisation, with Verlet neighbour lists, moving walls, optional periodic
//!   boxes, fixed or CFL time step and typed [`StepError`]s ([`error`]);
//! - [`regularisation`]: what keeps the particle distribution usable, behind [`Regularisation`]:
//!   none, collisions, Fickian particle shifting with free-surface treatment and Taylor
//!   correction of the carried fields ([`CarriedFields`]);
//! - [`taylor_green`]: the periodic 2-D Taylor–Green vortex, the check of the shifting;
//! - [`water_column`]: the hydrostatic column and the Martin & Moyce (1952) dam break with the
//!   MPS-Basic settings, the checks of the composed step;
//! - [`viscous`]: the viscous + body-force prediction behind [`ViscousTerm`]: none, explicit
//!   (refused beyond its stability limit), implicit (backward Euler, per-particle dynamic
//!   viscosity `eta_i` with harmonic-mean coupling, PCG or direct);
//! - [`timestep`]: CFL and explicit-diffusion limits, adaptive time-step choice;
//! - [`heat`]: heat conduction (explicit, implicit, Crank-Nicolson) with harmonic-mean
//!   conductivity, sources, convection and fixed temperatures; [`heat::analytic`] its cases
//!   with analytic solutions.
//!
//! The validation scenes ([`taylor_green`], [`water_column`], [`viscous::morris`] on
//! [`viscous::channel`], [`heat::analytic`]) are library code so that the reduced-resolution
//! tests and the full-resolution examples run one set-up.
//!
//! Feature `serde` (off by default): `Serialize` and `Deserialize` on the parameter types a
//! scene or configuration file sets ([`SolverKind`], [`ViscousForm`], [`heat::TimeScheme`],
//! [`MixedSource`], [`NumberDensitySource`], [`ParticleRegularisation`], [`Collision`],
//! [`ParticleShifting`], [`ShiftCoefficient`], [`SurfaceDetection`], [`SecondaryCriterion`]).
//! Enums with data are tagged by `kind` (`{ kind = "shifting", max_shift = 0.1 }` in TOML),
//! plain enums are snake-case strings, and every field of a struct is optional with the
//! default of its `Default` impl; unknown fields are refused.
#![warn(missing_docs)]

pub mod error;
pub mod heat;
pub mod linear;
pub mod particles;
pub mod pressure;
pub mod regularisation;
#[cfg(feature = "serde")]
mod serde_repr;
pub mod step;
pub mod surface;
pub mod taylor_green;
pub mod timestep;
pub mod viscous;
pub mod water_column;

pub use error::StepError;
pub use linear::SolverKind;
pub use particles::{ParticleKind, Particles};
pub use pressure::{
    MixedSource, NumberDensitySource, PressureSettings, PressureSource, PressureStats,
    PressureSystem, SourceInput, SplitSource, VelocityDivergenceSource,
};
pub use regularisation::{
    CarriedFields, Collision, NoRegularisation, ParticleRegularisation, ParticleShifting,
    Regularisation, RegularisationStats, ShiftCoefficient,
};
pub use step::{
    set_wall_velocities, DivergenceScheme, SemiImplicitStep, SlidingWall, StageSeconds,
    StaticWalls, StepConfig, StepContexts, StepReport, TimeStepControl, WallMotion, WallVelocity,
};
pub use surface::{SecondaryCriterion, SurfaceDetection};
pub use viscous::{
    pair_dissipation_density, ComponentIterations, ExplicitViscosity, ImplicitViscosity,
    NoViscosity, ViscousForm, ViscousMethod, ViscousStats, ViscousTerm, ViscousWarmStart,
};
