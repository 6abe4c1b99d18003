//! Every drone's lab pose as one input, from either source of `fleet.pose_source`: each
//! drone's `/<id>/pose` (geometry_msgs/PoseStamped) or the motion capture's `/poses`
//! (motion_capture_tracking_interfaces/NamedPoseArray, entries matched by drone name). The
//! subscriptions, the discovery of drones that appear later, which of them wake a
//! [`Waiter`], the `frame_id` check ([`fleet::pose_source::FrameCheck`]), and the model
//! frame's motion ([`fleet::MODEL_FRAME_TOPIC`]) that turns those lab poses into model poses.
//! Both sources deliver the same [`PoseArrival`]s.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::time::{Duration, Instant};

use fleet::pose_source::{FrameCheck, FrameVerdict};
use fleet::{FrameMotion, Pose, PoseError, PoseSource, PoseSourceSettings, MODEL_FRAME_TOPIC};
use msg::anseroids_msgs::msg::ModelFrame;
use msg::geometry_msgs::msg::PoseStamped;
use msg::motion_capture_tracking_interfaces::msg::NamedPoseArray;
use msg::tf2_msgs::msg::TFMessage;

use crate::convert::{frame_from_msg, pose_from_msg, stamp_or, wall_time};
use crate::{qos, Registrar, RosError, RosNode, Subscription, Waiter};
use timebase::WallTime;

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
    is_drone_name(id).then_some(id)
}

