//! `fleet_bridge --fleet FILE`: see the library docs (exit codes in `fleet_bridge::exit_code`).

use clap::Parser;

fn main() {
    // ROS arguments first: --log-level and --disable-rosout-logs shape the logging
    let argv = ros_io::ros_args::init_or_exit();
    node_kit::logging::init_logging_with(
        ros_io::rosout::layer(),
        ros_io::ros_args::process_args().log_level(""),
    );
    let r = fleet_bridge::run(fleet_bridge::NodeArgs::parse_from(argv));
    if let Err(e) = &r {
        tracing::error!("{e:#}");
    }
    std::process::exit(fleet_bridge::exit_code(&r));
}
