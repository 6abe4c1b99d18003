//! The flocks: convergence from an approximate V (v5_approx), the 5-drone V (testbed5), the
//! 11-agent run of Fig. 5 (flock11), their seed rates, and open questions A (the paper's own
//! formulation from a line abreast) and C (the 11-agent front agent's speed).

use crate::report::{Claim, Section, Verdict};
use crate::runs::{
    draw, figures, file_arg, shipped, sim_command, sweep_command, Method, Runs, SEEDS,
};
use crate::{PaperError, StudyContext};
use sim::run::{paced_instants, RunResult, Summary};
use sim::{checks, Scenario, Shape};

/// Rate claims without a scenario test count as reproduced from this many of 12 seeds.
const RATE_OF_12: usize = 10;

/// "lo … hi" of the values with `d` decimals ("–" when there are none).
fn range(xs: impl IntoIterator<Item = f64>, d: usize) -> String {
    let (lo, hi) = xs
        .into_iter()
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    if lo > hi {
        "–".into()
    } else if (hi - lo).abs() < 0.5 * 10f64.powi(-(d as i32)) {
        format!("{lo:.d$}")
    } else {
        format!("{lo:.d$} … {hi:.d$}")
    }
}

/// The settings of a shipped file that the paper does not have, named.
fn departure(sc: &Scenario) -> String {
    let c = &sc.controller;
    let mut parts = vec![format!("ρ = {}", c.rho)];
    if let Some(a) = sc.file.params.accel_max {
        parts.push(format!("accel_max {a} m/s²"));
    }
    if let Some(h) = c.horizon_s {
        parts.push(format!("horizon {h} s"));
    }
    if let Some(f) = c.seat_target {
        parts.push(format!("seat target {f}"));
    }
    if c.seat_seeking.is_some() {
        parts.push("seat seeking".into());
    }
    if let Some(h) = c.heading_hold_s {
        parts.push(format!("heading hold {h} s"));
    }
    if let Some(sep) = c.separation {
        parts.push(format!("separation {} m", sep.min_m));
    }
    format!("{}, ours", parts.join(", "))
}

fn departs_or_differs(ok: bool, sc: &Scenario) -> Verdict {
    if ok {
        Verdict::Departs(departure(sc))
    } else {
        Verdict::Differs
    }
}

fn reproduced_or_differs(ok: bool) -> Verdict {
    if ok {
        Verdict::Reproduced
    } else {
        Verdict::Differs
    }
}

fn followers(s: &Summary) -> impl Iterator<Item = &sim::run::AgentDetail> {
    s.agents_detail.iter().filter(|a| a.leader.is_some())
}

/// "ok" or the check's reason.
fn said(r: &Result<(), String>) -> String {
    match r {
        Ok(()) => "holds".into(),
        Err(e) => format!("fails: {e}"),
    }
}

/// The front agent at the end of a run: (its travel along θ_g from its first sample, m; the
/// time that took, s; its mean commanded speed over the last half of the run, m/s).
pub(crate) fn front_pace(r: &RunResult, theta_g: f64) -> Option<(f64, f64, f64)> {
    let instants = paced_instants(&r.rows, theta_g);
    let (t_end, last) = instants.last()?;
    let front = last.iter().max_by(|a, b| a.along.total_cmp(&b.along))?;
    let (t0, start) = instants
        .iter()
        .find_map(|(t, p)| p.iter().find(|a| a.agent == front.agent).map(|a| (*t, a)))?;
    let half = 0.5 * (t_end - t0);
    let late: Vec<f64> = instants
        .iter()
        .filter(|(t, _)| *t >= t_end - half)
        .filter_map(|(_, p)| p.iter().find(|a| a.agent == front.agent).map(|a| a.v))
        .collect();
    let mean = late.iter().sum::<f64>() / late.len().max(1) as f64;
    Some((front.along - start.along, t_end - t0, mean))
}

