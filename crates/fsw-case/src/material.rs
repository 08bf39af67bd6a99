//! Materials in scene files: `[material]` (the workpiece) and `[tool_material]`, each a preset
//! or explicit constants, resolved into the [`FswMaterials`] of a run and, where the preset
//! tabulates them, temperature-dependent thermal properties ([`ThermalLaw`]).
//!
//! ```toml
//! [material]
//! preset = "AA6061"          # "A1100" (default, the paper's), "AA6061", "AA7075"
//! # any key below overrides the preset; without a preset all of the first eight are needed
//! # alpha_per_mpa = 0.045    # Sellars-Tegart alpha (1/MPa)
//! # ln_a = 19.3              # ln(A / (1/s))
//! # n = 3.55                 # stress exponent
//! # q_j_per_mol = 145000.0   # activation energy
//! # density_kg_m3 = 2700.0   # thermal constants: giving any makes the properties constant
//! # conductivity_w_m_k = 167.0
//! # specific_heat_j_kg_k = 896.0
//! # solidus_k = 855.0
//! # temperature_dependent = true   # use the preset's k(T), c_p(T), rho(T) table (default where it has one)
//! # heat_fraction = 0.9      # share beta of the plastic work turned into heat
//! # name = "my alloy"        # label for the summary
//!
//! [tool_material]
//! preset = "paper_tool"      # "paper_tool" (default, the paper's Table 2) or "H13"
//! # density_kg_m3, conductivity_w_m_k, specific_heat_j_kg_k override it
//! ```
//!
//! The flow stress is the Sellars–Tegart law `sigma = (1/alpha) asinh((Z/A)^(1/n))`,
//! `Z = epsdot exp(Q/(R T))`, with the regularised viscosity `eta = sigma / (3 epsdot)` of
//! [`materials::PlasticViscosity`] (temperature cap at 0.97 of the solidus).

use crate::error::{finite_positive, short, FswError};
use materials::ViscosityModel;
use materials::{
    ConstantThermal, HeatGeneration, SellarsTegart, TabulatedThermal, ThermalProperties, Workpiece,
};
use serde::{Deserialize, Serialize};

mod thermal;

pub use thermal::ThermalLaw;

/// A workpiece preset name in a scene file.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
pub enum WorkpiecePreset {
    /// Commercially pure aluminium, the paper's workpiece ([`materials::presets::a1100`]).
    #[serde(rename = "A1100")]
    A1100,
    /// AA6061 ([`materials::presets::aa6061`]; temperature-dependent thermal properties
    /// [`materials::presets::aa6061_thermal`]).
    #[serde(rename = "AA6061")]
    Aa6061,
    /// AA7075 ([`materials::presets::aa7075`]).
    #[serde(rename = "AA7075")]
    Aa7075,
}

/// A tool preset name in a scene file.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
pub enum ToolPreset {
    /// The paper's tool, Table 2 ([`materials::presets::paper_tool`]).
    #[serde(rename = "paper_tool")]
    PaperTool,
    /// H13 hot-work tool steel ([`materials::presets::h13_tool`]).
    #[serde(rename = "H13")]
    H13,
}

/// `[material]` (optional): the workpiece (see the [module docs](self)).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct MaterialConfig {
    /// Preset (default `"A1100"` when no explicit constants are given).
    pub preset: Option<WorkpiecePreset>,
    /// Label for the summary (default: the preset's name, or `"custom"`).
    pub name: Option<String>,
    /// Sellars–Tegart `alpha` (1/MPa).
    pub alpha_per_mpa: Option<f64>,
    /// Sellars–Tegart `ln A` (`A` in 1/s).
    pub ln_a: Option<f64>,
    /// Sellars–Tegart stress exponent `n`.
    pub n: Option<f64>,
    /// Activation energy `Q` (J/mol).
    pub q_j_per_mol: Option<f64>,
    /// Density (kg/m^3).
    pub density_kg_m3: Option<f64>,
    /// Thermal conductivity (W/(m K)).
    pub conductivity_w_m_k: Option<f64>,
    /// Specific heat (J/(kg K)).
    pub specific_heat_j_kg_k: Option<f64>,
    /// Solidus temperature (K): the viscosity's temperature cap is 0.97 of it.
    pub solidus_k: Option<f64>,
    /// Use the preset's temperature-dependent thermal properties (default true where the
    /// preset has them and no thermal constant is given).
    pub temperature_dependent: Option<bool>,
    /// Share `beta` of the plastic work released as heat (default 0.9, the paper's).
    pub heat_fraction: Option<f64>,
}

