//! The fixed-step, deterministic fleet simulator: every agent plans from the same snapshot,
//! then all move. Same scenario and seed, same trajectory, bit for bit.

mod batch;
mod grid;
mod perception;
mod plan;
mod snapshot;
mod step;
mod workers;

use crate::scenario::Scenario;
use batch::Batch;
use model::{AgentState, ControlError, StepOutput, SwitchState, Vector2, Wake};
use perception::Perceived;
use plan::Plan;
use snapshot::Snapshot;
use std::sync::Arc;
use workers::Workers;

/// Fleets at most this large are searched exhaustively; larger ones use a spatial grid.
const BRUTE_FORCE_MAX: usize = 32;

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("agent `{agent}` at t = {t:.3} s: {source}")]
    Control {
        agent: String,
        t: f64,
        #[source]
        source: ControlError,
    },
    #[error("a step worker thread panicked or stopped")]
    Worker,
}

/// Running totals of one agent's cost to flock (paper Table I).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostStats {
    /// ∫E dt over the agent's time in the air, m²/s·s.
    pub total: f64,
    pub max: f64,
    pub min: f64,
    pub steps: u64,
    pub relaxed_steps: u64,
    /// Σ drag (N) and step count over the final [`SAVING_WINDOW_S`] of the run.
    pub window_drag: f64,
    pub window_steps: u64,
}

/// The energy saving is averaged over the run's last 5 s: a constraint-driven follower's speed
/// moves step by step about its seat, so one instant's drag says little about the energy.
pub const SAVING_WINDOW_S: f64 = 5.0;

impl Default for CostStats {
    fn default() -> Self {
        Self {
            total: 0.0,
            max: f64::NEG_INFINITY,
            min: f64::INFINITY,
            steps: 0,
            relaxed_steps: 0,
            window_drag: 0.0,
            window_steps: 0,
        }
    }
}

/// One agent's live state in the simulation.
#[derive(Debug, Clone)]
pub struct SimAgent {
    pub id: String,
    pub state: AgentState,
    /// Last commanded turn rate, rad/s.
    pub omega: f64,
    pub active: bool,
    pub ever_active: bool,
    /// The last controller step (None before the agent's first step).
    pub last: Option<StepOutput>,
    pub stats: CostStats,
    /// Its leader-switch clock (`controller.leader_switch`; idle without one).
    pub switch: SwitchState,
}

pub struct Simulator<'s> {
    scenario: &'s Scenario,
    pub agents: Vec<SimAgent>,
    /// Simulation time, s.
    pub t: f64,
    pub steps: u64,
    /// Smallest centre distance between two active agents seen so far, m.
    pub min_separation: f64,
    /// Fleets up to this size are searched exhaustively (tests lower it to compare the grid).
    brute_force_max: usize,
    plan: Plan<'s>,
    snap: Arc<Snapshot>,
    batch: Batch,
    outs: Vec<(usize, StepOutput)>,
    workers: Option<Workers>,
    /// The others as the agents see them, when the scenario asks for noise or delay.
    perception: Option<Perceived>,
    /// The true positions, sorted by [`snapshot::min_sep2`] (a buffer kept from step to step).
    sweep: Vec<Vector2<f64>>,
}

impl<'s> Simulator<'s> {
    pub fn new(scenario: &'s Scenario) -> Self {
        let agents = scenario
            .agents
            .iter()
            .map(|a| SimAgent {
                id: a.id.clone(),
                state: AgentState {
                    pos: Vector2::new(a.x, a.y),
                    theta: a.heading,
                    v: a.speed,
                },
                omega: 0.0,
                active: false,
                ever_active: false,
                last: None,
                stats: CostStats::default(),
                switch: SwitchState::default(),
            })
            .collect();
        let reach = scenario
            .agents
            .iter()
            .map(|a| a.model.wake.reach())
            .fold(0.0, f64::max);
        let mut wakes: Vec<Wake> = Vec::new();
        let wake_of = scenario
            .agents
            .iter()
            .map(|a| {
                let w = a.model.wake;
                let at = wakes.iter().position(|x| *x == w).unwrap_or_else(|| {
                    wakes.push(w);
                    wakes.len() - 1
                });
                at as u32
            })
            .collect();
        Self {
            scenario,
            agents,
            t: 0.0,
            steps: 0,
            min_separation: f64::INFINITY,
            brute_force_max: BRUTE_FORCE_MAX,
            plan: Plan {
                scenario,
                ctrl: scenario.controller,
                reach,
                wakes,
                wake_of,
            },
            snap: Arc::default(),
            batch: Batch::default(),
            outs: Vec::new(),
            workers: None,
            perception: scenario.file.perception.map(|p| {
                Perceived::new(
                    &p,
                    scenario.file.dt,
                    scenario.file.seed,
                    scenario.agents.len(),
                )
            }),
            sweep: Vec::new(),
        }
    }

    pub fn scenario(&self) -> &Scenario {
        self.scenario
    }

    /// Total number of steps for the scenario's duration.
    pub fn total_steps(&self) -> u64 {
        (self.scenario.file.duration_s / self.scenario.file.dt).round() as u64
    }
}

pub use model::leader_of;

#[cfg(test)]
mod tests;
