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
//! Optional tables: `[scene]` (the model), `[physics]` (switches and numerics), `[material]` and
//! `[tool_material]` ([`crate::material`]), `[process]` (plunge, dwell, weld; [`ProcessConfig`]),
//! `[contact]` ([`crate::contact`]) and `[[probe]]` thermocouples ([`crate::probes`]).

use crate::contact::{ContactConfig, ContactModel};
use crate::error::{short, FswError};
use crate::material::{MaterialConfig, SceneMaterials, ToolMaterialConfig};
use crate::motion::{ThreadDirection, ToolMotion};
use crate::probes::{validate_probes, ProbeConfig, ProbeSpec};
use crate::process::ProcessSchedule;
use crate::scene::PlateSpec;
use crate::simulation::{FswPhysics, FswPressureSource};
use crate::tool::{ConicalProbe, CylindricalProbe, FlatShoulder, Tool, ToolShape};
use mps_solvers::heat::TimeScheme;
use mps_solvers::linear::SolverKind;
use mps_solvers::ViscousForm;
use mps_solvers::{
    Collision, MixedSource, NumberDensitySource, ParticleRegularisation, ParticleShifting,
    SecondaryCriterion, ShiftCoefficient, SurfaceDetection,
};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Largest `physics.preconditioner_steps`.
const MAX_PRECONDITIONER_STEPS: usize = 100;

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

/// Thread direction in the scene file.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ThreadDirectionConfig {
    /// Toward the probe tip.
    TowardTip,
    /// Toward the shoulder.
    TowardShoulder,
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
    pub thread_direction: ThreadDirectionConfig,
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

/// A PPE source name in a scene file.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PressureSourceName {
    /// Velocity divergence + weak density term (Tanaka & Masunaga).
    Mixed,
    /// Number density (Koshizuka & Oka).
    NumberDensity,
}

/// A heat time-scheme name in a scene file.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum HeatSchemeName {
    /// Forward Euler (explicit; checked against its stability limit every step).
    ForwardEuler,
    /// Crank–Nicolson.
    CrankNicolson,
    /// Backward Euler.
    BackwardEuler,
}

/// A particle-regularisation name in a scene file (`physics.regularisation`).
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RegularisationName {
    /// No regularisation.
    None,
    /// Pairwise collisions at `r*` (MPS-Basic).
    Collision,
    /// Fickian particle shifting with free-surface projection and Taylor correction.
    Shifting,
}

/// `[physics]` (optional, every key optional): switches and numerics, defaults of
/// [`FswPhysics::default`].
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Default)]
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
    /// Verlet skin of the neighbour list in `l0` (default 0.3): the list holds the pairs within
    /// `r_e + skin` and is rebuilt when a particle has moved half the skin.
    pub neighbor_skin_over_l0: Option<f64>,
    /// Viscous solver (default `"pcg_ic0"`).
    pub viscous_solver: Option<SolverKind>,
    /// Discretisation of the viscous term: `"laplacian"` (default, the paper) or
    /// `"central_force"`.
    pub viscous_form: Option<ViscousForm>,
    /// Viscous relative tolerance (default 1e-4).
    pub viscous_tolerance: Option<f64>,
    /// PPE source: `"mixed"` (default; velocity divergence + `gamma` density term) or
    /// `"number_density"`.
    pub pressure_source: Option<PressureSourceName>,
    /// Relaxation `gamma` of the source's density term (default 0.01 mixed, 1 number density).
    pub pressure_relaxation: Option<f64>,
    /// Pressure solver (default `"pcg_ic0"`).
    pub pressure_solver: Option<SolverKind>,
    /// Pressure relative tolerance (default 1e-4).
    pub pressure_tolerance: Option<f64>,
    /// Steps sharing one unknown numbering and IC(0) factorisation in the viscous and pressure
    /// solves (default 3; 1 sets up every step).
    pub preconditioner_steps: Option<usize>,
    /// Gravity, m/s^2 along -z (default 9.81; ignored in the plan view).
    pub gravity_m_s2: Option<f64>,
    /// Particle regularisation: `"none"`, `"collision"` or `"shifting"` (default: the
    /// FSW default of [`FswPhysics::default`]).
    pub regularisation: Option<RegularisationName>,
    /// Bound on one step's shift, in `l0`, in `[0.001, 0.5]` (default 0.1; `"shifting"` only).
    pub max_shift_over_l0: Option<f64>,
    /// Shifting coefficient `A` of `D = A l0^2` per step, in `[0.01, 0.5]` (default 0.2;
    /// `"shifting"` only).
    pub shift_coefficient: Option<f64>,
    /// Free-surface threshold `beta` of `n*_i < beta n0` (the PPE's `P = 0` particles and the
    /// air-convection ones), in `[0.5, 1]` (default 0.97).
    pub surface_beta: Option<f64>,
    /// Asymmetry threshold of the free-surface detection, in `[0, 1]`: a particle below
    /// `beta n0` stays a surface particle only if its neighbours lie mostly on one side
    /// (`|sum_j w_ij r_ij / |r_ij|| / n0` above it), so disordered interior particles keep
    /// the pressure equation. Default: off.
    pub surface_asymmetry: Option<f64>,
}

