//! `fleet_bridge`: turns each drone's unicycle command (v m/s, ω rad/s CCW+, model plane) into
//! Crazyflie setpoints, sequences the flight (take-off → hover → formation → land) and keeps a
//! lab safe (watchdog, geofence, separation, emergency stop, battery). The library is pure and
//! clock-injected: every call takes `now` (s); nothing sleeps. The ROS nodes built on it are
//! `fleet_bridge` ([`run_bridge`]) and `mock_fleet` ([`run_mock_fleet`]); only the private
//! `ros` module touches `ros_io`, their logic lives in [`bridge_node`], [`mock_node`],
//! [`cs2`] and [`convert`], and the bridge node's loop and startup discovery in [`bridge_loop`].
//!
//! Units: SI and REP-103 inside (m, s, rad, CCW positive, lab world frame ENU); conversions to
//! wire units (deg/s, sign flips) happen only in [`mapping`].

pub mod backend;
pub mod bridge;
pub mod bridge_loop;
pub mod bridge_node;
pub mod command;
pub mod convert;
pub mod cs2;
pub mod mapping;
pub mod mock_node;
mod ros;
pub mod run_bridge;
pub mod run_mock_fleet;
pub use fleet::registry;
pub mod safety;
pub mod sequencer;

pub use backend::{
    BackendError, FakeBackend, FleetBackend, MockConfig, MockDynamics, MockFleet, Telemetry,
};
pub use bridge::{Bridge, BridgeConfig, ConfigError, DroneConfig, TickReport};
pub use command::{DroneId, DronePose, UnicycleCommand};
pub use cs2::{Crazyswarm2Backend, Cs2Options, Cs2Transport};
pub use ros::EXIT_STARTUP_STALLED;
pub use sequencer::FlightPhase;
