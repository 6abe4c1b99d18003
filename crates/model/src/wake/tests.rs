use super::*;
use proptest::prelude::*;
use std::f64::consts::{PI, SQRT_2};

/// The paper's RQ-11 Raven (b = 0.7 m, Γ = 1.24 m²/s, r* = 0.054 m) with μ = σ = 2b.
pub(crate) fn raven() -> Wake {
    let gamma = 1.24;
    Wake::new(WakeParams {
        b: 0.7,
        gamma,
        omega_core: gamma / (2.0 * PI * 0.054 * 0.054),
        mu: 1.4,
        sigma: 1.4,
        sigma_cutoff: 6.0,
        span_cutoff_b: 20.0,
        taper_b: 5.0,
    })
    .expect("valid")
}

/// Adaptive-free composite Simpson on pieces split at every kink of f.
fn quad(f: impl Fn(f64) -> f64, lo: f64, hi: f64, kinks: &[f64]) -> f64 {
    let mut pts = vec![lo, hi];
    pts.extend(kinks.iter().copied().filter(|k| *k > lo && *k < hi));
    pts.sort_by(|a, b| a.total_cmp(b));
    let mut total = 0.0;
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let n = 4000;
        let h = (b - a) / n as f64;
        let mut s = f(a) + f(b);
        for i in 1..n {
            let x = a + i as f64 * h;
            s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(x);
        }
        total += s * h / 3.0;
    }
    total
}

#[test]
fn upwash_is_zero_exactly_at_root_two_b() {
    let wk = raven();
    let b = wk.params.b;
    let (w, _) = wk.span_integrals(b, SQRT_2 * b);
    assert!(w.abs() < 1e-13, "w(√2 b) = {w}");
    let (w, _) = wk.span_integrals(b, -SQRT_2 * b);
    assert!(w.abs() < 1e-13);
}

#[test]
fn upwash_matches_theorem_two_log_form_between_core_edges() {
    let wk = raven();
    let (b, r) = (wk.params.b, wk.vortex.r_star);
    let k = wk.params.gamma / (2.0 * PI);
    for i in 0..=50 {
        let y = b + r + (b - 2.0 * r) * i as f64 / 50.0;
        let (w, _) = wk.span_integrals(b, y);
        let log_form = k * (y * y / (4.0 * b * b - y * y)).ln();
        assert!((w - log_form).abs() < 1e-12, "y={y}: {w} vs {log_form}");
    }
}

#[test]
fn downwash_inside_root_two_b_upwash_outside() {
    let wk = raven();
    let b = wk.params.b;
    for i in 1..400 {
        let y = i as f64 * 0.01 * b;
        let (w, _) = wk.span_integrals(b, y);
        let root = SQRT_2 * b;
        if y < root - 1e-9 {
            assert!(w < 0.0, "w({y}) = {w} should be downwash");
        } else if y > root + 1e-9 {
            assert!(w > 0.0, "w({y}) = {w} should be upwash");
        }
    }
}

#[test]
fn rolling_tendency_changes_sign_once_beyond_the_tip() {
    let wk = raven();
    let b = wk.params.b;
    let mut changes = 0;
    let mut prev = wk.span_integrals(b, b * 1.0001).1;
    for i in 1..2000 {
        let y = b * (1.0001 + i as f64 * 0.01);
        let m = wk.span_integrals(b, y).1;
        if m.signum() != prev.signum() {
            changes += 1;
        }
        prev = m;
    }
    assert_eq!(changes, 1);
}

#[test]
fn closed_forms_agree_with_quadrature() {
    let wk = raven();
    let (b, r) = (wk.params.b, wk.vortex.r_star);
    for &bi in &[b, 0.5 * b, 1.3 * b] {
        for &y in &[0.0, 0.3, 0.7, 0.99, 1.2, 1.4, 1.7, 2.5, 5.0, -1.1] {
            let kinks = [-b - r, -b, -b + r, b - r, b, b + r];
            let w_q = quad(|s| wk.f(s), y - bi, y + bi, &kinks);
            let m_q = quad(|s| (s - y) * wk.f(s), y - bi, y + bi, &kinks);
            let (w, m) = wk.span_integrals(bi, y);
            let scale = 1e-9 * (1.0 + w_q.abs().max(m_q.abs()));
            assert!((w - w_q).abs() < scale, "w bi={bi} y={y}: {w} vs {w_q}");
            assert!((m - m_q).abs() < scale, "m bi={bi} y={y}: {m} vs {m_q}");
        }
    }
}

#[test]
fn upwash_is_even_and_rolling_tendency_odd_in_y() {
    let wk = raven();
    for &x in &[-3.0, -1.4, 0.0, 0.8] {
        for &y in &[0.1, 0.7, 1.0, 1.5, 3.0, 11.0, 13.5] {
            let p = wk.effect(0.7, x, y);
            let q = wk.effect(0.7, x, -y);
            assert!((p.w - q.w).abs() < 1e-14 * (1.0 + p.w.abs()));
            assert!((p.m + q.m).abs() < 1e-14 * (1.0 + p.m.abs()));
            assert!((p.dw_dy + q.dw_dy).abs() < 1e-12 * (1.0 + p.dw_dy.abs()));
        }
    }
}

