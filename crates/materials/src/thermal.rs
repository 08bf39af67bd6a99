//! Thermal properties: density `rho` (kg/m^3), conductivity `k` (W/(m K)) and
//! specific heat `c_p` (J/(kg K)) as functions of temperature (K).
//!
//! They enter the heat equation `rho c_p DT/Dt = div(k grad T) + Q_h`; its
//! diffusivity is `alpha = k / (rho c_p)` (m^2/s).

use crate::error::{positive, MaterialError};

/// Temperature-dependent thermal properties of one material.
///
/// All methods take the temperature `t` in K.
pub trait ThermalProperties {
    /// Density `rho(T)` in kg/m^3.
    fn density(&self, t: f64) -> f64;

    /// Thermal conductivity `k(T)` in W/(m K).
    fn conductivity(&self, t: f64) -> f64;

    /// Specific heat at constant pressure `c_p(T)` in J/(kg K).
    fn specific_heat(&self, t: f64) -> f64;

    /// Volumetric heat capacity `rho(T) c_p(T)` in J/(m^3 K).
    fn volumetric_heat_capacity(&self, t: f64) -> f64 {
        self.density(t) * self.specific_heat(t)
    }

    /// Thermal diffusivity `alpha(T) = k / (rho c_p)` in m^2/s.
    fn diffusivity(&self, t: f64) -> f64 {
        self.conductivity(t) / self.volumetric_heat_capacity(t)
    }
}

forward_to_pointee!(ThermalProperties {
    /// Forwards to `P::density` (kg/m^3).
    fn density(&self, t: f64) -> f64;
    /// Forwards to `P::conductivity` (W/(m K)).
    fn conductivity(&self, t: f64) -> f64;
    /// Forwards to `P::specific_heat` (J/(kg K)).
    fn specific_heat(&self, t: f64) -> f64;
});

/// Temperature-independent thermal properties.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstantThermal {
    rho: f64,
    k: f64,
    cp: f64,
}

impl ConstantThermal {
    /// Constant density `rho` (kg/m^3), conductivity `k` (W/(m K)) and specific
    /// heat `cp` (J/(kg K)).
    ///
    /// # Errors
    /// [`MaterialError::NotFinite`] / [`MaterialError::NotPositive`] unless all
    /// three are finite and `> 0`.
    pub fn new(rho: f64, k: f64, cp: f64) -> Result<Self, MaterialError> {
        Ok(Self {
            rho: positive("rho (density, kg/m^3)", rho)?,
            k: positive("k (thermal conductivity, W/(m K))", k)?,
            cp: positive("c_p (specific heat, J/(kg K))", cp)?,
        })
    }

    /// Unchecked constructor for preset constants.
    pub(crate) const fn new_unchecked(rho: f64, k: f64, cp: f64) -> Self {
        Self { rho, k, cp }
    }
}

impl ThermalProperties for ConstantThermal {
    /// `rho` (kg/m^3), independent of `t`.
    fn density(&self, _t: f64) -> f64 {
        self.rho
    }
    /// `k` (W/(m K)), independent of `t`.
    fn conductivity(&self, _t: f64) -> f64 {
        self.k
    }
    /// `c_p` (J/(kg K)), independent of `t`.
    fn specific_heat(&self, _t: f64) -> f64 {
        self.cp
    }
}

/// A positive property tabulated in temperature, interpolated linearly and
/// held constant beyond the end nodes:
///
/// ```text
/// f(T) = f_0                                        T <= T_0
///      = f_i + (f_{i+1} - f_i) (T - T_i)/(T_{i+1} - T_i)   T_i <= T <= T_{i+1}
///      = f_{m-1}                                    T >= T_{m-1}
/// ```
///
/// Temperatures are in K; values carry the unit of the property tabulated.
/// At a node the tabulated value is returned exactly. A NaN temperature gives
/// NaN (it is not silently mapped to a node).
#[derive(Debug, Clone, PartialEq)]
pub struct PropertyTable {
    temperatures: Vec<f64>,
    values: Vec<f64>,
}

