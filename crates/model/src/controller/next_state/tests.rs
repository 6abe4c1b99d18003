use super::*;
use crate::controller::tests::crazyswarm;
use crate::controller::{prepare, step, step_with_fields, ControlError, ControllerParams};
use crate::wake::fields_at;

/// A small seeded generator (xorshift64*): the tests need no RNG crate.
struct Rng(u64);
impl Rng {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

fn ctrl(constraint: ConstraintForm, solver: QpSolver, rho: f64) -> ControllerParams {
    ControllerParams {
        epsilon: 0.2,
        theta_g: 0.0,
        rho,
        seat_target: None,
        solver,
        horizon_s: None,
        constraint,
        leader_switch: None,
        seat_seeking: None,
        heading_hold_s: None,
        separation: None,
    }
}

/// A follower somewhere around a leader (and sometimes a third agent), as a flight meets them:
/// headings in the band, speeds about the isolated optimum.
fn random_case(m: &AgentModel, rng: &mut Rng) -> (AgentState, Vec<Source>) {
    let mut sources = vec![Source::new(
        Vector2::new(0.0, 0.0),
        rng.range(-0.1, 0.1),
        rng.range(0.2, 0.7),
        m.wake,
    )];
    if rng.unit() < 0.5 {
        sources.push(Source::new(
            Vector2::new(rng.range(-0.8, 0.0), rng.range(-0.9, -0.3)),
            rng.range(-0.1, 0.1),
            rng.range(0.2, 0.7),
            m.wake,
        ));
    }
    let me = AgentState {
        pos: Vector2::new(rng.range(-1.0, 0.2), rng.range(0.25, 0.8)),
        theta: rng.range(-0.19, 0.19),
        v: rng.range(0.2, 0.7),
    };
    (me, sources)
}

/// The reference: the best of [`boundary_candidates`] on a fine grid.
fn boundary_search(
    ns: &NextState,
    prep: &Prep,
    nw: usize,
    nv: usize,
    bisect: u32,
) -> Option<Command> {
    boundary_candidates(ns, prep, nw, nv, bisect)
        .into_iter()
        .min_by(|a, b| objective(prep, *a).total_cmp(&objective(prep, *b)))
}

fn objective(prep: &Prep, c: Command) -> f64 {
    let qp = prep.qp;
    (c.v - qp.v_star).powi(2) * qp.inv_dv2 + c.omega * c.omega * qp.inv_w2
}

#[test]
fn next_state_agrees_with_the_linearised_form_as_dt_shrinks() {
    // The two differ by the step's second-order remainder: O(dt) in the command, large near
    // the vortex lines where E curves on the core's scale (5 cm). The worst difference over
    // random states shrinks ~10x per decade of dt and the modes agree.
    let m = crazyswarm();
    let worst_at = |dt: f64| {
        let mut rng = Rng(0x5eed_0001);
        let (mut worst, mut binding) = (0.0f64, 0);
        for i in 0..300 {
            let (me, sources) = random_case(&m, &mut rng);
            let rho = if i % 2 == 0 { 0.0 } else { -4.0 };
            let lin = ctrl(ConstraintForm::Linearised, QpSolver::ActiveSet, rho);
            let nxt = ctrl(ConstraintForm::NextState, QpSolver::ActiveSet, rho);
            let a = step(&m, &lin, &me, &sources, dt).expect("finite");
            let b = step(&m, &nxt, &me, &sources, dt).expect("finite");
            assert_eq!(a.mode, b.mode, "dt {dt}, case {i}: {a:?} vs {b:?}");
            binding += usize::from(a.active.flock_cost);
            let d = ((a.command.v - b.command.v) / 1.99).abs()
                + (a.command.omega - b.command.omega).abs();
            worst = worst.max(d);
        }
        assert!(
            binding > 50,
            "dt {dt}: too few cases with the constraint binding: {binding}"
        );
        worst
    };
    let (coarse, fine) = (worst_at(1e-4), worst_at(1e-5));
    assert!(
        fine < 1e-3,
        "commands differ by {fine} (scaled) at dt = 1e-5"
    );
    assert!(
        coarse > 5.0 * fine,
        "no O(dt) convergence: {coarse} at 1e-4, {fine} at 1e-5"
    );
}

/// Solver against the reference grid over `cases` random states with look-ahead `horizon`:
/// (cases where the solver is worse than the grid's best by more than 1e-9 in the objective,
/// binding cases, infeasible cases). Every nominal command is checked admissible, and the
/// solver may never call a step infeasible that the grid solves.
fn against_grid(seed: u64, cases: usize, horizon: Option<f64>) -> (usize, usize, usize) {
    let m = crazyswarm();
    let mut rng = Rng(seed);
    let (mut worse, mut binding, mut relaxed) = (0, 0, 0);
    for i in 0..cases {
        let (me, sources) = random_case(&m, &mut rng);
        let mut c = ctrl(
            ConstraintForm::NextState,
            QpSolver::ActiveSet,
            if i % 3 == 0 { 0.0 } else { -4.0 },
        );
        c.horizon_s = horizon;
        let dt = 0.01;
        let fields = fields_at(&me.pos, m.b(), &sources);
        let prep = prepare(&m, &c, &me, &fields, dt).expect("finite");
        let ns = NextState::new(&m, &me, &prep, &sources);
        let out = step(&m, &c, &me, &sources, dt).expect("finite");
        // 41 turn rates over the band, 200 speeds each side of v*, bisection to 1e-18.
        let grid = boundary_search(&ns, &prep, 41, 200, 60);
        match (out.mode, grid) {
            (Mode::Nominal, Some(g)) => {
                let tol = VIOLATION_TOL * (1.0 + ns.e0.abs());
                assert!(ns.g(out.command) <= tol, "case {i}: command not admissible");
                let (js, jg) = (objective(&prep, out.command), objective(&prep, g));
                worse += usize::from(js > jg + 1e-9);
                binding += usize::from(out.active.flock_cost);
            }
            (Mode::Relaxed, None) => relaxed += 1,
            (mode, g) => panic!("case {i}: solver {mode:?} {:?}, grid {g:?}", out.command),
        }
    }
    (worse, binding, relaxed)
}

#[test]
fn next_state_finds_the_optimum_of_a_grid_search_of_the_nonlinear_constraint() {
    // The paper's one-step formulation (τ = dt): the grid's optimum in every case.
    let (worse, binding, relaxed) = against_grid(0x5eed_0002, 200, None);
    assert_eq!(
        worse, 0,
        "the solver missed the grid's optimum in {worse} cases"
    );
    assert!(binding > 40, "too few binding cases: {binding}");
    assert!(relaxed > 5, "too few infeasible cases: {relaxed}");
}

#[test]
fn with_a_long_look_ahead_the_next_state_solver_mostly_finds_the_grids_optimum() {
    // Over τ = 0.25–1 s the admissible set fragments across ω; the coarse search (21 turn
    // rates) then lands in the best fragment in most cases, a neighbouring one otherwise.
    let (w1, b1, _) = against_grid(0x5eed_0005, 60, Some(0.25));
    let (w2, b2, _) = against_grid(0x5eed_0006, 60, Some(1.0));
    assert!(b1 + b2 > 40, "too few binding cases: {}", b1 + b2);
    assert!(
        w1 + w2 <= 12,
        "the grid's optimum missed in {} of 120 cases",
        w1 + w2
    );
}

#[test]
fn sqp_on_clarabel_and_on_the_exact_qp_agree() {
    let m = crazyswarm();
    let mut rng = Rng(0x5eed_0003);
    let mut worst = 0.0f64;
    let mut binding = 0;
    for i in 0..100 {
        let (me, sources) = random_case(&m, &mut rng);
        let a = ctrl(
            ConstraintForm::NextState,
            QpSolver::ActiveSet,
            [0.0, -4.0][i % 2],
        );
        let b = ControllerParams {
            solver: QpSolver::Clarabel,
            ..a
        };
        let x = step(&m, &a, &me, &sources, 0.01).expect("finite");
        let y = step(&m, &b, &me, &sources, 0.01).expect("finite");
        assert_eq!(x.mode, y.mode, "case {i}");
        binding += usize::from(x.active.flock_cost);
        worst = worst
            .max((x.command.v - y.command.v).abs() / 1.99)
            .max((x.command.omega - y.command.omega).abs());
    }
    assert!(binding > 20, "too few binding cases: {binding}");
    assert!(worst < 1e-8, "SQP solvers differ by {worst}");
}

#[test]
fn when_no_command_keeps_e_from_rising_the_step_falls_back_to_problem_two() {
    // At the wake's peak behind a leader running away faster than v_max can follow.
    let m = crazyswarm();
    let fast = Source::new(Vector2::new(0.0, 0.0), 0.0, 50.0, m.wake);
    let me = AgentState {
        pos: Vector2::new(-0.4, 0.42),
        theta: 0.0,
        v: 0.3,
    };
    let c = ctrl(ConstraintForm::NextState, QpSolver::ActiveSet, 0.0);
    let out = step(&m, &c, &me, &[fast], 0.01).expect("a status, not an error");
    assert_eq!(out.mode, Mode::Relaxed);
    assert!((out.command.v - out.v_star.clamp(0.01, 2.0)).abs() < 1e-12);
    assert_eq!(out.command.omega, 0.0);
    assert!(!out.active.flock_cost);
    assert!(out.e_dot_predicted > 0.0, "{out:?}");
    // The same leader at a followable speed: admissible.
    let slow = Source::new(Vector2::new(0.0, 0.0), 0.0, 1.0, m.wake);
    assert_eq!(
        step(&m, &c, &me, &[slow], 0.01).expect("finite").mode,
        Mode::Nominal
    );
}

#[test]
fn a_nominal_next_state_command_keeps_the_true_next_cost_within_rho_dt() {
    // Unlike the linearisation, the exact form leaves no second-order remainder.
    let m = crazyswarm();
    let mut rng = Rng(0x5eed_0004);
    let mut binding = 0;
    for _ in 0..100 {
        let (me, sources) = random_case(&m, &mut rng);
        let c = ctrl(ConstraintForm::NextState, QpSolver::ActiveSet, -4.0);
        let dt = 0.04;
        let out = step(&m, &c, &me, &sources, dt).expect("finite");
        if out.mode != Mode::Nominal {
            continue;
        }
        binding += usize::from(out.active.flock_cost);
        let next = crate::controller::integrate(&me, out.command, dt);
        let moved: Vec<Source> = sources
            .iter()
            .map(|s| Source {
                pos: s.pos + s.dir * (s.speed * dt),
                ..*s
            })
            .collect();
        let e1 = fields_at(&next.pos, m.b(), &moved).cost(0.0);
        assert!(
            e1 - out.e - c.rho * dt <= 1e-9 * (1.0 + out.e.abs()),
            "{e1} vs {}",
            out.e
        );
    }
    assert!(binding > 20, "too few binding cases: {binding}");
}

#[test]
fn fields_alone_cannot_drive_the_next_state_form() {
    let m = crazyswarm();
    let c = ctrl(ConstraintForm::NextState, QpSolver::ActiveSet, 0.0);
    let me = AgentState {
        pos: Vector2::new(0.0, 0.0),
        theta: 0.0,
        v: 0.3,
    };
    let r = step_with_fields(&m, &c, &me, &crate::wake::Fields::default(), 0.01);
    assert_eq!(r, Err(ControlError::SourcesNeeded));
}
