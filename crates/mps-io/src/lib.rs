//! Output files of MPS simulations, each written atomically (a temporary sibling, then a
//! rename: a failed run never leaves a half-written file):
//!
//! - [`vtu`]: VTU particle frames and the PVD time index for ParaView, and a reader for the
//!   frames it writes;
//! - [`series`]: CSV time series, one row per output step;
//! - [`atomic`]: the atomic write itself;
//! - with the `plot` feature (default): [`chart`], PNG line charts with a bundled font, and
//!   [`section`], PNG pictures of a plane through a particle cloud coloured by a field.
//!
//! A solver that embeds `mps-kernels` and `mps-solvers` pulls neither this crate nor plotting;
//! one that wants the files without the pictures uses `default-features = false`.
#![warn(missing_docs)]

pub mod atomic;
#[cfg(feature = "plot")]
pub mod chart;
#[cfg(feature = "plot")]
pub mod section;
pub mod series;
pub mod vtu;

pub use atomic::{temporary_sibling, write_atomic, write_output};
#[cfg(feature = "plot")]
pub use section::{
    render_section, ColourMap, SectionFill, SectionImage, SectionPlane, SectionSamples,
    HOLE_RADIUS_OVER_L0,
};
pub use series::TimeSeries;
pub use vtu::{read_frame, FrameData, ParticleFrame, PvdIndex};

/// Output failures.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// Writing a file failed.
    #[error("could not write {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The drawing backend failed.
    #[error("could not draw {path}: {message}")]
    Draw {
        /// Output file.
        path: String,
        /// Backend message.
        message: String,
    },
    /// A file read back is not in the expected layout.
    #[error("could not read {path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A chart without any finite data point to plot.
    #[error("chart {0} has no finite data to plot (on a log axis: no positive data)")]
    NoData(String),
    /// A field with a different length than the positions.
    #[error(
        "field {field} has {found} values for {expected} particles: pass one value per particle"
    )]
    LengthMismatch {
        /// Field name.
        field: String,
        /// Number of particles.
        expected: usize,
        /// Length found.
        found: usize,
    },
}
