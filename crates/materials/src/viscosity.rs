//! Viscosity models `eta(epsdot, T)` for the rigid-viscoplastic (flow
//! formulation) treatment of the workpiece.
//!
//! A rigid-viscoplastic solid flowing at equivalent stress `sigma` and
//! equivalent strain rate `epsdot = sqrt(2/3 eps_ij eps_ij)` behaves as a
//! non-Newtonian fluid with
//!
//! ```text
//! eta = sigma / (3 epsdot)        (Pa s)
//! ```
//!
//! (deviatoric stress `s_ij = 2 eta eps_ij`, so `sqrt(3/2 s_ij s_ij) = 3 eta epsdot`).
//! `eta` diverges as `epsdot -> 0` and the flow stress law loses meaning above
//! the solidus, so [`PlasticViscosity`] regularises it with a strain-rate
//! floor, a temperature cap and viscosity bounds, all collected in
//! [`Regularization`].

use crate::error::{positive, MaterialError};
use crate::flow_stress::FlowStress;

/// A viscosity law: dynamic viscosity as a function of equivalent strain rate
/// and temperature.
///
/// Implementations return the dynamic (shear) viscosity `eta` in **Pa s** for
/// an equivalent strain rate `epsdot` in **1/s** and temperature `t` in **K**.
/// The kinematic viscosity is `nu = eta / rho` (m^2/s).
pub trait ViscosityModel {
    /// Dynamic viscosity `eta(epsdot, T)` in Pa s, for equivalent strain rate
    /// `epsdot` (1/s) and temperature `t` (K).
    fn eta(&self, epsdot: f64, t: f64) -> f64;
}

forward_to_pointee!(ViscosityModel {
    /// Forwards to `P::eta`; viscosity in Pa s.
    fn eta(&self, epsdot: f64, t: f64) -> f64;
});

/// Newtonian fluid: `eta(epsdot, T) = eta` (Pa s) for every input.
///
/// The trivial model, for verification cases (Poiseuille, Couette) and for
/// runs that isolate the numerics from the constitutive law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstantViscosity {
    eta: f64,
}

impl ConstantViscosity {
    /// A constant dynamic viscosity `eta` in Pa s.
    ///
    /// # Errors
    /// [`MaterialError::NotFinite`] / [`MaterialError::NotPositive`] unless
    /// `eta` is finite and `> 0`.
    pub fn new(eta: f64) -> Result<Self, MaterialError> {
        Ok(Self {
            eta: positive("eta (dynamic viscosity, Pa s)", eta)?,
        })
    }

    /// The viscosity value, Pa s.
    pub fn value(&self) -> f64 {
        self.eta
    }
}

impl ViscosityModel for ConstantViscosity {
    /// Returns the constant `eta` (Pa s), whatever `epsdot` and `t` are.
    fn eta(&self, _epsdot: f64, _t: f64) -> f64 {
        self.eta
    }
}

/// Default strain-rate floor, `1e-2` 1/s. See [`Regularization::strain_rate_floor`].
pub const DEFAULT_STRAIN_RATE_FLOOR: f64 = 1.0e-2;

/// Default lower viscosity bound, `1e-3` Pa s (about the viscosity of liquid
/// aluminium at its melting point, 1.1–1.3 mPa s). See [`Regularization::eta_min`].
pub const DEFAULT_ETA_MIN: f64 = 1.0e-3;

/// Default upper viscosity bound (cap), `1e8` Pa s. See [`Regularization::eta_max`].
pub const DEFAULT_ETA_MAX: f64 = 1.0e8;

/// Default temperature cap as a fraction of the solidus, `0.97`.
/// See [`Regularization::t_cap`].
pub const DEFAULT_SOLIDUS_FRACTION: f64 = 0.97;

/// Solidus of A1100 used for [`Regularization::default`], 916 K (643 °C).
pub const A1100_SOLIDUS: f64 = 916.0;

