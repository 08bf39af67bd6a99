//! The coupled FSW step (the paper, eqs. 1-15; docs/fsw.md): the workpiece as a highly viscous fluid whose viscosity
//! follows the flow-stress law, driven by the rigid, rotating and traversing tool, with plastic
//! heating and conduction in tool and workpiece.
//!
//! One [`FswSimulation::step`] of `dt`:
//!
//! 1. the viscous prediction, pressure Poisson equation and correction of
//!    [`SemiImplicitStep`] with [`ImplicitViscosity`] at the per-particle dynamic viscosity
//!    `eta_i^k` (harmonic-mean coupling), the PPE with the source of
//!    [`FswPressureSource`] (default mixed) and the
//!    material's compressibility `1/K` on the diagonal, the [`MinimumValue`] pressure
//!    gradient; the tool particles are walls with the prescribed velocity of
//!    [`ToolKinematics`] (rigid motion plus the thread velocity on the probe's lateral face)
//!    and move by the exact rigid motion; the plate's edges are walls at rest (clamped);
//! 2. the velocity gradient `L_i` at the new positions ([`CorrectedGradient`]), the equivalent
//!    strain rate `epsdot_i = sqrt(2/3 D:D)` with `D = (L + L^T)/2`, and the viscosity
//!    `eta_i^{k+1} = eta(epsdot_i, T_i^k)` of the flow-stress law ([`ViscosityModel`];
//!    Sellars–Tegart `eta = sigma / (3 epsdot)` for the paper's case) on every particle (fluid
//!    and walls alike, so the wall coupling `eta_ij` is the harmonic mean of two evaluations
//!    of the same law);
//! 3. heat (when on): the plastic heat `Q_i = 0.9 * 3 eta_i epsdot_i^2` (`= 0.9 sigma epsdot`)
//!    on workpiece particles and, at half weight, on the first wall layer (see *Interface*
//!    below), conduction with the harmonic-mean conductivity between all
//!    particles (tool and workpiece), air convection `h (T - T_inf) / l0` on particles the step
//!    marks as free surface (number density below `beta n0`), an optional backing-plate
//!    coefficient on the plate's bottom layer ([`HeatSolver`]);
//! 4. diagnostics ([`ToolLoads`], [`FswStepReport`]): the force, torque and mechanical power
//!    the tool exerts on the workpiece from the same pair terms the step uses, the viscous
//!    dissipation `sum_i 3 eta_i epsdot_i^2 V`, the heat into the tool and to the air.
//!
//! # Interface
//!
//! With wall particles at their prescribed velocity, no-slip holds on the **first wall layer**
//! (the convention the channel validation of `mps-solvers` confirms, and the circular-Couette
//! check of this crate: the profile matches the analytic one with the walls' radii there). The
//! flow domain therefore reaches half a cell into the walls. The dissipation
//! `3 eta epsdot^2` (and the plastic heat from it) of that half cell is counted on the first
//! wall layer: particles of the tool or the plate's edge within `1.5 l0` of a workpiece particle
//! carry half their cell's `3 eta epsdot^2 V`. Heat generated there enters the tool (or edge)
//! particle, as contact heating does. Without it the dissipation misses about
//! `l0 / (2 R)` of the shear layer next to a probe of radius `R` (5 % in the check), and
//! `omega M` would not balance it.
//!
//! Everything is deterministic for any thread count: per-particle values are computed by one
//! task each and sums run sequentially in particle order.

mod extras;
pub mod kinematics;
pub mod state;
pub mod surface;

pub use extras::HeatSplit;

pub use kinematics::{lift, project, ToolKinematics};
pub use state::{NonFiniteValue, SimulationState};
pub use surface::{Disc, SurfaceDistance};

use crate::error::FswError;
use crate::motion::ToolMotion;
use crate::scene::{JointSide, ParticleRole, Scene};
use materials::{HeatGeneration, ViscosityModel};
use mps_kernels::{
    equivalent_strain_rates, velocity_gradient, CorrectedGradient, GradientScheme, InverseDistance,
    LaplacianScheme, MinimumValue, OperatorContext, StandardGradient, VariableCoefficientLaplacian,
};
use mps_solvers::heat::TimeScheme;
use mps_solvers::heat::{HeatError, HeatSettings, HeatSolver, HeatStats, ThermalParticles};
use mps_solvers::linear::{DirectCholesky, LinearSolver, Pcg, SolverSettings};
use mps_solvers::{CarriedFields, ParticleRegularisation};
use mps_solvers::{
    ImplicitViscosity, MixedSource, NumberDensitySource, ParticleKind, Particles, PressureSource,
    SemiImplicitStep, SourceInput, StepConfig, StepError, StepReport, TimeStepControl,
    ViscousSolver,
};
use nalgebra::{SMatrix, SVector, Vector3};
use rayon::prelude::*;

