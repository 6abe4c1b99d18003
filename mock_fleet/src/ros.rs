//! The only module of `mock_fleet` that touches `ros_io`: per drone, the crazyswarm2 server's
//! topics and services, the pose and status publications, driven at the pose rate by
//! `node_kit`'s event loop. What is decided is decided by [`crate::logic`]; this module moves
//! messages.

use crate::logic::{mocap_frames, DroneFirmware, MockFleetNode, MockNodeConfig, PoseSample};
use crazyswarm2::wire;
use crazyswarm2::DroneId;
use fleet::{FleetFile, PoseSource};
use msg::crazyflie_interfaces::msg::{FullState, Hover, Status, VelocityWorld};
use msg::crazyflie_interfaces::srv::{Arm, Land, NotifySetpointsStop, Takeoff};
use msg::geometry_msgs::msg::PoseStamped;
use msg::motion_capture_tracking_interfaces::msg::{NamedPose, NamedPoseArray};
use msg::rcl_interfaces::msg::{ParameterType, ParameterValue};
use msg::rcl_interfaces::srv::{GetParameters, GetParametersResponse};
use msg::std_msgs::msg::Header;
use msg::std_srvs::srv::Empty;
use node_kit::event_loop::{self, LoopConfig, LoopEnd, NodeLoop, Woken};
use node_kit::startup::StartupWatchdog;
use node_kit::{Clock, MonoTime, NodeClock, ScaledClock, WallTime};
use ros_io::{
    build_node, convert, qos, Publisher, RosNode, ServiceServer, ServiceStyle, Subscription,
};
use std::time::Duration;

struct MockIo {
    id: DroneId,
    /// `/<id>/pose` (`fleet.pose_source: per_drone`; `None` with `mocap`).
    pose: Option<Publisher<PoseStamped>>,
    /// crazyswarm2's `/<id>/status`; only with `mock.battery`.
    status: Option<Publisher<Status>>,
    /// The server's side of this drone, once its link is up ([`MockFleetNode::is_served`]).
    served: Option<ServedIo>,
}

/// What a crazyswarm2 server creates for a drone once it is connected.
struct ServedIo {
    vel: Subscription<VelocityWorld>,
    hover: Subscription<Hover>,
    full: Subscription<FullState>,
    takeoff: ServiceServer<Takeoff>,
    land: ServiceServer<Land>,
    notify: ServiceServer<NotifySetpointsStop>,
    emergency: ServiceServer<Empty>,
    arm: ServiceServer<Arm>,
}

fn served_io(node: &mut RosNode, id: &DroneId) -> Result<ServedIo, ros_io::RosError> {
    let q = qos::reliable(10);
    Ok(ServedIo {
        vel: node.subscription(&format!("/{id}/cmd_velocity_world"), &q)?,
        hover: node.subscription(&format!("/{id}/cmd_hover"), &q)?,
        full: node.subscription(&format!("/{id}/cmd_full_state"), &q)?,
        takeoff: node.server(&format!("/{id}/takeoff"))?,
        land: node.server(&format!("/{id}/land"))?,
        notify: node.server(&format!("/{id}/notify_setpoints_stop"))?,
        emergency: node.server(&format!("/{id}/emergency"))?,
        arm: node.server(&format!("/{id}/arm"))?,
    })
}

/// crazyswarm2's parameter service, answering `<id>.params.stabilizer.controller`.
const GET_PARAMETERS: &str = "/crazyflie_server/get_parameters";

fn serve_parameters(srv: &ServiceServer<GetParameters>, logic: &MockFleetNode) {
    loop {
        match srv.try_request() {
            Ok(Some((rid, req))) => {
                let values = req
                    .names
                    .iter()
                    .map(|n| match logic.parameter(n) {
                        Some(v) => ParameterValue {
                            r#type: ParameterType::PARAMETER_INTEGER,
                            integer_value: v,
                            ..ParameterValue::default()
                        },
                        None => ParameterValue::default(),
                    })
                    .collect();
                if let Err(e) = srv.respond(rid, GetParametersResponse { values }) {
                    tracing::warn!("{GET_PARAMETERS} response: {e}");
                }
            }
            Ok(None) => return,
            Err(e) => {
                tracing::warn!("{GET_PARAMETERS} request: {e}");
                return;
            }
        }
    }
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

/// Which time the mock fleet runs on.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MockTime {
    /// Read `/clock` (another simulator's time).
    pub use_sim_time: bool,
    /// Be the simulator: run at this many sim s per real s from sim 0 and publish it on
    /// `/clock` (wins over `use_sim_time`).
    pub clock_rate: Option<f64>,
}

