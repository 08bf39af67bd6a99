//! Flow stress laws `sigma(epsdot, T)`.
//!
//! The workpiece is treated as a rigid-viscoplastic fluid whose equivalent
//! (von Mises) flow stress depends on the equivalent strain rate
//! `epsdot = sqrt(2/3 eps_ij eps_ij)` (1/s) and the absolute temperature `T` (K).
//! The FSW literature almost universally uses the Sellars–Tegart
//! (hyperbolic-sine, Zener–Hollomon) law, implemented here as
//! [`SellarsTegart`].

use crate::error::{finite, positive, MaterialError};

/// Universal gas constant `R = 8.314 J/(mol K)`, the value used by the source
/// paper (Miyake et al.) and by the Sellars–Tegart fits of Sheppard & Jackson.
pub const GAS_CONSTANT: f64 = 8.314;

/// Pascals per megapascal; Sellars–Tegart constants are published with
/// `alpha` in MPa^-1, so `alpha [1/Pa] = alpha [1/MPa] / PA_PER_MPA`.
pub const PA_PER_MPA: f64 = 1.0e6;

/// Above this value of `ln x` the hyperbolic arcsine is evaluated by its
/// asymptotic form `asinh x = ln 2 + ln x + 1/(4 x^2) + O(x^-4)`; at
/// `ln x = 20` the neglected `O(x^-4)` term is below `1e-34` relative.
const ASINH_LOG_SWITCH: f64 = 20.0;

/// A flow stress law: the equivalent flow stress of a material as a function of
/// equivalent strain rate and temperature.
///
/// Implementations must be pure functions of their inputs. The return value is
/// the equivalent (von Mises) flow stress in **Pa**; `epsdot` is the equivalent
/// strain rate in **1/s** and `t` the absolute temperature in **K**.
pub trait FlowStress {
    /// Equivalent flow stress `sigma(epsdot, T)` in Pa, for equivalent strain
    /// rate `epsdot` (1/s) and temperature `t` (K).
    fn sigma(&self, epsdot: f64, t: f64) -> f64;
}

forward_to_pointee!(FlowStress {
    /// Forwards to `P::sigma`; flow stress in Pa.
    fn sigma(&self, epsdot: f64, t: f64) -> f64;
});

/// Sellars–Tegart (hyperbolic-sine) flow stress with Zener–Hollomon
/// temperature compensation.
///
/// ```text
/// Z     = epsdot exp(Q / (R T))                  (1/s)
/// sigma = (1/alpha) asinh( (Z/A)^(1/n) )         (Pa)
/// ```
///
/// | symbol | meaning | unit |
/// |---|---|---|
/// | `alpha` | stress multiplier | 1/Pa (stored); papers give MPa^-1 |
/// | `A` | pre-exponential (structure) factor | 1/s |
/// | `n` | stress exponent | - |
/// | `Q` | apparent activation energy of deformation | J/mol |
/// | `R` | gas constant, [`GAS_CONSTANT`] | J/(mol K) |
///
/// # Evaluation in logarithms
///
/// At room temperature `Q/(R T)` is about 65 for A1100, so `exp(Q/(RT))`
/// (about 1e28) and `Z/A` are large but, more importantly, for colder or
/// higher-`Q` materials they overflow `f64`. Nothing is exponentiated before
/// it is divided by `n`:
///
/// ```text
/// ln(Z/A) = ln epsdot + Q/(R T) - ln A
/// ln x    = ln(Z/A) / n
/// asinh x = ln 2 + ln x + exp(-2 ln x)/4      if ln x > 20
///         = ln(1 + x + x^2/(1 + sqrt(1 + x^2)))   otherwise (accurate for small x)
/// ```
///
/// so `sigma` is finite for every `epsdot > 0` and `T > 0` that keep
/// `ln(Z/A)` finite.
///
/// # Domain
///
/// * `epsdot` enters through `|epsdot|` (the equivalent strain rate is a
///   non-negative invariant; the sign carries no meaning). `epsdot = 0` gives
///   `sigma = 0`, the limit of the law; `|epsdot| = inf` gives `inf`.
/// * `t` must be `> 0` K. For `t <= 0` or NaN, and for NaN `epsdot`, the law is
///   undefined and `sigma` returns NaN. Use
///   [`PlasticViscosity`](crate::viscosity::PlasticViscosity) for a
///   regularised, always-finite viscosity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SellarsTegart {
    /// Stress multiplier, 1/Pa.
    alpha: f64,
    /// Natural logarithm of the pre-exponential factor `A` (A in 1/s).
    ln_a: f64,
    /// Stress exponent, dimensionless.
    n: f64,
    /// Activation energy, J/mol.
    q: f64,
}

