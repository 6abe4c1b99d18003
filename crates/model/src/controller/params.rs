//! The controller's parameters: an agent's limits and model (its seat behind a leader of its
//! own kind), and the fleet's controller settings with their validation.

use super::{LeaderSwitch, SeatSeeking, Separation};
use crate::drag::DragParams;
use crate::wake::{Wake, WakeParams};
use crate::ModelError;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Control bounds of one agent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Minimum airspeed, m/s (> 0).
    pub v_min: f64,
    /// Maximum airspeed, m/s (> v_min).
    pub v_max: f64,
    /// Maximum turn rate, rad/s (> 0); |ω| ≤ ω_max.
    pub omega_max: f64,
    /// Maximum speed change, m/s² (> 0): the command stays within accel_max·dt of the current
    /// speed. None: the paper's unicycle, whose speed may jump to any value in the bounds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accel_max: Option<f64>,
}

impl Limits {
    /// The speeds reachable from `v_now` within one step of `dt` s, m/s.
    pub fn speed_range(&self, v_now: f64, dt: f64) -> (f64, f64) {
        match self.accel_max {
            None => (self.v_min, self.v_max),
            Some(a) => {
                let v = v_now.clamp(self.v_min, self.v_max);
                ((v - a * dt).max(self.v_min), (v + a * dt).min(self.v_max))
            }
        }
    }
}

/// Everything one agent knows about itself. (Configuration files use the flat layout of
/// the simulator's scenario format; this struct is the validated-in-pieces model.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentParams {
    pub wake: WakeParams,
    pub drag: DragParams,
    /// Weight κ of the rolling tendency in E = κ|M| − W, 1/m.
    pub kappa: f64,
    pub limits: Limits,
}

/// A validated agent model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentModel {
    pub params: AgentParams,
    pub wake: Wake,
    /// Isolated optimal speed v*₀, m/s.
    pub v_iso: f64,
    /// Span-integrated upwash of a seat behind one leader of this agent's own kind, m²/s:
    /// max over y of w(−μ, y), the most one wake can give (scale of [`ControllerParams::seat_target`]).
    pub w_seat: f64,
    /// Lateral offset of that seat from its leader, m (> 0; either side).
    pub seat_y: f64,
}

impl AgentModel {
    pub fn new(params: AgentParams) -> Result<Self, ModelError> {
        let wake = Wake::new(params.wake)?;
        params.drag.validate()?;
        if !(params.kappa.is_finite() && params.kappa >= 0.0) {
            return Err(ModelError::invalid(
                "kappa",
                params.kappa,
                "must be finite and >= 0",
            ));
        }
        let l = params.limits;
        if !(l.v_min.is_finite() && l.v_min > 0.0) {
            return Err(ModelError::invalid(
                "v_min",
                l.v_min,
                "must be finite and > 0",
            ));
        }
        if !(l.v_max.is_finite() && l.v_max > l.v_min) {
            return Err(ModelError::invalid(
                "v_max",
                l.v_max,
                "must be finite and > v_min",
            ));
        }
        if !(l.omega_max.is_finite() && l.omega_max > 0.0) {
            return Err(ModelError::invalid(
                "omega_max",
                l.omega_max,
                "must be finite and > 0",
            ));
        }
        if let Some(a) = l.accel_max.filter(|a| !(a.is_finite() && *a > 0.0)) {
            return Err(ModelError::invalid(
                "accel_max",
                a,
                "must be finite and > 0",
            ));
        }
        let (seat_y, w_seat) = seat_upwash(&wake, params.wake.b);
        Ok(Self {
            params,
            wake,
            v_iso: params.drag.isolated_optimal_speed(),
            w_seat,
            seat_y,
        })
    }

    /// Half span b, m.
    pub fn b(&self) -> f64 {
        self.params.wake.b
    }
}