/// A linear solver choice for a scene file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolverChoice {
    /// Conjugate gradient with the Jacobi preconditioner.
    PcgJacobi,
    /// Conjugate gradient with incomplete Cholesky IC(0).
    PcgIc0,
    /// faer's sparse Cholesky (small systems, reference).
    Direct,
}

impl SolverChoice {
    fn pressure(self, tolerance: f64) -> Box<dyn LinearSolver + Send> {
        let s = SolverSettings::with_relative_tolerance(tolerance);
        match self {
            SolverChoice::PcgJacobi => Box::new(Pcg::jacobi(s)),
            SolverChoice::PcgIc0 => Box::new(Pcg::ic0(s)),
            SolverChoice::Direct => Box::new(DirectCholesky::new(s)),
        }
    }
    fn viscous(self) -> ViscousSolver {
        match self {
            SolverChoice::PcgJacobi => ViscousSolver::PcgJacobi,
            SolverChoice::PcgIc0 => ViscousSolver::PcgIc0,
            SolverChoice::Direct => ViscousSolver::Direct,
        }
    }
}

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
    pub viscous_solver: SolverChoice,
    /// Relative tolerance of the viscous solve. Default 1e-4: on the quick scene (0.1 s of
    /// welding) tolerances from 1e-6 to 1e-3 change the mean torque, power, dissipation, plastic
    /// heat and mean temperature under the shoulder by less than 0.02 % (docs/performance_fsw.md).
    pub viscous_tolerance: f64,
    /// Source of the pressure Poisson equation. Default: mixed, `gamma = 0.01`.
    pub pressure_source: FswPressureSource,
    /// Solver of the pressure Poisson equation.
    pub pressure_solver: SolverChoice,
    /// Relative tolerance of the pressure solve. Default 1e-4 (see
    /// [`viscous_tolerance`](Self::viscous_tolerance)).
    pub pressure_tolerance: f64,
    /// Gravity (m/s^2) along `-z` in 3-D (ignored in 2-D). Default 9.81.
    pub gravity: f64,
    /// Particle regularisation of the workpiece after every step (none, collisions, Fickian
    /// shifting with Taylor-corrected velocity and temperature; tool and edge particles are
    /// walls and never move). Default: see [`default_regularisation`].
    pub regularisation: ParticleRegularisation,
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
            viscous_solver: SolverChoice::PcgIc0,
            viscous_tolerance: 1e-4,
            pressure_source: FswPressureSource::default(),
            pressure_solver: SolverChoice::PcgIc0,
            pressure_tolerance: 1e-4,
            gravity: 9.81,
            regularisation: default_regularisation(),
        }
    }
}

/// Materials of an FSW run: the workpiece's viscosity law and density, the thermal properties
/// of workpiece and tool (constant, evaluated at the ambient temperature) and the fraction of
/// plastic work turned into heat.
pub struct FswMaterials {
    /// Dynamic viscosity law `eta(epsdot, T)`, Pa s.
    pub viscosity: Box<dyn ViscosityModel + Send + Sync>,
    /// Workpiece density, kg/m^3.
    pub density: f64,
    /// Workpiece conductivity (W/(m K)) and volumetric heat capacity (J/(m^3 K)).
    pub workpiece_thermal: (f64, f64),
    /// Tool conductivity (W/(m K)) and volumetric heat capacity (J/(m^3 K)).
    pub tool_thermal: (f64, f64),
    /// Plastic heat `Q = beta sigma epsdot`.
    pub heat_generation: HeatGeneration,
}

impl std::fmt::Debug for FswMaterials {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FswMaterials")
            .field("density", &self.density)
            .field("workpiece_thermal", &self.workpiece_thermal)
            .field("tool_thermal", &self.tool_thermal)
            .field("heat_generation", &self.heat_generation)
            .finish_non_exhaustive()
    }
}

impl FswMaterials {
    /// The paper's materials (paper Tables 1-2; docs/materials.md): A1100 with the Sellars–Tegart viscosity and its
    /// documented regularisation, the paper's tool, `beta = 0.9`; properties at `ambient` (K).
    pub fn paper(ambient: f64) -> Self {
        use materials::ThermalProperties;
        let al = materials::presets::a1100();
        let tool = materials::presets::paper_tool();
        Self {
            viscosity: Box::new(al.plastic_viscosity()),
            density: al.thermal().density(ambient),
            workpiece_thermal: (
                al.thermal().conductivity(ambient),
                al.thermal().volumetric_heat_capacity(ambient),
            ),
            tool_thermal: (
                tool.thermal().conductivity(ambient),
                tool.thermal().volumetric_heat_capacity(ambient),
            ),
            heat_generation: HeatGeneration::default(),
        }
    }
}

