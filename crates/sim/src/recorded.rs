//! Summaries of runs that were not simulated here: a flight recorded in a bag (launch) is
//! read back into per-agent samples and judged by the same rules as the offline simulator.

use crate::analysis::{emergence_time, formation, Placed, Shape};
use crate::engine::{leader_of, SAVING_WINDOW_S};
pub use crate::run::Sample;
use crate::run::{
    pace_figures, paced_instants, AgentDetail, ParamsSummary, RunResult, Summary, TrajRow,
    SHAPE_SAMPLE_S,
};
use model::config::ParamsConfig;
use model::Mode;
use model::{fields_at, AgentModel, ControllerParams, ModelError, Source, Vector2};

/// All samples of one agent, in time order.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedAgent {
    pub id: String,
    pub samples: Vec<Sample>,
    /// Why its samples end before the flight's (it left the formation), if they do.
    pub left_reason: Option<String>,
}

/// The flight in one struct: what the summary needs besides the samples.
pub struct Recording<'a> {
    pub name: &'a str,
    pub params: &'a ParamsConfig,
    pub controller: &'a ControllerParams,
    pub duration_s: f64,
    /// Control period, s.
    pub dt: f64,
    pub agents: Vec<RecordedAgent>,
}

/// Interval of the instants the pace figures of a recorded flight are taken at, s.
const PACE_GRID_S: f64 = 0.05;

fn at(samples: &[Sample], t: f64) -> Option<&Sample> {
    // Latest sample at or before t, if it is recent (within 0.25 s): the agent is present.
    let i = samples.partition_point(|s| s.t <= t);
    let s = samples.get(i.checked_sub(1)?)?;
    (t - s.t <= 0.25).then_some(s)
}

/// Saving against isolated flight from the mean drag over the samples of the last
/// [`SAVING_WINDOW_S`] before `t_end`; 0 without samples.
fn window_saving(samples: &[Sample], t_end: f64, model: &AgentModel, v_min: f64) -> f64 {
    let d = &model.params.drag;
    let drag = |s: &Sample| d.drag(s.v.max(v_min), d.upwash_speed(s.w, model.b()));
    let (sum, n) = samples
        .iter()
        .filter(|s| s.t >= t_end - SAVING_WINDOW_S)
        .fold((0.0, 0usize), |(sum, n), s| (sum + drag(s), n + 1));
    match (n, samples.last()) {
        (0, None) => 0.0,
        (0, Some(s)) => d.saving_of_drag(drag(s)),
        (n, _) => d.saving_of_drag(sum / n as f64),
    }
}

/// Leader of each agent (see [`leader_of`]) and its W.
fn leaders(states: &[(usize, Sample)], model: &AgentModel) -> Vec<(Option<usize>, f64)> {
    let sources: Vec<Source> = states
        .iter()
        .map(|(_, s)| Source::new(Vector2::new(s.x, s.y), s.theta, s.v, model.wake))
        .collect();
    states
        .iter()
        .enumerate()
        .map(|(k, (_, s))| {
            let others: Vec<Source> = sources
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != k)
                .map(|(_, s)| *s)
                .collect();
            let p = Vector2::new(s.x, s.y);
            let lead = leader_of(&p, model.b(), &others)
                .map(|(j, _)| states[if j >= k { j + 1 } else { j }].0);
            (lead, fields_at(&p, model.b(), &others).w)
        })
        .collect()
}

