//! The batched upwash kernel for a fleet that shares one wake.

use super::plan::Candidates;
use model::{FieldSum, Fields, Neighbour, PairEffect, Upwash, Vector2, Wake, LANES};

/// The candidates of one receiver within reach, in visiting order, for
/// [`Wake::upwash_batch`]: one fleet-wide wake, so all of them go through one batched call
/// (inlined exp and log, several receivers per instruction) and are then summed in the same
/// order as [`Candidates::fields`] sums them.
#[derive(Default)]
pub(super) struct Batch {
    /// The receiver in each candidate's frame, m.
    pub(super) x: Vec<f64>,
    pub(super) y: Vec<f64>,
    pub(super) dir: Vec<Vector2<f64>>,
    pub(super) speed: Vec<f64>,
    pub(super) w: Vec<f64>,
    pub(super) dw_dx: Vec<f64>,
    pub(super) dw_dy: Vec<f64>,
    /// The receiver's neighbours for its separation rows.
    pub(super) neighbours: Vec<Neighbour>,
}

impl Batch {
    /// [`Candidates::fields`] without the moment, for a fleet whose agents share `wake`.
    pub(super) fn upwash_fields(
        &mut self,
        cands: &Candidates,
        wake: &Wake,
        b: f64,
    ) -> (Fields, f64) {
        // Sized once to the candidate count and written by index: four pushes per candidate
        // (capacity checks and length updates) cost as much as the wake.
        // Room for the padding to whole vectors, too.
        let cap = cands.len() + LANES;
        if self.x.len() < cap {
            self.x.resize(cap, 0.0);
            self.y.resize(cap, 0.0);
            self.dir.resize(cap, Vector2::zeros());
            self.speed.resize(cap, 0.0);
            self.w.resize(cap, 0.0);
            self.dw_dx.resize(cap, 0.0);
            self.dw_dy.resize(cap, 0.0);
        }
        let mut n = 0;
        let (xs, ys, dirs, speeds) = (&mut self.x, &mut self.y, &mut self.dir, &mut self.speed);
        let min_sep2 = cands.visit(|c, x, y| {
            xs[n] = x;
            ys[n] = y;
            dirs[n] = c.dir;
            speeds[n] = c.speed;
            n += 1;
        });
        // Pad to whole vectors with receivers out of range (their w is 0 and not summed): the
        // vectorised loop then has no scalar remainder, which cost as much as the vectors.
        let padded = n.div_ceil(LANES) * LANES;
        self.x[n..padded].fill(f64::MAX);
        self.y[n..padded].fill(0.0);
        let out = Upwash {
            w: &mut self.w[..padded],
            dw_dx: &mut self.dw_dx[..padded],
            dw_dy: &mut self.dw_dy[..padded],
        };
        wake.upwash_batch(b, &self.x[..padded], &self.y[..padded], out);
        let mut sum = FieldSum::<false>::default();
        let effects = self.w.iter().zip(&self.dw_dx).zip(&self.dw_dy);
        for ((dir, &speed), ((&w, &dw_dx), &dw_dy)) in
            self.dir[..n].iter().zip(&self.speed).zip(effects)
        {
            let e = PairEffect {
                w,
                dw_dx,
                dw_dy,
                ..PairEffect::default()
            };
            sum.add(dir, speed, &e);
        }
        (sum.fields(), min_sep2)
    }
}
