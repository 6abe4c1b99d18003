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
//! Nothing else changes: no messages, no roles, no knowledge of the flock's size or shape.
//! Off by default (`controller.leader_switch` absent).

use super::{AgentModel, AgentState, Command};
use crate::ModelError;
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

/// Longest `after_s` and `max_yield_s`, s: a day.
pub const MAX_SWITCH_S: f64 = 86_400.0;

/// Time constant of a yielding agent's turn to its `yield_heading`, s.
pub const YIELD_TURN_S: f64 = 1.0;

/// One agent's clock for [`LeaderSwitch`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SwitchState {
    /// Unbroken time flown leading, s.
    pub leading_s: f64,
    /// Time yielding so far, s (None: not yielding).
    pub yielding_s: Option<f64>,
    /// Yields started so far.
    pub yields: u32,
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
    /// is worth `w_seat` (m²/s); true while the agent yields this step.
    pub fn update(&self, st: &mut SwitchState, e: f64, w_seat: f64, dt: f64) -> bool {
        if let Some(y) = st.yielding_s {
            let y = y + dt;
            if -e >= self.seated_above * w_seat || y >= self.max_yield_s {
                st.yielding_s = None;
                st.leading_s = 0.0;
                return false;
            }
            st.yielding_s = Some(y);
            return true;
        }
        if -e < self.lead_below * w_seat {
            st.leading_s += dt;
        } else {
            st.leading_s = 0.0;
        }
        if st.leading_s >= self.after_s {
            st.leading_s = 0.0;
            st.yielding_s = Some(0.0);
            st.yields += 1;
            return true;
        }
        false
    }

    /// A yielding agent's command: the yield speed within the agent's speed range for the
    /// step (bounds and acceleration); the controller's turn rate, or with a
    /// `yield_heading` a turn toward θ_g + `yield_heading` at 1/[`YIELD_TURN_S`] of the
    /// heading error, within ±ω_max.
    pub fn yield_command(
        &self,
        model: &AgentModel,
        state: &AgentState,
        planned: Command,
        theta_g: f64,
        dt: f64,
    ) -> Command {
        let limits = &model.params.limits;
        let (lo, hi) = limits.speed_range(state.v, dt);
        let omega = if self.yield_heading == 0.0 {
            planned.omega
        } else {
            let err = super::wrap_angle(theta_g + self.yield_heading - state.theta);
            (err / YIELD_TURN_S).clamp(-limits.omega_max, limits.omega_max)
        };
        Command {
            v: (self.yield_speed * model.v_iso).clamp(lo, hi),
            omega,
        }
    }
}

impl LeaderSwitch {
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
        }
    }

    #[test]
    fn a_leader_yields_after_its_time_and_stops_on_finding_a_seat() {
        let (r, mut st, dt) = (rule(), SwitchState::default(), 0.1);
        // 0.95 s of E ≈ 0: still leading.
        for _ in 0..9 {
            assert!(!r.update(&mut st, -0.05, 1.0, dt));
        }
        // Upwash for one step resets the clock.
        assert!(!r.update(&mut st, -0.3, 1.0, dt));
        assert_eq!(st.leading_s, 0.0);
        let mut k = 0;
        while !r.update(&mut st, 0.0, 1.0, dt) {
            k += 1;
            assert!(k < 20, "never yields");
        }
        assert!((9..=10).contains(&k), "yields after 1 s ({k} steps)");
        assert_eq!(st.yields, 1);
        // Little upwash: still yielding; a seat's worth: back to the controller.
        assert!(r.update(&mut st, -0.3, 1.0, dt));
        assert!(!r.update(&mut st, -0.6, 1.0, dt));
        assert_eq!(st.yielding_s, None);
    }

    #[test]
    fn a_yield_that_finds_no_seat_ends_after_its_longest_time() {
        let (r, mut st, dt) = (rule(), SwitchState::default(), 0.5);
        while !r.update(&mut st, 0.0, 1.0, dt) {}
        let mut n = 0;
        while r.update(&mut st, 0.0, 1.0, dt) {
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
        ] {
            assert_eq!(bad.validate().map_err(|e| e.field), Err(field));
        }
        assert!(rule().validate().is_ok());
    }
}