#[test]
fn best_place_to_sit_is_behind_the_leader() {
    let wk = raven();
    let y = 1.8 * wk.params.b;
    let (mut best_x, mut best_w) = (0.0, f64::MIN);
    for i in -400..=400 {
        let x = i as f64 * 0.01;
        let w = wk.effect(0.7, x, y).w;
        if w > best_w {
            best_w = w;
            best_x = x;
        }
    }
    assert!(
        (best_x + wk.params.mu).abs() < 0.011,
        "peak at x = {best_x}"
    );
    assert!(
        wk.effect(0.7, wk.params.mu, y).w < 0.2 * best_w,
        "ahead must be worse"
    );
}

#[test]
fn far_agents_cost_nothing_and_the_cutoff_is_continuous() {
    let wk = raven();
    let b = wk.params.b;
    assert_eq!(wk.effect(b, 0.0, 20.0 * b + 1e-9), PairEffect::default());
    assert_eq!(
        wk.effect(b, -wk.params.mu - 6.0 * 1.4 - 1e-9, 1.5),
        PairEffect::default()
    );
    let just_in = wk.effect(b, -1.4, 20.0 * b - 1e-7);
    assert!(just_in.w.abs() < 1e-9 && just_in.dw_dy.abs() < 1e-6);
}

fn check_gradients(wk: &Wake, bi: f64, x: f64, y: f64) {
    let h = 1e-6;
    let e = wk.effect(bi, x, y);
    let ex = |dx: f64| wk.effect(bi, x + dx, y);
    let ey = |dy: f64| wk.effect(bi, x, y + dy);
    let fd = [
        ((ex(h).w - ex(-h).w) / (2.0 * h), e.dw_dx, "dw_dx"),
        ((ey(h).w - ey(-h).w) / (2.0 * h), e.dw_dy, "dw_dy"),
        ((ex(h).m - ex(-h).m) / (2.0 * h), e.dm_dx, "dm_dx"),
        ((ey(h).m - ey(-h).m) / (2.0 * h), e.dm_dy, "dm_dy"),
    ];
    for (num, ana, name) in fd {
        assert!(
            (num - ana).abs() < 1e-5 * (1.0 + ana.abs()),
            "{name} at ({x},{y}) bi={bi}: numeric {num} analytic {ana}"
        );
    }
}

#[test]
fn analytic_gradients_match_central_differences() {
    let wk = raven();
    for &bi in &[0.7, 0.45] {
        for &x in &[-4.0, -1.4, -0.5, 0.3] {
            // Avoid the kinks (core edges), where one-sided slopes differ.
            for &y in &[0.05, 0.33, 0.9, 1.1, 1.25, 1.62, 2.3, 4.0, -1.7, 11.0, 13.1] {
                check_gradients(&wk, bi, x, y);
            }
        }
    }
}

#[test]
fn fields_are_invariant_under_rotation_and_translation() {
    let wk = raven();
    let place = |rot: f64, shift: Vector2<f64>| {
        let (s, c) = rot.sin_cos();
        let r = |v: Vector2<f64>| Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y) + shift;
        let sources = [
            Source::new(r(Vector2::new(0.0, 0.0)), rot, 12.0, wk),
            Source::new(r(Vector2::new(-1.0, -2.0)), rot + 0.05, 11.0, wk),
        ];
        let f = fields_at(&r(Vector2::new(-1.3, 1.2)), 0.7, &sources);
        let (gs, gc) = (-rot).sin_cos();
        let back = |v: Vector2<f64>| Vector2::new(gc * v.x - gs * v.y, gs * v.x + gc * v.y);
        (f.w, f.m, back(f.grad_w), back(f.grad_m), f.dw_dt)
    };
    let a = place(0.0, Vector2::zeros());
    let b = place(2.1, Vector2::new(5.0, -3.0));
    assert!((a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12);
    assert!((a.2 - b.2).norm() < 1e-12 && (a.3 - b.3).norm() < 1e-12);
    assert!((a.4 - b.4).abs() < 1e-12);
}

#[test]
fn time_derivative_matches_moving_the_sources() {
    let wk = raven();
    let at = |t: f64| {
        let s = [
            Source::new(Vector2::new(12.0 * t, 0.0), 0.0, 12.0, wk),
            Source::new(
                Vector2::new(-0.2 + 11.0 * t * 0.2f64.cos(), 11.0 * t * 0.2f64.sin()),
                0.2,
                11.0,
                wk,
            ),
        ];
        fields_at(&Vector2::new(-1.2, 1.3), 0.7, &s)
    };
    let h = 1e-6;
    let num_w = (at(h).w - at(-h).w) / (2.0 * h);
    let num_m = (at(h).m - at(-h).m) / (2.0 * h);
    let f0 = at(0.0);
    assert!((num_w - f0.dw_dt).abs() < 1e-5 * (1.0 + num_w.abs()));
    assert!((num_m - f0.dm_dt).abs() < 1e-5 * (1.0 + num_m.abs()));
}

