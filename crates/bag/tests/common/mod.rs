//! Test message types mirroring real ROS 2 Jazzy definitions, with their `.msg` text.
#![allow(dead_code)]

use serde::{Deserialize, Serialize};

pub const VECTOR3_MSG: &str = "# This represents a vector in free space.\n\n\
float64 x\nfloat64 y\nfloat64 z\n";
pub const TWIST_MSG: &str =
    "# This expresses velocity in free space broken into its linear and angular parts.\n\n\
Vector3  linear\nVector3  angular\n";
pub const TIME_MSG: &str = "# This message communicates ROS Time defined here:\n\
# https://design.ros2.org/articles/clock_and_time.html\n\n\
# The seconds component, valid over all int32 values.\nint32 sec\n\n\
# The nanoseconds component, valid in the range [0, 1e9).\nuint32 nanosec\n";
pub const HEADER_MSG: &str = "# Standard metadata for higher-level stamped data types.\n\n\
# Two-integer timestamp that is expressed as seconds and nanoseconds.\n\
builtin_interfaces/Time stamp\n\n\
# Transform frame with which this data is associated.\nstring frame_id\n";

pub fn twist_definition() -> String {
    bag::ros2msg_full_text(TWIST_MSG, &[("geometry_msgs/Vector3", VECTOR3_MSG)])
}

pub fn header_definition() -> String {
    bag::ros2msg_full_text(HEADER_MSG, &[("builtin_interfaces/Time", TIME_MSG)])
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// geometry_msgs/msg/Twist: linear m/s, angular rad/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}

/// builtin_interfaces/msg/Time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

/// std_msgs/msg/Header.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}
