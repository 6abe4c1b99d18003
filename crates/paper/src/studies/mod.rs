//! The paper's future work (its conclusion), measured: each study is a scenario file under
//! `config/studies/`, a report section with its plot, and a test on its headline figure.

use std::path::PathBuf;

/// Where and how a study runs.
#[derive(Debug, Clone)]
pub struct StudyContext {
    /// The report's folder: a study writes its PNGs (and any CSV) here.
    pub out: PathBuf,
    /// Worker threads for its runs.
    pub jobs: usize,
    /// The repository's `config/` folder (scenario files).
    pub config_dir: PathBuf,
}
