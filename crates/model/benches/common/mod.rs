//! The benchmark's scene, shared with `examples/step_profile.rs` so callgrind counts the same
//! steps criterion times: the Crazyswarm scale of the paper (Table II), ten neighbours.

use model::config::ParamsConfig;
use model::{
    step, AgentModel, AgentState, ConstraintForm, ControllerParams, Mode, QpSolver, Source, Vector2,
};

pub fn params() -> ParamsConfig {
    ParamsConfig::crazyswarm()
}

/// Ten neighbours in a V ahead of and around the agent, all within range.
pub fn neighbours(model: &AgentModel) -> Vec<Source> {
    (0..10)
        .map(|k| {
            let side = if k % 2 == 0 { 1.0 } else { -1.0 };
            let rank = (k / 2 + 1) as f64;
            Source::new(
                Vector2::new(0.4 * rank, side * 0.45 * rank),
                0.01 * k as f64,
                0.42,
                model.wake,
            )
        })
        .collect()
}

pub fn ctrl(solver: QpSolver) -> ControllerParams {
    ControllerParams {
        epsilon: 0.2,
        theta_g: 0.0,
        rho: 0.0,
        solver,
        horizon_s: None,
        seat_target: None,
        constraint: ConstraintForm::Linearised,
        leader_switch: None,
        seat_seeking: None,
        heading_hold_s: None,
        separation: None,
    }
}

/// 400 positions of the agent among them: nominal steps with the flock-cost row binding or
/// inactive, and relaxed ones.
pub fn path() -> Vec<AgentState> {
    (0..400)
        .map(|k| AgentState {
            pos: Vector2::new(-0.6 + 0.005 * k as f64, 0.2 + 0.001 * k as f64),
            theta: 0.02,
            v: 0.4,
        })
        .collect()
}

/// Whether a state's step is nominal with the flock-cost row binding (`binds`) or inactive,
/// by the exact solver.
pub fn is_nominal(model: &AgentModel, srcs: &[Source], s: &AgentState, binds: bool) -> bool {
    step(model, &ctrl(QpSolver::ActiveSet), s, srcs, 0.01)
        .is_ok_and(|o| o.mode == Mode::Nominal && o.active.flock_cost == binds)
}
