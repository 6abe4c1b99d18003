//! The supervisor ([`Bridge`]): the per-drone state machine and its safety rules. One `tick` per
//! cycle decides, per drone, what to send; no sleeping inside.

use crate::backend::{BackendError, ControllerRead, FleetBackend, LinkState};
use crate::command::UnicycleCommand;
use crate::config::{BridgeConfig, ConfigError};
use crate::mapping::{unicycle_to_velocity_world, velocity_to_hover, PositionReference};
use crate::safety::{
    BatteryMonitor, DroneHealth, FaultCounts, Neighbour, SafetyReason, SentKind, WatchdogVerdict,
};
use crate::sequencer::{FlightPhase, Sequencer, SequencerTiming};
use crazyswarm2::{DroneId, DroneOp, FullStateSetpoint, HoverSetpoint, VelocityWorldSetpoint};
use fleet::{FrameMode, FrameMotion, Pose, SetpointKind, Treadmill};
use node_kit::MonoTime;
use std::collections::BTreeMap;

/// Result of one tick.
#[derive(Debug, Clone, PartialEq)]
pub struct TickReport {
    /// Bridge time.
    pub now: MonoTime,
    /// Per-drone health, in drone-name order.
    pub drones: Vec<DroneHealth>,
    /// True when every active drone hovers or flies formation.
    pub all_up: bool,
    /// True when every drone is landed, stopped or lost: the run is over.
    pub finished: bool,
    /// The model frame as of this tick (still in a fixed frame), stamped `now`.
    pub frame: FrameMotion<MonoTime>,
}

#[derive(Debug, Clone, Default)]
struct DroneState {
    flight_height_m: f64,
    needs_arming: bool,
    /// The lab file's controller for the pre-flight check ([`crate::config::DroneConfig::lab_controller`]).
    lab_controller: Option<(fleet::FirmwareController, String)>,
    /// `full_state`: the reference being flown (None: anchor at the pose on the next setpoint).
    reference: Option<PositionReference>,
    /// `full_state`: where a holding drone is held (lab m) and its yaw (rad).
    hold: Option<([f64; 3], f64)>,
    /// When the pre-flight check first waited for the drone's controller.
    preflight_since: Option<MonoTime>,
    critical_v: f64,
    last_cmd: Option<(UnicycleCommand, MonoTime)>,
    /// Last forward speed streamed (model m/s) and when: the speed-change bound's origin.
    last_sent_v: Option<(f64, MonoTime)>,
    faults: FaultCounts,
    pose: Option<Pose>,
    battery: BatteryMonitor,
    battery_v: Option<f64>,
    link_ok: bool,
    failing_since: Option<MonoTime>,
    last_error: Option<String>,
    reason: Option<SafetyReason>,
}

/// How long take-off waits for a backend still reading a drone's controller, s.
const PREFLIGHT_WAIT_S: f64 = 5.0;

/// Outcome of [`Bridge::preflight`].
enum Preflight {
    Go,
    Wait,
    Refused(fleet::firmware::SetpointRefused),
}

/// The bridge. Generic over the backend so tests use [`crate::backend::FakeBackend`].
#[derive(Debug)]
pub struct Bridge<B: FleetBackend> {
    cfg: BridgeConfig,
    backend: B,
    seq: Sequencer,
    drones: BTreeMap<DroneId, DroneState>,
    estop: bool,
    /// The moving frame's owner (`None` in a fixed frame).
    treadmill: Option<Treadmill<MonoTime>>,
    frame: FrameMotion<MonoTime>,
}

