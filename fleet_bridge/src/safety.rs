//! Lab safety rules, as pure functions and small state machines the bridge applies every tick.

use crate::command::UnicycleCommand;
use crate::sequencer::FlightPhase;
use crazyswarm2::DroneId;
use crazyswarm2::VelocityWorldSetpoint;
use fleet::Pose;
use node_kit::MonoTime;
use serde::{Deserialize, Serialize};

/// Command watchdog thresholds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WatchdogConfig {
    /// No fresh command for this long → hover in place, s.
    pub hover_after_s: f64,
    /// Still none after this long → land, s.
    pub land_after_s: f64,
}

impl Default for WatchdogConfig {
    fn default() -> Self {
        Self {
            hover_after_s: 0.25,
            land_after_s: 2.0,
        }
    }
}

/// What the watchdog says about a command of a given age.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WatchdogVerdict {
    /// Fresh: fly it.
    Fresh,
    /// Stale: hover in place.
    Hover,
    /// Dead: land.
    Land,
}

impl WatchdogConfig {
    /// Verdict for a command `age_s` seconds old (`age_s` < 0, a stamp from the future, counts as fresh).
    pub fn verdict(&self, age_s: f64) -> WatchdogVerdict {
        if !age_s.is_finite() || age_s >= self.land_after_s {
            WatchdogVerdict::Land
        } else if age_s >= self.hover_after_s {
            WatchdogVerdict::Hover
        } else {
            WatchdogVerdict::Fresh
        }
    }
}

/// The drone's own limits, which the bridge enforces on every command whoever sent it: the
/// controller's bounds are a promise of one publisher, these are the last line before the
/// hardware. Model-plane limits come from the fleet file's `params`; the lab cap is absolute.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandLimits {
    /// Forward speed bound, model m/s: commands are clamped to [0, v_max] (`params.v_max`).
    pub v_max_mps: f64,
    /// Turn-rate bound, rad/s: |ω| ≤ ω_max (`params.omega_max`).
    pub omega_max_radps: f64,
    /// Speed-change bound, model m/s² (`params.accel_max`); `None` = unbounded. Measured
    /// against the last speed sent, over the time since it was sent plus
    /// [`ACCEL_SLACK_S`] (controller and bridge ticks do not line up).
    #[serde(default)]
    pub accel_max_mps2: Option<f64>,
    /// 3-D lab speed no velocity setpoint exceeds, m/s (after every other rule).
    pub lab_speed_max_mps: f64,
}

/// Timing allowance of the speed-change bound, s: two controller periods at 100 Hz plus jitter.
pub const ACCEL_SLACK_S: f64 = 0.03;

impl Default for CommandLimits {
    fn default() -> Self {
        Self {
            v_max_mps: 2.0,
            omega_max_radps: 1.0,
            accel_max_mps2: None,
            // the fleet file's `lab.max_speed_mps`: one default, in the file's schema
            lab_speed_max_mps: fleet::fleet_file::LabConfig::default().max_speed_mps,
        }
    }
}

impl CommandLimits {
    /// `cmd` within the model-plane limits, given the last speed sent (`(v, at)`, `None`
    /// before the first). Returns the command and whether any limit changed it.
    pub fn limit(
        &self,
        cmd: &UnicycleCommand,
        last_sent: Option<(f64, MonoTime)>,
        now: MonoTime,
    ) -> (UnicycleCommand, bool) {
        let mut v = cmd.v_mps.clamp(0.0, self.v_max_mps);
        if let (Some(a), Some((v0, at))) = (self.accel_max_mps2, last_sent) {
            let dv = a * ((now - at).max(0.0) + ACCEL_SLACK_S);
            v = v.clamp(v0 - dv, v0 + dv);
        }
        let w = self.omega_max_radps;
        let omega = cmd.omega_radps.clamp(-w, w);
        let out = UnicycleCommand {
            v_mps: v,
            omega_radps: omega,
        };
        (out, out != *cmd)
    }

