//! `metadata.yaml` (rosbag2 `BagMetadata`), written in version 9 as ROS 2 Jazzy's
//! `rosbag2_storage` (`yaml.hpp`, `qos.cpp`) encodes it, and read for versions 4..=9.

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::qos::{parse_qos_profiles, profiles_node, TopicQos};
use crate::yaml::Node;
use crate::BagError;

/// Metadata version Jazzy writes (QoS policies as strings, profiles as a YAML list).
pub const METADATA_VERSION: u32 = 9;
/// Top-level key of `metadata.yaml`.
pub const TOP_KEY: &str = "rosbag2_bagfile_information";

/// One topic of a bag: rosbag2's `TopicInformation` (`topic_metadata` + `message_count`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    /// Topic name, e.g. `/cf1/cmd_vel`.
    pub name: String,
    /// Message type, `pkg/msg/Type`.
    pub type_name: String,
    /// Serialisation format; always `cdr` for bags this crate writes.
    pub serialization_format: String,
    /// QoS profiles offered by the recorded publishers.
    pub offered_qos_profiles: Vec<TopicQos>,
    /// `RIHS01_<sha256>` type hash, or empty when unknown.
    pub type_description_hash: String,
    /// Messages recorded on this topic.
    pub message_count: u64,
}

/// One storage file of a bag (`files` entry).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileInfo {
    /// File name relative to the bag folder.
    pub path: String,
    /// Earliest log time in this file, ns since the Unix epoch.
    pub starting_time_ns: u64,
    /// Latest minus earliest log time in this file, ns.
    pub duration_ns: u64,
    /// Messages in this file.
    pub message_count: u64,
}

/// Parsed `rosbag2_bagfile_information`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagMetadata {
    /// Metadata format version (this crate writes 9).
    pub version: u32,
    /// Storage plugin id (`mcap`).
    pub storage_identifier: String,
    /// Latest minus earliest log time over the bag, ns.
    pub duration_ns: u64,
    /// Earliest log time, ns since the Unix epoch (0 for an empty bag).
    pub starting_time_ns: u64,
    /// Total messages.
    pub message_count: u64,
    /// Topics with their per-topic counts.
    pub topics: Vec<TopicInfo>,
    /// rosbag2 file/message compression format; empty (MCAP chunk compression is not
    /// reported here, exactly as rosbag2_storage_mcap does).
    pub compression_format: String,
    /// rosbag2 compression mode; empty.
    pub compression_mode: String,
    /// Storage files relative to the bag folder.
    pub relative_file_paths: Vec<String>,
    /// Per-file information.
    pub files: Vec<FileInfo>,
    /// Free-form string key/values.
    pub custom_data: BTreeMap<String, String>,
    /// ROS distribution the bag claims (`jazzy`).
    pub ros_distro: String,
}

fn duration_node(ns: u64) -> Node {
    Node::map(vec![("nanoseconds", Node::uint(ns))])
}

fn time_node(ns: u64) -> Node {
    Node::map(vec![("nanoseconds_since_epoch", Node::uint(ns))])
}

impl BagMetadata {
    /// The `BagMetadata` map (what rosbag2 also stores as `serialized_metadata` in the
    /// MCAP `rosbag2` metadata record).
    pub(crate) fn to_node(&self) -> Node {
        let topics = self
            .topics
            .iter()
            .map(|t| {
                Node::map(vec![
                    (
                        "topic_metadata",
                        Node::map(vec![
                            ("name", Node::string(&t.name)),
                            ("type", Node::string(&t.type_name)),
                            (
                                "serialization_format",
                                Node::string(&t.serialization_format),
                            ),
                            (
                                "offered_qos_profiles",
                                profiles_node(&t.offered_qos_profiles),
                            ),
                            (
                                "type_description_hash",
                                Node::string(&t.type_description_hash),
                            ),
                        ]),
                    ),
                    ("message_count", Node::uint(t.message_count)),
                ])
            })
            .collect();
        let files = self
            .files
            .iter()
            .map(|f| {
                Node::map(vec![
                    ("path", Node::string(&f.path)),
                    ("starting_time", time_node(f.starting_time_ns)),
                    ("duration", duration_node(f.duration_ns)),
                    ("message_count", Node::uint(f.message_count)),
                ])
            })
            .collect();
        // yaml-cpp encodes an empty unordered_map as an undefined node, dumped as `~`.
        let custom_data = if self.custom_data.is_empty() {
            Node::Null
        } else {
            Node::Map(
                self.custom_data
                    .iter()
                    .map(|(k, v)| (k.clone(), Node::string(v)))
                    .collect(),
            )
        };
        Node::map(vec![
            ("version", Node::uint(u64::from(self.version))),
            ("storage_identifier", Node::string(&self.storage_identifier)),
            ("duration", duration_node(self.duration_ns)),
            ("starting_time", time_node(self.starting_time_ns)),
            ("message_count", Node::uint(self.message_count)),
            ("topics_with_message_count", Node::Seq(topics)),
            ("compression_format", Node::string(&self.compression_format)),
            ("compression_mode", Node::string(&self.compression_mode)),
            (
                "relative_file_paths",
                Node::Seq(
                    self.relative_file_paths
                        .iter()
                        .map(|p| Node::string(p))
                        .collect(),
                ),
            ),
            ("files", Node::Seq(files)),
            ("custom_data", custom_data),
            ("ros_distro", Node::string(&self.ros_distro)),
        ])
    }