/// Whether `id` can name a drone (a ROS name token: its topics live under `/<id>/`).
fn is_drone_name(id: &str) -> bool {
    let mut chars = id.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Poses held per drone from `/poses` until that drone is drained; older ones are dropped
/// (a drone nobody drains must not grow without bound).
const MOCAP_PENDING_MAX: usize = 64;

/// The one subscription of a named-entries source: `/poses` or `/tf`.
enum NamedSub {
    Mocap(Subscription<NamedPoseArray>),
    Tf(Subscription<TFMessage>),
}

impl NamedSub {
    fn topic(&self) -> &str {
        match self {
            NamedSub::Mocap(s) => s.topic(),
            NamedSub::Tf(s) => s.topic(),
        }
    }

    fn register(&mut self, r: &Registrar, key: usize) -> Result<(), RosError> {
        match self {
            NamedSub::Mocap(s) => r.add(s, key),
            NamedSub::Tf(s) => r.add(s, key),
        }
    }

    fn deregister(&mut self, r: &Registrar) -> Result<(), RosError> {
        match self {
            NamedSub::Mocap(s) => r.remove(s),
            NamedSub::Tf(s) => r.remove(s),
        }
    }

    /// Every entry received so far as (name, the pose with its header, receive time or
    /// `None`, publisher): a `/poses` entry under its array's header, a `/tf` transform
    /// under its own.
    #[allow(clippy::type_complexity)]
    fn take_entries(
        &self,
    ) -> Result<Vec<(String, PoseStamped, Option<WallTime>, String)>, RosError> {
        let recv = |t: Option<msg::builtin_interfaces::msg::Time>| t.map(|t| wall_time(&t));
        let mut out = Vec::new();
        match self {
            NamedSub::Mocap(s) => {
                for rx in s.try_recv_all()? {
                    for e in &rx.message.poses {
                        let pose = PoseStamped {
                            header: rx.message.header.clone(),
                            pose: e.pose.clone(),
                        };
                        out.push((
                            e.name.clone(),
                            pose,
                            recv(rx.received_time.clone()),
                            rx.publisher.clone(),
                        ));
                    }
                }
            }
            NamedSub::Tf(s) => {
                for rx in s.try_recv_all()? {
                    for (child, pose) in crate::tf::poses_of(&rx.message) {
                        out.push((
                            child.to_owned(),
                            pose,
                            recv(rx.received_time.clone()),
                            rx.publisher.clone(),
                        ));
                    }
                }
            }
        }
        Ok(out)
    }
}

/// `/poses` or `/tf`: one subscription for every drone, its entries sorted out by name.
struct MocapInput {
    sub: NamedSub,
    /// Names taken as drones (the fleet's, and with discovery every other valid one seen).
    known: BTreeSet<String>,
    /// Entries received but not drained yet, per drone, oldest first.
    pending: BTreeMap<String, VecDeque<PoseArrival>>,
    /// Whether the subscription is registered with the waiter now.
    registered: bool,
}

/// Every drone's poses for one node: its own subscriptions (`DdsPoses`), or in a composed
/// process the process's one pose view ([`crate::pose_view`]), which subscribes each pose
/// topic once for all the process's nodes. Both deliver the same poses through the same calls.
pub struct PoseInputs {
    inner: Inner,
}

enum Inner {
    Dds(Box<DdsPoses>),
    View(crate::pose_view::Feed),
}

/// Subscriptions to every drone's pose (QoS `sensor_data(10)`): `/<id>/pose` per drone, or
/// the one `/poses`.
///
/// New drones: when `discover` is set, [`PoseInputs::discover`] reads the node's own discovery
/// database ([`RosNode::discovered_writers`]) every second and a subscription is created for
/// each new `/<id>/pose` publisher of type PoseStamped; from `/poses`, every new entry name
/// (a ROS name) is taken as a drone.
///
/// Poses whose `header.frame_id` is not `fleet.pose_frame_id` are dropped, with an error
/// logged the first time per drone and topic (then every [`FrameCheck::REPEAT_S`]).
pub(crate) struct DdsPoses {
    subs: BTreeMap<String, Subscription<PoseStamped>>,
    /// `Some` with `pose_source: mocap` (then `subs` stays empty).
    mocap: Option<MocapInput>,
    frames: FrameCheck<WallTime>,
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
    /// Header stamp (a zero stamp replaced by the receive time).
    pub stamp: WallTime,
    /// The pose, lab frame, or why the message holds none.
    pub pose: Result<Pose, PoseError>,
    /// When RustDDS received it in this process (wall clock); the drain time if the
    /// middleware gave none.
    pub recv: WallTime,
    /// The publisher's GID as ROS prints it (tells a second publisher on the topic apart).
    pub publisher: String,
}

impl PoseInputs {
    /// The poses of each of `ids` from `pose.source` (`/<id>/pose`, or `/poses`); `discover`
    /// enables the discovery of further drones. On `node`'s own subscriptions, or in a
    /// composed process ([`crate::share_one_participant`]) from the process's pose view (made
    /// by the first node that asks, as part of its start-up).
    pub fn new<'a>(
        node: &mut RosNode,
        ids: impl IntoIterator<Item = &'a str>,
        discover: bool,
        pose: &PoseSourceSettings,
    ) -> Result<Self, RosError> {
        let ids: Vec<&str> = ids.into_iter().collect();
        if crate::composed() {
            if let Some(feed) =
                crate::pose_view::Feed::join(node, ids.iter().copied(), discover, pose)?
            {
                return Ok(Self {
                    inner: Inner::View(feed),
                });
            }
        }
        Ok(Self {
            inner: Inner::Dds(Box::new(DdsPoses::new(node, ids, discover, pose)?)),
        })
    }

    /// Whether the poses come from the process's pose view (a composed process).
    pub fn from_view(&self) -> bool {
        matches!(self.inner, Inner::View(_))
    }

    /// Makes the poses wake `waiter`: every drone's, or with `only` just that drone's (a
    /// controller steps on its own pose; the neighbours' are read when it steps). Own
    /// subscriptions have a key each (from [`POSE_WAIT_KEY`]; see [`PoseInputs::drain_keys`]),
    /// the pose view wakes with [`POSE_WAIT_KEY`]. Drain everything once afterwards: poses
    /// already received may signal nothing.
    pub fn attach(&mut self, waiter: &Waiter, only: Option<&str>) -> Result<(), RosError> {
        match &mut self.inner {
            Inner::Dds(d) => d.attach(waiter, only),
            Inner::View(f) => f.attach(waiter, only),
        }
    }

    /// With [`PoseInputs::attach`]`(waiter, Some(id))`: whether `id`'s pose wakes the waiter
    /// (a pose already waiting then wakes it at once). A controller turns it off while its
    /// wake field streams in: it steps on the field computed from that pose, and a wake-up per
    /// pose would only take CPU in the middle of the pose burst, when the wake node needs it.
    pub fn set_wake_on_own(&mut self, on: bool) -> Result<(), RosError> {
        match &mut self.inner {
            Inner::Dds(d) => d.set_wake_on_own(on),
            Inner::View(f) => {
                f.set_wake_on_own(on);
                Ok(())
            }
        }
    }

    /// Whether new pose topics are discovered.
    pub fn discovers(&self) -> bool {
        match &self.inner {
            Inner::Dds(d) => d.discover,
            Inner::View(f) => f.discovers(),
        }
    }

    /// Number of drones whose poses are taken (grows as drones are discovered).
    pub fn len(&self) -> usize {
        match &self.inner {
            Inner::Dds(d) => d.len(),
            Inner::View(f) => f.ids().len(),
        }
    }

    /// No drone at all.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Names whose poses are taken.
    pub fn ids(&self) -> std::vec::IntoIter<String> {
        match &self.inner {
            Inner::Dds(d) => d.ids().map(str::to_string).collect::<Vec<_>>().into_iter(),
            Inner::View(f) => f.ids().into_iter(),
        }
    }

    /// Subscribes newly discovered pose topics (at most once a second); `node` is the one
    /// the subscriptions were made on. From the pose view: nothing to do (the view discovers).
    pub fn discover(&mut self, node: &mut RosNode) -> Result<(), RosError> {
        match &mut self.inner {
            Inner::Dds(d) => d.discover(node),
            Inner::View(_) => Ok(()),
        }
    }

    /// The newest valid model frame received since the last call (drain it before the poses
    /// it converts). A bad message is logged and skipped.
    pub fn drain_frame(&self) -> Option<FrameMotion> {
        match &self.inner {
            Inner::Dds(d) => d.drain_frame(),
            Inner::View(f) => f.drain_frame(),
        }
    }

    /// Drains every drone's poses, in arrival order per drone. A read error on one topic is
    /// logged and that topic skipped for this call.
    pub fn drain_timed(&mut self, now: WallTime) -> Vec<PoseArrival> {
        self.drain_where(|_| true, now)
    }

    /// Like [`PoseInputs::drain_timed`], only the drones `pick` selects (by name); the
    /// others' poses wait for a later call.
    pub fn drain_where(&mut self, pick: impl Fn(&str) -> bool, now: WallTime) -> Vec<PoseArrival> {
        match &mut self.inner {
            Inner::Dds(d) => d.drain_where(pick, now),
            Inner::View(f) => f.drain_where(pick),
        }
    }

    /// Like [`PoseInputs::drain_timed`], only what the waiter keys in `keys` signalled.
    pub fn drain_keys(&mut self, keys: &[usize], now: WallTime) -> Vec<PoseArrival> {
        match &mut self.inner {
            Inner::Dds(d) => d.drain_keys(keys, now),
            Inner::View(f) => match keys.contains(&POSE_WAIT_KEY) {
                true => f.drain_where(|_| true),
                false => Vec::new(),
            },
        }
    }
}

