//! The thermal law of a material: constant, or tabulated in temperature.

use materials::{ConstantThermal, TabulatedThermal, ThermalProperties};

/// Thermal properties of one material: constant or tabulated in temperature.
#[derive(Debug, Clone, PartialEq)]
pub enum ThermalLaw {
    /// Temperature-independent.
    Constant(ConstantThermal),
    /// Tabulated in temperature (linear between nodes).
    Tabulated(TabulatedThermal),
}

impl ThermalLaw {
    /// Whether the properties depend on temperature.
    pub fn is_temperature_dependent(&self) -> bool {
        matches!(self, ThermalLaw::Tabulated(_))
    }

    /// The largest diffusion rate `k / (rho c_p)` (m^2/s) over `[t_lo, t_hi]` (K), evaluated
    /// at the table nodes inside it and at both ends (exact for a piecewise-linear table up to
    /// the curvature of a ratio of linear functions, which is below 0.1 % between the nodes of
    /// the presets); the explicit heat step's limit is set by it.
    pub fn max_conductivity_and_min_capacity(&self, t_lo: f64, t_hi: f64) -> (f64, f64) {
        let mut ts = vec![t_lo, t_hi];
        if let ThermalLaw::Tabulated(t) = self {
            for table in [
                t.density_table(),
                t.conductivity_table(),
                t.specific_heat_table(),
            ] {
                ts.extend(
                    table
                        .temperatures()
                        .iter()
                        .copied()
                        .filter(|x| (t_lo..=t_hi).contains(x)),
                );
            }
        }
        ts.iter().fold((0.0f64, f64::INFINITY), |(k, c), &t| {
            (
                k.max(self.conductivity(t)),
                c.min(self.volumetric_heat_capacity(t)),
            )
        })
    }
}

impl ThermalProperties for ThermalLaw {
    /// `rho(T)` (kg/m^3).
    fn density(&self, t: f64) -> f64 {
        match self {
            ThermalLaw::Constant(c) => c.density(t),
            ThermalLaw::Tabulated(c) => c.density(t),
        }
    }
    /// `k(T)` (W/(m K)).
    fn conductivity(&self, t: f64) -> f64 {
        match self {
            ThermalLaw::Constant(c) => c.conductivity(t),
            ThermalLaw::Tabulated(c) => c.conductivity(t),
        }
    }
    /// `c_p(T)` (J/(kg K)).
    fn specific_heat(&self, t: f64) -> f64 {
        match self {
            ThermalLaw::Constant(c) => c.specific_heat(t),
            ThermalLaw::Tabulated(c) => c.specific_heat(t),
        }
    }
}
