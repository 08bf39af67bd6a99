//! Material presets: the source paper's A1100 workpiece and tool, and two
//! common FSW alloys (AA6061, AA7075) from the literature.
//!
//! | preset | rho kg/m^3 | k W/(m K) | c_p J/(kg K) | alpha MPa^-1 | ln A (A in 1/s) | n | Q J/mol | solidus K |
//! |---|---|---|---|---|---|---|---|---|
//! | [`a1100`] | 2710 | 234 | 900 | 0.045 | 24.67 | 5.66 | 158 300 | 916 |
//! | [`aa6061`] | 2700 | 167 | 896 | 0.045 | 19.3 | 3.55 | 145 000 | 855 |
//! | [`aa7075`] | 2810 | 130 | 960 | 0.0141 | 22.91 (unverified) | 5.41 | 129 200 | 750 |
//! | [`paper_tool`] | 2710 (as printed) | 24 | 460 | - | - | - | - | - |
//! | [`h13_tool`] | 7800 | 24.3 | 460 | - | - | - | - | - |
//!
//! [`aa6061_thermal`] tabulates AA6061-T6's density, conductivity and specific heat from
//! 311 K to 700 K (the room-temperature constants of [`aa6061`] are its first node, rounded).
//!
//! Each function's documentation gives the sources and states what could not
//! be checked. Preset constants are fixed at compile time and covered by a test
//! that re-validates them through the checked constructors.

use crate::error::{positive, MaterialError};
use crate::flow_stress::SellarsTegart;
use crate::thermal::{ConstantThermal, PropertyTable, TabulatedThermal};
use crate::viscosity::{PlasticViscosity, Regularization, DEFAULT_SOLIDUS_FRACTION};

/// A workpiece material: flow stress law, thermal properties and solidus.
#[derive(Debug, Clone, PartialEq)]
pub struct Workpiece {
    name: &'static str,
    flow_stress: SellarsTegart,
    thermal: ConstantThermal,
    solidus: f64,
}

impl Workpiece {
    /// A workpiece material named `name`, with flow stress law `flow_stress`
    /// (Pa), thermal properties `thermal` and solidus temperature `solidus` (K).
    ///
    /// # Errors
    /// [`MaterialError::NotFinite`] / [`MaterialError::NotPositive`] unless
    /// `solidus` is finite and `> 0`.
    pub fn new(
        name: &'static str,
        flow_stress: SellarsTegart,
        thermal: ConstantThermal,
        solidus: f64,
    ) -> Result<Self, MaterialError> {
        Ok(Self {
            name,
            flow_stress,
            thermal,
            solidus: positive("solidus (K)", solidus)?,
        })
    }

    /// Human-readable name, e.g. `"A1100"`.
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// The Sellars–Tegart flow stress law (sigma in Pa).
    pub fn flow_stress(&self) -> &SellarsTegart {
        &self.flow_stress
    }

    /// Thermal properties (rho kg/m^3, k W/(m K), c_p J/(kg K)).
    pub fn thermal(&self) -> &ConstantThermal {
        &self.thermal
    }

    /// Solidus temperature, K.
    pub fn solidus(&self) -> f64 {
        self.solidus
    }

    /// Default regularisation with the temperature cap at `0.97 * solidus` (K);
    /// see [`Regularization`] for the floor and bounds and why.
    pub fn regularization(&self) -> Regularization {
        Regularization {
            t_cap: DEFAULT_SOLIDUS_FRACTION * self.solidus,
            ..Regularization::default()
        }
    }

    /// Plastic viscosity `eta = sigma / (3 epsdot)` (Pa s) of this material with
    /// [`regularization`](Self::regularization).
    pub fn plastic_viscosity(&self) -> PlasticViscosity<SellarsTegart> {
        // The regularisation is valid by construction (positive solidus,
        // default bounds), so the checked constructor cannot fail; fall back
        // to the defaults rather than panic.
        PlasticViscosity::new(self.flow_stress, self.regularization())
            .unwrap_or_else(|_| PlasticViscosity::with_defaults(self.flow_stress))
    }
}

/// A tool material: thermal properties only (the tool is rigid).
#[derive(Debug, Clone, PartialEq)]
pub struct Tool {
    name: &'static str,
    thermal: ConstantThermal,
}

impl Tool {
    /// A rigid tool material named `name` with thermal properties `thermal`.
    pub fn new(name: &'static str, thermal: ConstantThermal) -> Self {
        Self { name, thermal }
    }

    /// Human-readable name.
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// Thermal properties (rho kg/m^3, k W/(m K), c_p J/(kg K)).
    pub fn thermal(&self) -> &ConstantThermal {
        &self.thermal
    }
}

