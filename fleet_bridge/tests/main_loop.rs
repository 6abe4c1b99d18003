//! The node's own loop (`main_loop::run_loop`, the function `fleet_bridge` runs) with the
//! crazyswarm2 backend over a scripted transport and a simulated clock: while cf2 lands for low
//! battery and its `notify_setpoints_stop`/`land` are answered late or never, every other drone's
//! `cmd_velocity_world` keeps its 100 Hz cadence. A Crazyflie levels off after 500 ms without a
//! setpoint, so a bridge that waited on one drone's services would drop the whole formation.
//!
//! The clock only moves when the loop sleeps or when the transport says a call took time, so
//! gaps are exact and the test is deterministic. One test runs a transport whose sends block and
//! shows the measure sees that stall: the loop relies on sends that return at once.
//!
//! Startup with missing services: a drone whose crazyswarm2 services were not found is reported
//! and stays on the ground, never commanded; the others fly.

use crazyswarm2::DroneOp;
use fleet::Pose;
use fleet_bridge::backend::crazyswarm2::{Crazyswarm2Backend, Cs2Options, Cs2Transport, Ticket};
use fleet_bridge::main_loop::{run_loop, Inputs, LoopIo, LoopStats};
use fleet_bridge::node::{BridgeNode, Exit, RunOptions};
use fleet_bridge::safety::DroneHealth;
use fleet_bridge::{Bridge, BridgeConfig, DroneConfig, DroneId, FlightPhase};
use msg::builtin_interfaces::msg::Time;
use msg::crazyflie_interfaces::msg::{FullState, Hover, Status, VelocityWorld};
use msg::geometry_msgs::msg::Twist;
use node_kit::{Clock, MockClock};
use ros_io::convert;
use std::time::Duration;

const RATE_HZ: f64 = 100.0;
const PERIOD: f64 = 1.0 / RATE_HZ;
/// cf2's battery reads critical from here on, s (formation flight runs from ≈1 s).
const T_LOW: f64 = 3.0;
/// SIGINT: everyone left lands, s.
const T_SIGINT: f64 = 9.0;
const DRONES: [&str; 5] = ["cf1", "cf2", "cf3", "cf4", "cf5"];

/// Simulated clock shared by the loop, the transport and the I/O: it moves when the loop
/// sleeps (jumping to the wake-up time) and when a test double says a call took time.
#[derive(Debug, Clone)]
struct SimClock(MockClock);

impl SimClock {
    fn new() -> Self {
        Self(MockClock::new(0.0))
    }
    fn t(&self) -> f64 {
        self.0.mono().secs()
    }
    fn advance(&self, dt: f64) {
        self.0.advance(Duration::from_secs_f64(dt));
    }
}

/// How cf2's server treats `notify_setpoints_stop` and `land`.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Cf2Services {
    /// Answered this long after the request, s.
    Late(f64),
    /// Never answered.
    Silent,
    /// The send itself takes this long, s (a blocking transport; not what ours does).
    BlockingSend(f64),
}

/// A crazyswarm2 server as scripted by the test: every other request is answered on the next
/// poll; `/<id>/status` reports 4.0 V, cf2 3.0 V from [`T_LOW`].
#[derive(Debug)]
struct ScriptedServer {
    clock: SimClock,
    cf2: Cf2Services,
    next: u64,
    due: Vec<(f64, DroneId, Ticket)>,
    /// (time, drone) of every `cmd_velocity_world`.
    vel: Vec<(f64, DroneId)>,
    /// (time, drone) of every `cmd_hover`.
    hover: Vec<(f64, DroneId)>,
    /// (time, drone, request) of every request sent.
    requests: Vec<(f64, DroneId, DroneOp)>,
    last_status: f64,
    /// Drones whose services were not found at startup.
    missing: Vec<DroneId>,
}

impl ScriptedServer {
    fn new(clock: SimClock, cf2: Cf2Services) -> Self {
        Self {
            clock,
            cf2,
            next: 0,
            due: Vec::new(),
            vel: Vec::new(),
            hover: Vec::new(),
            requests: Vec::new(),
            last_status: f64::NEG_INFINITY,
            missing: Vec::new(),
        }
    }
}

