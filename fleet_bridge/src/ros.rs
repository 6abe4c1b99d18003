//! The only module of `fleet_bridge` that touches `ros_io`: topics, services and the
//! fixed-rate loops of the `fleet_bridge` and `mock_fleet` nodes. Everything decided here is
//! decided by [`crate::bridge_node`], [`crate::mock_node`] and [`crate::cs2`]; this module moves
//! messages and sleeps.

use crate::backend::FleetBackend;
use crate::bridge::Bridge;
use crate::bridge_loop::{discover, run_loop, DiscoveryPolicy, Inputs, LoopIo, WallClock};
use crate::bridge_node::{bridge_config_from_fleet, BridgeNode, Exit, RunOptions};
use crate::command::DroneId;
use crate::convert::{self, StdEmpty};
use crate::cs2::{Crazyswarm2Backend, Cs2Options, Cs2Request, Cs2Transport, Ticket};
use crate::mock_node::{MockFleetNode, MockNodeConfig};
use crate::safety::DroneHealth;
use anyhow::Context as _;
use fleet::fleet_file::BackendKind;
use fleet::FleetFile;
use msg::anseroids_msgs::msg::DroneHealth as DroneHealthMsg;
use msg::crazyflie_interfaces::msg::{Hover, Status, VelocityWorld};
use msg::crazyflie_interfaces::srv::{Land, NotifySetpointsStop, Takeoff};
use msg::geometry_msgs::msg::{PoseStamped, Twist};
use msg::std_srvs::srv::{Empty, EmptyResponse};
use ros_io::{
    build_node, qos, Publisher, RequestId, RosError, RosNode, ServiceClient, ServiceServer,
    Subscription,
};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Signals (SIGINT/SIGTERM) received by this process.
static SIGNALS: AtomicUsize = AtomicUsize::new(0);
static HANDLER: std::sync::Once = std::sync::Once::new();

fn install_signal_handler() {
    HANDLER.call_once(|| {
        if let Err(e) = ctrlc::set_handler(|| {
            SIGNALS.fetch_add(1, Ordering::SeqCst);
        }) {
            tracing::warn!("cannot install the SIGINT/SIGTERM handler: {e}");
        }
    });
}

/// Fixed-rate sleeper: sleeps until the next multiple of the period, never busy-spins, and
/// re-bases after an overrun instead of bursting to catch up.
struct Rate {
    period: Duration,
    next: Instant,
}

impl Rate {
    fn new(hz: f64) -> Self {
        let period = Duration::from_secs_f64(1.0 / hz.clamp(0.1, 1000.0));
        Self {
            period,
            next: Instant::now() + period,
        }
    }
    fn sleep(&mut self) {
        let now = Instant::now();
        if self.next > now {
            std::thread::sleep(self.next - now);
            self.next += self.period;
        } else {
            self.next = now + self.period;
        }
    }
}

fn drone_ids(f: &FleetFile) -> Vec<DroneId> {
    f.drones()
        .into_iter()
        .map(|r| DroneId::new(r.name.clone()))
        .collect()
}

// ------------------------------------------------------------------------------------------
// fleet_bridge

/// ROS side of the crazyswarm2 protocol for one drone.
struct Cs2Io {
    vel: Publisher<VelocityWorld>,
    hover: Publisher<Hover>,
    takeoff: ServiceClient<Takeoff>,
    land: ServiceClient<Land>,
    notify: ServiceClient<NotifySetpointsStop>,
    emergency: ServiceClient<Empty>,
    /// crazyswarm2's `/<id>/status` (battery), best effort: it is telemetry.
    status: Subscription<Status>,
    pending: Vec<(RequestId, Ticket)>,
    ready: bool,
}

/// [`Cs2Transport`] over `ros_io`.
pub struct RosCs2Transport {
    drones: BTreeMap<DroneId, Cs2Io>,
    next_ticket: u64,
}

