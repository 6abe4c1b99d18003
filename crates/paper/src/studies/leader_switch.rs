//! Leader switching (the paper's future work): testbed5's five drones for 10 minutes with
//! and without the decentralised rule of [`model::LeaderSwitch`] (a leader that has flown at
//! E ≈ 0 for `after_s` slows to `yield_speed`·v*₀ until it finds a seat), and the spread of
//! the agents' energy: each agent's mean drag saving over the whole flight and its total cost
//! ∫E dt.

use super::common::{figure_err, row_power, run_many, StudyFile};
use super::StudyContext;
use crate::{Claim, PaperError, Section, Verdict};
use sim::run::{paced_instants, RunResult};
use sim::Scenario;

/// The scenario file, under `config/studies/`.
pub const FILE: &str = "leader_switch.yaml";
/// The plot file name.
pub const FIGURE: &str = "study_leader_switch.png";
/// Seeds of the report.
pub const SEEDS: [u64; 3] = [1, 2, 3];
/// Savings are measured from this time on, s: the start (line abreast, edges slowing hard
/// toward v_min where the C₂/v² drag is large) would otherwise dominate a mean of drag.
pub const WARMUP_S: f64 = 60.0;
/// A change of front agent counts once the new one has led this long, s.
pub const FRONT_HOLD_S: f64 = 5.0;

/// Heading offset of the side-step variant, rad (within testbed5's ε = 0.2).
pub const SIDE_STEP_RAD: f64 = 0.15;

/// Which rule a flight flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rule {
    /// No `leader_switch`.
    Off,
    /// The file's rule: the leader slows to yield.
    Slow,
    /// The same, turning [`SIDE_STEP_RAD`] to the left while yielding.
    SideStep,
    /// The followers' side too: yielding at [`FLOOR_YIELD`]·v*₀, every other agent flying
    /// no slower than [`FLOOR`]·v*₀, so they pass a yielding leader.
    Floor,
}

/// Yield speed of [`Rule::Floor`], fraction of v*₀.
pub const FLOOR_YIELD: f64 = 0.6;
/// Speed floor of [`Rule::Floor`]'s non-yielding agents, fraction of v*₀.
pub const FLOOR: f64 = 0.9;

impl Rule {
    pub const ALL: [Rule; 4] = [Rule::Off, Rule::Slow, Rule::SideStep, Rule::Floor];

    pub fn name(self) -> &'static str {
        match self {
            Rule::Off => "off",
            Rule::Slow => "slow down",
            Rule::SideStep => "slow down + side step",
            Rule::Floor => "slow down + followers' floor",
        }
    }
}

/// One flight.
#[derive(Debug, Clone, PartialEq)]
pub struct Flight {
    pub seed: u64,
    pub rule: Rule,
    /// Each agent's mean drag saving from [`WARMUP_S`] to the end against isolated flight at
    /// v*₀, %.
    pub saving_pct: Vec<f64>,
    /// Each agent's ∫E dt over the flight, m²/s·s (negative: a benefit).
    pub total_cost: Vec<f64>,
    /// Changes of the front agent that held [`FRONT_HOLD_S`].
    pub front_changes: usize,
    /// The flock's mean speed over the flight, m/s.
    pub mean_speed: f64,
    /// Share of the shape samples (every 0.5 s) that are a V or echelon.
    pub formation_share: f64,
    pub final_shape: sim::Shape,
    pub min_separation_m: f64,
}

impl Flight {
    /// Largest minus smallest saving, percentage points.
    pub fn saving_spread_pp(&self) -> f64 {
        let (lo, hi) = min_max(&self.saving_pct);
        hi - lo
    }

    /// Least saving of an agent, %.
    pub fn least_saving_pct(&self) -> f64 {
        min_max(&self.saving_pct).0
    }

    /// Mean saving of the flock, %.
    pub fn mean_saving_pct(&self) -> f64 {
        self.saving_pct.iter().sum::<f64>() / self.saving_pct.len().max(1) as f64
    }

    /// Largest over smallest benefit −∫E dt (∞ when one agent has none).
    pub fn cost_ratio(&self) -> f64 {
        let (lo, hi) = min_max(&self.total_cost);
        // Costs are ≤ 0: the largest benefit is −lo, the smallest −hi.
        if hi >= 0.0 {
            f64::INFINITY
        } else {
            lo / hi
        }
    }
}

fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        })
}

/// Changes of the frontmost agent (along θ_g) that then lead for `hold` s.
fn front_changes(r: &RunResult, theta_g: f64, hold: f64) -> usize {
    let fronts: Vec<(f64, usize)> = paced_instants(&r.rows, theta_g)
        .iter()
        .filter_map(|(t, p)| {
            p.iter()
                .max_by(|a, b| a.along.total_cmp(&b.along))
                .map(|f| (*t, f.agent))
        })
        .collect();
    let (mut changes, mut current) = (0, None);
    let mut candidate: Option<(usize, f64)> = None;
    for &(t, a) in &fronts {
        match (current, candidate) {
            (None, _) => current = Some(a),
            (Some(c), _) if c == a => candidate = None,
            (Some(_), Some((k, t0))) if k == a => {
                if t - t0 >= hold {
                    changes += 1;
                    current = Some(a);
                    candidate = None;
                }
            }
            _ => candidate = Some((a, t)),
        }
    }
    changes
}

