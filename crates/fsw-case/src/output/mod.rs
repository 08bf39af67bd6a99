//! Run outputs: the atomic files, VTU/PVD frames, CSV series, charts and section pictures of
//! the `mps-io` crate (re-exported here), and the FSW tracer pictures ([`tracer`]).

pub use mps_io::*;
pub use mps_io::{atomic, chart, section, series, vtu};
pub mod tracer;
