//! The step from what the agent perceives (issue 23): the flock-cost row on its
//! predecessor's wake, the separation rows, the heading hold and, under seat seeking, the
//! approach to its seat when that wake cannot guide it.

use super::rows::{Bounds, Row};
use super::{
    finite, prepare_seek, wrap_angle, AgentModel, AgentState, Command, ConstraintForm,
    ControlError, ControllerParams, Mode, Neighbour, Prep, QpSolver, Scratch, SeatAim, SeatSeeking,
    SeenAgent, StepOutput, VOrder,
};
use crate::wake::Fields;
use nalgebra::Vector2;

/// What one agent perceives for a step beyond its own state.
#[derive(Debug, Clone, Copy)]
pub struct Sensed<'a> {
    /// The fields of every other agent's wake at the agent (its drag, v*, the reports).
    pub fields: Fields,
    /// The fields the flock-cost row reads: with `seat_seeking`, the predecessor's wake alone
    /// (zero for the apex); without, `fields`.
    pub seek: Fields,
    /// The neighbours for the separation rows (any order; those beyond its range are skipped).
    pub neighbours: &'a [Neighbour],
    /// With `seat_seeking`, the seat Problem 2 heads for (None for the apex, which flies v*).
    pub aim: Option<SeatAim>,
}

/// One controller step from what the agent perceives: the linearised form with the
/// separation rows. `constraint: next_state` is refused ([`ControlError::SourcesNeeded`]).
pub fn step_perceived(
    agent: &AgentModel,
    ctrl: &ControllerParams,
    own: &AgentState,
    seen: &Sensed,
    dt: f64,
) -> Result<StepOutput, ControlError> {
    if ctrl.constraint != ConstraintForm::Linearised {
        return Err(ControlError::SourcesNeeded);
    }
    let prep = prepare_seek(agent, ctrl, own, &seen.fields, &seen.seek, dt)?;
    if ctrl.separation.is_some() {
        for nb in seen.neighbours {
            finite("neighbour x", nb.pos.x)?;
            finite("neighbour y", nb.pos.y)?;
            finite("neighbour vx", nb.vel.x)?;
            finite("neighbour vy", nb.vel.y)?;
        }
    }
    // The flock-cost row, then the separation rows, in a buffer each thread reuses: a step
    // allocates nothing once warm.
    ROWS.with_borrow_mut(|rows| {
        rows.clear();
        rows.push(Row {
            a_v: prep.qp.a_v,
            a_w: prep.qp.a_w,
            c: prep.qp.c,
        });
        if let Some(sep) = &ctrl.separation {
            let v_bar = own.v.clamp(prep.lim.v_min, prep.lim.v_max);
            sep.rows(own, v_bar, prep.tau, seen.neighbours, rows);
        }
        Ok(step_with_rows(agent, ctrl, own, seen, &prep, rows))
    })
}

