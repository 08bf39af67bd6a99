//! The sources `b_i` of the pressure Poisson equation (Pa/m^2): the number-density deviation
//! (Koshizuka & Oka 1996), the velocity divergence, and their mix (Tanaka & Masunaga 2010),
//! behind the [`PressureSource`] trait the step calls.

use crate::error::StepError;

/// Data a [`PressureSource`] may use, per particle, at the predicted positions `r*`.
#[derive(Debug, Clone, Copy)]
pub struct SourceInput<'a> {
    /// Number density `n*_i` at `r*` (dimensionless).
    pub n_star: &'a [f64],
    /// Reference number density `n0` of the number-density radius.
    pub n0: f64,
    /// Velocity divergence `<div u*>_i` (1/s), present when the source asked for it.
    pub div_u: Option<&'a [f64]>,
    /// Fluid density `rho` (kg/m^3).
    pub rho: f64,
    /// Time step `dt` (s).
    pub dt: f64,
}

/// The right-hand side `b_i` (Pa/m^2) of `<lap P>_i - alpha_c (rho/dt^2) P_i = b_i`.
///
/// Implement it to use another source; [`needs_divergence`](Self::needs_divergence) tells the
/// step whether to compute `<div u*>` (so a density-only source does not pay for it).
pub trait PressureSource: Sync {
    /// Whether [`SourceInput::div_u`] is needed.
    fn needs_divergence(&self) -> bool {
        false
    }
    /// Source `b_i` (Pa/m^2) of particle `i`.
    fn source(&self, i: usize, input: &SourceInput<'_>) -> f64;
    /// Short name for reports.
    fn name(&self) -> &'static str;
    /// Checks the parameters (default: nothing to check).
    fn validate(&self) -> Result<(), StepError> {
        Ok(())
    }
    /// Whether the step splits its projection: the pressure of [`source`](Self::source)
    /// corrects the positions, that of [`velocity_source`](Self::velocity_source) (a second
    /// solve with the same matrix and preconditioner) the velocities. Default `false`: one
    /// pressure corrects both.
    fn splits_projection(&self) -> bool {
        false
    }
    /// Source `b_i` (Pa/m^2) of the velocity's pressure when the projection is split
    /// ([`splits_projection`](Self::splits_projection)). Default: [`source`](Self::source).
    fn velocity_source(&self, i: usize, input: &SourceInput<'_>) -> f64 {
        self.source(i, input)
    }
    /// Relative tolerance of a split projection's second solve, for the density part
    /// `source - velocity_source` of the positions' pressure. Default `None`: the solver's own.
    fn density_tolerance(&self) -> Option<f64> {
        None
    }
}

/// A source chosen at run time: `Box<dyn PressureSource + Send>` is itself a source, so a
/// step's source type parameter can be a boxed one (read from a configuration file, say).
impl PressureSource for Box<dyn PressureSource + Send> {
    fn needs_divergence(&self) -> bool {
        (**self).needs_divergence()
    }
    fn source(&self, i: usize, input: &SourceInput<'_>) -> f64 {
        (**self).source(i, input)
    }
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn validate(&self) -> Result<(), StepError> {
        (**self).validate()
    }
    fn splits_projection(&self) -> bool {
        (**self).splits_projection()
    }
    fn velocity_source(&self, i: usize, input: &SourceInput<'_>) -> f64 {
        (**self).velocity_source(i, input)
    }
    fn density_tolerance(&self) -> Option<f64> {
        (**self).density_tolerance()
    }
}

fn check_relaxation(gamma: f64) -> Result<(), StepError> {
    if gamma.is_finite() && gamma >= 0.0 {
        Ok(())
    } else {
        Err(StepError::InvalidParameter {
            name: "relaxation",
            value: format!("{gamma}"),
            hint: "the relaxation coefficient must be finite and >= 0",
        })
    }
}

/// Number-density source (Koshizuka & Oka 1996) with relaxation `gamma`:
/// `b_i = -gamma (rho/dt^2) (n*_i - n0)/n0`. `gamma = 1` is the original, MPS-Basic uses 0.2.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct NumberDensitySource {
    /// Relaxation coefficient `gamma` (dimensionless, >= 0).
    pub relaxation: f64,
}

impl Default for NumberDensitySource {
    fn default() -> Self {
        Self { relaxation: 1.0 }
    }
}

impl PressureSource for NumberDensitySource {
    #[inline]
    fn source(&self, i: usize, s: &SourceInput<'_>) -> f64 {
        -self.relaxation * s.rho / (s.dt * s.dt) * (s.n_star[i] - s.n0) / s.n0
    }
    fn name(&self) -> &'static str {
        "number density (Koshizuka-Oka)"
    }
    fn validate(&self) -> Result<(), StepError> {
        check_relaxation(self.relaxation)
    }
}

