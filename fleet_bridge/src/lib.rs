//! `fleet_bridge`: turns each drone's unicycle command (v m/s, ω rad/s CCW+, model plane) into
//! Crazyflie setpoints, sequences the flight (take-off → hover → formation → land) and keeps a
//! lab safe (watchdog, geofence, emergency stop, battery). Pure and clock-injected: every call
//! takes `now` (s); nothing sleeps. ROS wiring lives outside this crate.
//!
//! Units: SI and REP-103 inside (m, s, rad, CCW positive, lab world frame ENU); conversions to
//! wire units (deg/s, sign flips) happen only in [`mapping`].

pub mod backend;
pub mod bridge;
pub mod command;
pub mod mapping;
pub use anseroids_fleet::registry;
pub mod safety;
pub mod sequencer;

pub use backend::{
    BackendError, FakeBackend, FleetBackend, MockConfig, MockDynamics, MockFleet, Telemetry,
};
pub use bridge::{Bridge, BridgeConfig, ConfigError, DroneConfig, TickReport};
pub use command::{DroneId, DronePose, UnicycleCommand};
pub use sequencer::FlightPhase;
