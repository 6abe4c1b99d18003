//! One agent's step from the snapshot: its candidates, its fields, its controller.

use super::batch::Batch;
use super::snapshot::{Packed, Snapshot};
use super::SimError;
use crate::scenario::Scenario;
use model::{
    fields_at, step_perceived, step_with_fields, step_with_sources, to_local, AgentState,
    ConstraintForm, ControllerParams, FieldSum, Fields, Neighbour, PairEffect, SeatAim, Sensed,
    Source, StepOutput, Vector2, Wake,
};

/// What a planner needs besides the snapshot: the scenario and the fleet's wakes.
#[derive(Clone)]
pub(super) struct Plan<'s> {
    pub(super) scenario: &'s Scenario,
    pub(super) ctrl: ControllerParams,
    /// Largest wake reach, m.
    pub(super) reach: f64,
    /// The fleet's distinct wakes, and each agent's index into them.
    pub(super) wakes: Vec<Wake>,
    pub(super) wake_of: Vec<u32>,
}

impl Plan<'_> {
    /// The steps of the snapshot's active agents `ks` (indices into `snap.active`), appended
    /// to `outs` in order; the smallest squared distance from one of them to another agent, m².
    pub(super) fn range(
        &self,
        snap: &Snapshot,
        ks: std::ops::Range<usize>,
        batch: &mut Batch,
        outs: &mut Vec<(usize, StepOutput)>,
    ) -> Result<f64, SimError> {
        let dt = self.scenario.file.dt;
        let reach2 = self.reach * self.reach;
        let mut memo = None;
        let mut min_sep2_all = f64::INFINITY;
        let wakes = &self.wakes[..];
        for k in ks {
            let i = snap.active[k];
            // The receiver's own position is its true state (the packed one is what the
            // others see of it); without perception the two are the same bits.
            let me = snap.states[k].pos;
            let runs = if snap.use_grid {
                snap.grid.runs_near(&me, &mut memo)
            } else {
                [(0, snap.packed.len()), (0, 0), (0, 0)]
            };
            let spec = &self.scenario.agents[i];
            let b = spec.model.b();
            let moment = snap.report_moment || spec.model.params.kappa != 0.0;
            let cands = Candidates {
                packed: &snap.packed,
                runs,
                k: k as u32,
                me,
                reach2,
            };
            let state = &snap.states[k];
            if self.ctrl.seat_seeking.is_some() || self.ctrl.separation.is_some() {
                let (out, min_sep2) =
                    self.step_seeing(&cands, spec, state, moment, snap, k, batch, dt)?;
                min_sep2_all = min_sep2_all.min(min_sep2);
                outs.push((i, out));
                continue;
            }
            let (fields, min_sep2) = if moment {
                cands.fields::<true>(|c, x, y| wakes[c.wake as usize].effect(b, x, y))
            } else if let [wake] = wakes {
                batch.upwash_fields(&cands, wake, b)
            } else {
                cands.fields::<false>(|c, x, y| wakes[c.wake as usize].upwash_pair(b, x, y))
            };
            min_sep2_all = min_sep2_all.min(min_sep2);
            let stepped = match self.ctrl.constraint {
                ConstraintForm::Linearised => {
                    step_with_fields(&spec.model, &self.ctrl, state, &fields, dt)
                }
                // The next state is evaluated from the sources themselves, and its E(p, t)
                // from the same ones (the two are differenced): the paper's method, not the
                // fast path.
                ConstraintForm::NextState => {
                    let mut near = Vec::new();
                    cands.visit(|c, _, _| {
                        near.push(Source {
                            pos: c.pos,
                            dir: c.dir,
                            speed: c.speed,
                            wake: wakes[c.wake as usize],
                        })
                    });
                    let fields = fields_at(&state.pos, b, &near);
                    step_with_sources(&spec.model, &self.ctrl, state, &fields, &near, dt)
                }
            };
            let mut out = stepped.map_err(|source| SimError::Control {
                agent: spec.id.clone(),
                t: snap.t,
                source,
            })?;
            if !moment {
                out.m = f64::NAN;
            }
            outs.push((i, out));
        }
        Ok(min_sep2_all)
    }
}