impl RosCs2Transport {
    fn new(node: &mut RosNode, ids: &[DroneId], progress: &dyn Fn()) -> Result<Self, RosError> {
        let q = qos::reliable(10);
        let mut drones = BTreeMap::new();
        for id in ids {
            let io = Cs2Io {
                vel: node.publisher(&format!("/{id}/cmd_velocity_world"), &q)?,
                hover: node.publisher(&format!("/{id}/cmd_hover"), &q)?,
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
        Ok(Self {
            drones,
            next_ticket: 0,
        })
    }

    /// Find every drone's four services ([`discover`]: round-robin, backoff, a report per
    /// missing drone); a drone not found by the deadline stays not ready, so it never connects
    /// and is never commanded. Returns how many were found.
    fn discover(&mut self, node: &RosNode, policy: &DiscoveryPolicy, progress: &dyn Fn()) -> usize {
        let ids: Vec<DroneId> = self.drones.keys().cloned().collect();
        // A found service stays found; only the missing ones are waited on, briefly.
        let slice = Duration::from_millis(20);
        let drones = &self.drones;
        let found = discover(
            &ids,
            policy,
            &mut WallClock::new(),
            |id| {
                progress();
                let io = drones.get(id).ok_or_else(|| "unknown drone".to_owned())?;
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
                )
            },
            || SIGNALS.load(Ordering::SeqCst) > 0,
        );
        for id in found.found.keys() {
            if let Some(io) = self.drones.get_mut(id) {
                io.ready = true;
            }
        }
        found.found.len()
    }
}

fn collect<S: msg::RosService>(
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
        self.drones.contains_key(id)
    }
    fn is_ready(&self, id: &DroneId) -> bool {
        self.drones.get(id).is_some_and(|d| d.ready)
    }
    fn publish_velocity_world(
        &mut self,
        id: &DroneId,
        mut msg: VelocityWorld,
    ) -> Result<(), String> {
        let io = self.drones.get(id).ok_or("unknown drone")?;
        msg.header.stamp = convert::wall_stamp();
        io.vel.publish(msg).map_err(|e| e.to_string())
    }
    fn publish_hover(&mut self, id: &DroneId, mut msg: Hover) -> Result<(), String> {
        let io = self.drones.get(id).ok_or("unknown drone")?;
        msg.header.stamp = convert::wall_stamp();
        io.hover.publish(msg).map_err(|e| e.to_string())
    }
    fn send_request(&mut self, id: &DroneId, req: &Cs2Request) -> Result<Ticket, String> {
        let io = self.drones.get_mut(id).ok_or("unknown drone")?;
        let rid = match *req {
            Cs2Request::Takeoff {
                height_m,
                duration_s,
            } => io
                .takeoff
                .send(convert::takeoff_request(height_m, duration_s)),
            Cs2Request::Land {
                height_m,
                duration_s,
            } => io.land.send(convert::land_request(height_m, duration_s)),
            Cs2Request::NotifySetpointsStop { remain_valid_ms } => {
                io.notify.send(convert::notify_request(remain_valid_ms))
            }
            Cs2Request::Emergency => io.emergency.send(Default::default()),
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
        for (id, io) in self.drones.iter_mut() {
            collect(&io.takeoff, &mut io.pending, id, &mut out);
            collect(&io.land, &mut io.pending, id, &mut out);
            collect(&io.notify, &mut io.pending, id, &mut out);
            collect(&io.emergency, &mut io.pending, id, &mut out);
        }
        out
    }
    fn poll_status(&mut self) -> Vec<(DroneId, Status)> {
        let mut out = Vec::new();
        for (id, io) in &self.drones {
            match io.status.try_recv_all() {
                Ok(v) => out.extend(v.into_iter().map(|r| (id.clone(), r.message))),
                Err(e) => tracing::debug!(drone = %id, "/{id}/status read: {e}"),
            }
        }
        out
    }
}

/// Settings of the bridge node that are not in the fleet file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BridgeRosOptions {
    /// crazyswarm2 backend options.
    pub cs2: Cs2Options,
    /// Bound on waiting for the crazyswarm2 services at startup, s.
    pub wait_services_s: f64,
    /// Run control.
    pub run: RunOptions,
}