/// `[tool_material]` (optional): the tool's thermal properties (the tool is rigid).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct ToolMaterialConfig {
    /// Preset (default `"paper_tool"`).
    pub preset: Option<ToolPreset>,
    /// Label for the summary.
    pub name: Option<String>,
    /// Density (kg/m^3).
    pub density_kg_m3: Option<f64>,
    /// Thermal conductivity (W/(m K)).
    pub conductivity_w_m_k: Option<f64>,
    /// Specific heat (J/(kg K)).
    pub specific_heat_j_kg_k: Option<f64>,
}

/// The materials of a scene, resolved and validated (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct SceneMaterials {
    /// Workpiece label for the summary (`"AA6061"`, or the scene's `material.name`).
    pub workpiece_name: String,
    /// The workpiece's flow stress law and solidus (its constant thermal properties are not
    /// used; [`workpiece_thermal`](Self::workpiece_thermal) is).
    pub workpiece: Workpiece,
    /// The workpiece's thermal properties.
    pub workpiece_thermal: ThermalLaw,
    /// Tool label for the summary.
    pub tool_name: String,
    /// The tool's thermal properties.
    pub tool_thermal: ThermalLaw,
    /// Plastic heat `Q = beta sigma epsdot`.
    pub heat_generation: HeatGeneration,
}

impl SceneMaterials {
    /// The paper's materials: A1100 and the paper's tool, constant properties, `beta = 0.9`.
    pub fn paper() -> Self {
        let resolved = (MaterialConfig::default(), ToolMaterialConfig::default());
        // The defaults are valid by construction (the presets' test re-validates them).
        resolve(Some(&resolved.0), Some(&resolved.1)).unwrap_or_else(|_| Self {
            workpiece_name: "A1100".into(),
            workpiece: materials::presets::a1100(),
            workpiece_thermal: ThermalLaw::Constant(*materials::presets::a1100().thermal()),
            tool_name: "paper tool (Table 2)".into(),
            tool_thermal: ThermalLaw::Constant(*materials::presets::paper_tool().thermal()),
            heat_generation: HeatGeneration::default(),
        })
    }

    /// The solidus (K).
    pub fn solidus(&self) -> f64 {
        self.workpiece.solidus()
    }

    /// The run's [`FswMaterials`]: the workpiece's regularised Sellars–Tegart viscosity, its
    /// density and the thermal properties of workpiece and tool at `ambient` (K); the
    /// temperature-dependent ones follow through
    /// [`FswSimulation::set_thermal_laws`](crate::FswSimulation::set_thermal_laws).
    pub fn fsw_materials(&self, ambient: f64) -> FswMaterials {
        let w = &self.workpiece_thermal;
        let t = &self.tool_thermal;
        FswMaterials {
            viscosity: Box::new(self.workpiece.plastic_viscosity()),
            density: w.density(ambient),
            workpiece_thermal: (w.conductivity(ambient), w.volumetric_heat_capacity(ambient)),
            tool_thermal: (t.conductivity(ambient), t.volumetric_heat_capacity(ambient)),
            heat_generation: self.heat_generation,
        }
    }

    /// Whether either material's thermal properties depend on temperature.
    pub fn is_temperature_dependent(&self) -> bool {
        self.workpiece_thermal.is_temperature_dependent()
            || self.tool_thermal.is_temperature_dependent()
    }