std::thread_local! {
    /// [`step_perceived`]'s rows (the flock-cost row first).
    static ROWS: std::cell::RefCell<Vec<Row>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// The rest of [`step_perceived`] once its rows are built (`rows[0]` the flock-cost row, the
/// separation rows after it).
fn step_with_rows(
    agent: &AgentModel,
    ctrl: &ControllerParams,
    own: &AgentState,
    seen: &Sensed,
    prep: &Prep,
    rows: &[Row],
) -> StepOutput {
    let (relaxed_target, capture) = match (&ctrl.seat_seeking, &seen.aim) {
        (Some(ss), Some(aim)) => (
            Some(seat_guidance(ss, ctrl, agent, own, aim)),
            !in_basin(ss, ctrl, agent, own, aim, &seen.seek),
        ),
        _ => (None, false),
    };
    let hold = ctrl
        .heading_hold_s
        .map_or(0.0, |t| -wrap_angle(own.theta - ctrl.theta_g) / t);
    solve_with_rows(prep, ctrl.solver, rows, relaxed_target, capture, hold)
}

/// Is the agent in its predecessor's upwash basin: behind it, outside its downwash on the arm's
/// side, and receiving at least `basin` × W_seat from it.
fn in_basin(
    ss: &SeatSeeking,
    ctrl: &ControllerParams,
    agent: &AgentModel,
    own: &AgentState,
    aim: &SeatAim,
    seek: &Fields,
) -> bool {
    let (sn, cs) = ctrl.theta_g.sin_cos();
    let d = own.pos - aim.pred_pos;
    let along = d.x * cs + d.y * sn;
    let outside = (-d.x * sn + d.y * cs) * f64::from(aim.side);
    seek.w >= ss.basin * agent.w_seat
        && along < 0.0
        && outside >= std::f64::consts::SQRT_2 * agent.b()
}

/// Problem 2's target under seat seeking, (v, ω): the predecessor's speed plus `catch_up_gain`
/// × the along-track gap to the seat, and a turn (time constant 1 s) toward the heading, within
/// the band, that closes the lateral gap at the same gain.
fn seat_guidance(
    ss: &SeatSeeking,
    ctrl: &ControllerParams,
    agent: &AgentModel,
    own: &AgentState,
    aim: &SeatAim,
) -> (f64, f64) {
    let lim = agent.params.limits;
    let (sn, cs) = ctrl.theta_g.sin_cos();
    let goal = Vector2::new(cs, sn);
    let left = Vector2::new(-sn, cs);
    let e = aim.seat - own.pos;
    let closing = (ss.catch_up_gain * e.dot(&goal)).clamp(-ss.approach_mps, ss.approach_mps);
    let v = (aim.pred_speed + closing).clamp(lim.v_min, lim.v_max);
    let lateral_speed = ss.catch_up_gain * e.dot(&left);
    let offset = lateral_speed.atan2(v).clamp(-ctrl.epsilon, ctrl.epsilon);
    let omega = wrap_angle(ctrl.theta_g + offset - own.theta) / TURN_TIME_S;
    (v, omega)
}

/// Time constant of the turn toward the seat's heading in Problem 2 under seat seeking, s.
const TURN_TIME_S: f64 = 1.0;

/// Problem 1 with the separation rows: the flock-cost row (`all[0]`) with them (`all[1..]`,
/// nominal); without it when they admit no command together (relaxed: Problem 2 keeping the
/// separation); when the separation rows alone admit none, the box command that violates
/// them least.
fn solve_with_rows(
    prep: &Prep,
    solver: QpSolver,
    all: &[Row],
    relaxed_target: Option<(f64, f64)>,
    capture: bool,
    hold: f64,
) -> StepOutput {
    let sep = all.get(1..).unwrap_or_default();
    let qp = &prep.qp;
    let bounds = Bounds {
        v_star: qp.v_star,
        alpha: qp.inv_dv2,
        beta: qp.inv_w2,
        v_lo: qp.v_lo,
        v_hi: qp.v_hi,
        w_lo: qp.w_lo,
        w_hi: qp.w_hi,
        w_star: hold,
    };
    // Problem 2 of an agent that does not lead heads for its seat.
    let relaxed = match relaxed_target {
        Some((v, w)) => Bounds {
            v_star: v,
            w_star: w,
            ..bounds
        },
        None => bounds,
    };
    let solve = |b: &Bounds, rows: &[Row]| match solver {
        QpSolver::ActiveSet => b.solve(rows),
        QpSolver::Clarabel => b.solve_clarabel(rows),
    };
    // Outside the basin the agent heads for its seat (seeking); otherwise Problem 1, and when
    // no command meets its demand, Problem 2 (toward the seat under seat seeking).
    let nominal = if capture { None } else { solve(&bounds, all) };
    let fallback = if capture {
        Mode::Seeking
    } else {
        Mode::Relaxed
    };
    let (cmd, mode) = match nominal {
        Some((v, omega)) => (Command { v, omega }, Mode::Nominal),
        None => match solve(&relaxed, sep) {
            Some((v, omega)) => (Command { v, omega }, fallback),
            None => {
                let (v, omega) = relaxed.least_violation(sep);
                (Command { v, omega }, fallback)
            }
        },
    };
    let lhs = qp.a_v * cmd.v + qp.a_w * cmd.omega;
    let flock_cost = mode == Mode::Nominal && lhs >= qp.c - 1e-9 * (1.0 + qp.c.abs());
    prep.output(cmd, mode, lhs + prep.e_t, flock_cost, 0, true)
}

/// What [`Sensed`] borrows, owned: what one agent perceives, computed from the others'
/// wakes as it sees them ([`perceive`]).
#[derive(Debug, Clone, Default)]
pub struct Perception {
    pub fields: Fields,
    pub seek: Fields,
    pub neighbours: Vec<Neighbour>,
    pub aim: Option<SeatAim>,
}

impl Perception {
    /// The borrowed form the step takes.
    pub fn sensed(&self) -> Sensed<'_> {
        Sensed {
            fields: self.fields,
            seek: self.seek,
            neighbours: &self.neighbours,
            aim: self.aim,
        }
    }
}