struct BridgeIo {
    ids: Vec<DroneId>,
    poses: Vec<Subscription<PoseStamped>>,
    cmds: Vec<Subscription<Twist>>,
    health: Vec<Publisher<DroneHealthMsg>>,
    estop_srv: ServiceServer<Empty>,
    estop_topic: Subscription<StdEmpty>,
}

pub use ros_io::EXIT_STARTUP_STALLED;

/// Ends the process if start-up (creating the DDS endpoints, then finding the services) makes
/// no progress for [`StartupWatchdog::STALL_S`]: RustDDS has been seen to block for good while
/// creating endpoints during a discovery burst, with no CPU used and signals ignored. Nothing
/// has been commanded (or served) yet at that point, so exiting (code [`EXIT_STARTUP_STALLED`])
/// is safe and lets the launcher start a fresh process. [`RosNode::build`] already starts the
/// endpoints over on a fresh participant when that happens (the RustDDS discovery deadlock it
/// documents), so this is the second guard.
#[derive(Clone)]
struct StartupWatchdog {
    t0: Instant,
    last_ms: Arc<AtomicU64>,
    done: Arc<AtomicBool>,
}

impl StartupWatchdog {
    const STALL_S: f64 = 15.0;

    fn start() -> Self {
        let t0 = Instant::now();
        let last_ms = Arc::new(AtomicU64::new(0));
        let done = Arc::new(AtomicBool::new(false));
        let (l, d) = (Arc::clone(&last_ms), Arc::clone(&done));
        std::thread::spawn(move || {
            while !d.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(250));
                let idle = t0.elapsed().as_secs_f64() - l.load(Ordering::SeqCst) as f64 / 1e3;
                if !d.load(Ordering::SeqCst) && idle > Self::STALL_S {
                    tracing::error!(
                        idle_s = idle,
                        "start-up made no progress for {:.0} s (the middleware is stuck creating \
                         endpoints); exiting with code {EXIT_STARTUP_STALLED} before anything \
                         was commanded",
                        Self::STALL_S
                    );
                    std::process::exit(EXIT_STARTUP_STALLED);
                }
            }
        });
        Self { t0, last_ms, done }
    }

    fn progress(&self) {
        let ms = self.t0.elapsed().as_millis().min(u128::from(u64::MAX)) as u64;
        self.last_ms.store(ms, Ordering::SeqCst);
    }

    fn finish(&self) {
        self.done.store(true, Ordering::SeqCst);
    }
}

