//! Leader switching (the paper's future work): a decentralised rule by which an agent that
//! has flown without upwash (E ≈ 0, it leads) for a stated time drops back, so that another
//! takes the front and the cost of leading is shared.
//!
//! The rule reads only the agent's own cost E, its own W_seat and its own clock:
//! - *leading*: E > −`lead_below`·W_seat (next to no upwash); the time spent so, unbroken,
//!   is counted;
//! - after `after_s` of it the agent *yields*: it flies at `yield_speed`·v*₀ (its turn rate
//!   still the controller's, so it keeps the heading band), letting the followers, which fly
//!   near their own v* in upwash, pass it;
//! - it stops yielding once it has found a seat, E ≤ −`seated_above`·W_seat, or after
//!   `max_yield_s`, and flies on under the constraint-driven controller as before.
//!
//! With `peel_off` the yield is a manoeuvre instead, as a goose leaves the point of a V,
//! steered by the others' poses (which the agent receives for its controller anyway):
//! - an agent counts as leading only with nobody ahead of it as well;
//! - it *steps out*: at `out_speed`·v*₀, turning to θ_g ± `heading` (beyond ε, so followers
//!   held to the heading band cannot turn with it), toward the side with fewer agents, until
//!   it is `side_m` outside the outermost agent on that side; the followers lose its wake
//!   and re-form behind a new front, as after a removal;
//! - it *drops back*: on θ_g at `yield_speed`·v*₀, in a lane far enough out that no free
//!   follower takes a seat behind it, until it is `behind_m` behind the rearmost agent;
//! - it *steps in* to the seat behind the outermost agent on its side (μ behind it, the
//!   seat's lateral offset outside it) and flies on under the controller once within
//!   `join_m` of it;
//! - a free agent that is not yielding (at the front, or without upwash) turns back to θ_g:
//!   the followers that tracked the leaver's wake to the edge of the heading band would
//!   otherwise keep that heading, and the flock would split.
//!
//! Nothing else changes: no messages, no roles, no knowledge of the flock's size or shape.
//! Off by default (`controller.leader_switch` absent).

use super::{AgentModel, AgentState, Command};
use crate::ModelError;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// `controller.leader_switch` in a scenario file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LeaderSwitch {
    /// Time flown leading (E ≈ 0) before the agent yields, s (> 0).
    pub after_s: f64,
    /// Speed while yielding, as a fraction of the isolated v*₀, in (0, 1).
    #[serde(default = "default_yield_speed")]
    pub yield_speed: f64,
    /// "E ≈ 0": E above −this·W_seat, in (0, 1).
    #[serde(default = "default_lead_below")]
    pub lead_below: f64,
    /// A yielding agent has found a seat once E ≤ −this·W_seat, in [`lead_below`, 2].
    ///
    /// [`lead_below`]: LeaderSwitch::lead_below
    #[serde(default = "default_seated_above")]
    pub seated_above: f64,
    /// Longest yield, s (> 0): a yielding agent that finds no seat flies on.
    #[serde(default = "default_max_yield_s")]
    pub max_yield_s: f64,
    /// Heading offset from θ_g while yielding, rad (positive: to the left), within the
    /// heading band ±ε; 0 (default): the controller's turn rate. A side step takes the
    /// yielding agent out of its followers' reference: slowing alone, they slow with it.
    #[serde(default)]
    pub yield_heading: f64,
    /// The followers' side of the rule: an agent that is not yielding never flies slower
    /// than this fraction of its v*₀ (within its speed range), in [0, 1); 0 (default): no
    /// floor. With a floor above `yield_speed` the followers stop holding the seat behind a
    /// yielding leader and pass it.
    #[serde(default)]
    pub hold_floor: f64,
    /// The yield as a manoeuvre out of the V and back along its outside (see the module
    /// docs); None (default): the agent slows where it is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peel_off: Option<PeelOff>,
}

