//! The paper's future work (its conclusion), measured: each study is a scenario file under
//! `config/studies/`, a report section with its plot, and a test on its headline figure.

use std::path::PathBuf;

pub mod common;
pub mod disturbances;
pub mod feasibility;
pub mod heterogeneity;
pub mod leader_switch;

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

/// The studies by name, in report order.
pub const NAMES: [&str; 4] = [
    "disturbances",
    "heterogeneity",
    "leader_switch",
    "feasibility",
];

/// One study by name ([`NAMES`]); None for an unknown name.
pub fn run_named(
    ctx: &StudyContext,
    name: &str,
) -> Option<Result<crate::Section, crate::PaperError>> {
    Some(match name {
        "disturbances" => disturbances::run(ctx),
        "heterogeneity" => heterogeneity::run(ctx),
        "leader_switch" => leader_switch::run(ctx),
        "feasibility" => feasibility::run(ctx),
        _ => return None,
    })
}

/// Every study, in report order: one [`crate::Section`] each, figures written to `ctx.out`.
pub fn run_all(ctx: &StudyContext) -> Result<Vec<crate::Section>, crate::PaperError> {
    NAMES.iter().filter_map(|n| run_named(ctx, n)).collect()
}
