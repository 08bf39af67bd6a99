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
//! ```

use crate::error::FswError;
use crate::motion::{ThreadDirection, ToolMotion};
use crate::scene::PlateSpec;
use crate::simulation::{FswPhysics, FswPressureSource, SolverChoice};
use crate::tool::{ConicalProbe, CylindricalProbe, FlatShoulder, Tool, ToolShape};
use mps_solvers::heat::TimeScheme;
use mps_solvers::{MixedSource, NumberDensitySource};
use nalgebra::Vector3;
use serde::Deserialize;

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
    /// A value is physically invalid.
    #[error("scene file {path}: {source}")]
    Invalid {
        /// The file.
        path: String,
        /// What is wrong and how to fix it.
        source: FswError,
    },
}

/// `[plate]`: the workpiece plate.
#[derive(Debug, Clone, Deserialize, PartialEq)]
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
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ProbeKind {
    /// Cylindrical probe (paper Model 1).
    Cylindrical,
    /// Truncated conical probe (paper Model 2).
    Conical,
}

/// Thread direction in the scene file.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ThreadDirectionConfig {
    /// Toward the probe tip.
    TowardTip,
    /// Toward the shoulder.
    TowardShoulder,
}

/// `[tool]`: geometry and motion.
#[derive(Debug, Clone, Deserialize, PartialEq)]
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
    pub thread_direction: ThreadDirectionConfig,
}

/// `[time]`: time stepping and output.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TimeConfig {
    /// Time step (s).
    pub dt_s: f64,
    /// End time (s).
    pub end_s: f64,
    /// Steps between outputs.
    pub output_every: usize,
}

/// Which model a scene runs.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum SceneKind {
    /// The 3-D plate with shoulder and probe (the paper's models).
    #[default]
    Volume,
    /// The 2-D plan view: a horizontal slice through the probe (no shoulder, tilt or thread).
    PlanView,
}

/// `[scene]` (optional): which model.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq, Default)]
#[serde(deny_unknown_fields)]
pub struct SceneSection {
    /// `"volume"` (default) or `"plan_view"`.
    #[serde(default)]
    pub kind: SceneKind,
}

/// A linear-solver name in a scene file.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SolverName {
    /// Conjugate gradient, Jacobi preconditioner.
    PcgJacobi,
    /// Conjugate gradient, IC(0) preconditioner.
    PcgIc0,
    /// Sparse Cholesky (small systems).
    Direct,
}

impl From<SolverName> for SolverChoice {
    fn from(s: SolverName) -> Self {
        match s {
            SolverName::PcgJacobi => SolverChoice::PcgJacobi,
            SolverName::PcgIc0 => SolverChoice::PcgIc0,
            SolverName::Direct => SolverChoice::Direct,
        }
    }
}

/// A PPE source name in a scene file.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PressureSourceName {
    /// Velocity divergence + weak density term (Tanaka & Masunaga).
    Mixed,
    /// Number density (Koshizuka & Oka).
    NumberDensity,
}

/// A heat time-scheme name in a scene file.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum HeatSchemeName {
    /// Forward Euler (explicit; checked against its stability limit every step).
    ForwardEuler,
    /// Crank–Nicolson.
    CrankNicolson,
    /// Backward Euler.
    BackwardEuler,
}