#[test]
fn invalid_wake_parameters_are_rejected_with_the_field_name() {
    let mut p = raven().params;
    p.b = -1.0;
    let err = Wake::new(p).unwrap_err().to_string();
    assert!(err.contains("b"), "{err}");
    let mut p = raven().params;
    p.sigma = f64::NAN;
    assert!(Wake::new(p).unwrap_err().to_string().contains("sigma"));
}

proptest! {
    #[test]
    fn no_nan_for_any_finite_geometry(x in -1e6f64..1e6, y in -1e6f64..1e6, bi in 0.01f64..5.0) {
        let wk = raven();
        let e = wk.effect(bi, x, y);
        prop_assert!(e.w.is_finite() && e.m.is_finite());
        prop_assert!(e.dw_dx.is_finite() && e.dw_dy.is_finite());
        prop_assert!(e.dm_dx.is_finite() && e.dm_dy.is_finite());
    }

    #[test]
    fn no_nan_on_vortex_centres_and_span_edges(k in 0usize..8, x in -5.0f64..2.0, bi in 0.1f64..2.0) {
        let wk = raven();
        let (b, r) = (wk.params.b, wk.vortex.r_star);
        // Receiver tips on source vortex centres and core edges, and receiver centre on them.
        let ys = [b - bi, b + bi, -b + bi, b + r - bi, b - r + bi, b, b + r, 0.0];
        let e = wk.effect(bi, x, ys[k]);
        prop_assert!(e.w.is_finite() && e.m.is_finite() && e.dw_dy.is_finite() && e.dm_dy.is_finite());
    }

    #[test]
    fn symmetric_in_y_for_random_geometry(x in -8.0f64..3.0, y in 0.0f64..15.0) {
        let wk = raven();
        let p = wk.effect(0.7, x, y);
        let q = wk.effect(0.7, x, -y);
        prop_assert!((p.w - q.w).abs() <= 1e-12 * (1.0 + p.w.abs()));
        prop_assert!((p.m + q.m).abs() <= 1e-12 * (1.0 + p.m.abs()));
    }
}

proptest! {
    #[test]
    fn upwash_only_path_agrees_with_the_full_effect(x in -6.0f64..3.0, y in -16.0f64..16.0, bi in 0.05f64..1.5) {
        let wk = raven();
        let full = wk.effect(bi, x, y);
        let (w, dw_dx, dw_dy) = wk.upwash_effect(bi, x, y);
        let tol = |a: f64| 1e-10 * (1.0 + a.abs());
        prop_assert!((w - full.w).abs() <= tol(full.w), "w {} vs {}", w, full.w);
        prop_assert!((dw_dx - full.dw_dx).abs() <= tol(full.dw_dx));
        prop_assert!((dw_dy - full.dw_dy).abs() <= tol(full.dw_dy), "dw_dy {} vs {}", dw_dy, full.dw_dy);
    }

    #[test]
    fn upwash_only_path_is_finite_on_vortex_centres_and_span_edges(k in 0usize..8, x in -5.0f64..2.0, bi in 0.1f64..2.0) {
        let wk = raven();
        let (b, r) = (wk.params.b, wk.vortex.r_star);
        let ys = [b - bi, b + bi, -b + bi, b + r - bi, b - r + bi, b, b + r, 0.0];
        let (w, dw_dx, dw_dy) = wk.upwash_effect(bi, x, ys[k]);
        prop_assert!(w.is_finite() && dw_dx.is_finite() && dw_dy.is_finite());
    }
}

#[test]
fn upwash_fields_are_the_w_part_of_the_full_fields() {
    let wk = raven();
    let sources: Vec<Source> = (0..12)
        .map(|j| {
            let j = j as f64;
            Source::new(
                Vector2::new(-0.4 * j, 1.1 * j - 6.0),
                0.03 * j,
                11.0 + 0.1 * j,
                wk,
            )
        })
        .collect();
    for p in [
        Vector2::new(-3.0, 0.4),
        Vector2::new(-1.0, -2.2),
        Vector2::new(-0.8, -1.4),
    ] {
        let full = fields_at(&p, 0.7, &sources);
        let w = upwash_fields_at(&p, 0.7, &sources);
        assert!(
            full.contributors > 2,
            "the test point must see several wakes"
        );
        assert!((w.w - full.w).abs() <= 1e-10 * (1.0 + full.w.abs()));
        assert!((w.grad_w - full.grad_w).norm() <= 1e-10 * (1.0 + full.grad_w.norm()));
        assert!((w.dw_dt - full.dw_dt).abs() <= 1e-10 * (1.0 + full.dw_dt.abs()));
        assert_eq!(w.strongest.map(|s| s.0), full.strongest.map(|s| s.0));
        assert_eq!((w.m, w.dm_dt), (0.0, 0.0));
    }
}
