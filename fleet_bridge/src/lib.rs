//! `fleet_bridge`: turns each drone's unicycle command (v m/s, ω rad/s CCW+, model plane) into
//! Crazyflie setpoints, sequences the flight (take-off → hover → formation → land) and keeps a
//! lab safe (watchdog, geofence, separation, emergency stop, battery). The logic is pure and
//! clock-injected: every call takes `now` (s); nothing sleeps. The node's entry point is
//! [`NodeArgs`] and [`run`]; only the private `ros` module touches `ros_io`.
//!
//! - [`config`]: [`BridgeConfig`] (validated) and its construction from a fleet file;
//! - [`mapping`]: model-plane unicycle → lab velocity setpoint, altitude hold (SI);
//! - [`safety`], [`sequencer`]: the safety rules and the per-drone flight phases;
//! - [`supervisor`]: [`Bridge`], the per-drone state machine applying them every tick;
//! - [`node`]: the node logic around it (message intake, run control, health, exit);
//! - [`main_loop`]: the fixed-rate loop and the startup discovery of crazyswarm2 services,
//!   over injected I/O and clock;
//! - [`messages`]: the bridge's own topics ↔ its types (cmd_vel, health);
//! - [`backend`]: the [`FleetBackend`] trait and its backends (crazyswarm2, crazyflie-lib with
//!   feature `crazyflie`; the in-process backends (a recording fake, simulated Crazyflies) with feature `in-process`).
//!
//! Units: SI and REP-103 inside (m, s, rad, CCW positive, lab world frame ENU); firmware units
//! (deg/s, sign flips) only in `crazyswarm2::firmware_units`, shared with the mock fleet.
//!
//! Topics: subscribes `/<id>/cmd_vel` (geometry_msgs/Twist, reliable) and `/<id>/pose`
//! (geometry_msgs/PoseStamped, best effort); publishes `/<id>/health`
//! (anseroids_msgs/DroneHealth, 10 Hz). With backend `mock`/`crazyswarm2` it speaks crazyswarm2:
//! publishes `/<id>/cmd_velocity_world`, `/<id>/cmd_hover`, calls `/<id>/takeoff`, `land`,
//! `notify_setpoints_stop`, `emergency`. Emergency stop: service `/emergency_stop`
//! (std_srvs/srv/Empty) or any message on topic `/emergency_stop` (std_msgs/msg/Empty).
//!
//! Prints `READY fleet_bridge drones=N connected=M` on stdout once take-off is ordered.
//! Exit codes (see [`exit_code`]): 0 landed (end of `--duration` or SIGINT/SIGTERM), 1 error,
//! 3 emergency stop, 4 landing not finished in time (or second signal), 5 every drone lost,
//! 8 every drone kept on the ground by the pre-flight check (controller vs `lab.setpoint`).

pub mod backend;
pub mod command;
pub mod config;
pub mod domain_check;
pub mod main_loop;
pub mod mapping;
pub mod messages;
pub mod node;
mod ros;
pub mod safety;
pub mod sequencer;
pub mod supervisor;

pub use backend::{BackendError, FleetBackend, Telemetry};
pub use command::UnicycleCommand;
pub use config::{BridgeConfig, ConfigError, DroneConfig};
pub use crazyswarm2::DroneId;
pub use sequencer::FlightPhase;
pub use supervisor::{Bridge, TickReport};

use crate::backend::crazyswarm2::Cs2Options;
use crate::node::{Exit, RunOptions};
use crate::ros::{run_bridge, BridgeRosOptions};
use anyhow::Context as _;
use clap::Parser;
use crazyswarm2::Crazyswarm2Server;
use node_kit::args::{positive_seconds, CommonArgs};

/// Command line of the `fleet_bridge` node.
#[derive(Debug, Clone, Parser)]
#[command(
    name = "fleet_bridge",
    about = "Unicycle commands → Crazyflie setpoints, flight sequencing and lab safety"
)]
pub struct NodeArgs {
    /// `--fleet`, `--duration` (the formation flight, counted from when every drone is up;
    /// then land and exit; without it the bridge flies until SIGINT/SIGTERM), `--log-prefix`.
    #[command(flatten)]
    pub common: CommonArgs,
    /// crazyswarm2 server flavour (sign of VelocityWorld.yaw_rate): `cflib` sends
    /// +degrees(ω), `cpp` −degrees(ω). The mock fleet follows `cflib`.
    #[arg(long, value_enum, default_value_t = Crazyswarm2Server::Cflib)]
    pub server: Crazyswarm2Server,
    /// A crazyswarm2 service call without answer after this long fails its drone, s.
    #[arg(
        long,
        default_value_t = config::SERVICE_TIMEOUT_S,
        value_parser = positive_seconds,
        allow_negative_numbers = true
    )]
    pub service_timeout: f64,
    /// Bound on waiting for every drone's crazyswarm2 services at startup, s. A drone still
    /// missing then is reported and stays on the ground; the others fly.
    #[arg(
        long,
        default_value_t = config::WAIT_SERVICES_S,
        value_parser = positive_seconds,
        allow_negative_numbers = true
    )]
    pub wait_services: f64,
    /// After landing starts, exit with code 4 if not all down after this long, s.
    #[arg(
        long,
        default_value_t = config::LAND_DEADLINE_S,
        value_parser = positive_seconds,
        allow_negative_numbers = true
    )]
    pub land_deadline: f64,
}