/// Run the mock fleet node for `duration` (`None` = until SIGINT/SIGTERM).
pub fn run_mock_fleet(
    fleet: &FleetFile,
    cfg: MockNodeConfig,
    time: MockTime,
    duration: Option<Duration>,
) -> anyhow::Result<()> {
    // Without a handler the node still runs (to --duration or SIGKILL), as before.
    let stop = node_kit::stop_flag().unwrap_or_else(|e| {
        tracing::warn!("{e}");
        std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false))
    });
    // The same RustDDS endpoint-creation stall can hit the mock fleet (seen at 11 drones).
    let watchdog = StartupWatchdog::start(ros_io::EXIT_STARTUP_STALLED);
    let drones: Vec<(DroneId, [f64; 3])> = fleet
        .drones()
        .into_iter()
        .map(|r| (DroneId::new(r.name.clone()), r.initial_position))
        .collect();
    let cfg_battery = cfg.battery.is_some();
    let firmware = cfg.firmware.is_some();
    let mut logic = MockFleetNode::new(cfg, drones.iter().cloned());
    if firmware {
        for r in fleet.drones() {
            let fw = DroneFirmware {
                controller: r
                    .controller
                    .as_ref()
                    .map_or(fleet::FirmwareController::AutoSelect, |(c, _)| *c),
                needs_arming: fleet::fleet_file::needs_arming(&r.robot_type, &fleet.lab.arm_types),
            };
            tracing::info!(drone = %r.name, controller = %fw.controller, arming = fw.needs_arming, "firmware");
            logic.set_firmware(&DroneId::new(r.name.clone()), fw);
        }
    }
    let (ids, wd) = (
        drones.iter().map(|(id, _)| id.clone()).collect::<Vec<_>>(),
        watchdog.clone(),
    );
    let style = ServiceStyle::from(fleet.fleet.service_mapping);
    let source = fleet.fleet.pose_source;
    let frame_id = fleet
        .mock
        .pose_frame_id
        .clone()
        .unwrap_or_else(|| fleet.fleet.pose_frame_id.clone());
    let publish_clock = time.clock_rate.is_some();
    let (node, (io, params, mocap, tf, clock_out)) = build_node("/", "mock_fleet", move |node| {
        node.set_service_style(style);
        let clock_out = match publish_clock {
            true => Some(ros_io::clock::ClockPublisher::new(node)?),
            false => None,
        };
        let q = qos::reliable(10);
        let mocap = match source {
            // motion_capture_tracking's `topics.poses.qos.mode: sensor`
            PoseSource::Mocap => Some(
                node.publisher::<NamedPoseArray>(fleet::MOCAP_POSES_TOPIC, &qos::sensor_data(10))?,
            ),
            PoseSource::PerDrone | PoseSource::Tf => None,
        };
        // world → <id> for every drone, as crazyswarm2's servers and simulator broadcast it
        let tf = ros_io::tf::TfBroadcaster::new(node)?;
        let mut io = Vec::new();
        for id in &ids {
            io.push(MockIo {
                id: id.clone(),
                pose: match source {
                    PoseSource::PerDrone => Some(node.publisher(&format!("/{id}/pose"), &q)?),
                    PoseSource::Mocap | PoseSource::Tf => None,
                },
                status: match cfg_battery {
                    true => Some(node.publisher(&format!("/{id}/status"), &q)?),
                    false => None,
                },
                // the simple mock serves at once, under the start-up watchdog
                served: match firmware {
                    false => Some(served_io(node, id)?),
                    true => None,
                },
            });
            wd.progress();
        }
        let params = match firmware {
            true => Some(node.server::<GetParameters>(GET_PARAMETERS)?),
            false => None,
        };
        Ok((io, params, mocap, tf, clock_out))
    })?;
    let mut node = node;
    // The simulator's own time, published on /clock; or, reading it, another simulator's.
    let clock = match time.clock_rate {
        Some(rate) => NodeClock::Scaled(ScaledClock::new(rate, WallTime(0.0))),
        None => ros_io::clock::node_clock_with_progress(&mut node, time.use_sim_time, &|| {
            watchdog.progress()
        })?,
    };
    watchdog.finish();
    tracing::info!(
        drones = io.len(),
        pose_source = source.as_str(),
        %frame_id,
        pose_rate_hz = fleet.mock.pose_rate_hz,
        latency_s = fleet.mock.latency_s,
        "mock fleet serving"
    );
    tracing::info!(time = %clock.describe(), publishes_clock = clock_out.is_some(), "mock fleet clock");
    let period = Duration::from_secs_f64(1.0 / fleet.mock.pose_rate_hz.clamp(0.1, 1000.0));
    let mut m = MockLoop {
        node,
        io,
        params,
        mocap,
        tf,
        frame_id,
        logic,
        next: clock.mono().after(period),
        clock: clock.clone(),
        period,
        clock_out,
    };
    let cfg = LoopConfig::new(
        format!("READY mock_fleet drones={}", m.io.len()),
        duration,
        false,
    );
    // No waiter: the fleet runs at its pose rate, sleeping in between.
    let end = event_loop::run(
        &mut m,
        &clock,
        |deadline| {
            std::thread::sleep(deadline.saturating_duration_since(std::time::Instant::now()));
            Ok(Vec::new())
        },
        &cfg,
        &stop,
    )?;
    if end == LoopEnd::TransportDead {
        ros_io::exit_transport_dead("mock_fleet");
    }
    tracing::info!("mock fleet stopping");
    Ok(())
}

