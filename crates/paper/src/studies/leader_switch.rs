//! Leader switching (the paper's future work): five drones for 10 minutes under the one
//! controller, with and without the decentralised rules of [`model::LeaderSwitch`] (a leader
//! that has flown at E ≈ 0 for `after_s` peels off to the end of an arm, or slows where it
//! is), and the spread of the agents' energy: each agent's mean drag saving over the flight
//! and its total cost ∫E dt. The file's rule, one setting, is flown at every size of
//! [`SIZES`] (`line_abreast.count`).

use super::common::{figure_err, row_power, run_many, StudyFile};
use super::StudyContext;
use crate::{Claim, PaperError, Section, Verdict};
use sim::run::{paced_instants, RunResult};
use sim::Scenario;

/// The scenario file, under `config/studies/`.
pub const FILE: &str = "leader_switch.yaml";
/// Flock sizes the file's one setting is flown at (the file's own first), agents.
pub const SIZES: [usize; 3] = [5, 11, 21];
/// The plot file name.
pub const FIGURE: &str = "study_leader_switch.png";
/// Seeds of the report's per-flight table (every rule).
pub const SEEDS: [u64; 3] = [1, 2, 3];
/// Further seeds flown with the peel-off at every size (and without a rule at the file's),
/// for the 12-seed summary.
pub const MORE_SEEDS: [u64; 9] = [4, 5, 6, 7, 8, 9, 10, 11, 12];
/// Savings, front changes and breaks of the formation are measured from this time on, s:
/// the start (line abreast, edges slowing hard toward v_min where the C₂/v² drag is large,
/// the apex still being found) would otherwise dominate them.
pub const WARMUP_S: f64 = 60.0;
/// A change of front agent counts once the new one has led this long, s.
pub const FRONT_HOLD_S: f64 = 5.0;

/// Heading offset of the side-step variant, rad (within the heading band ε).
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
    /// Changes of the front agent from [`WARMUP_S`] on that held [`FRONT_HOLD_S`].
    pub front_changes: usize,
    /// The longest stretch from [`WARMUP_S`] on without a V or echelon (shape samples
    /// every 0.5 s), s: how long the flock takes to re-form after a hand-over.
    pub longest_break_s: f64,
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
    let negative = lo < 0.0;
    let (lo, hi) = (format!("{lo:.digits$}"), format!("{hi:.digits$}"));
    if lo == hi {
        lo
    } else if negative {
        format!("{lo} to {hi}")
    } else {
        format!("{lo}–{hi}")
    }
}

fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        })
}