/// The V order ([`SeatSeeking::order`]) of an agent at `own` among `others` (m, in the plane
/// the agent flies: the world offline, the model frame in the nodes) as that
/// agent sees them: index 0 is the agent itself, index 1 + k is `others[k]`. `previous` is the
/// order this agent computed last (the same others, in the same order) or None.
pub fn order_seen(
    ss: &SeatSeeking,
    ctrl: &ControllerParams,
    agent: &AgentModel,
    own: &AgentState,
    others: &[crate::wake::Source],
    previous: Option<&VOrder>,
    scratch: &mut Scratch,
) -> VOrder {
    let (sn, cs) = ctrl.theta_g.sin_cos();
    let (osn, ocs) = own.theta.sin_cos();
    let mut poses = Vec::with_capacity(others.len() + 1);
    poses.push(SeenAgent {
        pos: own.pos,
        dir: Vector2::new(ocs, osn),
    });
    poses.extend(others.iter().map(|s| SeenAgent {
        pos: s.pos,
        dir: s.dir,
    }));
    ss.order(
        &Vector2::new(cs, sn),
        &poses,
        agent.params.wake.mu,
        agent.seat_y,
        previous,
        scratch,
    )
}

/// What an agent at `own` perceives of `others` (their wakes as seen, the own one excluded):
/// the fields of every wake, the flock-cost row's (its predecessor's wake alone under seat
/// seeking, from `order` as [`order_seen`] computed it), its neighbours within the separation
/// range and the seat it heads for. The simulator computes the same inline, faster.
pub fn perceive(
    agent: &AgentModel,
    ctrl: &ControllerParams,
    own: &AgentState,
    others: &[crate::wake::Source],
    order: Option<&VOrder>,
) -> Perception {
    let b = agent.b();
    let range2 = ctrl.separation.map_or(0.0, |s| s.range_m * s.range_m);
    // The predecessor, an index into `others` (order index 0 is the agent itself).
    let pred = match (&ctrl.seat_seeking, order) {
        (Some(_), Some(o)) => o
            .pred
            .first()
            .copied()
            .flatten()
            .and_then(|p| p.checked_sub(1)),
        _ => None,
    };
    let mut fields = crate::wake::FieldSum::<true>::default();
    let mut seek = crate::wake::FieldSum::<true>::default();
    let mut neighbours = Vec::new();
    for (k, s) in others.iter().enumerate() {
        let (x, y) = s.to_local(&own.pos);
        let e = s.wake.effect(b, x, y);
        fields.add(&s.dir, s.speed, &e);
        if ctrl.seat_seeking.is_none() || pred == Some(k) {
            seek.add(&s.dir, s.speed, &e);
        }
        if (s.pos - own.pos).norm_squared() <= range2 {
            neighbours.push(Neighbour {
                pos: s.pos,
                vel: s.dir * s.speed,
            });
        }
    }
    let (sn, cs) = ctrl.theta_g.sin_cos();
    let aim = match (pred.and_then(|p| others.get(p)), order) {
        (Some(p), Some(o)) if ctrl.seat_seeking.is_some() => Some(SeatAim::new(
            &Vector2::new(cs, sn),
            &p.pos,
            p.speed,
            o.side.first().copied().unwrap_or(1),
            agent.params.wake.mu,
            agent.seat_y,
        )),
        _ => None,
    };
    Perception {
        fields: fields.fields(),
        seek: seek.fields(),
        neighbours,
        aim,
    }
}
