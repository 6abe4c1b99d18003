//! The anseroid controller: Problem 1 (a QP), the Theorem 3 feasibility test
//! and the closed-form relaxed Problem 2.
//!
//! # Discrete step
//! In continuous time dE/dt does not depend on ω, so no agent could ever turn
//! for a better seat. The step is therefore written on the *next* state: the
//! agent flies (v, ω) for dt with the midpoint unicycle update
//! p⁺ = p + v·dt·(cos θₘ, sin θₘ), θₘ = θ + ω·dt/2, and the constraint is
//! E(p⁺, t + dt) − E(p, t) ≤ ρ·dt with the other agents moving at constant
//! velocity (the paper's implementation choice). Linearising E at p and the
//! heading term at (v̄, ω = 0), v̄ the current speed, gives the linear constraint
//!
//! ```text
//!   v·(∇E·f) + ω·(v̄·dt/2)·(∇E·n) ≤ ρ − ∂E/∂t        f = (cos θ, sin θ), n = (−sin θ, cos θ)
//! ```
//!
//! which tends to the paper's Theorem 3 inequality as dt → 0. The heading band
//! |θ⁺ − θ_g| ≤ ε and the rate limit bound ω; v ∈ [v_min, v_max], narrowed to
//! v̄ ± accel_max·dt when the agent has a speed-change bound (Theorem 3 and Problem 2
//! then use the reachable speeds; without it a follower at a seat, where ∂E/∂x → 0,
//! jumps between v_min and v_max whenever ρ < 0). The
//! objective ((v − v*)/(v_max − v_min))² + (ω/ω_max)² is separable, so the QP
//! is tiny and convex; Theorem 3 decides feasibility exactly, before any solver
//! runs, by minimising the constraint's left side over the box.
//!
//! # Seat target (ours)
//! With ρ < 0 the constraint demands ever more upwash, which a follower at the peak of its
//! leader's wake cannot gain; it probes back and forth at large speed swings. With
//! `seat_target` f the demand is ρ·min(1, (f·W_seat − W)/((1 − f)·W_seat)): full ρ far from
//! any seat, 0 at f·W_seat and an allowance for E to rise beyond, so the follower settles on
//! the rear slope of the wake (∂E/∂x ≠ 0, the constraint well conditioned) at the leader's speed.

use crate::drag::DragParams;
use crate::wake::{fields_at, Fields, Source, Wake, WakeParams};
use crate::ModelError;
use nalgebra::Vector2;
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
    /// Clarabel's interior-point method (the design card's solver).
    #[default]
    Clarabel,
    /// The exact solution of this two-variable QP by its KKT conditions; same answer, ~50× faster.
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
    /// the fields (see [`step_with_sources`]).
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
}

impl ControllerParams {
    pub fn validate(&self) -> Result<(), ModelError> {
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

/// Planar state of one agent: world position (m), heading θ (rad, CCW from +x), speed (m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentState {
    pub pos: Vector2<f64>,
    pub theta: f64,
    pub v: f64,
}

/// A unicycle command: forward speed v (m/s) and turn rate ω (rad/s, CCW positive).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Command {
    pub v: f64,
    pub omega: f64,
}

/// Which problem produced the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Problem 1: dE/dt ≤ ρ enforced.
    Nominal,
    /// Problem 2: Theorem 3 found Problem 1 infeasible; dE/dt ≤ ρ dropped.
    Relaxed,
}

/// Constraints that hold with equality at the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ActiveConstraints {
    pub v_min: bool,
    pub v_max: bool,
    /// ω at −ω_max.
    pub omega_min: bool,
    /// ω at +ω_max.
    pub omega_max: bool,
    /// The next heading sits on the edge of [θ_g − ε, θ_g + ε].
    pub heading_band: bool,
    /// dE/dt ≤ ρ binds (nominal mode only).
    pub flock_cost: bool,
    /// The speed is as far from the current one as `accel_max` allows this step.
    pub accel: bool,
}

