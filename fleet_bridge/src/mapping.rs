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
use fleet::{FrameMotion, LabFrame, Pose};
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
/// `(vx, vy) = s·v·û(yaw) − s·v_ref·û(θ_g)` with `yaw` the drone's measured **lab** heading (the
/// unicycle moves along where the drone points; θ_g is already inside `pose.yaw`), `s` the frame
/// scale and v_ref the moving frame's speed (0 in a fixed frame); `vz` from the altitude hold
/// toward `flight_height_m`; yaw rate = ω unchanged (a rotation, a uniform scale and a sliding
/// frame do not change angular rates).
pub fn unicycle_to_velocity_world(
    cmd: &UnicycleCommand,
    pose: &Pose,
    frame: &LabFrame,
    motion: &FrameMotion,
    flight_height_m: f64,
    alt: &AltitudeHold,
) -> VelocityWorldSetpoint {
    let (vx_mps, vy_mps) = frame.model_to_lab_velocity(cmd.v_mps, pose.yaw, motion);
    VelocityWorldSetpoint {
        vx_mps,
        vy_mps,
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
            &FrameMotion::STILL,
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
    fn a_moving_frame_takes_its_speed_off_every_setpoint() {
        let f = LabFrame::default();
        let motion = FrameMotion {
            v_ref_mps: 0.4,
            ..FrameMotion::STILL
        };
        let pose = Pose {
            z: 0.5,
            ..Pose::default()
        };
        let sp = |v| {
            unicycle_to_velocity_world(
                &UnicycleCommand {
                    v_mps: v,
                    omega_radps: 0.1,
                },
                &pose,
                &f,
                &motion,
                0.5,
                &AltitudeHold::default(),
            )
        };
        assert!(
            close(sp(0.4).vx_mps, 0.0),
            "at v_ref the drone holds its lab place"
        );
        assert!(
            close(sp(0.3).vx_mps, -0.1),
            "slower than the frame: backward in the lab"
        );
        assert!(close(sp(0.3).yaw_rate_radps, 0.1));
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