/// Streamwise spread of the flock at the end of a run (along θ_g), m.
fn final_spread(r: &RunResult, theta_g: f64) -> f64 {
    paced_instants(&r.rows, theta_g)
        .last()
        .map_or(f64::NAN, |(_, p)| {
            let (lo, hi) = p
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| {
                    (a.min(q.along), b.max(q.along))
                });
            hi - lo
        })
}

pub(crate) fn sections(ctx: &StudyContext, runs: &Runs) -> Result<Vec<Section>, PaperError> {
    Ok(vec![
        v5_approx(ctx, runs)?,
        testbed5(ctx, runs)?,
        flock11(ctx, runs)?,
        seeds(runs)?,
        paper_method(ctx, runs)?,
        front_speed(runs)?,
    ])
}

fn v5_approx(ctx: &StudyContext, runs: &Runs) -> Result<Section, PaperError> {
    let (_, main, dir) = shipped(ctx, runs, "v5_approx")?;
    let s = &main.summary;
    let kept = checks::approximate_v_kept(s, "lead");
    let xs: Vec<f64> = followers(s).filter_map(|a| a.offset_x_over_mu).collect();
    let lead = s.agents_detail.iter().find(|a| a.id == "lead");
    let claims = vec![
        Claim {
            id: "v5_approx.kept".into(),
            claim: "agents started in an approximate V converge: the V holds, every follower in a wake seat just outside √2 b".into(),
            paper: "converge (Abstract, Sec. I, Thm 2)".into(),
            ours: format!(
                "{:?} from {} s to {} s; followers at x/μ = {}, |y|/b = {}, saving {} %; leader {} %; the check {}",
                s.final_shape,
                s.emergence_time_s.map_or("–".into(), |t| format!("{t:.1}")),
                s.duration_s,
                range(xs.iter().copied(), 2),
                range(followers(s).filter_map(|a| a.offset_y_over_b.map(f64::abs)), 2),
                range(followers(s).map(|a| a.energy_saving_pct), 1),
                lead.map_or("–".into(), |a| format!("{:.2}", a.energy_saving_pct)),
                said(&kept)
            ),
            command: sim_command("v5_approx"),
            verdict: reproduced_or_differs(kept.is_ok()),
        },
        Claim {
            id: "v5_approx.seat_x".into(),
            claim: "each follower's equilibrium is x = −μ behind its leader (Thm 2), within 0.1 μ".into(),
            paper: "x* = −μ".into(),
            ours: format!(
                "x/μ = {} after {} s (settling slowly behind the peak, the wake of the chain ahead adding up)",
                range(xs.iter().copied(), 2),
                s.duration_s
            ),
            command: sim_command("v5_approx"),
            verdict: reproduced_or_differs(xs.iter().all(|x| (x + 1.0).abs() <= 0.1)),
        },
    ];
    Ok(Section {
        id: "v5_approx".into(),
        title: "Convergence from an approximate V".into(),
        body: "Five agents at the testbed scale (Table II parameters, κ = 0) start in a rough V \
               (followers 0.3–0.75 m behind, 0.35–0.8 m aside) and fly the paper's settings: \
               ρ = 0, one step, no speed-change bound, no seat target (`config/v5_approx.yaml`)."
            .into(),
        claims,
        figures: figures(&dir, &["formation.png", "tracks.png"]),
    })
}

/// `<name>.edges`: both edge agents behind every inner one at `at_s` s.
fn edges_claim(name: &str, sc: &Scenario, r: &RunResult, at_s: f64, paper: &str) -> Claim {
    let edges = checks::edges_fall_back_first(r, at_s);
    Claim {
        id: format!("{name}.edges"),
        claim: format!(
            "from a line abreast the agents at the edge fall back first (both edges behind every inner agent at {at_s} s)"
        ),
        paper: paper.into(),
        ours: format!("seed {}: {}", r.summary.seed, said(&edges)),
        command: sim_command(name),
        verdict: departs_or_differs(edges.is_ok(), sc),
    }
}

