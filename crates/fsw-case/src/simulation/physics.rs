//! Physics switches, numerical parameters and materials of an FSW run (SI units).

use mps_solvers::heat::TimeScheme;
use mps_solvers::linear::SolverKind;
use mps_solvers::{
    MixedSource, NumberDensitySource, PressureSource, SourceInput, SplitSource, StepError,
};
use mps_solvers::{ParticleRegularisation, SurfaceDetection, ViscousForm};
use serde::{Deserialize, Serialize};

/// The PPE source of an FSW run (docs/theory.md, the projection step). In a scene file:
/// `pressure_source = { kind = "mixed", relaxation = 0.01 }` (the default),
/// `{ kind = "split", relaxation = 0.3, density_tolerance = 1e-2 }` or
/// `{ kind = "number_density", relaxation = 1.0 }` (the parameters optional, with the
/// defaults of [`MixedSource`], [`SplitSource`] and [`NumberDensitySource`]).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FswPressureSource {
    /// Number-density source (Koshizuka & Oka), `b = -gamma (rho/dt^2)(n* - n0)/n0`.
    NumberDensity(NumberDensitySource),
    /// Velocity divergence plus a weak density term (Tanaka & Masunaga 2010),
    /// `b = (rho/dt) div u* - gamma (rho/dt^2)(n* - n0)/n0`: the number-density deficit of the
    /// layer below a free surface (0.35 % at `r_e = 2.1 l0` in 3-D) does not drive a flow, as
    /// it does with the density source (a clamped plate at rest sinks at 2.6 mm/s with it at
    /// `l0` = 1 mm, `eta` = 1e3 Pa s). The default. With `gamma = 0.01` the density error
    /// drifts and holes open behind the probe (docs/fsw.md, "The split projection").
    Mixed(MixedSource),
    /// The mixed source with the density term on the positions only ([`SplitSource`]: the
    /// velocity projected with the divergence alone, the positions with the full source, two
    /// solves sharing matrix and preconditioner). At `gamma = 0.3` it keeps the plan view's
    /// holes near the probe at 0 where the mixed source leaves 1.04 % of the cells there, but
    /// over a full run it swells the free surface (Model 1 at 0.82 s: flash 310 against
    /// 66 mm^3), so it is not the default (docs/fsw.md, "The split projection").
    Split(SplitSource),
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
            Self::Split(s) => s.needs_divergence(),
        }
    }
    fn source(&self, i: usize, input: &SourceInput<'_>) -> f64 {
        match self {
            Self::NumberDensity(s) => s.source(i, input),
            Self::Mixed(s) => s.source(i, input),
            Self::Split(s) => s.source(i, input),
        }
    }
    fn name(&self) -> &'static str {
        match self {
            Self::NumberDensity(s) => s.name(),
            Self::Mixed(s) => s.name(),
            Self::Split(s) => s.name(),
        }
    }
    fn validate(&self) -> Result<(), StepError> {
        match self {
            Self::NumberDensity(s) => s.validate(),
            Self::Mixed(s) => s.validate(),
            Self::Split(s) => s.validate(),
        }
    }
    fn splits_projection(&self) -> bool {
        matches!(self, Self::Split(_))
    }
    fn velocity_source(&self, i: usize, input: &SourceInput<'_>) -> f64 {
        match self {
            Self::NumberDensity(s) => s.velocity_source(i, input),
            Self::Mixed(s) => s.velocity_source(i, input),
            Self::Split(s) => s.velocity_source(i, input),
        }
    }
    fn density_tolerance(&self) -> Option<f64> {
        match self {
            Self::Split(s) => s.density_tolerance(),
            _ => None,
        }
    }
}

/// Where the plastic heat of an FSW run comes from (docs/fsw.md, "Energy closure and
/// resolution"). In a scene file: `plastic_heat_source = "continuum"` or `"normalised"`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlasticHeatSource {
    /// The paper's source (eq. 10), `Q_i = beta 3 eta_i epsdot_i^2` (W/m^3) from the corrected
    /// strain rate of `u^{k+1}`: all of it in workpiece particles, half of it in tool and edge
    /// particles within `1.5 l0` of the workpiece. The kernel smooths the strain rate of the
    /// thin shear layer, so at `l0 = 0.5 mm` the source sums to only 0.81 to 0.84 of the tool's
    /// power (0.89 at 0.35 mm, 0.94 at 0.25 mm); the tool's power is itself too high there,
    /// and this source is the nearer to the resolved heat. The default.
    #[default]
    Continuum,
    /// The paper's distribution scaled each step so that its total is `beta` times the pair
    /// dissipation of the same state: `Q_i = beta 3 eta_i epsdot_i^2 (sum_j q_j / sum_j s_j
    /// 3 eta_j epsdot_j^2)`, with `s_j` the shares of [`Continuum`](Self::Continuum) and `q_j`
    /// the dissipation density of the step's prediction `u*` by the viscous term's own pair
    /// forces ([`mps_solvers::pair_dissipation_density`]) under the viscosity updated after
    /// the step (with the viscosity the prediction used, the first step from rest, solved at
    /// the cap of the cold metal's viscosity, would count 29 J of dissipation in 0.1 ms on the
    /// quick scene). Where the heat goes follows the strain rate (a rigid rotation heats
    /// nothing); how much follows what the momentum equation dissipates, which is within 3 %
    /// of `omega M` on the quick scene at `l0` = 0.5 and 0.35 mm (docs/fsw.md). An
    /// energy-bookkeeping choice, not a more accurate heat at coarse resolution: at
    /// `l0 = 0.5 mm` the discrete flow is too stiff: its dissipation lies 20 to 28 % above the
    /// resolved one at 0.1 s of welding, where the paper's source lies within 5 % of it
    /// (docs/fsw.md, three spacings). Costs one more pass over the pairs per step.
    Normalised,
}

