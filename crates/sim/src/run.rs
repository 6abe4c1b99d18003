//! Running a scenario to the end and what it leaves behind: trajectory rows, shape samples,
//! the summary of the format, and the files (summary.json, trajectory.csv).

use crate::analysis::{
    emergence_time, formation, front_travel_at, min_share, speed_steady_shares, Formation, Paced,
    Placed, Shape, STEADY_BAND,
};
use crate::engine::{leader_of, SimError, Simulator};
use crate::scenario::{ParamsConfig, Scenario};
use model::{fields_at, Mode, QpSolver, Source};
use serde::Serialize;
use std::io::Write;
use std::path::Path;

/// Interval between shape samples for the emergence time, s.
pub const SHAPE_SAMPLE_S: f64 = 0.5;
/// Above this many agents shapes are sampled only at the end (the rule is O(N log N) but the
/// leader search is O(N²) without the grid).
const SHAPE_SAMPLE_MAX_AGENTS: usize = 300;

/// One agent at one instant, in the model plane: the state at t and the decision taken
/// there. Simulated runs and recorded flights both produce these.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// s since the start of the run.
    pub t: f64,
    /// m, world (model plane).
    pub x: f64,
    pub y: f64,
    /// rad, counter-clockwise from +x.
    pub theta: f64,
    /// Commanded speed, m/s.
    pub v: f64,
    /// Commanded turn rate, rad/s.
    pub omega: f64,
    /// W, m²/s; M, m³/s; E = κ|M| − W.
    pub w: f64,
    pub m: f64,
    pub e: f64,
    pub mode: Mode,
}

/// One row of trajectory.csv.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajRow {
    /// Index into the run's agent ids.
    pub agent: usize,
    pub s: Sample,
}

#[derive(Debug, Clone, Serialize)]
pub struct ParamsSummary {
    pub b: f64,
    pub gamma: f64,
    pub omega_core: f64,
    pub mu: f64,
    pub sigma: f64,
    pub kappa: f64,
    pub c1: f64,
    pub c2: f64,
    pub lift: f64,
    pub upwash_gain: f64,
    pub v_min: f64,
    pub v_max: f64,
    pub omega_max: f64,
    /// m/s², null for the paper's unicycle (no bound).
    pub accel_max: Option<f64>,
    pub epsilon: f64,
    pub theta_g: f64,
    pub rho: f64,
    /// Upwash target as a fraction of a seat's W_seat; null for none (ρ throughout).
    pub seat_target: Option<f64>,
    /// Turn-rate look-ahead, s; null for one step.
    pub horizon_s: Option<f64>,
    pub sigma_cutoff: f64,
    pub span_cutoff_b: f64,
    pub taper_b: f64,
    pub solver: QpSolver,
    /// Isolated drag-minimising speed (C2/C1)^¼, m/s.
    pub v_star_isolated: f64,
    /// Upwash of a seat behind one leader of this kind, max over y of w(−μ, y), m²/s (the
    /// scale of `seat_target`; null only if the parameters are invalid).
    pub w_seat: Option<f64>,
}

impl ParamsSummary {
    pub fn new(p: &ParamsConfig, ctrl: &model::ControllerParams) -> Self {
        Self {
            b: p.b,
            gamma: p.gamma,
            omega_core: p.omega_core,
            mu: p.mu,
            sigma: p.sigma,
            kappa: p.kappa,
            c1: p.c1,
            c2: p.c2,
            lift: p.lift,
            upwash_gain: p.upwash_gain,
            v_min: p.v_min,
            v_max: p.v_max,
            omega_max: p.omega_max,
            accel_max: p.accel_max,
            epsilon: ctrl.epsilon,
            theta_g: ctrl.theta_g,
            rho: ctrl.rho,
            seat_target: ctrl.seat_target,
            horizon_s: ctrl.horizon_s,
            sigma_cutoff: p.sigma_cutoff,
            span_cutoff_b: p.span_cutoff_b,
            taper_b: p.taper_b,
            solver: ctrl.solver,
            v_star_isolated: (p.c2 / p.c1).powf(0.25),
            w_seat: p.to_model().ok().map(|m| m.w_seat),
        }
    }
}

