//! The paper's results as the offline simulator reproduces them, and the simulator's own
//! guarantees (determinism, open system, clear errors).

use sim::run::RunResult;
use sim::{run, Scenario, Shape};
use std::path::{Path, PathBuf};

fn config(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../config")
        .join(name)
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn simulate(path: &Path) -> RunResult {
    let sc = Scenario::load(path).expect("valid scenario");
    run(&sc, &mut |_, _| {}).expect("run")
}

/// In its leader's upwash, at x/μ and |y|/b within the given ranges of that leader.
fn assert_seated(
    a: &sim::run::AgentDetail,
    x_over_mu: std::ops::RangeInclusive<f64>,
    y_over_b: std::ops::RangeInclusive<f64>,
) {
    assert!(
        a.leader.is_some() && a.final_W > 0.0,
        "{} is out of the wake",
        a.id
    );
    let ox = a.offset_x_over_mu.unwrap_or(f64::NAN);
    let oy = a.offset_y_over_b.unwrap_or(f64::NAN).abs();
    assert!(x_over_mu.contains(&ox), "{}: x/μ = {ox}", a.id);
    assert!(y_over_b.contains(&oy), "{}: |y|/b = {oy}", a.id);
}

#[test]
fn pair_settles_into_theorem_two_equilibrium_with_table_one_costs() {
    let r = simulate(&config("pair.yaml"));
    let s = &r.summary;
    assert_eq!(s.final_shape, Shape::Echelon);
    let (rear, front) = {
        let a = &s.agents_detail;
        if a[0].leader.is_some() && a[0].offset_x_over_mu.unwrap_or(0.0) < 0.0 {
            (&a[0], &a[1])
        } else {
            (&a[1], &a[0])
        }
    };
    // Theorem 2: about μ behind, just outside √2 b sideways.
    let ox = rear.offset_x_over_mu.expect("follower has a leader");
    let oy = rear.offset_y_over_b.expect("follower has a leader").abs();
    assert!((-1.3..=-0.7).contains(&ox), "offset_x_over_mu = {ox}");
    assert!((1.42..=2.5).contains(&oy), "offset_y_over_b = {oy}");
    // Table I: both benefit, the rear at least three times as much.
    assert!(front.total_cost < 0.0 && rear.total_cost < 0.0);
    assert!(
        rear.total_cost <= 3.0 * front.total_cost,
        "rear {} front {}",
        rear.total_cost,
        front.total_cost
    );
    // Plausible savings: follower 5–15 % of drag, leader near zero.
    assert!(
        (5.0..=15.0).contains(&rear.energy_saving_pct),
        "{}",
        rear.energy_saving_pct
    );
    assert!(
        front.energy_saving_pct.abs() < 1.0,
        "{}",
        front.energy_saving_pct
    );
    // The leader ends near its isolated optimum speed.
    let v_iso = s.params.v_star_isolated;
    assert!(
        (front.final_speed - v_iso).abs() < 0.02 * v_iso,
        "{} vs {v_iso}",
        front.final_speed
    );
}

#[test]
fn same_seed_gives_the_same_trajectory_bit_for_bit() {
    let a = simulate(&config("testbed5.yaml"));
    let b = simulate(&config("testbed5.yaml"));
    assert_eq!(a.rows, b.rows);
}

#[test]
fn another_seed_places_the_line_differently() {
    let a = Scenario::load_with_seed(&config("testbed5.yaml"), Some(1)).unwrap();
    let b = Scenario::load_with_seed(&config("testbed5.yaml"), Some(2)).unwrap();
    assert_ne!(a.agents[0].x, b.agents[0].x);
}

#[test]
fn agents_join_and_leave_at_their_times_with_their_own_parameters() {
    let r = simulate(&data("open_system.yaml"));
    let late = r.ids.iter().position(|i| i == "late").unwrap();
    let a0 = r.ids.iter().position(|i| i == "a0").unwrap();
    let times = |k: usize| {
        r.rows
            .iter()
            .filter(|row| row.agent == k)
            .map(|row| row.s.t)
            .collect::<Vec<_>>()
    };
    let (tl, t0) = (times(late), times(a0));
    assert!(
        tl.first().is_some_and(|t| (*t - 2.0).abs() < 0.06),
        "late joins at 2 s: {:?}",
        tl.first()
    );
    assert!(
        t0.last().is_some_and(|t| *t < 4.0 && *t > 3.9),
        "a0 leaves at 4 s: {:?}",
        t0.last()
    );
    // The late agent's own parameters are reported.
    let d = r
        .summary
        .agents_detail
        .iter()
        .find(|d| d.id == "late")
        .unwrap();
    assert!(d.params.is_some_and(|p| p.c1 == 150000.0));
    assert_eq!(
        r.summary
            .agents_detail
            .iter()
            .find(|d| d.id == "a0")
            .unwrap()
            .left_s,
        Some(4.0)
    );
}

#[test]
fn every_scenario_in_config_is_valid() {
    for name in [
        "pair.yaml",
        "flock11.yaml",
        "testbed5.yaml",
        "v5_approx.yaml",
    ] {
        Scenario::load(&config(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    Scenario::load(&data("valid_minimal.yaml")).expect("valid");
}

fn error_of(name: &str) -> String {
    Scenario::load(&data(name))
        .expect_err("must be rejected")
        .to_string()
}

#[test]
fn an_unknown_key_is_rejected_naming_file_field_and_key() {
    let e = error_of("unknown_key.yaml");
    assert!(
        e.contains("unknown_key.yaml") && e.contains("params") && e.contains("wingspan"),
        "{e}"
    );
}

#[test]
fn a_wrong_type_names_the_field() {
    let e = error_of("wrong_type.yaml");
    assert!(
        e.contains("wrong_type.yaml") && e.contains("`dt`") && e.contains("invalid type"),
        "{e}"
    );
}

#[test]
fn v_min_not_below_v_max_names_v_max() {
    let e = error_of("vmin_above_vmax.yaml");
    assert!(e.contains("params.v_max") && e.contains("> v_min"), "{e}");
}

#[test]
fn a_negative_span_names_b() {
    let e = error_of("negative_b.yaml");
    assert!(e.contains("params.b") && e.contains("> 0"), "{e}");
}

#[test]
fn a_negative_speed_change_bound_names_accel_max() {
    let e = error_of("negative_accel_max.yaml");
    assert!(e.contains("accel_max") && e.contains("> 0"), "{e}");
}

#[test]
fn a_seat_target_above_one_names_controller_seat_target() {
    let e = error_of("seat_target_above_one.yaml");
    assert!(
        e.contains("seat_target_above_one.yaml")
            && e.contains("controller.seat_target")
            && e.contains("(0, 1)"),
        "{e}"
    );
}

/// Each checked-in scenario under tests/data/invalid/ that asks for an unbounded run, the field
/// its error must name and fragments of the reason (the bound and the value got).
const TOO_BIG: &[(&str, &str, &[&str])] = &[
    (
        "duration_too_long.yaml",
        "duration_s",
        &["<= 3600 s", "got 7200 s"],
    ),
    ("dt_too_small.yaml", "dt", &[">= 0.0001 s", "got 0.00001 s"]),
    (
        "too_many_steps.yaml",
        "dt",
        &["36000000 steps, more than 10000000"],
    ),
    (
        "too_many_agents.yaml",
        "line_abreast.count",
        &["1..=10000", "got 20000"],
    ),
    (
        "too_many_agent_steps.yaml",
        "agents",
        &["10000 agents × 360000 steps", "more than 2000000000"],
    ),
];

#[test]
fn scenarios_asking_for_an_unbounded_run_are_refused_naming_the_bound() {
    for (name, field, fragments) in TOO_BIG {
        let path = data(&format!("invalid/{name}"));
        match Scenario::load(&path) {
            Ok(_) => panic!("{name}: loaded, must be refused"),
            Err(sim::ConfigError::Invalid {
                file,
                field: f,
                reason,
            }) => {
                assert_eq!(file, path, "{name}");
                assert_eq!(f, *field, "{name}: {reason}");
                for frag in *fragments {
                    assert!(reason.contains(frag), "{name}: {reason:?} lacks {frag:?}");
                }
            }
            Err(e) => panic!("{name}: {e}, expected ConfigError::Invalid"),
        }
    }
}

#[test]
fn the_bounds_themselves_are_allowed() {
    let text = std::fs::read_to_string(data("valid_minimal.yaml")).unwrap();
    // An hour at 1 kHz is 3.6 M steps: inside both bounds.
    let at_bounds = text
        .replace(
            "duration_s: 1.0",
            &format!("duration_s: {}", sim::scenario::MAX_DURATION_S),
        )
        .replace("dt: 0.01", "dt: 0.001");
    Scenario::from_yaml(&at_bounds, Path::new("x.yaml")).expect("an hour at 1 kHz is allowed");
    let smallest_dt = text.replace("dt: 0.01", "dt: 0.0001");
    Scenario::from_yaml(&smallest_dt, Path::new("x.yaml")).expect("MIN_DT_S is allowed");
}

#[test]
fn a_missing_file_says_it_cannot_be_read() {
    let e = error_of("does_not_exist.yaml");
    assert!(
        e.contains("does_not_exist.yaml") && e.contains("cannot read"),
        "{e}"
    );
}

#[test]
fn an_approximate_v_is_kept_with_every_follower_in_a_wake_seat() {
    // The paper's convergence claim: from a rough V, each follower ends in a seat about μ
    // behind its leader and just outside √2 b sideways, and the V holds throughout.
    let r = simulate(&config("v5_approx.yaml"));
    let s = &r.summary;
    assert_eq!(s.final_shape, Shape::V);
    assert_eq!(
        s.emergence_time_s,
        Some(0.5),
        "the V must hold from the first sample"
    );
    for a in s.agents_detail.iter().filter(|a| a.id != "lead") {
        assert_seated(a, -2.0..=-0.5, 1.42..=2.5);
        assert!(a.energy_saving_pct > 0.0 && a.energy_saving_pct < 20.0);
    }
    let lead = s
        .agents_detail
        .iter()
        .find(|a| a.id == "lead")
        .expect("lead");
    assert!(lead.energy_saving_pct.abs() < 1.0);
}

/// Both edge agents (the outermost at the start) are at least 3 cm behind every other agent at
/// `t` s: the paper's "the agents at the edge of the formation quickly fall back".
fn assert_edges_fall_back_first(r: &RunResult, t: f64) {
    let at = |agent: usize, t: f64| {
        r.rows
            .iter()
            .find(|row| row.agent == agent && (row.s.t - t).abs() < 1e-6)
            .map(|row| (row.s.x, row.s.y))
            .expect("recorded sample")
    };
    let n = r.ids.len();
    let mut by_y: Vec<usize> = (0..n).collect();
    by_y.sort_by(|&a, &b| at(a, 0.0).1.total_cmp(&at(b, 0.0).1));
    let (edges, inner) = ([by_y[0], by_y[n - 1]], &by_y[1..n - 1]);
    let rearmost_inner = inner
        .iter()
        .map(|&i| at(i, t).0)
        .fold(f64::INFINITY, f64::min);
    for e in edges {
        assert!(
            at(e, t).0 < rearmost_inner - 0.03,
            "at {t} s edge {} (x = {}) is not behind the inner agents (rearmost {rearmost_inner})",
            r.ids[e],
            at(e, t).0
        );
    }
}

/// The final V: one leader near its isolated v*, every other agent in a wake seat and saving
/// about what real followers save (5–15 %, model note; the idealised wake gives up to ~15 %,
/// so the bound is 20 % as for v5_approx), the leader nothing.
fn assert_v_with_every_follower_seated(r: &RunResult, leader: Option<&str>) {
    let s = &r.summary;
    assert_eq!(s.final_shape, Shape::V);
    let v_iso = s.params.v_star_isolated;
    let leaders: Vec<_> = s
        .agents_detail
        .iter()
        .filter(|a| a.leader.is_none())
        .collect();
    assert_eq!(leaders.len(), 1, "one leader");
    if let Some(id) = leader {
        assert_eq!(leaders[0].id, id);
    }
    assert!(
        (leaders[0].final_speed - v_iso).abs() < 0.02 * v_iso,
        "leader at {} m/s",
        leaders[0].final_speed
    );
    assert!(leaders[0].energy_saving_pct.abs() < 1.0);
    for a in s.agents_detail.iter().filter(|a| a.leader.is_some()) {
        assert_seated(a, -1.6..=-0.6, 1.42..=2.6);
        assert!(
            (5.0..=20.0).contains(&a.energy_saving_pct),
            "{} saves {} %",
            a.id,
            a.energy_saving_pct
        );
    }
    assert!(s.min_separation_m > 0.3, "{}", s.min_separation_m);
}

#[test]
fn testbed5_edges_fall_back_first_then_a_v_forms() {
    let r = simulate(&config("testbed5.yaml"));
    assert_edges_fall_back_first(&r, 3.0);
    assert_v_with_every_follower_seated(&r, None);
    let t = r.summary.emergence_time_s.expect("emerges");
    assert!(t < 15.0, "V only from {t} s");
}

#[test]
fn flock11_edges_fall_back_first_then_a_v_forms_behind_the_centre() {
    let r = simulate(&config("flock11.yaml"));
    assert_edges_fall_back_first(&r, 4.0);
    assert_v_with_every_follower_seated(&r, Some("a5"));
    let t = r.summary.emergence_time_s.expect("emerges");
    assert!(t < 30.0, "V only from {t} s");
}

/// Seeds 1–12 of a scenario, run to the end.
fn seed_summaries(name: &str) -> Vec<sim::Summary> {
    (1..=12)
        .map(|seed| {
            let sc = Scenario::load_with_seed(&config(name), Some(seed)).expect("valid scenario");
            run(&sc, &mut |_, _| {}).expect("run").summary
        })
        .collect()
}

/// A V with a single leader and every follower saving energy.
fn is_v_with_one_leader(s: &sim::Summary) -> bool {
    s.final_shape == Shape::V
        && s.agents_detail
            .iter()
            .filter(|a| a.leader.is_none())
            .count()
            == 1
        && s.agents_detail
            .iter()
            .all(|a| a.leader.is_none() || a.energy_saving_pct > 0.0)
}

#[test]
fn the_v_forms_from_most_perturbed_lines_and_the_followers_keep_pace() {
    // The dynamics switch between nominal and relaxed mode and are chaotic: one seed is a
    // sample, the rate is the claim (12 and 11 of 12 at the time of writing).
    let t5 = seed_summaries("testbed5.yaml");
    let n5 = t5.iter().filter(|s| is_v_with_one_leader(s)).count();
    assert!(n5 >= 11, "testbed5: {n5} of 12 seeds");
    let f11 = seed_summaries("flock11.yaml");
    let v11: Vec<&sim::Summary> = f11.iter().filter(|s| is_v_with_one_leader(s)).collect();
    assert!(v11.len() >= 10, "flock11: {} of 12 seeds", v11.len());
    // Steadiness (issue 12): once the V has emerged every follower keeps within ±25 % of the
    // front agent's speed for most of the time; flock11 still reshuffles a side of its V once
    // (a follower drifts sideways inside the heading band), so the bound is 90 % (measured
    // 91.6–95.1 % in its V seeds), testbed5's 93 % (measured 94.7–99.4 %).
    for (name, runs, bound) in [
        ("testbed5", t5.iter().collect::<Vec<_>>(), 0.93),
        ("flock11", v11, 0.90),
    ] {
        for s in runs.iter().filter(|s| is_v_with_one_leader(s)) {
            let share = s.speed_steady_share_min.expect("a V emerged");
            assert!(share >= bound, "{name} seed {}: {share}", s.seed);
        }
    }
}

#[test]
fn testbed5_v_forms_within_five_seconds_of_the_start() {
    // Issue 12: the paper's V is "visible when the front agent has moved only 0.5 m" and clear
    // by 2 m. Measured with ρ = −10, accel_max = 3, horizon 1 s, seat target 0.9: a V in all
    // 12 seeds at 2.5–4.0 s, the front agent having flown 1.0–1.7 m (it was 5.0–12.5 s and
    // 2.1–5.2 m with ρ = −4, accel_max = 1.5, horizon 0.5 s, seat target 0.85).
    let runs = seed_summaries("testbed5.yaml");
    let soon: Vec<(u64, f64, f64)> = runs
        .iter()
        .filter(|s| is_v_with_one_leader(s))
        .filter_map(|s| {
            let t = s.emergence_time_s?;
            (t <= 5.0).then(|| {
                (
                    s.seed,
                    t,
                    s.leader_travel_at_emergence_m.unwrap_or(f64::NAN),
                )
            })
        })
        .collect();
    assert!(
        soon.len() >= 10,
        "V by 5 s in {} of 12: {soon:?}",
        soon.len()
    );
    for (seed, _, travel) in &soon {
        assert!(
            (0.0..=2.5).contains(travel),
            "seed {seed}: the front agent flew {travel} m before the V"
        );
    }
}

#[test]
fn an_unknown_constraint_form_is_rejected_naming_the_field_and_the_forms() {
    let e = error_of("unknown_constraint.yaml");
    assert!(
        e.contains("unknown_constraint.yaml")
            && e.contains("controller.constraint")
            && e.contains("linearised")
            && e.contains("next_state"),
        "{e}"
    );
}

#[test]
fn testbed5_flies_the_next_state_constraint_when_the_file_asks_for_it() {
    let text = std::fs::read_to_string(config("testbed5.yaml"))
        .unwrap()
        .replace(
            "solver: clarabel",
            "solver: active_set\n  constraint: next_state",
        )
        .replace("duration_s: 20.0", "duration_s: 2.0");
    let sc = Scenario::from_yaml(&text, Path::new("testbed5_next_state.yaml")).expect("valid");
    assert_eq!(sc.controller.constraint, model::ConstraintForm::NextState);
    let next = run(&sc, &mut |_, _| {}).expect("run");
    let lin_text = text.replace("\n  constraint: next_state", "");
    let lin = Scenario::from_yaml(&lin_text, Path::new("testbed5.yaml")).expect("valid");
    assert_eq!(lin.controller.constraint, model::ConstraintForm::Linearised);
    let lin = run(&lin, &mut |_, _| {}).expect("run");
    // Same start, different constraint: the flights part.
    let cost = |r: &RunResult| {
        r.summary
            .agents_detail
            .iter()
            .map(|a| a.total_cost)
            .collect::<Vec<_>>()
    };
    assert_ne!(cost(&next), cost(&lin));
}