    /// One line for the summary: names, flow-stress constants, thermal model.
    pub fn describe(&self) -> String {
        let f = self.workpiece.flow_stress();
        format!(
            "{} (Sellars-Tegart alpha = {} 1/MPa, ln A = {}, n = {}, Q = {} J/mol; solidus {} K; {} thermal properties; beta = {}), tool {} ({} thermal properties)",
            self.workpiece_name,
            short(f.alpha_per_mpa()),
            short(f.ln_a()),
            short(f.n()),
            short(f.q()),
            short(self.solidus()),
            if self.workpiece_thermal.is_temperature_dependent() {
                "temperature-dependent"
            } else {
                "constant"
            },
            short(self.heat_generation.beta()),
            self.tool_name,
            if self.tool_thermal.is_temperature_dependent() {
                "temperature-dependent"
            } else {
                "constant"
            },
        )
    }
}

/// Longest material label accepted (characters).
const MAX_NAME: usize = 60;

fn label(key: &'static str, name: &Option<String>, default: &str) -> Result<String, FswError> {
    match name {
        None => Ok(default.to_string()),
        Some(n) if !n.trim().is_empty() && n.chars().count() <= MAX_NAME && !n.contains('\n') => {
            Ok(n.trim().to_string())
        }
        Some(n) => Err(FswError::key(
            key,
            n.chars().count() as f64,
            format!("a material label is one line of 1 to {MAX_NAME} characters (the value's length is shown)"),
        )),
    }
}

