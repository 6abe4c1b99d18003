//! The Raven pair (Section V-B): Fig. 4's costs, Table I, and open question B, the constant
//! behind Table I's magnitudes.

use crate::report::{Claim, Section, Verdict};
use crate::runs::{figures, shipped, sim_command, Runs};
use crate::{PaperError, StudyContext};
use sim::checks;
use sim::run::{AgentDetail, RunResult};

/// Table I (front, rear): total ∫E dt, maximum and minimum of E.
pub(crate) const TABLE1_TOTAL: (f64, f64) = (-35.2, -155.2);
pub(crate) const TABLE1_MAX: (f64, f64) = (-0.3, -0.3);
pub(crate) const TABLE1_MIN: (f64, f64) = (-2.1, -9.8);

/// Figures within this fraction of the paper's count as reproduced.
const CLOSE: f64 = 0.1;

fn close(ours: f64, paper: f64) -> bool {
    (ours - paper).abs() <= CLOSE * paper.abs()
}

fn pair_row(front: f64, rear: f64) -> String {
    format!("{front:.2} / {rear:.2}")
}

/// When an agent's E settles: the earliest time from which every later sample is within
/// `frac` of the agent's largest |E| of its end value, s.
fn settles_at(r: &RunResult, agent: usize, frac: f64) -> f64 {
    let es: Vec<(f64, f64)> = r
        .rows
        .iter()
        .filter(|row| row.agent == agent)
        .map(|row| (row.s.t, row.s.e))
        .collect();
    let Some(&(_, end)) = es.last() else {
        return f64::NAN;
    };
    let scale = es.iter().fold(0.0f64, |m, (_, e)| m.max(e.abs()));
    let mut t = es.last().map_or(f64::NAN, |x| x.0);
    for &(ti, e) in es.iter().rev() {
        if (e - end).abs() > frac * scale {
            break;
        }
        t = ti;
    }
    t
}

