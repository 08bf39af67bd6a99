//! Parameter sweeps: one run per value of one scene key (`mps-fsw sweep SCENE.toml --set
//! tool.rotation_rpm=300,500,700`), each in its own run directory under the sweep's directory,
//! one after another (each run uses every thread), and a combined table and plot of torque,
//! power, peak temperature and the heat split against the swept value:
//!
//! | file | content |
//! |---|---|
//! | `<key>_<value>/` | the run directory of each point (as `mps-fsw run` writes it; resumable) |
//! | `sweep.csv` | one row per point (columns [`SWEEP_COLUMNS`] after the swept value) |
//! | `sweep.png` | torque, power, peak temperature and the heat split against the value |
//! | `sweep.txt` | the table and the trend check |
//!
//! The **trend check** fits `P = c v^b` to the mean spindle power `P = omega M` by least
//! squares in `ln P`, `ln v`, and says whether the torque falls as the value rises. For the
//! rotation speed the measured trend of FSW is a heat input rising less than linearly, about
//! `omega^0.6` to `omega^0.9`, and a torque falling with the speed, as the hotter, softer metal
//! transmits less shear (e.g. Long, Tang & Reynolds, "Process response parameter relationships
//! in aluminium alloy friction stir welds", Sci. Technol. Weld. Join. 12 (2007) 311–317).

use crate::config::{SceneConfig, SceneError, ValidatedScene};
use crate::limits::check_resources;
use crate::run::RunError;
use crate::run::{run_scene_with, Progress, RunOptions, RunStatus};
use crate::rundir;
use std::path::Path;

mod summary;

pub use summary::{loglog_slope, PointResult, SweepSummary};

/// Columns of `sweep.csv` after the swept value's column (named by its key).
pub const SWEEP_COLUMNS: [&str; 12] = [
    "finished",
    "mean_torque_N_m",
    "mean_power_W",
    "peak_temperature_K",
    "mean_dissipation_W",
    "mean_friction_heat_W",
    "heat_generated_J",
    "heat_share_workpiece",
    "heat_share_tool",
    "heat_share_backing",
    "heat_share_air",
    "wall_seconds",
];

/// The experimental range of the exponent `b` of the heat input `P ~ omega^b` (see the
/// [module docs](self)).
pub const HEAT_INPUT_EXPONENT_RANGE: (f64, f64) = (0.6, 0.9);

/// Most points of one sweep.
pub const MAX_POINTS: usize = 64;

/// Errors of setting up a sweep (before any run starts).
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The `--set` argument is malformed.
    #[error("--set {arg}: {reason}")]
    Set {
        /// The argument as given.
        arg: String,
        /// What is wrong and the form to use.
        reason: String,
    },
    /// A point's scene is refused (its message names the key).
    #[error("sweep point {key} = {value}: {source}")]
    Point {
        /// The swept key.
        key: String,
        /// The value of the point.
        value: String,
        /// The scene's refusal.
        source: Box<SceneError>,
    },
    /// A point's scene is beyond the limits, or its directory holds another run.
    #[error("sweep point {key} = {value}: {source}")]
    Run {
        /// The swept key.
        key: String,
        /// The value of the point.
        value: String,
        /// The refusal.
        source: Box<RunError>,
    },
}

/// One point of a sweep.
#[derive(Debug)]
pub struct SweepPoint {
    /// The value as written on the command line.
    pub value: String,
    /// The value as a number, when it is one.
    pub number: Option<f64>,
    /// The run directory's name under the sweep directory.
    pub dir_name: String,
    /// The point's scene text (the base scene with the key set).
    pub text: String,
    /// The validated scene.
    pub scene: ValidatedScene,
}

/// A sweep: the key and its points.
#[derive(Debug)]
pub struct Sweep {
    /// The swept key, dotted (`tool.rotation_rpm`).
    pub key: String,
    /// The points, in the order given.
    pub points: Vec<SweepPoint>,
}

/// Parses `KEY=V1,V2,...` into the key and its values.
pub fn parse_set(arg: &str) -> Result<(String, Vec<String>), SweepError> {
    let err = |reason: &str| SweepError::Set {
        arg: arg.to_string(),
        reason: reason.to_string(),
    };
    let (key, values) = arg.split_once('=').ok_or_else(|| {
        err("give KEY=V1,V2,... with the key as in the scene file, e.g. --set tool.rotation_rpm=300,500,700")
    })?;
    let key = key.trim();
    let valid_key = !key.is_empty()
        && key.split('.').all(|part| {
            !part.is_empty() && part.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        });
    if !valid_key {
        return Err(err(
            "the key is a table and a key joined by '.', e.g. tool.rotation_rpm or contact.slip_ratio",
        ));
    }
    let values: Vec<String> = values.split(',').map(|v| v.trim().to_string()).collect();
    if values.iter().any(String::is_empty) {
        return Err(err(
            "a value is empty: give values separated by commas, e.g. 300,500,700",
        ));
    }
    if values.len() > MAX_POINTS {
        return Err(err(&format!("a sweep has at most {MAX_POINTS} points")));
    }
    Ok((key.to_string(), values))
}