/// The mock fleet in the event loop: a fixed-rate node (a cycle before its slot does nothing).
struct MockLoop {
    io: Vec<MockIo>,
    params: Option<ServiceServer<GetParameters>>,
    /// `/poses` (`fleet.pose_source: mocap`).
    mocap: Option<Publisher<NamedPoseArray>>,
    /// `/tf`: world → <id> for every drone (the only poses with `fleet.pose_source: tf`).
    tf: ros_io::tf::TfBroadcaster,
    /// `header.frame_id` of every pose published.
    frame_id: String,
    logic: MockFleetNode,
    clock: NodeClock,
    /// `/clock`, when this mock is the simulator whose time the others run on.
    clock_out: Option<ros_io::clock::ClockPublisher>,
    period: Duration,
    /// Start of the next cycle's slot; after an overrun it re-bases instead of bursting.
    next: MonoTime,
    /// Last, so the endpoints above are dropped before it: an endpoint dropped after its
    /// participant logs a RustDDS ERROR as it is removed (a clean stop looked like a failure).
    node: RosNode,
}

impl NodeLoop for MockLoop {
    type Error = anyhow::Error;

    fn cycle(&mut self, _woken: &Woken, _wall: WallTime) -> anyhow::Result<()> {
        let mono = self.clock.mono();
        if let Some(c) = &self.clock_out {
            if let Err(e) = c.publish(self.clock.wall()) {
                tracing::debug!("/clock: {e}");
            }
        }
        if mono < self.next {
            // between measurements: only samples whose latency just elapsed
            let due = self.logic.release(mono);
            self.publish_poses(due, mono);
            return Ok(());
        }
        let after = self.next.after(self.period);
        self.next = if after > mono {
            after
        } else {
            mono.after(self.period)
        };
        let now = mono;
        for d in self.io.iter_mut().filter(|d| d.served.is_none()) {
            if self.logic.is_served(&d.id, now) {
                d.served = Some(served_io(&mut self.node, &d.id)?);
                tracing::info!(drone = %d.id, "connected: services up");
            }
        }
        let (io, logic) = (&self.io, &mut self.logic);
        if let Some(p) = &self.params {
            serve_parameters(p, logic);
        }
        for (d, s) in io.iter().filter_map(|d| d.served.as_ref().map(|s| (d, s))) {
            let id = &d.id;
            match s.vel.try_recv_all() {
                Ok(v) => v
                    .iter()
                    .for_each(|r| logic.on_velocity_world(id, &r.message, now)),
                Err(e) => tracing::debug!(drone = %id, "cmd_velocity_world read: {e}"),
            }
            match s.hover.try_recv_all() {
                Ok(v) => v.iter().for_each(|r| logic.on_hover(id, &r.message, now)),
                Err(e) => tracing::debug!(drone = %id, "cmd_hover read: {e}"),
            }
            match s.full.try_recv_all() {
                Ok(v) => v
                    .iter()
                    .for_each(|r| logic.on_full_state(id, &r.message, now)),
                Err(e) => tracing::debug!(drone = %id, "cmd_full_state read: {e}"),
            }
            serve(&s.arm, id, |r| {
                logic.on_arm(id, r, now);
                tracing::info!(drone = %id, arm = r.arm, "arm");
            });
            serve(&s.takeoff, id, |r| {
                let ok = logic.on_takeoff(id, r, now);
                tracing::info!(drone = %id, height = r.height, accepted = ok, "takeoff");
            });
            serve(&s.notify, id, |r| {
                logic.on_notify_setpoints_stop(id, r, now);
                tracing::info!(drone = %id, "notify_setpoints_stop");
            });
            serve(&s.land, id, |r| {
                let ok = logic.on_land(id, r, now);
                tracing::info!(drone = %id, height = r.height, accepted = ok, "land");
            });
            serve(&s.emergency, id, |_| logic.on_emergency(id, now));
        }
        let statuses = logic.battery_status(now);
        if !statuses.is_empty() {
            let stamp = convert::stamp(self.clock.wall());
            for b in statuses {
                let Some(p) = io
                    .iter()
                    .find(|d| d.id == b.id)
                    .and_then(|d| d.status.as_ref())
                else {
                    continue;
                };
                let msg = wire::status_msg(b.volts, b.flying, stamp.clone());
                if let Err(e) = p.publish(msg) {
                    tracing::debug!(drone = %b.id, "status publish: {e}");
                }
            }
        }
        let samples = logic.tick(now);
        self.publish_poses(samples, now);
        Ok(())
    }

