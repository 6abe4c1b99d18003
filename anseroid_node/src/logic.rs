//! One drone's controller without middleware: poses and wake fields in, one command per step
//! out ([`AnseroidLogic`]), and when to step ([`StepSchedule`]). Model plane throughout (poses
//! enter through `wake_sim_node::fleet_view`).

use std::time::Instant;

use fleet::FleetFile;
use fleet::{Pose, PoseError};
use model::config::NeighbourSpeed;
use model::{
    fields_at, leader_of, order_seen, perceive, step_perceived, step_with_sources, AgentModel,
    AgentState, ConstraintForm, ControlError, ControllerParams, Fields, Scratch, StepOutput,
    SwitchState, VOrder,
};
use node_kit::fleet_view::{FleetView, PoseVerdict};
use node_kit::pacing::{RateCap, RATE_HEADROOM};
use node_kit::WallTime;

/// Where the fields of a step came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldSource {
    /// The latest `/<id>/wake` from wake_sim_node, fresh.
    WakeTopic,
    /// Computed here with `fields_at` from the neighbour poses (wake missing or stale).
    Local,
}

/// A wake field as received on `/<id>/wake` (model plane).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WakeInput {
    /// W, M, gradients, ∂/∂t, contributors (`strongest` is ignored: the leader is named from
    /// the poses).
    pub fields: Fields,
}

/// Why a wake field was not taken.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum WakeRejected {
    #[error("wake field has a non-finite value")]
    NonFinite,
    /// Addressed to another drone (a field published on the wrong topic); ignored silently.
    #[error("wake field for another drone")]
    OtherDrone,
}

/// One step's decision, ready for `/<id>/cmd_vel` and `/<id>/controller_status`.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlOutput {
    /// The model's full output (command: v m/s model plane, ω rad/s CCW+).
    pub step: StepOutput,
    /// Name of the neighbour whose wake helps most (from the poses), if any helps.
    pub leader: Option<String>,
    /// Fresh neighbours considered.
    pub neighbours: u32,
    pub field_source: FieldSource,
    /// Wall-clock time of `step_with_sources`, µs (informational; not part of the decision).
    pub solve_time_us: f64,
}

/// What a tick produced.
#[derive(Debug, Clone, PartialEq)]
pub enum TickOutput {
    Command(Box<ControlOutput>),
    /// Nothing to publish; the bridge's watchdog hovers the drone (a fixed-wing unicycle
    /// cannot be told to stop, so no zero-speed command is ever sent).
    Silent(SilentReason),
}

/// Why nothing was published.
#[derive(Debug, Clone, PartialEq)]
pub enum SilentReason {
    /// No pose of this drone yet.
    NoOwnPose,
    /// Own pose older than the pose timeout.
    OwnPoseStale { age_s: f64 },
    /// The controller refused the input (cannot happen with checked poses/wakes; kept total).
    Control(ControlError),
}

/// The controller of drone `id`.
#[derive(Debug, Clone)]
pub struct AnseroidLogic {
    id: String,
    view: FleetView,
    model: AgentModel,
    ctrl: ControllerParams,
    rule: NeighbourSpeed,
    dt: f64,
    wake: Option<(WallTime, Fields)>,
    wake_timeout_s: f64,
    last_source: Option<FieldSource>,
    silent: bool,
    warn: RateCap<WallTime>,
    wake_rejected: u64,
    /// The last commanded speed (m/s) and when: the speed `accel_max` slews from.
    last_cmd: Option<(WallTime, f64)>,
    /// The leader-switch clock (`controller.leader_switch`) and when it last ran.
    switch: SwitchState,
    switch_at: Option<WallTime>,
    /// Under seat seeking: the V order of the last step and the neighbours it was over (its
    /// seats are kept unless another drone is clearly nearer), and its buffers.
    order: Option<(Vec<String>, VOrder)>,
    scratch: Scratch,
}