impl NodeArgs {
    /// The bridge with `common` and every other argument at its default.
    pub fn new(common: CommonArgs) -> Self {
        Self {
            common,
            server: Crazyswarm2Server::Cflib,
            service_timeout: config::SERVICE_TIMEOUT_S,
            wait_services: config::WAIT_SERVICES_S,
            land_deadline: config::LAND_DEADLINE_S,
        }
    }
}

/// A run that ended other than by a normal landing (carries the process exit code).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("fleet_bridge ended: {0:?} (exit code {code})", code = .0.code())]
pub struct RunEnded(pub Exit);

/// Process exit code for the result of [`run`]: 0 ok, the [`Exit`] code for [`RunEnded`], else 1.
pub fn exit_code(r: &anyhow::Result<()>) -> i32 {
    match r {
        Ok(()) => 0,
        Err(e) => e.downcast_ref::<RunEnded>().map_or(1, |r| r.0.code()),
    }
}

/// Fails with a message naming the cargo feature when `kind` is `crazyflie` and this build
/// lacks the `crazyflie` feature (checked before any ROS or radio setup).
pub fn check_backend_available(kind: fleet::fleet_file::BackendKind) -> anyhow::Result<()> {
    if kind == fleet::fleet_file::BackendKind::Crazyflie && !cfg!(feature = "crazyflie") {
        anyhow::bail!(
            "fleet.backend `crazyflie` needs fleet_bridge built with the cargo feature `crazyflie` \
             (cargo build -p fleet_bridge --features crazyflie); or use backend `crazyswarm2`/`mock`"
        );
    }
    Ok(())
}

/// Run the bridge node with already-parsed arguments.
pub fn run(args: NodeArgs) -> anyhow::Result<()> {
    let span = tracing::info_span!("fleet_bridge", prefix = %args.common.prefix_or(""));
    let _g = span.enter();
    // with the ROS parameters given for the node ros.rs creates, /fleet_bridge
    let fleet = ros_io::load_fleet(&args.common.fleet, "/", "fleet_bridge")
        .with_context(|| format!("loading fleet file {}", args.common.fleet.display()))?;
    check_backend_available(fleet.fleet.backend)?;
    let opts = BridgeRosOptions {
        cs2: Cs2Options {
            server: args.server,
            service_timeout_s: args.service_timeout,
            ..Cs2Options::default()
        },
        wait_services_s: args.wait_services,
        run: RunOptions {
            duration_s: args.common.duration.map(|d| d.as_secs_f64()),
            land_deadline_s: args.land_deadline,
            ..RunOptions::default()
        },
        use_sim_time: ros_io::clock::use_sim_time(&fleet, "/", "fleet_bridge"),
    };
    match run_bridge(&fleet, opts)? {
        Exit::Done => Ok(()),
        other => Err(RunEnded(other).into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn args_parse_from_an_iterator_with_defaults() {
        let a = NodeArgs::try_parse_from(["fleet_bridge", "--fleet", "f.yaml", "--duration", "5"]);
        let Ok(a) = a else { panic!("{a:?}") };
        assert_eq!(a.common.duration, Some(std::time::Duration::from_secs(5)));
        assert_eq!(a.server, Crazyswarm2Server::Cflib);
        assert_eq!(a.service_timeout, 1.0);
        let a = NodeArgs::try_parse_from(["fleet_bridge", "--fleet", "f.yaml", "--server", "cpp"]);
        assert!(a.is_ok_and(|a| a.server == Crazyswarm2Server::Cpp));
        assert!(
            NodeArgs::try_parse_from(["fleet_bridge"]).is_err(),
            "--fleet is required"
        );
    }

    #[test]
    fn crazyflie_backend_without_feature_names_the_feature() {
        use fleet::fleet_file::BackendKind;
        assert!(check_backend_available(BackendKind::Mock).is_ok());
        assert!(check_backend_available(BackendKind::Crazyswarm2).is_ok());
        let r = check_backend_available(BackendKind::Crazyflie);
        if cfg!(feature = "crazyflie") {
            assert!(r.is_ok());
        } else {
            assert!(r.is_err_and(|e| e.to_string().contains("--features crazyflie")));
        }
    }

    #[test]
    fn exit_codes_distinguish_estop_and_timeouts() {
        assert_eq!(exit_code(&Ok(())), 0);
        assert_eq!(exit_code(&Err(RunEnded(Exit::EmergencyStopped).into())), 3);
        assert_eq!(exit_code(&Err(RunEnded(Exit::LandTimeout).into())), 4);
        assert_eq!(exit_code(&Err(anyhow::anyhow!("bad file"))), 1);
    }
}
