//! The files a reader of the paper looks at: the wake table of `anseroids field` and the PNG
//! figures of a run.

use crate::run::{RunResult, TrajRow};
use crate::scenario::Scenario;
use model::config::ParamsConfig;
use model::{AgentModel, Source, Vector2};
use plots::{
    plot_costs, plot_field_map, plot_span_profile, plot_speeds, plot_tracks, AgentTrack,
    CostSeries, FieldGrid, Marker, PlotError, PlotStyle, SpanProfile, SpeedSeries, Tracks,
};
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
    field_map(&path.with_extension("png"), &xs, &ys, &grid_e, &model)
}

/// A figure to draw: its file name and the closure that draws it.
type Job<'a> = (
    &'static str,
    Box<dyn FnOnce() -> Result<(), PlotError> + Send + 'a>,
);

/// Every PNG of a run: tracks with the flock outline (Fig. 5), cost over time (Fig. 4),
/// speeds, and — with `span` true — the span profile of the wake (Figs. 2–3), which does not
/// depend on the run (a caller may draw it with [`write_span_profile`] while the flock flies).
/// The figures are independent and drawn on every core; the files are the same either way.
pub fn write_all(
    out: &Path,
    name: &str,
    params: &ParamsConfig,
    theta_g: f64,
    result: &RunResult,
    span: bool,
) -> Result<(), FigureError> {
    let model = to_model(out, params)?;
    let mut jobs = run_jobs(out, name, &model, theta_g, result)?;
    if span {
        jobs.push(span_job(out, name, model));
    }
    draw_jobs(out, jobs, default_threads())
}

/// span_profile.png of [`write_all`] alone: the wake across the span (Figs. 2–3).
pub fn write_span_profile(
    out: &Path,
    name: &str,
    params: &ParamsConfig,
) -> Result<(), FigureError> {
    let model = to_model(out, params)?;
    draw_jobs(out, vec![span_job(out, name, model)], 1)
}

/// Every core the process may use (the figures are drawn in parallel).
fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn to_model(out: &Path, params: &ParamsConfig) -> Result<AgentModel, FigureError> {
    params.to_model().map_err(|e| FigureError::Plot {
        path: out.display().to_string(),
        reason: e.to_string(),
    })
}

fn style(title: String) -> PlotStyle {
    PlotStyle::default().with_title(title)
}

fn span_job<'a>(out: &Path, name: &str, model: AgentModel) -> Job<'a> {
    let path = out.join("span_profile.png");
    let st = style(format!("{name}: wake across the span"));
    (
        "span_profile.png",
        Box::new(move || plot_span_profile(path, &span_profile(&model), &st)),
    )
}

/// Draws `jobs` on up to `threads` threads, largest first (the order they come in); the first
/// failure in job order is returned.
fn draw_jobs(out: &Path, jobs: Vec<Job<'_>>, threads: usize) -> Result<(), FigureError> {
    let names: Vec<&'static str> = jobs.iter().map(|j| j.0).collect();
    let n = jobs.len();
    let queue = std::sync::Mutex::new(jobs.into_iter().enumerate().collect::<Vec<_>>());
    let results = std::sync::Mutex::new(Vec::with_capacity(n));
    let work = || loop {
        // Jobs were pushed largest first; take from the front.
        let next = match queue.lock() {
            Ok(mut q) if !q.is_empty() => Some(q.remove(0)),
            _ => None,
        };
        let Some((i, (_, job))) = next else { break };
        let r = job();
        if let Ok(mut res) = results.lock() {
            res.push((i, r));
        }
    };
    std::thread::scope(|s| {
        for _ in 1..threads.clamp(1, n.max(1)) {
            s.spawn(work);
        }
        work();
    });
    let mut res = results.into_inner().unwrap_or_default();
    if res.len() != n {
        return Err(FigureError::Plot {
            path: out.display().to_string(),
            reason: "a figure thread stopped without a result".into(),
        });
    }
    res.sort_by_key(|r| r.0);
    for (i, r) in res {
        r.map_err(|e| FigureError::Plot {
            path: out.join(names[i]).display().to_string(),
            reason: e.to_string(),
        })?;
    }
    Ok(())
}