/// Regularisation parameters of [`PlasticViscosity`].
///
/// Every field is a named, documented parameter; none of them is a hidden
/// constant. Fields are public so that a single value can be changed with
/// struct-update syntax; they are checked by [`validate`](Self::validate)
/// when a [`PlasticViscosity`] is built.
///
/// ```
/// use materials::viscosity::Regularization;
/// let r = Regularization { eta_max: 1.0e7, ..Regularization::default() };
/// assert!(r.validate().is_ok());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Regularization {
    /// Strain-rate floor `epsdot_min` (1/s): the law is evaluated at
    /// `max(|epsdot|, epsdot_min)`.
    ///
    /// Default [`DEFAULT_STRAIN_RATE_FLOOR`] = `1e-2` 1/s. In FSW the stir zone
    /// deforms at 1–1e3 1/s, so `1e-2` 1/s lies two or more decades below any
    /// rate that carries physics; below it, a particle-method strain rate is
    /// dominated by discretisation noise. At the floor A1100 already has
    /// `eta >= 1.8e8` Pa s even at the temperature cap, i.e. above
    /// [`eta_max`](Self::eta_max), so with the default bounds the floor only
    /// guarantees that `sigma/(3 epsdot)` is never `0/0`; the cap does the
    /// physical regularisation.
    pub strain_rate_floor: f64,

    /// Lower viscosity bound `eta_min` (Pa s).
    ///
    /// Default [`DEFAULT_ETA_MIN`] = `1e-3` Pa s: a solid cannot be less viscous
    /// than its own melt (liquid Al: about 1.2e-3 Pa s). Sellars–Tegart
    /// viscosity only approaches it at absurd strain rates (A1100 at 888 K:
    /// 19 Pa s at 1e6 1/s), so this bound only guards against non-physical
    /// input (`epsdot -> inf`) and keeps `eta > 0` strictly.
    pub eta_min: f64,

    /// Upper viscosity bound (cap) `eta_max` (Pa s).
    ///
    /// Default [`DEFAULT_ETA_MAX`] = `1e8` Pa s. Hot, deforming A1100 has
    /// `eta = 1e4..2e7` Pa s (e.g. 8.8e5 Pa s at 773 K, 10 1/s), all below the
    /// cap. Cold or nearly undeformed material is clamped; at the paper's
    /// `dt = 1e-4` s and `l0 = 0.5` mm the viscous diffusion number of capped
    /// material is `eta dt / (rho l0^2) = 1e8 * 1e-4 / (2710 * 2.5e-7) ~ 1.5e4`,
    /// so it already moves as a rigid body within one step; a larger cap
    /// changes no physics but widens the spread of the implicit viscous matrix
    /// (cap / stir-zone ratio 1e2..1e4 here), which slows iterative solvers.
    pub eta_max: f64,

    /// Temperature cap `T_cap` (K): the law is evaluated at `min(T, T_cap)`.
    ///
    /// Default `0.97 * T_solidus` ([`DEFAULT_SOLIDUS_FRACTION`]); for A1100
    /// (solidus about 916 K) `T_cap = 888.5` K. Sellars–Tegart fits come from
    /// hot-working tests below about 0.9–0.95 of the solidus; above it the
    /// metal melts incipiently and the law has no meaning, while FSW peak
    /// temperatures saturate just below the solidus because the flow stress
    /// collapses. Freezing `eta` at its value just below the solidus keeps the
    /// viscosity of overheated particles at the softest solid-state value
    /// instead of extrapolating the fit.
    pub t_cap: f64,
}

impl Regularization {
    /// Default floor and bounds with the temperature cap at
    /// `0.97 * t_solidus` (K).
    ///
    /// # Errors
    /// [`MaterialError::NotFinite`] / [`MaterialError::NotPositive`] unless
    /// `t_solidus` is finite and `> 0`.
    pub fn near_solidus(t_solidus: f64) -> Result<Self, MaterialError> {
        let t_solidus = positive("T_solidus (solidus temperature, K)", t_solidus)?;
        Ok(Self {
            t_cap: DEFAULT_SOLIDUS_FRACTION * t_solidus,
            ..Self::default()
        })
    }

    /// Checks that the floor, the bounds and the cap are finite and `> 0`
    /// and that `eta_min < eta_max`.
    ///
    /// # Errors
    /// [`MaterialError::NotFinite`], [`MaterialError::NotPositive`] or
    /// [`MaterialError::WrongOrder`] naming the offending field.
    pub fn validate(&self) -> Result<(), MaterialError> {
        positive("strain_rate_floor (1/s)", self.strain_rate_floor)?;
        positive("eta_min (Pa s)", self.eta_min)?;
        positive("eta_max (Pa s)", self.eta_max)?;
        positive("t_cap (temperature cap, K)", self.t_cap)?;
        if self.eta_min >= self.eta_max {
            return Err(MaterialError::WrongOrder {
                lower_name: "eta_min (Pa s)",
                lower: self.eta_min,
                upper_name: "eta_max (Pa s)",
                upper: self.eta_max,
            });
        }
        Ok(())
    }
}

