//! A simulated Crazyflie for the mock fleet node and the bridge's closed-loop tests.
//!
//! Models what the bridge relies on, not aerodynamics: a first-order velocity response, yaw
//! integration, the on-board high-level commander (take-off/land), the priority of streamed
//! setpoints over it, and the firmware's setpoint timeouts (level off after 0.5 s, stop the
//! motors and lock after 2 s) and emergency lock.
//!
//! Firmware-like options ([`MockConfig::controller`], [`Response::SecondOrder`],
//! [`MockConfig::needs_arming`]): the controller decides which streamed setpoints are tracked
//! (see [`fleet::firmware`]): an untracked velocity-world setpoint is *dropped* as the firmware
//! drops it — x/y unregulated (the drone drifts at its current velocity) and the setpoint's z
//! (0) held, so it sinks; an untracked hover keeps its z and leaves x/y unregulated. Full state
//! is tracked by a P loop on position with velocity feed-forward, under the same velocity
//! response. A drone that needs arming ignores take-off until armed.

use crate::firmware_units::{FullStateSetpoint, HoverSetpoint, VelocityWorldSetpoint};
use fleet::geometry::wrap_angle;
use fleet::{FirmwareController, Pose, SetpointKind};
use timebase::MonoTime;

/// How the simulated drone's velocity follows its target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Response {
    /// First order with time constant [`MockConfig::tau_s`].
    FirstOrder,
    /// Second order (the attitude loop under the velocity loop): natural frequency, rad/s, and
    /// damping ratio; ζ < 1 overshoots (ζ = 0.6: ~9 %).
    SecondOrder {
        /// ωₙ, rad/s.
        natural_radps: f64,
        /// ζ.
        damping: f64,
    },
}

/// Parameters of the simulated drone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MockConfig {
    /// Velocity response time constant, s.
    pub tau_s: f64,
    /// Streamed-setpoint age after which the drone levels off and holds, s (firmware ≈ 0.5).
    pub level_timeout_s: f64,
    /// Streamed-setpoint age after which the motors stop and the drone locks, s (firmware ≈ 2).
    pub stop_timeout_s: f64,
    /// Gain of the hover packet's height hold, 1/s.
    pub hover_kp_per_s: f64,
    /// Velocity response.
    pub response: Response,
    /// Firmware controller (`stabilizer.controller`): which setpoints are tracked.
    pub controller: FirmwareController,
    /// Gain of the full-state position loop, 1/s (the firmware PID's xy kp is 2).
    pub position_kp_per_s: f64,
    /// Gain of the full-state yaw loop, 1/s.
    pub yaw_kp_per_s: f64,
    /// Take-off is ignored until the drone is armed (brushless Crazyflies, Bolt).
    pub needs_arming: bool,
}

impl Default for MockConfig {
    fn default() -> Self {
        Self {
            tau_s: 0.2,
            level_timeout_s: 0.5,
            stop_timeout_s: 2.0,
            hover_kp_per_s: 2.0,
            response: Response::FirstOrder,
            controller: FirmwareController::Pid,
            position_kp_per_s: 2.0,
            yaw_kp_per_s: 3.0,
            needs_arming: false,
        }
    }
}

/// What is in control of the simulated drone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MockMode {
    /// On the ground, motors off, ready.
    Idle,
    /// High-level commander flying a vertical segment (take-off or land).
    HighLevel {
        /// Start height, m.
        from_z: f64,
        /// Goal height, m.
        to_z: f64,
        /// Start time.
        start: MonoTime,
        /// Duration, s.
        duration: f64,
        /// Land: motors stop when done.
        landing: bool,
    },
    /// High-level commander holding the current position.
    HighLevelHold,
    /// Streamed velocity-world setpoint.
    StreamVelocity {
        /// Last setpoint.
        sp: VelocityWorldSetpoint,
        /// Time it arrived.
        at: MonoTime,
    },
    /// Streamed hover setpoint.
    StreamHover {
        /// Last setpoint.
        sp: HoverSetpoint,
        /// Time it arrived.
        at: MonoTime,
    },
    /// Streamed full-state setpoint.
    StreamFullState {
        /// Last setpoint.
        sp: FullStateSetpoint,
        /// Time it arrived.
        at: MonoTime,
    },
    /// Motors stopped and locked until reboot (setpoint timeout or emergency stop).
    Locked,
}

