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
use crate::observers::Observers;
use crate::output::chart::{line_panels, Axes, Panel, Series};
use crate::output::{
    render_section, write_atomic, OutputError, ParticleFrame, PvdIndex, SectionFill, SectionImage,
    SectionPlane, TimeSeries,
};
use crate::process::Phase;
use crate::rundir::{self, FAILURE_FRAME, SCENE_FILE, SUMMARY_FILE};
use crate::scene::{build_plan_view, build_scene, ParticleRole};
use crate::simulation::{lift, Disc, FswSimulation, HeatSplit, SimError, SimulationState};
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
/// those of [`HeatSplit`] (fractions of `heat_generated_J`); the last two the asymmetry shares
/// `f_RA`, `f_AR` of [`crate::tracers`]. `step_seconds` (wall-clock) stays the last column.
pub const SERIES_COLUMNS: [&str; 28] = [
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

/// What a run reports when it finishes or is interrupted.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    /// Finished or interrupted.
    pub status: RunStatus,
    /// Model run.
    pub kind: SceneKind,
    /// Particles (all kinds) and of them workpiece (fluid) particles.
    pub particles: usize,
    /// Workpiece particles.
    pub workpiece_particles: usize,
    /// Tool particles.
    pub tool_particles: usize,
    /// Steps taken.
    pub steps: u64,
    /// Steps of the whole run.
    pub total_steps: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Wall-clock seconds of the stepping (outputs included; all sessions of a resumed run).
    pub wall_seconds: f64,
    /// Highest temperature reached (K).
    pub peak_temperature: f64,
    /// Mean tool torque over the second half of the run (N m; N in 2-D).
    pub mean_torque: f64,
    /// Mean `omega * M` over the second half of the run (W; W/m in 2-D).
    pub mean_power: f64,
    /// Mean viscous dissipation over the second half (W; W/m in 2-D).
    pub mean_dissipation: f64,
    /// Largest workpiece speed at the end (m/s).
    pub max_speed: f64,
    /// Mean viscous and pressure solver iterations per step.
    pub mean_iterations: (f64, f64),
    /// Void, low-density, flash and spike figures of the run ([`crate::diagnostics`]).
    pub diagnostics: DiagnosticSummary,
    /// The materials ([`SceneMaterials::describe`](crate::SceneMaterials::describe)).
    pub materials: String,
    /// The workpiece's name (`"A1100"`, `"AA6061"`, ...).
    pub material: String,
    /// The contact condition ([`ContactModel::describe`](crate::ContactModel::describe)).
    pub contact: String,
    /// The process phases, e.g. `"plunge to 0.02 s, dwell to 0.05 s, weld"`.
    pub process: String,
    /// Mean friction heat of the slipping contact over the second half (W; W/m in 2-D).
    pub mean_friction_heat: f64,
    /// Where the generated heat has gone ([`HeatSplit`]).
    pub heat_split: HeatSplit,
    /// The asymmetry shares `(f_RA, f_AR)` at the end ([`crate::tracers`]).
    pub asymmetry: (f64, f64),
    /// Highest reading of every thermocouple probe (K).
    pub probe_peaks: Vec<(String, f64)>,
    /// Run directory.
    pub out_dir: PathBuf,
}

