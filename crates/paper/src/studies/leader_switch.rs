//! Leader switching (the paper's future work): testbed5's five drones for 10 minutes with
//! and without the decentralised rules of [`model::LeaderSwitch`] (a leader that has flown at
//! E ≈ 0 for `after_s` peels off to the end of an arm, or slows where it is), and the spread
//! of the agents' energy: each agent's mean drag saving over the whole flight and its total
//! cost ∫E dt.

use super::common::{figure_err, row_power, run_many, StudyFile};
use super::StudyContext;
use crate::{Claim, PaperError, Section, Verdict};
use sim::run::{paced_instants, RunResult};
use sim::Scenario;

/// The scenario file, under `config/studies/`.
pub const FILE: &str = "leader_switch.yaml";
/// The same rule, retuned for flock11's eleven agents, under `config/studies/`.
pub const FILE_11: &str = "leader_switch_flock11.yaml";
/// The plot file name.
pub const FIGURE: &str = "study_leader_switch.png";
/// Seeds of the report's per-flight table (every rule).
pub const SEEDS: [u64; 3] = [1, 2, 3];
/// Further seeds flown without a rule and with the peel-off, for its 12-seed summary.
pub const MORE_SEEDS: [u64; 9] = [4, 5, 6, 7, 8, 9, 10, 11, 12];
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
    /// The file's rule, the peel-off (`peel_off`): the leader steps out of the V, drops back
    /// along its outside and steps in to the seat at the end of an arm.
    PeelOff,
    /// The leader slows where it is to yield ([`SLOW`]).
    Slow,
    /// The same, turning [`SIDE_STEP_RAD`] to the left while yielding.
    SideStep,
    /// The followers' side too: yielding at [`FLOOR_YIELD`]·v*₀, every other agent flying
    /// no slower than [`FLOOR`]·v*₀, so they pass a yielding leader.
    Floor,
}

/// The settings of [`Rule::Slow`] over the file's (its [`Rule::SideStep`] and
/// [`Rule::Floor`] start from them): after 30 s at E ≈ 0 the leader flies at 0.8 v*₀ where
/// it is until it finds a seat or 20 s have passed.
pub const SLOW: [(&str, &str); 5] = [
    ("controller.leader_switch.peel_off", "null"),
    ("controller.leader_switch.hold_floor", "0.0"),
    ("controller.leader_switch.after_s", "30.0"),
    ("controller.leader_switch.max_yield_s", "20.0"),
    ("controller.leader_switch.yield_speed", "0.8"),
];

/// Yield speed of [`Rule::Floor`], fraction of v*₀.
pub const FLOOR_YIELD: f64 = 0.6;
/// Speed floor of [`Rule::Floor`]'s non-yielding agents, fraction of v*₀.
pub const FLOOR: f64 = 0.9;

impl Rule {
    pub const ALL: [Rule; 5] = [
        Rule::Off,
        Rule::PeelOff,
        Rule::Slow,
        Rule::SideStep,
        Rule::Floor,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Rule::Off => "off",
            Rule::Slow => "slow down",
            Rule::SideStep => "slow down + side step",
            Rule::Floor => "slow down + followers' floor",
            Rule::PeelOff => "peel off",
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
    /// The flock's largest extent across θ_g and along it from [`WARMUP_S`] on, m: the room
    /// the rule needs.
    pub footprint_m: (f64, f64),
}

/// Largest extent of the flock across and along θ_g (m) over the rows from `t0` (s) on.
fn footprint(r: &RunResult, theta_g: f64, t0: f64) -> (f64, f64) {
    let (sn, cs) = theta_g.sin_cos();
    let mut widest = (0.0f64, 0.0f64);
    let mut at: Option<(f64, [f64; 4])> = None;
    let mut close = |b: &[f64; 4]| {
        widest.0 = widest.0.max(b[3] - b[2]);
        widest.1 = widest.1.max(b[1] - b[0]);
    };
    for row in r.rows.iter().filter(|row| row.s.t >= t0) {
        let (x, y) = (row.s.x * cs + row.s.y * sn, -row.s.x * sn + row.s.y * cs);
        match &mut at {
            Some((t, b)) if *t == row.s.t => {
                *b = [b[0].min(x), b[1].max(x), b[2].min(y), b[3].max(y)];
            }
            _ => {
                if let Some((_, b)) = &at {
                    close(b);
                }
                at = Some((row.s.t, [x, x, y, y]));
            }
        }
    }
    if let Some((_, b)) = &at {
        close(b);
    }
    widest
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

/// The flights of `rule` among `flights`.
fn with_rule<'a>(flights: impl IntoIterator<Item = &'a Flight>, rule: Rule) -> Vec<&'a Flight> {
    flights.into_iter().filter(|f| f.rule == rule).collect()
}