/// One simulated Crazyflie.
#[derive(Debug, Clone)]
pub struct MockDynamics {
    cfg: MockConfig,
    pose: Pose,
    vel: [f64; 3],
    /// Rate of change of `vel` (second-order response), m/s².
    acc: [f64; 3],
    yaw_rate: f64,
    mode: MockMode,
    /// True once the setpoint timeout levelled the drone off.
    leveled: bool,
    armed: bool,
}

impl MockDynamics {
    /// A drone resting at `pose`.
    pub fn new(cfg: MockConfig, pose: Pose) -> Self {
        Self {
            cfg,
            pose,
            vel: [0.0; 3],
            acc: [0.0; 3],
            yaw_rate: 0.0,
            mode: MockMode::Idle,
            leveled: false,
            armed: false,
        }
    }
    /// Its parameters.
    pub fn config(&self) -> &MockConfig {
        &self.cfg
    }
    /// True pose (lab ENU, m, rad).
    pub fn pose(&self) -> Pose {
        self.pose
    }
    /// Velocity, m/s (lab ENU).
    pub fn velocity(&self) -> [f64; 3] {
        self.vel
    }
    /// Current mode.
    pub fn mode(&self) -> MockMode {
        self.mode
    }
    /// True after a setpoint timeout levelled the drone off (streaming is stale).
    pub fn is_leveled(&self) -> bool {
        self.leveled
    }
    /// True when motors are locked until reboot.
    pub fn is_locked(&self) -> bool {
        self.mode == MockMode::Locked
    }
    /// True when the motors turn.
    pub fn motors_on(&self) -> bool {
        !matches!(self.mode, MockMode::Idle | MockMode::Locked)
    }

    /// True once armed.
    pub fn is_armed(&self) -> bool {
        self.armed
    }
    /// Arm (`true`) or disarm; disarming a flying drone stops its motors.
    pub fn arm(&mut self, arm: bool) {
        self.armed = arm;
        if !arm && self.motors_on() {
            self.mode = MockMode::Idle;
            self.vel = [0.0; 3];
            self.pose.z = 0.0;
        }
    }

    /// Not locked, and armed if it must be (an unarmed brushless drone's motors never spin).
    fn accepts_stream(&self) -> bool {
        !self.is_locked() && (self.armed || !self.cfg.needs_arming)
    }

    fn streaming(&self) -> bool {
        matches!(
            self.mode,
            MockMode::StreamVelocity { .. }
                | MockMode::StreamHover { .. }
                | MockMode::StreamFullState { .. }
        )
    }

    /// Streamed velocity-world setpoint arriving at `now` (pre-empts the high-level commander).
    pub fn set_velocity_world(&mut self, sp: VelocityWorldSetpoint, now: MonoTime) {
        if self.accepts_stream() {
            self.mode = MockMode::StreamVelocity { sp, at: now };
            self.leveled = false;
        }
    }
    /// Streamed hover setpoint arriving at `now`.
    pub fn set_hover(&mut self, sp: HoverSetpoint, now: MonoTime) {
        if self.accepts_stream() {
            self.mode = MockMode::StreamHover { sp, at: now };
            self.leveled = false;
        }
    }
    /// Streamed full-state setpoint arriving at `now`.
    pub fn set_full_state(&mut self, sp: FullStateSetpoint, now: MonoTime) {
        if self.accepts_stream() {
            self.mode = MockMode::StreamFullState { sp, at: now };
            self.leveled = false;
        }
    }
    /// High-level take-off. Ignored while streamed setpoints have priority (as on the firmware),
    /// when locked, or unarmed when the drone needs arming. Returns whether it was accepted.
    pub fn takeoff(&mut self, height_m: f64, duration_s: f64, now: MonoTime) -> bool {
        if self.cfg.needs_arming && !self.armed {
            return false;
        }
        self.start_segment(height_m, duration_s, now, false)
    }
    /// High-level land; same priority rule as [`Self::takeoff`].
    pub fn land(&mut self, height_m: f64, duration_s: f64, now: MonoTime) -> bool {
        self.start_segment(height_m, duration_s, now, true)
    }
    fn start_segment(&mut self, to_z: f64, duration: f64, now: MonoTime, landing: bool) -> bool {
        if self.is_locked() || self.streaming() {
            return false;
        }
        if landing && self.mode == MockMode::Idle {
            return true;
        }
        self.mode = MockMode::HighLevel {
            from_z: self.pose.z,
            to_z,
            start: now,
            duration: duration.max(1e-3),
            landing,
        };
        true
    }
    /// Hand control back to the high-level commander (holds position).
    pub fn notify_setpoints_stop(&mut self) {
        if self.streaming() {
            self.mode = MockMode::HighLevelHold;
            self.leveled = false;
        }
    }
    /// Emergency stop: motors off, locked.
    pub fn emergency_stop(&mut self) {
        self.lock();
    }
    fn lock(&mut self) {
        self.mode = MockMode::Locked;
        self.vel = [0.0; 3];
        self.yaw_rate = 0.0;
        // Motors off: the model drops it to the floor at once (no fall dynamics).
        self.pose.z = 0.0;
    }