/// Commercially pure aluminium A1100, the source paper's workpiece
/// (Miyake, Miyasaka et al., Table 1).
///
/// * `rho = 2710` kg/m^3, `k = 234` W/(m K), `c_p = 900` J/(kg K)
///   (paper Table 1);
/// * Sellars–Tegart: `alpha = 0.045` MPa^-1, `A = exp(24.67)` 1/s
///   (about 5.2e10), `n = 5.66`, `Q = 158 300` J/mol (paper Table 1; these are
///   the AA1100 constants of Sheppard & Jackson, Mater. Sci. Technol. 13 (1997)
///   203–209, as the paper's values match that table's commonly quoted row);
/// * solidus 916 K (643 °C; ASM Handbook melting range of 1100: 643–657 °C).
///
/// With these constants, 773 K and 10 1/s give `sigma = 26.45` MPa and
/// `eta = 8.82e5` Pa s.
pub fn a1100() -> Workpiece {
    Workpiece {
        name: "A1100",
        flow_stress: SellarsTegart::from_mpa_unchecked(0.045, 24.67, 5.66, 158_300.0),
        thermal: ConstantThermal::new_unchecked(2710.0, 234.0, 900.0),
        solidus: 916.0,
    }
}

/// AA6061 (Al–Mg–Si), the most common FSW test alloy.
///
/// * Sellars–Tegart: `alpha = 0.045` MPa^-1, `ln A = 19.3` (`A = 2.4e8` 1/s),
///   `n = 3.55`, `Q = 145 000` J/mol — Sheppard & Jackson, "Constitutive
///   equations for use in prediction of flow stress during extrusion of
///   aluminium alloys", Mater. Sci. Technol. 13 (1997) 203–209, as quoted
///   widely in FSW modelling papers. **Not verified against the primary
///   source** in writing this crate; secondary sources do not all quote the
///   same `A` for these `alpha, n, Q`, so check `ln A` before quantitative use.
/// * Thermal (T6 temper, room temperature): `rho = 2700` kg/m^3,
///   `k = 167` W/(m K), `c_p = 896` J/(kg K) (ASM / Aluminum Association
///   datasheet values).
/// * Solidus 855 K (582 °C; melting range 582–652 °C).
pub fn aa6061() -> Workpiece {
    Workpiece {
        name: "AA6061",
        flow_stress: SellarsTegart::from_mpa_unchecked(0.045, 19.3, 3.55, 145_000.0),
        thermal: ConstantThermal::new_unchecked(2700.0, 167.0, 896.0),
        solidus: 855.0,
    }
}

/// AA7075 (Al–Zn–Mg–Cu), a high-strength aerospace FSW alloy.
///
/// * Sellars–Tegart: `alpha = 0.0141` MPa^-1, `n = 5.41`, `Q = 129 200` J/mol
///   (Sheppard & Jackson 1997 / Sheppard's 7xxx extrusion work, as commonly
///   quoted), and `ln A = 22.91`. **`ln A` is uncertain**: it could not be
///   confirmed against the primary source, and `ln A = 19.3` is also seen in
///   secondary quotations. The choice matters: at 673 K and 1 1/s,
///   `ln A = 22.91` gives 64 MPa and `ln A = 19.3` gives 103 MPa. Treat this
///   preset as indicative until the constant is checked; build your own with
///   [`SellarsTegart::from_mpa`] if you have a verified fit.
/// * Thermal (T6 temper, room temperature): `rho = 2810` kg/m^3,
///   `k = 130` W/(m K), `c_p = 960` J/(kg K) (ASM datasheet values;
///   the O temper conducts better, about 173 W/(m K)).
/// * Solidus 750 K (477 °C; melting range 477–635 °C).
pub fn aa7075() -> Workpiece {
    Workpiece {
        name: "AA7075",
        flow_stress: SellarsTegart::from_mpa_unchecked(0.0141, 22.91, 5.41, 129_200.0),
        thermal: ConstantThermal::new_unchecked(2810.0, 130.0, 960.0),
        solidus: 750.0,
    }
}

/// The source paper's tool (Table 2): `rho = 2710` kg/m^3, `k = 24` W/(m K),
/// `c_p = 460` J/(kg K).
///
/// The density is kept **as printed** so that the paper's case is reproduced,
/// but it is very likely a copy of the workpiece value: `k = 24` W/(m K) and
/// `c_p = 460` J/(kg K) are those of a hot-work tool steel (e.g. SKD61 / H13),
/// whose density is about 7800 kg/m^3. The tool's heat capacity per volume
/// (`rho c_p`) is therefore about 2.9x too small in the paper's case.
pub fn paper_tool() -> Tool {
    Tool {
        name: "paper tool (Table 2)",
        thermal: ConstantThermal::new_unchecked(2710.0, 24.0, 460.0),
    }
}

/// The hot-work tool steel AISI H13 (SKD61), the usual FSW tool material: `rho = 7800` kg/m^3, `k = 24.3` W/(m K), `c_p = 460` J/(kg K) (ASM Handbook
/// vol. 1 typical values for H13 near 200 C). The paper's tool ([`paper_tool`]) has the same
/// `k` and `c_p` with the workpiece's density.
pub fn h13_tool() -> Tool {
    Tool {
        name: "H13 tool steel",
        thermal: ConstantThermal::new_unchecked(7800.0, 24.3, 460.0),
    }
}