/// Changes of the frontmost agent (along θ_g) from `t0` (s) on that then lead for `hold` s.
fn front_changes(r: &RunResult, theta_g: f64, t0: f64, hold: f64) -> usize {
    let fronts: Vec<(f64, usize)> = paced_instants(&r.rows, theta_g)
        .iter()
        .filter(|(t, _)| *t >= t0)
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

/// The longest stretch of `shapes` from `t0` (s) on without a V or echelon, s (the samples'
/// spacing per sample that is not one; a break still open at the end counts to the end).
fn longest_break(shapes: &[(f64, sim::Shape)], t0: f64) -> f64 {
    let (mut longest, mut open): (f64, Option<f64>) = (0.0, None);
    let mut last = t0;
    for &(t, s) in shapes.iter().filter(|(t, _)| *t >= t0) {
        match (s.is_formation(), open) {
            (false, None) => open = Some(last),
            (true, Some(from)) => {
                longest = longest.max(t - from);
                open = None;
            }
            _ => {}
        }
        last = t;
    }
    if let Some(from) = open {
        longest = longest.max(last - from);
    }
    longest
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
/// flight (`line_abreast.count` for another size).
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
            front_changes: front_changes(r, sc.controller.theta_g, WARMUP_S, FRONT_HOLD_S),
            longest_break_s: longest_break(&r.shapes, WARMUP_S),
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

/// The per-flight table of `flights`.
fn flights_table(flights: &[Flight]) -> String {
    let mut table = String::from(
        "| seed | leader switch | saving per agent | spread | least | mean | \
         max/min benefit ∫E dt | front changes | mean speed | in formation | longest break | \
         final shape | min separation | footprint (across × along) |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for f in flights {
        let savings = f
            .saving_pct
            .iter()
            .map(|v| format!("{v:.1}"))
            .collect::<Vec<_>>()
            .join(" / ");
        table += &format!(
            "| {} | {} | {savings} | {:.1} pp | {:.1} % | {:.1} % | {} | {} | {:.3} m/s | \
             {:.0} % | {:.1} s | {:?} | {:.2} m | {:.1} × {:.1} m |\n",
            f.seed,
            f.rule.name(),
            f.saving_spread_pp(),
            f.least_saving_pct(),
            f.mean_saving_pct(),
            ratio_text(f.cost_ratio()),
            f.front_changes,
            f.mean_speed,
            100.0 * f.formation_share,
            f.longest_break_s,
            f.final_shape,
            f.min_separation_m,
            f.footprint_m.0,
            f.footprint_m.1,
        );
    }
    table
}

fn ratio_text(r: f64) -> String {
    if r.is_finite() {
        format!("{r:.2}")
    } else {
        "∞".into()
    }
}

/// "lo–hi" of the benefit ratio over `fs` ("∞" where one agent has no benefit).
fn ratio_range(fs: &[&Flight]) -> String {
    let (lo, hi) = min_max(&fs.iter().map(|f| f.cost_ratio()).collect::<Vec<_>>());
    let (lo, hi) = (ratio_text(lo), ratio_text(hi));
    if lo == hi {
        lo
    } else {
        format!("{lo}–{hi}")
    }
}

/// "all n" or "k of n" flights among `fs` for which `ok` holds.
fn count_of(fs: &[&Flight], ok: impl Fn(&Flight) -> bool) -> String {
    super::common::share_text(fs.iter().filter(|f| ok(f)).count(), fs.len())
}

/// Seeds of `fs` as "a–b" or a list.
fn seeds_of(fs: &[&Flight]) -> String {
    let mut s: Vec<u64> = fs.iter().map(|f| f.seed).collect();
    s.sort_unstable();
    s.dedup();
    match (s.first(), s.last()) {
        (Some(a), Some(b)) if s.len() > 1 && (b - a) as usize + 1 == s.len() => format!("{a}–{b}"),
        _ => s.iter().map(u64::to_string).collect::<Vec<_>>().join(", "),
    }
}

/// Agents of a flight.
fn size_of(f: &Flight) -> usize {
    f.saving_pct.len()
}

/// The table over sizes: one row per size and rule among `all` (no rule, the peel-off).
fn sizes_table(all: &[&Flight], sizes: &[usize]) -> String {
    let mut t = String::from(
        "| agents | leader switch | seeds | front changes | in formation | longest break | \
         final V | min separation | saving spread | least saving | flock mean | \
         max/min benefit ∫E dt | footprint across |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for &n in sizes {
        for rule in [Rule::Off, Rule::PeelOff] {
            let fs: Vec<&Flight> = all
                .iter()
                .copied()
                .filter(|f| size_of(f) == n && f.rule == rule)
                .collect();
            if fs.is_empty() {
                continue;
            }
            t += &format!(
                "| {n} | {} | {} | {} | {} % | {} s | {} | {} m | {} pp | {} % | {:.1} % | {} | \
                 {} m |\n",
                rule.name(),
                seeds_of(&fs),
                range_of(&fs, |f| f.front_changes as f64, 0),
                range_of(&fs, |f| 100.0 * f.formation_share, 0),
                range_of(&fs, |f| f.longest_break_s, 1),
                count_of(&fs, |f| f.final_shape == sim::Shape::V),
                range_of(&fs, |f| f.min_separation_m, 2),
                range_of(&fs, Flight::saving_spread_pp, 1),
                range_of(&fs, Flight::least_saving_pct, 1),
                mean_of(&fs, Flight::mean_saving_pct),
                ratio_range(&fs),
                range_of(&fs, |f| f.footprint_m.0, 1),
            );
        }
    }
    t
}

/// The file's rule in words, from its settings (`ls`) and the heading band `epsilon` (rad).
fn describe_rule(ls: &model::LeaderSwitch, epsilon: f64) -> String {
    let mut d = format!(
        "an agent that has flown {:.0} s at the front (nobody ahead) with E ≈ 0 \
         (E > −{} W_seat)",
        ls.after_s, ls.lead_below
    );
    if let Some(p) = &ls.peel_off {
        d += &format!(
            " steps out of the V at {} v*₀, {} rad off θ_g (beyond the heading band \
             ε = {epsilon}) toward the side with fewer agents, until it is {} m outside the \
             flock; drops back on θ_g at {} v*₀ until it is {} m behind the rearmost agent; \
             then steps in to the seat behind the outermost agent on its side (μ behind it, \
             the seat's offset outside it) and flies on under the controller once within {} m \
             of it, or after {:.0} s. A free agent (at the front, or with E > −{} W_seat) that \
             is not yielding turns back to θ_g with a {} s time constant",
            p.out_speed,
            p.heading,
            p.side_m,
            ls.yield_speed,
            p.behind_m,
            p.join_m,
            ls.max_yield_s,
            ls.lead_below,
            model::controller::RECENTRE_S,
        );
    } else {
        d += &format!(
            " flies at {} v*₀ until it has a seat or {:.0} s have passed",
            ls.yield_speed, ls.max_yield_s
        );
    }
    if ls.hold_floor > 0.0 {
        d += &format!(
            ", and no agent that is not yielding flies slower than {} v*₀ (`hold_floor`)",
            ls.hold_floor
        );
    }
    d
}

/// What one comparison rule did, against no rule (`off`), in words.
fn compare_rule(rule: Rule, fs: &[&Flight], off: &[&Flight]) -> String {
    let never = fs.iter().all(|f| f.front_changes == 0);
    let slower = mean_of(fs, |f| f.mean_speed) < mean_of(off, |f| f.mean_speed) - 0.005;
    let mut s = format!(
        "**{}**: front changes {}, flock speed {} m/s (no rule {}), saving spread {} pp, \
         least saving {} %, flock mean {:.1} %, V or echelon {} % of the samples, \
         min separation {} m",
        rule.name(),
        range_of(fs, |f| f.front_changes as f64, 0),
        range_of(fs, |f| f.mean_speed, 3),
        range_of(off, |f| f.mean_speed, 3),
        range_of(fs, Flight::saving_spread_pp, 1),
        range_of(fs, Flight::least_saving_pct, 1),
        mean_of(fs, Flight::mean_saving_pct),
        range_of(fs, |f| 100.0 * f.formation_share, 0),
        range_of(fs, |f| f.min_separation_m, 2),
    );
    if never && slower && rule != Rule::Floor {
        s += ": the front never changes hands, the followers slow with the yielding leader \
              (held to its wake, dE/dt ≤ ρ makes them brake with it)";
    } else if never {
        s += ": the front never changes hands";
    }
    s
}

/// What the per-flight table shows of no rule (`off`) against the peel-off (`peel`), every
/// comparison read off the flights.
fn findings(off: &[&Flight], peel: &[&Flight]) -> String {
    let mut s = format!(
        "What the table shows. Without a rule the front changes {} times, the V or echelon \
         stands {} % of the samples, the least-saving agent saves {} % and the spread of \
         per-agent savings is {} pp (largest/smallest benefit ∫E dt {}). ",
        range_of(off, |f| f.front_changes as f64, 0),
        range_of(off, |f| 100.0 * f.formation_share, 0),
        range_of(off, Flight::least_saving_pct, 1),
        range_of(off, Flight::saving_spread_pp, 1),
        ratio_range(off),
    );
    s += &format!(
        "The peel-off hands the front over {} times, the formation stands {} % of the \
         samples, its longest break lasts {} s and it ends as a V in {}; the drones keep {} m \
         apart. The spread of savings is {} pp, the least-saving agent saves {} %, the \
         largest/smallest benefit is {}. ",
        range_of(peel, |f| f.front_changes as f64, 0),
        range_of(peel, |f| 100.0 * f.formation_share, 0),
        range_of(peel, |f| f.longest_break_s, 1),
        count_of(peel, |f| f.final_shape == sim::Shape::V),
        range_of(peel, |f| f.min_separation_m, 2),
        range_of(peel, Flight::saving_spread_pp, 1),
        range_of(peel, Flight::least_saving_pct, 1),
        ratio_range(peel),
    );
    let (mean_peel, mean_off) = (
        mean_of(peel, Flight::mean_saving_pct),
        mean_of(off, Flight::mean_saving_pct),
    );
    s += &if mean_peel < mean_off {
        format!(
            "The price is the flock's mean saving, {mean_peel:.1} % against {mean_off:.1} % \
             (the leaver's sprint and slow drop back, the seats lost while the V re-forms)"
        )
    } else {
        format!(
            "The flock's mean saving is {mean_peel:.1} % against {mean_off:.1} % without \
             a rule"
        )
    };
    let (wide_peel, wide_off) = (
        range_of(peel, |f| f.footprint_m.0, 1),
        range_of(off, |f| f.footprint_m.0, 1),
    );
    let wider = mean_of(peel, |f| f.footprint_m.0) > mean_of(off, |f| f.footprint_m.0);
    s += &format!(
        "{} the flock spreads over {wide_peel} m across θ_g ({wide_off} m without).\n\n",
        if wider { ", and room:" } else { ";" }
    );
    s
}

/// One size of the summary: the peel-off's flights `on` and no rule's `off` at `k` agents;
/// `sep_ok` says whether a flight kept the separation minimum.
fn size_summary(
    k: usize,
    on: &[&Flight],
    off: &[&Flight],
    sep_ok: &dyn Fn(&Flight) -> bool,
) -> String {
    let mut s = format!(
        "{k} agents (seeds {}): the front changed in {}, the flock stood at the end as a V in \
         {}, nobody closer than the separation minimum in {}",
        seeds_of(on),
        count_of(on, |f| f.front_changes > 0),
        count_of(on, |f| f.final_shape == sim::Shape::V),
        count_of(on, sep_ok),
    );
    if off.is_empty() {
        s += &format!(
            "; least-saving agent {} % (no rule not flown)",
            range_of(on, Flight::least_saving_pct, 1)
        );
    } else {
        let off_spread = off
            .iter()
            .map(|f| f.saving_spread_pp())
            .fold(f64::INFINITY, f64::min);
        s += &format!(
            ", the spread of savings below no rule's least ({off_spread:.1} pp) in {}; \
             least-saving agent {} % (no rule {} %)",
            count_of(on, |f| f.saving_spread_pp() < off_spread),
            range_of(on, Flight::least_saving_pct, 1),
            range_of(off, Flight::least_saving_pct, 1),
        );
    }
    s
}

/// How the flights were flown, from the file's settings (`sc`) and the study's constants.
fn method(sc: &Scenario, n: usize, rule: &str) -> String {
    let ctrl = &sc.controller;
    let sep_text = match ctrl.separation.map(|s| s.min_m) {
        Some(m) => format!("its separation rows keep {m} m between centres"),
        None => "no separation rows".into(),
    };
    let seated = ctrl
        .leader_switch
        .as_ref()
        .map_or("(the file names no rule)".to_string(), |ls| {
            format!("{}", ls.seated_above)
        });
    let duration = sc.file.duration_s;
    let rules = Rule::ALL.len() - 1;
    let (after, speed, max_yield) = (SLOW[2].1, SLOW[4].1, SLOW[3].1);
    let every = sc.record_every_s;
    format!(
        "{n} drones under the one controller (the default: seat seeking, heading hold, \
         {sep_text}) for {duration:.0} s (`config/studies/{FILE}`), without \
         `controller.leader_switch` and with {rules} rules. **Peel-off** (the file's rule, \
         `peel_off`): {rule}. The yield's commands steer around the controller's QP, so its \
         separation rows hold the others off the leaver, not the leaver off them. The rules \
         that slow the leader where it is are kept for comparison: **slow down** (after \
         {after} s at E ≈ 0 the agent flies at {speed} v*₀ until E ≤ −{seated} W_seat or \
         {max_yield} s have passed, its turn rate the controller's), **+ side step** (turning \
         to θ_g + {SIDE_STEP_RAD} rad while yielding) and **+ followers' floor** (an agent \
         that is not yielding flies no slower than {FLOOR} v*₀, the yield at {FLOOR_YIELD} \
         v*₀). Every rule reads only the agent's own E, clock and the poses of the others it \
         already receives: decentralised, no messages, no roles, no knowledge of the flock's \
         size. Saving: each agent's mean drag from {WARMUP_S:.0} s to the end (rows every \
         {every} s; the first {WARMUP_S:.0} s hold the start from the line abreast) against \
         isolated flight at v*₀; front changes and the longest break of the formation are \
         counted from {WARMUP_S:.0} s on."
    )
}

/// The report's section: `flights` of the file's five drones (every rule: the figure, the
/// per-flight table, the claims), `more` further flights of no rule and the peel-off at
/// [`SIZES`] (with `flights`, the summary over seeds and sizes); an empty `more` leaves the
/// summary out.
pub fn section(
    ctx: &StudyContext,
    flights: &[Flight],
    more: &[Flight],
) -> Result<Section, PaperError> {
    let file = StudyFile::load(ctx, FILE)?;
    let sc = file.scenario(&[], 1)?;
    let ctrl = &sc.controller;
    let sep_min = ctrl.separation.map(|s| s.min_m);
    let path = ctx.out.join(FIGURE);
    let n = flights.first().map_or(0, size_of);
    let rows: Vec<(String, Vec<f64>)> = flights
        .iter()
        .map(|f| {
            let how = format!("switch {}", f.rule.name());
            (format!("seed {}, {how}", f.seed), f.saving_pct.clone())
        })
        .collect();
    let columns = (0..n).map(|i| format!("a{i}")).collect();
    let map = super::common::saving_map(columns, &rows, "agent", "flight");
    let duration = sc.file.duration_s;
    let style = plots::PlotStyle::default().with_title(format!(
        "mean drag saving of each agent, {WARMUP_S:.0}-{duration:.0} s ({n} drones, {})",
        file.command()
    ));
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
    let per_seed_changes = |r: Rule| {
        pick(r)
            .iter()
            .map(|f| f.front_changes.to_string())
            .collect::<Vec<_>>()
            .join("/")
    };
    let seeds: Vec<u64> = pick(Rule::Off).iter().map(|f| f.seed).collect();
    let mut claims = vec![
        Claim {
            id: "study.leader_switch.spread".into(),
            claim: format!(
                "leader switching evens out the agents' energy over a {duration:.0} s flight"
            ),
            paper: "– (future work)".into(),
            ours: format!(
                "spread of per-agent mean saving: {}; least-saving agent: {}; flock mean: {} \
                 (means over seeds {seeds:?})",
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
                    .map(|&r| format!("{} {}", r.name(), per_seed_changes(r)))
                    .collect::<Vec<_>>()
                    .join(", "),
            ),
            command: command.into(),
            verdict: Verdict::Measured,
        },
    ];
    let rule = match &ctrl.leader_switch {
        Some(ls) => describe_rule(ls, ctrl.epsilon),
        None => "(the file names no rule)".into(),
    };
    let (off, peel) = (pick(Rule::Off), pick(Rule::PeelOff));
    let mut body = format!("{}\n\n{table}\n", method(&sc, n, &rule));
    if !off.is_empty() && !peel.is_empty() {
        body += &findings(&off, &peel);
        let others: Vec<String> = [Rule::Slow, Rule::SideStep, Rule::Floor]
            .iter()
            .filter_map(|&r| {
                let fs = pick(r);
                (!fs.is_empty()).then(|| compare_rule(r, &fs, &off))
            })
            .collect();
        if !others.is_empty() {
            body += &format!("{}.", others.join(". "));
        }
    }
    if !more.is_empty() {
        let all: Vec<&Flight> = flights.iter().chain(more).collect();
        let sizes: Vec<usize> = SIZES
            .iter()
            .copied()
            .filter(|&k| all.iter().any(|f| size_of(f) == k))
            .collect();
        let sep_ok = |f: &Flight| sep_min.is_none_or(|m| f.min_separation_m >= m - 1e-3);
        let mut per_size = Vec::new();
        for &k in &sizes {
            let at = |r: Rule| -> Vec<&Flight> {
                all.iter()
                    .copied()
                    .filter(|f| size_of(f) == k && f.rule == r)
                    .collect()
            };
            let (on, off) = (at(Rule::PeelOff), at(Rule::Off));
            if !on.is_empty() {
                per_size.push(size_summary(k, &on, &off, &sep_ok));
            }
        }
        let ours = per_size.join("; ");
        body += &format!(
            "\n\n**One setting at every size** (the file's, the flock grown with \
             `--set line_abreast.count=N`, {duration:.0} s; no rule on the seeds shown):\
             \n\n{}\n{ours}.",
            sizes_table(&all, &sizes),
        );
        let sizes_text = sizes
            .iter()
            .map(usize::to_string)
            .collect::<Vec<_>>()
            .join(", ");
        claims.push(Claim {
            id: "study.leader_switch.sizes".into(),
            claim: format!(
                "one peel-off setting hands over the front, re-forms the V and evens the \
                 energy at {sizes_text} agents"
            ),
            paper: "– (future work)".into(),
            ours,
            command: command.into(),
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

/// `line_abreast.count` set to `n` agents.
pub fn sized(n: usize) -> Vec<(String, String)> {
    vec![("line_abreast.count".to_string(), n.to_string())]
}

/// The study as the report shows it.
pub fn run(ctx: &StudyContext) -> Result<Section, PaperError> {
    let both = [Rule::Off, Rule::PeelOff];
    let mut more = measure_rules(ctx, &MORE_SEEDS, None, &both, &[])?;
    for &n in &SIZES[1..] {
        more.extend(measure_rules(ctx, &SEEDS, None, &both, &sized(n))?);
        more.extend(measure_rules(
            ctx,
            &MORE_SEEDS,
            None,
            &[Rule::PeelOff],
            &sized(n),
        )?);
    }
    section(ctx, &measure(ctx, &SEEDS, None)?, &more)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flight of `rule` whose agents save `saving` %, its other figures fixed.
    fn flight(rule: Rule, seed: u64, saving: &[f64], front_changes: usize) -> Flight {
        Flight {
            seed,
            rule,
            saving_pct: saving.to_vec(),
            total_cost: saving.iter().map(|s| -s - 1.0).collect(),
            front_changes,
            longest_break_s: 10.0,
            mean_speed: 0.42,
            formation_share: 0.9,
            final_shape: sim::Shape::V,
            min_separation_m: 0.4,
            footprint_m: (2.0, 3.0),
        }
    }

    #[test]
    fn the_price_in_mean_saving_is_named_only_when_the_peel_off_saves_less() {
        let off = flight(Rule::Off, 1, &[0.0, 10.0, 12.0], 0);
        let costly = flight(Rule::PeelOff, 1, &[4.0, 6.0, 8.0], 2);
        let cheap = flight(Rule::PeelOff, 1, &[9.0, 10.0, 11.0], 2);
        let text = findings(&[&off], &[&costly]);
        assert!(
            text.contains("The price is the flock's mean saving, 6.0 %"),
            "{text}"
        );
        let text = findings(&[&off], &[&cheap]);
        assert!(!text.contains("price"), "{text}");
        assert!(
            text.contains("mean saving is 10.0 % against 7.3 %"),
            "{text}"
        );
    }

    fn refs(fs: &[Flight]) -> Vec<&Flight> {
        fs.iter().collect()
    }

    #[test]
    fn a_size_summary_counts_the_seeds_that_handed_over_instead_of_claiming_all() {
        let off = [flight(Rule::Off, 1, &[0.0, 10.0, 12.0], 0)];
        let every: Vec<Flight> = (1..=3)
            .map(|s| flight(Rule::PeelOff, s, &[5.0, 6.0, 7.0], 2))
            .collect();
        let mut some = every.clone();
        some[1].front_changes = 0;
        some[2].final_shape = sim::Shape::Echelon;
        let yes = |_: &Flight| true;
        let text = size_summary(3, &refs(&every), &refs(&off), &yes);
        assert!(text.contains("the front changed in all 3"), "{text}");
        assert!(text.contains("as a V in all 3"), "{text}");
        let text = size_summary(3, &refs(&some), &refs(&off), &yes);
        assert!(text.contains("the front changed in 2 of 3"), "{text}");
        assert!(text.contains("as a V in 2 of 3"), "{text}");
        let no = |_: &Flight| false;
        let text = size_summary(3, &refs(&some), &[], &no);
        assert!(
            text.contains("separation minimum in none of the 3"),
            "{text}"
        );
        assert!(text.contains("no rule not flown"), "{text}");
    }
}