    /// `sp` with its 3-D speed scaled down to `lab_speed_max_mps` and its yaw rate clamped to
    /// ±ω_max; returns it and whether it changed.
    pub fn cap_lab(&self, sp: &VelocityWorldSetpoint) -> (VelocityWorldSetpoint, bool) {
        let speed = (sp.vx_mps.powi(2) + sp.vy_mps.powi(2) + sp.vz_mps.powi(2)).sqrt();
        let k = if speed > self.lab_speed_max_mps {
            self.lab_speed_max_mps / speed
        } else {
            1.0
        };
        let w = self.omega_max_radps;
        let out = VelocityWorldSetpoint {
            vx_mps: sp.vx_mps * k,
            vy_mps: sp.vy_mps * k,
            vz_mps: sp.vz_mps * k,
            yaw_rate_radps: sp.yaw_rate_radps.clamp(-w, w),
        };
        (out, out != *sp)
    }
}

/// What the bridge refused or cut, per drone, over the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct FaultCounts {
    /// Commands a limit of [`CommandLimits`] changed.
    pub limited_commands: u64,
    /// Commands from a second writer on the drone's command topic (dropped).
    pub intruder_commands: u64,
    /// Implausible poses (outside the arena, impossible jumps; dropped).
    pub outlier_poses: u64,
    /// Poses from a second publisher on the drone's pose topic (dropped).
    pub impostor_poses: u64,
}

impl FaultCounts {
    /// True when anything was refused or cut.
    pub fn any(&self) -> bool {
        *self != Self::default()
    }
}

/// Axis-aligned geofence box in the lab frame (ENU, m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Geofence {
    /// Lower corner (x, y, z), m.
    pub min_m: [f64; 3],
    /// Upper corner (x, y, z), m.
    pub max_m: [f64; 3],
    /// A drone this far outside (m) or more lands instead of being clipped.
    pub margin_m: f64,
    /// How far ahead a setpoint is extrapolated to test it against the box, s (≈ one bridge cycle
    /// plus the velocity response time).
    pub lookahead_s: f64,
}

impl Default for Geofence {
    fn default() -> Self {
        Self {
            min_m: [-2.0, -2.0, 0.0],
            max_m: [2.0, 2.0, 2.0],
            margin_m: 0.3,
            lookahead_s: 0.3,
        }
    }
}

impl Geofence {
    /// Centre of the box, m (lab x, y, z).
    pub fn centre_m(&self) -> [f64; 3] {
        std::array::from_fn(|i| 0.5 * (self.min_m[i] + self.max_m[i]))
    }

    /// Distance (m) by which `p` is outside the box on its worst axis; 0 inside.
    pub fn outside_by(&self, p: &Pose) -> f64 {
        let q = [p.x, p.y, p.z];
        (0..3)
            .map(|i| (self.min_m[i] - q[i]).max(q[i] - self.max_m[i]).max(0.0))
            .fold(0.0, f64::max)
    }
    /// True when the drone is outside by more than the margin (→ land).
    pub fn breached(&self, p: &Pose) -> bool {
        !p.is_finite() || self.outside_by(p) > self.margin_m
    }
    /// Clip a setpoint so the drone, extrapolated over `lookahead_s`, stays inside: per axis, a
    /// velocity pointing out of the box is reduced to what reaches the boundary (0 at or beyond
    /// it), velocities pointing back in are kept. Returns the setpoint and whether it changed.
    pub fn clip(&self, p: &Pose, sp: &VelocityWorldSetpoint) -> (VelocityWorldSetpoint, bool) {
        let la = self.lookahead_s.max(1e-3);
        let q = [p.x, p.y, p.z];
        let mut v = [sp.vx_mps, sp.vy_mps, sp.vz_mps];
        let mut clipped = false;
        for i in 0..3 {
            let next = q[i] + v[i] * la;
            if v[i] > 0.0 && next > self.max_m[i] {
                v[i] = ((self.max_m[i] - q[i]) / la).max(0.0);
                clipped = true;
            } else if v[i] < 0.0 && next < self.min_m[i] {
                v[i] = ((self.min_m[i] - q[i]) / la).min(0.0);
                clipped = true;
            }
        }
        (
            VelocityWorldSetpoint {
                vx_mps: v[0],
                vy_mps: v[1],
                vz_mps: v[2],
                yaw_rate_radps: sp.yaw_rate_radps,
            },
            clipped,
        )
    }
}

