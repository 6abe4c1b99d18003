//! Logic of the `mock_fleet` node: a crazyswarm2 server for simulated Crazyflies. Pure and
//! clock-injected (`now` on the node's monotonic clock, [`MonoTime`]); `crate::ros` feeds it messages and
//! publishes what [`MockFleetNode::tick`] returns.

use crazyswarm2::sim::{MockConfig, MockDynamics};
use crazyswarm2::wire;
use crazyswarm2::{Crazyswarm2Server, DroneId};
use fleet::fleet_file::MockBatteryConfig;
use fleet::fleet_file::{MockFirmwareConfig, ServerStart};
use fleet::FirmwareController;
use fleet::Pose;
use msg::crazyflie_interfaces::msg::{FullState, Hover, VelocityWorld};
use msg::crazyflie_interfaces::srv::{
    ArmRequest, LandRequest, NotifySetpointsStopRequest, TakeoffRequest,
};
use node_kit::pacing::RateCap;
use node_kit::MonoTime;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::{BTreeMap, VecDeque};

/// Measurement imperfections of the simulated motion capture, and the simulated batteries.
#[derive(Debug, Clone, PartialEq)]
pub struct MockNodeConfig {
    /// Simulated drone parameters (τ, setpoint timeouts).
    pub dynamics: MockConfig,
    /// Uniform pose noise amplitude on x, y, z, m.
    pub noise_m: f64,
    /// Pose latency (publication after measurement), s.
    pub latency_s: f64,
    /// Probability that a pose sample is dropped, [0, 1).
    pub drop_rate: f64,
    /// RNG seed (noise and drops are reproducible).
    pub seed: u64,
    /// Which crazyswarm2 server's `VelocityWorld.yaw_rate` convention to execute.
    pub server: Crazyswarm2Server,
    /// Simulated batteries (`mock.battery`); `None` = publish no `/<id>/status`.
    pub battery: Option<MockBatteryConfig>,
    /// Firmware-like drones and server (`mock.firmware`); `None`: the simple mock.
    pub firmware: Option<MockFirmwareConfig>,
}

/// A drone's firmware as the lab file sets it (`mock.firmware` only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DroneFirmware {
    /// `stabilizer.controller` (auto-select when the lab file sets none).
    pub controller: FirmwareController,
    /// Take-off ignored until armed.
    pub needs_arming: bool,
}

/// Period of the mock's `/<id>/status` (crazyswarm2's `crazyflie_interfaces/Status`), s.
pub const STATUS_PERIOD_S: f64 = 0.5;

/// One `/<id>/status` to publish.
#[derive(Debug, Clone, PartialEq)]
pub struct BatterySample {
    /// Drone.
    pub id: DroneId,
    /// Battery voltage, V.
    pub volts: f64,
    /// Motors on (supervisor "is flying").
    pub flying: bool,
}

impl MockNodeConfig {
    /// From the fleet file's `mock` section (setpoint timeouts at firmware values 0.5 s / 2 s).
    pub fn from_fleet(m: &fleet::fleet_file::MockConfig) -> Self {
        let response = match &m.firmware {
            Some(f) => crazyswarm2::sim::Response::SecondOrder {
                natural_radps: 2.0 * std::f64::consts::PI * f.natural_hz,
                damping: f.damping,
            },
            None => crazyswarm2::sim::Response::FirstOrder,
        };
        Self {
            dynamics: MockConfig {
                tau_s: m.tau_s,
                response,
                ..MockConfig::default()
            },
            firmware: m.firmware.clone(),
            noise_m: m.noise_m,
            latency_s: m.latency_s,
            drop_rate: m.drop_rate,
            seed: m.seed,
            server: Crazyswarm2Server::Cflib,
            battery: m.battery.clone(),
        }
    }
}

/// One pose to publish.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseSample {
    /// Drone.
    pub id: DroneId,
    /// Measured pose (lab ENU, m, rad), noise included.
    pub pose: Pose,
    /// Measurement time on the node clock (earlier than now by the latency).
    pub measured_at: MonoTime,
}

/// The mock fleet.
#[derive(Debug)]
pub struct MockFleetNode {
    cfg: MockNodeConfig,
    drones: BTreeMap<DroneId, MockDynamics>,
    rng: ChaCha8Rng,
    pipeline: VecDeque<PoseSample>,
    last_step: Option<MonoTime>,
    /// At most one warning per second per drone and kind.
    warn: RateCap<MonoTime>,
    next_status: MonoTime,
}

