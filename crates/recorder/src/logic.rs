//! Recorder logic without DDS: typed messages in, rosbag2 (MCAP) folder out.
//!
//! [`Recorder::record`] re-serialises a message to CDR and writes it with log time = the
//! receive time and publish time = the message's header stamp (else the DDS source time,
//! else the receive time), all ns since the Unix epoch. [`Recorder::tick`] closes the current
//! MCAP chunk every `flush_period_s` so a crash (SIGKILL, power loss) loses at most that much.

use node_kit::MonoTime;
use std::collections::HashMap;
use std::path::Path;

use bag::{BagError, BagSummary, BagWriter, TopicId, TopicQos, WriterOptions};
use msg::anseroids_msgs::msg::{ControllerStatus, DroneHealth, ModelFrame, WakeField};
use msg::crazyflie_interfaces::msg::{FullState, VelocityWorld};
use msg::geometry_msgs::msg::{PoseStamped, Twist};
use msg::motion_capture_tracking_interfaces::msg::NamedPoseArray;
use msg::std_msgs::msg::Header;
use msg::tf2_msgs::msg::TFMessage;
use msg::RosMessage;

/// Errors of the recorder logic.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    /// Bag writing failed.
    #[error("bag: {0}")]
    Bag(#[from] BagError),
    /// A message could not be serialised to CDR.
    #[error("{topic}: cannot serialise to CDR: {reason}")]
    Serialise {
        /// Topic of the message.
        topic: String,
        /// Serializer message.
        reason: String,
    },
    /// The recorder was already finished.
    #[error("recorder already finished")]
    Finished,
}

/// A message type as a bag records it: `pkg/msg/Type`, its full `ros2msg` schema and its
/// REP-2011 `RIHS01_…` hash (`ros2 bag info` and rosbag2's type checks read it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MsgType {
    /// `pkg/msg/Type`.
    pub name: &'static str,
    /// Full `ros2msg` schema text.
    pub definition: &'static str,
    /// `RIHS01_<sha256>`.
    pub hash: &'static str,
}

impl MsgType {
    /// The type of the generated message `T`.
    pub fn of<T: RosMessage>() -> Self {
        Self {
            name: T::TYPE_NAME,
            definition: T::definition(),
            hash: T::TYPE_HASH,
        }
    }
}

/// The per-drone topics of the suite (see the ROS contract's topic table).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SuiteTopic {
    /// `/<id>/pose`, geometry_msgs/PoseStamped, lab ENU (m, quaternion yaw), 100 Hz.
    Pose,
    /// `/<id>/wake`, anseroids_msgs/WakeField, model plane.
    Wake,
    /// `/<id>/cmd_vel`, geometry_msgs/Twist (linear.x m/s, angular.z rad/s CCW+).
    CmdVel,
    /// `/<id>/controller_status`, anseroids_msgs/ControllerStatus.
    Status,
    /// `/<id>/cmd_velocity_world`, crazyflie_interfaces/VelocityWorld (m/s, yaw rate deg/s).
    CmdVelocityWorld,
    /// `/<id>/cmd_full_state`, crazyflie_interfaces/FullState (m, m/s, yaw quaternion, rad/s).
    CmdFullState,
    /// `/<id>/health`, anseroids_msgs/DroneHealth, 10 Hz.
    Health,
}

impl SuiteTopic {
    /// Every suite topic, in the order they are added to a bag.
    pub const ALL: [SuiteTopic; 7] = [
        SuiteTopic::Pose,
        SuiteTopic::Wake,
        SuiteTopic::CmdVel,
        SuiteTopic::Status,
        SuiteTopic::CmdVelocityWorld,
        SuiteTopic::CmdFullState,
        SuiteTopic::Health,
    ];

