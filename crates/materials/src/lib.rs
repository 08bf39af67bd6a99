//! Constitutive laws for friction stir welding (FSW) simulation.
//!
//! Pure functions of state, with no particles in sight:
//!
//! * [`flow_stress`]: the [`FlowStress`] trait and the Sellars–Tegart
//!   (Zener–Hollomon) law [`SellarsTegart`],
//!   `sigma = (1/alpha) asinh((Z/A)^(1/n))`, `Z = epsdot exp(Q/(R T))`,
//!   evaluated in logarithms so that nothing overflows;
//! * [`viscosity`]: the [`ViscosityModel`] trait, the regularised plastic
//!   viscosity [`PlasticViscosity`] (`eta = sigma / (3 epsdot)` with a
//!   strain-rate floor, viscosity bounds and a temperature cap near the
//!   solidus) and [`ConstantViscosity`];
//! * [`heat`]: plastic heat generation `Q_h = beta sigma epsdot`
//!   ([`HeatGeneration`], `beta = 0.9` by default);
//! * [`thermal`]: density, conductivity and specific heat, constant or
//!   tabulated in temperature ([`ThermalProperties`]);
//! * [`presets`]: A1100 and the tool from the source paper, AA6061 and AA7075.
//!
//! Units are SI throughout: Pa, Pa s, K, 1/s, W/(m K), J/(kg K), kg/m^3,
//! J/mol, W/m^3. Invalid parameters are rejected at construction with a
//! [`MaterialError`].
//!
//! ```
//! use materials::{presets, FlowStress, ViscosityModel};
//!
//! let al = presets::a1100();
//! let sigma = al.flow_stress().sigma(10.0, 773.0); // Pa
//! assert!((sigma / 26.45e6 - 1.0).abs() < 1e-3);
//! let eta = al.plastic_viscosity().eta(10.0, 773.0); // Pa s
//! assert!((eta / 8.817e5 - 1.0).abs() < 1e-3);
//! // epsdot = 0 and room temperature are fine: finite, positive, capped.
//! assert_eq!(al.plastic_viscosity().eta(0.0, 293.0), 1.0e8);
//! ```

#![warn(missing_docs)]

/// Implements the trait `$tr` for `&P` and `Box<P>` (`P: $tr + ?Sized`) by forwarding each
/// listed method to the pointee, so that borrowed and boxed laws (`&dyn FlowStress`,
/// `Box<dyn ViscosityModel>`) are laws themselves. The methods not listed keep the trait's
/// default bodies.
macro_rules! forward_to_pointee {
    ($tr:ident { $($methods:tt)+ }) => {
        forward_to_pointee!(@impl &P, $tr { $($methods)+ });
        forward_to_pointee!(@impl Box<P>, $tr { $($methods)+ });
    };
    (@impl $ptr:ty, $tr:ident {
        $( $(#[$attr:meta])* fn $name:ident(&self $(, $arg:ident: $ty:ty)*) -> $ret:ty; )+
    }) => {
        impl<P: $tr + ?Sized> $tr for $ptr {
            $(
                $(#[$attr])*
                fn $name(&self $(, $arg: $ty)*) -> $ret {
                    (**self).$name($($arg),*)
                }
            )+
        }
    };
}

pub mod error;
pub mod flow_stress;
pub mod heat;
pub mod presets;
pub mod thermal;
pub mod viscosity;

pub use error::MaterialError;
pub use flow_stress::{FlowStress, SellarsTegart, GAS_CONSTANT};
pub use heat::{plastic_heat, HeatGeneration, DEFAULT_BETA};
pub use presets::{Tool, Workpiece};
pub use thermal::{ConstantThermal, PropertyTable, TabulatedThermal, ThermalProperties};
pub use viscosity::{ConstantViscosity, PlasticViscosity, Regularization, ViscosityModel};
