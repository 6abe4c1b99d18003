//! The only module of `mock_fleet` that touches `ros_io`: per drone, the crazyswarm2 server's
//! topics and services, the pose and status publications, and the fixed-rate loop. What is
//! decided is decided by [`crate::logic`]; this module moves messages and sleeps.

use crate::logic::{MockFleetNode, MockNodeConfig};
use crazyswarm2::wire;
use crazyswarm2::DroneId;
use fleet::FleetFile;
use msg::crazyflie_interfaces::msg::{Hover, Status, VelocityWorld};
use msg::crazyflie_interfaces::srv::{Land, NotifySetpointsStop, Takeoff};
use msg::geometry_msgs::msg::PoseStamped;
use msg::std_srvs::srv::Empty;
use node_kit::startup::StartupWatchdog;
use ros_io::{build_node, qos, Publisher, ServiceServer, Subscription};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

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
        if stop.load(Ordering::SeqCst) || duration_s.is_some_and(|d| now >= d) {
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
            let stamp = wire::wall_stamp();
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
        if !samples.is_empty() {
            let stamp = wire::wall_stamp();
            for s in samples {
                let msg = ros_io::convert::pose_to_msg(
                    &s.pose,
                    wire::stamp_minus(stamp.clone(), (now - s.measured_at).max(0.0)),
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