/// Keep-out sphere around every other drone (lab frame, m, centre to centre). The paper's
/// controller has no collision avoidance (only the downwash inside √2 b makes a seat too close
/// costly), so the bridge, the last step before the hardware, keeps drones apart whatever their
/// controllers command. Two drones may close on each other (relative speed along the line
/// between them) only as fast as would take the gap to the sphere over the lookahead, and
/// inside the sphere they are pushed apart at the same rate. Drones flying in formation under
/// this bridge share the correction, half each (reciprocal, as in ORCA); toward any other drone
/// (hovering, landing, taking off) the mover takes it all. Flying abreast or in a V at one
/// speed costs nothing: their relative speed is zero. The lookahead covers the velocity loop's
/// response time and the command's latency.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeparationGuard {
    /// Radius, m; 0 turns the guard off.
    pub radius_m: f64,
    /// Time over which the gap to the sphere may be closed, s.
    pub lookahead_s: f64,
}

impl Default for SeparationGuard {
    fn default() -> Self {
        Self {
            radius_m: 0.3,
            lookahead_s: 0.5,
        }
    }
}

/// Another drone as the separation guard sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    /// Lab pose.
    pub pose: Pose,
    /// The velocity it is being sent this cycle before the guard (0 if hovering), lab m/s.
    pub velocity_mps: [f64; 3],
    /// It applies the guard too (flying formation under this bridge): the correction is shared.
    pub cooperates: bool,
}

impl SeparationGuard {
    /// `sp` corrected so that it closes on none of `others` faster than allowed (above): the
    /// nearest such velocity found by projecting in turn onto each neighbour's half-space, or
    /// hover in place if that does not settle or another drone sits exactly on this one. The
    /// yaw rate is kept. Non-finite poses are skipped. Returns the setpoint and whether it
    /// changed.
    pub fn clip<'a>(
        &self,
        p: &Pose,
        sp: &VelocityWorldSetpoint,
        others: impl IntoIterator<Item = &'a Neighbour>,
    ) -> (VelocityWorldSetpoint, bool) {
        const PASSES: usize = 8;
        let hover = VelocityWorldSetpoint {
            vx_mps: 0.0,
            vy_mps: 0.0,
            vz_mps: 0.0,
            yaw_rate_radps: sp.yaw_rate_radps,
        };
        // a NaN radius turns the guard off, like 0
        if self.radius_m.is_nan() || self.radius_m <= 0.0 || !p.is_finite() {
            return (*sp, false);
        }
        let la = self.lookahead_s.max(1e-3);
        let v0 = [sp.vx_mps, sp.vy_mps, sp.vz_mps];
        let dot = |a: &[f64; 3], b: &[f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        // (unit vector toward the neighbour, largest own speed along it)
        let mut limits = Vec::new();
        for o in others
            .into_iter()
            .filter(|o| o.pose.is_finite() && o.velocity_mps.iter().all(|c| c.is_finite()))
        {
            let q = &o.pose;
            let d = [q.x - p.x, q.y - p.y, q.z - p.z];
            let dist = dot(&d, &d).sqrt();
            if dist < 1e-6 {
                return (hover, true);
            }
            let n = d.map(|c| c / dist);
            let allowed = (dist - self.radius_m) / la;
            let closing = dot(&v0, &n) - dot(&o.velocity_mps, &n);
            let share = if o.cooperates { 0.5 } else { 1.0 };
            limits.push((n, dot(&v0, &n) + share * (allowed - closing)));
        }
        let excess = |v: &[f64; 3], (n, bound): &([f64; 3], f64)| dot(v, n) - bound;
        let mut v = v0;
        for _ in 0..PASSES {
            let mut settled = true;
            for l in &limits {
                let e = excess(&v, l);
                if e > 0.0 {
                    settled = false;
                    for (vk, nk) in v.iter_mut().zip(&l.0) {
                        *vk -= e * nk;
                    }
                }
            }
            if settled {
                break;
            }
        }
        if limits.iter().any(|l| excess(&v, l) > 1e-9) {
            return (hover, true);
        }
        let changed = v.iter().zip(v0).any(|(a, b)| (a - b).abs() > 1e-12);
        (
            VelocityWorldSetpoint {
                vx_mps: v[0],
                vy_mps: v[1],
                vz_mps: v[2],
                yaw_rate_radps: sp.yaw_rate_radps,
            },
            changed,
        )
    }
}

