//! Per-particle thermal material and boundary description (structure of arrays).

use super::HeatError;

/// A field check: name, values, validity predicate, reason.
type FieldCheck<'a> = (&'static str, &'a [f64], fn(f64) -> bool, &'static str);

/// Thermal description of every particle, one entry per particle in each field (SoA).
///
/// | field | symbol | unit |
/// |---|---|---|
/// | [`conductivity`](Self::conductivity) | `k_i` | W/(m K) |
/// | [`heat_capacity`](Self::heat_capacity) | `C_i = rho_i c_p,i` | J/(m^3 K) |
/// | [`source`](Self::source) | `Q_i` | W/m^3 |
/// | [`convection`](Self::convection) | `h_i` | W/(m^2 K) |
/// | [`fixed`](Self::fixed) | Dirichlet flag | - |
/// | [`ambient_temperature`](Self::ambient_temperature) | `T_inf` | K |
///
/// Meaning in the heat equation `C_i dT_i/dt = <div(k grad T)>_i + Q_i - g_i (T_i - T_inf)`:
///
/// - `k_i` enters the variable-coefficient MPS Laplacian with the harmonic mean
///   `k_ij = 2 k_i k_j / (k_i + k_j)` (tool-workpiece contact, docs/thermal.md);
/// - `h_i` is the air heat-transfer coefficient on a surface particle, zero inside the body.
///   It becomes the volumetric sink `g_i = h_i / l0` (face `l0^(D-1)` over volume `l0^D`).
///   A particle with `m` faces exposed to air (a corner of a box) should carry `m h`;
/// - a `fixed` particle keeps the temperature the caller wrote into the temperature field: it is
///   not an unknown of the step (its value goes to the right-hand side of the implicit system)
///   and its `Q`, `h` and `C` are not used; its `k` still couples it to its neighbours;
/// - adiabatic boundaries need nothing: a particle without neighbours beyond the body exchanges
///   no heat there (see the [module docs](super)).
#[derive(Clone, Debug, PartialEq)]
pub struct ThermalParticles {
    /// Thermal conductivity `k_i`, W/(m K), finite and `>= 0`.
    pub conductivity: Vec<f64>,
    /// Volumetric heat capacity `C_i = rho_i c_p,i`, J/(m^3 K), finite and `> 0`.
    pub heat_capacity: Vec<f64>,
    /// Volumetric heat source `Q_i` (plastic heat), W/m^3, finite (negative is a sink).
    pub source: Vec<f64>,
    /// Convective heat-transfer coefficient `h_i` to the ambient, W/(m^2 K), finite and `>= 0`
    /// (0 = no air contact).
    pub convection: Vec<f64>,
    /// Fixed-temperature (Dirichlet) particles.
    pub fixed: Vec<bool>,
    /// Ambient (air) temperature `T_inf` of the convective loss, K.
    pub ambient_temperature: f64,
}

impl ThermalParticles {
    /// `n` particles of one material: conductivity `k` (W/(m K)) and volumetric heat capacity
    /// `rho_cp` (J/(m^3 K)), no source, no convection, nothing fixed, ambient `ambient` (K).
    ///
    /// # Errors
    /// [`HeatError::InvalidParameter`] for a negative or non-finite `k`, a non-positive or
    /// non-finite `rho_cp` or a non-finite `ambient`.
    pub fn uniform(n: usize, k: f64, rho_cp: f64, ambient: f64) -> Result<Self, HeatError> {
        let p = Self {
            conductivity: vec![k; n],
            heat_capacity: vec![rho_cp; n],
            source: vec![0.0; n],
            convection: vec![0.0; n],
            fixed: vec![false; n],
            ambient_temperature: ambient,
        };
        p.validate()?;
        Ok(p)
    }

    /// Number of particles (length of [`conductivity`](Self::conductivity)).
    pub fn len(&self) -> usize {
        self.conductivity.len()
    }

    /// `true` when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.conductivity.is_empty()
    }

    /// Sets the material of particle `i`: conductivity `k` (W/(m K)) and volumetric heat
    /// capacity `rho_cp` (J/(m^3 K)). Out-of-range `i` is a [`HeatError::LengthMismatch`].
    pub fn set_material(&mut self, i: usize, k: f64, rho_cp: f64) -> Result<(), HeatError> {
        let n = self.len();
        match (self.conductivity.get_mut(i), self.heat_capacity.get_mut(i)) {
            (Some(kc), Some(c)) => {
                *kc = k;
                *c = rho_cp;
                Ok(())
            }
            _ => Err(HeatError::LengthMismatch {
                what: "particle index (set_material)",
                expected: n,
                found: i + 1,
            }),
        }
    }

    /// Number of unknown (not fixed) particles.
    pub fn n_unknowns(&self) -> usize {
        self.fixed.iter().filter(|f| !**f).count()
    }

    /// Checks lengths and ranges of every field (see the field docs).
    ///
    /// # Errors
    /// [`HeatError::LengthMismatch`] or [`HeatError::InvalidParameter`] naming the first offending
    /// particle.
    pub fn validate(&self) -> Result<(), HeatError> {
        let n = self.len();
        for (what, len) in [
            ("heat_capacity", self.heat_capacity.len()),
            ("source", self.source.len()),
            ("convection", self.convection.len()),
            ("fixed", self.fixed.len()),
        ] {
            if len != n {
                return Err(HeatError::LengthMismatch {
                    what,
                    expected: n,
                    found: len,
                });
            }
        }
        if !self.ambient_temperature.is_finite() {
            return Err(HeatError::InvalidParameter {
                name: "ambient_temperature",
                value: self.ambient_temperature,
                index: None,
                reason: "must be finite (K)",
            });
        }
        let checks: [FieldCheck<'_>; 4] = [
            (
                "conductivity",
                &self.conductivity,
                |v| v.is_finite() && v >= 0.0,
                "k must be finite and >= 0 W/(m K)",
            ),
            (
                "heat_capacity",
                &self.heat_capacity,
                |v| v.is_finite() && v > 0.0,
                "rho c_p must be finite and > 0 J/(m^3 K)",
            ),
            (
                "source",
                &self.source,
                |v| v.is_finite(),
                "Q must be finite (W/m^3)",
            ),
            (
                "convection",
                &self.convection,
                |v| v.is_finite() && v >= 0.0,
                "h must be finite and >= 0 W/(m^2 K)",
            ),
        ];
        for (name, field, ok, reason) in checks {
            if let Some((i, &v)) = field.iter().enumerate().find(|(_, v)| !ok(**v)) {
                return Err(HeatError::InvalidParameter {
                    name,
                    value: v,
                    index: Some(i),
                    reason,
                });
            }
        }
        Ok(())
    }
}
