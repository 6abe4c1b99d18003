//! The one home of lab geometry: the lab pose of a drone, the lab ↔ model-plane transform,
//! and quaternion ↔ yaw. Every node, the bridge and the bag replay convert through here.
//!
//! Frames: the lab is crazyswarm2's `world` frame, ENU (REP-103), metres, yaw counter-clockwise
//! from lab +x. The model plane is the controller's: its +x is the flight direction θ_g.

use serde::{Deserialize, Serialize};

pub use model::wrap_angle;

use crate::moving_frame::FrameMotion;
use crate::FleetFile;
use timebase::Stamp;

/// Pose of one drone in the lab world frame (ENU), as it arrives on `/<id>/pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// East / lab x, m.
    pub x: f64,
    /// North / lab y, m.
    pub y: f64,
    /// Up / height above the lab floor, m.
    pub z: f64,
    /// Heading about +z, rad, counter-clockwise positive from lab +x.
    pub yaw: f64,
}

impl Pose {
    /// True when every field is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite() && self.yaw.is_finite()
    }
}

/// `frame_id` of everything in the lab world frame (crazyswarm2's `world`).
pub const WORLD_FRAME_ID: &str = "world";
/// `frame_id` of everything in the model plane (wake fields, controller status); it equals the
/// lab `world` frame when the fleet file's `lab` transform is the identity.
pub const MODEL_FRAME_ID: &str = "model";

/// Why a received pose was not taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum PoseError {
    /// A position or orientation component is NaN/inf.
    #[error("non-finite pose")]
    NonFinite,
    /// The quaternion has (near) zero norm: no orientation.
    #[error("zero quaternion")]
    ZeroQuaternion,
}

/// The one conversion of a received pose: position (m, lab ENU) and orientation quaternion
/// (x, y, z, w; any norm > 0) → [`Pose`]. NaN/inf anywhere and zero quaternions are errors.
pub fn pose_from_parts(position: [f64; 3], quaternion: [f64; 4]) -> Result<Pose, PoseError> {
    if !position.iter().chain(&quaternion).all(|v| v.is_finite()) {
        return Err(PoseError::NonFinite);
    }
    let [x, y, z, w] = quaternion;
    let yaw = yaw_from_quaternion(x, y, z, w);
    if yaw.is_nan() {
        return Err(PoseError::ZeroQuaternion);
    }
    Ok(Pose {
        x: position[0],
        y: position[1],
        z: position[2],
        yaw,
    })
}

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
    /// The transform a fleet file's `lab` section gives (`origin`, `heading_rad`, `scale`).
    pub fn of_fleet(fleet: &FleetFile) -> Self {
        Self {
            origin_x_m: fleet.lab.origin[0],
            origin_y_m: fleet.lab.origin[1],
            heading_rad: fleet.lab.heading_rad,
            scale: fleet.lab.scale,
        }
    }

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

    /// Lab pose → model-plane pose `(x, y, θ)` (model m, rad).
    pub fn lab_pose_to_model(&self, p: &Pose) -> (f64, f64, f64) {
        let (x, y) = self.lab_to_model_xy(p.x, p.y);
        (x, y, self.lab_to_model_heading(p.yaw))
    }

    /// Lab pose observed at `t` → model-plane pose `(x, y, θ)` in a frame that has moved
    /// as `motion` says (the static transform, then the distance travelled along θ_g).
    pub fn lab_pose_to_model_at<T: Stamp>(
        &self,
        p: &Pose,
        motion: &FrameMotion<T>,
        t: T,
    ) -> (f64, f64, f64) {
        let (x, y, theta) = self.lab_pose_to_model(p);
        let o = motion.offset_at(t);
        (x + o.x, y + o.y, theta)
    }

    /// Model-plane point at `t` → lab (x, y), m. Inverse of [`Self::lab_pose_to_model_at`].
    pub fn model_to_lab_xy_at<T: Stamp>(
        &self,
        x: f64,
        y: f64,
        motion: &FrameMotion<T>,
        t: T,
    ) -> (f64, f64) {
        let o = motion.offset_at(t);
        self.model_to_lab_xy(x - o.x, y - o.y)
    }

    /// A lab displacement (m) → the model-plane displacement (model m) it is.
    pub fn lab_delta_to_model(&self, dx: f64, dy: f64) -> (f64, f64) {
        let (s, c) = self.heading_rad.sin_cos();
        let (dx, dy) = (dx / self.scale, dy / self.scale);
        (c * dx + s * dy, -s * dx + c * dy)
    }

    /// Lab velocity (m/s) of a drone flying model speed `v_mps` along lab heading `lab_yaw`
    /// (rad) while the frame moves as `motion` says: `s·v·û(yaw) − s·v_ref·û(θ_g + heading)`.
    pub fn model_to_lab_velocity<T: Stamp>(
        &self,
        v_mps: f64,
        lab_yaw: f64,
        motion: &FrameMotion<T>,
    ) -> (f64, f64) {
        let v = self.model_to_lab_speed(v_mps);
        let (s, c) = lab_yaw.sin_cos();
        let w = self.model_to_lab_speed(motion.v_ref_mps);
        let (gs, gc) = (motion.theta_g_rad + self.heading_rad).sin_cos();
        (v * c - w * gc, v * s - w * gs)
    }
}