/// Low-battery rule (thresholds may be overridden per drone from `crazyflies.yaml`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatteryConfig {
    /// Critical voltage, V (crazyswarm2's `voltage_critical`).
    pub critical_v: f64,
    /// The voltage must stay below critical this long before the drone lands, s (sag under
    /// load is brief).
    pub debounce_s: f64,
}

impl Default for BatteryConfig {
    fn default() -> Self {
        Self {
            critical_v: 3.2,
            debounce_s: 1.0,
        }
    }
}

/// Debounced low-battery detector for one drone.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BatteryMonitor {
    below_since: Option<MonoTime>,
}

impl BatteryMonitor {
    /// Feed a reading (`None` = unknown, resets nothing). Returns true once the voltage has been
    /// below `critical_v` continuously for `debounce_s`.
    pub fn update(
        &mut self,
        volts: Option<f64>,
        critical_v: f64,
        debounce_s: f64,
        now: MonoTime,
    ) -> bool {
        match volts {
            Some(v) if v.is_finite() && v < critical_v => {
                let since = *self.below_since.get_or_insert(now);
                now - since >= debounce_s
            }
            Some(_) => {
                self.below_since = None;
                false
            }
            None => self
                .below_since
                .is_some_and(|since| now - since >= debounce_s),
        }
    }
}

/// Why the bridge took a drone out of normal flight.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SafetyReason {
    /// Commands stale ≥ hover threshold: hovering in place.
    WatchdogHover,
    /// Commands stale ≥ land threshold: landing.
    WatchdogLand,
    /// Setpoint clipped at the geofence boundary.
    GeofenceClip,
    /// Setpoint stripped of its motion toward a drone inside the separation guard's radius.
    SeparationClip,
    /// Outside the geofence by more than the margin: landing.
    GeofenceLand,
    /// Battery below critical: landing, dropped out.
    LowBattery,
    /// Link failing longer than the link timeout: dropped out.
    LinkLost,
    /// Emergency stop.
    EmergencyStop,
    /// Run aborted (Ctrl-C): landing.
    Abort,
    /// Normal end of the run: landing.
    Finished,
    /// No pose known yet: hovering.
    NoPose,
    /// The command exceeded the drone's limits and was cut to them.
    CommandLimited,
    /// Kept on the ground before take-off: its firmware controller cannot track the fleet's
    /// setpoint type (the error names controller and fix).
    PreflightRefused,
}

impl SafetyReason {
    /// A reason that holds for one tick (a clip, a hover), not one that took the drone out of
    /// the formation: a landing for the whole fleet replaces it, so the landing reads as such.
    pub fn is_transient(self) -> bool {
        matches!(
            self,
            Self::WatchdogHover
                | Self::GeofenceClip
                | Self::SeparationClip
                | Self::NoPose
                | Self::CommandLimited
        )
    }
}

/// What the bridge sent a drone on a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SentKind {
    /// Nothing.
    #[default]
    None,
    /// Velocity-world setpoint.
    VelocityWorld,
    /// Hover setpoint.
    Hover,
    /// Full-state setpoint.
    FullState,
    /// Take-off.
    Takeoff,
    /// Notify-setpoints-stop then land.
    Land,
    /// Emergency stop.
    EmergencyStop,
}