impl Cs2Transport for ScriptedServer {
    fn has_drone(&self, _id: &DroneId) -> bool {
        true
    }
    fn is_ready(&self, id: &DroneId) -> bool {
        !self.missing.contains(id)
    }
    fn publish_velocity_world(&mut self, id: &DroneId, _msg: VelocityWorld) -> Result<(), String> {
        self.vel.push((self.clock.t(), id.clone()));
        Ok(())
    }
    fn publish_hover(&mut self, id: &DroneId, _msg: Hover) -> Result<(), String> {
        self.hover.push((self.clock.t(), id.clone()));
        Ok(())
    }
    fn publish_full_state(&mut self, _id: &DroneId, _msg: FullState) -> Result<(), String> {
        Err("this server streams velocity-world setpoints only".into())
    }
    fn send_request(&mut self, id: &DroneId, req: &DroneOp) -> Result<Ticket, String> {
        let landing = matches!(
            req,
            DroneOp::Land { .. } | DroneOp::NotifySetpointsStop { .. }
        );
        let delay = match (id.as_str() == "cf2" && landing, self.cf2) {
            (false, _) => Some(0.0),
            (true, Cf2Services::Late(s)) => Some(s),
            (true, Cf2Services::Silent) => None,
            (true, Cf2Services::BlockingSend(s)) => {
                self.clock.advance(s);
                Some(0.0)
            }
        };
        self.next += 1;
        let ticket = Ticket(self.next);
        let now = self.clock.t();
        self.requests.push((now, id.clone(), *req));
        if let Some(d) = delay {
            self.due.push((now + d, id.clone(), ticket));
        }
        Ok(ticket)
    }
    fn poll_responses(&mut self) -> Vec<(DroneId, Ticket)> {
        let now = self.clock.t();
        let (ready, later): (Vec<_>, Vec<_>) = self.due.drain(..).partition(|(t, _, _)| *t <= now);
        self.due = later;
        ready.into_iter().map(|(_, id, t)| (id, t)).collect()
    }
    fn poll_status(&mut self) -> Vec<(DroneId, Status)> {
        let now = self.clock.t();
        if now - self.last_status < 0.5 {
            return Vec::new();
        }
        self.last_status = now;
        DRONES
            .iter()
            .map(|d| {
                let low = *d == "cf2" && now >= T_LOW;
                let status = Status {
                    battery_voltage: if low { 3.0 } else { 4.0 },
                    ..Status::default()
                };
                (DroneId::from(*d), status)
            })
            .collect()
    }
}

/// Motion capture and the controllers: a pose and a command for every drone every cycle;
/// SIGINT at [`T_SIGINT`].
struct ScriptedIo {
    clock: SimClock,
    /// (time, records) of every health publication.
    health: Vec<(f64, Vec<DroneHealth>)>,
    /// `connected` as passed to [`LoopIo::ready`].
    connected: Option<usize>,
    /// The middleware dies at this time (s) until restarted; a restart takes 0.3 s.
    transport_dies_at: Option<f64>,
    restarts: usize,
}

impl LoopIo for ScriptedIo {
    fn signals(&self) -> usize {
        usize::from(self.clock.t() >= T_SIGINT)
    }
    fn receive(&mut self) -> Inputs {
        let mut twist = Twist::default();
        twist.linear.x = 0.3;
        let mut inputs = Inputs::default();
        for (i, d) in DRONES.iter().enumerate() {
            let pose = Pose {
                x: 0.0,
                y: -1.0 + 0.5 * i as f64,
                z: 0.5,
                yaw: 0.0,
            };
            let id = DroneId::from(*d);
            inputs.poses.push((
                id.clone(),
                convert::pose_to_msg(&pose, Time::default()),
                None,
            ));
            inputs.twists.push((id, twist.clone(), None));
        }
        inputs
    }
    fn publish_health(&mut self, health: &[DroneHealth]) {
        self.health.push((self.clock.t(), health.to_vec()));
    }
    fn ready(&mut self, _drones: usize, connected: usize) {
        self.connected = Some(connected);
    }
    fn transport_alive(&self) -> bool {
        self.restarts > 0 || self.transport_dies_at.is_none_or(|t| self.clock.t() < t)
    }
    fn restart_transport(&mut self) -> Result<(), String> {
        self.clock.advance(0.3);
        self.restarts += 1;
        Ok(())
    }
}

struct Run {
    exit: Exit,
    stats: LoopStats,
    server: ScriptedServer,
    io: ScriptedIo,
    cf2_phase: Option<FlightPhase>,
}

