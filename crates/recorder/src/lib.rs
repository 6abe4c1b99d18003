//! `recorder`: a ROS 2 node that records every suite topic of every fleet drone
//! into a rosbag2 folder with MCAP storage (readable by `ros2 bag`, Foxglove, `rosbags`).
//!
//! Topics per drone `<id>`: `/<id>/pose`, `/<id>/wake`, `/<id>/cmd_vel`, `/<id>/controller_status`,
//! `/<id>/cmd_velocity_world`, `/<id>/health`, subscribed with their known types; with
//! `fleet.pose_source: mocap` also `/poses` (motion_capture_tracking_interfaces/NamedPoseArray,
//! best effort), with `tf` also `/tf` (tf2_msgs/TFMessage, best effort).
//! Subscription QoS: **best effort** for `/<id>/pose` (so it matches any pose publisher,
//! incl. mocap and crazyswarm2), **reliable(10)** for the rest. Each message is
//! re-serialised to CDR; log time = receive time, publish time = header stamp (else DDS
//! source time, else receive time), ns since the Unix epoch. The bag is flushed every
//! `--flush-period` s and finished (metadata.yaml + MCAP summary) on SIGINT/SIGTERM or at
//! the end of `--duration`.
//!
//! - [`logic`]: [`logic::Recorder`], pure (no DDS), tested with messages in → bag out;
//! - [`ros`]: the only module touching ROS.

pub mod logic;
pub mod ros;

use std::path::PathBuf;

use clap::Parser;
use node_kit::args::CommonArgs;

pub use logic::{MsgType, Recorder, RecorderError, RecorderOptions, Stamped, SuiteTopic};
pub use ros::EXIT_STARTUP_STALLED;

/// Command line of the recorder (also `anseroids node recorder ...`).
#[derive(Debug, Clone, Parser)]
#[command(
    name = "recorder",
    about = "Records every suite topic of every fleet drone into a rosbag2 (MCAP) folder"
)]
pub struct RecorderArgs {
    /// `--fleet` (its drones' topics are recorded), `--duration`, `--log-prefix`.
    #[command(flatten)]
    pub common: CommonArgs,
    /// Bag folder to create (must be absent or empty).
    #[arg(long)]
    pub out: PathBuf,
    /// Further drone names to record, beyond the fleet file (comma separated).
    #[arg(long, value_delimiter = ',')]
    pub extra_ids: Vec<String>,
    /// Close the current MCAP chunk at least this often, s (what a crash can lose).
    #[arg(
        long,
        default_value_t = 1.0,
        value_parser = node_kit::args::positive_seconds,
        allow_negative_numbers = true
    )]
    pub flush_period: f64,
}

/// Records until SIGINT/SIGTERM (or `--duration`), then finishes the bag. Errors: unreadable
/// fleet file, bag folder not empty, ROS node creation, disk errors.
pub fn run(args: RecorderArgs) -> anyhow::Result<()> {
    let prefix = args.common.prefix_or("recorder");
    let span = tracing::info_span!("node", tag = %prefix);
    let _g = span.enter();
    // with the ROS parameters given for the node ros.rs creates, /recorder
    let fleet = ros_io::load_fleet(&args.common.fleet, "/", "recorder")?;
    let mut ids: Vec<String> = fleet.drones().iter().map(|d| d.name.clone()).collect();
    for e in &args.extra_ids {
        if !ids.contains(e) {
            ids.push(e.clone());
        }
    }
    let stop = node_kit::stop_flag()?;
    // Endpoints first: a node that stalls creating them exits without leaving a bag behind,
    // so the launcher's restart finds `--out` empty.
    let source = fleet.fleet.pose_source;
    let io = ros::subscribe(&ids, source)?;
    let mut rec = Recorder::create(
        &args.out,
        &ids,
        RecorderOptions {
            flush_period_s: args.flush_period,
            ..RecorderOptions::default()
        },
    )?;
    match source {
        fleet::PoseSource::Mocap => rec.add_mocap()?,
        fleet::PoseSource::Tf => rec.add_tf()?,
        fleet::PoseSource::PerDrone => {}
    }
    tracing::info!(bag = %args.out.display(), fleet = %fleet.fleet.name, "recorder starting");
    let sim = ros_io::clock::use_sim_time(&fleet, "/", "recorder");
    ros::run_loop(rec, io, args.common.duration, sim, &stop)?;
    Ok(())
}
