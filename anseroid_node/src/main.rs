//! `anseroid_node --fleet FILE --id NAME`: see the library docs.

use clap::Parser;

fn main() -> std::process::ExitCode {
    node_kit::init_logging();
    let args = anseroid_node::NodeArgs::parse();
    match anseroid_node::run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("anseroid_node: {e:#}");
            std::process::ExitCode::from(1)
        }
    }
}
