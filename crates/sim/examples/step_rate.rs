//! Simulator throughput without criterion, for scripts and profilers:
//!   cargo run --release -p sim --example step_rate -- [N] [STEPS] [REPS] [SOLVER]
//! Flies config/flock11.yaml's settings with N agents line abreast (0.5 m apart, as the
//! criterion bench does), warms up 10 full steps, then times STEPS run-loop steps
//! (`step_control_only`) REPS times and prints the median in agent-steps per second.
//! Defaults: N = 1000, STEPS = 20, REPS = 5, SOLVER = active_set.

use sim::{Scenario, Simulator};
use std::path::Path;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut num = |d: usize| -> Result<usize, Box<dyn std::error::Error>> {
        Ok(args.next().map(|s| s.parse()).transpose()?.unwrap_or(d))
    };
    let (n, steps, reps) = (num(1000)?, num(20)?.max(1), num(5)?.max(1));
    let solver = std::env::args()
        .nth(4)
        .unwrap_or_else(|| "active_set".into());
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/flock11.yaml"),
    )?
    .replace("count: 11", &format!("count: {n}"))
    .replace("solver: clarabel", &format!("solver: {solver}"));
    let sc = Scenario::from_yaml(&text, Path::new("step_rate"))?;
    let mut sim = Simulator::new(&sc);
    for _ in 0..10 {
        sim.step()?;
    }
    let mut rates = Vec::with_capacity(reps);
    for _ in 0..reps {
        let t0 = Instant::now();
        for _ in 0..steps {
            sim.step_control_only()?;
        }
        rates.push((n * steps) as f64 / t0.elapsed().as_secs_f64());
    }
    // A digest of the final flock, bit for bit: a speed-up that claims identical results must
    // leave it unchanged (same N, STEPS, REPS, SOLVER).
    let mut digest: u64 = 0xcbf2_9ce4_8422_2325;
    for a in &sim.agents {
        let o = a.last.as_ref();
        for v in [
            a.state.pos.x,
            a.state.pos.y,
            a.state.theta,
            a.state.v,
            o.map_or(0.0, |o| o.w),
            o.map_or(0.0, |o| o.e),
        ] {
            digest = (digest ^ v.to_bits()).wrapping_mul(0x0100_0000_01b3);
        }
    }
    println!(
        "digest {digest:016x}, min separation {:e} m",
        sim.min_separation
    );
    rates.sort_by(f64::total_cmp);
    let med = rates[reps / 2];
    println!(
        "N = {n}, {solver}: {:.3} M agent-steps/s (median of {reps} x {steps} steps; best {:.3} M), {:.3} µs per agent-step",
        med / 1e6,
        rates[reps - 1] / 1e6,
        1e6 / med
    );
    Ok(())
}