impl Default for Regularization {
    /// Floor `1e-2` 1/s, `eta_min = 1e-3` Pa s, `eta_max = 1e8` Pa s and
    /// `T_cap = 0.97 * 916 K = 888.52 K` (A1100 solidus).
    fn default() -> Self {
        Self {
            strain_rate_floor: DEFAULT_STRAIN_RATE_FLOOR,
            eta_min: DEFAULT_ETA_MIN,
            eta_max: DEFAULT_ETA_MAX,
            t_cap: DEFAULT_SOLIDUS_FRACTION * A1100_SOLIDUS,
        }
    }
}

/// Plastic (flow-formulation) viscosity from a flow stress law, regularised:
///
/// ```text
/// e     = max(|epsdot|, epsdot_min)
/// T'    = min(T, T_cap)
/// eta   = clamp( sigma(e, T') / (3 e),  eta_min, eta_max )      (Pa s)
/// ```
///
/// with `epsdot_min`, `T_cap`, `eta_min`, `eta_max` from [`Regularization`].
///
/// # Every input gives a finite, positive viscosity
///
/// | input | result |
/// |---|---|
/// | `epsdot = 0`, tiny, or negative | evaluated at `max(|epsdot|, floor)` |
/// | `|epsdot| = inf` | `eta_min` (the limit of `sigma/(3 epsdot)` for any law growing slower than linearly in `epsdot`) |
/// | `T >= T_cap`, including `+inf` | evaluated at `T_cap` |
/// | `0 < T` small (cold) | the law's large value, clamped to `eta_max` |
/// | `T <= 0` (non-physical), including `-inf` | `eta_max`, the cold limit |
/// | NaN in `epsdot` or `T` | `eta_max`: a NaN signals a broken state upstream; the stiffest admissible value keeps the viscous system well posed and the particle rigid |
/// | the law returns NaN | `eta_max`, as above |
#[derive(Debug, Clone, PartialEq)]
pub struct PlasticViscosity<F: FlowStress> {
    flow: F,
    reg: Regularization,
}

impl<F: FlowStress> PlasticViscosity<F> {
    /// Wraps the flow stress law `flow` (sigma in Pa) with regularisation `reg`.
    ///
    /// # Errors
    /// Whatever [`Regularization::validate`] reports.
    pub fn new(flow: F, reg: Regularization) -> Result<Self, MaterialError> {
        reg.validate()?;
        Ok(Self { flow, reg })
    }

    /// Wraps `flow` with [`Regularization::default`] (A1100 temperature cap).
    pub fn with_defaults(flow: F) -> Self {
        Self {
            flow,
            reg: Regularization::default(),
        }
    }

    /// The underlying flow stress law.
    pub fn flow_stress(&self) -> &F {
        &self.flow
    }

    /// The regularisation parameters.
    pub fn regularization(&self) -> &Regularization {
        &self.reg
    }

    /// Effective equivalent stress consistent with the regularised viscosity,
    /// `sigma_eff = 3 eta(epsdot, T) |epsdot|` (Pa).
    ///
    /// This, not the raw law, is the stress the viscous solve actually applies;
    /// the dissipation it implies, `sigma_eff |epsdot| = 3 eta epsdot^2`
    /// (W/m^3), is what [`HeatGeneration::rate_from_viscosity`] uses. It is 0
    /// for `epsdot = 0`, finite whenever `3 eta_max |epsdot|` is representable
    /// (`|epsdot| < 6e299` 1/s with the default cap), and NaN for NaN `epsdot`.
    ///
    /// [`HeatGeneration::rate_from_viscosity`]: crate::heat::HeatGeneration::rate_from_viscosity
    pub fn effective_stress(&self, epsdot: f64, t: f64) -> f64 {
        3.0 * self.eta(epsdot, t) * epsdot.abs()
    }
}

impl<F: FlowStress> ViscosityModel for PlasticViscosity<F> {
    /// `clamp(sigma(max(|epsdot|, floor), min(T, T_cap)) / (3 max(|epsdot|, floor)), eta_min, eta_max)`
    /// in Pa s; see the type-level table for non-physical inputs.
    fn eta(&self, epsdot: f64, t: f64) -> f64 {
        let reg = &self.reg;
        if epsdot.is_nan() || t.is_nan() || t <= 0.0 {
            return reg.eta_max;
        }
        let e = epsdot.abs();
        if e.is_infinite() {
            return reg.eta_min;
        }
        let e = e.max(reg.strain_rate_floor);
        let t = t.min(reg.t_cap);
        let eta = self.flow.sigma(e, t) / (3.0 * e);
        if eta.is_nan() {
            reg.eta_max
        } else {
            eta.clamp(reg.eta_min, reg.eta_max)
        }
    }
}