impl AnseroidLogic {
    /// `dt` is the control period (s); a wake field older than `wake_timeout_s` (receiver clock)
    /// is stale.
    pub fn new(
        id: &str,
        view: FleetView,
        model: AgentModel,
        ctrl: ControllerParams,
        rule: NeighbourSpeed,
        dt: f64,
        wake_timeout_s: f64,
    ) -> Self {
        Self {
            id: id.to_string(),
            view,
            model,
            ctrl,
            rule,
            dt,
            wake: None,
            wake_timeout_s,
            last_source: None,
            silent: false,
            warn: RateCap::new(1.0, 1),
            wake_rejected: 0,
            last_cmd: None,
            switch: SwitchState::default(),
            switch_at: None,
            order: None,
            scratch: Scratch::default(),
        }
    }

    /// The controller of `id` in `fleet` (fleet model and controller, dt = 1/rate, wake timeout =
    /// pose timeout). An id the fleet file does not list gets the fleet's default params.
    pub fn from_fleet(fleet: &FleetFile, id: &str) -> Self {
        Self::new(
            id,
            FleetView::for_fleet(fleet),
            fleet.model,
            fleet.controller,
            fleet.controller_config.neighbour_speed,
            fleet.dt(),
            fleet.fleet.pose_timeout_s,
        )
    }

    pub fn id(&self) -> &str {
        &self.id
    }

    pub fn view(&self) -> &FleetView {
        &self.view
    }

    /// Wake fields rejected so far (non-finite).
    pub fn wake_rejected(&self) -> u64 {
        self.wake_rejected
    }

    /// The bridge's model frame (`/anseroids/model_frame`): the poses after it convert
    /// through it (see [`FleetView::set_frame_motion`]).
    pub fn on_frame_motion(&mut self, m: fleet::FrameMotion<WallTime>) {
        self.view.set_frame_motion(m);
    }

    /// One pose message of drone `id` (header stamp `stamp`) received at `now`: the pose, or
    /// why it held none.
    pub fn on_pose_msg(
        &mut self,
        id: &str,
        stamp: WallTime,
        pose: Result<Pose, PoseError>,
        publisher: Option<&str>,
        now: WallTime,
    ) -> PoseVerdict {
        self.view.on_pose_msg(id, stamp, pose, publisher, now)
    }

    /// One pose of any drone (own or neighbour); see [`FleetView::on_pose`].
    pub fn on_pose(&mut self, id: &str, stamp: WallTime, pose: Pose, now: WallTime) -> PoseVerdict {
        self.view.on_pose(id, stamp, pose, now)
    }

    /// A wake field as it arrives on `/<id>/wake`: `agent_id` names the drone it was computed
    /// for (empty: unnamed, taken as this drone's).
    pub fn on_wake_msg(
        &mut self,
        agent_id: &str,
        w: WakeInput,
        now: WallTime,
    ) -> Result<(), WakeRejected> {
        if !agent_id.is_empty() && agent_id != self.id {
            return Err(WakeRejected::OtherDrone);
        }
        self.on_wake(w, now)
    }

    /// The latest wake field of this drone, received at `now`.
    pub fn on_wake(&mut self, w: WakeInput, now: WallTime) -> Result<(), WakeRejected> {
        let f = &w.fields;
        let all_finite = [
            f.w, f.m, f.grad_w.x, f.grad_w.y, f.grad_m.x, f.grad_m.y, f.dw_dt, f.dm_dt,
        ]
        .iter()
        .all(|v| v.is_finite());
        if !all_finite {
            self.wake_rejected += 1;
            if self.warn.try_acquire("wake", now) {
                tracing::warn!(
                    drone = %self.id,
                    rejected_so_far = self.wake_rejected,
                    "non-finite wake field dropped"
                );
            }
            return Err(WakeRejected::NonFinite);
        }
        self.wake = Some((
            now,
            Fields {
                strongest: None,
                ..w.fields
            },
        ));
        Ok(())
    }