/// Health record of one drone, for publishing.
#[derive(Debug, Clone, PartialEq)]
pub struct DroneHealth {
    /// Drone.
    pub id: DroneId,
    /// Flight phase after this tick.
    pub phase: FlightPhase,
    /// Battery voltage, V, if known.
    pub battery_v: Option<f64>,
    /// Link up and the last backend call succeeded.
    pub link_ok: bool,
    /// Age of the last command (now − stamp), s; `None` if none received.
    pub last_command_age_s: Option<f64>,
    /// Latest safety reason that applies (sticky for landing/drop reasons).
    pub reason: Option<SafetyReason>,
    /// Text of the last backend error, if the last call failed.
    pub last_error: Option<String>,
    /// What was sent on this tick.
    pub sent: SentKind,
    /// Whether this drone is still part of the formation (false after a drop-out).
    pub active: bool,
    /// What was refused or cut so far.
    pub faults: FaultCounts,
    /// Poses accepted per second over the last second, Hz (`None` until a second has passed);
    /// filled in by [`crate::node::BridgeNode`], which measures it.
    pub pose_rate_hz: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use node_kit::MonoTime as M;

    #[test]
    fn limits_clamp_speed_turn_rate_and_speed_change() {
        let l = CommandLimits {
            v_max_mps: 2.0,
            omega_max_radps: 1.0,
            accel_max_mps2: Some(1.5),
            lab_speed_max_mps: 1.5,
        };
        let c = |v, w| UnicycleCommand {
            v_mps: v,
            omega_radps: w,
        };
        assert_eq!(l.limit(&c(0.4, 0.2), None, M(0.0)), (c(0.4, 0.2), false));
        assert_eq!(l.limit(&c(-1.0, 5.0), None, M(0.0)), (c(0.0, 1.0), true));
        assert_eq!(l.limit(&c(50.0, -9.0), None, M(0.0)), (c(2.0, -1.0), true));
        // 10 ms after sending 0.40 m/s: at most 1.5 × (0.01 + slack) more
        let (out, cut) = l.limit(&c(2.0, 0.0), Some((0.4, M(1.0))), M(1.01));
        assert!(cut && (out.v_mps - (0.4 + 1.5 * (0.01 + ACCEL_SLACK_S))).abs() < 1e-12);
        let (_, cut) = l.limit(&c(0.415, 0.0), Some((0.4, M(1.0))), M(1.01));
        assert!(!cut, "a controller slewing at accel_max is not cut");
        let sp = VelocityWorldSetpoint {
            vx_mps: 3.0,
            vy_mps: 4.0,
            vz_mps: 0.0,
            yaw_rate_radps: 2.0,
        };
        let (out, cut) = l.cap_lab(&sp);
        assert!(cut && (out.vx_mps.hypot(out.vy_mps) - 1.5).abs() < 1e-12);
        assert!(
            (out.vx_mps / out.vy_mps - 0.75).abs() < 1e-12,
            "direction kept"
        );
        assert_eq!(out.yaw_rate_radps, 1.0);
    }

    #[test]
    fn watchdog_thresholds_are_250ms_and_2s() {
        let w = WatchdogConfig::default();
        assert_eq!(w.verdict(0.249), WatchdogVerdict::Fresh);
        assert_eq!(w.verdict(0.25), WatchdogVerdict::Hover);
        assert_eq!(w.verdict(1.99), WatchdogVerdict::Hover);
        assert_eq!(w.verdict(2.0), WatchdogVerdict::Land);
        assert_eq!(w.verdict(f64::NAN), WatchdogVerdict::Land);
    }