impl std::fmt::Display for RunSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let unit = |u3: &'static str, u2: &'static str| {
            if self.kind == SceneKind::PlanView {
                u2
            } else {
                u3
            }
        };
        match self.status {
            RunStatus::Finished => writeln!(f, "status                finished")?,
            RunStatus::Interrupted => writeln!(
                f,
                "status                interrupted at step {} of {}: continue with `mps-fsw resume {}`",
                self.steps,
                self.total_steps,
                self.out_dir.display()
            )?,
        }
        writeln!(f, "model                 {:?}", self.kind)?;
        writeln!(f, "material              {}", self.materials)?;
        writeln!(f, "contact               {}", self.contact)?;
        writeln!(f, "process               {}", self.process)?;
        writeln!(
            f,
            "particles             {} ({} workpiece, {} tool)",
            self.particles, self.workpiece_particles, self.tool_particles
        )?;
        writeln!(
            f,
            "steps                 {} to t = {:.4} s",
            self.steps, self.time
        )?;
        writeln!(
            f,
            "wall time             {:.1} s ({:.3} s per step)",
            self.wall_seconds,
            self.wall_seconds / self.steps.max(1) as f64
        )?;
        writeln!(f, "peak temperature      {:.1} K", self.peak_temperature)?;
        writeln!(
            f,
            "mean torque           {:.3} {} (second half of the run)",
            self.mean_torque,
            unit("N m", "N m/m")
        )?;
        writeln!(
            f,
            "mean power omega M    {:.1} {} (dissipation {:.1})",
            self.mean_power,
            unit("W", "W/m"),
            self.mean_dissipation
        )?;
        if self.mean_friction_heat != 0.0 {
            writeln!(
                f,
                "mean friction heat    {:.1} {} (second half of the run)",
                self.mean_friction_heat,
                unit("W", "W/m")
            )?;
        }
        let h = &self.heat_split;
        let sh = h.shares();
        writeln!(
            f,
            "heat split            {:.4e} {} generated: workpiece {:.1} %, tool {:.1} %, backing plate {:.1} %, air {:.1} % (sum {:.2} %)",
            h.generated,
            unit("J", "J/m"),
            100.0 * sh[0],
            100.0 * sh[1],
            100.0 * sh[2],
            100.0 * sh[3],
            100.0 * sh.iter().sum::<f64>()
        )?;
        writeln!(
            f,
            "asymmetry             behind the tool: {:.1} % of the advancing side's material came from the retreating side, {:.1} % of the retreating side's from the advancing side",
            100.0 * self.asymmetry.0,
            100.0 * self.asymmetry.1
        )?;
        if !self.probe_peaks.is_empty() {
            let list: Vec<String> = self
                .probe_peaks
                .iter()
                .map(|(n, t)| format!("{n} {t:.1}"))
                .collect();
            writeln!(f, "probe peaks (K)       {}", list.join(", "))?;
        }
        writeln!(f, "max workpiece speed   {:.4} m/s", self.max_speed)?;
        writeln!(
            f,
            "solver iterations     {:.1} viscous (3 components summed in 3-D), {:.1} pressure per step",
            self.mean_iterations.0, self.mean_iterations.1
        )?;
        writeln!(f, "{}", self.diagnostics)?;
        write!(f, "outputs               {}", self.out_dir.display())
    }
}

/// How a run is driven: checkpoints, interruption, the output directory, limits.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Write a checkpoint every this many steps (`Some(0)`: only when interrupted or before a
    /// failure); `None`: every [`DEFAULT_CHECKPOINT_SECONDS`] of wall time.
    pub checkpoint_every: Option<u64>,
    /// Checked after every step: once set, the run finishes the step, writes its outputs, a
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
    write_atomic(&path, text.as_bytes()).map_err(|source| OutputError::Io {
        path: path.display().to_string(),
        source,
    })?;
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
    let sim = FswSimulation::<3>::new(
        particles,
        scene.motion,
        tool,
        scene.plate.spacing,
        scene.dt,
        scene.materials.fsw_materials(scene.physics.ambient),
        scene.physics,
    )?;
    Ok(configure(sim, scene))
}

/// Applies the scene's temperature-dependent thermal properties and contact condition.
fn configure<const D: usize>(
    mut sim: FswSimulation<D>,
    scene: &ValidatedScene,
) -> FswSimulation<D> {
    let m = &scene.materials;
    if m.is_temperature_dependent() {
        sim.set_thermal_laws(m.workpiece_thermal.clone(), m.tool_thermal.clone());
    }
    if !scene.contact.is_sticking() {
        sim.set_contact_model(scene.contact);
    }
    sim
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
    let sim = FswSimulation::<2>::new(
        particles,
        motion,
        Box::new(Disc { radius }),
        scene.plate.spacing,
        scene.dt,
        scene.materials.fsw_materials(scene.physics.ambient),
        scene.physics,
    )?;
    Ok(configure(sim, scene))
}

/// Integer labels of the frames: particle kind (0 workpiece, 1 edge, 2 tool), joint side.
struct Labels {
    kind: Vec<i32>,
    side: Vec<i32>,
}

