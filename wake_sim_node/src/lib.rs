//! `wake_sim_node`: hears every drone's `/<id>/pose`, estimates its speed and heading, and
//! publishes for each fresh drone the wake field `/<id>/wake` (anseroids_msgs/WakeField: W, M,
//! E, gradients and ∂/∂t in the model plane, contributors, upwash speed) computed with
//! [`model::fields_at`] from the newest poses of all other fresh drones, as soon as
//! a new pose of that drone arrives, at most at the fleet rate per drone ([`pacing`]).
//!
//! - [`logic`]: [`logic::WakeLogic`], pure and clock-injected (pose tracking is
//!   `node_kit::fleet_view`, shared with `anseroid_node`);
//! - [`ros`]: the only module touching ROS.

pub mod logic;
pub mod ros;

use std::path::PathBuf;

use clap::Parser;

/// Command line of `wake_sim_node` (also `anseroids node wake_sim ...`).
#[derive(Debug, Clone, Parser)]
#[command(
    name = "wake_sim_node",
    about = "Publishes each drone's wake field /<id>/wake"
)]
pub struct NodeArgs {
    /// Fleet file (e.g. config/fleet_testbed5.yaml).
    #[arg(long)]
    pub fleet: PathBuf,
    /// Stop after this many seconds (default: run until SIGINT/SIGTERM).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Tag added to every log line of this node (e.g. when a launcher merges outputs).
    #[arg(long)]
    pub log_prefix: Option<String>,
    /// Further drone names to subscribe `/<id>/pose` for, beyond the fleet file (comma separated).
    #[arg(long, value_delimiter = ',')]
    pub extra_ids: Vec<String>,
    /// Do not scan DDS discovery for new `/<id>/pose` topics (fleet + --extra-ids only).
    #[arg(long)]
    pub no_discovery: bool,
}

/// Runs the wake node until SIGINT/SIGTERM (or `--duration`). Errors: unreadable fleet file,
/// ROS node creation failures.
pub fn run(args: NodeArgs) -> anyhow::Result<()> {
    let prefix = args.log_prefix.clone().unwrap_or_else(|| "wake_sim".into());
    let span = tracing::info_span!("node", tag = %prefix);
    let _g = span.enter();
    // with the ROS parameters given for the node ros.rs creates, /wake_sim
    let fleet = ros_io::load_fleet(&args.fleet, "/", "wake_sim")?;
    let mut ids: Vec<String> = fleet.drones().iter().map(|d| d.name.clone()).collect();
    for e in &args.extra_ids {
        if !ids.contains(e) {
            ids.push(e.clone());
        }
    }
    let stop = node_kit::stop_flag()?;
    let logic = logic::WakeLogic::from_fleet(&fleet);
    tracing::info!(
        fleet = %fleet.fleet.name,
        file = %args.fleet.display(),
        pose_timeout_s = fleet.fleet.pose_timeout_s,
        neighbour_speed = ?fleet.controller_config.neighbour_speed,
        "wake_sim_node starting"
    );
    ros::run_loop(
        logic,
        ids,
        fleet.fleet.rate_hz,
        !args.no_discovery,
        &fleet.fleet.pose_settings(),
        args.duration,
        &stop,
    )
}
