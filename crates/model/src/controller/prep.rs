//! One linearised step: the checked input, the flock-cost row at the current state (the
//! demand after the seat target), Theorem 3's test and Problem 2, and the output's flags.

use super::qp::Qp;
use super::{
    finite, wrap_angle, ActiveConstraints, AgentModel, AgentState, Command, ControlError,
    ControllerParams, Limits, Mode, QpSolver, StepOutput,
};
use crate::wake::Fields;
use nalgebra::Vector2;

/// What both constraint forms need of one step: the checked input, the linearised QP at the
/// current state and the scalars the output reports.
pub(super) struct Prep {
    pub(super) qp: Qp,
    pub(super) lim: Limits,
    pub(super) band: OmegaBand,
    pub(super) fields: Fields,
    pub(super) e: f64,
    pub(super) e_t: f64,
    pub(super) upwash_speed: f64,
    pub(super) v_star: f64,
    /// ρ after the seat target, m²/s².
    pub(super) rho: f64,
    /// Look-ahead τ ≥ dt of the turn-rate term (linearised) or of the next state, s.
    pub(super) tau: f64,
    /// The step, s.
    pub(super) dt: f64,
}

pub(super) fn prepare(
    agent: &AgentModel,
    ctrl: &ControllerParams,
    own: &AgentState,
    fields: &Fields,
    dt: f64,
) -> Result<Prep, ControlError> {
    prepare_seek(agent, ctrl, own, fields, fields, dt)
}

/// [`prepare`] with the flock-cost row reading `seek` (E, ∇E, ∂E/∂t, the seat target) and the
/// drag law `fields` (the upwash the agent receives).
pub(super) fn prepare_seek(
    agent: &AgentModel,
    ctrl: &ControllerParams,
    own: &AgentState,
    fields: &Fields,
    seek: &Fields,
    dt: f64,
) -> Result<Prep, ControlError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(ControlError::BadDt(dt));
    }
    finite("position x", own.pos.x)?;
    finite("position y", own.pos.y)?;
    finite("heading", own.theta)?;
    finite("speed", own.v)?;
    for (what, v) in [
        ("W", fields.w),
        ("M", fields.m),
        ("dW/dx", fields.grad_w.x),
        ("dW/dy", fields.grad_w.y),
        ("dM/dx", fields.grad_m.x),
        ("dM/dy", fields.grad_m.y),
        ("dW/dt", fields.dw_dt),
        ("dM/dt", fields.dm_dt),
    ] {
        finite(what, v)?;
    }
    for (what, v) in [
        ("seek W", seek.w),
        ("seek M", seek.m),
        ("seek dW/dx", seek.grad_w.x),
        ("seek dW/dy", seek.grad_w.y),
        ("seek dM/dx", seek.grad_m.x),
        ("seek dM/dy", seek.grad_m.y),
        ("seek dW/dt", seek.dw_dt),
        ("seek dM/dt", seek.dm_dt),
    ] {
        finite(what, v)?;
    }
    let p = &agent.params;
    let lim = p.limits;
    let kappa = p.kappa;
    let e = fields.cost(kappa);
    let grad = seek.grad_cost(kappa);
    let e_t = seek.dcost_dt(kappa);
    let upwash_speed = p.drag.upwash_speed(fields.w, p.wake.b);
    let v_star = p.drag.optimal_speed(upwash_speed);

    let (sn, cs) = own.theta.sin_cos();
    let fwd = Vector2::new(cs, sn);
    let left = Vector2::new(-sn, cs);
    let v_bar = own.v.clamp(lim.v_min, lim.v_max);
    let a_v = grad.dot(&fwd);
    let tau = ctrl.horizon_s.unwrap_or(dt).max(dt);
    let a_w = v_bar * 0.5 * tau * grad.dot(&left);
    let rho_base = ctrl.rho;
    let rho = match ctrl.seat_target {
        Some(f) => {
            let w_goal = f * agent.w_seat;
            rho_base * ((w_goal - seek.w) / ((1.0 - f) * agent.w_seat)).min(1.0)
        }
        None => rho_base,
    };
    let c = rho - e_t;

    let band = omega_band(own.theta, ctrl, lim.omega_max, dt);
    let (v_lo, v_hi) = lim.speed_range(own.v, dt);
    let qp = Qp {
        v_star,
        inv_dv2: 1.0 / (lim.v_max - lim.v_min).powi(2),
        inv_w2: 1.0 / (lim.omega_max * lim.omega_max),
        v_lo,
        v_hi,
        w_lo: band.lo,
        w_hi: band.hi,
        a_v,
        a_w,
        c,
    };
    Ok(Prep {
        qp,
        lim,
        band,
        fields: *fields,
        e,
        e_t,
        upwash_speed,
        v_star,
        rho,
        tau,
        dt,
    })
}