impl DdsPoses {
    /// Subscribes the poses of each of `ids` from `pose.source` (`/<id>/pose`, or `/poses`);
    /// `discover` enables the discovery of further drones.
    pub(crate) fn new<'a>(
        node: &mut RosNode,
        ids: impl IntoIterator<Item = &'a str>,
        discover: bool,
        pose: &PoseSourceSettings,
    ) -> Result<Self, RosError> {
        let frame = node.subscription::<ModelFrame>(MODEL_FRAME_TOPIC, &qos::latched(1))?;
        let mocap = match pose.source {
            PoseSource::PerDrone => None,
            source => {
                let sub = match source {
                    PoseSource::Tf => NamedSub::Tf(node.subscription::<TFMessage>(
                        crate::tf::TF_TOPIC,
                        &crate::tf::tf_reader_qos(),
                    )?),
                    _ => NamedSub::Mocap(node.subscription::<NamedPoseArray>(
                        fleet::MOCAP_POSES_TOPIC,
                        &qos::sensor_data(10),
                    )?),
                };
                tracing::info!(topic = sub.topic(), "subscribed");
                Some(MocapInput {
                    sub,
                    known: BTreeSet::new(),
                    pending: BTreeMap::new(),
                    registered: false,
                })
            }
        };
        let mut s = Self {
            subs: BTreeMap::new(),
            mocap,
            frames: FrameCheck::new(&pose.frame_id),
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
        if let Some(m) = &mut self.mocap {
            m.known.insert(id.to_string());
            return Ok(());
        }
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
    pub(crate) fn attach(&mut self, waiter: &Waiter, only: Option<&str>) -> Result<(), RosError> {
        let r = waiter.registrar();
        if let Some(m) = &mut self.mocap {
            // every array holds the own pose too: the one subscription wakes in either case
            m.sub.register(&r, POSE_WAIT_KEY)?;
            m.registered = true;
        }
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
    pub(crate) fn set_wake_on_own(&mut self, on: bool) -> Result<(), RosError> {
        let (Some(r), Some(id)) = (&self.registrar, &self.wake_on) else {
            return Ok(());
        };
        if on == self.waking {
            return Ok(());
        }
        if let Some(m) = &mut self.mocap {
            match (on, m.registered) {
                (true, false) => m.sub.register(r, POSE_WAIT_KEY)?,
                (false, true) => m.sub.deregister(r)?,
                _ => {}
            }
            m.registered = on;
        } else if let (Some(sub), Some(&key)) = (self.subs.get_mut(id), self.keys.get(id)) {
            match on {
                true => r.add(sub, key)?,
                false => r.remove(sub)?,
            }
        }
        self.waking = on;
        Ok(())
    }

    /// Number of drones whose poses are taken (grows as drones are discovered).
    pub(crate) fn len(&self) -> usize {
        match &self.mocap {
            Some(m) => m.known.len(),
            None => self.subs.len(),
        }
    }

    /// Names whose poses are taken.
    pub(crate) fn ids(&self) -> Box<dyn Iterator<Item = &str> + '_> {
        match &self.mocap {
            Some(m) => Box::new(m.known.iter().map(String::as_str)),
            None => Box::new(self.subs.keys().map(String::as_str)),
        }
    }

    /// Subscribes `ids` not taken yet, and turns discovery on with `discover` (the pose view,
    /// for a node that asked for more).
    pub(crate) fn request(
        &mut self,
        node: &mut RosNode,
        ids: &BTreeSet<String>,
        discover: bool,
    ) -> Result<(), RosError> {
        self.discover |= discover;
        for id in ids {
            self.add(node, id)?;
        }
        Ok(())
    }

    /// Subscribes newly discovered pose topics (at most once a second); `node` is the one
    /// the subscriptions were made on.
    pub(crate) fn discover(&mut self, node: &mut RosNode) -> Result<(), RosError> {
        // `/poses` names its drones itself (see `drain_mocap`)
        if self.mocap.is_some() || !self.discover || self.last_scan.elapsed() < DISCOVERY_PERIOD {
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
    pub(crate) fn drain_frame(&self) -> Option<FrameMotion<WallTime>> {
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
                .max_by(|a, b| a.stamp.secs().total_cmp(&b.stamp.secs())),
            Err(e) => {
                tracing::warn!(topic = MODEL_FRAME_TOPIC, error = %e, "model frame read failed");
                None
            }
        }
    }

    /// Drains every subscription, in arrival order per drone. A read error on one topic is
    /// logged and that topic skipped for this call.
    pub(crate) fn drain_timed(&mut self, now: WallTime) -> Vec<PoseArrival> {
        self.drain_where(|_| true, now)
    }

    /// Like [`PoseInputs::drain_timed`], only the drones `pick` selects (by name); from
    /// `/poses` the others' entries are held for a later call.
    pub(crate) fn drain_where(
        &mut self,
        pick: impl Fn(&str) -> bool,
        now: WallTime,
    ) -> Vec<PoseArrival> {
        let mut out = Vec::new();
        if self.mocap.is_some() {
            self.drain_mocap(now);
            if let Some(m) = &mut self.mocap {
                for (_, q) in m.pending.iter_mut().filter(|(id, _)| pick(id)) {
                    out.extend(q.drain(..));
                }
            }
            return out;
        }
        for (id, sub) in self.subs.iter().filter(|(id, _)| pick(id)) {
            Self::drain_one(id, sub, &mut self.frames, now, &mut out);
        }
        out
    }

    /// Like [`PoseInputs::drain_timed`], only the subscriptions whose waiter key is in `keys`
    /// (those a wake-up reported; the others have nothing new unless they are not attached).
    pub(crate) fn drain_keys(&mut self, keys: &[usize], now: WallTime) -> Vec<PoseArrival> {
        if self.mocap.is_some() {
            return match keys.contains(&POSE_WAIT_KEY) {
                true => self.drain_timed(now),
                false => Vec::new(),
            };
        }
        let mut out = Vec::new();
        for (id, sub) in &self.subs {
            if self.keys.get(id).is_some_and(|k| keys.contains(k)) {
                Self::drain_one(id, sub, &mut self.frames, now, &mut out);
            }
        }
        out
    }

    /// Sorts every `/poses` array received into the drones' pending queues.
    fn drain_mocap(&mut self, now: WallTime) {
        let (Some(m), discover) = (&mut self.mocap, self.discover) else {
            return;
        };
        let entries = match m.sub.take_entries() {
            Ok(e) => e,
            Err(e) => {
                tracing::warn!(topic = %m.sub.topic(), error = %e, "pose read failed");
                return;
            }
        };
        let tf = matches!(m.sub, NamedSub::Tf(_));
        let topic = m.sub.topic().to_owned();
        for (id, msg, recv, publisher) in entries {
            if !m.known.contains(&id) {
                // another rigid body (an obstacle, a wand), or a drone that joins late; on /tf
                // every frame of the lab's tree: drones come from the fleet there, never found
                if tf || !(discover && is_drone_name(&id)) {
                    continue;
                }
                tracing::info!(drone = %id, "discovered a new drone on /poses");
                m.known.insert(id.clone());
            }
            if !frame_ok(&mut self.frames, &id, &topic, &msg.header.frame_id, now) {
                continue;
            }
            let q = m.pending.entry(id.clone()).or_default();
            if q.len() >= MOCAP_PENDING_MAX {
                q.pop_front();
            }
            q.push_back(PoseArrival {
                stamp: stamp_or(&msg.header.stamp, now),
                pose: pose_from_msg(&msg),
                recv: recv.unwrap_or(now),
                publisher,
                id,
            });
        }
    }

    fn drain_one(
        id: &str,
        sub: &Subscription<PoseStamped>,
        frames: &mut FrameCheck<WallTime>,
        now: WallTime,
        out: &mut Vec<PoseArrival>,
    ) {
        match sub.try_recv_all() {
            Ok(msgs) => {
                for rx in msgs {
                    if !frame_ok(frames, id, sub.topic(), &rx.message.header.frame_id, now) {
                        continue;
                    }
                    let stamp = stamp_or(&rx.message.header.stamp, now);
                    let pose = pose_from_msg(&rx.message);
                    let recv = rx.received_time.map_or(now, |t| wall_time(&t));
                    out.push(PoseArrival {
                        id: id.to_string(),
                        stamp,
                        pose,
                        recv,
                        publisher: rx.publisher,
                    });
                }
            }
            Err(e) => tracing::warn!(topic = %sub.topic(), error = %e, "pose read failed"),
        }
    }
}

/// Whether drone `id`'s pose from `topic` is in the expected frame; the error is logged as
/// [`FrameCheck`] decides.
fn frame_ok(
    frames: &mut FrameCheck<WallTime>,
    id: &str,
    topic: &str,
    frame_id: &str,
    now: WallTime,
) -> bool {
    match frames.check(id, topic, frame_id, now) {
        FrameVerdict::Ok => true,
        FrameVerdict::Wrong { log } => {
            if let Some(text) = log {
                tracing::error!(drone = %id, %topic, "{text}");
            }
            false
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
        assert!(is_drone_name("cf_1") && !is_drone_name("") && !is_drone_name("wand-2"));
    }
}