/// The four figures of a run, largest first.
fn run_jobs<'a>(
    out: &Path,
    name: &str,
    model: &AgentModel,
    theta_g: f64,
    result: &'a RunResult,
) -> Result<Vec<Job<'a>>, FigureError> {
    let series = Resampled::new(result, 0.05);
    if series.t.is_empty() {
        return Err(FigureError::Plot {
            path: out.display().to_string(),
            reason: "no samples to plot".into(),
        });
    }
    let t_end = *series.t.last().unwrap_or(&0.0);
    let tracks = Tracks {
        agents: result
            .ids
            .iter()
            .enumerate()
            .map(|(i, id)| {
                let rows = result.rows.iter().filter(|r| r.agent == i);
                let (mut t, mut x, mut y) = (Vec::new(), Vec::new(), Vec::new());
                for r in rows {
                    t.push(r.s.t);
                    x.push(r.s.x);
                    y.push(r.s.y);
                }
                AgentTrack {
                    id: id.clone(),
                    t,
                    x,
                    y,
                }
            })
            .collect(),
        snapshot_times: (0..=4).map(|k| t_end * k as f64 / 4.0).collect(),
        outline: None,
    };
    // Tall enough for the flock's lateral extent at equal aspect.
    let mut track_style = style(format!("{name}: tracks and flock shape"));
    track_style.height_px = 900;
    track_style.width_px = 1800;
    // The same flock in the frame of its front agent: the shape itself, at any speed.
    let (sg, cg) = theta_g.sin_cos();
    let along = series.pick(|r| r.s.x * cg + r.s.y * sg);
    let across = series.pick(|r| -r.s.x * sg + r.s.y * cg);
    let front: Vec<f64> = (0..series.t.len())
        .map(|k| {
            along
                .iter()
                .map(|(_, v)| v[k])
                .filter(|v| v.is_finite())
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect();
    let relative = Tracks {
        agents: along
            .iter()
            .zip(&across)
            .map(|((id, xs), (_, ys))| AgentTrack {
                id: id.clone(),
                t: series.t.clone(),
                x: xs.iter().zip(&front).map(|(x, f)| x - f).collect(),
                y: ys.clone(),
            })
            .collect(),
        snapshot_times: tracks.snapshot_times.clone(),
        outline: None,
    };
    let mut rel_style = style(format!(
        "{name}: formation relative to the front agent (m, along / across the flight direction)"
    ));
    rel_style.height_px = 1200;
    let costs = CostSeries {
        t: series.t.clone(),
        agents: series.pick(|r| r.s.e),
    };
    let cost_style = style(format!("{name}: cost to flock E per agent"));
    let speeds = SpeedSeries {
        t: series.t.clone(),
        flock: series.flock_speed(),
        agents: series.pick(|r| r.s.v),
        references: vec![("isolated v*".into(), model.v_iso)],
    };
    let speed_style = style(format!("{name}: speeds"));
    let path = |f: &str| out.join(f);
    let (p_tracks, p_form, p_costs, p_speeds) = (
        path("tracks.png"),
        path("formation.png"),
        path("costs.png"),
        path("speeds.png"),
    );
    Ok(vec![
        (
            "tracks.png",
            Box::new(move || plot_tracks(p_tracks, &tracks, &track_style)),
        ),
        (
            "formation.png",
            Box::new(move || plot_tracks(p_form, &relative, &rel_style)),
        ),
        (
            "costs.png",
            Box::new(move || plot_costs(p_costs, &costs, &cost_style)),
        ),
        (
            "speeds.png",
            Box::new(move || plot_speeds(p_speeds, &speeds, &speed_style)),
        ),
    ])
}

/// f(y), w(y), m(y) across the span at g = 1 (the paper's Figs. 2–3).
pub fn span_profile(model: &AgentModel) -> SpanProfile {
    let b = model.b();
    let n = 801;
    let ys: Vec<f64> = (0..n)
        .map(|i| -4.0 + 8.0 * i as f64 / (n - 1) as f64)
        .collect();
    let (mut f, mut w, mut m) = (Vec::new(), Vec::new(), Vec::new());
    for &yb in &ys {
        let y = yb * b;
        f.push(model.wake.f(y));
        let (wi, mi) = model.wake.span_integrals(b, y);
        w.push(wi);
        m.push(mi);
    }
    SpanProfile {
        y_over_b: ys,
        f,
        w,
        m,
    }
}

/// Rows resampled on one time grid (zero-order hold), so agents recorded at different
/// instants (a bag) share the axis of the plots.
struct Resampled<'a> {
    t: Vec<f64>,
    result: &'a RunResult,
    /// Per agent, per grid time, the index of its row, if present.
    idx: Vec<Vec<Option<usize>>>,
}

