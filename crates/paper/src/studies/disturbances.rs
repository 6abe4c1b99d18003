//! Disturbances (the paper's conclusion: "agents being added and removed, noise, errors and
//! delays"): the five-drone V of testbed5 losing an agent or gaining one at [`EVENT_S`], and
//! flying with noisy or delayed poses of the others (scenario `perception`).
//!
//! Figures of one event, against the same seed undisturbed:
//! - *recovery time*: from the event to the start of the last uninterrupted V or echelon of
//!   the agents present (shape sampled every 0.5 s; 0 when the formation never broke);
//! - *energy lost*: the drag work ∫F·v dt of the agents flying in both runs from the event to
//!   the end, disturbed minus undisturbed (J, and % of the undisturbed work). It holds the
//!   transient and the lasting change (an agent that loses its leader loses its upwash).

use super::common::{
    ends_in_v, formed_again_at, mean_follower_saving, median, row_power, run_many, work_from,
    StudyFile,
};
use super::StudyContext;
use crate::{Claim, PaperError, Section, Verdict};
use sim::run::{paced_instants, RunResult};
use sim::Scenario;

/// The scenario file, under `config/studies/`.
pub const FILE: &str = "disturbances.yaml";
/// When an agent leaves or joins, s (the report counts the seeds whose V stands by then).
pub const EVENT_S: f64 = 8.0;
/// The seeds of the report.
pub const SEEDS: std::ops::RangeInclusive<u64> = 1..=12;
/// Position noise levels, m (σ per coordinate).
pub const NOISE_M: [f64; 3] = [0.001, 0.005, 0.02];
/// Perception delays, s: the three, then two long ones that find where it matters.
pub const DELAY_S: [f64; 5] = [0.01, 0.05, 0.1, 0.5, 1.0];
/// Band of the energy settling time: within this share of the final flock mean E.
pub const SETTLE_BAND: f64 = 0.1;
/// The final flock mean E is its mean over the run's last this many seconds.
pub const SETTLE_FINAL_S: f64 = 2.0;

/// A joiner appears this many μ behind the rearmost agent…
pub const JOIN_BEHIND_MU: f64 = 2.0;
/// …and this many half spans b outside it.
pub const JOIN_OUTSIDE_B: f64 = 2.0;

/// Which disturbance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Event {
    /// The front agent leaves.
    RemoveFront,
    /// The agent just behind the front one (the inner seat of a wing) leaves.
    RemoveMiddle,
    /// The rearmost agent (a chain end) leaves.
    RemoveEnd,
    /// One more agent appears [`JOIN_BEHIND_MU`] μ behind and [`JOIN_OUTSIDE_B`] b outside the
    /// rearmost.
    Join,
}

impl Event {
    pub const ALL: [Event; 4] = [
        Event::RemoveFront,
        Event::RemoveMiddle,
        Event::RemoveEnd,
        Event::Join,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Event::RemoveFront => "front removed",
            Event::RemoveMiddle => "middle removed",
            Event::RemoveEnd => "chain end removed",
            Event::Join => "one joins",
        }
    }

    fn id(self) -> &'static str {
        match self {
            Event::RemoveFront => "front",
            Event::RemoveMiddle => "middle",
            Event::RemoveEnd => "end",
            Event::Join => "join",
        }
    }
}

/// One event in one seed.
#[derive(Debug, Clone, PartialEq)]
pub struct EventRun {
    pub event: Event,
    pub seed: u64,
    /// The agent removed (or the joiner's id).
    pub agent: String,
    /// From the event to the last uninterrupted formation, s; None if none stands at the end.
    pub recovery_s: Option<f64>,
    /// From the event until the flock mean E stays within [`SETTLE_BAND`] of its final value,
    /// s (the shape can stand while the seats are still being retaken).
    pub settle_s: Option<f64>,
    /// Drag work lost by the agents in both runs from the event on, J (negative: gained).
    pub energy_lost_j: f64,
    /// The same as a share of their undisturbed work, %.
    pub energy_lost_pct: f64,
    /// The joiner's energy saving over the last 5 s, % (joins only).
    pub joiner_saving_pct: Option<f64>,
}

