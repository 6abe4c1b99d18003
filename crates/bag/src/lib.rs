//! Pure-Rust rosbag2 bags with MCAP storage, readable by `ros2 bag`, Foxglove and the
//! Python `rosbags` package.
//!
//! A bag is a folder holding `<dirname>_0.mcap` and `metadata.yaml`, laid out as ROS 2
//! Jazzy's `rosbag2_storage_mcap` and `rosbag2_storage` write them:
//!
//! * MCAP profile `ros2`; one schema per type (encoding `ros2msg`, name `pkg/msg/Type`,
//!   data = full definition text, see [`ros2msg_full_text`]); one channel per topic
//!   (message encoding `cdr`, channel metadata `offered_qos_profiles` = the YAML string of
//!   `serialize_rclcpp_qos_vector`, and `topic_type_hash`); a `rosbag2` metadata record
//!   with `serialized_metadata`; chunked, zstd by default; full summary.
//! * `metadata.yaml` version 9 (`rosbag2_bagfile_information`), with QoS profiles as a
//!   YAML list whose policies are lower-case names.
//!
//! Times are `u64` nanoseconds since the Unix epoch (ROS time); durations in ns.
//!
//! ```no_run
//! use bag::{BagWriter, TopicQos, WriterOptions};
//! # fn main() -> Result<(), bag::BagError> {
//! let mut bag = BagWriter::create("flight_01".as_ref(), WriterOptions::default())?;
//! let t = bag.add_topic("/cf1/cmd_vel", "geometry_msgs/msg/Twist", "...", TopicQos::default())?;
//! bag.write(t, 1_700_000_000_000_000_000, 1_700_000_000_000_000_000, &[0, 1, 0, 0])?;
//! let summary = bag.finish()?;
//! # Ok(()) }
//! ```

mod cdr;
mod metadata;
mod msgdef;
mod qos;
mod reader;
mod writer;
mod yaml;

use std::path::{Path, PathBuf};

pub use cdr::{decode, encode, CdrError, CDR_BE_HEADER, CDR_LE_HEADER};
pub use metadata::{BagMetadata, FileInfo, TopicInfo, METADATA_VERSION};
pub use msgdef::{ros2msg_full_text, DEFINITION_SEPARATOR};
pub use qos::{
    parse_qos_profiles, serialize_qos_profiles, QosDurability, QosDuration, QosHistory,
    QosLiveliness, QosReliability, TopicQos,
};
pub use reader::{BagMessage, BagReader, McapStats, Messages, MAX_CHUNK_UNCOMPRESSED_BYTES};
pub use writer::{BagSummary, BagWriter, ChunkCompression, TopicId, WriterOptions};

/// Errors of bag writing and reading.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// File-system error on `path`.
    #[error("{path}: {source}")]
    Io {
        /// File or folder concerned.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The bag folder exists and is not empty.
    #[error("bag folder {0} exists and is not empty")]
    DirectoryNotEmpty(PathBuf),
    /// The path has no usable final component to name the bag after.
    #[error("invalid bag path {0}")]
    InvalidPath(PathBuf),
    /// Empty topic name.
    #[error("invalid topic name {0:?}")]
    InvalidTopicName(String),
    /// Type name not of the form `pkg/msg/Type`.
    #[error("invalid message type name {0:?} (expected pkg/msg/Type)")]
    InvalidTypeName(String),
    /// A topic was added twice with different types.
    #[error("topic {topic} already has type {existing}, cannot add it as {requested}")]
    TopicTypeConflict {
        /// Topic name.
        topic: String,
        /// Type it was first added with.
        existing: String,
        /// Type of the rejected call.
        requested: String,
    },
    /// A [`TopicId`] not issued by this writer.
    #[error("unknown topic id {0}")]
    UnknownTopic(u32),
    /// More topics than MCAP channel ids.
    #[error("too many topics")]
    TooManyTopics,
    /// The writer was already finished.
    #[error("bag writer already finished")]
    Finished,
    /// Error from the MCAP writer.
    #[error("mcap: {0}")]
    Mcap(#[from] mcap::McapError),
    /// An MCAP file that does not parse.
    #[error("corrupt MCAP file {file}: {source}")]
    CorruptMcap {
        /// File name inside the bag.
        file: String,
        /// Parser error.
        source: mcap::McapError,
    },
    /// A chunk header whose declared size is implausible (corruption).
    #[error("MCAP file {file}: chunk declares {uncompressed_size} uncompressed bytes")]
    ImplausibleChunk {
        /// File name inside the bag.
        file: String,
        /// Declared uncompressed size, bytes.
        uncompressed_size: u64,
    },
    /// An MCAP without summary/statistics (e.g. the recorder was killed).
    #[error("MCAP file {0} has no summary statistics")]
    MissingSummary(String),
    /// metadata.yaml does not parse as rosbag2 metadata.
    #[error("metadata.yaml: {0}")]
    MetadataYaml(serde_yaml_ng::Error),
    /// Metadata version newer than 9.
    #[error("unsupported rosbag2 metadata version {0}")]
    UnsupportedVersion(u32),
    /// Storage other than MCAP (e.g. sqlite3).
    #[error("unsupported storage {0:?} (only mcap)")]
    UnsupportedStorage(String),
    /// rosbag2 file/message compression.
    #[error("unsupported rosbag2 compression mode {0:?}")]
    UnsupportedCompression(String),
}

impl BagError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> BagError {
        BagError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
