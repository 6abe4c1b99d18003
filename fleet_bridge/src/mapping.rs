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
use crazyswarm2::{FullStateSetpoint, HoverSetpoint, VelocityWorldSetpoint};
use fleet::fleet_file::FullStateConfig;
use fleet::geometry::wrap_angle;
use fleet::{FrameMotion, LabFrame, Pose};
use node_kit::{MonoTime, Stamp};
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
    motion: &FrameMotion<impl Stamp>,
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

/// A lab velocity setpoint as a hover setpoint: (vx, vy) rotated into the body frame of the
/// drone's measured yaw, the yaw rate as is, the flight height absolute (the firmware holds it).
pub fn velocity_to_hover(
    sp: &VelocityWorldSetpoint,
    pose: &Pose,
    flight_height_m: f64,
) -> HoverSetpoint {
    let (s, c) = pose.yaw.sin_cos();
    HoverSetpoint {
        vx_body_mps: c * sp.vx_mps + s * sp.vy_mps,
        vy_body_mps: -s * sp.vx_mps + c * sp.vy_mps,
        yaw_rate_radps: sp.yaw_rate_radps,
        z_m: flight_height_m,
    }
}

/// Longest step the reference takes at once, s: after a stalled cycle it does not jump.
const MAX_REFERENCE_STEP_S: f64 = 0.1;

/// The `full_state` setpoint's reference of one drone (lab ENU, m, rad): a position and yaw
/// advanced by the commanded lab velocity and yaw rate, re-anchored toward the measured pose
/// when it leads by more than [`FullStateConfig`]'s bounds. Every firmware controller tracks
/// the result; the velocity and yaw rate ride along as feed-forward, so on a drone that keeps
/// up the position term stays near zero and it flies the command as a velocity setpoint would.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionReference {
    xy_m: [f64; 2],
    yaw_rad: f64,
    at: MonoTime,
}

impl PositionReference {
    /// A reference at the measured pose, at `now`.
    pub fn anchored(pose: &Pose, now: MonoTime) -> Self {
        Self {
            xy_m: [pose.x, pose.y],
            yaw_rad: pose.yaw,
            at: now,
        }
    }
    /// Horizontal position of the reference, m.
    pub fn xy_m(&self) -> [f64; 2] {
        self.xy_m
    }
    /// Advance to `now` by `sp` (lab velocity, yaw rate) and return the full-state setpoint:
    /// position at `flight_height_m` (vz feed-forward 0: the firmware holds the height),
    /// velocity and yaw-rate feed-forward from `sp`, no acceleration feed-forward.
    pub fn advance(
        &mut self,
        sp: &VelocityWorldSetpoint,
        pose: &Pose,
        flight_height_m: f64,
        now: MonoTime,
        bounds: &FullStateConfig,
    ) -> FullStateSetpoint {
        let dt = (now - self.at).clamp(0.0, MAX_REFERENCE_STEP_S);
        self.at = now;
        self.xy_m[0] += sp.vx_mps * dt;
        self.xy_m[1] += sp.vy_mps * dt;
        let lead = [self.xy_m[0] - pose.x, self.xy_m[1] - pose.y];
        let d = lead[0].hypot(lead[1]);
        if d > bounds.max_lead_m {
            let k = bounds.max_lead_m / d;
            self.xy_m = [pose.x + lead[0] * k, pose.y + lead[1] * k];
        }
        self.yaw_rad = wrap_angle(self.yaw_rad + sp.yaw_rate_radps * dt);
        let e = wrap_angle(self.yaw_rad - pose.yaw);
        let max = bounds.max_yaw_lead_rad;
        if e.abs() > max {
            self.yaw_rad = wrap_angle(pose.yaw + max.copysign(e));
        }
        FullStateSetpoint {
            pos_m: [self.xy_m[0], self.xy_m[1], flight_height_m],
            vel_mps: [sp.vx_mps, sp.vy_mps, 0.0],
            acc_mps2: [0.0; 3],
            yaw_rad: self.yaw_rad,
            yaw_rate_radps: sp.yaw_rate_radps,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use node_kit::MonoTime as M;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn the_reference_advances_by_the_command_and_waits_for_a_drone_held_back() {
        let bounds = FullStateConfig::default();
        let start = Pose {
            z: 0.5,
            ..Pose::default()
        };
        let mut r = PositionReference::anchored(&start, M(0.0));
        let sp = VelocityWorldSetpoint {
            vx_mps: 0.4,
            yaw_rate_radps: 0.2,
            ..Default::default()
        };
        // a drone that keeps up: the reference sits where it is going, velocity rides along
        let moving = Pose { x: 0.02, ..start };
        let fs = r.advance(&sp, &moving, 0.5, M(0.05), &bounds);
        assert!(
            (fs.pos_m[0] - 0.02).abs() < 1e-12 && fs.pos_m[2] == 0.5,
            "{fs:?}"
        );
        assert_eq!((fs.vel_mps, fs.yaw_rate_radps), ([0.4, 0.0, 0.0], 0.2));
        assert!((fs.yaw_rad - 0.01).abs() < 1e-12);
        // a drone stuck at x = 0: the lead grows to max_lead_m and no further
        let mut t = M(0.05);
        for _ in 0..100 {
            t += 0.01;
            r.advance(&sp, &start, 0.5, t, &bounds);
        }
        let lead = r.xy_m()[0] - start.x;
        assert!((lead - bounds.max_lead_m).abs() < 1e-12, "lead {lead}");
        assert!(
            r.advance(&sp, &start, 0.5, t + 0.01, &bounds).yaw_rad
                <= bounds.max_yaw_lead_rad + 1e-12
        );
        // a stalled cycle moves it by at most MAX_REFERENCE_STEP_S of command
        let mut fresh = PositionReference::anchored(&start, M(0.0));
        let far = Pose { x: 10.0, ..start };
        let fs = fresh.advance(&sp, &far, 0.5, M(5.0), &bounds);
        assert!(
            (fs.pos_m[0] - (10.0 - bounds.max_lead_m)).abs() < 1e-12,
            "clamped lead toward the drone: {fs:?}"
        );
    }

    #[test]
    fn a_hover_setpoint_is_the_velocity_in_the_body_frame() {
        let sp = VelocityWorldSetpoint {
            vx_mps: 0.0,
            vy_mps: 0.3,
            vz_mps: 0.1,
            yaw_rate_radps: 0.2,
        };
        let pose = Pose {
            yaw: FRAC_PI_2,
            ..Pose::default()
        };
        let h = velocity_to_hover(&sp, &pose, 0.7);
        assert!(
            (h.vx_body_mps - 0.3).abs() < 1e-12 && h.vy_body_mps.abs() < 1e-12,
            "{h:?}"
        );
        assert_eq!((h.yaw_rate_radps, h.z_m), (0.2, 0.7));
    }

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
            &FrameMotion::<M>::still(),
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
            ..FrameMotion::<M>::still()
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