/// Flies the study over `seeds` for `duration_s` (the report: the file's 600 s).
pub fn measure(
    ctx: &StudyContext,
    seeds: &[u64],
    duration_s: Option<f64>,
) -> Result<Vec<Flight>, PaperError> {
    let file = StudyFile::load(ctx, FILE)?;
    let mut runs: Vec<(String, Scenario)> = Vec::new();
    let mut plan = Vec::new();
    for &seed in seeds {
        for rule in Rule::ALL {
            let mut set = Vec::new();
            match rule {
                Rule::Off => {
                    set.push(("controller.leader_switch".to_string(), "null".to_string()));
                }
                Rule::Slow => {}
                Rule::SideStep => set.push((
                    "controller.leader_switch.yield_heading".to_string(),
                    format!("{SIDE_STEP_RAD}"),
                )),
                Rule::Floor => {
                    set.push((
                        "controller.leader_switch.yield_speed".to_string(),
                        format!("{FLOOR_YIELD}"),
                    ));
                    set.push((
                        "controller.leader_switch.hold_floor".to_string(),
                        format!("{FLOOR}"),
                    ));
                }
            }
            if let Some(d) = duration_s {
                set.push(("duration_s".to_string(), format!("{d}")));
            }
            runs.push((
                format!("{FILE} seed {seed}, leader switch {}", rule.name()),
                file.scenario(&set, seed)?,
            ));
            plan.push((seed, rule));
        }
    }
    let results = run_many(ctx, &runs)?;
    let mut out = Vec::new();
    for (((seed, rule), (_, sc)), r) in plan.iter().zip(&runs).zip(&results) {
        let power = row_power(sc, r);
        let n = r.ids.len();
        let (mut drag, mut rows) = (vec![0.0; n], vec![0usize; n]);
        for (row, (_, _, p)) in r
            .rows
            .iter()
            .zip(&power)
            .filter(|(row, _)| row.s.t >= WARMUP_S)
        {
            // Power over speed: the drag of the row, N.
            drag[row.agent] += p / row.s.v.max(1e-9);
            rows[row.agent] += 1;
        }
        let saving_pct = (0..n)
            .map(|i| {
                let d = &sc.agents[i].model.params.drag;
                100.0 * d.saving_of_drag(drag[i] / rows[i].max(1) as f64)
            })
            .collect();
        let speeds: Vec<f64> = r.rows.iter().map(|row| row.s.v).collect();
        out.push(Flight {
            seed: *seed,
            rule: *rule,
            saving_pct,
            total_cost: r
                .summary
                .agents_detail
                .iter()
                .map(|a| a.total_cost)
                .collect(),
            front_changes: front_changes(r, sc.controller.theta_g, FRONT_HOLD_S),
            mean_speed: speeds.iter().sum::<f64>() / speeds.len().max(1) as f64,
            formation_share: r.shapes.iter().filter(|(_, s)| s.is_formation()).count() as f64
                / r.shapes.len().max(1) as f64,
            final_shape: r.summary.final_shape,
            min_separation_m: r.summary.min_separation_m,
        });
    }
    Ok(out)
}

