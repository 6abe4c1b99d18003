//! The model's own claims, checked numerically from `model`'s wake and drag functions: Fig. 1
//! (E behind a leader, Theorem 2's seat), Figs. 2–3 (the span profiles) and Lemmas 1–4.

use crate::report::{Claim, Section, Verdict};
use crate::runs::Runs;
use crate::{PaperError, StudyContext};
use model::{AgentModel, DragParams};
use sim::Scenario;

fn model_of(sc: &Scenario) -> Result<AgentModel, PaperError> {
    sc.file
        .params
        .to_model()
        .map_err(|source| PaperError::Model {
            what: format!("{} params", sc.file.name),
            source,
        })
}

fn verdict(ok: bool) -> Verdict {
    if ok {
        Verdict::Reproduced
    } else {
        Verdict::Differs
    }
}

/// Sign changes of `f` between consecutive grid points where both are non-zero, each refined
/// by bisection to 1e-12 of the interval: the zero crossings.
fn crossings(f: &dyn Fn(f64) -> f64, lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let h = (hi - lo) / n as f64;
    let mut out = Vec::new();
    let (mut a, mut fa) = (lo, f(lo));
    for k in 1..=n {
        let b = lo + h * k as f64;
        let fb = f(b);
        if fa != 0.0 && fb != 0.0 && (fa < 0.0) != (fb < 0.0) {
            let (mut l, mut r, mut fl) = (a, b, fa);
            for _ in 0..200 {
                let m = 0.5 * (l + r);
                let fm = f(m);
                if (fm < 0.0) == (fl < 0.0) {
                    (l, fl) = (m, fm);
                } else {
                    r = m;
                }
                if r - l <= 1e-12 * h {
                    break;
                }
            }
            out.push(0.5 * (l + r));
        }
        if fb != 0.0 {
            (a, fa) = (b, fb);
        }
    }
    out
}

/// The minimum of E = κ|m| − w behind one leader, (x, y) in m, from a grid over
/// x ∈ [−μ − 3σ, σ], y ∈ [0, 5b] refined twice around its best point.
fn seat_of(model: &AgentModel) -> (f64, f64, f64) {
    let (b, mu, sigma) = (model.b(), model.params.wake.mu, model.params.wake.sigma);
    let kappa = model.params.kappa;
    let e = |x: f64, y: f64| {
        let p = model.wake.effect(b, x, y);
        kappa * p.m.abs() - p.w
    };
    let (mut x0, mut x1, mut y0, mut y1) = (-mu - 3.0 * sigma, sigma, 0.0, 5.0 * b);
    let mut best = (0.0, 0.0, f64::INFINITY);
    for _ in 0..4 {
        let n = 200;
        for i in 0..=n {
            for j in 0..=n {
                let x = x0 + (x1 - x0) * i as f64 / n as f64;
                let y = y0 + (y1 - y0) * j as f64 / n as f64;
                let v = e(x, y);
                if v < best.2 {
                    best = (x, y, v);
                }
            }
        }
        let (hx, hy) = ((x1 - x0) / n as f64 * 2.0, (y1 - y0) / n as f64 * 2.0);
        (x0, x1, y0, y1) = (best.0 - hx, best.0 + hx, best.1 - hy, best.1 + hy);
    }
    best
}

/// Fig. 1: the wake of one leader (the pair's Raven), E over the plane behind it, and
/// Theorem 2's seat: x* = −μ, y* > √2 b.
pub(crate) fn fig1(ctx: &StudyContext, runs: &Runs) -> Result<Section, PaperError> {
    let dir = ctx.out.join("fig1");
    std::fs::create_dir_all(&dir).map_err(|source| PaperError::Io {
        path: dir.clone(),
        source,
    })?;
    let mut claims = Vec::new();
    for name in ["pair", "flock11"] {
        let sc = runs.scenario(name)?;
        let m = model_of(sc)?;
        let (x, y, e) = seat_of(&m);
        let (mu, b) = (m.params.wake.mu, m.b());
        let ok = (x / mu + 1.0).abs() < 1e-3 && y.abs() > 2f64.sqrt() * b;
        claims.push(Claim {
            id: format!("thm2.seat.{name}"),
            claim: format!(
                "Theorem 2: behind one leader E is least at x = −μ, |y| > √2 b ({name}'s parameters, κ = {})",
                m.params.kappa
            ),
            paper: "x* = −μ, y* > √2 b".into(),
            ours: format!(
                "x*/μ = {:.4}, |y*|/b = {:.3} (√2 = 1.414), E* = {e:.3} m²/s",
                x / mu,
                y.abs() / b
            ),
            command: format!("anseroids field {} --out runs/field.csv", crate::runs::file_arg(name)),
            verdict: verdict(ok),
        });
    }
    let pair = runs.scenario("pair")?;
    let csv = dir.join("field.csv");
    sim::figures::write_field(&csv, pair, 201).map_err(|e| PaperError::figure(&csv, e))?;
    Ok(Section {
        id: "fig1".into(),
        title: "Fig. 1: the wake behind a leader".into(),
        body: "E = κ|M| − W of one leader at the origin heading +x (the pair's Raven, κ = 0.25), \
               seen by an identical follower (`fig1/field.csv`, 201 × 201). The seat is found \
               by a grid over x ∈ [−μ − 3σ, σ], y ∈ [0, 5b] refined four times."
            .into(),
        claims,
        figures: vec!["fig1/field.png".into()],
    })
}