fn run(cf2: Cf2Services) -> Run {
    run_with(cf2, &[], None)
}

/// Run the loop until it exits; `missing` drones' services were not found at startup; the
/// transport dies at `dies_at` s.
fn run_with(cf2: Cf2Services, missing: &[&str], dies_at: Option<f64>) -> Run {
    let clock = SimClock::new();
    let drones = DRONES
        .iter()
        .map(|d| DroneConfig {
            id: DroneId::from(*d),
            flight_height_m: 0.5,
            battery_critical_v: None,
            needs_arming: false,
            lab_controller: None,
        })
        .collect();
    let mut cfg = BridgeConfig::with_drones(drones);
    cfg.setpoint = fleet::SetpointKind::VelocityWorld;
    cfg.takeoff_duration_s = 0.8;
    // land_duration_s stays at its default (3 s), longer than a service timeout (1 s) plus the
    // link timeout (1 s): a drone whose land is never answered ends Lost, not Landed.
    cfg.settle_s = 0.0;
    let mut server = ScriptedServer::new(clock.clone(), cf2);
    server.missing = missing.iter().map(|d| DroneId::from(*d)).collect();
    let backend = Crazyswarm2Backend::new(server, DRONES.map(DroneId::from), Cs2Options::default());
    let Ok(bridge) = Bridge::new(cfg, backend) else {
        panic!("test config invalid");
    };
    let opts = RunOptions {
        land_deadline_s: 10.0,
        ..RunOptions::default()
    };
    let mut node = BridgeNode::new(bridge, opts);
    let mut io = ScriptedIo {
        clock: clock.clone(),
        health: Vec::new(),
        connected: None,
        transport_dies_at: dies_at,
        restarts: 0,
    };
    let (exit, stats) = run_loop(&mut io, &mut node, RATE_HZ, &clock.0);
    let cf2_phase = node.bridge().phase(&DroneId::from("cf2"));
    let server = std::mem::replace(
        node.bridge_mut().backend_mut().transport_mut(),
        ScriptedServer::new(clock, cf2),
    );
    Run {
        exit,
        stats,
        server,
        io,
        cf2_phase,
    }
}

/// Largest gap between consecutive `cmd_velocity_world` of `id` within [from, to) s.
fn largest_gap(server: &ScriptedServer, id: &str, from: f64, to: f64) -> f64 {
    let times: Vec<f64> = server
        .vel
        .iter()
        .filter(|(t, d)| d.as_str() == id && (from..to).contains(t))
        .map(|(t, _)| *t)
        .collect();
    assert!(
        times.len() > 100,
        "{id} streamed only {} setpoints in [{from}, {to}) s",
        times.len()
    );
    times.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max)
}

fn cf2_services(server: &ScriptedServer) -> Vec<(f64, &'static str)> {
    server
        .requests
        .iter()
        .filter(|(_, d, _)| d.as_str() == "cf2")
        .map(|(t, _, r)| (*t, r.endpoint()))
        .collect()
}

/// The cadence every other drone must keep while cf2 lands, and the loop's own measure of it.
fn assert_others_keep_cadence(r: &Run) {
    let notify_at = cf2_services(&r.server)
        .iter()
        .find(|(_, s)| *s == "notify_setpoints_stop")
        .map(|(t, _)| *t);
    let Some(notify_at) = notify_at else {
        panic!("cf2 never asked to land: {:?}", cf2_services(&r.server));
    };
    assert!(
        (T_LOW + 0.9..T_LOW + 1.6).contains(&notify_at),
        "cf2 lands on the debounced low battery: {notify_at}"
    );
    for d in ["cf1", "cf3", "cf4", "cf5"] {
        let gap = largest_gap(&r.server, d, T_LOW, T_SIGINT);
        assert!(
            gap <= 2.0 * PERIOD + 1e-9,
            "{d}: {:.0} ms without a setpoint while cf2 landed",
            gap * 1e3
        );
    }
    assert!(
        r.stats.longest_interval_s <= 2.0 * PERIOD + 1e-9 && r.stats.late_cycles == 0,
        "{:?}",
        r.stats
    );
    let cf2_after = r
        .server
        .vel
        .iter()
        .filter(|(t, d)| d.as_str() == "cf2" && *t > notify_at)
        .count();
    assert_eq!(cf2_after, 0, "cf2 streams nothing once it lands");
    assert_eq!(r.exit, Exit::Done, "everyone else lands on SIGINT");
}

