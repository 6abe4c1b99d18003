//! The one controller (issue 23): what the simulator computes inline is what a node computes
//! from its neighbour poses (`model::perceive`), the separation rows keep agents apart, and the
//! robustness matrix names its families and refuses nothing valid.

use model::{order_seen, perceive, step_perceived, Scratch, Source};
use sim::engine::Simulator;
use sim::robustness::{run_matrix, standard_families, summarise_by_family, Family, Start, Variant};
use sim::Scenario;
use std::path::Path;

fn config(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../config")
        .join(name);
    Scenario::load(&path).expect("valid scenario")
}

#[test]
fn a_node_perceiving_from_poses_commands_what_the_simulator_commands() {
    let sc = config("testbed5.yaml");
    let mut sim = Simulator::new(&sc);
    // 8 s: the V stands (about 3 s) and every agent has a settled predecessor.
    for _ in 0..800 {
        sim.step().expect("step");
    }
    let ctrl = sc.controller;
    let ss = ctrl.seat_seeking.expect("the one controller seeks seats");
    let before: Vec<_> = sim.agents.iter().map(|a| a.state).collect();
    sim.step().expect("step");
    let mut scratch = Scratch::default();
    for (i, a) in sim.agents.iter().enumerate() {
        let model = &sc.agents[i].model;
        let own = before[i];
        let others: Vec<Source> = before
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(j, s)| Source::new(s.pos, s.theta, s.v, sc.agents[j].model.wake))
            .collect();
        let order = order_seen(&ss, &ctrl, model, &own, &others, None, &mut scratch);
        let seen = perceive(model, &ctrl, &own, &others, Some(&order));
        let out = step_perceived(model, &ctrl, &own, &seen.sensed(), sc.file.dt).expect("step");
        let sim_out = a.last.expect("stepped");
        assert_eq!(out.mode, sim_out.mode, "{}", a.id);
        assert!(
            (out.command.v - sim_out.command.v).abs() < 1e-9
                && (out.command.omega - sim_out.command.omega).abs() < 1e-9,
            "{}: node {:?} vs simulator {:?}",
            a.id,
            out.command,
            sim_out.command
        );
    }
}

#[test]
fn separation_rows_keep_a_dense_grid_apart_that_collides_without_them() {
    // A 3 x 3 grid 0.4 m apart: without the rows the flock's reshuffle brings two agents
    // within a few centimetres; with them nobody comes closer than the 0.35 m minimum, less
    // the start's own jitter.
    let family = Family::new(
        Start::Grid {
            rows: 3,
            cols: 3,
            spacing_m: 0.4,
        },
        Variant::Clean,
    );
    let base = config("testbed5.yaml").file;
    let with = run_matrix(&base, std::slice::from_ref(&family), &[1, 2], 2);
    for r in &with {
        let r = r.as_ref().expect("run");
        assert!(
            r.min_separation_m >= 0.3,
            "seed {}: {}",
            r.seed,
            r.min_separation_m
        );
    }
    let mut without = base.clone();
    without.controller.separation = None;
    let closest = run_matrix(&without, std::slice::from_ref(&family), &[1, 2], 2)
        .into_iter()
        .map(|r| r.expect("run").min_separation_m)
        .fold(f64::INFINITY, f64::min);
    assert!(
        closest < 0.3,
        "the test must be one the rows decide ({closest} m)"
    );
}

#[test]
fn the_standard_families_cover_the_starts_the_issue_lists() {
    let fams = standard_families();
    let names: Vec<&str> = fams.iter().map(|f| f.name.as_str()).collect();
    for n in [
        "line 2 @ 0.5 m",
        "line 50 @ 0.5 m",
        "line 11 @ 1 m",
        "grid 5x5 @ 0.5 m",
    ] {
        assert!(names.contains(&n), "{n} missing from {names:?}");
    }
    for n in [
        "scattered 12",
        "grid 3x3 @ 0.5 m, leave+join",
        "line 8 @ 0.5 m, noise+delay",
    ] {
        assert!(names.contains(&n), "{n} missing");
    }
    let rows = summarise_by_family(&fams, &[]);
    assert!(rows.is_empty(), "no runs, no rows");
}

/// The matrix's slice in `scripts/test.sh` (issue 23): lines of 3, 8 and 21 and a 3 x 3 grid,
/// seeds 1 and 2, clean. Every run forms (one V or echelon up to 15 drones, 90 % seated
/// beyond), nobody comes within 0.3 m, and every seated follower saves drag.
#[test]
fn a_slice_of_the_robustness_matrix_meets_its_targets() {
    let base = config("testbed5.yaml").file;
    let families: Vec<Family> = [
        Start::Line {
            n: 3,
            spacing_m: 0.5,
        },
        Start::Line {
            n: 8,
            spacing_m: 0.5,
        },
        Start::Line {
            n: 21,
            spacing_m: 0.5,
        },
        Start::Grid {
            rows: 3,
            cols: 3,
            spacing_m: 0.5,
        },
    ]
    .into_iter()
    .map(|s| Family::new(s, Variant::Clean))
    .collect();
    let runs: Vec<_> = run_matrix(&base, &families, &[1, 2], 2)
        .into_iter()
        .collect::<Result<_, _>>()
        .expect("every run flies");
    for r in &runs {
        let n = r.agents;
        assert!(
            r.formed,
            "{} seed {}: {:?}",
            r.family, r.seed, r.final_formation
        );
        let t = r.formed_at_s.expect("formed");
        assert!(
            t <= sim::robustness::allowed_formation_s(n) + 5.0,
            "{} seed {}: formed at {t} s",
            r.family,
            r.seed
        );
        assert!(r.min_separation_m >= 0.3, "{} seed {}", r.family, r.seed);
        assert!(
            r.seated_saving_min_pct.is_some_and(|s| s >= 8.0),
            "{} seed {}: {:?}",
            r.family,
            r.seed,
            r.seated_saving_min_pct
        );
    }
}