/// Judges a recorded flight: the same summary fields and figures as an offline run. Every
/// agent flies the fleet's default parameters (the fleet file has no per-drone overrides).
pub fn summarise_recording(rec: &Recording) -> Result<RunResult, ModelError> {
    let model = rec.params.to_model()?;
    let mu = rec.params.mu;
    let theta_g = rec.controller.theta_g;
    let t_end = rec
        .agents
        .iter()
        .filter_map(|a| a.samples.last().map(|s| s.t))
        .fold(0.0, f64::max);
    let snapshot = |t: f64| -> Vec<(usize, Sample)> {
        rec.agents
            .iter()
            .enumerate()
            .filter_map(|(i, a)| at(&a.samples, t).map(|s| (i, *s)))
            .collect()
    };
    let mut formations = Vec::new();
    let mut t = SHAPE_SAMPLE_S;
    while t <= t_end + 1e-9 {
        let snap = snapshot(t);
        let ls = leaders(&snap, &model);
        let placed: Vec<Placed> = snap
            .iter()
            .zip(&ls)
            .map(|((_, s), (l, w))| Placed {
                x: s.x,
                y: s.y,
                in_upwash: l.is_some() && *w > 0.0,
                leader_at: l
                    .and_then(|id| snap.iter().find(|(i, _)| *i == id).map(|(_, q)| (q.x, q.y))),
            })
            .collect();
        formations.push((t, formation(&placed, theta_g, mu)));
        t += SHAPE_SAMPLE_S;
    }
    let shapes: Vec<(f64, Shape)> = formations.iter().map(|(t, f)| (*t, f.shape)).collect();
    let final_snap = snapshot(t_end);
    let final_leaders = leaders(&final_snap, &model);
    let mut details = Vec::new();
    let (mut steps, mut relaxed_steps) = (0usize, 0usize);
    let mut min_sep = f64::INFINITY;
    for (i, a) in rec.agents.iter().enumerate() {
        let n = a.samples.len();
        steps += n;
        relaxed_steps += a.samples.iter().filter(|s| s.mode == Mode::Relaxed).count();
        // ∫E dt with each sample held until the next (the controller's zero-order hold).
        let total: f64 = a
            .samples
            .windows(2)
            .map(|w| w[0].e * (w[1].t - w[0].t).min(0.25))
            .sum::<f64>()
            + a.samples.last().map_or(0.0, |s| s.e * rec.dt);
        let (max, min) = a
            .samples
            .iter()
            .fold((f64::NEG_INFINITY, f64::INFINITY), |(hi, lo), s| {
                (hi.max(s.e), lo.min(s.e))
            });
        let last = a.samples.last().copied();
        let fin = final_snap.iter().position(|(j, _)| *j == i);
        let (leader, final_w) = match fin {
            Some(k) => final_leaders[k],
            None => (None, last.map_or(0.0, |s| s.w)),
        };
        let (ox, oy) = match (leader, last) {
            (Some(l), Some(me)) => {
                let ls = final_snap.iter().find(|(j, _)| *j == l).map(|(_, s)| *s);
                match ls {
                    Some(ls) => {
                        let src = Source::new(Vector2::new(ls.x, ls.y), ls.theta, 0.0, model.wake);
                        let (x, y) = src.to_local(&Vector2::new(me.x, me.y));
                        (Some(x / mu), Some(y / rec.params.b))
                    }
                    None => (None, None),
                }
            }
            _ => (None, None),
        };
        let speed = last.map_or(0.0, |s| s.v);
        let upwash = model.params.drag.upwash_speed(final_w, model.b());
        let final_e = match fin {
            Some(_) => rec.params.kappa * last.map_or(0.0, |s| s.m.abs()) - final_w,
            None => last.map_or(0.0, |s| s.e),
        };
        details.push(AgentDetail {
            id: a.id.clone(),
            leader: leader.map(|l| rec.agents[l].id.clone()),
            offset_x_over_mu: ox,
            offset_y_over_b: oy,
            final_E: final_e,
            final_W: final_w,
            total_cost: total,
            max_cost: if n > 0 { max } else { 0.0 },
            min_cost: if n > 0 { min } else { 0.0 },
            // a drone that left is judged on its last window before it did
            energy_saving_pct: 100.0
                * window_saving(
                    &a.samples,
                    match fin {
                        Some(_) => t_end,
                        None => last.map_or(t_end, |s| s.t),
                    },
                    &model,
                    rec.params.v_min,
                ),
            final_speed: speed,
            v_star_final: model.params.drag.optimal_speed(upwash),
            relaxed_fraction: if n > 0 {
                a.samples.iter().filter(|s| s.mode == Mode::Relaxed).count() as f64 / n as f64
            } else {
                0.0
            },
            joined_s: a.samples.first().map_or(0.0, |s| s.t),
            left_s: last.filter(|_| fin.is_none()).map(|s| s.t),
            left_reason: a.left_reason.clone().filter(|_| fin.is_none()),
            speed_steady_share: None,
            params: None,
        });
    }
    // Separation over the whole flight, on the shape-sampling grid.
    let mut t = 0.0;
    while t <= t_end + 1e-9 {
        let snap = snapshot(t);
        for (a, (_, p)) in snap.iter().enumerate() {
            for (_, q) in &snap[a + 1..] {
                min_sep = min_sep.min((p.x - q.x).hypot(p.y - q.y));
            }
        }
        t += 0.1;
    }
    let followers_in_upwash = details
        .iter()
        .filter(|d| d.leader.is_some() && d.final_W > 0.0)
        .count();
    let speeds: Vec<f64> = final_snap.iter().map(|(_, s)| s.v).collect();
    // The pace figures on a 0.05 s grid of the latest samples (recorded agents are not
    // sampled at common instants).
    let emergence = emergence_time(&shapes);
    let grid_rows: Vec<TrajRow> = (0..=((t_end / PACE_GRID_S).floor() as usize))
        .flat_map(|k| {
            let t = k as f64 * PACE_GRID_S;
            snapshot(t).into_iter().map(move |(i, s)| TrajRow {
                agent: i,
                s: Sample { t, ..s },
            })
        })
        .collect();
    let instants = paced_instants(&grid_rows, theta_g);
    let (travel, steady_min) = pace_figures(&instants, emergence, &mut details);
    let p = rec.params;
    let summary = Summary {
        scenario: rec.name.to_string(),
        agents: rec.agents.len(),
        duration_s: rec.duration_s,
        dt: rec.dt,
        seed: 0,
        params: ParamsSummary::new(p, rec.controller),
        final_shape: shapes.last().map_or(Shape::Line, |s| s.1),
        emergence_time_s: emergence,
        leader_travel_at_emergence_m: travel,
        speed_steady_share_min: steady_min,
        relaxed_fraction: if steps > 0 {
            relaxed_steps as f64 / steps as f64
        } else {
            0.0
        },
        min_separation_m: if min_sep.is_finite() { min_sep } else { 0.0 },
        flock_speed_final: if speeds.is_empty() {
            0.0
        } else {
            speeds.iter().sum::<f64>() / speeds.len() as f64
        },
        followers_in_upwash,
        agents_detail: details,
    };
    let rows = rec
        .agents
        .iter()
        .enumerate()
        .flat_map(|(i, a)| a.samples.iter().map(move |s| TrajRow { agent: i, s: *s }))
        .collect();
    Ok(RunResult {
        summary,
        ids: rec.agents.iter().map(|a| a.id.clone()).collect(),
        rows,
        shapes,
        formations,
    })
}
