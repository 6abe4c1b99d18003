//! The only module of this crate that touches ROS: pose subscriptions (with discovery of new
//! `/<id>/pose` topics, shared with `anseroid_node`), message ↔ logic mapping and the
//! wake node's event-driven loop.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use anseroids_msgs::anseroids_msgs::msg::WakeField;
use anseroids_msgs::builtin_interfaces::msg::Time;
use anseroids_msgs::geometry_msgs::msg::{PoseStamped, Vector3};
use anseroids_msgs::std_msgs::msg::Header;
use anseroids_ros::{
    build_node, qos, Publisher, Registrar, RosError, RosNode, Subscription, Waiter,
};

use crate::fleet_view::{LabPose, PoseVerdict};
use crate::logic::{WakeLogic, WakeOutput};
use crate::pacing::{LatencyWindow, PublishSchedule, RATE_HEADROOM};
use crate::runtime::now_s;

/// DDS type name of `geometry_msgs/msg/PoseStamped` as discovery reports it.
const POSE_DDS_TYPE: &str = "geometry_msgs::msg::dds_::PoseStamped_";
/// How often the discovery database is scanned for new pose topics.
const DISCOVERY_PERIOD: Duration = Duration::from_secs(1);
/// `frame_id` of published wake fields: the model plane (equals the lab `world` frame when the
/// fleet file's `lab` transform is the identity).
pub const WAKE_FRAME_ID: &str = "model";
/// [`Waiter`] keys of the pose subscriptions of a [`PoseInputs`] start here (one key per
/// drone, in subscription order); keys below it are free for a node's other subscriptions.
pub const POSE_WAIT_KEY: usize = 16;
/// Longest sleep of an event loop, so the stop flag and `--duration` are seen promptly.
pub const MAX_SLEEP: Duration = Duration::from_millis(100);
/// Fields a drone may get back to back before the per-drone rate cap holds it
/// ([`PublishSchedule`]): 2 lets a pose stream at the fleet rate through despite jitter.
pub const PUBLISH_BURST: u32 = 2;

