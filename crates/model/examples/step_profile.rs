//! The benchmark's controller steps, N times, for instruction counts under callgrind (which,
//! unlike wall-clock benches, the shared machine's load does not disturb):
//!   cargo build --release -p model --example step_profile
//!   valgrind --tool=callgrind target/release/examples/step_profile clarabel binding 1000
//! Solver: clarabel | active_set. Case: binding (the flock-cost row binds), inactive, or path
//! (the bench's 400 positions, N times each). Per-step cost: the difference of two N, over ΔN.
//! Prints the mean qp_iterations so settings changes can be judged by iteration count too.

#[path = "../benches/common/mod.rs"]
mod common;

use common::{ctrl, is_nominal, neighbours, params, path};
use model::{step, QpSolver};
use std::hint::black_box;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let solver = match args.next().as_deref() {
        Some("active_set") => QpSolver::ActiveSet,
        _ => QpSolver::Clarabel,
    };
    let case = args.next().unwrap_or_else(|| "binding".into());
    let n: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(1000);
    let model = params().to_model()?;
    let srcs = neighbours(&model);
    let path = path();
    let find = |binds: bool| {
        path.iter()
            .copied()
            .find(|s| is_nominal(&model, &srcs, s, binds))
    };
    let states = match case.as_str() {
        "binding" => vec![find(true).ok_or("no binding case")?],
        "inactive" => vec![find(false).ok_or("no inactive case")?],
        "path" => path.clone(),
        other => return Err(format!("unknown case {other}").into()),
    };
    let ctrl = ctrl(solver);
    let mut iters = 0u64;
    for _ in 0..n {
        for s in &states {
            let out = step(&model, &ctrl, black_box(s), black_box(&srcs), 0.01)?;
            iters += u64::from(out.qp_iterations);
        }
    }
    let n = n * states.len();
    println!("{n} steps, mean qp_iterations {}", iters as f64 / n as f64);
    Ok(())
}