/// Resolves `[material]` and `[tool_material]` (either absent: its default preset). Every
/// refusal names the key (`material.ln_a`) and says what to give.
pub fn resolve(
    material: Option<&MaterialConfig>,
    tool: Option<&ToolMaterialConfig>,
) -> Result<SceneMaterials, FswError> {
    let m = material.cloned().unwrap_or_default();
    let explicit = [
        m.alpha_per_mpa,
        m.ln_a,
        m.n,
        m.q_j_per_mol,
        m.density_kg_m3,
        m.conductivity_w_m_k,
        m.specific_heat_j_kg_k,
        m.solidus_k,
    ];
    let preset = match m.preset {
        Some(p) => Some(p),
        // No preset and no constant at all: the paper's A1100.
        None if explicit.iter().all(Option::is_none) => Some(WorkpiecePreset::A1100),
        None => None,
    };
    let (base, table): (Option<Workpiece>, Option<TabulatedThermal>) = match preset {
        Some(WorkpiecePreset::A1100) => (Some(materials::presets::a1100()), None),
        Some(WorkpiecePreset::Aa6061) => (
            Some(materials::presets::aa6061()),
            Some(materials::presets::aa6061_thermal()),
        ),
        Some(WorkpiecePreset::Aa7075) => (Some(materials::presets::aa7075()), None),
        None => (None, None),
    };
    // A constant from the scene, else the preset's, else an error naming the missing key.
    let get = |key: &'static str, v: Option<f64>, preset: Option<f64>, what: &str| {
        match v.or(preset) {
            Some(x) => finite_positive(key, x, what),
            None => Err(FswError::key(
                key,
                f64::NAN,
                format!(
                    "{what} is missing: without material.preset (\"A1100\", \"AA6061\" or \"AA7075\") give all of alpha_per_mpa, ln_a, n, q_j_per_mol, density_kg_m3, conductivity_w_m_k, specific_heat_j_kg_k and solidus_k"
                ),
            )),
        }
    };
    let f = base.as_ref().map(|w| *w.flow_stress());
    let th = base.as_ref().map(|w| *w.thermal());
    let alpha = get(
        "material.alpha_per_mpa",
        m.alpha_per_mpa,
        f.map(|f| f.alpha_per_mpa()),
        "the Sellars-Tegart alpha (1/MPa; A1100 0.045)",
    )?;
    let ln_a = match m.ln_a.or(f.map(|f| f.ln_a())) {
        Some(x) if x.is_finite() && x.abs() <= 200.0 => x,
        Some(x) => {
            return Err(FswError::key(
                "material.ln_a",
                x,
                "ln A (A in 1/s) must be finite with |ln A| <= 200 (A1100 24.67, AA6061 19.3)",
            ))
        }
        None => get(
            "material.ln_a",
            None,
            None,
            "ln A of the Sellars-Tegart law (A in 1/s)",
        )?,
    };
    let n = get(
        "material.n",
        m.n,
        f.map(|f| f.n()),
        "the Sellars-Tegart stress exponent n (A1100 5.66)",
    )?;
    let q = get(
        "material.q_j_per_mol",
        m.q_j_per_mol,
        f.map(|f| f.q()),
        "the activation energy Q (J/mol; A1100 158300)",
    )?;
    let flow = SellarsTegart::from_mpa(alpha, ln_a, n, q).map_err(|e| {
        FswError::key(
            "material.alpha_per_mpa",
            alpha,
            format!("the Sellars-Tegart constants are refused ({e}): check alpha_per_mpa, ln_a, n and q_j_per_mol"),
        )
    })?;
    let rho = get(
        "material.density_kg_m3",
        m.density_kg_m3,
        th.map(|t| t.density(293.0)),
        "the density (kg/m^3; aluminium about 2700)",
    )?;
    let k = get(
        "material.conductivity_w_m_k",
        m.conductivity_w_m_k,
        th.map(|t| t.conductivity(293.0)),
        "the thermal conductivity (W/(m K); A1100 234)",
    )?;
    let cp = get(
        "material.specific_heat_j_kg_k",
        m.specific_heat_j_kg_k,
        th.map(|t| t.specific_heat(293.0)),
        "the specific heat (J/(kg K); aluminium about 900)",
    )?;
    let solidus = get(
        "material.solidus_k",
        m.solidus_k,
        base.as_ref().map(Workpiece::solidus),
        "the solidus temperature (K; A1100 916)",
    )?;
    if solidus > 4000.0 {
        return Err(FswError::key(
            "material.solidus_k",
            solidus,
            "the solidus is in K and at most 4000 (aluminium alloys 750 to 920)",
        ));
    }
    let constant = ConstantThermal::new(rho, k, cp).map_err(|e| {
        FswError::key(
            "material.density_kg_m3",
            rho,
            format!("the thermal constants are refused: {e}"),
        )
    })?;
    let thermal_given = m.density_kg_m3.is_some()
        || m.conductivity_w_m_k.is_some()
        || m.specific_heat_j_kg_k.is_some();
    let workpiece_thermal = match (m.temperature_dependent, table) {
        (Some(true), None) => {
            return Err(FswError::key(
                "material.temperature_dependent",
                1.0,
                "only preset = \"AA6061\" has tabulated thermal properties: remove temperature_dependent or set it to false",
            ))
        }
        (Some(true), Some(_)) if thermal_given => {
            return Err(FswError::key(
                "material.temperature_dependent",
                1.0,
                "temperature-dependent properties come from the preset's table: remove density_kg_m3, conductivity_w_m_k and specific_heat_j_kg_k, or set temperature_dependent = false",
            ))
        }
        (Some(false), _) | (None, None) => ThermalLaw::Constant(constant),
        (None, Some(_)) if thermal_given => ThermalLaw::Constant(constant),
        (_, Some(t)) => ThermalLaw::Tabulated(t),
    };
    let beta = m.heat_fraction.unwrap_or(materials::DEFAULT_BETA);
    let heat_generation = HeatGeneration::new(beta).map_err(|_| {
        FswError::key(
            "material.heat_fraction",
            beta,
            "the share of the plastic work released as heat lies in [0, 1] (the paper: 0.9)",
        )
    })?;
    let preset_name = match preset {
        Some(WorkpiecePreset::A1100) => "A1100",
        Some(WorkpiecePreset::Aa6061) => "AA6061",
        Some(WorkpiecePreset::Aa7075) => "AA7075",
        None => "custom",
    };
    let workpiece_name = label("material.name", &m.name, preset_name)?;
    let workpiece = Workpiece::new("scene material", flow, constant, solidus).map_err(|e| {
        FswError::key(
            "material.solidus_k",
            solidus,
            format!("the workpiece is refused: {e}"),
        )
    })?;

    let t = tool.cloned().unwrap_or_default();
    let tool_base = match t.preset.unwrap_or(ToolPreset::PaperTool) {
        ToolPreset::PaperTool => materials::presets::paper_tool(),
        ToolPreset::H13 => materials::presets::h13_tool(),
    };
    let tb = *tool_base.thermal();
    let trho = finite_positive(
        "tool_material.density_kg_m3",
        t.density_kg_m3.unwrap_or(tb.density(293.0)),
        "the tool density (kg/m^3; tool steel about 7800)",
    )?;
    let tk = finite_positive(
        "tool_material.conductivity_w_m_k",
        t.conductivity_w_m_k.unwrap_or(tb.conductivity(293.0)),
        "the tool conductivity (W/(m K); H13 24.3)",
    )?;
    let tcp = finite_positive(
        "tool_material.specific_heat_j_kg_k",
        t.specific_heat_j_kg_k.unwrap_or(tb.specific_heat(293.0)),
        "the tool specific heat (J/(kg K); H13 460)",
    )?;
    let tool_thermal = ConstantThermal::new(trho, tk, tcp).map_err(|e| {
        FswError::key(
            "tool_material.density_kg_m3",
            trho,
            format!("the tool's thermal constants are refused: {e}"),
        )
    })?;
    Ok(SceneMaterials {
        workpiece_name,
        workpiece,
        workpiece_thermal,
        tool_name: label("tool_material.name", &t.name, tool_base.name())?,
        tool_thermal: ThermalLaw::Constant(tool_thermal),
        heat_generation,
    })
}

