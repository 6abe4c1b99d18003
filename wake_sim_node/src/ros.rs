//! The only module of this crate that touches ROS: pose subscriptions (with discovery of new
//! `/<id>/pose` topics, shared with `anseroid_node`), message ↔ logic mapping and the
//! wake node's loop.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use anseroids_msgs::anseroids_msgs::msg::WakeField;
use anseroids_msgs::builtin_interfaces::msg::Time;
use anseroids_msgs::geometry_msgs::msg::{PoseStamped, Vector3};
use anseroids_msgs::std_msgs::msg::Header;
use anseroids_ros::{qos, Publisher, RosNode, Subscription};

use crate::fleet_view::LabPose;
use crate::logic::{WakeLogic, WakeOutput};
use crate::runtime::{now_s, Ticker};

/// DDS type name of `geometry_msgs/msg/PoseStamped` as discovery reports it.
const POSE_DDS_TYPE: &str = "geometry_msgs::msg::dds_::PoseStamped_";
/// How often the discovery database is scanned for new pose topics.
const DISCOVERY_PERIOD: Duration = Duration::from_secs(1);
/// `frame_id` of published wake fields: the model plane (equals the lab `world` frame when the
/// fleet file's `lab` transform is the identity).
pub const WAKE_FRAME_ID: &str = "model";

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
}

impl PoseInputs {
    /// Subscribes `/<id>/pose` for each of `ids`; `discover` enables topic discovery.
    pub fn new<'a>(
        node: &mut RosNode,
        ids: impl IntoIterator<Item = &'a str>,
        discover: bool,
    ) -> anyhow::Result<Self> {
        let mut s = Self {
            subs: BTreeMap::new(),
            discovery: None,
            last_scan: Instant::now() - DISCOVERY_PERIOD,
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

    fn add(&mut self, node: &mut RosNode, id: &str) -> anyhow::Result<()> {
        if self.subs.contains_key(id) {
            return Ok(());
        }
        let topic = format!("/{id}/pose");
        let sub = node.subscription::<PoseStamped>(&topic, &qos::sensor_data(10))?;
        tracing::info!(%topic, "subscribed");
        self.subs.insert(id.to_string(), sub);
        Ok(())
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
        let mut out = Vec::new();
        for (id, sub) in &self.subs {
            match sub.try_recv_all() {
                Ok(msgs) => {
                    for rx in msgs {
                        let (st, p) = pose_from_msg(&rx.message, now);
                        out.push((id.clone(), st, p));
                    }
                }
                Err(e) => tracing::warn!(topic = %sub.topic(), error = %e, "pose read failed"),
            }
        }
        out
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

/// Runs the wake node until `stop` or `duration_s`.
pub(crate) fn run_loop(
    mut logic: WakeLogic,
    fleet_ids: Vec<String>,
    rate_hz: f64,
    discover: bool,
    duration_s: Option<f64>,
    stop: &std::sync::atomic::AtomicBool,
) -> anyhow::Result<()> {
    let mut node = RosNode::new("/", "wake_sim")?;
    let mut inputs = PoseInputs::new(&mut node, fleet_ids.iter().map(String::as_str), discover)?;
    let mut pubs: BTreeMap<String, Publisher<WakeField>> = BTreeMap::new();
    for id in &fleet_ids {
        let p = node.publisher::<WakeField>(&format!("/{id}/wake"), &qos::reliable(10))?;
        pubs.insert(id.clone(), p);
    }
    tracing::info!(
        node = %node.fully_qualified_name(),
        domain_id = node.domain_id(),
        rate_hz,
        drones = ?fleet_ids,
        discovery = discover && inputs.discovery.is_some(),
        "wake_sim_node running"
    );
    let start = Instant::now();
    let mut ticker = Ticker::new(rate_hz);
    let mut last_report = Instant::now();
    while ticker.wait(stop) {
        if duration_s.is_some_and(|d| start.elapsed().as_secs_f64() >= d) {
            break;
        }
        inputs.discover(&mut node)?;
        let now = now_s();
        for (id, st, p) in inputs.drain(now) {
            logic.on_pose(&id, st, p, now);
        }
        for o in logic.tick(now) {
            if !pubs.contains_key(&o.id) {
                let p =
                    node.publisher::<WakeField>(&format!("/{}/wake", o.id), &qos::reliable(10))?;
                pubs.insert(o.id.clone(), p);
            }
            if let Some(p) = pubs.get(&o.id) {
                if let Err(e) = p.publish(wake_msg(&o, now)) {
                    tracing::warn!(drone = %o.id, error = %e, "wake publish failed");
                }
            }
        }
        if last_report.elapsed() >= Duration::from_secs(10) {
            last_report = Instant::now();
            let s = logic.view().stats();
            tracing::info!(
                fresh = ?logic.view().fresh_ids(now),
                accepted = s.accepted,
                non_finite = s.non_finite,
                duplicate = s.duplicate,
                out_of_order = s.out_of_order,
                overruns = ticker.overruns,
                "wake_sim_node stats"
            );
        }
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