/// One perception setting over the seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct PerceptionRow {
    /// Position noise, m, and delay, s.
    pub noise_m: f64,
    pub delay_s: f64,
    /// Runs ending in a V with every follower saving.
    pub v_runs: usize,
    pub runs: usize,
    /// Mean over the runs of the followers' mean energy saving, %.
    pub mean_saving_pct: f64,
    /// Median time to the V over the runs that form one, s.
    pub median_emergence_s: Option<f64>,
}

/// Everything the study measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Disturbances {
    pub seeds: Vec<u64>,
    /// Seeds whose undisturbed flock is a V at the event (the others are not disturbed).
    pub v_at_event: Vec<u64>,
    pub events: Vec<EventRun>,
    /// The undisturbed flock first, then the noise levels, then the delays.
    pub perception: Vec<PerceptionRow>,
    /// Seed 1's flock mean E over time for the undisturbed run and each event (the plot).
    pub trace_t: Vec<f64>,
    pub traces: Vec<(String, Vec<f64>)>,
}

/// The undisturbed flock at the event: the front, middle and rearmost agents (along θ_g),
/// and the joiner's position (world, m).
fn roles(r: &RunResult, sc: &Scenario) -> Option<([usize; 3], (f64, f64))> {
    let theta_g = sc.controller.theta_g;
    let inst = paced_instants(&r.rows, theta_g);
    let (_, at) = inst
        .iter()
        .min_by(|a, b| (a.0 - EVENT_S).abs().total_cmp(&(b.0 - EVENT_S).abs()))?;
    let mut order: Vec<_> = at.iter().collect();
    order.sort_by(|a, b| b.along.total_cmp(&a.along));
    let (front, middle, end) = (order.first()?, order.get(1)?, order.last()?);
    // Lateral offsets need the positions: the row of the rearmost agent at that instant.
    let t = inst
        .iter()
        .map(|i| i.0)
        .min_by(|a, b| (a - EVENT_S).abs().total_cmp(&(b - EVENT_S).abs()))?;
    let pos = |k: usize| {
        r.rows
            .iter()
            .find(|row| row.agent == k && row.s.t == t)
            .map(|row| (row.s.x, row.s.y))
    };
    let (sn, cs) = theta_g.sin_cos();
    let lateral = |p: (f64, f64)| -p.0 * sn + p.1 * cs;
    let (pe, pf) = (pos(end.agent)?, pos(front.agent)?);
    let outward = if lateral(pe) >= lateral(pf) {
        1.0
    } else {
        -1.0
    };
    let p = &sc.file.params;
    let (along, lat) = (
        end.along - JOIN_BEHIND_MU * p.mu,
        lateral(pe) + outward * JOIN_OUTSIDE_B * p.b,
    );
    let joiner = (along * cs - lat * sn, along * sn + lat * cs);
    Some(([front.agent, middle.agent, end.agent], joiner))
}

/// The flock's mean E at every recorded instant (agents present), on `t`.
fn mean_e(r: &RunResult, t: &[f64]) -> Vec<f64> {
    t.iter()
        .map(|&ti| {
            let es: Vec<f64> = r
                .rows
                .iter()
                .filter(|row| row.s.t == ti)
                .map(|row| row.s.e)
                .collect();
            if es.is_empty() {
                f64::NAN
            } else {
                es.iter().sum::<f64>() / es.len() as f64
            }
        })
        .collect()
}

