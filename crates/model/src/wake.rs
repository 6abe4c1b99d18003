//! The wake of one agent seen by another (paper eqs. spanwise, streamwise,
//! moment, force) in closed form, with analytic gradients, and the fields
//! W, M summed over a fleet (eq. fields).
//!
//! Frames and signs: a source agent's frame has x forward along its heading
//! and y to its left (REP-103, counter-clockwise positive). The wake trails
//! *behind* the source, so the streamwise Gaussian peaks at x = −μ:
//! g(x) = 2 exp(−(x + μ)² / 2σ²). (The paper writes (x − μ) but places the
//! equilibrium at x = −μ; with x measured forward only this sign puts the
//! benefit behind the leader.)
//!
//! Units: w is a span integral of an upwash speed, m²/s; m is its first
//! moment about the receiver's centre line, m³/s, positive when the left
//! (+y) half-wing sees more upwash than the right one.

use crate::vortex::Vortex;
use crate::ModelError;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// Aerodynamic parameters of one agent, both as a wake source and as a receiver.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WakeParams {
    /// Half wing span b, m (the span is 2b).
    pub b: f64,
    /// Tip-vortex circulation Γ, m²/s.
    pub gamma: f64,
    /// Vortex-core rotation rate Ω, 1/s.
    pub omega_core: f64,
    /// Distance behind the source at which the wake is strongest, m (> 0).
    pub mu: f64,
    /// Streamwise length scale of the wake, m (> 0).
    pub sigma: f64,
    /// Range cut-off: sources farther than this many σ from the peak, streamwise, cost nothing.
    #[serde(default = "default_sigma_cutoff")]
    pub sigma_cutoff: f64,
    /// Range cut-off: sources farther than this many b sideways cost nothing.
    /// The last `taper_b` of that range fades the wake out smoothly (C¹), so E has no jump.
    #[serde(default = "default_span_cutoff_b")]
    pub span_cutoff_b: f64,
    /// Width of the smooth fade at the spanwise cut-off, in units of b.
    #[serde(default = "default_taper_b")]
    pub taper_b: f64,
}

fn default_sigma_cutoff() -> f64 {
    6.0
}
fn default_span_cutoff_b() -> f64 {
    20.0
}
fn default_taper_b() -> f64 {
    5.0
}

/// A validated wake, with derived constants precomputed for the hot path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wake {
    pub params: WakeParams,
    pub vortex: Vortex,
    inv_two_sigma2: f64,
    x_reach: f64,
    y_in: f64,
    y_out: f64,
    inv_taper: f64,
}

/// Effect of one source's wake on one receiver, in the *source's* frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PairEffect {
    /// Span-integrated upwash w, m²/s.
    pub w: f64,
    /// Rolling tendency m, m³/s.
    pub m: f64,
    /// ∂w/∂x, ∂w/∂y (x forward, y left in the source frame), m/s.
    pub dw_dx: f64,
    pub dw_dy: f64,
    /// ∂m/∂x, ∂m/∂y, m²/s.
    pub dm_dx: f64,
    pub dm_dy: f64,
}

impl PairEffect {
    /// Every term times `k` (a weighted source).
    #[inline]
    pub fn scaled(&self, k: f64) -> Self {
        Self {
            w: self.w * k,
            m: self.m * k,
            dw_dx: self.dw_dx * k,
            dw_dy: self.dw_dy * k,
            dm_dx: self.dm_dx * k,
            dm_dy: self.dm_dy * k,
        }
    }
}