/// A TOML value from a command-line value: a number, boolean or quoted string as TOML reads it,
/// otherwise the text as a string (`conical` for `"conical"`); an integer where the scene
/// holds a float becomes that float.
fn toml_value(raw: &str, existing: Option<&toml::Value>) -> toml::Value {
    let parsed = format!("v = {raw}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()));
    match (parsed, existing) {
        (toml::Value::Integer(i), Some(toml::Value::Float(_))) => toml::Value::Float(i as f64),
        (v, _) => v,
    }
}

/// The scene text `text` with `key` (dotted) set to `raw`; tables on the way are created.
fn set_key(text: &str, key: &str, raw: &str) -> Result<(String, toml::Value), String> {
    let mut doc: toml::Table = text.parse().map_err(|e| format!("{e}"))?;
    let parts: Vec<&str> = key.split('.').collect();
    let (leaf, tables) = parts.split_last().ok_or("an empty key")?;
    let mut table = &mut doc;
    for (k, part) in tables.iter().enumerate() {
        let entry = table
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        table = match entry {
            toml::Value::Table(t) => t,
            _ => {
                return Err(format!(
                    "{} is not a table in the scene file: a sweep sets a key of a table, e.g. tool.rotation_rpm",
                    parts[..=k].join(".")
                ))
            }
        };
    }
    let value = toml_value(raw, table.get(*leaf));
    table.insert(leaf.to_string(), value.clone());
    let text = toml::to_string(&doc).map_err(|e| format!("{e}"))?;
    Ok((text, value))
}

/// A run-directory name from a key's last part and a value: `rotation_rpm_300`.
fn dir_name(key: &str, value: &str) -> String {
    let leaf = key.rsplit('.').next().unwrap_or(key);
    let clean: String = format!("{leaf}_{value}")
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    clean
}

/// The points of a sweep of `key` over `values` on the scene `text` (`path` labels messages):
/// each point's scene is validated and checked against the limits before any run starts.
///
/// # Errors
/// [`SweepError::Set`] for a key that is not a table's key, [`SweepError::Point`] for a value
/// the scene refuses (its message names the key and the fix), [`SweepError::Run`] for a point
/// beyond the limits ([`check_resources`] with `max_particles`).
pub fn build_sweep(
    text: &str,
    path: &str,
    key: &str,
    values: &[String],
    max_particles: Option<u64>,
) -> Result<Sweep, SweepError> {
    let mut points: Vec<SweepPoint> = Vec::with_capacity(values.len());
    for v in values {
        let (point_text, value) = set_key(text, key, v).map_err(|reason| SweepError::Set {
            arg: format!("{key}={v}"),
            reason,
        })?;
        let label = format!("{path} with {key} = {v}");
        let scene = SceneConfig::parse(&point_text, &label)
            .and_then(|c| c.validate(&label))
            .map_err(|source| SweepError::Point {
                key: key.to_string(),
                value: v.clone(),
                source: Box::new(source),
            })?;
        check_resources(&scene, max_particles).map_err(|e| SweepError::Run {
            key: key.to_string(),
            value: v.clone(),
            source: Box::new(e.into()),
        })?;
        let number = match value {
            toml::Value::Float(f) => Some(f),
            toml::Value::Integer(i) => Some(i as f64),
            _ => None,
        };
        let mut name = dir_name(key, v);
        if points.iter().any(|p| p.dir_name == name) {
            name = format!("{name}_{}", points.len());
        }
        points.push(SweepPoint {
            value: v.clone(),
            number,
            dir_name: name,
            text: point_text,
            scene,
        });
    }
    Ok(Sweep {
        key: key.to_string(),
        points,
    })
}

/// Runs the points of `sweep` one after another into `out_dir/<point>/` with `options`
/// (checkpoints, stop flag, overwrite, limits), writing the combined files after every point;
/// `progress` is told the point's index and each step's progress.
///
/// A failed point is recorded (its directory keeps the failure summary) and the sweep goes on;
/// a stop request ends the sweep after the point being run checkpoints (resume that point with
/// `mps-fsw resume`).
///
/// # Errors
/// [`RunError::Directory`] when a point's directory holds another run (without
/// [`RunOptions::overwrite`]; checked for every point before the first starts),
/// [`RunError::Output`] when the combined files cannot be written.
pub fn run_sweep(
    sweep: &Sweep,
    out_dir: &Path,
    options: &RunOptions,
    progress: &mut dyn FnMut(usize, &Progress),
) -> Result<SweepSummary, RunError> {
    for p in &sweep.points {
        rundir::check_new(&out_dir.join(&p.dir_name), options.overwrite)?;
    }
    std::fs::create_dir_all(out_dir).map_err(|e| {
        crate::rundir::DirectoryError::new(out_dir, format!("cannot create it: {e}"))
    })?;
    let mut summary = SweepSummary {
        key: sweep.key.clone(),
        points: Vec::new(),
        power_exponent: f64::NAN,
        torque_falls: None,
        interrupted: false,
    };
    for (k, p) in sweep.points.iter().enumerate() {
        let dir = out_dir.join(&p.dir_name);
        let opts = RunOptions {
            scene_text: Some(p.text.clone()),
            ..options.clone()
        };
        let outcome = run_scene_with(&p.scene, &dir, &opts, &mut |pr| progress(k, pr));
        let stopped = matches!(&outcome, Ok(s) if s.status == RunStatus::Interrupted);
        summary.points.push(PointResult {
            value: p.value.clone(),
            number: p.number,
            dir,
            outcome: outcome.map_err(|e| e.to_string()),
        });
        summary.analyse();
        summary.write(out_dir)?;
        if stopped {
            summary.interrupted = true;
            break;
        }
    }
    Ok(summary)
}

#[cfg(test)]
mod tests;