/// Yaw (rad, CCW about +z, in (-π, π]) of the quaternion (x, y, z, w); any norm > 0 gives
/// the same yaw. NaN for a non-finite or (near) zero quaternion: it has no orientation.
pub fn yaw_from_quaternion(x: f64, y: f64, z: f64, w: f64) -> f64 {
    let n2 = x * x + y * y + z * z + w * w;
    if !(n2.is_finite() && n2 > 1e-12) {
        return f64::NAN;
    }
    (2.0 * (w * z + x * y)).atan2(n2 - 2.0 * (y * y + z * z))
}

/// Level attitude with heading `yaw` (rad, CCW about +z) as (x, y, z, w) = (0, 0, sin ψ/2, cos ψ/2).
pub fn quaternion_from_yaw(yaw: f64) -> [f64; 4] {
    let (s, c) = (0.5 * yaw).sin_cos();
    [0.0, 0.0, s, c]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_survives_a_round_trip_through_a_quaternion_of_any_norm() {
        for &a in &[0.0, 0.7, -2.5, 3.0] {
            let [x, y, z, w] = quaternion_from_yaw(a);
            assert!((yaw_from_quaternion(x, y, z, w) - a).abs() < 1e-12);
            let k = 3.7;
            assert!((yaw_from_quaternion(k * x, k * y, k * z, k * w) - a).abs() < 1e-12);
        }
    }

    #[test]
    fn a_quaternion_without_orientation_has_no_yaw() {
        assert!(yaw_from_quaternion(0.0, 0.0, 0.0, 0.0).is_nan());
        assert!(yaw_from_quaternion(f64::NAN, 0.0, 0.0, 1.0).is_nan());
        assert!(yaw_from_quaternion(f64::INFINITY, 0.0, 0.0, 1.0).is_nan());
    }

    #[test]
    fn a_received_pose_is_taken_only_when_finite_and_oriented() {
        let p = pose_from_parts([1.0, 2.0, 0.5], [0.0, 0.0, 0.0, 2.0]).expect("valid");
        assert_eq!((p.x, p.y, p.z, p.yaw), (1.0, 2.0, 0.5, 0.0));
        assert_eq!(
            pose_from_parts([f64::NAN, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]),
            Err(PoseError::NonFinite)
        );
        assert_eq!(
            pose_from_parts([0.0; 3], [0.0; 4]),
            Err(PoseError::ZeroQuaternion)
        );
    }

    #[test]
    fn a_moving_frame_round_trips_points_and_maps_velocities() {
        let f = LabFrame {
            origin_x_m: 0.5,
            origin_y_m: -1.0,
            heading_rad: 0.4,
            scale: 0.8,
        };
        let m = FrameMotion {
            stamp: timebase::WallTime(10.0),
            theta_g_rad: 0.2,
            travelled_m: 3.0,
            v_ref_mps: 0.4,
        };
        let (t, yaw) = (timebase::WallTime(10.25), 0.4 + 0.2);
        let (lx, ly) = f.model_to_lab_xy_at(5.0, 1.0, &m, t);
        let p = Pose {
            x: lx,
            y: ly,
            z: 0.5,
            yaw,
        };
        let (x, y, th) = f.lab_pose_to_model_at(&p, &m, t);
        assert!(
            (x - 5.0).abs() < 1e-12 && (y - 1.0).abs() < 1e-12,
            "({x}, {y})"
        );
        assert!((th - 0.2).abs() < 1e-12);
        // a drone flying at v_ref along θ_g stands still in the lab
        let (vx, vy) = f.model_to_lab_velocity(0.4, yaw, &m);
        assert!(vx.abs() < 1e-12 && vy.abs() < 1e-12, "({vx}, {vy})");
        // and the model velocity of a lab velocity is it plus v_ref along θ_g: finite
        // differences of the pose transform agree with the velocity map
        let dt = 1e-3;
        let (v, yaw2) = (0.7, 1.1);
        let (vx, vy) = f.model_to_lab_velocity(v, yaw2, &m);
        let p2 = Pose {
            x: lx + vx * dt,
            y: ly + vy * dt,
            ..p
        };
        let (x2, y2, _) = f.lab_pose_to_model_at(&p2, &m, t + dt);
        let th2 = f.lab_to_model_heading(yaw2);
        assert!(((x2 - x) / dt - v * th2.cos()).abs() < 1e-9);
        assert!(((y2 - y) / dt - v * th2.sin()).abs() < 1e-9);
        let (dx, dy) = f.lab_delta_to_model(0.8, 0.0);
        assert!((dx.hypot(dy) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn lab_and_model_points_convert_both_ways() {
        let f = LabFrame {
            origin_x_m: 1.0,
            origin_y_m: -2.0,
            heading_rad: 0.6,
            scale: 0.5,
        };
        let (lx, ly) = f.model_to_lab_xy(3.0, 4.0);
        let (mx, my) = f.lab_to_model_xy(lx, ly);
        assert!((mx - 3.0).abs() < 1e-12 && (my - 4.0).abs() < 1e-12);
        let h = f.lab_to_model_heading(f.model_to_lab_heading(3.1));
        assert!((h - 3.1).abs() < 1e-12);
    }
}