impl SellarsTegart {
    /// Builds the law from SI constants: `alpha` in 1/Pa, `a` (= `A`) in 1/s,
    /// `n` dimensionless, `q` (= `Q`) in J/mol.
    ///
    /// # Errors
    /// [`MaterialError::NotFinite`] or [`MaterialError::NotPositive`] if any
    /// argument is NaN, infinite, zero or negative.
    pub fn new(alpha: f64, a: f64, n: f64, q: f64) -> Result<Self, MaterialError> {
        let a = positive("A (pre-exponential factor, 1/s)", a)?;
        Self::with_ln_a(alpha, a.ln(), n, q)
    }

    /// Builds the law from `alpha` in 1/Pa, `ln_a = ln(A / (1/s))`, `n` and
    /// `q` in J/mol. Use this when `A` is published as an exponent, e.g.
    /// `A = exp(24.67)` for A1100; `ln_a` may have either sign.
    ///
    /// # Errors
    /// [`MaterialError::NotFinite`] if any argument is NaN or infinite;
    /// [`MaterialError::NotPositive`] if `alpha`, `n` or `q` is `<= 0`.
    pub fn with_ln_a(alpha: f64, ln_a: f64, n: f64, q: f64) -> Result<Self, MaterialError> {
        Ok(Self {
            alpha: positive("alpha (stress multiplier, 1/Pa)", alpha)?,
            ln_a: finite("ln A (log of pre-exponential factor, A in 1/s)", ln_a)?,
            n: positive("n (stress exponent, dimensionless)", n)?,
            q: positive("Q (activation energy, J/mol)", q)?,
        })
    }

    /// Builds the law from constants in the units papers print them in:
    /// `alpha_per_mpa` in MPa^-1, `ln_a = ln(A / (1/s))`, `n`, and `q` in J/mol.
    /// The stored multiplier is `alpha = alpha_per_mpa / 1e6` 1/Pa, so
    /// [`sigma`](FlowStress::sigma) still returns Pa.
    ///
    /// # Errors
    /// As [`with_ln_a`](Self::with_ln_a), with `alpha_per_mpa` checked
    /// for being finite and `> 0`.
    pub fn from_mpa(alpha_per_mpa: f64, ln_a: f64, n: f64, q: f64) -> Result<Self, MaterialError> {
        let alpha_per_mpa = positive("alpha (stress multiplier, 1/MPa)", alpha_per_mpa)?;
        Self::with_ln_a(alpha_per_mpa / PA_PER_MPA, ln_a, n, q)
    }

    /// Unchecked constructor for compile-time-known constants (presets); the
    /// caller guarantees the invariants that `with_ln_a` checks.
    pub(crate) fn from_mpa_unchecked(alpha_per_mpa: f64, ln_a: f64, n: f64, q: f64) -> Self {
        Self {
            alpha: alpha_per_mpa / PA_PER_MPA,
            ln_a,
            n,
            q,
        }
    }

    /// Stress multiplier `alpha` in 1/Pa.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// Stress multiplier `alpha` in MPa^-1 (the unit papers use).
    pub fn alpha_per_mpa(&self) -> f64 {
        self.alpha * PA_PER_MPA
    }

    /// Pre-exponential factor `A` in 1/s, `exp(ln A)`.
    pub fn a(&self) -> f64 {
        self.ln_a.exp()
    }

    /// Natural logarithm of the pre-exponential factor, `ln(A / (1/s))`.
    pub fn ln_a(&self) -> f64 {
        self.ln_a
    }

    /// Stress exponent `n`, dimensionless.
    pub fn n(&self) -> f64 {
        self.n
    }

    /// Activation energy `Q` in J/mol.
    pub fn q(&self) -> f64 {
        self.q
    }

    /// Natural logarithm of the Zener–Hollomon parameter,
    /// `ln(Z / (1/s)) = ln|epsdot| + Q/(R T)`, for `epsdot` in 1/s and `t` in K.
    ///
    /// Returns `-inf` for `epsdot = 0` and NaN for `t <= 0` or NaN input.
    pub fn zener_hollomon_ln(&self, epsdot: f64, t: f64) -> f64 {
        if t.is_nan() || t <= 0.0 {
            return f64::NAN;
        }
        epsdot.abs().ln() + self.q / (GAS_CONSTANT * t)
    }

