//! Heterogeneity (the paper's Sec. "On Heterogeneity"): "the slowest agents can be placed at
//! the front of the flock. This enables the faster agents in the rear, who receive
//! significantly larger upwash benefits, to fly slower", improving "the fuel consumption of
//! all UAVs". Five agents in an approximate V, each seat's agent chosen, with a spread in
//! C₁, C₂ or L; every seat's energy saving against the homogeneous flock's, and every agent's
//! against the same agents in the opposite order.

use super::common::{figure_err, run_many, StudyFile};
use super::StudyContext;
use crate::{Claim, PaperError, Section, Verdict};
use sim::Scenario;

/// The scenario file, under `config/studies/`.
pub const FILE: &str = "heterogeneity.yaml";
/// The study's plot file name.
pub const FIGURE: &str = "study_heterogeneity.png";
/// The seats, front first (the file's agent ids).
pub const SEATS: [&str; 5] = ["p0", "p1", "p2", "p3", "p4"];
/// Isolated-v* factors of the C₁ and C₂ spreads, slowest first.
pub const V_FACTORS: [f64; 5] = [0.9, 0.95, 1.0, 1.05, 1.1];
/// Lift factors of the L spread, heaviest first.
pub const L_FACTORS: [f64; 5] = [1.2, 1.1, 1.0, 0.9, 0.8];
/// A seat "gains" when its saving rises by more than this, percentage points.
pub const GAIN_PP: f64 = 0.1;

/// The parameter that differs between agents.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Spread {
    C1,
    C2,
    Lift,
}

impl Spread {
    pub const ALL: [Spread; 3] = [Spread::C1, Spread::C2, Spread::Lift];

    pub fn name(self) -> &'static str {
        match self {
            Spread::C1 => "C1",
            Spread::C2 => "C2",
            Spread::Lift => "L",
        }
    }

    /// The override of agent `k` of the spread (0 = slowest / heaviest), on `base`.
    fn value(self, base: &model::config::ParamsConfig, k: usize) -> (&'static str, f64) {
        match self {
            // v* = (C2/C1)^¼: a factor f on v* is f⁻⁴ on C1, f⁴ on C2.
            Spread::C1 => ("c1", base.c1 / V_FACTORS[k].powi(4)),
            Spread::C2 => ("c2", base.c2 * V_FACTORS[k].powi(4)),
            Spread::Lift => ("lift", base.lift * L_FACTORS[k]),
        }
    }
}

/// One flock: which spread and order (None = homogeneous), and each seat's saving.
#[derive(Debug, Clone, PartialEq)]
pub struct Flock {
    pub spread: Option<Spread>,
    /// The slowest (heaviest) agent in front, the others by seat; false: the reverse.
    pub slowest_front: bool,
    /// Energy saving of each seat ([`SEATS`] order) over the last 5 s, %.
    pub saving_pct: Vec<f64>,
    /// The front agent's final speed, m/s.
    pub front_speed: f64,
    /// Its shape at the end.
    pub shape: sim::Shape,
}

impl Flock {
    pub fn label(&self) -> String {
        match self.spread {
            None => "homogeneous".into(),
            Some(s) => format!(
                "{} spread, {} in front",
                s.name(),
                match (s, self.slowest_front) {
                    (Spread::Lift, true) => "heaviest",
                    (Spread::Lift, false) => "lightest",
                    (_, true) => "slowest",
                    (_, false) => "fastest",
                }
            ),
        }
    }
}

/// Everything the study measured: the homogeneous flock first, then per spread the
/// slowest-front and the fastest-front flocks.
#[derive(Debug, Clone, PartialEq)]
pub struct Heterogeneity {
    pub flocks: Vec<Flock>,
}

impl Heterogeneity {
    pub fn homogeneous(&self) -> Option<&Flock> {
        self.flocks.iter().find(|f| f.spread.is_none())
    }

