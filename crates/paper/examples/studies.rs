//! Runs the future-work studies and prints their sections:
//! `cargo run --release -p paper --example studies -- --out DIR [--jobs N] [NAME...]`
//! (names: disturbances, heterogeneity, leader_switch, feasibility; all by default).

use paper::studies::{run_named, StudyContext, NAMES};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut out = PathBuf::from("studies-out");
    let mut jobs = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut names = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = args.next().ok_or("--out needs a folder")?.into(),
            "--jobs" => jobs = args.next().ok_or("--jobs needs a number")?.parse()?,
            _ => names.push(a),
        }
    }
    if names.is_empty() {
        names = NAMES.iter().map(|s| s.to_string()).collect();
    }
    std::fs::create_dir_all(&out)?;
    let ctx = StudyContext {
        out,
        jobs,
        config_dir: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config"),
    };
    let all = std::time::Instant::now();
    for n in &names {
        let t = std::time::Instant::now();
        let s = run_named(&ctx, n).ok_or_else(|| format!("no study `{n}` (have {NAMES:?})"))??;
        println!(
            "## {} ({:.1} s)\n\n{}\n",
            s.title,
            t.elapsed().as_secs_f64(),
            s.body
        );
        for c in &s.claims {
            println!(
                "- {} [{:?}]: {} — ours: {}",
                c.id, c.verdict, c.claim, c.ours
            );
        }
        println!("figures: {:?}\n", s.figures);
    }
    println!(
        "total {:.1} s on {jobs} threads",
        all.elapsed().as_secs_f64()
    );
    Ok(())
}