    /// Last name segment, e.g. `"pose"`.
    pub fn suffix(self) -> &'static str {
        match self {
            SuiteTopic::Pose => "pose",
            SuiteTopic::Wake => "wake",
            SuiteTopic::CmdVel => "cmd_vel",
            SuiteTopic::Status => "controller_status",
            SuiteTopic::CmdVelocityWorld => "cmd_velocity_world",
            SuiteTopic::CmdFullState => "cmd_full_state",
            SuiteTopic::Health => "health",
        }
    }

    /// Full topic name of drone `id`, e.g. `/cf1/pose`.
    pub fn topic(self, id: &str) -> String {
        format!("/{id}/{}", self.suffix())
    }

    /// ROS type name, `pkg/msg/Type`.
    pub fn type_name(self) -> &'static str {
        self.msg_type().name
    }

    /// Full `ros2msg` schema text stored in the bag.
    pub fn definition(self) -> &'static str {
        self.msg_type().definition
    }

    /// The message type: name, schema and RIHS01 hash as the bag stores them.
    pub fn msg_type(self) -> MsgType {
        match self {
            SuiteTopic::Pose => MsgType::of::<PoseStamped>(),
            SuiteTopic::Wake => MsgType::of::<WakeField>(),
            SuiteTopic::CmdVel => MsgType::of::<Twist>(),
            SuiteTopic::Status => MsgType::of::<ControllerStatus>(),
            SuiteTopic::CmdVelocityWorld => MsgType::of::<VelocityWorld>(),
            SuiteTopic::CmdFullState => MsgType::of::<FullState>(),
            SuiteTopic::Health => MsgType::of::<DroneHealth>(),
        }
    }

    /// QoS the recorder subscribes with: best effort for poses (matches any publisher,
    /// including mocap and crazyswarm2), reliable for everything else (suite publishers
    /// are all reliable, and reliable keeps the bag complete).
    pub fn best_effort_subscription(self) -> bool {
        matches!(self, SuiteTopic::Pose)
    }

    /// QoS stored as the topic's offered profile (what `ros2 bag play` re-offers): every
    /// suite publisher is `reliable(10)` (keep last 10, reliable, volatile).
    pub fn offered_qos(self) -> TopicQos {
        TopicQos::default()
    }
}

/// A message's header stamp, if its type has a header.
pub trait Stamped {
    /// Header stamp, ns since the Unix epoch; `None` without a header or with a stamp ≤ 0.
    fn stamp_ns(&self) -> Option<u64>;
}

fn header_ns(h: &Header) -> Option<u64> {
    u64::try_from(h.stamp.to_nanos()).ok().filter(|&n| n > 0)
}

macro_rules! stamped_by_header {
    ($($t:ty),*) => {$(
        impl Stamped for $t {
            fn stamp_ns(&self) -> Option<u64> {
                header_ns(&self.header)
            }
        }
    )*};
}
stamped_by_header!(
    PoseStamped,
    WakeField,
    ControllerStatus,
    VelocityWorld,
    FullState,
    DroneHealth,
    ModelFrame,
    NamedPoseArray
);

/// A TF message's stamp: its first transform's (tf2_ros sends one time per message).
impl Stamped for TFMessage {
    fn stamp_ns(&self) -> Option<u64> {
        self.transforms.first().and_then(|t| header_ns(&t.header))
    }
}

impl Stamped for Twist {
    fn stamp_ns(&self) -> Option<u64> {
        None
    }
}

/// Options of [`Recorder::create`].
#[derive(Debug, Clone)]
pub struct RecorderOptions {
    /// Close the current MCAP chunk at least this often, s (bounds what a crash loses).
    pub flush_period_s: f64,
    /// Bag writer options (compression, chunk size).
    pub writer: WriterOptions,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        Self {
            flush_period_s: 1.0,
            writer: WriterOptions::default(),
        }
    }
}

/// Writes suite messages into one bag folder.
pub struct Recorder {
    writer: Option<BagWriter>,
    topics: HashMap<String, TopicId>,
    flush_period_s: f64,
    /// Node-clock time of the last flush, s (`None` before the first tick).
    last_flush: Option<MonoTime>,
    flushes: u64,
}

impl Recorder {
    /// Creates the bag folder `dir` (absent or empty) and adds every suite topic of every
    /// drone in `ids`, so the bag lists them even if a topic never publishes.
    pub fn create(
        dir: &Path,
        ids: &[String],
        options: RecorderOptions,
    ) -> Result<Self, RecorderError> {
        let writer = BagWriter::create(dir, options.writer)?;
        let mut r = Self {
            writer: Some(writer),
            topics: HashMap::new(),
            flush_period_s: options.flush_period_s,
            last_flush: None,
            flushes: 0,
        };
        r.topic_id(
            fleet::MODEL_FRAME_TOPIC,
            MsgType::of::<ModelFrame>(),
            TopicQos::default(),
        )?;
        for id in ids {
            r.add_drone(id)?;
        }
        Ok(r)
    }