/// From [`EVENT_S`] until the flock mean E stays within [`SETTLE_BAND`] of its mean over
/// the last [`SETTLE_FINAL_S`], s; None when it is not settled at the end.
fn settle_time(r: &RunResult) -> Option<f64> {
    let t: Vec<f64> = paced_instants(&r.rows, 0.0).iter().map(|i| i.0).collect();
    let e = mean_e(r, &t);
    let end = t.last().copied()?;
    let tail: Vec<f64> = t
        .iter()
        .zip(&e)
        .filter(|(ti, _)| **ti >= end - SETTLE_FINAL_S)
        .map(|(_, e)| *e)
        .collect();
    let fin = tail.iter().sum::<f64>() / tail.len().max(1) as f64;
    let band = SETTLE_BAND * fin.abs();
    let mut settled = None;
    for (ti, ei) in t.iter().zip(&e).rev() {
        if *ti < EVENT_S {
            break;
        }
        if (ei - fin).abs() <= band {
            settled = Some(*ti - EVENT_S);
        } else {
            break;
        }
    }
    settled
}

/// Runs the study over `seeds`.
pub fn measure(ctx: &StudyContext, seeds: &[u64]) -> Result<Disturbances, PaperError> {
    let file = StudyFile::load(ctx, FILE)?;
    let base: Vec<(String, Scenario)> = seeds
        .iter()
        .map(|&s| {
            Ok((
                format!("{} seed {s}", file.path.display()),
                file.scenario(&[], s)?,
            ))
        })
        .collect::<Result<_, PaperError>>()?;
    let base_runs = run_many(ctx, &base)?;

    // Each event in each seed whose flock is a V at the event.
    let mut plans = Vec::new();
    let mut v_at_event = Vec::new();
    for ((&seed, (_, sc)), r) in seeds.iter().zip(&base).zip(&base_runs) {
        let v_then = r
            .shapes
            .iter()
            .find(|(t, _)| (*t - EVENT_S).abs() < 1e-6)
            .is_some_and(|(_, s)| *s == sim::Shape::V);
        let Some((who, (jx, jy))) = roles(r, sc).filter(|_| v_then) else {
            continue;
        };
        v_at_event.push(seed);
        for ev in Event::ALL {
            let (agent, setting) = match ev {
                Event::Join => (
                    "j0".to_string(),
                    (
                        "agents".to_string(),
                        format!("[{{id: j0, x: {jx}, y: {jy}, join_s: {EVENT_S}}}]"),
                    ),
                ),
                _ => {
                    let k = who[match ev {
                        Event::RemoveFront => 0,
                        Event::RemoveMiddle => 1,
                        _ => 2,
                    }];
                    let id = r.ids[k].clone();
                    let set = format!("[{{id: {id}, at_s: {EVENT_S}}}]");
                    (id, ("leave".to_string(), set))
                }
            };
            let sc = file.scenario(&[setting], seed)?;
            plans.push((ev, seed, agent, sc));
        }
    }
    let runs: Vec<(String, Scenario)> = plans
        .iter()
        .map(|(ev, seed, _, sc)| (format!("{} seed {seed}, {}", FILE, ev.name()), sc.clone()))
        .collect();
    let event_runs = run_many(ctx, &runs)?;

    let dt_row = base.first().map_or(0.05, |(_, sc)| {
        (sc.record_every_s / sc.file.dt).round().max(1.0) * sc.file.dt
    });
    let mut events = Vec::new();
    for ((ev, seed, agent, sc), r) in plans.iter().zip(&event_runs) {
        let k = seeds.iter().position(|s| s == seed).unwrap_or(0);
        let (bsc, br) = (&base[k].1, &base_runs[k]);
        let (pb, pd) = (row_power(bsc, br), row_power(sc, r));
        let (mut lost, mut before) = (0.0, 0.0);
        for (i, id) in br.ids.iter().enumerate() {
            if id == agent {
                continue;
            }
            let Some(j) = r.ids.iter().position(|x| x == id) else {
                continue;
            };
            let wb = work_from(&pb, i, EVENT_S, dt_row);
            lost += work_from(&pd, j, EVENT_S, dt_row) - wb;
            before += wb;
        }
        let joiner_saving_pct = (*ev == Event::Join)
            .then(|| {
                r.summary
                    .agents_detail
                    .iter()
                    .find(|a| a.id == *agent)
                    .map(|a| a.energy_saving_pct)
            })
            .flatten();
        events.push(EventRun {
            event: *ev,
            seed: *seed,
            agent: agent.clone(),
            recovery_s: formed_again_at(&r.shapes, EVENT_S).map(|t| t - EVENT_S),
            settle_s: settle_time(r),
            energy_lost_j: lost,
            energy_lost_pct: if before != 0.0 {
                100.0 * lost / before
            } else {
                0.0
            },
            joiner_saving_pct,
        });
    }

    // The trace of the first seed disturbed.
    let (mut trace_t, mut traces) = (Vec::new(), Vec::new());
    if let Some(&seed) = v_at_event.first() {
        let k = seeds.iter().position(|s| *s == seed).unwrap_or(0);
        let br = &base_runs[k];
        trace_t = paced_instants(&br.rows, 0.0).iter().map(|i| i.0).collect();
        traces.push(("undisturbed".to_string(), mean_e(br, &trace_t)));
        for ((ev, s, _, _), r) in plans.iter().zip(&event_runs) {
            if *s == seed {
                traces.push((ev.name().to_string(), mean_e(r, &trace_t)));
            }
        }
    }

    // Perception: the undisturbed runs, then noise, then delay.
    let mut settings = vec![(0.0, 0.0)];
    settings.extend(NOISE_M.iter().map(|&n| (n, 0.0)));
    settings.extend(DELAY_S.iter().map(|&d| (0.0, d)));
    let mut runs = Vec::new();
    for &(n, d) in &settings[1..] {
        for &seed in seeds {
            let set = (
                "perception".to_string(),
                format!("{{position_noise_m: {n}, delay_s: {d}}}"),
            );
            runs.push((
                format!("{FILE} seed {seed}, noise {n} m, delay {d} s"),
                file.scenario(&[set], seed)?,
            ));
        }
    }
    let noisy = run_many(ctx, &runs)?;
    let mut perception = Vec::new();
    for (k, &(noise_m, delay_s)) in settings.iter().enumerate() {
        let rs: Vec<&RunResult> = if k == 0 {
            base_runs.iter().collect()
        } else {
            noisy[(k - 1) * seeds.len()..k * seeds.len()]
                .iter()
                .collect()
        };
        let savings: Vec<f64> = rs.iter().filter_map(|r| mean_follower_saving(r)).collect();
        let v: Vec<&&RunResult> = rs.iter().filter(|r| ends_in_v(r)).collect();
        let t: Vec<f64> = v
            .iter()
            .filter_map(|r| r.summary.emergence_time_s)
            .collect();
        perception.push(PerceptionRow {
            noise_m,
            delay_s,
            v_runs: v.len(),
            runs: rs.len(),
            mean_saving_pct: if savings.is_empty() {
                0.0
            } else {
                savings.iter().sum::<f64>() / savings.len() as f64
            },
            median_emergence_s: median(&t),
        });
    }
    Ok(Disturbances {
        seeds: seeds.to_vec(),
        v_at_event,
        events,
        perception,
        trace_t,
        traces,
    })
}