fn testbed5(ctx: &StudyContext, runs: &Runs) -> Result<Section, PaperError> {
    let (sc, main, dir) = shipped(ctx, runs, "testbed5")?;
    let s = &main.summary;
    let v = checks::v_with_every_follower_seated(s, None);
    let cmd = sim_command("testbed5");
    let claims = vec![
        edges_claim(
            "testbed5",
            sc,
            main,
            3.0,
            "\"the agents at the edge of the formation quickly fall back\"",
        ),
        Claim {
            id: "testbed5.v".into(),
            claim: "a V emerges: one leader at v*₀, every follower seated and saving energy".into(),
            paper: "V (Fig. 6, 5 Crazyflies)".into(),
            ours: format!(
                "seed {}: {:?} from {} s, the front agent {} m along; followers save {} %; the check {}",
                s.seed,
                s.final_shape,
                s.emergence_time_s.map_or("–".into(), |t| format!("{t:.1}")),
                s.leader_travel_at_emergence_m.map_or("–".into(), |d| format!("{d:.2}")),
                range(followers(s).map(|a| a.energy_saving_pct), 1),
                said(&v)
            ),
            command: cmd.clone(),
            verdict: departs_or_differs(v.is_ok(), sc),
        },
    ];
    Ok(Section {
        id: "testbed5".into(),
        title: "The 5-drone V (the experiment)".into(),
        body: format!(
            "Five drones line abreast 0.5 m apart, jitter ±2 cm, 20 s, Table II parameters, \
             measured neighbour speeds (`config/testbed5.yaml`). The V emerges only with \
             settings the paper does not have: {}. Seed rates: the section \"Seed rates\".",
            departure(sc)
        ),
        claims,
        figures: figures(&dir, &["formation.png", "tracks.png", "speeds.png"]),
    })
}

fn flock11(ctx: &StudyContext, runs: &Runs) -> Result<Section, PaperError> {
    let (sc, main, dir) = shipped(ctx, runs, "flock11")?;
    let s = &main.summary;
    let v = checks::v_with_every_follower_seated(s, Some("a5"));
    let cmd = sim_command("flock11");
    let v_seeds: Vec<&RunResult> = runs
        .seeds("flock11", Method::Shipped)
        .into_iter()
        .filter(|r| checks::is_v_with_one_leader(&r.summary))
        .collect();
    let travels: Vec<f64> = v_seeds
        .iter()
        .filter_map(|r| r.summary.leader_travel_at_emergence_m)
        .collect();
    let in_band = |d: f64| (10.0..=15.0).contains(&d);
    let lead = s.agents_detail.iter().find(|a| a.leader.is_none());
    let claims = vec![
        edges_claim(
            "flock11",
            sc,
            main,
            4.0,
            "(Fig. 5: the line peels from the outside)",
        ),
        Claim {
            id: "flock11.v".into(),
            claim: "a V behind the centre agent a5: every follower seated and saving energy".into(),
            paper: "V (Fig. 5)".into(),
            ours: format!(
                "seed {}: {:?} from {} s; followers save {} %, the leader {}; the check {}",
                s.seed,
                s.final_shape,
                s.emergence_time_s.map_or("–".into(), |t| format!("{t:.1}")),
                range(followers(s).map(|a| a.energy_saving_pct), 1),
                lead.map_or("–".into(), |a| format!(
                    "{} {:.2} %",
                    a.id, a.energy_saving_pct
                )),
                said(&v)
            ),
            command: cmd.clone(),
            verdict: departs_or_differs(v.is_ok(), sc),
        },
        Claim {
            id: "flock11.emergence".into(),
            claim: "the formation begins to emerge when the front agent has flown 10–15 m".into(),
            paper: "10–15 m".into(),
            ours: format!(
                "seed {}: {} m; the {} V seeds of 1–12: {} m",
                s.seed,
                s.leader_travel_at_emergence_m
                    .map_or("–".into(), |d| format!("{d:.1}")),
                v_seeds.len(),
                range(travels.iter().copied(), 1)
            ),
            command: sweep_command("flock11", Method::Shipped),
            verdict: if !travels.is_empty() && travels.iter().all(|d| in_band(*d)) {
                Verdict::Departs(departure(sc))
            } else {
                Verdict::Differs
            },
        },
    ];
    Ok(Section {
        id: "fig5_flock11".into(),
        title: "Fig. 5: the 11-agent run".into(),
        body: format!(
            "Eleven agents line abreast 0.5 m apart, jitter ±5 mm, 60 s, Table II parameters \
             (`config/flock11.yaml`), with settings the paper does not have: {}. The front \
             agent's speed is open question C below.",
            departure(sc)
        ),
        claims,
        figures: figures(
            &dir,
            &["tracks.png", "formation.png", "costs.png", "speeds.png"],
        ),
    })
}