    /// The own state the controller uses at `now`: latest pose, and as speed the estimate from
    /// the poses (v_iso until two poses are held) — or, when the drone has an `accel_max`, its
    /// last command of the past 0.5 s: the bound limits how fast the *command* may change, and
    /// the pose estimate lags it by the velocity loop's time constant. `None` if the own pose
    /// is missing or stale.
    pub fn own_state(&self, now: WallTime) -> Option<AgentState> {
        let s = self.view.state(&self.id, now)?;
        let commanded = self
            .last_cmd
            .filter(|(t, _)| self.model.params.limits.accel_max.is_some() && now - *t <= 0.5)
            .map(|(_, v)| v);
        Some(AgentState {
            pos: s.pos,
            theta: s.theta,
            v: commanded.unwrap_or(s.speed.unwrap_or(self.model.v_iso)),
        })
    }

    /// One control step at `now`.
    pub fn tick(&mut self, now: WallTime) -> TickOutput {
        self.view.update_freshness(now);
        let Some(own) = self.own_state(now) else {
            let reason = match self.view.tracker(&self.id) {
                Some(t) => SilentReason::OwnPoseStale {
                    age_s: now - t.last_recv(),
                },
                None => SilentReason::NoOwnPose,
            };
            // evaluate both: the limiter must register the first warning too
            let allowed = self.warn.try_acquire("own_pose", now);
            if !self.silent || allowed {
                tracing::warn!(
                    drone = %self.id,
                    ?reason,
                    "own pose missing or stale: publishing nothing (the bridge watchdog hovers the drone)"
                );
                self.silent = true;
            }
            return TickOutput::Silent(reason);
        };
        if self.silent {
            tracing::info!(drone = %self.id, "own pose fresh: controlling");
            self.silent = false;
        }
        let (ids, sources) = self
            .view
            .sources_except(&self.id, now, &self.model, self.rule);
        let fresh_wake = self
            .wake
            .filter(|(t, _)| now - *t <= self.wake_timeout_s)
            .map(|(_, f)| f);
        // The next-state constraint differences E(p⁺, t + τ) and E(p, t): both must come
        // from the same sources, so it always takes the local fields.
        let next_state = self.ctrl.constraint == ConstraintForm::NextState;
        let fresh_wake = fresh_wake.filter(|_| !next_state);
        let source = match fresh_wake {
            Some(_) => FieldSource::WakeTopic,
            None => FieldSource::Local,
        };
        if self.last_source != Some(source) {
            match source {
                FieldSource::Local if next_state => tracing::info!(
                    drone = %self.id,
                    "constraint next_state: the fields come from the neighbour poses"
                ),
                FieldSource::Local => tracing::warn!(
                    drone = %self.id,
                    "wake field missing or stale: computing the fields from the neighbour poses"
                ),
                FieldSource::WakeTopic => {
                    tracing::info!(drone = %self.id, "using the wake field from /wake")
                }
            }
            self.last_source = Some(source);
        }
        let t0 = Instant::now();
        // The one controller (seat seeking, separation rows) steps from what the drone sees;
        // a file that turns both off flies the paper's step on the fields.
        let one = self.ctrl.seat_seeking.is_some() || self.ctrl.separation.is_some();
        let (result, pred) = if one && !next_state {
            // The last order is a hint only over the same neighbours, in the same order.
            let same_ids = self.order.as_ref().is_some_and(|(prev, _)| *prev == ids);
            let previous = self.order.as_ref().filter(|_| same_ids).map(|(_, o)| o);
            let order = self.ctrl.seat_seeking.map(|ss| {
                order_seen(
                    &ss,
                    &self.ctrl,
                    &self.model,
                    &own,
                    &sources,
                    previous,
                    &mut self.scratch,
                )
            });
            let mut seen = perceive(&self.model, &self.ctrl, &own, &sources, order.as_ref());
            // The drag law reads the wake node's field when it is fresh (the synthetic sensor);
            // otherwise the fields perceive computed from the same poses.
            if let Some(f) = fresh_wake {
                seen.fields = f;
            }
            // order index 0 is this drone, 1 + k is ids[k]
            let pred = order
                .as_ref()
                .and_then(|o| o.pred.first().copied().flatten())
                .and_then(|p| ids.get(p.checked_sub(1)?).cloned());
            // keep the neighbour list it was over, copied only when it changed
            self.order = match (order, self.order.take()) {
                (Some(o), Some((prev, _))) if same_ids => Some((prev, o)),
                (Some(o), _) => Some((ids.clone(), o)),
                (None, _) => None,
            };
            (
                step_perceived(&self.model, &self.ctrl, &own, &seen.sensed(), self.dt),
                pred,
            )
        } else {
            // the wake node's field, or the same from the neighbour poses when it is silent
            let fields =
                fresh_wake.unwrap_or_else(|| fields_at(&own.pos, self.model.b(), &sources));
            (
                step_with_sources(&self.model, &self.ctrl, &own, &fields, &sources, self.dt),
                None,
            )
        };
        let solve_time_us = t0.elapsed().as_secs_f64() * 1e6;
        let result = result.map(|step| self.leader_switch(step, &own, &sources, now));
        if let Ok(step) = &result {
            self.last_cmd = Some((now, step.command.v));
        }
        match result {
            Ok(step) => TickOutput::Command(Box::new(ControlOutput {
                step,
                // Under seat seeking the leader is the predecessor whose seat it takes.
                leader: pred.or_else(|| {
                    leader_of(&own.pos, self.model.b(), &sources)
                        .and_then(|(i, _)| ids.get(i))
                        .cloned()
                }),
                neighbours: ids.len() as u32,
                field_source: source,
                solve_time_us,
            })),
            Err(e) => {
                if self.warn.try_acquire("control", now) {
                    tracing::warn!(drone = %self.id, error = %e, "controller refused the input");
                }
                TickOutput::Silent(SilentReason::Control(e))
            }
        }
    }
}

