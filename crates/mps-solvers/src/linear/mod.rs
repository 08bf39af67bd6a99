//! Linear-solver layer: sparse matrices, assembly of MPS stencils with only the true unknowns,
//! and iterative (PCG, BiCGStab) and direct (faer sparse Cholesky) solvers.
//!
//! - [`CsrMatrix`] / [`CsrBuilder`]: square CSR storage with `u32` column indices, deterministic
//!   row-parallel `y = A x`, value refill on an unchanged pattern, symmetry check, conversion to
//!   faer.
//! - [`assemble`] with an [`UnknownMap`]: rows only for the unknowns; Dirichlet particles (known
//!   values such as free-surface pressure or prescribed wall velocity) go to the right-hand side,
//!   never as identity rows.
//! - [`LinearOperator`]: what the Krylov solvers need (`y = A x`, dimension, optional diagonal),
//!   implemented by [`CsrMatrix`] and by [`MatrixFreeOperator`].
//! - [`LinearSolver`]: [`Pcg`] with [`Jacobi`] or [`Ic0`], [`BiCgStab`] with [`Jacobi`],
//!   [`DirectCholesky`]; all take the caller's `x` as warm start, return [`SolveStats`] and report
//!   failures as [`SolverError`].
//! - [`dot`]: reductions with a fixed summation tree, so every solver gives bitwise identical
//!   results for any number of rayon threads.
//!
//! ```
//! use mps_solvers::linear::{CsrMatrix, LinearSolver, Pcg, SolverSettings};
//!
//! // 1-D Laplacian with Dirichlet ends folded into the right-hand side.
//! let n = 100;
//! let a = CsrMatrix::from_row_fn(n, |i| {
//!     let mut off = Vec::new();
//!     if i > 0 { off.push((i - 1, -1.0)); }
//!     if i + 1 < n { off.push((i + 1, -1.0)); }
//!     (2.0, off)
//! })?;
//! let b = vec![1.0; n];
//! let mut x = vec![0.0; n]; // warm start
//! let stats = Pcg::jacobi(SolverSettings::default()).solve(&a, &b, &mut x)?;
//! assert!(stats.relative_residual <= 1e-8);
//! # Ok::<(), mps_solvers::linear::SolverError>(())
//! ```

/// The constructors of a Krylov solver type `$solver<P>` by preconditioner: `jacobi` (Jacobi),
/// `plain` (none) and, with `ic0` listed, `ic0` (IC(0), which needs an assembled
/// [`CsrMatrix`]); `$method` names the method in their docs.
macro_rules! preconditioned_constructors {
    ($solver:ident, $method:literal $(, $ic0:ident)?) => {
        impl $solver<Jacobi> {
            #[doc = concat!("Jacobi-preconditioned ", $method, ".")]
            pub fn jacobi(settings: SolverSettings) -> Self {
                Self::new(settings, Jacobi::new())
            }
        }
        impl $solver<Identity> {
            #[doc = concat!("Unpreconditioned ", $method, ".")]
            pub fn plain(settings: SolverSettings) -> Self {
                Self::new(settings, Identity::default())
            }
        }
        $(
            impl $solver<Ic0> {
                #[doc = concat!("IC(0)-preconditioned ", $method, " (needs an assembled [`CsrMatrix`](crate::linear::CsrMatrix)).")]
                pub fn $ic0(settings: SolverSettings) -> Self {
                    Self::new(settings, Ic0::new())
                }
            }
        )?
    };
}

mod assemble;
mod bicgstab;
mod csr;
mod direct;
pub mod dot;
mod error;
mod ic0;
mod kind;
mod multi;
mod operator;
pub mod partition;
mod pcg;
mod precond;
mod reuse;
mod row_dot;
mod solver;
mod stats;
mod stencil_system;

pub use assemble::{assemble, dirichlet_rhs, reassemble, UnknownMap};
pub use bicgstab::BiCgStab;
pub use csr::{CsrBuilder, CsrMatrix};
pub use direct::DirectCholesky;
pub use error::{BreakdownKind, SolverError};
pub use ic0::Ic0;
pub use kind::{make_solver, SolverKind};
pub use operator::{LinearOperator, MatrixFreeOperator};
pub use partition::{RowGroups, SlabPartition};
pub use pcg::Pcg;
pub use precond::{Identity, Jacobi, Preconditioner};
pub(crate) use reuse::SetupReuse;
pub use solver::LinearSolver;
pub use stats::{SolveStats, SolverSettings};
pub use stencil_system::{assemble_central_stencil, assemble_stencil, KnownValues, StencilRows};