/// (argmax, max) over y of w(−μ, y) for a receiver of half span `b`: a coarse scan of the upwash
/// side (b … 4b, where the single maximum lies, Lemma 3) refined by golden-section search.
fn seat_upwash(wake: &Wake, b: f64) -> (f64, f64) {
    let x = -wake.params.mu;
    let w = |y: f64| wake.effect(b, x, y).w;
    let (lo, hi) = (b, 4.0 * b);
    let n = 120;
    let h = (hi - lo) / n as f64;
    let best = (0..=n)
        .map(|i| lo + h * i as f64)
        .fold(lo, |a, y| if w(y) > w(a) { y } else { a });
    let (mut a, mut c) = ((best - h).max(lo), (best + h).min(hi));
    let r = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..40 {
        let (y1, y2) = (c - r * (c - a), a + r * (c - a));
        if w(y1) > w(y2) {
            c = y2;
        } else {
            a = y1;
        }
    }
    let y = 0.5 * (a + c);
    let (w_y, w_best) = (w(y), w(best));
    if w_y >= w_best {
        (y, w_y)
    } else {
        (best, w_best)
    }
}

/// Which QP solver handles Problem 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QpSolver {
    /// Clarabel's interior-point method (the design card's solver; the cross-check of the
    /// exact solution in the tests).
    Clarabel,
    /// The exact solution of this two-variable QP (its KKT conditions; with several rows, the
    /// nearest vertex or edge point of the feasible polygon); the same answer to 1e-5, ~35×
    /// faster.
    #[default]
    ActiveSet,
}

/// How Problem 1's flock-cost constraint is written on the discrete step (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ConstraintForm {
    /// Linearised in (v, ω) around (v̄, 0): a two-variable QP, Theorem 3 decides feasibility
    /// exactly before any solver runs.
    #[default]
    Linearised,
    /// The paper's formulation: the exact next-state constraint E(p⁺, t + τ) − E(p, t) ≤ ρ·τ
    /// with the others advanced at their assumed speeds, solved by SQP (each subproblem the
    /// linearised QP of the current iterate), then the paper's violation check: a command that
    /// still violates the constraint falls back to Problem 2. Needs the sources, not only
    /// the fields (see [`step_with_sources`](crate::controller::step_with_sources)).
    NextState,
}

impl ConstraintForm {
    /// True for the default form (kept out of serialised parameters, so summaries of
    /// linearised runs are unchanged).
    pub fn is_linearised(&self) -> bool {
        *self == ConstraintForm::Linearised
    }
}

/// Controller parameters shared by the fleet.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerParams {
    /// Heading band half width ε, rad (> 0).
    pub epsilon: f64,
    /// Global heading θ_g, rad, world frame, counter-clockwise from +x.
    pub theta_g: f64,
    /// Allowed rate of rise of E, ρ ≤ 0 (m²/s²).
    pub rho: f64,
    /// Upwash target f, as a fraction of a seat's W_seat, in (0, 1). The step demands
    /// ρ·min(1, (f·W_seat − W)/((1 − f)·W_seat)): the full ρ up to (2f − 1)·W_seat, fading to
    /// 0 at f·W_seat and allowing E to rise beyond it. A follower then rests on the rear slope
    /// of its leader's wake, where the constraint is well conditioned, instead of probing the
    /// peak (∂E/∂x = 0) for ever more upwash. None: ρ throughout.
    #[serde(default)]
    pub seat_target: Option<f64>,
    #[serde(default)]
    pub solver: QpSolver,
    /// Look-ahead τ over which the turn-rate term of the constraint is linearised, s; the
    /// one-step formulation is τ = dt (None). See the module docs.
    #[serde(default)]
    pub horizon_s: Option<f64>,
    /// Linearised (default) or the exact next-state constraint.
    #[serde(default, skip_serializing_if = "ConstraintForm::is_linearised")]
    pub constraint: ConstraintForm,
    /// A leader that has flown at E ≈ 0 long enough drops back ([`LeaderSwitch`]); None
    /// (default): never. Applied by the caller around the step (it needs a clock).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub leader_switch: Option<LeaderSwitch>,
    /// Each agent climbs its predecessor's wake in a V and, in Problem 2, heads for its seat
    /// ([`SeatSeeking`]); None: every wake, as the paper writes E.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seat_seeking: Option<SeatSeeking>,
    /// Heading hold, s: Problem 1's turn-rate term prefers ω = −(θ − θ_g)/heading_hold_s
    /// instead of 0, so a heading the constraint turned away from θ_g comes back by itself and
    /// an agent does not drift sideways through the band; None: ω = 0 (the paper).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading_hold_s: Option<f64>,
    /// Separation rows ([`Separation`]); None: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub separation: Option<Separation>,
}