/// `[physics]` (optional, every key optional): switches and numerics, defaults of
/// [`FswPhysics::default`].
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct PhysicsConfig {
    /// Plastic heat and conduction (default true).
    pub heat: Option<bool>,
    /// Air heat-transfer coefficient, W/(m^2 K) (default 50).
    pub air_h_w_m2k: Option<f64>,
    /// Backing-plate heat-transfer coefficient on the bottom layer, W/(m^2 K) (default 0).
    pub backing_h_w_m2k: Option<f64>,
    /// Ambient and initial temperature, K (default 293).
    pub ambient_k: Option<f64>,
    /// Heat time scheme (default `"forward_euler"`).
    pub heat_scheme: Option<HeatSchemeName>,
    /// PPE compressibility `1/K`, 1/Pa (default 1/70e9).
    pub compressibility_1_pa: Option<f64>,
    /// Effective radius in `l0` (default 2.1).
    pub re_over_l0: Option<f64>,
    /// Viscous solver (default `"pcg_ic0"`).
    pub viscous_solver: Option<SolverName>,
    /// Viscous relative tolerance (default 1e-6).
    pub viscous_tolerance: Option<f64>,
    /// PPE source: `"mixed"` (default; velocity divergence + `gamma` density term) or
    /// `"number_density"`.
    pub pressure_source: Option<PressureSourceName>,
    /// Relaxation `gamma` of the source's density term (default 0.01 mixed, 1 number density).
    pub pressure_relaxation: Option<f64>,
    /// Pressure solver (default `"pcg_ic0"`).
    pub pressure_solver: Option<SolverName>,
    /// Pressure relative tolerance (default 1e-6).
    pub pressure_tolerance: Option<f64>,
    /// Gravity, m/s^2 along -z (default 9.81; ignored in the plan view).
    pub gravity_m_s2: Option<f64>,
}

impl PhysicsConfig {
    fn resolve(&self) -> Result<FswPhysics, FswError> {
        let d = FswPhysics::default();
        let nonneg = |name: &'static str, v: Option<f64>, default: f64| match v {
            None => Ok(default),
            Some(x) if x.is_finite() && x >= 0.0 => Ok(x),
            Some(x) => Err(FswError::OutOfRange {
                name,
                value: x,
                hint: "must be finite and >= 0",
            }),
        };
        let pos = |name: &'static str, v: Option<f64>, default: f64, unit| match v {
            None => Ok(default),
            Some(x) => crate::error::positive(name, x, unit),
        };
        let tol = |name: &'static str, v: Option<f64>, default: f64| match v {
            None => Ok(default),
            Some(x) if x > 0.0 && x < 1.0 => Ok(x),
            Some(x) => Err(FswError::OutOfRange {
                name,
                value: x,
                hint: "a relative tolerance lies in (0, 1), e.g. 1e-6",
            }),
        };
        let re = pos("physics.re_over_l0", self.re_over_l0, d.re_over_l0, "l0")?;
        if !(1.5..=4.5).contains(&re) {
            return Err(FswError::OutOfRange {
                name: "physics.re_over_l0",
                value: re,
                hint: "use an effective radius between 1.5 and 4.5 l0 (the paper: about 2)",
            });
        }
        Ok(FswPhysics {
            heat: self.heat.unwrap_or(d.heat),
            air_h: nonneg("physics.air_h_w_m2k", self.air_h_w_m2k, d.air_h)?,
            backing_h: nonneg("physics.backing_h_w_m2k", self.backing_h_w_m2k, d.backing_h)?,
            ambient: pos("physics.ambient_k", self.ambient_k, d.ambient, "K")?,
            heat_scheme: match self.heat_scheme {
                None => d.heat_scheme,
                Some(HeatSchemeName::ForwardEuler) => TimeScheme::ForwardEuler,
                Some(HeatSchemeName::CrankNicolson) => TimeScheme::CrankNicolson,
                Some(HeatSchemeName::BackwardEuler) => TimeScheme::BackwardEuler,
            },
            compressibility: nonneg(
                "physics.compressibility_1_pa",
                self.compressibility_1_pa,
                d.compressibility,
            )?,
            re_over_l0: re,
            viscous_solver: self.viscous_solver.map_or(d.viscous_solver, Into::into),
            viscous_tolerance: tol(
                "physics.viscous_tolerance",
                self.viscous_tolerance,
                d.viscous_tolerance,
            )?,
            pressure_source: {
                let gamma = |default: f64| {
                    nonneg(
                        "physics.pressure_relaxation",
                        self.pressure_relaxation,
                        default,
                    )
                };
                match self.pressure_source {
                    None | Some(PressureSourceName::Mixed) => {
                        FswPressureSource::Mixed(MixedSource {
                            relaxation: gamma(0.01)?,
                        })
                    }
                    Some(PressureSourceName::NumberDensity) => {
                        FswPressureSource::NumberDensity(NumberDensitySource {
                            relaxation: gamma(1.0)?,
                        })
                    }
                }
            },
            pressure_solver: self.pressure_solver.map_or(d.pressure_solver, Into::into),
            pressure_tolerance: tol(
                "physics.pressure_tolerance",
                self.pressure_tolerance,
                d.pressure_tolerance,
            )?,
            gravity: nonneg("physics.gravity_m_s2", self.gravity_m_s2, d.gravity)?,
        })
    }
}