/// The study's plot file name.
pub const FIGURE: &str = "study_disturbances.png";

/// "median s (lo–hi s)" of `v`, "–" for none.
fn median_range_text(v: &[f64]) -> String {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    match median(v) {
        Some(m) => format!("{m:.1} s ({lo:.1}–{hi:.1} s)"),
        None => "–".into(),
    }
}

/// The table row and the claim's measured text of one event over its seeds `rs`.
fn event_summary(ev: Event, rs: &[&EventRun]) -> (String, String) {
    let rec: Vec<f64> = rs.iter().filter_map(|e| e.recovery_s).collect();
    let settle: Vec<f64> = rs.iter().filter_map(|e| e.settle_s).collect();
    let lost: Vec<f64> = rs.iter().map(|e| e.energy_lost_pct).collect();
    let (rec_text, settle_text) = (median_range_text(&rec), median_range_text(&settle));
    let llo = lost.iter().copied().fold(f64::INFINITY, f64::min);
    let lhi = lost.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let lost_text = format!(
        "{:+.1} % ({llo:+.1} to {lhi:+.1} %)",
        median(&lost).unwrap_or(f64::NAN)
    );
    let row = format!(
        "| {} | {} of {} | {rec_text} | {settle_text} | {lost_text} |\n",
        ev.name(),
        rec.len(),
        rs.len()
    );
    let mut ours = format!(
        "formation again in {} seeds, after {rec_text}; flock mean E settled after \
         {settle_text}; energy lost {lost_text} of the others' drag work from the event on",
        super::common::share_text(rec.len(), rs.len()),
    );
    if ev == Event::Join {
        let js: Vec<f64> = rs.iter().filter_map(|e| e.joiner_saving_pct).collect();
        if let Some(m) = median(&js) {
            ours += &format!(
                "; the joiner saves {m:.1} % (median, last {} s)",
                sim::engine::SAVING_WINDOW_S
            );
        }
    }
    (row, ours)
}