/// Yaw (rad, CCW about +z) of a quaternion; NaN for a non-finite or near-zero quaternion, so
/// the pose is rejected downstream instead of read as yaw 0.
pub fn quaternion_yaw(x: f64, y: f64, z: f64, w: f64) -> f64 {
    let n2 = x * x + y * y + z * z + w * w;
    if !(n2.is_finite() && n2 > 1e-6) {
        return f64::NAN;
    }
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// A PoseStamped as the logic takes it: (header stamp s, lab pose). A zero stamp (publisher did
/// not set it) is replaced by the receive time `now` (s).
pub fn pose_from_msg(msg: &PoseStamped, now: f64) -> (f64, LabPose) {
    let st = &msg.header.stamp;
    let stamp = if st.sec == 0 && st.nanosec == 0 {
        now
    } else {
        st.to_nanos() as f64 * 1e-9
    };
    let p = &msg.pose.position;
    let q = &msg.pose.orientation;
    (
        stamp,
        LabPose {
            x: p.x,
            y: p.y,
            z: p.z,
            yaw: quaternion_yaw(q.x, q.y, q.z, q.w),
        },
    )
}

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

/// A message stamp for `now` (s since the Unix epoch).
pub fn stamp(now: f64) -> Time {
    Time::from_nanos((now * 1e9) as i64)
}

/// Subscriptions to every drone's `/<id>/pose` (QoS `sensor_data(10)`).
///
/// New drones: when `discover` is set, a second DDS participant on the node's domain reads the
/// discovery database every second and a subscription is created for each new
/// `/<id>/pose` publisher of type PoseStamped. (anseroids_ros' `RosNode` does not expose its
/// participant, and ros2-client's `Node` only counts publishers of a known topic, so listing
/// topics needs a participant of our own; moving this into `RosNode` would save it.)
pub struct PoseInputs {
    subs: BTreeMap<String, Subscription<PoseStamped>>,
    discovery: Option<anseroids_ros::ros2_client::Context>,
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
    /// The pose, lab frame.
    pub pose: LabPose,
    /// When RustDDS received it in this process (wall clock, s since the Unix epoch); the drain
    /// time if the middleware gave none.
    pub recv_s: f64,
}

impl PoseInputs {
    /// Subscribes `/<id>/pose` for each of `ids`; `discover` enables topic discovery (its
    /// participant is created here too, so inside a [`RosNode::build`] setup a stall while
    /// creating it, which also creates a writer, is guarded like the subscriptions).
    pub fn new<'a>(
        node: &mut RosNode,
        ids: impl IntoIterator<Item = &'a str>,
        discover: bool,
    ) -> Result<Self, RosError> {
        let mut s = Self {
            subs: BTreeMap::new(),
            discovery: None,
            last_scan: Instant::now() - DISCOVERY_PERIOD,
            registrar: None,
            wake_on: None,
            keys: BTreeMap::new(),
            waking: false,
        };
        for id in ids {
            s.add(node, id)?;
        }
        if discover {
            use anseroids_ros::ros2_client::{Context, ContextOptions};
            match Context::with_options(ContextOptions::new().domain_id(node.domain_id())) {
                Ok(c) => s.discovery = Some(c),
                Err(e) => tracing::warn!(
                    error = %e,
                    "pose-topic discovery unavailable; only the fleet's and --extra-ids drones are heard"
                ),
            }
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
    pub fn attach(&mut self, waiter: &Waiter, only: Option<&str>) -> anyhow::Result<()> {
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

    /// Subscribes newly discovered pose topics (at most once a second).
    pub fn discover(&mut self, node: &mut RosNode) -> anyhow::Result<()> {
        let Some(ctx) = &self.discovery else {
            return Ok(());
        };
        if self.last_scan.elapsed() < DISCOVERY_PERIOD {
            return Ok(());
        }
        self.last_scan = Instant::now();
        let mut new = Vec::new();
        for w in ctx.domain_participant().discovered_writers() {
            let t = &w.publication_topic_data;
            if t.type_name != POSE_DDS_TYPE {
                continue;
            }
            if let Some(id) = pose_topic_id(&t.topic_name) {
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

    /// Drains every subscription: `(id, stamp s, lab pose)` in arrival order per drone.
    /// A read error on one topic is logged and that topic skipped for this tick.
    pub fn drain(&self, now: f64) -> Vec<(String, f64, LabPose)> {
        self.drain_timed(now)
            .into_iter()
            .map(|a| (a.id, a.stamp_s, a.pose))
            .collect()
    }

    /// Like [`PoseInputs::drain`], with each pose's receive time.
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
                    let (stamp_s, pose) = pose_from_msg(&rx.message, now);
                    let recv_s = rx.received_time.map_or(now, |t| t.to_nanos() as f64 * 1e-9);
                    out.push(PoseArrival {
                        id: id.to_string(),
                        stamp_s,
                        pose,
                        recv_s,
                    });
                }
            }
            Err(e) => tracing::warn!(topic = %sub.topic(), error = %e, "pose read failed"),
        }
    }
}

fn vec3(v: anseroids_model::Vector2<f64>) -> Vector3 {
    Vector3 {
        x: v.x,
        y: v.y,
        z: 0.0,
    }
}

/// The WakeField message of one output (model plane, stamped `now`).
pub fn wake_msg(o: &WakeOutput, now: f64) -> WakeField {
    let f = &o.fields;
    WakeField {
        header: Header {
            stamp: stamp(now),
            frame_id: WAKE_FRAME_ID.into(),
        },
        agent_id: o.id.clone(),
        w: f.w,
        m: f.m,
        e: o.e,
        grad_w: vec3(f.grad_w),
        grad_m: vec3(f.grad_m),
        grad_e: vec3(o.grad_e),
        dw_dt: f.dw_dt,
        dm_dt: f.dm_dt,
        de_dt: o.de_dt,
        contributors: f.contributors,
        upwash_speed: o.upwash_speed,
    }
}

/// The [`Instant`] of wall-clock time `t` (s since the Unix epoch), given the pair
/// (`now_wall` s, `now` instant) read together.
pub fn instant_at(t: f64, now_wall: f64, now: Instant) -> Instant {
    let dt = t - now_wall;
    if dt.is_finite() && dt > 0.0 {
        now + Duration::from_secs_f64(dt.min(MAX_SLEEP.as_secs_f64()))
    } else {
        now
    }
}

/// Runs the wake node until `stop` or `duration_s`.
///
/// Event-driven: the thread sleeps until a pose arrives; a drone's field is computed (from the
/// newest poses of all) and published as soon as a new pose of that drone is in, at most
/// `rate_hz` × [`RATE_HEADROOM`] per drone on average ([`PublishSchedule`], bursts of
/// [`PUBLISH_BURST`]): a pose burst (say, a mocap hiccup delivering ten at once) gives one
/// field, and a faster stream is held to the cap, each held drone published when its cap
/// allows.
pub(crate) fn run_loop(
    mut logic: WakeLogic,
    fleet_ids: Vec<String>,
    rate_hz: f64,
    discover: bool,
    duration_s: Option<f64>,
    stop: &std::sync::atomic::AtomicBool,
) -> anyhow::Result<()> {
    use anyhow::Context as _;
    use std::sync::atomic::Ordering;

    let ids = fleet_ids.clone();
    let (mut node, (mut inputs, mut pubs)) = build_node("/", "wake_sim", move |node| {
        let inputs = PoseInputs::new(node, ids.iter().map(String::as_str), discover)?;
        let mut pubs: BTreeMap<String, Publisher<WakeField>> = BTreeMap::new();
        for id in &ids {
            let p = node.publisher::<WakeField>(&format!("/{id}/wake"), &qos::reliable(10))?;
            pubs.insert(id.clone(), p);
        }
        Ok((inputs, pubs))
    })
    .context("starting the ROS node")?;
    let mut waiter = Waiter::new()?;
    inputs.attach(&waiter, None)?;
    tracing::info!(
        node = %node.fully_qualified_name(),
        domain_id = node.domain_id(),
        rate_hz,
        drones = ?fleet_ids,
        discovery = discover && inputs.discovery.is_some(),
        "wake_sim_node running (event-driven: a field per new pose of each drone, capped near rate_hz)"
    );
    // Endpoints exist: a later exit is not a start-up stall (see `anseroids launch`).
    println!("READY wake_sim drones={}", fleet_ids.len());
    let start = Instant::now();
    let period = Duration::from_secs_f64(1.0 / rate_hz.max(1e-3));
    let mut schedule = PublishSchedule::new(rate_hz * RATE_HEADROOM, PUBLISH_BURST);
    let mut latency = LatencyWindow::default();
    // pose received by RustDDS → this thread runs again
    let mut recv_to_woke = LatencyWindow::default();
    let mut woke_s = now_s();
    let mut published: u64 = 0;
    let mut last_freshness = Instant::now();
    let mut last_report = Instant::now();
    // Everything is drained first, after a timeout and after discovery; otherwise only the
    // subscriptions the wake-up names.
    let mut woken: Option<Vec<usize>> = None;
    let mut last_full_drain = Instant::now();
    loop {
        if stop.load(Ordering::SeqCst)
            || duration_s.is_some_and(|d| start.elapsed().as_secs_f64() >= d)
        {
            break;
        }
        let known = inputs.len();
        inputs.discover(&mut node)?;
        if inputs.len() != known || last_full_drain.elapsed() >= MAX_SLEEP {
            woken = None;
        }
        let now = now_s();
        if last_freshness.elapsed() >= period {
            last_freshness = Instant::now();
            logic.update_freshness(now);
        }
        let arrivals = match woken.take() {
            Some(keys) => inputs.drain_keys(&keys, now),
            None => {
                last_full_drain = Instant::now();
                inputs.drain_timed(now)
            }
        };
        for a in arrivals {
            recv_to_woke.push_s(woke_s - a.recv_s);
            if logic.on_pose(&a.id, a.stamp_s, a.pose, now) == PoseVerdict::Accepted {
                schedule.on_input(&a.id, a.recv_s);
            }
        }
        for (id, arrival_s) in schedule.due(now) {
            let Some(o) = logic.field_for(&id, now) else {
                continue;
            };
            if !pubs.contains_key(&o.id) {
                let p =
                    node.publisher::<WakeField>(&format!("/{}/wake", o.id), &qos::reliable(10))?;
                pubs.insert(o.id.clone(), p);
            }
            if let Some(p) = pubs.get(&o.id) {
                match p.publish(wake_msg(&o, now)) {
                    Ok(()) => {
                        published += 1;
                        latency.push_s(now_s() - arrival_s);
                    }
                    Err(e) => tracing::warn!(drone = %o.id, error = %e, "wake publish failed"),
                }
            }
        }
        if last_report.elapsed() >= Duration::from_secs(10) {
            last_report = Instant::now();
            let s = logic.view().stats();
            let lat = latency.take_summary();
            let rw = recv_to_woke.take_summary();
            tracing::info!(
                fresh = ?logic.view().fresh_ids(now),
                accepted = s.accepted,
                non_finite = s.non_finite,
                duplicate = s.duplicate,
                out_of_order = s.out_of_order,
                published,
                held_by_rate_cap = schedule.held(),
                pose_to_wake_p50_us = lat.map(|l| l.p50_us.round()),
                pose_to_wake_p99_us = lat.map(|l| l.p99_us.round()),
                pose_to_wake_max_us = lat.map(|l| l.max_us.round()),
                recv_to_woke_p50_us = rw.map(|l| l.p50_us.round()),
                recv_to_woke_p99_us = rw.map(|l| l.p99_us.round()),
                "wake_sim_node stats"
            );
        }
        let (wall, inst) = (now_s(), Instant::now());
        let deadline = schedule
            .next_due()
            .map_or(inst + MAX_SLEEP, |t| instant_at(t, wall, inst));
        let keys = waiter.wait_until(deadline).context("waiting for poses")?;
        woke_s = now_s();
        woken = (!keys.is_empty()).then_some(keys);
    }
    tracing::info!("wake_sim_node stopping");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_of_a_rotation_about_z() {
        let a: f64 = 0.7;
        let y = quaternion_yaw(0.0, 0.0, (a / 2.0).sin(), (a / 2.0).cos());
        assert!((y - a).abs() < 1e-12);
        assert!(
            quaternion_yaw(0.0, 0.0, 0.0, 0.0).is_nan(),
            "zero quaternion rejected"
        );
        assert!(quaternion_yaw(f64::NAN, 0.0, 0.0, 1.0).is_nan());
    }

    #[test]
    fn pose_topics_are_recognised_by_name() {
        assert_eq!(pose_topic_id("rt/cf6/pose"), Some("cf6"));
        assert_eq!(pose_topic_id("rt/cf6/wake"), None);
        assert_eq!(pose_topic_id("rt/a/b/pose"), None);
        assert_eq!(pose_topic_id("rt/pose"), None);
        assert_eq!(pose_topic_id("rt/9x/pose"), None);
    }

    #[test]
    fn unset_stamp_is_replaced_by_receive_time() {
        let mut m = PoseStamped::default();
        m.pose.orientation.w = 1.0;
        assert_eq!(pose_from_msg(&m, 12.5).0, 12.5);
        m.header.stamp = Time {
            sec: 3,
            nanosec: 500_000_000,
        };
        assert_eq!(pose_from_msg(&m, 12.5).0, 3.5);
    }
}
