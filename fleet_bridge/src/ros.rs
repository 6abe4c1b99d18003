//! The only module of `fleet_bridge` that touches `ros_io`: topics, services and the
//! fixed-rate loop of the `fleet_bridge` node. Everything decided here is decided by
//! [`crate::node`], [`crate::main_loop`] and [`crate::backend::crazyswarm2`]; this module moves
//! messages and sleeps.

use crate::backend::crazyswarm2::{Crazyswarm2Backend, Cs2Options, Cs2Transport, Ticket};
use crate::backend::FleetBackend;
use crate::config::{bridge_config_from_fleet, BridgeConfig};
use crate::main_loop::{discover, run_loop, DiscoveryPolicy, Inputs, LoopIo};
use crate::messages::{self, StdEmpty};
use crate::node::{BridgeNode, Exit, RunOptions};
use crate::safety::DroneHealth;
use crate::supervisor::Bridge;
use anyhow::Context as _;
use crazyswarm2::wire;
use crazyswarm2::{DroneId, DroneOp};
use fleet::fleet_file::BackendKind;
use fleet::{FleetFile, FrameMotion, PoseSource, SetpointKind, MODEL_FRAME_TOPIC};
use msg::anseroids_msgs::msg::{DroneHealth as DroneHealthMsg, ModelFrame};
use msg::crazyflie_interfaces::msg::{FullState, Hover, Status, VelocityWorld};
use msg::crazyflie_interfaces::srv::{Arm, Land, NotifySetpointsStop, Takeoff};
use msg::geometry_msgs::msg::{PoseStamped, Twist};
use msg::motion_capture_tracking_interfaces::msg::NamedPoseArray;
use msg::rcl_interfaces::msg::ParameterType;
use msg::rcl_interfaces::srv::{GetParameters, GetParametersRequest};
use msg::std_srvs::srv::{Empty, EmptyResponse};
use msg::tf2_msgs::msg::TFMessage;
use node_kit::startup::StartupWatchdog;
use node_kit::stop::signal_count;
use node_kit::{Clock, MonoTime, SystemClock};
use ros_io::{
    build_node, convert, qos, Publisher, RequestId, RosError, RosNode, ServiceClient,
    ServiceServer, ServiceStyle, StallGuard, Subscription, EXIT_STARTUP_STALLED,
};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Installs the process's SIGINT/SIGTERM handler (shared with every node of the process); the
/// loop counts signals with [`signal_count`] (first: land, second: give up at once).
fn install_signal_handler() {
    if let Err(e) = node_kit::stop_flag() {
        tracing::warn!("{e}");
    }
}

fn drone_ids(f: &FleetFile) -> Vec<DroneId> {
    f.drones()
        .into_iter()
        .map(|r| DroneId::new(r.name.clone()))
        .collect()
}

/// ROS side of the crazyswarm2 protocol for one drone.
struct Cs2Io {
    vel: Publisher<VelocityWorld>,
    hover: Publisher<Hover>,
    full: Publisher<FullState>,
    arm: ServiceClient<Arm>,
    takeoff: ServiceClient<Takeoff>,
    land: ServiceClient<Land>,
    notify: ServiceClient<NotifySetpointsStop>,
    emergency: ServiceClient<Empty>,
    /// crazyswarm2's `/<id>/status` (battery), best effort: it is telemetry.
    status: Subscription<Status>,
    pending: Vec<(RequestId, Ticket)>,
    ready: bool,
}

/// The crazyswarm2 endpoints of every drone, shared by the backend's transport and
/// [`BridgeIo`], which swaps them for new ones when it restarts the participant.
type Cs2Endpoints = Arc<Mutex<BTreeMap<DroneId, Cs2Io>>>;

fn lock(e: &Cs2Endpoints) -> std::sync::MutexGuard<'_, BTreeMap<DroneId, Cs2Io>> {
    // one thread uses it; a panic elsewhere cannot leave the map half-written
    e.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// [`Cs2Transport`] over `ros_io`.
struct RosCs2Transport {
    drones: Cs2Endpoints,
    next_ticket: u64,
    /// Stamps the setpoints.
    clock: SystemClock,
}

impl RosCs2Transport {
    fn new(drones: Cs2Endpoints, clock: SystemClock) -> Self {
        Self {
            drones,
            next_ticket: 0,
            clock,
        }
    }
}