impl Wake {
    pub fn new(p: WakeParams) -> Result<Self, ModelError> {
        let positive = [
            ("b", p.b),
            ("gamma", p.gamma),
            ("omega_core", p.omega_core),
            ("mu", p.mu),
            ("sigma", p.sigma),
            ("sigma_cutoff", p.sigma_cutoff),
            ("span_cutoff_b", p.span_cutoff_b),
            ("taper_b", p.taper_b),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(ModelError::invalid(name, v, "must be finite and > 0"));
            }
        }
        if p.taper_b >= p.span_cutoff_b {
            return Err(ModelError::invalid(
                "taper_b",
                p.taper_b,
                "must be smaller than span_cutoff_b",
            ));
        }
        let vortex = Vortex::new(p.gamma, p.omega_core);
        if vortex.r_star >= p.b {
            return Err(ModelError::invalid(
                "omega_core",
                p.omega_core,
                "vortex core radius sqrt(gamma / (2 pi omega_core)) must be smaller than b",
            ));
        }
        Ok(Self {
            params: p,
            vortex,
            inv_two_sigma2: 1.0 / (2.0 * p.sigma * p.sigma),
            x_reach: p.sigma_cutoff * p.sigma,
            y_in: (p.span_cutoff_b - p.taper_b) * p.b,
            y_out: p.span_cutoff_b * p.b,
            inv_taper: 1.0 / (p.taper_b * p.b),
        })
    }

    /// Streamwise decay g(x) = 2 exp(−(x + μ)² / 2σ²) (dimensionless).
    #[inline]
    pub fn g(&self, x: f64) -> f64 {
        let d = x + self.params.mu;
        2.0 * (-d * d * self.inv_two_sigma2).exp()
    }

    /// Spanwise upwash speed behind the source, f(y) = u(y − b) − u(y + b), m/s.
    #[inline]
    pub fn f(&self, y: f64) -> f64 {
        let b = self.params.b;
        self.vortex.u(y - b) - self.vortex.u(y + b)
    }

    /// The span integrals at the source's streamwise peak, without g and the cut-off:
    /// (∫f, ∫(ξ−y)f) over the receiver's wing [y − b_r, y + b_r].
    pub fn span_integrals(&self, receiver_b: f64, y: f64) -> (f64, f64) {
        let s = self.span_terms(receiver_b, y);
        (s.w0, s.m0)
    }

    /// The receiver's wing edges y ∓ b_i seen from the source's tip vortices at ±b_k, when
    /// none lies in a core (the common case, where the closed forms are logs and reciprocals).
    #[inline(always)]
    fn outer_edges(&self, bi: f64, y: f64) -> Option<Edges> {
        let bk = self.params.b;
        let (a1, a2, c1, c2) = (y - bi - bk, y + bi - bk, y - bi + bk, y + bi + bk);
        let rs = self.vortex.r_star;
        let (pa, pc) = (a1 * a2, c1 * c2);
        // 1/(pa·pc) is finite and non-zero for any geometry inside the cut-off; the general
        // path takes the rest (spans of 1e76 m and more).
        let r = 1.0 / (pa * pc);
        let outside = a1.abs() >= rs && a2.abs() >= rs && c1.abs() >= rs && c2.abs() >= rs;
        let edges = Edges {
            a1,
            a2,
            c1,
            c2,
            pa,
            pc,
            r,
        };
        (outside && r.is_finite() && r != 0.0).then_some(edges)
    }

    #[inline(always)]
    fn span_terms(&self, bi: f64, y: f64) -> SpanTerms {
        let v = &self.vortex;
        let bk = self.params.b;
        if let Some(e) = self.outer_edges(bi, y) {
            let (a1, a2, c1, c2, r) = (e.a1, e.a2, e.c1, e.c2, e.r);
            // Outside every core (the common case) everything reduces to two logarithms and one
            // division. With k = Γ/2π: U differences are logs of ratios; V(r) = C·sign(r) + k·r
            // with C = V(r*) − k·r*, so the linear parts of the V differences cancel in m; the
            // reciprocals 1/(a1·a2), 1/(c1·c2) come from one shared division.
            let k = v.k();
            let (ipa, ipc) = (e.pc * r, e.pa * r);
            let du_a = k * (a2 * a2 * ipa).abs().ln();
            let du_c = k * (c2 * c2 * ipc).abs().ln();
            let jumps = (sgn(a2) - sgn(a1)) - (sgn(c2) - sgn(c1));
            let w0 = du_a - du_c;
            let m0 = v.outer_v_offset() * jumps + (bk - y) * du_a + (bk + y) * du_c;
            // u = k/r: Σ±u over the four edges, paired over a common denominator (a2 − a1 =
            // c2 − c1 = 2·b_i, a1 + a2 = 2(y − b_k), c1 + c2 = 2(y + b_k)).
            let two_bi_k = 2.0 * bi * k;
            let dw0 = two_bi_k * (ipc - ipa);
            let dm0 = two_bi_k * ((y - bk) * ipa - (y + bk) * ipc) - w0;
            return SpanTerms { w0, m0, dw0, dm0 };
        }
        let (a1, a2, c1, c2) = (y - bi - bk, y + bi - bk, y - bi + bk, y + bi + bk);
        let du_a = v.big_u(a2) - v.big_u(a1);
        let du_c = v.big_u(c2) - v.big_u(c1);
        let (va1, va2, vc1, vc2) = (v.big_v(a1), v.big_v(a2), v.big_v(c1), v.big_v(c2));
        let (sa1, sa2, sc1, sc2) = (v.u(a1), v.u(a2), v.u(c1), v.u(c2));
        let w0 = du_a - du_c;
        let m0 = (va2 - va1) + (bk - y) * du_a - (vc2 - vc1) + (bk + y) * du_c;
        let dw0 = sa2 - sa1 - sc2 + sc1;
        let dm0 = bi * (sa1 + sa2 - sc1 - sc2) - w0;
        SpanTerms { w0, m0, dw0, dm0 }
    }

    /// The wake's effect on a receiver of half span `receiver_b` (m) at (x, y) (m)
    /// in this source's frame. Zero beyond the range cut-off.
    #[inline]
    pub fn effect(&self, receiver_b: f64, x: f64, y: f64) -> PairEffect {
        let Some((g, dg, s, ds)) = self.decay(x, y) else {
            return PairEffect::default();
        };
        let st = self.span_terms(receiver_b, y);
        PairEffect {
            w: g * s * st.w0,
            m: g * s * st.m0,
            dw_dx: dg * s * st.w0,
            dw_dy: g * (s * st.dw0 + ds * st.w0),
            dm_dx: dg * s * st.m0,
            dm_dy: g * (s * st.dm0 + ds * st.m0),
        }
    }

    /// The upwash part of [`Wake::effect`] alone, (w, ∂w/∂x, ∂w/∂y) in the source's frame:
    /// for receivers whose κ = 0, where the rolling moment does not enter the controller.
    /// Outside the vortex cores it needs one logarithm instead of two.
    #[inline]
    pub fn upwash_effect(&self, receiver_b: f64, x: f64, y: f64) -> (f64, f64, f64) {
        let Some((g, dg, s, ds)) = self.decay(x, y) else {
            return (0.0, 0.0, 0.0);
        };
        let (w0, dw0) = self.span_upwash(receiver_b, y);
        (g * s * w0, dg * s * w0, g * (s * dw0 + ds * w0))
    }

    /// [`Wake::upwash_effect`] as a [`PairEffect`] whose M terms are zero.
    #[inline(always)]
    pub fn upwash_pair(&self, receiver_b: f64, x: f64, y: f64) -> PairEffect {
        let (w, dw_dx, dw_dy) = self.upwash_effect(receiver_b, x, y);
        PairEffect {
            w,
            dw_dx,
            dw_dy,
            ..PairEffect::default()
        }
    }

    /// (∫f, ∂/∂y ∫f) over the receiver's wing: w/g and its y-derivative.
    #[inline]
    fn span_upwash(&self, bi: f64, y: f64) -> (f64, f64) {
        if let Some(Edges {
            a2, c1, pa, pc, r, ..
        }) = self.outer_edges(bi, y)
        {
            // w/g = k·ln|(a2/a1)/(c2/c1)| = k·ln|1 + z| with z = 4·b_i·b_k/(a1·c2) exactly
            // (a2·c1 − a1·c2 = 4·b_i·b_k). ln of the sum, not ln_1p: glibc's log is the faster
            // call here, and rounding 1 + z costs ~1e-14 relative where z is small (far field).
            // ∂/∂y as in span_terms.
            let k = self.vortex.k();
            let z = 4.0 * bi * self.params.b * (a2 * c1) * r;
            let l = (1.0 + z).abs().ln();
            return (k * l, 2.0 * bi * k * (pa - pc) * r);
        }
        self.span_upwash_general(bi, y)
    }

    /// Inside a core (or at absurd spans): rare, kept out of line so the hot path stays small.
    #[cold]
    #[inline(never)]
    fn span_upwash_general(&self, bi: f64, y: f64) -> (f64, f64) {
        let s = self.span_terms(bi, y);
        (s.w0, s.dw0)
    }

    /// Streamwise decay g, dg/dx and the spanwise fade s, ds/dy at (x, y) in the source's
    /// frame; None beyond the range cut-off, where the wake is exactly zero.
    #[inline(always)]
    fn decay(&self, x: f64, y: f64) -> Option<(f64, f64, f64, f64)> {
        let d = x + self.params.mu;
        if d.abs() > self.x_reach || y.abs() >= self.y_out {
            return None;
        }
        let g = 2.0 * (-d * d * self.inv_two_sigma2).exp();
        let dg = -2.0 * d * self.inv_two_sigma2 * g;
        let (s, ds) = self.taper(y);
        Some((g, dg, s, ds))
    }

    /// The C¹ fade over the last `taper_b` before the spanwise cut-off: factor and d/dy.
    #[inline(always)]
    fn taper(&self, y: f64) -> (f64, f64) {
        let ay = y.abs();
        if ay <= self.y_in {
            (1.0, 0.0)
        } else {
            let t = (ay - self.y_in) * self.inv_taper;
            let s = 1.0 - t * t * (3.0 - 2.0 * t);
            (s, -6.0 * t * (1.0 - t) * self.inv_taper * y.signum())
        }
    }

    /// Largest distance (m) from a source at which its wake can be felt; used by spatial indexes.
    pub fn reach(&self) -> f64 {
        let x = self.params.mu + self.x_reach;
        x.hypot(self.y_out + self.params.b)
    }
}