/// Writes the plot and returns the report section.
pub fn section(ctx: &StudyContext, d: &Disturbances) -> Result<Section, PaperError> {
    let duration = StudyFile::load(ctx, FILE)?
        .scenario(&[], 1)?
        .file
        .duration_s;
    let path = ctx.out.join(FIGURE);
    let mut figures = Vec::new();
    if !d.traces.is_empty() {
        let costs = plots::CostSeries {
            t: d.trace_t.clone(),
            agents: d.traces.clone(),
        };
        let style = plots::PlotStyle::default().with_title(format!(
            "testbed5 seed {}: flock mean E, event at {EVENT_S} s",
            d.v_at_event.first().copied().unwrap_or(0)
        ));
        plots::plot_costs(&path, &costs, &style)
            .map_err(|e| super::common::figure_err(&path, e))?;
        figures.push(FIGURE.to_string());
    }
    let command = "cargo run --release -p paper --example studies -- --out DIR disturbances";
    let mut claims = Vec::new();
    let mut table = String::from(
        "| event | recovered | recovery time, median (range) | E settled after, median (range) \
         | energy lost, median (range) |\n|---|---|---|---|---|\n",
    );
    for ev in Event::ALL {
        let rs: Vec<&EventRun> = d.events.iter().filter(|e| e.event == ev).collect();
        if rs.is_empty() {
            continue;
        }
        let (row, ours) = event_summary(ev, &rs);
        table += &row;
        let what = match ev {
            Event::Join => "added",
            _ => "removed",
        };
        claims.push(Claim {
            id: format!("study.disturbances.{}", ev.id()),
            claim: format!("the V recovers after an agent is {what} ({})", ev.name()),
            paper: "– (future work)".into(),
            ours,
            command: command.into(),
            verdict: Verdict::Measured,
        });
    }
    let mut ptable = String::from(
        "| perception | V (every follower saving) | mean follower saving | median time to V |\n\
         |---|---|---|---|\n",
    );
    for p in &d.perception {
        let label = perception_label(p);
        ptable += &format!(
            "| {label} | {} of {} | {:.1} % | {} |\n",
            p.v_runs,
            p.runs,
            p.mean_saving_pct,
            p.median_emergence_s
                .map_or("–".into(), |t| format!("{t:.1} s"))
        );
    }
    let noise: Vec<&PerceptionRow> = d.perception.iter().filter(|p| p.delay_s == 0.0).collect();
    let delay: Vec<&PerceptionRow> = d.perception.iter().filter(|p| p.noise_m == 0.0).collect();
    for (what, rows) in [("noise", noise), ("delay", delay)] {
        let rows: Vec<String> = rows
            .iter()
            .map(|p| {
                format!(
                    "{}: {}/{} V, {:.1} %",
                    perception_label(p),
                    p.v_runs,
                    p.runs,
                    p.mean_saving_pct
                )
            })
            .collect();
        claims.push(Claim {
            id: format!("study.disturbances.{what}"),
            claim: format!("V rate and follower savings under perception {what}"),
            paper: "– (future work)".into(),
            ours: rows.join("; "),
            command: command.into(),
            verdict: Verdict::Measured,
        });
    }
    let (first, last) = (
        d.seeds.first().copied().unwrap_or(0),
        d.seeds.last().copied().unwrap_or(0),
    );
    let v_seeds = d.v_at_event.len();
    let every = sim::run::SHAPE_SAMPLE_S;
    let band = 100.0 * SETTLE_BAND;
    let body = format!(
        "testbed5's five drones under the one controller (`config/studies/{FILE}`), seeds \
         {first}–{last}, {duration:.0} s. At t = {EVENT_S} s, in the {v_seeds} seeds whose \
         flock is a V then, one agent leaves (the front one, the one just behind it, or the \
         rearmost) or one more appears {JOIN_BEHIND_MU}μ behind and {JOIN_OUTSIDE_B}b outside \
         the rearmost. *Recovery time*: from the event to the start of the last uninterrupted \
         V/echelon (shapes every {every} s; 0 = never broke). *E settled*: from the event \
         until the flock's mean E stays within {band:.0} % of its mean over the last \
         {SETTLE_FINAL_S} s (the shape rule can see a V while the seats are still being \
         retaken). *Energy lost*: the drag work ∫F·v dt of the agents in both runs from the \
         event to the end, disturbed minus undisturbed, as % of the undisturbed (it holds the \
         lasting change too: the new front agent has no upwash).\n\n{table}\n\
         Perception (`perception:` in the scenario file): every agent sees the others' \
         broadcast poses with Gaussian position noise σ per coordinate (drawn per agent and \
         step, seeded) or a delay τ; its own state is exact. Same seeds, {duration:.0} s.\
         \n\n{ptable}",
    );
    Ok(Section {
        id: "study.disturbances".into(),
        title: "Future work: disturbances (agents removed and added, noise, delay)".into(),
        body,
        claims,
        figures,
    })
}

