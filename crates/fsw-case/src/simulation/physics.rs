//! Physics switches, numerical parameters and materials of an FSW run (SI units).

use mps_solvers::heat::TimeScheme;
use mps_solvers::linear::SolverKind;
use mps_solvers::{MixedSource, NumberDensitySource, PressureSource, SourceInput, StepError};
use mps_solvers::{ParticleRegularisation, SurfaceDetection, ViscousForm};

/// The PPE source of an FSW run (docs/theory.md, the projection step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FswPressureSource {
    /// Number-density source (Koshizuka & Oka), `b = -gamma (rho/dt^2)(n* - n0)/n0`.
    NumberDensity(NumberDensitySource),
    /// Velocity divergence plus a weak density term (Tanaka & Masunaga 2010),
    /// `b = (rho/dt) div u* - gamma (rho/dt^2)(n* - n0)/n0`. The default: the number-density
    /// deficit of the layer below a free surface (0.35 % at `r_e = 2.1 l0` in 3-D) does not
    /// drive a flow, as it does with the density source (a clamped plate at rest sinks at
    /// 2.6 mm/s with it at `l0` = 1 mm, `eta` = 1e3 Pa s).
    Mixed(MixedSource),
}

impl Default for FswPressureSource {
    fn default() -> Self {
        Self::Mixed(MixedSource::default())
    }
}

impl PressureSource for FswPressureSource {
    fn needs_divergence(&self) -> bool {
        match self {
            Self::NumberDensity(s) => s.needs_divergence(),
            Self::Mixed(s) => s.needs_divergence(),
        }
    }
    fn source(&self, i: usize, input: &SourceInput<'_>) -> f64 {
        match self {
            Self::NumberDensity(s) => s.source(i, input),
            Self::Mixed(s) => s.source(i, input),
        }
    }
    fn name(&self) -> &'static str {
        match self {
            Self::NumberDensity(s) => s.name(),
            Self::Mixed(s) => s.name(),
        }
    }
    fn validate(&self) -> Result<(), StepError> {
        match self {
            Self::NumberDensity(s) => s.validate(),
            Self::Mixed(s) => s.validate(),
        }
    }
}

/// Physics switches and numerical parameters of an FSW run (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FswPhysics {
    /// Plastic heat and conduction on; `false` keeps every particle at [`ambient`](Self::ambient)
    /// (a scene that needs no heat does not pay for it).
    pub heat: bool,
    /// Air heat-transfer coefficient on free-surface particles, W/(m^2 K). Paper: 50.
    pub air_h: f64,
    /// Backing-plate heat-transfer coefficient on the plate's bottom layer, W/(m^2 K)
    /// (3-D only). Default 0: adiabatic, as in the paper.
    pub backing_h: f64,
    /// Ambient and initial temperature `T_inf`, K. Paper: 293.
    pub ambient: f64,
    /// Time scheme of the heat step. Default forward Euler: `alpha dt / l0^2` is about 0.04 at
    /// the paper's step (docs/thermal.md), well inside its limit, which the solver checks every step.
    pub heat_scheme: TimeScheme,
    /// Compressibility `1/K` on the PPE diagonal, 1/Pa. Default `1/70 GPa` (aluminium's bulk
    /// modulus): keeps the PPE well posed where a cluster of particles touches no free surface
    /// (a clamped plate, the plan view).
    pub compressibility: f64,
    /// Effective radius of every operator in units of `l0`. Default 2.1 (the paper: "about 2 l0").
    pub re_over_l0: f64,
    /// Verlet skin of the neighbour list in units of `l0`. Default 0.3.
    pub neighbor_skin_over_l0: f64,
    /// Solver of the implicit viscous prediction.
    pub viscous_solver: SolverKind,
    /// Discretisation of the viscous term. Default: the MPS Laplacian (the paper's scheme);
    /// [`ViscousForm::CentralForce`] conserves angular momentum and carries the full Newtonian
    /// stress with the variable viscosity (docs/fsw.md compares the two).
    pub viscous_form: ViscousForm,
    /// Relative tolerance of the viscous solve. Default 1e-4: on the quick scene (0.1 s of
    /// welding) tolerances from 1e-6 to 1e-3 change the mean torque, power, dissipation, plastic
    /// heat and mean temperature under the shoulder by less than 0.02 % (docs/performance_fsw.md).
    pub viscous_tolerance: f64,
    /// Source of the pressure Poisson equation. Default: mixed, `gamma = 0.01`.
    pub pressure_source: FswPressureSource,
    /// Solver of the pressure Poisson equation.
    pub pressure_solver: SolverKind,
    /// Relative tolerance of the pressure solve. Default 1e-4 (see
    /// [`viscous_tolerance`](Self::viscous_tolerance)).
    pub pressure_tolerance: f64,
    /// Steps that share one unknown numbering and IC(0) factorisation in the viscous and the
    /// pressure solve ([`mps_solvers::StepConfig::preconditioner_steps`]: new set-ups at every
    /// multiple of it, earlier where the PPE's unknowns change). Default 3: on Model 1 it saves
    /// two viscous set-ups in three for about 0.1 more viscous iterations per step, with every
    /// solve still meeting its own tolerance (docs/performance_fsw.md). 1 sets up every step.
    /// A run checkpoints, and stops when asked to, only after a multiple of it (so that a resumed
    /// run is bitwise the uninterrupted one).
    pub preconditioner_steps: usize,
    /// Gravity (m/s^2) along `-z` in 3-D (ignored in 2-D). Default 9.81.
    pub gravity: f64,
    /// Particle regularisation of the workpiece after every step (none, collisions, Fickian
    /// shifting with Taylor-corrected velocity and temperature; tool and edge particles are
    /// walls and never move). Default: see [`default_regularisation`].
    pub regularisation: ParticleRegularisation,
    /// Free-surface detection of the PPE (`P = 0` particles, which also take the air
    /// convection). Default `n* < 0.97 n0`, no secondary criterion.
    pub surface: SurfaceDetection,
}

/// The FSW scenes' default regularisation, chosen from the quick-scene comparison in
/// `docs/fsw.md`.
pub fn default_regularisation() -> ParticleRegularisation {
    ParticleRegularisation::None
}

impl Default for FswPhysics {
    fn default() -> Self {
        Self {
            heat: true,
            air_h: 50.0,
            backing_h: 0.0,
            ambient: 293.0,
            heat_scheme: TimeScheme::ForwardEuler,
            compressibility: 1.0 / 70e9,
            re_over_l0: 2.1,
            neighbor_skin_over_l0: 0.3,
            viscous_solver: SolverKind::PcgIc0,
            viscous_form: ViscousForm::Laplacian,
            viscous_tolerance: 1e-4,
            pressure_source: FswPressureSource::default(),
            pressure_solver: SolverKind::PcgIc0,
            pressure_tolerance: 1e-4,
            preconditioner_steps: 3,
            gravity: 9.81,
            regularisation: default_regularisation(),
            surface: SurfaceDetection::default(),
        }
    }
}
