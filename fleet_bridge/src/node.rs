//! Logic of the `fleet_bridge` node around [`Bridge`]: message intake, run control (start,
//! `--duration`, Ctrl-C, emergency stop), 10 Hz health and the exit decision. Pure and
//! clock-injected (`now` on the node's monotonic clock, [`MonoTime`]); `crate::ros` does the
//! I/O.

use crate::backend::FleetBackend;
use crate::command::UnicycleCommand;
use crate::messages;
use crate::safety::{DroneHealth, SafetyReason};
use crate::supervisor::{Bridge, TickReport};
use crazyswarm2::DroneId;
use fleet::pose_source::{
    check_formation_rates, rate_verdict, FrameCheck, FrameVerdict, PoseRateMeter, RateVerdict,
};
use fleet::{FrameMode, FrameMotion, Pose, PoseGate, PoseRejection, PoseSourceSettings};
use msg::geometry_msgs::msg::{PoseStamped, Twist};
use node_kit::pacing::RateCap;
use node_kit::MonoTime;
use ros_io::convert;
use std::collections::BTreeMap;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// Every drone landed after the end of the run or a shutdown request (exit code 0).
    Done,
    /// Emergency stop: every drone was told to cut its motors (exit code 3).
    EmergencyStopped,
    /// The landing did not finish within the deadline (exit code 4).
    LandTimeout,
    /// Every drone was dropped (link lost, no server) before the run ended (exit code 5).
    AllLost,
    /// The middleware died and could not be restarted (exit code 7, `ros_io::EXIT_TRANSPORT_DEAD`).
    TransportDead,
    /// The pre-flight check kept every drone on the ground (exit code 8; the log names each
    /// drone, its controller and the fix).
    PreflightRefused,
}

impl Exit {
    /// Process exit code.
    pub fn code(self) -> i32 {
        match self {
            Exit::Done => 0,
            Exit::EmergencyStopped => 3,
            Exit::LandTimeout => 4,
            Exit::AllLost => 5,
            Exit::TransportDead => 7,
            Exit::PreflightRefused => 8,
        }
    }
}

/// Run control options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// Formation flight time before landing, s (`None` = until shutdown).
    pub duration_s: Option<f64>,
    /// Health publication period, s (0.1 = 10 Hz).
    pub health_period_s: f64,
    /// After a land or shutdown request, give up waiting after this long, s.
    pub land_deadline_s: f64,
    /// After an emergency stop, keep re-sending it this long before exiting, s.
    pub estop_grace_s: f64,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            duration_s: None,
            health_period_s: 0.1,
            land_deadline_s: crate::config::LAND_DEADLINE_S,
            estop_grace_s: 1.0,
        }
    }
}

/// What one tick produced.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeOutputs {
    /// The bridge's report.
    pub report: TickReport,
    /// Health records to publish now (empty between the 10 Hz slots).
    pub health: Vec<DroneHealth>,
    /// The model frame to publish now (stamped on the bridge clock) and whether it moves:
    /// every tick in a moving frame, with the health in a fixed one.
    pub frame: Option<(FrameMotion<MonoTime>, bool)>,
    /// Set when the node should exit.
    pub exit: Option<Exit>,
}

/// The bridge node's logic.
#[derive(Debug)]
pub struct BridgeNode<B: FleetBackend> {
    bridge: Bridge<B>,
    opts: RunOptions,
    cmds: Vec<(DroneId, UnicycleCommand, MonoTime)>,
    poses: BTreeMap<DroneId, Pose>,
    gate: PoseGate<MonoTime>,
    /// The one writer each drone's `cmd_vel` is accepted from (the first heard) and when it
    /// was last heard. Replaced by the next writer only once the pinned one has been silent
    /// so long that the watchdog hovers the drone (`watchdog.hover_after_s`, 0.25 s): a respawned controller has a new identity and
    /// takes its hovering drone back; a second writer beside a live one is an intruder.
    cmd_writer: BTreeMap<DroneId, (String, MonoTime)>,
    /// At most one warning per second per drone and kind.
    warn: RateCap<MonoTime>,
    last_health: Option<MonoTime>,
    formation_since: Option<MonoTime>,
    landing_since: Option<MonoTime>,
    estop_requested: bool,
    estop_at: Option<MonoTime>,
    /// `fleet.pose_source` and its frame and rate bounds.
    pose_source: PoseSourceSettings,
    frames: FrameCheck<MonoTime>,
    rates: PoseRateMeter<MonoTime>,
    /// At most one slow-pose warning per drone every [`RATE_WARN_PERIOD_S`].
    rate_warn: RateCap<MonoTime>,
}