impl PropertyTable {
    /// A table from temperature nodes (K, strictly increasing) and values
    /// (finite, `> 0`). `name` identifies the table in error messages. One
    /// row is allowed (a constant).
    ///
    /// # Errors
    /// [`MaterialError::EmptyTable`], [`MaterialError::LengthMismatch`],
    /// [`MaterialError::InvalidTableEntry`] (a temperature that is not finite
    /// and `> 0` K, or a value that is not finite and `> 0`) or
    /// [`MaterialError::NotIncreasing`].
    pub fn new(
        name: &'static str,
        temperatures: Vec<f64>,
        values: Vec<f64>,
    ) -> Result<Self, MaterialError> {
        if temperatures.len() != values.len() {
            return Err(MaterialError::LengthMismatch {
                name,
                temperatures: temperatures.len(),
                values: values.len(),
            });
        }
        if temperatures.is_empty() {
            return Err(MaterialError::EmptyTable { name });
        }
        for (column, data) in [("temperature", &temperatures), ("value", &values)] {
            if let Some((index, &value)) = data
                .iter()
                .enumerate()
                .find(|(_, v)| !(v.is_finite() && **v > 0.0))
            {
                return Err(MaterialError::InvalidTableEntry {
                    name,
                    column,
                    index,
                    value,
                });
            }
        }
        if let Some(index) = temperatures.windows(2).position(|w| w[0] >= w[1]) {
            return Err(MaterialError::NotIncreasing {
                name,
                index,
                previous: temperatures[index],
                next: temperatures[index + 1],
            });
        }
        Ok(Self {
            temperatures,
            values,
        })
    }

    /// Unchecked constructor for preset tables (nodes increasing, values positive; checked
    /// by the presets' test through [`PropertyTable::new`]).
    pub(crate) fn new_unchecked(temperatures: &[f64], values: &[f64]) -> Self {
        Self {
            temperatures: temperatures.to_vec(),
            values: values.to_vec(),
        }
    }

    /// The temperature nodes, K.
    pub fn temperatures(&self) -> &[f64] {
        &self.temperatures
    }

    /// The tabulated values, in the property's unit.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Linearly interpolated value at temperature `t` (K), clamped to the end
    /// values outside the table; NaN for NaN `t`.
    pub fn eval(&self, t: f64) -> f64 {
        let (ts, vs) = (&self.temperatures, &self.values);
        let last = ts.len() - 1;
        if t.is_nan() {
            return f64::NAN;
        }
        if t <= ts[0] {
            return vs[0];
        }
        if t >= ts[last] {
            return vs[last];
        }
        // First node strictly greater than t; 1 <= hi <= last here.
        let hi = ts.partition_point(|&x| x <= t);
        let lo = hi - 1;
        let s = (t - ts[lo]) / (ts[hi] - ts[lo]);
        vs[lo] + (vs[hi] - vs[lo]) * s
    }
}

/// Thermal properties each given by its own [`PropertyTable`].
#[derive(Debug, Clone, PartialEq)]
pub struct TabulatedThermal {
    rho: PropertyTable,
    k: PropertyTable,
    cp: PropertyTable,
}

impl TabulatedThermal {
    /// From three tables: density (kg/m^3), conductivity (W/(m K)) and
    /// specific heat (J/(kg K)), each over its own temperature nodes (K).
    pub fn new(rho: PropertyTable, k: PropertyTable, cp: PropertyTable) -> Self {
        Self { rho, k, cp }
    }

    /// From one temperature column (K) shared by the three properties.
    ///
    /// # Errors
    /// As [`PropertyTable::new`], for the table named `rho(T)`, `k(T)` or
    /// `c_p(T)` that fails.
    pub fn from_columns(
        temperatures: Vec<f64>,
        rho: Vec<f64>,
        k: Vec<f64>,
        cp: Vec<f64>,
    ) -> Result<Self, MaterialError> {
        Ok(Self {
            rho: PropertyTable::new("rho(T) (density, kg/m^3)", temperatures.clone(), rho)?,
            k: PropertyTable::new("k(T) (conductivity, W/(m K))", temperatures.clone(), k)?,
            cp: PropertyTable::new("c_p(T) (specific heat, J/(kg K))", temperatures, cp)?,
        })
    }

    /// The density table (kg/m^3).
    pub fn density_table(&self) -> &PropertyTable {
        &self.rho
    }

    /// The conductivity table (W/(m K)).
    pub fn conductivity_table(&self) -> &PropertyTable {
        &self.k
    }

    /// The specific heat table (J/(kg K)).
    pub fn specific_heat_table(&self) -> &PropertyTable {
        &self.cp
    }
}

impl ThermalProperties for TabulatedThermal {
    /// Interpolated `rho(T)` in kg/m^3.
    fn density(&self, t: f64) -> f64 {
        self.rho.eval(t)
    }
    /// Interpolated `k(T)` in W/(m K).
    fn conductivity(&self, t: f64) -> f64 {
        self.k.eval(t)
    }
    /// Interpolated `c_p(T)` in J/(kg K).
    fn specific_heat(&self, t: f64) -> f64 {
        self.cp.eval(t)
    }
}
