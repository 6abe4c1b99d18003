//! A recording backend for tests (feature `in-process`): every operation is logged with its time
//! (connects apart, in [`FakeBackend::connects`]), and faults can be injected per drone.

use super::{BackendError, FleetBackend, LinkState, Telemetry};
use crazyswarm2::{DroneId, DroneOp};
use node_kit::MonoTime;
use std::collections::BTreeMap;

/// A recorded call.
#[derive(Debug, Clone, PartialEq)]
pub struct FakeCall {
    /// Bridge time of the call.
    pub t: MonoTime,
    /// Time the drone would act on it (`t` + injected delay); `None` if lost or refused.
    pub delivered_at: Option<MonoTime>,
    /// Drone.
    pub id: DroneId,
    /// What.
    pub op: DroneOp,
    /// Whether the call returned `Ok`.
    pub ok: bool,
}

/// Faults to inject for one drone.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FakeFaults {
    /// Commands return `Ok` but never arrive.
    pub lose_commands: bool,
    /// Delivery delay, s.
    pub delay_s: f64,
    /// Every call returns [`BackendError::Refused`].
    pub refuse: bool,
    /// Link down: calls return [`BackendError::LinkLost`], telemetry says `Failed`.
    pub link_down: bool,
}

/// Recording fake backend.
#[derive(Debug, Default)]
pub struct FakeBackend {
    calls: Vec<FakeCall>,
    connects: Vec<(MonoTime, DroneId, bool)>,
    faults: BTreeMap<DroneId, FakeFaults>,
    battery_v: BTreeMap<DroneId, f64>,
    connected: BTreeMap<DroneId, bool>,
}

impl FakeBackend {
    /// Empty fake; every drone connects and reports 4.0 V unless told otherwise.
    pub fn new() -> Self {
        Self::default()
    }
    /// Set the faults for one drone.
    pub fn set_faults(&mut self, id: &DroneId, f: FakeFaults) {
        self.faults.insert(id.clone(), f);
    }
    /// Report this battery voltage (V) for a drone from now on.
    pub fn set_battery(&mut self, id: &DroneId, volts: f64) {
        self.battery_v.insert(id.clone(), volts);
    }
    /// Every `connect` so far, in order: (bridge time, drone, returned `Ok`).
    pub fn connects(&self) -> &[(MonoTime, DroneId, bool)] {
        &self.connects
    }
    /// Every operation so far, in order.
    pub fn calls(&self) -> &[FakeCall] {
        &self.calls
    }
    /// Calls for one drone.
    pub fn calls_for<'a>(&'a self, id: &'a DroneId) -> impl Iterator<Item = &'a FakeCall> + 'a {
        self.calls.iter().filter(move |c| &c.id == id)
    }
    /// Forget recorded calls.
    pub fn clear_calls(&mut self) {
        self.calls.clear();
    }

    fn fault_result(&self, id: &DroneId) -> Result<(), BackendError> {
        let f = self.faults.get(id).copied().unwrap_or_default();
        if f.link_down {
            Err(BackendError::LinkLost {
                id: id.clone(),
                reason: "injected link drop".into(),
            })
        } else if f.refuse {
            Err(BackendError::Refused {
                id: id.clone(),
                reason: "injected refusal".into(),
            })
        } else {
            Ok(())
        }
    }

    fn record(&mut self, id: &DroneId, op: DroneOp, now: MonoTime) -> Result<(), BackendError> {
        let f = self.faults.get(id).copied().unwrap_or_default();
        let result = self.fault_result(id);
        let delivered_at = match (&result, f.lose_commands) {
            (Ok(()), false) => Some(now + f.delay_s),
            _ => None,
        };
        self.calls.push(FakeCall {
            t: now,
            delivered_at,
            id: id.clone(),
            op,
            ok: result.is_ok(),
        });
        result
    }
}

impl FleetBackend for FakeBackend {
    fn connect(&mut self, id: &DroneId, now: MonoTime) -> Result<(), BackendError> {
        let r = self.fault_result(id);
        self.connects.push((now, id.clone(), r.is_ok()));
        if r.is_ok() {
            self.connected.insert(id.clone(), true);
        }
        r
    }
    fn send(&mut self, id: &DroneId, op: &DroneOp, now: MonoTime) -> Result<(), BackendError> {
        self.record(id, *op, now)
    }
    fn poll_telemetry(&mut self, id: &DroneId, _now: MonoTime) -> Result<Telemetry, BackendError> {
        let f = self.faults.get(id).copied().unwrap_or_default();
        if f.link_down {
            return Ok(Telemetry {
                battery_v: None,
                link: LinkState::Failed,
            });
        }
        Ok(Telemetry::simulated(id, &self.connected, &self.battery_v))
    }
}
