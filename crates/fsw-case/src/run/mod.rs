//! A whole FSW run from a validated scene file: build the particles, step to the end time,
//! write the outputs into one run directory (each file atomically: a failed run leaves only
//! complete files), checkpoint, and summarise.
//!
//! Outputs in the run directory:
//!
//! | file | content |
//! |---|---|
//! | `frame_NNNNNN.vtu`, `particles.pvd` | particles every `time.output_every` steps: velocity, pressure, temperature, viscosity, strain rate, kind, joint side |
//! | `series.csv`, `series.png` | one row per output step (columns in [`SERIES_COLUMNS`] with the continuum diagnostics' [`DIAGNOSTIC_COLUMNS`] before the final `step_seconds`) and its plot |
//! | `temperature.png`, `speed.png` | the last state on the vertical section through the tool axis along the weld (3-D) or the plane (plan view): temperature, and speed with velocity arrows |
//! | `probes.csv`, `probes.png` | the `[[probe]]` thermocouples every `time.probe_every` steps and their plot ([`crate::probes`]) |
//! | `tracer_section_NNNNNN.png`, `tracer_plan_NNNNNN.png`, `tracer_paths.png` | joint-side colours on the vertical section and on the plan section at mid-probe depth every output step, the seeded particles' paths at the end ([`crate::tracers`]) |
//! | `summary.txt` | the [`RunSummary`]: finished, interrupted (resume it), or the failure |
//! | `scene.toml` | the scene the run read (what [`resume_run`] continues) |
//! | `checkpoint.bin` | the complete state ([`Checkpoint`]) every [`RunOptions::checkpoint_every`] steps, on interruption and before a failed step; removed when the run finishes |
//! | `before_failure.vtu` | after a failed step: the state before it |
//!
//! # Guarantees
//!
//! - Every file is written atomically (temporary sibling, then rename); stale temporaries of a
//!   killed run are removed at the next start.
//! - An output step writes its frame, then its `series.csv` row, then its `particles.pvd` entry:
//!   every CSV row has its frame, the PVD lists only complete frames.
//! - A resumed run is bitwise identical to an uninterrupted one (frames, CSV but its
//!   `step_seconds` column, summary but its wall time).
//! - Until a run ends its directory has no `summary.txt`; a finished, interrupted or failed
//!   run's summary says which (`status` line).
//! - Nothing is allocated per step of the run: memory is bounded by the particles and the
//!   output count (itself bounded by [`MAX_OUTPUTS`](crate::config::MAX_OUTPUTS)).