    /// Adds the motion capture's `/poses` (motion_capture_tracking_interfaces/NamedPoseArray,
    /// every drone's pose by name; `fleet.pose_source: mocap`), idempotent.
    pub fn add_mocap(&mut self) -> Result<(), RecorderError> {
        self.topic_id(
            fleet::MOCAP_POSES_TOPIC,
            MsgType::of::<NamedPoseArray>(),
            TopicQos::default(),
        )?;
        Ok(())
    }

    /// Adds `/tf` (tf2_msgs/TFMessage: every drone's world → `<id>`; `fleet.pose_source: tf`),
    /// idempotent.
    pub fn add_tf(&mut self) -> Result<(), RecorderError> {
        self.topic_id(
            fleet::pose_source::TF_TOPIC,
            MsgType::of::<TFMessage>(),
            TopicQos::default(),
        )?;
        Ok(())
    }

    /// Adds the six suite topics of drone `id` (idempotent).
    pub fn add_drone(&mut self, id: &str) -> Result<(), RecorderError> {
        for t in SuiteTopic::ALL {
            self.topic_id(&t.topic(id), t.msg_type(), t.offered_qos())?;
        }
        Ok(())
    }

    fn topic_id(
        &mut self,
        topic: &str,
        ty: MsgType,
        qos: TopicQos,
    ) -> Result<TopicId, RecorderError> {
        if let Some(&id) = self.topics.get(topic) {
            return Ok(id);
        }
        let w = self.writer.as_mut().ok_or(RecorderError::Finished)?;
        let id = w.add_topic_with_hash(topic, ty.name, ty.definition, qos, ty.hash)?;
        self.topics.insert(topic.to_owned(), id);
        Ok(id)
    }

    /// Records `msg` received on `topic` at `recv_ns` (ns since the Unix epoch). Publish
    /// time: header stamp, else `source_ns` (DDS source timestamp), else `recv_ns`. A topic
    /// not added yet is added with `T`'s type.
    pub fn record<T: RosMessage + Stamped>(
        &mut self,
        topic: &str,
        msg: &T,
        recv_ns: u64,
        source_ns: Option<u64>,
    ) -> Result<(), RecorderError> {
        let id = self.topic_id(topic, MsgType::of::<T>(), TopicQos::default())?;
        let cdr = msg::cdr::to_vec(msg).map_err(|e| RecorderError::Serialise {
            topic: topic.to_owned(),
            reason: e.to_string(),
        })?;
        let pub_ns = msg.stamp_ns().or(source_ns).unwrap_or(recv_ns);
        let w = self.writer.as_mut().ok_or(RecorderError::Finished)?;
        w.write(id, recv_ns, pub_ns, &cdr)?;
        Ok(())
    }

    /// Periodic work at node time `now`: flushes when `flush_period_s` has passed since the
    /// last flush. Returns whether it flushed.
    pub fn tick(&mut self, now: MonoTime) -> Result<bool, RecorderError> {
        match self.last_flush {
            None => {
                self.last_flush = Some(now);
                Ok(false)
            }
            Some(t) if now - t >= self.flush_period_s => {
                self.last_flush = Some(now);
                let w = self.writer.as_mut().ok_or(RecorderError::Finished)?;
                w.flush()?;
                self.flushes += 1;
                Ok(true)
            }
            Some(_) => Ok(false),
        }
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.writer.as_ref().map_or(0, |w| w.message_count())
    }

    /// Flushes done by [`tick`](Self::tick).
    pub fn flushes(&self) -> u64 {
        self.flushes
    }

    /// Writes the MCAP summary and metadata.yaml.
    pub fn finish(mut self) -> Result<BagSummary, RecorderError> {
        let w = self.writer.take().ok_or(RecorderError::Finished)?;
        Ok(w.finish()?)
    }
}

#[cfg(test)]
mod tests;