/// The pose rate is measured over this window, s.
pub const POSE_RATE_WINDOW_S: f64 = 1.0;
/// A drone whose pose rate stays low is warned about this often, s.
const RATE_WARN_PERIOD_S: f64 = 5.0;

impl<B: FleetBackend> BridgeNode<B> {
    /// Wrap a bridge.
    pub fn new(bridge: Bridge<B>, opts: RunOptions) -> Self {
        let gate = PoseGate::new(bridge.config().pose_gate);
        Self {
            bridge,
            opts,
            cmds: Vec::new(),
            poses: BTreeMap::new(),
            gate,
            cmd_writer: BTreeMap::new(),
            warn: RateCap::new(1.0, 1),
            last_health: None,
            formation_since: None,
            landing_since: None,
            estop_requested: false,
            estop_at: None,
            pose_source: PoseSourceSettings::default(),
            frames: FrameCheck::new(fleet::pose_source::DEFAULT_POSE_FRAME_ID),
            rates: PoseRateMeter::new(POSE_RATE_WINDOW_S),
            rate_warn: RateCap::new(1.0 / RATE_WARN_PERIOD_S, 1),
        }
    }

    /// Poses from `s.source`, checked against its frame and rate bounds (default: per drone,
    /// `world`, 50 / 20 Hz).
    pub fn with_pose_source(mut self, s: PoseSourceSettings) -> Self {
        self.frames = FrameCheck::new(&s.frame_id);
        self.pose_source = s;
        self
    }

    /// The pose rates are measured from `now` on (a drone never heard from then reads 0 Hz
    /// once a window has passed). The first tick starts them too.
    pub fn listen_for_poses(&mut self, now: MonoTime) {
        self.rates.start(now);
    }

    /// Drone `id`'s measured pose rate at `now`, Hz (`None` before a full window).
    pub fn pose_rate_hz(&self, id: &DroneId, now: MonoTime) -> Option<f64> {
        self.rates.rate_hz(id.as_str(), now)
    }

