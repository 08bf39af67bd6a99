//! The plate, tool, time, process and scene sections of a scene file, and their checks.

use super::{finite_positive, MAX_OUTPUTS, MAX_PLATE_MM, MAX_PROBE_SAMPLES, MAX_STEPS, MM};
use crate::error::{short, FswError};
use crate::motion::ThreadDirection;
use crate::process::ProcessSchedule;
use crate::scene::PlateSpec;
use serde::{Deserialize, Serialize};

/// `[plate]`: the workpiece plate.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlateConfig {
    /// Length along the welding direction (mm).
    pub length_mm: f64,
    /// Width across the joint (mm).
    pub width_mm: f64,
    /// Thickness (mm).
    pub thickness_mm: f64,
    /// Particle spacing `l0` (mm).
    pub spacing_mm: f64,
    /// Rigid edge layers on the sides and the bottom.
    pub edge_layers: usize,
}

/// Probe shape.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ProbeKind {
    /// Cylindrical probe (paper Model 1).
    Cylindrical,
    /// Truncated conical probe (paper Model 2).
    Conical,
}

/// `[tool]`: geometry and motion.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ToolConfig {
    /// Shoulder diameter (mm).
    pub shoulder_diameter_mm: f64,
    /// Shoulder height modelled above the plate (mm).
    pub shoulder_height_mm: f64,
    /// Probe shape.
    pub probe: ProbeKind,
    /// Probe length below the shoulder (mm).
    pub probe_length_mm: f64,
    /// Probe diameter at the shoulder (mm).
    pub probe_diameter_mm: f64,
    /// Probe diameter at the tip (mm); equal to `probe_diameter_mm` for a cylinder.
    pub probe_tip_diameter_mm: f64,
    /// Tilt angle (degrees).
    pub tilt_deg: f64,
    /// Rotation speed (rev/min).
    pub rotation_rpm: f64,
    /// Traverse speed (mm/min).
    pub traverse_mm_per_min: f64,
    /// Thread pitch (mm/rev); 0 disables the thread velocity.
    pub thread_pitch_mm: f64,
    /// Thread direction.
    pub thread_direction: ThreadDirection,
}

/// `[time]`: time stepping and output.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TimeConfig {
    /// Time step (s).
    pub dt_s: f64,
    /// End time (s).
    pub end_s: f64,
    /// Steps between outputs.
    pub output_every: usize,
    /// Steps between thermocouple-probe and tracer samples (default `output_every / 10`, at
    /// least 1 and at least `steps / MAX_PROBE_SAMPLES`).
    pub probe_every: Option<usize>,
}

/// `[process]` (optional): the plunge, dwell and weld phases ([`crate::process`]). Without it
/// (or with none of its keys) the run is the paper's weld phase alone: the shoulder face on the
/// plate's top, welding from `t = 0`.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct ProcessConfig {
    /// Plunge speed (mm/min): the tool starts above the plate and descends at this speed until
    /// the shoulder face is `plunge_depth_mm` below the top. Absent: no plunge.
    pub plunge_speed_mm_per_min: Option<f64>,
    /// Gap between the probe tip and the plate's top at `t = 0` (mm; default one particle
    /// spacing). Negative: the probe starts that far inside the plate (a pilot hole), which
    /// shortens the plunge.
    pub plunge_start_gap_mm: Option<f64>,
    /// Depth of the shoulder face below the plate's top once plunged (mm, default 0; typical
    /// 0.1 to 0.3). Without a plunge the tool starts at this depth.
    pub plunge_depth_mm: Option<f64>,
    /// Dwell time (s, default 0): rotation in place between plunge and weld.
    pub dwell_s: Option<f64>,
}

/// Which model a scene runs.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum SceneKind {
    /// The 3-D plate with shoulder and probe (the paper's models).
    #[default]
    Volume,
    /// The 2-D plan view: a horizontal slice through the probe (no shoulder, tilt or thread).
    PlanView,
}

/// `[scene]` (optional): which model.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(deny_unknown_fields)]
pub struct SceneSection {
    /// `"volume"` (default) or `"plan_view"`.
    #[serde(default)]
    pub kind: SceneKind,
}

