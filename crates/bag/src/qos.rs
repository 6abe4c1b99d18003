//! Offered QoS profiles as rosbag2 stores them (metadata version 9: policy names as
//! lower-case strings, durations as `{sec, nsec}`).

use crate::yaml::Node;

/// `sec` of `RMW_DURATION_INFINITE` (= i64::MAX ns), as Jazzy writes it.
const INFINITE_SEC: u64 = 9_223_372_036;
/// `nsec` of `RMW_DURATION_INFINITE`.
const INFINITE_NSEC: u64 = 854_775_807;

/// A QoS duration (deadline, lifespan, lease) as rmw's `rmw_time_t`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct QosDuration {
    /// Whole seconds, s.
    pub sec: u64,
    /// Additional nanoseconds, ns (rmw does not normalise this below 1e9).
    pub nsec: u64,
}

impl QosDuration {
    /// `RMW_DURATION_INFINITE`, what a default publisher offers and what Jazzy records.
    pub const INFINITE: QosDuration = QosDuration {
        sec: INFINITE_SEC,
        nsec: INFINITE_NSEC,
    };
    /// `RMW_DURATION_UNSPECIFIED` (0 s): "use the middleware default".
    pub const UNSPECIFIED: QosDuration = QosDuration { sec: 0, nsec: 0 };

    fn to_node(self) -> Node {
        Node::map(vec![
            ("sec", Node::uint(self.sec)),
            ("nsec", Node::uint(self.nsec)),
        ])
    }
}

macro_rules! policy_enum {
    ($(#[$m:meta])* $name:ident { $($(#[$vm:meta])* $var:ident => $s:literal),* $(,)? }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum $name { $($(#[$vm])* $var),* }
        impl $name {
            /// The string `rmw_qos_*_policy_to_str` gives, which metadata v9 stores.
            pub fn as_str(self) -> &'static str {
                match self { $($name::$var => $s),* }
            }
            /// Inverse of [`Self::as_str`]; also accepts the v8 integer encoding.
            /// Anything else maps to `Unknown`, as rosbag2 and `rosbags` do.
            pub fn parse(value: &serde_yaml_ng::Value) -> Self {
                if let Some(s) = value.as_str() {
                    let lower = s.to_ascii_lowercase();
                    $(if lower == $s { return $name::$var; })*
                    return $name::Unknown;
                }
                if let Some(i) = value.as_u64() {
                    return Self::from_index(i);
                }
                $name::Unknown
            }
        }
    };
}

policy_enum!(
    /// History policy (`rmw_qos_history_policy_t`).
    QosHistory {
        /// Middleware default.
        SystemDefault => "system_default",
        /// Keep the last `depth` samples.
        KeepLast => "keep_last",
        /// Keep all samples.
        KeepAll => "keep_all",
        /// Not known (rmw reports this for remote endpoints).
        Unknown => "unknown",
    }
);

impl QosHistory {
    fn from_index(i: u64) -> Self {
        match i {
            0 => Self::SystemDefault,
            1 => Self::KeepLast,
            2 => Self::KeepAll,
            _ => Self::Unknown,
        }
    }
}

policy_enum!(
    /// Reliability policy (`rmw_qos_reliability_policy_t`).
    QosReliability {
        /// Middleware default.
        SystemDefault => "system_default",
        /// Retransmit until acknowledged.
        Reliable => "reliable",
        /// Fire and forget.
        BestEffort => "best_effort",
        /// Not known.
        Unknown => "unknown",
        /// Match the majority of endpoints (Jazzy and later).
        BestAvailable => "best_available",
    }
);

impl QosReliability {
    fn from_index(i: u64) -> Self {
        match i {
            0 => Self::SystemDefault,
            1 => Self::Reliable,
            2 => Self::BestEffort,
            4 => Self::BestAvailable,
            _ => Self::Unknown,
        }
    }
}

policy_enum!(
    /// Durability policy (`rmw_qos_durability_policy_t`).
    QosDurability {
        /// Middleware default.
        SystemDefault => "system_default",
        /// Late joiners get the last samples ("latched").
        TransientLocal => "transient_local",
        /// No replay for late joiners.
        Volatile => "volatile",
        /// Not known.
        Unknown => "unknown",
        /// Match the majority of endpoints (Jazzy and later).
        BestAvailable => "best_available",
    }
);

impl QosDurability {
    fn from_index(i: u64) -> Self {
        match i {
            0 => Self::SystemDefault,
            1 => Self::TransientLocal,
            2 => Self::Volatile,
            4 => Self::BestAvailable,
            _ => Self::Unknown,
        }
    }
}

policy_enum!(
    /// Liveliness policy (`rmw_qos_liveliness_policy_t`).
    QosLiveliness {
        /// Middleware default.
        SystemDefault => "system_default",
        /// Asserted by the middleware.
        Automatic => "automatic",
        /// Asserted by the publisher per topic.
        ManualByTopic => "manual_by_topic",
        /// Not known.
        Unknown => "unknown",
        /// Match the majority of endpoints (Jazzy and later).
        BestAvailable => "best_available",
    }
);

impl QosLiveliness {
    fn from_index(i: u64) -> Self {
        match i {
            0 => Self::SystemDefault,
            1 => Self::Automatic,
            3 => Self::ManualByTopic,
            5 => Self::BestAvailable,
            _ => Self::Unknown,
        }
    }
}