/// Failures of an FSW run, each naming the simulated time where it happened.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The set-up is invalid.
    #[error("invalid FSW set-up: {0}")]
    Setup(#[from] FswError),
    /// The MPS step (viscous, pressure, correction, checks) failed.
    #[error("MPS step failed at t = {time:.6} s: {source}")]
    Step {
        /// Simulated time at the start of the failed step (s).
        time: f64,
        /// What failed.
        source: StepError,
    },
    /// The heat step failed.
    #[error("heat step failed at t = {time:.6} s: {source}")]
    Heat {
        /// Simulated time at the start of the failed step (s).
        time: f64,
        /// What failed.
        source: HeatError,
    },
    /// A scene file is invalid.
    #[error(transparent)]
    Scene(#[from] crate::config::SceneError),
    /// Writing an output failed.
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    /// A field became non-finite (the run blew up); the state before the step is kept.
    #[error("the run blew up in step {step} (t = {time:.6} s): non-finite {field} at particle {particle}")]
    BlowUp {
        /// The step that produced it (1-based).
        step: u64,
        /// Simulated time at the start of that step (s).
        time: f64,
        /// The field (position, velocity, pressure, temperature, viscosity).
        field: &'static str,
        /// The first particle holding a non-finite value.
        particle: usize,
    },
    /// A checkpoint could not be written, read or used.
    #[error(transparent)]
    Checkpoint(#[from] crate::checkpoint::CheckpointError),
    /// The run directory cannot be used as asked.
    #[error("run directory {path}: {reason}")]
    Directory {
        /// The directory.
        path: String,
        /// What is wrong and what to do.
        reason: String,
    },
}

/// Loads the tool exerts on the workpiece, evaluated two ways (`V = l0^D`; 2-D figures are per
/// metre of depth).
///
/// **Stress-based** ([`force`](Self::force), [`torque`](Self::torque), [`power`](Self::power)):
/// the traction `-sigma nu` on the workpiece's boundary with the tool (`sigma = -P I + 2 eta D`,
/// `nu` the tool's outward normal), written as a volume average over the shell `0 < d < delta` of workpiece
/// particles at distance `d` from the tool (weak form with the test function
/// `phi = 1 - d / delta`, exact for steady Stokes flow, `delta = 2 l0`):
///
/// ```text
/// F = -(1/delta) sum_shell V sigma_i nu_i,   M = -(1/delta) sum_shell V (a x (x_i - o)) . sigma_i nu_i,
/// P_mech = -(1/delta) sum_shell V u_rigid(x_i) . sigma_i nu_i
/// ```
///
/// (inertia, `Re << 1` in FSW, and the thread's share of the power are left out).
///
/// **Pair-based** ([`pair_force`](Self::pair_force), [`pair_torque`](Self::pair_torque),
/// [`pair_power`](Self::pair_power)): the sum of the step's own pair terms between workpiece
/// particles `i` and tool particles `j`,
/// `f_ij = V [a_ij (u_j - u_i) - g_ij (P_j - P^_i)]` (`a_ij` the viscous Laplacian
/// coefficients, `g_ij` the pressure-gradient weights), torque `a . sum (x_j - o) x f_ij`, power
/// `sum f_ij . u_j`. The vector MPS Laplacian does not conserve angular momentum (a rigidly
/// rotating neighbourhood exerts pair forces `a_ij omega a x r_ij` on each particle that cancel
/// as forces but not as torques), so this torque misses a large part of the transmitted one in
/// a rotating flow: `docs/fsw.md` measures both against circular Couette flow.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ToolLoads {
    /// Force on the workpiece from the surface traction (N; N/m in 2-D), world frame.
    pub force: Vector3<f64>,
    /// Torque about the tool axis on the workpiece from the surface traction (N m; N in 2-D):
    /// what the spindle supplies.
    pub torque: f64,
    /// Mechanical power of the rigid tool motion against the traction (W; W/m in 2-D).
    pub power: f64,
    /// Force from the step's pair terms (N; N/m in 2-D).
    pub pair_force: Vector3<f64>,
    /// Torque from the step's pair terms (N m; N in 2-D).
    pub pair_torque: f64,
    /// Power `sum f_ij . u_j` of the step's pair terms (W; W/m in 2-D).
    pub pair_power: f64,
}

/// What one coupled step did.
#[derive(Debug, Clone, PartialEq)]
pub struct FswStepReport {
    /// The MPS step (time, solver statistics).
    pub mps: StepReport,
    /// The heat step, when heat is on.
    pub heat: Option<HeatStats>,
    /// Loads of the tool on the workpiece.
    pub loads: ToolLoads,
    /// Viscous dissipation `sum_i s_i 3 eta_i epsdot_i^2 V` (W): workpiece particles
    /// (`s_i = 1`) and the half cells of the first wall layer (`s_i = 1/2`, see the
    /// [module docs](self)).
    pub dissipation: f64,
    /// The first wall layer's share of [`dissipation`](Self::dissipation) (W).
    pub interface_dissipation: f64,
    /// Plastic heat released `sum_i Q_i V` (W; 0 with heat off).
    pub plastic_heat: f64,
    /// Conduction from the workpiece into the tool `sum_{i tool, j not} a_ij (T_j - T_i) V` (W).
    pub heat_into_tool: f64,
    /// Contact heat released in the tool's first layer (its share of the interface
    /// dissipation, see the [module docs](self)) (W). The tool gains
    /// `heat_into_tool + tool_contact_heat` minus its own convective loss.
    pub tool_contact_heat: f64,
    /// Convective loss to air and backing plate (W).
    pub heat_to_air: f64,
    /// Highest temperature (K).
    pub peak_temperature: f64,
    /// Wall-clock seconds of the coupled stages (benchmarks only).
    pub stages: FswStageSeconds,
}

/// Wall-clock seconds of the stages of one coupled step (for benchmarks; not part of the
/// results).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FswStageSeconds {
    /// Velocity gradient, strain rate and viscosity at the new positions.
    pub viscosity: f64,
    /// Dissipation shares and sums.
    pub dissipation: f64,
    /// Tool loads.
    pub loads: f64,
    /// Heat step (sources, convection flags, conduction, the tool's share).
    pub heat: f64,
}

