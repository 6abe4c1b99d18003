//! The fixed-step, deterministic fleet simulator: every agent plans from the same snapshot,
//! then all move. Same scenario and seed, same trajectory, bit for bit.

use crate::scenario::{NeighbourSpeed, Scenario};
use model::{
    fields_at, integrate, step_perceived, step_with_fields, step_with_sources, to_local,
    AgentState, ConstraintForm, ControlError, ControllerParams, FieldSum, Fields, Mode, Neighbour,
    PairEffect, Scratch, SeatAim, SeenAgent, Sensed, Source, StepOutput, SwitchState, Upwash,
    VOrder, Vector2, Wake, LANES,
};
use std::sync::Arc;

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
}

/// Noisy, delayed poses of every agent as the others see them (scenario `perception`).
struct Perceived {
    /// Delay in whole steps.
    delay_steps: usize,
    /// Position noise per coordinate, m (standard deviation).
    noise_m: f64,
    rng: rand_chacha::ChaCha8Rng,
    /// Each agent's last `delay_steps + 1` states while it is active, oldest first.
    history: Vec<std::collections::VecDeque<AgentState>>,
    /// Each agent's pose as broadcast this step.
    seen: Vec<AgentState>,
}

impl Perceived {
    /// Keeps the noise apart from the line's jitter, which the same seed drives.
    const STREAM: u64 = 0x7065_7263_6570_7421;