impl MockFleetNode {
    /// Drones resting on the ground at their `initial_position` (lab m), yaw 0.
    pub fn new(cfg: MockNodeConfig, drones: impl IntoIterator<Item = (DroneId, [f64; 3])>) -> Self {
        let drones = drones
            .into_iter()
            .map(|(id, p)| {
                let pose = Pose {
                    x: p[0],
                    y: p[1],
                    z: p[2].max(0.0),
                    yaw: 0.0,
                };
                (id, MockDynamics::new(cfg.dynamics, pose))
            })
            .collect();
        let rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        Self {
            cfg,
            drones,
            rng,
            pipeline: VecDeque::new(),
            last_step: None,
            warn: RateCap::new(1.0, 1),
            next_status: MonoTime(0.0),
        }
    }
    /// Drone names in order.
    pub fn ids(&self) -> impl Iterator<Item = &DroneId> {
        self.drones.keys()
    }
    /// One drone's simulator.
    pub fn drone(&self, id: &DroneId) -> Option<&MockDynamics> {
        self.drones.get(id)
    }
    /// Give a drone its firmware (controller, arming), as the lab file sets it.
    pub fn set_firmware(&mut self, id: &DroneId, fw: DroneFirmware) {
        if let Some(d) = self.drones.get_mut(id) {
            let cfg = MockConfig {
                controller: fw.controller,
                needs_arming: fw.needs_arming,
                ..*d.config()
            };
            *d = MockDynamics::new(cfg, d.pose());
        }
    }
    /// Whether `id`'s crazyswarm2 services and setpoint subscriptions exist at node time
    /// `now` s: at once with the simple mock; with `mock.firmware`, after its link came up
    /// (`connect_s` per drone, in name order), and with the Python server's
    /// `all_or_nothing` start only once every drone connected, never if one fails.
    pub fn is_served(&self, id: &DroneId, now: MonoTime) -> bool {
        let Some(fw) = &self.cfg.firmware else {
            return true;
        };
        let fails = |d: &DroneId| fw.connect_fail.iter().any(|f| f == d.as_str());
        match fw.server_start {
            ServerStart::PerDrone => {
                let k = self
                    .drones
                    .keys()
                    .position(|d| d == id)
                    .map_or(0, |i| i + 1);
                !fails(id) && now.secs() >= fw.connect_s * k as f64
            }
            ServerStart::AllOrNothing => {
                !self.drones.keys().any(fails)
                    && now.secs() >= fw.connect_s * self.drones.len() as f64
            }
        }
    }
    /// The value of the server parameter `name` this mock knows:
    /// `<id>.params.stabilizer.controller` with `mock.firmware`.
    pub fn parameter(&self, name: &str) -> Option<i64> {
        self.cfg.firmware.as_ref()?;
        let id = name.strip_suffix(".params.stabilizer.controller")?;
        let d = self.drones.get(&DroneId::from(id))?;
        Some(i64::from(d.config().controller.param()))
    }
    /// `/<id>/cmd_full_state` received at `now`. Non-finite messages are dropped (warned).
    pub fn on_full_state(&mut self, id: &DroneId, m: &FullState, now: MonoTime) {
        match wire::full_state_from_msg(m) {
            Some(sp) => {
                if let Some(d) = self.get(id, now) {
                    d.set_full_state(sp, now);
                }
            }
            None => {
                if self.warn.try_acquire(&format!("fs/{id}"), now) {
                    tracing::warn!(drone = %id, "non-finite FullState dropped");
                }
            }
        }
    }
    /// `/<id>/arm`.
    pub fn on_arm(&mut self, id: &DroneId, r: &ArmRequest, now: MonoTime) {
        if let Some(d) = self.get(id, now) {
            d.arm(r.arm);
        }
    }

    /// Bring every drone's simulation up to `now` before applying an input at `now`.
    fn catch_up(&mut self, now: MonoTime) {
        let dt = self.last_step.map_or(0.0, |t| now - t);
        if dt > 0.0 {
            for d in self.drones.values_mut() {
                d.step(dt, now);
            }
        }
        if self.last_step.is_none_or(|t| now > t) {
            self.last_step = Some(now);
        }
    }

    fn get(&mut self, id: &DroneId, now: MonoTime) -> Option<&mut MockDynamics> {
        self.catch_up(now);
        self.drones.get_mut(id)
    }