impl AnseroidLogic {
    /// The step's command under `controller.leader_switch` (the plan as it is without one),
    /// the rule's clock advanced by the time since its last step (the first: one period;
    /// at most 1 s, so a stall does not count as leading).
    fn leader_switch(
        &mut self,
        mut step: StepOutput,
        own: &AgentState,
        others: &[model::Source],
        now: WallTime,
    ) -> StepOutput {
        let Some(ls) = self.ctrl.leader_switch else {
            return step;
        };
        let dt = self
            .switch_at
            .map_or(self.dt, |t| (now - t).clamp(0.0, 1.0));
        self.switch_at = Some(now);
        let theta_g = self.ctrl.theta_g;
        let around = ls.surroundings(own.pos, theta_g, others.iter().map(|s| s.pos));
        let (yields, yielding) = (self.switch.yields, self.switch.yielding_s.is_some());
        step.command = ls.steer(
            &mut self.switch,
            &self.model,
            own,
            step.command,
            step.e,
            theta_g,
            dt,
            &around,
        );
        if self.switch.yields > yields {
            tracing::info!(
                drone = %self.id,
                yields = self.switch.yields,
                peel_off = ls.peel_off.is_some(),
                "leader switch: leaving the front"
            );
        } else if yielding && self.switch.yielding_s.is_none() {
            tracing::info!(drone = %self.id, "leader switch: back under the controller");
        }
        step
    }

    /// The leader-switch clock (idle without `controller.leader_switch`).
    pub fn switch_state(&self) -> &SwitchState {
        &self.switch
    }
}

/// What made the controller step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trigger {
    /// A new `/<id>/wake` (computed by the wake node from the newest poses).
    Wake,
    /// A new own pose while no wake field arrives (the fields are then computed here).
    OwnPose,
    /// The fallback deadline: no trigger for a while (keeps timeouts and silence decisions
    /// running when inputs stop).
    Deadline,
}

/// Whether the neighbours' poses are read after the command of this step is out (a step on a
/// fresh wake field needs only the own pose and the field) rather than before it.
pub fn neighbours_after_command(step: Option<(Trigger, WallTime)>) -> bool {
    matches!(step, Some((Trigger::Wake, _)))
}

/// How many control periods after the last wake field the next one is waited for before the
/// fallback deadline steps without it (a late field then still triggers its own step).
pub const WAKE_WAIT_PERIODS: f64 = 2.0;
/// Steps allowed back to back by the rate cap (see [`node_kit::pacing::RateCap`]).
pub const STEP_BURST: u32 = 2;

