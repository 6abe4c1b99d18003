//! Problem 1 on the exact next state (`constraint: next_state`), the paper's formulation.
//!
//! The constraint is g(v, ω) = E(p⁺, t + τ) − E(p, t) − ρ·τ ≤ 0 with
//! p⁺ = p + v·τ·(cos θₘ, sin θₘ), θₘ = θ + ω·τ/2 (τ = dt, or `horizon_s` when longer) and every
//! source advanced by its assumed speed·τ along its heading. The objective is the separable
//! convex ((v − v*)/(v_max − v_min))² + (ω/ω_max)² over the same box as the linearised form.
//!
//! Solved by SQP: each iterate's subproblem is the linearised QP of g at that iterate (solved
//! exactly by its KKT conditions, or by Clarabel), full steps, until an iterate moves less than
//! [`STEP_TOL_EXACT`] ([`STEP_TOL_CLARABEL`] with Clarabel, whose last iterates are then solved
//! exactly) in the scaled variables (v/(v_max − v_min), ω/ω_max). With a look-ahead τ > dt, or
//! when SQP ends outside the admissible set, a coarse boundary search (21 turn rates) gives
//! starts that SQP, kept admissible, polishes. Then the paper's violation check: a command with
//! g > [`VIOLATION_TOL`]·(1 + |E|) is not admissible and the step falls back to Problem 2.
//! When the box optimum already satisfies g ≤ 0 it is the answer exactly (no iteration).

use super::{Command, ConstraintForm, ControllerParams, Mode, Prep, QpSolver, StepOutput};
use crate::controller::{AgentModel, AgentState};
use crate::wake::{fields_at, upwash_fields_at, Source};
use nalgebra::Vector2;

/// SQP with exact subproblems stops when an iterate moves less than this (scaled variables).
pub const STEP_TOL_EXACT: f64 = 1e-10;
/// SQP on Clarabel stops at this step: Clarabel answers ~1e-8 inside the rows it presses.
pub const STEP_TOL_CLARABEL: f64 = 1e-7;
/// The violation check: admissible when g ≤ VIOLATION_TOL·(1 + |E|), m²/s.
pub const VIOLATION_TOL: f64 = 1e-9;
/// Most SQP iterations; the last iterate then goes to the violation check as it is.
pub const MAX_ITERATIONS: u32 = 40;

/// The next-state constraint of one agent at one step.
pub(super) struct NextState {
    /// The sources advanced by τ at their assumed speeds.
    ahead: Vec<Source>,
    pos: Vector2<f64>,
    theta: f64,
    tau: f64,
    b: f64,
    kappa: f64,
    /// E(p, t) from the same sources and the same formula as E(p⁺, t + τ), m²/s.
    pub(super) e0: f64,
    /// ρ (after the seat target) · τ, m²/s.
    rho_tau: f64,
}

impl NextState {
    pub(super) fn new<'a>(
        agent: &AgentModel,
        own: &AgentState,
        prep: &Prep,
        sources: impl IntoIterator<Item = &'a Source>,
    ) -> Self {
        let tau = prep.tau;
        let now: Vec<Source> = sources.into_iter().copied().collect();
        let ahead = now
            .iter()
            .map(|s| Source {
                pos: s.pos + s.dir * (s.speed * tau),
                ..*s
            })
            .collect();
        let mut ns = Self {
            ahead,
            pos: own.pos,
            theta: own.theta,
            tau,
            b: agent.b(),
            kappa: agent.params.kappa,
            e0: 0.0,
            rho_tau: prep.rho * tau,
        };
        ns.e0 = ns.cost(&own.pos, &now).0;
        ns
    }

    /// E and ∇E (world frame) at `p` over `sources`.
    fn cost(&self, p: &Vector2<f64>, sources: &[Source]) -> (f64, Vector2<f64>) {
        let f = if self.kappa != 0.0 {
            fields_at(p, self.b, sources)
        } else {
            upwash_fields_at(p, self.b, sources)
        };
        (f.cost(self.kappa), f.grad_cost(self.kappa))
    }

    /// p⁺ and its unit direction of travel (cos θₘ, sin θₘ).
    fn next_pos(&self, c: Command) -> (Vector2<f64>, Vector2<f64>) {
        let (sn, cs) = (self.theta + 0.5 * c.omega * self.tau).sin_cos();
        let d = Vector2::new(cs, sn);
        (self.pos + d * (c.v * self.tau), d)
    }

    /// g(v, ω) = E(p⁺, t + τ) − E(p, t) − ρτ, m²/s.
    pub(super) fn g(&self, c: Command) -> f64 {
        let (p, _) = self.next_pos(c);
        self.cost(&p, &self.ahead).0 - self.e0 - self.rho_tau
    }

    /// g and (∂g/∂v, ∂g/∂ω).
    fn g_grad(&self, c: Command) -> (f64, f64, f64) {
        let (p, d) = self.next_pos(c);
        let (e, grad) = self.cost(&p, &self.ahead);
        let n = Vector2::new(-d.y, d.x);
        let tau = self.tau;
        (
            e - self.e0 - self.rho_tau,
            tau * grad.dot(&d),
            c.v * tau * 0.5 * tau * grad.dot(&n),
        )
    }

    /// The true rate (E(p⁺, t + τ) − E(p, t))/τ at a command, m²/s².
    fn rate(&self, g: f64) -> f64 {
        (g + self.rho_tau) / self.tau
    }
}