/// One offered QoS profile of a topic's publisher, as stored in `offered_qos_profiles`.
///
/// `ros2 bag play` re-offers this profile, so it should describe what the original
/// publisher offered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TopicQos {
    /// History policy.
    pub history: QosHistory,
    /// History depth, samples (only meaningful for `KeepLast`).
    pub depth: u32,
    /// Reliability policy.
    pub reliability: QosReliability,
    /// Durability policy.
    pub durability: QosDurability,
    /// Deadline period.
    pub deadline: QosDuration,
    /// Sample lifespan.
    pub lifespan: QosDuration,
    /// Liveliness policy.
    pub liveliness: QosLiveliness,
    /// Liveliness lease duration.
    pub liveliness_lease_duration: QosDuration,
    /// Whether ROS name mangling is bypassed.
    pub avoid_ros_namespace_conventions: bool,
}

impl Default for TopicQos {
    /// rclcpp's default publisher (`QoS(10)`): keep_last 10, reliable, volatile, and
    /// infinite durations as the rmw layer reports them in Jazzy.
    fn default() -> Self {
        TopicQos {
            history: QosHistory::KeepLast,
            depth: 10,
            reliability: QosReliability::Reliable,
            durability: QosDurability::Volatile,
            deadline: QosDuration::INFINITE,
            lifespan: QosDuration::INFINITE,
            liveliness: QosLiveliness::Automatic,
            liveliness_lease_duration: QosDuration::INFINITE,
            avoid_ros_namespace_conventions: false,
        }
    }
}

impl TopicQos {
    /// `rclcpp::SensorDataQoS`: keep_last 5, best effort, volatile.
    pub fn sensor_data() -> Self {
        TopicQos {
            depth: 5,
            reliability: QosReliability::BestEffort,
            ..TopicQos::default()
        }
    }

    /// Reliable + transient_local with depth 1 (a "latched" topic such as a config or map).
    pub fn latched() -> Self {
        TopicQos {
            depth: 1,
            durability: QosDurability::TransientLocal,
            ..TopicQos::default()
        }
    }

    pub(crate) fn to_node(self) -> Node {
        Node::map(vec![
            ("history", Node::plain(self.history.as_str())),
            ("depth", Node::uint(u64::from(self.depth))),
            ("reliability", Node::plain(self.reliability.as_str())),
            ("durability", Node::plain(self.durability.as_str())),
            ("deadline", self.deadline.to_node()),
            ("lifespan", self.lifespan.to_node()),
            ("liveliness", Node::plain(self.liveliness.as_str())),
            (
                "liveliness_lease_duration",
                self.liveliness_lease_duration.to_node(),
            ),
            (
                "avoid_ros_namespace_conventions",
                Node::plain(if self.avoid_ros_namespace_conventions {
                    "true"
                } else {
                    "false"
                }),
            ),
        ])
    }

    /// Parses one profile map; missing or malformed fields fall back to the default's.
    fn from_value(v: &serde_yaml_ng::Value) -> TopicQos {
        let d = TopicQos::default();
        let dur = |key: &str, fallback: QosDuration| -> QosDuration {
            let node = &v[key];
            match (node["sec"].as_u64(), node["nsec"].as_u64()) {
                (Some(sec), Some(nsec)) => QosDuration { sec, nsec },
                _ => fallback,
            }
        };
        TopicQos {
            history: QosHistory::parse(&v["history"]),
            depth: v["depth"]
                .as_u64()
                .and_then(|x| u32::try_from(x).ok())
                .unwrap_or(d.depth),
            reliability: QosReliability::parse(&v["reliability"]),
            durability: QosDurability::parse(&v["durability"]),
            deadline: dur("deadline", d.deadline),
            lifespan: dur("lifespan", d.lifespan),
            liveliness: QosLiveliness::parse(&v["liveliness"]),
            liveliness_lease_duration: dur(
                "liveliness_lease_duration",
                d.liveliness_lease_duration,
            ),
            avoid_ros_namespace_conventions: v["avoid_ros_namespace_conventions"]
                .as_bool()
                .unwrap_or(false),
        }
    }
}

/// The YAML node for a profile list (a block sequence, or `[]` when empty).
pub(crate) fn profiles_node(profiles: &[TopicQos]) -> Node {
    Node::Seq(profiles.iter().map(|p| p.to_node()).collect())
}

/// The string rosbag2 puts in the MCAP channel metadata `offered_qos_profiles`:
/// `rosbag2_storage::serialize_rclcpp_qos_vector`, i.e. `YAML::Dump` of the profile
/// sequence (no trailing newline).
pub fn serialize_qos_profiles(profiles: &[TopicQos]) -> String {
    profiles_node(profiles).dump_document()
}

/// Parses `offered_qos_profiles` in any form rosbag2 has written: a YAML sequence (v9
/// metadata.yaml), a string holding YAML (v4..v8 and MCAP channel metadata), or empty.
pub fn parse_qos_profiles(value: &serde_yaml_ng::Value) -> Vec<TopicQos> {
    match value {
        serde_yaml_ng::Value::String(s) => {
            if s.trim().is_empty() {
                return Vec::new();
            }
            match serde_yaml_ng::from_str::<serde_yaml_ng::Value>(s) {
                Ok(inner @ serde_yaml_ng::Value::Sequence(_)) => parse_qos_profiles(&inner),
                _ => Vec::new(),
            }
        }
        serde_yaml_ng::Value::Sequence(items) => items.iter().map(TopicQos::from_value).collect(),
        _ => Vec::new(),
    }
}
