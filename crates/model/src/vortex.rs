//! One tip vortex with a rotational core (paper eq. spanAero) and its first two
//! span integrals, which give the wake's closed forms without quadrature.
//!
//! `r` is the signed spanwise distance to the vortex centre in metres.
//! Γ is the circulation (m²/s), Ω the core's rotation rate (1/s; the paper
//! writes s⁻², but Ω·r must be a speed), r* = √(Γ / 2πΩ) the core radius (m).

use std::f64::consts::PI;

/// A validated vortex: Γ > 0, Ω > 0, so r* is finite and positive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vortex {
    /// Circulation Γ, m²/s.
    pub gamma: f64,
    /// Core rotation rate Ω, 1/s.
    pub omega_core: f64,
    /// Core radius r* = √(Γ / 2πΩ), m.
    pub r_star: f64,
    k: f64,      // Γ / 2π
    u_edge: f64, // U(r*) = Γ / 4π
    v_edge: f64, // V(r*) = Ω r*³ / 3
}

impl Vortex {
    /// Callers validate Γ > 0 and Ω > 0 (see [`crate::Wake::new`]).
    pub(crate) fn new(gamma: f64, omega_core: f64) -> Self {
        let r_star = (gamma / (2.0 * PI * omega_core)).sqrt();
        Self {
            gamma,
            omega_core,
            r_star,
            k: gamma / (2.0 * PI),
            u_edge: gamma / (4.0 * PI),
            v_edge: omega_core * r_star.powi(3) / 3.0,
        }
    }

    /// Induced vertical speed u(r), m/s: Γ/(2πr) outside the core, Ω r inside (odd, continuous).
    /// Γ / 2π, m²/s.
    #[inline]
    pub fn k(&self) -> f64 {
        self.k
    }

    #[inline]
    pub fn u(&self, r: f64) -> f64 {
        if r.abs() >= self.r_star {
            self.k / r
        } else {
            self.omega_core * r
        }
    }

    /// U(r) = ∫₀ʳ u(s) ds, m²/s (even in r).
    #[inline]
    pub fn big_u(&self, r: f64) -> f64 {
        let a = r.abs();
        if a >= self.r_star {
            self.u_edge + self.k * (a / self.r_star).ln()
        } else {
            0.5 * self.omega_core * r * r
        }
    }

    /// C in V(r) = C·sign(r) + (Γ/2π)·r, which holds outside the core: V(r*) − (Γ/2π)·r*, m³/s.
    #[inline]
    pub fn outer_v_offset(&self) -> f64 {
        self.v_edge - self.k * self.r_star
    }

    /// V(r) = ∫₀ʳ s·u(s) ds, m³/s (odd in r).
    #[inline]
    pub fn big_v(&self, r: f64) -> f64 {
        let a = r.abs();
        if a >= self.r_star {
            (self.v_edge + self.k * (a - self.r_star)).copysign(r)
        } else {
            self.omega_core * r * r * r / 3.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raven() -> Vortex {
        Vortex::new(1.24, 1.24 / (2.0 * PI * 0.054 * 0.054))
    }

    #[test]
    fn core_radius_matches_paper_raven() {
        let v = raven();
        assert!((v.r_star - 0.054).abs() < 1e-12);
    }

    #[test]
    fn u_big_u_big_v_are_continuous_at_core_edge() {
        let v = raven();
        for f in [
            |v: &Vortex, r: f64| v.u(r),
            |v: &Vortex, r: f64| v.big_u(r),
            |v: &Vortex, r: f64| v.big_v(r),
        ] {
            for s in [1.0, -1.0] {
                let r = s * v.r_star;
                let lo = f(&v, r * (1.0 - 1e-12));
                let hi = f(&v, r * (1.0 + 1e-12));
                assert!((lo - hi).abs() < 1e-9 * (1.0 + lo.abs()), "{lo} vs {hi}");
            }
        }
    }

    #[test]
    fn integrals_are_antiderivatives() {
        let v = raven();
        for &r in &[-0.5, -0.06, -0.054, -0.01, 0.0, 0.02, 0.054, 0.3, 2.0] {
            let h = 1e-6;
            let du = (v.big_u(r + h) - v.big_u(r - h)) / (2.0 * h);
            let dv = (v.big_v(r + h) - v.big_v(r - h)) / (2.0 * h);
            assert!(
                (du - v.u(r)).abs() < 1e-5 * (1.0 + v.u(r).abs()),
                "U' at {r}"
            );
            assert!(
                (dv - r * v.u(r)).abs() < 1e-5 * (1.0 + (r * v.u(r)).abs()),
                "V' at {r}"
            );
        }
    }

    #[test]
    fn vortex_centre_is_finite() {
        let v = raven();
        assert_eq!(v.u(0.0), 0.0);
        assert_eq!(v.big_u(0.0), 0.0);
        assert_eq!(v.big_v(0.0), 0.0);
    }
}
