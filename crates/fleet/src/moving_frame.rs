//! The moving model frame (`lab.frame: moving`, the treadmill): the model plane slides through
//! the lab along the flight direction θ_g at a reference speed v_ref, so a flock that flies
//! forward in the model stays inside a lab's net.
//!
//! A drone's model position is its (static-transform) lab position plus the distance the frame
//! has travelled along θ_g; its lab velocity is its model velocity minus v_ref along θ_g (see
//! [`crate::LabFrame::lab_pose_to_model_at`] and [`crate::LabFrame::model_to_lab_velocity`]).
//! The wake is synthetic, so only the drones' *relative* motion has to be real: the
//! controllers, the wake node and the summaries see model poses only, as in a fixed frame.
//!
//! One process owns the frame's state: the bridge runs a [`Treadmill`] over the commands it
//! streams and publishes [`FrameMotion`] on [`MODEL_FRAME_TOPIC`]; every other node (and the
//! bag replay) turns lab poses into model poses with the latest [`FrameMotion`].

use serde::{Deserialize, Serialize};

use model::Vector2;
use timebase::{Stamp, WallTime};

/// The topic the frame's state travels on (anseroids_msgs/ModelFrame, reliable, latched).
pub const MODEL_FRAME_TOPIC: &str = "/anseroids/model_frame";

/// How the model plane sits in the lab over time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameMode {
    /// The model plane is fixed in the lab (`lab.origin`, `heading_rad`, `scale` only).
    #[default]
    Fixed,
    /// The model plane slides along θ_g at v_ref (this module).
    Moving,
}

impl FrameMode {
    /// The fleet file's spelling: `fixed` or `moving`.
    pub fn as_str(self) -> &'static str {
        match self {
            FrameMode::Fixed => "fixed",
            FrameMode::Moving => "moving",
        }
    }
}

/// Tuning of the moving frame's reference speed v_ref (`lab.moving_frame`).
///
/// v_ref = v̄_f + c / `centre_tau_s`, with v̄_f the flock's mean model speed along θ_g through
/// a first-order filter of time constant `speed_tau_s`, and c the distance (model m) the
/// flock's lab centroid stands ahead of the arena centre along θ_g. The first term makes the
/// frame move at the flock's own speed, whatever the controllers settle at; the second
/// brings the centroid back to the centre (with both, c decays without overshoot).
///
/// v̄_f starts at the speed the flock is known to cruise at, the isolated optimum v*₀ (Lemma 2:
/// the leader flies it, the followers keep its pace), and follows slowly. Why slowly: a drone
/// tracks a velocity setpoint with a lag (≈ 0.2 s for a Crazyflie), so a change of v_ref at
/// rate a moves every drone's model velocity off its command by ≈ lag·a at once; the
/// controllers see it, change their speeds together, and a fast v_ref would follow them into
/// an oscillation. Measured in-process (`tests/inproc_frame.rs`): from rest with a 1 s time
/// constant the 5-drone V never formed; from v*₀ with 5 s it did, the 11-drone one only with
/// 10 s (and the centring at 15 s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MovingFrameConfig {
    /// Time constant of v_ref following the flock's mean speed, s. Longer smooths out one
    /// follower's speed swings (every drone's lab velocity shares v_ref) and keeps the
    /// drones' velocity lag out of the loop; shorter follows a flock that settles away from
    /// v*₀ sooner.
    #[serde(default = "default_speed_tau")]
    pub speed_tau_s: f64,
    /// Time constant of the centring pull, s.
    #[serde(default = "default_centre_tau")]
    pub centre_tau_s: f64,
}

fn default_speed_tau() -> f64 {
    10.0
}
fn default_centre_tau() -> f64 {
    15.0
}

impl Default for MovingFrameConfig {
    fn default() -> Self {
        Self {
            speed_tau_s: default_speed_tau(),
            centre_tau_s: default_centre_tau(),
        }
    }
}

impl MovingFrameConfig {
    /// `Err((field, reason))` for a time constant that is not finite and > 0.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        for (field, v) in [
            ("lab.moving_frame.speed_tau_s", self.speed_tau_s),
            ("lab.moving_frame.centre_tau_s", self.centre_tau_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err((field, format!("must be finite and > 0 s (got {v})")));
            }
        }
        Ok(())
    }
}