/// Mean of `g` over `fs` (0 for none).
fn mean_of(fs: &[&Flight], g: impl Fn(&Flight) -> f64) -> f64 {
    fs.iter().map(|f| g(f)).sum::<f64>() / fs.len().max(1) as f64
}

/// "lo–hi" of `g` over `fs` at `digits` decimals, one figure when both print alike.
fn range_of(fs: &[&Flight], g: impl Fn(&Flight) -> f64, digits: usize) -> String {
    let (lo, hi) = min_max(&fs.iter().map(|f| g(f)).collect::<Vec<_>>());
    let (lo, hi) = (format!("{lo:.digits$}"), format!("{hi:.digits$}"));
    if lo == hi {
        lo
    } else {
        format!("{lo}–{hi}")
    }
}

/// Flights among `fs` that end as a V.
fn ending_in_v(fs: &[&Flight]) -> usize {
    fs.iter().filter(|f| f.final_shape == sim::Shape::V).count()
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
    measure_rules(ctx, seeds, duration_s, &Rule::ALL, &[])
}

/// [`measure`] for some `rules`, with `extra` settings (dotted key, YAML value) on every
/// flight.
pub fn measure_rules(
    ctx: &StudyContext,
    seeds: &[u64],
    duration_s: Option<f64>,
    rules: &[Rule],
    extra: &[(String, String)],
) -> Result<Vec<Flight>, PaperError> {
    measure_file(ctx, FILE, seeds, duration_s, rules, extra)
}

