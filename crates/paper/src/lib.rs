//! The paper regenerated: each of its results ([`claims`]) and each study of its future work
//! ([`studies`]) measured by the offline simulator and written as one report
//! ([`report::Report`]: `REPORT.md`, `report.json` and the PNGs) by `anseroids reproduce`.

pub mod report;
pub mod studies;

pub use report::{Claim, Report, Section, Verdict};

/// Why a reproduction could not be written (a scenario that failed to load or run, a figure
/// or file that could not be written). A claim that is not reproduced is a [`Verdict`], not
/// an error.
#[derive(Debug, thiserror::Error)]
pub enum PaperError {
    #[error(transparent)]
    Config(#[from] model::config::ConfigError),
    #[error("simulating {what}: {source}")]
    Sim {
        what: String,
        #[source]
        source: sim::SimError,
    },
    #[error("writing {path}: {source}")]
    Io {
        path: std::path::PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("figure {path}: {reason}")]
    Figure {
        path: std::path::PathBuf,
        reason: String,
    },
}