    pub fn of(&self, s: Spread, slowest_front: bool) -> Option<&Flock> {
        self.flocks
            .iter()
            .find(|f| f.spread == Some(s) && f.slowest_front == slowest_front)
    }

    /// Followers (seats 1–4) whose saving with the spread's slowest agent in front beats the
    /// same seat of the homogeneous flock by more than [`GAIN_PP`].
    pub fn seats_gaining(&self, s: Spread) -> Option<usize> {
        let (h, f) = (self.homogeneous()?, self.of(s, true)?);
        Some(
            (1..SEATS.len())
                .filter(|&k| f.saving_pct[k] > h.saving_pct[k] + GAIN_PP)
                .count(),
        )
    }
}

/// Runs the study.
pub fn measure(ctx: &StudyContext) -> Result<Heterogeneity, PaperError> {
    let file = StudyFile::load(ctx, FILE)?;
    let base = file.scenario(&[], 0)?;
    let p = base.file.params;
    let mut cases: Vec<(Option<Spread>, bool)> = vec![(None, true)];
    for s in Spread::ALL {
        cases.push((Some(s), true));
        cases.push((Some(s), false));
    }
    let mut runs: Vec<(String, Scenario)> = Vec::new();
    for &(spread, slowest_front) in &cases {
        let sc = match spread {
            None => base.clone(),
            Some(s) => {
                let agents: Vec<String> = base
                    .file
                    .agents
                    .iter()
                    .enumerate()
                    .map(|(seat, a)| {
                        let k = if slowest_front {
                            seat
                        } else {
                            SEATS.len() - 1 - seat
                        };
                        let (key, v) = s.value(&p, k);
                        format!(
                            "{{id: {}, x: {}, y: {}, params: {{{key}: {v}}}}}",
                            a.id, a.x, a.y
                        )
                    })
                    .collect();
                file.scenario(&[("agents".into(), format!("[{}]", agents.join(", ")))], 0)?
            }
        };
        runs.push((
            format!("{FILE} ({spread:?}, slowest front {slowest_front})"),
            sc,
        ));
    }
    let results = run_many(ctx, &runs)?;
    let mut flocks = Vec::new();
    for (&(spread, slowest_front), r) in cases.iter().zip(&results) {
        let d = &r.summary.agents_detail;
        let saving_pct = SEATS
            .iter()
            .map(|id| {
                d.iter()
                    .find(|a| a.id == *id)
                    .map_or(f64::NAN, |a| a.energy_saving_pct)
            })
            .collect();
        flocks.push(Flock {
            spread,
            slowest_front,
            saving_pct,
            front_speed: d.first().map_or(f64::NAN, |a| a.final_speed),
            shape: r.summary.final_shape,
        });
    }
    Ok(Heterogeneity { flocks })
}