/// The one controller (issue 23): what a fleet file or scenario gets for every setting it
/// does not name, the same at every fleet size, spacing and start (the robustness matrix,
/// `anseroids robustness`, measures it). Values are for the Crazyswarm scale of the paper
/// (b = 0.2 m, Γ = 124 m²/s, W_seat = 72.2 m²/s).
impl Default for ControllerParams {
    fn default() -> Self {
        Self {
            // ±23° about θ_g: the drones move sideways at up to 0.39 v into their seats.
            epsilon: 0.4,
            theta_g: 0.0,
            // Gain upwash at 10 m²/s² (0.14 W_seat per second) until the seat target.
            rho: -10.0,
            seat_target: Some(0.9),
            solver: QpSolver::ActiveSet,
            horizon_s: Some(1.0),
            constraint: ConstraintForm::Linearised,
            leader_switch: None,
            seat_seeking: Some(SeatSeeking::default()),
            heading_hold_s: Some(2.0),
            separation: Some(Separation::default()),
        }
    }
}

impl ControllerParams {
    pub fn validate(&self) -> Result<(), ModelError> {
        if let Some(ss) = self
            .seat_seeking
            .filter(|ss| ss.manoeuvre_rad <= self.epsilon)
        {
            return Err(ModelError::invalid(
                "seat_seeking.manoeuvre_rad",
                ss.manoeuvre_rad,
                "must be > epsilon (an agent inside the heading band is in line)",
            ));
        }
        // The paper's exact next-state step reads every wake and no rows of ours.
        if self.constraint == ConstraintForm::NextState {
            for (field, on) in [
                ("seat_seeking", self.seat_seeking.is_some()),
                ("separation", self.separation.is_some()),
            ] {
                if on {
                    return Err(ModelError::invalid(
                        field,
                        f64::NAN,
                        "must be null with constraint: next_state (the paper's formulation)",
                    ));
                }
            }
        }
        if let Some(a) = &self.seat_seeking {
            a.validate()?;
        }
        if let Some(sep) = &self.separation {
            sep.validate()?;
        }
        if let Some(h) = self.heading_hold_s.filter(|h| !(h.is_finite() && *h > 0.0)) {
            return Err(ModelError::invalid(
                "heading_hold_s",
                h,
                "must be finite and > 0",
            ));
        }
        if let Some(ls) = &self.leader_switch {
            ls.validate()?;
            if ls.yield_heading.abs() > self.epsilon {
                return Err(ModelError::invalid(
                    "leader_switch.yield_heading",
                    ls.yield_heading,
                    "must be within the heading band, |yield_heading| <= epsilon",
                ));
            }
        }
        if !(self.epsilon.is_finite() && self.epsilon > 0.0 && self.epsilon < PI) {
            return Err(ModelError::invalid(
                "epsilon",
                self.epsilon,
                "must be in (0, pi)",
            ));
        }
        if !self.theta_g.is_finite() {
            return Err(ModelError::invalid(
                "theta_g",
                self.theta_g,
                "must be finite",
            ));
        }
        if self.horizon_s.is_some_and(|h| !(h.is_finite() && h > 0.0)) {
            return Err(ModelError::invalid(
                "horizon_s",
                self.horizon_s.unwrap_or(f64::NAN),
                "must be finite and > 0",
            ));
        }
        if let Some(f) = self
            .seat_target
            .filter(|f| !(f.is_finite() && *f > 0.0 && *f < 1.0))
        {
            return Err(ModelError::invalid("seat_target", f, "must be in (0, 1)"));
        }
        if !(self.rho.is_finite() && self.rho <= 0.0) {
            return Err(ModelError::invalid(
                "rho",
                self.rho,
                "must be finite and <= 0",
            ));
        }
        Ok(())
    }
}