/// Materials of an FSW run: the workpiece's viscosity law and density, the thermal properties
/// of workpiece and tool (constant, evaluated at the ambient temperature) and the fraction of
/// plastic work turned into heat.
pub struct FswMaterials {
    /// Dynamic viscosity law `eta(epsdot, T)`, Pa s.
    pub viscosity: Box<dyn ViscosityModel + Send + Sync>,
    /// Workpiece density, kg/m^3.
    pub density: f64,
    /// Workpiece conductivity (W/(m K)) and volumetric heat capacity (J/(m^3 K)).
    pub workpiece_thermal: (f64, f64),
    /// Tool conductivity (W/(m K)) and volumetric heat capacity (J/(m^3 K)).
    pub tool_thermal: (f64, f64),
    /// Plastic heat `Q = beta sigma epsdot`.
    pub heat_generation: HeatGeneration,
}

impl std::fmt::Debug for FswMaterials {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FswMaterials")
            .field("density", &self.density)
            .field("workpiece_thermal", &self.workpiece_thermal)
            .field("tool_thermal", &self.tool_thermal)
            .field("heat_generation", &self.heat_generation)
            .finish_non_exhaustive()
    }
}

impl FswMaterials {
    /// The paper's materials (paper Tables 1-2; docs/materials.md): A1100 with the Sellars–Tegart viscosity and its
    /// documented regularisation, the paper's tool, `beta = 0.9`; properties at `ambient` (K).
    pub fn paper(ambient: f64) -> Self {
        use materials::ThermalProperties;
        let al = materials::presets::a1100();
        let tool = materials::presets::paper_tool();
        Self {
            viscosity: Box::new(al.plastic_viscosity()),
            density: al.thermal().density(ambient),
            workpiece_thermal: (
                al.thermal().conductivity(ambient),
                al.thermal().volumetric_heat_capacity(ambient),
            ),
            tool_thermal: (
                tool.thermal().conductivity(ambient),
                tool.thermal().volumetric_heat_capacity(ambient),
            ),
            heat_generation: HeatGeneration::default(),
        }
    }
}

#[cfg(test)]
mod tests;