/// The frame's state at one instant: what [`MODEL_FRAME_TOPIC`] carries (stamped on the
/// publisher's wall clock, as pose stamps). Its owner steps it on its own clock
/// (`FrameMotion<MonoTime>` in the bridge) and restamps it when it publishes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrameMotion<T = WallTime> {
    /// When `travelled_m` held.
    pub stamp: T,
    /// Direction the frame travels, rad in the model plane (the fleet's `controller.theta_g`).
    pub theta_g_rad: f64,
    /// Model m the frame has travelled along θ_g since the start, at `stamp`.
    pub travelled_m: f64,
    /// The frame's speed along θ_g, model m/s (0 in a fixed frame and outside formation).
    pub v_ref_mps: f64,
}

impl<T: Stamp> FrameMotion<T> {
    /// A frame that has not moved: every model pose is the static transform's.
    pub fn still() -> Self {
        Self {
            stamp: T::default(),
            theta_g_rad: 0.0,
            travelled_m: 0.0,
            v_ref_mps: 0.0,
        }
    }

    /// The same state, said to hold at `stamp` of another clock (the instant it is published).
    pub fn restamp<U: Stamp>(&self, stamp: U) -> FrameMotion<U> {
        FrameMotion {
            stamp,
            theta_g_rad: self.theta_g_rad,
            travelled_m: self.travelled_m,
            v_ref_mps: self.v_ref_mps,
        }
    }

    /// Every field finite.
    pub fn is_finite(&self) -> bool {
        self.stamp.is_finite()
            && self.theta_g_rad.is_finite()
            && self.travelled_m.is_finite()
            && self.v_ref_mps.is_finite()
    }

    /// Model m travelled at `t` (linear from the stamp at v_ref: v_ref changes slowly, so a
    /// pose stamped between two frame messages still converts to within mm).
    pub fn travelled_at(&self, t: T) -> f64 {
        self.travelled_m + self.v_ref_mps * (t - self.stamp)
    }

    /// Unit vector of θ_g in the model plane.
    pub fn direction(&self) -> Vector2<f64> {
        let (s, c) = self.theta_g_rad.sin_cos();
        Vector2::new(c, s)
    }

    /// What to add to a static-transform model position observed at `t`, model m.
    pub fn offset_at(&self, t: T) -> Vector2<f64> {
        self.direction() * self.travelled_at(t)
    }
}

/// The owner of the frame's state: v_ref from the flock's speed and place (see
/// [`MovingFrameConfig`]), integrated into the distance travelled. Time comes in as arguments,
/// on the owner's clock `T`.
#[derive(Debug, Clone)]
pub struct Treadmill<T: Stamp> {
    cfg: MovingFrameConfig,
    /// Upper bound on v_ref, model m/s (the model's v_max: no drone flies faster).
    v_ref_max: f64,
    state: FrameMotion<T>,
    /// Where the speed filter starts when the flock starts to fly, model m/s.
    cruise: f64,
    /// `None` while the flock is not flying.
    v_filtered: Option<f64>,
    last: Option<T>,
}

impl<T: Stamp> Treadmill<T> {
    /// A still frame travelling along `theta_g_rad` once the flock flies, from
    /// `cruise_mps` (model m/s, the flock's expected speed: v*₀).
    pub fn new(
        cfg: MovingFrameConfig,
        theta_g_rad: f64,
        v_ref_max_mps: f64,
        cruise_mps: f64,
    ) -> Self {
        let v_ref_max = v_ref_max_mps.max(0.0);
        Self {
            cfg,
            v_ref_max,
            state: FrameMotion {
                theta_g_rad,
                ..FrameMotion::still()
            },
            cruise: if cruise_mps.is_finite() {
                cruise_mps.clamp(0.0, v_ref_max)
            } else {
                0.0
            },
            v_filtered: None,
            last: None,
        }
    }

    /// The state as of the last step.
    pub fn motion(&self) -> FrameMotion<T> {
        self.state
    }

