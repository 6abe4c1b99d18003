//! `anseroids`: the suite's command line.
//!
//! - `sim CONFIG --out DIR`: offline simulation of a scenario (summary.json, trajectory.csv, plots);
//! - `field CONFIG --out FILE.csv`: the wake of one leader on a grid, with a PNG map.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