#[derive(Debug, Clone, Serialize)]
#[allow(non_snake_case)]
pub struct AgentDetail {
    pub id: String,
    pub leader: Option<String>,
    pub offset_x_over_mu: Option<f64>,
    pub offset_y_over_b: Option<f64>,
    pub final_E: f64,
    pub final_W: f64,
    /// ∫E dt over the agent's flight (Table I's "total cost").
    pub total_cost: f64,
    pub max_cost: f64,
    pub min_cost: f64,
    pub energy_saving_pct: f64,
    pub final_speed: f64,
    pub v_star_final: f64,
    pub relaxed_fraction: f64,
    pub joined_s: f64,
    pub left_s: Option<f64>,
    /// Why it left (a recorded flight: `watchdog_land`, `low_battery`, `geofence_land`,
    /// `link_lost`, `emergency_stop`, `controller_died`, …); absent in simulation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub left_reason: Option<String>,
    /// Share of the time from the emergence on during which it flies behind the front agent
    /// within ±25 % of that agent's speed ([`speed_steady_shares`]); null for the front agent
    /// and when no formation emerged.
    pub speed_steady_share: Option<f64>,
    /// Present only where this agent's parameters differ from the scenario's defaults.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub params: Option<ParamsConfig>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub agents: usize,
    pub duration_s: f64,
    pub dt: f64,
    pub seed: u64,
    pub params: ParamsSummary,
    pub final_shape: Shape,
    pub emergence_time_s: Option<f64>,
    /// How far the front agent at the emergence time has flown along θ_g since the start, m
    /// (the paper: "a V formation can be seen to emerge when the front agent has moved only
    /// 0.5 m"); null when no formation emerged.
    pub leader_travel_at_emergence_m: Option<f64>,
    /// The smallest follower's `speed_steady_share`: how steadily the slowest-settling follower
    /// keeps the front agent's pace once the formation has emerged; null without one.
    pub speed_steady_share_min: Option<f64>,
    pub relaxed_fraction: f64,
    pub min_separation_m: f64,
    /// Mean speed of the agents present at the end, m/s.
    pub flock_speed_final: f64,
    /// Followers (agents with a leader) whose final W is positive.
    pub followers_in_upwash: usize,
    pub agents_detail: Vec<AgentDetail>,
}

/// Everything a run produced, in memory.
pub struct RunResult {
    pub summary: Summary,
    pub ids: Vec<String>,
    pub rows: Vec<TrajRow>,
    pub shapes: Vec<(f64, Shape)>,
    /// The same samples with the counts of fronts and seated agents.
    pub formations: Vec<(f64, Formation)>,
}

/// Runs the scenario to its end. `progress(done, total)` is called every few hundred steps.
pub fn run(scenario: &Scenario, progress: &mut dyn FnMut(u64, u64)) -> Result<RunResult, SimError> {
    run_on(scenario, progress, 1)
}

/// [`run`] with each step planned on `threads` threads ([`Simulator::spawn_workers`]): the
/// same result, bit for bit, sooner when the controller's solver dominates (Clarabel).
pub fn run_on(
    scenario: &Scenario,
    progress: &mut dyn FnMut(u64, u64),
    threads: usize,
) -> Result<RunResult, SimError> {
    if threads <= 1 {
        return run_sim(Simulator::new(scenario), progress);
    }
    std::thread::scope(|s| {
        let mut sim = Simulator::new(scenario);
        sim.spawn_workers(s, threads - 1);
        // The workers stop when run_sim drops the simulator; the scope then joins them.
        run_sim(sim, progress)
    })
}

fn run_sim(
    mut sim: Simulator<'_>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<RunResult, SimError> {
    let scenario = sim.scenario();
    let total = sim.total_steps();
    let dt = scenario.file.dt;
    let record_every = ((scenario.record_every_s / dt).round() as u64).max(1);
    let shape_every = ((SHAPE_SAMPLE_S / dt).round() as u64).max(1);
    let mut rows = Vec::new();
    let mut formations = Vec::new();
    let mut pre: Vec<(usize, model::AgentState)> = Vec::new();
    for k in 0..total {
        let record = k % record_every == 0;
        if record {
            pre.clear();
            pre.extend(sim.agents.iter().enumerate().map(|(i, a)| (i, a.state)));
        }
        let last = k + 1 == total;
        if record || last {
            sim.step()?;
        } else {
            sim.step_control_only()?;
        }
        if record {
            for &(i, s) in &pre {
                let a = &sim.agents[i];
                if let (true, Some(o)) = (a.active, a.last) {
                    rows.push(TrajRow {
                        agent: i,
                        s: Sample {
                            t: k as f64 * dt,
                            x: s.pos.x,
                            y: s.pos.y,
                            theta: s.theta,
                            v: o.command.v,
                            omega: o.command.omega,
                            w: o.w,
                            m: o.m,
                            e: o.e,
                            mode: o.mode,
                        },
                    });
                }
            }
        }
        if (k + 1) % shape_every == 0 && (sim.agents.len() <= SHAPE_SAMPLE_MAX_AGENTS || last) {
            formations.push((sim.t, formation_now(&sim)));
        }
        if k % 500 == 0 || last {
            progress(k + 1, total);
        }
    }
    if formations.is_empty() {
        formations.push((sim.t, formation_now(&sim)));
    }
    let shapes: Vec<(f64, Shape)> = formations.iter().map(|(t, f)| (*t, f.shape)).collect();
    let summary = summarise_sim(&sim, &shapes, &rows);
    Ok(RunResult {
        summary,
        ids: sim.agents.iter().map(|a| a.id.clone()).collect(),
        rows,
        shapes,
        formations,
    })
}

