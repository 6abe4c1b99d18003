//! Drag law and drag-minimising speed (paper eq. drag, Lemmas 1–2).
//!
//! F(v) = C₁v² + C₂/v² − (L/v)·w̄, where w̄ is the upwash *speed* (m/s) the
//! wing sees. The model's W is a span integral (m²/s), so the drag law uses
//! its span average times a calibration factor: w̄ = c_w · W / 2b. With
//! w̄ in m/s, (L/v)·w̄ is the forward tilt of the lift vector by the upwash
//! angle w̄/v — the textbook induced-drag saving. The idealised line-vortex
//! wake with g's peak of 2 overstates real wakes (vortex decay and meander,
//! imperfect station keeping), so `upwash_gain` c_w < 1 calibrates the
//! savings to published values (5–15 % of total power for followers).

use crate::ModelError;
use serde::{Deserialize, Serialize};

/// Drag and lift of one agent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DragParams {
    /// Profile-drag constant C₁, N·s²/m².
    pub c1: f64,
    /// Induced-drag constant C₂, N·m²/s².
    pub c2: f64,
    /// Lift L (= weight in level flight), N.
    pub lift: f64,
    /// Calibration c_w between the model's span-averaged upwash and the upwash speed in the
    /// drag law (dimensionless, > 0).
    #[serde(default = "default_gain")]
    pub upwash_gain: f64,
}

fn default_gain() -> f64 {
    1.0
}

impl DragParams {
    pub fn validate(&self) -> Result<(), ModelError> {
        for (name, v) in [
            ("c1", self.c1),
            ("c2", self.c2),
            ("lift", self.lift),
            ("upwash_gain", self.upwash_gain),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ModelError::invalid(name, v, "must be finite and > 0"));
            }
        }
        Ok(())
    }

    /// Upwash speed w̄ = c_w·W/2b (m/s) for a fleet upwash W (m²/s) on a wing of half span b (m).
    #[inline]
    pub fn upwash_speed(&self, w: f64, b: f64) -> f64 {
        self.upwash_gain * w / (2.0 * b)
    }

    /// Drag force F(v, w̄), N, at airspeed v > 0 (m/s) and upwash speed w̄ (m/s).
    #[inline]
    pub fn drag(&self, v: f64, upwash_speed: f64) -> f64 {
        self.c1 * v * v + self.c2 / (v * v) - self.lift / v * upwash_speed
    }

    /// Isolated drag-minimising speed v* = (C₂/C₁)^¼, m/s.
    pub fn isolated_optimal_speed(&self) -> f64 {
        (self.c2 / self.c1).powf(0.25)
    }

    /// Drag-minimising speed with upwash speed w̄ (m/s): the unique positive root of
    /// v⁴ + (L/2C₁)·w̄·v − C₂/C₁ = 0 (Lemma 1). Falls as w̄ rises (Lemma 2).
    pub fn optimal_speed(&self, upwash_speed: f64) -> f64 {
        positive_quartic_root(
            self.lift / (2.0 * self.c1) * upwash_speed,
            self.c2 / self.c1,
        )
    }

    /// Fraction of drag (energy per distance) saved against isolated flight at its own v*:
    /// 1 − F(v, w̄)/F(v*₀, 0). Positive is a saving.
    pub fn saving_fraction(&self, v: f64, upwash_speed: f64) -> f64 {
        self.saving_of_drag(self.drag(v, upwash_speed))
    }

    /// 1 − F/F(v*₀, 0) for a drag F (N), e.g. the mean over an interval.
    pub fn saving_of_drag(&self, drag: f64) -> f64 {
        1.0 - drag / self.drag(self.isolated_optimal_speed(), 0.0)
    }
}

