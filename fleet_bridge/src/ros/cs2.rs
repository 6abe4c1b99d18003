//! The crazyswarm2 side of every drone: its topics and services ([`Cs2Io`]), the backend's
//! [`Cs2Transport`] over them, and the start-up discovery of each drone's services.

use crate::backend::crazyswarm2::{Cs2Transport, Ticket};
use crate::main_loop::{discover, DiscoveryPolicy};
use crazyswarm2::wire;
use crazyswarm2::{DroneId, DroneOp};
use fleet::SetpointKind;
use msg::crazyflie_interfaces::msg::{FullState, Hover, Status, VelocityWorld};
use msg::crazyflie_interfaces::srv::{Arm, Land, NotifySetpointsStop, Takeoff};
use msg::std_srvs::srv::Empty;
use node_kit::stop::signal_count;
use node_kit::{Clock, NodeClock, SystemClock};
use ros_io::{convert, qos, Publisher, RequestId, RosError, RosNode, ServiceClient, Subscription};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// ROS side of the crazyswarm2 protocol for one drone.
pub(super) struct Cs2Io {
    pub(super) vel: Publisher<VelocityWorld>,
    pub(super) hover: Publisher<Hover>,
    pub(super) full: Publisher<FullState>,
    pub(super) arm: ServiceClient<Arm>,
    pub(super) takeoff: ServiceClient<Takeoff>,
    pub(super) land: ServiceClient<Land>,
    pub(super) notify: ServiceClient<NotifySetpointsStop>,
    pub(super) emergency: ServiceClient<Empty>,
    /// crazyswarm2's `/<id>/status` (battery), best effort: it is telemetry.
    pub(super) status: Subscription<Status>,
    pub(super) pending: Vec<(RequestId, Ticket)>,
    pub(super) ready: bool,
}

/// The crazyswarm2 endpoints of every drone, shared by the backend's transport and
/// [`BridgeIo`], which swaps them for new ones when it restarts the participant.
pub(super) type Cs2Endpoints = Arc<Mutex<BTreeMap<DroneId, Cs2Io>>>;

pub(super) fn lock(e: &Cs2Endpoints) -> std::sync::MutexGuard<'_, BTreeMap<DroneId, Cs2Io>> {
    // one thread uses it; a panic elsewhere cannot leave the map half-written
    e.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// [`Cs2Transport`] over `ros_io`.
pub(super) struct RosCs2Transport {
    pub(super) drones: Cs2Endpoints,
    pub(super) next_ticket: u64,
    /// Stamps the setpoints.
    pub(super) clock: NodeClock,
}

impl RosCs2Transport {
    pub(super) fn new(drones: Cs2Endpoints, clock: NodeClock) -> Self {
        Self {
            drones,
            next_ticket: 0,
            clock,
        }
    }
}

/// Every drone's crazyswarm2 endpoints on `node`, none ready yet.
pub(super) fn cs2_endpoints(
    node: &mut RosNode,
    ids: &[DroneId],
    progress: &dyn Fn(),
) -> Result<BTreeMap<DroneId, Cs2Io>, RosError> {
    let q = qos::reliable(10);
    let mut drones = BTreeMap::new();
    for id in ids {
        let io = Cs2Io {
            vel: node.publisher(&format!("/{id}/cmd_velocity_world"), &q)?,
            hover: node.publisher(&format!("/{id}/cmd_hover"), &q)?,
            full: node.publisher(&format!("/{id}/cmd_full_state"), &q)?,
            arm: node.client(&format!("/{id}/arm"))?,
            takeoff: node.client(&format!("/{id}/takeoff"))?,
            land: node.client(&format!("/{id}/land"))?,
            notify: node.client(&format!("/{id}/notify_setpoints_stop"))?,
            emergency: node.client(&format!("/{id}/emergency"))?,
            status: node.subscription(&format!("/{id}/status"), &qos::sensor_data(10))?,
            pending: Vec::new(),
            ready: false,
        };
        drones.insert(id.clone(), io);
        progress();
    }
    Ok(drones)
}