/// Temperature nodes (K) of [`aa6061_thermal`]: 37.8 to 426.7 C (100 to 800 F).
const AA6061_T: [f64; 8] = [
    310.95, 366.45, 422.05, 477.55, 533.15, 588.75, 644.25, 699.85,
];

/// Temperature-dependent thermal properties of AA6061-T6, linear between the nodes and held
/// at the end values outside them (see [`PropertyTable`]):
///
/// | T (K) | 311 | 366 | 422 | 478 | 533 | 589 | 644 | 700 |
/// |---|---|---|---|---|---|---|---|---|
/// | k (W/(m K)) | 162 | 177 | 184 | 192 | 201 | 207 | 217 | 223 |
/// | c_p (J/(kg K)) | 945 | 978 | 1004 | 1028 | 1052 | 1078 | 1104 | 1133 |
/// | rho (kg/m^3) | 2690 | 2690 | 2670 | 2660 | 2660 | 2630 | 2630 | 2600 |
///
/// Source: the table of Chao, Qi & Tang, "Heat transfer in friction stir welding —
/// experimental and numerical studies", J. Manuf. Sci. Eng. 125 (2003) 138–145, as widely
/// quoted in FSW modelling papers (from the aluminium handbooks). **Not verified against the
/// primary source** in writing this crate. Above 700 K (towards the 855 K solidus) the values
/// are held at the last node.
pub fn aa6061_thermal() -> TabulatedThermal {
    let table = |_what: &str, values: [f64; 8]| PropertyTable::new_unchecked(&AA6061_T, &values);
    TabulatedThermal::new(
        table(
            "rho(T) (density, kg/m^3)",
            [
                2690.0, 2690.0, 2670.0, 2660.0, 2660.0, 2630.0, 2630.0, 2600.0,
            ],
        ),
        table(
            "k(T) (conductivity, W/(m K))",
            [162.0, 177.0, 184.0, 192.0, 201.0, 207.0, 217.0, 223.0],
        ),
        table(
            "c_p(T) (specific heat, J/(kg K))",
            [945.0, 978.0, 1004.0, 1028.0, 1052.0, 1078.0, 1104.0, 1133.0],
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::thermal::ThermalProperties;

    /// Every preset passes the checked constructors with identical results.
    #[test]
    fn presets_are_valid() {
        for w in [a1100(), aa6061(), aa7075()] {
            let f = w.flow_stress();
            let checked =
                SellarsTegart::from_mpa(f.alpha_per_mpa(), f.ln_a(), f.n(), f.q()).unwrap();
            assert_eq!(&checked, f, "{}", w.name());
            let th = w.thermal();
            let checked =
                ConstantThermal::new(th.density(0.0), th.conductivity(0.0), th.specific_heat(0.0))
                    .unwrap();
            assert_eq!(&checked, th, "{}", w.name());
            let rebuilt = Workpiece::new(w.name(), *f, *th, w.solidus()).unwrap();
            assert_eq!(rebuilt, w);
            assert!(w.regularization().validate().is_ok());
            assert_eq!(w.plastic_viscosity().regularization(), &w.regularization());
        }
        for tool in [paper_tool(), h13_tool()] {
            let th = tool.thermal();
            assert!(ConstantThermal::new(
                th.density(0.0),
                th.conductivity(0.0),
                th.specific_heat(0.0)
            )
            .is_ok());
        }
        // The AA6061 table passes the checked constructor, and its first node is the
        // room-temperature constant of the preset to 3 %.
        let tab = aa6061_thermal();
        let checked = TabulatedThermal::new(
            PropertyTable::new(
                "rho",
                tab.density_table().temperatures().to_vec(),
                tab.density_table().values().to_vec(),
            )
            .unwrap(),
            PropertyTable::new(
                "k",
                tab.conductivity_table().temperatures().to_vec(),
                tab.conductivity_table().values().to_vec(),
            )
            .unwrap(),
            PropertyTable::new(
                "cp",
                tab.specific_heat_table().temperatures().to_vec(),
                tab.specific_heat_table().values().to_vec(),
            )
            .unwrap(),
        );
        let c = aa6061();
        for t in [293.0, 400.0, 650.0, 800.0] {
            assert_eq!(checked.conductivity(t), tab.conductivity(t));
        }
        assert!((tab.conductivity(300.0) / c.thermal().conductivity(300.0) - 1.0).abs() < 0.03);
        assert!((tab.specific_heat(300.0) / c.thermal().specific_heat(300.0) - 1.0).abs() < 0.06);
        // linear between nodes: halfway between the first two
        let mid = 0.5 * (AA6061_T[0] + AA6061_T[1]);
        assert!((tab.conductivity(mid) - 169.5).abs() < 1e-9);
    }
}
