//! Graph discovery: the writers and readers other participants announced, read from the
//! node's own DDS participant. A second participant per process, just to list topics, would double the
//! discovery traffic and threads and add one more way into the RustDDS start-up deadlock.

use crate::RosNode;

/// A publisher (DDS writer) of another participant, named the way DDS names it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DiscoveredWriter {
    /// DDS topic name, e.g. `rt/cf6/pose` for the ROS topic `/cf6/pose`.
    pub topic_name: String,
    /// DDS type name, e.g. `geometry_msgs::msg::dds_::PoseStamped_`.
    pub type_name: String,
    /// The writer's GUID (participant prefix and entity), as RustDDS prints it.
    pub writer: String,
    /// Its participant's GUID prefix, as RustDDS prints it: one per process.
    pub participant: String,
}

impl RosNode {
    /// Every writer discovered so far on other participants (a snapshot of the discovery
    /// database; this participant's own writers are not in it). Reads the participant of the
    /// node [`RosNode::build`] finally returned, so a restarted start-up is no concern.
    pub fn discovered_writers(&self) -> Vec<DiscoveredWriter> {
        use ros2_client::dds::rustdds::RTPSEntity as _;
        let dp = self.context.domain_participant();
        // RustDDS's "external" writers include this participant's own when multicast loops
        // its announcements back: keep only other participants'.
        let own = dp.guid().prefix;
        dp.discovered_writers()
            .into_iter()
            .filter(|w| w.writer_proxy.remote_writer_guid.prefix != own)
            .map(|w| DiscoveredWriter {
                writer: format!("{:?}", w.writer_proxy.remote_writer_guid),
                participant: format!("{:?}", w.writer_proxy.remote_writer_guid.prefix),
                topic_name: w.publication_topic_data.topic_name,
                type_name: w.publication_topic_data.type_name,
            })
            .collect()
    }

    /// Whether another participant has announced a subscriber (DDS reader) on the ROS topic
    /// `topic` (e.g. `/cf1/cmd_velocity_world`), from the same discovery database.
    pub fn has_remote_reader(&self, topic: &str) -> bool {
        self.remote_reader_on(&format!("rt{topic}"))
    }

    /// Whether another participant has announced a reader on DDS topic `dds_topic`.
    pub(crate) fn remote_reader_on(&self, dds_topic: &str) -> bool {
        use ros2_client::dds::rustdds::RTPSEntity as _;
        let dp = self.context.domain_participant();
        let own = dp.guid().prefix;
        dp.discovered_readers().into_iter().any(|r| {
            r.reader_proxy.remote_reader_guid.prefix != own
                && r.subscription_topic_data.topic_name == dds_topic
        })
    }

    /// Whether another participant has announced a writer on DDS topic `dds_topic`.
    pub(crate) fn remote_writer_on(&self, dds_topic: &str) -> bool {
        self.discovered_writers()
            .iter()
            .any(|w| w.topic_name == dds_topic)
    }
}
