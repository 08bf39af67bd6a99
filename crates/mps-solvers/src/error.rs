//! Typed errors of the time-step layer (viscous prediction, stability limits).
//!
//! Nothing in the step layer panics on user input: every failure is a [`StepError`].

use crate::linear::SolverError;
use mps_kernels::KernelError;

/// Error of one part of a semi-implicit MPS step.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StepError {
    /// A linear solve (or its assembly) failed; the wrapped error carries the solver statistics.
    #[error("linear solve failed: {0}")]
    Solver(#[from] SolverError),
    /// A kernel operation (neighbour list, operator context, Laplacian coefficients) failed.
    #[error("kernel operation failed: {0}")]
    Kernel(#[from] KernelError),
    /// The requested step would break an explicit stability limit: `value > max`.
    #[error(
        "stability limit exceeded: {limit} = {value:.4e} > {max:.4e} (by a factor {:.3e}); {hint}",
        value / max
    )]
    StabilityLimit {
        /// Which limit, e.g. `"explicit viscous number dt max_i(sum_j a_ij / rho_i)"`.
        limit: &'static str,
        /// The value the step would have (dimensionless).
        value: f64,
        /// The largest stable value (dimensionless).
        max: f64,
        /// What to change (usually the largest admissible `dt`).
        hint: String,
    },
    /// A NaN or infinity appeared in a particle quantity.
    #[error("non-finite {quantity} at particle {particle}{}", step.map(|s| format!(" (step {s})")).unwrap_or_default())]
    NonFinite {
        /// Time-step number, where the caller knows it.
        step: Option<u64>,
        /// Particle index.
        particle: usize,
        /// Which quantity (`"predicted velocity u*"`, `"density rho"`, ...).
        quantity: &'static str,
    },
    /// A particle moved faster than the runaway limit; the message says what was found (which
    /// stage gave it the speed, how close its nearest neighbour is, whether it is on the free
    /// surface) and what to try for that finding.
    #[error(
        "step {step}: particle {particle} reached speed {speed:.4e} m/s above the runaway limit \
         {limit:.4e} m/s; {}",
        runaway_diagnosis(*.predicted_speed, *.correction_speed, *.nearest_over_l0, *.free_surface)
    )]
    Runaway {
        /// Index of the step (0-based).
        step: u64,
        /// Particle index.
        particle: usize,
        /// Its speed (m/s).
        speed: f64,
        /// The limit (m/s).
        limit: f64,
        /// Its speed after the viscous prediction, before the pressure correction (m/s).
        predicted_speed: f64,
        /// The speed the pressure correction added, `|dt/rho grad P|` (m/s).
        correction_speed: f64,
        /// Distance to its nearest neighbour at the pressure solve, in `l0` (infinite when it
        /// has none within the effective radius).
        nearest_over_l0: f64,
        /// Whether it was a free-surface (`P = 0`) particle of the pressure solve.
        free_surface: bool,
    },
    /// An incompressible (zero compressibility) fluid with no free-surface particle: the PPE
    /// has no pressure reference, so no pressure could be computed.
    #[error(
        "the pressure Poisson equation has no reference: all {unknowns} fluid and wall particles lie in a closed \
         domain without a free surface and the compressibility is 0; set \
         PressureSettings::compressibility to the fluid's 1/K (1/Pa) or leave a free surface"
    )]
    ClosedDomain {
        /// Number of PPE unknowns (fluid and wall particles) without a path to the surface.
        unknowns: usize,
    },
    /// A configuration parameter out of range.
    #[error("invalid parameter {name} = {value}: {hint}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// The value given, printed.
        value: String,
        /// What a valid value looks like.
        hint: &'static str,
    },
    /// Two arrays that must describe the same particles have different lengths.
    #[error("{what} has {found} entries, expected {expected} (one per particle)")]
    LengthMismatch {
        /// Which array.
        what: &'static str,
        /// Required length.
        expected: usize,
        /// Given length.
        found: usize,
    },
    /// A parameter or per-particle input is out of its admissible range.
    #[error("invalid {what} = {value} (index {index}): {reason}")]
    InvalidInput {
        /// Which input (`"time step dt"`, `"viscosity eta"`, ...).
        what: &'static str,
        /// Particle or entry index (0 for scalars).
        index: usize,
        /// The offending value.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
}

/// Checks `found == expected` for a per-particle array.
pub(crate) fn check_len(
    what: &'static str,
    expected: usize,
    found: usize,
) -> Result<(), StepError> {
    if expected == found {
        Ok(())
    } else {
        Err(StepError::LengthMismatch {
            what,
            expected,
            found,
        })
    }
}

/// Checks that the input `v` is finite and `> 0` (`>= 0` with `allow_zero`), else
/// [`StepError::InvalidInput`] naming `what`.
pub(crate) fn check_input_scalar(
    what: &'static str,
    v: f64,
    allow_zero: bool,
) -> Result<(), StepError> {
    if v.is_finite() && (v > 0.0 || (allow_zero && v == 0.0)) {
        Ok(())
    } else {
        Err(StepError::InvalidInput {
            what,
            index: 0,
            value: v,
            reason: if allow_zero {
                "must be finite and >= 0"
            } else {
                "must be finite and > 0"
            },
        })
    }
}

/// Checks that `value` is finite and `> 0`.
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<(), StepError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(StepError::InvalidParameter {
            name,
            value: format!("{value}"),
            hint: "must be finite and > 0",
        })
    }
}

/// What a runaway particle's figures point at, and what to try (the message of
/// [`StepError::Runaway`]).
fn runaway_diagnosis(
    predicted: f64,
    correction: f64,
    nearest_over_l0: f64,
    surface: bool,
) -> String {
    let nearest = if nearest_over_l0.is_finite() {
        format!("nearest neighbour at {nearest_over_l0:.2} l0")
    } else {
        "no neighbour within the effective radius (it has left the fluid)".to_string()
    };
    let found = format!(
        "found: speed {predicted:.3e} m/s after the viscous prediction, {correction:.3e} m/s added \
         by the pressure correction, {nearest}{}",
        if surface { ", on the free surface" } else { "" }
    );
    let advice = if correction > predicted && nearest_over_l0 < 0.5 {
        "two particles nearly coincide and the pressure gradient between them drives them apart: \
         keep particles apart (a regularisation: collision or shifting) and reduce dt"
    } else if correction > predicted {
        "the pressure correction drove it: reduce dt, lower the PPE source's relaxation gamma, or \
         add compressibility"
    } else {
        "the viscous prediction (body force, wall velocity, viscosity) already gave it the speed: \
         check the prescribed wall velocities and body force, and reduce dt"
    };
    format!("{found}; {advice}")
}