impl Plan<'_> {
    /// One agent's step with the controller's own perception rows: the fields it receives,
    /// the wakes weighted by `ahead` for the flock-cost row, and its neighbours for the
    /// separation rows. The smallest squared distance to a candidate, m².
    #[allow(clippy::too_many_arguments)]
    pub(super) fn step_seeing(
        &self,
        cands: &Candidates,
        spec: &crate::scenario::AgentSpec,
        state: &AgentState,
        moment: bool,
        snap: &Snapshot,
        k: usize,
        batch: &mut Batch,
        dt: f64,
    ) -> Result<(StepOutput, f64), SimError> {
        let b = spec.model.b();
        let wakes = &self.wakes[..];
        let (sn, cs) = self.ctrl.theta_g.sin_cos();
        let goal = Vector2::new(cs, sn);
        let range2 = self.ctrl.separation.map_or(0.0, |s| s.range_m * s.range_m);
        // The predecessor (an active index), and whether this agent leads.
        let seeking = self.ctrl.seat_seeking.is_some();
        let pred = if seeking {
            snap.order.pred.get(k).copied().flatten()
        } else {
            None
        };
        let mut phys = FieldSum::<true>::default();
        let mut seek = FieldSum::<true>::default();
        batch.neighbours.clear();
        let nbs = &mut batch.neighbours;
        let mut pred_seen = None;
        let min_sep2 = cands.visit(|c, x, y| {
            let wake = &wakes[c.wake as usize];
            let e = if moment {
                wake.effect(b, x, y)
            } else {
                wake.upwash_pair(b, x, y)
            };
            phys.add(&c.dir, c.speed, &e);
            // Under seat seeking the row reads the predecessor's wake alone.
            if !seeking || pred == Some(c.k as usize) {
                seek.add(&c.dir, c.speed, &e);
            }
            if (c.pos - cands.me).norm_squared() <= range2 {
                nbs.push(Neighbour {
                    pos: c.pos,
                    vel: c.dir * c.speed,
                });
            }
        });
        if let Some(p) = pred {
            // The predecessor as seen, whether or not its wake reaches this agent.
            let q = if snap.use_grid {
                &snap.packed[snap.grid.slot[p]]
            } else {
                &snap.packed[p]
            };
            pred_seen = Some((q.pos, q.speed));
        }
        let aim = match (pred_seen, snap.order.side.get(k)) {
            (Some((pos, speed)), Some(&side)) => Some(SeatAim::new(
                &goal,
                &pos,
                speed,
                side,
                spec.model.params.wake.mu,
                spec.model.seat_y,
            )),
            _ => None,
        };
        let seen = Sensed {
            fields: phys.fields(),
            seek: seek.fields(),
            neighbours: &batch.neighbours,
            aim,
        };
        let mut out =
            step_perceived(&spec.model, &self.ctrl, state, &seen, dt).map_err(|source| {
                SimError::Control {
                    agent: spec.id.clone(),
                    t: snap.t,
                    source,
                }
            })?;
        if !moment {
            out.m = f64::NAN;
        }
        Ok((out, min_sep2))
    }
}

/// The sources one receiver visits: runs of the packed array (cell by cell).
pub(super) struct Candidates<'a> {
    pub(super) packed: &'a [Packed],
    pub(super) runs: [(usize, usize); 3],
    /// The receiver, which is skipped.
    pub(super) k: u32,
    /// The receiver's position, m.
    pub(super) me: Vector2<f64>,
    /// Squared reach, m²: farther sources add exactly nothing.
    pub(super) reach2: f64,
}

impl Candidates<'_> {
    /// Visits every candidate once, in order, and returns the smallest squared distance (m²)
    /// to any of them; `near` gets those within reach and the receiver in their frame (m).
    #[inline(always)]
    pub(super) fn visit(&self, mut near: impl FnMut(&Packed, f64, f64)) -> f64 {
        let mut min_sep2 = f64::INFINITY;
        for &(lo, hi) in &self.runs {
            for c in &self.packed[lo..hi] {
                if c.k == self.k {
                    continue;
                }
                let d2 = (c.pos - self.me).norm_squared();
                // Positions are finite, so no NaN: a plain compare keeps the chain short.
                if d2 < min_sep2 {
                    min_sep2 = d2;
                }
                // Beyond the largest reach a wake is exactly zero (the cut-off).
                if d2 <= self.reach2 {
                    let (x, y) = to_local(&c.pos, &c.dir, &self.me);
                    near(c, x, y);
                }
            }
        }
        min_sep2
    }

    /// The fields at the receiver summed in candidate order, and the smallest squared
    /// distance (m²) to a candidate.
    #[inline(always)]
    pub(super) fn fields<const MOMENT: bool>(
        &self,
        effect: impl Fn(&Packed, f64, f64) -> PairEffect,
    ) -> (Fields, f64) {
        let mut sum = FieldSum::<MOMENT>::default();
        let min_sep2 = self.visit(|c, x, y| sum.add(&c.dir, c.speed, &effect(c, x, y)));
        (sum.fields(), min_sep2)
    }

    /// How many candidates the runs hold (an upper bound on those within reach).
    pub(super) fn len(&self) -> usize {
        self.runs.iter().map(|(lo, hi)| hi - lo).sum()
    }
}
