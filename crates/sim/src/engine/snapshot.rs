//! The state every planner of a step reads, and the agents packed as wake sources.

use super::grid::Grid;
use super::Simulator;
use crate::scenario::NeighbourSpeed;
use model::{AgentState, Scratch, SeenAgent, VOrder, Vector2};
use std::sync::Arc;

impl Simulator<'_> {
    /// The state every planner of this step reads.
    pub(super) fn snapshot(&mut self, report_moment: bool) {
        // Workers drop their handle before replying, so this is the only one left and the
        // buffers are reused; a copy only if a worker died holding one.
        if let Some(p) = self.perception.as_mut() {
            p.update(&self.agents);
        }
        let seen = self.perception.as_ref().map(|p| &p.seen);
        let snap = Arc::make_mut(&mut self.snap);
        let speed_of = self.scenario.file.controller.neighbour_speed;
        snap.report_moment = report_moment;
        snap.t = self.t;
        snap.active.clear();
        snap.active
            .extend((0..self.agents.len()).filter(|&i| self.agents[i].active));
        snap.states.clear();
        snap.states
            .extend(snap.active.iter().map(|&i| self.agents[i].state));
        snap.packed.clear();
        snap.packed
            .extend(snap.active.iter().enumerate().map(|(k, &i)| {
                // What the others see of agent i: its state, or its noisy, delayed pose.
                let st = seen.map_or(&self.agents[i].state, |s| &s[i]);
                let model = &self.scenario.agents[i].model;
                let speed = match speed_of {
                    NeighbourSpeed::Measured => st.v,
                    NeighbourSpeed::IsolatedOptimum => model.v_iso,
                };
                // Source::new's heading vector, without copying the wake into every source.
                let (sn, cs) = st.theta.sin_cos();
                Packed {
                    pos: st.pos,
                    dir: Vector2::new(cs, sn),
                    speed,
                    k: k as u32,
                    wake: self.plan.wake_of[i],
                }
            }));
        // The V order as every agent sees it (the broadcast poses are the same for all), by
        // active index.
        if let Some(ss) = self.plan.ctrl.seat_seeking {
            let (sn, cs) = self.plan.ctrl.theta_g.sin_cos();
            snap.poses.clear();
            snap.poses.extend(snap.packed.iter().map(|p| SeenAgent {
                pos: p.pos,
                dir: p.dir,
            }));
            // Every agent of the default flock shares one wake model: its seat geometry.
            let model = &self.scenario.agents[0].model;
            // Last step's order becomes `previous`; its buffers take this one's.
            std::mem::swap(&mut snap.order, &mut snap.previous);
            ss.order_into(
                &Vector2::new(cs, sn),
                &snap.poses,
                model.params.wake.mu,
                model.seat_y,
                Some(&snap.previous),
                &mut snap.scratch,
                &mut snap.order,
            );
        }
        snap.use_grid = snap.active.len() > self.brute_force_max;
        if snap.use_grid {
            snap.grid.rebuild(&mut snap.packed, self.plan.reach);
        }
    }
}

/// One active agent as a wake source, packed for the neighbour loop (48 bytes): a [`model::Source`]
/// carries its whole wake model, and visiting ~25 candidates of 200 bytes each per agent
/// cost more than evaluating the wakes; the wake is an index into the fleet's distinct wakes.
#[derive(Debug, Clone, Copy)]
pub(super) struct Packed {
    /// World position, m.
    pub(super) pos: Vector2<f64>,
    /// (cos θ, sin θ) of the heading.
    pub(super) dir: Vector2<f64>,
    /// Forward speed the fields assume, m/s.
    pub(super) speed: f64,
    /// Index among this step's active agents.
    pub(super) k: u32,
    /// Index into [`Simulator::wakes`].
    pub(super) wake: u32,
}

/// One step's state as every planner reads it, refilled in place each step (a step
/// allocates nothing once warm).
#[derive(Default, Clone)]
pub(super) struct Snapshot {
    /// Agent indices of this step's active agents.
    pub(super) active: Vec<usize>,
    /// Their states, in `active` order.
    pub(super) states: Vec<AgentState>,
    /// The active agents as sources: in `active` order, or in grid order once the grid is
    /// built (then `grid.slot[k]` is where active agent k went).
    pub(super) packed: Vec<Packed>,
    pub(super) use_grid: bool,
    pub(super) grid: Grid,
    /// Evaluate M for every agent (a recorded step).
    pub(super) report_moment: bool,
    /// Time of the step, s.
    pub(super) t: f64,
    /// Under `seat_seeking`, the V order of the packed poses (indices are active indices until
    /// the grid sorts `packed`: it is built before).
    pub(super) order: VOrder,
    /// The last step's order (same buffers, swapped each step).
    pub(super) previous: VOrder,
    pub(super) poses: Vec<SeenAgent>,
    pub(super) scratch: Scratch,
}

impl Snapshot {
    /// Smallest squared distance between two of the true states, m² (the planners measure
    /// it to what they see, which noise and delay move): [`min_sep2`] over them.
    pub(super) fn true_min_sep2(&self, buf: &mut Vec<Vector2<f64>>) -> f64 {
        buf.clear();
        buf.extend(self.states.iter().map(|s| s.pos));
        min_sep2(buf)
    }
}

/// Smallest squared distance between two of `points` (m²; ∞ with fewer than two), the same
/// value as comparing every pair, by a sweep along the axis of the larger spread (sorts
/// `points`): a pair is compared only while its gap along that axis alone is below the
/// smallest distance so far. O(N log N) for a line, O(N·√N) for a square grid, instead of
/// N²/2 pairs. Exact: the squared gap along the axis is one term of the squared distance,
/// and both round the same, so no pair the sweep skips could be nearer.
pub(super) fn min_sep2(points: &mut [Vector2<f64>]) -> f64 {
    let spread = |f: fn(&Vector2<f64>) -> f64| {
        let (lo, hi) = points
            .iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        hi - lo
    };
    let axis = usize::from(spread(|p| p.y) > spread(|p| p.x));
    points.sort_unstable_by(|a, b| a[axis].total_cmp(&b[axis]));
    let mut m = f64::INFINITY;
    for (k, a) in points.iter().enumerate() {
        for b in &points[k + 1..] {
            let gap = b[axis] - a[axis];
            if gap * gap >= m {
                break;
            }
            m = m.min((a - b).norm_squared());
        }
    }
    m
}
