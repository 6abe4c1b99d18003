//! The upwash of one wake at many receivers in one pass: the simulator's hot loop.
//!
//! [`Wake::upwash_batch`] computes what [`Wake::upwash_effect`] computes, lane by lane, with
//! the same expressions in the same order, but without branches (the range cut-off, the taper
//! and the vortex-core test become selects), so the compiler can run two or four receivers at
//! once. The exponential and the logarithm are inlined polynomial versions ([`exp_neg`],
//! [`ln_pos`], fdlibm's reductions and coefficients, without FMA), which differ from the
//! platform's libm by at most an ulp or two instead of calling it per receiver; every other
//! operation is the scalar one, so the batch agrees with [`Wake::upwash_effect`] to a few
//! ulps of w (tested), and is itself deterministic: same inputs, same bits, on any x86-64
//! (no FMA contraction, and the AVX2 copy does the same IEEE operations as the SSE2 one).
//! Receivers inside a vortex core take the exact scalar path.

use super::Wake;

/// Lanes the caller pads batches to (and the width the AVX2 copy works in).
pub const LANES: usize = 4;

/// Outputs of [`Wake::upwash_batch`], one entry per receiver: w (m²/s), ∂w/∂x and ∂w/∂y
/// (m/s) in the source frame.
pub struct Upwash<'a> {
    pub w: &'a mut [f64],
    pub dw_dx: &'a mut [f64],
    pub dw_dy: &'a mut [f64],
}

impl Wake {
    /// [`Wake::upwash_effect`] for a receiver of half span `receiver_b` (m) at each
    /// (`x[i]`, `y[i]`) (m, this source's frame), into entry i of `out`. Receivers beyond the
    /// shortest of the five slices are ignored.
    pub fn upwash_batch(&self, receiver_b: f64, x: &[f64], y: &[f64], out: Upwash<'_>) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: AVX2 is present (checked just above).
                unsafe { self.batch_avx2(receiver_b, x, y, out) };
                return;
            }
        }
        self.batch_lanes(receiver_b, x, y, out);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn batch_avx2(&self, bi: f64, x: &[f64], y: &[f64], out: Upwash<'_>) {
        self.batch_lanes(bi, x, y, out);
    }

    /// A plain loop the compiler vectorises ([`LANES`] receivers at a time with AVX2; callers
    /// pad batches to a multiple of it so the scalar remainder loop rarely runs).
    #[inline(always)]
    fn batch_lanes(&self, bi: f64, x: &[f64], y: &[f64], out: Upwash<'_>) {
        let n = x
            .len()
            .min(y.len())
            .min(out.w.len())
            .min(out.dw_dx.len())
            .min(out.dw_dy.len());
        let (x, y) = (&x[..n], &y[..n]);
        let (w, dw_dx, dw_dy) = (&mut out.w[..n], &mut out.dw_dx[..n], &mut out.dw_dy[..n]);
        let mut general = false;
        for i in 0..n {
            let ((a, b, c), ok) = self.upwash_lane(bi, x[i], y[i]);
            w[i] = a;
            dw_dx[i] = b;
            dw_dy[i] = c;
            general |= !ok;
        }
        if general {
            // Rare (a receiver inside a vortex core): redo those lanes the exact scalar way.
            for i in 0..n {
                if !self.upwash_lane(bi, x[i], y[i]).1 {
                    (w[i], dw_dx[i], dw_dy[i]) = self.upwash_effect(bi, x[i], y[i]);
                }
            }
        }
    }

    /// One receiver, branch-free: the result and whether it is valid (false: inside a core or
    /// at absurd spans, where the caller must take the general path).
    #[inline(always)]
    fn upwash_lane(&self, bi: f64, x: f64, y: f64) -> ((f64, f64, f64), bool) {
        // decay(): the same expressions, the cut-off as a select.
        let d = x + self.params.mu;
        let in_range = !(d.abs() > self.x_reach || y.abs() >= self.y_out);
        let g = 2.0 * exp_neg(-d * d * self.inv_two_sigma2);
        let dg = -2.0 * d * self.inv_two_sigma2 * g;
        // taper()
        let ay = y.abs();
        let inner = ay <= self.y_in;
        let t = (ay - self.y_in) * self.inv_taper;
        let s = select(inner, 1.0, 1.0 - t * t * (3.0 - 2.0 * t));
        let sign = select(y < 0.0, -1.0, 1.0);
        let ds = select(inner, 0.0, -6.0 * t * (1.0 - t) * self.inv_taper * sign);
        // outer_edges() and span_upwash()
        let bk = self.params.b;
        let (a1, a2, c1, c2) = (y - bi - bk, y + bi - bk, y - bi + bk, y + bi + bk);
        let rs = self.vortex.r_star;
        let (pa, pc) = (a1 * a2, c1 * c2);
        let r = 1.0 / (pa * pc);
        let outside = (a1.abs() >= rs) & (a2.abs() >= rs) & (c1.abs() >= rs) & (c2.abs() >= rs);
        let ok = outside & r.is_finite() & (r != 0.0);
        let k = self.vortex.k();
        let z = 4.0 * bi * bk * (a2 * c1) * r;
        let w0 = k * ln_pos((1.0 + z).abs());
        let dw0 = 2.0 * bi * k * (pa - pc) * r;
        let res = (
            select(in_range, g * s * w0, 0.0),
            select(in_range, dg * s * w0, 0.0),
            select(in_range, g * (s * dw0 + ds * w0), 0.0),
        );
        (res, ok | !in_range)
    }
}