fn formation_now(sim: &Simulator) -> Formation {
    let sc = sim.scenario();
    let present: Vec<usize> = (0..sim.agents.len())
        .filter(|&i| sim.agents[i].active)
        .collect();
    let sources: Vec<Source> = present
        .iter()
        .map(|&i| {
            let a = &sim.agents[i];
            Source::new(
                a.state.pos,
                a.state.theta,
                a.state.v,
                sc.agents[i].model.wake,
            )
        })
        .collect();
    let placed: Vec<Placed> = present
        .iter()
        .enumerate()
        .map(|(k, &i)| {
            let a = &sim.agents[i];
            let others: Vec<Source> = sources
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != k)
                .map(|(_, s)| *s)
                .collect();
            let lead = leader_of(&a.state.pos, sc.agents[i].model.b(), &others)
                .map(|(j, _)| others[j].pos);
            Placed {
                x: a.state.pos.x,
                y: a.state.pos.y,
                in_upwash: lead.is_some() && a.last.is_some_and(|o| o.w > 0.0),
                leader_at: lead.map(|p| (p.x, p.y)),
            }
        })
        .collect();
    formation(&placed, sc.controller.theta_g, sc.file.params.mu)
}

fn summarise_sim(sim: &Simulator, shapes: &[(f64, Shape)], rows: &[TrajRow]) -> Summary {
    let sc = sim.scenario();
    let f = &sc.file;
    let p = &f.params;
    let ctrl = sc.controller;
    let sources: Vec<(usize, Source)> = sim
        .agents
        .iter()
        .enumerate()
        .filter(|(_, a)| a.active)
        .map(|(i, a)| {
            (
                i,
                Source::new(
                    a.state.pos,
                    a.state.theta,
                    a.state.v,
                    sc.agents[i].model.wake,
                ),
            )
        })
        .collect();
    let mut details = Vec::new();
    let mut total_steps = 0u64;
    let mut relaxed = 0u64;
    let mut followers_in_upwash = 0;
    for (i, a) in sim.agents.iter().enumerate() {
        let spec = &sc.agents[i];
        total_steps += a.stats.steps;
        relaxed += a.stats.relaxed_steps;
        let model = &spec.model;
        // Final fields: recomputed at the final state for present agents, last step for departed.
        let (final_w, final_e, leader) = if a.active {
            let others: Vec<Source> = sources
                .iter()
                .filter(|(j, _)| *j != i)
                .map(|(_, s)| *s)
                .collect();
            let fl = fields_at(&a.state.pos, model.b(), &others);
            let leader = leader_of(&a.state.pos, model.b(), &others).and_then(|(k, _)| {
                sources
                    .iter()
                    .filter(|(j, _)| *j != i)
                    .nth(k)
                    .map(|(j, _)| *j)
            });
            (fl.w, fl.cost(model.params.kappa), leader)
        } else {
            (
                a.last.map_or(0.0, |o| o.w),
                a.last.map_or(0.0, |o| o.e),
                None,
            )
        };
        let (ox, oy) = match leader {
            Some(l) => {
                let ls = Source::new(
                    sim.agents[l].state.pos,
                    sim.agents[l].state.theta,
                    0.0,
                    sc.agents[l].model.wake,
                );
                let (x, y) = ls.to_local(&a.state.pos);
                (
                    Some(x / sc.agents[l].params.mu),
                    Some(y / sc.agents[l].params.b),
                )
            }
            None => (None, None),
        };
        if leader.is_some() && final_w > 0.0 {
            followers_in_upwash += 1;
        }
        let speed = a.state.v;
        let upwash = model.params.drag.upwash_speed(final_w, model.b());
        let has = a.stats.steps > 0;
        details.push(AgentDetail {
            id: a.id.clone(),
            leader: leader.map(|l| sim.agents[l].id.clone()),
            offset_x_over_mu: ox,
            offset_y_over_b: oy,
            final_E: final_e,
            final_W: final_w,
            total_cost: a.stats.total,
            max_cost: if has { a.stats.max } else { 0.0 },
            min_cost: if has { a.stats.min } else { 0.0 },
            energy_saving_pct: 100.0
                * if a.stats.window_steps > 0 {
                    let d = &model.params.drag;
                    d.saving_of_drag(a.stats.window_drag / a.stats.window_steps as f64)
                } else {
                    model.params.drag.saving_fraction(speed, upwash)
                },
            final_speed: speed,
            v_star_final: model.params.drag.optimal_speed(upwash),
            relaxed_fraction: if has {
                a.stats.relaxed_steps as f64 / a.stats.steps as f64
            } else {
                0.0
            },
            joined_s: spec.join_s,
            left_s: spec.leave_s,
            left_reason: None,
            speed_steady_share: None,
            params: (spec.params != *p).then_some(spec.params),
        });
    }
    let present: Vec<f64> = sim
        .agents
        .iter()
        .filter(|a| a.active)
        .map(|a| a.state.v)
        .collect();
    let emergence = emergence_time(shapes);
    let instants = paced_instants(rows, ctrl.theta_g);
    let (travel, steady_min) = pace_figures(&instants, emergence, &mut details);
    Summary {
        scenario: f.name.clone(),
        agents: sim.agents.len(),
        duration_s: f.duration_s,
        dt: f.dt,
        seed: f.seed,
        params: ParamsSummary::new(p, &ctrl),
        final_shape: shapes.last().map_or(Shape::Line, |s| s.1),
        emergence_time_s: emergence,
        leader_travel_at_emergence_m: travel,
        speed_steady_share_min: steady_min,
        relaxed_fraction: if total_steps > 0 {
            relaxed as f64 / total_steps as f64
        } else {
            0.0
        },
        min_separation_m: if sim.min_separation.is_finite() {
            sim.min_separation
        } else {
            0.0
        },
        flock_speed_final: if present.is_empty() {
            0.0
        } else {
            present.iter().sum::<f64>() / present.len() as f64
        },
        followers_in_upwash,
        agents_detail: details,
    }
}