/// Figs. 2–3 (upwash f across the span, span-integrated w and m) and Lemmas 1–4.
pub(crate) fn figs2_3_and_lemmas(ctx: &StudyContext, runs: &Runs) -> Result<Section, PaperError> {
    let pair = runs.scenario("pair")?;
    let m = model_of(pair)?;
    let dir = ctx.out.join("span");
    std::fs::create_dir_all(&dir).map_err(|source| PaperError::Io {
        path: dir.clone(),
        source,
    })?;
    sim::figures::write_span_profile(&dir, &pair.file.name, &pair.file.params)
        .map_err(|e| PaperError::figure(&dir, e))?;
    let b = m.b();
    let r_star = m.wake.vortex.r_star;
    let x_peak = -m.params.wake.mu;
    let mut claims = Vec::new();

    // Fig. 2 / eq. (yiBehavior): f < 0 inside the tips, > 0 outside, zero at b.
    let f = |y: f64| m.wake.f(y);
    let zf = crossings(&f, 1e-6 * b, 6.0 * b, 6000);
    let ok = zf.len() == 1 && (zf[0] - b).abs() < r_star && f(0.5 * b) < 0.0;
    claims.push(Claim {
        id: "fig2.f_sign".into(),
        claim: "the spanwise upwash f(y) is negative inside the tips and positive outside, changing sign once (y > 0) at the tip".into(),
        paper: "f < 0 for y < b, f(b) = 0, f > 0 for y > b".into(),
        ours: format!(
            "{} sign change(s) on (0, 6b], at y = b + {:.2e} m (within the core r* = {r_star:.3} m: u(0) = 0 at the tip, so f(b) = −u(2b) < 0)",
            zf.len(),
            zf.first().map_or(f64::NAN, |z| z - b)
        ),
        command: "anseroids sim config/pair.yaml --out runs/pair (span_profile.png)".into(),
        verdict: verdict(ok),
    });

    // Lemma 3: w at the wake's peak changes sign once for y > 0, at √2 b (Theorem 2's proof).
    let w = |y: f64| m.wake.effect(b, x_peak, y).w;
    let zw = crossings(&w, 1e-6 * b, 6.0 * b, 6000);
    let ok = zw.len() == 1 && (zw[0] / b - 2f64.sqrt()).abs() < 1e-6 && w(0.5 * b) < 0.0;
    claims.push(Claim {
        id: "lemma3".into(),
        claim: "Lemma 3: a unique ŷ > 0 with w < 0 below, w = 0 at, w > 0 above it; ŷ = √2 b (Theorem 2)".into(),
        paper: "unique ŷ, = √2 b".into(),
        ours: format!(
            "{} sign change(s) on (0, 6b], ŷ/b = {:.9}, w(b/2) {} 0",
            zw.len(),
            zw.first().map_or(f64::NAN, |z| z / b),
            if w(0.5 * b) < 0.0 { "<" } else { "≥" }
        ),
        command: "cargo test -p model (wake: w = 0 at √2 b)".into(),
        verdict: verdict(ok),
    });

    // Lemma 4: m changes sign once for y > b; positive below, negative above.
    let mm = |y: f64| m.wake.effect(b, x_peak, y).m;
    let zm = crossings(&mm, b * (1.0 + 1e-6), 6.0 * b, 5000);
    let below = zm.first().map(|z| mm(0.5 * (b + z)));
    let above = zm.first().map(|z| mm(z + 0.5 * b));
    let ok = zm.len() == 1 && below.is_some_and(|v| v > 0.0) && above.is_some_and(|v| v < 0.0);
    claims.push(Claim {
        id: "lemma4".into(),
        claim: "Lemma 4: a unique ŷ > b with m > 0 below and m < 0 above it".into(),
        paper: "unique ŷ > b".into(),
        ours: format!(
            "{} sign change(s) on (b, 6b], at ŷ/b = {:.4}; m below {}, above {}",
            zm.len(),
            zm.first().map_or(f64::NAN, |z| z / b),
            below.map_or("–".into(), |v| format!("{v:+.3e}")),
            above.map_or("–".into(), |v| format!("{v:+.3e}")),
        ),
        command: "cargo test -p model (wake: one sign change of m beyond the tip)".into(),
        verdict: verdict(ok),
    });

    // Lemmas 1–2 on both parameter sets, over upwash speeds from −2 to +2 seats' worth.
    let flock = model_of(runs.scenario("flock11")?)?;
    let mut l1 = (0usize, 0usize);
    let mut l2 = (0usize, 0usize);
    for am in [&m, &flock] {
        let d = am.params.drag;
        let w_seat = d.upwash_speed(am.w_seat, am.b());
        let (a, b2) = lemma12(&d, w_seat);
        l1 = (l1.0 + a.0, l1.1 + a.1);
        l2 = (l2.0 + b2.0, l2.1 + b2.1);
    }
    claims.push(Claim {
        id: "lemma1".into(),
        claim: "Lemma 1: one positive drag-minimising speed for every upwash (the quartic's single positive root)".into(),
        paper: "unique v* > 0".into(),
        ours: format!(
            "{} of {} upwash speeds (Raven and Crazyswarm, −2…+2 × a seat's): ∂F/∂v changes sign exactly once on v ∈ [10⁻³, 10³]·v*₀, at the root `optimal_speed` returns",
            l1.0, l1.1
        ),
        command: "cargo test -p model (drag)".into(),
        verdict: verdict(l1.0 == l1.1),
    });
    claims.push(Claim {
        id: "lemma2".into(),
        claim: "Lemma 2: v* falls when an agent gains upwash and rises when it loses it".into(),
        paper: "W > 0 ⇒ v* < v*₀; W < 0 ⇒ v* > v*₀".into(),
        ours: format!(
            "{} of {} steps of the upwash grid lower v*; sign(v* − v*₀) = −sign(W) at all of them; v*₀ = {:.3} m/s (Raven), {:.4} m/s (Crazyswarm)",
            l2.0,
            l2.1,
            m.v_iso,
            flock.v_iso
        ),
        command: "cargo test -p model (drag)".into(),
        verdict: verdict(l2.0 == l2.1),
    });
    Ok(Section {
        id: "figs2_3".into(),
        title: "Figs. 2–3 and Lemmas 1–4: the wake across the span, the drag law".into(),
        body: "Checked numerically from `model`'s closed forms (the same functions the \
               controller calls): zero crossings by a grid of 6000 points on (0, 6b] refined by \
               bisection, at the wake's streamwise peak x = −μ, the pair's Raven parameters \
               (b = 0.7 m, r* = 0.054 m). The drag law is F(v) = C₁v² + C₂/v² − (L/v)·w̄ with \
               w̄ = c_w·W/2b (docs/model.md)."
            .into(),
        claims,
        figures: vec!["span/span_profile.png".into()],
    })
}