    /// Advance by `dt` s to time `now`.
    pub fn step(&mut self, dt: f64, now: MonoTime) {
        if dt <= 0.0 || !dt.is_finite() {
            return;
        }
        let mut target = [0.0; 3];
        let mut yaw_rate = 0.0;
        match self.mode {
            MockMode::Idle | MockMode::Locked => {
                self.vel = [0.0; 3];
                self.acc = [0.0; 3];
                self.yaw_rate = 0.0;
                return;
            }
            MockMode::HighLevel {
                from_z,
                to_z,
                start,
                duration,
                landing,
            } => {
                let s = ((now - start) / duration).clamp(0.0, 1.0);
                let smooth = s * s * (3.0 - 2.0 * s);
                let z = from_z + (to_z - from_z) * smooth;
                self.vel = [0.0, 0.0, (z - self.pose.z) / dt];
                self.acc = [0.0; 3];
                self.pose.z = z;
                self.yaw_rate = 0.0;
                if s >= 1.0 {
                    self.vel = [0.0; 3];
                    self.mode = if landing && to_z <= 0.05 {
                        self.pose.z = 0.0;
                        MockMode::Idle
                    } else {
                        MockMode::HighLevelHold
                    };
                }
                return;
            }
            MockMode::HighLevelHold => {}
            MockMode::StreamVelocity { at, .. }
            | MockMode::StreamHover { at, .. }
            | MockMode::StreamFullState { at, .. }
                if now - at > self.cfg.stop_timeout_s =>
            {
                self.lock();
                return;
            }
            MockMode::StreamVelocity { at, .. }
            | MockMode::StreamHover { at, .. }
            | MockMode::StreamFullState { at, .. }
                if now - at > self.cfg.level_timeout_s =>
            {
                // Levelled off: velocity 0, yaw rate 0, height kept.
                self.leveled = true;
            }
            MockMode::StreamVelocity { sp, .. } => {
                if self.cfg.controller.tracks(SetpointKind::VelocityWorld) {
                    target = [sp.vx_mps, sp.vy_mps, sp.vz_mps];
                    yaw_rate = sp.yaw_rate_radps;
                } else {
                    // Dropped: x/y unregulated, the setpoint's z (0) held.
                    target = [self.vel[0], self.vel[1], self.z_hold(0.0)];
                }
            }
            MockMode::StreamHover { sp, .. } => {
                let vz = (self.cfg.hover_kp_per_s * (sp.z_m - self.pose.z)).clamp(-0.5, 0.5);
                if self.cfg.controller.tracks(SetpointKind::Hover) {
                    let (s, c) = self.pose.yaw.sin_cos();
                    target = [
                        c * sp.vx_body_mps - s * sp.vy_body_mps,
                        s * sp.vx_body_mps + c * sp.vy_body_mps,
                        vz,
                    ];
                    yaw_rate = sp.yaw_rate_radps;
                } else {
                    target = [self.vel[0], self.vel[1], vz];
                }
            }
            MockMode::StreamFullState { sp, .. } => {
                let k = self.cfg.position_kp_per_s;
                let p = [self.pose.x, self.pose.y, self.pose.z];
                for i in 0..3 {
                    target[i] = sp.vel_mps[i] + k * (sp.pos_m[i] - p[i]);
                }
                yaw_rate = sp.yaw_rate_radps
                    + self.cfg.yaw_kp_per_s * wrap_angle(sp.yaw_rad - self.pose.yaw);
            }
        }
        self.respond(target, dt);
        self.yaw_rate = yaw_rate;
        self.pose.x += self.vel[0] * dt;
        self.pose.y += self.vel[1] * dt;
        self.pose.z = (self.pose.z + self.vel[2] * dt).max(0.0);
        self.pose.yaw = wrap_angle(self.pose.yaw + self.yaw_rate * dt);
    }

