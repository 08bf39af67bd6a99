//! Time-step limits: the advective CFL limit and the explicit viscous (diffusion) limit, for
//! callers that choose their own step. [`SemiImplicitStep`](crate::SemiImplicitStep) chooses
//! its step from its [`TimeStepControl`](crate::TimeStepControl) with its own Courant formula,
//! and [`ExplicitViscosity`](crate::ExplicitViscosity) checks the diffusion limit every step.
//!
//! # CFL (advection) limit
//! `dt <= C l0 / u_max` with the Courant number `C` ([`DEFAULT_COURANT`] = 0.2), `l0` the
//! particle spacing (m) and `u_max` the largest particle speed (m/s).
//!
//! # Explicit viscous limit
//! The explicit viscous update of a free particle is
//! `u*_i = u_i + (dt / rho_i) sum_j a_ij (u_j - u_i)` with the symmetric MPS coefficients
//! `a_ij = (2d / (lambda n0)) eta_ij w_ij` (Pa s / m^2, `eta_ij` the harmonic mean). Its
//! amplification matrix is `I - dt M` with `M = R^{-1} L`, `R = diag(rho)`, `L` the (symmetric,
//! positive semi-definite) weighted graph Laplacian; `M` is similar to `R^{-1/2} L R^{-1/2}`, so
//! its eigenvalues are real and non-negative, and explicit Euler is stable iff
//! `dt lambda_max(M) <= 2`. Gershgorin's theorem on the rows of `M` (diagonal `sum_j a_ij/rho_i`,
//! off-diagonal magnitudes summing to at most the same) gives
//! `lambda_max(M) <= 2 max_i sum_j a_ij / rho_i`, hence the sufficient condition
//!
//! ```text
//! dt * max_i ( sum_j a_ij / rho_i ) <= 1
//! ```
//!
//! which is also the condition under which the update is a convex combination of old velocities
//! (no new extrema). Particles with prescribed velocity only shrink the free block's spectrum, so
//! the bound holds with them. On the ideal lattice with uniform `nu = eta / rho`,
//! `sum_j a_ij / rho_i = 2 d nu / lambda`, i.e. `nu dt / l0^2 <= lambda / (2 d l0^2)`
//! (2-D, `r_e = 2.1 l0`, inverse-distance weight: `lambda = 1.388 l0^2`, limit `0.347`; the
//! true lattice limit, from the checkerboard mode, is about 1.49 times larger, so the bound is
//! conservative by at most that factor).

use crate::error::{check_input_scalar, check_len, StepError};
use mps_kernels::{LaplacianScheme, OperatorContext, VariableCoefficientLaplacian, WeightFunction};
use nalgebra::SVector;
use rayon::prelude::*;

/// Default Courant number `C` of the CFL limit `dt <= C l0 / u_max`.
pub const DEFAULT_COURANT: f64 = 0.2;

/// Name of the explicit viscous limit in [`StepError::StabilityLimit`].
pub const VISCOUS_LIMIT_NAME: &str =
    "explicit viscous number dt*max_i(sum_j a_ij/rho_i) (Gershgorin bound of the MPS viscous operator; on the ideal lattice = 2d nu dt/lambda)";

/// Name of the CFL limit in [`StepError::StabilityLimit`].
pub const CFL_LIMIT_NAME: &str = "Courant number u_max dt / l0";

/// Largest particle speed `max_i |u_i|` (m/s); a non-finite velocity is
/// [`StepError::NonFinite`] naming the particle.
pub fn max_speed<const D: usize>(u: &[SVector<f64, D>]) -> Result<f64, StepError> {
    let mut m = 0.0_f64;
    for (i, v) in u.iter().enumerate() {
        let s = v.norm();
        if !s.is_finite() {
            return Err(StepError::NonFinite {
                step: None,
                particle: i,
                quantity: "velocity",
            });
        }
        m = m.max(s);
    }
    Ok(m)
}

/// Largest `dt` (s) allowed by the CFL limit `dt <= courant * l0 / u_max`; infinite when
/// `u_max == 0`. `l0` in m, `u_max` in m/s.
pub fn cfl_max_dt(l0: f64, u_max: f64, courant: f64) -> Result<f64, StepError> {
    check_input_scalar("particle spacing l0", l0, false)?;
    check_input_scalar("Courant number", courant, false)?;
    check_input_scalar("maximum speed u_max", u_max, true)?;
    Ok(if u_max == 0.0 {
        f64::INFINITY
    } else {
        courant * l0 / u_max
    })
}