/// Lemma 1 and 2 over 401 upwash speeds in [−2, 2]·`w_seat` (m/s): ((passes, cases) of
/// Lemma 1, (passes, cases) of Lemma 2).
fn lemma12(d: &DragParams, w_seat: f64) -> ((usize, usize), (usize, usize)) {
    let v0 = d.isolated_optimal_speed();
    let n = 401;
    let ws: Vec<f64> = (0..n)
        .map(|k| w_seat * (-2.0 + 4.0 * k as f64 / (n - 1) as f64))
        .collect();
    let grid: Vec<f64> = (0..=4000)
        .map(|k| v0 * 10f64.powf(-3.0 + 6.0 * k as f64 / 4000.0))
        .collect();
    let mut l1 = (0, 0);
    let mut l2 = (0, 0);
    let mut prev: Option<(f64, f64)> = None;
    for &w in &ws {
        let dfdv = |v: f64| 2.0 * d.c1 * v - 2.0 * d.c2 / (v * v * v) + d.lift * w / (v * v);
        let mut changes = Vec::new();
        for pair in grid.windows(2) {
            if (dfdv(pair[0]) < 0.0) != (dfdv(pair[1]) < 0.0) {
                changes.push((pair[0], pair[1]));
            }
        }
        let v = d.optimal_speed(w);
        l1.1 += 1;
        if let [(lo, hi)] = changes.as_slice() {
            if (*lo..=*hi).contains(&v) {
                l1.0 += 1;
            }
        }
        if let Some((pw, pv)) = prev {
            l2.1 += 1;
            let sign_ok = (w > 0.0 && v < v0) || (w < 0.0 && v > v0) || w == 0.0;
            if w > pw && v < pv && sign_ok {
                l2.0 += 1;
            }
        }
        prev = Some((w, v));
    }
    (l1, l2)
}
