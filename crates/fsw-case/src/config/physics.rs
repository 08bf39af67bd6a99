//! `[physics]`: the switches and numerics of a scene file, resolved into [`FswPhysics`], and
//! the explicit heat step's limit on the initial lattice.

use super::in_range;
use crate::error::{short, FswError};
use crate::material::SceneMaterials;
use crate::scene::PlateSpec;
use crate::simulation::{FswPhysics, FswPressureSource};
use mps_solvers::heat::TimeScheme;
use mps_solvers::linear::SolverKind;
use mps_solvers::ViscousForm;
use mps_solvers::{
    Collision, MixedSource, NumberDensitySource, ParticleRegularisation, ParticleShifting,
    SecondaryCriterion, ShiftCoefficient, SurfaceDetection,
};
use serde::{Deserialize, Serialize};

/// Largest `physics.preconditioner_steps`.
const MAX_PRECONDITIONER_STEPS: usize = 100;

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
    pub(super) fn resolve(&self, solidus: f64) -> Result<FswPhysics, FswError> {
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

/// The largest forward-Euler heat step (s) on the initial lattice:
/// `stability_limit / max_i (S_i + g_i) / C_i` with `S_i = 2 D k_i* / lambda` on a full
/// neighbourhood (`k_i*` the largest pair conductivity a particle of either material can have,
/// its own or the harmonic mean with the other material), `g = h / l0` the largest
/// heat-transfer coefficient: the limit the heat step checks at step 0. With
/// temperature-dependent properties, the largest `k` and smallest `rho c_p` between the
/// ambient temperature and the solidus.
pub(super) fn explicit_heat_dt(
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