/// Largest heat-transfer coefficient accepted for air or the backing plate, W/(m^2 K): above
/// the boiling-water range (about 1e5) no contact or convection coefficient is physical.
pub const MAX_HEAT_TRANSFER: f64 = 1e6;
/// Largest PPE compressibility accepted, 1/Pa: a thousand times softer than water (4.6e-10);
/// metals are near 1e-11.
pub const MAX_COMPRESSIBILITY: f64 = 1e-6;
/// Largest PPE relaxation `gamma` accepted: the sources' defaults are 0.01 (mixed) and 1
/// (number density); at 2 the reduced plan view already runs away within 40 steps.
pub const MAX_RELAXATION: f64 = 1.0;
/// Largest gravity accepted, m/s^2 (100 g).
pub const MAX_GRAVITY: f64 = 1e3;
/// Smallest relative solver tolerance accepted (below it rounding stalls the iteration).
pub const MIN_TOLERANCE: f64 = 1e-14;
/// Lowest ambient temperature accepted, K: the material data (Sellars–Tegart law, thermal
/// properties) are fitted at and above room temperature; far below it they are meaningless.
pub const MIN_AMBIENT: f64 = 200.0;

impl PhysicsConfig {
    /// The physics of the scene; `solidus` (K) bounds the ambient temperature.
    fn resolve(&self, solidus: f64) -> Result<FswPhysics, FswError> {
        let d = FswPhysics::default();
        // `key`'s value in [lo, hi] (NaN refused first), or the default when absent.
        let ranged =
            |key: &'static str, v: Option<f64>, default: f64, lo: f64, hi: f64, what: &str| match v
            {
                None => Ok(default),
                Some(x) => in_range(key, x, lo, hi, what),
            };
        let tol = |key: &'static str, v: Option<f64>, default: f64| match v {
            None => Ok(default),
            Some(x) if (MIN_TOLERANCE..1.0).contains(&x) => Ok(x),
            Some(x) => Err(FswError::key(
                key,
                x,
                format!(
                    "a relative tolerance lies in [{}, 1), e.g. 1e-6",
                    short(MIN_TOLERANCE)
                ),
            )),
        };
        let re = ranged(
            "physics.re_over_l0",
            self.re_over_l0,
            d.re_over_l0,
            1.5,
            4.5,
            "the effective radius in units of l0 (the paper: about 2)",
        )?;
        let ambient = match self.ambient_k {
            None => d.ambient,
            Some(t) => {
                if !(t.is_finite() && t >= MIN_AMBIENT && t < solidus) {
                    return Err(FswError::key(
                        "physics.ambient_k",
                        t,
                        format!(
                            "the ambient temperature must lie in [{}, {}) K (the material data hold from about room temperature up to the workpiece's solidus, {} K): e.g. 293",
                            short(MIN_AMBIENT),
                            short(solidus),
                            short(solidus)
                        ),
                    ));
                }
                t
            }
        };
        Ok(FswPhysics {
            heat: self.heat.unwrap_or(d.heat),
            air_h: ranged(
                "physics.air_h_w_m2k",
                self.air_h_w_m2k,
                d.air_h,
                0.0,
                MAX_HEAT_TRANSFER,
                "the air heat-transfer coefficient (W/(m^2 K); still air 5 to 25, the paper 50)",
            )?,
            backing_h: ranged(
                "physics.backing_h_w_m2k",
                self.backing_h_w_m2k,
                d.backing_h,
                0.0,
                MAX_HEAT_TRANSFER,
                "the backing-plate heat-transfer coefficient (W/(m^2 K); 0 is adiabatic)",
            )?,
            ambient,
            heat_scheme: match self.heat_scheme {
                None => d.heat_scheme,
                Some(HeatSchemeName::ForwardEuler) => TimeScheme::ForwardEuler,
                Some(HeatSchemeName::CrankNicolson) => TimeScheme::CrankNicolson,
                Some(HeatSchemeName::BackwardEuler) => TimeScheme::BackwardEuler,
            },
            compressibility: ranged(
                "physics.compressibility_1_pa",
                self.compressibility_1_pa,
                d.compressibility,
                0.0,
                MAX_COMPRESSIBILITY,
                "the compressibility 1/K (1/Pa; aluminium 1/70e9 = 1.4e-11)",
            )?,
            re_over_l0: re,
            neighbor_skin_over_l0: ranged(
                "physics.neighbor_skin_over_l0",
                self.neighbor_skin_over_l0,
                d.neighbor_skin_over_l0,
                0.0,
                2.0,
                "the Verlet skin in units of l0 (a larger skin rebuilds the list less often but keeps more pairs)",
            )?,
            viscous_solver: self.viscous_solver.unwrap_or(d.viscous_solver),
            viscous_form: self.viscous_form.unwrap_or(d.viscous_form),
            viscous_tolerance: tol(
                "physics.viscous_tolerance",
                self.viscous_tolerance,
                d.viscous_tolerance,
            )?,
            pressure_source: {
                let gamma = |default: f64| {
                    ranged(
                        "physics.pressure_relaxation",
                        self.pressure_relaxation,
                        default,
                        0.0,
                        MAX_RELAXATION,
                        "the relaxation gamma of the density term (defaults 0.01 mixed, 1 number density)",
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
            pressure_solver: self.pressure_solver.unwrap_or(d.pressure_solver),
            pressure_tolerance: tol(
                "physics.pressure_tolerance",
                self.pressure_tolerance,
                d.pressure_tolerance,
            )?,
            preconditioner_steps: match self.preconditioner_steps {
                None => d.preconditioner_steps,
                Some(k) if (1..=MAX_PRECONDITIONER_STEPS).contains(&k) => k,
                Some(k) => {
                    return Err(FswError::key(
                        "physics.preconditioner_steps",
                        k as f64,
                        "between 1 (a new IC(0) factorisation every step) and 100",
                    ))
                }
            },
            gravity: ranged(
                "physics.gravity_m_s2",
                self.gravity_m_s2,
                d.gravity,
                0.0,
                MAX_GRAVITY,
                "gravity (m/s^2 along -z; 9.81 on Earth)",
            )?,
            regularisation: self.regularisation()?,
            surface: SurfaceDetection {
                beta: ranged(
                    "physics.surface_beta",
                    self.surface_beta,
                    d.surface.beta,
                    0.5,
                    1.0,
                    "the free-surface threshold beta of n* < beta n0 (default 0.97)",
                )?,
                secondary: match self.surface_asymmetry {
                    None => d.surface.secondary,
                    Some(x) => SecondaryCriterion::Asymmetry {
                        threshold: in_range(
                            "physics.surface_asymmetry",
                            x,
                            0.0,
                            1.0,
                            "the neighbourhood-asymmetry threshold of the free-surface detection (0.1 - 0.2 typical)",
                        )?,
                    },
                },
            },
        })
    }

    /// The regularisation of `physics.regularisation`, `max_shift_over_l0` and
    /// `shift_coefficient` (the last two refused without shifting, so that a typo does not
    /// pass silently).
    fn regularisation(&self) -> Result<ParticleRegularisation, FswError> {
        let name = self
            .regularisation
            .unwrap_or(match FswPhysics::default().regularisation {
                ParticleRegularisation::None => RegularisationName::None,
                ParticleRegularisation::Collision(_) => RegularisationName::Collision,
                ParticleRegularisation::Shifting(_) => RegularisationName::Shifting,
            });
        if name != RegularisationName::Shifting {
            for (key, v) in [
                ("physics.max_shift_over_l0", self.max_shift_over_l0),
                ("physics.shift_coefficient", self.shift_coefficient),
            ] {
                if let Some(x) = v {
                    return Err(FswError::key(
                        key,
                        x,
                        "applies only with physics.regularisation = \"shifting\"",
                    ));
                }
            }
        }
        Ok(match name {
            RegularisationName::None => ParticleRegularisation::None,
            RegularisationName::Collision => {
                ParticleRegularisation::Collision(Collision::default())
            }
            RegularisationName::Shifting => {
                let d = ParticleShifting::default();
                let a = match self.shift_coefficient {
                    None => match d.coefficient {
                        ShiftCoefficient::Spacing { a } | ShiftCoefficient::Velocity { a } => a,
                    },
                    Some(x) => in_range(
                        "physics.shift_coefficient",
                        x,
                        0.01,
                        0.5,
                        "the shifting coefficient A of D = A l0^2 (default 0.2; above 0.26 the shift overshoots)",
                    )?,
                };
                let max_shift = match self.max_shift_over_l0 {
                    None => d.max_shift,
                    Some(x) => in_range(
                        "physics.max_shift_over_l0",
                        x,
                        0.001,
                        0.5,
                        "the bound on one step's shift in units of l0 (default 0.1)",
                    )?,
                };
                ParticleRegularisation::Shifting(ParticleShifting {
                    coefficient: ShiftCoefficient::Spacing { a },
                    max_shift,
                    ..d
                })
            }
        })
    }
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

/// `value` of `key` if finite and `> 0`, otherwise an error naming the key and `what` it is.
fn finite_positive(key: &'static str, value: f64, what: &str) -> Result<f64, FswError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(FswError::key(
            key,
            value,
            format!("{what} must be finite and > 0"),
        ))
    }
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
    /// Physics switches and numerics (optional).
    #[serde(default)]
    pub physics: PhysicsConfig,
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
        toml::from_str(text).map_err(|e| SceneError::Parse {
            path: path.to_string(),
            message: e.to_string(),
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
        let materials =
            crate::material::resolve(self.material.as_ref(), self.tool_material.as_ref())?;
        let physics = self.physics.resolve(materials.solidus())?;
        let contact = self.contact.unwrap_or_default().resolve()?;
        let process = self.process.unwrap_or_default();
        // Edge particles need the full kernel support behind the workpiece.
        let support = physics.re_over_l0.ceil() as usize;
        if p.edge_layers < support {
            return Err(FswError::key(
                "plate.edge_layers",
                p.edge_layers as f64,
                format!(
                    "the rigid edge needs at least ceil(r_e / l0) = {support} layers (physics.re_over_l0 = {}) so that every workpiece particle next to it sees a full neighbourhood: use edge_layers >= {support}",
                    short(physics.re_over_l0)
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
        let plate = PlateSpec {
            length: p.length_mm * MM,
            width: p.width_mm * MM,
            thickness: p.thickness_mm * MM,
            spacing: p.spacing_mm * MM,
            edge_layers: p.edge_layers,
        };
        let t = &self.tool;
        finite_positive(
            "tool.shoulder_diameter_mm",
            t.shoulder_diameter_mm,
            "the shoulder diameter",
        )?;
        finite_positive(
            "tool.shoulder_height_mm",
            t.shoulder_height_mm,
            "the shoulder height",
        )?;
        if t.shoulder_height_mm > t.shoulder_diameter_mm {
            return Err(FswError::key(
                "tool.shoulder_height_mm",
                t.shoulder_height_mm,
                format!(
                    "the shoulder modelled above the plate is at most its diameter ({} mm; the paper: 2 mm): tool particles deeper than r_e inside the tool are never anyone's neighbour",
                    short(t.shoulder_diameter_mm)
                ),
            ));
        }
        finite_positive(
            "tool.probe_length_mm",
            t.probe_length_mm,
            "the probe length",
        )?;
        finite_positive(
            "tool.probe_diameter_mm",
            t.probe_diameter_mm,
            "the probe diameter",
        )?;
        finite_positive(
            "tool.probe_tip_diameter_mm",
            t.probe_tip_diameter_mm,
            "the probe tip diameter",
        )?;
        if t.probe_diameter_mm >= t.shoulder_diameter_mm {
            return Err(FswError::key(
                "tool.probe_diameter_mm",
                t.probe_diameter_mm,
                format!(
                    "the probe must be narrower than the shoulder (tool.shoulder_diameter_mm = {})",
                    short(t.shoulder_diameter_mm)
                ),
            ));
        }
        let min_probe = 2.0 * p.spacing_mm;
        if t.probe_diameter_mm < min_probe {
            return Err(FswError::key(
                "tool.probe_diameter_mm",
                t.probe_diameter_mm,
                format!(
                    "a probe thinner than two particle spacings ({} mm) has no particles: enlarge it or refine plate.spacing_mm",
                    short(min_probe)
                ),
            ));
        }
        let probe = match t.probe {
            ProbeKind::Cylindrical => {
                if t.probe_tip_diameter_mm != t.probe_diameter_mm {
                    return Err(FswError::key(
                        "tool.probe_tip_diameter_mm",
                        t.probe_tip_diameter_mm,
                        format!(
                            "a cylindrical probe has probe_tip_diameter_mm = probe_diameter_mm ({}); use probe = \"conical\" for a tapered one",
                            short(t.probe_diameter_mm)
                        ),
                    ));
                }
                AnyProbe::Cylindrical(CylindricalProbe::new(
                    0.5 * t.probe_diameter_mm * MM,
                    t.probe_length_mm * MM,
                )?)
            }
            ProbeKind::Conical => {
                if t.probe_tip_diameter_mm > t.probe_diameter_mm {
                    return Err(FswError::key(
                        "tool.probe_tip_diameter_mm",
                        t.probe_tip_diameter_mm,
                        format!(
                            "a conical probe narrows toward the tip: give at most probe_diameter_mm = {}",
                            short(t.probe_diameter_mm)
                        ),
                    ));
                }
                AnyProbe::Conical(ConicalProbe::new(
                    0.5 * t.probe_diameter_mm * MM,
                    0.5 * t.probe_tip_diameter_mm * MM,
                    t.probe_length_mm * MM,
                )?)
            }
        };
        let shoulder =
            FlatShoulder::new(0.5 * t.shoulder_diameter_mm * MM, t.shoulder_height_mm * MM)?;
        let edge = p.edge_layers as f64 * p.spacing_mm;
        if !t.tilt_deg.is_finite() || t.tilt_deg.abs() >= 45.0 {
            return Err(FswError::key(
                "tool.tilt_deg",
                t.tilt_deg,
                "the tilt must be finite and below 45 degrees (the paper: 3)",
            ));
        }
        if plan && t.tilt_deg != 0.0 {
            return Err(FswError::key(
                "tool.tilt_deg",
                t.tilt_deg,
                "a plan view (scene.kind = \"plan_view\") has no tilt: set tilt_deg = 0.0",
            ));
        }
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
        if !(t.rotation_rpm.is_finite() && t.rotation_rpm != 0.0) {
            return Err(FswError::key(
                "tool.rotation_rpm",
                t.rotation_rpm,
                "the rotation speed must be finite and non-zero (rev/min; negative turns clockwise)",
            ));
        }
        if !(t.traverse_mm_per_min.is_finite() && t.traverse_mm_per_min >= 0.0) {
            return Err(FswError::key(
                "tool.traverse_mm_per_min",
                t.traverse_mm_per_min,
                "the traverse speed must be finite and >= 0 (mm/min)",
            ));
        }
        if !(t.thread_pitch_mm.is_finite() && t.thread_pitch_mm >= 0.0) {
            return Err(FswError::key(
                "tool.thread_pitch_mm",
                t.thread_pitch_mm,
                "the thread pitch must be finite and >= 0 (mm per revolution; 0 disables the thread)",
            ));
        }
        let top = if plan {
            0.0
        } else {
            plate.thickness - depth * MM
        };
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
        motion.schedule = schedule;
        let time = &self.time;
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

/// The largest forward-Euler heat step (s) on the initial lattice:
/// `stability_limit / max_i (S_i + g_i) / C_i` with `S_i = 2 D k_i* / lambda` on a full
/// neighbourhood (`k_i*` the largest pair conductivity a particle of either material can have,
/// its own or the harmonic mean with the other material), `g = h / l0` the largest
/// heat-transfer coefficient: the limit the heat step checks at step 0. With
/// temperature-dependent properties, the largest `k` and smallest `rho c_p` between the
/// ambient temperature and the solidus.
fn explicit_heat_dt(
    plan: bool,
    plate: &PlateSpec,
    physics: &FswPhysics,
    materials: &SceneMaterials,
) -> Result<f64, FswError> {
    use mps_kernels::{InverseDistance, LatticeConstants};
    let l0 = plate.spacing;
    let re = physics.re_over_l0 * l0;
    let (dim, lambda) = if plan {
        (
            2.0,
            LatticeConstants::compute::<2, _>(&InverseDistance, re, l0)?.lambda,
        )
    } else {
        (
            3.0,
            LatticeConstants::compute::<3, _>(&InverseDistance, re, l0)?.lambda,
        )
    };
    let range = (physics.ambient, materials.solidus().max(physics.ambient));
    let (kw, cw) = materials
        .workpiece_thermal
        .max_conductivity_and_min_capacity(range.0, range.1);
    let (kt, ct) = materials
        .tool_thermal
        .max_conductivity_and_min_capacity(range.0, range.1);
    let harmonic = 2.0 * kw * kt / (kw + kt);
    let g = physics.air_h.max(physics.backing_h) / l0;
    let rate = |k: f64, c: f64| (2.0 * dim * k.max(harmonic) / lambda + g) / c;
    let max_rate = rate(kw, cw).max(rate(kt, ct));
    let limit = mps_solvers::heat::HeatSettings::new(TimeScheme::ForwardEuler).stability_limit;
    Ok(limit / max_rate)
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
        assert_eq!(s.physics.viscous_solver, SolverKind::PcgJacobi);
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
