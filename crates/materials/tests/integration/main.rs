//! The integration tests of `materials`, in one test binary. Run one group with
//! `cargo test -p materials --release --test integration thermal`.

mod a1100_values;
mod errors;
mod heat;
mod properties;
mod thermal;