    /// The formation's pose-rate check at `now` ([`check_formation_rates`]): `Ok` with a
    /// warning per slow drone, `Err` (refuse to take off) naming every drone below
    /// `fleet.pose_rate_min_hz`. `Err` too before a full window has been measured.
    pub fn check_pose_rates(&self, now: MonoTime) -> Result<Vec<String>, String> {
        let ids: Vec<DroneId> = self
            .bridge
            .config()
            .drones
            .iter()
            .map(|d| d.id.clone())
            .collect();
        let mut rates = Vec::new();
        for id in &ids {
            match self.rates.rate_hz(id.as_str(), now) {
                Some(r) => rates.push((id.as_str(), r)),
                None => {
                    return Err(format!(
                        "pose rate not measured yet ({POSE_RATE_WINDOW_S} s window)"
                    ))
                }
            }
        }
        check_formation_rates(rates, &self.pose_source).map_err(|e| {
            let wrong: Vec<String> = ids
                .iter()
                .map(|id| (id, self.frames.dropped(id.as_str())))
                .filter(|(_, n)| *n > 0)
                .map(|(id, n)| format!("{id} {n}"))
                .collect();
            match wrong.is_empty() {
                true => e,
                false => format!(
                    "{e}; poses dropped for a frame other than {:?}: {}",
                    self.pose_source.frame_id,
                    wrong.join(", ")
                ),
            }
        })
    }
    /// The bridge.
    pub fn bridge(&self) -> &Bridge<B> {
        &self.bridge
    }
    /// Mutable bridge (e.g. its backend).
    pub fn bridge_mut(&mut self) -> &mut Bridge<B> {
        &mut self.bridge
    }
    /// Connect every drone and order the take-off. Returns how many drones connected.
    pub fn start(&mut self, now: MonoTime) -> usize {
        let ok = self
            .bridge
            .connect_all(now)
            .iter()
            .filter(|(_, r)| r.is_ok())
            .count();
        self.bridge.start(now);
        ok
    }
    /// `/<id>/cmd_vel` from `writer` (its GID; `None` = unknown, accepted) received at `now`
    /// (the stamp: Twist has no header). Only the first writer heard per drone is obeyed, until it
    /// falls silent for `watchdog.hover_after_s`: then the next one (a respawned controller).
    pub fn on_twist(&mut self, id: &DroneId, t: &Twist, writer: Option<&str>, now: MonoTime) {
        if let Some(w) = writer {
            // once the watchdog holds the drone, nobody commands it: the next writer may
            let repin_after_s = self.bridge.config().watchdog.hover_after_s;
            match self.cmd_writer.get_mut(id) {
                Some((pinned, last)) if pinned == w => *last = now,
                Some((pinned, last)) if now - *last < repin_after_s => {
                    self.bridge.note_intruder_command(id);
                    if self.warn.try_acquire(&format!("intruder/{id}"), now) {
                        tracing::error!(drone = %id, intruder = w, pinned = %pinned, "INTRUDER: a second writer on cmd_vel; its commands are dropped");
                    }
                    return;
                }
                Some((pinned, last)) => {
                    tracing::warn!(drone = %id, writer = w, former = %pinned, silent_s = now - *last, "cmd_vel from a new writer after the pinned one fell silent (a respawned controller): obeying it");
                    *pinned = w.to_string();
                    *last = now;
                }
                None => {
                    self.cmd_writer.insert(id.clone(), (w.to_string(), now));
                }
            }
        }
        match messages::twist_to_command(t) {
            Some(c) => self.cmds.push((id.clone(), c, now)),
            None => {
                if self.warn.try_acquire(&format!("cmd/{id}"), now) {
                    tracing::warn!(drone = %id, "non-finite cmd_vel dropped");
                }
            }
        }
    }
    /// `/<id>/pose` from `publisher` (GID; `None` = unknown) received at `now`; NaN/inf,
    /// zero-quaternion and implausible poses ([`fleet::pose_gate`]: outliers, impostors) are
    /// dropped with a warning at most once per second per drone and kind.
    /// A pose whose `header.frame_id` is not `fleet.pose_frame_id` is dropped, with an error the
    /// first time per drone and topic ([`FrameCheck`]). Accepted poses are counted for the
    /// drone's pose rate.
    pub fn on_pose(
        &mut self,
        id: &DroneId,
        m: &PoseStamped,
        publisher: Option<&str>,
        now: MonoTime,
    ) {
        let topic = self.pose_source.source.topic(id.as_str());
        if let FrameVerdict::Wrong { log } =
            self.frames
                .check(id.as_str(), &topic, &m.header.frame_id, now)
        {
            if let Some(text) = log {
                tracing::error!(drone = %id, %topic, "{text}");
            }
            return;
        }
        match convert::pose_from_msg(m) {
            Ok(p) => match self.gate.check(id.as_str(), &p, publisher, now) {
                Ok(()) => {
                    self.poses.insert(id.clone(), p);
                    self.rates.record(id.as_str(), now);
                }
                Err(why) => {
                    let impostor = matches!(why, PoseRejection::Impostor { .. });
                    self.bridge.note_rejected_pose(id, impostor);
                    let first = matches!(
                        why,
                        PoseRejection::Impostor {
                            first_seen: true,
                            ..
                        }
                    );
                    if first {
                        tracing::error!(drone = %id, "IMPOSTOR pose publisher: {why}");
                    } else if self.warn.try_acquire(&format!("gate/{id}"), now) {
                        tracing::warn!(drone = %id, "pose dropped: {why}");
                    }
                }
            },
            Err(e) => {
                if self.warn.try_acquire(&format!("pose/{id}"), now) {
                    tracing::warn!(drone = %id, "pose dropped: {e}");
                }
            }
        }
    }
    /// Emergency stop (service or topic): applied at the start of the next tick.
    pub fn on_emergency_stop(&mut self) {
        self.estop_requested = true;
    }
    /// SIGINT/SIGTERM: land everyone.
    pub fn on_shutdown(&mut self, now: MonoTime) {
        if self.landing_since.is_none() && self.estop_at.is_none() {
            tracing::info!("shutdown requested: landing every drone");
            self.bridge.abort(now);
            self.landing_since = Some(now);
        }
    }
    /// When every drone was first up and formation flight began, on the node clock.
    pub fn formation_since(&self) -> Option<MonoTime> {
        self.formation_since
    }