/// A whole scene file.
#[derive(Debug, Clone, Deserialize, PartialEq)]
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
    /// Physics switches and numerics (optional).
    #[serde(default)]
    pub physics: PhysicsConfig,
}

/// A probe of either shape, for scenes chosen at run time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AnyProbe {
    /// Cylindrical probe.
    Cylindrical(CylindricalProbe),
    /// Truncated conical probe.
    Conical(ConicalProbe),
}

impl ToolShape for AnyProbe {
    fn z_range(&self) -> (f64, f64) {
        match self {
            AnyProbe::Cylindrical(p) => p.z_range(),
            AnyProbe::Conical(p) => p.z_range(),
        }
    }
    fn radius_at(&self, z: f64) -> f64 {
        match self {
            AnyProbe::Cylindrical(p) => p.radius_at(z),
            AnyProbe::Conical(p) => p.radius_at(z),
        }
    }
    fn name(&self) -> &'static str {
        match self {
            AnyProbe::Cylindrical(p) => p.name(),
            AnyProbe::Conical(p) => p.name(),
        }
    }
}

const MM: f64 = 1e-3;

/// The Courant number bounding `dt u_max / l0` for the tool's fastest point (`u = R_s omega`
/// plus the traverse speed), the advection limit of the explicit particle motion.
pub const MAX_COURANT: f64 = 0.2;

/// A validated scene in SI units, ready to build particles from.
#[derive(Debug)]
pub struct ValidatedScene {
    /// Plate (m).
    pub plate: PlateSpec,
    /// Tool geometry (m).
    pub tool: Tool<AnyProbe>,
    /// Tool motion (SI); the tool starts at the plate's centre, shoulder face on the surface.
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
}

impl SceneConfig {
    /// Parses TOML text; `path` only labels the error messages.
    pub fn parse(text: &str, path: &str) -> Result<Self, SceneError> {
        toml::from_str(text).map_err(|e| SceneError::Parse {
            path: path.to_string(),
            message: e.to_string(),
        })
    }

