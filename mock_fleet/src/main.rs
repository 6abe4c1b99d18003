//! `mock_fleet --fleet FILE`: see the library docs.

use clap::Parser;

fn main() -> std::process::ExitCode {
    // ROS arguments first: --log-level and --disable-rosout-logs shape the logging
    let argv = ros_io::ros_args::init_or_exit();
    node_kit::logging::init_logging_with(
        ros_io::rosout::layer(),
        ros_io::ros_args::process_args().log_level(""),
    );
    match mock_fleet::run(mock_fleet::NodeArgs::parse_from(argv)) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            std::process::ExitCode::from(1)
        }
    }
}
