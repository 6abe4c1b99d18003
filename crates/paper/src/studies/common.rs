//! What the studies share: their scenario files, runs on the context's threads, and the
//! figures read off a run (drag work, shapes after an instant, per-agent savings).

use super::StudyContext;
use crate::PaperError;
use model::config::ConfigError;
use sim::run::RunResult;
use sim::sweep::{scenario_with, SweepError};
use sim::{Scenario, Shape};
use std::path::{Path, PathBuf};

/// A study's scenario file: its text and where it came from (errors name it).
pub struct StudyFile {
    pub path: PathBuf,
    pub text: String,
}

impl StudyFile {
    /// `config/studies/<name>` under the context's config folder.
    pub fn load(ctx: &StudyContext, name: &str) -> Result<Self, PaperError> {
        let path = ctx.config_dir.join("studies").join(name);
        let text = std::fs::read_to_string(&path).map_err(|source| ConfigError::Io {
            file: path.clone(),
            source,
        })?;
        // Validated once as it stands, so a bad file is named before any run.
        Scenario::from_yaml(&text, &path)?;
        Ok(Self { path, text })
    }

    /// The file with `setting` (dotted key, YAML value) applied and `seed` as its seed.
    pub fn scenario(
        &self,
        setting: &[(String, String)],
        seed: u64,
    ) -> Result<Scenario, PaperError> {
        scenario_with(&self.text, &self.path, setting, seed).map_err(|e| match e {
            SweepError::Config(c) => PaperError::Config(c),
            other => PaperError::Config(ConfigError::Invalid {
                file: self.path.clone(),
                field: "(setting)".into(),
                reason: other.to_string(),
            }),
        })
    }

    /// The command that runs this file on its own.
    pub fn command(&self) -> String {
        format!("anseroids sim {}", display_rel(&self.path))
    }
}

/// `config/…` for a path under a repository's config folder, else the path as given.
pub fn display_rel(path: &Path) -> String {
    let s = path.display().to_string();
    match s.find("config/") {
        Some(k) => s[k..].to_string(),
        None => s,
    }
}

/// Runs every scenario (named by `what` in errors) on the context's threads.
pub fn run_many(
    ctx: &StudyContext,
    runs: &[(String, Scenario)],
) -> Result<Vec<RunResult>, PaperError> {
    sim::sweep::par_map(runs, ctx.jobs, |(what, sc)| {
        sim::run(sc, &mut |_, _| {}).map_err(|source| PaperError::Sim {
            what: what.clone(),
            source,
        })
    })
    .into_iter()
    .collect()
}

/// Index of the run's agent `id`.
pub fn agent_index(r: &RunResult, id: &str) -> Option<usize> {
    r.ids.iter().position(|x| x == id)
}

/// Drag power F(v, w̄)·v of every recorded row, W (N·m/s), with its agent and time.
pub fn row_power(sc: &Scenario, r: &RunResult) -> Vec<(usize, f64, f64)> {
    r.rows
        .iter()
        .map(|row| {
            let m = &sc.agents[row.agent].model;
            let d = &m.params.drag;
            let p = d.drag(row.s.v, d.upwash_speed(row.s.w, m.b())) * row.s.v;
            (row.agent, row.s.t, p)
        })
        .collect()
}

/// Drag work of agent `i` from `t0` to the end of the run, J (rows are `dt_row` apart).
pub fn work_from(power: &[(usize, f64, f64)], i: usize, t0: f64, dt_row: f64) -> f64 {
    power
        .iter()
        .filter(|(a, t, _)| *a == i && *t >= t0 - 1e-9)
        .map(|(_, _, p)| p * dt_row)
        .sum()
}

/// The start of the last uninterrupted formation (V or echelon) among the shape samples
/// after `t0`; `Some(t0)` when it never broke, None when none is standing at the end.
pub fn formed_again_at(shapes: &[(f64, Shape)], t0: f64) -> Option<f64> {
    let after: Vec<(f64, Shape)> = shapes
        .iter()
        .copied()
        .filter(|(t, _)| *t > t0 + 1e-9)
        .collect();
    let t = sim::analysis::emergence_time(&after)?;
    Some(if after.first().is_some_and(|(ts, _)| *ts == t) {
        t0
    } else {
        t
    })
}

/// Mean energy saving of the agents that end with a leader, % (None without one).
pub fn mean_follower_saving(r: &RunResult) -> Option<f64> {
    let s: Vec<f64> = r
        .summary
        .agents_detail
        .iter()
        .filter(|a| a.leader.is_some())
        .map(|a| a.energy_saving_pct)
        .collect();
    (!s.is_empty()).then(|| s.iter().sum::<f64>() / s.len() as f64)
}

/// A V in which every follower saves energy, at the end of the run.
pub fn ends_in_v(r: &RunResult) -> bool {
    ends_formed(r, |s| s == Shape::V)
}

/// A final shape that `shape_ok` accepts, with every follower (an agent with a leader)
/// saving energy.
pub fn ends_formed(r: &RunResult, shape_ok: impl Fn(Shape) -> bool) -> bool {
    let s = &r.summary;
    let mut followers = s
        .agents_detail
        .iter()
        .filter(|a| a.leader.is_some())
        .peekable();
    let any = followers.peek().is_some();
    shape_ok(s.final_shape) && any && followers.all(|a| a.energy_saving_pct > 0.0)
}

/// The figure file `name` in the report's folder, for errors.
pub fn figure_path(ctx: &StudyContext, name: &str) -> PathBuf {
    ctx.out.join(name)
}

/// Wraps a plotting error with the figure's path.
pub fn figure_err(path: &Path, e: plots::PlotError) -> PaperError {
    PaperError::Figure {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// A table of savings (%) as a heat map: one row per (label, saving per column), drawn top
/// to bottom in the order given, each cell labelled with its value; the scale from 0 to the
/// largest saving (at least 1 %).
pub fn saving_map(
    columns: Vec<String>,
    rows: &[(String, Vec<f64>)],
    x_label: &str,
    y_label: &str,
) -> plots::Heatmap {
    // The heat map's rows run bottom to top.
    let rows: Vec<&(String, Vec<f64>)> = rows.iter().rev().collect();
    let values: Vec<f64> = rows.iter().flat_map(|r| r.1.clone()).collect();
    let hi = values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(1.0, f64::max);
    plots::Heatmap {
        columns,
        rows: rows.iter().map(|r| r.0.clone()).collect(),
        cell_text: values.iter().map(|v| format!("{v:.1} %")).collect(),
        values,
        x_label: x_label.into(),
        y_label: y_label.into(),
        range: (0.0, hi),
    }
}

/// Median of the finite values (None for none).
pub fn median(xs: &[f64]) -> Option<f64> {
    let mut v: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// How many of `n` (seeds, flights, runs) show something, `k` of them, in words: "all n",
/// "none of the n" or "k of n".
pub fn share_text(k: usize, n: usize) -> String {
    match k {
        _ if k == n && n > 1 => format!("all {n}"),
        0 if n > 1 => format!("none of the {n}"),
        _ => format!("{k} of {n}"),
    }
}
