//! Per-drone operations the bridge needs from a Crazyflie stack.
//!
//! Every method must return quickly (non-blocking or bounded by a short timeout) so one failing
//! drone never stalls the others: a backend queues work per drone and reports failures later
//! through [`FleetBackend::poll_telemetry`] if it cannot tell at once.
//!
//! - [`crazyswarm2`]: crazyswarm2's per-drone topics and services (fleet backends `mock` and
//!   `crazyswarm2`), over an injected transport;
//! - `crazyflie` (feature `crazyflie`): real Crazyflies through crazyflie-lib;
//! - `fake`, `mock` (feature `in-process`): a recording fake with fault injection and
//!   in-process simulated Crazyflies, for tests.
//!
//! Every backend is asked for the same requests, [`DroneOp`] (setpoints in SI), through one
//! method, [`FleetBackend::send`]: each backend has one `match` over them.

use ::crazyswarm2::{DroneId, DroneOp};
use node_kit::MonoTime;
use std::collections::BTreeMap;

#[cfg(feature = "crazyflie")]
pub mod crazyflie;
pub mod crazyswarm2;
#[cfg(any(test, feature = "in-process"))]
mod fake;
#[cfg(any(test, feature = "in-process"))]
mod mock;

#[cfg(any(test, feature = "in-process"))]
pub use fake::{FakeBackend, FakeCall, FakeFaults};
#[cfg(any(test, feature = "in-process"))]
pub use mock::MockFleet;

/// Errors from a backend, always naming the drone.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BackendError {
    /// The backend has no drone of that name.
    #[error("drone {id}: unknown to this backend")]
    UnknownDrone {
        /// Drone name.
        id: DroneId,
    },
    /// Operation before a successful connect.
    #[error("drone {id}: not connected")]
    NotConnected {
        /// Drone name.
        id: DroneId,
    },
    /// The link to the drone is down.
    #[error("drone {id}: link lost: {reason}")]
    LinkLost {
        /// Drone name.
        id: DroneId,
        /// What was seen.
        reason: String,
    },
    /// No Crazyradio (or USB at all) on this machine.
    #[error("drone {id}: no Crazyradio available: {reason}")]
    NoRadio {
        /// Drone name.
        id: DroneId,
        /// What was checked.
        reason: String,
    },
    /// The command was refused (queue full, drone locked, …).
    #[error("drone {id}: command refused: {reason}")]
    Refused {
        /// Drone name.
        id: DroneId,
        /// Why.
        reason: String,
    },
    /// The link task of this drone died (panic or error); the other drones are unaffected.
    #[error("drone {id}: link task failed: {reason}")]
    TaskFailed {
        /// Drone name.
        id: DroneId,
        /// Panic message or error text.
        reason: String,
    },
    /// A bounded operation ran out of time.
    #[error("drone {id}: timed out after {after_s} s")]
    Timeout {
        /// Drone name.
        id: DroneId,
        /// Time limit, s.
        after_s: f64,
    },
}

impl BackendError {
    /// The drone this error is about.
    pub fn drone(&self) -> &DroneId {
        match self {
            BackendError::UnknownDrone { id }
            | BackendError::NotConnected { id }
            | BackendError::LinkLost { id, .. }
            | BackendError::NoRadio { id, .. }
            | BackendError::Refused { id, .. }
            | BackendError::TaskFailed { id, .. }
            | BackendError::Timeout { id, .. } => id,
        }
    }
}

/// State of one drone's link as the backend knows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LinkState {
    /// Never connected.
    #[default]
    Disconnected,
    /// Connect in progress.
    Connecting,
    /// Link up.
    Connected,
    /// Link failed or lost.
    Failed,
}

/// Telemetry of one drone.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Telemetry {
    /// Battery voltage, V (`pm.vbat`), if known.
    pub battery_v: Option<f64>,
    /// Link state.
    pub link: LinkState,
}

impl Telemetry {
    /// True when the link is up.
    pub fn link_ok(&self) -> bool {
        self.link == LinkState::Connected
    }

    /// What a simulated drone reports: connected once `connect` ran, its battery as set
    /// (a full 4.0 V until then). Shared by the test double and the mock backend.
    pub(crate) fn simulated(
        id: &DroneId,
        connected: &BTreeMap<DroneId, bool>,
        battery_v: &BTreeMap<DroneId, f64>,
    ) -> Self {
        let link = match connected.get(id).copied().unwrap_or(false) {
            true => LinkState::Connected,
            false => LinkState::Disconnected,
        };
        Telemetry {
            battery_v: Some(battery_v.get(id).copied().unwrap_or(4.0)),
            link,
        }
    }
}

/// What a backend knows of a drone's `stabilizer.controller`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerRead {
    /// Read from the drone (or its crazyswarm2 server's parameter).
    Known(fleet::FirmwareController),
    /// Still being read: take-off waits for it.
    Pending,
    /// The backend cannot tell (no parameter service, not queried on connect).
    Unknown,
}

/// Per-drone operations. `now` is the bridge's monotonic clock.
pub trait FleetBackend {
    /// Open (or start opening) the link. Must not block for long.
    fn connect(&mut self, id: &DroneId, now: MonoTime) -> Result<(), BackendError>;
    /// One request to one drone: a streamed setpoint (SI; converted at the wire by the
    /// backend) or a high-level command. Must not block: a backend queues what it cannot send
    /// at once, and orders arming before the take-off that follows it and
    /// notify-setpoints-stop before the land that follows it.
    fn send(&mut self, id: &DroneId, op: &DroneOp, now: MonoTime) -> Result<(), BackendError>;
    /// Latest telemetry (never waits for the drone).
    fn poll_telemetry(&mut self, id: &DroneId, now: MonoTime) -> Result<Telemetry, BackendError>;
    /// The drone's firmware controller as far as the backend knows it (never waits).
    fn firmware_controller(&mut self, _id: &DroneId, _now: MonoTime) -> ControllerRead {
        ControllerRead::Unknown
    }
}
