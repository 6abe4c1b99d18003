//! The ONE place that owns every unit and sign convention of the bridge.
//!
//! Frames:
//! * **model plane** — where the controller (`model`) lives: x, y in model metres,
//!   heading θ in rad CCW from model +x.
//! * **lab frame** — crazyswarm2's `world`, ENU, metres: `p_lab = origin + scale · R(θ_g) · p_model`,
//!   heading `θ_lab = θ_model + θ_g`, height `z = flight_height` per drone.
//!
//! Wire conventions (checked in source, pinned in the tests below):
//! * **crazyflie-lib 0.8.2** (`src/subsystems/commander.rs`): `setpoint_velocity_world(vx, vy, vz,
//!   yawrate)` packs generic-setpoint type **8** (`TYPE_VELOCITY_WORLD`), yaw rate in **deg/s**;
//!   `setpoint_hover` packs type **10**. crazyflie-firmware `src/modules/src/crtp_commander_generic.c`
//!   decodes types 8/10 with `attitudeRate.yaw = values->yawrate` (no negation, CCW positive) and the
//!   legacy types 1/2/5 (`legacyVelocityDecoder`, …) with `attitudeRate.yaw = -values->yawrate`.
//!   So crazyflie-lib takes `+degrees(ω)`. Types 8/10 need a firmware that knows them (2025+).
//! * **crazyswarm2 cpp backend** (`crazyflie/src/crazyflie_server.cpp`,
//!   `cmd_velocity_world_changed`): passes `VelocityWorld.yaw_rate` unconverted to
//!   `crazyflie_cpp`'s `sendVelocityWorldSetpoint`, which builds `crtpVelocityWorldSetpointRequest`
//!   with `type(1)` — the **legacy** packet, negated by the firmware. To turn CCW at ω the message
//!   must carry `yaw_rate = -degrees(ω)`.
//! * **crazyswarm2 cflib backend** (`crazyflie/scripts/crazyflie_server.py`,
//!   `_cmd_velocity_world_changed`): passes `yaw_rate` unconverted to cflib's
//!   `send_velocity_world_setpoint` (deg/s). Current cflib packs `-yawrate` with the legacy type for
//!   CRTP protocol ≤ 8 and `+yawrate` with type 8 otherwise, so the net effect is CCW positive:
//!   `yaw_rate = +degrees(ω)`. (Old cflib releases sent type 1 unchanged and behave like the cpp
//!   backend; choose [`Crazyswarm2Server::Cpp`] for those.)
//! * `Hover.yaw_rate` in crazyswarm2 is in **rad/s** and both servers convert with
//!   `-degrees(yaw_rate)` into a legacy hover packet: the message is CCW positive rad/s as is.

use crate::command::{DronePose, UnicycleCommand};
use serde::{Deserialize, Serialize};

/// Placement of the model plane in the lab.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabFrame {
    /// Lab position of the model origin, m (lab x, ENU).
    pub origin_x_m: f64,
    /// Lab position of the model origin, m (lab y, ENU).
    pub origin_y_m: f64,
    /// Rotation θ_g of model +x relative to lab +x, rad, CCW positive.
    pub heading_rad: f64,
    /// Lab metres per model metre (> 0). Speeds scale the same way; angles and rates do not.
    pub scale: f64,
}

impl Default for LabFrame {
    fn default() -> Self {
        Self {
            origin_x_m: 0.0,
            origin_y_m: 0.0,
            heading_rad: 0.0,
            scale: 1.0,
        }
    }
}

impl LabFrame {
    /// Model-plane point (model m) → lab (x, y) in m.
    pub fn model_to_lab_xy(&self, x: f64, y: f64) -> (f64, f64) {
        let (s, c) = self.heading_rad.sin_cos();
        (
            self.origin_x_m + self.scale * (c * x - s * y),
            self.origin_y_m + self.scale * (s * x + c * y),
        )
    }
    /// Lab (x, y) in m → model-plane point (model m). Inverse of [`Self::model_to_lab_xy`].
    pub fn lab_to_model_xy(&self, x: f64, y: f64) -> (f64, f64) {
        let (s, c) = self.heading_rad.sin_cos();
        let dx = (x - self.origin_x_m) / self.scale;
        let dy = (y - self.origin_y_m) / self.scale;
        (c * dx + s * dy, -s * dx + c * dy)
    }
    /// Model heading (rad) → lab heading (rad), wrapped to (-π, π].
    pub fn model_to_lab_heading(&self, theta: f64) -> f64 {
        wrap_angle(theta + self.heading_rad)
    }
    /// Lab heading (rad) → model heading (rad), wrapped to (-π, π].
    pub fn lab_to_model_heading(&self, yaw: f64) -> f64 {
        wrap_angle(yaw - self.heading_rad)
    }
    /// Model speed (model m/s) → lab speed (m/s).
    pub fn model_to_lab_speed(&self, v: f64) -> f64 {
        v * self.scale
    }
    /// Lab pose → model-plane pose `(x, y, θ)` (for feeding the controller).
    pub fn lab_pose_to_model(&self, p: &DronePose) -> (f64, f64, f64) {
        let (x, y) = self.lab_to_model_xy(p.x, p.y);
        (x, y, self.lab_to_model_heading(p.yaw))
    }
}