/// The claims of `h`: per spread, seat by seat against the homogeneous flock and agent by
/// agent against the reversed order, each verdict read off the savings.
fn claims_of(h: &Heterogeneity, command: &str) -> Vec<Claim> {
    let mut claims = Vec::new();
    for s in Spread::ALL {
        let (Some(hom), Some(slow), Some(fast)) = (h.homogeneous(), h.of(s, true), h.of(s, false))
        else {
            continue;
        };
        let gaining = h.seats_gaining(s).unwrap_or(0);
        let diff: Vec<String> = (1..SEATS.len())
            .map(|k| format!("{:+.1}", slow.saving_pct[k] - hom.saving_pct[k]))
            .collect();
        // The same agent in the two orders: agent k sits at seat k slowest-first and at
        // seat 4 − k fastest-first.
        let n = SEATS.len();
        let agent_gain = (0..n)
            .filter(|&k| slow.saving_pct[k] > fast.saving_pct[n - 1 - k] + GAIN_PP)
            .count();
        let (slow_word, fast_word) = if s == Spread::Lift {
            ("heaviest", "lightest")
        } else {
            ("slowest", "fastest")
        };
        let spread = s.name();
        let verdict = |all: bool| {
            if all {
                Verdict::Reproduced
            } else {
                Verdict::Differs
            }
        };
        claims.push(Claim {
            id: format!(
                "study.heterogeneity.{}.vs_homogeneous",
                spread.to_lowercase()
            ),
            claim: format!(
                "with a spread in {spread} and the {slow_word} agent in front, every follower \
                 saves more than the same seat of the homogeneous flock"
            ),
            paper: "heterogeneity, slowest in front, improves every UAV's fuel consumption \
                    (Sec. On Heterogeneity; no figure)"
                .into(),
            ours: format!(
                "{gaining} of {} followers gain more than {GAIN_PP} pp (seats p1…p{}: {} pp; \
                 front speed {:.3} vs {:.3} m/s; final shape {:?})",
                n - 1,
                n - 1,
                diff.join(", "),
                slow.front_speed,
                hom.front_speed,
                slow.shape,
            ),
            command: command.into(),
            verdict: verdict(gaining == n - 1),
        });
        let per_agent: Vec<String> = (0..n)
            .map(|k| format!("{:+.1}", slow.saving_pct[k] - fast.saving_pct[n - 1 - k]))
            .collect();
        claims.push(Claim {
            id: format!("study.heterogeneity.{}.vs_reversed", spread.to_lowercase()),
            claim: format!(
                "with a spread in {spread}, every agent saves more with the {slow_word} in \
                 front than with the {fast_word} in front"
            ),
            paper: "the slowest agents belong in front (Sec. On Heterogeneity; no figure)".into(),
            ours: format!(
                "{agent_gain} of {n} agents save more than {GAIN_PP} pp more ({slow_word} \
                 first … {fast_word}: {} pp)",
                per_agent.join(", ")
            ),
            command: command.into(),
            verdict: verdict(agent_gain == n),
        });
    }
    claims
}

/// The front seat's saving over every flock of `h`, in words: none in any flock (below
/// [`GAIN_PP`]: it has no upwash), or how much at most.
fn front_text(h: &Heterogeneity) -> String {
    let most = h
        .flocks
        .iter()
        .filter_map(|f| f.saving_pct.first().copied())
        .fold(f64::NEG_INFINITY, f64::max);
    if most < GAIN_PP {
        "the front agent saves nothing in any flock: it has no upwash".into()
    } else {
        format!("the front agent saves up to {most:.1} % in one flock")
    }
}