    /// Vertical velocity holding `z_m` with the position loop, m/s.
    fn z_hold(&self, z_m: f64) -> f64 {
        (self.cfg.position_kp_per_s * (z_m - self.pose.z)).clamp(-0.5, 0.5)
    }

    /// The velocity response toward `target` over `dt` s.
    fn respond(&mut self, target: [f64; 3], dt: f64) {
        match self.cfg.response {
            Response::FirstOrder => {
                let a = 1.0 - (-dt / self.cfg.tau_s.max(1e-6)).exp();
                for (v, t) in self.vel.iter_mut().zip(target) {
                    *v += (t - *v) * a;
                }
            }
            Response::SecondOrder {
                natural_radps: wn,
                damping: zeta,
            } => {
                // semi-implicit Euler, sub-stepped so a late catch-up stays stable
                let n = (dt / 0.002).ceil().max(1.0);
                let h = dt / n;
                for _ in 0..n as usize {
                    for ((v, a), t) in self.vel.iter_mut().zip(&mut self.acc).zip(target) {
                        *a += (wn * wn * (t - *v) - 2.0 * zeta * wn * *a) * h;
                        *v += *a * h;
                    }
                }
            }
        }
    }
}
#[cfg(test)]
mod tests {
    use super::*;
    use timebase::MonoTime as M;

    fn run(d: &mut MockDynamics, from: f64, to: f64, dt: f64) {
        let mut t = from;
        while t < to - 1e-12 {
            t += dt;
            d.step(dt, M(t));
        }
    }

    fn flying() -> MockDynamics {
        let mut d = MockDynamics::new(MockConfig::default(), Pose::default());
        assert!(d.takeoff(1.0, 1.0, M(0.0)));
        run(&mut d, 0.0, 1.0, 0.01);
        assert!(
            (d.pose().z - 1.0).abs() < 1e-9,
            "took off to 1 m: {:?}",
            d.pose()
        );
        d
    }

    fn firmware_like(controller: FirmwareController) -> MockDynamics {
        let cfg = MockConfig {
            controller,
            response: Response::SecondOrder {
                natural_radps: 8.0,
                damping: 0.6,
            },
            ..MockConfig::default()
        };
        let mut d = MockDynamics::new(cfg, Pose::default());
        assert!(d.takeoff(1.0, 1.0, M(0.0)));
        run(&mut d, 0.0, 1.0, 0.01);
        d
    }

    fn stream(
        d: &mut MockDynamics,
        from: f64,
        to: f64,
        mut send: impl FnMut(&mut MockDynamics, M),
    ) {
        let mut t = from;
        while t < to - 1e-9 {
            send(d, M(t));
            t += 0.01;
            d.step(0.01, M(t));
        }
    }

    #[test]
    fn mellinger_drops_a_velocity_setpoint_it_sinks_and_drifts() {
        let mut d = firmware_like(FirmwareController::Mellinger);
        let sp = VelocityWorldSetpoint {
            vx_mps: 0.5,
            ..Default::default()
        };
        stream(&mut d, 1.0, 3.0, |d, t| d.set_velocity_world(sp, t));
        assert!(
            d.pose().z < 0.1,
            "held the setpoint's z = 0: {:?}",
            d.pose()
        );
        assert!(
            d.pose().x.abs() < 1e-9,
            "never sped up along x: {:?}",
            d.pose()
        );
        let mut pid = firmware_like(FirmwareController::Pid);
        let mut peak: f64 = 0.0;
        stream(&mut pid, 1.0, 3.0, |d, t| {
            d.set_velocity_world(sp, t);
            peak = peak.max(d.velocity()[0]);
        });
        assert!(
            pid.pose().x > 0.7 && (pid.pose().z - 1.0).abs() < 1e-6,
            "{:?}",
            pid.pose()
        );
        assert!(
            peak > 0.52 && peak < 0.6,
            "PID: second-order overshoot, peak {peak} m/s"
        );
        assert!((pid.velocity()[0] - 0.5).abs() < 0.01, "settles at 0.5 m/s");
    }