    /// `/<id>/cmd_velocity_world` received at `now`. NaN/inf messages are dropped (warned at most
    /// once per second per drone).
    pub fn on_velocity_world(&mut self, id: &DroneId, m: &VelocityWorld, now: MonoTime) {
        match wire::velocity_world_from_msg(m, self.cfg.server) {
            Some(sp) => {
                if let Some(d) = self.get(id, now) {
                    d.set_velocity_world(sp, now);
                }
            }
            None => {
                if self.warn.try_acquire(&format!("vw/{id}"), now) {
                    tracing::warn!(drone = %id, "non-finite VelocityWorld dropped");
                }
            }
        }
    }
    /// `/<id>/cmd_hover` received at `now`.
    pub fn on_hover(&mut self, id: &DroneId, m: &Hover, now: MonoTime) {
        match wire::hover_from_msg(m) {
            Some(sp) => {
                if let Some(d) = self.get(id, now) {
                    d.set_hover(sp, now);
                }
            }
            None => {
                if self.warn.try_acquire(&format!("hover/{id}"), now) {
                    tracing::warn!(drone = %id, "non-finite Hover dropped");
                }
            }
        }
    }
    /// `/<id>/takeoff`; returns whether the simulated high-level commander accepted it (a
    /// crazyswarm2 server answers either way).
    pub fn on_takeoff(&mut self, id: &DroneId, r: &TakeoffRequest, now: MonoTime) -> bool {
        let (h, dur) = (f64::from(r.height), wire::duration_secs(&r.duration));
        if !(h.is_finite() && h >= 0.0) {
            return false;
        }
        self.get(id, now).is_some_and(|d| d.takeoff(h, dur, now))
    }
    /// `/<id>/land`; see [`Self::on_takeoff`].
    pub fn on_land(&mut self, id: &DroneId, r: &LandRequest, now: MonoTime) -> bool {
        let (h, dur) = (f64::from(r.height), wire::duration_secs(&r.duration));
        if !(h.is_finite() && h >= 0.0) {
            return false;
        }
        self.get(id, now).is_some_and(|d| d.land(h, dur, now))
    }
    /// `/<id>/notify_setpoints_stop`: control back to the high-level commander (holds position).
    pub fn on_notify_setpoints_stop(
        &mut self,
        id: &DroneId,
        _r: &NotifySetpointsStopRequest,
        now: MonoTime,
    ) {
        if let Some(d) = self.get(id, now) {
            d.notify_setpoints_stop();
        }
    }
    /// `/<id>/emergency`: motors off, locked.
    pub fn on_emergency(&mut self, id: &DroneId, now: MonoTime) {
        if let Some(d) = self.get(id, now) {
            tracing::warn!(drone = %id, "emergency stop: motors off, locked");
            d.emergency_stop();
        }
    }

    /// Battery status of every drone when one is due (every [`STATUS_PERIOD_S`] on the node
    /// clock, whose 0 is the node's start and the origin of `mock.battery` times); empty when
    /// not due or without `mock.battery`.
    pub fn battery_status(&mut self, now: MonoTime) -> Vec<BatterySample> {
        let Some(b) = &self.cfg.battery else {
            return Vec::new();
        };
        if now < self.next_status {
            return Vec::new();
        }
        // Re-base after a stall instead of bursting.
        self.next_status = (self.next_status + STATUS_PERIOD_S).max(now);
        self.drones
            .iter()
            .map(|(id, d)| BatterySample {
                id: id.clone(),
                volts: b.voltage(id.as_str(), now.secs()),
                flying: d.motors_on(),
            })
            .collect()
    }

    /// Advance to `now` s, take one pose measurement per drone (noise, drop) and return the
    /// samples whose latency has elapsed, oldest first.
    pub fn tick(&mut self, now: MonoTime) -> Vec<PoseSample> {
        self.catch_up(now);
        let n = self.cfg.noise_m;
        for (id, d) in &self.drones {
            if self.cfg.drop_rate > 0.0 && self.rng.gen_bool(self.cfg.drop_rate.clamp(0.0, 1.0)) {
                continue;
            }
            let mut p = d.pose();
            if n > 0.0 {
                p.x += self.rng.gen_range(-n..=n);
                p.y += self.rng.gen_range(-n..=n);
                p.z += self.rng.gen_range(-n..=n);
            }
            self.pipeline.push_back(PoseSample {
                id: id.clone(),
                pose: p,
                measured_at: now,
            });
        }
        self.release(now)
    }

    /// The samples whose latency has elapsed by `now` s, oldest first, without measuring:
    /// between two measurements, so a latency shorter than the pose period is kept.
    pub fn release(&mut self, now: MonoTime) -> Vec<PoseSample> {
        let mut out = Vec::new();
        while let Some(s) = self.pipeline.front() {
            if s.measured_at + self.cfg.latency_s > now + 1e-9 {
                break;
            }
            if let Some(s) = self.pipeline.pop_front() {
                out.push(s);
            }
        }
        out
    }

