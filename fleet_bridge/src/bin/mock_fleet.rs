//! `mock_fleet` node binary; see `fleet_bridge::run_mock_fleet`.
use clap::Parser;
use fleet_bridge::run_mock_fleet::{run, NodeArgs};

fn main() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
                tracing_subscriber::EnvFilter::new("info,rustdds=warn,ros2_client=warn")
            }),
        )
        .with_writer(std::io::stderr)
        .init();
    if let Err(e) = run(NodeArgs::parse()) {
        tracing::error!("{e:#}");
        std::process::exit(1);
    }
}
