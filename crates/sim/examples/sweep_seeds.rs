//! `anseroids sweep` without the ROS stack: the same jobs, table and CSV from `sim::sweep`,
//! for machines where only `model` and `sim` are built.
//!
//! ```text
//! sweep_seeds SCENARIO SEEDS OUT.csv [--set key=v1,v2 ...]     # SEEDS e.g. 1..12
//! ```

use sim::sweep;
use std::error::Error;
use std::path::Path;

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [config, seeds, out, rest @ ..] = args.as_slice() else {
        return Err("usage: sweep_seeds SCENARIO SEEDS OUT.csv [--set key=v1,v2 ...]".into());
    };
    let mut sets = Vec::new();
    let mut it = rest.iter();
    while let Some(a) = it.next() {
        match (a.as_str(), it.next()) {
            ("--set", Some(v)) => sets.push(sweep::parse_set(v)?),
            _ => return Err(format!("unexpected argument {a:?}").into()),
        }
    }
    let seeds = sweep::parse_seeds(seeds)?;
    let text = std::fs::read_to_string(config)?;
    let work = sweep::jobs(&text, Path::new(config), &sets, &seeds)?;
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut rows = Vec::new();
    for r in sweep::run_all(work, threads) {
        rows.push(r.map_err(|e| format!("a run failed: {e}"))?);
    }
    print!("{}", sweep::to_table(&rows));
    std::fs::write(out, sweep::to_csv(&rows))?;
    Ok(())
}
