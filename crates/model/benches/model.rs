//! Field evaluation and one controller step, at the Crazyswarm scale of the paper (Table II).
//! Run: cargo bench -p model

mod common;

use common::{ctrl, is_nominal, neighbours, params, path};
use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use model::{fields_at, step, QpSolver};

fn bench(c: &mut Criterion) {
    let model = params().to_model().expect("valid");
    let srcs = neighbours(&model);
    let path = path();
    // An agent among them whose flock-cost constraint binds: the QP's hardest case.
    let me = *path
        .iter()
        .find(|s| is_nominal(&model, &srcs, s, true))
        .expect("a binding case exists");
    // The Clarabel path skips the solver when the flock-cost row is inactive, so that case is
    // timed separately, and so is the whole path (a mix of both and of relaxed steps).
    let me_inactive = *path
        .iter()
        .find(|s| is_nominal(&model, &srcs, s, false))
        .expect("an inactive case exists");
    let binding = path
        .iter()
        .filter(|s| is_nominal(&model, &srcs, s, true))
        .count();
    let inactive = path
        .iter()
        .filter(|s| is_nominal(&model, &srcs, s, false))
        .count();
    eprintln!(
        "path of {}: {binding} nominal with the flock-cost row binding, {inactive} with it inactive, {} relaxed",
        path.len(),
        path.len() - binding - inactive
    );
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
        let ctrl = ctrl(solver);
        // Make sure the benchmarked case is a nominal step that really solves the QP.
        let out = step(&model, &ctrl, &me, &srcs, 0.01).expect("finite");
        assert!(out.mode == model::Mode::Nominal);
        assert!(solver == QpSolver::ActiveSet || out.qp_iterations > 0);
        c.bench_function(name, |b| {
            b.iter(|| step(&model, &ctrl, black_box(&me), black_box(&srcs), 0.01))
        });
        let out = step(&model, &ctrl, &me_inactive, &srcs, 0.01).expect("finite");
        assert!(out.mode == model::Mode::Nominal && out.qp_iterations == 0);
        c.bench_function(&format!("{name}_flock_row_inactive"), |b| {
            b.iter(|| {
                step(
                    &model,
                    &ctrl,
                    black_box(&me_inactive),
                    black_box(&srcs),
                    0.01,
                )
            })
        });
        bench_path(c, name, &model, &ctrl, &srcs, &path);
    }
    // The paper's formulation (`constraint: next_state`), one step and a 1 s look-ahead: the
    // same 400-step path, to compare with the linearised rows above and the SciPy baseline
    // (scripts/paper/scipy_problem1.py).
    for (name, horizon_s) in [
        ("controller_step_10_neighbours_next_state", None),
        (
            "controller_step_10_neighbours_next_state_horizon_1s",
            Some(1.0),
        ),
    ] {
        let ctrl = model::ControllerParams {
            constraint: model::ConstraintForm::NextState,
            horizon_s,
            ..ctrl(QpSolver::ActiveSet)
        };
        bench_path(c, name, &model, &ctrl, &srcs, &path);
    }
}

/// One controller step along every state of `path` (behind a leader), as one group.
fn bench_path(
    c: &mut Criterion,
    name: &str,
    model: &model::AgentModel,
    ctrl: &model::ControllerParams,
    srcs: &[model::Source],
    path: &[model::AgentState],
) {
    let mut g = c.benchmark_group(format!("{name}_path"));
    g.throughput(Throughput::Elements(path.len() as u64));
    g.bench_function("400_steps", |b| {
        b.iter(|| {
            for s in path {
                let _ = black_box(step(model, ctrl, black_box(s), black_box(srcs), 0.01));
            }
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
