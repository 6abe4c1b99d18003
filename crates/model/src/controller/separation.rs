//! Separation kept by the controller itself (ours; issue 23): a control-barrier condition on
//! the distance to each neighbour, a row of the step's own QP, with every neighbour advanced
//! at the velocity it was last seen flying (the paper's constant-speed assumption).
//!
//! With r = p − p_j and h = |r|² − d_min², the barrier asks ḣ ≥ −α·h: h may shrink at most
//! exponentially, so it never reaches 0 from a positive start. ṗ is linearised in (v, ω) like
//! the flock-cost row (heading after half the look-ahead τ):
//!
//! ```text
//!   −2(r·f)·v − v̄·τ·(r·n)·ω ≤ α·h − 2·r·u_j        f, n: own heading and its left normal
//! ```
//!
//! Each agent keeps the condition on its own, as if the neighbour did nothing to help, so two
//! agents closing on each other both give way.

use super::rows::Row;
use super::AgentState;
use crate::ModelError;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// A neighbour as the separation rows see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    /// World position, m.
    pub pos: Vector2<f64>,
    /// World velocity, m/s (heading × the speed assumed for it).
    pub vel: Vector2<f64>,
}

/// The barrier's settings (`controller.separation`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Separation {
    /// Smallest centre distance the controller lets two agents come to, m (> 0).
    pub min_m: f64,
    /// Barrier rate α, 1/s (> 0): h = d² − min_m² may fall at most α·h per second.
    #[serde(default = "Separation::default_rate")]
    pub rate: f64,
    /// Neighbours farther than this, m (> min_m), add no row (their barrier cannot bind
    /// within a step at the speeds a flock flies).
    #[serde(default = "Separation::default_range")]
    pub range_m: f64,
}

impl Default for Separation {
    /// 0.35 m: above the 0.3 m a Crazyflie testbed at 0.5 m spacing asks (issue 23), with
    /// the barrier's own margin.
    fn default() -> Self {
        Self {
            min_m: 0.35,
            rate: Self::default_rate(),
            range_m: Self::default_range(),
        }
    }
}

impl Separation {
    fn default_rate() -> f64 {
        1.0
    }
    fn default_range() -> f64 {
        1.5
    }

    pub fn validate(&self) -> Result<(), ModelError> {
        if !(self.min_m.is_finite() && self.min_m > 0.0) {
            return Err(ModelError::invalid(
                "separation.min_m",
                self.min_m,
                "must be finite and > 0",
            ));
        }
        if !(self.rate.is_finite() && self.rate > 0.0) {
            return Err(ModelError::invalid(
                "separation.rate",
                self.rate,
                "must be finite and > 0",
            ));
        }
        if !(self.range_m.is_finite() && self.range_m > self.min_m) {
            return Err(ModelError::invalid(
                "separation.range_m",
                self.range_m,
                "must be finite and > min_m",
            ));
        }
        Ok(())
    }

    /// The barrier rows of `own` against `neighbours` (those within `range_m`), appended to
    /// `out`: `v_bar` the current speed (m/s), `tau` the look-ahead of the turn term (s).
    pub(super) fn rows(
        &self,
        own: &AgentState,
        v_bar: f64,
        tau: f64,
        neighbours: &[Neighbour],
        out: &mut Vec<Row>,
    ) {
        let (sn, cs) = own.theta.sin_cos();
        let f = Vector2::new(cs, sn);
        let n = Vector2::new(-sn, cs);
        let range2 = self.range_m * self.range_m;
        let d2 = self.min_m * self.min_m;
        for nb in neighbours {
            let r = own.pos - nb.pos;
            let r2 = r.norm_squared();
            if r2 > range2 {
                continue;
            }
            let h = r2 - d2;
            out.push(Row {
                a_v: -2.0 * r.dot(&f),
                a_w: -v_bar * tau * r.dot(&n),
                c: self.rate * h - 2.0 * r.dot(&nb.vel),
            });
        }
    }
}