    #[test]
    fn geofence_clips_outward_velocity_to_reach_boundary_only() {
        let g = Geofence {
            min_m: [-1.0, -1.0, 0.0],
            max_m: [1.0, 1.0, 2.0],
            margin_m: 0.2,
            lookahead_s: 0.5,
        };
        let p = Pose {
            x: 0.9,
            y: 0.0,
            z: 1.0,
            yaw: 0.0,
        };
        let sp = VelocityWorldSetpoint {
            vx_mps: 1.0,
            vy_mps: -0.5,
            vz_mps: 0.0,
            yaw_rate_radps: 0.1,
        };
        let (c, clipped) = g.clip(&p, &sp);
        assert!(clipped);
        assert!(
            (c.vx_mps - 0.2).abs() < 1e-9,
            "0.1 m to the wall over 0.5 s: {c:?}"
        );
        assert_eq!(c.vy_mps, -0.5, "inward/parallel motion kept");
        assert_eq!(c.yaw_rate_radps, 0.1);
        // at the wall: outward 0, inward kept
        let p = Pose { x: 1.05, ..p };
        let (c, _) = g.clip(&p, &sp);
        assert_eq!(c.vx_mps, 0.0);
        let (c, clipped) = g.clip(&p, &VelocityWorldSetpoint { vx_mps: -0.3, ..sp });
        assert!(!clipped && c.vx_mps == -0.3);
        assert!(!g.breached(&p), "0.05 m out is within the margin");
        assert!(g.breached(&Pose { x: 1.25, ..p }));
    }

    fn at(x: f64, y: f64) -> Pose {
        Pose {
            x,
            y,
            z: 0.5,
            yaw: 0.0,
        }
    }

    fn vel(vx: f64, vy: f64) -> VelocityWorldSetpoint {
        VelocityWorldSetpoint {
            vx_mps: vx,
            vy_mps: vy,
            vz_mps: 0.0,
            yaw_rate_radps: 0.1,
        }
    }

    /// A neighbour at (x, y) sent (vx, vy).
    fn nb(x: f64, y: f64, vx: f64, vy: f64, cooperates: bool) -> Neighbour {
        Neighbour {
            pose: at(x, y),
            velocity_mps: [vx, vy, 0.0],
            cooperates,
        }
    }

    /// The default guard's answer for a drone at the origin.
    fn clip0(sp: VelocityWorldSetpoint, others: &[Neighbour]) -> (VelocityWorldSetpoint, bool) {
        SeparationGuard::default().clip(&at(0.0, 0.0), &sp, others)
    }

    #[test]
    fn separation_guard_leaves_drones_flying_together_alone_outside_the_radius() {
        // a V seat 0.57 m away and an abreast neighbour 0.35 m away, both at one velocity
        for o in [
            nb(0.4, 0.4, 0.42, 0.0, true),
            nb(0.0, 0.35, 0.42, 0.0, true),
        ] {
            let (c, clipped) = clip0(vel(0.42, 0.0), &[o]);
            assert!(!clipped && c == vel(0.42, 0.0), "{o:?}: {c:?}");
        }
        // 0.2 m abreast, inside the radius: pushed apart at half of (0.3 − 0.2) / 0.5 s each
        let (c, clipped) = clip0(vel(0.42, 0.0), &[nb(0.0, 0.2, 0.42, 0.0, true)]);
        assert!(
            clipped && (c.vy_mps + 0.1).abs() < 1e-12 && c.vx_mps == 0.42,
            "{c:?}"
        );
    }

    #[test]
    fn separation_guard_stops_the_approach_to_a_hovering_drone_at_the_radius() {
        // 0.6 m from a hovering drone: closing at up to (0.6 − 0.3) / 0.5 s = 0.6 m/s
        let hovering = [nb(0.6, 0.0, 0.0, 0.0, false)];
        let (c, clipped) = clip0(vel(0.5, 0.1), &hovering);
        assert!(!clipped && c == vel(0.5, 0.1));
        let (c, clipped) = clip0(vel(1.0, 0.1), &hovering);
        assert!(clipped && (c.vx_mps - 0.6).abs() < 1e-12, "{c:?}");
        assert_eq!(
            (c.vy_mps, c.yaw_rate_radps),
            (0.1, 0.1),
            "sideways and yaw kept"
        );
        // at the radius: no closing at all; inside it: pushed back out
        let (c, _) = clip0(vel(0.5, 0.0), &[nb(0.3, 0.0, 0.0, 0.0, false)]);
        assert!(c.vx_mps.abs() < 1e-12, "{c:?}");
        let (c, _) = clip0(vel(0.5, 0.0), &[nb(0.2, 0.0, 0.0, 0.0, false)]);
        assert!((c.vx_mps + 0.2).abs() < 1e-12, "(0.2 − 0.3) / 0.5 s: {c:?}");
        // moving away is never limited
        let (c, clipped) = clip0(vel(-0.5, 0.0), &[nb(0.2, 0.0, 0.0, 0.0, false)]);
        assert!(!clipped && c == vel(-0.5, 0.0));
    }

