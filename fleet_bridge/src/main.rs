//! `fleet_bridge --fleet FILE`: see the library docs (exit codes in `fleet_bridge::exit_code`).

use clap::Parser;

fn main() {
    node_kit::init_logging();
    let r = fleet_bridge::run(fleet_bridge::NodeArgs::parse());
    if let Err(e) = &r {
        tracing::error!("{e:#}");
    }
    std::process::exit(fleet_bridge::exit_code(&r));
}