impl ActiveConstraints {
    /// Names of the active constraints, as written in logs and status messages.
    pub fn names(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        for (on, n) in [
            (self.v_min, "v_min"),
            (self.v_max, "v_max"),
            (self.omega_min, "omega_min"),
            (self.omega_max, "omega_max"),
            (self.heading_band, "heading_band"),
            (self.flock_cost, "flock_cost"),
            (self.accel, "accel"),
        ] {
            if on {
                v.push(n);
            }
        }
        v
    }
}

/// Everything one controller step decided and why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutput {
    pub command: Command,
    pub mode: Mode,
    /// Predicted dE/dt at the command, m²/s² (E per second): linearised, or with
    /// `constraint: next_state` the exact (E(p⁺, t + τ) − E(p, t))/τ.
    pub e_dot_predicted: f64,
    /// E = κ|M| − W at the current state.
    pub e: f64,
    /// W, m²/s.
    pub w: f64,
    /// M, m³/s.
    pub m: f64,
    /// Upwash speed w̄ = c_w W / 2b fed to the drag law, m/s.
    pub upwash_speed: f64,
    /// Drag-minimising speed v* at w̄ (Lemma 1), m/s.
    pub v_star: f64,
    pub active: ActiveConstraints,
    /// Linearised form: Clarabel's iteration count; 0 when Clarabel was not called: the
    /// active-set solver, relaxed mode, or a flock-cost row the box optimum already satisfies
    /// (solved exactly). Next-state form: SQP iterations (0: the box optimum was admissible).
    pub qp_iterations: u32,
    /// False when Clarabel did not report success and the exact solver's answer was used.
    pub qp_ok: bool,
}

/// Input the controller cannot act on. Never a solver outcome: infeasibility is [`Mode::Relaxed`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    #[error("non-finite {what} ({value})")]
    NonFinite { what: &'static str, value: f64 },
    #[error("time step dt must be finite and > 0, got {0}")]
    BadDt(f64),
    /// `constraint: next_state` evaluates E at the next state from the wake sources;
    /// fields alone (a wake topic) do not carry them.
    #[error("constraint next_state needs the wake sources, not only the fields at the agent")]
    SourcesNeeded,
}

/// Wraps an angle to (−π, π].
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    // Angles already in range come back unchanged to the bit (no `+ π − π` rounding).
    let r = a.rem_euclid(2.0 * PI);
    if r > PI {
        r - 2.0 * PI
    } else {
        r
    }
}

/// The unicycle's motion over dt with the midpoint rule the controller linearises.
#[inline]
pub fn integrate(s: &AgentState, c: Command, dt: f64) -> AgentState {
    let th_m = s.theta + 0.5 * c.omega * dt;
    let (sn, cs) = th_m.sin_cos();
    AgentState {
        pos: s.pos + Vector2::new(cs, sn) * (c.v * dt),
        theta: wrap_angle(s.theta + c.omega * dt),
        v: c.v,
    }
}

fn finite(what: &'static str, value: f64) -> Result<(), ControlError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ControlError::NonFinite { what, value })
    }
}

/// One controller step with the fleet's wakes as sources (the own agent excluded).
pub fn step(
    agent: &AgentModel,
    ctrl: &ControllerParams,
    own: &AgentState,
    sources: &[Source],
    dt: f64,
) -> Result<StepOutput, ControlError> {
    finite("position x", own.pos.x)?;
    finite("position y", own.pos.y)?;
    let fields = fields_at(&own.pos, agent.b(), sources);
    step_with_sources(agent, ctrl, own, &fields, sources, dt)
}

/// One controller step from the fields at the agent and the sources they were summed from
/// (the own agent excluded): the linearised form reads only the fields, the next-state form
/// also evaluates E at the next state from the sources, advanced at their speeds. The
/// fields must come from the same sources (E(p, t) and E(p⁺, t + τ) are differenced).
pub fn step_with_sources<'a>(
    agent: &AgentModel,
    ctrl: &ControllerParams,
    own: &AgentState,
    fields: &Fields,
    sources: impl IntoIterator<Item = &'a Source>,
    dt: f64,
) -> Result<StepOutput, ControlError> {
    let prep = prepare(agent, ctrl, own, fields, dt)?;
    match ctrl.constraint {
        ConstraintForm::Linearised => Ok(solve_linearised(ctrl, &prep)),
        ConstraintForm::NextState => Ok(next_state::solve(agent, ctrl, own, &prep, sources)),
    }
}