/// Writes the plot and returns the report section.
pub fn section(ctx: &StudyContext, flights: &[Flight]) -> Result<Section, PaperError> {
    let path = ctx.out.join(FIGURE);
    let n = flights.first().map_or(0, |f| f.saving_pct.len());
    let rows: Vec<(String, Vec<f64>)> = flights
        .iter()
        .map(|f| {
            let how = format!("switch {}", f.rule.name());
            (format!("seed {}, {how}", f.seed), f.saving_pct.clone())
        })
        .collect();
    let columns = (0..n).map(|i| format!("a{i}")).collect();
    let map = super::common::saving_map(columns, &rows, "agent", "flight");
    let style = plots::PlotStyle::default()
        .with_title("mean drag saving of each agent, 60-600 s of a 10-minute flight (testbed5)");
    plots::plot_heatmap(&path, &map, &style).map_err(|e| figure_err(&path, e))?;

    let mut table = String::from(
        "| seed | leader switch | saving per agent | spread | least | mean | max/min benefit ∫E dt | front changes | mean speed | in formation | final shape | min separation |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for f in flights {
        table += &format!(
            "| {} | {} | {} | {:.1} pp | {:.1} % | {:.1} % | {} | {} | {:.3} m/s | {:.0} % | {:?} | {:.2} m |\n",
            f.seed,
            f.rule.name(),
            f.saving_pct
                .iter()
                .map(|v| format!("{v:.1}"))
                .collect::<Vec<_>>()
                .join(" / "),
            f.saving_spread_pp(),
            f.least_saving_pct(),
            f.mean_saving_pct(),
            if f.cost_ratio().is_finite() {
                format!("{:.2}", f.cost_ratio())
            } else {
                "∞".into()
            },
            f.front_changes,
            f.mean_speed,
            100.0 * f.formation_share,
            f.final_shape,
            f.min_separation_m,
        );
    }
    let pick = |r: Rule| -> Vec<&Flight> { flights.iter().filter(|f| f.rule == r).collect() };
    let mean = |fs: &[&Flight], g: &dyn Fn(&Flight) -> f64| {
        fs.iter().map(|f| g(f)).sum::<f64>() / fs.len().max(1) as f64
    };
    let command = "cargo run --release -p paper --example studies -- --out DIR leader_switch";
    let per_rule = |g: &dyn Fn(&Flight) -> f64, unit: &str| {
        Rule::ALL
            .iter()
            .map(|&r| format!("{} {:.1}{unit}", r.name(), mean(&pick(r), g)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let seeds: Vec<u64> = pick(Rule::Off).iter().map(|f| f.seed).collect();
    let claims = vec![
        Claim {
            id: "study.leader_switch.spread".into(),
            claim: "leader switching evens out the agents' energy over a 10-minute flight".into(),
            paper: "– (future work)".into(),
            ours: format!(
                "spread of per-agent mean saving: {}; least-saving agent: {}; flock mean: {} (means over seeds {seeds:?})",
                per_rule(&Flight::saving_spread_pp, " pp"),
                per_rule(&Flight::least_saving_pct, " %"),
                per_rule(&Flight::mean_saving_pct, " %"),
            ),
            command: command.into(),
            verdict: Verdict::Measured,
        },
        Claim {
            id: "study.leader_switch.front_changes".into(),
            claim: "another agent takes the front".into(),
            paper: "– (future work)".into(),
            ours: format!(
                "front changes holding {FRONT_HOLD_S} s, per seed: {}",
                Rule::ALL
                    .iter()
                    .map(|&r| format!(
                        "{} {}",
                        r.name(),
                        pick(r)
                            .iter()
                            .map(|f| f.front_changes.to_string())
                            .collect::<Vec<_>>()
                            .join("/")
                    ))
                    .collect::<Vec<_>>()
                    .join(", "),
            ),
            command: command.into(),
            verdict: Verdict::Measured,
        },
    ];
    let body = format!(
        "testbed5's five drones and controller for 600 s (`config/studies/leader_switch.yaml`), without `controller.leader_switch`, with it as the file has it (after 30 s at E ≈ 0, i.e. E > −0.1 W_seat, an agent flies at 0.8 v*₀ until E ≤ −0.5 W_seat or 20 s have passed; its turn rate stays the controller's), with it turning to θ_g + 0.15 rad while yielding (`yield_heading`, a side step to the left), and with the followers' side of the rule too (`hold_floor`: an agent that is not yielding flies no slower than 0.9 v*₀, the yield at 0.6 v*₀). The rule reads only the agent's own E and clock: decentralised, no messages. Saving: each agent's mean drag from 60 s to the end (rows every 0.1 s; the first minute holds the start from the line abreast, where the edges slow hard and their C₂/v² drag would dominate a mean) against isolated flight at v*₀.\n\n{table}\nWhat the table shows: slowing down does not hand over the front. The followers are constraint-driven: as their leader slows they would slide forward off the wake's peak and lose upwash, so dE/dt ≤ ρ makes them slow with it, and the whole flock flies slower (mean speed below v*₀) with the same agent in front; every agent then flies further from its v* and saves less. The side step does not help either: the followers turn with their leader and the formation breaks up (the shape is a V or echelon only ~70 % of the time). The followers' floor does move the cost: the old leader passes to the back of its followers and saves 2–7 %, the spread of savings falls from 12.7 pp to ~9 pp and the largest/smallest benefit ∫E dt from ~220 to ~3, but the formation is broken most of the time (V or echelon in 0–20 % of the samples), the flock's mean saving falls (~8 % against 10.2 %) and the agents come closer (minimum separation 0.31–0.37 m against 0.49–0.50 m). Leader switching with this controller trades the flock's saving for evenness; a rule that keeps the V while rotating its front is still open. Without the rule the five-drone V holds for the 10 minutes, the front agent saving nothing and the four followers ~12.7 % each: that spread is what a working rule would even out."
    );
    Ok(Section {
        id: "study.leader_switch".into(),
        title: "Future work: leader switching".into(),
        body,
        claims,
        figures: vec![FIGURE.into()],
    })
}

/// The study as the report shows it.
pub fn run(ctx: &StudyContext) -> Result<Section, PaperError> {
    section(ctx, &measure(ctx, &SEEDS, None)?)
}
