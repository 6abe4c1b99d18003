//! `recorder` binary: see [`recorder::run`].

use clap::Parser;

fn main() -> std::process::ExitCode {
    // ROS arguments first: --log-level and --disable-rosout-logs shape the logging
    let argv = ros_io::ros_args::init_or_exit();
    node_kit::logging::init_logging_with(
        ros_io::rosout::layer(),
        ros_io::ros_args::process_args().log_level(""),
    );
    match recorder::run(recorder::RecorderArgs::parse_from(argv)) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("recorder: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