    /// Full `metadata.yaml` text (with the `rosbag2_bagfile_information` wrapper).
    pub fn to_yaml(&self) -> String {
        let mut text = Node::Map(vec![(TOP_KEY.to_owned(), self.to_node())]).dump_document();
        text.push('\n');
        text
    }

    /// The inner map only, as rosbag2 stores it in the MCAP `rosbag2` metadata record.
    pub fn to_serialized_metadata(&self) -> String {
        self.to_node().dump_document()
    }

    /// Parses `metadata.yaml` text (versions 4..=9).
    pub fn from_yaml(text: &str) -> Result<BagMetadata, BagError> {
        let file: RawFile = serde_yaml_ng::from_str(text).map_err(BagError::MetadataYaml)?;
        let raw = file.rosbag2_bagfile_information;
        if raw.version > METADATA_VERSION {
            return Err(BagError::UnsupportedVersion(raw.version));
        }
        let topics = raw
            .topics_with_message_count
            .into_iter()
            .map(|t| TopicInfo {
                name: t.topic_metadata.name,
                type_name: t.topic_metadata.type_name,
                serialization_format: t.topic_metadata.serialization_format,
                offered_qos_profiles: parse_qos_profiles(&t.topic_metadata.offered_qos_profiles),
                type_description_hash: t.topic_metadata.type_description_hash,
                message_count: t.message_count,
            })
            .collect();
        Ok(BagMetadata {
            version: raw.version,
            storage_identifier: raw.storage_identifier,
            duration_ns: raw.duration.nanoseconds,
            starting_time_ns: raw.starting_time.nanoseconds_since_epoch,
            message_count: raw.message_count,
            topics,
            compression_format: raw.compression_format,
            compression_mode: raw.compression_mode,
            relative_file_paths: raw.relative_file_paths,
            files: raw
                .files
                .into_iter()
                .map(|f| FileInfo {
                    path: f.path,
                    starting_time_ns: f.starting_time.nanoseconds_since_epoch,
                    duration_ns: f.duration.nanoseconds,
                    message_count: f.message_count,
                })
                .collect(),
            custom_data: raw.custom_data.unwrap_or_default(),
            ros_distro: raw.ros_distro,
        })
    }
}

// Serde mirror of the file. Lenient on purpose (no deny_unknown_fields): this parses
// files written by other tools and future rosbag2 versions, not our own config.
#[derive(Deserialize)]
struct RawFile {
    rosbag2_bagfile_information: RawMetadata,
}

#[derive(Deserialize)]
struct RawDuration {
    nanoseconds: u64,
}

#[derive(Deserialize)]
struct RawTime {
    nanoseconds_since_epoch: u64,
}

#[derive(Deserialize)]
struct RawTopicMetadata {
    name: String,
    #[serde(rename = "type")]
    type_name: String,
    serialization_format: String,
    #[serde(default)]
    offered_qos_profiles: serde_yaml_ng::Value,
    #[serde(default)]
    type_description_hash: String,
}

#[derive(Deserialize)]
struct RawTopic {
    topic_metadata: RawTopicMetadata,
    message_count: u64,
}

#[derive(Deserialize)]
struct RawFileInfo {
    path: String,
    starting_time: RawTime,
    duration: RawDuration,
    message_count: u64,
}

#[derive(Deserialize)]
struct RawMetadata {
    version: u32,
    storage_identifier: String,
    duration: RawDuration,
    starting_time: RawTime,
    message_count: u64,
    #[serde(default)]
    topics_with_message_count: Vec<RawTopic>,
    #[serde(default)]
    compression_format: String,
    #[serde(default)]
    compression_mode: String,
    relative_file_paths: Vec<String>,
    #[serde(default)]
    files: Vec<RawFileInfo>,
    #[serde(default)]
    custom_data: Option<BTreeMap<String, String>>,
    #[serde(default)]
    ros_distro: String,
}
