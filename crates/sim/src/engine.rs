//! The fixed-step, deterministic fleet simulator: every agent plans from the same snapshot,
//! then all move. Same scenario and seed, same trajectory, bit for bit.

use crate::scenario::{NeighbourSpeed, Scenario};
use model::{
    fields_at, integrate, step_with_sources, upwash_fields_at, AgentState, ControlError,
    ControllerParams, Mode, Source, StepOutput, Vector2,
};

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
    /// Fleets up to this size are searched exhaustively (tests lower it to compare the grid).
    brute_force_max: usize,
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
            brute_force_max: BRUTE_FORCE_MAX,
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

    /// Advances one step of dt, evaluating every field the step reports (W, M, E).
    pub fn step(&mut self) -> Result<(), SimError> {
        self.advance(true)
    }

    /// Advances one step of dt as [`Simulator::step`] does, with the same commands and states,
    /// but skips the rolling moment M of agents whose κ = 0 (their controller never reads it):
    /// their `last.m` is NaN, "not evaluated", and their `last.e` is −W as always. The run
    /// loop takes it for the steps it does not record.
    pub fn step_control_only(&mut self) -> Result<(), SimError> {
        self.advance(false)
    }

    fn advance(&mut self, report_moment: bool) -> Result<(), SimError> {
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
        let grid = (active.len() > self.brute_force_max).then(|| Grid::new(&sources, self.reach));

        let mut outs: Vec<(usize, StepOutput)> = Vec::with_capacity(active.len());
        let mut memo = None;
        for (k, &i) in active.iter().enumerate() {
            // Candidates are gathered as indices and the fields summed over references: a
            // Source carries its whole wake model, and copying tens of them per agent per step
            // cost more than evaluating them.
            self.buf_idx.clear();
            let me = sources[k].pos;
            let mut min_sep2 = f64::INFINITY;
            let reach2 = self.reach * self.reach;
            let mut consider = |j: usize, idx: &mut Vec<usize>| {
                if j != k {
                    let d2 = (sources[j].pos - me).norm_squared();
                    // Positions are finite, so no NaN: a plain compare keeps the chain short.
                    if d2 < min_sep2 {
                        min_sep2 = d2;
                    }
                    // Beyond the largest reach a wake is exactly zero (the cut-off).
                    if d2 <= reach2 {
                        idx.push(j);
                    }
                }
            };
            match &grid {
                None => (0..sources.len()).for_each(|j| consider(j, &mut self.buf_idx)),
                Some(g) => g.for_each_near(&me, &mut memo, |j| consider(j, &mut self.buf_idx)),
            }
            self.min_separation = self.min_separation.min(min_sep2.sqrt());
            let spec = &self.scenario.agents[i];
            let state = &self.agents[i].state;
            let near = self.buf_idx.iter().map(|&j| &sources[j]);
            let moment = report_moment || spec.model.params.kappa != 0.0;
            let fields = if moment {
                fields_at(&state.pos, spec.model.b(), near)
            } else {
                upwash_fields_at(&state.pos, spec.model.b(), near)
            };
            let near = self.buf_idx.iter().map(|&j| &sources[j]);
            let mut out = step_with_sources(&spec.model, &self.ctrl, state, &fields, near, dt)
                .map_err(|source| SimError::Control {
                    agent: self.agents[i].id.clone(),
                    t: self.t,
                    source,
                })?;
            if !moment {
                out.m = f64::NAN;
            }
            outs.push((i, out));
        }
        let in_window = self.t >= self.scenario.file.duration_s - SAVING_WINDOW_S - 1e-9;
        for (i, out) in outs {
            let a = &mut self.agents[i];
            if in_window {
                let drag = &self.scenario.agents[i].model.params.drag;
                let b = self.scenario.agents[i].model.b();
                a.stats.window_drag += drag.drag(out.command.v, drag.upwash_speed(out.w, b));
                a.stats.window_steps += 1;
            }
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

pub use model::leader_of;

/// Uniform grid with cells the size of the largest wake reach: every source that can affect
/// a point lies in the 3×3 cells around it. Stored as (cell, index) pairs sorted by cell, so
/// a step allocates once and visits candidates in a fixed order (cell by cell, ascending
/// index inside): runs are deterministic.
struct Grid {
    cell: f64,
    entries: Vec<((i64, i64), usize)>,
}

/// A cell and the three runs of [`Grid::entries`] around it.
type CellRuns = ((i64, i64), [(usize, usize); 3]);

impl Grid {
    fn new(sources: &[Source], reach: f64) -> Self {
        let cell = reach.max(1e-9);
        let mut entries: Vec<((i64, i64), usize)> = sources
            .iter()
            .enumerate()
            .map(|(j, s)| (Self::key(cell, &s.pos), j))
            .collect();
        entries.sort_unstable();
        Self { cell, entries }
    }

    fn key(cell: f64, p: &Vector2<f64>) -> (i64, i64) {
        ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64)
    }

    /// The three runs of `entries` holding the 3×3 cells around `p`'s cell: cells
    /// (cx+dx, cy−1..=cy+1) are contiguous in the sorted order.
    fn runs_near(&self, p: &Vector2<f64>) -> CellRuns {
        let (cx, cy) = Self::key(self.cell, p);
        let mut runs = [(0, 0); 3];
        for (r, dx) in runs.iter_mut().zip(-1..=1) {
            let lo = self.entries.partition_point(|e| e.0 < (cx + dx, cy - 1));
            let hi = self.entries.partition_point(|e| e.0 <= (cx + dx, cy + 1));
            *r = (lo, hi);
        }
        ((cx, cy), runs)
    }

    /// Visits the candidates around `p`. `memo` keeps the last cell's runs: consecutive agents
    /// usually share a cell, and the binary searches were a tenth of a step at N = 1000.
    fn for_each_near(
        &self,
        p: &Vector2<f64>,
        memo: &mut Option<CellRuns>,
        mut f: impl FnMut(usize),
    ) {
        let key = Self::key(self.cell, p);
        let runs = match memo {
            Some((k, runs)) if *k == key => *runs,
            _ => {
                let m = self.runs_near(p);
                *memo = Some(m);
                m.1
            }
        };
        for (lo, hi) in runs {
            self.entries[lo..hi].iter().for_each(|e| f(e.1));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    /// The agents after `steps` of [`Simulator::step`] and of [`Simulator::step_control_only`].
    fn run_both(config: &str, steps: usize) -> (Vec<SimAgent>, Vec<SimAgent>) {
        let text = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../config")
                .join(config),
        )
        .expect("config file")
        .replace("solver: clarabel", "solver: active_set");
        let sc = Scenario::from_yaml(&text, Path::new(config)).expect("valid");
        let (mut full, mut lean) = (Simulator::new(&sc), Simulator::new(&sc));
        for _ in 0..steps {
            full.step().expect("full step");
            lean.step_control_only().expect("control-only step");
        }
        (full.agents, lean.agents)
    }

    #[test]
    fn skipping_the_moment_at_kappa_zero_flies_the_same_flock() {
        let (full, lean) = run_both("flock11.yaml", 500);
        for (f, l) in full.iter().zip(&lean) {
            // W takes another closed form (one logarithm): equal up to rounding.
            assert!(
                (f.state.pos - l.state.pos).norm() < 1e-9,
                "{} moved apart",
                f.id
            );
            let (fo, lo) = (f.last.expect("stepped"), l.last.expect("stepped"));
            assert!((fo.w - lo.w).abs() <= 1e-9 * (1.0 + fo.w.abs()));
            assert_eq!(fo.mode, lo.mode);
            assert!(
                fo.m.is_finite() && lo.m.is_nan(),
                "M is reported as not evaluated"
            );
        }
    }

    #[test]
    fn agents_with_a_rolling_moment_cost_always_get_it() {
        let (full, lean) = run_both("pair.yaml", 300);
        for (f, l) in full.iter().zip(&lean) {
            assert_eq!(f.state.pos, l.state.pos, "{}", f.id);
            assert_eq!(f.last.map(|o| o.m), l.last.map(|o| o.m));
        }
    }

    #[test]
    fn spatial_grid_finds_every_wake_the_exhaustive_search_finds() {
        let text = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/flock11.yaml"),
        )
        .expect("config/flock11.yaml")
        .replace("count: 11", "count: 40")
        .replace("solver: clarabel", "solver: active_set")
        .replace("spacing_m: 0.5", "spacing_m: 0.3");
        let sc = Scenario::from_yaml(&text, Path::new("grid-test")).expect("valid");
        let mut grid = Simulator::new(&sc);
        grid.brute_force_max = 0;
        let mut brute = Simulator::new(&sc);
        brute.brute_force_max = usize::MAX;
        for _ in 0..300 {
            grid.step().expect("grid step");
            brute.step().expect("brute step");
        }
        let mut helped = 0;
        for (g, b) in grid.agents.iter().zip(&brute.agents) {
            // Same wakes, summed in another order: equal up to rounding.
            assert!(
                (g.state.pos - b.state.pos).norm() < 1e-9,
                "{} moved apart",
                g.id
            );
            let (gw, bw) = (g.last.map(|o| o.w), b.last.map(|o| o.w));
            let (gw, bw) = (gw.unwrap_or(f64::NAN), bw.unwrap_or(f64::NAN));
            assert!(
                (gw - bw).abs() <= 1e-9 * (1.0 + bw.abs()),
                "{}: W {gw} vs {bw}",
                g.id
            );
            if bw > 0.0 {
                helped += 1;
            }
        }
        assert!(
            helped > 30,
            "the test fleet must actually interact ({helped})"
        );
        assert!((grid.min_separation - brute.min_separation).abs() < 1e-12);
    }
}
