//! The paper regenerated: each of its results (the sections of [`sections`]) and each study of
//! its future work ([`studies`]) measured by the offline simulator and written as one report
//! ([`report::Report`]: `REPORT.md`, `report.json` and the PNGs) by `anseroids reproduce`.
//!
//! Every claim that a scenario test guards (`crates/sim/tests/scenarios.rs`) takes its verdict
//! from the same check in [`sim::checks`] ([`GUARDED`] lists them), so the report and the tests
//! agree by construction.

mod flocks;
mod lemmas;
mod pair;
pub mod render;
pub mod report;
mod robustness;
mod runs;
pub mod studies;

pub use report::{Claim, Report, Section, Verdict};
pub use studies::StudyContext;

use std::time::Instant;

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
    /// A scenario file with the report's overrides applied is invalid.
    #[error(transparent)]
    Sweep(#[from] sim::sweep::SweepError),
    /// A run of the report's pool failed (its error text: the pool runs on threads).
    #[error("simulating {what}: {reason}")]
    Run { what: String, reason: String },
    /// A parameter file whose model is invalid.
    #[error("{what}: {source}")]
    Model {
        what: String,
        #[source]
        source: model::ModelError,
    },
}

impl PaperError {
    pub(crate) fn figure(path: &std::path::Path, e: impl std::fmt::Display) -> Self {
        PaperError::Figure {
            path: path.to_path_buf(),
            reason: e.to_string(),
        }
    }
}

/// The claims a scenario test asserts with the same check, and that test: the report's
/// verdict for each is `reproduced` or `departs` exactly when the test passes.
pub const GUARDED: &[(&str, &str)] = &[
    (
        "pair.equilibrium",
        "scenarios.rs: pair_settles_into_theorem_two_equilibrium_with_table_one_costs",
    ),
    (
        "table1.rear_over_front",
        "scenarios.rs: pair_settles_into_theorem_two_equilibrium_with_table_one_costs",
    ),
    (
        "v5_approx.kept",
        "scenarios.rs: an_approximate_v_is_kept_with_every_follower_in_a_wake_seat",
    ),
    (
        "testbed5.edges",
        "scenarios.rs: testbed5_edges_fall_back_first_then_a_v_forms",
    ),
    (
        "testbed5.v",
        "scenarios.rs: testbed5_edges_fall_back_first_then_a_v_forms",
    ),
    (
        "flock11.edges",
        "scenarios.rs: flock11_edges_fall_back_first_then_a_v_forms_behind_the_centre",
    ),
    (
        "flock11.v",
        "scenarios.rs: flock11_edges_fall_back_first_then_a_v_forms_behind_the_centre",
    ),
    (
        "seeds.testbed5",
        "scenarios.rs: the_v_forms_from_most_perturbed_lines_and_the_followers_keep_pace",
    ),
    (
        "seeds.flock11",
        "scenarios.rs: the_v_forms_from_most_perturbed_lines_and_the_followers_keep_pace",
    ),
    (
        "seeds.testbed5_soon",
        "scenarios.rs: testbed5_v_forms_within_five_seconds_of_the_start",
    ),
];

/// The paper's results, in report order (no studies): every run on `ctx.jobs` threads, every
/// PNG written under `ctx.out`.
pub fn sections(ctx: &StudyContext) -> Result<Vec<Section>, PaperError> {
    std::fs::create_dir_all(&ctx.out).map_err(|source| PaperError::Io {
        path: ctx.out.clone(),
        source,
    })?;
    let runs = runs::Runs::run(ctx)?;
    let mut out = vec![
        lemmas::fig1(ctx, &runs)?,
        lemmas::figs2_3_and_lemmas(ctx, &runs)?,
    ];
    out.extend(pair::sections(ctx, &runs)?);
    out.extend(flocks::sections(ctx, &runs)?);
    Ok(out)
}

/// The whole reproduction: [`sections`], the one controller's robustness matrix, then
/// [`studies::run_all`], timed.
pub fn reproduce(ctx: &StudyContext) -> Result<Report, PaperError> {
    let t0 = Instant::now();
    let mut all = sections(ctx)?;
    all.push(robustness::section(ctx)?);
    all.extend(studies::run_all(ctx)?);
    Ok(Report {
        sections: all,
        elapsed_s: t0.elapsed().as_secs_f64(),
    })
}
