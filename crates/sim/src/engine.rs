//! The fixed-step, deterministic fleet simulator: every agent plans from the same snapshot,
//! then all move. Same scenario and seed, same trajectory, bit for bit.

use crate::scenario::{NeighbourSpeed, Scenario};
use anseroids_model::{
    integrate, step, AgentState, ControlError, ControllerParams, Mode, Source, StepOutput, Vector2,
};
use std::collections::HashMap;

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
}

impl Default for CostStats {
    fn default() -> Self {
        Self {
            total: 0.0,
            max: f64::NEG_INFINITY,
            min: f64::INFINITY,
            steps: 0,
            relaxed_steps: 0,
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
}

pub struct Simulator<'s> {
    scenario: &'s Scenario,
    ctrl: ControllerParams,
    pub agents: Vec<SimAgent>,
    /// Simulation time, s.
    pub t: f64,
    pub steps: u64,
    /// Smallest centre distance between two active agents seen so far, m.
    pub min_separation: f64,
    reach: f64,
    buf: Vec<Source>,
    buf_idx: Vec<usize>,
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
            })
            .collect();
        let reach = scenario
            .agents
            .iter()
            .map(|a| a.model.wake.reach())
            .fold(0.0, f64::max);
        Self {
            scenario,
            ctrl: scenario.controller,
            agents,
            t: 0.0,
            steps: 0,
            min_separation: f64::INFINITY,
            reach,
            buf: Vec::new(),
            buf_idx: Vec::new(),
        }
    }

    pub fn scenario(&self) -> &Scenario {
        self.scenario
    }

    /// Total number of steps for the scenario's duration.
    pub fn total_steps(&self) -> u64 {
        (self.scenario.file.duration_s / self.scenario.file.dt).round() as u64
    }

    fn update_membership(&mut self) {
        // Half a step of slack so a join at t lands on the step nearest t.
        let t = self.t + 0.5 * self.scenario.file.dt;
        for (a, spec) in self.agents.iter_mut().zip(&self.scenario.agents) {
            let on = spec.join_s <= t && spec.leave_s.is_none_or(|l| t < l);
            if on && !a.active && !a.ever_active {
                a.ever_active = true;
            }
            a.active = on && a.ever_active;
        }
    }

    /// Advances one step of dt.
    pub fn step(&mut self) -> Result<(), SimError> {
        self.update_membership();
        let dt = self.scenario.file.dt;
        let active: Vec<usize> = (0..self.agents.len())
            .filter(|&i| self.agents[i].active)
            .collect();
        let sources: Vec<Source> = active
            .iter()
            .map(|&i| {
                let a = &self.agents[i];
                let model = &self.scenario.agents[i].model;
                let speed = match self.scenario.file.controller.neighbour_speed {
                    NeighbourSpeed::Measured => a.state.v,
                    NeighbourSpeed::IsolatedOptimum => model.v_iso,
                };
                Source::new(a.state.pos, a.state.theta, speed, model.wake)
            })
            .collect();
        let grid = (active.len() > BRUTE_FORCE_MAX).then(|| Grid::new(&sources, self.reach));

        let mut outs: Vec<(usize, StepOutput)> = Vec::with_capacity(active.len());
        for (k, &i) in active.iter().enumerate() {
            self.buf.clear();
            self.buf_idx.clear();
            let me = sources[k].pos;
            let consider =
                |j: usize, buf: &mut Vec<Source>, idx: &mut Vec<usize>, min_sep: &mut f64| {
                    if j != k {
                        let d = (sources[j].pos - me).norm();
                        if d < *min_sep {
                            *min_sep = d;
                        }
                        buf.push(sources[j]);
                        idx.push(j);
                    }
                };
            match &grid {
                None => {
                    for j in 0..sources.len() {
                        consider(
                            j,
                            &mut self.buf,
                            &mut self.buf_idx,
                            &mut self.min_separation,
                        );
                    }
                }
                Some(g) => g.for_each_near(&me, |j| {
                    consider(
                        j,
                        &mut self.buf,
                        &mut self.buf_idx,
                        &mut self.min_separation,
                    )
                }),
            }
            let spec = &self.scenario.agents[i];
            let out = step(
                &spec.model,
                &self.ctrl,
                &self.agents[i].state,
                &self.buf,
                dt,
            )
            .map_err(|source| SimError::Control {
                agent: self.agents[i].id.clone(),
                t: self.t,
                source,
            })?;
            outs.push((i, out));
        }
        for (i, out) in outs {
            let a = &mut self.agents[i];
            a.stats.total += out.e * dt;
            a.stats.max = a.stats.max.max(out.e);
            a.stats.min = a.stats.min.min(out.e);
            a.stats.steps += 1;
            if out.mode == Mode::Relaxed {
                a.stats.relaxed_steps += 1;
            }
            a.state = integrate(&a.state, out.command, dt);
            a.omega = out.command.omega;
            a.last = Some(out);
        }
        self.steps += 1;
        self.t = self.steps as f64 * dt;
        Ok(())
    }
}

pub use anseroids_model::leader_of;

/// Uniform hash grid with cells the size of the largest wake reach: every source that can
/// affect a point lies in the 3×3 cells around it.
struct Grid {
    cell: f64,
    cells: HashMap<(i64, i64), Vec<usize>>,
}

impl Grid {
    fn new(sources: &[Source], reach: f64) -> Self {
        let cell = reach.max(1e-9);
        let mut cells: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
        for (j, s) in sources.iter().enumerate() {
            cells.entry(Self::key(cell, &s.pos)).or_default().push(j);
        }
        Self { cell, cells }
    }

    fn key(cell: f64, p: &Vector2<f64>) -> (i64, i64) {
        ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64)
    }

    /// Visits candidates in a fixed order (cell by cell, insertion order inside), so runs are
    /// deterministic whatever the hash map's layout.
    fn for_each_near(&self, p: &Vector2<f64>, mut f: impl FnMut(usize)) {
        let (cx, cy) = Self::key(self.cell, p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                if let Some(v) = self.cells.get(&(cx + dx, cy + dy)) {
                    v.iter().for_each(|&j| f(j));
                }
            }
        }
    }
}