    #[test]
    fn every_controller_tracks_full_state_under_the_second_order_response() {
        for c in [
            FirmwareController::Pid,
            FirmwareController::Mellinger,
            FirmwareController::Lee,
        ] {
            let mut d = firmware_like(c);
            let sp = FullStateSetpoint::hold([0.5, 0.0, 1.0], 0.3);
            stream(&mut d, 1.0, 6.0, |d, t| d.set_full_state(sp, t));
            let p = d.pose();
            assert!(
                (p.x - 0.5).abs() < 0.01 && (p.z - 1.0).abs() < 0.01,
                "{c}: {p:?}"
            );
            assert!((p.yaw - 0.3).abs() < 0.01, "{c}: yaw {p:?}");
        }
    }

    #[test]
    fn a_drone_that_needs_arming_ignores_takeoff_until_armed() {
        let cfg = MockConfig {
            needs_arming: true,
            ..MockConfig::default()
        };
        let mut d = MockDynamics::new(cfg, Pose::default());
        assert!(!d.takeoff(1.0, 1.0, M(0.0)), "unarmed");
        d.arm(true);
        assert!(d.is_armed() && d.takeoff(1.0, 1.0, M(0.0)));
        run(&mut d, 0.0, 1.0, 0.01);
        assert!((d.pose().z - 1.0).abs() < 1e-9);
    }

    #[test]
    fn velocity_follows_first_order_with_time_constant() {
        let mut d = flying();
        let sp = VelocityWorldSetpoint {
            vx_mps: 1.0,
            ..Default::default()
        };
        let mut t = M(1.0);
        for _ in 0..20 {
            d.set_velocity_world(sp, t);
            t += 0.01;
            d.step(0.01, t);
        }
        // after one τ = 0.2 s: 1 − e^-1 ≈ 0.632
        assert!((d.velocity()[0] - 0.632).abs() < 0.01, "{:?}", d.velocity());
    }

    #[test]
    fn yaw_integrates_ccw_rate() {
        let mut d = flying();
        let sp = VelocityWorldSetpoint {
            yaw_rate_radps: 0.5,
            ..Default::default()
        };
        let mut t = M(1.0);
        for _ in 0..100 {
            d.set_velocity_world(sp, t);
            t += 0.01;
            d.step(0.01, t);
        }
        assert!((d.pose().yaw - 0.5).abs() < 1e-6, "{:?}", d.pose());
    }

    #[test]
    fn levels_off_after_500ms_without_setpoint_and_locks_after_2s() {
        let mut d = flying();
        d.set_velocity_world(
            VelocityWorldSetpoint {
                vx_mps: 0.5,
                ..Default::default()
            },
            M(1.0),
        );
        run(&mut d, 1.0, 1.45, 0.01);
        assert!(!d.is_leveled() && d.velocity()[0] > 0.3);
        run(&mut d, 1.45, 1.52, 0.01);
        assert!(d.is_leveled(), "levelled after 0.5 s");
        run(&mut d, 1.52, 2.5, 0.01);
        assert!(
            d.velocity()[0].abs() < 0.01,
            "velocity decays to 0: {:?}",
            d.velocity()
        );
        assert!((d.pose().z - 1.0).abs() < 1e-6, "height kept");
        assert!(d.motors_on());
        run(&mut d, 2.5, 3.05, 0.01);
        assert!(d.is_locked(), "locked after 2 s: {:?}", d.mode());
        // locked: a new setpoint no longer revives it
        d.set_velocity_world(VelocityWorldSetpoint::default(), M(3.1));
        assert!(d.is_locked());
        assert!(!d.takeoff(1.0, 1.0, M(3.1)));
    }

    #[test]
    fn streaming_preempts_high_level_until_notify_stop() {
        let mut d = flying();
        d.set_hover(HoverSetpoint::hold(1.0), M(1.0));
        assert!(
            !d.land(0.0, 1.0, M(1.05)),
            "land is ignored while streaming has priority"
        );
        d.notify_setpoints_stop();
        assert!(d.land(0.0, 1.0, M(1.1)));
        run(&mut d, 1.1, 2.2, 0.01);
        assert_eq!(d.mode(), MockMode::Idle);
        assert_eq!(d.pose().z, 0.0);
    }

    #[test]
    fn emergency_stop_locks() {
        let mut d = flying();
        d.emergency_stop();
        assert!(d.is_locked() && !d.motors_on());
    }
}