pub(crate) fn sections(ctx: &StudyContext, runs: &Runs) -> Result<Vec<Section>, PaperError> {
    let (_, main, dir) = shipped(ctx, runs, "pair")?;
    let s = &main.summary;
    let (front, rear) = checks::pair_front_rear(s).map_err(|reason| PaperError::Run {
        what: "config/pair.yaml".into(),
        reason,
    })?;
    let cmd = sim_command("pair");
    let idx = |a: &AgentDetail| main.ids.iter().position(|id| *id == a.id).unwrap_or(0);
    let mut claims = Vec::new();
    let eq = checks::pair_equilibrium(s);
    claims.push(Claim {
        id: "pair.equilibrium".into(),
        claim: "two agents from a line abreast fall into leader and follower; the follower settles at Theorem 2's seat (echelon)".into(),
        paper: "x = −μ, y > √2 b (Fig. 1, Thm 2)".into(),
        ours: match &eq {
            Ok(()) => format!(
                "{:?}, follower at x/μ = {:.2}, |y|/b = {:.2}; saves {:.1} % of drag, leader {:.2} % at {:.2} m/s (v*₀ {:.2})",
                s.final_shape,
                rear.offset_x_over_mu.unwrap_or(f64::NAN),
                rear.offset_y_over_b.unwrap_or(f64::NAN).abs(),
                rear.energy_saving_pct,
                front.energy_saving_pct,
                front.final_speed,
                s.params.v_star_isolated
            ),
            Err(e) => format!("not reproduced: {e}"),
        },
        command: cmd.clone(),
        verdict: if eq.is_ok() { Verdict::Reproduced } else { Verdict::Differs },
    });
    let rows = [
        (
            "table1.total",
            "total cost ∫E dt (m²)",
            TABLE1_TOTAL,
            (front.total_cost, rear.total_cost),
        ),
        (
            "table1.max",
            "maximum cost (m²/s)",
            TABLE1_MAX,
            (front.max_cost, rear.max_cost),
        ),
        (
            "table1.min",
            "minimum cost (m²/s)",
            TABLE1_MIN,
            (front.min_cost, rear.min_cost),
        ),
    ];
    for (id, what, paper, ours) in rows {
        claims.push(Claim {
            id: id.into(),
            claim: format!("Table I, {what}, front / rear"),
            paper: pair_row(paper.0, paper.1),
            ours: pair_row(ours.0, ours.1),
            command: cmd.clone(),
            verdict: if close(ours.0, paper.0) && close(ours.1, paper.1) {
                Verdict::Reproduced
            } else {
                Verdict::Differs
            },
        });
    }
    let ratio_ok = front.total_cost < 0.0
        && rear.total_cost < 0.0
        && rear.total_cost <= checks::PAIR_REAR_OVER_FRONT_MIN * front.total_cost;
    claims.push(Claim {
        id: "table1.rear_over_front".into(),
        claim: format!(
            "Table I: both benefit, the rear's total at least {}× the front's",
            checks::PAIR_REAR_OVER_FRONT_MIN
        ),
        paper: format!("{:.1}×", TABLE1_TOTAL.1 / TABLE1_TOTAL.0),
        ours: format!("{:.1}×", rear.total_cost / front.total_cost),
        command: cmd.clone(),
        verdict: if ratio_ok {
            Verdict::Reproduced
        } else {
            Verdict::Differs
        },
    });
    let t_end = s.duration_s;
    let settle = (
        settles_at(main, idx(front), CLOSE),
        settles_at(main, idx(rear), CLOSE),
    );
    claims.push(Claim {
        id: "fig4.steady".into(),
        claim: "Fig. 4: the cost stays roughly constant over the last 10 s (a steady configuration)".into(),
        paper: "\"relatively constant for the last 10 seconds\"".into(),
        ours: format!(
            "E within {:.0} % (of its largest |E|) of its end value from {:.1} s (front) and {:.1} s (rear) of {t_end} s",
            100.0 * CLOSE,
            settle.0,
            settle.1
        ),
        command: cmd.clone(),
        verdict: if settle.0.max(settle.1) <= t_end - 10.0 {
            Verdict::Reproduced
        } else {
            Verdict::Differs
        },
    });
    let table = Section {
        id: "fig4_table1".into(),
        title: "Fig. 4 and Table I: the Raven pair".into(),
        body: format!(
            "Two RQ-11 Ravens line abreast 1.4 m apart, κ = 0.25, ρ = 0, 20 s, dt = 0.01 s, \
             seed {} (`config/pair.yaml`; μ, σ, ε and the upwash calibration are ours). \
             Table I's magnitudes are within {:.0} % of the paper's to count as reproduced; \
             open question B below asks what constant separates them.",
            s.seed,
            100.0 * CLOSE
        ),
        claims,
        figures: figures(&dir, &["costs.png", "tracks.png", "speeds.png"]),
    };
    Ok(vec![table, table1_constant(runs, front, rear)?])
}

