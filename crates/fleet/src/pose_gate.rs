//! Plausibility of incoming poses: the one check every node (controller, wake node, bridge)
//! applies to a finite lab pose before acting on it.
//!
//! A pose is an **outlier** when it lies outside the arena by more than a margin, or when it is
//! farther from the drone's last accepted pose than the drone could have flown since (at
//! [`PoseGateConfig::max_speed_mps`], receiver clock). It is from an **impostor** when another
//! publisher than the one the drone's stream is pinned to sent it. Both are rejected (the caller
//! counts and warns); one spoofed sample can then neither teleport a drone in the others'
//! fields nor make the bridge geofence-land it.
//!
//! Pinning: the first publisher heard on a drone's pose topic is pinned. A second one is an
//! impostor for as long as the pinned one keeps publishing; if the pinned publisher falls silent
//! for [`PoseGateConfig::repin_after_s`] (a restarted motion-capture node has a new identity),
//! the next publisher heard is pinned instead. Because the jump test runs from the last
//! *accepted* pose with an allowance that grows with time, a drone that really moved while its
//! poses were rejected is taken back once the allowance covers the move.

use crate::geometry::Pose;
use crate::FleetFile;
use std::collections::{BTreeMap, BTreeSet};
use timebase::Stamp;

/// No lab is larger: a pose with a coordinate beyond this is an outlier even without an arena,
/// so a first spoofed sample cannot become the reference every later one is measured from, m.
pub const ABSOLUTE_LIMIT_M: f64 = 1000.0;

/// Thresholds of the plausibility check (lab frame, SI).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseGateConfig {
    /// Lab box poses are expected in, (min, max) corners, m; `None` = no arena test.
    pub arena_m: Option<([f64; 3], [f64; 3])>,
    /// A pose outside the arena by more than this is an outlier, m. Larger than the geofence's
    /// landing margin, so a drone that really drifts out is still seen, and landed, first.
    pub arena_margin_m: f64,
    /// Fastest a drone can move between two poses, lab m/s.
    pub max_speed_mps: f64,
    /// Allowance on top of `max_speed_mps · Δt` for noise and delivery jitter, m.
    pub jump_slack_m: f64,
    /// A pinned publisher silent this long may be replaced by the next one heard, s.
    pub repin_after_s: f64,
}

impl Default for PoseGateConfig {
    fn default() -> Self {
        Self {
            arena_m: None,
            arena_margin_m: 1.0,
            max_speed_mps: 4.0,
            jump_slack_m: 0.15,
            repin_after_s: 1.0,
        }
    }
}

impl PoseGateConfig {
    /// The check for a fleet: its geofence as the arena, and twice the model's top speed in
    /// lab m/s (at least 1 m/s) as the fastest plausible motion.
    pub fn for_fleet(fleet: &FleetFile) -> Self {
        Self {
            arena_m: fleet.lab.arena.map(|g| (g.min, g.max)),
            max_speed_mps: (2.0 * fleet.model.params.limits.v_max * fleet.lab.scale).max(1.0),
            ..Self::default()
        }
    }
}

/// Why a pose was not accepted.
#[derive(Debug, Clone, PartialEq)]
pub enum PoseRejection {
    /// Outside the arena by `by_m` m (more than the margin).
    OutsideArena {
        /// Distance outside the box on the worst axis, m.
        by_m: f64,
    },
    /// `distance_m` from the last accepted pose where at most `allowed_m` was reachable.
    Jump {
        /// Distance from the last accepted pose, m.
        distance_m: f64,
        /// Largest plausible distance, m.
        allowed_m: f64,
    },
    /// Sent by `publisher`, not by the publisher the stream is pinned to.
    Impostor {
        /// The intruder's identity (GID as ROS prints it).
        publisher: String,
        /// True the first time this intruder is seen on this drone (warn now).
        first_seen: bool,
    },
}

impl std::fmt::Display for PoseRejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::OutsideArena { by_m } => {
                write!(f, "outlier: {by_m:.2} m outside the arena")
            }
            Self::Jump {
                distance_m,
                allowed_m,
            } => write!(
                f,
                "outlier: {distance_m:.2} m from the last accepted pose, at most {allowed_m:.2} m reachable"
            ),
            Self::Impostor { publisher, .. } => {
                write!(f, "impostor: second publisher {publisher} on the pose topic")
            }
        }
    }
}

