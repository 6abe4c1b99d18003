//! [`MockFleet`]: simulated Crazyflies ([`crazyswarm2::sim::MockDynamics`]) behind the
//! [`FleetBackend`] trait, in process, for the bridge's closed-loop tests (feature `in-process`).

use super::{BackendError, ControllerRead, FleetBackend, Telemetry};
use crazyswarm2::sim::{MockConfig, MockDynamics};
use crazyswarm2::{DroneId, DroneOp};
use fleet::Pose;
use node_kit::MonoTime;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

/// A fleet of [`MockDynamics`] behind the [`FleetBackend`] trait, with optional seeded pose noise
/// and command drop rate.
#[derive(Debug)]
pub struct MockFleet {
    drones: BTreeMap<DroneId, MockDynamics>,
    connected: BTreeMap<DroneId, bool>,
    battery_v: BTreeMap<DroneId, f64>,
    rng: ChaCha8Rng,
    pose_noise_m: f64,
    drop_rate: f64,
    last_step: Option<MonoTime>,
}

impl MockFleet {
    /// Drones resting at the given poses; no noise, no drops.
    pub fn new(cfg: MockConfig, drones: impl IntoIterator<Item = (DroneId, Pose)>) -> Self {
        Self {
            drones: drones
                .into_iter()
                .map(|(id, p)| (id, MockDynamics::new(cfg, p)))
                .collect(),
            connected: BTreeMap::new(),
            battery_v: BTreeMap::new(),
            rng: ChaCha8Rng::seed_from_u64(0),
            pose_noise_m: 0.0,
            drop_rate: 0.0,
            last_step: None,
        }
    }
    /// Uniform pose noise of ±`amplitude_m` on x, y, z and a command drop probability in [0, 1],
    /// drawn from a RNG seeded with `seed`.
    pub fn with_noise(mut self, amplitude_m: f64, drop_rate: f64, seed: u64) -> Self {
        self.pose_noise_m = amplitude_m.abs();
        self.drop_rate = drop_rate.clamp(0.0, 1.0);
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self
    }
    /// Set a drone's reported battery voltage, V.
    pub fn set_battery(&mut self, id: &DroneId, volts: f64) {
        self.battery_v.insert(id.clone(), volts);
    }
    /// Advance every drone to `now`.
    pub fn step_to(&mut self, now: MonoTime) {
        let dt = self.last_step.map_or(0.0, |t| now - t);
        self.last_step = Some(now);
        for d in self.drones.values_mut() {
            d.step(dt, now);
        }
    }
    /// One drone's simulator.
    pub fn drone(&self, id: &DroneId) -> Option<&MockDynamics> {
        self.drones.get(id)
    }
    /// Measured poses (true pose plus noise).
    pub fn poses(&mut self) -> Vec<(DroneId, Pose)> {
        let n = self.pose_noise_m;
        let mut out = Vec::with_capacity(self.drones.len());
        for (id, d) in &self.drones {
            let mut p = d.pose();
            if n > 0.0 {
                p.x += self.rng.gen_range(-n..=n);
                p.y += self.rng.gen_range(-n..=n);
                p.z += self.rng.gen_range(-n..=n);
            }
            out.push((id.clone(), p));
        }
        out
    }
    /// `f` applied to a connected drone, unless the packet is dropped (the sender cannot
    /// tell: no ack for setpoints).
    fn deliver(
        &mut self,
        id: &DroneId,
        f: impl FnOnce(&mut MockDynamics),
    ) -> Result<(), BackendError> {
        if let Some(d) = self.get(id)? {
            f(d);
        }
        Ok(())
    }

    /// `Ok(None)`: the packet was dropped (the sender cannot tell; no ack for setpoints).
    fn get(&mut self, id: &DroneId) -> Result<Option<&mut MockDynamics>, BackendError> {
        if !self.connected.get(id).copied().unwrap_or(false) {
            return Err(if self.drones.contains_key(id) {
                BackendError::NotConnected { id: id.clone() }
            } else {
                BackendError::UnknownDrone { id: id.clone() }
            });
        }
        let dropped = self.drop_rate > 0.0 && self.rng.gen_bool(self.drop_rate);
        let d = self
            .drones
            .get_mut(id)
            .ok_or_else(|| BackendError::UnknownDrone { id: id.clone() })?;
        Ok((!dropped).then_some(d))
    }
}

impl FleetBackend for MockFleet {
    fn connect(&mut self, id: &DroneId, _now: MonoTime) -> Result<(), BackendError> {
        if !self.drones.contains_key(id) {
            return Err(BackendError::UnknownDrone { id: id.clone() });
        }
        self.connected.insert(id.clone(), true);
        Ok(())
    }
    fn send(&mut self, id: &DroneId, op: &DroneOp, now: MonoTime) -> Result<(), BackendError> {
        match *op {
            DroneOp::VelocityWorld(sp) => self.deliver(id, |d| d.set_velocity_world(sp, now)),
            DroneOp::Hover(sp) => self.deliver(id, |d| d.set_hover(sp, now)),
            DroneOp::FullState(sp) => self.deliver(id, |d| d.set_full_state(sp, now)),
            DroneOp::Arm(arm) => self.deliver(id, |d| d.arm(arm)),
            DroneOp::Takeoff {
                height_m,
                duration_s,
            } => self.deliver(id, |d| {
                d.takeoff(height_m, duration_s, now);
            }),
            DroneOp::Land {
                height_m,
                duration_s,
            } => self.deliver(id, |d| {
                d.land(height_m, duration_s, now);
            }),
            DroneOp::NotifySetpointsStop { .. } => self.deliver(id, |d| d.notify_setpoints_stop()),
            // Never dropped in the model: the real bridge repeats it every tick anyway.
            DroneOp::EmergencyStop => match self.drones.get_mut(id) {
                Some(d) => {
                    d.emergency_stop();
                    Ok(())
                }
                None => Err(BackendError::UnknownDrone { id: id.clone() }),
            },
        }
    }
    fn firmware_controller(&mut self, id: &DroneId, _now: MonoTime) -> ControllerRead {
        match self.drones.get(id) {
            Some(d) => ControllerRead::Known(d.config().controller),
            None => ControllerRead::Unknown,
        }
    }
    fn poll_telemetry(&mut self, id: &DroneId, _now: MonoTime) -> Result<Telemetry, BackendError> {
        if !self.drones.contains_key(id) {
            return Err(BackendError::UnknownDrone { id: id.clone() });
        }
        Ok(Telemetry::simulated(id, &self.connected, &self.battery_v))
    }
}
