//! `fleet_bridge` node binary; see `fleet_bridge::run_bridge`.
use clap::Parser;
use fleet_bridge::run_bridge::{exit_code, run, NodeArgs};

fn main() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
                tracing_subscriber::EnvFilter::new("info,rustdds=warn,ros2_client=warn")
            }),
        )
        .with_writer(std::io::stderr)
        .init();
    let r = run(NodeArgs::parse());
    if let Err(e) = &r {
        tracing::error!("{e:#}");
    }
    std::process::exit(exit_code(&r));
}