/// The trajectory rows grouped by instant (rows of one instant are consecutive), each agent's
/// position along `theta_g` and its speed.
pub fn paced_instants(rows: &[TrajRow], theta_g: f64) -> Vec<(f64, Vec<Paced>)> {
    let (sn, cs) = theta_g.sin_cos();
    let mut out: Vec<(f64, Vec<Paced>)> = Vec::new();
    for r in rows {
        let p = Paced {
            agent: r.agent,
            along: r.s.x * cs + r.s.y * sn,
            v: r.s.v,
        };
        match out.last_mut() {
            Some((t, v)) if *t == r.s.t => v.push(p),
            _ => out.push((r.s.t, vec![p])),
        }
    }
    out
}

/// The front agent's travel at `emergence` and the smallest follower steadiness share from
/// then on, with each agent's share written into its detail.
pub fn pace_figures(
    instants: &[(f64, Vec<Paced>)],
    emergence: Option<f64>,
    details: &mut [AgentDetail],
) -> (Option<f64>, Option<f64>) {
    let Some(t0) = emergence else {
        return (None, None);
    };
    let shares = speed_steady_shares(instants, t0, details.len(), STEADY_BAND);
    for (d, s) in details.iter_mut().zip(&shares) {
        d.speed_steady_share = *s;
    }
    (front_travel_at(instants, t0), min_share(&shares))
}

/// Writes trajectory.csv (columns `t,agent,x,y,theta,v,omega,W,M,E,mode`).
pub fn write_trajectory(path: &Path, result: &RunResult) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(w, "t,agent,x,y,theta,v,omega,W,M,E,mode")?;
    for TrajRow { agent, s: r } in &result.rows {
        let mode = match r.mode {
            Mode::Nominal => "nominal",
            Mode::Relaxed => "relaxed",
            Mode::Seeking => "seeking",
        };
        writeln!(
            w,
            "{:.4},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6e},{:.6e},{:.6e},{}",
            r.t, result.ids[*agent], r.x, r.y, r.theta, r.v, r.omega, r.w, r.m, r.e, mode
        )?;
    }
    w.flush()
}

/// Writes summary.json.
pub fn write_summary(path: &Path, summary: &Summary) -> std::io::Result<()> {
    let text = serde_json::to_string_pretty(summary).map_err(std::io::Error::other)?;
    std::fs::write(path, text + "\n")
}
