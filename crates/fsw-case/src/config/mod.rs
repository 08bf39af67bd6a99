//! Scene files: the FSW case as TOML, with units in the key names, strict parsing (an unknown
//! or missing key is an error naming it) and physical validation before any work starts.
//!
//! ```toml
//! [plate]
//! length_mm = 40.0
//! width_mm = 30.0
//! thickness_mm = 6.0
//! spacing_mm = 0.5
//! edge_layers = 3
//!
//! [tool]
//! shoulder_diameter_mm = 12.0
//! shoulder_height_mm = 2.0
//! probe = "cylindrical"          # or "conical"
//! probe_length_mm = 4.0
//! probe_diameter_mm = 4.0         # at the shoulder
//! probe_tip_diameter_mm = 4.0     # conical probes: smaller than probe_diameter_mm
//! tilt_deg = 3.0
//! rotation_rpm = 500.0
//! traverse_mm_per_min = 500.0
//! thread_pitch_mm = 0.7
//! thread_direction = "toward_tip" # or "toward_shoulder"
//!
//! [time]
//! dt_s = 1.0e-4
//! end_s = 0.82
//! output_every = 100
//! # probe_every = 10            # thermocouple and tracer samples (default output_every / 10, fewer for very long runs)
//! ```
//!
//! Optional tables: `[scene]` (the model), `[physics]` (switches and numerics, [`FswPhysics`]
//! itself), `[material]` and
//! `[tool_material]` ([`crate::material`]), `[process]` (plunge, dwell, weld; [`ProcessConfig`]),
//! `[contact]` ([`crate::contact`]) and `[[probe]]` thermocouples ([`crate::probes`]).

use crate::contact::{ContactConfig, ContactModel};
use crate::error::{finite_positive, short, FswError};
use crate::material::{MaterialConfig, SceneMaterials, ToolMaterialConfig};
use crate::motion::ToolMotion;
use crate::probes::{validate_probes, ProbeConfig, ProbeSpec};
use crate::scene::PlateSpec;
use crate::simulation::FswPhysics;
use crate::tool::{Tool, ToolShape};
use mps_solvers::heat::TimeScheme;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

mod physics;
mod sections;
mod tool;

pub use crate::tool::AnyProbe;
pub use physics::*;
pub use sections::*;

/// Errors of reading a scene file.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("could not read scene file {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The TOML is malformed, has an unknown key, a missing key or a value of the wrong type.
    #[error("scene file {path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message (names the key and the line).
        message: String,
    },
    /// The file is larger than [`MAX_SCENE_BYTES`] (refused before reading it).
    #[error("scene file {path} is larger than {limit} bytes: a scene file is a short TOML text (see scenes/)")]
    TooLarge {
        /// The file.
        path: String,
        /// The limit (bytes).
        limit: u64,
    },
    /// A value is physically invalid.
    #[error("scene file {path}: {source}")]
    Invalid {
        /// The file.
        path: String,
        /// What is wrong and how to fix it.
        source: FswError,
    },
}

/// `value` of `key` if finite and in `[lo, hi]`; otherwise an error naming the key, the range
/// and `what` the value is.
fn in_range(key: &'static str, value: f64, lo: f64, hi: f64, what: &str) -> Result<f64, FswError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(value)
    } else {
        Err(FswError::key(
            key,
            value,
            format!("{what} must lie in [{}, {}]", short(lo), short(hi)),
        ))
    }
}