/// `controller.leader_switch.peel_off`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PeelOff {
    /// Heading offset from θ_g while stepping out, rad, in (0, π/2).
    #[serde(default = "default_peel_heading")]
    pub heading: f64,
    /// Speed while stepping out, as a multiple of v*₀, in [1, 10] (within the speed range):
    /// out of the followers' reach before they can track the wake sideways.
    #[serde(default = "default_out_speed")]
    pub out_speed: f64,
    /// Lateral clearance outside the outermost agent on the chosen side that ends the step
    /// out, m (> `join_m`): the lane it drops back in, where a free follower finds no seat.
    #[serde(default = "default_side_m")]
    pub side_m: f64,
    /// Distance behind the rearmost agent that ends the drop back, m (> 0).
    #[serde(default = "default_behind_m")]
    pub behind_m: f64,
    /// Largest heading offset toward the seat while stepping in, rad, in (0, π/2).
    #[serde(default = "default_in_heading")]
    pub in_heading: f64,
    /// Distance from the seat behind the outermost agent on its side at which the step in,
    /// and the yield, end, m (> 0): from there the controller holds the seat.
    #[serde(default = "default_join_m")]
    pub join_m: f64,
}

impl Default for PeelOff {
    /// The settings `peel_off: {}` gives (those of `config/studies/leader_switch.yaml`).
    fn default() -> Self {
        Self {
            heading: default_peel_heading(),
            out_speed: default_out_speed(),
            side_m: default_side_m(),
            behind_m: default_behind_m(),
            in_heading: default_in_heading(),
            join_m: default_join_m(),
        }
    }
}

fn default_peel_heading() -> f64 {
    0.8
}
fn default_out_speed() -> f64 {
    1.2
}
fn default_side_m() -> f64 {
    0.8
}
fn default_behind_m() -> f64 {
    0.8
}
fn default_in_heading() -> f64 {
    0.2
}
fn default_join_m() -> f64 {
    0.4
}

/// An agent within this of another's line of flight is on neither side of it, m.
pub const LEVEL_M: f64 = 1e-3;

/// Where the other agents are, seen from one agent in θ_g's frame (x along θ_g, y to its
/// left), m; the extremes are ∓∞ with no other agent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surroundings {
    /// Largest x of another agent: > 0 when somebody is ahead.
    pub front_m: f64,
    /// Smallest x of another agent: > 0 when everybody is ahead.
    pub rear_m: f64,
    /// Largest y of another agent (the outermost to the left).
    pub left_m: f64,
    /// Smallest y of another agent (the outermost to the right).
    pub right_m: f64,
    /// x of the outermost agent to the left and to the right.
    pub left_x: f64,
    pub right_x: f64,
    /// Agents with y > `LEVEL_M` and with y < −`LEVEL_M`.
    pub n_left: u32,
    pub n_right: u32,
}

impl Surroundings {
    pub const ALONE: Surroundings = Surroundings {
        front_m: f64::NEG_INFINITY,
        rear_m: f64::INFINITY,
        left_m: f64::NEG_INFINITY,
        right_m: f64::INFINITY,
        left_x: 0.0,
        right_x: 0.0,
        n_left: 0,
        n_right: 0,
    };

    /// The others at world positions `others` (m) seen from `me` (m) flying toward θ_g (rad).
    pub fn of(
        me: Vector2<f64>,
        theta_g: f64,
        others: impl IntoIterator<Item = Vector2<f64>>,
    ) -> Self {
        let (s, c) = theta_g.sin_cos();
        let mut out = Self::ALONE;
        for p in others {
            let d = p - me;
            let (x, y) = (c * d.x + s * d.y, -s * d.x + c * d.y);
            out.front_m = out.front_m.max(x);
            out.rear_m = out.rear_m.min(x);
            if y > out.left_m {
                (out.left_m, out.left_x) = (y, x);
            }
            if y < out.right_m {
                (out.right_m, out.right_x) = (y, x);
            }
            out.n_left += u32::from(y > LEVEL_M);
            out.n_right += u32::from(y < -LEVEL_M);
        }
        out
    }