impl PlasticHeatSource {
    /// A one-line description for run summaries.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Continuum => "continuum beta 3 eta epsdot^2 (the paper's)",
            Self::Normalised => {
                "continuum distribution, total beta times the viscous pair dissipation (normalised)"
            }
        }
    }
}

/// Physics switches and numerical parameters of an FSW run (SI units).
///
/// The `[physics]` table of a scene file deserialises into this type directly: every key is
/// optional (absent keys take the defaults given on each field, those of
/// [`FswPhysics::default`]), a key that carries a unit is spelled with it (`air_h_w_m2k`,
/// `ambient_k`, ...; the field docs name the key where it differs from the field), and an unknown
/// key is refused. [`FswPhysics::validate`] checks the ranges.
///
/// ```
/// use fsw_case::FswPhysics;
/// let physics: FswPhysics = toml::from_str(
///     "air_h_w_m2k = 20.0\n\
///      regularisation = { kind = \"shifting\", max_shift = 0.05 }\n\
///      surface = { secondary = { kind = \"asymmetry\", threshold = 0.15 } }",
/// )
/// .unwrap();
/// assert_eq!(physics.air_h, 20.0);
/// assert_eq!(physics.ambient, 293.0); // the default
/// physics.validate(916.0).unwrap(); // the ranges, the ambient below the solidus (K)
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct FswPhysics {
    /// Plastic heat and conduction on; `false` keeps every particle at [`ambient`](Self::ambient)
    /// (a scene that needs no heat does not pay for it).
    pub heat: bool,
    /// Air heat-transfer coefficient on free-surface particles, W/(m^2 K). Paper: 50.
    /// Scene key `air_h_w_m2k`.
    #[serde(rename = "air_h_w_m2k")]
    pub air_h: f64,
    /// Backing-plate heat-transfer coefficient on the plate's bottom layer, W/(m^2 K)
    /// (3-D only). Default 0: adiabatic, as in the paper.
    /// Scene key `backing_h_w_m2k`.
    #[serde(rename = "backing_h_w_m2k")]
    pub backing_h: f64,
    /// Ambient and initial temperature `T_inf`, K. Paper: 293.
    /// Scene key `ambient_k`.
    #[serde(rename = "ambient_k")]
    pub ambient: f64,
    /// Time scheme of the heat step. Default forward Euler: `alpha dt / l0^2` is about 0.04 at
    /// the paper's step (docs/thermal.md), well inside its limit, which the solver checks every step.
    pub heat_scheme: TimeScheme,
    /// Compressibility `1/K` on the PPE diagonal, 1/Pa. Default `1/70 GPa` (aluminium's bulk
    /// modulus): keeps the PPE well posed where a cluster of particles touches no free surface
    /// (a clamped plate, the plan view).
    /// Scene key `compressibility_1_pa`.
    #[serde(rename = "compressibility_1_pa")]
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
    /// Source of the pressure Poisson equation. Default: mixed, `gamma = 0.01`. Scene key
    /// `pressure_source = { kind = "split" | "mixed" | "number_density", relaxation = gamma }`.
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
    /// Scene key `gravity_m_s2`.
    #[serde(rename = "gravity_m_s2")]
    pub gravity: f64,
    /// Particle regularisation of the workpiece after every step (none, collisions, Fickian
    /// shifting with Taylor-corrected velocity and temperature; tool and edge particles are
    /// walls and never move). Default: see [`default_regularisation`]. Scene key
    /// `regularisation = { kind = "none" }`, `{ kind = "collision", distance = 0.5,
    /// restitution = 0.2 }` or `{ kind = "shifting", max_shift = 0.1, coefficient = { kind =
    /// "spacing", a = 0.2 }, project_at_surface = true, correct_pressure = false }` (every
    /// parameter optional, with the defaults of [`mps_solvers::Collision`] and
    /// [`mps_solvers::ParticleShifting`]).
    pub regularisation: ParticleRegularisation,
    /// Free-surface detection of the PPE (`P = 0` particles, which also take the air
    /// convection). Default `n* < 0.97 n0`, no secondary criterion. Scene key
    /// `surface = { beta = 0.97, secondary = { kind = "asymmetry", threshold = 0.15 } }` (or
    /// `{ kind = "neighbor_count", ratio = 0.85 }`, or `{ kind = "none" }`).
    pub surface: SurfaceDetection,
    /// Source of the plastic heat. Default: the paper's continuum `beta 3 eta epsdot^2`
    /// ([`PlasticHeatSource`]).
    pub plastic_heat_source: PlasticHeatSource,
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
            plastic_heat_source: PlasticHeatSource::Continuum,
        }
    }
}
