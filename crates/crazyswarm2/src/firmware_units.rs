//! Firmware units: the ONE place with deg/s and the legacy yaw sign. Setpoints are SI
//! (m/s, rad/s CCW positive, lab world frame ENU); the functions here turn them into what each
//! Crazyflie stack puts on the wire, and back (the mock fleet executes what a server would).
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

use serde::{Deserialize, Serialize};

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

/// Streamed full-state setpoint in SI units: lab world frame, ENU. The firmware tracks the
/// position with `vel_mps`/`acc_mps2` as feed-forward and the attitude from `yaw_rad`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FullStateSetpoint {
    /// Position reference, m.
    pub pos_m: [f64; 3],
    /// Velocity feed-forward, m/s.
    pub vel_mps: [f64; 3],
    /// Acceleration feed-forward, m/s².
    pub acc_mps2: [f64; 3],
    /// Yaw reference, rad, CCW from lab +x (roll and pitch references are 0).
    pub yaw_rad: f64,
    /// Yaw-rate feed-forward, rad/s, CCW positive: crazyswarm2 passes `twist.angular` on
    /// unconverted, cflib and crazyflie_cpp pack it ×1000 as the packet's mrad/s, and
    /// crazyflie-lib 0.8 takes rad/s; no sign flip anywhere (the full-state packet is not a
    /// legacy type).
    pub yaw_rate_radps: f64,
}

impl FullStateSetpoint {
    /// Hold `pos_m` at `yaw_rad`, at rest.
    pub fn hold(pos_m: [f64; 3], yaw_rad: f64) -> Self {
        Self {
            pos_m,
            yaw_rad,
            ..Self::default()
        }
    }
    /// True when every field is finite.
    pub fn is_finite(&self) -> bool {
        self.pos_m
            .iter()
            .chain(&self.vel_mps)
            .chain(&self.acc_mps2)
            .chain([&self.yaw_rad, &self.yaw_rate_radps])
            .all(|v| v.is_finite())
    }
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
}
