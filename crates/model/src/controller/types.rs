//! What a step works on and what it answers: states, commands, modes, active constraints,
//! the step's output and the errors of input it cannot act on.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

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
    /// Seat seeking (ours): outside its predecessor's upwash basin the agent heads for its
    /// seat; the flock-cost row takes over once the wake can guide it.
    Seeking,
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