    /// Advances to `now`. `flock` is `(mean speed, centroid ahead)` of the drones flying
    /// formation: their mean model velocity along θ_g (model m/s) and how far their lab
    /// centroid stands ahead of the arena centre along θ_g (model m); `None` when none flies
    /// formation, and the frame then stops where it is (drones that hover or land hold
    /// their lab position).
    pub fn step(&mut self, now: T, flock: Option<(f64, f64)>) -> FrameMotion<T> {
        // a stalled loop does not integrate a stale v_ref over the whole gap
        let dt = self.last.map_or(0.0, |t| (now - t).clamp(0.0, 1.0));
        self.last = Some(now);
        // the distance covered at the speed consumers extrapolated with since the last stamp
        self.state.travelled_m += self.state.v_ref_mps * dt;
        self.state.stamp = now;
        match flock {
            Some((mean, ahead)) if mean.is_finite() && ahead.is_finite() => {
                let a = dt / (self.cfg.speed_tau_s + dt);
                let f = self.v_filtered.get_or_insert(self.cruise);
                *f += a * (mean - *f);
                let v = *f + ahead / self.cfg.centre_tau_s;
                self.state.v_ref_mps = v.clamp(0.0, self.v_ref_max);
            }
            _ => {
                self.v_filtered = None;
                self.state.v_ref_mps = 0.0;
            }
        }
        self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use timebase::MonoTime;

    #[test]
    fn a_still_frame_adds_nothing_at_any_time() {
        let m = FrameMotion::<WallTime>::still();
        assert_eq!(m.offset_at(WallTime(1e9)), Vector2::zeros());
    }

    #[test]
    fn the_frame_travels_at_the_flocks_speed_and_stops_with_it() {
        // the flock settles at 0.3 m/s, below the expected 0.42
        let mut t = Treadmill::new(MovingFrameConfig::default(), 0.0, 2.0, 0.42);
        let mut now = MonoTime(0.0);
        let first = t.step(now, Some((0.3, 0.0)));
        assert_eq!(
            first.v_ref_mps, 0.42,
            "the frame starts at the cruise speed"
        );
        for _ in 0..12000 {
            now += 0.01;
            // a flock kept at the centre: the frame must carry it at its own speed
            t.step(now, Some((0.3, 0.0)));
        }
        let m = t.motion();
        assert!((m.v_ref_mps - 0.3).abs() < 1e-4, "{m:?}");
        // 120 s at 0.3 m/s, plus the start at 0.42 decaying with τ = 10 s: 0.12·10 m
        assert!(
            (m.travelled_m - (36.0 + 1.2)).abs() < 0.05,
            "travelled {}",
            m.travelled_m
        );
        now += 0.01;
        let stopped = t.step(now, None);
        assert_eq!(stopped.v_ref_mps, 0.0);
        assert!((stopped.travelled_at(now + 10.0) - stopped.travelled_m).abs() < 1e-12);
    }

    #[test]
    fn a_flock_ahead_of_the_centre_is_brought_back_without_overshoot() {
        // lab centroid c: ċ = v̄ − v_ref; start 1 m ahead, flock at 0.4 m/s
        let mut t = Treadmill::new(MovingFrameConfig::default(), 0.0, 2.0, 0.4);
        let (mut c, mut now, dt) = (1.0_f64, MonoTime(0.0), 0.01);
        let mut min_c = c;
        for _ in 0..12000 {
            let m = t.step(now, Some((0.4, c)));
            c += (0.4 - m.v_ref_mps) * dt;
            min_c = min_c.min(c);
            now += dt;
        }
        assert!(c.abs() < 0.01, "centroid still {c} m ahead after 120 s");
        assert!(min_c > -0.05, "overshot the centre by {} m", -min_c);
    }

    #[test]
    fn v_ref_never_runs_backward_or_beyond_the_fastest_drone() {
        let mut t = Treadmill::new(MovingFrameConfig::default(), 0.0, 0.5, 0.42);
        t.step(MonoTime(0.0), Some((0.4, -100.0)));
        assert_eq!(t.step(MonoTime(0.5), Some((0.4, -100.0))).v_ref_mps, 0.0);
        assert_eq!(t.step(MonoTime(1.0), Some((0.4, 100.0))).v_ref_mps, 0.5);
        assert_eq!(t.step(MonoTime(1.5), Some((f64::NAN, 0.0))).v_ref_mps, 0.0);
    }

    #[test]
    fn extrapolation_between_stamps_meets_the_next_stamp() {
        let mut t = Treadmill::new(MovingFrameConfig::default(), 0.3, 2.0, 0.42);
        let mut prev = t.step(MonoTime(0.0), Some((0.4, 0.2)));
        for k in 1..500 {
            let now = MonoTime(k as f64 * 0.05);
            let m = t.step(now, Some((0.4, 0.2)));
            assert!((prev.travelled_at(now) - m.travelled_m).abs() < 1e-12);
            prev = m;
        }
        assert!((prev.direction().norm() - 1.0).abs() < 1e-12);
    }
}
