//! Problem 1 with its one flock-cost row: Theorem 3's bound, the exact KKT solution and
//! Clarabel's interior-point method (one solver per thread, refilled each step).

use super::Command;

/// min α(v − v*)² + β ω²  s.t.  a_v v + a_w ω ≤ c,  v ∈ [v_lo, v_hi],  ω ∈ [w_lo, w_hi].
#[derive(Debug, Clone, Copy)]
pub(super) struct Qp {
    pub(super) v_star: f64,
    pub(super) inv_dv2: f64,
    pub(super) inv_w2: f64,
    pub(super) v_lo: f64,
    pub(super) v_hi: f64,
    pub(super) w_lo: f64,
    pub(super) w_hi: f64,
    pub(super) a_v: f64,
    pub(super) a_w: f64,
    pub(super) c: f64,
}

impl Qp {
    /// Theorem 3: the smallest left side over the box.
    pub(super) fn min_lhs(&self) -> f64 {
        let v = if self.a_v >= 0.0 {
            self.v_lo
        } else {
            self.v_hi
        };
        let w = if self.a_w >= 0.0 {
            self.w_lo
        } else {
            self.w_hi
        };
        self.a_v * v + self.a_w * w
    }

    /// Problem 2's solution: the objective's minimiser over the box alone.
    pub(super) fn box_optimum(&self) -> Command {
        Command {
            v: self.v_star.clamp(self.v_lo, self.v_hi),
            omega: 0.0f64.clamp(self.w_lo, self.w_hi),
        }
    }

    /// The box optimum when it already satisfies the flock-cost row: then it is Problem 1's
    /// solution exactly (the KKT conditions hold with a zero multiplier on that row).
    pub(super) fn optimum_if_flock_row_inactive(&self) -> Option<Command> {
        let x0 = self.box_optimum();
        (self.lhs(x0) <= self.c).then_some(x0)
    }

    pub(super) fn at(&self, lambda: f64) -> Command {
        // Stationarity of the Lagrangian, then projection on the box (the objective is separable).
        Command {
            v: (self.v_star - lambda * self.a_v / (2.0 * self.inv_dv2)).clamp(self.v_lo, self.v_hi),
            omega: (-lambda * self.a_w / (2.0 * self.inv_w2)).clamp(self.w_lo, self.w_hi),
        }
    }

    pub(super) fn lhs(&self, x: Command) -> f64 {
        self.a_v * x.v + self.a_w * x.omega
    }

    /// Exact KKT solution; the constraint's left side is piecewise linear and non-increasing in
    /// the multiplier λ, so the root lies between two breakpoints and is found by interpolation.
    pub(super) fn solve_exact(&self) -> Command {
        if let Some(x0) = self.optimum_if_flock_row_inactive() {
            return x0;
        }
        let mut bps: [f64; 5] = [0.0; 5];
        let mut n = 1;
        let mut push = |l: f64| {
            if l.is_finite() && l > 0.0 {
                bps[n] = l;
                n += 1;
            }
        };
        if self.a_v != 0.0 {
            let k = 2.0 * self.inv_dv2 / self.a_v;
            push((self.v_star - self.v_lo) * k);
            push((self.v_star - self.v_hi) * k);
        }
        if self.a_w != 0.0 {
            let k = -2.0 * self.inv_w2 / self.a_w;
            push(self.w_lo * k);
            push(self.w_hi * k);
        }
        let bps = &mut bps[..n];
        bps.sort_by(|a, b| a.total_cmp(b));
        let mut prev_l = 0.0;
        let mut prev_g = self.lhs(self.at(0.0));
        for &l in bps.iter().skip(1) {
            let g = self.lhs(self.at(l));
            if g <= self.c {
                let t = if prev_g > g {
                    (prev_g - self.c) / (prev_g - g)
                } else {
                    1.0
                };
                return self.at(prev_l + t * (l - prev_l));
            }
            prev_l = l;
            prev_g = g;
        }
        // Past the last breakpoint both variables sit on bounds: the box corner minimising lhs.
        self.at(f64::MAX / 4.0)
    }

    /// Problem 1 with Clarabel. When the flock-cost row is inactive the answer is known in
    /// closed form and Clarabel is not called (0 iterations); Clarabel would only approximate it.
    pub(super) fn solve_clarabel(&self) -> (Command, u32, bool) {
        match self.optimum_if_flock_row_inactive() {
            Some(x0) => (x0, 0, true),
            None => self.solve_clarabel_ipm(),
        }
    }