/// Wrap an angle (rad) to (-π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut r = a.rem_euclid(two_pi);
    if r > std::f64::consts::PI {
        r -= two_pi;
    }
    r
}

/// P altitude hold toward a drone's flight height.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AltitudeHold {
    /// Proportional gain, 1/s (vz = kp · (z_target − z)).
    pub kp_per_s: f64,
    /// Limit on |vz|, m/s.
    pub vz_max_mps: f64,
}

impl Default for AltitudeHold {
    fn default() -> Self {
        Self {
            kp_per_s: 1.5,
            vz_max_mps: 0.3,
        }
    }
}

impl AltitudeHold {
    /// Vertical velocity, m/s (+ up), toward `z_target_m` from `z_m`, clamped to ±`vz_max_mps`.
    pub fn vz(&self, z_target_m: f64, z_m: f64) -> f64 {
        let vmax = self.vz_max_mps.abs();
        (self.kp_per_s * (z_target_m - z_m)).clamp(-vmax, vmax)
    }
}

/// Streamed velocity-world setpoint in SI units: lab world frame, ENU.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct VelocityWorldSetpoint {
    /// Lab x velocity, m/s.
    pub vx_mps: f64,
    /// Lab y velocity, m/s.
    pub vy_mps: f64,
    /// Vertical velocity, m/s, + up.
    pub vz_mps: f64,
    /// Yaw rate, rad/s, CCW positive. Convert at the wire with [`cflib_rs_yaw_rate_degps`] or
    /// [`crazyswarm2_velocity_world_yaw_rate`].
    pub yaw_rate_radps: f64,
}

/// Streamed hover setpoint in SI units (crazyflie `hover` packet semantics).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct HoverSetpoint {
    /// Body-frame forward velocity, m/s.
    pub vx_body_mps: f64,
    /// Body-frame left velocity, m/s.
    pub vy_body_mps: f64,
    /// Yaw rate, rad/s, CCW positive.
    pub yaw_rate_radps: f64,
    /// Absolute height to hold, m.
    pub z_m: f64,
}

impl HoverSetpoint {
    /// Hold still at `z_m` (used by the watchdog: hover in place).
    pub fn hold(z_m: f64) -> Self {
        Self {
            z_m,
            ..Self::default()
        }
    }
}

/// Map a model-plane unicycle command to a lab velocity-world setpoint.
///
/// `vx = s·v·cos(yaw)`, `vy = s·v·sin(yaw)` with `yaw` the drone's measured **lab** heading (the
/// unicycle moves along where the drone points; θ_g is already inside `pose.yaw`), `s` the frame
/// scale; `vz` from the altitude hold toward `flight_height_m`; yaw rate = ω unchanged (a rotation
/// and a uniform scale do not change angular rates).
pub fn unicycle_to_velocity_world(
    cmd: &UnicycleCommand,
    pose: &DronePose,
    frame: &LabFrame,
    flight_height_m: f64,
    alt: &AltitudeHold,
) -> VelocityWorldSetpoint {
    let v = frame.model_to_lab_speed(cmd.v_mps);
    let (s, c) = pose.yaw.sin_cos();
    VelocityWorldSetpoint {
        vx_mps: v * c,
        vy_mps: v * s,
        vz_mps: alt.vz(flight_height_m, pose.z),
        yaw_rate_radps: cmd.omega_radps,
    }
}

/// Yaw rate argument for crazyflie-lib 0.8 `setpoint_velocity_world` / `setpoint_hover`:
/// deg/s, CCW positive (generic types 8/10, not negated by the firmware).
pub fn cflib_rs_yaw_rate_degps(yaw_rate_radps: f64) -> f32 {
    yaw_rate_radps.to_degrees() as f32
}

/// Which crazyswarm2 server runs the lab (`backend:=cpp|cflib` at launch).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Crazyswarm2Server {
    /// `crazyflie_server.cpp` → crazyflie_cpp legacy type-1 packet → firmware negates.
    Cpp,
    /// `crazyflie_server.py` → cflib (current releases; net CCW positive).
    Cflib,
}

/// `crazyflie_interfaces/VelocityWorld.yaw_rate` (deg/s, sent as-is to firmware) that makes the
/// drone turn CCW at `yaw_rate_radps`.
pub fn crazyswarm2_velocity_world_yaw_rate(yaw_rate_radps: f64, backend: Crazyswarm2Server) -> f32 {
    let deg = yaw_rate_radps.to_degrees();
    match backend {
        Crazyswarm2Server::Cpp => (-deg) as f32,
        Crazyswarm2Server::Cflib => deg as f32,
    }
}