/// The new spelling of a `[physics]` key of earlier versions that the parser's `message`
/// refuses, or `None`. The flat keys became tables of the parameter types (2026-12-17).
fn renamed_key_hint(message: &str) -> Option<&'static str> {
    const RENAMED: [(&str, &str); 6] = [
        (
            "max_shift_over_l0",
            "\n(the shifting keys moved into the regularisation's table: regularisation = { kind = \"shifting\", max_shift = 0.1 })",
        ),
        (
            "shift_coefficient",
            "\n(the shifting keys moved into the regularisation's table: regularisation = { kind = \"shifting\", coefficient = { kind = \"spacing\", a = 0.2 } })",
        ),
        (
            "pressure_relaxation",
            "\n(the relaxation moved into the source's table: pressure_source = { kind = \"mixed\", relaxation = 0.01 })",
        ),
        (
            "surface_beta",
            "\n(the free-surface keys moved into a table: surface = { beta = 0.97 })",
        ),
        (
            "surface_asymmetry",
            "\n(the free-surface keys moved into a table: surface = { secondary = { kind = \"asymmetry\", threshold = 0.15 } })",
        ),
        (
            "internally tagged enum",
            "\n(a model with parameters is a table tagged by kind: regularisation = { kind = \"shifting\" }, pressure_source = { kind = \"mixed\" })",
        ),
    ];
    RENAMED
        .iter()
        .find(|(key, _)| message.contains(key))
        .map(|&(_, hint)| hint)
}

/// A whole scene file.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SceneConfig {
    /// Which model (optional; default the 3-D volume).
    #[serde(default)]
    pub scene: SceneSection,
    /// Plate.
    pub plate: PlateConfig,
    /// Tool.
    pub tool: ToolConfig,
    /// Time stepping.
    pub time: TimeConfig,
    /// Physics switches and numerics (optional; every key optional, [`FswPhysics`]).
    #[serde(default)]
    pub physics: FswPhysics,
    /// The workpiece material (optional; default A1100, the paper's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<MaterialConfig>,
    /// The tool material (optional; default the paper's tool).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tool_material: Option<ToolMaterialConfig>,
    /// Plunge, dwell and weld (optional; default the weld alone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub process: Option<ProcessConfig>,
    /// Contact condition (optional; default sticking).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact: Option<ContactConfig>,
    /// Thermocouple probes (optional).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub probe: Vec<ProbeConfig>,
}

const MM: f64 = 1e-3;

/// The Courant number bounding `dt u_max / l0` for the tool's fastest point (`u = R_s omega`
/// plus the traverse speed and the thread speed `pitch n_s`), the advection limit of the
/// explicit particle motion.
pub const MAX_COURANT: f64 = 0.2;

/// Largest scene file read (bytes): a scene is a few hundred bytes; anything above 1 MiB (or
/// an endless stream such as `/dev/zero`) is refused before it is read into memory.
pub const MAX_SCENE_BYTES: u64 = 1 << 20;

/// Largest plate dimension accepted (mm): 10 m, far beyond any FSW plate.
pub const MAX_PLATE_MM: f64 = 1e4;

/// Most steps a run may take (`round(end_s / dt_s)`): the full models take 8 200.
pub const MAX_STEPS: u64 = 1_000_000_000;

/// Most outputs (VTU frames and CSV rows) a run may write (`steps / output_every`).
pub const MAX_OUTPUTS: u64 = 100_000;

/// Most probe and tracer samples a run may take (`steps / probe_every`).
pub const MAX_PROBE_SAMPLES: u64 = 100_000;

/// A validated scene in SI units, ready to build particles from.
#[derive(Debug)]
pub struct ValidatedScene {
    /// Plate (m).
    pub plate: PlateSpec,
    /// Tool geometry (m).
    pub tool: Tool<AnyProbe>,
    /// Tool motion (SI): `start` is the plunged position (above the plate's centre, shoulder
    /// face `process.plunge_depth_mm` below the top); with a plunge the tool starts above it.
    pub motion: ToolMotion,
    /// Time step (s).
    pub dt: f64,
    /// End time (s).
    pub end: f64,
    /// Steps between outputs.
    pub output_every: usize,
    /// Which model.
    pub kind: SceneKind,
    /// Physics switches and numerics.
    pub physics: FswPhysics,
    /// Workpiece and tool materials.
    pub materials: SceneMaterials,
    /// Contact condition.
    pub contact: ContactModel,
    /// Thermocouple probes.
    pub probes: Vec<ProbeSpec>,
    /// Steps between probe and tracer samples.
    pub probe_every: usize,
    /// The scene file it was validated from.
    pub config: SceneConfig,
}

