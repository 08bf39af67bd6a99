//! What a sweep found: the results of its points, the trend check, and the combined table,
//! plot and report.

use super::{HEAT_INPUT_EXPONENT_RANGE, SWEEP_COLUMNS};
use crate::output::chart::{line_panels, Axes, Panel, Series};
use crate::output::{write_output, OutputError};
use crate::run::{RunStatus, RunSummary};
use std::path::{Path, PathBuf};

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

    pub(super) fn analyse(&mut self) {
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
        let mut csv = format!("{},{}\n", self.key, SWEEP_COLUMNS.join(","));
        for r in self.rows() {
            let line: Vec<String> = r.iter().map(|v| format!("{v:e}")).collect();
            csv.push_str(&line.join(","));
            csv.push('\n');
        }
        let path = dir.join("sweep.csv");
        write_output(&path, csv.as_bytes())?;
        let path = dir.join("sweep.txt");
        write_output(&path, self.report().as_bytes())?;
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
