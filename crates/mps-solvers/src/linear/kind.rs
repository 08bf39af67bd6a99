//! One name for the choice of a linear solver, shared by the viscous, pressure and heat solves.

use super::{DirectCholesky, LinearSolver, Pcg, SolverSettings};

/// Which linear solver a solve uses. The viscous prediction
/// ([`ImplicitViscosity`](crate::ImplicitViscosity)), the pressure Poisson equation and the
/// implicit heat schemes ([`HeatSettings::solver`](crate::heat::HeatSettings::solver)) all take
/// one; [`make_solver`] builds it. In a scene file (with the `serde` feature) the names are
/// `"pcg_jacobi"`, `"pcg_ic0"` and `"direct"`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum SolverKind {
    /// Conjugate gradient with the Jacobi preconditioner (free set-up; the default, suited to
    /// the strongly diagonally dominant viscous matrix at moderate `nu dt / l0^2`).
    #[default]
    PcgJacobi,
    /// Conjugate gradient with the incomplete Cholesky factor IC(0) (fewer iterations on
    /// Poisson-like matrices and at large `nu dt / l0^2`).
    PcgIc0,
    /// faer's sparse Cholesky factorisation (2-D and small systems; the reference).
    Direct,
}

impl SolverKind {
    /// The solver's name as a scene file spells it.
    pub fn name(self) -> &'static str {
        match self {
            Self::PcgJacobi => "pcg_jacobi",
            Self::PcgIc0 => "pcg_ic0",
            Self::Direct => "direct",
        }
    }
}

/// A boxed solver of `kind` with `settings` (the relative tolerance and iteration limit of the
/// iterative solvers).
pub fn make_solver(kind: SolverKind, settings: SolverSettings) -> Box<dyn LinearSolver + Send> {
    match kind {
        SolverKind::PcgJacobi => Box::new(Pcg::jacobi(settings)),
        SolverKind::PcgIc0 => Box::new(Pcg::ic0(settings)),
        SolverKind::Direct => Box::new(DirectCholesky::new(settings)),
    }
}