/// Inverse of [`crazyswarm2_velocity_world_yaw_rate`]: the CCW yaw rate (rad/s) a
/// `VelocityWorld.yaw_rate` (deg/s, wire) makes the drone turn at. Used by the mock fleet.
pub fn crazyswarm2_velocity_world_yaw_rate_radps(
    yaw_rate_degps: f32,
    server: Crazyswarm2Server,
) -> f64 {
    let rad = f64::from(yaw_rate_degps).to_radians();
    match server {
        Crazyswarm2Server::Cpp => -rad,
        Crazyswarm2Server::Cflib => rad,
    }
}

impl Default for Crazyswarm2Server {
    /// The cflib server: `yaw_rate = +degrees(ω)`, the convention of the suite's mock fleet.
    fn default() -> Self {
        Crazyswarm2Server::Cflib
    }
}

/// `crazyflie_interfaces/Hover.yaw_rate`: rad/s CCW positive (both servers convert it).
pub fn crazyswarm2_hover_yaw_rate(yaw_rate_radps: f64) -> f32 {
    yaw_rate_radps as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn model_to_lab_rotates_ccw_scales_and_offsets() {
        let f = LabFrame {
            origin_x_m: 1.0,
            origin_y_m: -2.0,
            heading_rad: FRAC_PI_2,
            scale: 0.5,
        };
        // model +x (2 m) → lab +y (1 m) after a +90° rotation and halving
        let (x, y) = f.model_to_lab_xy(2.0, 0.0);
        assert!(close(x, 1.0) && close(y, -1.0), "{x} {y}");
        let (mx, my) = f.lab_to_model_xy(x, y);
        assert!(close(mx, 2.0) && close(my, 0.0));
        assert!(close(f.model_to_lab_heading(0.0), FRAC_PI_2));
        assert!(close(f.model_to_lab_heading(PI), -FRAC_PI_2));
        assert!(close(f.model_to_lab_speed(2.0), 1.0));
    }

    #[test]
    fn unicycle_maps_along_lab_heading_with_scale() {
        let f = LabFrame {
            scale: 2.0,
            ..LabFrame::default()
        };
        let alt = AltitudeHold {
            kp_per_s: 1.0,
            vz_max_mps: 0.2,
        };
        let pose = DronePose {
            x: 0.0,
            y: 0.0,
            z: 1.0,
            yaw: FRAC_PI_2,
        };
        let sp = unicycle_to_velocity_world(
            &UnicycleCommand {
                v_mps: 0.5,
                omega_radps: 0.3,
            },
            &pose,
            &f,
            1.0,
            &alt,
        );
        assert!(close(sp.vx_mps, 0.0), "{sp:?}");
        assert!(
            close(sp.vy_mps, 1.0),
            "heading +90° moves along +y at 2×0.5 m/s: {sp:?}"
        );
        assert!(close(sp.vz_mps, 0.0));
        assert!(close(sp.yaw_rate_radps, 0.3), "turn rate is not scaled");
    }

    #[test]
    fn altitude_hold_is_proportional_and_limited() {
        let alt = AltitudeHold {
            kp_per_s: 2.0,
            vz_max_mps: 0.3,
        };
        assert!(close(alt.vz(1.0, 0.95), 0.1));
        assert!(close(alt.vz(1.0, 0.0), 0.3), "climb limited");
        assert!(close(alt.vz(0.0, 1.0), -0.3), "descent limited");
    }

    #[test]
    fn crazyflie_lib_yaw_rate_is_degrees_ccw_positive() {
        assert_eq!(cflib_rs_yaw_rate_degps(PI), 180.0);
        assert_eq!(cflib_rs_yaw_rate_degps(-FRAC_PI_2), -90.0);
    }

    #[test]
    fn crazyswarm2_velocity_world_sign_depends_on_backend() {
        // +0.5 rad/s CCW = +28.6479 deg/s
        let cpp = crazyswarm2_velocity_world_yaw_rate(0.5, Crazyswarm2Server::Cpp);
        let py = crazyswarm2_velocity_world_yaw_rate(0.5, Crazyswarm2Server::Cflib);
        assert!(
            (cpp + 28.647_89).abs() < 1e-3,
            "cpp legacy packet is negated: {cpp}"
        );
        assert!((py - 28.647_89).abs() < 1e-3, "cflib is CCW positive: {py}");
        assert_eq!(crazyswarm2_hover_yaw_rate(0.5), 0.5);
    }

    #[test]
    fn wrap_angle_stays_in_half_open_interval() {
        assert!(close(wrap_angle(3.0 * PI), PI));
        assert!(close(wrap_angle(-PI), PI));
        assert!(close(wrap_angle(-0.5), -0.5));
    }
}