impl ValidatedScene {
    /// Steps of the whole run, `round(end / dt)` (at least 1; validation bounds it by
    /// [`MAX_STEPS`]).
    pub fn total_steps(&self) -> u64 {
        (self.end / self.dt).round().clamp(1.0, MAX_STEPS as f64) as u64
    }

    /// A 64-bit hash of the scene's canonical content ([`SceneConfig::canonical`]: comments,
    /// layout and key order do not change it), stored in checkpoints so that a checkpoint is
    /// never resumed with another scene.
    pub fn hash(&self) -> u64 {
        crate::checkpoint::fnv1a(self.config.canonical().as_bytes())
    }
}

impl SceneConfig {
    /// Parses TOML text; `path` only labels the error messages.
    pub fn parse(text: &str, path: &str) -> Result<Self, SceneError> {
        toml::from_str(text).map_err(|e| {
            let mut message = e.to_string();
            if let Some(hint) = renamed_key_hint(&message) {
                message.push_str(hint);
            }
            SceneError::Parse {
                path: path.to_string(),
                message,
            }
        })
    }

    /// Reads the text of a scene file, refusing one larger than [`MAX_SCENE_BYTES`] before
    /// reading it (and reading no more than that from a stream without a size).
    pub fn read_text(path: &std::path::Path) -> Result<String, SceneError> {
        use std::io::Read;
        let p = path.display().to_string();
        let io = |source| SceneError::Io {
            path: p.clone(),
            source,
        };
        let file = std::fs::File::open(path).map_err(io)?;
        let meta = file.metadata().map_err(io)?;
        if meta.is_dir() {
            return Err(SceneError::Io {
                path: p.clone(),
                source: std::io::Error::other("it is a directory: give a scene file (.toml)"),
            });
        }
        if meta.len() > MAX_SCENE_BYTES {
            return Err(SceneError::TooLarge {
                path: p,
                limit: MAX_SCENE_BYTES,
            });
        }
        let mut bytes = Vec::new();
        file.take(MAX_SCENE_BYTES + 1)
            .read_to_end(&mut bytes)
            .map_err(io)?;
        if bytes.len() as u64 > MAX_SCENE_BYTES {
            return Err(SceneError::TooLarge {
                path: p,
                limit: MAX_SCENE_BYTES,
            });
        }
        String::from_utf8(bytes).map_err(|e| SceneError::Parse {
            path: p.clone(),
            message: format!(
                "not UTF-8 text (invalid byte at offset {}): a scene file is TOML text",
                e.utf8_error().valid_up_to()
            ),
        })
    }

    /// Reads and parses a scene file (at most [`MAX_SCENE_BYTES`]).
    pub fn read(path: &std::path::Path) -> Result<Self, SceneError> {
        let text = Self::read_text(path)?;
        Self::parse(&text, &path.display().to_string())
    }

