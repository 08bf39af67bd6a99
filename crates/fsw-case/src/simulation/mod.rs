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
//!    compressibility [`FswPhysics::compressibility`] (default aluminium's `1/K`) on the
//!    diagonal, the [`MinimumValue`] pressure
//!    gradient; the tool particles are walls with the prescribed velocity of
//!    [`ToolKinematics`] (rigid motion plus the thread velocity on the probe's lateral face)
//!    and move by the exact rigid motion; the plate's edges are walls at rest (clamped);
//! 2. the velocity gradient `L_i` at the new positions ([`CorrectedGradient`](mps_kernels::CorrectedGradient)), the equivalent
//!    strain rate `epsdot_i = sqrt(2/3 D:D)` with `D = (L + L^T)/2`, and the viscosity
//!    `eta_i^{k+1} = eta(epsdot_i, T_i^k)` of the flow-stress law ([`ViscosityModel`](materials::ViscosityModel);
//!    Sellars–Tegart `eta = sigma / (3 epsdot)` for the paper's case) on every particle (fluid
//!    and walls alike, so the wall coupling `eta_ij` is the harmonic mean of two evaluations
//!    of the same law);
//! 3. heat (when on): the plastic heat `Q_i = beta * 3 eta_i epsdot_i^2` (`= beta sigma epsdot`,
//!    `beta` = 0.9 by default, the scene key `material.heat_fraction`)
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

mod error;
mod extras;
mod heat;
pub mod kinematics;
mod loads;
mod physics;
mod report;
pub mod state;
mod strain;
pub mod surface;

pub use error::SimError;
pub use extras::HeatSplit;
pub use kinematics::{lift, project, ToolKinematics};
pub use loads::{EnergyTotals, ToolLoads};
pub use physics::{default_regularisation, FswPhysics, FswPressureSource, PlasticHeatSource};
pub use report::{FswStageSeconds, FswStepReport};
pub use state::{NonFiniteValue, SimulationState};
use strain::PredictionScratch;
pub use surface::{Disc, SurfaceDistance};