/// Writes the plot and returns the report section.
pub fn section(ctx: &StudyContext, h: &Heterogeneity) -> Result<Section, PaperError> {
    let duration = StudyFile::load(ctx, FILE)?
        .scenario(&[], 0)?
        .file
        .duration_s;
    let window = sim::engine::SAVING_WINDOW_S;
    let path = ctx.out.join(FIGURE);
    let rows: Vec<(String, Vec<f64>)> = h
        .flocks
        .iter()
        .map(|f| (f.label(), f.saving_pct.clone()))
        .collect();
    let columns = ["front p0", "inner p1", "inner p2", "outer p3", "outer p4"];
    let map = super::common::saving_map(
        columns.iter().map(|c| c.to_string()).collect(),
        &rows,
        "seat",
        "flock",
    );
    let style = plots::PlotStyle {
        width_px: 1800,
        ..plots::PlotStyle::default()
    }
    .with_title(format!(
        "energy saving per seat, last {window} s of {duration} s (testbed5, approximate V)"
    ));
    plots::plot_heatmap(&path, &map, &style).map_err(|e| figure_err(&path, e))?;

    let command = "cargo run --release -p paper --example studies -- --out DIR heterogeneity";
    let mut table = String::from(
        "| flock | front speed | shape | saving per seat p0 … p4 |\n|---|---|---|---|\n",
    );
    for f in &h.flocks {
        table += &format!(
            "| {} | {:.3} m/s | {:?} | {} |\n",
            f.label(),
            f.front_speed,
            f.shape,
            f.saving_pct
                .iter()
                .map(|v| format!("{v:.1} %"))
                .collect::<Vec<_>>()
                .join(" / ")
        );
    }
    let claims = claims_of(h, command);
    let factors = |f: &[f64]| {
        let (a, b) = (f.first().copied(), f.last().copied());
        format!("{}×–{}×", a.unwrap_or(f64::NAN), b.unwrap_or(f64::NAN))
    };
    let (v, l) = (factors(&V_FACTORS), factors(&L_FACTORS));
    let (n, front) = (SEATS.len(), front_text(h));
    let body = format!(
        "{n} agents with testbed5's parameters and its former controller (pinned in the file: \
         the paper's claim is about its constraint-driven controller, without our seat \
         seeking, heading hold or separation rows), started in v5_approx's approximate V \
         (`config/studies/{FILE}`), {duration:.0} s. A spread gives the agents isolated v* of \
         {v} (through C₁ or C₂) or weights {l} (L; v* in isolation unchanged, lower in upwash \
         for the heavier); the slowest (heaviest) sits in front and the fastest (lightest) in \
         an outer seat, or the reverse. Savings are each agent's drag saving against its own \
         isolated flight at its own v*, over the last {window} s. The paper's claim is read \
         seat by seat against the homogeneous flock ({front}), and agent by agent against the \
         reversed order.\n\n{table}"
    );
    Ok(Section {
        id: "study.heterogeneity".into(),
        title: "Future work: heterogeneity (slowest agents in front)".into(),
        body,
        claims,
        figures: vec![FIGURE.into()],
    })
}

/// The study as the report shows it.
pub fn run(ctx: &StudyContext) -> Result<Section, PaperError> {
    section(ctx, &measure(ctx)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flock(spread: Option<Spread>, slowest_front: bool, saving: [f64; 5]) -> Flock {
        Flock {
            spread,
            slowest_front,
            saving_pct: saving.to_vec(),
            front_speed: 0.42,
            shape: sim::Shape::V,
        }
    }

    /// The homogeneous flock and a C₁ spread whose slowest-front flock saves `slow`.
    fn study(slow: [f64; 5]) -> Heterogeneity {
        Heterogeneity {
            flocks: vec![
                flock(None, true, [0.0, 10.0, 10.0, 8.0, 8.0]),
                flock(Some(Spread::C1), true, slow),
                flock(Some(Spread::C1), false, [0.0, 5.0, 5.0, 5.0, 5.0]),
            ],
        }
    }

    fn verdict(h: &Heterogeneity, id: &str) -> Verdict {
        let claims = claims_of(h, "cmd");
        let c = claims.iter().find(|c| c.id == id).expect("claim");
        c.verdict.clone()
    }

    #[test]
    fn every_follower_gaining_reproduces_the_paper_and_one_seat_short_differs() {
        let id = "study.heterogeneity.c1.vs_homogeneous";
        let all = study([0.0, 11.0, 11.0, 9.0, 9.0]);
        assert_eq!(verdict(&all, id), Verdict::Reproduced);
        let short = study([0.0, 11.0, 11.0, 9.0, 7.0]);
        assert_eq!(verdict(&short, id), Verdict::Differs);
        // Against the reversed order the front agent (0 % both ways) cannot gain.
        assert_eq!(
            verdict(&all, "study.heterogeneity.c1.vs_reversed"),
            Verdict::Differs
        );
    }

    #[test]
    fn the_front_agent_is_said_to_save_nothing_only_when_no_flock_s_front_saves() {
        let h = study([0.0, 11.0, 11.0, 9.0, 9.0]);
        assert!(front_text(&h).contains("saves nothing in any flock"));
        let h = study([2.5, 11.0, 11.0, 9.0, 9.0]);
        assert_eq!(
            front_text(&h),
            "the front agent saves up to 2.5 % in one flock"
        );
    }
}