#[test]
fn others_keep_100_hz_while_cf2s_land_services_answer_late() {
    let r = run(Cf2Services::Late(0.8));
    assert_others_keep_cadence(&r);
    let services: Vec<&str> = cf2_services(&r.server).iter().map(|(_, s)| *s).collect();
    assert_eq!(services, ["takeoff", "notify_setpoints_stop", "land"]);
    assert_eq!(r.cf2_phase, Some(FlightPhase::Landed));
}

#[test]
fn others_keep_100_hz_while_cf2s_land_services_never_answer() {
    let r = run(Cf2Services::Silent);
    assert_others_keep_cadence(&r);
    assert_eq!(
        r.cf2_phase,
        Some(FlightPhase::Lost),
        "a silent server fails its drone after the service timeout"
    );
}

#[test]
fn a_transport_that_blocks_stalls_every_drone_and_the_loop_reports_it() {
    // Guards the measure above: were sends blocking, the single loop thread would stall all.
    let r = run(Cf2Services::BlockingSend(1.0));
    let gap = largest_gap(&r.server, "cf1", T_LOW, T_SIGINT);
    assert!(gap >= 1.0, "cf1's largest gap {gap} s");
    assert!(
        r.stats.late_cycles >= 1 && r.stats.longest_interval_s >= 1.0,
        "{:?}",
        r.stats
    );
}

#[test]
fn a_drone_whose_services_were_not_found_stays_on_the_ground_and_the_others_fly() {
    let r = run_with(Cf2Services::Late(0.0), &["cf3"], None);
    assert_eq!(r.io.connected, Some(4), "four of five fly");
    let cf3 = DroneId::from("cf3");
    assert!(
        r.server.requests.iter().all(|(_, d, _)| *d != cf3),
        "cf3 must never be commanded: {:?}",
        r.server.requests
    );
    assert!(r
        .server
        .vel
        .iter()
        .chain(&r.server.hover)
        .all(|(_, d)| *d != cf3));
    // Reported on /cf3/health from the first publication on: lost, with what was missing.
    let first =
        r.io.health
            .first()
            .map(|(_, h)| h.clone())
            .unwrap_or_default();
    let Some(h) = first.iter().find(|h| h.id == cf3) else {
        panic!("no health record for cf3: {first:?}");
    };
    assert_eq!(h.phase, FlightPhase::Lost);
    assert!(!h.active && !h.link_ok);
    assert!(
        h.last_error
            .as_deref()
            .is_some_and(|e| e.contains("/cf3/takeoff")),
        "{h:?}"
    );
    for d in ["cf1", "cf4", "cf5"] {
        assert!(largest_gap(&r.server, d, 2.0, T_SIGINT) <= 2.0 * PERIOD + 1e-9);
    }
    assert_eq!(r.exit, Exit::Done);
}

#[test]
fn with_no_services_found_at_all_nothing_is_commanded_and_the_run_ends_all_lost() {
    let r = run_with(Cf2Services::Late(0.0), &DRONES, None);
    assert_eq!(r.io.connected, Some(0));
    assert!(r.server.requests.is_empty() && r.server.vel.is_empty() && r.server.hover.is_empty());
    assert_eq!(r.exit, Exit::AllLost);
    assert_eq!(Exit::AllLost.code(), 5);
}

#[test]
fn a_dead_transport_is_restarted_in_process_and_the_formation_flies_on() {
    let r = run_with(Cf2Services::Late(0.0), &[], Some(5.0));
    assert_eq!(r.stats.transport_restarts, 1);
    assert_eq!(r.io.restarts, 1);
    assert_eq!(r.exit, Exit::Done);
    // cf1 streams before and after; the gap is the restart (0.3 s), under the firmware's 0.5 s
    let gap = largest_gap(&r.server, "cf1", 2.0, 8.0);
    assert!((0.29..0.5).contains(&gap), "gap {gap} s");
    let flying_after =
        r.io.health
            .iter()
            .filter(|(t, _)| *t > 6.0 && *t < T_SIGINT)
            .all(|(_, h)| {
                h.iter()
                    .filter(|d| d.id.as_str() != "cf2")
                    .all(|d| d.phase.is_airborne())
            });
    assert!(
        flying_after,
        "every drone but cf2 (low battery) still airborne"
    );
}