/// One markdown table row per run of the seeds.
fn seed_table(name: &str, rs: &[&RunResult], theta_g: f64) -> String {
    let mut t = format!(
        "\n\n`{}`:\n\n| seed | shape | V at s | front m at V | follower saving % | closest m | steady | spread m |\n|---|---|---|---|---|---|---|---|\n",
        file_arg(name)
    );
    for r in rs {
        let s = &r.summary;
        t += &format!(
            "| {} | {:?}{} | {} | {} | {} | {:.2} | {} | {:.2} |\n",
            s.seed,
            s.final_shape,
            if s.final_shape == Shape::V && !checks::is_v_with_one_leader(s) {
                " (2 leaders)"
            } else {
                ""
            },
            s.emergence_time_s.map_or("–".into(), |t| format!("{t:.1}")),
            s.leader_travel_at_emergence_m
                .map_or("–".into(), |d| format!("{d:.2}")),
            range(followers(s).map(|a| a.energy_saving_pct), 1),
            s.min_separation_m,
            s.speed_steady_share_min
                .map_or("–".into(), |x| format!("{:.0} %", 100.0 * x)),
            final_spread(r, theta_g),
        );
    }
    t
}

fn count(rs: &[&RunResult], f: impl Fn(&RunResult) -> bool) -> usize {
    rs.iter().filter(|r| f(r)).count()
}

/// `seeds.<name>`: a V with one leader from at least `min` of the 12 seeds, every follower of
/// each keeping pace at least `steady` of the time after (the scenario test's bounds).
fn v_rate_claim(
    name: &str,
    sc: &Scenario,
    rs: &[&RunResult],
    min: usize,
    steady: f64,
    paper: &str,
) -> Claim {
    let v_runs: Vec<&&RunResult> = rs
        .iter()
        .filter(|r| checks::is_v_with_one_leader(&r.summary))
        .collect();
    let pace: Vec<String> = rs
        .iter()
        .filter_map(|r| checks::followers_keep_pace(&r.summary, steady).err())
        .collect();
    let savings = v_runs.iter().flat_map(|r| {
        followers(&r.summary)
            .map(|a| a.energy_saving_pct)
            .collect::<Vec<_>>()
    });
    let shares = v_runs
        .iter()
        .filter_map(|r| r.summary.speed_steady_share_min.map(|x| 100.0 * x));
    Claim {
        id: format!("seeds.{name}"),
        claim: format!(
            "a V with one leader, every follower saving, from ≥ {min} of 12 perturbed lines; followers keep pace ≥ {:.0} % of the time after",
            100.0 * steady
        ),
        paper: paper.into(),
        ours: format!(
            "{} of {}; follower savings {} %; steady share {} %{}",
            v_runs.len(),
            rs.len(),
            range(savings, 1),
            range(shares, 1),
            if pace.is_empty() {
                String::new()
            } else {
                format!(" ({})", pace.join("; "))
            }
        ),
        command: sweep_command(name, Method::Shipped),
        verdict: departs_or_differs(v_runs.len() >= min && pace.is_empty(), sc),
    }
}

