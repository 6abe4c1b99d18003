//! The one controller's robustness (issue 23, beyond the paper): the matrix of starts of
//! [`sim::robustness`] flown on testbed5's drones over seeds 1–12, each target of the issue a
//! measured claim, the family table the section's body. Also written whole to
//! `ROBUSTNESS.md` and `runs.csv` in the report's folder.

use crate::report::{Claim, Section, Verdict};
use crate::{PaperError, StudyContext};
use sim::robustness::{run_and_write, standard_families, to_markdown};
use sim::sweep::scenario_with;

/// The seeds of the matrix (issue 23: 1–12 at least).
const SEEDS: std::ops::RangeInclusive<u64> = 1..=12;

pub(crate) fn section(ctx: &StudyContext) -> Result<Section, PaperError> {
    let path = ctx.config_dir.join("testbed5.yaml");
    let text = std::fs::read_to_string(&path).map_err(|source| PaperError::Io {
        path: path.clone(),
        source,
    })?;
    let base = scenario_with(&text, &path, &[], 1)?.file;
    let families = standard_families();
    let seeds: Vec<u64> = SEEDS.collect();
    let command = "anseroids robustness config/testbed5.yaml --seeds 1..12";
    let (rows, checks) = run_and_write(&base, command, &families, &seeds, ctx.jobs, &ctx.out)
        .map_err(|e| PaperError::Run {
            what: "the robustness matrix".into(),
            reason: e.to_string(),
        })?;
    let runs: usize = rows.iter().map(|r| r.runs).sum();
    let formed: usize = rows.iter().map(|r| r.formed).sum();
    let claims = checks
        .iter()
        .enumerate()
        .map(|(k, c)| Claim {
            id: format!("robustness.{k}"),
            claim: format!("{}: {}", c.measure, c.target),
            paper: "–".into(),
            ours: if c.met {
                "met in every family".into()
            } else {
                format!("short: {}", c.short.join("; "))
            },
            command: command.into(),
            verdict: Verdict::Measured,
        })
        .collect();
    Ok(Section {
        id: "robustness".into(),
        title: "Beyond the paper: one controller for every fleet (issue 23)".into(),
        body: format!(
            "The one controller (the defaults every file gets, docs/model.md) flown from every \
             start a lab uses: {} families (lines of 2–50 drones 0.5 m apart, other spacings, \
             take-off grids, scattered drones; clean, with 5 mm / 20 ms perception, with a \
             drone leaving and one joining) × seeds 1–12, on testbed5's drones. {formed} of \
             {runs} runs end formed (one V or echelon up to 15 drones; 90 % seated beyond). \
             The whole table and every run: `ROBUSTNESS.md`, `runs.csv`.\n\n{}",
            rows.len(),
            to_markdown(&rows)
        ),
        claims,
        figures: Vec::new(),
    })
}
