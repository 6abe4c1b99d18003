//! `mock_fleet`: the node that plays crazyswarm2 for simulated Crazyflies; [`NodeArgs`], [`run`].
//!
//! Plays a crazyswarm2 server for every enabled drone of the fleet file: serves `/<id>/takeoff`,
//! `/<id>/land`, `/<id>/notify_setpoints_stop`, `/<id>/emergency`; subscribes
//! `/<id>/cmd_velocity_world` (yaw_rate deg/s, CCW positive as crazyswarm2's cflib server) and
//! `/<id>/cmd_hover`; publishes `/<id>/pose` (PoseStamped, frame `world`, reliable) at
//! `mock.pose_rate_hz` with the file's noise, latency and drop rate (seeded). Drones start on the
//! ground at `initial_position`, yaw 0. With a `mock.battery` section it also publishes
//! crazyswarm2's `/<id>/status` (`crazyflie_interfaces/Status`, `battery_voltage` V, reliable)
//! at 2 Hz, so the bridge's low-battery landing runs on the same telemetry path as with
//! crazyswarm2. Prints `READY mock_fleet drones=N` on stdout once its
//! services exist. Exit code 0 on SIGINT/SIGTERM or after `--duration`, 1 on error.
//!
//! - [`logic`]: [`logic::MockFleetNode`], pure and clock-injected;
//! - `ros`: the only module touching `ros_io`.

pub mod logic;
mod ros;

use crate::logic::MockNodeConfig;
use crate::ros::run_mock_fleet;
use anyhow::Context as _;
use clap::Parser;
use crazyswarm2::Crazyswarm2Server;
use node_kit::args::CommonArgs;

/// Command line of the `mock_fleet` node.
#[derive(Debug, Clone, Parser)]
#[command(
    name = "mock_fleet",
    about = "Simulated Crazyflies behind crazyswarm2's topics and services"
)]
pub struct NodeArgs {
    /// `--fleet` (its drones and its `mock` section), `--duration`, `--log-prefix`.
    #[command(flatten)]
    pub common: CommonArgs,
    /// Which server's VelocityWorld.yaw_rate sign to execute (`cflib`: +deg/s is CCW).
    #[arg(long, value_enum, default_value_t = Crazyswarm2Server::Cflib)]
    pub server: Crazyswarm2Server,
    /// Be the simulator the other nodes' sim time comes from: run at this many sim s per real
    /// s (0.5: half speed), counted from sim 0 s, and publish it on `/clock`
    /// (rosgraph_msgs/Clock) every cycle. The others need `use_sim_time`.
    #[arg(long)]
    pub clock_rate: Option<f64>,
}

/// Run the mock fleet node with already-parsed arguments.
pub fn run(args: NodeArgs) -> anyhow::Result<()> {
    let span = tracing::info_span!("mock_fleet", prefix = %args.common.prefix_or(""));
    let _g = span.enter();
    // with the ROS parameters given for the node ros.rs creates, /mock_fleet
    let fleet = ros_io::load_fleet(&args.common.fleet, "/", "mock_fleet")
        .with_context(|| format!("loading fleet file {}", args.common.fleet.display()))?;
    let mut cfg = MockNodeConfig::from_fleet(&fleet.mock);
    cfg.server = args.server;
    if let Some(r) = args.clock_rate {
        anyhow::ensure!(
            r.is_finite() && (1e-3..=1e3).contains(&r),
            "--clock-rate must be in 0.001..=1000 sim s per real s (got {r})"
        );
    }
    let time = ros::MockTime {
        use_sim_time: ros_io::clock::use_sim_time(&fleet, "/", "mock_fleet"),
        clock_rate: args.clock_rate,
    };
    run_mock_fleet(&fleet, cfg, time, args.common.duration)
}
