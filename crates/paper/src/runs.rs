//! Every simulation the report needs, run once in one pool on every core
//! ([`sim::sweep::run_each`]): the four scenarios of the paper over seeds 1–12, as shipped and
//! with the paper's own formulation.

use crate::{PaperError, StudyContext};
use sim::run::RunResult;
use sim::sweep::{run_each, scenario_with, Job};
use sim::Scenario;
use std::path::PathBuf;

/// The paper's scenarios, as the files in `config/` name them.
pub(crate) const SCENARIOS: [&str; 4] = ["flock11", "testbed5", "v5_approx", "pair"];
/// The seeds of every rate claim (the scenario tests use the same).
pub(crate) const SEEDS: std::ops::RangeInclusive<u64> = 1..=12;

/// How a scenario is flown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Method {
    /// The file as shipped (ours: linearised constraint; the line-abreast files add ρ < 0, a
    /// speed-change bound, a look-ahead and a seat target).
    Shipped,
    /// The paper's own formulation: Problem 1 on the exact next-state constraint, ρ = 0, one
    /// step, the paper's unicycle (no speed-change bound), every wake in E, and none of ours
    /// (seat target, seat seeking, heading hold, separation rows; the band of ±0.2 rad).
    Paper,
}

/// The overrides that turn a file into [`Method::Paper`]. The exact KKT solver
/// (`active_set`) answers each SQP subproblem as Clarabel does (to 1e-5), ~35× faster.
pub(crate) const PAPER_METHOD: &[(&str, &str)] = &[
    ("controller.constraint", "next_state"),
    ("controller.rho", "0"),
    ("params.accel_max", "null"),
    ("controller.seat_target", "null"),
    ("controller.horizon_s", "null"),
    ("controller.solver", "active_set"),
    ("controller.epsilon", "0.2"),
    ("controller.seat_seeking", "null"),
    ("controller.heading_hold_s", "null"),
    ("controller.separation", "null"),
];

impl Method {
    fn setting(self) -> Vec<(String, String)> {
        match self {
            Method::Shipped => Vec::new(),
            Method::Paper => PAPER_METHOD
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
        }
    }
}

/// `config/<name>.yaml`, as the report's commands write it.
pub(crate) fn file_arg(name: &str) -> String {
    format!("config/{name}.yaml")
}

/// The command that reruns `name` over seeds 1–12 with `method`.
pub(crate) fn sweep_command(name: &str, method: Method) -> String {
    let mut c = format!("anseroids sweep {} --seeds 1..12", file_arg(name));
    if method == Method::Paper {
        for (k, v) in PAPER_METHOD {
            c += &format!(" --set {k}={v}");
        }
    }
    c
}

/// The command that reruns one seed of `name` as shipped, figures included.
pub(crate) fn sim_command(name: &str) -> String {
    format!("anseroids sim {} --out runs/{name}", file_arg(name))
}

struct Done {
    name: &'static str,
    method: Method,
    seed: u64,
    result: RunResult,
}

/// Every run, kept whole (trajectory rows too: ~1 MB for flock11).
pub(crate) struct Runs {
    shipped: Vec<(&'static str, Scenario)>,
    done: Vec<Done>,
}

impl Runs {
    pub(crate) fn run(ctx: &StudyContext) -> Result<Self, PaperError> {
        let mut shipped = Vec::new();
        let mut jobs = Vec::new();
        let mut tags = Vec::new();
        // Largest first (the list is in that order, the paper's method before the shipped
        // one), so no long run starts last.
        for name in SCENARIOS {
            let path: PathBuf = ctx.config_dir.join(format!("{name}.yaml"));
            let text = std::fs::read_to_string(&path).map_err(|source| {
                PaperError::Config(model::config::ConfigError::Io {
                    file: path.clone(),
                    source,
                })
            })?;
            shipped.push((name, Scenario::from_yaml(&text, &path)?));
            for method in [Method::Paper, Method::Shipped] {
                let setting = method.setting();
                for seed in SEEDS {
                    jobs.push(Job {
                        setting: sim::sweep::label(&setting),
                        seed,
                        scenario: scenario_with(&text, &path, &setting, seed)?,
                    });
                    tags.push((name, method, seed));
                }
            }
        }
        let results = run_each(&jobs, ctx.jobs, &|_, r| r);
        let mut done = Vec::with_capacity(results.len());
        for ((name, method, seed), r) in tags.into_iter().zip(results) {
            let result = r.map_err(|reason| PaperError::Run {
                what: format!("{} seed {seed} ({method:?})", file_arg(name)),
                reason,
            })?;
            done.push(Done {
                name,
                method,
                seed,
                result,
            });
        }
        Ok(Self { shipped, done })
    }

    /// The scenario as shipped (its own seed).
    pub(crate) fn scenario(&self, name: &str) -> Result<&Scenario, PaperError> {
        self.shipped
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, s)| s)
            .ok_or_else(|| PaperError::Run {
                what: file_arg(name),
                reason: "not among the report's scenarios".into(),
            })
    }

    /// The runs of `name` with `method`, by seed.
    pub(crate) fn seeds(&self, name: &str, method: Method) -> Vec<&RunResult> {
        self.done
            .iter()
            .filter(|d| d.name == name && d.method == method)
            .map(|d| &d.result)
            .collect()
    }

    /// The run of `name` with `method` at the file's own seed (the figures' run).
    pub(crate) fn main(&self, name: &str, method: Method) -> Result<&RunResult, PaperError> {
        let seed = self.scenario(name)?.file.seed;
        self.done
            .iter()
            .find(|d| d.name == name && d.method == method && d.seed == seed)
            .map(|d| &d.result)
            .ok_or_else(|| PaperError::Run {
                what: format!("{} seed {seed}", file_arg(name)),
                reason: "the file's own seed is not among seeds 1–12".into(),
            })
    }
}

/// Draws the four figures of a run (and the span profile) into `ctx.out/<dir>`; returns the
/// folder's name for the figures' links.
pub(crate) fn draw(
    ctx: &StudyContext,
    dir: &str,
    scenario: &Scenario,
    result: &RunResult,
) -> Result<String, PaperError> {
    let out = ctx.out.join(dir);
    std::fs::create_dir_all(&out).map_err(|source| PaperError::Io {
        path: out.clone(),
        source,
    })?;
    sim::figures::write_all(
        &out,
        &scenario.file.name,
        &scenario.file.params,
        scenario.controller.theta_g,
        result,
        true,
    )
    .map_err(|e| PaperError::figure(&out, e))?;
    Ok(dir.to_string())
}

/// The run of `name` as shipped at the file's seed, its figures drawn into `ctx.out/<name>`.
pub(crate) fn shipped<'r>(
    ctx: &StudyContext,
    runs: &'r Runs,
    name: &str,
) -> Result<(&'r Scenario, &'r RunResult, String), PaperError> {
    let sc = runs.scenario(name)?;
    let main = runs.main(name, Method::Shipped)?;
    let dir = draw(ctx, name, sc, main)?;
    Ok((sc, main, dir))
}

/// `dir/name` for each figure name.
pub(crate) fn figures(dir: &str, names: &[&str]) -> Vec<String> {
    names.iter().map(|f| format!("{dir}/{f}")).collect()
}