/// Checks the CFL limit `u_max dt / l0 <= courant`; a violation is
/// [`StepError::StabilityLimit`] with the Courant number and the largest admissible `dt`.
pub fn check_cfl(dt: f64, l0: f64, u_max: f64, courant: f64) -> Result<(), StepError> {
    check_input_scalar("time step dt", dt, false)?;
    let dt_max = cfl_max_dt(l0, u_max, courant)?;
    if dt <= dt_max {
        return Ok(());
    }
    Err(StepError::StabilityLimit {
        limit: CFL_LIMIT_NAME,
        value: u_max * dt / l0,
        max: courant,
        hint: format!("reduce dt to at most {dt_max:.4e} s"),
    })
}

/// Viscous rate `max_i sum_j a_ij / rho_i` (1/s) over the particles with `active(i)`, with
/// `a_ij = (2d/(lambda n0)) eta_ij w_ij` the variable-coefficient MPS Laplacian coefficients of the
/// dynamic viscosity `eta` (Pa s, per particle, harmonic mean) and `rho` in kg/m^3. The explicit
/// viscous step is stable (and monotone) when `dt * rate <= 1` (module docs).
pub fn viscous_rate<const D: usize, W: WeightFunction>(
    ctx: &OperatorContext<'_, D, W>,
    eta: &[f64],
    rho: &[f64],
    active: impl Fn(usize) -> bool + Sync,
) -> Result<f64, StepError> {
    let n = ctx.len();
    check_len("viscosity eta", n, eta.len())?;
    check_len("density rho", n, rho.len())?;
    let scheme = VariableCoefficientLaplacian { coefficient: eta };
    let rate = (0..n)
        .into_par_iter()
        .filter(|&i| active(i))
        .map_init(Vec::new, |a, i| {
            scheme.row_coefficients(ctx, i, a);
            a.iter().sum::<f64>() / rho[i]
        })
        .reduce(|| 0.0, f64::max);
    Ok(rate)
}

/// Viscous rate `2 d nu / lambda` (1/s) of the ideal lattice with uniform kinematic viscosity
/// `nu` (m^2/s) and Laplacian constant `lambda` (m^2): the value [`viscous_rate`] gives for a
/// full-support particle.
pub fn lattice_viscous_rate(d: usize, nu: f64, lambda: f64) -> f64 {
    2.0 * d as f64 * nu / lambda
}

/// Largest explicit viscous `dt` (s) for a viscous rate (1/s): `safety / rate` (infinite for a
/// zero rate). `safety <= 1` keeps the Gershgorin bound.
pub fn explicit_viscous_max_dt(rate: f64, safety: f64) -> f64 {
    if rate > 0.0 {
        safety / rate
    } else {
        f64::INFINITY
    }
}

/// Checks the explicit viscous limit `dt * rate <= max_number` (`max_number = 1` is the
/// Gershgorin bound); a violation is [`StepError::StabilityLimit`] naming the limit, the value and
/// the largest admissible `dt`.
pub fn check_explicit_viscous(dt: f64, rate: f64, max_number: f64) -> Result<(), StepError> {
    check_input_scalar("time step dt", dt, false)?;
    check_input_scalar("maximum explicit viscous number", max_number, false)?;
    let value = dt * rate;
    if value <= max_number {
        return Ok(());
    }
    Err(StepError::StabilityLimit {
        limit: VISCOUS_LIMIT_NAME,
        value,
        max: max_number,
        hint: format!(
            "reduce dt to at most {:.4e} s or use ImplicitViscosity",
            max_number / rate
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cfl_and_viscous_limits() {
        assert_eq!(cfl_max_dt(1e-3, 0.0, 0.2), Ok(f64::INFINITY));
        assert!((cfl_max_dt(1e-3, 1.0, 0.2).unwrap_or(0.0) - 2e-4).abs() < 1e-18);
        assert!(check_cfl(1e-4, 1e-3, 1.0, 0.2).is_ok());
        assert!(matches!(
            check_cfl(1e-3, 1e-3, 1.0, 0.2),
            Err(StepError::StabilityLimit { .. })
        ));
        assert!(check_explicit_viscous(0.5, 1.0, 1.0).is_ok());
        assert!(matches!(
            check_explicit_viscous(2.0, 1.0, 1.0),
            Err(StepError::StabilityLimit { value, max, .. }) if value == 2.0 && max == 1.0
        ));
    }
}