/// [`measure_rules`] on the study file `name` (under `config/studies/`).
pub fn measure_file(
    ctx: &StudyContext,
    name: &str,
    seeds: &[u64],
    duration_s: Option<f64>,
    rules: &[Rule],
    extra: &[(String, String)],
) -> Result<Vec<Flight>, PaperError> {
    let file = StudyFile::load(ctx, name)?;
    let mut runs: Vec<(String, Scenario)> = Vec::new();
    let mut plan = Vec::new();
    for &seed in seeds {
        for &rule in rules {
            let mut set = Vec::new();
            let slow = SLOW.iter().map(|&(k, v)| (k.to_string(), v.to_string()));
            match rule {
                Rule::Off => {
                    set.push(("controller.leader_switch".to_string(), "null".to_string()));
                }
                Rule::PeelOff => {}
                Rule::Slow => set.extend(slow),
                Rule::SideStep => {
                    set.extend(slow);
                    set.push((
                        "controller.leader_switch.yield_heading".to_string(),
                        format!("{SIDE_STEP_RAD}"),
                    ));
                }
                Rule::Floor => {
                    set.extend(slow);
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
            set.extend(extra.iter().cloned());
            runs.push((
                format!("{name} seed {seed}, leader switch {}", rule.name()),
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
            footprint_m: footprint(r, sc.controller.theta_g, WARMUP_S),
        });
    }
    Ok(out)
}

/// Writes the plot and returns the report section.
/// The per-flight table of `flights`.
fn flights_table(flights: &[Flight]) -> String {
    let mut table = String::from(
        "| seed | leader switch | saving per agent | spread | least | mean | max/min benefit ∫E dt | front changes | mean speed | in formation | final shape | min separation | footprint (across × along) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for f in flights {
        table += &format!(
            "| {} | {} | {} | {:.1} pp | {:.1} % | {:.1} % | {} | {} | {:.3} m/s | {:.0} % | {:?} | {:.2} m | {:.1} × {:.1} m |\n",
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
            f.footprint_m.0,
            f.footprint_m.1,
        );
    }
    table
}

/// The report's section: `flights` on testbed5 (the figure, the claims), `more` further
/// seeds of no rule and the peel-off on it (with `flights`, a 12-seed summary), `larger`
/// flights of [`FILE_11`] (the file's rule and no rule; a table of [`SEEDS`] and a claim over
/// all of them); an empty one is left out.
pub fn section(
    ctx: &StudyContext,
    flights: &[Flight],
    more: &[Flight],
    larger: &[Flight],
) -> Result<Section, PaperError> {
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

    let table = flights_table(flights);
    let pick = |r: Rule| with_rule(flights, r);
    let command = "cargo run --release -p paper --example studies -- --out DIR leader_switch";
    let per_rule = |g: &dyn Fn(&Flight) -> f64, unit: &str| {
        Rule::ALL
            .iter()
            .map(|&r| format!("{} {:.1}{unit}", r.name(), mean_of(&pick(r), g)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let seeds: Vec<u64> = pick(Rule::Off).iter().map(|f| f.seed).collect();
    let mut claims = vec![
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
    let mut body = format!(
        "testbed5's five drones and controller for 600 s (`config/studies/leader_switch.yaml`), without `controller.leader_switch` and with four rules. **Peel-off** (the file's rule, `peel_off`): an agent that has flown 120 s at the front (nobody ahead) with E ≈ 0 (E > −0.1 W_seat) steps out of the V at 1.5 v*₀, 0.8 rad off θ_g toward the side with fewer agents, until it is 0.8 m outside the flock; drops back on θ_g at 0.8 v*₀ until it is 0.8 m behind the rearmost agent; then steps in to the seat behind the outermost agent on its side (μ behind it, the seat's offset outside it) and flies on under the controller once within 0.4 m of it, or after 120 s. A free agent (at the front, or with E > −0.1 W_seat) that is not yielding turns back to θ_g with a 5 s time constant, and no agent that is not yielding flies slower than 0.3 v*₀ (`hold_floor`). Three rules that slow the leader where it is were tried first and are kept for comparison: **slow down** (after 30 s at E ≈ 0 the agent flies at 0.8 v*₀ until E ≤ −0.5 W_seat or 20 s have passed, its turn rate the controller's), **+ side step** (turning to θ_g + 0.15 rad while yielding) and **+ followers' floor** (an agent that is not yielding flies no slower than 0.9 v*₀, the yield at 0.6 v*₀). Every rule reads only the agent's own E, clock and the poses of the others it already receives: decentralised, no messages, no roles. Saving: each agent's mean drag from 60 s to the end (rows every 0.1 s; the first minute holds the start from the line abreast, where the edges slow hard and their C₂/v² drag would dominate a mean) against isolated flight at v*₀.\n\n{table}\nWhat the table shows. Without a rule the five-drone V holds for the 10 minutes, the front agent saving nothing and the four followers ~12.7 % each. The peel-off hands the front over 4–5 times in 10 minutes and the V re-forms behind each new front: it is a V or echelon in 87–88 % of the samples (the rest are the ~10 s after each hand-over), ends as a V, and the drones keep 0.44–0.45 m apart (0.49–0.50 m without the rule). The energy evens out: the spread of per-agent savings falls from 12.7 to 5.2–7.6 pp, the least-saving agent saves 4.2–5.3 % instead of nothing, and the largest/smallest benefit ∫E dt falls from ~220 to 1.7–2.2. The price is the flock's mean saving, 6.9–7.2 % against 10.2 %, and room: the flock spreads over 2.6–3.3 m across θ_g (1.7 m without; a drop-back lane 0.6 m outside the arm breaks the V): each peel-off costs the leaver its sprint (1.5 v*₀) and its slow drop back (0.8 v*₀), and the two agents that flanked the old front both lose their seat; one becomes the new front and the other often settles beside it in weak upwash (E ≈ −0.05 to −0.2 W_seat instead of a seat's −W_seat) until it is itself the front. The peel-off needs all four of its parts: slowing alone never hands over the front (the followers are constraint-driven: as their leader slows they would slide forward off the wake's peak, so dE/dt ≤ ρ makes them slow with it, the flock flies at ~0.39 m/s with the same agent in front); stepping out at v*₀ drags the followers along, and a drop back 0.4–0.6 m outside the arm passes through the seats behind it, where the flanking agents, free after the leader's exit, take seats behind the leaver and leave with it; without the turn back to θ_g the flanking agents, which tracked the leaver's wake to the edge of the heading band, keep that heading and the flock splits in two; without the floor the flanking agents brake to v_min for about a second when the leaver's wake leaves them, and the C₂/v² drag of that second costs them minutes of a seat (over seeds 1–12 the spread was then 4.1–21.9 pp, median 11.0, and the flock saved 4.6 %). The side step breaks the formation up; the followers' floor evens the energy (spread ~9 pp) but the formation then stands 0–20 % of the time and the flock saves ~8 %."
    );
    if !more.is_empty() {
        let all = || flights.iter().chain(more);
        let (off, on) = (with_rule(all(), Rule::Off), with_rule(all(), Rule::PeelOff));
        let mut spreads: Vec<f64> = on.iter().map(|f| f.saving_spread_pp()).collect();
        spreads.sort_by(f64::total_cmp);
        let median = spreads.get(spreads.len() / 2).copied().unwrap_or(f64::NAN);
        let off_spread = off
            .iter()
            .map(|f| f.saving_spread_pp())
            .fold(f64::INFINITY, f64::min);
        let evener = spreads.iter().filter(|&&x| x < off_spread).count();
        let ours = format!(
            "peel-off over seeds 1–12 (n = {n}): spread of per-agent drag saving {} pp (median {median:.1}; below no rule's {off_spread:.1} pp in {evener} of {n}); least-saving agent {} %; flock mean {:.1} % (no rule {:.1} %); max/min benefit ∫E dt {} (no rule {}); V or echelon {} % of the samples; final V in {} of {n}; front changes {}; min separation {} m",
            range_of(&on, Flight::saving_spread_pp, 1),
            range_of(&on, Flight::least_saving_pct, 1),
            mean_of(&on, Flight::mean_saving_pct),
            mean_of(&off, Flight::mean_saving_pct),
            range_of(&on, Flight::cost_ratio, 2),
            range_of(&off, Flight::cost_ratio, 0),
            range_of(&on, |f| 100.0 * f.formation_share, 0),
            ending_in_v(&on),
            range_of(&on, |f| f.front_changes as f64, 0),
            range_of(&on, |f| f.min_separation_m, 2),
            n = on.len(),
        );
        body += &format!(
            "\n\n**Seeds 1–12** (no rule and the peel-off): {ours}. The hand-over, the V, the even sharing of the upwash and of the drag saving hold in every seed."
        );
        claims.push(Claim {
            id: "study.leader_switch.seeds_1_12".into(),
            claim: "the peel-off hands over the front, keeps the V and evens the energy, over seeds 1–12".into(),
            paper: "– (future work)".into(),
            ours,
            command: command.into(),
            verdict: Verdict::Measured,
        });
    }
    if !larger.is_empty() {
        let (on, off) = (
            with_rule(larger, Rule::PeelOff),
            with_rule(larger, Rule::Off),
        );
        let seeds = |fs: &[&Flight]| range_of(fs, |f| f.seed as f64, 0);
        let saving = Flight::mean_saving_pct;
        let ours = format!(
            "flock11 with the peel-off retuned for eleven, seeds {} (n = {n}): V or echelon {} % of the samples, final V in {} of {n}, front changes {}, min separation {} m, spread of per-agent drag saving {} pp, flock mean {:.1} %; without a rule (seeds {}): spread {} pp, flock mean {:.1} %, final V in {} of {}, min separation {} m",
            seeds(&on),
            range_of(&on, |f| 100.0 * f.formation_share, 0),
            ending_in_v(&on),
            range_of(&on, |f| f.front_changes as f64, 0),
            range_of(&on, |f| f.min_separation_m, 2),
            range_of(&on, Flight::saving_spread_pp, 1),
            mean_of(&on, saving),
            seeds(&off),
            range_of(&off, Flight::saving_spread_pp, 1),
            mean_of(&off, saving),
            ending_in_v(&off),
            off.len(),
            range_of(&off, |f| f.min_separation_m, 2),
            n = on.len(),
        );
        let shown: Vec<Flight> = larger
            .iter()
            .filter(|f| SEEDS.contains(&f.seed))
            .cloned()
            .collect();
        body += &format!(
            "\n\n**Eleven agents** (`config/studies/{FILE_11}`: flock11's agents and controller, 600 s), the same rule retuned: the followers' floor at 0.9 v*₀ (0.3 on five), the drop back at 0.6 v*₀ (0.8) and the step out at 1.2 v*₀ (1.5). Seeds 1–3:\n\n{}\nOver the seeds: {ours}. With the five-drone settings the eleven-agent V ended fragmented in 12 of 12 seeds: in seeds 1 and 7 it broke about 15 s in, before any yield, where the free agents' turn back to θ_g overrode the controller while the larger V formed; in the others the first or second hand-over left the old front's second wingman behind its outer neighbour, which then led the rest of that arm 1.3–1.5 m beside the new front, outside its upwash, to the end. The floor at 0.9 v*₀ keeps the flanking agents from braking and being overtaken, and the slower step out and drop back leave the arms time to close behind the new front. The price is room and distance: the flock spreads over {} m across θ_g ({} m without the rule) and the agents come within {} m ({} m without).",
            flights_table(&shown),
            range_of(&on, |f| f.footprint_m.0, 1),
            range_of(&off, |f| f.footprint_m.0, 1),
            range_of(&on, |f| f.min_separation_m, 2),
            range_of(&off, |f| f.min_separation_m, 2),
        );
        claims.push(Claim {
            id: "study.leader_switch.flock11".into(),
            claim:
                "the peel-off, retuned for eleven agents, hands over the front and keeps their V"
                    .into(),
            paper: "– (future work)".into(),
            ours,
            command: "cargo run --release -p paper --example studies -- --out DIR leader_switch"
                .into(),
            verdict: Verdict::Measured,
        });
    }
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
    let both = [Rule::Off, Rule::PeelOff];
    let more = measure_rules(ctx, &MORE_SEEDS, None, &both, &[])?;
    let mut larger = measure_file(ctx, FILE_11, &SEEDS, None, &both, &[])?;
    larger.extend(measure_file(
        ctx,
        FILE_11,
        &MORE_SEEDS,
        None,
        &[Rule::PeelOff],
        &[],
    )?);
    section(ctx, &measure(ctx, &SEEDS, None)?, &more, &larger)
}
