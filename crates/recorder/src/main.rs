//! `recorder` binary: see [`recorder::run`].

use clap::Parser;

fn main() -> std::process::ExitCode {
    node_kit::init_logging();
    match recorder::run(recorder::RecorderArgs::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("recorder: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