impl<'a> Resampled<'a> {
    fn new(result: &'a RunResult, step: f64) -> Self {
        let t_end = result.rows.iter().map(|r| r.s.t).fold(0.0, f64::max);
        let n = (t_end / step).floor() as usize + 1;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * step).collect();
        let mut per_agent: Vec<Vec<usize>> = vec![Vec::new(); result.ids.len()];
        for (k, r) in result.rows.iter().enumerate() {
            if let Some(v) = per_agent.get_mut(r.agent) {
                v.push(k);
            }
        }
        let idx = per_agent
            .iter()
            .map(|rows| {
                let mut out = Vec::with_capacity(n);
                let mut j = 0;
                for &tk in &t {
                    while j + 1 < rows.len() && result.rows[rows[j + 1]].s.t <= tk + 1e-9 {
                        j += 1;
                    }
                    let hit = rows.get(j).filter(|&&r| {
                        let tr = result.rows[r].s.t;
                        tr <= tk + 1e-9 && tk - tr <= 0.25
                    });
                    out.push(hit.copied());
                }
                out
            })
            .collect();
        Self { t, result, idx }
    }

    fn pick(&self, f: impl Fn(&TrajRow) -> f64) -> Vec<(String, Vec<f64>)> {
        self.result
            .ids
            .iter()
            .zip(&self.idx)
            .map(|(id, ix)| {
                (
                    id.clone(),
                    ix.iter()
                        .map(|o| o.map_or(f64::NAN, |k| f(&self.result.rows[k])))
                        .collect(),
                )
            })
            .collect()
    }

    fn flock_speed(&self) -> Vec<f64> {
        (0..self.t.len())
            .map(|k| {
                let v: Vec<f64> = self
                    .idx
                    .iter()
                    .filter_map(|ix| ix[k].map(|r| self.result.rows[r].s.v))
                    .collect();
                if v.is_empty() {
                    f64::NAN
                } else {
                    v.iter().sum::<f64>() / v.len() as f64
                }
            })
            .collect()
    }
}

fn field_map(
    path: &Path,
    xs: &[f64],
    ys: &[f64],
    e: &[f64],
    model: &AgentModel,
) -> Result<(), FigureError> {
    // write_field fills rows from the top (largest y) down; the plot wants increasing y.
    let n = xs.len();
    let mut values = Vec::with_capacity(e.len());
    for row in (0..ys.len()).rev() {
        values.extend_from_slice(&e[row * n..(row + 1) * n]);
    }
    let grid = FieldGrid {
        xs: xs.to_vec(),
        ys: ys.to_vec(),
        values,
        label: "cost to flock E (m²/s)".into(),
        limit: None,
        markers: vec![Marker {
            label: "x = -μ".into(),
            x: -model.params.wake.mu,
            y: 0.0,
        }],
    };
    let style = PlotStyle::default().with_title("wake of a leader at the origin heading +x");
    plot_field_map(path, &grid, &style).map_err(|e| FigureError::Plot {
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}