#[derive(Debug, Clone)]
struct Stream<T> {
    pinned: Option<(String, T)>,
    last: Option<(Pose, T)>,
    intruders: BTreeSet<String>,
}

impl<T> Default for Stream<T> {
    fn default() -> Self {
        Self {
            pinned: None,
            last: None,
            intruders: BTreeSet::new(),
        }
    }
}

/// Per-drone plausibility state, on the receiver's clock `T`.
#[derive(Debug, Clone)]
pub struct PoseGate<T: Stamp> {
    cfg: PoseGateConfig,
    streams: BTreeMap<String, Stream<T>>,
}

impl<T: Stamp> PoseGate<T> {
    /// A gate with no drone seen yet.
    pub fn new(cfg: PoseGateConfig) -> Self {
        Self {
            cfg,
            streams: BTreeMap::new(),
        }
    }

    /// The thresholds in use.
    pub fn config(&self) -> &PoseGateConfig {
        &self.cfg
    }

    /// Checks a finite lab pose of drone `id` from `publisher` (`None`: identity unknown, never
    /// an impostor) received at `now` (receiver clock). `Ok` means act on it; it then
    /// becomes the drone's last accepted pose.
    pub fn check(
        &mut self,
        id: &str,
        pose: &Pose,
        publisher: Option<&str>,
        now: T,
    ) -> Result<(), PoseRejection> {
        let cfg = self.cfg;
        let s = self.streams.entry(id.to_string()).or_default();
        if let Some(p) = publisher {
            match &s.pinned {
                Some((pinned, last)) if pinned != p && now - *last < cfg.repin_after_s => {
                    let first_seen = s.intruders.insert(p.to_string());
                    return Err(PoseRejection::Impostor {
                        publisher: p.to_string(),
                        first_seen,
                    });
                }
                _ => {}
            }
        }
        let worst = pose.x.abs().max(pose.y.abs()).max(pose.z.abs());
        if worst > ABSOLUTE_LIMIT_M {
            return Err(PoseRejection::OutsideArena { by_m: worst });
        }
        if let Some((min, max)) = cfg.arena_m {
            let q = [pose.x, pose.y, pose.z];
            let by_m = (0..3)
                .map(|k| (min[k] - q[k]).max(q[k] - max[k]).max(0.0))
                .fold(0.0, f64::max);
            if by_m > cfg.arena_margin_m {
                return Err(PoseRejection::OutsideArena { by_m });
            }
        }
        if let Some((last, at)) = s.last {
            let distance_m =
                ((pose.x - last.x).powi(2) + (pose.y - last.y).powi(2) + (pose.z - last.z).powi(2))
                    .sqrt();
            let allowed_m = cfg.max_speed_mps * (now - at).max(0.0) + cfg.jump_slack_m;
            if distance_m > allowed_m {
                return Err(PoseRejection::Jump {
                    distance_m,
                    allowed_m,
                });
            }
        }
        if let Some(p) = publisher {
            s.pinned = Some((p.to_string(), now));
        }
        s.last = Some((*pose, now));
        Ok(())
    }

