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
use crate::output::chart::{line_panels, Axes, Panel, Series};
use crate::output::{write_atomic, OutputError};
use crate::run::RunError;
use crate::run::{run_scene_with, Progress, RunOptions, RunStatus, RunSummary};
use crate::rundir;
use std::path::{Path, PathBuf};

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

/// The result of one point.
#[derive(Debug, Clone)]
pub struct PointResult {
    /// The value as written.
    pub value: String,
    /// The value as a number, when it is one.
    pub number: Option<f64>,
    /// The run directory.
    pub dir: PathBuf,
    /// The run's summary, or the error that ended it.
    pub outcome: Result<RunSummary, String>,
}

/// What a sweep found.
#[derive(Debug, Clone)]
pub struct SweepSummary {
    /// The swept key.
    pub key: String,
    /// One result per point run (fewer than the points when interrupted).
    pub points: Vec<PointResult>,
    /// The fitted exponent `b` of `P = c v^b` (NaN with fewer than two positive points).
    pub power_exponent: f64,
    /// Whether the torque falls at every step of the rising value (`None` with fewer than two
    /// finished points).
    pub torque_falls: Option<bool>,
    /// Whether the sweep was interrupted (the point then being run can be resumed).
    pub interrupted: bool,
}

/// Least-squares slope of `ln y` against `ln x` over the pairs with both positive (NaN with
/// fewer than two).
pub fn loglog_slope(points: &[(f64, f64)]) -> f64 {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let n = pts.len() as f64;
    if pts.len() < 2 {
        return f64::NAN;
    }
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx > 0.0 {
        sxy / sxx
    } else {
        f64::NAN
    }
}

impl SweepSummary {
    fn finished(&self) -> impl Iterator<Item = (f64, &RunSummary)> {
        self.points
            .iter()
            .filter_map(|p| match (&p.outcome, p.number) {
                (Ok(s), Some(x)) if s.status == RunStatus::Finished => Some((x, s)),
                _ => None,
            })
    }

    fn analyse(&mut self) {
        let pts: Vec<(f64, f64)> = self.finished().map(|(x, s)| (x, s.mean_power)).collect();
        self.power_exponent = loglog_slope(&pts);
        let mut torque: Vec<(f64, f64)> =
            self.finished().map(|(x, s)| (x, s.mean_torque)).collect();
        torque.sort_by(|a, b| a.0.total_cmp(&b.0));
        self.torque_falls = (torque.len() >= 2).then(|| torque.windows(2).all(|w| w[1].1 < w[0].1));
    }

    /// The trend check in words.
    pub fn trend(&self) -> String {
        let mut s = String::new();
        if self.power_exponent.is_finite() {
            s.push_str(&format!(
                "mean power omega M ~ {}^{:.3} (least squares over the finished points)",
                self.key, self.power_exponent
            ));
            if self.key == "tool.rotation_rpm" {
                let (lo, hi) = HEAT_INPUT_EXPONENT_RANGE;
                let inside = (lo..=hi).contains(&self.power_exponent);
                s.push_str(&format!(
                    "; the measured FSW trend is omega^{lo} to omega^{hi}: {}",
                    if inside {
                        "inside".to_string()
                    } else if self.power_exponent > hi {
                        "above it (the heat input rises faster than measured: the metal softens less with speed here)".to_string()
                    } else {
                        "below it".to_string()
                    }
                ));
            }
            s.push('\n');
        }
        match self.torque_falls {
            Some(true) => s.push_str(&format!(
                "torque falls at every step of rising {}\n",
                self.key
            )),
            Some(false) => s.push_str(&format!(
                "torque does not fall at every step of rising {}{}\n",
                self.key,
                if self.key == "tool.rotation_rpm" {
                    " (the measured trend is a torque falling with the rotation speed)"
                } else {
                    ""
                }
            )),
            None => {}
        }
        s
    }

