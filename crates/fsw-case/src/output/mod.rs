//! Run outputs, every file written atomically (write a temporary sibling, then rename):
//! VTU/PVD particle files for ParaView, PNG charts and cross-section pictures with a bundled
//! font, CSV time series.

pub mod atomic;
pub mod chart;
pub mod section;
pub mod series;
pub mod tracer;
pub mod vtu;

pub use atomic::{temporary_sibling, write_atomic};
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
