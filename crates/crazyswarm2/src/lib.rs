//! `crazyswarm2`: one Crazyflie as both sides of crazyswarm2's per-drone interface see it —
//! the bridge (client) and the mock fleet (server). Middleware-free (messages are `msg` types;
//! no `ros_io`), so both node crates share it without depending on each other.
//!
//! - [`DroneId`]: a drone's name; [`DroneOp`]: every request a backend can be asked for;
//! - [`firmware_units`]: SI setpoints and the ONE place with deg/s and the legacy yaw sign;
//! - [`wire`]: crazyswarm2 messages ↔ SI (setpoints, service requests, `/<id>/status`);
//! - [`sim`]: a simulated Crazyflie (first-order velocity, high-level commander, timeouts).
//!
//! Units: SI and REP-103 (m, s, rad, CCW positive, lab world frame ENU) outside `firmware_units`.

pub mod firmware_units;
pub mod sim;
pub mod wire;

pub use firmware_units::{
    Crazyswarm2Server, FullStateSetpoint, HoverSetpoint, VelocityWorldSetpoint,
};

use serde::{Deserialize, Serialize};
use std::fmt;

/// A drone's name, as the key in crazyswarm2's `crazyflies.yaml` (`cf231`).
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct DroneId(pub String);

impl DroneId {
    /// Build an id from any string-like name.
    pub fn new(name: impl Into<String>) -> Self {
        Self(name.into())
    }
    /// The name as a string slice.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for DroneId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl From<&str> for DroneId {
    fn from(s: &str) -> Self {
        Self(s.to_owned())
    }
}

/// One request to one drone, in SI units: what every backend is asked for (the crazyswarm2
/// backend queues the service ones, the crazyflie-lib backend queues all of them to its link
/// task, the fake records them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DroneOp {
    /// Stream a velocity-world setpoint (`/<id>/cmd_velocity_world`).
    VelocityWorld(VelocityWorldSetpoint),
    /// Stream a hover setpoint (`/<id>/cmd_hover`).
    Hover(HoverSetpoint),
    /// Stream a full-state setpoint (`/<id>/cmd_full_state`).
    FullState(FullStateSetpoint),
    /// Arm (`true`) or disarm the motors (`/<id>/arm`); brushless drones need it before
    /// take-off.
    Arm(bool),
    /// High-level take-off (`/<id>/takeoff`): to absolute `height_m` (m) over `duration_s` (s).
    Takeoff {
        /// m, absolute.
        height_m: f64,
        /// s.
        duration_s: f64,
    },
    /// High-level land (`/<id>/land`): to `height_m` (m) over `duration_s` (s).
    Land {
        /// m.
        height_m: f64,
        /// s.
        duration_s: f64,
    },
    /// Back to the high-level commander (`/<id>/notify_setpoints_stop`); the last streamed
    /// setpoint stays valid `remain_valid_ms` ms.
    NotifySetpointsStop {
        /// ms.
        remain_valid_ms: u32,
    },
    /// Motors off now, drone locked until reboot (`/<id>/emergency`).
    EmergencyStop,
}

impl DroneOp {
    /// Name of the crazyswarm2 topic or service it goes on, below the drone namespace.
    pub fn endpoint(&self) -> &'static str {
        match self {
            DroneOp::VelocityWorld(_) => "cmd_velocity_world",
            DroneOp::Hover(_) => "cmd_hover",
            DroneOp::FullState(_) => "cmd_full_state",
            DroneOp::Arm(_) => "arm",
            DroneOp::Takeoff { .. } => "takeoff",
            DroneOp::Land { .. } => "land",
            DroneOp::NotifySetpointsStop { .. } => "notify_setpoints_stop",
            DroneOp::EmergencyStop => "emergency",
        }
    }
}