/// Problem 1 with the linearised constraint, Theorem 3, Problem 2.
pub(super) fn solve_linearised(ctrl: &ControllerParams, prep: &Prep) -> StepOutput {
    let (qp, lim, e_t) = (prep.qp, prep.lim, prep.e_t);
    let (a_v, a_w, c) = (qp.a_v, qp.a_w, qp.c);
    let tol = 1e-12 * (c.abs() + a_v.abs() * lim.v_max + a_w.abs() * lim.omega_max) + 1e-300;
    let feasible = qp.min_lhs() <= c + tol;

    let (cmd, mode, iterations, qp_ok) = if feasible {
        let (x, it, ok) = match ctrl.solver {
            QpSolver::ActiveSet => (qp.solve_exact(), 0, true),
            QpSolver::Clarabel => qp.solve_clarabel(),
        };
        (x, Mode::Nominal, it, ok)
    } else {
        (qp.box_optimum(), Mode::Relaxed, 0, true)
    };

    let lhs = a_v * cmd.v + a_w * cmd.omega;
    // Clarabel stops inside a row it presses against, by up to a few 1e-2 when it is weakly
    // active, so the row also counts as active when the box optimum violates it: then the
    // (convex) QP's optimum lies on it.
    let flock_cost = mode == Mode::Nominal
        && (lhs >= c - 1e-9 * (1.0 + c.abs()) || qp.optimum_if_flock_row_inactive().is_none());
    prep.output(cmd, mode, lhs + e_t, flock_cost, iterations, qp_ok)
}

impl Prep {
    /// The step's output for a command; the bound flags are read off the command.
    pub(super) fn output(
        &self,
        cmd: Command,
        mode: Mode,
        e_dot_predicted: f64,
        flock_cost: bool,
        qp_iterations: u32,
        qp_ok: bool,
    ) -> StepOutput {
        let (lim, band) = (self.lim, &self.band);
        let (v_lo, v_hi) = (self.qp.v_lo, self.qp.v_hi);
        // Clarabel stops ~1e-8 inside a bound it presses against.
        let near = |a: f64, b: f64| (a - b).abs() <= 1e-7 * (1.0 + b.abs());
        let mut active = ActiveConstraints {
            v_min: near(cmd.v, lim.v_min),
            v_max: near(cmd.v, lim.v_max),
            accel: (v_lo > lim.v_min && near(cmd.v, v_lo))
                || (v_hi < lim.v_max && near(cmd.v, v_hi)),
            ..Default::default()
        };
        if near(cmd.omega, band.lo) {
            active.omega_min |= band.lo_is_rate;
            active.heading_band |= !band.lo_is_rate;
        }
        if near(cmd.omega, band.hi) {
            active.omega_max |= band.hi_is_rate;
            active.heading_band |= !band.hi_is_rate;
        }
        active.flock_cost = flock_cost;
        StepOutput {
            command: cmd,
            mode,
            e_dot_predicted,
            e: self.e,
            w: self.fields.w,
            m: self.fields.m,
            upwash_speed: self.upwash_speed,
            v_star: self.v_star,
            active,
            qp_iterations,
            qp_ok,
        }
    }
}

#[derive(Debug, Clone, Copy)]
pub(super) struct OmegaBand {
    pub(super) lo: f64,
    pub(super) hi: f64,
    pub(super) lo_is_rate: bool,
    pub(super) hi_is_rate: bool,
}

/// ω range that keeps the next heading in the band, within the rate limit. When the band is
/// out of reach this step (e.g. a drone that joins pointing elsewhere) it turns toward it at
/// full rate.
pub(super) fn omega_band(
    theta: f64,
    ctrl: &ControllerParams,
    omega_max: f64,
    dt: f64,
) -> OmegaBand {
    let off = wrap_angle(theta - ctrl.theta_g);
    let band_lo = (-ctrl.epsilon - off) / dt;
    let band_hi = (ctrl.epsilon - off) / dt;
    let (lo, lo_is_rate) = if band_lo > -omega_max {
        (band_lo, false)
    } else {
        (-omega_max, true)
    };
    let (hi, hi_is_rate) = if band_hi < omega_max {
        (band_hi, false)
    } else {
        (omega_max, true)
    };
    if lo <= hi {
        OmegaBand {
            lo,
            hi,
            lo_is_rate,
            hi_is_rate,
        }
    } else {
        let w = if off > 0.0 { -omega_max } else { omega_max };
        OmegaBand {
            lo: w,
            hi: w,
            lo_is_rate: true,
            hi_is_rate: true,
        }
    }
}
