//! `wake_sim_node --fleet FILE`: see the library docs.

use clap::Parser;

fn main() -> std::process::ExitCode {
    node_kit::init_logging();
    let args = wake_sim_node::NodeArgs::parse();
    match wake_sim_node::run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("wake_sim_node: {e:#}");
            std::process::ExitCode::from(1)
        }
    }
}
