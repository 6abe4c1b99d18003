//! Every drone's `/<id>/pose` (geometry_msgs/PoseStamped, lab frame) as one input: the
//! subscriptions, the discovery of drones that appear later, which of them wake a
//! [`Waiter`], and the model frame's motion ([`fleet::MODEL_FRAME_TOPIC`]) that turns those
//! lab poses into model poses.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use fleet::{FrameMotion, Pose, PoseError, MODEL_FRAME_TOPIC};
use msg::anseroids_msgs::msg::ModelFrame;
use msg::geometry_msgs::msg::PoseStamped;

use crate::convert::{frame_from_msg, pose_from_msg, stamp_or};
use crate::{qos, Registrar, RosError, RosNode, Subscription, Waiter};

/// DDS type name of `geometry_msgs/msg/PoseStamped` as discovery reports it.
const POSE_DDS_TYPE: &str = "geometry_msgs::msg::dds_::PoseStamped_";
/// How often the discovery database is scanned for new pose topics.
const DISCOVERY_PERIOD: Duration = Duration::from_secs(1);
/// [`Waiter`] keys of the pose subscriptions of a [`PoseInputs`] start here (one key per
/// drone, in subscription order); keys below it are free for a node's other subscriptions.
pub const POSE_WAIT_KEY: usize = 16;

/// The drone name of a DDS topic `rt/<id>/pose`, if that is what it is.
pub fn pose_topic_id(dds_topic: &str) -> Option<&str> {
    let rest = dds_topic.strip_prefix("rt/")?;
    let id = rest.strip_suffix("/pose")?;
    let mut chars = id.chars();
    let first = chars.next()?;
    let ok = (first.is_ascii_alphabetic() || first == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_');
    ok.then_some(id)
}

/// Subscriptions to every drone's `/<id>/pose` (QoS `sensor_data(10)`).
///
/// New drones: when `discover` is set, [`PoseInputs::discover`] reads the node's own discovery
/// database ([`RosNode::discovered_writers`]) every second and a subscription is created for
/// each new `/<id>/pose` publisher of type PoseStamped.
pub struct PoseInputs {
    subs: BTreeMap<String, Subscription<PoseStamped>>,
    /// The bridge's model frame (latched: a late joiner gets the newest at once).
    frame: Subscription<ModelFrame>,
    discover: bool,
    last_scan: Instant,
    registrar: Option<Registrar>,
    /// With a registrar: only this drone's pose wakes the waiter (`None`: every drone's).
    wake_on: Option<String>,
    /// Waiter key of each drone's subscription.
    keys: BTreeMap<String, usize>,
    /// With `wake_on`: whether that drone's subscription is registered now.
    waking: bool,
}

/// One pose as drained from a subscription.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseArrival {
    /// Drone name.
    pub id: String,
    /// Header stamp, s (a zero stamp replaced by the receive time).
    pub stamp_s: f64,
    /// The pose, lab frame, or why the message holds none.
    pub pose: Result<Pose, PoseError>,
    /// When RustDDS received it in this process (wall clock, s since the Unix epoch); the drain
    /// time if the middleware gave none.
    pub recv_s: f64,
    /// The publisher's GID as ROS prints it (tells a second publisher on the topic apart).
    pub publisher: String,
}

