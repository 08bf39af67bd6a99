//! # mps-kernels
//!
//! The building blocks of the MPS (Moving Particle Semi-implicit) particle method
//! (Koshizuka & Oka 1996), for `D = 2` and `D = 3` from one generic source:
//!
//! - [`weight`]: weight functions `w(r)` behind [`WeightFunction`];
//! - [`lattice`]: regular lattices and the reference constants `n0`, `lambda`;
//! - [`neighbor`]: a parallel cell-linked-list search producing a compact (CSR)
//!   [`NeighborList`], a locality [`Permutation`], and a skinned [`VerletNeighbors`] list that
//!   rebuilds only when particles have moved far enough; optional [`periodic`] boxes
//!   ([`PeriodicBox`]: wrapped cells, minimum-image pairs);
//! - [`density`]: number density `n_i`;
//! - [`gradient`](mod@gradient): gradient schemes behind [`GradientScheme`] (standard, minimum-value,
//!   corrected, least squares);
//! - [`laplacian`](mod@laplacian): Laplacian schemes behind [`LaplacianScheme`] (standard, variable
//!   coefficient with harmonic means, least squares) and their assembled [`Stencil`]s;
//! - [`vector_ops`]: divergence, velocity gradient, strain rate, equivalent strain rate.
//!
//! All quantities are SI. Operators run in parallel with rayon and are deterministic: every
//! row is computed by one task in a fixed order, so the thread count never changes a result.
//!
//! ```
//! use mps_kernels::*;
//! use nalgebra::Vector2;
//! let l0 = 1e-3;
//! let pos = regular_lattice::<2>([20, 20], l0, Vector2::zeros()).unwrap();
//! let re = 2.1 * l0;
//! let list = NeighborSearch::<2>::new(re).unwrap().build(&pos).unwrap();
//! let consts = LatticeConstants::compute::<2, _>(&InverseDistance, re, l0).unwrap();
//! let ctx = OperatorContext::new(&pos, &list, InverseDistance, re, consts).unwrap();
//! let phi: Vec<f64> = pos.iter().map(|p| p.x * p.x).collect();
//! let mut lap = vec![0.0; pos.len()];
//! laplacian(&ctx, &StandardLaplacian, &phi, &mut lap).unwrap();
//! assert!((lap[210] - 2.0).abs() < 1e-9); // an interior particle
//! ```
#![warn(missing_docs)]

pub mod context;
pub mod density;
pub mod error;
pub mod gradient;
pub mod laplacian;
pub mod lattice;
mod least_squares;
pub mod neighbor;
pub mod periodic;
pub mod permutation;
pub mod pieces;
mod select;
pub mod stencil;
pub mod vector_ops;
pub mod verlet;
pub mod weight;

pub use context::{OperatorContext, Pair};
pub use density::number_density;
pub use error::KernelError;
pub use gradient::{
    gradient, CorrectedGradient, GradientScheme, LeastSquaresGradient, MinimumValue,
    StandardGradient,
};
pub use laplacian::{
    assemble_laplacian, harmonic_mean, laplacian, LaplacianScheme, LeastSquaresLaplacian,
    StandardLaplacian, VariableCoefficientLaplacian,
};
pub use lattice::{regular_lattice, LatticeConstants};
pub use neighbor::{brute_force_neighbors, NeighborList, NeighborSearch};
pub use periodic::PeriodicBox;
pub use permutation::Permutation;
pub use stencil::{Stencil, StencilRow};
pub use vector_ops::{
    divergence, divergence_where, equivalent_strain_rate, equivalent_strain_rates, strain_rate,
    velocity_gradient, velocity_gradient_where,
};
pub use verlet::{filter_within, VerletNeighbors};
pub use weight::{InverseDistance, Quadratic, WeightFunction, WendlandC2};

/// 2-D vector alias.
pub type Vec2 = nalgebra::Vector2<f64>;
/// 3-D vector alias.
pub type Vec3 = nalgebra::Vector3<f64>;