    /// The canonical TOML of the scene: every table and key in a fixed order, numbers in
    /// their shortest round-trip form, no comments. Two files with the same canonical text
    /// describe the same run.
    pub fn canonical(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("{self:?} ({e})"))
    }

    /// Checks every value and converts to SI: positive lengths, a tool inside the plate with
    /// room for the edge layers, a time step within the Courant limit [`MAX_COURANT`] and,
    /// for the explicit heat scheme, the heat step's stability limit. Every refusal names the
    /// key as written in the file, the value in the file's units and the fix.
    pub fn validate(&self, path: &str) -> Result<ValidatedScene, SceneError> {
        self.validate_inner().map_err(|source| SceneError::Invalid {
            path: path.to_string(),
            source,
        })
    }

    fn validate_inner(&self) -> Result<ValidatedScene, FswError> {
        let p = &self.plate;
        let plan = self.scene.kind == SceneKind::PlanView;
        p.check_sizes()?;
        let materials =
            crate::material::resolve(self.material.as_ref(), self.tool_material.as_ref())?;
        let physics = self.physics;
        physics.validate(materials.solidus())?;
        let contact = self.contact.unwrap_or_default().resolve()?;
        let process = self.process.unwrap_or_default();
        let plate = p.spec(plan, physics.re_over_l0)?;
        let t = &self.tool;
        let (probe, shoulder) = t.shape(p, plan)?;
        let edge = p.edge_layers as f64 * p.spacing_mm;
        let (schedule, depth, plunge_speed) = process.schedule(t, p, plan)?;
        let top = if plan {
            0.0
        } else {
            plate.thickness - depth * MM
        };
        let start = Vector3::new(0.5 * plate.length, 0.5 * plate.width, top);
        let motion = t.motion(start, schedule)?;
        let time = &self.time;
        let probe_every = time.probe_every()?;
        // The shoulder rim (the probe in a plan view) must stay clear of the rigid edges for
        // the whole run.
        let radius = if plan {
            probe.radius_at(0.0)
        } else {
            shoulder.radius()
        };
        let travel = motion.traverse_speed * schedule.weld_time(time.end_s);
        let margin = (edge + p.spacing_mm) * MM;
        let clear_x =
            start.x - radius >= margin && start.x + travel + radius <= plate.length - margin;
        let clear_y = start.y - radius >= margin && start.y + radius <= plate.width - margin;
        if !(clear_x && clear_y) {
            let (key, value) = if plan {
                ("tool.probe_diameter_mm", t.probe_diameter_mm)
            } else {
                ("tool.shoulder_diameter_mm", t.shoulder_diameter_mm)
            };
            let part = if plan { "probe" } else { "shoulder" };
            return Err(FswError::key(
                key,
                value,
                format!(
                    "the {part} leaves the plate (or reaches its rigid edges) during the run: it travels {} mm from the plate's centre; enlarge the plate, shrink the {part}, or shorten time.end_s",
                    short(travel / MM)
                ),
            ));
        }
        let thread = if plan {
            0.0
        } else {
            motion.thread_pitch * motion.revolutions_per_second.abs()
        };
        let u_max =
            radius * motion.omega().abs() + motion.traverse_speed.max(plunge_speed) + thread;
        let courant = time.dt_s * u_max / plate.spacing;
        if courant > MAX_COURANT {
            return Err(FswError::key(
                "time.dt_s",
                time.dt_s,
                format!(
                    "the time step breaks the Courant limit dt u_max / l0 <= {MAX_COURANT} (here {}) at the {} (u_max = R omega + traverse or plunge speed + thread pitch n_s = {} m/s): use dt_s <= {} or lower tool.rotation_rpm / tool.thread_pitch_mm / process.plunge_speed_mm_per_min",
                    short(courant),
                    if plan { "probe" } else { "shoulder rim" },
                    short(u_max),
                    short(MAX_COURANT * plate.spacing / u_max)
                ),
            ));
        }
        if physics.heat && physics.heat_scheme == TimeScheme::ForwardEuler {
            let limit = explicit_heat_dt(plan, &plate, &physics, &materials)?;
            if time.dt_s > limit {
                return Err(FswError::key(
                    "time.dt_s",
                    time.dt_s,
                    format!(
                        "the explicit heat step (physics.heat_scheme = \"forward_euler\", the default) is stable only for dt_s <= {} s at this spacing: reduce dt_s, or set physics.heat_scheme = \"backward_euler\"",
                        short(limit)
                    ),
                ));
            }
        }
        let probes = validate_probes(
            &self.probe,
            plate.length,
            plate.width,
            plate.thickness,
            plan,
        )?;
        Ok(ValidatedScene {
            plate,
            tool: Tool { shoulder, probe },
            motion,
            dt: time.dt_s,
            end: time.end_s,
            output_every: time.output_every,
            kind: self.scene.kind,
            physics,
            materials,
            contact,
            probes,
            probe_every,
            config: self.clone(),
        })
    }
}

#[cfg(test)]
mod tests;
