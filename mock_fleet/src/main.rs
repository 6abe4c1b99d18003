//! `mock_fleet --fleet FILE`: see the library docs.

use clap::Parser;

fn main() -> std::process::ExitCode {
    node_kit::init_logging();
    match mock_fleet::run(mock_fleet::NodeArgs::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            std::process::ExitCode::from(1)
        }
    }
}