/// The unique positive root of t⁴ + a·t − c = 0 for finite a and c > 0.
///
/// The equation is rescaled by s = max(c^¼, |a|^⅓) so that neither t⁴ nor a·t
/// can overflow; on the scaled equation h(t) is convex for t > 0 and Newton's
/// method started to the right of the root decreases monotonically onto it.
pub fn positive_quartic_root(a: f64, c: f64) -> f64 {
    let c4 = c.sqrt().sqrt();
    let c43 = c4 * c4 * c4;
    if a.abs() <= c43 {
        // The common case, |a|^⅓ ≤ c^¼ (upwash small against the drag constants): s = c^¼
        // needs no cube root and |aa| ≤ 1, so h' = 4t³ + aa > 0.3 near the root. Newton starts
        // from the second-order root 1 − aa/4 − aa²/32 and stops once a correction falls
        // below 1e-9 of t: convergence is quadratic (h''/2h' < 2 here), so what remains is
        // below 1e-17 relative, under an ulp: one step for |aa| ≤ 0.01, four at |aa| = 1.
        let aa = a / c43;
        let cc = c / (c43 * c4);
        let mut t = 1.0 - 0.25 * aa - aa * aa / 32.0;
        for _ in 0..16 {
            let step = (t * t * t * t + aa * t - cc) / (4.0 * t * t * t + aa);
            t -= step;
            if step.abs() <= 1e-9 * t {
                break;
            }
        }
        return t * c4;
    }
    // The roots below are computed once: cbrt and the fourth root cost more than the Newton steps.
    let a3 = a.abs().cbrt();
    if a > 0.0 && a * a3 >= c {
        // Benefit-dominated (a^{4/3} ≥ c): v = u·c/a with k·u⁴ + u − 1 = 0, k = c³/a⁴ ≤ 1.
        let r = c / a;
        let k = r * r * r / a;
        let u = newton_from_right(
            |u| (k * u * u * u * u + u - 1.0, 4.0 * k * u * u * u + 1.0),
            1.0,
        );
        return u * r;
    }
    // Otherwise scale by s = max(c^¼, |a|^⅓): t⁴ + (a/s³)t − c/s⁴ = 0 with coefficients ≤ 1.
    let s = c4.max(a3);
    let aa = a / s / s / s;
    let cc = c / s / s / s / s;
    let cc4 = c4 / s;
    let start = if aa > 0.0 {
        cc4.min(cc / aa)
    } else {
        cc4 + (-aa).cbrt()
    };
    newton_from_right(
        |t| (t * t * t * t + aa * t - cc, 4.0 * t * t * t + aa),
        start,
    ) * s
}

/// Newton's method on a function convex to the right of its root, started at or right of it:
/// the iterates decrease monotonically, so stopping when they stop decreasing is exact.
fn newton_from_right(h: impl Fn(f64) -> (f64, f64), mut t: f64) -> f64 {
    for _ in 0..200 {
        let (v, d) = h(t);
        if v <= 0.0 || d <= 0.0 {
            break;
        }
        let next = t - v / d;
        // Stop when the iterates stop decreasing (or turn NaN): the root is reached.
        if next.partial_cmp(&t) != Some(std::cmp::Ordering::Less) || next <= 0.0 {
            break;
        }
        t = next;
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn residual(a: f64, c: f64, v: f64) -> f64 {
        let scale = (v.powi(4)).max((a * v).abs()).max(c);
        (v.powi(4) + a * v - c).abs() / scale
    }

    fn raven() -> DragParams {
        DragParams {
            c1: 5e-3,
            c2: 95.0,
            lift: 18.7,
            upwash_gain: 1.0,
        }
    }

    #[test]
    fn isolated_optimum_matches_paper_raven_cruise() {
        let v = raven().isolated_optimal_speed();
        assert!((v - 11.74).abs() < 0.01, "{v}");
        assert!((raven().optimal_speed(0.0) - v).abs() < 1e-12 * v);
    }

    #[test]
    fn root_has_tiny_residual_for_large_benefit_cost_and_zero() {
        for &a in &[
            0.0, 1e-9, 1.0, -1.0, 1e6, -1e6, 1e150, -1e150, 1e200, -1e200,
        ] {
            for &c in &[1e-8, 0.03125, 1.0, 19000.0, 1e12] {
                let v = positive_quartic_root(a, c);
                assert!(v > 0.0 && v.is_finite(), "a={a} c={c} v={v}");
                assert!(
                    residual(a, c, v) < 1e-12,
                    "a={a} c={c} v={v} r={}",
                    residual(a, c, v)
                );
            }
        }
    }

    #[test]
    fn root_is_positive_and_finite_at_the_extremes_of_f64() {
        for &a in &[1e300, -1e300, f64::MAX, -f64::MAX] {
            let v = positive_quartic_root(a, 0.03125);
            assert!(v > 0.0 && v.is_finite(), "a={a} v={v}");
        }
    }

    #[test]
    fn upwash_benefit_lowers_the_optimal_speed_and_cost_raises_it() {
        let d = raven();
        let v0 = d.optimal_speed(0.0);
        assert!(d.optimal_speed(0.3) < v0);
        assert!(d.optimal_speed(-0.3) > v0);
    }

    #[test]
    fn optimal_speed_minimises_drag() {
        let d = raven();
        for &w in &[-0.5, 0.0, 0.4] {
            let v = d.optimal_speed(w);
            let f = d.drag(v, w);
            assert!(d.drag(v * 1.001, w) > f && d.drag(v * 0.999, w) > f);
        }
    }

    #[test]
    fn rejects_nonpositive_constants() {
        let mut d = raven();
        d.c1 = 0.0;
        assert!(d.validate().unwrap_err().to_string().contains("c1"));
    }

    proptest! {
        #[test]
        fn root_is_monotone_decreasing_in_upwash(a in -1e8f64..1e8, da in 1e-6f64..1e3, c in 1e-6f64..1e6) {
            let v1 = positive_quartic_root(a, c);
            let v2 = positive_quartic_root(a + da, c);
            prop_assert!(v2 <= v1, "a={} v1={} v2={}", a, v1, v2);
            prop_assert!(residual(a, c, v1) < 1e-12);
        }
    }
}
