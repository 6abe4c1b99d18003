//! `wake_sim_node --fleet FILE`: see the library docs.

use clap::Parser;

fn main() -> std::process::ExitCode {
    // ROS arguments first: --log-level and --disable-rosout-logs shape the logging
    let argv = ros_io::ros_args::init_or_exit();
    node_kit::logging::init_logging_with(
        ros_io::rosout::layer(),
        ros_io::ros_args::process_args().log_level(""),
    );
    let args = wake_sim_node::NodeArgs::parse_from(argv);
    match wake_sim_node::run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("wake_sim_node: {e:#}");
            std::process::ExitCode::from(1)
        }
    }
}
