//! The step's parameters: [`StepConfig`], the time-step control and the divergence scheme.

use super::*;

/// How the time step is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeStepControl {
    /// Constant `dt` (s).
    Fixed(f64),
    /// From the advection (CFL) limit: `dt = courant * l0 / max(u_max, |g| dt_max)`, clamped to
    /// `[dt_min, dt_max]` (s). Put an explicit-viscosity diffusion limit into `dt_max`.
    Adaptive {
        /// Courant number (typically 0.1 - 0.2).
        courant: f64,
        /// Smallest step (s).
        dt_min: f64,
        /// Largest step (s).
        dt_max: f64,
    },
}

/// The stencil of the velocity divergence `<div u*>` of the pressure source (when the source
/// needs it).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum DivergenceScheme {
    /// The standard MPS divergence `(d/n0) sum_j (u_j - u_i) . r_ij w_ij / |r_ij|^2`
    /// (Koshizuka & Oka 1996). The default.
    #[default]
    Standard,
    /// The corrected divergence `sum_j (u_j - u_i) . C_i g_ij` ([`CorrectedGradient`], Khayyer
    /// & Gotoh 2011): exact for linear velocity fields on any particle distribution, so a
    /// divergence-free flow over a strained particle arrangement has no spurious source (the
    /// standard form gives `tr(A M)` with `M` the anisotropic moment of the arrangement).
    Corrected,
}

/// Parameters of the semi-implicit step (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepConfig<const D: usize> {
    /// Initial particle spacing `l0` (m).
    pub l0: f64,
    /// Fluid density `rho` (kg/m^3).
    pub rho: f64,
    /// Gravity `g` (m/s^2).
    pub gravity: SVector<f64, D>,
    /// Effective radius of the number density (PPE source, surface detection) (m).
    pub r_e_density: f64,
    /// Effective radius of the pressure gradient (m).
    pub r_e_gradient: f64,
    /// Effective radius of the Laplacian (PPE matrix and viscous term) (m).
    pub r_e_laplacian: f64,
    /// Verlet skin added to the largest radius of the neighbour search (m).
    pub skin: f64,
    /// Free-surface detection.
    pub surface: SurfaceDetection,
    /// Pressure-solve settings (compressibility, clamping).
    pub pressure: PressureSettings,
    /// Time-step control.
    pub time_step: TimeStepControl,
    /// Particle regularisation (none, collisions, shifting). Default none.
    pub regularisation: ParticleRegularisation,
    /// Periodic box (the Taylor–Green vortex): neighbours and displacements by the minimum
    /// image, positions wrapped at the end of every step. Default `None`.
    pub periodic: Option<PeriodicBox<D>>,
    /// Stencil of the velocity divergence of the pressure source. Default standard.
    pub divergence: DivergenceScheme,
    /// A fluid particle faster than `runaway_courant * l0 / dt` stops the run. Default 2.
    pub runaway_courant: f64,
    /// With a fixed `dt`: refuse a step whose Courant number `u_max dt / l0` exceeds this
    /// ([`StepError::StabilityLimit`]). Default `None` (not checked).
    pub max_courant: Option<f64>,
    /// Steps that share one unknown numbering and preconditioner set-up of the implicit solves
    /// (viscous and pressure; the `linear::reuse` module): a new set-up at every step whose
    /// number is a multiple of it, and earlier where a solve's unknowns change. Default 1: a
    /// fresh set-up every step. A checkpoint written after such a multiple resumes bitwise.
    pub preconditioner_steps: usize,
}