    /// When the oldest sample still held becomes due, on the node clock.
    pub fn next_release(&self) -> Option<MonoTime> {
        self.pipeline
            .front()
            .map(|s| s.measured_at + self.cfg.latency_s)
    }
}

/// Samples of one motion-capture frame: `samples` (oldest first) grouped by measurement time,
/// each group one `/poses` array stamped at its `measured_at`.
pub fn mocap_frames(samples: Vec<PoseSample>) -> Vec<(MonoTime, Vec<PoseSample>)> {
    let mut out: Vec<(MonoTime, Vec<PoseSample>)> = Vec::new();
    for s in samples {
        match out.last_mut() {
            Some((t, group)) if *t == s.measured_at => group.push(s),
            _ => out.push((s.measured_at, vec![s])),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use msg::builtin_interfaces::msg::Duration as RosDuration;
    use node_kit::MonoTime as M;

    fn cfg() -> MockNodeConfig {
        MockNodeConfig {
            dynamics: MockConfig::default(),
            noise_m: 0.0,
            latency_s: 0.0,
            drop_rate: 0.0,
            seed: 1,
            server: Crazyswarm2Server::Cflib,
            battery: None,
            firmware: None,
        }
    }

    #[test]
    fn battery_status_at_2hz_with_the_failed_drone_low_from_its_time() {
        let mut c = cfg();
        c.battery = Some(MockBatteryConfig {
            fail: [("cf2".to_owned(), 3.0)].into_iter().collect(),
            ..MockBatteryConfig::default()
        });
        let mut n = node(c);
        let mut got: Vec<(f64, BatterySample)> = Vec::new();
        let mut t = 0.0;
        while t < 5.0 {
            n.tick(M(t));
            got.extend(n.battery_status(M(t)).into_iter().map(|s| (t, s)));
            t += 0.01;
        }
        let cf1: Vec<_> = got.iter().filter(|(_, s)| s.id.as_str() == "cf1").collect();
        assert!(
            (9..=11).contains(&cf1.len()),
            "2 Hz over 5 s: {}",
            cf1.len()
        );
        assert!(cf1
            .iter()
            .all(|(_, s)| (s.volts - 4.1).abs() < 1e-12 && !s.flying));
        for (t, s) in got.iter().filter(|(_, s)| s.id.as_str() == "cf2") {
            let want = if *t >= 3.0 { 3.0 } else { 4.1 };
            assert_eq!(s.volts, want, "cf2 at {t}");
        }
        assert!(
            node(cfg()).battery_status(M(1.0)).is_empty(),
            "no battery section: no status"
        );
    }

    fn node(c: MockNodeConfig) -> MockFleetNode {
        MockFleetNode::new(
            c,
            [("cf1", [0.0, -1.0, 0.0]), ("cf2", [0.0, 1.0, 0.0])]
                .map(|(n, p)| (DroneId::from(n), p)),
        )
    }

    fn run(n: &mut MockFleetNode, from: f64, to: f64) -> Vec<PoseSample> {
        let mut t = from;
        let mut last = Vec::new();
        while t < to - 1e-9 {
            t += 0.01;
            last = n.tick(M(t));
        }
        last
    }

    fn pose_of(s: &[PoseSample], id: &str) -> Pose {
        s.iter()
            .find(|p| p.id.as_str() == id)
            .map(|p| p.pose)
            .unwrap_or_default()
    }

    #[test]
    fn drones_start_on_the_ground_at_initial_position_and_take_off_to_height() {
        let mut n = node(cfg());
        let s = n.tick(M(0.0));
        assert_eq!(
            pose_of(&s, "cf1"),
            Pose {
                x: 0.0,
                y: -1.0,
                z: 0.0,
                yaw: 0.0
            }
        );
        let req = TakeoffRequest {
            group_mask: 0,
            height: 0.5,
            duration: RosDuration::from_secs_f64(2.0),
        };
        assert!(n.on_takeoff(&DroneId::from("cf1"), &req, M(0.0)));
        let s = run(&mut n, 0.0, 2.1);
        assert!((pose_of(&s, "cf1").z - 0.5).abs() < 1e-6, "{s:?}");
        assert_eq!(pose_of(&s, "cf2").z, 0.0, "only cf1 took off");
    }

    #[test]
    fn velocity_world_moves_the_drone_and_yaw_rate_is_cflib_degrees() {
        let mut n = node(cfg());
        let id = DroneId::from("cf1");
        let req = TakeoffRequest {
            group_mask: 0,
            height: 0.5,
            duration: RosDuration::from_secs_f64(1.0),
        };
        n.on_takeoff(&id, &req, M(0.0));
        run(&mut n, 0.0, 1.0);
        let mut m = VelocityWorld::default();
        m.vel.x = 0.4;
        m.yaw_rate = 0.5_f32.to_degrees(); // wire: deg/s, CCW+ (cflib server)
        let mut t = 1.0;
        let mut s = Vec::new();
        for _ in 0..100 {
            n.on_velocity_world(&id, &m, M(t));
            t += 0.01;
            s = n.tick(M(t));
        }
        let p = pose_of(&s, "cf1");
        assert!(p.x > 0.2, "moved along +x: {p:?}");
        assert!(
            p.yaw > 0.45 && p.yaw < 0.55,
            "turned CCW at 0.5 rad/s for 1 s: {p:?}"
        );
        // stop streaming: after 0.5 s the drone levels off and holds
        let held = run(&mut n, t, t + 1.5);
        let p2 = pose_of(&held, "cf1");
        let later = run(&mut n, t + 1.5, t + 1.9);
        let p3 = pose_of(&later, "cf1");
        assert!(n.drone(&id).is_some_and(|d| d.is_leveled()));
        assert!((p3.x - p2.x).abs() < 0.01, "holds: {p2:?} → {p3:?}");
        assert!((p3.z - 0.5).abs() < 1e-6);
    }

    #[test]
    fn latency_delays_samples_and_drops_and_noise_are_seeded() {
        let mut c = cfg();
        c.latency_s = 0.05;
        let mut n = node(c);
        assert!(n.tick(M(0.0)).is_empty());
        assert!(n.tick(M(0.04)).is_empty());
        let s = n.tick(M(0.05));
        assert_eq!(s.len(), 2);
        assert!(s.iter().all(|p| p.measured_at == M(0.0)));

        let mut c = cfg();
        c.noise_m = 0.01;
        c.drop_rate = 0.3;
        let draw = |c: MockNodeConfig| {
            let mut n = node(c);
            (0..200)
                .flat_map(|i| n.tick(M(i as f64 * 0.01)))
                .collect::<Vec<_>>()
        };
        let (a, b) = (draw(c.clone()), draw(c));
        assert_eq!(a, b, "same seed, same samples");
        let kept = a.len() as f64 / 400.0;
        assert!((kept - 0.7).abs() < 0.08, "≈70 % kept: {kept}");
        assert!(a
            .iter()
            .all(|p| (p.pose.y.abs() - 1.0).abs() <= 0.01 + 1e-12));
        assert!(a.iter().any(|p| p.pose.x != 0.0), "noise present");
    }

    #[test]
    fn emergency_locks_and_nan_setpoints_are_ignored() {
        let mut n = node(cfg());
        let id = DroneId::from("cf1");
        let mut m = VelocityWorld::default();
        m.vel.x = f64::NAN;
        n.on_velocity_world(&id, &m, M(0.0));
        assert_eq!(
            n.drone(&id).map(|d| d.mode()),
            Some(crazyswarm2::sim::MockMode::Idle)
        );
        n.on_emergency(&id, M(0.1));
        assert!(n.drone(&id).is_some_and(|d| d.is_locked()));
    }

    #[test]
    fn a_latency_shorter_than_the_pose_period_is_released_between_measurements() {
        let mut c = cfg();
        c.latency_s = 0.005;
        let mut n = node(c);
        assert!(n.tick(M(0.0)).is_empty(), "held for the latency");
        assert_eq!(n.next_release(), Some(M(0.005)));
        assert!(n.release(M(0.004)).is_empty());
        let out = n.release(M(0.005));
        assert_eq!(out.len(), 2, "both drones' samples of one measurement");
        assert!(out.iter().all(|s| s.measured_at == M(0.0)));
        assert_eq!(n.next_release(), None);
        // a mocap frame per measurement time, every drone in it
        let mut got = n.tick(M(1.0 / 120.0));
        got.extend(n.tick(M(2.0 / 120.0)));
        got.extend(n.release(M(1.0)));
        let frames = mocap_frames(got);
        assert_eq!(frames.len(), 2);
        assert!(frames.iter().all(|(_, g)| g.len() == 2));
        assert!(frames[0].0 < frames[1].0);
    }
}