/// Time integrals of the energy flows since the start (J; J/m in 2-D).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EnergyTotals {
    /// Mechanical work of the tool on the workpiece.
    pub mechanical_work: f64,
    /// Viscous dissipation.
    pub dissipation: f64,
    /// Plastic heat released.
    pub plastic_heat: f64,
    /// Heat conducted into the tool.
    pub heat_into_tool: f64,
    /// Heat lost to air (and backing plate).
    pub heat_to_air: f64,
}

/// Thickness of the shell of the stress-based tool loads, in `l0`.
const SHELL_LAYERS: f64 = 2.0;

type Step<const D: usize> = SemiImplicitStep<
    D,
    InverseDistance,
    ImplicitViscosity,
    FswPressureSource,
    MinimumValue<StandardGradient>,
    Box<dyn LinearSolver + Send>,
    ToolKinematics<D>,
>;

/// The coupled FSW simulation over a [`Scene`]: particle state, temperature, viscosity and the
/// step pipeline (see the [module docs](self)).
///
/// Built from a scene file by [`volume_simulation`](crate::volume_simulation) (3-D) or
/// [`plan_view_simulation`](crate::plan_view_simulation) (2-D), or from a [`Scene`] by
/// [`FswSimulation::new`]; each [`step`](Self::step) advances one time step and reports the
/// tool loads, powers and solver work:
///
/// ```
/// use fsw_case::{plan_view_simulation, SceneConfig};
///
/// let text = include_str!("../../../../scenes/plan_view.toml");
/// let scene = SceneConfig::parse(text, "plan_view.toml")?.validate("plan_view.toml")?;
/// let mut sim = plan_view_simulation(&scene)?;
/// let report = sim.step()?;
/// assert!(report.mps.time > 0.0);
/// // Torque on the tool (N m per m of thickness in 2-D) and the hottest particle (K).
/// let _torque = report.loads.torque;
/// let peak = sim.temperature().iter().cloned().fold(f64::MIN, f64::max);
/// assert!(peak >= scene.physics.ambient - 1e-9);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct FswSimulation<const D: usize> {
    step: Step<D>,
    particles: Particles<D>,
    roles: Vec<ParticleRole>,
    sides: Vec<JointSide>,
    is_tool: Vec<bool>,
    bottom: Vec<bool>,
    temperature: Vec<f64>,
    eta: Vec<f64>,
    epsdot: Vec<f64>,
    grad: Vec<SMatrix<f64, D, D>>,
    share: Vec<f64>,
    heat: Option<HeatSolver>,
    surface: Box<dyn SurfaceDistance>,
    materials: FswMaterials,
    physics: FswPhysics,
    l0: f64,
    totals: EnergyTotals,
    extras: extras::Extras,
}

impl<const D: usize> std::fmt::Debug for FswSimulation<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FswSimulation")
            .field("particles", &self.particles.len())
            .field("time", &self.step.time())
            .field("physics", &self.physics)
            .finish_non_exhaustive()
    }
}