    /// Reads and parses a scene file.
    pub fn read(path: &std::path::Path) -> Result<Self, SceneError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: p.clone(),
            source,
        })?;
        Self::parse(&text, &p)
    }

    /// Checks every value and converts to SI: positive lengths, a tool inside the plate with
    /// room for the edge layers, a time step within the Courant limit [`MAX_COURANT`].
    pub fn validate(&self, path: &str) -> Result<ValidatedScene, SceneError> {
        self.validate_inner().map_err(|source| SceneError::Invalid {
            path: path.to_string(),
            source,
        })
    }

    fn validate_inner(&self) -> Result<ValidatedScene, FswError> {
        let p = &self.plate;
        let plate = PlateSpec {
            length: p.length_mm * MM,
            width: p.width_mm * MM,
            thickness: p.thickness_mm * MM,
            spacing: p.spacing_mm * MM,
            edge_layers: p.edge_layers,
        };
        plate.validate()?;
        let t = &self.tool;
        let shoulder =
            FlatShoulder::new(0.5 * t.shoulder_diameter_mm * MM, t.shoulder_height_mm * MM)?;
        let probe = match t.probe {
            ProbeKind::Cylindrical => {
                if t.probe_tip_diameter_mm != t.probe_diameter_mm {
                    return Err(FswError::OutOfRange {
                        name: "tool.probe_tip_diameter_mm",
                        value: t.probe_tip_diameter_mm,
                        hint: "a cylindrical probe has probe_tip_diameter_mm = probe_diameter_mm; use probe = \"conical\" for a tapered one",
                    });
                }
                AnyProbe::Cylindrical(CylindricalProbe::new(
                    0.5 * t.probe_diameter_mm * MM,
                    t.probe_length_mm * MM,
                )?)
            }
            ProbeKind::Conical => AnyProbe::Conical(ConicalProbe::new(
                0.5 * t.probe_diameter_mm * MM,
                0.5 * t.probe_tip_diameter_mm * MM,
                t.probe_length_mm * MM,
            )?),
        };
        if t.probe_diameter_mm >= t.shoulder_diameter_mm {
            return Err(FswError::OutOfRange {
                name: "tool.probe_diameter_mm",
                value: t.probe_diameter_mm,
                hint: "the probe must be narrower than the shoulder",
            });
        }
        let edge = p.edge_layers as f64 * p.spacing_mm;
        let plan = self.scene.kind == SceneKind::PlanView;
        if plan && t.tilt_deg != 0.0 {
            return Err(FswError::OutOfRange {
                name: "tool.tilt_deg",
                value: t.tilt_deg,
                hint: "a plan view (scene.kind = \"plan_view\") has no tilt: set tilt_deg = 0.0",
            });
        }
        if !plan && t.probe_length_mm > p.thickness_mm - edge - p.spacing_mm {
            return Err(FswError::OutOfRange {
                name: "tool.probe_length_mm",
                value: t.probe_length_mm,
                hint:
                    "the probe would reach the rigid bottom layers: shorten it or thicken the plate",
            });
        }
        let top = if plan { 0.0 } else { plate.thickness };
        let start = Vector3::new(0.5 * plate.length, 0.5 * plate.width, top);
        let mut motion = ToolMotion::from_paper_units(
            t.rotation_rpm,
            t.traverse_mm_per_min,
            t.tilt_deg,
            t.thread_pitch_mm,
            start,
        )?;
        motion.thread_direction = match t.thread_direction {
            ThreadDirectionConfig::TowardTip => ThreadDirection::TowardTip,
            ThreadDirectionConfig::TowardShoulder => ThreadDirection::TowardShoulder,
        };
        let time = &self.time;
        crate::error::positive("time.dt_s", time.dt_s, "s")?;
        crate::error::positive("time.end_s", time.end_s, "s")?;
        if time.output_every == 0 {
            return Err(FswError::OutOfRange {
                name: "time.output_every",
                value: 0.0,
                hint: "write an output at least every N >= 1 steps",
            });
        }
        // The shoulder rim (the probe in a plan view) must stay clear of the rigid edges for
        // the whole run.
        let radius = if plan {
            probe.radius_at(0.0)
        } else {
            shoulder.radius()
        };
        let travel = motion.traverse_speed * time.end_s;
        let margin = (edge + p.spacing_mm) * MM;
        let clear_x =
            start.x - radius >= margin && start.x + travel + radius <= plate.length - margin;
        let clear_y = start.y - radius >= margin && start.y + radius <= plate.width - margin;
        if !(clear_x && clear_y) {
            return Err(FswError::OutOfRange {
                name: "tool.shoulder_diameter_mm",
                value: t.shoulder_diameter_mm,
                hint: "the shoulder leaves the plate (or reaches its rigid edges) during the run: enlarge the plate, shrink the shoulder, or shorten time.end_s",
            });
        }
        let u_max = radius * motion.omega().abs() + motion.traverse_speed;
        let courant = time.dt_s * u_max / plate.spacing;
        if courant > MAX_COURANT {
            return Err(FswError::OutOfRange {
                name: "time.dt_s",
                value: time.dt_s,
                hint: "the time step breaks the Courant limit dt u_max / l0 <= 0.2 at the shoulder rim (u_max = R omega + traverse): reduce dt_s or the rotation speed",
            });
        }
        Ok(ValidatedScene {
            plate,
            tool: Tool { shoulder, probe },
            motion,
            dt: time.dt_s,
            end: time.end_s,
            output_every: time.output_every,
            kind: self.scene.kind,
            physics: self.physics.resolve()?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAPER: &str = include_str!("../../../scenes/model1_cylindrical.toml");

    #[test]
    fn paper_scene_validates() {
        let cfg = SceneConfig::parse(PAPER, "model1").unwrap();
        let s = cfg.validate("model1").unwrap();
        assert!((s.plate.spacing - 0.5e-3).abs() < 1e-15);
        assert!((s.motion.omega() - 52.35987755982988).abs() < 1e-12);
        assert_eq!(s.tool.probe.name(), "cylindrical probe");
    }

    fn with(replace: &str, by: &str) -> String {
        assert!(PAPER.contains(replace), "{replace}");
        PAPER.replacen(replace, by, 1)
    }

    fn err(text: &str) -> String {
        match SceneConfig::parse(text, "s.toml").and_then(|c| c.validate("s.toml")) {
            Ok(_) => panic!("accepted a bad scene"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn bad_scenes_name_the_key() {
        let e = err(&with(
            "spacing_mm = 0.5",
            "spacing_mm = 0.5\nspacingg = 1.0",
        ));
        assert!(e.contains("spacingg"), "{e}");
        let e = err(&with("edge_layers = 3\n", ""));
        assert!(e.contains("edge_layers"), "{e}");
        let e = err(&with("spacing_mm = 0.5", "spacing_mm = -0.5"));
        assert!(e.contains("spacing"), "{e}");
        let e = err(&with(
            "shoulder_diameter_mm = 12.0",
            "shoulder_diameter_mm = 40.0",
        ));
        assert!(e.contains("shoulder"), "{e}");
        let e = err(&with("dt_s = 1.0e-4", "dt_s = 1.0e-3"));
        assert!(e.contains("dt_s") && e.contains("Courant"), "{e}");
        let e = err(&with("probe_length_mm = 4.0", "probe_length_mm = 5.9"));
        assert!(e.contains("probe_length_mm"), "{e}");
        let e = err(&with("rotation_rpm = 500.0", "rotation_rpm = \"fast\""));
        assert!(e.contains("rotation_rpm"), "{e}");
    }

    #[test]
    fn optional_sections_resolve_with_defaults_and_name_bad_keys() {
        let s = SceneConfig::parse(PAPER, "m")
            .unwrap()
            .validate("m")
            .unwrap();
        assert_eq!(s.kind, SceneKind::Volume);
        assert_eq!(s.physics, FswPhysics::default());
        let text = format!(
            "{PAPER}\n[physics]\nheat = false\nviscous_solver = \"pcg_jacobi\"\npressure_source = \"number_density\"\nbacking_h_w_m2k = 1000.0\n"
        );
        let s = SceneConfig::parse(&text, "m")
            .unwrap()
            .validate("m")
            .unwrap();
        assert!(!s.physics.heat);
        assert_eq!(s.physics.viscous_solver, SolverChoice::PcgJacobi);
        assert_eq!(s.physics.backing_h, 1000.0);
        assert!(matches!(
            s.physics.pressure_source,
            FswPressureSource::NumberDensity(NumberDensitySource { relaxation }) if relaxation == 1.0
        ));
        let e = err(&format!("{PAPER}\n[physics]\nheat_source = 1.0\n"));
        assert!(e.contains("heat_source"), "{e}");
        let e = err(&format!("{PAPER}\n[physics]\nre_over_l0 = 10.0\n"));
        assert!(e.contains("re_over_l0"), "{e}");
        let e = err(&format!("{PAPER}\n[physics]\nviscous_tolerance = 2.0\n"));
        assert!(e.contains("viscous_tolerance"), "{e}");
        let plan = format!("[scene]\nkind = \"plan_view\"\n{PAPER}");
        let e = err(&plan);
        assert!(e.contains("tilt_deg"), "{e}");
        let s = SceneConfig::parse(&plan.replace("tilt_deg = 3.0", "tilt_deg = 0.0"), "p")
            .unwrap()
            .validate("p")
            .unwrap();
        assert_eq!(s.kind, SceneKind::PlanView);
        assert_eq!(s.motion.start.z, 0.0);
    }
}