impl PlateConfig {
    /// Checks the plate's dimensions (finite, positive, at most [`MAX_PLATE_MM`]).
    pub(super) fn check_sizes(&self) -> Result<(), FswError> {
        let p = self;
        let plate_len = |key, v, what| {
            finite_positive(key, v, what)?;
            if v > MAX_PLATE_MM {
                return Err(FswError::key(
                    key,
                    v,
                    format!(
                        "{what} is at most {} mm (10 m) in a scene file",
                        short(MAX_PLATE_MM)
                    ),
                ));
            }
            Ok(v)
        };
        plate_len("plate.length_mm", p.length_mm, "the plate length")?;
        plate_len("plate.width_mm", p.width_mm, "the plate width")?;
        plate_len("plate.thickness_mm", p.thickness_mm, "the plate thickness")?;
        finite_positive("plate.spacing_mm", p.spacing_mm, "the particle spacing")?;
        Ok(())
    }

    /// The plate in SI units, after checking its edge layers against the kernel support
    /// `re_over_l0` (in `l0`) and the plate's smallest side (`plan`: the plan view, where the
    /// thickness does not count).
    pub(super) fn spec(&self, plan: bool, re_over_l0: f64) -> Result<PlateSpec, FswError> {
        let p = self;
        // Edge particles need the full kernel support behind the workpiece.
        let support = re_over_l0.ceil() as usize;
        if p.edge_layers < support {
            return Err(FswError::key(
                "plate.edge_layers",
                p.edge_layers as f64,
                format!(
                    "the rigid edge needs at least ceil(r_e / l0) = {support} layers (re_over_l0 = {}) so that every workpiece particle next to it sees a full neighbourhood: use edge_layers >= {support}",
                    short(re_over_l0)
                ),
            ));
        }
        let min_side = if plan {
            p.length_mm.min(p.width_mm)
        } else {
            p.length_mm.min(p.width_mm).min(p.thickness_mm)
        };
        if (2.0 * p.edge_layers as f64 + 1.0) * p.spacing_mm > min_side {
            return Err(FswError::key(
                "plate.edge_layers",
                p.edge_layers as f64,
                format!(
                    "{} edge layers of {} mm leave no workpiece interior in a {} mm plate side: use fewer layers or a spacing_mm below {}",
                    p.edge_layers,
                    short(p.spacing_mm),
                    short(min_side),
                    short(min_side / (2.0 * p.edge_layers as f64 + 1.0))
                ),
            ));
        }
        Ok(PlateSpec {
            length: p.length_mm * MM,
            width: p.width_mm * MM,
            thickness: p.thickness_mm * MM,
            spacing: p.spacing_mm * MM,
            edge_layers: p.edge_layers,
        })
    }
}

impl ProcessConfig {
    /// The plunge, dwell and weld schedule with the tool `t` in the plate `p`, with the
    /// shoulder's plunge depth (mm) and the plunge speed (m/s); a plan view has no plunge.
    pub(super) fn schedule(
        &self,
        t: &ToolConfig,
        p: &PlateConfig,
        plan: bool,
    ) -> Result<(ProcessSchedule, f64, f64), FswError> {
        let process = self;
        let edge = p.edge_layers as f64 * p.spacing_mm;
        if plan {
            for (key, v) in [
                (
                    "process.plunge_speed_mm_per_min",
                    process.plunge_speed_mm_per_min,
                ),
                ("process.plunge_start_gap_mm", process.plunge_start_gap_mm),
                ("process.plunge_depth_mm", process.plunge_depth_mm),
            ] {
                if let Some(v) = v {
                    return Err(FswError::key(
                        key,
                        v,
                        "a plan view (scene.kind = \"plan_view\") has no depth: remove the plunge keys (process.dwell_s is allowed)",
                    ));
                }
            }
        }
        let depth = match process.plunge_depth_mm {
            None => 0.0,
            Some(d) if d.is_finite() && d >= 0.0 && d <= t.shoulder_height_mm => d,
            Some(d) => {
                return Err(FswError::key(
                    "process.plunge_depth_mm",
                    d,
                    format!(
                        "the shoulder's plunge depth below the plate's top lies in [0, tool.shoulder_height_mm = {}] mm (typical 0.1 to 0.3)",
                        short(t.shoulder_height_mm)
                    ),
                ))
            }
        };
        let max_probe = p.thickness_mm - edge - p.spacing_mm;
        if !plan && t.probe_length_mm + depth > max_probe {
            let (key, value) = if depth > 0.0 {
                ("process.plunge_depth_mm", depth)
            } else {
                ("tool.probe_length_mm", t.probe_length_mm)
            };
            return Err(FswError::key(
                key,
                value,
                format!(
                    "the probe would reach the rigid bottom layers: the probe length plus the plunge depth is at most {} mm (plate.thickness_mm minus the edge layers and one spacing); shorten the probe, plunge less or thicken the plate",
                    short(max_probe)
                ),
            ));
        }
        let (plunge_speed, plunge_height) = match process.plunge_speed_mm_per_min {
            None => {
                if let Some(g) = process.plunge_start_gap_mm {
                    return Err(FswError::key(
                        "process.plunge_start_gap_mm",
                        g,
                        "a start gap needs a plunge: give process.plunge_speed_mm_per_min too, or remove the gap",
                    ));
                }
                (0.0, 0.0)
            }
            Some(v) if v.is_finite() && v > 0.0 => {
                let gap = process.plunge_start_gap_mm.unwrap_or(p.spacing_mm);
                if !(gap.is_finite() && gap >= -t.probe_length_mm && gap <= p.thickness_mm) {
                    return Err(FswError::key(
                        "process.plunge_start_gap_mm",
                        gap,
                        format!(
                            "the gap between the probe tip and the plate's top at the start lies in [-tool.probe_length_mm, plate.thickness_mm] = [{}, {}] mm (negative: the probe starts inside, in a pilot hole)",
                            short(-t.probe_length_mm),
                            short(p.thickness_mm)
                        ),
                    ));
                }
                (v * MM / 60.0, (t.probe_length_mm + gap + depth) * MM)
            }
            Some(v) => {
                return Err(FswError::key(
                    "process.plunge_speed_mm_per_min",
                    v,
                    "the plunge speed must be finite and > 0 (mm/min; machines plunge at 5 to 100, a simulation may plunge faster)",
                ))
            }
        };
        let dwell = match process.dwell_s {
            None => 0.0,
            Some(d) if d.is_finite() && d >= 0.0 => d,
            Some(d) => {
                return Err(FswError::key(
                    "process.dwell_s",
                    d,
                    "the dwell time must be finite and >= 0 (s)",
                ))
            }
        };
        let schedule = ProcessSchedule {
            plunge_height,
            plunge_speed,
            dwell,
        };
        Ok((schedule, depth, plunge_speed))
    }
}