fn perception_label(p: &PerceptionRow) -> String {
    match (p.noise_m > 0.0, p.delay_s > 0.0) {
        (false, false) => "exact".into(),
        (true, false) => format!("σ = {:.0} mm", p.noise_m * 1000.0),
        (false, true) => format!("τ = {:.0} ms", p.delay_s * 1000.0),
        (true, true) => format!(
            "σ = {:.0} mm, τ = {:.0} ms",
            p.noise_m * 1000.0,
            p.delay_s * 1000.0
        ),
    }
}

/// The study as the report shows it.
pub fn run(ctx: &StudyContext) -> Result<Section, PaperError> {
    let seeds: Vec<u64> = SEEDS.collect();
    section(ctx, &measure(ctx, &seeds)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(seed: u64, recovery_s: Option<f64>) -> EventRun {
        EventRun {
            event: Event::RemoveFront,
            seed,
            agent: "a0".into(),
            recovery_s,
            settle_s: Some(2.0),
            energy_lost_j: 1.0,
            energy_lost_pct: 5.0,
            joiner_saving_pct: None,
        }
    }

    #[test]
    fn a_seed_without_the_formation_back_turns_all_seeds_into_a_count() {
        let every = [run(1, Some(1.0)), run(2, Some(3.0)), run(3, Some(2.0))];
        let (row, ours) = event_summary(Event::RemoveFront, &every.iter().collect::<Vec<_>>());
        assert!(ours.starts_with("formation again in all 3 seeds"), "{ours}");
        assert!(row.contains("| 3 of 3 | 2.0 s (1.0–3.0 s) |"), "{row}");
        let some = [run(1, Some(1.0)), run(2, None), run(3, Some(2.0))];
        let (row, ours) = event_summary(Event::RemoveFront, &some.iter().collect::<Vec<_>>());
        assert!(
            ours.starts_with("formation again in 2 of 3 seeds"),
            "{ours}"
        );
        assert!(row.contains("| 2 of 3 |"), "{row}");
        let none = [run(1, None), run(2, None)];
        let (_, ours) = event_summary(Event::RemoveFront, &none.iter().collect::<Vec<_>>());
        assert!(
            ours.starts_with("formation again in none of the 2 seeds, after –"),
            "{ours}"
        );
    }
}