/// A rate claim without a scenario test: `check` passes in at least [`RATE_OF_12`] runs.
fn count_claim(
    id: &str,
    claim: &str,
    paper: &str,
    (name, method): (&str, Method),
    rs: &[&RunResult],
    check: &dyn Fn(&Summary) -> bool,
    note: &str,
) -> Claim {
    let ok = count(rs, |r| check(&r.summary));
    Claim {
        id: id.into(),
        claim: claim.into(),
        paper: paper.into(),
        ours: format!("{ok} of {} (final shapes: {}){note}", rs.len(), shapes(rs)),
        command: sweep_command(name, method),
        verdict: reproduced_or_differs(ok >= RATE_OF_12),
    }
}

fn seeds(runs: &Runs) -> Result<Section, PaperError> {
    let n = SEEDS.count();
    let mut claims = Vec::new();
    let mut body = format!(
        "Seeds 1–12 of each scenario as shipped (the seed places the jittered line; \
         v5_approx places every agent itself, so its seed moves nothing), run on every core \
         in one pool. Rate claims that a scenario test guards use its bound (`sim::checks`); \
         the others count as reproduced from {RATE_OF_12} of 12. \"steady\": the smallest \
         share of the time after the V a follower keeps within ±25 % of the front agent's \
         speed; \"spread\": the flock's streamwise extent at the end."
    );

    let pair = runs.seeds("pair", Method::Shipped);
    claims.push(count_claim(
        "seeds.pair",
        "the pair settles at Theorem 2's seat (echelon, every pair check)",
        "(one run)",
        ("pair", Method::Shipped),
        &pair,
        &|s| checks::pair_equilibrium(s).is_ok(),
        "",
    ));
    body += &seed_table("pair", &pair, runs.scenario("pair")?.controller.theta_g);

    let v5 = runs.seeds("v5_approx", Method::Shipped);
    let identical = v5.windows(2).all(|w| {
        w[0].rows
            .iter()
            .map(|r| r.s)
            .eq(w[1].rows.iter().map(|r| r.s))
    });
    claims.push(count_claim(
        "seeds.v5_approx",
        "the approximate V is kept",
        "converge",
        ("v5_approx", Method::Shipped),
        &v5,
        &|s| checks::approximate_v_kept(s, "lead").is_ok(),
        if identical {
            "; the 12 runs are identical: the file places every agent"
        } else {
            ""
        },
    ));

    for (name, min, steady, paper) in [
        (
            "testbed5",
            checks::TESTBED5_V_OF_12,
            checks::TESTBED5_STEADY_MIN,
            "V (one flight)",
        ),
        (
            "flock11",
            checks::FLOCK11_V_OF_12,
            checks::FLOCK11_STEADY_MIN,
            "V (one run)",
        ),
    ] {
        let sc = runs.scenario(name)?;
        let rs = runs.seeds(name, Method::Shipped);
        claims.push(v_rate_claim(name, sc, &rs, min, steady, paper));
        if name == "testbed5" {
            let soon: Vec<(f64, f64)> = rs
                .iter()
                .filter_map(|r| checks::v_soon(&r.summary))
                .collect();
            let travel_ok = soon
                .iter()
                .all(|(_, d)| checks::V_SOON_TRAVEL_M.contains(d));
            claims.push(Claim {
                id: "seeds.testbed5_soon".into(),
                claim: format!(
                    "the V is visible early: by {} s in ≥ {} of 12, the front agent ≤ 2.5 m along",
                    checks::V_SOON_S,
                    checks::TESTBED5_SOON_OF_12
                ),
                paper: "visible at 0.5 m of travel, clear by 2 m".into(),
                ours: format!(
                    "{} of {n} by {} s, at {} s, the front agent {} m along",
                    soon.len(),
                    checks::V_SOON_S,
                    range(soon.iter().map(|x| x.0), 1),
                    range(soon.iter().map(|x| x.1), 2)
                ),
                command: sweep_command("testbed5", Method::Shipped),
                verdict: departs_or_differs(
                    soon.len() >= checks::TESTBED5_SOON_OF_12 && travel_ok,
                    sc,
                ),
            });
        }
        body += &seed_table(name, &rs, sc.controller.theta_g);
    }
    Ok(Section {
        id: "seeds".into(),
        title: "Seed rates (seeds 1–12)".into(),
        body,
        claims,
        figures: Vec::new(),
    })
}

