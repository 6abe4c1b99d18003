//! Model plane → lab setpoints: the unicycle mapping and the altitude hold (SI only; firmware
//! units and wire signs are in `crazyswarm2::firmware_units`).
//!
//! Frames:
//! * **model plane** — where the controller (`model`) lives: x, y in model metres,
//!   heading θ in rad CCW from model +x.
//! * **lab frame** — crazyswarm2's `world`, ENU, metres: `p_lab = origin + scale · R(θ_g) · p_model`,
//!   heading `θ_lab = θ_model + θ_g`, height `z = flight_height` per drone.
//!
//! The lab frame is [`fleet::LabFrame`].

use crate::command::UnicycleCommand;
use crazyswarm2::VelocityWorldSetpoint;
use fleet::{LabFrame, Pose};
use serde::{Deserialize, Serialize};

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

/// Map a model-plane unicycle command to a lab velocity-world setpoint.
///
/// `vx = s·v·cos(yaw)`, `vy = s·v·sin(yaw)` with `yaw` the drone's measured **lab** heading (the
/// unicycle moves along where the drone points; θ_g is already inside `pose.yaw`), `s` the frame
/// scale; `vz` from the altitude hold toward `flight_height_m`; yaw rate = ω unchanged (a rotation
/// and a uniform scale do not change angular rates).
pub fn unicycle_to_velocity_world(
    cmd: &UnicycleCommand,
    pose: &Pose,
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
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
        let pose = Pose {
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
}