    /// Problem 1 by Clarabel's interior-point method. Falls back to the exact solution if
    /// Clarabel does not succeed (feasibility was established beforehand, so that can only be
    /// numerical trouble).
    ///
    /// Every QP of this controller has the same sparsity, so one solver per thread is set up
    /// once and then given each step's data with Clarabel's data updates: the KKT structure
    /// and its symbolic factorisation are reused, the interior-point method still starts cold,
    /// so the answer depends only on this step's data (runs stay deterministic).
    pub(super) fn solve_clarabel_ipm(&self) -> (Command, u32, bool) {
        use clarabel::solver::{DefaultSolver, IPSolver, SolverStatus};
        use std::cell::RefCell;
        thread_local! {
            static SOLVER: RefCell<Option<DefaultSolver<f64>>> = const { RefCell::new(None) };
        }
        let data = self.clarabel_data();
        let solved = SOLVER.with(|cell| {
            let mut slot = cell.borrow_mut();
            let reused = match slot.as_mut() {
                Some(s) => s
                    .update_P(&data.p_values.to_vec())
                    .and_then(|_| s.update_q(&data.q.to_vec()))
                    .and_then(|_| s.update_A(&data.a_values.to_vec()))
                    .and_then(|_| s.update_b(&data.b.to_vec()))
                    .is_ok(),
                None => false,
            };
            if !reused {
                *slot = data.new_solver();
            }
            slot.as_mut().map(|s| {
                s.solve();
                let sol = &s.solution;
                let ok = matches!(
                    sol.status,
                    SolverStatus::Solved | SolverStatus::AlmostSolved
                ) && sol.x.len() == 2
                    && sol.x.iter().all(|x| x.is_finite());
                (
                    ok,
                    sol.x.first().copied(),
                    sol.x.get(1).copied(),
                    sol.iterations,
                )
            })
        });
        match solved {
            Some((true, Some(v), Some(omega), it)) => (
                Command {
                    v: v.clamp(self.v_lo, self.v_hi),
                    omega: omega.clamp(self.w_lo, self.w_hi),
                },
                it,
                true,
            ),
            Some((_, _, _, it)) => (self.solve_exact(), it, false),
            None => (self.solve_exact(), 0, false),
        }
    }

    /// ½xᵀPx + qᵀx with x = (v, ω): P = diag(2α, 2β), q = (−2αv*, 0); rows of Ax ≤ b:
    /// flock-cost constraint, v ≤ v_hi, −v ≤ −v_lo, ω ≤ w_hi, −ω ≤ −w_lo.
    pub(super) fn clarabel_data(&self) -> ClarabelData {
        ClarabelData {
            p_values: [2.0 * self.inv_dv2, 2.0 * self.inv_w2],
            q: [-2.0 * self.inv_dv2 * self.v_star, 0.0],
            a_values: [self.a_v, 1.0, -1.0, self.a_w, 1.0, -1.0],
            b: [self.c, self.v_hi, -self.v_lo, self.w_hi, -self.w_lo],
        }
    }
}

pub(super) struct ClarabelData {
    pub(super) p_values: [f64; 2],
    pub(super) q: [f64; 2],
    pub(super) a_values: [f64; 6],
    pub(super) b: [f64; 5],
}

impl ClarabelData {
    pub(super) fn new_solver(&self) -> Option<clarabel::solver::DefaultSolver<f64>> {
        use clarabel::algebra::CscMatrix;
        use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, NonnegativeConeT};
        let p = CscMatrix::new(2, 2, vec![0, 1, 2], vec![0, 1], self.p_values.to_vec());
        let a = CscMatrix::new(
            5,
            2,
            vec![0, 3, 6],
            vec![0, 1, 2, 0, 3, 4],
            self.a_values.to_vec(),
        );
        // Data updates need the problem's structure untouched: no presolve, no dropped zeros
        // (a_v or a_w may be exactly 0 at one step and not the next).
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .equilibrate_enable(false)
            // Two variables and well-scaled data: refinement buys nothing but extra solves.
            .iterative_refinement_enable(false)
            .build()
            .ok()?;
        DefaultSolver::new(&p, &self.q, &a, &self.b, &[NonnegativeConeT(5)], settings).ok()
    }
}