    /// The publisher a drone's pose stream is pinned to, if any.
    pub fn pinned(&self, id: &str) -> Option<&str> {
        self.streams
            .get(id)?
            .pinned
            .as_ref()
            .map(|(p, _)| p.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use timebase::MonoTime;

    fn at(x: f64, y: f64) -> Pose {
        Pose {
            x,
            y,
            z: 0.5,
            yaw: 0.0,
        }
    }

    fn gate() -> PoseGate<MonoTime> {
        PoseGate::new(PoseGateConfig {
            arena_m: Some(([-2.0, -2.0, 0.0], [2.0, 2.0, 2.0])),
            arena_margin_m: 1.0,
            max_speed_mps: 2.0,
            jump_slack_m: 0.1,
            repin_after_s: 1.0,
        })
    }

    #[test]
    fn steady_motion_at_flight_speed_is_accepted() {
        let mut g = gate();
        for k in 0..100 {
            let t = k as f64 * 0.01;
            assert_eq!(
                g.check("cf1", &at(-1.0 + 0.5 * t, 0.0), Some("a"), MonoTime(t)),
                Ok(())
            );
        }
    }

    #[test]
    fn one_far_sample_is_an_outlier_and_the_stream_goes_on() {
        let mut g = gate();
        assert!(g
            .check("cf1", &at(0.0, 0.0), Some("a"), MonoTime(0.0))
            .is_ok());
        let far = g.check("cf1", &at(1e30, 0.0), Some("a"), MonoTime(0.01));
        assert!(
            matches!(far, Err(PoseRejection::OutsideArena { .. })),
            "{far:?}"
        );
        let jump = g.check("cf1", &at(1.5, 0.0), Some("a"), MonoTime(0.02));
        assert!(matches!(jump, Err(PoseRejection::Jump { .. })), "{jump:?}");
        assert!(g
            .check("cf1", &at(0.01, 0.0), Some("a"), MonoTime(0.03))
            .is_ok());
    }

    #[test]
    fn a_first_sample_beyond_any_lab_is_an_outlier_without_an_arena() {
        let mut g = PoseGate::<MonoTime>::new(PoseGateConfig::default());
        assert!(g.check("cf1", &at(1e30, 0.0), None, MonoTime(0.0)).is_err());
        assert!(g.check("cf1", &at(0.0, 0.0), None, MonoTime(0.01)).is_ok());
    }

    #[test]
    fn a_real_move_during_a_gap_is_taken_back_once_reachable() {
        let mut g = gate();
        assert!(g.check("cf1", &at(0.0, 0.0), None, MonoTime(0.0)).is_ok());
        assert!(g.check("cf1", &at(1.0, 0.0), None, MonoTime(0.1)).is_err());
        assert!(
            g.check("cf1", &at(1.0, 0.0), None, MonoTime(0.5)).is_ok(),
            "2 m/s × 0.5 s covers 1 m"
        );
    }

    #[test]
    fn a_second_publisher_is_an_impostor_while_the_first_lives() {
        let mut g = gate();
        assert!(g
            .check("cf2", &at(0.0, 0.0), Some("real"), MonoTime(0.0))
            .is_ok());
        let r = g.check("cf2", &at(0.0, 0.1), Some("fake"), MonoTime(0.01));
        assert_eq!(
            r,
            Err(PoseRejection::Impostor {
                publisher: "fake".into(),
                first_seen: true
            })
        );
        let again = g.check("cf2", &at(0.0, 0.1), Some("fake"), MonoTime(0.02));
        assert!(matches!(
            again,
            Err(PoseRejection::Impostor {
                first_seen: false,
                ..
            })
        ));
        assert!(g
            .check("cf2", &at(0.0, 0.0), Some("real"), MonoTime(0.5))
            .is_ok());
        assert_eq!(g.pinned("cf2"), Some("real"));
        assert!(
            g.check("cf2", &at(0.0, 0.0), Some("fake"), MonoTime(1.4))
                .is_err(),
            "real spoke at 0.5 s"
        );
    }

    #[test]
    fn a_silent_pinned_publisher_is_replaced() {
        let mut g = gate();
        assert!(g
            .check("cf2", &at(0.0, 0.0), Some("old"), MonoTime(0.0))
            .is_ok());
        assert!(g
            .check("cf2", &at(0.0, 0.0), Some("new"), MonoTime(1.5))
            .is_ok());
        assert_eq!(g.pinned("cf2"), Some("new"));
    }

    #[test]
    fn drones_are_pinned_independently() {
        let mut g = gate();
        assert!(g
            .check("cf1", &at(0.0, 0.0), Some("p1"), MonoTime(0.0))
            .is_ok());
        assert!(g
            .check("cf2", &at(0.0, 0.5), Some("p2"), MonoTime(0.0))
            .is_ok());
        assert_eq!(g.pinned("cf1"), Some("p1"));
        assert_eq!(g.pinned("cf2"), Some("p2"));
    }
}