/// Open question B: is there one constant (units of W, span normalisation, Γ, dt or the
/// integration) that maps our Table I onto the paper's?
fn table1_constant(
    runs: &Runs,
    front: &AgentDetail,
    rear: &AgentDetail,
) -> Result<Section, PaperError> {
    let ratios = [
        ("total front", TABLE1_TOTAL.0 / front.total_cost),
        ("total rear", TABLE1_TOTAL.1 / rear.total_cost),
        ("max front", TABLE1_MAX.0 / front.max_cost),
        ("max rear", TABLE1_MAX.1 / rear.max_cost),
        ("min front", TABLE1_MIN.0 / front.min_cost),
        ("min rear", TABLE1_MIN.1 / rear.min_cost),
    ];
    let (lo, hi) = ratios
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| {
            (a.min(r.1), b.max(r.1))
        });
    let listed = ratios
        .iter()
        .map(|(k, r)| format!("{k} {r:.1}"))
        .collect::<Vec<_>>()
        .join(", ");
    // A constant on E (W's units, Γ, the span normalisation) scales all six alike; one on dt or
    // the integration only the totals, which still differ from each other.
    let one_constant = hi / lo <= 1.0 + CLOSE;
    let totals_alike = {
        let (a, b) = (ratios[0].1, ratios[1].1);
        (a / b - 1.0).abs() <= CLOSE
    };
    // The σ each row asks for (docs/paper_table1.md): under ρ = 0, Table I's max is the start's
    // E and its min the seat's; for one source E = g(x)·e₀(y).
    let sc = runs.scenario("pair")?;
    let m = sc
        .file
        .params
        .to_model()
        .map_err(|source| PaperError::Model {
            what: "pair params".into(),
            source,
        })?;
    let (b, mu, kappa) = (m.b(), m.params.wake.mu, m.params.kappa);
    let e0 = |y: f64| {
        let p = m.wake.effect(b, -mu, y);
        kappa * p.m.abs() - p.w
    };
    let y_seat = golden_min(&e0, b, 4.0 * b);
    let spacing = sc.file.line_abreast.map_or(2.0 * b, |l| l.spacing_m);
    let span_ratio = e0(y_seat) / e0(spacing);
    let rear_g0 = span_ratio * TABLE1_MAX.1 / TABLE1_MIN.1;
    let front_g0 = (TABLE1_MIN.0 / TABLE1_MIN.1).powf(0.25);
    let sigma_over_mu = |g0: f64| 1.0 / (2.0 * (1.0 / g0).ln()).sqrt();
    let (s_rear, s_front) = (sigma_over_mu(rear_g0), sigma_over_mu(front_g0));
    let claims = vec![
        Claim {
            id: "table1.constant".into(),
            claim: "one constant maps our Table I onto the paper's (a constant on W, M or E scales every entry alike)".into(),
            paper: "−35.2 / −155.2, −0.3 / −0.3, −2.1 / −9.8 (no constant stated)".into(),
            ours: format!(
                "paper / ours, row by row: {listed}; spread {lo:.1}…{hi:.1} (one constant would give one ratio); the totals alone {} (a constant on dt or the integration)",
                if totals_alike { "agree" } else { "differ too" }
            ),
            command: "anseroids reproduce (or: python scripts/paper/table1.py config/pair.yaml)".into(),
            verdict: if one_constant { Verdict::Reproduced } else { Verdict::Differs },
        },
        Claim {
            id: "table1.sigma".into(),
            claim: "one wake width σ explains both the rear's start-to-seat gain (max/min) and the front's share (min front / min rear)".into(),
            paper: "(σ not given)".into(),
            ours: format!(
                "the rear's row needs σ = {s_rear:.2} μ, the front's σ = {s_front:.2} μ (ours {:.2} μ); the seat at |y| = {:.2} b, span part seat/start {span_ratio:.5}",
                m.params.wake.sigma / mu,
                y_seat / b
            ),
            command: "anseroids reproduce (or: python scripts/paper/table1.py config/pair.yaml)".into(),
            verdict: if (s_rear / s_front - 1.0).abs() <= CLOSE {
                Verdict::Reproduced
            } else {
                Verdict::Differs
            },
        },
    ];
    Ok(Section {
        id: "q_table1_constant".into(),
        title: "Open question B: Table I's constant".into(),
        body: format!(
            "Answer: **no single constant reproduces Table I** (ratios {lo:.1}…{hi:.1} across \
             its six entries), and no single σ either. The ratio of the totals is the one \
             figure that agrees (Table I's rear/front row above). The reconstruction, with \
             the same arithmetic in Python, is in `docs/paper_table1.md` \
             (`scripts/paper/table1.py`). Figure: the pair's cost over time (`pair/costs.png`, \
             Fig. 4)."
        ),
        claims,
        figures: vec!["pair/costs.png".into()],
    })
}

/// Minimum of a unimodal `f` on [a, c] by golden-section search (60 steps: ~1e-12 of the width).
fn golden_min(f: &dyn Fn(f64) -> f64, mut a: f64, mut c: f64) -> f64 {
    let r = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let (y1, y2) = (c - r * (c - a), a + r * (c - a));
        if f(y1) < f(y2) {
            c = y2;
        } else {
            a = y1;
        }
    }
    0.5 * (a + c)
}