/// The stepping loop, its outputs and its checkpoints, for either dimension.
struct Driver<'a, const D: usize> {
    sim: FswSimulation<D>,
    scene: &'a ValidatedScene,
    out_dir: &'a Path,
    options: &'a RunOptions,
    labels: Labels,
    diagnostics: DiagnosticProbe<D>,
    series: TimeSeries,
    pvd: PvdIndex,
    /// Counters and sums (its rows and frames live in `series` and `pvd`, the probe and
    /// tracer rows in `observers`).
    tally: DriverState,
    observers: Observers,
    hash: u64,
    resumed_from: u64,
    /// The step being taken (for the failure summary).
    current: u64,
}

impl<'a, const D: usize> Driver<'a, D> {
    /// Sets up the outputs: a new run writes frame 0; a resumed one restores its checkpoint,
    /// drops what was written after it and rewrites the series and the index.
    fn new(
        mut sim: FswSimulation<D>,
        scene: &'a ValidatedScene,
        out_dir: &'a Path,
        options: &'a RunOptions,
        resume: bool,
    ) -> Result<Self, RunError> {
        let labels = Labels {
            kind: sim
                .roles()
                .iter()
                .map(|r| match r {
                    ParticleRole::Workpiece => 0,
                    ParticleRole::Edge => 1,
                    ParticleRole::Tool(_) => 2,
                })
                .collect(),
            side: sim.sides().iter().map(|s| *s as i32).collect(),
        };
        let mut observers = Observers::new(&sim, scene, out_dir);
        let diagnostics = DiagnosticProbe::for_scene(scene)?;
        // The continuum diagnostics go before the timing column, which stays the last.
        let (physics, timing) = SERIES_COLUMNS.split_at(SERIES_COLUMNS.len() - 1);
        let columns: Vec<&str> = physics
            .iter()
            .chain(&DIAGNOSTIC_COLUMNS)
            .chain(timing)
            .copied()
            .collect();
        let mut series = TimeSeries::new(out_dir.join("series.csv"), &columns);
        let mut pvd = PvdIndex::new(out_dir.join("particles.pvd"));
        let hash = scene.hash();
        let mut tally = DriverState {
            total_steps: scene.total_steps(),
            last_peak: f64::NAN,
            last_max_speed: f64::NAN,
            ..DriverState::default()
        };
        if resume {
            let c = Checkpoint::<D>::read(&out_dir.join(CHECKPOINT_FILE), hash)?;
            sim.restore_state(&c.sim)?;
            rundir::prepare_resume(out_dir, sim.steps())?;
            let mut driver = c.driver;
            series.set_rows(std::mem::take(&mut driver.series_rows))?;
            pvd.set_entries(std::mem::take(&mut driver.frames));
            observers.restore(
                std::mem::take(&mut driver.probe_rows),
                std::mem::take(&mut driver.tracer_rows),
            )?;
            series.write()?;
            pvd.write()?;
            observers.write_probes()?;
            tally = driver;
        } else {
            rundir::clean_temporaries(out_dir)?;
            observers.sample(&sim)?;
            observers.step_pictures(&sim, scene, out_dir)?;
            observers.write_probes()?;
            write_frame(&sim, &labels, out_dir, &mut pvd)?;
        }
        let resumed_from = sim.steps();
        Ok(Self {
            sim,
            scene,
            out_dir,
            options,
            labels,
            diagnostics,
            series,
            pvd,
            tally,
            observers,
            hash,
            resumed_from,
            current: resumed_from,
        })
    }

    /// Steps to the end (or the stop request); on a failure writes the failure summary.
    fn run(mut self, progress: &mut dyn FnMut(&Progress)) -> Result<RunSummary, RunError> {
        let mut before = SimulationState::default();
        match self
            .steps(&mut before, progress)
            .and_then(|status| self.finish(status))
        {
            Ok(summary) => Ok(summary),
            Err(e) => {
                let kept = e.is_step_failure() && self.keep_state_before(&before).is_ok();
                self.write_failure(&e, kept);
                Err(e)
            }
        }
    }