    #[test]
    fn separation_guard_shares_a_head_on_correction_so_the_pair_closes_at_the_allowed_rate() {
        let g = SeparationGuard::default();
        // 0.5 m apart, each sent 0.4 m/s toward the other: relative 0.8, allowed 0.4 m/s
        let (a, _) = clip0(vel(0.4, 0.0), &[nb(0.5, 0.0, -0.4, 0.0, true)]);
        let (b, _) = g.clip(
            &at(0.5, 0.0),
            &vel(-0.4, 0.0),
            &[nb(0.0, 0.0, 0.4, 0.0, true)],
        );
        assert!((a.vx_mps - 0.2).abs() < 1e-12 && (b.vx_mps + 0.2).abs() < 1e-12);
        assert!((a.vx_mps - b.vx_mps - 0.4).abs() < 1e-12);
    }

    #[test]
    fn separation_guard_between_two_near_drones_meets_both_limits() {
        let others = [
            nb(0.25, 0.1, 0.0, 0.0, false),
            nb(0.25, -0.1, 0.0, 0.0, false),
        ];
        let (c, clipped) = clip0(vel(0.5, 0.3), &others);
        assert!(clipped);
        for o in &others {
            let (dx, dy) = (o.pose.x, o.pose.y);
            let dist = dx.hypot(dy);
            let closing = (c.vx_mps * dx + c.vy_mps * dy) / dist;
            assert!(closing <= (dist - 0.3) / 0.5 + 1e-9, "{o:?}: {c:?}");
        }
    }

    #[test]
    fn separation_guard_hovers_on_a_coincident_drone_skips_bad_poses_and_can_be_off() {
        let (c, clipped) = clip0(vel(0.4, 0.0), &[nb(0.0, 0.0, 0.0, 0.0, true)]);
        assert!(clipped);
        assert_eq!(
            (c.vx_mps, c.vy_mps, c.vz_mps, c.yaw_rate_radps),
            (0.0, 0.0, 0.0, 0.1)
        );
        let mut nan = nb(0.1, 0.0, 0.0, 0.0, false);
        nan.pose.x = f64::NAN;
        let (c, clipped) = clip0(vel(0.4, 0.0), &[nan]);
        assert!(!clipped && c == vel(0.4, 0.0));
        let off = SeparationGuard {
            radius_m: 0.0,
            ..SeparationGuard::default()
        };
        let (c, clipped) = off.clip(
            &at(0.0, 0.0),
            &vel(0.4, 0.0),
            &[nb(0.1, 0.0, 0.0, 0.0, false)],
        );
        assert!(!clipped && c == vel(0.4, 0.0));
    }

    #[test]
    fn battery_needs_debounce_and_resets_on_recovery() {
        let mut b = BatteryMonitor::default();
        assert!(!b.update(Some(3.1), 3.2, 1.0, M(0.0)));
        assert!(!b.update(Some(3.1), 3.2, 1.0, M(0.9)));
        assert!(!b.update(Some(3.3), 3.2, 1.0, M(0.95)), "sag recovered");
        assert!(!b.update(Some(3.1), 3.2, 1.0, M(1.0)));
        assert!(b.update(Some(3.1), 3.2, 1.0, M(2.0)));
    }
}