    /// The side to peel off to: +1 (left) or −1 (right); the one with fewer agents, then the
    /// narrower, then the left.
    fn peel_side(&self) -> f64 {
        if self.n_left != self.n_right {
            return if self.n_left < self.n_right {
                1.0
            } else {
                -1.0
            };
        }
        let (l, r) = (self.left_m.max(0.0), (-self.right_m).max(0.0));
        if r < l {
            -1.0
        } else {
            1.0
        }
    }
}

fn default_yield_speed() -> f64 {
    0.8
}
fn default_lead_below() -> f64 {
    0.1
}
fn default_seated_above() -> f64 {
    0.5
}
fn default_max_yield_s() -> f64 {
    20.0
}

/// Turn rate (rad/s) that closes the gap from `state`'s heading to `heading` (rad) with time
/// constant `tau_s`, within ±`omega_max`.
fn turn_rate(state: &AgentState, heading: f64, tau_s: f64, omega_max: f64) -> f64 {
    (super::wrap_angle(heading - state.theta) / tau_s).clamp(-omega_max, omega_max)
}

/// Longest `after_s` and `max_yield_s`, s: a day.
pub const MAX_SWITCH_S: f64 = 86_400.0;

/// Time constant of a yielding agent's turn to its `yield_heading`, s.
pub const YIELD_TURN_S: f64 = 1.0;

/// Gain of a stepping-in agent toward its seat, 1/m: relative speed (fraction of v*₀) per
/// metre of gap along θ_g, heading (rad) per metre across.
pub const SEAT_GAIN: f64 = 1.0;

/// Time constant of a free agent's turn back to θ_g under `peel_off`, s.
pub const RECENTRE_S: f64 = 5.0;

/// One agent's clock for [`LeaderSwitch`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SwitchState {
    /// Unbroken time flown leading, s.
    pub leading_s: f64,
    /// Time yielding so far, s (None: not yielding).
    pub yielding_s: Option<f64>,
    /// Yields started so far.
    pub yields: u32,
    /// The peel-off under way, if any.
    pub peel: Option<Peel>,
}

/// A peel-off under way: its side, +1 left or −1 right, and its phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peel {
    pub side: f64,
    pub phase: PeelPhase,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PeelPhase {
    /// Out to `side_m` beyond the flock.
    Out,
    /// Back to `behind_m` behind it.
    Back,
    /// In to within `join_m` of the seat at the end of its arm.
    In,
}

impl Peel {
    /// How far outside the outermost agent on its side the peeling agent is, m.
    fn outside_m(&self, around: &Surroundings) -> f64 {
        if self.side > 0.0 {
            -around.left_m
        } else {
            around.right_m
        }
    }

    /// The seat behind the outermost agent on its side (μ behind it, `seat_y` outside it),
    /// relative to the peeling agent in θ_g's frame, m.
    fn seat(&self, around: &Surroundings, mu: f64, seat_y: f64) -> (f64, f64) {
        if self.side > 0.0 {
            (around.left_x - mu, around.left_m + seat_y)
        } else {
            (around.right_x - mu, around.right_m - seat_y)
        }
    }
}

