//! The bridge's transport: its own topics and service, every endpoint on one participant,
//! and the in-process restart of a dead participant ([`BridgeIo`], the loop's [`LoopIo`]).

use super::cs2::{cs2_endpoints, lock, Cs2Endpoints, Cs2Io};
use crate::main_loop::{Inputs, LoopIo};
use crate::messages::{self, StdEmpty};
use crate::safety::DroneHealth;
use crazyswarm2::DroneId;
use fleet::{FrameMotion, PoseSource, MODEL_FRAME_TOPIC};
use msg::anseroids_msgs::msg::{DroneHealth as DroneHealthMsg, ModelFrame};
use msg::geometry_msgs::msg::{PoseStamped, Twist};
use msg::motion_capture_tracking_interfaces::msg::NamedPoseArray;
use msg::std_srvs::srv::{Empty, EmptyResponse};
use msg::tf2_msgs::msg::TFMessage;
use node_kit::stop::signal_count;
use node_kit::{Clock, MonoTime, NodeClock};
use ros_io::{
    convert, qos, Publisher, RosError, RosNode, ServiceServer, ServiceStyle, StallGuard,
    Subscription,
};
use std::collections::BTreeMap;

/// The bridge's own topics and service (those of the drones are in [`Cs2Io`]).
pub(super) struct BridgeTopics {
    /// `/<id>/pose` per drone (`fleet.pose_source: per_drone`; empty with `mocap`).
    pub(super) poses: Vec<Subscription<PoseStamped>>,
    /// `/poses` (`fleet.pose_source: mocap`).
    pub(super) mocap: Option<Subscription<NamedPoseArray>>,
    /// `/tf` (`fleet.pose_source: tf`).
    pub(super) tf: Option<Subscription<TFMessage>>,
    pub(super) cmds: Vec<Subscription<Twist>>,
    pub(super) health: Vec<Publisher<DroneHealthMsg>>,
    pub(super) frame: Publisher<ModelFrame>,
    pub(super) estop_srv: ServiceServer<Empty>,
    pub(super) estop_topic: Subscription<StdEmpty>,
}

/// Every endpoint of the bridge on `node`: its own topics, and the drones' crazyswarm2 ones
/// when `cs2`, services in `style`. Run by [`RosNode::build`] (it may run more than once).
pub(super) fn endpoints(
    node: &mut RosNode,
    ids: &[DroneId],
    cs2: bool,
    style: ServiceStyle,
    source: PoseSource,
    progress: &dyn Fn(),
) -> Result<(BridgeTopics, Option<BTreeMap<DroneId, Cs2Io>>), RosError> {
    node.set_service_style(style);
    let (q, sensor) = (qos::reliable(10), qos::sensor_data(10));
    let mut t = BridgeTopics {
        poses: Vec::new(),
        mocap: match source {
            PoseSource::Mocap => Some(node.subscription(fleet::MOCAP_POSES_TOPIC, &sensor)?),
            PoseSource::PerDrone | PoseSource::Tf => None,
        },
        tf: match source {
            PoseSource::Tf => {
                Some(node.subscription(ros_io::tf::TF_TOPIC, &ros_io::tf::tf_reader_qos())?)
            }
            PoseSource::PerDrone | PoseSource::Mocap => None,
        },
        cmds: Vec::new(),
        health: Vec::new(),
        frame: node.publisher(MODEL_FRAME_TOPIC, &qos::latched(1))?,
        estop_srv: node.server::<Empty>("/emergency_stop")?,
        estop_topic: node.subscription::<StdEmpty>("/emergency_stop", &q)?,
    };
    for id in ids {
        if source == PoseSource::PerDrone {
            t.poses
                .push(node.subscription(&format!("/{id}/pose"), &sensor)?);
        }
        t.cmds
            .push(node.subscription(&format!("/{id}/cmd_vel"), &q)?);
        t.health.push(node.publisher(&format!("/{id}/health"), &q)?);
        progress();
    }
    let cs2 = match cs2 {
        true => Some(cs2_endpoints(node, ids, progress)?),
        false => None,
    };
    Ok((t, cs2))
}

/// Transport restarts after which the bridge gives up on its middleware.
pub(super) const MAX_TRANSPORT_RESTARTS: u32 = 5;

pub(super) struct BridgeIo {
    pub(super) ids: Vec<DroneId>,
    pub(super) style: ServiceStyle,
    pub(super) source: PoseSource,
    pub(super) topics: BridgeTopics,
    /// Shared with the crazyswarm2 backend's transport (`None`: direct radio).
    pub(super) cs2: Option<Cs2Endpoints>,
    pub(super) restarts: u32,
    /// The node's one clock: the loop runs on it, and it stamps what is published.
    pub(super) clock: NodeClock,
    /// Last, so the endpoints above are dropped before it: an endpoint dropped after its
    /// participant logs a RustDDS ERROR as it is removed (a clean stop looked like a failure).
    pub(super) node: RosNode,
}