/// sign(r) for r ≠ 0 (span terms only take it outside the vortex cores, where r ≠ 0).
#[inline]
fn sgn(r: f64) -> f64 {
    1.0f64.copysign(r)
}

/// See [`Wake::outer_edges`]: a1, a2 = y ∓ b_i − b_k, c1, c2 = y ∓ b_i + b_k (m), their
/// pair products pa = a1·a2, pc = c1·c2 (m²) and r = 1/(pa·pc) (1/m⁴).
struct Edges {
    a1: f64,
    a2: f64,
    c1: f64,
    c2: f64,
    pa: f64,
    pc: f64,
    r: f64,
}

struct SpanTerms {
    w0: f64,
    m0: f64,
    dw0: f64,
    dm0: f64,
}

/// One wake source as seen at one instant: world position (m), unit heading
/// vector, forward speed (m/s) and its wake.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Source {
    pub pos: Vector2<f64>,
    /// (cos θ, sin θ) of the source's heading θ, world frame.
    pub dir: Vector2<f64>,
    /// Forward speed, m/s; the fields' time derivatives assume it stays constant.
    pub speed: f64,
    pub wake: Wake,
}

impl Source {
    pub fn new(pos: Vector2<f64>, heading: f64, speed: f64, wake: Wake) -> Self {
        let (s, c) = heading.sin_cos();
        Self {
            pos,
            dir: Vector2::new(c, s),
            speed,
            wake,
        }
    }