/// Run the bridge node on `fleet` until it ends; returns how.
pub fn run_bridge(fleet: &FleetFile, opts: BridgeRosOptions) -> anyhow::Result<Exit> {
    install_signal_handler();
    let watchdog = StartupWatchdog::start();
    // Fault injection for the launcher's restart test: the first start (the one that creates
    // the flag file) hangs like the middleware stall the watchdog exists for.
    if let Some(flag) = std::env::var_os("ANSEROIDS_FAULT_STALL_STARTUP_ONCE") {
        let first = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&flag)
            .is_ok();
        if first {
            tracing::warn!("fault injection: start-up stalls (ANSEROIDS_FAULT_STALL_STARTUP_ONCE)");
            loop {
                std::thread::sleep(Duration::from_secs(60));
            }
        }
    }
    let cfg = bridge_config_from_fleet(fleet).context("bridge configuration")?;
    let ids = drone_ids(fleet);
    let backend = fleet.fleet.backend;
    let cs2 = matches!(backend, BackendKind::Mock | BackendKind::Crazyswarm2);
    let (setup_ids, wd) = (ids.clone(), watchdog.clone());
    let (node, (mut io, transport)) = build_node("/", "fleet_bridge", move |node| {
        let (q, sensor) = (qos::reliable(10), qos::sensor_data(10));
        let mut io = BridgeIo {
            ids: setup_ids.clone(),
            poses: Vec::new(),
            cmds: Vec::new(),
            health: Vec::new(),
            estop_srv: node.server::<Empty>("/emergency_stop")?,
            estop_topic: node.subscription::<StdEmpty>("/emergency_stop", &q)?,
        };
        for id in &setup_ids {
            io.poses
                .push(node.subscription(&format!("/{id}/pose"), &sensor)?);
            io.cmds
                .push(node.subscription(&format!("/{id}/cmd_vel"), &q)?);
            io.health
                .push(node.publisher(&format!("/{id}/health"), &q)?);
            wd.progress();
        }
        let transport = match cs2 {
            true => Some(RosCs2Transport::new(node, &setup_ids, &|| wd.progress())?),
            false => None,
        };
        Ok((io, transport))
    })
    .context("starting the ROS node")?;
    let rate = fleet.fleet.rate_hz;
    match (backend, transport) {
        (BackendKind::Mock | BackendKind::Crazyswarm2, Some(mut transport)) => {
            let policy = DiscoveryPolicy {
                deadline_s: opts.wait_services_s,
                ..DiscoveryPolicy::default()
            };
            let found = transport.discover(&node, &policy, &|| watchdog.progress());
            watchdog.finish();
            if found < ids.len() {
                tracing::warn!(
                    found,
                    drones = ids.len(),
                    "flying the drones whose crazyswarm2 services were found; the others stay \
                     on the ground"
                );
            }
            let backend = Crazyswarm2Backend::new(transport, ids.iter().cloned(), opts.cs2);
            let bridge = Bridge::new(cfg, backend).context("bridge configuration")?;
            bridge_loop(&mut io, BridgeNode::new(bridge, opts.run), rate)
        }
        (BackendKind::Crazyflie, _) => {
            watchdog.finish();
            run_crazyflie(fleet, cfg, &mut io, opts, rate)
        }
        (BackendKind::Mock | BackendKind::Crazyswarm2, None) => {
            anyhow::bail!("the crazyswarm2 transport was not created")
        }
    }
}

#[cfg(feature = "crazyflie")]
fn run_crazyflie(
    fleet: &FleetFile,
    cfg: crate::bridge::BridgeConfig,
    io: &mut BridgeIo,
    opts: BridgeRosOptions,
    rate: f64,
) -> anyhow::Result<Exit> {
    use crate::backend::crazyflie::{CrazyflieBackend, CrazyflieOptions};
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("tokio runtime for crazyflie-lib")?;
    let drones = fleet
        .drones()
        .into_iter()
        .map(|r| (DroneId::new(r.name.clone()), r.uri.as_str().to_owned()));
    let backend = CrazyflieBackend::new(rt.handle().clone(), drones, CrazyflieOptions::default());
    let bridge = Bridge::new(cfg, backend).context("bridge configuration")?;
    bridge_loop(io, BridgeNode::new(bridge, opts.run), rate)
}

#[cfg(not(feature = "crazyflie"))]
fn run_crazyflie(
    _fleet: &FleetFile,
    _cfg: crate::bridge::BridgeConfig,
    _io: &mut BridgeIo,
    _opts: BridgeRosOptions,
    _rate: f64,
) -> anyhow::Result<Exit> {
    anyhow::bail!(
        "fleet.backend `crazyflie` needs fleet_bridge built with the cargo feature `crazyflie` \
         (cargo build -p fleet_bridge --features crazyflie); or use backend `crazyswarm2`/`mock`"
    )
}

impl LoopIo for BridgeIo {
    fn signals(&self) -> usize {
        SIGNALS.load(Ordering::SeqCst)
    }