    fn new(p: &crate::scenario::Perception, dt: f64, seed: u64, n: usize) -> Self {
        use rand::SeedableRng;
        Self {
            delay_steps: (p.delay_s / dt).round() as usize,
            noise_m: p.position_noise_m,
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ Self::STREAM),
            history: vec![std::collections::VecDeque::new(); n],
            seen: Vec::with_capacity(n),
        }
    }

    /// One standard normal draw (Box–Muller; two uniforms per draw keep the stream simple).
    fn gauss(&mut self) -> f64 {
        use rand::Rng;
        let u1: f64 = 1.0 - self.rng.gen::<f64>(); // (0, 1]: ln is finite
        let u2: f64 = self.rng.gen();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// This step's broadcast poses, from the agents' states now (in agent order).
    fn update(&mut self, agents: &[SimAgent]) {
        self.seen.clear();
        for (i, a) in agents.iter().enumerate() {
            let h = &mut self.history[i];
            if !a.active {
                h.clear();
                self.seen.push(a.state);
                continue;
            }
            h.push_back(a.state);
            while h.len() > self.delay_steps + 1 {
                h.pop_front();
            }
            let mut s = h.front().copied().unwrap_or(a.state);
            if self.noise_m > 0.0 {
                let (dx, dy) = (self.gauss(), self.gauss());
                s.pos += Vector2::new(dx, dy) * self.noise_m;
            }
            self.seen.push(s);
        }
    }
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

    /// Plans the following steps on `n` more threads of `scope` (the calling thread plans too):
    /// each thread takes a contiguous share of the agents, all from the same snapshot, and
    /// the shares are joined in agent order, so the flock is the same, bit for bit, whatever
    /// the thread count (each thread has its own solver; a step's answer depends on its data
    /// only). The workers stop when the simulator is dropped.
    pub fn spawn_workers<'scope>(&mut self, scope: &'scope std::thread::Scope<'scope, '_>, n: usize)
    where
        's: 'scope,
    {
        let (reply_tx, reply_rx) = std::sync::mpsc::channel::<Reply>();
        let mut tasks = Vec::with_capacity(n);
        for _ in 0..n {
            let (tx, rx) = std::sync::mpsc::channel::<Task>();
            let (reply, plan) = (reply_tx.clone(), self.plan.clone());
            scope.spawn(move || {
                let mut batch = Batch::default();
                while let Ok(Task {
                    snap,
                    ks,
                    mut outs,
                    slot,
                }) = rx.recv()
                {
                    outs.clear();
                    // A panic still answers (as an error), so the caller never waits on a
                    // share that will not come.
                    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                        plan.range(&snap, ks, &mut batch, &mut outs)
                    }))
                    .unwrap_or(Err(SimError::Worker));
                    // The snapshot goes before the reply, so the caller may reuse it.
                    drop(snap);
                    if reply.send((slot, r.map(|m| (m, outs)))).is_err() {
                        break;
                    }
                }
            });
            tasks.push(tx);
        }
        self.workers = Some(Workers {
            tasks,
            replies: reply_rx,
            spare: Vec::new(),
        });
    }

    fn advance(&mut self, report_moment: bool) -> Result<(), SimError> {
        self.update_membership();
        let dt = self.scenario.file.dt;
        self.snapshot(report_moment);
        let mut outs = std::mem::take(&mut self.outs);
        outs.clear();
        let res = self.plan_all(&mut outs);
        let res = match (res, self.perception.is_some()) {
            (Ok(_), true) => Ok(self.snap.true_min_sep2()),
            (r, _) => r,
        };
        if let Ok(min_sep2) = res {
            self.min_separation = self.min_separation.min(min_sep2.sqrt());
            self.apply(&outs);
        }
        self.outs = outs;
        res?;
        self.steps += 1;
        self.t = self.steps as f64 * dt;
        Ok(())
    }

    /// The state every planner of this step reads.
    fn snapshot(&mut self, report_moment: bool) {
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

    /// Every active agent's step from the snapshot, into `outs` in agent order (nothing moves
    /// yet), shared with the workers if there are any; the smallest squared separation, m².
    fn plan_all(&mut self, outs: &mut Vec<(usize, StepOutput)>) -> Result<f64, SimError> {
        let n = self.snap.active.len();
        let Some(w) = self.workers.as_mut().filter(|w| n > w.tasks.len()) else {
            return self.plan.range(&self.snap, 0..n, &mut self.batch, outs);
        };
        let parts = w.tasks.len() + 1;
        let share = |p: usize| p * n / parts..(p + 1) * n / parts;
        let mut sent = 0;
        for (p, tx) in w.tasks.iter().enumerate() {
            let task = Task {
                snap: Arc::clone(&self.snap),
                ks: share(p + 1),
                outs: w.spare.pop().unwrap_or_default(),
                slot: p,
            };
            if tx.send(task).is_ok() {
                sent += 1;
            }
        }
        let mine = self.plan.range(&self.snap, share(0), &mut self.batch, outs);
        let mut got: Vec<Option<Result<(f64, Vec<_>), SimError>>> =
            (0..parts - 1).map(|_| None).collect();
        for _ in 0..sent {
            match w.replies.recv() {
                Ok((slot, r)) => got[slot] = Some(r),
                Err(_) => break,
            }
        }
        let mut min_sep2 = mine?;
        for r in got {
            let (m, mut theirs) = r.ok_or(SimError::Worker)??;
            min_sep2 = min_sep2.min(m);
            outs.append(&mut theirs);
            w.spare.push(theirs);
        }
        Ok(min_sep2)
    }

    /// Moves every planned agent and books its costs.
    fn apply(&mut self, outs: &[(usize, StepOutput)]) {
        let dt = self.scenario.file.dt;
        let in_window = self.t >= self.scenario.file.duration_s - SAVING_WINDOW_S - 1e-9;
        let switch = self.plan.ctrl.leader_switch;
        for &(i, planned) in outs {
            let a = &mut self.agents[i];
            let mut out = planned;
            // The leader-switch rule steers around the controller (its own clock, the others).
            if let Some(ls) = &switch {
                let model = &self.scenario.agents[i].model;
                let theta_g = self.plan.ctrl.theta_g;
                // The others as the controller saw them this step (noisy, delayed poses under
                // `perception`), as the node reads them from its neighbour poses.
                let snap = &self.snap;
                let around = ls.surroundings(
                    a.state.pos,
                    theta_g,
                    snap.packed
                        .iter()
                        .filter(|p| snap.active[p.k as usize] != i)
                        .map(|p| p.pos),
                );
                out.command = ls.steer(
                    &mut a.switch,
                    model,
                    &a.state,
                    out.command,
                    out.e,
                    theta_g,
                    dt,
                    &around,
                );
            }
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
    }
}

/// What a planner needs besides the snapshot: the scenario and the fleet's wakes.
#[derive(Clone)]
struct Plan<'s> {
    scenario: &'s Scenario,
    ctrl: ControllerParams,
    /// Largest wake reach, m.
    reach: f64,
    /// The fleet's distinct wakes, and each agent's index into them.
    wakes: Vec<Wake>,
    wake_of: Vec<u32>,
}

