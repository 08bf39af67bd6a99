//! The integration tests of `mps-kernels`, in one test binary. Run one group with
//! `cargo test -p mps-kernels --release --test integration operators`.

mod neighbor_search;
mod operators;