impl LeaderSwitch {
    pub fn validate(&self) -> Result<(), ModelError> {
        let in_open = |v: f64, lo: f64, hi: f64| v.is_finite() && v > lo && v < hi;
        if !in_open(self.after_s, 0.0, MAX_SWITCH_S + 1e-9) {
            return Err(ModelError::invalid(
                "leader_switch.after_s",
                self.after_s,
                "must be finite, > 0 and <= 86400 s",
            ));
        }
        if !in_open(self.max_yield_s, 0.0, MAX_SWITCH_S + 1e-9) {
            return Err(ModelError::invalid(
                "leader_switch.max_yield_s",
                self.max_yield_s,
                "must be finite, > 0 and <= 86400 s",
            ));
        }
        if !in_open(self.yield_speed, 0.0, 1.0) {
            return Err(ModelError::invalid(
                "leader_switch.yield_speed",
                self.yield_speed,
                "must be in (0, 1)",
            ));
        }
        if !in_open(self.lead_below, 0.0, 1.0) {
            return Err(ModelError::invalid(
                "leader_switch.lead_below",
                self.lead_below,
                "must be in (0, 1)",
            ));
        }
        if !(self.yield_heading.is_finite() && self.yield_heading.abs() < std::f64::consts::PI) {
            return Err(ModelError::invalid(
                "leader_switch.yield_heading",
                self.yield_heading,
                "must be finite and in (-pi, pi)",
            ));
        }
        if !(self.hold_floor.is_finite() && (0.0..1.0).contains(&self.hold_floor)) {
            return Err(ModelError::invalid(
                "leader_switch.hold_floor",
                self.hold_floor,
                "must be in [0, 1)",
            ));
        }
        if let Some(p) = &self.peel_off {
            let half_pi = std::f64::consts::FRAC_PI_2;
            for (field, v, ok, why) in [
                (
                    "leader_switch.peel_off.heading",
                    p.heading,
                    p.heading > 0.0 && p.heading < half_pi,
                    "must be in (0, pi/2)",
                ),
                (
                    "leader_switch.peel_off.out_speed",
                    p.out_speed,
                    (1.0..=10.0).contains(&p.out_speed),
                    "must be in [1, 10]",
                ),
                (
                    "leader_switch.peel_off.in_heading",
                    p.in_heading,
                    p.in_heading > 0.0 && p.in_heading < half_pi,
                    "must be in (0, pi/2)",
                ),
                (
                    "leader_switch.peel_off.join_m",
                    p.join_m,
                    p.join_m > 0.0 && p.join_m < 1e3,
                    "must be in (0, 1000) m",
                ),
                (
                    "leader_switch.peel_off.side_m",
                    p.side_m,
                    p.side_m > p.join_m && p.side_m < 1e3,
                    "must be > join_m and < 1000 m",
                ),
                (
                    "leader_switch.peel_off.behind_m",
                    p.behind_m,
                    p.behind_m > 0.0 && p.behind_m < 1e3,
                    "must be in (0, 1000) m",
                ),
            ] {
                if !(v.is_finite() && ok) {
                    return Err(ModelError::invalid(field, v, why));
                }
            }
        }
        if !(self.seated_above.is_finite()
            && self.seated_above >= self.lead_below
            && self.seated_above <= 2.0)
        {
            return Err(ModelError::invalid(
                "leader_switch.seated_above",
                self.seated_above,
                "must be finite, >= lead_below and <= 2",
            ));
        }
        Ok(())
    }

    /// Advances the clock by one step of `dt` (s) at cost `e` (m²/s) for an agent whose seat
    /// is worth `w_seat` (m²/s) and lies at `seat` = (μ behind, `seat_y` beside) its leader
    /// (m), with the others `around` it (both read only with `peel_off`); true while the
    /// agent yields this step.
    pub fn update(
        &self,
        st: &mut SwitchState,
        e: f64,
        (w_seat, seat): (f64, (f64, f64)),
        dt: f64,
        around: &Surroundings,
    ) -> bool {
        if let Some(y) = st.yielding_s {
            let y = y + dt;
            let done = match (&self.peel_off, &mut st.peel) {
                (Some(p), Some(peel)) => {
                    let out = peel.outside_m(around);
                    match peel.phase {
                        PeelPhase::Out if out >= p.side_m => peel.phase = PeelPhase::Back,
                        PeelPhase::Back if around.rear_m >= p.behind_m => {
                            peel.phase = PeelPhase::In
                        }
                        _ => {}
                    }
                    let (sx, sy) = peel.seat(around, seat.0, seat.1);
                    peel.phase == PeelPhase::In && sx.hypot(sy) <= p.join_m
                }
                _ => -e >= self.seated_above * w_seat,
            };
            if done || y >= self.max_yield_s {
                st.yielding_s = None;
                st.leading_s = 0.0;
                st.peel = None;
                return false;
            }
            st.yielding_s = Some(y);
            return true;
        }
        let ahead = self.peel_off.is_some() && around.front_m > 0.0;
        if -e < self.lead_below * w_seat && !ahead {
            st.leading_s += dt;
        } else {
            st.leading_s = 0.0;
        }
        if st.leading_s >= self.after_s {
            st.leading_s = 0.0;
            st.yielding_s = Some(0.0);
            st.yields += 1;
            if self.peel_off.is_some() {
                st.peel = Some(Peel {
                    side: around.peel_side(),
                    phase: PeelPhase::Out,
                });
            }
            return true;
        }
        false
    }

