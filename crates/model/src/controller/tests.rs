use super::qp::Qp;
use super::*;
use crate::drag::DragParams;
use crate::wake::WakeParams;
use nalgebra::Vector2;
use std::f64::consts::PI;

pub(crate) fn crazyswarm() -> AgentModel {
    let gamma = 124.0;
    AgentModel::new(AgentParams {
        wake: WakeParams {
            b: 0.2,
            gamma,
            omega_core: 7000.0,
            mu: 0.4,
            sigma: 0.4,
            sigma_cutoff: 6.0,
            span_cutoff_b: 20.0,
            taper_b: 5.0,
        },
        drag: DragParams {
            c1: 160000.0,
            c2: 5000.0,
            lift: 1870.0,
            upwash_gain: 0.01,
        },
        kappa: 0.0,
        limits: Limits {
            v_min: 0.01,
            v_max: 2.0,
            omega_max: 1.0,
            accel_max: None,
        },
    })
    .expect("valid")
}

fn ctrl(solver: QpSolver) -> ControllerParams {
    ControllerParams {
        epsilon: 0.3,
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

fn src(m: &AgentModel, x: f64, y: f64, th: f64, v: f64) -> Source {
    Source::new(Vector2::new(x, y), th, v, m.wake)
}

fn state(x: f64, y: f64, th: f64, v: f64) -> AgentState {
    AgentState {
        pos: Vector2::new(x, y),
        theta: th,
        v,
    }
}

#[test]
fn isolated_agent_flies_straight_at_its_optimal_speed() {
    let m = crazyswarm();
    for s in [QpSolver::Clarabel, QpSolver::ActiveSet] {
        let out = step(&m, &ctrl(s), &state(0.0, 0.0, 0.0, 0.3), &[], 0.01).unwrap();
        assert_eq!(out.mode, Mode::Nominal);
        assert!((out.command.v - m.v_iso).abs() < 1e-6, "{:?}", out.command);
        assert!(out.command.omega.abs() < 1e-6);
        assert_eq!(out.e, 0.0);
    }
}

#[test]
fn follower_ahead_of_its_seat_may_not_speed_past_the_leader() {
    // Follower beside-and-slightly-behind the leader: moving forward loses upwash, so
    // dE/dt <= 0 caps its speed at the leader's even though its v* is higher.
    let m = crazyswarm();
    let leader = src(&m, 0.0, 0.0, 0.0, 0.2);
    let out = step(
        &m,
        &ctrl(QpSolver::ActiveSet),
        &state(-0.1, 0.45, 0.0, 0.2),
        &[leader],
        0.01,
    )
    .unwrap();
    assert_eq!(out.mode, Mode::Nominal);
    assert!(out.active.flock_cost, "{:?}", out.active);
    assert!(out.command.v <= 0.2 + 1e-5, "{:?}", out.command);
    assert!(out.e_dot_predicted <= 1e-12);
}

#[test]
fn theorem_three_switches_to_relaxed_when_no_speed_keeps_e_from_rising() {
    // The follower sits exactly at the wake peak and the leader runs away faster than
    // v_max can follow: every admissible command lets E rise.
    let m = crazyswarm();
    let leader = src(&m, 0.0, 0.0, 0.0, 1.9);
    let fast = src(&m, 0.0, 0.0, 0.0, 50.0);
    let me = state(-0.5, 0.42, 0.0, 0.3);
    let ok = step(&m, &ctrl(QpSolver::ActiveSet), &me, &[leader], 0.01).unwrap();
    let relaxed = step(&m, &ctrl(QpSolver::ActiveSet), &me, &[fast], 0.01).unwrap();
    assert_eq!(ok.mode, Mode::Nominal);
    assert_eq!(relaxed.mode, Mode::Relaxed);
    // Problem 2's closed form: v = clamp(v*), ω = 0 inside the band.
    assert!((relaxed.command.v - relaxed.v_star.clamp(0.01, 2.0)).abs() < 1e-12);
    assert_eq!(relaxed.command.omega, 0.0);
    assert!(!relaxed.active.flock_cost);
}

/// Case `i` of a sweep of a follower around a leader whose heading and speed vary, with a
/// third agent further back.
fn sweep_case(m: &AgentModel, i: usize) -> (AgentState, [Source; 2]) {
    let t = i as f64;
    let leader = src(
        m,
        0.0,
        0.0,
        0.02 * (t * 0.7).sin(),
        0.3 + 0.2 * (t * 0.3).cos(),
    );
    let other = src(m, -0.6, -0.45, 0.0, 0.35);
    let me = state(
        -0.1 - 0.8 * (t * 0.13).sin().abs(),
        0.3 + 0.3 * (t * 0.71).cos(),
        0.2 * (t * 0.37).sin(),
        0.3,
    );
    (me, [leader, other])
}

#[test]
fn clarabel_and_the_exact_solver_agree() {
    let m = crazyswarm();
    let mut worst: f64 = 0.0;
    let mut nominal = 0;
    // Steps whose flock-cost row is inactive never reach Clarabel; count the ones that did.
    let mut clarabel_ran = 0;
    for i in 0..400 {
        let (me, sources) = sweep_case(&m, i);
        let a = step(&m, &ctrl(QpSolver::ActiveSet), &me, &sources, 0.05).unwrap();
        let b = step(&m, &ctrl(QpSolver::Clarabel), &me, &sources, 0.05).unwrap();
        assert_eq!(a.mode, b.mode);
        assert!(b.qp_ok);
        if a.mode == Mode::Nominal {
            nominal += 1;
        }
        if b.qp_iterations > 0 {
            clarabel_ran += 1;
        }
        worst = worst
            .max((a.command.v - b.command.v).abs() / 2.0)
            .max((a.command.omega - b.command.omega).abs());
    }
    assert!(nominal > 100, "too few nominal cases: {nominal}");
    assert!(
        clarabel_ran > 100,
        "too few cases solved by Clarabel: {clarabel_ran}"
    );
    assert!(worst < 1e-5, "solvers differ by {worst}");
}

#[test]
fn nominal_command_keeps_the_true_next_step_cost_within_the_linearisation_error() {
    // The command is planned on a linearisation; the true E after the step may exceed
    // E + ρ dt only by the second-order remainder, which shrinks as dt².
    let m = crazyswarm();
    let c = ctrl(QpSolver::ActiveSet);
    let mut ratios = Vec::new();
    for &dt in &[0.04, 0.02, 0.01] {
        let mut worst: f64 = 0.0;
        for i in 0..200 {
            let t = i as f64;
            let leader = AgentState {
                pos: Vector2::new(0.0, 0.0),
                theta: 0.0,
                v: 0.42,
            };
            let me = state(
                -0.2 - 0.5 * (t * 0.17).sin().abs(),
                0.36 + 0.1 * (t * 0.29).cos(),
                0.1 * (t * 0.5).sin(),
                0.4,
            );
            let s0 = [src(&m, leader.pos.x, leader.pos.y, leader.theta, leader.v)];
            let out = step(&m, &c, &me, &s0, dt).unwrap();
            if out.mode != Mode::Nominal {
                continue;
            }
            let e0 = out.e;
            let next = integrate(&me, out.command, dt);
            let l1 = integrate(
                &leader,
                Command {
                    v: leader.v,
                    omega: 0.0,
                },
                dt,
            );
            let s1 = [src(&m, l1.pos.x, l1.pos.y, l1.theta, l1.v)];
            let e1 = fields_at(&next.pos, m.b(), &s1).cost(m.params.kappa);
            worst = worst.max(e1 - e0 - c.rho * dt);
        }
        let ratio = worst / (dt * dt);
        ratios.push(ratio);
    }
    // Second order: the excess per dt² stays bounded as dt shrinks (it is ½|∇²E|·|Δp_rel|²
    // with |Δp_rel| ≤ (v_max − v_min)·dt; |∇²E| ~ W/b² ≈ 10³ m⁻² here).
    assert!(
        ratios.iter().all(|r| *r < 1000.0),
        "excess/dt² = {ratios:?}"
    );
    assert!(
        ratios[2] < 2.0 * ratios[0],
        "excess does not shrink like dt²: {ratios:?}"
    );
}

#[test]
fn heading_outside_the_band_turns_back_at_full_rate() {
    let m = crazyswarm();
    let out = step(
        &m,
        &ctrl(QpSolver::ActiveSet),
        &state(0.0, 0.0, 1.0, 0.3),
        &[],
        0.01,
    )
    .unwrap();
    assert!((out.command.omega + 1.0).abs() < 1e-12);
    assert!(out.active.omega_min);
}

#[test]
fn heading_band_bounds_the_turn() {
    let m = crazyswarm();
    let out = step(
        &m,
        &ctrl(QpSolver::ActiveSet),
        &state(0.0, 0.0, 0.2999, 0.3),
        &[],
        0.01,
    )
    .unwrap();
    assert!(0.2999 + out.command.omega * 0.01 <= 0.3 + 1e-12);
}

#[test]
fn non_finite_input_is_an_error_not_a_panic() {
    let m = crazyswarm();
    let c = ctrl(QpSolver::Clarabel);
    assert!(matches!(
        step(&m, &c, &state(f64::NAN, 0.0, 0.0, 0.3), &[], 0.01),
        Err(ControlError::NonFinite { .. })
    ));
    assert!(matches!(
        step(&m, &c, &state(0.0, 0.0, f64::INFINITY, 0.3), &[], 0.01),
        Err(ControlError::NonFinite { .. })
    ));
    assert!(matches!(
        step(&m, &c, &state(0.0, 0.0, 0.0, 0.3), &[], 0.0),
        Err(ControlError::BadDt(_))
    ));
    let mut f = Fields::default();
    f.grad_w.x = f64::NAN;
    assert!(step_with_fields(&m, &c, &state(0.0, 0.0, 0.0, 0.3), &f, 0.01).is_err());
}

#[test]
fn wrap_angle_stays_in_range() {
    for &a in &[0.0, PI, -PI, 3.0 * PI, -7.5, 100.0] {
        let w = wrap_angle(a);
        assert!(w > -PI && w <= PI, "{a} -> {w}");
        assert!(
            ((w - a) / (2.0 * PI)).fract().abs() < 1e-9
                || ((w - a) / (2.0 * PI)).fract().abs() > 1.0 - 1e-9
        );
    }
}

#[test]
fn reused_clarabel_solver_answers_from_this_steps_data_only() {
    // The per-thread solver is refilled each call; the same problem must give the same bits
    // whatever was solved before it.
    let m = crazyswarm();
    let c = ctrl(QpSolver::Clarabel);
    let leader = src(&m, 0.0, 0.0, 0.0, 0.4);
    let me = state(-0.2, 0.45, 0.05, 0.3);
    let first = step(&m, &c, &me, &[leader], 0.05).unwrap();
    for k in 0..20 {
        let other = state(-0.1 * k as f64, 0.3 + 0.02 * k as f64, -0.1, 0.2);
        let _ = step(&m, &c, &other, &[leader], 0.05).unwrap();
    }
    let again = step(&m, &c, &me, &[leader], 0.05).unwrap();
    assert_eq!(first.mode, Mode::Nominal);
    assert!(
        first.qp_iterations > 0,
        "the flock-cost row must bind, or Clarabel never runs"
    );
    assert_eq!(first.command.v.to_bits(), again.command.v.to_bits());
    assert_eq!(first.command.omega.to_bits(), again.command.omega.to_bits());
    assert_eq!(first.qp_iterations, again.qp_iterations);
}

fn with_accel(a: Option<f64>) -> AgentModel {
    let mut p = crazyswarm().params;
    p.limits.accel_max = a;
    AgentModel::new(p).expect("valid")
}

#[test]
fn a_speed_change_bound_keeps_the_command_within_accel_dt_of_the_current_speed() {
    let m = with_accel(Some(1.5));
    for s in [QpSolver::Clarabel, QpSolver::ActiveSet] {
        let out = step(&m, &ctrl(s), &state(0.0, 0.0, 0.0, 0.1), &[], 0.01).unwrap();
        assert_eq!(out.mode, Mode::Nominal);
        assert!(
            (out.command.v - 0.115).abs() < 1e-6,
            "{:?} {s:?} {:e}",
            out.command,
            out.command.v - 0.115
        );
        assert!(
            out.active.accel && !out.active.v_max,
            "{s:?} {:e}",
            out.command.v - 0.115
        );
        assert!(out.active.names().contains(&"accel"));
    }
    // Without the bound the same agent jumps straight to v*.
    let free = step(
        &crazyswarm(),
        &ctrl(QpSolver::ActiveSet),
        &state(0.0, 0.0, 0.0, 0.1),
        &[],
        0.01,
    )
    .unwrap();
    assert!((free.command.v - free.v_star).abs() < 1e-9);
    assert!(!free.active.accel);
}

#[test]
fn with_a_speed_change_bound_theorem_three_tests_only_the_reachable_speeds() {
    // The leader pulls away at 1.9 m/s: v_max could follow, but not from 0.3 m/s in one step.
    let leader = src(&crazyswarm(), 0.0, 0.0, 0.0, 1.9);
    let me = state(-0.5, 0.42, 0.0, 0.3);
    let c = ctrl(QpSolver::ActiveSet);
    let free = step(&crazyswarm(), &c, &me, &[leader], 0.01).unwrap();
    assert_eq!(free.mode, Mode::Nominal);
    let bounded = step(&with_accel(Some(1.5)), &c, &me, &[leader], 0.01).unwrap();
    assert_eq!(bounded.mode, Mode::Relaxed);
    // Problem 2 over the reachable speeds: v* clamped to [0.285, 0.315].
    assert!((bounded.command.v - bounded.v_star.clamp(0.285, 0.315)).abs() < 1e-12);
}

#[test]
fn a_speed_change_bound_must_be_positive_and_finite() {
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let mut p = crazyswarm().params;
        p.limits.accel_max = Some(bad);
        let e = AgentModel::new(p).expect_err("rejected").to_string();
        assert!(e.contains("accel_max"), "{e}");
    }
}

/// Problem 1 around the bench's geometry (10 neighbours, a follower near its seat), with the
/// flock-cost bound c placed at `delta` from the box optimum's left side: delta ≥ 0 leaves the
/// row inactive, delta < 0 makes it bind.
fn qp_with_row_at(base: &Qp, delta: f64) -> Qp {
    let mut q = Qp { c: 0.0, ..*base };
    q.c = q.lhs(q.box_optimum()) + delta;
    q
}

fn qp_bases() -> Vec<Qp> {
    let q = |v_lo: f64, v_hi: f64, w_lo: f64, w_hi: f64, a_v: f64, a_w: f64| Qp {
        v_star: 0.4155,
        inv_dv2: 1.0 / (1.99f64 * 1.99),
        inv_w2: 1.0,
        v_lo,
        v_hi,
        w_lo,
        w_hi,
        a_v,
        a_w,
        c: 0.0,
    };
    vec![
        q(0.01, 2.0, -1.0, 1.0, 45.6, 0.167),
        q(0.01, 2.0, -1.0, 1.0, -68.9, -0.603),
        q(0.01, 2.0, -0.4, 0.9, 0.8, 2.5),
        // a speed-change bound narrows v; the heading band narrows ω
        q(0.35, 0.45, -0.2, 0.3, 3.0, -1.2),
        // v* above the reachable speeds, so the box optimum sits on v_hi
        q(0.2, 0.3, -1.0, 1.0, -5.0, 0.5),
    ]
}

fn differ(a: Command, b: Command) -> f64 {
    ((a.v - b.v).abs() / 2.0).max((a.omega - b.omega).abs())
}

#[test]
fn with_an_inactive_flock_row_the_clarabel_path_returns_the_box_optimum_without_solving() {
    for base in qp_bases() {
        // A row that (nearly) touches the box optimum is weakly active: Clarabel stops with a
        // slack of ~4e-3 on it, so its answer is only ~1e-4 accurate there (the presolve's is exact).
        for (delta, tol) in [(0.0, 1e-4), (1e-3, 1e-4), (0.3, 1e-5), (5.0, 1e-5)] {
            let q = qp_with_row_at(&base, delta);
            let (x, it, ok) = q.solve_clarabel();
            assert_eq!((it, ok), (0, true), "{q:?}");
            assert_eq!(x, q.box_optimum());
            assert_eq!(x, q.solve_exact());
            // Clarabel itself finds the same point.
            let (y, it_ipm, ok_ipm) = q.solve_clarabel_ipm();
            assert!(ok_ipm && it_ipm > 0);
            assert!(
                differ(x, y) < tol,
                "presolve {x:?} Clarabel {y:?} for {q:?}"
            );
        }
    }
}

#[test]
fn with_a_binding_flock_row_clarabel_runs_and_meets_the_row() {
    for base in qp_bases() {
        let span = base.lhs(base.box_optimum()) - base.min_lhs();
        // The barely binding row (1e-3 of the span) is nearly weakly active: ~1e-4 accurate.
        for (frac, tol) in [(1e-3, 1e-4), (0.1, 1e-5), (0.5, 1e-5), (0.9, 1e-5)] {
            let q = qp_with_row_at(&base, -frac * span);
            let (x, it, ok) = q.solve_clarabel();
            assert!(ok && it > 0, "{q:?}: it {it} ok {ok}");
            let scale = 1.0 + q.c.abs();
            assert!(q.lhs(x) <= q.c + 1e-7 * scale, "{x:?} violates {q:?}");
            assert!(
                q.lhs(x) >= q.c - tol * scale,
                "{x:?} leaves the row slack in {q:?}"
            );
            assert!(differ(x, q.solve_exact()) < tol, "{x:?} for {q:?}");
        }
    }
}

#[test]
fn clarabel_runs_only_on_steps_whose_flock_row_binds() {
    let m = crazyswarm();
    let c = ctrl(QpSolver::Clarabel);
    // No neighbours: E is flat, the row reads 0 <= rho, inactive.
    let alone = step(&m, &c, &state(0.0, 0.0, 0.0, 0.3), &[], 0.01).unwrap();
    let exact = step(
        &m,
        &ctrl(QpSolver::ActiveSet),
        &state(0.0, 0.0, 0.0, 0.3),
        &[],
        0.01,
    )
    .unwrap();
    assert_eq!(
        (alone.mode, alone.qp_iterations, alone.qp_ok),
        (Mode::Nominal, 0, true)
    );
    assert_eq!(alone.command, exact.command);
    // Beside the leader's wake peak: the row caps the speed.
    let leader = src(&m, 0.0, 0.0, 0.0, 0.2);
    let me = state(-0.1, 0.45, 0.0, 0.2);
    let bound = step(&m, &c, &me, &[leader], 0.01).unwrap();
    let exact = step(&m, &ctrl(QpSolver::ActiveSet), &me, &[leader], 0.01).unwrap();
    assert!(exact.active.flock_cost);
    assert_eq!(bound.mode, Mode::Nominal);
    assert!(bound.qp_ok && bound.qp_iterations > 0, "{bound:?}");
    assert!(differ(bound.command, exact.command) < 1e-5);
}

#[test]
fn seat_upwash_is_the_most_one_wake_gives_and_lies_outside_root_two_b() {
    let m = crazyswarm();
    let (b, mu) = (m.b(), m.wake.params.mu);
    let mut best = (f64::MIN, 0.0);
    for i in 0..=400 {
        for j in 0..=200 {
            let (x, y) = (
                -3.0 * mu + 4.0 * mu * i as f64 / 400.0,
                5.0 * b * j as f64 / 200.0,
            );
            let w = m.wake.effect(b, x, y).w;
            assert!(
                w <= m.w_seat * (1.0 + 1e-9),
                "w({x}, {y}) = {w} > {}",
                m.w_seat
            );
            if w > best.0 {
                best = (w, y);
            }
        }
    }
    assert!(best.0 > m.w_seat * (1.0 - 1e-4), "{best:?} vs {}", m.w_seat);
    assert!(best.1 > 2f64.sqrt() * b && best.1 < 3.0 * b, "{best:?}");
}

/// A follower exactly at its seat behind a leader at its own speed: no move gains upwash.
fn seated_follower(m: &AgentModel) -> (AgentState, Source) {
    let (b, mu) = (m.b(), m.wake.params.mu);
    let y = (0..=3000)
        .map(|j| b + 2.0 * b * j as f64 / 3000.0)
        .fold(b, |a, y| {
            if m.wake.effect(b, -mu, y).w > m.wake.effect(b, -mu, a).w {
                y
            } else {
                a
            }
        });
    (state(-mu, y, 0.0, 0.4), src(m, 0.0, 0.0, 0.0, 0.4))
}

#[test]
fn a_seated_follower_must_probe_under_rho_but_rests_under_a_seat_target() {
    let m = crazyswarm();
    let (me, leader) = seated_follower(&m);
    for s in [QpSolver::Clarabel, QpSolver::ActiveSet] {
        let mut c = ctrl(s);
        c.rho = -4.0;
        let probing = step(&m, &c, &me, &[leader], 0.01).unwrap();
        assert_eq!(
            probing.mode,
            Mode::Relaxed,
            "{s:?}: no step gains W at the peak"
        );
        c.seat_target = Some(0.85);
        let rests = step(&m, &c, &me, &[leader], 0.01).unwrap();
        assert!(rests.w > 0.99 * m.w_seat);
        assert_eq!(rests.mode, Mode::Nominal, "{s:?}");
        // Above the target E may rise, so Problem 1's own optimum is allowed: v*, straight on.
        assert!(!rests.active.flock_cost, "{s:?}");
        assert!(
            (rests.command.v - rests.v_star).abs() < 1e-6,
            "{s:?} {:?}",
            rests.command
        );
        let allowed = -4.0 * ((0.85 * m.w_seat - rests.w) / (0.15 * m.w_seat)).min(1.0);
        assert!(
            allowed > 0.0 && rests.e_dot_predicted <= allowed + 1e-9,
            "{allowed}"
        );
    }
}

#[test]
fn below_the_seat_target_the_full_rho_is_demanded() {
    let m = crazyswarm();
    let (b, mu) = (m.b(), m.wake.params.mu);
    // Far behind and outside: a little upwash, well under (2f - 1)·W_seat.
    let me = state(-2.5 * mu, 2.2 * b, 0.0, 0.4);
    let leader = src(&m, 0.0, 0.0, 0.0, 0.4);
    let mut c = ctrl(QpSolver::ActiveSet);
    c.rho = -0.5;
    let plain = step(&m, &c, &me, &[leader], 0.01).unwrap();
    c.seat_target = Some(0.85);
    let targeted = step(&m, &c, &me, &[leader], 0.01).unwrap();
    assert!(plain.w > 0.0 && plain.w < 0.7 * m.w_seat, "W = {}", plain.w);
    assert_eq!(plain.mode, targeted.mode);
    assert_eq!(plain.command, targeted.command);
}

#[test]
fn a_seat_target_must_lie_strictly_between_zero_and_one() {
    for bad in [0.0, 1.0, 1.5, -0.2, f64::NAN] {
        let mut c = ctrl(QpSolver::ActiveSet);
        c.seat_target = Some(bad);
        let e = c.validate().expect_err("rejected").to_string();
        assert!(e.contains("seat_target") && e.contains("(0, 1)"), "{e}");
    }
    let mut c = ctrl(QpSolver::ActiveSet);
    c.seat_target = Some(0.85);
    assert!(c.validate().is_ok());
}

#[test]
fn with_clarabel_a_binding_flock_row_is_reported_active() {
    // Clarabel stops strictly inside the row it presses against, by more than any fixed
    // tolerance when the row is weakly active; the flag must agree with the exact solver's.
    let m = crazyswarm();
    let mut binding = 0;
    for i in 0..400 {
        let (me, sources) = sweep_case(&m, i);
        let a = step(&m, &ctrl(QpSolver::ActiveSet), &me, &sources, 0.05).unwrap();
        let b = step(&m, &ctrl(QpSolver::Clarabel), &me, &sources, 0.05).unwrap();
        assert_eq!(
            a.active.flock_cost, b.active.flock_cost,
            "case {i}: {a:?} {b:?}"
        );
        binding += usize::from(b.qp_iterations > 0);
    }
    assert!(binding > 100, "too few binding cases: {binding}");
}
