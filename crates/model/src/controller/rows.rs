//! The controller's QP with several linear rows, solved exactly.
//!
//! min α(v − v*)² + β ω²  s.t.  v ∈ [v_lo, v_hi], ω ∈ [w_lo, w_hi], a_k·(v, ω) ≤ c_k for every row.
//!
//! In the scaled coordinates z = (√α (v − v*), √β ω) the objective is |z|², so the answer is
//! the point of a convex polygon (the box and the rows, at most a few dozen half-planes)
//! nearest the origin. It is the origin itself, the projection of the origin on one violated
//! half-plane's line, or a vertex where two lines meet: every candidate is tried, and the
//! feasible one nearest the origin is the exact optimum (no iterations, no tolerances to tune).

/// One linear row a_v·v + a_w·ω ≤ c (v in m/s, ω in rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub a_v: f64,
    pub a_w: f64,
    pub c: f64,
}

/// The box and the objective of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub v_star: f64,
    /// α = 1/(v_max − v_min)², β = 1/ω_max².
    pub alpha: f64,
    pub beta: f64,
    pub v_lo: f64,
    pub v_hi: f64,
    pub w_lo: f64,
    pub w_hi: f64,
    /// The turn rate the objective prefers, rad/s (0 for the controller's own objective).
    pub w_star: f64,
}

/// A half-plane n·z ≤ c in the scaled coordinates.
#[derive(Debug, Clone, Copy)]
struct Half {
    n: [f64; 2],
    c: f64,
}

/// Most rows a step takes (the flock-cost row and the nearest neighbours' separation rows).
pub const MAX_ROWS: usize = 28;

impl Bounds {
    fn half_of(&self, r: &Row, sa: f64, sb: f64) -> Half {
        Half {
            n: [r.a_v / sa, r.a_w / sb],
            c: r.c - r.a_v * self.v_star - r.a_w * self.w_star,
        }
    }

    fn command_at(&self, z: [f64; 2], sa: f64, sb: f64) -> (f64, f64) {
        (
            (self.v_star + z[0] / sa).clamp(self.v_lo, self.v_hi),
            (self.w_star + z[1] / sb).clamp(self.w_lo, self.w_hi),
        )
    }

    /// The optimum over the box and `rows`, (v, ω); None when they admit no command.
    pub fn solve(&self, rows: &[Row]) -> Option<(f64, f64)> {
        let (sa, sb) = (self.alpha.sqrt(), self.beta.sqrt());
        let mut hs = [Half {
            n: [0.0; 2],
            c: 0.0,
        }; MAX_ROWS + 4];
        let mut m = 0;
        // The box as four half-planes.
        for (n, c) in [
            ([1.0, 0.0], sa * (self.v_hi - self.v_star)),
            ([-1.0, 0.0], -sa * (self.v_lo - self.v_star)),
            ([0.0, 1.0], sb * (self.w_hi - self.w_star)),
            ([0.0, -1.0], -sb * (self.w_lo - self.w_star)),
        ] {
            hs[m] = Half { n, c };
            m += 1;
        }
        for r in rows.iter().take(MAX_ROWS) {
            let h = self.half_of(r, sa, sb);
            let nn = h.n[0].abs() + h.n[1].abs();
            if nn == 0.0 {
                // 0 ≤ c: always true, or never.
                if h.c < -1e-12 * (1.0 + r.c.abs()) {
                    return None;
                }
                continue;
            }
            hs[m] = h;
            m += 1;
        }
        let hs = &hs[..m];
        let feasible = |z: [f64; 2]| {
            hs.iter().all(|h| {
                let lhs = h.n[0] * z[0] + h.n[1] * z[1];
                let scale = h.c.abs() + (h.n[0] * z[0]).abs() + (h.n[1] * z[1]).abs();
                lhs <= h.c + 1e-10 * scale + 1e-300
            })
        };
        if feasible([0.0, 0.0]) {
            return Some(self.command_at([0.0, 0.0], sa, sb));
        }
        // A violated half-plane whose line's nearest point is feasible is the optimum: every
        // feasible point lies on its far side, no nearer than that line.
        let mut best: Option<([f64; 2], f64)> = None;
        for h in hs.iter().filter(|h| h.c < 0.0) {
            let nn = h.n[0] * h.n[0] + h.n[1] * h.n[1];
            let z = [h.c * h.n[0] / nn, h.c * h.n[1] / nn];
            let d = z[0] * z[0] + z[1] * z[1];
            if best.is_none_or(|(_, bd)| d < bd) && feasible(z) {
                best = Some((z, d));
            }
        }
        if let Some((z, _)) = best {
            return Some(self.command_at(z, sa, sb));
        }
        for (i, p) in hs.iter().enumerate() {
            for q in &hs[i + 1..] {
                let det = p.n[0] * q.n[1] - p.n[1] * q.n[0];
                let scale = (p.n[0].abs() + p.n[1].abs()) * (q.n[0].abs() + q.n[1].abs());
                if det.abs() <= 1e-14 * scale {
                    continue;
                }
                let z = [
                    (p.c * q.n[1] - q.c * p.n[1]) / det,
                    (p.n[0] * q.c - q.n[0] * p.c) / det,
                ];
                let d = z[0] * z[0] + z[1] * z[1];
                if best.is_none_or(|(_, bd)| d < bd) && feasible(z) {
                    best = Some((z, d));
                }
            }
        }
        best.map(|(z, _)| self.command_at(z, sa, sb))
    }