    /// The receiver's position in this source's frame: (x forward, y left), m.
    #[inline]
    pub fn to_local(&self, p: &Vector2<f64>) -> (f64, f64) {
        to_local(&self.pos, &self.dir, p)
    }
}

/// `p` (m, world) in the frame of a source at `pos` (m) heading along the unit vector `dir`:
/// (x forward, y left), m. [`Source::to_local`] for callers that keep sources packed.
#[inline(always)]
pub fn to_local(pos: &Vector2<f64>, dir: &Vector2<f64>, p: &Vector2<f64>) -> (f64, f64) {
    let s = p - pos;
    (s.x * dir.x + s.y * dir.y, -s.x * dir.y + s.y * dir.x)
}

/// W, M at one receiver, their world-frame gradients and partial time
/// derivatives (sources moving at constant velocity along their headings).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Fields {
    /// W = Σ w_k, m²/s.
    pub w: f64,
    /// M = Σ m_k, m³/s.
    pub m: f64,
    /// ∇W in the world frame, m/s.
    pub grad_w: Vector2<f64>,
    /// ∇M in the world frame, m²/s.
    pub grad_m: Vector2<f64>,
    /// ∂W/∂t, m²/s².
    pub dw_dt: f64,
    /// ∂M/∂t, m³/s².
    pub dm_dt: f64,
    /// Number of sources within range.
    pub contributors: u32,
    /// Index (in the iteration order) and w of the source whose upwash helps most, if any helps.
    pub strongest: Option<(usize, f64)>,
}

impl Fields {
    /// Cost to flock E = κ|M| − W (κ in 1/m, so E is in m²/s); E < 0 is a benefit.
    #[inline]
    pub fn cost(&self, kappa: f64) -> f64 {
        kappa * self.m.abs() - self.w
    }

    /// sign(M) with sign(0) = 0: the subgradient of |M| that treats M = 0 as flat.
    #[inline]
    fn sign_m(&self) -> f64 {
        if self.m > 0.0 {
            1.0
        } else if self.m < 0.0 {
            -1.0
        } else {
            0.0
        }
    }

    /// ∇E in the world frame, m/s.
    #[inline]
    pub fn grad_cost(&self, kappa: f64) -> Vector2<f64> {
        self.grad_m * (kappa * self.sign_m()) - self.grad_w
    }

    /// ∂E/∂t, m²/s².
    #[inline]
    pub fn dcost_dt(&self, kappa: f64) -> f64 {
        kappa * self.sign_m() * self.dm_dt - self.dw_dt
    }
}