    /// The stepping loop; `before` holds the state at the start of the last step.
    fn steps(
        &mut self,
        before: &mut SimulationState<D>,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<RunStatus, RunError> {
        let scene = self.scene;
        let total = self.tally.total_steps;
        let shoulder = scene.tool.shoulder.radius();
        let depth = -scene.tool.probe.z_range().0;
        let omega = self.sim.motion().omega();
        let start = Instant::now();
        let mut last_checkpoint = Instant::now();
        let session_wall = self.tally.wall_seconds;
        for s in self.sim.steps() + 1..=total {
            self.current = s;
            self.sim.save_state(before);
            let t0 = self.sim.time();
            let r = self.sim.step()?;
            if let Some(bad) = self.sim.find_non_finite() {
                return Err(SimError::BlowUp {
                    step: s,
                    time: t0,
                    field: bad.field,
                    particle: bad.particle,
                }
                .into());
            }
            let visc_it: usize = r.mps.viscous.iterations.iter().sum();
            let t = &mut self.tally;
            t.iterations.0 += visc_it as u64;
            t.iterations.1 += r.mps.pressure.iterations as u64;
            // The second half of the run: steps s > total / 2 (the last total - total / 2).
            if s > total / 2 {
                t.half_sums[0] += r.loads.torque;
                t.half_sums[1] += omega * r.loads.torque;
                t.half_sums[2] += r.dissipation;
                t.half_sums[3] += self.sim.friction_heat();
                t.half_count += 1;
            }
            t.last_peak = r.peak_temperature;
            t.last_max_speed = r.mps.max_speed;
            if s % scene.probe_every as u64 == 0 || s == total {
                self.observers.sample(&self.sim)?;
            }
            if s % scene.output_every as u64 == 0 || s == total {
                let sim = &self.sim;
                let mean_under = sim
                    .mean_temperature_near_tool(shoulder, depth)
                    .unwrap_or(f64::NAN);
                let split = sim.heat_split();
                let shares = split.shares();
                let asym = crate::tracers::asymmetry(sim, self.observers.zone());
                let shoulder_depth = if D == 3 {
                    scene.plate.thickness - sim.motion().origin(sim.time()).z
                } else {
                    0.0
                };
                let row = [
                    sim.time(),
                    r.peak_temperature,
                    mean_under,
                    r.mps.max_speed,
                    r.loads.torque,
                    omega * r.loads.torque,
                    r.loads.power,
                    r.loads.pair_torque,
                    r.loads.force.x,
                    r.dissipation,
                    r.plastic_heat,
                    sim.totals().plastic_heat,
                    r.heat_into_tool,
                    r.tool_contact_heat,
                    r.heat_to_air,
                    r.mps.pressure.iterations as f64,
                    visc_it as f64,
                    sim.motion().phase(sim.time()).code(),
                    shoulder_depth,
                    sim.friction_heat(),
                    split.generated,
                    shares[0],
                    shares[1],
                    shares[2],
                    shares[3],
                    asym.0,
                    asym.1,
                    r.mps.seconds + r.heat.map_or(0.0, |h| h.seconds),
                ];
                let diagnostics = self.diagnostics.measure(sim).row(D);
                let (physics, timing) = row.split_at(row.len() - 1);
                let row: Vec<f64> = physics
                    .iter()
                    .chain(&diagnostics)
                    .chain(timing)
                    .copied()
                    .collect();
                // The frame and its pictures first, then its row, then its index entry.
                let name = format!("frame_{:06}.vtu", sim.steps());
                write_vtu(sim, &self.labels, &self.out_dir.join(&name))?;
                self.observers.step_pictures(sim, scene, self.out_dir)?;
                self.observers.write_probes()?;
                self.series.push(&row)?;
                self.pvd.push(sim.time(), &name)?;
            }
            self.tally.wall_seconds = session_wall + start.elapsed().as_secs_f64();
            progress(&Progress {
                step: s,
                total_steps: total,
                resumed_from: self.resumed_from,
                time: self.sim.time(),
                end_time: scene.end,
                elapsed: start.elapsed().as_secs_f64(),
            });
            let stop = self
                .options
                .stop
                .as_ref()
                .is_some_and(|f| f.load(Ordering::SeqCst));
            let due = match self.options.checkpoint_every {
                Some(0) => false,
                Some(n) => s % n == 0,
                None => last_checkpoint.elapsed().as_secs_f64() >= DEFAULT_CHECKPOINT_SECONDS,
            };
            if s < total && (stop || due) {
                self.checkpoint()?;
                last_checkpoint = Instant::now();
            }
            if stop && s < total {
                return Ok(RunStatus::Interrupted);
            }
        }
        Ok(RunStatus::Finished)
    }

    /// Writes the checkpoint of the current state.
    fn checkpoint(&self) -> Result<(), RunError> {
        let c = Checkpoint {
            sim: self.sim.state(),
            driver: DriverState {
                series_rows: self.series.rows().to_vec(),
                frames: self.pvd.entries().to_vec(),
                probe_rows: self.observers.probe_rows().to_vec(),
                tracer_rows: self.observers.tracer_rows().to_vec(),
                ..self.tally.clone()
            },
        };
        c.write(&self.out_dir.join(CHECKPOINT_FILE), self.hash)?;
        Ok(())
    }

    /// After a failed step: the state before it as the checkpoint and as a VTU frame.
    fn keep_state_before(&mut self, before: &SimulationState<D>) -> Result<(), RunError> {
        if before.particles.is_empty() {
            return Ok(());
        }
        self.sim.restore_state(before)?;
        self.checkpoint()?;
        write_vtu(&self.sim, &self.labels, &self.out_dir.join(FAILURE_FRAME))?;
        Ok(())
    }

    /// The failure summary (best effort: with the disk full it may not be written, and the
    /// directory then has no summary, which also says the run did not finish).
    fn write_failure(&self, e: &RunError, kept: bool) {
        let mut text = format!(
            "status                FAILED in step {} of {}\nerror                 {e}\n",
            self.current, self.tally.total_steps,
        );
        if let Some(h) = e.hint() {
            text.push_str(&format!("hint                  {h}\n"));
        }
        if kept {
            text.push_str(&format!(
                "state before the step {CHECKPOINT_FILE} and {FAILURE_FRAME} (`mps-fsw resume {}` repeats the failing step)\n",
                self.out_dir.display()
            ));
        }
        let _ = write_atomic(&self.out_dir.join(SUMMARY_FILE), text.as_bytes());
    }

    /// Pictures, series plot and summary of the last state; a finished run drops its
    /// checkpoint (after the summary: a run killed in between still reads as finished).
    fn finish(&self, status: RunStatus) -> Result<RunSummary, RunError> {
        let out_dir = self.out_dir;
        write_pictures(&self.sim, self.scene, out_dir)?;
        if !self.series.is_empty() {
            write_series_plot(&self.series, out_dir, self.scene)?;
        }
        self.observers.write_probes()?;
        self.observers.finish(&self.sim, self.scene, out_dir)?;
        let t = &self.tally;
        let steps = self.sim.steps();
        let half = |k: usize| t.half_sums[k] / t.half_count as f64;
        let p = self.sim.particles();
        let fluid = p
            .kind
            .iter()
            .filter(|k| **k == mps_solvers::ParticleKind::Fluid)
            .count();
        let tools = (0..p.len()).filter(|&i| self.sim.is_tool(i)).count();
        let summary = RunSummary {
            status,
            kind: self.scene.kind,
            particles: p.len(),
            workpiece_particles: fluid,
            tool_particles: tools,
            steps,
            total_steps: t.total_steps,
            time: self.sim.time(),
            wall_seconds: t.wall_seconds,
            peak_temperature: self
                .series
                .column("peak_temperature_K")
                .unwrap_or_default()
                .into_iter()
                .fold(t.last_peak, f64::max),
            mean_torque: half(0),
            mean_power: half(1),
            mean_dissipation: half(2),
            max_speed: t.last_max_speed,
            mean_iterations: (
                t.iterations.0 as f64 / steps.max(1) as f64,
                t.iterations.1 as f64 / steps.max(1) as f64,
            ),
            diagnostics: DiagnosticSummary::from_series(&self.series),
            materials: self.scene.materials.describe(),
            material: self.scene.materials.workpiece_name.clone(),
            contact: self.scene.contact.describe(),
            process: describe_process(self.scene),
            mean_friction_heat: half(3),
            heat_split: self.sim.heat_split(),
            asymmetry: crate::tracers::asymmetry(&self.sim, self.observers.zone()),
            probe_peaks: self.observers.probe_peaks(),
            out_dir: out_dir.to_path_buf(),
        };
        let path = out_dir.join(SUMMARY_FILE);
        write_atomic(&path, format!("{summary}\n").as_bytes()).map_err(|source| {
            OutputError::Io {
                path: path.display().to_string(),
                source,
            }
        })?;
        if status == RunStatus::Finished {
            let _ = std::fs::remove_file(out_dir.join(CHECKPOINT_FILE));
        }
        Ok(summary)
    }
}

/// One VTU frame of the current state, indexed in the PVD file (the frame first: the index
/// lists only complete frames).
fn write_frame<const D: usize>(
    sim: &FswSimulation<D>,
    labels: &Labels,
    out_dir: &Path,
    pvd: &mut PvdIndex,
) -> Result<(), OutputError> {
    let name = format!("frame_{:06}.vtu", sim.steps());
    write_vtu(sim, labels, &out_dir.join(&name))?;
    pvd.push(sim.time(), &name)
}

/// The current state as a VTU file at `path`.
fn write_vtu<const D: usize>(
    sim: &FswSimulation<D>,
    labels: &Labels,
    path: &Path,
) -> Result<(), OutputError> {
    let p = sim.particles();
    ParticleFrame::new(&p.position)
        .vector("velocity_m_s", &p.velocity)?
        .scalar("pressure_Pa", &p.pressure)?
        .scalar("temperature_K", sim.temperature())?
        .scalar("viscosity_Pa_s", sim.viscosity())?
        .scalar("strain_rate_1_s", sim.strain_rate())?
        .label("kind", &labels.kind)?
        .label("joint_side", &labels.side)?
        .write(path)
}

/// Temperature and speed pictures of the last state: the vertical section `y = y_axis` through
/// the tool axis (3-D, one lattice layer) or the whole plane (plan view, `y` drawn upward).
fn write_pictures<const D: usize>(
    sim: &FswSimulation<D>,
    scene: &ValidatedScene,
    out_dir: &Path,
) -> Result<(), OutputError> {
    let p = sim.particles();
    let l0 = sim.spacing();
    let plan = D == 2;
    // Pictures draw (x, z): the plan view's y goes to z.
    let to_picture = |v: Vector3<f64>| {
        if plan {
            Vector3::new(v.x, 0.0, v.y)
        } else {
            v
        }
    };
    let pos: Vec<Vector3<f64>> = p.position.iter().map(|x| to_picture(lift(x))).collect();
    let vel: Vec<Vector3<f64>> = p.velocity.iter().map(|u| to_picture(lift(u))).collect();
    let speed: Vec<f64> = p.velocity.iter().map(|u| u.norm()).collect();
    let plane = if plan {
        SectionPlane {
            y0: 0.0,
            half_width: 1.0,
            spacing: l0,
            fill: SectionFill::NearestParticle,
        }
    } else {
        SectionPlane::lattice_layer(sim.motion().origin(sim.time()).y, l0)
    };
    let labels = if plan {
        ["x along the weld (mm)", "y across the joint (mm)"]
    } else {
        ["x along the weld (mm)", "z (mm)"]
    };
    let view = if plan {
        "plan view"
    } else {
        "section through the tool axis"
    };
    let name = scene.tool.probe.name();
    let phase = sim.motion().phase(sim.time()).name();
    let title_t = format!(
        "temperature, {name}, t = {:.3} s, {phase} ({view})",
        sim.time()
    );
    render_section(
        &out_dir.join("temperature.png"),
        &SectionImage {
            title: &title_t,
            positions: &pos,
            values: sim.temperature(),
            label: "T (K)",
            range: None,
            velocities: None,
            arrow_every: 1,
            include: None,
            axis_labels: labels,
            colours: Default::default(),
        },
        &plane,
    )?;
    let title_u = format!(
        "speed and velocity, {name}, t = {:.3} s, {phase} ({view})",
        sim.time()
    );
    render_section(
        &out_dir.join("speed.png"),
        &SectionImage {
            title: &title_u,
            positions: &pos,
            values: &speed,
            label: "|u| (m/s)",
            range: None,
            velocities: Some(&vel),
            arrow_every: if plan { 7 } else { 2 },
            include: None,
            axis_labels: labels,
            colours: Default::default(),
        },
        &plane,
    )
}

/// The process phases in words, e.g. `"plunge 3 mm at 600 mm/min to t = 0.3 s, dwell to
/// t = 0.35 s, then weld"`.
pub fn describe_process(scene: &ValidatedScene) -> String {
    let s = scene.motion.schedule;
    if !s.has_plunge() && s.dwell == 0.0 {
        return "weld from t = 0 (the paper's weld phase)".into();
    }
    let mut parts = Vec::new();
    if s.has_plunge() {
        parts.push(format!(
            "plunge {:.3} mm at {:.1} mm/min to t = {:.4} s",
            s.plunge_height * 1e3,
            s.plunge_speed * 6e4,
            s.plunge_end()
        ));
    }
    if s.dwell > 0.0 {
        parts.push(format!("dwell to t = {:.4} s", s.weld_start()));
    }
    parts.push(if scene.end > s.weld_start() {
        "then weld".into()
    } else {
        format!("(the run ends at t = {} s, before the weld)", scene.end)
    });
    parts.join(", ")
}

/// `series.png`: temperatures, torque, power balance, heat split, the process phase (the
/// shoulder's depth) and solver iterations over time.
fn write_series_plot(
    series: &TimeSeries,
    out_dir: &Path,
    scene: &ValidatedScene,
) -> Result<(), OutputError> {
    let kind = scene.kind;
    let t = series.column("time_s").unwrap_or_default();
    let line = |col: &str, label: &str| Series {
        label: label.to_string(),
        points: t
            .iter()
            .copied()
            .zip(series.column(col).unwrap_or_default())
            .collect(),
    };
    let per = if kind == SceneKind::PlanView {
        " per m"
    } else {
        ""
    };
    let panels = [
        Panel {
            title: "temperature (K)".into(),
            series: vec![
                line("peak_temperature_K", "peak"),
                line(
                    "mean_temperature_under_shoulder_K",
                    "mean under the shoulder",
                ),
            ],
        },
        Panel {
            title: format!("tool torque (N m{per})"),
            series: vec![
                line("tool_torque_N_m", "M (surface traction)"),
                line("pair_torque_N_m", "M (pair terms)"),
            ],
        },
        Panel {
            title: format!("power (W{per})"),
            series: vec![
                line("omega_times_torque_W", "omega M"),
                line("viscous_dissipation_W", "dissipation"),
                line("plastic_heat_W", "plastic heat"),
                line("heat_into_tool_W", "conducted into the tool"),
                line("tool_contact_heat_W", "contact heat in the tool"),
                line("friction_heat_W", "friction heat (slip)"),
            ],
        },
        Panel {
            title: "share of the generated heat".into(),
            series: vec![
                line("heat_share_workpiece", "workpiece"),
                line("heat_share_tool", "tool"),
                line("heat_share_backing", "backing plate"),
                line("heat_share_air", "air"),
            ],
        },
        Panel {
            title: process_title(scene),
            series: vec![Series {
                label: "shoulder depth below the top (mm)".into(),
                points: t
                    .iter()
                    .copied()
                    .zip(
                        series
                            .column("shoulder_depth_m")
                            .unwrap_or_default()
                            .into_iter()
                            .map(|d| d * 1e3),
                    )
                    .collect(),
            }],
        },
        Panel {
            title: "solver iterations per step".into(),
            series: vec![
                line("viscous_iterations", "viscous"),
                line("pressure_iterations", "pressure"),
            ],
        },
    ];
    // A panel without any finite point (the heat shares with the heat off) is left out, and so
    // is the process panel of a weld-only scene (the shoulder depth is constant there).
    let schedule = scene.motion.schedule;
    let phased = schedule.has_plunge() || schedule.dwell > 0.0;
    let panels: Vec<Panel> = panels
        .into_iter()
        .filter(|p| phased || !p.title.starts_with("process: "))
        .filter(|p| {
            p.series
                .iter()
                .flat_map(|s| s.points.iter())
                .any(|(x, y)| x.is_finite() && y.is_finite())
        })
        .collect();
    // Each panel's title names its quantity and unit.
    line_panels(
        &out_dir.join("series.png"),
        &panels,
        "time (s)",
        "",
        Axes::Linear,
    )
}

/// The title of the series plot's process panel: the phases and their boundaries.
fn process_title(scene: &ValidatedScene) -> String {
    let s = scene.motion.schedule;
    let mut t = "process: ".to_string();
    if s.has_plunge() {
        t.push_str(&format!(
            "{} to {:.3} s, ",
            Phase::Plunge.name(),
            s.plunge_end()
        ));
    }
    if s.dwell > 0.0 {
        t.push_str(&format!(
            "{} to {:.3} s, ",
            Phase::Dwell.name(),
            s.weld_start()
        ));
    }
    t.push_str(Phase::Weld.name());
    t
}
