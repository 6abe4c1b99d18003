//! [`Crazyswarm2Backend`]: the bridge's backend for the `mock` and `crazyswarm2` fleet backends,
//! speaking crazyswarm2's per-drone protocol (topics `/<id>/cmd_velocity_world`,
//! `/<id>/cmd_hover`; services `/<id>/takeoff`, `land`, `notify_setpoints_stop`, `emergency`).
//!
//! Pure request bookkeeping over a [`Cs2Transport`] (the ROS side lives in `crate::ros`), so it is
//! tested without DDS. Nothing blocks: a service call is *sent* and its response *polled* later.
//! Per drone at most one request is in flight; the next waits in a queue until the previous one
//! is answered or times out. This keeps `notify_setpoints_stop` strictly before `land` on the wire
//! (two services have no ordering guarantee otherwise). A refused send or a timeout marks only
//! that drone as failed ([`LinkState::Failed`] with the error text); the other drones go on.
//! Emergency stop skips the queue, drops what was waiting, and is re-sent at most every
//! [`Cs2Options::estop_resend_s`] while the bridge keeps asking.
//!
//! Battery: crazyswarm2 publishes `/<id>/status` (`crazyflie_interfaces/Status`,
//! `battery_voltage` in V); the transport hands those over in [`Cs2Transport::poll_status`],
//! [`Crazyswarm2Backend::pump`] keeps the latest plausible voltage per drone and
//! [`FleetBackend::poll_telemetry`] reports it as `battery_v`, so the bridge's low-battery rule
//! works the same for crazyswarm2 and the mock fleet.

use crate::backend::{BackendError, ControllerRead, FleetBackend, LinkState, Telemetry};
use crazyswarm2::wire;
use crazyswarm2::{Crazyswarm2Server, DroneId, DroneOp};
use msg::crazyflie_interfaces::msg::{FullState, Hover, Status, VelocityWorld};
use node_kit::MonoTime;
use std::collections::{BTreeMap, VecDeque};

/// Handle of one sent request, unique per transport.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Ticket(pub u64);

/// What the backend needs from the middleware. Every method must return at once.
pub trait Cs2Transport {
    /// True when this transport has topics and services for the drone.
    fn has_drone(&self, id: &DroneId) -> bool;
    /// True when the drone's services were discovered (requests sent before are lost).
    fn is_ready(&self, id: &DroneId) -> bool;
    /// Publish on `/<id>/cmd_velocity_world` (the transport fills the header stamp).
    fn publish_velocity_world(&mut self, id: &DroneId, msg: VelocityWorld) -> Result<(), String>;
    /// Publish on `/<id>/cmd_hover` (the transport fills the header stamp).
    fn publish_hover(&mut self, id: &DroneId, msg: Hover) -> Result<(), String>;
    /// Publish on `/<id>/cmd_full_state` (the transport fills the header stamp).
    fn publish_full_state(&mut self, id: &DroneId, msg: FullState) -> Result<(), String>;
    /// Send a service request (arm, takeoff, land, notify_setpoints_stop, emergency) without
    /// waiting.
    /// `Err` = refused at once (the drone is marked failed); streamed ops are refused.
    fn send_request(&mut self, id: &DroneId, req: &DroneOp) -> Result<Ticket, String>;
    /// Responses received since the last call.
    fn poll_responses(&mut self) -> Vec<(DroneId, Ticket)>;
    /// `/<id>/status` messages received since the last call, oldest first (none by default:
    /// a transport without telemetry reports no battery).
    fn poll_status(&mut self) -> Vec<(DroneId, Status)> {
        Vec::new()
    }
}

/// Options of the crazyswarm2 backend.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cs2Options {
    /// Which crazyswarm2 server runs (sets the `VelocityWorld.yaw_rate` sign).
    pub server: Crazyswarm2Server,
    /// A request without response after this long fails its drone, s.
    pub service_timeout_s: f64,
    /// Minimum interval between repeated emergency requests to one drone, s.
    pub estop_resend_s: f64,
}

