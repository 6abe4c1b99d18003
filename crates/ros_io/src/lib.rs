//! Thin typed layer over `ros2-client` 0.12 (RustDDS) for the anseroids nodes.
//!
//! This is the only crate that touches `ros2-client` (it is not re-exported). A process has
//! one DDS participant: its one [`RosNode`]'s, or, composed ([`share_one_participant`]), the
//! one all its nodes share.
//! It adds what ros2-client leaves to the caller:
//! - `ROS_DOMAIN_ID` handling ([`domain_id_from_env`]; ros2-client itself always uses 0),
//! - a background thread running the node's discovery spinner (without it rclpy never sees
//!   our node's graph information and `wait_for_*` never resolve),
//! - QoS profiles that interoperate with rclpy ([`qos`]),
//! - typed [`Publisher`]/[`Subscription`]/[`ServiceClient`]/[`ServiceServer`] over the
//!   generated [`msg`] types, with non-blocking receive and bounded waits,
//! - a [`Waiter`] that blocks until any of several subscriptions has data or a deadline
//!   passes, so a node acts on an input as soon as it arrives instead of on a fixed tick,
//! - [`RosNode::build`]: endpoint creation that survives the RustDDS discovery deadlock
//!   (documented there) by starting over on a fresh participant,
//! - graph discovery from that same participant ([`RosNode::discovered_writers`]), which
//!   [`PoseInputs`] uses to subscribe drones that appear later.
//!
//! Modules by endpoint kind: [`node`] (node, start-up stall guard), [`pubsub`], [`service`],
//! [`waiter`], [`graph`], [`clock`] (`/clock`, sim time); plus [`qos`], [`convert`] (messages ↔ `fleet` types),
//! [`pose_inputs`] and [`stats`] (DDS samples taken per process).
//!
//! ```no_run
//! use msg::geometry_msgs::msg::{PoseStamped, Twist};
//! use ros_io::{qos, RosNode};
//! # fn main() -> Result<(), ros_io::RosError> {
//! let mut node = RosNode::new("/cf1", "anseroid")?; // domain from ROS_DOMAIN_ID
//! let poses = node.subscription::<PoseStamped>("pose", &qos::reliable(10))?; // /cf1/pose
//! let cmd = node.publisher::<Twist>("/cf1/cmd_vel", &qos::reliable(10))?;
//! for rx in poses.try_recv_all()? {
//!     let _ = rx.message.pose.position.x;
//! }
//! cmd.publish(Twist::default())?;
//! # Ok(()) }
//! ```

pub mod clock;
pub mod convert;
pub mod domain;
pub mod error;
pub mod graph;
pub mod node;
pub mod parameters;
pub mod pose_inputs;
pub mod pose_view;
pub mod pubsub;
pub mod qos;
pub mod ros_args;
pub mod rosout;
pub mod service;
pub mod stats;
pub mod tf;
pub mod waiter;

pub use domain::{domain_id_from_env, parse_domain_id, MAX_DOMAIN_ID};
pub use error::{exit_transport_dead, RosError, EXIT_STARTUP_STALLED, EXIT_TRANSPORT_DEAD};
pub use graph::DiscoveredWriter;
pub use node::{build_node, composed, share_one_participant, RosNode, StallGuard};
pub use parameters::load_fleet;
pub use pose_inputs::{pose_topic_id, PoseArrival, PoseInputs, POSE_WAIT_KEY};
pub use pubsub::{Publisher, Received, Subscription, Wire, MAX_DRAIN};
pub use ros_args::{RosArgs, RosArgsError};
pub use service::{RequestId, ServiceClient, ServiceServer, ServiceStyle};
pub use waiter::{Registrar, Waiter};