    /// `ln(Z/A) = ln|epsdot| + Q/(R T) - ln A` (dimensionless).
    pub fn ln_z_over_a(&self, epsdot: f64, t: f64) -> f64 {
        self.zener_hollomon_ln(epsdot, t) - self.ln_a
    }

    /// Inverse of the law: the equivalent strain rate (1/s) at which the
    /// material flows at stress `sigma` (Pa) and temperature `t` (K),
    ///
    /// ```text
    /// epsdot = A sinh(alpha sigma)^n exp(-Q/(R T))
    /// ```
    ///
    /// evaluated as `exp(ln A + n ln sinh(alpha sigma) - Q/(R T))`, with
    /// `ln sinh y = y - ln 2 + ln(1 - exp(-2y))` for large `y`. The sign of
    /// `sigma` is ignored; `sigma = 0` gives 0. NaN for `t <= 0` or NaN input.
    pub fn strain_rate(&self, sigma: f64, t: f64) -> f64 {
        if t.is_nan() || t <= 0.0 || sigma.is_nan() {
            return f64::NAN;
        }
        let y = self.alpha * sigma.abs();
        let ln_sinh = if y > ASINH_LOG_SWITCH {
            y - core::f64::consts::LN_2 + (-(-2.0 * y).exp()).ln_1p()
        } else {
            y.sinh().ln()
        };
        (self.ln_a + self.n * ln_sinh - self.q / (GAS_CONSTANT * t)).exp()
    }
}

impl FlowStress for SellarsTegart {
    /// `sigma = (1/alpha) asinh((Z/A)^(1/n))` in Pa, evaluated in logarithms
    /// (see the type-level documentation for the domain).
    fn sigma(&self, epsdot: f64, t: f64) -> f64 {
        let ln_x = self.ln_z_over_a(epsdot, t) / self.n;
        asinh_from_ln(ln_x) / self.alpha
    }
}

/// `asinh(x)` given `ln x`, without forming `x` when it would be huge.
///
/// ```text
/// asinh x = ln 2 + ln x + exp(-2 ln x)/4          for ln x > 20
///         = ln_1p(x + x^2 / (1 + sqrt(1 + x^2)))  otherwise
/// ```
///
/// The second form is the cancellation-free rewrite of `ln(x + sqrt(x^2+1))`
/// and is accurate to a few ulp from `x = 0` (where it returns exactly 0 for
/// `ln x = -inf`) up to the switch at `x = e^20 ~ 4.9e8`.
pub(crate) fn asinh_from_ln(ln_x: f64) -> f64 {
    if ln_x > ASINH_LOG_SWITCH {
        core::f64::consts::LN_2 + ln_x + 0.25 * (-2.0 * ln_x).exp()
    } else {
        let x = ln_x.exp();
        (x + x * x / (1.0 + (1.0 + x * x).sqrt())).ln_1p()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn asinh_matches_reference_across_switch() {
        for &x in &[
            0.0, 1e-300, 1e-20, 1e-8, 1e-3, 0.5, 1.0, 2.0, 10.0, 1e3, 1e6, 4.8e8, 4.9e8, 1e9, 1e15,
            1e100, 1e300,
        ] {
            let ln_x = f64::ln(x);
            let got = asinh_from_ln(ln_x);
            // Reference: ln(2x) + 1/(4x^2) for large x; for small x, std asinh
            // of exp(ln x) (the ln/exp round trip itself is off by up to
            // |ln x| ulp, which is not the function's error).
            let want = if x > 1e7 {
                (2.0 * x).ln() + 0.25 / (x * x)
            } else {
                f64::asinh(ln_x.exp())
            };
            let tol = 4.0 * f64::EPSILON * want.abs().max(f64::MIN_POSITIVE);
            assert!((got - want).abs() <= tol, "x = {x}: {got} vs {want}");
        }
    }

    #[test]
    fn asinh_continuous_at_switch() {
        let below = asinh_from_ln(ASINH_LOG_SWITCH);
        let above = asinh_from_ln(ASINH_LOG_SWITCH + 1e-12);
        assert!((above - below).abs() < 1e-11, "{below} {above}");
    }

    #[test]
    fn asinh_from_huge_log_does_not_overflow() {
        let v = asinh_from_ln(1e300);
        assert!(v.is_finite() && v > 1e299);
        assert_eq!(asinh_from_ln(f64::NEG_INFINITY), 0.0);
        assert_eq!(asinh_from_ln(f64::INFINITY), f64::INFINITY);
        assert!(asinh_from_ln(f64::NAN).is_nan());
    }
}