    /// Latest pose of a drone (lab frame).
    pub fn pose(&self, id: &DroneId) -> Option<Pose> {
        self.poses.get(id).copied()
    }

    /// One cycle at `now`.
    pub fn tick(&mut self, now: MonoTime) -> BridgeOutputs {
        if self.estop_requested && self.estop_at.is_none() {
            self.bridge.emergency_stop(now);
            self.estop_at = Some(now);
        }
        let poses: Vec<(DroneId, Pose)> = self.poses.iter().map(|(k, v)| (k.clone(), *v)).collect();
        let cmds = std::mem::take(&mut self.cmds);
        let mut report = self.bridge.tick(now, &cmds, &poses);
        self.rates.start(now);
        for h in &mut report.drones {
            h.pose_rate_hz = self.rates.rate_hz(h.id.as_str(), now);
            let (Some(r), true) = (h.pose_rate_hz, h.phase.is_airborne()) else {
                continue;
            };
            let verdict = rate_verdict(r, &self.pose_source);
            if verdict != RateVerdict::Ok && self.rate_warn.try_acquire(h.id.as_str(), now) {
                let s = &self.pose_source;
                tracing::warn!(
                    drone = %h.id,
                    topic = %s.source.topic(h.id.as_str()),
                    "pose rate {r:.1} Hz in flight, below {} Hz (fleet.pose_rate_{}_hz)",
                    if matches!(verdict, RateVerdict::Low { .. }) { s.warn_hz } else { s.min_hz },
                    if matches!(verdict, RateVerdict::Low { .. }) { "warn" } else { "min" },
                );
            }
        }

        if report.all_up && self.formation_since.is_none() {
            tracing::info!("every drone up: formation flight");
            self.formation_since = Some(now);
        }
        if let (Some(d), Some(since), None) = (
            self.opts.duration_s,
            self.formation_since,
            self.landing_since,
        ) {
            if now - since >= d {
                tracing::info!("formation flight of {d} s done: landing");
                self.bridge.finish(now);
                self.landing_since = Some(now);
            }
        }
        let health = match self.last_health {
            Some(t) if now - t < self.opts.health_period_s - 1e-9 => Vec::new(),
            _ => {
                self.last_health = Some(now);
                report.drones.clone()
            }
        };
        let exit = if let Some(at) = self.estop_at {
            (now - at >= self.opts.estop_grace_s).then_some(Exit::EmergencyStopped)
        } else if report.finished {
            let refused = |d: &DroneHealth| d.reason == Some(SafetyReason::PreflightRefused);
            let any_landed = report
                .drones
                .iter()
                .any(|d| d.phase == crate::sequencer::FlightPhase::Landed && !refused(d));
            Some(if report.drones.iter().all(refused) {
                Exit::PreflightRefused
            } else if self.landing_since.is_some() || any_landed {
                Exit::Done
            } else {
                Exit::AllLost
            })
        } else {
            self.landing_since
                .filter(|s| now - *s > self.opts.land_deadline_s)
                .map(|_| Exit::LandTimeout)
        };
        // the last word of a run is always published: a bag ends with every drone's final state
        let health = match (exit, health.is_empty()) {
            (Some(_), true) => report.drones.clone(),
            _ => health,
        };
        let moving = self.bridge.config().frame_mode == FrameMode::Moving;
        let frame = (moving || !health.is_empty()).then_some((report.frame, moving));
        BridgeOutputs {
            report,
            health,
            frame,
            exit,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::FakeBackend;
    use crate::config::{BridgeConfig, DroneConfig};
    use crate::safety::SafetyReason;
    use crate::sequencer::FlightPhase;
    use crazyswarm2::{DroneOp, VelocityWorldSetpoint};
    use msg::builtin_interfaces::msg::Time;
    use node_kit::MonoTime as M;

    fn node(duration_s: Option<f64>) -> BridgeNode<FakeBackend> {
        let drones = ["cf1", "cf2"]
            .map(|n| DroneConfig {
                id: DroneId::from(n),
                flight_height_m: 0.5,
                battery_critical_v: None,
                needs_arming: false,
                lab_controller: None,
            })
            .to_vec();
        let mut cfg = BridgeConfig::with_drones(drones);
        cfg.setpoint = fleet::SetpointKind::VelocityWorld;
        cfg.takeoff_duration_s = 1.0;
        cfg.land_duration_s = 1.0;
        cfg.settle_s = 0.0;
        let bridge = Bridge::new(cfg, FakeBackend::new()).ok();
        let Some(bridge) = bridge else {
            panic!("test config invalid");
        };
        BridgeNode::new(
            bridge,
            RunOptions {
                duration_s,
                ..RunOptions::default()
            },
        )
    }

    fn pose(yaw: f64) -> PoseStamped {
        convert::pose_to_msg(
            &Pose {
                x: 0.0,
                y: 0.0,
                z: 0.5,
                yaw,
            },
            Time::default(),
        )
    }

    fn twist(v: f64, w: f64) -> Twist {
        let mut t = Twist::default();
        t.linear.x = v;
        t.angular.z = w;
        t
    }

    /// Fly both drones, 1 m apart on y, with commands and poses at 100 Hz from `from` to `to`.
    fn fly(n: &mut BridgeNode<FakeBackend>, from: f64, to: f64) -> Vec<BridgeOutputs> {
        fly_with(n, from, to, |_, _| {})
    }

    /// [`fly`] from named writers ("ctrl-cf1", "mocap"), with `extra` called before every tick.
    fn fly_with(
        n: &mut BridgeNode<FakeBackend>,
        from: f64,
        to: f64,
        mut extra: impl FnMut(&mut BridgeNode<FakeBackend>, M),
    ) -> Vec<BridgeOutputs> {
        let mut out = Vec::new();
        let mut t = M(from);
        while t.secs() < to - 1e-9 {
            t += 0.01;
            for (k, id) in ["cf1", "cf2"].map(DroneId::from).iter().enumerate() {
                let mut p = pose(0.3);
                p.pose.position.y = k as f64;
                n.on_pose(id, &p, Some("mocap"), t);
                n.on_twist(id, &twist(0.4, 0.5), Some(&format!("ctrl-{id}")), t);
            }
            extra(n, t);
            out.push(n.tick(t));
        }
        out
    }

    fn velocity_setpoints(n: &BridgeNode<FakeBackend>, id: &str) -> Vec<VelocityWorldSetpoint> {
        n.bridge()
            .backend()
            .calls_for(&DroneId::from(id))
            .filter_map(|c| match c.op {
                DroneOp::VelocityWorld(sp) => Some(sp),
                _ => None,
            })
            .collect()
    }

    fn health_of(out: &[BridgeOutputs], id: &str) -> Option<DroneHealth> {
        out.last()?
            .report
            .drones
            .iter()
            .find(|h| h.id.as_str() == id)
            .cloned()
    }

    #[test]
    fn a_second_cmd_vel_writer_never_reaches_the_drone() {
        let mut n = node(None);
        n.start(M(0.0));
        let id = DroneId::from("cf1");
        let out = fly_with(&mut n, 0.0, 2.0, |n, t| {
            n.on_twist(&id, &twist(50.0, 100.0), Some("rogue"), t)
        });
        let sps = velocity_setpoints(&n, "cf1");
        assert!(!sps.is_empty());
        for sp in &sps {
            assert!(
                (sp.yaw_rate_radps - 0.5).abs() < 1e-12,
                "rogue got through: {sp:?}"
            );
            assert!((sp.vx_mps.hypot(sp.vy_mps) - 0.4).abs() < 1e-9, "{sp:?}");
        }
        let h = health_of(&out, "cf1").map(|h| h.faults);
        assert!(h.is_some_and(|f| f.intruder_commands >= 100), "{h:?}");
    }

    #[test]
    fn a_respawned_controller_with_a_new_identity_takes_its_hovering_drone_back() {
        let mut n = node(None);
        n.start(M(0.0));
        let id = DroneId::from("cf1");
        // cf1's controller dies at 2 s (silent), a new one (another GID) commands from 3.5 s
        let mut t = M(0.0);
        let mut out = Vec::new();
        let mut reasons = Vec::new();
        while t.secs() < 5.0 {
            t += 0.01;
            for (k, d) in ["cf1", "cf2"].map(DroneId::from).iter().enumerate() {
                let mut p = pose(0.3);
                p.pose.position.y = k as f64;
                n.on_pose(d, &p, Some("mocap"), t);
                let writer = match (d == &id, t.secs()) {
                    (true, s) if s < 2.0 => Some("ctrl-cf1"),
                    (true, s) if s < 3.5 => None,
                    (true, _) => Some("ctrl-cf1-respawned"),
                    (false, _) => Some("ctrl-cf2"),
                };
                if let Some(w) = writer {
                    n.on_twist(d, &twist(0.4, 0.5), Some(w), t);
                }
            }
            out.push(n.tick(t));
            if let Some(h) = health_of(&out, "cf1") {
                reasons.push((t.secs(), h.phase, h.reason));
            }
        }
        let hovered = reasons
            .iter()
            .any(|(s, _, r)| *s > 2.5 && *s < 3.5 && *r == Some(SafetyReason::WatchdogHover));
        assert!(hovered, "hovered while its controller was away");
        let last = reasons.last().expect("health");
        assert!(
            matches!(last.1, FlightPhase::Formation { .. }) && last.2.is_none(),
            "flies formation on the new controller's commands: {last:?}"
        );
        let h = health_of(&out, "cf1").map(|h| h.faults);
        assert!(
            h.is_some_and(|f| f.intruder_commands == 0),
            "the new writer is no intruder: {h:?}"
        );
        let sps = velocity_setpoints(&n, "cf1");
        let last_sp = sps.last().expect("setpoints");
        assert!((last_sp.yaw_rate_radps - 0.5).abs() < 1e-12, "{last_sp:?}");
    }

    #[test]
    fn a_second_writer_while_the_first_lives_stays_an_intruder_for_good() {
        let mut n = node(None);
        n.start(M(0.0));
        let id = DroneId::from("cf1");
        // the rogue writes for 3 s beside the live controller: never pinned
        let out = fly_with(&mut n, 0.0, 3.0, |n, t| {
            n.on_twist(&id, &twist(50.0, 100.0), Some("rogue"), t)
        });
        let h = health_of(&out, "cf1").map(|h| h.faults);
        assert!(h.is_some_and(|f| f.intruder_commands >= 250), "{h:?}");
        for sp in velocity_setpoints(&n, "cf1") {
            assert!(
                (sp.yaw_rate_radps - 0.5).abs() < 1e-12,
                "rogue got through: {sp:?}"
            );
        }
    }

    #[test]
    fn a_command_beyond_the_drones_limits_is_cut_to_them_and_counted() {
        let mut n = node(None);
        n.start(M(0.0));
        let lim = n.bridge().config().limits;
        let id = DroneId::from("cf2");
        // the controller itself goes rogue after 1.5 s: 50 m/s, 100 rad/s
        let out = fly_with(&mut n, 0.0, 3.0, |n, t| {
            if t.secs() > 1.5 {
                n.on_twist(&id, &twist(50.0, -100.0), Some("ctrl-cf2"), t)
            }
        });
        let sps = velocity_setpoints(&n, "cf2");
        let fastest = sps
            .iter()
            .map(|sp| (sp.vx_mps.powi(2) + sp.vy_mps.powi(2) + sp.vz_mps.powi(2)).sqrt())
            .fold(0.0, f64::max);
        assert!(
            fastest <= lim.lab_speed_max_mps + 1e-9,
            "{fastest} m/s sent"
        );
        assert!(sps
            .iter()
            .all(|sp| sp.yaw_rate_radps.abs() <= lim.omega_max_radps + 1e-12));
        assert!(sps
            .iter()
            .any(|sp| sp.yaw_rate_radps == -lim.omega_max_radps));
        let h = health_of(&out, "cf2");
        assert!(
            h.as_ref().is_some_and(|h| h.faults.limited_commands > 50),
            "{h:?}"
        );
        assert_eq!(h.and_then(|h| h.reason), Some(SafetyReason::CommandLimited));
    }

    #[test]
    fn one_spoofed_pose_neither_moves_nor_lands_a_drone() {
        let mut n = node(None);
        n.start(M(0.0));
        let id = DroneId::from("cf2");
        let out = fly_with(&mut n, 0.0, 2.0, |n, t| {
            if (t.secs() - 1.5).abs() < 0.005 {
                let mut p = pose(0.3);
                p.pose.position.x = 1e30;
                n.on_pose(&id, &p, Some("mocap"), t);
            }
        });
        assert!(matches!(
            n.bridge().phase(&id),
            Some(FlightPhase::Formation { .. })
        ));
        let h = health_of(&out, "cf2").map(|h| h.faults);
        assert!(h.is_some_and(|f| f.outlier_poses == 1), "{h:?}");
        assert!(n.pose(&id).is_some_and(|p| p.x == 0.0));
    }

    #[test]
    fn an_impostor_pose_publisher_is_dropped_and_counted() {
        let mut n = node(None);
        n.start(M(0.0));
        let id = DroneId::from("cf1");
        let out = fly_with(&mut n, 0.0, 2.0, |n, t| {
            let mut p = pose(0.3);
            p.pose.position.x = 0.05;
            n.on_pose(&id, &p, Some("impostor"), t);
        });
        let h = health_of(&out, "cf1").map(|h| h.faults);
        assert!(h.is_some_and(|f| f.impostor_poses >= 190), "{h:?}");
        assert!(n.pose(&id).is_some_and(|p| p.x == 0.0));
    }

    #[test]
    fn recorded_twist_and_pose_become_velocity_world_along_the_pose_yaw() {
        let mut n = node(None);
        assert_eq!(n.start(M(0.0)), 2);
        fly(&mut n, 0.0, 1.5);
        let id = DroneId::from("cf1");
        assert!(matches!(
            n.bridge().phase(&id),
            Some(FlightPhase::Formation { .. })
        ));
        let last = n
            .bridge()
            .backend()
            .calls_for(&id)
            .filter_map(|c| match c.op {
                DroneOp::VelocityWorld(sp) => Some(sp),
                _ => None,
            })
            .last();
        let Some(sp) = last else {
            panic!("no velocity-world setpoint sent");
        };
        assert!((sp.vx_mps - 0.4 * 0.3_f64.cos()).abs() < 1e-9, "{sp:?}");
        assert!((sp.vy_mps - 0.4 * 0.3_f64.sin()).abs() < 1e-9);
        assert!((sp.yaw_rate_radps - 0.5).abs() < 1e-12);
    }

    #[test]
    fn bad_messages_never_reach_the_bridge() {
        let mut n = node(None);
        let id = DroneId::from("cf1");
        let mut p = pose(0.0);
        p.pose.position.x = f64::NAN;
        n.on_pose(&id, &p, None, M(0.0));
        assert!(n.pose(&id).is_none());
        n.on_twist(&id, &twist(f64::INFINITY, 0.0), None, M(0.0));
        assert!(n.cmds.is_empty());
    }

    #[test]
    fn duration_lands_after_formation_time_and_exits_done() {
        let mut n = node(Some(0.5));
        n.start(M(0.0));
        let out = fly(&mut n, 0.0, 4.0);
        let exit_at = out.iter().position(|o| o.exit.is_some());
        let Some(i) = exit_at else {
            panic!("never exited");
        };
        assert_eq!(out[i].exit, Some(Exit::Done));
        // take-off 1 s, formation 0.5 s, land 1 s → ≈2.5 s
        let t = out[i].report.now.secs();
        assert!((2.4..2.7).contains(&t), "exit at {t}");
        let id = DroneId::from("cf1");
        let ops: Vec<_> = n
            .bridge()
            .backend()
            .calls_for(&id)
            .map(|c| c.op)
            .filter(|o| {
                matches!(
                    o,
                    DroneOp::NotifySetpointsStop { .. } | DroneOp::Land { .. }
                )
            })
            .collect();
        assert!(
            matches!(
                ops.as_slice(),
                [DroneOp::NotifySetpointsStop { .. }, DroneOp::Land { .. }]
            ),
            "{ops:?}"
        );
    }

    #[test]
    fn health_is_published_at_10_hz() {
        let mut n = node(None);
        n.start(M(0.0));
        let out = fly(&mut n, 0.0, 1.0);
        let slots = out.iter().filter(|o| !o.health.is_empty()).count();
        assert!((9..=11).contains(&slots), "{slots} health slots in 1 s");
        assert!(out
            .iter()
            .filter(|o| !o.health.is_empty())
            .all(|o| o.health.len() == 2));
    }

    #[test]
    fn emergency_stop_cuts_every_drone_on_the_next_tick_and_exits() {
        let mut n = node(None);
        n.start(M(0.0));
        fly(&mut n, 0.0, 1.5);
        n.on_emergency_stop();
        let o = n.tick(M(1.51));
        for id in ["cf1", "cf2"].map(DroneId::from) {
            assert!(
                n.bridge()
                    .backend()
                    .calls_for(&id)
                    .any(|c| c.op == DroneOp::EmergencyStop && c.t == M(1.51)),
                "{id} not stopped within one cycle"
            );
            assert_eq!(n.bridge().phase(&id), Some(FlightPhase::EmergencyStopped));
        }
        assert_eq!(o.exit, None, "keeps re-sending for the grace time");
        assert_eq!(n.tick(M(2.52)).exit, Some(Exit::EmergencyStopped));
        assert_eq!(Exit::EmergencyStopped.code(), 3);
    }

    #[test]
    fn shutdown_lands_and_exits_zero() {
        let mut n = node(None);
        n.start(M(0.0));
        fly(&mut n, 0.0, 1.5);
        n.on_shutdown(M(1.5));
        let out = fly(&mut n, 1.5, 3.0);
        let e = out.iter().find_map(|o| o.exit);
        assert_eq!(e, Some(Exit::Done));
        assert_eq!(Exit::Done.code(), 0);
    }

    #[test]
    fn a_pose_in_another_frame_is_never_used_and_counted_per_drone() {
        let mut n = node(None).with_pose_source(PoseSourceSettings {
            source: fleet::PoseSource::Mocap,
            ..PoseSourceSettings::default()
        });
        let id = DroneId::from("cf1");
        let mut p = pose(0.0);
        p.header.frame_id = "mocap".into();
        for k in 0..50 {
            n.on_pose(&id, &p, Some("mocap"), M(k as f64 * 0.01));
        }
        assert!(n.pose(&id).is_none(), "a pose in frame `mocap` was used");
        assert_eq!(n.frames.dropped("cf1"), 50);
        p.header.frame_id.clear();
        n.on_pose(&id, &p, Some("mocap"), M(0.6));
        assert!(n.pose(&id).is_none(), "an empty frame_id is refused too");
        p.header.frame_id = "world".into();
        n.on_pose(&id, &p, Some("mocap"), M(0.7));
        assert!(n.pose(&id).is_some());
    }

    #[test]
    fn the_pose_rate_is_in_the_health_and_ten_hz_refuses_the_formation() {
        let mut n = node(None);
        n.listen_for_poses(M(0.0));
        let silent = n.check_pose_rates(M(1.0));
        assert!(
            matches!(&silent, Err(e) if e.contains("cf1 0.0 Hz") && e.contains("cf2 0.0 Hz")),
            "no pose at all: {silent:?}"
        );
        n.start(M(0.0));
        assert!(
            n.check_pose_rates(M(0.5)).is_err(),
            "refused until a full window is measured"
        );
        let out = fly(&mut n, 0.0, 1.5);
        let r = health_of(&out, "cf1").and_then(|h| h.pose_rate_hz);
        assert!(r.is_some_and(|r| (99.0..=101.0).contains(&r)), "{r:?}");
        assert!(n.check_pose_rates(M(1.5)).is_ok_and(|w| w.is_empty()));
        // cf2's poses then arrive at 10 Hz only (crazyswarm2's on-board estimate)
        let cf1 = DroneId::from("cf1");
        let cf2 = DroneId::from("cf2");
        let mut t = M(1.5);
        let mut last = None;
        for k in 0..150 {
            t += 0.01;
            n.on_pose(&cf1, &pose(0.0), Some("mocap"), t);
            if k % 10 == 0 {
                let mut p = pose(0.0);
                p.pose.position.y = 1.0;
                n.on_pose(&cf2, &p, Some("mocap"), t);
            }
            last = Some(n.tick(t));
        }
        let e = n.check_pose_rates(t);
        assert!(
            matches!(&e, Err(e) if e.contains("cf2 10.0 Hz on /cf2/pose") && !e.contains("cf1")),
            "{e:?}"
        );
        let h = last.map(|o| o.report.drones);
        let cf2_rate = h.and_then(|d| d.into_iter().find(|h| h.id == cf2)?.pose_rate_hz);
        assert_eq!(cf2_rate, Some(10.0));
    }
}