    /// A yielding agent's command: the yield speed within the agent's speed range for the
    /// step (bounds and acceleration); the controller's turn rate, or with a
    /// `yield_heading` a turn toward θ_g + `yield_heading` at 1/`YIELD_TURN_S` of the
    /// heading error, within ±ω_max.
    ///
    /// A peel-off steps out toward θ_g ± `heading` at `out_speed`·v*₀, drops back on θ_g at
    /// `yield_speed`·v*₀ and steps in toward the seat at the end of its arm (speed and
    /// heading offset proportional to the gap, `SEAT_GAIN`; the offset within
    /// ±`in_heading`, the speed within 0.5–`out_speed` v*₀).
    #[allow(clippy::too_many_arguments)]
    pub fn yield_command(
        &self,
        model: &AgentModel,
        state: &AgentState,
        st: &SwitchState,
        planned: Command,
        theta_g: f64,
        dt: f64,
        around: &Surroundings,
    ) -> Command {
        let limits = &model.params.limits;
        let (lo, hi) = limits.speed_range(state.v, dt);
        let turn_to = |heading: f64| turn_rate(state, heading, YIELD_TURN_S, limits.omega_max);
        if let (Some(p), Some(peel)) = (&self.peel_off, &st.peel) {
            let (v, heading) = match peel.phase {
                PeelPhase::Out => (p.out_speed * model.v_iso, peel.side * p.heading),
                PeelPhase::Back => (self.yield_speed * model.v_iso, 0.0),
                PeelPhase::In => {
                    // Toward the seat: closing the gap along θ_g at SEAT_GAIN, and across it
                    // at up to in_heading.
                    let (sx, sy) = peel.seat(around, model.wake.params.mu, model.seat_y);
                    let v = model.v_iso * (1.0 + SEAT_GAIN * sx).clamp(0.5, p.out_speed);
                    (v, (SEAT_GAIN * sy).clamp(-p.in_heading, p.in_heading))
                }
            };
            return Command {
                v: v.clamp(lo, hi),
                omega: turn_to(theta_g + heading),
            };
        }
        let omega = if self.yield_heading == 0.0 {
            planned.omega
        } else {
            turn_to(theta_g + self.yield_heading)
        };
        Command {
            v: (self.yield_speed * model.v_iso).clamp(lo, hi),
            omega,
        }
    }
}

impl LeaderSwitch {
    /// What the rule reads of the others at world positions `others` (m), seen from `me`
    /// (m) flying toward θ_g (rad): [`Surroundings::of`] with `peel_off`, else nothing (the
    /// other rules read only the agent's own E).
    pub fn surroundings(
        &self,
        me: Vector2<f64>,
        theta_g: f64,
        others: impl IntoIterator<Item = Vector2<f64>>,
    ) -> Surroundings {
        match self.peel_off {
            Some(_) => Surroundings::of(me, theta_g, others),
            None => Surroundings::ALONE,
        }
    }

    /// The rule around one step of the controller: advances `st` by `dt` (s) and returns the
    /// command to fly instead of the controller's `planned` one (at cost `e`, m²/s): the
    /// yield's while yielding, else the plan turned back to θ_g when free (`peel_off`) and
    /// held to the followers' floor (`hold_floor`).
    #[allow(clippy::too_many_arguments)]
    pub fn steer(
        &self,
        st: &mut SwitchState,
        model: &AgentModel,
        state: &AgentState,
        planned: Command,
        e: f64,
        theta_g: f64,
        dt: f64,
        around: &Surroundings,
    ) -> Command {
        let seat = (model.w_seat, (model.wake.params.mu, model.seat_y));
        if self.update(st, e, seat, dt, around) {
            self.yield_command(model, state, st, planned, theta_g, dt, around)
        } else {
            let free = self.recentre_command(model, state, planned, theta_g, e, around);
            self.floor_command(model, state, free, dt)
        }
    }