impl RosCs2Transport {
    /// Find every drone's four services (five with `arm` for a drone that needs arming) and a
    /// subscriber on its setpoint topic ([`discover`]: round-robin, backoff, a report per
    /// missing drone naming what is missing); a drone not found by the deadline stays not
    /// ready, so it never connects, never takes off and is never commanded. Returns how many
    /// were found.
    pub(super) fn discover(
        &mut self,
        node: &RosNode,
        policy: &DiscoveryPolicy,
        need: &Cs2Needs,
        progress: &dyn Fn(),
    ) -> usize {
        let mut drones = lock(&self.drones);
        let ids: Vec<DroneId> = drones.keys().cloned().collect();
        // A found service stays found; only the missing ones are waited on, briefly.
        let slice = Duration::from_millis(20);
        let view = &*drones;
        let found = discover(
            &ids,
            policy,
            // finding services is a middleware wait: real time, whatever the flight runs on
            &SystemClock::new(),
            |id| {
                progress();
                let io = view.get(id).ok_or_else(|| "unknown drone".to_owned())?;
                let check = |ok: bool, service: &str| match ok {
                    true => Ok(()),
                    false => Err(format!("/{id}/{service} not matched")),
                };
                check(node.wait_for_service(&io.takeoff, slice).is_ok(), "takeoff")?;
                check(node.wait_for_service(&io.land, slice).is_ok(), "land")?;
                check(
                    node.wait_for_service(&io.notify, slice).is_ok(),
                    "notify_setpoints_stop",
                )?;
                check(
                    node.wait_for_service(&io.emergency, slice).is_ok(),
                    "emergency",
                )?;
                if need.arming.contains(id) {
                    check(node.wait_for_service(&io.arm, slice).is_ok(), "arm")?;
                }
                // Setpoints nobody reads: the drone would take off and never move.
                let topic = format!("/{id}/{}", need.setpoint.topic());
                match node.has_remote_reader(&topic) {
                    true => Ok(()),
                    false => Err(missing_setpoint_reader(&topic, need.setpoint)),
                }
            },
            || signal_count() > 0,
        );
        for id in found.found.keys() {
            if let Some(io) = drones.get_mut(id) {
                io.ready = true;
            }
        }
        found.found.len()
    }
}

/// What discovery waits for besides the four services every drone has.
pub(super) struct Cs2Needs {
    pub(super) setpoint: SetpointKind,
    /// Drones armed before take-off: their `/<id>/arm` must be there too.
    pub(super) arming: std::collections::BTreeSet<DroneId>,
}

/// Why a drone whose setpoint topic nobody subscribes to stays on the ground, and the fix.
pub(super) fn missing_setpoint_reader(topic: &str, kind: SetpointKind) -> String {
    match kind {
        SetpointKind::VelocityWorld => format!(
            "{topic} has no subscriber: crazyswarm2 subscribes to it from 1.0.4 on (cflib and \
             cpp backends; its sim backend never does): update to crazyswarm2 >= 1.0.4 or set \
             `lab.setpoint: full_state`"
        ),
        SetpointKind::FullState | SetpointKind::Hover => format!(
            "{topic} has no subscriber: no crazyswarm2 server flies this drone (every \
             crazyswarm2 backend subscribes to it)"
        ),
    }
}

pub(super) fn collect<S: msg::RosService>(
    c: &ServiceClient<S>,
    pending: &mut Vec<(RequestId, Ticket)>,
    id: &DroneId,
    out: &mut Vec<(DroneId, Ticket)>,
) {
    loop {
        match c.try_response() {
            Ok(Some((rid, _))) => {
                if let Some(i) = pending.iter().position(|(r, _)| *r == rid) {
                    out.push((id.clone(), pending.swap_remove(i).1));
                }
            }
            Ok(None) => return,
            Err(e) => {
                tracing::debug!(drone = %id, "reading a service response failed: {e}");
                return;
            }
        }
    }
}