/// One controller step from fields already evaluated at the agent (e.g. received from the
/// wake simulation node). The linearised form only: `constraint: next_state` needs the
/// sources ([`step_with_sources`]) and is refused with [`ControlError::SourcesNeeded`].
pub fn step_with_fields(
    agent: &AgentModel,
    ctrl: &ControllerParams,
    own: &AgentState,
    fields: &Fields,
    dt: f64,
) -> Result<StepOutput, ControlError> {
    if ctrl.constraint != ConstraintForm::Linearised {
        return Err(ControlError::SourcesNeeded);
    }
    let prep = prepare(agent, ctrl, own, fields, dt)?;
    Ok(solve_linearised(ctrl, &prep))
}

/// What both constraint forms need of one step: the checked input, the linearised QP at the
/// current state and the scalars the output reports.
struct Prep {
    qp: Qp,
    lim: Limits,
    band: OmegaBand,
    fields: Fields,
    e: f64,
    e_t: f64,
    upwash_speed: f64,
    v_star: f64,
    /// ρ after the seat target, m²/s².
    rho: f64,
    /// Look-ahead τ ≥ dt of the turn-rate term (linearised) or of the next state, s.
    tau: f64,
    /// The step, s.
    dt: f64,
}

fn prepare(
    agent: &AgentModel,
    ctrl: &ControllerParams,
    own: &AgentState,
    fields: &Fields,
    dt: f64,
) -> Result<Prep, ControlError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(ControlError::BadDt(dt));
    }
    finite("position x", own.pos.x)?;
    finite("position y", own.pos.y)?;
    finite("heading", own.theta)?;
    finite("speed", own.v)?;
    for (what, v) in [
        ("W", fields.w),
        ("M", fields.m),
        ("dW/dx", fields.grad_w.x),
        ("dW/dy", fields.grad_w.y),
        ("dM/dx", fields.grad_m.x),
        ("dM/dy", fields.grad_m.y),
        ("dW/dt", fields.dw_dt),
        ("dM/dt", fields.dm_dt),
    ] {
        finite(what, v)?;
    }
    let p = &agent.params;
    let lim = p.limits;
    let kappa = p.kappa;
    let e = fields.cost(kappa);
    let grad = fields.grad_cost(kappa);
    let e_t = fields.dcost_dt(kappa);
    let upwash_speed = p.drag.upwash_speed(fields.w, p.wake.b);
    let v_star = p.drag.optimal_speed(upwash_speed);

    let (sn, cs) = own.theta.sin_cos();
    let fwd = Vector2::new(cs, sn);
    let left = Vector2::new(-sn, cs);
    let v_bar = own.v.clamp(lim.v_min, lim.v_max);
    let a_v = grad.dot(&fwd);
    let tau = ctrl.horizon_s.unwrap_or(dt).max(dt);
    let a_w = v_bar * 0.5 * tau * grad.dot(&left);
    let rho = match ctrl.seat_target {
        Some(f) => {
            let w_goal = f * agent.w_seat;
            ctrl.rho * ((w_goal - fields.w) / ((1.0 - f) * agent.w_seat)).min(1.0)
        }
        None => ctrl.rho,
    };
    let c = rho - e_t;

    let band = omega_band(own.theta, ctrl, lim.omega_max, dt);
    let (v_lo, v_hi) = lim.speed_range(own.v, dt);
    let qp = Qp {
        v_star,
        inv_dv2: 1.0 / (lim.v_max - lim.v_min).powi(2),
        inv_w2: 1.0 / (lim.omega_max * lim.omega_max),
        v_lo,
        v_hi,
        w_lo: band.lo,
        w_hi: band.hi,
        a_v,
        a_w,
        c,
    };
    Ok(Prep {
        qp,
        lim,
        band,
        fields: *fields,
        e,
        e_t,
        upwash_speed,
        v_star,
        rho,
        tau,
        dt,
    })
}

