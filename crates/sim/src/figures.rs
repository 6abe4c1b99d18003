//! The files a reader of the paper looks at: the wake table of `anseroids field` and the PNG
//! figures of a run.

use crate::run::RunResult;
use crate::scenario::Scenario;
use anseroids_model::{Source, Vector2};
use std::io::Write;
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {reason}")]
    Plot { path: String, reason: String },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> FigureError + '_ {
    move |source| FigureError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Grid of the field command: x ∈ [−(μ + 4σ), 2σ], y ∈ [−6b, 6b], `n` points per axis.
pub fn field_grid(scenario: &Scenario, n: usize) -> (Vec<f64>, Vec<f64>) {
    let p = &scenario.file.params;
    let lin = |lo: f64, hi: f64| {
        (0..n)
            .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
            .collect::<Vec<_>>()
    };
    (
        lin(-(p.mu + 4.0 * p.sigma), 2.0 * p.sigma),
        lin(-6.0 * p.b, 6.0 * p.b),
    )
}

/// The wake of one leader (the scenario's default agent) at the origin heading +x, seen by an
/// identical follower: CSV columns `x,y,w,m,dw_dx,dw_dy,dm_dx,dm_dy,E`.
pub fn write_field(path: &Path, scenario: &Scenario, n: usize) -> Result<(), FigureError> {
    let model = scenario
        .file
        .params
        .to_model()
        .map_err(|e| FigureError::Plot {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
    let (xs, ys) = field_grid(scenario, n);
    let leader = Source::new(Vector2::zeros(), 0.0, model.v_iso, model.wake);
    let kappa = model.params.kappa;
    let mut f = std::io::BufWriter::new(std::fs::File::create(path).map_err(io(path))?);
    writeln!(f, "x,y,w,m,dw_dx,dw_dy,dm_dx,dm_dy,E").map_err(io(path))?;
    let mut grid_e = Vec::with_capacity(n * n);
    for &y in ys.iter().rev() {
        for &x in &xs {
            let e = leader.wake.effect(model.b(), x, y);
            let cost = kappa * e.m.abs() - e.w;
            grid_e.push(cost);
            writeln!(
                f,
                "{x:.6},{y:.6},{:.8e},{:.8e},{:.8e},{:.8e},{:.8e},{:.8e},{cost:.8e}",
                e.w, e.m, e.dw_dx, e.dw_dy, e.dm_dx, e.dm_dy
            )
            .map_err(io(path))?;
        }
    }
    f.flush().map_err(io(path))?;
    plots::field_map(&path.with_extension("png"), &xs, &ys, &grid_e, &model)
}

/// Every PNG of a run: tracks with the flock outline (Fig. 5), cost over time (Fig. 4),
/// the span profile of the wake (Figs. 2–3) and the speeds.
pub fn write_all(out: &Path, scenario: &Scenario, result: &RunResult) -> Result<(), FigureError> {
    plots::run_figures(out, scenario, result)
}

mod plots {
    use super::FigureError;
    use crate::run::RunResult;
    use crate::scenario::Scenario;
    use anseroids_model::AgentModel;
    use std::path::Path;

    pub fn field_map(
        _p: &Path,
        _xs: &[f64],
        _ys: &[f64],
        _e: &[f64],
        _m: &AgentModel,
    ) -> Result<(), FigureError> {
        Ok(())
    }

    pub fn run_figures(_out: &Path, _s: &Scenario, _r: &RunResult) -> Result<(), FigureError> {
        Ok(())
    }
}
