//! Physics and control of the anseroid flock (Beaver et al., "A Constraint-Driven
//! Approach to Line Flocking"), as pure functions of their inputs.
//!
//! No middleware and no clock: time, dt and the fleet's state are arguments, so the
//! offline simulator, the ROS nodes and replays call the same code and get the same answer.
//!
//! Units are SI and frames follow REP-103 (x forward, y left, angles counter-clockwise).
//! - [`vortex`]: one tip vortex with a rotational core and its span integrals;
//! - [`wake`]: the closed-form upwash w and rolling tendency m of one agent, and the fleet
//!   fields W, M with analytic gradients;
//! - [`drag`]: the drag law and the drag-minimising speed (Lemmas 1–2);
//! - [`controller`]: Problem 1 as a QP, the Theorem 3 switch, Problem 2.

pub mod config;
pub mod controller;
pub mod drag;
pub mod vortex;
pub mod wake;

pub use controller::{
    integrate, order_seen, perceive, step, step_perceived, step_with_fields, step_with_sources,
    wrap_angle, ActiveConstraints, AgentModel, AgentParams, AgentState, Command, ConstraintForm,
    ControlError, ControllerParams, LeaderSwitch, Limits, Mode, Neighbour, PeelOff, Perception,
    QpSolver, Scratch, SeatAim, SeatSeeking, SeenAgent, Sensed, Separation, StepOutput,
    Surroundings, SwitchState, VOrder,
};
pub use drag::DragParams;
pub use nalgebra::Vector2;
pub use wake::{
    fields_at, leader_of, to_local, upwash_fields_at, FieldSum, Fields, PairEffect, Source, Upwash,
    Wake, WakeParams, LANES,
};

/// A parameter outside its domain.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("parameter `{field}` = {value}: {reason}")]
pub struct ModelError {
    pub field: &'static str,
    pub value: f64,
    pub reason: &'static str,
}

impl ModelError {
    pub(crate) fn invalid(field: &'static str, value: f64, reason: &'static str) -> Self {
        Self {
            field,
            value,
            reason,
        }
    }
}