/// Problem 1 with the linearised constraint, Theorem 3, Problem 2.
fn solve_linearised(ctrl: &ControllerParams, prep: &Prep) -> StepOutput {
    let (qp, lim, e_t) = (prep.qp, prep.lim, prep.e_t);
    let (a_v, a_w, c) = (qp.a_v, qp.a_w, qp.c);
    let tol = 1e-12 * (c.abs() + a_v.abs() * lim.v_max + a_w.abs() * lim.omega_max) + 1e-300;
    let feasible = qp.min_lhs() <= c + tol;

    let (cmd, mode, iterations, qp_ok) = if feasible {
        let (x, it, ok) = match ctrl.solver {
            QpSolver::ActiveSet => (qp.solve_exact(), 0, true),
            QpSolver::Clarabel => qp.solve_clarabel(),
        };
        (x, Mode::Nominal, it, ok)
    } else {
        (qp.box_optimum(), Mode::Relaxed, 0, true)
    };

    let lhs = a_v * cmd.v + a_w * cmd.omega;
    // Clarabel stops inside a row it presses against, by up to a few 1e-2 when it is weakly
    // active, so the row also counts as active when the box optimum violates it: then the
    // (convex) QP's optimum lies on it.
    let flock_cost = mode == Mode::Nominal
        && (lhs >= c - 1e-9 * (1.0 + c.abs()) || qp.optimum_if_flock_row_inactive().is_none());
    prep.output(cmd, mode, lhs + e_t, flock_cost, iterations, qp_ok)
}