/// Problem 1 with the next-state constraint, the violation check and Problem 2.
pub(super) fn solve<'a>(
    agent: &AgentModel,
    ctrl: &ControllerParams,
    own: &AgentState,
    prep: &Prep,
    sources: impl IntoIterator<Item = &'a Source>,
) -> StepOutput {
    debug_assert_eq!(ctrl.constraint, ConstraintForm::NextState);
    let ns = NextState::new(agent, own, prep, sources);
    let qp0 = prep.qp;
    let x0 = qp0.box_optimum();
    let g0 = ns.g(x0);
    if g0 <= 0.0 {
        // The objective's minimiser over the box is admissible: Problem 1's solution exactly.
        return prep.output(x0, Mode::Nominal, ns.rate(g0), false, 0, true);
    }
    let tol = VIOLATION_TOL * (1.0 + ns.e0.abs());
    let objective = |c: Command| {
        let qp = &prep.qp;
        (c.v - qp.v_star).powi(2) * qp.inv_dv2 + c.omega * c.omega * qp.inv_w2
    };
    let (x, mut iterations, mut ok) = sqp(&ns, prep, ctrl.solver, x0);
    let mut best = (ns.g(x) <= tol).then_some(x);
    // Over one step g is nearly linear in (v, ω) and SQP from the box optimum finds the
    // optimum. Over a longer look-ahead, or when SQP found nothing admissible, g may have
    // several basins: a coarse boundary search picks the best one, SQP polishes it.
    if best.is_none() || prep.tau > 1.5 * prep.dt {
        let mut starts = boundary_candidates(&ns, prep, COARSE_OMEGAS, COARSE_SPEEDS, 24);
        starts.sort_by(|a, b| objective(*a).total_cmp(&objective(*b)));
        for &start in starts.iter().take(POLISHED) {
            let (y, it, y_ok) = polish(&ns, prep, ctrl.solver, start, tol, objective);
            iterations += it;
            ok &= y_ok;
            if best.is_none_or(|b| objective(y) < objective(b)) {
                best = Some(y);
            }
        }
    }
    // Also walk the plain SQP answer along the boundary (it may stop short on a curved one).
    if let Some(b) = best {
        let (y, it, y_ok) = polish(&ns, prep, ctrl.solver, b, tol, objective);
        iterations += it;
        ok &= y_ok;
        best = Some(y);
    }
    match best {
        // The box optimum violates g ≤ 0, so the constraint binds at the optimum.
        Some(x) => prep.output(x, Mode::Nominal, ns.rate(ns.g(x)), true, iterations, ok),
        None => prep.output(x0, Mode::Relaxed, ns.rate(g0), false, iterations, ok),
    }
}

/// The coarse boundary search's grid: ω values over the band, v samples on each side.
const COARSE_OMEGAS: usize = 21;
const COARSE_SPEEDS: usize = 16;
/// How many of the coarse search's best points SQP polishes.
const POLISHED: usize = 3;

/// SQP from `x`: (command, iterations, every subproblem solved by its solver).
fn sqp(ns: &NextState, prep: &Prep, solver: QpSolver, mut x: Command) -> (Command, u32, bool) {
    let step_tol = step_tol(solver);
    let mut all_ok = true;
    let mut it = 0;
    while it < MAX_ITERATIONS {
        it += 1;
        let (next, ok) = sqp_step(ns, prep, solver, x);
        all_ok &= ok;
        let moved = scaled_distance(prep, next, x);
        x = next;
        if moved < step_tol {
            break;
        }
    }
    if solver == QpSolver::Clarabel {
        // Clarabel's interior point stops up to ~1e-5 short of a row it presses against
        // (weakly active rows): the last iterates are solved exactly, so both solvers stop
        // on the boundary they found.
        let (y, more, _) = sqp(ns, prep, QpSolver::ActiveSet, x);
        return (y, it + more, all_ok);
    }
    (x, it, all_ok)
}

fn step_tol(solver: QpSolver) -> f64 {
    match solver {
        QpSolver::ActiveSet => STEP_TOL_EXACT,
        QpSolver::Clarabel => STEP_TOL_CLARABEL,
    }
}

/// |Δ| in the scaled variables (v/(v_max − v_min), ω/ω_max).
fn scaled_distance(prep: &Prep, a: Command, b: Command) -> f64 {
    let lim = prep.lim;
    ((a.v - b.v) / (lim.v_max - lim.v_min)).hypot((a.omega - b.omega) / lim.omega_max)
}

