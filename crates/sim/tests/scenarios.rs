//! The paper's results as the offline simulator reproduces them, and the simulator's own
//! guarantees (determinism, open system, clear errors).

use sim::run::RunResult;
use sim::{checks, run, Scenario};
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

#[test]
fn pair_settles_into_theorem_two_equilibrium_with_table_one_costs() {
    // Theorem 2: about μ behind, just outside √2 b sideways; Table I: both benefit, the rear
    // at least three times as much; plausible savings (follower 5–15 %, leader near zero);
    // the leader near its isolated optimum speed (`sim::checks`, the report's check too).
    let r = simulate(&config("pair.yaml"));
    checks::pair_equilibrium(&r.summary).unwrap_or_else(|e| panic!("{e}"));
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
    checks::approximate_v_kept(&r.summary, "lead").unwrap_or_else(|e| panic!("{e}"));
}

fn assert_edges_fall_back_first(r: &RunResult, t: f64) {
    checks::edges_fall_back_first(r, t).unwrap_or_else(|e| panic!("{e}"));
}

/// The final V: one leader near its isolated v*, every other agent in a wake seat and saving
/// about what real followers save (5–15 %, model note; the idealised wake gives up to ~15 %,
/// so the bound is 20 % as for v5_approx), the leader nothing.
fn assert_v_with_every_follower_seated(r: &RunResult, leader: Option<&str>) {
    checks::v_with_every_follower_seated(&r.summary, leader).unwrap_or_else(|e| panic!("{e}"));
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

#[test]
fn the_v_forms_from_most_perturbed_lines_and_the_followers_keep_pace() {
    // The dynamics switch between nominal and relaxed mode and are chaotic: one seed is a
    // sample, the rate is the claim (12 and 11 of 12 at the time of writing).
    let t5 = seed_summaries("testbed5.yaml");
    let n5 = t5
        .iter()
        .filter(|s| checks::is_v_with_one_leader(s))
        .count();
    assert!(n5 >= checks::TESTBED5_V_OF_12, "testbed5: {n5} of 12 seeds");
    let f11 = seed_summaries("flock11.yaml");
    let n11 = f11
        .iter()
        .filter(|s| checks::is_v_with_one_leader(s))
        .count();
    assert!(n11 >= checks::FLOCK11_V_OF_12, "flock11: {n11} of 12 seeds");
    // Steadiness (issue 12): once the V has emerged every follower keeps within ±25 % of the
    // front agent's speed for most of the time; flock11 still reshuffles a side of its V once
    // (a follower drifts sideways inside the heading band), so the bound is 90 % (measured
    // 91.6–95.1 % in its V seeds), testbed5's 93 % (measured 94.7–99.4 %).
    for (runs, bound) in [
        (&t5, checks::TESTBED5_STEADY_MIN),
        (&f11, checks::FLOCK11_STEADY_MIN),
    ] {
        for s in runs {
            checks::followers_keep_pace(s, bound).unwrap_or_else(|e| panic!("{}: {e}", s.scenario));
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
        .filter_map(|s| checks::v_soon(s).map(|(t, travel)| (s.seed, t, travel)))
        .collect();
    assert!(
        soon.len() >= checks::TESTBED5_SOON_OF_12,
        "V by 5 s in {} of 12: {soon:?}",
        soon.len()
    );
    for (seed, _, travel) in &soon {
        assert!(
            checks::V_SOON_TRAVEL_M.contains(travel),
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
    // The paper's formulation reads every wake and has no rows of ours.
    let text = std::fs::read_to_string(config("testbed5.yaml"))
        .unwrap()
        .replace("duration_s: 20.0", "duration_s: 2.0")
        + "controller:\n  seat_seeking: null\n  separation: null\n  heading_hold_s: null\n  constraint: next_state\n";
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