impl<const D: usize> StepConfig<D> {
    /// A configuration with the MPS-Basic choices: radii 3.1 / 2.1 / 3.1 `l0` (density / gradient /
    /// Laplacian), skin 0.3 `l0`, `beta = 0.97`, no compressibility, negative pressure clamped,
    /// no regularisation, not periodic.
    pub fn new(l0: f64, rho: f64, gravity: SVector<f64, D>, time_step: TimeStepControl) -> Self {
        Self {
            l0,
            rho,
            gravity,
            r_e_density: 3.1 * l0,
            r_e_gradient: 2.1 * l0,
            r_e_laplacian: 3.1 * l0,
            skin: 0.3 * l0,
            surface: SurfaceDetection::default(),
            pressure: PressureSettings::default(),
            time_step,
            regularisation: ParticleRegularisation::None,
            periodic: None,
            divergence: DivergenceScheme::Standard,
            runaway_courant: 2.0,
            max_courant: None,
            preconditioner_steps: 1,
        }
    }

    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), StepError> {
        check_positive("l0", self.l0)?;
        check_positive("rho", self.rho)?;
        check_positive("r_e_density", self.r_e_density)?;
        check_positive("r_e_gradient", self.r_e_gradient)?;
        check_positive("r_e_laplacian", self.r_e_laplacian)?;
        check_positive("runaway_courant", self.runaway_courant)?;
        if self.preconditioner_steps == 0 {
            return Err(StepError::InvalidParameter {
                name: "preconditioner_steps",
                value: "0".into(),
                hint: "at least 1 (a new preconditioner set-up every step)",
            });
        }
        if !(self.skin.is_finite() && self.skin >= 0.0) {
            return Err(StepError::InvalidParameter {
                name: "skin",
                value: format!("{}", self.skin),
                hint: "Verlet skin must be finite and >= 0 (m)",
            });
        }
        if !self.gravity.iter().all(|g| g.is_finite()) {
            return Err(StepError::InvalidParameter {
                name: "gravity",
                value: format!("{:?}", self.gravity.as_slice()),
                hint: "gravity must be finite",
            });
        }
        match self.time_step {
            TimeStepControl::Fixed(dt) => check_positive("dt", dt)?,
            TimeStepControl::Adaptive {
                courant,
                dt_min,
                dt_max,
            } => {
                check_positive("courant", courant)?;
                check_positive("dt_min", dt_min)?;
                check_positive("dt_max", dt_max)?;
                if dt_min > dt_max {
                    return Err(StepError::InvalidParameter {
                        name: "dt_min",
                        value: format!("{dt_min}"),
                        hint: "dt_min must not exceed dt_max",
                    });
                }
            }
        }
        Regularisation::<D>::validate(&self.regularisation)?;
        if let Some(c) = self.max_courant {
            check_positive("max_courant", c)?;
        }
        self.surface.validate()
    }
}

/// The highest speed of the fluid particles of `p` (m/s), in parallel (a maximum does not
/// depend on the order it is taken in; `f64::max` passes over NaN in any order).
fn max_fluid_speed<const D: usize>(p: &Particles<D>) -> f64 {
    p.velocity
        .par_iter()
        .zip(p.kind.par_iter())
        .filter(|(_, k)| **k == ParticleKind::Fluid)
        .map(|(u, _)| u.norm())
        .reduce(|| 0.0, f64::max)
}

impl<const D: usize> StepConfig<D> {
    /// The time step (s) for the state `p` by [`TimeStepControl`]: the fixed step (checked
    /// against `max_courant` when set), or the adaptive `courant l0 / max(u_max, |g| dt_max)`
    /// clamped to `[dt_min, dt_max]`.
    pub(super) fn time_step_for(&self, p: &Particles<D>) -> Result<f64, StepError> {
        let umax = max_fluid_speed(p);
        match self.time_step {
            TimeStepControl::Fixed(dt) => {
                if let Some(cmax) = self.max_courant {
                    let c = umax * dt / self.l0;
                    if c > cmax {
                        return Err(StepError::StabilityLimit {
                            limit: "CFL (u_max dt / l0)",
                            value: c,
                            max: cmax,
                            hint: "reduce dt or use TimeStepControl::Adaptive".to_string(),
                        });
                    }
                }
                Ok(dt)
            }
            TimeStepControl::Adaptive {
                courant,
                dt_min,
                dt_max,
            } => {
                let u = umax.max(self.gravity.norm() * dt_max);
                let dt = if u > 0.0 {
                    courant * self.l0 / u
                } else {
                    dt_max
                };
                Ok(dt.clamp(dt_min, dt_max))
            }
        }
    }
}
