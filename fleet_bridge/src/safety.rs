//! Lab safety rules, as pure functions and small state machines the bridge applies every tick.

use crate::command::{DroneId, DronePose};
use crate::mapping::VelocityWorldSetpoint;
use crate::sequencer::FlightPhase;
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
    /// Distance (m) by which `p` is outside the box on its worst axis; 0 inside.
    pub fn outside_by(&self, p: &DronePose) -> f64 {
        let q = [p.x, p.y, p.z];
        (0..3)
            .map(|i| (self.min_m[i] - q[i]).max(q[i] - self.max_m[i]).max(0.0))
            .fold(0.0, f64::max)
    }
    /// True when the drone is outside by more than the margin (→ land).
    pub fn breached(&self, p: &DronePose) -> bool {
        !p.is_finite() || self.outside_by(p) > self.margin_m
    }
    /// Clip a setpoint so the drone, extrapolated over `lookahead_s`, stays inside: per axis, a
    /// velocity pointing out of the box is reduced to what reaches the boundary (0 at or beyond
    /// it), velocities pointing back in are kept. Returns the setpoint and whether it changed.
    pub fn clip(&self, p: &DronePose, sp: &VelocityWorldSetpoint) -> (VelocityWorldSetpoint, bool) {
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
    below_since: Option<f64>,
}

impl BatteryMonitor {
    /// Feed a reading (`None` = unknown, resets nothing). Returns true once the voltage has been
    /// below `critical_v` continuously for `debounce_s`.
    pub fn update(
        &mut self,
        volts: Option<f64>,
        critical_v: f64,
        debounce_s: f64,
        now: f64,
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
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let p = DronePose {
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
        let p = DronePose { x: 1.05, ..p };
        let (c, _) = g.clip(&p, &sp);
        assert_eq!(c.vx_mps, 0.0);
        let (c, clipped) = g.clip(&p, &VelocityWorldSetpoint { vx_mps: -0.3, ..sp });
        assert!(!clipped && c.vx_mps == -0.3);
        assert!(!g.breached(&p), "0.05 m out is within the margin");
        assert!(g.breached(&DronePose { x: 1.25, ..p }));
    }

    #[test]
    fn battery_needs_debounce_and_resets_on_recovery() {
        let mut b = BatteryMonitor::default();
        assert!(!b.update(Some(3.1), 3.2, 1.0, 0.0));
        assert!(!b.update(Some(3.1), 3.2, 1.0, 0.9));
        assert!(!b.update(Some(3.3), 3.2, 1.0, 0.95), "sag recovered");
        assert!(!b.update(Some(3.1), 3.2, 1.0, 1.0));
        assert!(b.update(Some(3.1), 3.2, 1.0, 2.0));
    }
}
