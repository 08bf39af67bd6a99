//! The root package's integration tests, in one test binary: each module was a binary of its
//! own, and each binary linked the whole workspace and compiled its own copies of the generic
//! steps. One binary builds them once (on a clean 2-core machine this is minutes of the test
//! command). Run one group with `cargo test --release --test integration fsw_checks`.
//!
//! - [`bad_input`]: the CLI's refusals of bad scenes and arguments;
//! - [`coupled_shear_heating`]: the coupled shear-heating benchmark at reduced size;
//! - [`features`]: materials, phases, contact, probes, tracers, sweeps;
//! - [`fsw_checks`]: the physics checks of the FSW simulation (circular Couette, closure, thread);
//! - [`fsw_regularisation`]: the particle regularisation keys of the scenes;
//! - [`fsw_run`]: end-to-end runs and their outputs;
//! - [`pipeline`]: the MPS pipeline from lattice to linear solve;
//! - [`reliability`]: checkpoints, resume, interruption, atomic outputs.

mod common;

mod bad_input;
mod coupled_shear_heating;
mod features;
mod fsw_checks;
mod fsw_regularisation;
mod fsw_run;
mod pipeline;
mod reliability;
