//! `wake_sim_node`: hears every drone's `/<id>/pose`, estimates its speed and heading, and
//! publishes for each fresh drone the wake field `/<id>/wake` (anseroids_msgs/WakeField: W, M,
//! E, gradients and ∂/∂t in the model plane, contributors, upwash speed) computed with
//! [`model::fields_at`] from the newest poses of all other fresh drones, as soon as
//! a new pose of that drone arrives, at most at the fleet rate per drone ([`node_kit::pacing`]).
//!
//! - [`logic`]: [`logic::WakeLogic`], pure and clock-injected (pose tracking is
//!   `node_kit::fleet_view`, shared with `anseroid_node`);
//! - [`ros`]: the only module touching ROS.

pub mod logic;
pub mod ros;

use clap::Parser;
use node_kit::args::{CommonArgs, DiscoveryArgs};

/// Command line of `wake_sim_node` (also `anseroids node wake_sim ...`).
#[derive(Debug, Clone, Parser)]
#[command(
    name = "wake_sim_node",
    about = "Publishes each drone's wake field /<id>/wake"
)]
pub struct NodeArgs {
    /// `--fleet`, `--duration`, `--log-prefix` (default prefix: `wake_sim`).
    #[command(flatten)]
    pub common: CommonArgs,
    /// `--extra-ids`, `--no-discovery`.
    #[command(flatten)]
    pub discovery: DiscoveryArgs,
}

impl NodeArgs {
    /// The wake node with `common`, discovering further drones.
    pub fn new(common: CommonArgs) -> Self {
        Self {
            common,
            discovery: DiscoveryArgs::default(),
        }
    }
}

/// Runs the wake node until SIGINT/SIGTERM (or `--duration`). Errors: unreadable fleet file,
/// ROS node creation failures.
pub fn run(args: NodeArgs) -> anyhow::Result<()> {
    let prefix = args.common.prefix_or("wake_sim");
    let span = tracing::info_span!("node", tag = %prefix);
    let _g = span.enter();
    // with the ROS parameters given for the node ros.rs creates, /wake_sim
    let fleet = ros_io::load_fleet(&args.common.fleet, "/", "wake_sim")?;
    let mut ids: Vec<String> = fleet.drones().iter().map(|d| d.name.clone()).collect();
    for e in &args.discovery.extra_ids {
        if !ids.contains(e) {
            ids.push(e.clone());
        }
    }
    let stop = node_kit::stop_flag()?;
    let logic = logic::WakeLogic::from_fleet(&fleet);
    tracing::info!(
        fleet = %fleet.fleet.name,
        file = %args.common.fleet.display(),
        pose_timeout_s = fleet.fleet.pose_timeout_s,
        neighbour_speed = ?fleet.controller_config.neighbour_speed,
        "wake_sim_node starting"
    );
    ros::run_loop(
        logic,
        ids,
        !args.discovery.no_discovery,
        &fleet,
        args.common.duration,
        &stop,
    )
}
