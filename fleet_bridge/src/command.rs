//! What the bridge receives from a controller: unicycle commands (poses are [`fleet::Pose`]).

use serde::{Deserialize, Serialize};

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