impl Default for Cs2Options {
    fn default() -> Self {
        Self {
            server: Crazyswarm2Server::Cflib,
            service_timeout_s: crate::config::SERVICE_TIMEOUT_S,
            estop_resend_s: 0.5,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct InFlight {
    req: DroneOp,
    ticket: Ticket,
    sent_at: MonoTime,
}

#[derive(Debug, Default)]
struct DroneBook {
    connected: bool,
    queue: VecDeque<DroneOp>,
    in_flight: Option<InFlight>,
    failed: Option<String>,
    last_estop_at: Option<MonoTime>,
    answered: Vec<DroneOp>,
    /// Latest plausible `/<id>/status` battery voltage, V.
    battery_v: Option<f64>,
    /// Bridge time of the last implausible-voltage warning (rate limit 1/s).
    warned_at: Option<MonoTime>,
}

/// The crazyswarm2-protocol backend (see the module docs).
#[derive(Debug)]
pub struct Crazyswarm2Backend<T: Cs2Transport> {
    transport: T,
    opts: Cs2Options,
    drones: BTreeMap<DroneId, DroneBook>,
    last_pump: Option<MonoTime>,
    /// `stabilizer.controller` as the server's parameters told it (see
    /// [`Self::set_controllers`]).
    controllers: BTreeMap<DroneId, fleet::FirmwareController>,
}

impl<T: Cs2Transport> Crazyswarm2Backend<T> {
    /// A backend over `transport` for the given drones.
    pub fn new(transport: T, ids: impl IntoIterator<Item = DroneId>, opts: Cs2Options) -> Self {
        Self {
            transport,
            opts,
            drones: ids
                .into_iter()
                .map(|id| (id, DroneBook::default()))
                .collect(),
            last_pump: None,
            controllers: BTreeMap::new(),
        }
    }
    /// The controllers read from the server's `<id>.params.stabilizer.controller` parameters
    /// before take-off; a drone left out is [`ControllerRead::Unknown`].
    pub fn set_controllers(&mut self, c: BTreeMap<DroneId, fleet::FirmwareController>) {
        self.controllers = c;
    }
    /// The transport (tests inspect what was sent).
    pub fn transport(&self) -> &T {
        &self.transport
    }
    /// Mutable transport.
    pub fn transport_mut(&mut self) -> &mut T {
        &mut self.transport
    }
    /// Last error of a drone, if it is marked failed.
    pub fn failure(&self, id: &DroneId) -> Option<&str> {
        self.drones.get(id).and_then(|d| d.failed.as_deref())
    }
    /// Requests of a drone that got a response, oldest first.
    pub fn answered(&self, id: &DroneId) -> &[DroneOp] {
        self.drones.get(id).map_or(&[], |d| d.answered.as_slice())
    }
    /// True when no request is in flight or queued for any drone.
    pub fn is_idle(&self) -> bool {
        self.drones
            .values()
            .all(|d| d.in_flight.is_none() && d.queue.is_empty())
    }

    /// Collect responses, fail timed-out requests and send queued ones. Idempotent per `now`;
    /// also run from [`FleetBackend::poll_telemetry`], so the bridge drives it every tick.
    pub fn pump(&mut self, now: MonoTime) {
        self.last_pump = Some(now);
        for (id, ticket) in self.transport.poll_responses() {
            let Some(d) = self.drones.get_mut(&id) else {
                continue;
            };
            match d.in_flight {
                Some(f) if f.ticket == ticket => {
                    tracing::debug!(drone = %id, service = f.req.endpoint(), "response");
                    d.in_flight = None;
                    d.failed = None;
                    d.answered.push(f.req);
                }
                // A late answer to a request we gave up on, or a superseded one.
                _ => tracing::debug!(drone = %id, "stale service response ignored"),
            }
        }
        for (id, status) in self.transport.poll_status() {
            let Some(d) = self.drones.get_mut(&id) else {
                continue;
            };
            match wire::battery_from_status(&status) {
                Ok(v) => d.battery_v = Some(v),
                Err(e) => {
                    if d.warned_at.is_none_or(|t| now - t >= 1.0) {
                        d.warned_at = Some(now);
                        tracing::warn!(drone = %id, "/{id}/status ignored: {e}");
                    }
                }
            }
        }
        let timeout = self.opts.service_timeout_s;
        let ids: Vec<DroneId> = self.drones.keys().cloned().collect();
        for id in ids {
            if let Some(d) = self.drones.get_mut(&id) {
                if let Some(f) = d.in_flight {
                    if now - f.sent_at > timeout {
                        let e = BackendError::Timeout {
                            id: id.clone(),
                            after_s: timeout,
                        };
                        tracing::warn!(drone = %id, service = f.req.endpoint(), "{e}");
                        d.failed = Some(format!("/{id}/{}: {e}", f.req.endpoint()));
                        d.in_flight = None;
                    }
                }
            }
            self.send_next(&id, now);
        }
    }

    /// Send queued requests of one drone until one is in flight or the queue is empty.
    /// Returns the error of the first refused send, if any.
    fn send_next(&mut self, id: &DroneId, now: MonoTime) -> Option<BackendError> {
        let mut first_err = None;
        loop {
            let Some(d) = self.drones.get_mut(id) else {
                return first_err;
            };
            if d.in_flight.is_some() {
                return first_err;
            }
            let Some(req) = d.queue.pop_front() else {
                return first_err;
            };
            match self.transport.send_request(id, &req) {
                Ok(ticket) => {
                    d.in_flight = Some(InFlight {
                        req,
                        ticket,
                        sent_at: now,
                    });
                }
                Err(reason) => {
                    let e = BackendError::Refused {
                        id: id.clone(),
                        reason: format!("/{id}/{}: {reason}", req.endpoint()),
                    };
                    tracing::warn!(drone = %id, "{e}");
                    d.failed = Some(e.to_string());
                    first_err.get_or_insert(e);
                }
            }
        }
    }

    /// Emergency stop: past the queue (dropping what waits), re-sent at most every
    /// [`Cs2Options::estop_resend_s`] until answered.
    fn emergency_stop(&mut self, id: &DroneId, now: MonoTime) -> Result<(), BackendError> {
        // The bridge skips telemetry after an emergency stop, so collect answers here.
        if self.last_pump != Some(now) {
            self.pump(now);
        }
        let resend = self.opts.estop_resend_s;
        let d = self
            .drones
            .get_mut(id)
            .ok_or_else(|| BackendError::UnknownDrone { id: id.clone() })?;
        // Whatever was waiting (take-off, land) must not go out after the stop.
        d.queue.clear();
        let confirmed = d.answered.last() == Some(&DroneOp::EmergencyStop);
        let recent = d.last_estop_at.is_some_and(|t| now - t < resend);
        if confirmed || recent {
            return Ok(());
        }
        d.last_estop_at = Some(now);
        // Even a drone that never connected gets it: stopping motors is always safe.
        match self.transport.send_request(id, &DroneOp::EmergencyStop) {
            Ok(ticket) => {
                d.in_flight = Some(InFlight {
                    req: DroneOp::EmergencyStop,
                    ticket,
                    sent_at: now,
                });
                Ok(())
            }
            Err(reason) => {
                let e = BackendError::Refused {
                    id: id.clone(),
                    reason: format!("/{id}/emergency: {reason}"),
                };
                d.failed = Some(e.to_string());
                Err(e)
            }
        }
    }

    fn book(&mut self, id: &DroneId) -> Result<&mut DroneBook, BackendError> {
        let d = self
            .drones
            .get_mut(id)
            .ok_or_else(|| BackendError::UnknownDrone { id: id.clone() })?;
        if !d.connected {
            return Err(BackendError::NotConnected { id: id.clone() });
        }
        Ok(d)
    }

    fn enqueue(&mut self, id: &DroneId, req: DroneOp, now: MonoTime) -> Result<(), BackendError> {
        self.book(id)?.queue.push_back(req);
        match self.send_next(id, now) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    fn stream_result(&mut self, id: &DroneId, r: Result<(), String>) -> Result<(), BackendError> {
        let d = self.book(id)?;
        if let Some(reason) = d.failed.clone() {
            return Err(BackendError::LinkLost {
                id: id.clone(),
                reason,
            });
        }
        r.map_err(|reason| BackendError::LinkLost {
            id: id.clone(),
            reason,
        })
    }
}

impl<T: Cs2Transport> FleetBackend for Crazyswarm2Backend<T> {
    fn connect(&mut self, id: &DroneId, _now: MonoTime) -> Result<(), BackendError> {
        if !self.drones.contains_key(id) || !self.transport.has_drone(id) {
            return Err(BackendError::UnknownDrone { id: id.clone() });
        }
        if !self.transport.is_ready(id) {
            return Err(BackendError::LinkLost {
                id: id.clone(),
                reason: format!("no crazyswarm2 server answers /{id}/takeoff (services not found)"),
            });
        }
        if let Some(d) = self.drones.get_mut(id) {
            d.connected = true;
        }
        Ok(())
    }

    fn send(&mut self, id: &DroneId, op: &DroneOp, now: MonoTime) -> Result<(), BackendError> {
        let published = match *op {
            DroneOp::VelocityWorld(sp) => {
                self.book(id)?;
                let msg = wire::velocity_world_to_msg(&sp, self.opts.server);
                self.transport.publish_velocity_world(id, msg)
            }
            DroneOp::Hover(sp) => {
                self.book(id)?;
                self.transport.publish_hover(id, wire::hover_to_msg(&sp))
            }
            DroneOp::FullState(sp) => {
                self.book(id)?;
                let msg = wire::full_state_to_msg(&sp);
                self.transport.publish_full_state(id, msg)
            }
            DroneOp::EmergencyStop => return self.emergency_stop(id, now),
            DroneOp::Arm(_)
            | DroneOp::Takeoff { .. }
            | DroneOp::Land { .. }
            | DroneOp::NotifySetpointsStop { .. } => return self.enqueue(id, *op, now),
        };
        self.stream_result(id, published)
    }

    fn firmware_controller(&mut self, id: &DroneId, _now: MonoTime) -> ControllerRead {
        self.controllers
            .get(id)
            .map_or(ControllerRead::Unknown, |c| ControllerRead::Known(*c))
    }

    fn poll_telemetry(&mut self, id: &DroneId, now: MonoTime) -> Result<Telemetry, BackendError> {
        if self.last_pump != Some(now) {
            self.pump(now);
        }
        let d = self
            .drones
            .get(id)
            .ok_or_else(|| BackendError::UnknownDrone { id: id.clone() })?;
        let link = match (d.connected, &d.failed) {
            (_, Some(_)) => LinkState::Failed,
            (true, None) => LinkState::Connected,
            (false, None) => LinkState::Disconnected,
        };
        Ok(Telemetry {
            battery_v: d.battery_v,
            link,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crazyswarm2::VelocityWorldSetpoint;
    use node_kit::MonoTime as M;

    fn takeoff(height_m: f64, duration_s: f64) -> DroneOp {
        DroneOp::Takeoff {
            height_m,
            duration_s,
        }
    }

    fn land(height_m: f64, duration_s: f64) -> DroneOp {
        DroneOp::Land {
            height_m,
            duration_s,
        }
    }

    const NOTIFY: DroneOp = DroneOp::NotifySetpointsStop { remain_valid_ms: 0 };

    /// Records everything; refuses or swallows requests per drone on demand.
    #[derive(Debug, Default)]
    struct FakeTransport {
        sent: Vec<(DroneId, DroneOp, Ticket)>,
        vel: Vec<(DroneId, VelocityWorld)>,
        refuse: Vec<DroneId>,
        unready: Vec<DroneId>,
        next: u64,
        inbox: Vec<(DroneId, Ticket)>,
        status: Vec<(DroneId, Status)>,
    }

    impl FakeTransport {
        fn answer_all(&mut self, except: &DroneId) {
            let answers: Vec<_> = self
                .sent
                .iter()
                .filter(|(id, _, _)| id != except)
                .map(|(id, _, t)| (id.clone(), *t))
                .collect();
            self.inbox.extend(answers);
        }
        fn sent_for(&self, id: &DroneId) -> Vec<DroneOp> {
            self.sent
                .iter()
                .filter(|(i, _, _)| i == id)
                .map(|(_, r, _)| *r)
                .collect()
        }
    }

    impl Cs2Transport for FakeTransport {
        fn has_drone(&self, _id: &DroneId) -> bool {
            true
        }
        fn is_ready(&self, id: &DroneId) -> bool {
            !self.unready.contains(id)
        }
        fn publish_velocity_world(
            &mut self,
            id: &DroneId,
            msg: VelocityWorld,
        ) -> Result<(), String> {
            self.vel.push((id.clone(), msg));
            Ok(())
        }
        fn publish_hover(&mut self, _id: &DroneId, _msg: Hover) -> Result<(), String> {
            Ok(())
        }
        fn publish_full_state(&mut self, _id: &DroneId, _msg: FullState) -> Result<(), String> {
            Ok(())
        }
        fn send_request(&mut self, id: &DroneId, req: &DroneOp) -> Result<Ticket, String> {
            if self.refuse.contains(id) {
                return Err("injected refusal".into());
            }
            self.next += 1;
            let t = Ticket(self.next);
            self.sent.push((id.clone(), *req, t));
            Ok(t)
        }
        fn poll_responses(&mut self) -> Vec<(DroneId, Ticket)> {
            std::mem::take(&mut self.inbox)
        }
        fn poll_status(&mut self) -> Vec<(DroneId, Status)> {
            std::mem::take(&mut self.status)
        }
    }

    fn status(volts: f32) -> Status {
        Status {
            battery_voltage: volts,
            ..Status::default()
        }
    }

    fn backend(t: FakeTransport) -> Crazyswarm2Backend<FakeTransport> {
        let mut b =
            Crazyswarm2Backend::new(t, ["a", "b"].map(DroneId::from), Cs2Options::default());
        for id in ["a", "b"].map(DroneId::from) {
            let _ = b.connect(&id, M(0.0));
        }
        b
    }

    fn link(b: &mut Crazyswarm2Backend<FakeTransport>, id: &DroneId, now: f64) -> LinkState {
        b.poll_telemetry(id, M(now))
            .map(|t| t.link)
            .unwrap_or(LinkState::Disconnected)
    }

    #[test]
    fn land_waits_for_the_notify_response_so_the_server_sees_notify_first() {
        let mut b = backend(FakeTransport::default());
        let a = DroneId::from("a");
        assert!(b.send(&a, &NOTIFY, M(1.0)).is_ok());
        assert!(b.send(&a, &land(0.0, 3.0), M(1.0)).is_ok());
        assert_eq!(
            b.transport().sent_for(&a),
            vec![DroneOp::NotifySetpointsStop { remain_valid_ms: 0 }],
            "land must not be on the wire before notify is answered"
        );
        b.transport_mut().answer_all(&DroneId::from("none"));
        b.pump(M(1.05));
        assert_eq!(
            b.transport().sent_for(&a),
            vec![
                DroneOp::NotifySetpointsStop { remain_valid_ms: 0 },
                DroneOp::Land {
                    height_m: 0.0,
                    duration_s: 3.0
                }
            ]
        );
        assert_eq!(link(&mut b, &a, 1.06), LinkState::Connected);
    }

    #[test]
    fn timeout_marks_only_the_silent_drone_failed() {
        let mut b = backend(FakeTransport::default());
        let (a, bb) = (DroneId::from("a"), DroneId::from("b"));
        assert!(b.send(&a, &takeoff(0.5, 2.0), M(0.0)).is_ok());
        assert!(b.send(&bb, &takeoff(0.5, 2.0), M(0.0)).is_ok());
        // b answers, a stays silent
        b.transport_mut().answer_all(&a);
        b.pump(M(0.5));
        assert_eq!(
            link(&mut b, &a, 0.5),
            LinkState::Connected,
            "not yet timed out"
        );
        assert_eq!(link(&mut b, &a, 1.2), LinkState::Failed);
        assert_eq!(link(&mut b, &bb, 1.2), LinkState::Connected);
        assert!(
            b.failure(&a).is_some_and(|e| e.contains("/a/takeoff")),
            "{:?}",
            b.failure(&a)
        );
        assert!(b.failure(&bb).is_none());
        // streaming to the failed drone reports the error (the bridge drops it), b is fine
        let sp = VelocityWorldSetpoint::default();
        assert!(matches!(
            b.send(&a, &DroneOp::VelocityWorld(sp), M(1.3)),
            Err(BackendError::LinkLost { .. })
        ));
        assert!(b.send(&bb, &DroneOp::VelocityWorld(sp), M(1.3)).is_ok());
        // a late answer to the given-up request does not revive it
        b.transport_mut().answer_all(&bb);
        b.pump(M(1.4));
        assert_eq!(link(&mut b, &a, 1.4), LinkState::Failed);
    }

    #[test]
    fn refused_send_fails_that_drone_at_once_and_not_the_other() {
        let t = FakeTransport {
            refuse: vec![DroneId::from("a")],
            ..FakeTransport::default()
        };
        let mut b = backend(t);
        let (a, bb) = (DroneId::from("a"), DroneId::from("b"));
        assert!(matches!(
            b.send(&a, &takeoff(0.5, 2.0), M(0.0)),
            Err(BackendError::Refused { .. })
        ));
        assert!(b.send(&bb, &takeoff(0.5, 2.0), M(0.0)).is_ok());
        assert_eq!(link(&mut b, &a, 0.01), LinkState::Failed);
        assert_eq!(link(&mut b, &bb, 0.01), LinkState::Connected);
    }

    #[test]
    fn emergency_skips_the_queue_and_is_rate_limited() {
        let mut b = backend(FakeTransport::default());
        let a = DroneId::from("a");
        assert!(b.send(&a, &NOTIFY, M(0.0)).is_ok());
        assert!(b.send(&a, &land(0.0, 3.0), M(0.0)).is_ok());
        assert!(b.send(&a, &DroneOp::EmergencyStop, M(0.01)).is_ok());
        assert!(b.send(&a, &DroneOp::EmergencyStop, M(0.02)).is_ok());
        let sent = b.transport().sent_for(&a);
        assert_eq!(
            sent,
            vec![
                DroneOp::NotifySetpointsStop { remain_valid_ms: 0 },
                DroneOp::EmergencyStop
            ],
            "sent at once, once; the queued land is dropped"
        );
        b.pump(M(0.6));
        assert!(b.send(&a, &DroneOp::EmergencyStop, M(0.6)).is_ok());
        assert_eq!(
            b.transport().sent_for(&a).len(),
            3,
            "re-sent after 0.5 s unanswered"
        );
        b.transport_mut().answer_all(&DroneId::from("none"));
        // no explicit pump: emergency_stop collects the answer itself
        assert!(b.send(&a, &DroneOp::EmergencyStop, M(1.5)).is_ok());
        assert_eq!(b.transport().sent_for(&a).len(), 3, "confirmed: no more");
    }

    #[test]
    fn velocity_world_uses_the_server_yaw_rate_convention() {
        let mut b = backend(FakeTransport::default());
        let a = DroneId::from("a");
        let sp = VelocityWorldSetpoint {
            vx_mps: 0.3,
            vy_mps: -0.1,
            vz_mps: 0.05,
            yaw_rate_radps: 0.5,
        };
        assert!(b.send(&a, &DroneOp::VelocityWorld(sp), M(0.0)).is_ok());
        let (_, m) = &b.transport().vel[0];
        assert!(
            (m.yaw_rate - 28.647_89).abs() < 1e-3,
            "cflib: +deg/s: {}",
            m.yaw_rate
        );
        assert_eq!((m.vel.x, m.vel.y, m.vel.z), (0.3, -0.1, 0.05));
    }

    #[test]
    fn connect_fails_when_services_were_not_found() {
        let t = FakeTransport {
            unready: vec![DroneId::from("b")],
            ..FakeTransport::default()
        };
        let mut b =
            Crazyswarm2Backend::new(t, ["a", "b"].map(DroneId::from), Cs2Options::default());
        assert!(b.connect(&DroneId::from("a"), M(0.0)).is_ok());
        assert!(matches!(
            b.connect(&DroneId::from("b"), M(0.0)),
            Err(BackendError::LinkLost { .. })
        ));
        assert!(matches!(
            b.send(&DroneId::from("b"), &takeoff(0.5, 2.0), M(0.0)),
            Err(BackendError::NotConnected { .. })
        ));
    }

    #[test]
    fn status_battery_reaches_telemetry_and_implausible_readings_are_ignored() {
        let mut b = backend(FakeTransport::default());
        let (a, bb) = (DroneId::from("a"), DroneId::from("b"));
        let battery = |b: &mut Crazyswarm2Backend<FakeTransport>, id: &DroneId, now: f64| {
            b.poll_telemetry(id, M(now)).ok().and_then(|t| t.battery_v)
        };
        assert_eq!(battery(&mut b, &a, 0.0), None, "no status yet: unknown");
        b.transport_mut().status.push((a.clone(), status(3.9)));
        b.transport_mut().status.push((a.clone(), status(3.7)));
        let v = battery(&mut b, &a, 0.1).unwrap_or_default();
        assert!((v - 3.7).abs() < 1e-6, "latest reading wins: {v}");
        assert_eq!(battery(&mut b, &bb, 0.1), None, "other drone unaffected");
        // Another message type's bytes on /<id>/status decode to nonsense voltages.
        for junk in [4.5e-39, 0.0, 11.08, f32::NAN, f32::INFINITY] {
            b.transport_mut().status.push((a.clone(), status(junk)));
        }
        let v = battery(&mut b, &a, 0.2).unwrap_or_default();
        assert!(
            (v - 3.7).abs() < 1e-6,
            "implausible readings keep the last good one: {v}"
        );
    }

    /// The code path of the ROS backend end to end: `/<id>/status` → backend telemetry →
    /// bridge low-battery rule → notify-stop, land, drop-out; the other drone flies on.
    #[test]
    fn low_battery_on_status_lands_that_drone_and_the_other_keeps_flying() {
        use crate::command::UnicycleCommand;
        use crate::config::{BridgeConfig, DroneConfig};
        use crate::sequencer::FlightPhase;
        use crate::supervisor::Bridge;
        use fleet::Pose;
        let (a, bb) = (DroneId::from("a"), DroneId::from("b"));
        let mut cfg = BridgeConfig::with_drones(
            [&a, &bb]
                .map(|id| DroneConfig {
                    id: id.clone(),
                    flight_height_m: 0.5,
                    battery_critical_v: None,
                    needs_arming: false,
                    lab_controller: None,
                })
                .to_vec(),
        );
        cfg.setpoint = fleet::SetpointKind::VelocityWorld;
        let t = Crazyswarm2Backend::new(
            FakeTransport::default(),
            [a.clone(), bb.clone()],
            Cs2Options::default(),
        );
        let mut bridge = Bridge::new(cfg, t).expect("valid config");
        assert!(bridge.connect_all(M(0.0)).iter().all(|(_, r)| r.is_ok()));
        bridge.start(M(0.0));
        let cmd = UnicycleCommand {
            v_mps: 0.3,
            omega_radps: 0.0,
        };
        let pose = |y: f64| Pose {
            x: 0.0,
            y,
            z: 0.5,
            yaw: 0.0,
        };
        let poses = [(a.clone(), pose(0.0)), (bb.clone(), pose(0.5))];
        let (low_from, end) = (5.0, 10.0);
        let mut vel_at: Vec<(f64, DroneId)> = Vec::new();
        let mut k = 0_u32;
        loop {
            let now = M(f64::from(k) * 0.01);
            if now.secs() > end {
                break;
            }
            k += 1;
            // crazyswarm2 status at 2 Hz: b's battery reads critical from `low_from` on.
            if k.is_multiple_of(50) {
                let vb = if now.secs() >= low_from { 3.0 } else { 3.9 };
                let tr = bridge.backend_mut().transport_mut();
                tr.status.push((a.clone(), status(3.9)));
                tr.status.push((bb.clone(), status(vb)));
            }
            let cmds = [(a.clone(), cmd, now), (bb.clone(), cmd, now)];
            let before = bridge.backend().transport().vel.len();
            bridge.tick(now, &cmds, &poses);
            let tr = bridge.backend_mut().transport_mut();
            vel_at.extend(
                tr.vel[before..]
                    .iter()
                    .map(|(id, _)| (now.secs(), id.clone())),
            );
            tr.answer_all(&DroneId::from("none"));
        }
        let sent_b = bridge.backend().transport().sent_for(&bb);
        let services: Vec<&str> = sent_b.iter().map(|r| r.endpoint()).collect();
        assert_eq!(
            services,
            vec!["takeoff", "notify_setpoints_stop", "land"],
            "b: notify-stop before land, nothing else"
        );
        assert_eq!(
            bridge.backend().transport().sent_for(&a).len(),
            1,
            "a: only its take-off"
        );
        assert!(matches!(
            bridge.phase(&bb),
            Some(FlightPhase::Landing { .. } | FlightPhase::Landed)
        ));
        assert!(matches!(
            bridge.phase(&a),
            Some(FlightPhase::Formation { .. })
        ));
        let last_b = vel_at
            .iter()
            .filter(|(_, id)| *id == bb)
            .map(|(t, _)| *t)
            .fold(f64::NAN, f64::max);
        assert!(
            (low_from..low_from + 1.6).contains(&last_b),
            "b streamed until the debounced low battery, then stopped: {last_b}"
        );
        let a_after = vel_at
            .iter()
            .filter(|(t, id)| *id == a && *t > last_b + 0.5)
            .count();
        assert!(
            a_after > 300,
            "a keeps getting formation setpoints: {a_after}"
        );
    }
}