    /// [`Bounds::solve`] by Clarabel's interior-point method (the cross-check of the exact
    /// solution, `solver: clarabel`): None when Clarabel proves the rows infeasible; the exact
    /// answer when Clarabel fails for any other reason.
    pub fn solve_clarabel(&self, rows: &[Row]) -> Option<(f64, f64)> {
        use clarabel::algebra::CscMatrix;
        use clarabel::solver::{
            DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
        };
        let rows: Vec<&Row> = rows.iter().take(MAX_ROWS).collect();
        let m = rows.len() + 4;
        // ½xᵀPx + qᵀx with x = (v, ω): the objective α(v − v*)² + β(ω − ω*)² up to a constant.
        let p = CscMatrix::new(
            2,
            2,
            vec![0, 1, 2],
            vec![0, 1],
            vec![2.0 * self.alpha, 2.0 * self.beta],
        );
        let q = [
            -2.0 * self.alpha * self.v_star,
            -2.0 * self.beta * self.w_star,
        ];
        // Column-major A: rows first, then v ≤ v_hi, −v ≤ −v_lo, ω ≤ w_hi, −ω ≤ −w_lo.
        let k = rows.len();
        let mut idx_v: Vec<usize> = (0..k).collect();
        idx_v.extend([k, k + 1]);
        let mut val_v: Vec<f64> = rows.iter().map(|r| r.a_v).collect();
        val_v.extend([1.0, -1.0]);
        let mut idx_w: Vec<usize> = (0..k).collect();
        idx_w.extend([k + 2, k + 3]);
        let mut val_w: Vec<f64> = rows.iter().map(|r| r.a_w).collect();
        val_w.extend([1.0, -1.0]);
        let colptr = vec![0, idx_v.len(), idx_v.len() + idx_w.len()];
        let mut rowval = idx_v;
        rowval.extend(idx_w);
        let mut nzval = val_v;
        nzval.extend(val_w);
        let a = CscMatrix::new(m, 2, colptr, rowval, nzval);
        let mut b: Vec<f64> = rows.iter().map(|r| r.c).collect();
        b.extend([self.v_hi, -self.v_lo, self.w_hi, -self.w_lo]);
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .build()
            .ok()?;
        let mut solver =
            DefaultSolver::new(&p, &q, &a, &b, &[NonnegativeConeT(m)], settings).ok()?;
        solver.solve();
        let sol = &solver.solution;
        match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved
                if sol.x.len() == 2 && sol.x.iter().all(|x| x.is_finite()) =>
            {
                Some((
                    sol.x[0].clamp(self.v_lo, self.v_hi),
                    sol.x[1].clamp(self.w_lo, self.w_hi),
                ))
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => None,
            _ => self.solve(&rows.into_iter().copied().collect::<Vec<_>>()),
        }
    }