#[inline(always)]
fn select(c: bool, a: f64, b: f64) -> f64 {
    if c {
        a
    } else {
        b
    }
}

/// e^q for q ≤ 0 (fdlibm's `__ieee754_exp` reduction and rational form, ≤ 1 ulp); 0 below
/// −708 (where e^q is subnormal or zero: the wake is 0 there to well below any tolerance).
/// Branch-free, so it vectorises.
#[inline(always)]
#[allow(clippy::excessive_precision)] // fdlibm's digits as published (the same doubles)
pub fn exp_neg(q: f64) -> f64 {
    const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
    const INV_LN2: f64 = std::f64::consts::LOG2_E;
    const P1: f64 = 1.666_666_666_666_660_190_37e-1;
    const P2: f64 = -2.777_777_777_701_559_338_42e-3;
    const P3: f64 = 6.613_756_321_437_934_361_17e-5;
    const P4: f64 = -1.653_390_220_546_525_153_90e-6;
    const P5: f64 = 4.138_136_797_057_238_460_39e-8;
    // Round to the nearest integer with the 1.5·2^52 shift (exact for |q·log2 e| < 2^51).
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    let qc = select(q < -708.0, -708.0, q);
    let shifted = qc * INV_LN2 + SHIFT;
    let kd = shifted - SHIFT;
    let hi = qc - kd * LN2_HI;
    let lo = kd * LN2_LO;
    let r = hi - lo;
    let rr = r * r;
    let c = r - rr * (P1 + rr * (P2 + rr * (P3 + rr * (P4 + rr * P5))));
    let y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi);
    // 2^k from its bits: k ∈ [−1022, 0] here, so the exponent field stays normal; k is read
    // off the shifted sum's low bits (no packed f64 → i64 conversion before AVX-512).
    let kb = shifted.to_bits().wrapping_sub(SHIFT.to_bits());
    let scale = f64::from_bits(kb.wrapping_add(1023) << 52);
    select(q < -708.0, 0.0, y * scale)
}

