//! Typed topics: [`Publisher`], [`Subscription`] and what they carry.

use msg::builtin_interfaces::msg::Time;
use msg::RosMessage;
use ros2_client::MessageTypeName;
use serde::{Deserialize, Serialize};
use std::time::Duration;

use crate::error::create_err;
use crate::node::{block_on_timeout, retry_until};
use crate::{RosError, RosNode};

/// Maximum number of samples [`Subscription::try_recv_all`] drains in one call, so a
/// flooding publisher cannot stall a control loop.
pub const MAX_DRAIN: usize = 1024;

/// Serde-transparent wrapper so generated messages satisfy `ros2_client::Message`
/// (orphan rule: neither the trait nor the types live in this crate). Same bytes as `T`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Wire<T>(pub T);

impl<T: RosMessage> ros2_client::Message for Wire<T> {}

/// A received message with its DDS metadata.
#[derive(Clone, Debug)]
pub struct Received<T> {
    /// The message.
    pub message: T,
    /// Publisher's source timestamp (wall clock of the sender at publish time, ns since the
    /// Unix epoch as `builtin_interfaces/Time`), when the sender supplied one.
    pub source_time: Option<Time>,
    /// Publisher GID as ROS prints it (hex), to tell publishers apart.
    pub publisher: String,
    /// When RustDDS took the sample off the wire in this process (wall clock, ns since the
    /// Unix epoch), before this node's thread read it; `None` if the middleware gave none.
    pub received_time: Option<Time>,
}

impl RosNode {
    /// Publisher of `T` on `topic` (absolute `/cf1/cmd_vel`, or relative to the node
    /// namespace). Use [`qos::reliable`](crate::qos::reliable) unless the table in [`qos`](crate::qos) says otherwise.
    pub fn publisher<T: RosMessage>(
        &mut self,
        topic: &str,
        qos: &ros2_client::QosProfile,
    ) -> Result<Publisher<T>, RosError> {
        let t = self.topic(topic, MessageTypeName::new(T::PACKAGE, T::NAME), qos)?;
        let inner = self
            .node
            .create_publisher::<Wire<T>>(&t, Some(qos.clone()))
            .map_err(|e| create_err(format!("publisher {topic}"))(e.to_string()))?;
        self.step();
        Ok(Publisher {
            inner,
            topic: topic.to_string(),
        })
    }

    /// Subscription to `T` on `topic`; see [`RosNode::publisher`] for names and QoS.
    pub fn subscription<T: RosMessage>(
        &mut self,
        topic: &str,
        qos: &ros2_client::QosProfile,
    ) -> Result<Subscription<T>, RosError> {
        let t = self.topic(topic, MessageTypeName::new(T::PACKAGE, T::NAME), qos)?;
        let inner = self
            .node
            .create_subscription::<Wire<T>>(&t, Some(qos.clone()))
            .map_err(|e| create_err(format!("subscription {topic}"))(e.to_string()))?;
        self.step();
        Ok(Subscription {
            inner,
            topic: topic.to_string(),
            taken: crate::stats::counter(T::PACKAGE, T::NAME),
        })
    }

    /// Waits until `publisher` has at least one matched subscriber, at most `timeout`.
    pub fn wait_for_subscriber<T: RosMessage>(
        &self,
        publisher: &Publisher<T>,
        timeout: Duration,
    ) -> Result<(), RosError> {
        retry_until(timeout, |slice| {
            block_on_timeout(publisher.inner.wait_for_subscription(&self.node), slice)
        })
        .ok_or_else(|| RosError::Timeout(timeout, format!("a subscriber of {}", publisher.topic)))
    }

    /// Waits until `subscription` has at least one matched publisher, at most `timeout`.
    pub fn wait_for_publisher<T: RosMessage>(
        &self,
        subscription: &Subscription<T>,
        timeout: Duration,
    ) -> Result<(), RosError> {
        retry_until(timeout, |slice| {
            block_on_timeout(subscription.inner.wait_for_publisher(&self.node), slice)
        })
        .ok_or_else(|| RosError::Timeout(timeout, format!("a publisher of {}", subscription.topic)))
    }
}

/// Typed publisher.
pub struct Publisher<T: RosMessage> {
    pub(crate) inner: ros2_client::Publisher<Wire<T>>,
    pub(crate) topic: String,
}

impl<T: RosMessage> Publisher<T> {
    /// Publishes `message` (non-blocking unless a reliable send window is full; then it
    /// waits at most ros2-client's 100 ms and reports an error).
    pub fn publish(&self, message: T) -> Result<(), RosError> {
        self.inner
            .publish(Wire(message))
            .map_err(|e| RosError::Write {
                topic: self.topic.clone(),
                reason: e.to_string(),
            })
    }

    /// Topic name as given at creation.
    pub fn topic(&self) -> &str {
        &self.topic
    }
}

/// Typed subscription.
pub struct Subscription<T: RosMessage> {
    pub(crate) inner: ros2_client::Subscription<Wire<T>>,
    pub(crate) topic: String,
    /// This process's count of samples of `T` taken ([`crate::stats`]).
    taken: std::sync::Arc<std::sync::atomic::AtomicU64>,
}

impl<T: RosMessage> Subscription<T> {
    /// Takes one received message if any (non-blocking). A sample that fails to
    /// deserialise is dropped with a warning and reported as `Ok(None)`.
    pub fn take(&self) -> Result<Option<Received<T>>, RosError> {
        Ok(match self.take_one()? {
            Take::Message(m) => Some(m),
            Take::Empty | Take::Skipped => None,
        })
    }

    /// Drains everything received so far (oldest first, at most [`MAX_DRAIN`]);
    /// non-blocking. Undecodable samples are skipped with a warning.
    pub fn try_recv_all(&self) -> Result<Vec<Received<T>>, RosError> {
        let mut out = Vec::new();
        for _ in 0..MAX_DRAIN {
            match self.take_one()? {
                Take::Message(m) => out.push(m),
                Take::Skipped => {}
                Take::Empty => break,
            }
        }
        Ok(out)
    }

    fn take_one(&self) -> Result<Take<T>, RosError> {
        match self.inner.take() {
            Ok(Some((Wire(message), info))) => {
                self.taken
                    .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                Ok(Take::Message(Received {
                    message,
                    source_time: info
                        .source_timestamp()
                        .map(|t| Time::from_nanos(t.to_nanos())),
                    publisher: format!("{:?}", info.publisher_gid()),
                    received_time: info
                        .received_timestamp()
                        .map(|t| Time::from_nanos(t.to_nanos())),
                }))
            }
            Ok(None) => Ok(Take::Empty),
            Err(ros2_client::ReadError::Deserialization { reason }) => {
                tracing::warn!(topic = %self.topic, %reason, "dropping undecodable sample");
                Ok(Take::Skipped)
            }
            Err(e) => Err(RosError::Read {
                topic: self.topic.clone(),
                reason: e.to_string(),
            }),
        }
    }

    /// Topic name as given at creation.
    pub fn topic(&self) -> &str {
        &self.topic
    }
}

enum Take<T> {
    Message(Received<T>),
    Empty,
    Skipped,
}