impl Cs2Transport for RosCs2Transport {
    fn has_drone(&self, id: &DroneId) -> bool {
        lock(&self.drones).contains_key(id)
    }
    fn is_ready(&self, id: &DroneId) -> bool {
        lock(&self.drones).get(id).is_some_and(|d| d.ready)
    }
    fn publish_velocity_world(
        &mut self,
        id: &DroneId,
        mut msg: VelocityWorld,
    ) -> Result<(), String> {
        let drones = lock(&self.drones);
        let io = drones.get(id).ok_or("unknown drone")?;
        msg.header.stamp = convert::stamp(self.clock.wall());
        io.vel.publish(msg).map_err(|e| e.to_string())
    }
    fn publish_hover(&mut self, id: &DroneId, mut msg: Hover) -> Result<(), String> {
        let drones = lock(&self.drones);
        let io = drones.get(id).ok_or("unknown drone")?;
        msg.header.stamp = convert::stamp(self.clock.wall());
        io.hover.publish(msg).map_err(|e| e.to_string())
    }
    fn publish_full_state(&mut self, id: &DroneId, mut msg: FullState) -> Result<(), String> {
        let drones = lock(&self.drones);
        let io = drones.get(id).ok_or("unknown drone")?;
        msg.header.stamp = convert::stamp(self.clock.wall());
        msg.header.frame_id = fleet::geometry::WORLD_FRAME_ID.to_owned();
        io.full.publish(msg).map_err(|e| e.to_string())
    }
    fn send_request(&mut self, id: &DroneId, req: &DroneOp) -> Result<Ticket, String> {
        let mut drones = lock(&self.drones);
        let io = drones.get_mut(id).ok_or("unknown drone")?;
        let rid = match *req {
            DroneOp::Takeoff {
                height_m,
                duration_s,
            } => io.takeoff.send(wire::takeoff_request(height_m, duration_s)),
            DroneOp::Land {
                height_m,
                duration_s,
            } => io.land.send(wire::land_request(height_m, duration_s)),
            DroneOp::NotifySetpointsStop { remain_valid_ms } => {
                io.notify.send(wire::notify_request(remain_valid_ms))
            }
            DroneOp::EmergencyStop => io.emergency.send(Default::default()),
            DroneOp::Arm(arm) => io.arm.send(wire::arm_request(arm)),
            DroneOp::VelocityWorld(_) | DroneOp::Hover(_) | DroneOp::FullState(_) => {
                return Err(format!("{} is a topic, not a service", req.endpoint()))
            }
        }
        .map_err(|e| e.to_string())?;
        self.next_ticket += 1;
        let t = Ticket(self.next_ticket);
        io.pending.push((rid, t));
        // Bound the bookkeeping of requests that never get an answer.
        if io.pending.len() > 64 {
            io.pending.remove(0);
        }
        Ok(t)
    }
    fn poll_responses(&mut self) -> Vec<(DroneId, Ticket)> {
        let mut out = Vec::new();
        for (id, io) in lock(&self.drones).iter_mut() {
            collect(&io.arm, &mut io.pending, id, &mut out);
            collect(&io.takeoff, &mut io.pending, id, &mut out);
            collect(&io.land, &mut io.pending, id, &mut out);
            collect(&io.notify, &mut io.pending, id, &mut out);
            collect(&io.emergency, &mut io.pending, id, &mut out);
        }
        out
    }
    fn poll_status(&mut self) -> Vec<(DroneId, Status)> {
        let mut out = Vec::new();
        for (id, io) in lock(&self.drones).iter() {
            match io.status.try_recv_all() {
                Ok(v) => out.extend(v.into_iter().map(|r| (id.clone(), r.message))),
                Err(e) => tracing::debug!(drone = %id, "/{id}/status read: {e}"),
            }
        }
        out
    }
}