/// ln x for positive normal x (fdlibm's `__ieee754_log` reduction and polynomial, ≤ 1 ulp).
/// Branch-free, so it vectorises; meaningless (but harmless) for x ≤ 0, subnormals, ∞, NaN.
#[inline(always)]
#[allow(clippy::excessive_precision)] // fdlibm's digits as published (the same doubles)
pub fn ln_pos(x: f64) -> f64 {
    const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
    const LG1: f64 = 6.666_666_666_666_735_130e-1;
    const LG2: f64 = 3.999_999_999_940_941_908e-1;
    const LG3: f64 = 2.857_142_874_366_239_149e-1;
    const LG4: f64 = 2.222_219_843_214_978_396e-1;
    const LG5: f64 = 1.818_357_216_161_805_012e-1;
    const LG6: f64 = 1.531_383_769_920_937_332e-1;
    const LG7: f64 = 1.479_819_860_511_658_591e-1;
    let bits = x.to_bits();
    let hx = (bits >> 32) as i64;
    // fdlibm: normalise the mantissa into [√2/2, √2), moving the excess into k.
    let m = hx & 0x000f_ffff;
    let i = (m + 0x9_5f64) & 0x10_0000;
    let k = (hx >> 20) - 1023 + (i >> 20);
    let top = (m | (i ^ 0x3ff0_0000)) as u64;
    let xr = f64::from_bits((top << 32) | (bits & 0xffff_ffff));
    let f = xr - 1.0;
    // k as f64 through the 2^52 magic (no packed i64 → f64 conversion before AVX-512).
    const MAGIC: f64 = 4_503_599_627_370_496.0;
    let dk = f64::from_bits(MAGIC.to_bits() | ((k + 1024) as u64)) - MAGIC - 1024.0;
    let hfsq = 0.5 * f * f;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG2 + w * (LG4 + w * LG6));
    let t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)));
    let rr = t2 + t1;
    dk * LN2_HI - ((hfsq - (s * (hfsq + rr) + dk * LN2_LO)) - f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wake::WakeParams;

    /// SplitMix64: reproducible inputs without a dependency.
    struct Rng(u64);
    impl Rng {
        fn unit(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn gen_range(&mut self, r: std::ops::Range<f64>) -> f64 {
            r.start + (r.end - r.start) * self.unit()
        }
    }

    /// Distance in ulps between two finite doubles of the same sign.
    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn inlined_exp_is_within_an_ulp_of_libm() {
        let mut rng = Rng(1);
        let mut worst = 0;
        for i in 0..400_000 {
            // Uniform over the wake's range (q ≥ −18 inside 6σ) and over all of [−708, 0].
            let q = if i % 2 == 0 {
                -rng.gen_range(0.0..18.0)
            } else {
                -rng.gen_range(0.0..708.0)
            };
            worst = worst.max(ulps(exp_neg(q), q.exp()));
        }
        for q in [0.0, -0.0, -1e-300, -0.5, -708.0] {
            worst = worst.max(ulps(exp_neg(q), q.exp()));
        }
        assert!(worst <= 1, "exp_neg is {worst} ulps off libm");
        assert_eq!(exp_neg(-709.0), 0.0);
        assert_eq!(exp_neg(f64::NEG_INFINITY), 0.0);
    }

    #[test]
    fn inlined_log_is_within_an_ulp_of_libm() {
        let mut rng = Rng(2);
        let mut worst = 0;
        for i in 0..400_000 {
            // Near 1 (the far field: z small), and log-uniform over the normal range.
            let x = if i % 2 == 0 {
                1.0 + rng.gen_range(-0.5..1.0) * 10f64.powi(-(rng.gen_range(0.0..16.0) as i32))
            } else {
                2f64.powf(rng.gen_range(-1020.0..1020.0))
            };
            worst = worst.max(ulps(ln_pos(x), x.ln()));
        }
        for x in [
            1.0,
            f64::MIN_POSITIVE,
            f64::MAX,
            0.5,
            2.0,
            std::f64::consts::E,
        ] {
            worst = worst.max(ulps(ln_pos(x), x.ln()));
        }
        assert!(worst <= 1, "ln_pos is {worst} ulps off libm");
    }

    fn wake() -> Wake {
        Wake::new(WakeParams {
            b: 0.2,
            gamma: 124.0,
            omega_core: 6768.0,
            mu: 0.4,
            sigma: 0.26,
            sigma_cutoff: 6.0,
            span_cutoff_b: 20.0,
            taper_b: 5.0,
        })
        .expect("valid wake")
    }

    #[test]
    fn batch_agrees_with_the_scalar_upwash_to_a_few_ulps() {
        let wk = wake();
        let mut rng = Rng(3);
        let n = 20_003;
        let (x, y): (Vec<f64>, Vec<f64>) = (0..n)
            .map(|i| {
                if i % 7 == 0 {
                    // Close to the tip vortices (cores and their edges).
                    let e = [-0.4, 0.0, 0.4][i % 3];
                    (rng.gen_range(-2.0..1.0), e + rng.gen_range(-0.01..0.01))
                } else {
                    (rng.gen_range(-2.5..1.0), rng.gen_range(-4.5..4.5))
                }
            })
            .unzip();
        let run = |f: &dyn Fn(Upwash<'_>)| {
            let (mut w, mut dx, mut dy) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            f(Upwash {
                w: &mut w,
                dw_dx: &mut dx,
                dw_dy: &mut dy,
            });
            (0..n).map(|i| (w[i], dx[i], dy[i])).collect::<Vec<_>>()
        };
        let out = run(&|o| wk.upwash_batch(0.2, &x, &y, o));
        let lanes = run(&|o| wk.batch_lanes(0.2, &x, &y, o));
        let (mut nonzero, mut worst) = (0, 0.0f64);
        for i in 0..n {
            // The dispatched (AVX2) copy and the portable one: the same bits.
            assert_eq!(
                [out[i].0.to_bits(), out[i].1.to_bits(), out[i].2.to_bits()],
                [
                    lanes[i].0.to_bits(),
                    lanes[i].1.to_bits(),
                    lanes[i].2.to_bits()
                ]
            );
            let s = wk.upwash_effect(0.2, x[i], y[i]);
            for (a, b) in [(out[i].0, s.0), (out[i].1, s.1), (out[i].2, s.2)] {
                assert_eq!(a == 0.0, b == 0.0, "cut-off at ({}, {})", x[i], y[i]);
                if b != 0.0 {
                    nonzero += 1;
                    worst = worst.max((a - b).abs() / b.abs());
                }
            }
        }
        assert!(nonzero > n, "most receivers must feel the wake ({nonzero})");
        assert!(worst < 1e-13, "batch vs scalar: relative {worst:e}");
    }
}
