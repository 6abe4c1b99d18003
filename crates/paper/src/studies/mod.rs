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

/// Every study, in report order: one [`crate::Section`] each, figures written to `ctx.out`.
pub fn run_all(ctx: &StudyContext) -> Result<Vec<crate::Section>, crate::PaperError> {
    // Filled in by the studies' modules (disturbances, feasible parameters, heterogeneity,
    // leader switching) as they land.
    let _ = ctx;
    Ok(Vec::new())
}