use crate::checkpoint::{Checkpoint, DriverState, CHECKPOINT_FILE};
use crate::config::{SceneConfig, SceneKind, ValidatedScene};
use crate::diagnostics::{DiagnosticProbe, DiagnosticSummary, DIAGNOSTIC_COLUMNS};
use crate::error::FswError;
use crate::limits::check_resources;
use crate::motion::ToolMotion;
use crate::observers::Observers;
use crate::output::chart::{line_panels, Axes, Panel, Series};
use crate::output::{
    render_section, write_atomic, write_output, OutputError, ParticleFrame, PvdIndex, SectionFill,
    SectionImage, SectionPlane, TimeSeries,
};
use crate::process::Phase;
use crate::rundir::{self, FAILURE_FRAME, SCENE_FILE, SUMMARY_FILE};
use crate::scene::{build_plan_view, build_scene, ParticleRole, Scene};
use crate::simulation::{
    lift, Disc, FswSimulation, HeatSplit, SimError, SimulationState, SurfaceDistance,
};
use crate::tool::{Tool, ToolShape};
use nalgebra::Vector3;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Failures of an FSW run: the simulation's own ([`SimError`]) and those of the run around it
/// (scene file, outputs, checkpoints, run directory).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The simulation failed (set-up, MPS step, heat step, blow-up).
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A scene file is invalid.
    #[error(transparent)]
    Scene(#[from] crate::config::SceneError),
    /// Writing an output failed.
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    /// A checkpoint could not be written, read or used.
    #[error(transparent)]
    Checkpoint(#[from] crate::checkpoint::CheckpointError),
    /// The run directory cannot be used as asked.
    #[error(transparent)]
    Directory(#[from] crate::rundir::DirectoryError),
}

impl From<FswError> for RunError {
    fn from(e: FswError) -> Self {
        Self::Sim(SimError::Setup(e))
    }
}

impl RunError {
    /// Whether a step of the simulation failed (the MPS step, the heat step or a blow-up), so
    /// that the state before it is worth keeping.
    pub fn is_step_failure(&self) -> bool {
        matches!(
            self,
            RunError::Sim(SimError::Step { .. } | SimError::Heat { .. } | SimError::BlowUp { .. })
        )
    }
}

/// Columns of `series.csv` (SI units; 2-D figures are per metre of depth). `phase` is the
/// process phase ([`Phase::code`]: 0 plunge, 1 dwell, 2 weld); `shoulder_depth_m` the depth of
/// the shoulder face's centre below the plate's top (negative above it); the heat shares are
/// those of [`HeatSplit`] (fractions of `heat_generated_J`); then the asymmetry shares
/// `f_RA`, `f_AR` of [`crate::tracers`], then the energy balance of the step's own viscous
/// pair forces at the prediction `u*`: `pair_dissipation_W`
/// ([`mps_solvers::ViscousStats::pair_dissipation`] times `l0^D`), `viscous_wall_power_W`
/// (the power the tool and the walls put in through those forces,
/// [`mps_solvers::ViscousStats::wall_power`] times `l0^D`), `viscous_damping_W` (backward
/// Euler's own dissipation, [`mps_solvers::ViscousStats::damping_per_mass`] times the particle
/// mass) and `correction_power_W` (the kinetic energy the pressure correction added per
/// second, [`mps_solvers::StepReport::correction_power`]), then
/// `prediction_dissipation_W`, the strain-rate dissipation of the prediction `u*`
/// ([`FswStepReport::prediction_dissipation`](crate::simulation::FswStepReport::prediction_dissipation),
/// NaN where it was not computed).
/// `step_seconds` (wall-clock) stays the last column.
pub const SERIES_COLUMNS: [&str; 33] = [
    "time_s",
    "peak_temperature_K",
    "mean_temperature_under_shoulder_K",
    "max_speed_m_s",
    "tool_torque_N_m",
    "omega_times_torque_W",
    "mechanical_power_W",
    "pair_torque_N_m",
    "traverse_force_N",
    "viscous_dissipation_W",
    "plastic_heat_W",
    "total_plastic_heat_J",
    "heat_into_tool_W",
    "tool_contact_heat_W",
    "heat_to_air_W",
    "pressure_iterations",
    "viscous_iterations",
    "phase",
    "shoulder_depth_m",
    "friction_heat_W",
    "heat_generated_J",
    "heat_share_workpiece",
    "heat_share_tool",
    "heat_share_backing",
    "heat_share_air",
    "retreating_share_on_advancing_side",
    "advancing_share_on_retreating_side",
    "pair_dissipation_W",
    "viscous_wall_power_W",
    "viscous_damping_W",
    "correction_power_W",
    "prediction_dissipation_W",
    "step_seconds",
];

pub use crate::rundir::{PROBES_FILE, PROBES_PLOT, TRACER_PATHS};

/// Wall-clock seconds between checkpoints when [`RunOptions::checkpoint_every`] is not given.
pub const DEFAULT_CHECKPOINT_SECONDS: f64 = 300.0;

/// Progress of a run, reported after every step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Completed steps.
    pub step: u64,
    /// Steps of the whole run.
    pub total_steps: u64,
    /// Steps completed before this session (the checkpoint's step when resumed, else 0).
    pub resumed_from: u64,
    /// Simulated time (s).
    pub time: f64,
    /// End time (s).
    pub end_time: f64,
    /// Wall-clock seconds since this session's first step.
    pub elapsed: f64,
}

impl Progress {
    /// Estimated wall-clock seconds left, from the mean step time of this session.
    pub fn eta_seconds(&self) -> f64 {
        let done = self.step.saturating_sub(self.resumed_from);
        if done == 0 {
            return f64::NAN;
        }
        self.elapsed / done as f64 * self.total_steps.saturating_sub(self.step) as f64
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunStatus {
    /// It reached the end time.
    Finished,
    /// It was stopped ([`RunOptions::stop`]) after a complete step and checkpointed: continue
    /// it with [`resume_run`].
    Interrupted,
}

/// How a run is driven: checkpoints, interruption, the output directory, limits.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Write a checkpoint every this many steps (`Some(0)`: only when interrupted or before a
    /// failure); `None`: every [`DEFAULT_CHECKPOINT_SECONDS`] of wall time. A checkpoint falls
    /// on the first step at or after that which is a multiple of the scene's
    /// `physics.preconditioner_steps` (default 3), so that the resumed run is bitwise the
    /// uninterrupted one.
    pub checkpoint_every: Option<u64>,
    /// Checked after every step: once set, the run goes on to the next multiple of
    /// `physics.preconditioner_steps` (at most 2 more steps by default), writes its outputs, a
    /// checkpoint, the pictures of the last state and an "interrupted" summary, and returns
    /// with [`RunStatus::Interrupted`].
    pub stop: Option<Arc<AtomicBool>>,
    /// Replace an earlier run in the directory (its files, and only those, are removed first).
    pub overwrite: bool,
    /// Refuse scenes of more particles than this instead of checking the available memory
    /// ([`check_resources`]).
    pub max_particles: Option<u64>,
    /// The scene file's text, kept in the run directory as `scene.toml` (default: the
    /// scene's canonical TOML).
    pub scene_text: Option<String>,
}

/// Runs `scene` to its end time, writing into `out_dir` (created if missing; refused if it
/// holds another run); `progress` is called after every step. [`run_scene_with`] with the
/// default options.
///
/// # Errors
/// As [`run_scene_with`].
pub fn run_scene(
    scene: &ValidatedScene,
    out_dir: &Path,
    progress: &mut dyn FnMut(&Progress),
) -> Result<RunSummary, RunError> {
    run_scene_with(scene, out_dir, &RunOptions::default(), progress)
}

/// Runs `scene` with `options` (checkpoints, interruption, overwriting, limits), writing into
/// `out_dir`; `progress` is called after every step.
///
/// Before anything is built or written: the particle count and memory are checked
/// ([`check_resources`]) and the directory is checked ([`rundir::check_new`]).
///
/// # Errors
/// [`SimError::Setup`] for a scene beyond the limits, [`RunError::Directory`] for a directory
/// holding another run (without [`RunOptions::overwrite`]) or an empty path,
/// [`RunError::Output`] / [`RunError::Checkpoint`] when a file cannot be written,
/// [`SimError::Step`] / [`SimError::Heat`] / [`SimError::BlowUp`] (in [`RunError::Sim`]) when a step fails (the
/// directory's summary then says so, and the state before the step is kept as a checkpoint).
pub fn run_scene_with(
    scene: &ValidatedScene,
    out_dir: &Path,
    options: &RunOptions,
    progress: &mut dyn FnMut(&Progress),
) -> Result<RunSummary, RunError> {
    check_resources(scene, options.max_particles)?;
    rundir::check_new(out_dir, options.overwrite)?;
    rundir::prepare_new(out_dir, options.overwrite)?;
    let text = options
        .scene_text
        .clone()
        .unwrap_or_else(|| scene.config.canonical());
    let path = out_dir.join(SCENE_FILE);
    write_output(&path, text.as_bytes())?;
    start(scene, out_dir, options, false, progress)
}

/// Continues the run recorded in `dir` from its checkpoint: the scene is `dir/scene.toml`
/// (checked against the checkpoint's scene hash), the outputs go on in `dir`. The result is
/// bitwise that of an uninterrupted run.
///
/// # Errors
/// As [`check_resume`]; then as [`run_scene_with`].
pub fn resume_run(
    dir: &Path,
    options: &RunOptions,
    progress: &mut dyn FnMut(&Progress),
) -> Result<RunSummary, RunError> {
    let scene = check_resume(dir, options.max_particles)?;
    start(&scene, dir, options, true, progress)
}

/// Checks, before any work, that `dir` holds a run [`resume_run`] can continue; returns its
/// scene.
///
/// # Errors
/// [`RunError::Directory`] when `dir` holds no resumable run (no checkpoint; a finished run),
/// [`RunError::Scene`] for a missing or invalid `scene.toml`, [`SimError::Setup`] for a scene
/// beyond the limits ([`check_resources`]), [`RunError::Checkpoint`] for a checkpoint of
/// another scene or version, or a damaged one.
pub fn check_resume(dir: &Path, max_particles: Option<u64>) -> Result<ValidatedScene, RunError> {
    let fail = |reason: String| RunError::from(crate::rundir::DirectoryError::new(dir, reason));
    if !dir.is_dir() {
        return Err(fail(
            "no such directory: give the --out directory of the run to resume".into(),
        ));
    }
    let checkpoint = dir.join(CHECKPOINT_FILE);
    if !checkpoint.is_file() {
        let finished = std::fs::read_to_string(dir.join(SUMMARY_FILE))
            .is_ok_and(|s| s.starts_with("status                finished"));
        return Err(fail(if finished {
            "the run there has finished: nothing to resume".into()
        } else {
            format!(
                "no {CHECKPOINT_FILE} to resume from (a run writes one every --checkpoint-every N steps, every {DEFAULT_CHECKPOINT_SECONDS} s by default, and when interrupted): start it again with mps-fsw run ... --overwrite"
            )
        }));
    }
    let scene_path = dir.join(SCENE_FILE);
    let label = scene_path.display().to_string();
    let text = SceneConfig::read_text(&scene_path)?;
    let scene = SceneConfig::parse(&text, &label)?.validate(&label)?;
    check_resources(&scene, max_particles)?;
    let dim = if scene.kind == SceneKind::PlanView {
        2
    } else {
        3
    };
    crate::checkpoint::verify(&checkpoint, scene.hash(), dim)?;
    Ok(scene)
}

/// Builds the simulation of `scene` and drives it (from the checkpoint in `out_dir` when
/// `resume`).
fn start(
    scene: &ValidatedScene,
    out_dir: &Path,
    options: &RunOptions,
    resume: bool,
    progress: &mut dyn FnMut(&Progress),
) -> Result<RunSummary, RunError> {
    match scene.kind {
        SceneKind::Volume => {
            Driver::new(volume_simulation(scene)?, scene, out_dir, options, resume)?.run(progress)
        }
        SceneKind::PlanView => Driver::new(
            plan_view_simulation(scene)?,
            scene,
            out_dir,
            options,
            resume,
        )?
        .run(progress),
    }
}

/// The 3-D coupled simulation of a volume scene, at `t = 0` (particles at rest, ambient
/// temperature), with the scene's materials and contact condition.
///
/// # Errors
/// [`SimError::Setup`] when the scene cannot be built, [`SimError::Step`] / [`SimError::Heat`]
/// when the solvers refuse their parameters.
pub fn volume_simulation(scene: &ValidatedScene) -> Result<FswSimulation<3>, RunError> {
    let support = scene.tool.shoulder.radius() + scene.plate.thickness;
    let particles = build_scene(&scene.plate, &scene.tool, &scene.motion, support)?;
    let tool = Box::new(Tool {
        shoulder: scene.tool.shoulder,
        probe: scene.tool.probe,
    });
    coupled_simulation(particles, scene.motion, tool, scene)
}

/// The coupled simulation of `particles` with the tool `surface` moving by `motion`, at the
/// scene's spacing, time step, materials and physics, with its temperature-dependent thermal
/// properties and contact condition applied.
fn coupled_simulation<const D: usize>(
    particles: Scene<D>,
    motion: ToolMotion,
    surface: Box<dyn SurfaceDistance>,
    scene: &ValidatedScene,
) -> Result<FswSimulation<D>, RunError> {
    let mut sim = FswSimulation::<D>::new(
        particles,
        motion,
        surface,
        scene.plate.spacing,
        scene.dt,
        scene.materials.fsw_materials(scene.physics.ambient),
        scene.physics,
    )?;
    let m = &scene.materials;
    if m.is_temperature_dependent() {
        sim.set_thermal_laws(m.workpiece_thermal.clone(), m.tool_thermal.clone());
    }
    if !scene.contact.is_sticking() {
        sim.set_contact_model(scene.contact);
    }
    Ok(sim)
}

/// The 2-D coupled simulation of a plan-view scene (the slice through the probe: no tilt, no
/// thread), at `t = 0`, with the scene's materials and contact condition.
///
/// # Errors
/// As [`volume_simulation`].
pub fn plan_view_simulation(scene: &ValidatedScene) -> Result<FswSimulation<2>, RunError> {
    let mut motion = scene.motion;
    motion.tilt = 0.0;
    motion.thread_pitch = 0.0;
    motion.start.z = 0.0;
    let radius = scene.tool.probe.radius_at(0.0);
    let particles = build_plan_view(&scene.plate, radius, &motion, radius)?;
    coupled_simulation(particles, motion, Box::new(Disc { radius }), scene)
}

mod driver;
mod files;
mod summary;

use driver::{Driver, Labels};
pub use files::describe_process;
pub use summary::RunSummary;
