//! `reproduce [--out DIR] [--jobs N] [--config DIR]`: `anseroids reproduce` without the ROS 2
//! stack (this crate builds from `model`, `sim` and `plots` alone), for a quick first build.

use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str =
    "usage: reproduce [--out DIR (runs/reproduce)] [--jobs N (every core)] [--config DIR (config)]";

fn main() -> ExitCode {
    let mut out = PathBuf::from("runs/reproduce");
    let mut config = PathBuf::from("config");
    let mut jobs = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value"));
        let r = match a.as_str() {
            "--out" => value().map(|v| out = v.into()),
            "--config" => value().map(|v| config = v.into()),
            "--jobs" => value().and_then(|v| {
                v.parse::<usize>()
                    .ok()
                    .filter(|n| *n > 0)
                    .map(|n| jobs = n)
                    .ok_or(format!("--jobs {v:?}: give a positive integer"))
            }),
            "-h" | "--help" => {
                println!("{USAGE}");
                return ExitCode::SUCCESS;
            }
            other => Err(format!("unknown argument {other:?}")),
        };
        if let Err(e) = r {
            eprintln!("error: {e}\n{USAGE}");
            return ExitCode::from(2);
        }
    }
    let ctx = paper::StudyContext {
        out: out.clone(),
        jobs,
        config_dir: config,
    };
    let done = paper::reproduce(&ctx).and_then(|r| paper::render::write(&r, &out).map(|()| r));
    match done {
        Ok(r) => {
            println!("{}", paper::render::summary_line(&r, &out));
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
