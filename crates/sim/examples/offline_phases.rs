//! Where the time of `anseroids sim` goes, phase by phase (the same calls as the CLI):
//!   cargo run --release -p sim --example offline_phases -- config/flock11.yaml [OUT] [REPS] [THREADS]
//! Prints the wall time of the run loop, summary.json, trajectory.csv and the PNGs (median of
//! REPS repetitions, default 3; the run loop on THREADS threads, default 1) and the agent-steps
//! of the run. The figures are drawn in parallel whatever THREADS.

use std::path::PathBuf;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let config = PathBuf::from(
        args.next()
            .ok_or("usage: offline_phases CONFIG [OUT] [REPS] [THREADS]")?,
    );
    let out = PathBuf::from(args.next().unwrap_or_else(|| "runs/offline_phases".into()));
    let mut count = |default: usize| -> Result<usize, std::num::ParseIntError> {
        Ok(args
            .next()
            .map(|s| s.parse())
            .transpose()?
            .unwrap_or(default)
            .max(1))
    };
    let (reps, threads) = (count(3)?, count(1)?);
    std::fs::create_dir_all(&out)?;
    let (mut run, mut summary, mut traj, mut figs) = (vec![], vec![], vec![], vec![]);
    let mut agent_steps = 0;
    for _ in 0..reps {
        let sc = sim::Scenario::load(&config)?;
        let t0 = Instant::now();
        let r = sim::run_on(&sc, &mut |_, _| {}, threads)?;
        run.push(t0.elapsed().as_secs_f64());
        agent_steps = sc.agents.len() as u64 * (sc.file.duration_s / sc.file.dt).round() as u64;
        let t0 = Instant::now();
        sim::run::write_summary(&out.join("summary.json"), &r.summary)?;
        summary.push(t0.elapsed().as_secs_f64());
        let t0 = Instant::now();
        sim::run::write_trajectory(&out.join("trajectory.csv"), &r)?;
        traj.push(t0.elapsed().as_secs_f64());
        let t0 = Instant::now();
        sim::figures::write_all(
            &out,
            &sc.file.name,
            &sc.file.params,
            sc.controller.theta_g,
            &r,
            true,
        )?;
        figs.push(t0.elapsed().as_secs_f64());
    }
    let (run, summary, traj, figs) = (median(run), median(summary), median(traj), median(figs));
    let us = |s: f64| 1e6 * s / agent_steps as f64;
    println!("agent-steps {agent_steps} (upper bound: every agent every step)");
    for (name, s) in [
        ("run loop", run),
        ("summary.json", summary),
        ("trajectory.csv", traj),
        ("figures", figs),
        ("total", run + summary + traj + figs),
    ] {
        println!(
            "{name:>15}: {:8.1} ms  {:6.2} µs/agent-step",
            1e3 * s,
            us(s)
        );
    }
    Ok(())
}
