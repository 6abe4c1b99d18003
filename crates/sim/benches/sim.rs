//! Simulator throughput in agent-steps per second at N = 11, 100, 1000 and 10 000 agents (line
//! abreast, 0.5 m apart, Crazyswarm parameters). Run: cargo bench -p sim
//!
//! The headline step is the run loop's: `step_control_only`, which skips the rolling moment
//! where κ = 0 (the Crazyswarm case) on the steps the run does not record. `full/1000` is the
//! step that evaluates M as well (every recorded step, and every step when κ > 0).
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sim::{Scenario, Simulator};
use std::path::Path;

fn scenario(n: usize, solver: &str) -> Scenario {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/flock11.yaml"),
    )
    .expect("config/flock11.yaml");
    let text = text
        .replace("count: 11", &format!("count: {n}"))
        .replace("solver: clarabel", &format!("solver: {solver}"));
    Scenario::from_yaml(&text, Path::new("bench")).expect("valid")
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("sim_step");
    g.sample_size(10);
    for solver in ["active_set", "clarabel"] {
        // N = 10 000 with the exact QP only: the cost per agent should stay flat to there.
        let sizes: &[usize] = match solver {
            "active_set" => &[11, 100, 1000, 10_000],
            _ => &[11, 100, 1000],
        };
        for &n in sizes {
            let sc = scenario(n, solver);
            g.throughput(Throughput::Elements(n as u64));
            g.bench_with_input(BenchmarkId::new(solver, n), &sc, |b, sc| {
                let mut sim = Simulator::new(sc);
                // Warm the flock up so the fields are those of a flying line, not of t = 0.
                for _ in 0..10 {
                    let _ = sim.step();
                }
                b.iter(|| sim.step_control_only().expect("step"))
            });
        }
    }
    let sc = scenario(1000, "active_set");
    g.throughput(Throughput::Elements(1000));
    g.bench_with_input(BenchmarkId::new("active_set_full", 1000), &sc, |b, sc| {
        let mut sim = Simulator::new(sc);
        for _ in 0..10 {
            let _ = sim.step();
        }
        b.iter(|| sim.step().expect("step"))
    });
    // The same N = 1000 line with the wake cut off at 10 b instead of the default 20 b (the
    // spanwise effect there is ~2 % of the peak instead of ~0.5 %): what the cut-off costs.
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/flock11.yaml"),
    )
    .expect("config/flock11.yaml")
    .replace("count: 11", "count: 1000")
    .replace("solver: clarabel", "solver: active_set")
    .replace(
        "  omega_max: 1.0",
        "  omega_max: 1.0\n  span_cutoff_b: 10.0\n  taper_b: 3.0",
    );
    let sc = Scenario::from_yaml(&text, Path::new("bench")).expect("valid");
    g.throughput(Throughput::Elements(1000));
    g.bench_with_input(
        BenchmarkId::new("active_set_cutoff_10b", 1000),
        &sc,
        |b, sc| {
            let mut sim = Simulator::new(sc);
            for _ in 0..10 {
                let _ = sim.step();
            }
            b.iter(|| sim.step_control_only().expect("step"))
        },
    );
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