impl<const D: usize> FswSimulation<D> {
    /// A simulation of `scene` (particles at rest, at the ambient temperature) with the tool
    /// moving by `motion` (its surface described by `surface`, for the stress-based loads),
    /// spacing `l0` (m), fixed step `dt` (s).
    ///
    /// # Errors
    /// [`RunError::Setup`] for non-positive `l0`, `dt` or material values, a scene without
    /// workpiece or tool particles; [`RunError::Step`] / [`RunError::Heat`] where the solvers
    /// refuse their parameters.
    pub fn new(
        scene: Scene<D>,
        motion: ToolMotion,
        surface: Box<dyn SurfaceDistance>,
        l0: f64,
        dt: f64,
        materials: FswMaterials,
        physics: FswPhysics,
    ) -> Result<Self, RunError> {
        crate::error::positive("spacing", l0, "m")?;
        crate::error::positive("time.dt_s", dt, "s")?;
        crate::error::positive("density", materials.density, "kg/m^3")?;
        crate::error::positive("re_over_l0", physics.re_over_l0, "-")?;
        crate::error::positive("ambient", physics.ambient, "K")?;
        if D == 2 && motion.tilt != 0.0 {
            return Err(FswError::OutOfRange {
                name: "tilt_deg",
                value: motion.tilt.to_degrees(),
                hint: "a plan view has no tilt: its rotation axis is normal to the plane",
            }
            .into());
        }
        let scene =
            scene.in_cell_order((physics.re_over_l0 + physics.neighbor_skin_over_l0) * l0)?;
        let n = scene.positions.len();
        let tools = scene
            .roles
            .iter()
            .filter(|r| matches!(r, ParticleRole::Tool(_)))
            .count();
        let fluid = scene
            .roles
            .iter()
            .filter(|r| **r == ParticleRole::Workpiece)
            .count();
        if tools == 0 || fluid == 0 {
            return Err(FswError::OutOfRange {
                name: "scene",
                value: n as f64,
                hint: "the scene needs workpiece and tool particles",
            }
            .into());
        }
        let mut particles = Particles::<D>::new();
        for (x, role) in scene.positions.iter().zip(&scene.roles) {
            let kind = match role {
                ParticleRole::Workpiece => ParticleKind::Fluid,
                ParticleRole::Edge | ParticleRole::Tool(_) => ParticleKind::Wall,
            };
            particles.push(kind, *x, SVector::zeros());
        }
        let is_tool: Vec<bool> = scene
            .roles
            .iter()
            .map(|r| matches!(r, ParticleRole::Tool(_)))
            .collect();
        let bottom: Vec<bool> = scene
            .positions
            .iter()
            .zip(&scene.roles)
            .map(|(x, r)| D == 3 && *r == ParticleRole::Edge && x[D - 1] < l0)
            .collect();
        let re = physics.re_over_l0 * l0;
        let mut gravity = SVector::<f64, D>::zeros();
        if D == 3 {
            gravity[D - 1] = -physics.gravity;
        }
        let mut cfg = StepConfig::new(l0, materials.density, gravity, TimeStepControl::Fixed(dt));
        cfg.r_e_density = re;
        cfg.r_e_gradient = re;
        cfg.r_e_laplacian = re;
        cfg.skin = physics.neighbor_skin_over_l0 * l0;
        cfg.pressure.compressibility = physics.compressibility;
        cfg.pressure.clamp_negative = false;
        cfg.regularisation = physics.regularisation;
        let eta0 = materials.viscosity.eta(0.0, physics.ambient);
        crate::error::positive("viscosity at rest", eta0, "Pa s")?;
        let eta = vec![eta0; n];
        let viscous = ImplicitViscosity::new(eta.clone())
            .with_solver(physics.viscous_solver.viscous())
            .with_settings(SolverSettings::with_relative_tolerance(
                physics.viscous_tolerance,
            ));
        let walls = ToolKinematics::new(motion, &scene.roles);
        let step = SemiImplicitStep::new(
            cfg,
            InverseDistance,
            viscous,
            physics.pressure_source,
            MinimumValue(StandardGradient),
            physics.pressure_solver.pressure(physics.pressure_tolerance),
            walls,
        )
        .map_err(|source| RunError::Step { time: 0.0, source })?;
        let heat = if physics.heat {
            let heat_err = |source| RunError::Heat { time: 0.0, source };
            let (k_w, c_w) = materials.workpiece_thermal;
            let (k_t, c_t) = materials.tool_thermal;
            let mut thermal =
                ThermalParticles::uniform(n, k_w, c_w, physics.ambient).map_err(heat_err)?;
            for i in (0..n).filter(|&i| is_tool[i]) {
                thermal.set_material(i, k_t, c_t).map_err(heat_err)?;
            }
            let mut solver = HeatSolver::new(thermal, l0, HeatSettings::new(physics.heat_scheme))
                .map_err(heat_err)?;
            solver.set_tally(&is_tool).map_err(heat_err)?;
            Some(solver)
        } else {
            None
        };
        Ok(Self {
            step,
            particles,
            roles: scene.roles,
            sides: scene.sides,
            is_tool,
            bottom,
            temperature: vec![physics.ambient; n],
            eta,
            epsdot: vec![0.0; n],
            grad: vec![SMatrix::zeros(); n],
            share: vec![0.0; n],
            heat,
            surface,
            materials,
            physics,
            l0,
            totals: EnergyTotals::default(),
            extras: extras::Extras::default(),
        })
    }

