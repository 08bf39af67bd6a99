//! The integration tests of `mps-solvers`, in one test binary (one link and one copy of the
//! generic steps instead of eight). Run one group with
//! `cargo test -p mps-solvers --release --test integration viscous`.

mod common;

mod closed_domain;
mod heat_analytic;
mod heat_conservation;
mod linear_errors;
mod linear_solvers;
mod semi_implicit;
mod shifting;
mod split_projection;
mod step_parts;
mod taylor_green;
mod viscous;
mod viscous_pairs;
