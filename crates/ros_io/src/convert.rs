//! Message ↔ domain conversions every node shares: poses (lab frame), the model frame's
//! motion and stamps. A message stamp (`builtin_interfaces/Time`) becomes a [`WallTime`] and
//! back here and nowhere else.

use fleet::geometry::{pose_from_parts, quaternion_from_yaw, WORLD_FRAME_ID};
use fleet::{FrameMotion, Pose, PoseError};
use msg::anseroids_msgs::msg::ModelFrame;
use msg::builtin_interfaces::msg::Time;
use msg::geometry_msgs::msg::{Point, PoseStamped, Quaternion};
use msg::std_msgs::msg::Header;
use timebase::WallTime;

/// A message stamp for `t` (the ROS clock).
pub fn stamp(t: WallTime) -> Time {
    Time::from_nanos((t.secs() * 1e9) as i64)
}

/// The time a message stamp says (s since the Unix epoch, the ROS clock).
pub fn wall_time(st: &Time) -> WallTime {
    WallTime(st.to_nanos() as f64 * 1e-9)
}

/// A header stamp; an unset (zero) stamp is replaced by `now` (the publisher did not set it,
/// so the receive time is the best estimate).
pub fn stamp_or(st: &Time, now: WallTime) -> WallTime {
    if st.sec == 0 && st.nanosec == 0 {
        now
    } else {
        wall_time(st)
    }
}

/// PoseStamped (lab frame, m) → [`Pose`]; NaN/inf and zero quaternions are errors.
pub fn pose_from_msg(m: &PoseStamped) -> Result<Pose, PoseError> {
    let p = &m.pose.position;
    let q = &m.pose.orientation;
    pose_from_parts([p.x, p.y, p.z], [q.x, q.y, q.z, q.w])
}

/// Level attitude with heading `yaw` (rad, CCW about +z).
pub fn quaternion_msg(yaw: f64) -> Quaternion {
    let [x, y, z, w] = quaternion_from_yaw(yaw);
    Quaternion { x, y, z, w }
}

/// [`Pose`] (lab ENU, m, yaw rad) → PoseStamped in frame `world` stamped `stamp`.
pub fn pose_to_msg(p: &Pose, stamp: Time) -> PoseStamped {
    PoseStamped {
        header: Header {
            stamp,
            frame_id: WORLD_FRAME_ID.to_owned(),
        },
        pose: msg::geometry_msgs::msg::Pose {
            position: Point {
                x: p.x,
                y: p.y,
                z: p.z,
            },
            orientation: quaternion_msg(p.yaw),
        },
    }
}

/// [`FrameMotion`] → anseroids_msgs/ModelFrame (frame `world`, stamped at `m.stamp`).
pub fn frame_to_msg(m: &FrameMotion<WallTime>, moving: bool) -> ModelFrame {
    ModelFrame {
        header: Header {
            stamp: stamp(m.stamp),
            frame_id: WORLD_FRAME_ID.to_owned(),
        },
        moving,
        theta_g: m.theta_g_rad,
        travelled: m.travelled_m,
        v_ref: m.v_ref_mps,
    }
}

/// anseroids_msgs/ModelFrame → [`FrameMotion`]; `None` for a non-finite field or an unset
/// stamp (the frame's position is only known at a time).
pub fn frame_from_msg(m: &ModelFrame) -> Option<FrameMotion<WallTime>> {
    let st = &m.header.stamp;
    if st.sec == 0 && st.nanosec == 0 {
        return None;
    }
    let f = FrameMotion {
        stamp: wall_time(st),
        theta_g_rad: m.theta_g,
        travelled_m: m.travelled,
        v_ref_mps: m.v_ref,
    };
    f.is_finite().then_some(f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unset_stamp_is_replaced_by_receive_time() {
        let now = WallTime(12.5);
        assert_eq!(stamp_or(&Time::default(), now), now);
        let t = Time {
            sec: 3,
            nanosec: 500_000_000,
        };
        assert_eq!(stamp_or(&t, now), WallTime(3.5));
        assert_eq!(stamp(WallTime(3.5)), t);
        // a measurement time before publication: the stamp moved back
        assert_eq!(stamp(WallTime(2.0) - 0.5).to_nanos(), 1_500_000_000);
    }

    #[test]
    fn a_pose_survives_a_round_trip_through_its_message() {
        let p = Pose {
            x: 1.0,
            y: -2.0,
            z: 0.5,
            yaw: 2.0,
        };
        let back = pose_from_msg(&pose_to_msg(&p, stamp(WallTime(1.0)))).expect("valid");
        assert!((back.yaw - p.yaw).abs() < 1e-12 && back.x == p.x && back.z == p.z);
    }

    #[test]
    fn a_nan_pose_message_is_an_error() {
        let mut m = PoseStamped::default();
        m.pose.orientation.w = 1.0;
        m.pose.position.x = f64::NAN;
        assert_eq!(pose_from_msg(&m), Err(PoseError::NonFinite));
    }

    #[test]
    fn a_model_frame_survives_the_wire_and_a_bad_one_is_refused() {
        let f = FrameMotion {
            stamp: WallTime(1_700_000_000.25),
            theta_g_rad: 0.1,
            travelled_m: 12.5,
            v_ref_mps: 0.42,
        };
        let m = frame_to_msg(&f, true);
        assert!(m.moving);
        let back = frame_from_msg(&m).expect("valid");
        assert!((back.stamp - f.stamp).abs() < 1e-6);
        assert_eq!((back.travelled_m, back.v_ref_mps), (12.5, 0.42));
        let nan = ModelFrame {
            v_ref: f64::NAN,
            ..m.clone()
        };
        assert_eq!(frame_from_msg(&nan), None);
        let unstamped = ModelFrame {
            header: Header::default(),
            ..m
        };
        assert_eq!(frame_from_msg(&unstamped), None);
    }
}
