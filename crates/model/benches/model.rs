//! Field evaluation and one controller step, at the Crazyswarm scale of the paper (Table II).
//! Run: cargo bench -p anseroids_model

use anseroids_model::config::ParamsConfig;
use anseroids_model::{fields_at, step, AgentState, ControllerParams, QpSolver, Source, Vector2};
use criterion::{black_box, criterion_group, criterion_main, Criterion};

fn params() -> ParamsConfig {
    ParamsConfig {
        b: 0.2,
        gamma: 124.0,
        omega_core: 6768.0,
        mu: 0.4,
        sigma: 0.4,
        kappa: 0.25,
        c1: 160000.0,
        c2: 5000.0,
        lift: 1870.0,
        upwash_gain: 0.01,
        v_min: 0.01,
        v_max: 2.0,
        omega_max: 1.0,
        accel_max: None,
        sigma_cutoff: 6.0,
        span_cutoff_b: 20.0,
        taper_b: 5.0,
    }
}

/// Ten neighbours in a V ahead of and around the agent, all within range.
fn neighbours(model: &anseroids_model::AgentModel) -> Vec<Source> {
    (0..10)
        .map(|k| {
            let side = if k % 2 == 0 { 1.0 } else { -1.0 };
            let rank = (k / 2 + 1) as f64;
            Source::new(
                Vector2::new(0.4 * rank, side * 0.45 * rank),
                0.01 * k as f64,
                0.42,
                model.wake,
            )
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let model = params().to_model().expect("valid");
    let srcs = neighbours(&model);
    // An agent among them whose flock-cost constraint binds: the QP's hardest case.
    let probe = ControllerParams {
        epsilon: 0.2,
        theta_g: 0.0,
        rho: 0.0,
        solver: QpSolver::ActiveSet,
        horizon_s: None,
    };
    let me = (0..400)
        .map(|k| AgentState {
            pos: Vector2::new(-0.6 + 0.005 * k as f64, 0.2 + 0.001 * k as f64),
            theta: 0.02,
            v: 0.4,
        })
        .find(|s| {
            step(&model, &probe, s, &srcs, 0.01)
                .is_ok_and(|o| o.mode == anseroids_model::Mode::Nominal && o.active.flock_cost)
        })
        .expect("a binding case exists");
    c.bench_function("wake_effect_one_neighbour", |b| {
        b.iter(|| {
            model
                .wake
                .effect(black_box(0.2), black_box(-0.38), black_box(0.43))
        })
    });
    c.bench_function("fields_10_neighbours", |b| {
        b.iter(|| fields_at(black_box(&me.pos), 0.2, black_box(&srcs)))
    });
    for (name, solver) in [
        ("controller_step_10_neighbours_clarabel", QpSolver::Clarabel),
        (
            "controller_step_10_neighbours_active_set",
            QpSolver::ActiveSet,
        ),
    ] {
        let ctrl = ControllerParams {
            epsilon: 0.2,
            theta_g: 0.0,
            rho: 0.0,
            solver,
            horizon_s: None,
        };
        // Make sure the benchmarked case is a nominal step that really solves the QP.
        let out = step(&model, &ctrl, &me, &srcs, 0.01).expect("finite");
        assert!(out.mode == anseroids_model::Mode::Nominal && out.active.flock_cost);
        c.bench_function(name, |b| {
            b.iter(|| step(&model, &ctrl, black_box(&me), black_box(&srcs), 0.01))
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
