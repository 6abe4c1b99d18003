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

use crate::wake::{fields_at, Fields, Source};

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

mod leader_switch;
mod next_state;
mod params;
mod perceived;
mod prep;
mod qp;
mod rows;
mod seat_seeking;
mod separation;
mod types;

pub use leader_switch::{
    LeaderSwitch, Peel, PeelOff, PeelPhase, Surroundings, SwitchState, MAX_SWITCH_S, RECENTRE_S,
};
pub use params::{AgentModel, AgentParams, ConstraintForm, ControllerParams, Limits, QpSolver};
pub use perceived::{order_seen, perceive, step_perceived, Perception, Sensed};
use prep::{prepare, prepare_seek, solve_linearised, Prep};
pub use seat_seeking::{Scratch, SeatAim, SeatSeeking, SeenAgent, VOrder};
pub use separation::{Neighbour, Separation};
pub use types::{
    integrate, wrap_angle, ActiveConstraints, AgentState, Command, ControlError, Mode, StepOutput,
};
#[cfg(test)]
mod tests;
