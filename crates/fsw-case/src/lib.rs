//! # fsw-case
//!
//! The friction stir welding scene of Miyake, Miyasaka et al.: tool geometry behind
//! [`ToolShape`] (flat shoulder, cylindrical and truncated conical probes), the tool's rigid
//! motion (rotation, traverse, tilt) and the thread velocity on the probe's lateral face.
//! [`output`] writes VTU/PVD particle files and PNG charts, each atomically.
//! SI units throughout (m, s, rad); constructors taking the paper's units say so in their names.
//!
//! [`simulation`] couples them with `mps-solvers` and `materials` into the FSW step; scene
//! files choose the [`material`]s, the [`process`] phases (plunge, dwell, weld), the
//! [`contact`] condition (sticking or slip) and thermocouple [`probes`]; [`run`] drives a run,
//! [`sweep`] a parameter sweep of runs.
#![warn(missing_docs)]

#[cfg(test)]
mod allocations;
pub mod checkpoint;
pub mod config;
pub mod contact;
pub mod diagnostics;
pub mod error;
pub mod hint;
pub mod limits;
pub mod material;
pub mod motion;
mod observers;
pub mod output;
pub mod probes;
pub mod process;
pub mod run;
pub mod rundir;
pub mod scene;
pub mod simulation;
pub mod sweep;
pub mod tool;
pub mod tracers;

pub use checkpoint::{Checkpoint, CheckpointError};
pub use config::{AnyProbe, SceneConfig, SceneError, SceneKind, ValidatedScene};
pub use contact::ContactModel;
pub use error::FswError;
pub use limits::{check_resources, ResourceEstimate};
pub use material::{FswMaterials, SceneMaterials, ThermalLaw};
pub use motion::{ThreadDirection, ToolMotion};
pub use probes::ProbeSpec;
pub use process::{Phase, ProcessSchedule};
pub use run::{
    check_resume, plan_view_simulation, resume_run, run_scene, run_scene_with, volume_simulation,
    Progress, RunError, RunOptions, RunStatus, RunSummary,
};
pub use scene::{
    build_plan_view, build_scene, joint_side, JointSide, ParticleRole, PlateSpec, Scene,
};
pub use simulation::{
    Disc, EnergyTotals, FswPhysics, FswPressureSource, FswSimulation, FswStageSeconds,
    FswStepReport, HeatSplit, NonFiniteValue, PlasticHeatSource, SimError, SimulationState,
    SurfaceDistance, ToolKinematics, ToolLoads,
};
pub use tool::{ConicalProbe, CylindricalProbe, FlatShoulder, Tool, ToolPart, ToolShape};
