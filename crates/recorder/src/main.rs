//! `recorder` binary: see [`anseroids_recorder::run`].

use clap::Parser;

fn main() -> std::process::ExitCode {
    anseroids_recorder::init_logging();
    match anseroids_recorder::run(anseroids_recorder::RecorderArgs::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("recorder: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