impl Prep {
    /// The step's output for a command; the bound flags are read off the command.
    fn output(
        &self,
        cmd: Command,
        mode: Mode,
        e_dot_predicted: f64,
        flock_cost: bool,
        qp_iterations: u32,
        qp_ok: bool,
    ) -> StepOutput {
        let (lim, band) = (self.lim, &self.band);
        let (v_lo, v_hi) = (self.qp.v_lo, self.qp.v_hi);
        // Clarabel stops ~1e-8 inside a bound it presses against.
        let near = |a: f64, b: f64| (a - b).abs() <= 1e-7 * (1.0 + b.abs());
        let mut active = ActiveConstraints {
            v_min: near(cmd.v, lim.v_min),
            v_max: near(cmd.v, lim.v_max),
            accel: (v_lo > lim.v_min && near(cmd.v, v_lo))
                || (v_hi < lim.v_max && near(cmd.v, v_hi)),
            ..Default::default()
        };
        if near(cmd.omega, band.lo) {
            active.omega_min |= band.lo_is_rate;
            active.heading_band |= !band.lo_is_rate;
        }
        if near(cmd.omega, band.hi) {
            active.omega_max |= band.hi_is_rate;
            active.heading_band |= !band.hi_is_rate;
        }
        active.flock_cost = flock_cost;
        StepOutput {
            command: cmd,
            mode,
            e_dot_predicted,
            e: self.e,
            w: self.fields.w,
            m: self.fields.m,
            upwash_speed: self.upwash_speed,
            v_star: self.v_star,
            active,
            qp_iterations,
            qp_ok,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct OmegaBand {
    lo: f64,
    hi: f64,
    lo_is_rate: bool,
    hi_is_rate: bool,
}

/// ω range that keeps the next heading in the band, within the rate limit. When the band is
/// out of reach this step (e.g. a drone that joins pointing elsewhere) it turns toward it at
/// full rate.
fn omega_band(theta: f64, ctrl: &ControllerParams, omega_max: f64, dt: f64) -> OmegaBand {
    let off = wrap_angle(theta - ctrl.theta_g);
    let band_lo = (-ctrl.epsilon - off) / dt;
    let band_hi = (ctrl.epsilon - off) / dt;
    let (lo, lo_is_rate) = if band_lo > -omega_max {
        (band_lo, false)
    } else {
        (-omega_max, true)
    };
    let (hi, hi_is_rate) = if band_hi < omega_max {
        (band_hi, false)
    } else {
        (omega_max, true)
    };
    if lo <= hi {
        OmegaBand {
            lo,
            hi,
            lo_is_rate,
            hi_is_rate,
        }
    } else {
        let w = if off > 0.0 { -omega_max } else { omega_max };
        OmegaBand {
            lo: w,
            hi: w,
            lo_is_rate: true,
            hi_is_rate: true,
        }
    }
}

/// min α(v − v*)² + β ω²  s.t.  a_v v + a_w ω ≤ c,  v ∈ [v_lo, v_hi],  ω ∈ [w_lo, w_hi].
#[derive(Debug, Clone, Copy)]
struct Qp {
    v_star: f64,
    inv_dv2: f64,
    inv_w2: f64,
    v_lo: f64,
    v_hi: f64,
    w_lo: f64,
    w_hi: f64,
    a_v: f64,
    a_w: f64,
    c: f64,
}

impl Qp {
    /// Theorem 3: the smallest left side over the box.
    fn min_lhs(&self) -> f64 {
        let v = if self.a_v >= 0.0 {
            self.v_lo
        } else {
            self.v_hi
        };
        let w = if self.a_w >= 0.0 {
            self.w_lo
        } else {
            self.w_hi
        };
        self.a_v * v + self.a_w * w
    }

    /// Problem 2's solution: the objective's minimiser over the box alone.
    fn box_optimum(&self) -> Command {
        Command {
            v: self.v_star.clamp(self.v_lo, self.v_hi),
            omega: 0.0f64.clamp(self.w_lo, self.w_hi),
        }
    }

    /// The box optimum when it already satisfies the flock-cost row: then it is Problem 1's
    /// solution exactly (the KKT conditions hold with a zero multiplier on that row).
    fn optimum_if_flock_row_inactive(&self) -> Option<Command> {
        let x0 = self.box_optimum();
        (self.lhs(x0) <= self.c).then_some(x0)
    }

    fn at(&self, lambda: f64) -> Command {
        // Stationarity of the Lagrangian, then projection on the box (the objective is separable).
        Command {
            v: (self.v_star - lambda * self.a_v / (2.0 * self.inv_dv2)).clamp(self.v_lo, self.v_hi),
            omega: (-lambda * self.a_w / (2.0 * self.inv_w2)).clamp(self.w_lo, self.w_hi),
        }
    }

    fn lhs(&self, x: Command) -> f64 {
        self.a_v * x.v + self.a_w * x.omega
    }

    /// Exact KKT solution; the constraint's left side is piecewise linear and non-increasing in
    /// the multiplier λ, so the root lies between two breakpoints and is found by interpolation.
    fn solve_exact(&self) -> Command {
        if let Some(x0) = self.optimum_if_flock_row_inactive() {
            return x0;
        }
        let mut bps: [f64; 5] = [0.0; 5];
        let mut n = 1;
        let mut push = |l: f64| {
            if l.is_finite() && l > 0.0 {
                bps[n] = l;
                n += 1;
            }
        };
        if self.a_v != 0.0 {
            let k = 2.0 * self.inv_dv2 / self.a_v;
            push((self.v_star - self.v_lo) * k);
            push((self.v_star - self.v_hi) * k);
        }
        if self.a_w != 0.0 {
            let k = -2.0 * self.inv_w2 / self.a_w;
            push(self.w_lo * k);
            push(self.w_hi * k);
        }
        let bps = &mut bps[..n];
        bps.sort_by(|a, b| a.total_cmp(b));
        let mut prev_l = 0.0;
        let mut prev_g = self.lhs(self.at(0.0));
        for &l in bps.iter().skip(1) {
            let g = self.lhs(self.at(l));
            if g <= self.c {
                let t = if prev_g > g {
                    (prev_g - self.c) / (prev_g - g)
                } else {
                    1.0
                };
                return self.at(prev_l + t * (l - prev_l));
            }
            prev_l = l;
            prev_g = g;
        }
        // Past the last breakpoint both variables sit on bounds: the box corner minimising lhs.
        self.at(f64::MAX / 4.0)
    }

    /// Problem 1 with Clarabel. When the flock-cost row is inactive the answer is known in
    /// closed form and Clarabel is not called (0 iterations); Clarabel would only approximate it.
    fn solve_clarabel(&self) -> (Command, u32, bool) {
        match self.optimum_if_flock_row_inactive() {
            Some(x0) => (x0, 0, true),
            None => self.solve_clarabel_ipm(),
        }
    }

    /// Problem 1 by Clarabel's interior-point method. Falls back to the exact solution if
    /// Clarabel does not succeed (feasibility was established beforehand, so that can only be
    /// numerical trouble).
    ///
    /// Every QP of this controller has the same sparsity, so one solver per thread is set up
    /// once and then given each step's data with Clarabel's data updates: the KKT structure
    /// and its symbolic factorisation are reused, the interior-point method still starts cold,
    /// so the answer depends only on this step's data (runs stay deterministic).
    fn solve_clarabel_ipm(&self) -> (Command, u32, bool) {
        use clarabel::solver::{DefaultSolver, IPSolver, SolverStatus};
        use std::cell::RefCell;
        thread_local! {
            static SOLVER: RefCell<Option<DefaultSolver<f64>>> = const { RefCell::new(None) };
        }
        let data = self.clarabel_data();
        let solved = SOLVER.with(|cell| {
            let mut slot = cell.borrow_mut();
            let reused = match slot.as_mut() {
                Some(s) => s
                    .update_P(&data.p_values.to_vec())
                    .and_then(|_| s.update_q(&data.q.to_vec()))
                    .and_then(|_| s.update_A(&data.a_values.to_vec()))
                    .and_then(|_| s.update_b(&data.b.to_vec()))
                    .is_ok(),
                None => false,
            };
            if !reused {
                *slot = data.new_solver();
            }
            slot.as_mut().map(|s| {
                s.solve();
                let sol = &s.solution;
                let ok = matches!(
                    sol.status,
                    SolverStatus::Solved | SolverStatus::AlmostSolved
                ) && sol.x.len() == 2
                    && sol.x.iter().all(|x| x.is_finite());
                (
                    ok,
                    sol.x.first().copied(),
                    sol.x.get(1).copied(),
                    sol.iterations,
                )
            })
        });
        match solved {
            Some((true, Some(v), Some(omega), it)) => (
                Command {
                    v: v.clamp(self.v_lo, self.v_hi),
                    omega: omega.clamp(self.w_lo, self.w_hi),
                },
                it,
                true,
            ),
            Some((_, _, _, it)) => (self.solve_exact(), it, false),
            None => (self.solve_exact(), 0, false),
        }
    }

    /// ½xᵀPx + qᵀx with x = (v, ω): P = diag(2α, 2β), q = (−2αv*, 0); rows of Ax ≤ b:
    /// flock-cost constraint, v ≤ v_hi, −v ≤ −v_lo, ω ≤ w_hi, −ω ≤ −w_lo.
    fn clarabel_data(&self) -> ClarabelData {
        ClarabelData {
            p_values: [2.0 * self.inv_dv2, 2.0 * self.inv_w2],
            q: [-2.0 * self.inv_dv2 * self.v_star, 0.0],
            a_values: [self.a_v, 1.0, -1.0, self.a_w, 1.0, -1.0],
            b: [self.c, self.v_hi, -self.v_lo, self.w_hi, -self.w_lo],
        }
    }
}

struct ClarabelData {
    p_values: [f64; 2],
    q: [f64; 2],
    a_values: [f64; 6],
    b: [f64; 5],
}

impl ClarabelData {
    fn new_solver(&self) -> Option<clarabel::solver::DefaultSolver<f64>> {
        use clarabel::algebra::CscMatrix;
        use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, NonnegativeConeT};
        let p = CscMatrix::new(2, 2, vec![0, 1, 2], vec![0, 1], self.p_values.to_vec());
        let a = CscMatrix::new(
            5,
            2,
            vec![0, 3, 6],
            vec![0, 1, 2, 0, 3, 4],
            self.a_values.to_vec(),
        );
        // Data updates need the problem's structure untouched: no presolve, no dropped zeros
        // (a_v or a_w may be exactly 0 at one step and not the next).
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .equilibrate_enable(false)
            // Two variables and well-scaled data: refinement buys nothing but extra solves.
            .iterative_refinement_enable(false)
            .build()
            .ok()?;
        DefaultSolver::new(&p, &self.q, &a, &self.b, &[NonnegativeConeT(5)], settings).ok()
    }
}

mod leader_switch;
mod next_state;
pub use leader_switch::{
    LeaderSwitch, Peel, PeelOff, PeelPhase, Surroundings, SwitchState, MAX_SWITCH_S,
};
#[cfg(test)]
mod tests;