use crate::error::FswError;
use crate::material::FswMaterials;
use crate::motion::ToolMotion;
use crate::scene::{JointSide, ParticleRole, Scene};
use mps_kernels::{InverseDistance, MinimumValue, StandardGradient};
use mps_solvers::heat::{HeatSettings, HeatSolver, ThermalParticles};
use mps_solvers::linear::{make_solver, LinearSolver, SolverSettings};
use mps_solvers::CarriedFields;
use mps_solvers::{
    ImplicitViscosity, ParticleKind, Particles, SemiImplicitStep, StepConfig, StepError,
    TimeStepControl,
};
use nalgebra::{SMatrix, SVector};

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
    epsdot: Vec<f64>,
    grad: Vec<SMatrix<f64, D, D>>,
    share: Vec<f64>,
    /// Scratch of [`prediction_dissipation`](Self::prediction_dissipation): the prediction
    /// `u*`, its velocity gradient and its strain rate.
    prediction: PredictionScratch<D>,
    /// The buffers of [`PlasticHeatSource::Normalised`].
    pair_heat: heat::PairHeat<D>,
    /// The per-particle rows of the stress-based tool loads, kept between steps.
    load_rows: Vec<ToolLoads>,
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
    /// [`SimError::Setup`] for non-positive `l0`, `dt` or material values, a scene without
    /// workpiece or tool particles; [`SimError::Step`] / [`SimError::Heat`] where the solvers
    /// refuse their parameters.
    pub fn new(
        scene: Scene<D>,
        motion: ToolMotion,
        surface: Box<dyn SurfaceDistance>,
        l0: f64,
        dt: f64,
        materials: FswMaterials,
        physics: FswPhysics,
    ) -> Result<Self, SimError> {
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
        cfg.preconditioner_steps = physics.preconditioner_steps;
        cfg.regularisation = physics.regularisation;
        cfg.surface = physics.surface;
        let eta0 = materials.viscosity.eta(0.0, physics.ambient);
        crate::error::positive("viscosity at rest", eta0, "Pa s")?;
        let eta = vec![eta0; n];
        let mut viscous = ImplicitViscosity::new(eta)
            .with_solver(physics.viscous_solver)
            .with_form(physics.viscous_form)
            .with_settings(SolverSettings::with_relative_tolerance(
                physics.viscous_tolerance,
            ));
        // The run's energy columns come from the step's own pair forces.
        viscous.energy_audit = true;
        let walls = ToolKinematics::new(motion, &scene.roles);
        let mut step = SemiImplicitStep::new(
            cfg,
            InverseDistance,
            viscous,
            physics.pressure_source,
            MinimumValue(StandardGradient),
            make_solver(
                physics.pressure_solver,
                SolverSettings::with_relative_tolerance(physics.pressure_tolerance),
            ),
            walls,
        )
        .map_err(|source| SimError::Step { time: 0.0, source })?;
        // The pair-based tool loads are the step's own pair forces of the tool particles.
        step.record_wall_forces(Some(&is_tool));
        let heat = if physics.heat {
            let heat_err = |source| SimError::Heat { time: 0.0, source };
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
            epsdot: vec![0.0; n],
            grad: vec![SMatrix::zeros(); n],
            share: vec![0.0; n],
            prediction: PredictionScratch::default(),
            pair_heat: heat::PairHeat::default(),
            load_rows: Vec::new(),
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
        &self.step.viscous.eta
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
    /// Whether the following steps compute the viscous solve's energy audit
    /// ([`mps_solvers::ViscousStats::pair_dissipation`] and
    /// [`wall_power`](mps_solvers::ViscousStats::wall_power), one more pass over the pairs:
    /// about 4 % of a Model 1 step) and the dissipation of the prediction
    /// ([`FswStepReport::prediction_dissipation`], one more velocity-gradient pass). On from
    /// [`new`](Self::new); the run driver turns it on only for the steps whose figures it
    /// records.
    pub fn set_energy_audit(&mut self, on: bool) {
        self.step.viscous.energy_audit = on;
    }
    /// Particle volume `l0^D` (m^D).
    pub fn particle_volume(&self) -> f64 {
        self.l0.powi(D as i32)
    }
    /// Mass of one particle in the momentum equation, `rho l0^D` (kg; kg/m in 2-D).
    pub fn particle_mass(&self) -> f64 {
        self.step.config().rho * self.particle_volume()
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

    /// Advances the simulation by one step (see the [module docs](self)). On error the state is
    /// partly updated and should be discarded.
    pub fn step(&mut self) -> Result<FswStepReport, SimError> {
        let start = self.time();
        let step_err = |source| SimError::Step {
            time: start,
            source,
        };
        // Shifted particles carry their temperature by a Taylor correction (the velocity too).
        let mut carried = CarriedFields::new().scalar("temperature", &mut self.temperature);
        let mps = self
            .step
            .step_with(&mut self.particles, &mut carried)
            .map_err(step_err)?;
        let t0 = std::time::Instant::now();
        // Wall velocities at the new time (for the diagnostics and the outputs).
        mps_solvers::set_wall_velocities(&self.step.walls, self.time(), &mut self.particles);
        // The one neighbour list of the stages below (strain rate, shares, loads, heat).
        self.step
            .neighbor_list(&self.particles.position)
            .map_err(step_err)?;
        self.update_viscosity().map_err(step_err)?;
        let t1 = std::time::Instant::now();
        self.update_dissipation_share().map_err(step_err)?;
        let vol = self.particle_volume();
        let (mut dissipation, mut interface_dissipation) = (0.0, 0.0);
        let eta = &self.step.viscous.eta;
        for (i, &e) in eta.iter().enumerate() {
            let phi = strain::cell_dissipation(self.share[i], e, self.epsdot[i], vol);
            dissipation += phi;
            if self.particles.kind[i] != ParticleKind::Fluid {
                interface_dissipation += phi;
            }
        }
        let prediction_dissipation = if self.step.viscous.energy_audit {
            self.prediction_dissipation().map_err(step_err)?
        } else {
            None
        };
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
            prediction_dissipation,
            plastic_heat,
            heat_into_tool,
            tool_contact_heat,
            heat_to_air,
            peak_temperature,
            stages,
        })
    }
}