    /// Particle state (positions m, velocities m/s, pressures Pa, kinds).
    pub fn particles(&self) -> &Particles<D> {
        &self.particles
    }
    /// Scene role of every particle.
    pub fn roles(&self) -> &[ParticleRole] {
        &self.roles
    }
    /// Joint side of every particle at `t = 0` (tracer colour).
    pub fn sides(&self) -> &[JointSide] {
        &self.sides
    }
    /// Temperature of every particle (K).
    pub fn temperature(&self) -> &[f64] {
        &self.temperature
    }
    /// Temperature of every particle (K), writable: set an initial field (a preheated plate)
    /// before the first step.
    pub fn temperature_mut(&mut self) -> &mut [f64] {
        &mut self.temperature
    }
    /// Dynamic viscosity of every particle (Pa s).
    pub fn viscosity(&self) -> &[f64] {
        &self.eta
    }
    /// Equivalent strain rate of every particle (1/s).
    pub fn strain_rate(&self) -> &[f64] {
        &self.epsdot
    }
    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.step.time()
    }
    /// Completed steps.
    pub fn steps(&self) -> u64 {
        self.step.steps()
    }
    /// Spacing `l0` (m).
    pub fn spacing(&self) -> f64 {
        self.l0
    }
    /// Particle volume `l0^D` (m^D).
    pub fn particle_volume(&self) -> f64 {
        self.l0.powi(D as i32)
    }
    /// The tool motion.
    pub fn motion(&self) -> &ToolMotion {
        self.step.walls.motion()
    }
    /// Whether particle `i` belongs to the tool.
    pub fn is_tool(&self, i: usize) -> bool {
        self.is_tool[i]
    }
    /// Physics and numerics of the run.
    pub fn physics(&self) -> &FswPhysics {
        &self.physics
    }
    /// Time integrals of the energy flows since the start.
    pub fn totals(&self) -> EnergyTotals {
        self.totals
    }

    /// Mean temperature (K) of workpiece particles within `radius` (m) of the tool axis and,
    /// in 3-D, between the shoulder face and `depth` (m) below it (tool frame); `None` when no
    /// particle is there.
    pub fn mean_temperature_near_tool(&self, radius: f64, depth: f64) -> Option<f64> {
        let motion = self.motion();
        let t = self.time();
        let (sum, count) = self
            .particles
            .position
            .iter()
            .zip(&self.roles)
            .zip(&self.temperature)
            .filter(|((x, r), _)| {
                if **r != ParticleRole::Workpiece {
                    return false;
                }
                let local = motion.to_tool(&lift(*x), t);
                local.x.hypot(local.y) <= radius && (D == 2 || (-depth..=0.0).contains(&local.z))
            })
            .fold((0.0, 0usize), |(s, c), (_, &temp)| (s + temp, c + 1));
        (count > 0).then(|| sum / count as f64)
    }

    /// Velocity gradient, equivalent strain rate and viscosity at the current state (one task
    /// per particle).
    fn update_viscosity(&mut self) -> Result<(), StepError> {
        let re = self.physics.re_over_l0 * self.l0;
        let consts = self.step.lattice_constants()[1];
        let list = self.step.neighbor_list(&self.particles.position)?;
        let ctx = OperatorContext::with_current_distances(
            &self.particles.position,
            list,
            InverseDistance,
            re,
            consts,
        )?;
        velocity_gradient(
            &ctx,
            &CorrectedGradient,
            &self.particles.velocity,
            &mut self.grad,
        )?;
        equivalent_strain_rates(&self.grad, &mut self.epsdot)?;
        let model = &self.materials.viscosity;
        let (eps, temp) = (&self.epsdot, &self.temperature);
        self.eta
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, e)| *e = model.eta(eps[i], temp[i]));
        if let Some(i) = self.eta.iter().position(|e| !(e.is_finite() && *e > 0.0)) {
            return Err(StepError::NonFinite {
                step: Some(self.step.steps()),
                particle: i,
                quantity: "viscosity",
            });
        }
        Ok(())
    }

    /// The dissipation share `s_i` of every particle: 1 for workpiece particles, 1/2 for wall
    /// particles within `1.5 l0` of a workpiece particle (the first wall layer), 0 otherwise.
    fn update_dissipation_share(&mut self) -> Result<(), StepError> {
        let limit2 = (1.5 * self.l0).powi(2);
        let list = self.step.neighbor_list(&self.particles.position)?;
        let p = &self.particles;
        self.share.par_iter_mut().enumerate().for_each(|(i, s)| {
            *s = if p.kind[i] == ParticleKind::Fluid {
                1.0
            } else if list.neighbors(i).iter().any(|&j| {
                let j = j as usize;
                p.kind[j] == ParticleKind::Fluid
                    && (p.position[j] - p.position[i]).norm_squared() < limit2
            }) {
                0.5
            } else {
                0.0
            };
        });
        Ok(())
    }

    /// Advances the simulation by one step (see the [module docs](self)). On error the state is
    /// partly updated and should be discarded.
    pub fn step(&mut self) -> Result<FswStepReport, RunError> {
        let start = self.time();
        let step_err = |source| RunError::Step {
            time: start,
            source,
        };
        self.step.viscous.set_viscosity(&self.eta);
        // Shifted particles carry their temperature by a Taylor correction (the velocity too).
        let mut carried = CarriedFields::new().scalar("temperature", &mut self.temperature);
        let mps = self
            .step
            .step_with(&mut self.particles, &mut carried)
            .map_err(step_err)?;
        let t0 = std::time::Instant::now();
        // Wall velocities at the new time (for the diagnostics and the outputs).
        mps_solvers::set_wall_velocities(&self.step.walls, self.time(), &mut self.particles);
        self.update_viscosity().map_err(step_err)?;
        let t1 = std::time::Instant::now();
        self.update_dissipation_share().map_err(step_err)?;
        let vol = self.particle_volume();
        let (mut dissipation, mut interface_dissipation) = (0.0, 0.0);
        for i in 0..self.eta.len() {
            let phi = self.share[i] * 3.0 * self.eta[i] * self.epsdot[i] * self.epsdot[i] * vol;
            dissipation += phi;
            if self.particles.kind[i] != ParticleKind::Fluid {
                interface_dissipation += phi;
            }
        }
        let t2 = std::time::Instant::now();
        let loads = self.tool_loads().map_err(step_err)?;
        let t3 = std::time::Instant::now();
        self.before_heat(mps.dt, loads.torque).map_err(step_err)?;
        let (heat, plastic_heat, heat_into_tool, heat_to_air) = self.heat_step(start, mps.dt)?;
        self.after_heat(mps.dt);
        let tool_contact_heat = match &self.heat {
            Some(h) => (0..self.is_tool.len())
                .filter(|&i| self.is_tool[i])
                .map(|i| h.particles().source[i] * vol)
                .sum(),
            None => 0.0,
        };
        let dt = mps.dt;
        self.totals.mechanical_work += loads.power * dt;
        self.totals.dissipation += dissipation * dt;
        self.totals.plastic_heat += plastic_heat * dt;
        self.totals.heat_into_tool += heat_into_tool * dt;
        self.totals.heat_to_air += heat_to_air * dt;
        let peak_temperature = self.temperature.iter().copied().fold(f64::MIN, f64::max);
        let t4 = std::time::Instant::now();
        let secs = |a: std::time::Instant, b: std::time::Instant| (b - a).as_secs_f64();
        let stages = FswStageSeconds {
            viscosity: secs(t0, t1),
            dissipation: secs(t1, t2),
            loads: secs(t2, t3),
            heat: secs(t3, t4),
        };
        Ok(FswStepReport {
            mps,
            heat,
            loads,
            dissipation,
            interface_dissipation,
            plastic_heat,
            heat_into_tool,
            tool_contact_heat,
            heat_to_air,
            peak_temperature,
            stages,
        })
    }

    /// Heat step at the current positions: sources, convection flags, conduction into the tool.
    /// Returns the statistics, plastic heat (W), heat into the tool (W), convective loss (W).
    fn heat_step(
        &mut self,
        t0: f64,
        dt: f64,
    ) -> Result<(Option<HeatStats>, f64, f64, f64), RunError> {
        let heat_err = |source| RunError::Heat { time: t0, source };
        let Some(heat) = self.heat.as_mut() else {
            return Ok((None, 0.0, 0.0, 0.0));
        };
        let re = self.physics.re_over_l0 * self.l0;
        let consts = self.step.lattice_constants()[2];
        let vol = self.l0.powi(D as i32);
        let kind = &self.particles.kind;
        let surface = self.step.surface().to_vec();
        {
            let th = heat.particles_mut();
            let gen = &self.materials.heat_generation;
            for i in 0..kind.len() {
                th.source[i] = self.share[i] * gen.rate_from_viscosity(self.eta[i], self.epsdot[i]);
                th.convection[i] = if self.bottom[i] {
                    self.physics.backing_h
                } else if surface.get(i).copied().unwrap_or(false) {
                    self.physics.air_h
                } else {
                    0.0
                };
            }
        }
        let plastic: f64 = heat.particles().source.iter().map(|q| q * vol).sum();
        self.extras.add_friction_sources(heat.particles_mut());
        let list = self
            .step
            .neighbor_list(&self.particles.position)
            .map_err(|source| RunError::Step { time: t0, source })?;
        let ctx = OperatorContext::with_current_distances(
            &self.particles.position,
            list,
            InverseDistance,
            re,
            consts,
        )
        .map_err(|e| heat_err(HeatError::from(e)))?;
        // The heat solver tallies the conduction into the tool at T^n (`set_tally`).
        let stats = heat
            .step(&ctx, dt, &mut self.temperature)
            .map_err(heat_err)?;
        let heat_into_tool = stats.tally_inflow;
        let to_air = stats.energy.convection_loss / dt;
        Ok((Some(stats), plastic, heat_into_tool, to_air))
    }

    /// Force, torque and power of the tool on the workpiece, stress- and pair-based (see
    /// [`ToolLoads`]).
    fn tool_loads(&mut self) -> Result<ToolLoads, StepError> {
        let re = self.physics.re_over_l0 * self.l0;
        let [_, c_g, c_l] = self.step.lattice_constants();
        let t = self.time();
        let motion = *self.motion();
        let origin = motion.origin(t);
        let axis = motion.axis().into_inner();
        let vol = self.particle_volume();
        let delta = SHELL_LAYERS * self.l0;
        let h = 1e-3 * self.l0;
        let list = self.step.neighbor_list(&self.particles.position)?;
        let p = &self.particles;
        let ctx_l =
            OperatorContext::with_current_distances(&p.position, list, InverseDistance, re, c_l)?;
        let ctx_g =
            OperatorContext::with_current_distances(&p.position, list, InverseDistance, re, c_g)?;
        let visc = VariableCoefficientLaplacian {
            coefficient: &self.eta,
        };
        let grad = MinimumValue(StandardGradient);
        let (is_tool, eta, vgrad) = (&self.is_tool, &self.eta, &self.grad);
        let surface = &*self.surface;
        let distance = |x: &Vector3<f64>| surface.distance(&motion.to_tool(x, t));
        let per_particle: Vec<ToolLoads> = (0..p.len())
            .into_par_iter()
            .map_init(
                || (Vec::new(), Vec::new()),
                |(a, g), i| {
                    let mut out = ToolLoads::default();
                    if p.kind[i] != ParticleKind::Fluid {
                        return out;
                    }
                    // Stress-based: the shell 0 < d < delta.
                    let x = lift(&p.position[i]);
                    let d = distance(&x);
                    if d > 0.0 && d < delta {
                        let mut nu = Vector3::zeros();
                        for k in 0..D {
                            let mut e = Vector3::zeros();
                            e[k] = h;
                            nu[k] = (distance(&(x + e)) - distance(&(x - e))) / (2.0 * h);
                        }
                        if nu.norm() > 0.0 {
                            let nu = nu.normalize();
                            let l = &vgrad[i];
                            let mut sigma = nalgebra::Matrix3::<f64>::zeros();
                            for r in 0..D {
                                for c in 0..D {
                                    sigma[(r, c)] = eta[i] * (l[(r, c)] + l[(c, r)]);
                                }
                                sigma[(r, r)] -= p.pressure[i];
                            }
                            let traction = -(sigma * nu) * (vol / delta);
                            let r = x - origin;
                            out.force = traction;
                            out.torque = axis.cross(&r).dot(&traction);
                            out.power = motion.rigid_velocity(&x, t).dot(&traction);
                        }
                    }
                    // Pair-based: the step's own pair terms with tool neighbours.
                    if !list.neighbors(i).iter().any(|&j| is_tool[j as usize]) {
                        return out;
                    }
                    LaplacianScheme::<D>::row_coefficients(&visc, &ctx_l, i, a);
                    grad.row_weights(&ctx_g, i, g);
                    let hat = grad.reference_value(&ctx_g, i, &p.pressure);
                    for ((&j, &aij), gij) in list.neighbors(i).iter().zip(a.iter()).zip(g.iter()) {
                        let j = j as usize;
                        if !is_tool[j] {
                            continue;
                        }
                        let fij = lift(
                            &((p.velocity[j] - p.velocity[i]) * (aij * vol)
                                - gij * ((p.pressure[j] - hat) * vol)),
                        );
                        out.pair_force += fij;
                        out.pair_torque += (lift(&p.position[j]) - origin).cross(&fij).dot(&axis);
                        out.pair_power += fij.dot(&lift(&p.velocity[j]));
                    }
                    out
                },
            )
            .collect();
        Ok(per_particle
            .iter()
            .fold(ToolLoads::default(), |acc, l| ToolLoads {
                force: acc.force + l.force,
                torque: acc.torque + l.torque,
                power: acc.power + l.power,
                pair_force: acc.pair_force + l.pair_force,
                pair_torque: acc.pair_torque + l.pair_torque,
                pair_power: acc.pair_power + l.pair_power,
            }))
    }
}
