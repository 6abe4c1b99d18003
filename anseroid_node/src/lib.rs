//! `anseroid_node`: one drone's constraint-driven flocking controller (Beaver et al.).
//!
//! Per step: the drone's own state from its `/<id>/pose` stream (heading = yaw, speed
//! estimated by `node_kit::fleet_view`), the fields from the latest fresh `/<id>/wake`
//! (or, if that is missing/stale, computed here from the neighbours' poses with
//! [`model::fields_at`]), one [`model::step_with_fields`], then
//! `/<id>/cmd_vel` (Twist: linear.x = v m/s, angular.z = ω rad/s CCW+, model plane) and
//! `/<id>/controller_status` (ControllerStatus, with the command's latency). With its own pose
//! stale it publishes nothing (a fixed-wing unicycle cannot be told to stop); the bridge's
//! watchdog then hovers the drone.
//!
//! Steps are event-driven ([`logic::StepSchedule`]): at once when a new wake field arrives
//! (the wake node computes it from the newest poses), on a new own pose while no field comes,
//! and on a fallback deadline of one control period when inputs stop; at most the fleet rate.
//!
//! - [`logic`]: [`logic::AnseroidLogic`] and [`logic::StepSchedule`], pure and clock-injected;
//! - [`ros`]: the only module touching ROS.

pub mod logic;
pub mod ros;

use clap::Parser;
use node_kit::args::{CommonArgs, DiscoveryArgs};

/// Command line of `anseroid_node` (also `anseroids node anseroid ...`).
#[derive(Debug, Clone, Parser)]
#[command(
    name = "anseroid_node",
    about = "One drone's flocking controller: /<id>/cmd_vel, /<id>/controller_status"
)]
pub struct NodeArgs {
    /// `--fleet`, `--duration`, `--log-prefix` (default prefix: the id).
    #[command(flatten)]
    pub common: CommonArgs,
    /// This drone's name (namespace of its topics), e.g. cf1. Need not be in the fleet file.
    #[arg(long)]
    pub id: String,
    /// `--extra-ids`, `--no-discovery`.
    #[command(flatten)]
    pub discovery: DiscoveryArgs,
}

impl NodeArgs {
    /// Drone `id`'s controller with `common`, discovering further drones.
    pub fn new(common: CommonArgs, id: impl Into<String>) -> Self {
        Self {
            common,
            id: id.into(),
            discovery: DiscoveryArgs::default(),
        }
    }
}

/// Runs drone `args.id`'s controller until SIGINT/SIGTERM (or `--duration`). Errors: unreadable
/// fleet file, invalid id (not a ROS name), ROS node creation failures.
pub fn run(args: NodeArgs) -> anyhow::Result<()> {
    let prefix = args.common.prefix_or(&args.id);
    let span = tracing::info_span!("node", tag = %prefix);
    let _g = span.enter();
    if ros_io::pose_topic_id(&format!("rt/{}/pose", args.id)) != Some(args.id.as_str()) {
        anyhow::bail!("--id {:?} is not a valid ROS name segment", args.id);
    }
    // with the ROS parameters given for the node ros.rs creates, /<id>/anseroid
    let fleet = ros_io::load_fleet(&args.common.fleet, &format!("/{}", args.id), "anseroid")?;
    let mut ids: Vec<String> = fleet.drones().iter().map(|d| d.name.clone()).collect();
    if !ids.contains(&args.id) {
        tracing::warn!(drone = %args.id, "not in the fleet file: flying the fleet's default params");
    }
    for e in args
        .discovery
        .extra_ids
        .iter()
        .chain(std::iter::once(&args.id))
    {
        if !ids.contains(e) {
            ids.push(e.clone());
        }
    }
    if let Some(ls) = &fleet.controller.leader_switch {
        tracing::info!(drone = %args.id, after_s = ls.after_s, peel_off = ls.peel_off.is_some(), "leader switch on");
    }
    let stop = node_kit::stop_flag()?;
    let logic = logic::AnseroidLogic::from_fleet(&fleet, &args.id);
    tracing::info!(
        fleet = %fleet.fleet.name,
        file = %args.common.fleet.display(),
        drone = %args.id,
        v_iso = fleet.model.v_iso,
        pose_timeout_s = fleet.fleet.pose_timeout_s,
        "anseroid_node starting"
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