    /// With `peel_off`, a free agent that is not yielding (at the front, or E above
    /// −`lead_below`·W_seat: no seat) turns back to θ_g at 1/[`RECENTRE_S`] of its heading
    /// error: followers that tracked a peeling leader's wake to the edge of the heading band
    /// would otherwise hold the flock there, or drift apart from it (without a seat an
    /// agent's cost does not depend on its heading). Otherwise the plan.
    pub fn recentre_command(
        &self,
        model: &AgentModel,
        state: &AgentState,
        planned: Command,
        theta_g: f64,
        e: f64,
        around: &Surroundings,
    ) -> Command {
        let free = around.front_m <= 0.0 || -e < self.lead_below * model.w_seat;
        if self.peel_off.is_none() || !free {
            return planned;
        }
        Command {
            v: planned.v,
            omega: turn_rate(state, theta_g, RECENTRE_S, model.params.limits.omega_max),
        }
    }

    /// A non-yielding agent's command under [`LeaderSwitch::hold_floor`]: the planned one,
    /// its speed raised to the floor (within the step's speed range).
    pub fn floor_command(
        &self,
        model: &AgentModel,
        state: &AgentState,
        planned: Command,
        dt: f64,
    ) -> Command {
        if self.hold_floor == 0.0 {
            return planned;
        }
        let (lo, hi) = model.params.limits.speed_range(state.v, dt);
        let floor = (self.hold_floor * model.v_iso).clamp(lo, hi);
        Command {
            v: planned.v.max(floor),
            omega: planned.omega,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rule() -> LeaderSwitch {
        LeaderSwitch {
            after_s: 1.0,
            yield_speed: 0.8,
            lead_below: 0.1,
            seated_above: 0.5,
            max_yield_s: 5.0,
            yield_heading: 0.0,
            hold_floor: 0.0,
            peel_off: None,
        }
    }

    #[test]
    fn a_leader_yields_after_its_time_and_stops_on_finding_a_seat() {
        let (r, mut st, dt) = (rule(), SwitchState::default(), 0.1);
        // 0.95 s of E ≈ 0: still leading.
        for _ in 0..9 {
            assert!(!r.update(&mut st, -0.05, (1.0, (0.4, 0.4)), dt, &Surroundings::ALONE));
        }
        // Upwash for one step resets the clock.
        assert!(!r.update(&mut st, -0.3, (1.0, (0.4, 0.4)), dt, &Surroundings::ALONE));
        assert_eq!(st.leading_s, 0.0);
        let mut k = 0;
        while !r.update(&mut st, 0.0, (1.0, (0.4, 0.4)), dt, &Surroundings::ALONE) {
            k += 1;
            assert!(k < 20, "never yields");
        }
        assert!((9..=10).contains(&k), "yields after 1 s ({k} steps)");
        assert_eq!(st.yields, 1);
        // Little upwash: still yielding; a seat's worth: back to the controller.
        assert!(r.update(&mut st, -0.3, (1.0, (0.4, 0.4)), dt, &Surroundings::ALONE));
        assert!(!r.update(&mut st, -0.6, (1.0, (0.4, 0.4)), dt, &Surroundings::ALONE));
        assert_eq!(st.yielding_s, None);
    }

    #[test]
    fn a_yield_that_finds_no_seat_ends_after_its_longest_time() {
        let (r, mut st, dt) = (rule(), SwitchState::default(), 0.5);
        while !r.update(&mut st, 0.0, (1.0, (0.4, 0.4)), dt, &Surroundings::ALONE) {}
        let mut n = 0;
        while r.update(&mut st, 0.0, (1.0, (0.4, 0.4)), dt, &Surroundings::ALONE) {
            n += 1;
            assert!(n < 100);
        }
        assert_eq!(n, 9, "5 s of 0.5 s steps, the first counted at the start");
    }

    #[test]
    fn the_followers_floor_raises_a_slow_command_and_leaves_a_fast_one() {
        let m = crate::controller::tests::crazyswarm();
        let floor = LeaderSwitch {
            hold_floor: 0.9,
            ..rule()
        };
        let st = AgentState {
            pos: nalgebra::Vector2::zeros(),
            theta: 0.0,
            v: m.v_iso,
        };
        let slow = Command {
            v: 0.5 * m.v_iso,
            omega: 0.1,
        };
        let raised = floor.floor_command(&m, &st, slow, 0.01);
        let (lo, hi) = m.params.limits.speed_range(st.v, 0.01);
        assert!((raised.v - (0.9 * m.v_iso).clamp(lo, hi)).abs() < 1e-12);
        assert_eq!(raised.omega, 0.1);
        let fast = Command {
            v: m.v_iso,
            omega: 0.0,
        };
        assert_eq!(floor.floor_command(&m, &st, fast, 0.01), fast);
        // No floor: the plan as it was.
        assert_eq!(rule().floor_command(&m, &st, slow, 0.01), slow);
    }

    fn peel() -> LeaderSwitch {
        LeaderSwitch {
            peel_off: Some(PeelOff::default()),
            ..rule()
        }
    }

    /// Surroundings of an agent at the origin with the others at `at` (θ_g = 0: x ahead,
    /// y to the left).
    fn around(at: &[(f64, f64)]) -> Surroundings {
        Surroundings::of(
            Vector2::zeros(),
            0.0,
            at.iter().map(|&(x, y)| Vector2::new(x, y)),
        )
    }

    #[test]
    fn surroundings_are_read_in_the_goal_frame() {
        // θ_g = π/2 (north): an agent due north is ahead, one due west is to the left.
        let a = Surroundings::of(
            Vector2::zeros(),
            std::f64::consts::FRAC_PI_2,
            [Vector2::new(0.0, 2.0), Vector2::new(-1.0, 0.0)],
        );
        assert!((a.front_m - 2.0).abs() < 1e-12 && a.rear_m.abs() < 1e-12);
        assert!((a.left_m - 1.0).abs() < 1e-12 && a.left_x.abs() < 1e-12);
        assert_eq!((a.n_left, a.n_right), (1, 0));
        assert_eq!(
            Surroundings::of(Vector2::zeros(), 0.0, []),
            Surroundings::ALONE
        );
    }

    #[test]
    fn with_peel_off_an_agent_with_somebody_ahead_never_counts_as_leading() {
        let (r, mut st, dt) = (peel(), SwitchState::default(), 0.1);
        let behind_one = around(&[(0.5, 0.4)]);
        for _ in 0..50 {
            assert!(!r.update(&mut st, 0.0, (1.0, (0.4, 0.4)), dt, &behind_one));
        }
        assert_eq!(st.leading_s, 0.0);
        // The same agent at the front yields after its time, toward the emptier side.
        let front = around(&[(-0.5, 0.4), (-1.0, 0.8), (-0.5, -0.4)]);
        let mut k = 0;
        while !r.update(&mut st, 0.0, (1.0, (0.4, 0.4)), dt, &front) {
            k += 1;
            assert!(k < 20, "never yields");
        }
        let p = st.peel.expect("a peel-off");
        assert_eq!(
            (p.side, p.phase),
            (-1.0, PeelPhase::Out),
            "to the right, one agent there"
        );
    }

    #[test]
    fn a_peel_off_steps_out_drops_back_and_steps_in_to_the_seat_at_the_end_of_its_arm() {
        let (r, dt) = (peel(), 0.01);
        let m = crate::controller::tests::crazyswarm();
        let seat = (m.w_seat, (m.wake.params.mu, m.seat_y));
        let mut st = SwitchState {
            yielding_s: Some(0.0),
            yields: 1,
            peel: Some(Peel {
                side: 1.0,
                phase: PeelPhase::Out,
            }),
            ..SwitchState::default()
        };
        let me = AgentState {
            pos: Vector2::zeros(),
            theta: 0.0,
            v: m.v_iso,
        };
        let plan = Command {
            v: m.v_iso,
            omega: 0.0,
        };
        let cmd =
            |st: &SwitchState, a: &Surroundings| r.yield_command(&m, &me, st, plan, 0.0, dt, a);
        // Out: faster than v*₀ and turning left while the flock is within 1.5 m.
        let near = around(&[(-0.5, -0.4), (-1.0, -0.8)]);
        assert!(r.update(&mut st, 0.0, seat, dt, &near));
        let c = cmd(&st, &near);
        assert!(c.v > m.v_iso && c.omega > 0.0, "{c:?}");
        // Clear of the flock: back on θ_g at the yield speed.
        let clear = around(&[(-0.5, -1.6), (-1.0, -2.0)]);
        assert!(r.update(&mut st, 0.0, seat, dt, &clear));
        assert_eq!(st.peel.map(|p| p.phase), Some(PeelPhase::Back));
        assert!(cmd(&st, &clear).v < m.v_iso);
        // Behind everyone by 0.8 m: in, toward the seat behind the outermost agent (right
        // of it, down the flock's left side being to this agent's right).
        let past = around(&[(0.9, -1.6), (1.3, -2.0)]);
        assert!(r.update(&mut st, 0.0, seat, dt, &past));
        assert_eq!(st.peel.map(|p| p.phase), Some(PeelPhase::In));
        let c = cmd(&st, &past);
        assert!(
            c.omega < 0.0 && c.v > m.v_iso,
            "to the right and forward: {c:?}"
        );
        // At the seat (μ behind the outermost, seat_y outside it): the yield ends.
        let mu = m.wake.params.mu;
        let at_seat = around(&[(mu, -m.seat_y), (mu + 0.5, -m.seat_y - 0.4)]);
        assert!(!r.update(&mut st, 0.0, seat, dt, &at_seat));
        assert_eq!((st.peel, st.yielding_s), (None, None));
    }

    #[test]
    fn a_free_agent_turns_back_to_the_goal_heading_and_a_seated_one_keeps_its_plan() {
        let r = peel();
        let m = crate::controller::tests::crazyswarm();
        let st = AgentState {
            pos: Vector2::zeros(),
            theta: 0.2,
            v: m.v_iso,
        };
        let plan = Command {
            v: m.v_iso,
            omega: 0.05,
        };
        let alone = around(&[(-0.5, 0.4)]);
        let c = r.recentre_command(&m, &st, plan, 0.0, 0.0, &alone);
        assert!(c.omega < 0.0 && c.v == plan.v, "{c:?}");
        let seated = around(&[(0.5, 0.4)]);
        assert_eq!(
            r.recentre_command(&m, &st, plan, 0.0, -m.w_seat, &seated),
            plan
        );
        // Without peel_off nothing changes.
        assert_eq!(
            rule().recentre_command(&m, &st, plan, 0.0, 0.0, &alone),
            plan
        );
    }

    #[test]
    fn out_of_range_settings_name_their_field() {
        for (bad, field) in [
            (
                LeaderSwitch {
                    after_s: 0.0,
                    ..rule()
                },
                "leader_switch.after_s",
            ),
            (
                LeaderSwitch {
                    yield_speed: 1.0,
                    ..rule()
                },
                "leader_switch.yield_speed",
            ),
            (
                LeaderSwitch {
                    seated_above: 0.05,
                    ..rule()
                },
                "leader_switch.seated_above",
            ),
            (
                LeaderSwitch {
                    max_yield_s: f64::NAN,
                    ..rule()
                },
                "leader_switch.max_yield_s",
            ),
            (
                LeaderSwitch {
                    hold_floor: 1.0,
                    ..rule()
                },
                "leader_switch.hold_floor",
            ),
            (
                LeaderSwitch {
                    peel_off: Some(PeelOff {
                        side_m: 0.3,
                        ..PeelOff::default()
                    }),
                    ..rule()
                },
                "leader_switch.peel_off.side_m",
            ),
            (
                LeaderSwitch {
                    peel_off: Some(PeelOff {
                        out_speed: 0.5,
                        ..PeelOff::default()
                    }),
                    ..rule()
                },
                "leader_switch.peel_off.out_speed",
            ),
        ] {
            assert_eq!(bad.validate().map_err(|e| e.field), Err(field));
        }
        assert!(rule().validate().is_ok() && peel().validate().is_ok());
    }
}