    /// The rows of `sweep.csv` (the value, then [`SWEEP_COLUMNS`]).
    pub fn rows(&self) -> Vec<Vec<f64>> {
        self.points
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let x = p.number.unwrap_or(k as f64);
                match &p.outcome {
                    Ok(s) => {
                        let h = s.heat_split.shares();
                        vec![
                            x,
                            (s.status == RunStatus::Finished) as u8 as f64,
                            s.mean_torque,
                            s.mean_power,
                            s.peak_temperature,
                            s.mean_dissipation,
                            s.mean_friction_heat,
                            s.heat_split.generated,
                            h[0],
                            h[1],
                            h[2],
                            h[3],
                            s.wall_seconds,
                        ]
                    }
                    Err(_) => {
                        let mut r = vec![f64::NAN; SWEEP_COLUMNS.len() + 1];
                        r[0] = x;
                        r[1] = 0.0;
                        r
                    }
                }
            })
            .collect()
    }

    /// The text of `sweep.txt`: one line per point and the trend check.
    pub fn report(&self) -> String {
        let mut s = format!(
            "sweep of {} over {} points\n\n| {} | torque (N m) | omega M (W) | peak T (K) | friction heat (W) | heat: workpiece / tool / backing / air (%) | wall (s) | run |\n|---|---|---|---|---|---|---|---|\n",
            self.key,
            self.points.len(),
            self.key
        );
        for p in &self.points {
            match &p.outcome {
                Ok(r) => {
                    let h = r.heat_split.shares();
                    s.push_str(&format!(
                        "| {} | {:.3} | {:.1} | {:.1} | {:.1} | {:.1} / {:.1} / {:.1} / {:.1} | {:.0} | {}{} |\n",
                        p.value,
                        r.mean_torque,
                        r.mean_power,
                        r.peak_temperature,
                        r.mean_friction_heat,
                        100.0 * h[0],
                        100.0 * h[1],
                        100.0 * h[2],
                        100.0 * h[3],
                        r.wall_seconds,
                        p.dir.display(),
                        if r.status == RunStatus::Finished {
                            ""
                        } else {
                            " (interrupted)"
                        }
                    ));
                }
                Err(e) => s.push_str(&format!(
                    "| {} | failed: {} | | | | | | {} |\n",
                    p.value,
                    e.replace('|', "/"),
                    p.dir.display()
                )),
            }
        }
        s.push('\n');
        s.push_str(&self.trend());
        s
    }

    /// Writes `sweep.csv`, `sweep.txt` and (with at least one finished point) `sweep.png`
    /// into `dir`, each atomically.
    pub fn write(&self, dir: &Path) -> Result<(), OutputError> {
        let io = |path: &Path| {
            let p = path.display().to_string();
            move |source| OutputError::Io { path: p, source }
        };
        let mut csv = format!("{},{}\n", self.key, SWEEP_COLUMNS.join(","));
        for r in self.rows() {
            let line: Vec<String> = r.iter().map(|v| format!("{v:e}")).collect();
            csv.push_str(&line.join(","));
            csv.push('\n');
        }
        let path = dir.join("sweep.csv");
        write_atomic(&path, csv.as_bytes()).map_err(io(&path))?;
        let path = dir.join("sweep.txt");
        write_atomic(&path, self.report().as_bytes()).map_err(io(&path))?;
        let done: Vec<(f64, &RunSummary)> = self.finished().collect();
        if done.is_empty() {
            return Ok(());
        }
        let line = |label: &str, f: &dyn Fn(&RunSummary) -> f64| Series {
            label: label.to_string(),
            points: done.iter().map(|(x, s)| (*x, f(s))).collect(),
        };
        let panels = [
            Panel {
                title: "mean tool torque (N m)".into(),
                series: vec![line("torque", &|s| s.mean_torque)],
            },
            Panel {
                title: "mean power (W)".into(),
                series: vec![
                    line("omega M", &|s| s.mean_power),
                    line("dissipation", &|s| s.mean_dissipation),
                    line("friction heat", &|s| s.mean_friction_heat),
                ],
            },
            Panel {
                title: "peak temperature (K)".into(),
                series: vec![line("peak", &|s| s.peak_temperature)],
            },
            Panel {
                title: "share of the generated heat".into(),
                series: vec![
                    line("workpiece", &|s| s.heat_split.shares()[0]),
                    line("tool", &|s| s.heat_split.shares()[1]),
                    line("backing plate", &|s| s.heat_split.shares()[2]),
                    line("air", &|s| s.heat_split.shares()[3]),
                ],
            },
        ];
        line_panels(&dir.join("sweep.png"), &panels, &self.key, "", Axes::Linear)
    }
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
mod tests {
    use super::*;

    const QUICK: &str = include_str!("../../../scenes/quick.toml");

    #[test]
    fn set_arguments_parse_and_bad_ones_are_refused() {
        let (k, v) = parse_set("tool.rotation_rpm=300,500,700").unwrap();
        assert_eq!(k, "tool.rotation_rpm");
        assert_eq!(v, ["300", "500", "700"]);
        for bad in [
            "tool.rotation_rpm",
            "=1,2",
            "tool..x=1",
            "tool.rotation_rpm=1,,2",
        ] {
            assert!(parse_set(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn points_set_the_key_and_refusals_name_it() {
        let values = ["300".to_string(), "700".to_string()];
        let s = build_sweep(QUICK, "quick.toml", "tool.rotation_rpm", &values, None).unwrap();
        assert_eq!(s.points.len(), 2);
        assert_eq!(s.points[0].dir_name, "rotation_rpm_300");
        assert!((s.points[1].scene.motion.revolutions_per_second - 700.0 / 60.0).abs() < 1e-12);
        // a new table is created (the slip ratio names the slip model)
        let slip = ["0.5".to_string()];
        let s = build_sweep(QUICK, "q", "contact.slip_ratio", &slip, None).unwrap();
        assert_eq!(
            s.points[0].scene.contact,
            crate::ContactModel::Slip { slip_ratio: 0.5 }
        );
        let e = build_sweep(QUICK, "q", "contact.slip_ratio", &["2".to_string()], None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("contact.slip_ratio"), "{e}");
        // a value the scene refuses names the key
        let fast = ["50000".to_string()];
        let e = build_sweep(QUICK, "q", "tool.rotation_rpm", &fast, None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("tool.rotation_rpm = 50000") && e.contains("dt_s"),
            "{e}"
        );
        let e = build_sweep(QUICK, "q", "tool.rotation_rpm.x", &values, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a table"), "{e}");
        // strings need no quotes
        let cone = ["conical".to_string()];
        let s = build_sweep(
            &QUICK.replace("probe_tip_diameter_mm = 4.0", "probe_tip_diameter_mm = 3.0"),
            "q",
            "tool.probe",
            &cone,
            None,
        )
        .unwrap();
        assert_eq!(s.points[0].number, None);
    }

    #[test]
    fn the_power_exponent_is_fitted() {
        let pts: Vec<(f64, f64)> = [300.0, 500.0, 700.0]
            .iter()
            .map(|&w: &f64| (w, 3.0 * w.powf(0.75)))
            .collect();
        assert!((loglog_slope(&pts) - 0.75).abs() < 1e-12);
        assert!(loglog_slope(&pts[..1]).is_nan());
    }
}
