use std::path::PathBuf;

/// Everything that can go wrong while turning data into a PNG.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// A required collection is empty (e.g. no agents, no samples).
    #[error("{what}: no data")]
    Empty {
        /// Which input was empty.
        what: String,
    },
    /// Two collections that must be parallel have different lengths.
    #[error("{what}: length mismatch, expected {expected}, got {got}")]
    LengthMismatch {
        /// Which input is inconsistent.
        what: String,
        /// Length implied by the reference collection.
        expected: usize,
        /// Length actually found.
        got: usize,
    },
    /// Data is present but every sample is NaN/inf, so there is nothing to draw.
    #[error("{what}: no finite values to plot")]
    NoFiniteData {
        /// Which input had no finite values.
        what: String,
    },
    /// Input is structurally wrong in another way (unsorted grid, bad style...).
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// The embedded font could not be registered with plotters.
    #[error("font setup failed: {0}")]
    Font(String),
    /// plotters reported a drawing failure (or panicked internally).
    #[error("drawing failed: {0}")]
    Draw(String),
    /// PNG encoding failed.
    #[error("PNG encoding failed: {0}")]
    Encode(#[from] png::EncodingError),
    /// Writing the output file failed.
    #[error("writing {path}: {source}")]
    Io {
        /// File (or directory) being written.
        path: PathBuf,
        /// Underlying I/O error.
        #[source]
        source: std::io::Error,
    },
}

pub(crate) type Result<T> = std::result::Result<T, PlotError>;

/// Converts any plotters error (they all implement Display) into ours.
pub(crate) fn draw_err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}