/// Sums the wakes of `sources` at a receiver of half span `receiver_b` (m) at
/// world position `p` (m). The receiver must not be among the sources.
pub fn fields_at<'a>(
    p: &Vector2<f64>,
    receiver_b: f64,
    sources: impl IntoIterator<Item = &'a Source>,
) -> Fields {
    sum_fields::<true>(p, sources, |src, x, y| src.wake.effect(receiver_b, x, y))
}

/// [`fields_at`] without the rolling moment: W, ∇W, ∂W/∂t, with M, ∇M and ∂M/∂t left at
/// zero. For receivers with κ = 0, whose controller never reads M (E = −W): one logarithm
/// per source instead of two (a simulator step at N = 1000: 0.85 → 1.01 M agent-steps/s).
pub fn upwash_fields_at<'a>(
    p: &Vector2<f64>,
    receiver_b: f64,
    sources: impl IntoIterator<Item = &'a Source>,
) -> Fields {
    sum_fields::<false>(p, sources, |src, x, y| {
        src.wake.upwash_pair(receiver_b, x, y)
    })
}

/// Adds up `effect` (in each source's frame) over the sources, turned into the world frame;
/// the M terms only when `MOMENT` (compiled out otherwise).
#[inline(always)]
fn sum_fields<'a, const MOMENT: bool>(
    p: &Vector2<f64>,
    sources: impl IntoIterator<Item = &'a Source>,
    effect: impl Fn(&Source, f64, f64) -> PairEffect,
) -> Fields {
    let mut acc = FieldSum::<MOMENT>::default();
    for src in sources {
        let (x, y) = src.to_local(p);
        acc.add(&src.dir, src.speed, &effect(src, x, y));
    }
    acc.fields()
}

/// The running sum behind [`fields_at`] and [`upwash_fields_at`], for callers that iterate
/// sources their own way (the simulator's packed neighbour grid): add the sources' effects in
/// order and the result is the same, bit for bit. With `MOMENT` false the M terms stay zero.
#[derive(Debug, Clone, Copy, Default)]
pub struct FieldSum<const MOMENT: bool> {
    out: Fields,
    best: f64,
    /// Sources added so far (the index `strongest` reports).
    seen: usize,
}

impl<const MOMENT: bool> FieldSum<MOMENT> {
    /// Adds the effect `e` of a source heading along the unit vector `dir` (world) at
    /// `speed` (m/s); `e` is in the source's frame.
    #[inline(always)]
    pub fn add(&mut self, dir: &Vector2<f64>, speed: f64, e: &PairEffect) {
        let i = self.seen;
        self.seen += 1;
        if e.w == 0.0 && (!MOMENT || e.m == 0.0) && e.dw_dy == 0.0 {
            return;
        }
        let out = &mut self.out;
        out.contributors += 1;
        let n = Vector2::new(-dir.y, dir.x);
        out.w += e.w;
        out.grad_w += dir * e.dw_dx + n * e.dw_dy;
        // The source moving forward at v shifts the receiver back in its frame: ∂/∂t = −v ∂/∂x.
        out.dw_dt -= speed * e.dw_dx;
        if MOMENT {
            out.m += e.m;
            out.grad_m += dir * e.dm_dx + n * e.dm_dy;
            out.dm_dt -= speed * e.dm_dx;
        }
        if e.w > self.best {
            self.best = e.w;
            out.strongest = Some((i, e.w));
        }
    }

    /// The fields summed so far.
    #[inline]
    pub fn fields(&self) -> Fields {
        self.out
    }
}

/// The agent's leader: of the sources *ahead* of it (x < 0 in the source's frame), the one
/// whose upwash helps it most, if that upwash is not negligible (1 % of Γ/π, the scale of w).
/// Returns the index into `sources` and the upwash it gives.
pub fn leader_of(p: &Vector2<f64>, receiver_b: f64, sources: &[Source]) -> Option<(usize, f64)> {
    let mut best: Option<(usize, f64)> = None;
    for (j, src) in sources.iter().enumerate() {
        let (x, y) = src.to_local(p);
        if x >= 0.0 {
            continue;
        }
        let w = src.wake.effect(receiver_b, x, y).w;
        if w > 0.01 * src.wake.params.gamma / std::f64::consts::PI
            && best.is_none_or(|(_, bw)| w > bw)
        {
            best = Some((j, w));
        }
    }
    best
}

mod kernel;
pub use kernel::{exp_neg, ln_pos, Upwash, LANES};

#[cfg(test)]
mod tests;