    /// The box point that violates the rows least: the smallest s ≥ 0 for which the box and
    /// every row widened to a_k·x ≤ c_k + s·|a_k| admit a command, then the optimum there
    /// (bisection; s is in the rows' own units of m/s-like distance, scaled by |a_k|).
    pub fn least_violation(&self, rows: &[Row]) -> (f64, f64) {
        // `solve` reads the first MAX_ROWS rows only: widen those, on the stack.
        let mut buf = [Row {
            a_v: 0.0,
            a_w: 0.0,
            c: 0.0,
        }; MAX_ROWS];
        fn widen<'b>(buf: &'b mut [Row; MAX_ROWS], rows: &[Row], s: f64) -> &'b [Row] {
            for (w, r) in buf.iter_mut().zip(rows) {
                *w = Row {
                    c: r.c + s * r.a_v.hypot(r.a_w),
                    ..*r
                };
            }
            &buf[..rows.len().min(MAX_ROWS)]
        }
        // Every row holds at some s: the box is bounded.
        let corner_gap = rows
            .iter()
            .map(|r| {
                let n = r.a_v.hypot(r.a_w);
                if n == 0.0 {
                    0.0
                } else {
                    (r.a_v.abs() * self.v_hi.abs().max(self.v_lo.abs())
                        + r.a_w.abs() * self.w_hi.abs().max(self.w_lo.abs())
                        - r.c)
                        .max(0.0)
                        / n
                }
            })
            .fold(0.0, f64::max);
        let (mut lo, mut hi) = (0.0, corner_gap + 1e-9);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if self.solve(widen(&mut buf, rows, mid)).is_some() {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        self.solve(widen(&mut buf, rows, hi)).unwrap_or((
            self.v_star.clamp(self.v_lo, self.v_hi),
            self.w_star.clamp(self.w_lo, self.w_hi),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bounds() -> Bounds {
        Bounds {
            v_star: 0.4,
            alpha: 1.0 / (2.0f64 - 0.01).powi(2),
            beta: 1.0,
            v_lo: 0.01,
            v_hi: 2.0,
            w_lo: -1.0,
            w_hi: 1.0,
            w_star: 0.0,
        }
    }

    /// Brute force over a fine grid of the box: the best admissible point.
    fn grid(b: &Bounds, rows: &[Row]) -> Option<(f64, f64, f64)> {
        let mut best: Option<(f64, f64, f64)> = None;
        let n = 400;
        for i in 0..=n {
            for j in 0..=n {
                let v = b.v_lo + (b.v_hi - b.v_lo) * i as f64 / n as f64;
                let w = b.w_lo + (b.w_hi - b.w_lo) * j as f64 / n as f64;
                if rows.iter().all(|r| r.a_v * v + r.a_w * w <= r.c) {
                    let j = b.alpha * (v - b.v_star).powi(2) + b.beta * w * w;
                    if best.is_none_or(|x| j < x.2) {
                        best = Some((v, w, j));
                    }
                }
            }
        }
        best
    }

    #[test]
    fn no_rows_gives_the_box_optimum() {
        assert_eq!(bounds().solve(&[]), Some((0.4, 0.0)));
    }

    #[test]
    fn the_exact_optimum_is_no_worse_than_a_fine_grid_and_admissible() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let b = bounds();
        let mut solved = 0;
        for _ in 0..300 {
            let k = rng.gen_range(1..5);
            let rows: Vec<Row> = (0..k)
                .map(|_| Row {
                    a_v: rng.gen_range(-3.0..3.0),
                    a_w: rng.gen_range(-3.0..3.0),
                    c: rng.gen_range(-2.0..2.0),
                })
                .collect();
            let exact = b.solve(&rows);
            let brute = grid(&b, &rows);
            match (exact, brute) {
                (Some((v, w)), Some((_, _, jg))) => {
                    solved += 1;
                    for r in &rows {
                        assert!(r.a_v * v + r.a_w * w <= r.c + 1e-9, "row violated");
                    }
                    let j = b.alpha * (v - b.v_star).powi(2) + b.beta * w * w;
                    assert!(j <= jg + 1e-9, "exact {j} worse than grid {jg}");
                }
                // The grid may miss a sliver the exact solver finds, never the reverse.
                (Some(_), None) => {}
                (None, Some(g)) => panic!("infeasible, yet the grid found {g:?} for {rows:?}"),
                (None, None) => {}
            }
        }
        assert!(
            solved > 100,
            "the test must exercise feasible cases ({solved})"
        );
    }

    #[test]
    fn clarabel_finds_the_exact_optimum_of_several_rows() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let b = Bounds {
            w_star: 0.2,
            ..bounds()
        };
        let (mut agreed, mut infeasible) = (0, 0);
        for _ in 0..300 {
            let rows: Vec<Row> = (0..rng.gen_range(1..6))
                .map(|_| Row {
                    a_v: rng.gen_range(-3.0..3.0),
                    a_w: rng.gen_range(-3.0..3.0),
                    c: rng.gen_range(-2.0..2.0),
                })
                .collect();
            match (b.solve(&rows), b.solve_clarabel(&rows)) {
                (Some((v, w)), Some((vc, wc))) => {
                    assert!((v - vc).abs() < 1e-5 && (w - wc).abs() < 1e-5, "{rows:?}");
                    agreed += 1;
                }
                (None, None) => infeasible += 1,
                (x, y) => panic!("exact {x:?} vs Clarabel {y:?} for {rows:?}"),
            }
        }
        assert!(
            agreed > 100 && infeasible > 10,
            "{agreed} agreed, {infeasible} infeasible"
        );
    }

    #[test]
    fn an_infeasible_set_yields_the_least_violating_command() {
        let b = bounds();
        // v ≥ 2.5 cannot hold in [0.01, 2]: the least violation is v = v_hi.
        let rows = [Row {
            a_v: -1.0,
            a_w: 0.0,
            c: -2.5,
        }];
        assert_eq!(b.solve(&rows), None);
        let (v, _) = b.least_violation(&rows);
        assert!((v - 2.0).abs() < 1e-6, "{v}");
    }
}
