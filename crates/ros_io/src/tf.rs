//! TF both ways, over `/tf` (tf2_msgs/TFMessage) as tf2_ros carries it, with no tf2 library:
//! the transforms `world → <id>` that crazyswarm2's servers and its simulator broadcast are a
//! pose source (`fleet.pose_source: tf`, read by [`crate::PoseInputs`]), and the suite
//! broadcasts its own frames with [`TfBroadcaster`] (the moving `model` frame; with the mock
//! fleet, `world → <id>` as a server would).
//!
//! QoS: tf2_ros's `TransformBroadcaster` writes RELIABLE / VOLATILE / KEEP_LAST 100 and
//! `TransformListener` reads the same; ours write [`qos::reliable`]`(100)` and read
//! best effort ([`qos::sensor_data`]`(100)`), which matches reliable and best-effort writers.

use fleet::geometry::MODEL_FRAME_ID;
use fleet::{FrameMotion, LabFrame};
use msg::geometry_msgs::msg::{
    Point, Pose, PoseStamped, Quaternion, Transform, TransformStamped, Vector3,
};
use msg::std_msgs::msg::Header;
use msg::tf2_msgs::msg::TFMessage;
use timebase::WallTime;

use crate::convert::{quaternion_msg, stamp};
use crate::{qos, Publisher, RosError, RosNode};

/// The dynamic transforms topic.
pub const TF_TOPIC: &str = fleet::pose_source::TF_TOPIC;

/// QoS a tf2_ros broadcaster writes with (and we write with).
pub fn tf_writer_qos() -> qos::QosProfile {
    qos::reliable(100)
}

/// QoS we read `/tf` with: best effort matches every writer.
pub fn tf_reader_qos() -> qos::QosProfile {
    qos::sensor_data(100)
}

/// One transform `parent → child`: `translation` (m) and `rotation` (x, y, z, w) of the
/// child frame in the parent frame, at `stamp` (the ROS clock).
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub parent: String,
    pub child: String,
    pub stamp: WallTime,
    pub translation: [f64; 3],
    pub rotation: [f64; 4],
}

impl Frame {
    /// As tf2_msgs carries it.
    pub fn to_msg(&self) -> TransformStamped {
        let [x, y, z] = self.translation;
        let [qx, qy, qz, qw] = self.rotation;
        TransformStamped {
            header: Header {
                stamp: stamp(self.stamp),
                frame_id: self.parent.clone(),
            },
            child_frame_id: self.child.clone(),
            transform: Transform {
                translation: Vector3 { x, y, z },
                rotation: Quaternion {
                    x: qx,
                    y: qy,
                    z: qz,
                    w: qw,
                },
            },
        }
    }
}

/// `world → model` at `t`: the model plane's origin and axes in the lab (the static `lab`
/// transform, then the distance the moving frame has travelled along θ_g). One model metre is
/// `lab.scale` lab metres, which a rigid transform cannot say: the frame is exact at scale 1,
/// and its origin and axes are right at any scale.
pub fn model_frame(lab: &LabFrame, motion: &FrameMotion<WallTime>, t: WallTime) -> Frame {
    let (x, y) = lab.model_to_lab_xy_at(0.0, 0.0, motion, t);
    let q = quaternion_msg(lab.model_to_lab_heading(0.0));
    Frame {
        parent: fleet::geometry::WORLD_FRAME_ID.to_owned(),
        child: MODEL_FRAME_ID.to_owned(),
        stamp: t,
        translation: [x, y, 0.0],
        rotation: [q.x, q.y, q.z, q.w],
    }
}

/// Each transform of `msg` as the pose of its child frame in its parent frame: (child frame
/// id, the pose as `/<child>/pose` would carry it, header = the transform's).
pub fn poses_of(msg: &TFMessage) -> impl Iterator<Item = (&str, PoseStamped)> + '_ {
    msg.transforms.iter().map(|t| {
        let (p, q) = (&t.transform.translation, &t.transform.rotation);
        let pose = PoseStamped {
            header: t.header.clone(),
            pose: Pose {
                position: Point {
                    x: p.x,
                    y: p.y,
                    z: p.z,
                },
                orientation: q.clone(),
            },
        };
        (t.child_frame_id.as_str(), pose)
    })
}

/// A `/tf` writer.
pub struct TfBroadcaster {
    publisher: Publisher<TFMessage>,
}

impl TfBroadcaster {
    /// Creates the `/tf` publisher on `node`.
    pub fn new(node: &mut RosNode) -> Result<Self, RosError> {
        Ok(Self {
            publisher: node.publisher::<TFMessage>(TF_TOPIC, &tf_writer_qos())?,
        })
    }

    /// Sends `frames` in one message (as tf2_ros's `sendTransform(list)` does).
    pub fn send(&self, frames: &[Frame]) -> Result<(), RosError> {
        if frames.is_empty() {
            return Ok(());
        }
        self.publisher.publish(TFMessage {
            transforms: frames.iter().map(Frame::to_msg).collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_model_frame_moves_with_the_treadmill() {
        let lab = LabFrame {
            origin_x_m: 1.0,
            origin_y_m: 2.0,
            heading_rad: std::f64::consts::FRAC_PI_2,
            scale: 1.0,
        };
        let still = FrameMotion::still();
        let f = model_frame(&lab, &still, WallTime(10.0));
        assert_eq!((f.parent.as_str(), f.child.as_str()), ("world", "model"));
        assert!((f.translation[0] - 1.0).abs() < 1e-12 && (f.translation[1] - 2.0).abs() < 1e-12);
        // yaw 90°: (0, 0, sin 45°, cos 45°)
        assert!((f.rotation[2] - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12);
        let msg = f.to_msg();
        assert_eq!(msg.header.frame_id, "world");
        assert_eq!(msg.header.stamp.sec, 10);
    }
}
