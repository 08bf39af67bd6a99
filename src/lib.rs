//! # mps-fsw
//!
//! Facade over the workspace: the MPS particle method ([`mps_kernels`], [`mps_solvers`]),
//! constitutive laws ([`materials`]) and the friction stir welding scene with its outputs
//! ([`fsw_case`]). [`output`] and [`plot`] re-export the output helpers the examples share.
#![warn(missing_docs)]

pub use fsw_case;
pub use materials;
pub use mps_io;
pub use mps_kernels;
pub use mps_solvers;

pub use fsw_case::output;
pub use fsw_case::output::chart as plot;