impl Plan<'_> {
    /// The steps of the snapshot's active agents `ks` (indices into `snap.active`), appended
    /// to `outs` in order; the smallest squared distance from one of them to another agent, m².
    fn range(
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
    fn step_seeing(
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

/// One share of a step for a worker: the snapshot, the agents (indices into its `active`),
/// a buffer for the answers and which share it is.
struct Task {
    snap: Arc<Snapshot>,
    ks: std::ops::Range<usize>,
    outs: Vec<(usize, StepOutput)>,
    slot: usize,
}

/// A worker's answer: its share and the steps (or the first error) with the smallest squared
/// separation, m².
type Reply = (usize, Result<(f64, Vec<(usize, StepOutput)>), SimError>);

/// The planning threads of [`Simulator::spawn_workers`].
struct Workers {
    tasks: Vec<std::sync::mpsc::Sender<Task>>,
    replies: std::sync::mpsc::Receiver<Reply>,
    /// Answer buffers back from the workers, sent out again next step.
    spare: Vec<Vec<(usize, StepOutput)>>,
}

/// The sources one receiver visits: runs of the packed array (cell by cell).
struct Candidates<'a> {
    packed: &'a [Packed],
    runs: [(usize, usize); 3],
    /// The receiver, which is skipped.
    k: u32,
    /// The receiver's position, m.
    me: Vector2<f64>,
    /// Squared reach, m²: farther sources add exactly nothing.
    reach2: f64,
}

impl Candidates<'_> {
    /// Visits every candidate once, in order, and returns the smallest squared distance (m²)
    /// to any of them; `near` gets those within reach and the receiver in their frame (m).
    #[inline(always)]
    fn visit(&self, mut near: impl FnMut(&Packed, f64, f64)) -> f64 {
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
    fn fields<const MOMENT: bool>(
        &self,
        effect: impl Fn(&Packed, f64, f64) -> PairEffect,
    ) -> (Fields, f64) {
        let mut sum = FieldSum::<MOMENT>::default();
        let min_sep2 = self.visit(|c, x, y| sum.add(&c.dir, c.speed, &effect(c, x, y)));
        (sum.fields(), min_sep2)
    }

    /// How many candidates the runs hold (an upper bound on those within reach).
    fn len(&self) -> usize {
        self.runs.iter().map(|(lo, hi)| hi - lo).sum()
    }
}

pub use model::leader_of;

/// One active agent as a wake source, packed for the neighbour loop (48 bytes): a [`model::Source`]
/// carries its whole wake model, and visiting ~25 candidates of 200 bytes each per agent
/// cost more than evaluating the wakes; the wake is an index into the fleet's distinct wakes.
#[derive(Debug, Clone, Copy)]
struct Packed {
    /// World position, m.
    pos: Vector2<f64>,
    /// (cos θ, sin θ) of the heading.
    dir: Vector2<f64>,
    /// Forward speed the fields assume, m/s.
    speed: f64,
    /// Index among this step's active agents.
    k: u32,
    /// Index into [`Simulator::wakes`].
    wake: u32,
}

/// The candidates of one receiver within reach, in visiting order, for
/// [`Wake::upwash_batch`]: one fleet-wide wake, so all of them go through one batched call
/// (inlined exp and log, several receivers per instruction) and are then summed in the same
/// order as [`Candidates::fields`] sums them.
#[derive(Default)]
struct Batch {
    /// The receiver in each candidate's frame, m.
    x: Vec<f64>,
    y: Vec<f64>,
    dir: Vec<Vector2<f64>>,
    speed: Vec<f64>,
    w: Vec<f64>,
    dw_dx: Vec<f64>,
    dw_dy: Vec<f64>,
    /// The receiver's neighbours for its separation rows.
    neighbours: Vec<Neighbour>,
}

impl Batch {
    /// [`Candidates::fields`] without the moment, for a fleet whose agents share `wake`.
    fn upwash_fields(&mut self, cands: &Candidates, wake: &Wake, b: f64) -> (Fields, f64) {
        // Sized once to the candidate count and written by index: four pushes per candidate
        // (capacity checks and length updates) cost as much as the wake.
        // Room for the padding to whole vectors, too.
        let cap = cands.len() + LANES;
        if self.x.len() < cap {
            self.x.resize(cap, 0.0);
            self.y.resize(cap, 0.0);
            self.dir.resize(cap, Vector2::zeros());
            self.speed.resize(cap, 0.0);
            self.w.resize(cap, 0.0);
            self.dw_dx.resize(cap, 0.0);
            self.dw_dy.resize(cap, 0.0);
        }
        let mut n = 0;
        let (xs, ys, dirs, speeds) = (&mut self.x, &mut self.y, &mut self.dir, &mut self.speed);
        let min_sep2 = cands.visit(|c, x, y| {
            xs[n] = x;
            ys[n] = y;
            dirs[n] = c.dir;
            speeds[n] = c.speed;
            n += 1;
        });
        // Pad to whole vectors with receivers out of range (their w is 0 and not summed): the
        // vectorised loop then has no scalar remainder, which cost as much as the vectors.
        let padded = n.div_ceil(LANES) * LANES;
        self.x[n..padded].fill(f64::MAX);
        self.y[n..padded].fill(0.0);
        let out = Upwash {
            w: &mut self.w[..padded],
            dw_dx: &mut self.dw_dx[..padded],
            dw_dy: &mut self.dw_dy[..padded],
        };
        wake.upwash_batch(b, &self.x[..padded], &self.y[..padded], out);
        let mut sum = FieldSum::<false>::default();
        let effects = self.w.iter().zip(&self.dw_dx).zip(&self.dw_dy);
        for ((dir, &speed), ((&w, &dw_dx), &dw_dy)) in
            self.dir[..n].iter().zip(&self.speed).zip(effects)
        {
            let e = PairEffect {
                w,
                dw_dx,
                dw_dy,
                ..PairEffect::default()
            };
            sum.add(dir, speed, &e);
        }
        (sum.fields(), min_sep2)
    }
}

/// One step's state as every planner reads it, refilled in place each step (a step
/// allocates nothing once warm).
#[derive(Default, Clone)]
struct Snapshot {
    /// Agent indices of this step's active agents.
    active: Vec<usize>,
    /// Their states, in `active` order.
    states: Vec<AgentState>,
    /// The active agents as sources: in `active` order, or in grid order once the grid is
    /// built (then `grid.slot[k]` is where active agent k went).
    packed: Vec<Packed>,
    use_grid: bool,
    grid: Grid,
    /// Evaluate M for every agent (a recorded step).
    report_moment: bool,
    /// Time of the step, s.
    t: f64,
    /// Under `seat_seeking`, the V order of the packed poses (indices are active indices until
    /// the grid sorts `packed`: it is built before).
    order: VOrder,
    /// The last step's order (same buffers, swapped each step).
    previous: VOrder,
    poses: Vec<SeenAgent>,
    scratch: Scratch,
}

impl Snapshot {
    /// Smallest squared distance between two of the true states, m² (the planners measure
    /// it to what they see, which noise and delay move).
    fn true_min_sep2(&self) -> f64 {
        let mut m = f64::INFINITY;
        for (k, a) in self.states.iter().enumerate() {
            for b in &self.states[k + 1..] {
                m = m.min((a.pos - b.pos).norm_squared());
            }
        }
        m
    }
}

/// Uniform grid with cells the size of the largest wake reach: every source that can affect
/// a point lies in the 3×3 cells around it. The packed sources are sorted by (cell, index),
/// so a step allocates nothing once warm and visits candidates in a fixed order (cell by cell,
/// ascending index inside): runs are deterministic.
#[derive(Default, Clone)]
struct Grid {
    cell: f64,
    /// The cell of each packed source, in the sorted order.
    keys: Vec<(i64, i64)>,
    /// Position in the sorted order of active agent k.
    slot: Vec<usize>,
    order: Vec<((i64, i64), u32)>,
    scratch: Vec<Packed>,
}

/// A cell and the three runs of [`Grid::keys`] around it.
type CellRuns = ((i64, i64), [(usize, usize); 3]);

impl Grid {
    /// Sorts `packed` (in active order) into cell order and indexes it.
    fn rebuild(&mut self, packed: &mut Vec<Packed>, reach: f64) {
        self.cell = reach.max(1e-9);
        let cell = self.cell;
        self.order.clear();
        self.order
            .extend(packed.iter().map(|p| (Self::key(cell, &p.pos), p.k)));
        self.order.sort_unstable();
        self.keys.clear();
        self.keys.extend(self.order.iter().map(|e| e.0));
        self.slot.clear();
        self.slot.resize(packed.len(), 0);
        self.scratch.clear();
        for (s, &(_, k)) in self.order.iter().enumerate() {
            self.slot[k as usize] = s;
            self.scratch.push(packed[k as usize]);
        }
        std::mem::swap(packed, &mut self.scratch);
    }

    fn key(cell: f64, p: &Vector2<f64>) -> (i64, i64) {
        ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64)
    }

    /// The three runs of the sorted sources holding the 3×3 cells around `p`'s cell: cells
    /// (cx+dx, cy−1..=cy+1) are contiguous in the sorted order. `memo` keeps the last cell's
    /// runs: consecutive agents usually share a cell, and the binary searches were a tenth of
    /// a step at N = 1000.
    fn runs_near(&self, p: &Vector2<f64>, memo: &mut Option<CellRuns>) -> [(usize, usize); 3] {
        let (cx, cy) = Self::key(self.cell, p);
        if let Some((k, runs)) = memo {
            if *k == (cx, cy) {
                return *runs;
            }
        }
        let mut runs = [(0, 0); 3];
        for (r, dx) in runs.iter_mut().zip(-1..=1) {
            let lo = self.keys.partition_point(|e| *e < (cx + dx, cy - 1));
            let hi = self.keys.partition_point(|e| *e <= (cx + dx, cy + 1));
            *r = (lo, hi);
        }
        *memo = Some(((cx, cy), runs));
        runs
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

    /// Bits of every agent's state and last step output.
    fn bits(agents: &[SimAgent]) -> Vec<[u64; 6]> {
        agents
            .iter()
            .map(|a| {
                let o = a.last.expect("stepped");
                [
                    a.state.pos.x.to_bits(),
                    a.state.pos.y.to_bits(),
                    a.state.theta.to_bits(),
                    a.state.v.to_bits(),
                    o.w.to_bits(),
                    o.e.to_bits(),
                ]
            })
            .collect()
    }

    #[test]
    fn planning_on_worker_threads_flies_the_same_flock_bit_for_bit() {
        // flock11 as shipped: Clarabel, whose solvers are per thread.
        let text = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/flock11.yaml"),
        )
        .expect("config/flock11.yaml");
        let sc = Scenario::from_yaml(&text, Path::new("flock11")).expect("valid");
        let steps = |threads: usize| {
            std::thread::scope(|s| {
                let mut sim = Simulator::new(&sc);
                if threads > 1 {
                    sim.spawn_workers(s, threads - 1);
                }
                for k in 0..300 {
                    if k % 5 == 0 {
                        sim.step().expect("step");
                    } else {
                        sim.step_control_only().expect("step");
                    }
                }
                (bits(&sim.agents), sim.min_separation.to_bits())
            })
        };
        let one = steps(1);
        assert_eq!(one, steps(2));
        assert_eq!(one, steps(4));
        // More workers than agents: the extra ones idle, the answer is the same.
        assert_eq!(one, steps(13));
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