impl TimeConfig {
    /// Steps between probe samples (the default or the given one), after checking the step,
    /// the end time and the numbers of steps, outputs and samples against their bounds.
    pub(super) fn probe_every(&self) -> Result<usize, FswError> {
        let time = self;
        finite_positive("time.dt_s", time.dt_s, "the time step (s)")?;
        finite_positive("time.end_s", time.end_s, "the end time (s)")?;
        if time.end_s < time.dt_s {
            return Err(FswError::key(
                "time.end_s",
                time.end_s,
                format!(
                    "the run must take at least one step: end_s must be at least dt_s = {} s",
                    short(time.dt_s)
                ),
            ));
        }
        let steps = (time.end_s / time.dt_s).round();
        if steps > MAX_STEPS as f64 {
            return Err(FswError::key(
                "time.end_s",
                time.end_s,
                format!(
                    "the run would take {} steps of dt_s = {} s, more than the {} a run may take: shorten end_s or enlarge dt_s",
                    if steps.is_finite() { short(steps) } else { "over 1e308".into() },
                    short(time.dt_s),
                    short(MAX_STEPS as f64)
                ),
            ));
        }
        if time.output_every == 0 {
            return Err(FswError::key(
                "time.output_every",
                0.0,
                "write an output at least every N >= 1 steps",
            ));
        }
        let probe_every = match time.probe_every {
            // The default takes no more samples than a run may take.
            None => (time.output_every / 10).max(1).max(
                (steps / MAX_PROBE_SAMPLES as f64)
                    .ceil()
                    .min(usize::MAX as f64) as usize,
            ),
            Some(0) => {
                return Err(FswError::key(
                    "time.probe_every",
                    0.0,
                    "sample the probes at least every N >= 1 steps",
                ))
            }
            Some(n) => n,
        };
        if steps / probe_every as f64 > MAX_PROBE_SAMPLES as f64 {
            return Err(FswError::key(
                "time.probe_every",
                probe_every as f64,
                format!(
                    "{} steps would take more than {} probe samples: use probe_every >= {}",
                    short(steps),
                    short(MAX_PROBE_SAMPLES as f64),
                    (steps / MAX_PROBE_SAMPLES as f64).ceil()
                ),
            ));
        }
        let outputs = steps / time.output_every as f64;
        if outputs > MAX_OUTPUTS as f64 {
            return Err(FswError::key(
                "time.output_every",
                time.output_every as f64,
                format!(
                    "{} steps would write {} frames, more than {}: use output_every >= {}",
                    short(steps),
                    short(outputs.ceil()),
                    short(MAX_OUTPUTS as f64),
                    (steps / MAX_OUTPUTS as f64).ceil()
                ),
            ));
        }
        Ok(probe_every)
    }
}