/// When the event-driven controller steps (times on the wall clock).
///
/// - A new wake field triggers a step at once: it was computed from the newest poses, so acting
///   on it gives the shortest pose → command path.
/// - A new own pose triggers a step only while the wake stream is silent (no field within
///   [`WAKE_WAIT_PERIODS`]): otherwise the field computed from that pose is on its way, and
///   stepping now would only double the command rate.
/// - Triggered steps are capped at the control rate × [`RATE_HEADROOM`] per [`RateCap`]
///   (bursts of [`STEP_BURST`]); a capped trigger is held until the cap allows it, never
///   dropped.
/// - Read order: on a fresh field the command depends on the own pose and the field alone, so
///   the neighbours' poses (leader, neighbour count, the fallback fields) are read after the
///   command is out ([`neighbours_after_command`]); any other step uses them, so they come
///   first.
/// - Fallback: with no step for one period (and no field expected: `WAKE_WAIT_PERIODS` after
///   the last one), the deadline steps anyway, so a missing wake or pose still gives commands
///   from the local fields, or the silence and timeouts of [`AnseroidLogic::tick`], at the
///   control rate, as the fixed tick did.
#[derive(Debug, Clone)]
pub struct StepSchedule {
    period_s: f64,
    cap: RateCap<WallTime>,
    last_step: WallTime,
    last_wake: WallTime,
    pending: Option<(Trigger, WallTime)>,
}

impl StepSchedule {
    /// Control rate `rate_hz` (> 0; the fleet file validates it).
    pub fn new(rate_hz: f64) -> Self {
        let cap = RateCap::new(rate_hz * RATE_HEADROOM, STEP_BURST);
        Self {
            period_s: 1.0 / rate_hz.max(1e-3),
            cap,
            last_step: WallTime(f64::NEG_INFINITY),
            last_wake: WallTime(f64::NEG_INFINITY),
            pending: None,
        }
    }

    /// Whether a wake field arrived within [`WAKE_WAIT_PERIODS`] before `now`.
    pub fn wake_live(&self, now: WallTime) -> bool {
        now - self.last_wake <= WAKE_WAIT_PERIODS * self.period_s
    }

    /// A new (accepted) wake field of this drone arrived at `arrival`.
    pub fn on_wake(&mut self, arrival: WallTime) {
        self.last_wake = self.last_wake.max(arrival);
        self.pending = Some((Trigger::Wake, arrival));
    }

    /// A new (accepted) own pose arrived at `arrival`.
    pub fn on_own_pose(&mut self, arrival: WallTime) {
        if self.wake_live(arrival) {
            return;
        }
        match self.pending {
            Some((Trigger::Wake, _)) => {}
            _ => self.pending = Some((Trigger::OwnPose, arrival)),
        }
    }

    /// The fallback deadline: one period after the last step, but not before a wake field
    /// stops being expected.
    pub fn deadline(&self) -> WallTime {
        (self.last_step + self.period_s).max(self.last_wake + WAKE_WAIT_PERIODS * self.period_s)
    }

    /// Earliest time [`StepSchedule::poll`] steps without new input.
    pub fn next_event(&self) -> WallTime {
        let held = self
            .pending
            .map_or(WallTime(f64::INFINITY), |_| self.cap.next_allowed(""));
        held.min(self.deadline())
    }

    /// Whether to step at `now`: the trigger and the time it arrived (for a deadline, the
    /// deadline itself). A step clears what is pending (the step reflects every input so far).
    pub fn poll(&mut self, now: WallTime) -> Option<(Trigger, WallTime)> {
        let step = match self.pending {
            Some((trigger, at)) if self.cap.try_acquire("", now) => Some((trigger, at)),
            _ => {
                let d = self.deadline();
                (now >= d).then(|| (Trigger::Deadline, if d.is_finite() { d } else { now }))
            }
        };
        if step.is_some() {
            self.pending = None;
            self.last_step = now;
        }
        step
    }
}

#[cfg(test)]
mod tests;