impl BridgeIo {
    /// A fresh participant and every endpoint, swapped in for the dead ones; the drones that
    /// were ready stay ready (their servers did not change). The dead participant and its
    /// endpoints are leaked, not dropped: their threads are gone, and dropping them makes
    /// RustDDS log an error per endpoint.
    pub(super) fn restart(&mut self) -> Result<(), String> {
        if self.restarts >= MAX_TRANSPORT_RESTARTS {
            return Err(format!("{MAX_TRANSPORT_RESTARTS} restarts already"));
        }
        self.restarts += 1;
        let (ids, cs2, style, source) = (
            self.ids.clone(),
            self.cs2.is_some(),
            self.style,
            self.source,
        );
        let domain = self.node.domain_id();
        let (node, (topics, eps)) = RosNode::build(
            domain,
            "/",
            "fleet_bridge",
            StallGuard::default(),
            move |node| endpoints(node, &ids, cs2, style, source, &|| {}),
        )
        .map_err(|e| e.to_string())?;
        std::mem::forget(std::mem::replace(&mut self.node, node));
        ros_io::clock::reattach(&mut self.node, &self.clock).map_err(|e| e.to_string())?;
        std::mem::forget(std::mem::replace(&mut self.topics, topics));
        if let (Some(shared), Some(mut fresh)) = (&self.cs2, eps) {
            let mut old = lock(shared);
            for (id, io) in fresh.iter_mut() {
                io.ready = old.get(id).is_some_and(|o| o.ready);
            }
            std::mem::forget(std::mem::replace(&mut *old, fresh));
        }
        Ok(())
    }
}

impl LoopIo for BridgeIo {
    fn signals(&self) -> usize {
        signal_count()
    }

    fn receive(&mut self) -> Inputs {
        let mut inputs = Inputs::default();
        loop {
            match self.topics.estop_srv.try_request() {
                Ok(Some((rid, _))) => {
                    tracing::error!("/emergency_stop service called");
                    inputs.emergency_stop = true;
                    if let Err(e) = self.topics.estop_srv.respond(rid, EmptyResponse::default()) {
                        tracing::warn!("answering /emergency_stop: {e}");
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    tracing::warn!("/emergency_stop service: {e}");
                    break;
                }
            }
        }
        match self.topics.estop_topic.try_recv_all() {
            Ok(v) if !v.is_empty() => {
                tracing::error!("/emergency_stop topic message");
                inputs.emergency_stop = true;
            }
            Ok(_) => {}
            Err(e) => tracing::warn!("/emergency_stop topic: {e}"),
        }
        inputs.poses = self.receive_poses();
        for (k, id) in self.ids.iter().enumerate() {
            match self.topics.cmds[k].try_recv_all() {
                Ok(v) => inputs.twists.extend(
                    v.into_iter()
                        .map(|r| (id.clone(), r.message, Some(r.publisher))),
                ),
                Err(e) => tracing::debug!(drone = %id, "cmd_vel read: {e}"),
            }
        }
        inputs
    }

    fn publish_health(&mut self, health: &[DroneHealth]) {
        let stamp = convert::stamp(self.clock.wall());
        for h in health {
            if let Some(k) = self.ids.iter().position(|i| *i == h.id) {
                if let Err(e) =
                    self.topics.health[k].publish(messages::health_to_msg(h, stamp.clone()))
                {
                    tracing::debug!(drone = %h.id, "health publish: {e}");
                }
            }
        }
    }

    fn publish_frame(&mut self, frame: &FrameMotion<MonoTime>, moving: bool) {
        // the loop runs on a monotonic clock: the frame holds now, on the wall clock poses use
        let stamped = frame.restamp(self.clock.wall());
        if let Err(e) = self
            .topics
            .frame
            .publish(convert::frame_to_msg(&stamped, moving))
        {
            tracing::debug!("model frame publish: {e}");
        }
    }

    fn ready(&mut self, drones: usize, connected: usize) {
        node_kit::ready::announce(&format!(
            "READY fleet_bridge drones={drones} connected={connected}"
        ));
    }

    fn transport_alive(&self) -> bool {
        self.node.transport_alive()
    }

    fn restart_transport(&mut self) -> Result<(), String> {
        self.restart()
    }

    fn transport_restarted(&mut self, n: u64) {
        println!("TRANSPORT_RESTARTED fleet_bridge n={n}");
    }
}

impl BridgeIo {
    /// Every pose received since the last call, as `/<id>/pose` messages: from `/poses` each
    /// entry named after one of the drones, with the array's header; from `/tf` each
    /// transform whose child frame is one of the drones, with its own header.
    pub(super) fn receive_poses(&mut self) -> Vec<(DroneId, PoseStamped, Option<String>)> {
        let mut out = Vec::new();
        if let Some(sub) = &self.topics.mocap {
            match sub.try_recv_all() {
                Ok(v) => {
                    for r in v {
                        for e in &r.message.poses {
                            if let Some(id) = self.ids.iter().find(|i| i.as_str() == e.name) {
                                let m = PoseStamped {
                                    header: r.message.header.clone(),
                                    pose: e.pose.clone(),
                                };
                                out.push((id.clone(), m, Some(r.publisher.clone())));
                            }
                        }
                    }
                }
                Err(e) => tracing::debug!("/poses read: {e}"),
            }
        }
        if let Some(sub) = &self.topics.tf {
            match sub.try_recv_all() {
                Ok(v) => {
                    for r in v {
                        for (child, m) in ros_io::tf::poses_of(&r.message) {
                            if let Some(id) = self.ids.iter().find(|i| i.as_str() == child) {
                                out.push((id.clone(), m, Some(r.publisher.clone())));
                            }
                        }
                    }
                }
                Err(e) => tracing::debug!("/tf read: {e}"),
            }
        }
        for (id, sub) in self.ids.iter().zip(&self.topics.poses) {
            match sub.try_recv_all() {
                Ok(v) => out.extend(
                    v.into_iter()
                        .map(|r| (id.clone(), r.message, Some(r.publisher))),
                ),
                Err(e) => tracing::debug!(drone = %id, "pose read: {e}"),
            }
        }
        out
    }
}