    fn next_due(&self, _now: MonoTime) -> Option<MonoTime> {
        let release = self.logic.next_release();
        Some(match release {
            Some(r) if r < self.next => r,
            _ => self.next,
        })
    }

    fn transport_alive(&self) -> bool {
        self.node.transport_alive()
    }

    fn report(&mut self, _now: WallTime) {}
}

impl MockLoop {
    /// Publishes `samples` (taken at `now` on the node clock) per the pose source, each
    /// stamped at its measurement time.
    fn publish_poses(&self, samples: Vec<PoseSample>, now: MonoTime) {
        if samples.is_empty() {
            return;
        }
        let wall = self.clock.wall();
        let stamp = convert::stamp(wall);
        let measured = |measured_at: MonoTime| wall - (now - measured_at).max(0.0);
        let stamped = |measured_at: MonoTime| convert::stamp(measured(measured_at));
        let frames: Vec<ros_io::tf::Frame> = samples
            .iter()
            .map(|s| {
                let q = convert::quaternion_msg(s.pose.yaw);
                ros_io::tf::Frame {
                    parent: self.frame_id.clone(),
                    child: s.id.to_string(),
                    stamp: measured(s.measured_at),
                    translation: [s.pose.x, s.pose.y, s.pose.z],
                    rotation: [q.x, q.y, q.z, q.w],
                }
            })
            .collect();
        if let Err(e) = self.tf.send(&frames) {
            tracing::debug!("/tf publish: {e}");
        }
        if let Some(p) = &self.mocap {
            for (measured_at, group) in mocap_frames(samples) {
                let msg = NamedPoseArray {
                    header: Header {
                        stamp: stamped(measured_at),
                        frame_id: self.frame_id.clone(),
                    },
                    poses: group
                        .iter()
                        .map(|s| NamedPose {
                            name: s.id.to_string(),
                            pose: convert::pose_to_msg(&s.pose, stamp.clone()).pose,
                        })
                        .collect(),
                };
                if let Err(e) = p.publish(msg) {
                    tracing::debug!("/poses publish: {e}");
                }
            }
            return;
        }
        for s in samples {
            let mut msg = convert::pose_to_msg(&s.pose, stamped(s.measured_at));
            msg.header.frame_id.clone_from(&self.frame_id);
            if let Some(p) = self
                .io
                .iter()
                .find(|d| d.id == s.id)
                .and_then(|d| d.pose.as_ref())
            {
                if let Err(e) = p.publish(msg) {
                    tracing::debug!(drone = %s.id, "pose publish: {e}");
                }
            }
        }
    }
}