impl<B: FleetBackend> Bridge<B> {
    /// Validate the config and build a bridge with every drone idle.
    pub fn new(cfg: BridgeConfig, backend: B) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let timing = SequencerTiming {
            takeoff_s: cfg.takeoff_duration_s,
            land_s: cfg.land_duration_s,
            settle_s: cfg.settle_s,
        };
        let seq = Sequencer::new(cfg.drones.iter().map(|d| d.id.clone()), timing);
        let drones = cfg
            .drones
            .iter()
            .map(|d| {
                (
                    d.id.clone(),
                    DroneState {
                        flight_height_m: d.flight_height_m,
                        needs_arming: d.needs_arming,
                        lab_controller: d.lab_controller.clone(),
                        critical_v: d.battery_critical_v.unwrap_or(cfg.battery.critical_v),
                        ..DroneState::default()
                    },
                )
            })
            .collect();
        let treadmill = (cfg.frame_mode == FrameMode::Moving).then(|| {
            Treadmill::new(
                cfg.moving_frame,
                cfg.theta_g_rad,
                cfg.limits.v_max_mps,
                cfg.cruise_mps,
            )
        });
        let frame = FrameMotion {
            theta_g_rad: cfg.theta_g_rad,
            ..FrameMotion::still()
        };
        Ok(Self {
            cfg,
            backend,
            seq,
            drones,
            estop: false,
            treadmill,
            frame,
        })
    }
    /// The backend (e.g. to step a [`crate::backend::MockFleet`]).
    pub fn backend(&self) -> &B {
        &self.backend
    }
    /// Mutable backend.
    pub fn backend_mut(&mut self) -> &mut B {
        &mut self.backend
    }
    /// The config in use.
    pub fn config(&self) -> &BridgeConfig {
        &self.cfg
    }
    /// Phase of one drone.
    pub fn phase(&self, id: &DroneId) -> Option<FlightPhase> {
        self.seq.phase(id)
    }
    /// Counts a command from a second writer on `id`'s command topic (the node drops it).
    pub fn note_intruder_command(&mut self, id: &DroneId) {
        if let Some(s) = self.drones.get_mut(id) {
            s.faults.intruder_commands += 1;
        }
    }
    /// Counts a pose of `id` the plausibility check refused (`impostor`: from a second
    /// publisher; otherwise an outlier).
    pub fn note_rejected_pose(&mut self, id: &DroneId, impostor: bool) {
        if let Some(s) = self.drones.get_mut(id) {
            match impostor {
                true => s.faults.impostor_poses += 1,
                false => s.faults.outlier_poses += 1,
            }
        }
    }
    /// True when every drone is in a terminal phase.
    pub fn is_finished(&self) -> bool {
        self.seq.is_finished()
    }

    /// Connect every drone. A drone that fails is dropped out (reason `LinkLost`), the rest go on.
    pub fn connect_all(&mut self, now: MonoTime) -> Vec<(DroneId, Result<(), BackendError>)> {
        let ids: Vec<DroneId> = self.seq.ids().cloned().collect();
        let mut out = Vec::with_capacity(ids.len());
        for id in ids {
            let r = self.backend.connect(&id, now);
            if let Err(e) = &r {
                tracing::warn!(drone = %id, error = %e, "connect failed; drone dropped");
                self.seq.drop_out(&id);
                self.seq.set_phase(&id, FlightPhase::Lost);
                if let Some(s) = self.drones.get_mut(&id) {
                    s.reason = Some(SafetyReason::LinkLost);
                    s.last_error = Some(e.to_string());
                }
            }
            out.push((id, r));
        }
        out
    }
    /// Start the run: every connected drone takes off (sent on the next tick).
    pub fn start(&mut self, _now: MonoTime) {
        self.seq.start();
    }
    /// Abort (Ctrl-C): every airborne drone lands; the run ends when all are down.
    pub fn abort(&mut self, _now: MonoTime) {
        tracing::info!("abort: landing every drone");
        self.seq.abort();
        for s in self.drones.values_mut() {
            if s.reason.is_none_or(SafetyReason::is_transient) {
                s.reason = Some(SafetyReason::Abort);
            }
        }
    }
    /// Finish normally: same as abort but with reason `Finished`.
    pub fn finish(&mut self, now: MonoTime) {
        for s in self.drones.values_mut() {
            if s.reason.is_none_or(SafetyReason::is_transient) {
                s.reason = Some(SafetyReason::Finished);
            }
        }
        self.abort(now);
    }
    /// Emergency stop: cut the motors of every drone **now**, and again on every later tick.
    pub fn emergency_stop(&mut self, now: MonoTime) -> Vec<(DroneId, Result<(), BackendError>)> {
        tracing::error!("EMERGENCY STOP");
        self.estop = true;
        let ids: Vec<DroneId> = self.seq.ids().cloned().collect();
        ids.into_iter()
            .map(|id| {
                let r = self.estop_one(&id, now);
                (id, r)
            })
            .collect()
    }

    fn estop_one(&mut self, id: &DroneId, now: MonoTime) -> Result<(), BackendError> {
        let r = self.backend.send(id, &DroneOp::EmergencyStop, now);
        self.seq.set_phase(id, FlightPhase::EmergencyStopped);
        self.seq.drop_out(id);
        if let Some(s) = self.drones.get_mut(id) {
            s.reason = Some(SafetyReason::EmergencyStop);
            s.last_error = r.as_ref().err().map(|e| e.to_string());
        }
        r
    }

    /// One bridge cycle at time `now`. `commands` are `(drone, command, stamp)` received since
    /// the last tick (latest stamp wins); `poses` the latest lab poses.
    pub fn tick(
        &mut self,
        now: MonoTime,
        commands: &[(DroneId, UnicycleCommand, MonoTime)],
        poses: &[(DroneId, Pose)],
    ) -> TickReport {
        for (id, cmd, stamp) in commands {
            if let Some(s) = self.drones.get_mut(id) {
                if !cmd.is_finite() || !stamp.is_finite() {
                    tracing::warn!(drone = %id, "non-finite command ignored");
                    continue;
                }
                if s.last_cmd.is_none_or(|(_, t)| *stamp >= t) {
                    s.last_cmd = Some((*cmd, *stamp));
                }
            }
        }
        for (id, p) in poses {
            if let Some(s) = self.drones.get_mut(id) {
                if p.is_finite() {
                    s.pose = Some(*p);
                }
            }
        }
        let ids: Vec<DroneId> = self.seq.ids().cloned().collect();
        let mut sent: BTreeMap<DroneId, SentKind> = BTreeMap::new();

        if self.estop {
            for id in &ids {
                let _ = self.estop_one(id, now);
                sent.insert(id.clone(), SentKind::EmergencyStop);
            }
            return self.report(now, sent);
        }

        // Telemetry and the per-drone safety rules that change phase.
        for id in &ids {
            let tel = self.backend.poll_telemetry(id, now);
            let phase = self.seq.phase(id).unwrap_or(FlightPhase::Lost);
            let Some(s) = self.drones.get_mut(id) else {
                continue;
            };
            match tel {
                Ok(t) => {
                    s.battery_v = t.battery_v.or(s.battery_v);
                    s.link_ok = t.link == LinkState::Connected;
                    if t.link == LinkState::Failed {
                        s.failing_since.get_or_insert(now);
                    }
                    let low = s.battery.update(
                        t.battery_v,
                        s.critical_v,
                        self.cfg.battery.debounce_s,
                        now,
                    );
                    if low && phase.is_airborne() && !matches!(phase, FlightPhase::Landing { .. }) {
                        tracing::warn!(drone = %id, volts = ?t.battery_v, "battery critical: landing and dropping out");
                        s.reason = Some(SafetyReason::LowBattery);
                        self.seq.land(id);
                        self.seq.drop_out(id);
                    }
                }
                Err(e) => {
                    s.link_ok = false;
                    s.failing_since.get_or_insert(now);
                    s.last_error = Some(e.to_string());
                }
            }
            if let Some(p) = s.pose {
                if phase.is_airborne()
                    && !matches!(phase, FlightPhase::Landing { .. })
                    && self.cfg.geofence.breached(&p)
                {
                    tracing::warn!(drone = %id, ?p, "outside the geofence: landing");
                    s.reason = Some(SafetyReason::GeofenceLand);
                    self.seq.land(id);
                    self.seq.drop_out(id);
                }
            }
            if let Some(since) = s.failing_since {
                if now - since >= self.cfg.link_timeout_s
                    && !self.seq.phase(id).is_some_and(|p| p.is_terminal())
                {
                    tracing::warn!(drone = %id, "link failing for {:.2} s: dropped as lost", now - since);
                    s.reason = Some(SafetyReason::LinkLost);
                    self.seq.drop_out(id);
                    self.seq.set_phase(id, FlightPhase::Lost);
                }
            }
        }

        self.seq.advance(now);
        self.step_frame(now);

        // Per-drone action for its phase.
        let fleet = self.guard_view(now);
        for id in &ids {
            let phase = self.seq.phase(id).unwrap_or(FlightPhase::Lost);
            let kind = self.act(id, phase, now, &fleet);
            sent.insert(id.clone(), kind);
        }
        self.seq.advance(now);
        self.report(now, sent)
    }

    /// The model frame at `now`: the treadmill advanced over the drones flying formation on
    /// fresh commands (their last streamed speeds and lab centroid); still in a fixed frame.
    fn step_frame(&mut self, now: MonoTime) {
        let Some(treadmill) = self.treadmill.as_mut() else {
            self.frame.stamp = now;
            return;
        };
        let (mut n, mut speed, mut cx, mut cy) = (0.0, 0.0, 0.0, 0.0);
        for (id, st) in &self.drones {
            let flying = matches!(self.seq.phase(id), Some(FlightPhase::Formation { .. }));
            let fresh = st.last_cmd.is_some_and(|(_, stamp)| {
                self.cfg.watchdog.verdict((now - stamp).max(0.0)) == WatchdogVerdict::Fresh
            });
            if let (true, true, Some(p), Some((v, _))) = (flying, fresh, st.pose, st.last_sent_v) {
                let theta = self.cfg.frame.lab_to_model_heading(p.yaw);
                speed += v * (theta - self.cfg.theta_g_rad).cos();
                cx += p.x;
                cy += p.y;
                n += 1.0;
            }
        }
        let flock = (n > 0.0).then(|| {
            let [mx, my, _] = self.cfg.geofence.centre_m();
            let (dx, dy) = self.cfg.frame.lab_delta_to_model(cx / n - mx, cy / n - my);
            let (s, c) = self.cfg.theta_g_rad.sin_cos();
            (speed / n, c * dx + s * dy)
        });
        self.frame = treadmill.step(now, flock);
    }

    /// Every airborne drone as the separation guard sees it this cycle.
    fn guard_view(&self, now: MonoTime) -> Vec<(DroneId, Neighbour)> {
        self.drones
            .iter()
            .filter_map(|(id, st)| {
                let phase = self.seq.phase(id)?;
                let pose = st.pose.filter(|_| phase.is_airborne())?;
                // What it is sent this cycle before its own guard: its command if it flies one.
                let flying = match (phase, st.last_cmd) {
                    (FlightPhase::Formation { .. }, Some((cmd, stamp)))
                        if self.cfg.watchdog.verdict((now - stamp).max(0.0))
                            == WatchdogVerdict::Fresh =>
                    {
                        let (cmd, _) = self.cfg.limits.limit(&cmd, st.last_sent_v, now);
                        let sp = unicycle_to_velocity_world(
                            &cmd,
                            &pose,
                            &self.cfg.frame,
                            &self.frame,
                            st.flight_height_m,
                            &self.cfg.altitude,
                        );
                        Some([sp.vx_mps, sp.vy_mps, sp.vz_mps])
                    }
                    _ => None,
                };
                let n = Neighbour {
                    pose,
                    velocity_mps: flying.unwrap_or([0.0; 3]),
                    cooperates: flying.is_some(),
                };
                Some((id.clone(), n))
            })
            .collect()
    }

    fn act(
        &mut self,
        id: &DroneId,
        phase: FlightPhase,
        now: MonoTime,
        fleet: &[(DroneId, Neighbour)],
    ) -> SentKind {
        let Some(s) = self.drones.get(id) else {
            return SentKind::None;
        };
        let (height, needs_arming) = (s.flight_height_m, s.needs_arming);
        let (kind, result) = match phase {
            FlightPhase::TakingOff { accepted_at: None } => {
                match self.preflight(id, now) {
                    Preflight::Wait => return SentKind::None,
                    Preflight::Refused(e) => {
                        tracing::error!("{e}");
                        self.seq.drop_out(id);
                        self.seq.set_phase(id, FlightPhase::Landed);
                        if let Some(s) = self.drones.get_mut(id) {
                            s.reason = Some(SafetyReason::PreflightRefused);
                            s.last_error = Some(e.to_string());
                        }
                        return SentKind::None;
                    }
                    Preflight::Go => {}
                }
                // Arming goes first; a backend orders it before the take-off on the wire.
                let arm = match needs_arming {
                    true => self.backend.send(id, &DroneOp::Arm(true), now),
                    false => Ok(()),
                };
                let takeoff = DroneOp::Takeoff {
                    height_m: height,
                    duration_s: self.cfg.takeoff_duration_s,
                };
                let r = arm.and_then(|()| self.backend.send(id, &takeoff, now));
                if r.is_ok() {
                    self.seq.set_phase(
                        id,
                        FlightPhase::TakingOff {
                            accepted_at: Some(now),
                        },
                    );
                }
                (SentKind::Takeoff, r)
            }
            FlightPhase::Landing { accepted_at: None } => {
                // A streamed setpoint pre-empts the high-level commander: hand back first.
                let notify = DroneOp::NotifySetpointsStop {
                    remain_valid_ms: self.cfg.notify_stop_remain_valid_ms,
                };
                let land = DroneOp::Land {
                    height_m: self.cfg.land_height_m,
                    duration_s: self.cfg.land_duration_s,
                };
                let r = self
                    .backend
                    .send(id, &notify, now)
                    .and_then(|()| self.backend.send(id, &land, now));
                if r.is_ok() {
                    self.seq.set_phase(
                        id,
                        FlightPhase::Landing {
                            accepted_at: Some(now),
                        },
                    );
                }
                (SentKind::Land, r)
            }
            FlightPhase::Formation { since } => return self.fly(id, since, height, now, fleet),
            _ => return SentKind::None,
        };
        self.note_result(id, result, now);
        kind
    }

    /// The pre-flight rule for one drone about to take off ([`fleet::firmware`]): the
    /// controller the drone reports, else the lab file's, must track the setpoint type.
    fn preflight(&mut self, id: &DroneId, now: MonoTime) -> Preflight {
        let read = self.backend.firmware_controller(id, now);
        let Some(s) = self.drones.get_mut(id) else {
            return Preflight::Go;
        };
        let since = *s.preflight_since.get_or_insert(now);
        let firmware = match read {
            ControllerRead::Known(c) => Some(c),
            ControllerRead::Pending if now - since < PREFLIGHT_WAIT_S => return Preflight::Wait,
            ControllerRead::Pending | ControllerRead::Unknown => None,
        };
        let controller = fleet::firmware::effective_controller(firmware, s.lab_controller.clone());
        if controller.is_none() && self.cfg.setpoint != SetpointKind::FullState {
            tracing::warn!(
                drone = %id,
                "stabilizer.controller unknown (not read from the drone, not in the lab file): \
                 assuming the firmware's auto-select (PID), which tracks `{}`",
                self.cfg.setpoint.as_str()
            );
        }
        match fleet::firmware::check_setpoint(id.as_str(), controller, self.cfg.setpoint) {
            Ok(()) => Preflight::Go,
            Err(e) => Preflight::Refused(e),
        }
    }

    fn fly(
        &mut self,
        id: &DroneId,
        since: MonoTime,
        height: f64,
        now: MonoTime,
        fleet: &[(DroneId, Neighbour)],
    ) -> SentKind {
        let Some(s) = self.drones.get_mut(id) else {
            return SentKind::None;
        };
        let age = match s.last_cmd {
            Some((_, stamp)) => now - stamp,
            None => now - since,
        };
        let verdict = self.cfg.watchdog.verdict(age.max(0.0));
        let pose = s.pose;
        let (kind, result) = match (verdict, s.last_cmd, pose) {
            (WatchdogVerdict::Land, _, _) => {
                tracing::warn!(drone = %id, age, "no command for {age:.2} s: landing");
                s.reason = Some(SafetyReason::WatchdogLand);
                self.seq.land(id);
                return self.act(id, FlightPhase::Landing { accepted_at: None }, now, fleet);
            }
            (WatchdogVerdict::Fresh, Some((cmd, _)), Some(p)) => {
                let (cmd, limited) = self.cfg.limits.limit(&cmd, s.last_sent_v, now);
                let sp = unicycle_to_velocity_world(
                    &cmd,
                    &p,
                    &self.cfg.frame,
                    &self.frame,
                    height,
                    &self.cfg.altitude,
                );
                let (sp, clipped) = self.cfg.geofence.clip(&p, &sp);
                let others = fleet.iter().filter(|(o, _)| o != id).map(|(_, n)| n);
                let (mut sp, kept_apart) = self.cfg.separation.clip(&p, &sp, others);
                // The projection may turn motion toward a wall: then hold still, which leaves the
                // fence alone and closes on no one (the others' guards keep away from us).
                if kept_apart && self.cfg.geofence.clip(&p, &sp).1 {
                    sp = VelocityWorldSetpoint {
                        vx_mps: 0.0,
                        vy_mps: 0.0,
                        vz_mps: 0.0,
                        ..sp
                    };
                }
                let (sp, capped) = self.cfg.limits.cap_lab(&sp);
                if limited || capped {
                    s.faults.limited_commands += 1;
                }
                s.reason = if kept_apart {
                    Some(SafetyReason::SeparationClip)
                } else if clipped {
                    Some(SafetyReason::GeofenceClip)
                } else {
                    (limited || capped).then_some(SafetyReason::CommandLimited)
                };
                s.last_sent_v = Some((cmd.v_mps, now));
                s.hold = None;
                let (kind, op) = match self.cfg.setpoint {
                    SetpointKind::VelocityWorld => {
                        (SentKind::VelocityWorld, DroneOp::VelocityWorld(sp))
                    }
                    SetpointKind::Hover => (
                        SentKind::Hover,
                        DroneOp::Hover(velocity_to_hover(&sp, &p, height)),
                    ),
                    SetpointKind::FullState => {
                        let r = s
                            .reference
                            .get_or_insert_with(|| PositionReference::anchored(&p, now));
                        let fs = r.advance(&sp, &p, height, now, &self.cfg.full_state);
                        (SentKind::FullState, DroneOp::FullState(fs))
                    }
                };
                (kind, self.backend.send(id, &op, now))
            }
            (v, _, p) => {
                // hovering brings the drone to rest: the next command ramps up from 0
                s.last_sent_v = Some((0.0, now));
                s.reason = Some(if p.is_none() && v == WatchdogVerdict::Fresh {
                    SafetyReason::NoPose
                } else {
                    SafetyReason::WatchdogHover
                });
                s.reference = None;
                // Full state holds a position (Mellinger and Lee track nothing else); the
                // place is fixed when the hold begins so pose noise does not walk it.
                let hold = match (self.cfg.setpoint, s.hold, p) {
                    (SetpointKind::FullState, Some(h), _) => Some(h),
                    (SetpointKind::FullState, None, Some(p)) => {
                        Some(*s.hold.insert(([p.x, p.y, height], p.yaw)))
                    }
                    _ => None,
                };
                let (kind, op) = match hold {
                    Some((pos, yaw)) => (
                        SentKind::FullState,
                        DroneOp::FullState(FullStateSetpoint::hold(pos, yaw)),
                    ),
                    None => (SentKind::Hover, DroneOp::Hover(HoverSetpoint::hold(height))),
                };
                (kind, self.backend.send(id, &op, now))
            }
        };
        self.note_result(id, result, now);
        kind
    }

    fn note_result(&mut self, id: &DroneId, r: Result<(), BackendError>, now: MonoTime) {
        let Some(s) = self.drones.get_mut(id) else {
            return;
        };
        match r {
            Ok(()) => {
                s.last_error = None;
                s.failing_since = None;
            }
            Err(e) => {
                tracing::debug!(drone = %id, error = %e, "backend call failed");
                s.link_ok = false;
                s.failing_since.get_or_insert(now);
                s.last_error = Some(e.to_string());
            }
        }
    }

    fn report(&self, now: MonoTime, sent: BTreeMap<DroneId, SentKind>) -> TickReport {
        let drones = self
            .drones
            .iter()
            .map(|(id, s)| DroneHealth {
                id: id.clone(),
                phase: self.seq.phase(id).unwrap_or(FlightPhase::Lost),
                battery_v: s.battery_v,
                link_ok: s.link_ok && s.last_error.is_none(),
                last_command_age_s: s.last_cmd.map(|(_, t)| now - t),
                reason: s.reason,
                last_error: s.last_error.clone(),
                sent: sent.get(id).copied().unwrap_or_default(),
                active: self.seq.is_active(id),
                faults: s.faults,
                pose_rate_hz: None, // measured by the node (crate::node)
            })
            .collect();
        TickReport {
            now,
            drones,
            all_up: self.seq.all_active_up(),
            finished: self.seq.is_finished(),
            frame: self.frame,
        }
    }
}