impl PoseInputs {
    /// Subscribes `/<id>/pose` for each of `ids`; `discover` enables topic discovery.
    pub fn new<'a>(
        node: &mut RosNode,
        ids: impl IntoIterator<Item = &'a str>,
        discover: bool,
    ) -> Result<Self, RosError> {
        let frame = node.subscription::<ModelFrame>(MODEL_FRAME_TOPIC, &qos::latched(1))?;
        let mut s = Self {
            subs: BTreeMap::new(),
            frame,
            discover,
            last_scan: Instant::now() - DISCOVERY_PERIOD,
            registrar: None,
            wake_on: None,
            keys: BTreeMap::new(),
            waking: false,
        };
        for id in ids {
            s.add(node, id)?;
        }
        Ok(s)
    }

    fn add(&mut self, node: &mut RosNode, id: &str) -> Result<(), RosError> {
        if self.subs.contains_key(id) {
            return Ok(());
        }
        let topic = format!("/{id}/pose");
        let mut sub = node.subscription::<PoseStamped>(&topic, &qos::sensor_data(10))?;
        let key = POSE_WAIT_KEY + self.keys.len();
        self.keys.insert(id.to_string(), key);
        if let Some(r) = &self.registrar {
            if self
                .wake_on
                .as_deref()
                .is_none_or(|w| w == id && self.waking)
            {
                r.add(&mut sub, key)?;
            }
        }
        tracing::info!(%topic, "subscribed");
        self.subs.insert(id.to_string(), sub);
        Ok(())
    }

    /// Makes the pose subscriptions, present and discovered later, wake `waiter`: every
    /// drone's, or with `only` just that drone's (a controller steps on its own pose; the
    /// neighbours' are read when it steps). Each drone has its own key (from
    /// [`POSE_WAIT_KEY`]; see [`PoseInputs::drain_keys`]). Drain everything once afterwards:
    /// poses already received signal nothing.
    pub fn attach(&mut self, waiter: &Waiter, only: Option<&str>) -> Result<(), RosError> {
        let r = waiter.registrar();
        for (id, sub) in &mut self.subs {
            if let (true, Some(&key)) = (only.is_none_or(|w| w == id), self.keys.get(id)) {
                r.add(sub, key)?;
            }
        }
        self.registrar = Some(r);
        self.wake_on = only.map(str::to_string);
        self.waking = true;
        Ok(())
    }

    /// With [`PoseInputs::attach`]`(waiter, Some(id))`: whether `id`'s pose wakes the waiter
    /// (every change re-registers it; a pose already waiting then wakes it at once). A
    /// controller turns it off while its wake field streams in: it steps on the field computed
    /// from that pose, and a wake-up per pose would only take CPU in the middle of the pose
    /// burst, when the wake node needs it.
    pub fn set_wake_on_own(&mut self, on: bool) -> Result<(), RosError> {
        let (Some(r), Some(id)) = (&self.registrar, &self.wake_on) else {
            return Ok(());
        };
        if on == self.waking {
            return Ok(());
        }
        if let (Some(sub), Some(&key)) = (self.subs.get_mut(id), self.keys.get(id)) {
            match on {
                true => r.add(sub, key)?,
                false => r.remove(sub)?,
            }
        }
        self.waking = on;
        Ok(())
    }

    /// Whether new pose topics are discovered.
    pub fn discovers(&self) -> bool {
        self.discover
    }

    /// Number of subscriptions (grows as topics are discovered).
    pub fn len(&self) -> usize {
        self.subs.len()
    }

    /// No subscription at all.
    pub fn is_empty(&self) -> bool {
        self.subs.is_empty()
    }

    /// Names whose pose topic is subscribed.
    pub fn ids(&self) -> impl Iterator<Item = &str> {
        self.subs.keys().map(String::as_str)
    }

    /// Subscribes newly discovered pose topics (at most once a second); `node` is the one
    /// the subscriptions were made on.
    pub fn discover(&mut self, node: &mut RosNode) -> Result<(), RosError> {
        if !self.discover || self.last_scan.elapsed() < DISCOVERY_PERIOD {
            return Ok(());
        }
        self.last_scan = Instant::now();
        let mut new = Vec::new();
        for w in node.discovered_writers() {
            if w.type_name != POSE_DDS_TYPE {
                continue;
            }
            if let Some(id) = pose_topic_id(&w.topic_name) {
                if !self.subs.contains_key(id) {
                    new.push(id.to_string());
                }
            }
        }
        for id in new {
            tracing::info!(drone = %id, "discovered a new pose topic");
            self.add(node, &id)?;
        }
        Ok(())
    }

    /// The newest valid model frame received since the last call (drain it before the poses
    /// it converts). A bad message is logged and skipped.
    pub fn drain_frame(&self) -> Option<FrameMotion> {
        match self.frame.try_recv_all() {
            Ok(msgs) => msgs
                .iter()
                .filter_map(|rx| {
                    let f = frame_from_msg(&rx.message);
                    if f.is_none() {
                        tracing::warn!(
                            topic = MODEL_FRAME_TOPIC,
                            "model frame without a stamp or with a non-finite field: dropped"
                        );
                    }
                    f
                })
                .max_by(|a, b| a.stamp_s.total_cmp(&b.stamp_s)),
            Err(e) => {
                tracing::warn!(topic = MODEL_FRAME_TOPIC, error = %e, "model frame read failed");
                None
            }
        }
    }

    /// Drains every subscription, in arrival order per drone. A read error on one topic is
    /// logged and that topic skipped for this call.
    pub fn drain_timed(&self, now: f64) -> Vec<PoseArrival> {
        self.drain_where(|_| true, now)
    }

    /// Like [`PoseInputs::drain_timed`], only the drones `pick` selects (by name).
    pub fn drain_where(&self, pick: impl Fn(&str) -> bool, now: f64) -> Vec<PoseArrival> {
        let mut out = Vec::new();
        for (id, sub) in self.subs.iter().filter(|(id, _)| pick(id)) {
            Self::drain_one(id, sub, now, &mut out);
        }
        out
    }

    /// Like [`PoseInputs::drain_timed`], only the subscriptions whose waiter key is in `keys`
    /// (those a wake-up reported; the others have nothing new unless they are not attached).
    pub fn drain_keys(&self, keys: &[usize], now: f64) -> Vec<PoseArrival> {
        let mut out = Vec::new();
        for (id, sub) in &self.subs {
            if self.keys.get(id).is_some_and(|k| keys.contains(k)) {
                Self::drain_one(id, sub, now, &mut out);
            }
        }
        out
    }

    fn drain_one(id: &str, sub: &Subscription<PoseStamped>, now: f64, out: &mut Vec<PoseArrival>) {
        match sub.try_recv_all() {
            Ok(msgs) => {
                for rx in msgs {
                    let stamp_s = stamp_or(&rx.message.header.stamp, now);
                    let pose = pose_from_msg(&rx.message);
                    let recv_s = rx.received_time.map_or(now, |t| t.to_nanos() as f64 * 1e-9);
                    out.push(PoseArrival {
                        id: id.to_string(),
                        stamp_s,
                        pose,
                        recv_s,
                        publisher: rx.publisher,
                    });
                }
            }
            Err(e) => tracing::warn!(topic = %sub.topic(), error = %e, "pose read failed"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pose_topics_are_recognised_by_name() {
        assert_eq!(pose_topic_id("rt/cf6/pose"), Some("cf6"));
        assert_eq!(pose_topic_id("rt/cf6/wake"), None);
        assert_eq!(pose_topic_id("rt/a/b/pose"), None);
        assert_eq!(pose_topic_id("rt/pose"), None);
        assert_eq!(pose_topic_id("rt/9x/pose"), None);
    }
}