/// Velocity-divergence source: `b_i = (rho/dt) <div u*>_i` (projection method; smooth pressure,
/// but the density error is not corrected and accumulates).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VelocityDivergenceSource;

impl PressureSource for VelocityDivergenceSource {
    fn needs_divergence(&self) -> bool {
        true
    }
    #[inline]
    fn source(&self, i: usize, s: &SourceInput<'_>) -> f64 {
        s.div_u.map_or(0.0, |d| s.rho / s.dt * d[i])
    }
    fn name(&self) -> &'static str {
        "velocity divergence"
    }
}

/// Mixed source of Tanaka & Masunaga (2010):
/// `b_i = (rho/dt) <div u*>_i - gamma (rho/dt^2) (n_i - n0)/n0`, with a small relaxation
/// `gamma` (they use 0.01 - 0.05). Here `n_i` is evaluated at `r*` (the number density the step
/// has) instead of `r^k`; the difference is `O(dt <div u>)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct MixedSource {
    /// Relaxation `gamma` of the density-deviation term (dimensionless, >= 0).
    pub relaxation: f64,
}

impl Default for MixedSource {
    fn default() -> Self {
        Self { relaxation: 0.01 }
    }
}

impl PressureSource for MixedSource {
    fn needs_divergence(&self) -> bool {
        true
    }
    #[inline]
    fn source(&self, i: usize, s: &SourceInput<'_>) -> f64 {
        VelocityDivergenceSource.source(i, s)
            + NumberDensitySource {
                relaxation: self.relaxation,
            }
            .source(i, s)
    }
    fn name(&self) -> &'static str {
        "mixed (Tanaka-Masunaga)"
    }
    fn validate(&self) -> Result<(), StepError> {
        check_relaxation(self.relaxation)
    }
}

/// The mixed source with its density term acting on the positions only (a split projection,
/// after the two-step projection of Hu & Adams 2007 for incompressible SPH): the velocity is
/// projected with the divergence source alone, `b_i^u = (rho/dt) <div u*>_i`, and the positions
/// with the full mixed source, `b_i^r = b_i^u - gamma (rho/dt^2) (n*_i - n0)/n0`, so that
/// `u^{k+1} = u* - (dt/rho) <grad P^u>` and `r^{k+1} = r* - (dt^2/rho) <grad P^r>`. The density
/// term then closes the volume a drifting density error opens (holes behind a stirring tool)
/// without adding the particle-scale velocity jitter it gives through the velocity. Costs a
/// second solve with the same matrix and preconditioner. Over a long run with a free surface
/// it swells the surface (the FSW models to 0.82 s: five times the flash of the mixed source,
/// docs/fsw.md), which is why the FSW scenes do not use it by default.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct SplitSource {
    /// Relaxation `gamma` of the density-deviation term (dimensionless, >= 0).
    pub relaxation: f64,
    /// Relative tolerance of the density part's solve (in `(0, 1)`): it only has to remove
    /// about `gamma` of the density error per step, not to project a velocity.
    pub density_tolerance: f64,
}

impl Default for SplitSource {
    /// `gamma = 0.3`, density tolerance `1e-2` (measured on the FSW scenes, docs/fsw.md).
    fn default() -> Self {
        Self {
            relaxation: 0.3,
            density_tolerance: 1e-2,
        }
    }
}

impl PressureSource for SplitSource {
    fn needs_divergence(&self) -> bool {
        true
    }
    #[inline]
    fn source(&self, i: usize, s: &SourceInput<'_>) -> f64 {
        MixedSource {
            relaxation: self.relaxation,
        }
        .source(i, s)
    }
    fn name(&self) -> &'static str {
        "split (divergence on velocities, density on positions)"
    }
    fn validate(&self) -> Result<(), StepError> {
        check_relaxation(self.relaxation)?;
        let t = self.density_tolerance;
        if !(t > 0.0 && t < 1.0) {
            return Err(StepError::InvalidParameter {
                name: "density_tolerance",
                value: format!("{t}"),
                hint: "the density part's relative tolerance must lie in (0, 1) (1e-2 is usual)",
            });
        }
        Ok(())
    }
    fn splits_projection(&self) -> bool {
        true
    }
    fn density_tolerance(&self) -> Option<f64> {
        Some(self.density_tolerance)
    }
    #[inline]
    fn velocity_source(&self, i: usize, s: &SourceInput<'_>) -> f64 {
        VelocityDivergenceSource.source(i, s)
    }
}