/// Shape counts "line n, V n, …" of the runs.
fn shapes(rs: &[&RunResult]) -> String {
    [Shape::Line, Shape::V, Shape::Echelon, Shape::Fragmented]
        .iter()
        .map(|sh| (sh, count(rs, |r| r.summary.final_shape == *sh)))
        .filter(|(_, k)| *k > 0)
        .map(|(sh, k)| format!("{sh:?} {k}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn paper_method(ctx: &StudyContext, runs: &Runs) -> Result<Section, PaperError> {
    let n = SEEDS.count();
    let mut claims = Vec::new();
    let mut figs = Vec::new();
    let mut body = format!(
        "The paper's own formulation: Problem 1 on the exact next-state \
         constraint E(p⁺, t + dt) − E(p, t) ≤ ρ·dt (SQP to 1e-10, then the paper's violation \
         check and Problem 2), ρ = 0, one step, no speed-change bound, no seat target \
         (`controller.constraint: next_state`; overrides {}), each scenario's own neighbour \
         speeds, seeds 1–12.",
        crate::runs::PAPER_METHOD
            .iter()
            .map(|(k, v)| format!("`{k}={v}`"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let mut answer = Vec::new();
    for name in ["testbed5", "flock11"] {
        let sc = runs.scenario(name)?;
        let rs = runs.seeds(name, Method::Paper);
        let v = count(&rs, |r| checks::is_v_with_one_leader(&r.summary));
        let spreads: Vec<f64> = rs
            .iter()
            .map(|r| final_spread(r, sc.controller.theta_g) / sc.file.params.mu)
            .collect();
        let line = count(&rs, |r| r.summary.final_shape == Shape::Line);
        answer.push(format!("{name}: a line in {line} of {n}, a V in {v}"));
        claims.push(Claim {
            id: format!("q_a.{name}"),
            claim: format!(
                "the paper's formulation (ρ = 0, next-state constraint) gives the V from a line abreast ({name})"
            ),
            paper: "yes (Fig. 5; the experiment)".into(),
            ours: format!(
                "final shapes of {n}: {}; a V with one leader in {v}; streamwise spread at the end {} μ (a line: < 0.25 μ)",
                shapes(&rs),
                range(spreads.iter().copied(), 3)
            ),
            command: sweep_command(name, Method::Paper),
            verdict: reproduced_or_differs(v >= RATE_OF_12),
        });
        let main = runs.main(name, Method::Paper)?;
        let dir = draw(ctx, &format!("paper_method_{name}"), sc, main)?;
        figs.extend(figures(&dir, &["formation.png", "speeds.png"]));
        body += &seed_table(name, &rs, sc.controller.theta_g);
    }
    claims.push(count_claim(
        "q_a.pair",
        "with the paper's formulation the pair still settles at Theorem 2's seat",
        "yes (Sec. V-B)",
        ("pair", Method::Paper),
        &runs.seeds("pair", Method::Paper),
        &|s| checks::pair_equilibrium(s).is_ok(),
        "",
    ));
    claims.push(count_claim(
        "q_a.v5_approx",
        "with the paper's formulation the approximate V is kept",
        "converge",
        ("v5_approx", Method::Paper),
        &runs.seeds("v5_approx", Method::Paper),
        &|s| checks::approximate_v_kept(s, "lead").is_ok(),
        "",
    ));
    body = format!(
        "Answer: **{}** with the paper's own formulation; the pair and the approximate V \
         behave as the paper says (below). ρ = 0 makes the constraint homogeneous in the \
         wake's strength (docs/emergence.md), so nothing makes the edges fall \
         back. The figures show seed {} of testbed5 and seed {} of flock11 flown this way.\n\n{body}",
        answer.join("; "),
        runs.scenario("testbed5")?.file.seed,
        runs.scenario("flock11")?.file.seed,
    );
    Ok(Section {
        id: "q_paper_method".into(),
        title: "Open question A: the paper's own formulation from a line abreast".into(),
        body,
        claims,
        figures: figs,
    })
}

fn front_speed(runs: &Runs) -> Result<Section, PaperError> {
    let sc = runs.scenario("flock11")?;
    let theta_g = sc.controller.theta_g;
    let v_iso = (sc.file.params.c2 / sc.file.params.c1).powf(0.25);
    let main = runs.main("flock11", Method::Shipped)?;
    let (travel, took, late) = front_pace(main, theta_g).ok_or_else(|| PaperError::Run {
        what: file_arg("flock11"),
        reason: "no samples".into(),
    })?;
    let paces = |m: Method| -> Vec<(f64, f64, f64)> {
        runs.seeds("flock11", m)
            .into_iter()
            .filter_map(|r| front_pace(r, theta_g))
            .collect()
    };
    let (shipped, paper) = (paces(Method::Shipped), paces(Method::Paper));
    let paper_speed = 35.0 / 60.0;
    let claims = vec![
        Claim {
            id: "q_c.front_travel".into(),
            claim: "the 11-agent front agent covers ~35 m in ~60 s".into(),
            paper: format!("~35 m in ~60 s ({paper_speed:.2} m/s)"),
            ours: format!(
                "seed {}: {travel:.1} m in {took:.1} s ({:.3} m/s); seeds 1–12: {} m",
                sc.file.seed,
                travel / took,
                range(shipped.iter().map(|p| p.0), 1)
            ),
            command: sim_command("flock11"),
            verdict: reproduced_or_differs((travel - 35.0).abs() <= 0.1 * 35.0),
        },
        Claim {
            id: "q_c.leader_speed".into(),
            claim: "the front agent flies its isolated optimum v*₀ = (C₂/C₁)^¼, the most Lemma 2 allows an agent with W ≥ 0".into(),
            paper: format!("{paper_speed:.2} m/s implied, above v*₀ = {v_iso:.3} m/s"),
            ours: format!(
                "mean over the last 30 s: seed {}: {late:.3} m/s; seeds 1–12: {} m/s as shipped, {} m/s with the paper's formulation",
                sc.file.seed,
                range(shipped.iter().map(|p| p.2), 3),
                range(paper.iter().map(|p| p.2), 3)
            ),
            command: sim_command("flock11"),
            verdict: reproduced_or_differs((late - paper_speed).abs() <= 0.1 * paper_speed),
        },
    ];
    Ok(Section {
        id: "q_front_speed".into(),
        title: "Open question C: the 11-agent front agent's speed".into(),
        body: format!(
            "Answer: **ours flies v*₀ = {v_iso:.3} m/s ({travel:.1} m in {took:.0} s), not the \
             paper's {paper_speed:.2} m/s.** A leader has W ≈ 0, so Problem 2 and Problem 1 both \
             aim at v*₀ (Lemma 2: upwash only lowers v*); flying faster costs drag and nothing \
             in the controller asks for it. The paper's 35 m would need its front agent to \
             fly {:.0} % above v*₀ for the whole minute, or other C₁, C₂ than Table II's. \
             Figure: flock11's speeds with v*₀ marked (`flock11/speeds.png`).",
            100.0 * (paper_speed / v_iso - 1.0)
        ),
        claims,
        figures: vec!["flock11/speeds.png".into()],
    })
}
