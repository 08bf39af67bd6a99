//! What one coupled step reports: the MPS step, the heat step, the tool loads and the stage
//! timings.

use super::ToolLoads;
use mps_solvers::heat::HeatStats;
use mps_solvers::StepReport;

/// What one coupled step did.
#[derive(Debug, Clone, PartialEq)]
pub struct FswStepReport {
    /// The MPS step (time, solver statistics).
    pub mps: StepReport,
    /// The heat step, when heat is on.
    pub heat: Option<HeatStats>,
    /// Loads of the tool on the workpiece.
    pub loads: ToolLoads,
    /// Viscous dissipation `sum_i s_i 3 eta_i epsdot_i^2 V` (W): workpiece particles
    /// (`s_i = 1`) and the half cells of the first wall layer (`s_i = 1/2`, see the
    /// [module docs](crate::simulation)).
    pub dissipation: f64,
    /// The first wall layer's share of [`dissipation`](Self::dissipation) (W).
    pub interface_dissipation: f64,
    /// [`dissipation`](Self::dissipation) with the strain rate of the viscous prediction `u*`
    /// instead of that of `u^{k+1}` (W): computed on the steps with the energy audit on
    /// ([`FswSimulation::set_energy_audit`](crate::simulation::FswSimulation::set_energy_audit)),
    /// `None` on the others. In the 2-D plan view it closes the balance with `omega M` that
    /// `dissipation` misses by about 20 % (docs/fsw.md).
    pub prediction_dissipation: Option<f64>,
    /// Plastic heat released `sum_i Q_i V` (W; 0 with heat off).
    pub plastic_heat: f64,
    /// Conduction from the workpiece into the tool `sum_{i tool, j not} a_ij (T_j - T_i) V` (W).
    pub heat_into_tool: f64,
    /// Contact heat released in the tool's first layer (its share of the interface
    /// dissipation, see the [module docs](crate::simulation)) (W). The tool gains
    /// `heat_into_tool + tool_contact_heat` minus its own convective loss.
    pub tool_contact_heat: f64,
    /// Convective loss to air and backing plate (W).
    pub heat_to_air: f64,
    /// Highest temperature (K).
    pub peak_temperature: f64,
    /// Wall-clock seconds of the coupled stages (benchmarks only).
    pub stages: FswStageSeconds,
}

/// Wall-clock seconds of the stages of one coupled step (for benchmarks; not part of the
/// results).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FswStageSeconds {
    /// Velocity gradient, strain rate and viscosity at the new positions.
    pub viscosity: f64,
    /// Dissipation shares and sums.
    pub dissipation: f64,
    /// Tool loads.
    pub loads: f64,
    /// Heat step (sources, convection flags, conduction, the tool's share).
    pub heat: f64,
}
