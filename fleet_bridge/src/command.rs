//! What the bridge receives: unicycle commands from the controller and drone poses.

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

/// Unicycle command from the controller, in the **model plane**.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct UnicycleCommand {
    /// Forward speed along the drone's heading, m/s (model metres per second).
    pub v_mps: f64,
    /// Turn rate, rad/s, counter-clockwise positive (REP-103, seen from +z).
    pub omega_radps: f64,
}

impl UnicycleCommand {
    /// True when both fields are finite numbers (NaN/inf commands are rejected by the bridge).
    pub fn is_finite(&self) -> bool {
        self.v_mps.is_finite() && self.omega_radps.is_finite()
    }
}

/// Pose of one drone as the bridge sees it: **lab world frame, ENU** (crazyswarm2 `world`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DronePose {
    /// East / lab x, m.
    pub x: f64,
    /// North / lab y, m.
    pub y: f64,
    /// Up / height above the lab floor, m.
    pub z: f64,
    /// Heading about +z, rad, counter-clockwise positive from lab +x.
    pub yaw: f64,
}

impl DronePose {
    /// True when every field is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite() && self.yaw.is_finite()
    }
}
