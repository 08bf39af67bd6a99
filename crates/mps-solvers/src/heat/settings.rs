//! The heat solve's settings, time schemes and energy accounting types.

use super::*;

/// Time discretisation of the heat equation (see the [module docs](crate::heat)).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum TimeScheme {
    /// Forward Euler (`theta = 0`), first order, conditionally stable: refused beyond
    /// [`HeatSettings::stability_limit`].
    ForwardEuler,
    /// Backward Euler (`theta = 1`), first order, unconditionally stable and monotone.
    BackwardEuler,
    /// Crank-Nicolson (`theta = 1/2`), second order, unconditionally stable but not monotone for
    /// `nu > 1` (stiff modes decay with an alternating sign).
    CrankNicolson,
}

impl TimeScheme {
    /// Implicitness `theta` of the scheme: 0, 1 or 1/2.
    pub fn theta(self) -> f64 {
        match self {
            Self::ForwardEuler => 0.0,
            Self::BackwardEuler => 1.0,
            Self::CrankNicolson => 0.5,
        }
    }

    /// Short name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::ForwardEuler => "forward Euler",
            Self::BackwardEuler => "backward Euler",
            Self::CrankNicolson => "Crank-Nicolson",
        }
    }
}

/// Settings of a [`HeatSolver`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeatSettings {
    /// Time scheme.
    pub scheme: TimeScheme,
    /// Bound on the explicit step number `nu = dt max_i (S_i + g_i)/C_i`. Default `1` (the
    /// monotone limit, which also guarantees stability, see the [module docs](crate::heat)); must lie in
    /// `(0, 2]`. Above 1 a step is not monotone and may be unstable (on the 2-D lattice with
    /// `r_e = 2.1 l0` from about 1.5).
    pub stability_limit: f64,
    /// Refuse explicit steps with `nu > stability_limit` ([`HeatError::StabilityLimit`]).
    /// Default `true`; switching it off is for demonstrations of the blow-up only.
    pub enforce_stability: bool,
    /// Linear solver of the implicit schemes. Default [`SolverKind::PcgIc0`].
    pub solver: SolverKind,
    /// Settings of the linear solver of the implicit schemes. Default: relative tolerance
    /// `1e-10` on the increment system, at most 10 000 iterations.
    pub linear: SolverSettings,
}

impl HeatSettings {
    /// Defaults with the given scheme.
    pub fn new(scheme: TimeScheme) -> Self {
        Self {
            scheme,
            stability_limit: 1.0,
            enforce_stability: true,
            solver: SolverKind::PcgIc0,
            linear: SolverSettings::with_relative_tolerance(1e-10),
        }
    }
}

impl Default for HeatSettings {
    /// Backward Euler with the defaults of [`HeatSettings::new`].
    fn default() -> Self {
        Self::new(TimeScheme::BackwardEuler)
    }
}

/// Energy terms of one step, J (`V = l0^D`; in 2-D per `l0` of depth).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepEnergy {
    /// Heat released by the volumetric source, `dt V sum_i Q_i` (unknown particles).
    pub source: f64,
    /// Heat lost to the ambient by convection, `dt V sum_i g_i (T_i^theta - T_inf)`.
    pub convection_loss: f64,
    /// Heat that entered through fixed-temperature particles,
    /// `dt V sum_{i unknown, j fixed} a_ij (T_j - T_i^theta)`.
    pub fixed_inflow: f64,
    /// Change of the stored energy of the unknown particles, `V sum_i C_i (T_i^{n+1} - T_i^n)`.
    pub change: f64,
}

impl StepEnergy {
    /// `change - (source - convection_loss + fixed_inflow)`: zero up to rounding for the
    /// explicit scheme, up to the linear-solver residual for the implicit ones.
    pub fn imbalance(&self) -> f64 {
        self.change - (self.source - self.convection_loss + self.fixed_inflow)
    }
}

/// Cumulative energy terms since the solver was built (or [`HeatSolver::reset_ledger`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyLedger {
    /// Steps taken.
    pub steps: usize,
    /// Simulated time, s.
    pub time: f64,
    /// Sum of [`StepEnergy`] over the steps, J.
    pub energy: StepEnergy,
}

/// Statistics of one heat step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeatStats {
    /// Scheme used.
    pub scheme: TimeScheme,
    /// Step number `nu = dt max_i (S_i + g_i)/C_i` of this step (the explicit limit's measure;
    /// informative for the implicit schemes).
    pub stability_number: f64,
    /// Linear-solver iterations (0 for forward Euler).
    pub iterations: usize,
    /// Final relative residual of the implicit solve (0 for forward Euler).
    pub relative_residual: f64,
    /// Wall-clock seconds of the whole step.
    pub seconds: f64,
    /// Energy terms of the step.
    pub energy: StepEnergy,
    /// Conduction at `T^n` from the unmarked into the marked particles of
    /// [`HeatSolver::set_tally`], `sum_{i marked, j not} a_ij (T_j - T_i) V` (W; W/m in 2-D;
    /// 0 without a tally).
    pub tally_inflow: f64,
    /// Whether an implicit step reused the previous step's matrix and preconditioner (nothing
    /// it depends on changed: positions, neighbour list, `dt`, conductivities, heat capacities,
    /// convection coefficients, fixed flags). Always `false` for forward Euler.
    pub matrix_reused: bool,
}