    fn receive(&mut self) -> Inputs {
        let mut inputs = Inputs::default();
        loop {
            match self.estop_srv.try_request() {
                Ok(Some((rid, _))) => {
                    tracing::error!("/emergency_stop service called");
                    inputs.emergency_stop = true;
                    if let Err(e) = self.estop_srv.respond(rid, EmptyResponse::default()) {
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
        match self.estop_topic.try_recv_all() {
            Ok(v) if !v.is_empty() => {
                tracing::error!("/emergency_stop topic message");
                inputs.emergency_stop = true;
            }
            Ok(_) => {}
            Err(e) => tracing::warn!("/emergency_stop topic: {e}"),
        }
        for (k, id) in self.ids.iter().enumerate() {
            match self.poses[k].try_recv_all() {
                Ok(v) => inputs
                    .poses
                    .extend(v.into_iter().map(|r| (id.clone(), r.message))),
                Err(e) => tracing::debug!(drone = %id, "pose read: {e}"),
            }
            match self.cmds[k].try_recv_all() {
                Ok(v) => inputs
                    .twists
                    .extend(v.into_iter().map(|r| (id.clone(), r.message))),
                Err(e) => tracing::debug!(drone = %id, "cmd_vel read: {e}"),
            }
        }
        inputs
    }

    fn publish_health(&mut self, health: &[DroneHealth]) {
        let stamp = convert::wall_stamp();
        for h in health {
            if let Some(k) = self.ids.iter().position(|i| *i == h.id) {
                if let Err(e) = self.health[k].publish(convert::health_to_msg(h, stamp.clone())) {
                    tracing::debug!(drone = %h.id, "health publish: {e}");
                }
            }
        }
    }

    fn ready(&mut self, drones: usize, connected: usize) {
        println!("READY fleet_bridge drones={drones} connected={connected}");
    }
}

fn bridge_loop<B: FleetBackend>(
    io: &mut BridgeIo,
    mut logic: BridgeNode<B>,
    rate_hz: f64,
) -> anyhow::Result<Exit> {
    let (exit, _stats) = run_loop(io, &mut logic, rate_hz, &mut WallClock::new());
    Ok(exit)
}

// ------------------------------------------------------------------------------------------
// mock_fleet

struct MockIo {
    id: DroneId,
    pose: Publisher<PoseStamped>,
    /// crazyswarm2's `/<id>/status`; only with `mock.battery`.
    status: Option<Publisher<Status>>,
    vel: Subscription<VelocityWorld>,
    hover: Subscription<Hover>,
    takeoff: ServiceServer<Takeoff>,
    land: ServiceServer<Land>,
    notify: ServiceServer<NotifySetpointsStop>,
    emergency: ServiceServer<Empty>,
}

fn serve<S: msg::RosService>(
    srv: &ServiceServer<S>,
    id: &DroneId,
    mut handle: impl FnMut(&S::Request),
) {
    loop {
        match srv.try_request() {
            Ok(Some((rid, req))) => {
                handle(&req);
                if let Err(e) = srv.respond(rid, S::Response::default()) {
                    tracing::warn!(drone = %id, "service response: {e}");
                }
            }
            Ok(None) => return,
            Err(e) => {
                tracing::warn!(drone = %id, "service request: {e}");
                return;
            }
        }
    }
}

/// Run the mock fleet node for `duration_s` s (`None` = until SIGINT/SIGTERM).
pub fn run_mock_fleet(
    fleet: &FleetFile,
    cfg: MockNodeConfig,
    duration_s: Option<f64>,
) -> anyhow::Result<()> {
    install_signal_handler();
    // The same RustDDS endpoint-creation stall can hit the mock fleet (seen at 11 drones).
    let watchdog = StartupWatchdog::start();
    let drones: Vec<(DroneId, [f64; 3])> = fleet
        .drones()
        .into_iter()
        .map(|r| (DroneId::new(r.name.clone()), r.initial_position))
        .collect();
    let cfg_battery = cfg.battery.is_some();
    let mut logic = MockFleetNode::new(cfg, drones.iter().cloned());
    let (ids, wd) = (
        drones.iter().map(|(id, _)| id.clone()).collect::<Vec<_>>(),
        watchdog.clone(),
    );
    let (_node, io) = build_node("/", "mock_fleet", move |node| {
        let q = qos::reliable(10);
        let mut io = Vec::new();
        for id in &ids {
            io.push(MockIo {
                id: id.clone(),
                pose: node.publisher(&format!("/{id}/pose"), &q)?,
                status: match cfg_battery {
                    true => Some(node.publisher(&format!("/{id}/status"), &q)?),
                    false => None,
                },
                vel: node.subscription(&format!("/{id}/cmd_velocity_world"), &q)?,
                hover: node.subscription(&format!("/{id}/cmd_hover"), &q)?,
                takeoff: node.server(&format!("/{id}/takeoff"))?,
                land: node.server(&format!("/{id}/land"))?,
                notify: node.server(&format!("/{id}/notify_setpoints_stop"))?,
                emergency: node.server(&format!("/{id}/emergency"))?,
            });
            wd.progress();
        }
        Ok(io)
    })?;
    watchdog.finish();
    let t0 = Instant::now();
    let clock = || t0.elapsed().as_secs_f64();
    println!("READY mock_fleet drones={}", io.len());
    tracing::info!(drones = io.len(), "mock fleet serving");
    let mut rate = Rate::new(fleet.mock.pose_rate_hz);
    loop {
        let now = clock();
        if SIGNALS.load(Ordering::SeqCst) > 0 || duration_s.is_some_and(|d| now >= d) {
            tracing::info!("mock fleet stopping");
            return Ok(());
        }
        for d in &io {
            let id = &d.id;
            match d.vel.try_recv_all() {
                Ok(v) => v
                    .iter()
                    .for_each(|r| logic.on_velocity_world(id, &r.message, now)),
                Err(e) => tracing::debug!(drone = %id, "cmd_velocity_world read: {e}"),
            }
            match d.hover.try_recv_all() {
                Ok(v) => v.iter().for_each(|r| logic.on_hover(id, &r.message, now)),
                Err(e) => tracing::debug!(drone = %id, "cmd_hover read: {e}"),
            }
            serve(&d.takeoff, id, |r| {
                let ok = logic.on_takeoff(id, r, now);
                tracing::info!(drone = %id, height = r.height, accepted = ok, "takeoff");
            });
            serve(&d.notify, id, |r| {
                logic.on_notify_setpoints_stop(id, r, now);
                tracing::info!(drone = %id, "notify_setpoints_stop");
            });
            serve(&d.land, id, |r| {
                let ok = logic.on_land(id, r, now);
                tracing::info!(drone = %id, height = r.height, accepted = ok, "land");
            });
            serve(&d.emergency, id, |_| logic.on_emergency(id, now));
        }
        let statuses = logic.battery_status(now);
        if !statuses.is_empty() {
            let stamp = convert::wall_stamp();
            for b in statuses {
                let Some(p) = io
                    .iter()
                    .find(|d| d.id == b.id)
                    .and_then(|d| d.status.as_ref())
                else {
                    continue;
                };
                let msg = convert::status_msg(b.volts, b.flying, stamp.clone());
                if let Err(e) = p.publish(msg) {
                    tracing::debug!(drone = %b.id, "status publish: {e}");
                }
            }
        }
        let samples = logic.tick(now);
        if !samples.is_empty() {
            let stamp = convert::wall_stamp();
            for s in samples {
                let msg = convert::pose_to_msg(
                    &s.pose,
                    convert::stamp_minus(stamp.clone(), (now - s.measured_at).max(0.0)),
                );
                if let Some(d) = io.iter().find(|d| d.id == s.id) {
                    if let Err(e) = d.pose.publish(msg) {
                        tracing::debug!(drone = %s.id, "pose publish: {e}");
                    }
                }
            }
        }
        rate.sleep();
    }
}