/// Every drone's crazyswarm2 endpoints on `node`, none ready yet.
fn cs2_endpoints(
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
    fn discover(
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
            &self.clock,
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
struct Cs2Needs {
    setpoint: SetpointKind,
    /// Drones armed before take-off: their `/<id>/arm` must be there too.
    arming: std::collections::BTreeSet<DroneId>,
}

/// Why a drone whose setpoint topic nobody subscribes to stays on the ground, and the fix.
fn missing_setpoint_reader(topic: &str, kind: SetpointKind) -> String {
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

/// Settings of the bridge node that are not in the fleet file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BridgeRosOptions {
    /// crazyswarm2 backend options.
    pub cs2: Cs2Options,
    /// Bound on waiting for the crazyswarm2 services at startup, s.
    pub wait_services_s: f64,
    /// Run control.
    pub run: RunOptions,
}

/// The bridge's own topics and service (those of the drones are in [`Cs2Io`]).
struct BridgeTopics {
    /// `/<id>/pose` per drone (`fleet.pose_source: per_drone`; empty with `mocap`).
    poses: Vec<Subscription<PoseStamped>>,
    /// `/poses` (`fleet.pose_source: mocap`).
    mocap: Option<Subscription<NamedPoseArray>>,
    /// `/tf` (`fleet.pose_source: tf`).
    tf: Option<Subscription<TFMessage>>,
    cmds: Vec<Subscription<Twist>>,
    health: Vec<Publisher<DroneHealthMsg>>,
    frame: Publisher<ModelFrame>,
    estop_srv: ServiceServer<Empty>,
    estop_topic: Subscription<StdEmpty>,
}

/// Every endpoint of the bridge on `node`: its own topics, and the drones' crazyswarm2 ones
/// when `cs2`, services in `style`. Run by [`RosNode::build`] (it may run more than once).
fn endpoints(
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
const MAX_TRANSPORT_RESTARTS: u32 = 5;

struct BridgeIo {
    ids: Vec<DroneId>,
    style: ServiceStyle,
    source: PoseSource,
    topics: BridgeTopics,
    /// Shared with the crazyswarm2 backend's transport (`None`: direct radio).
    cs2: Option<Cs2Endpoints>,
    restarts: u32,
    /// The node's one clock: the loop runs on it, and it stamps what is published.
    clock: SystemClock,
    /// Last, so the endpoints above are dropped before it: an endpoint dropped after its
    /// participant logs a RustDDS ERROR as it is removed (a clean stop looked like a failure).
    node: RosNode,
}

impl BridgeIo {
    /// A fresh participant and every endpoint, swapped in for the dead ones; the drones that
    /// were ready stay ready (their servers did not change). The dead participant and its
    /// endpoints are leaked, not dropped: their threads are gone, and dropping them makes
    /// RustDDS log an error per endpoint.
    fn restart(&mut self) -> Result<(), String> {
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

/// Run the bridge node on `fleet` until it ends; returns how.
pub(crate) fn run_bridge(fleet: &FleetFile, opts: BridgeRosOptions) -> anyhow::Result<Exit> {
    install_signal_handler();
    let watchdog = StartupWatchdog::start(EXIT_STARTUP_STALLED);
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
    let style = ServiceStyle::from(fleet.fleet.service_mapping);
    if cs2 {
        tracing::info!(?style, "crazyswarm2 services in this request/reply mapping");
    }
    if backend == BackendKind::Crazyswarm2 {
        // not refused: a lab may run its server from another file; said before take-off
        for gap in &fleet.registry.crazyswarm2_gaps {
            tracing::warn!(file = %fleet.path.display(), "crazyswarm2 would need: {gap}");
        }
    }
    let source = fleet.fleet.pose_source;
    let (node, (topics, eps)) = build_node("/", "fleet_bridge", move |node| {
        endpoints(node, &setup_ids, cs2, style, source, &|| wd.progress())
    })
    .context("starting the ROS node")?;
    let shared = eps.map(|e| Arc::new(Mutex::new(e)));
    let mut io = BridgeIo {
        node,
        ids: ids.clone(),
        style,
        source,
        topics,
        cs2: shared.clone(),
        restarts: 0,
        clock: SystemClock::new(),
    };
    let rate = fleet.fleet.rate_hz;
    match (backend, shared) {
        (BackendKind::Mock | BackendKind::Crazyswarm2, Some(shared)) => {
            let mut transport = RosCs2Transport::new(shared, io.clock);
            let policy = DiscoveryPolicy {
                deadline_s: opts.wait_services_s,
                ..DiscoveryPolicy::default()
            };
            let need = Cs2Needs {
                setpoint: cfg.setpoint,
                arming: cfg
                    .drones
                    .iter()
                    .filter(|d| d.needs_arming)
                    .map(|d| d.id.clone())
                    .collect(),
            };
            let found = transport.discover(&io.node, &policy, &need, &|| watchdog.progress());
            watchdog.finish();
            if found == 0 {
                // Nothing at all: the all-or-nothing start of the Python server, or no server.
                anyhow::bail!(
                    "no drone's crazyswarm2 services appeared within {} s (each drone is \
                     reported above). crazyswarm2's Python server (crazyflie_server_py) creates \
                     them only after every drone in its crazyflies.yaml connected and closes \
                     every link if one fails: find the first failed URI in its log, fix or \
                     disable that robot (`enabled: false`) and restart it; the cpp server \
                     serves each drone as it connects",
                    opts.wait_services_s
                );
            }
            if found < ids.len() {
                tracing::warn!(
                    found,
                    drones = ids.len(),
                    "flying the drones whose crazyswarm2 services were found; the others stay \
                     on the ground"
                );
            }
            // the simple mock has no server parameters: it tracks every setpoint type
            let controllers =
                match backend == BackendKind::Crazyswarm2 || fleet.mock.firmware.is_some() {
                    true => read_controllers(&mut io.node, &ids, opts.cs2.service_timeout_s),
                    false => BTreeMap::new(),
                };
            let mut backend = Crazyswarm2Backend::new(transport, ids.iter().cloned(), opts.cs2);
            backend.set_controllers(controllers);
            let bridge = Bridge::new(cfg, backend).context("bridge configuration")?;
            let node =
                BridgeNode::new(bridge, opts.run).with_pose_source(fleet.fleet.pose_settings());
            run_node_loop(&mut io, node, rate)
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

/// crazyswarm2's server node: its parameters `<name>.params.<group>.<param>` mirror each
/// drone's firmware parameters (both servers; declared with a value when the lab file sets
/// the parameter or `firmware_params.query_all_values_on_connect` is on).
const SERVER_GET_PARAMETERS: &str = "/crazyflie_server/get_parameters";

/// Every drone's `stabilizer.controller` as the crazyswarm2 server's parameters tell it; a
/// drone left out when the service is absent, too slow, or the value not set (the pre-flight
/// check then falls back on the lab file).
fn read_controllers(
    node: &mut RosNode,
    ids: &[DroneId],
    timeout_s: f64,
) -> BTreeMap<DroneId, fleet::FirmwareController> {
    let mut out = BTreeMap::new();
    let limit = Duration::from_secs_f64(timeout_s.max(0.05));
    let client = match node.client::<GetParameters>(SERVER_GET_PARAMETERS) {
        Ok(c) => c,
        Err(e) => {
            tracing::warn!("{SERVER_GET_PARAMETERS}: {e}; controllers from the lab file only");
            return out;
        }
    };
    if node.wait_for_service(&client, limit).is_err() {
        tracing::info!(
            "{SERVER_GET_PARAMETERS} not found within {limit:?}: controllers from the lab file only"
        );
        return out;
    }
    let names: Vec<String> = ids
        .iter()
        .map(|id| format!("{id}.params.stabilizer.controller"))
        .collect();
    let request = GetParametersRequest {
        names: names.clone(),
    };
    let sent = match client.send(request) {
        Ok(r) => r,
        Err(e) => {
            tracing::warn!("{SERVER_GET_PARAMETERS}: {e}");
            return out;
        }
    };
    let start = std::time::Instant::now();
    while start.elapsed() < limit {
        match client.try_response() {
            Ok(Some((rid, resp))) if rid == sent => {
                for (id, v) in ids.iter().zip(&resp.values) {
                    let value = match v.r#type {
                        ParameterType::PARAMETER_INTEGER => v.integer_value as f64,
                        ParameterType::PARAMETER_DOUBLE => v.double_value,
                        _ => continue,
                    };
                    match fleet::FirmwareController::from_param(value) {
                        Ok(c) => {
                            tracing::info!(drone = %id, "stabilizer.controller {c} (crazyswarm2 parameter)");
                            out.insert(id.clone(), c);
                        }
                        Err(e) => tracing::warn!(drone = %id, "{e}"),
                    }
                }
                return out;
            }
            Ok(_) => std::thread::sleep(Duration::from_millis(5)),
            Err(e) => {
                tracing::warn!("{SERVER_GET_PARAMETERS}: {e}");
                return out;
            }
        }
    }
    tracing::warn!("{SERVER_GET_PARAMETERS}: no answer within {limit:?}");
    out
}

/// How long discovery runs before the domain check (every participant's writers known).
const DOMAIN_SETTLE: Duration = Duration::from_millis(1500);

/// Take-off is refused while another participant on the domain commands or impersonates
/// these drones ([`crate::domain_check`]). Call after [`DOMAIN_SETTLE`] of discovery.
fn refuse_a_crowded_domain(node: &RosNode, ids: &[DroneId]) -> anyhow::Result<()> {
    let writers = node.discovered_writers();
    let found = crate::domain_check::conflicts(
        ids,
        writers
            .iter()
            .map(|w| (w.topic_name.as_str(), w.participant.as_str())),
    );
    for c in &found {
        tracing::error!("{c}");
    }
    match found.first() {
        None => Ok(()),
        Some(first) => anyhow::bail!(
            "refusing to take off: {} conflict(s) on ROS domain {}, first: {first}",
            found.len(),
            node.domain_id()
        ),
    }
}

#[cfg(feature = "crazyflie")]
fn run_crazyflie(
    fleet: &FleetFile,
    cfg: BridgeConfig,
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
    let node = BridgeNode::new(bridge, opts.run).with_pose_source(fleet.fleet.pose_settings());
    run_node_loop(io, node, rate)
}

#[cfg(not(feature = "crazyflie"))]
fn run_crazyflie(
    _fleet: &FleetFile,
    _cfg: BridgeConfig,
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
    fn receive_poses(&mut self) -> Vec<(DroneId, PoseStamped, Option<String>)> {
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

/// Before take-off: listens to the poses for [`DOMAIN_SETTLE`] (discovery settles meanwhile),
/// then refuses a crowded domain ([`refuse_a_crowded_domain`]) and a pose rate below
/// `fleet.pose_rate_min_hz` ([`BridgeNode::check_pose_rates`]); warns about a rate below
/// `fleet.pose_rate_warn_hz`. An emergency stop or a signal meanwhile is kept for the loop.
fn preflight<B: FleetBackend>(
    io: &mut BridgeIo,
    logic: &mut BridgeNode<B>,
    clock: &impl Clock,
) -> anyhow::Result<()> {
    let end = clock.mono().after(DOMAIN_SETTLE);
    logic.listen_for_poses(clock.mono());
    while clock.mono() < end && signal_count() == 0 {
        let now = clock.mono();
        for (id, m, from) in io.receive_poses() {
            logic.on_pose(&id, &m, from.as_deref(), now);
        }
        clock.sleep_until(now + 0.01);
    }
    refuse_a_crowded_domain(&io.node, &io.ids)?;
    if signal_count() > 0 {
        return Ok(()); // the loop exits before take-off
    }
    match logic.check_pose_rates(clock.mono()) {
        Ok(warnings) => {
            for w in warnings {
                tracing::warn!("{w}");
            }
            let rates: Vec<String> = io
                .ids
                .iter()
                .map(|id| {
                    let r = logic.pose_rate_hz(id, clock.mono()).unwrap_or(f64::NAN);
                    format!("{id} {r:.0} Hz")
                })
                .collect();
            tracing::info!(
                source = io.source.as_str(),
                "pose rates before take-off: {}",
                rates.join(", ")
            );
            Ok(())
        }
        Err(e) => anyhow::bail!("refusing to take off: {e}"),
    }
}

fn run_node_loop<B: FleetBackend>(
    io: &mut BridgeIo,
    mut logic: BridgeNode<B>,
    rate_hz: f64,
) -> anyhow::Result<Exit> {
    let clock = io.clock;
    preflight(io, &mut logic, &clock)?;
    let (exit, _stats) = run_loop(io, &mut logic, rate_hz, &clock);
    // RustDDS sends from its own thread: give the final health (every drone's last state) time
    // to leave before the process exits
    std::thread::sleep(Duration::from_millis(200));
    Ok(exit)
}