/// One SQP iterate from `x`: the QP of g linearised at `x` (and whether its solver succeeded).
fn sqp_step(ns: &NextState, prep: &Prep, solver: QpSolver, x: Command) -> (Command, bool) {
    let (g, gv, gw) = ns.g_grad(x);
    let mut qp = prep.qp;
    qp.a_v = gv;
    qp.a_w = gw;
    qp.c = gv * x.v + gw * x.omega - g;
    if qp.min_lhs() > qp.c {
        // The linear model admits no command in the box: go where it falls most (the
        // paper's SLSQP does the same with its infeasible subproblems); the violation
        // check decides afterwards.
        let corner = Command {
            v: if gv >= 0.0 { qp.v_lo } else { qp.v_hi },
            omega: if gw >= 0.0 { qp.w_lo } else { qp.w_hi },
        };
        return (corner, true);
    }
    match solver {
        QpSolver::ActiveSet => (qp.solve_exact(), true),
        QpSolver::Clarabel => {
            let (c, _, ok) = qp.solve_clarabel();
            (c, ok)
        }
    }
}

/// From an admissible `x`, SQP iterates kept admissible: an iterate that violates g ≤ tol is
/// cut back along its segment to the last admissible point (bisection), and the walk stops
/// when the objective no longer falls. Never worse than `x`.
fn polish(
    ns: &NextState,
    prep: &Prep,
    solver: QpSolver,
    mut x: Command,
    tol: f64,
    objective: impl Fn(Command) -> f64,
) -> (Command, u32, bool) {
    let step_tol = step_tol(solver);
    let (mut it, mut all_ok) = (0, true);
    while it < MAX_ITERATIONS {
        it += 1;
        let (mut y, ok) = sqp_step(ns, prep, solver, x);
        all_ok &= ok;
        if ns.g(y) > tol {
            let (mut good, mut bad) = (0.0, 1.0);
            for _ in 0..40 {
                let mid = 0.5 * (good + bad);
                let z = Command {
                    v: x.v + mid * (y.v - x.v),
                    omega: x.omega + mid * (y.omega - x.omega),
                };
                if ns.g(z) <= tol {
                    good = mid;
                } else {
                    bad = mid;
                }
            }
            y = Command {
                v: x.v + good * (y.v - x.v),
                omega: x.omega + good * (y.omega - x.omega),
            };
        }
        // NaN-safe: a step that does not lower the objective ends the walk.
        let better = objective(y) < objective(x);
        let moved = scaled_distance(prep, x, y);
        if better {
            x = y;
        }
        if !better || moved < step_tol {
            break;
        }
    }
    (x, it, all_ok)
}

/// For each ω of an `nw`-point grid over the band (and ω = 0), the admissible v nearest the box
/// optimum's (an `nv`-point scan outward on each side, then `bisect` halvings onto g = 0):
/// exact in v to 2^−bisect of the scan's spacing, to the grid's spacing in ω. The solver
/// starts from the best of these in a nonlinear step; the tests take the best of a fine grid
/// as their reference.
pub(super) fn boundary_candidates(
    ns: &NextState,
    prep: &Prep,
    nw: usize,
    nv: usize,
    bisect: u32,
) -> Vec<Command> {
    let qp = prep.qp;
    let vc = qp.v_star.clamp(qp.v_lo, qp.v_hi);
    let mut omegas: Vec<f64> = (0..nw)
        .map(|i| qp.w_lo + (qp.w_hi - qp.w_lo) * i as f64 / (nw.max(2) - 1) as f64)
        .collect();
    omegas.push(0.0f64.clamp(qp.w_lo, qp.w_hi));
    let mut found_all = Vec::with_capacity(omegas.len());
    for omega in omegas {
        let ok = |v: f64| ns.g(Command { v, omega }) <= 0.0;
        let found = if ok(vc) {
            Some(vc)
        } else {
            // Outward on both sides, nearest first; bisect the first bracket found.
            let mut hit = None;
            for j in 1..=nv {
                let f = j as f64 / nv as f64;
                let cands = [vc + (qp.v_hi - vc) * f, vc - (vc - qp.v_lo) * f];
                let prevs = [
                    vc + (qp.v_hi - vc) * (j - 1) as f64 / nv as f64,
                    vc - (vc - qp.v_lo) * (j - 1) as f64 / nv as f64,
                ];
                let mut side: Option<(f64, f64)> = None;
                for k in 0..2 {
                    if ok(cands[k])
                        && side.is_none_or(|(c, _)| (cands[k] - vc).abs() < (c - vc).abs())
                    {
                        side = Some((cands[k], prevs[k]));
                    }
                }
                if let Some((mut good, mut bad)) = side {
                    for _ in 0..bisect {
                        let mid = 0.5 * (good + bad);
                        if ok(mid) {
                            good = mid;
                        } else {
                            bad = mid;
                        }
                    }
                    hit = Some(good);
                    break;
                }
            }
            hit
        };
        if let Some(v) = found {
            found_all.push(Command { v, omega });
        }
    }
    found_all
}

#[cfg(test)]
mod tests;
