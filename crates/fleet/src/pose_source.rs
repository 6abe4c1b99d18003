//! Where the drones' lab poses come from (`fleet.pose_source`), the frame they must be in
//! (`fleet.pose_frame_id`) and how often they must arrive (`fleet.pose_rate_warn_hz`,
//! `fleet.pose_rate_min_hz`). No middleware: every node's I/O feeds these.
//!
//! - `per_drone`: `/<id>/pose`, geometry_msgs/PoseStamped, one topic per drone (crazyswarm2's
//!   on-board estimate from firmware logging, 10 Hz in its sample file; or a mocap bridge
//!   publishing per drone; the mock fleet's default).
//! - `mocap`: `/poses`, motion_capture_tracking_interfaces/NamedPoseArray (what
//!   IMRCLab/motion_capture_tracking publishes, best effort with `topics.poses.qos.mode:
//!   sensor`, reliable depth 1 by default; a best-effort reader matches both), one entry per
//!   rigid body, matched to a drone by its name (the robot's key in the lab file).
//! - `tf`: `/tf`, tf2_msgs/TFMessage, one transform `world → <id>` per drone (what
//!   crazyswarm2's servers and its `crazyflie_sim` broadcast), matched by child frame id.

use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, VecDeque};
use timebase::Stamp;

/// `fleet.pose_source`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseSource {
    /// `/<id>/pose` (geometry_msgs/PoseStamped) per drone.
    #[default]
    PerDrone,
    /// `/poses` (motion_capture_tracking_interfaces/NamedPoseArray), entries by name.
    Mocap,
    /// `/tf` (tf2_msgs/TFMessage): the transforms `<pose_frame_id> → <id>` that crazyswarm2's
    /// servers and its simulator broadcast, matched to a drone by child frame id.
    Tf,
}

/// The one topic of [`PoseSource::Mocap`].
pub const MOCAP_POSES_TOPIC: &str = "/poses";

/// The one topic of [`PoseSource::Tf`].
pub const TF_TOPIC: &str = "/tf";

impl PoseSource {
    /// As the fleet file spells it.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::PerDrone => "per_drone",
            Self::Mocap => "mocap",
            Self::Tf => "tf",
        }
    }

    /// The topic drone `id`'s pose arrives on.
    pub fn topic(self, id: &str) -> String {
        match self {
            Self::PerDrone => format!("/{id}/pose"),
            Self::Mocap => MOCAP_POSES_TOPIC.to_string(),
            Self::Tf => TF_TOPIC.to_string(),
        }
    }
}

/// Default `fleet.pose_frame_id`: crazyswarm2's `reference_frame` default and the frame
/// motion_capture_tracking writes on `/poses` (it is fixed to `world` there).
pub const DEFAULT_POSE_FRAME_ID: &str = crate::geometry::WORLD_FRAME_ID;

/// Default `fleet.pose_rate_warn_hz`, Hz: half the controllers' default 100 Hz. Below it the
/// controller steps on a repeated pose more often than on a new one.
pub const DEFAULT_POSE_RATE_WARN_HZ: f64 = 50.0;

/// Default `fleet.pose_rate_min_hz`, Hz: the separation guard acts on the last pose it has.
/// Between two poses two drones closing at the lab's speed cap (`lab.max_speed_mps`, 1.5 m/s
/// by default) approach by 2 · 1.5 m/s / f; for that to stay within half the keep-out radius
/// (`lab.separation_m`, 0.3 m) f ≥ 4 · 1.5 / 0.3 = 20 Hz ([`derived_min_rate_hz`]).
/// crazyswarm2's 10 Hz on-board estimate lets them close by a whole radius unseen.
pub const DEFAULT_POSE_RATE_MIN_HZ: f64 = 20.0;

/// The floor of [`DEFAULT_POSE_RATE_MIN_HZ`] for a lab's own speed cap (m/s) and
/// keep-out radius (m), Hz: two drones closing at `max_speed_mps` each approach by at most
/// half the radius between poses. `None` when the guard is off (`separation_m` = 0).
pub fn derived_min_rate_hz(max_speed_mps: f64, separation_m: f64) -> Option<f64> {
    (separation_m > 0.0).then(|| 4.0 * max_speed_mps / separation_m)
}

/// Checks of one pose source: the expected frame and the rate bounds, Hz.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseSourceSettings {
    /// Where the poses come from.
    pub source: PoseSource,
    /// The `header.frame_id` every pose must carry.
    pub frame_id: String,
    /// Below this measured rate a drone is warned about, Hz.
    pub warn_hz: f64,
    /// Below this measured rate the formation is refused, Hz.
    pub min_hz: f64,
}

impl Default for PoseSourceSettings {
    fn default() -> Self {
        Self {
            source: PoseSource::PerDrone,
            frame_id: DEFAULT_POSE_FRAME_ID.to_string(),
            warn_hz: DEFAULT_POSE_RATE_WARN_HZ,
            min_hz: DEFAULT_POSE_RATE_MIN_HZ,
        }
    }
}

impl PoseSourceSettings {
    /// (field, reason) of the first invalid value. `pose_timeout_s` (s) is the fleet's: a
    /// floor that lets the timeout pass between two poses would refuse nothing it drops.
    pub fn validate(&self, pose_timeout_s: f64) -> Result<(), (&'static str, String)> {
        if self.frame_id.is_empty() || self.frame_id.chars().any(char::is_whitespace) {
            return Err((
                "fleet.pose_frame_id",
                format!(
                    "must be a non-empty frame name without spaces (got {:?})",
                    self.frame_id
                ),
            ));
        }
        let floor = 2.0 / pose_timeout_s;
        if !(self.min_hz.is_finite() && self.min_hz >= floor) {
            return Err((
                "fleet.pose_rate_min_hz",
                format!(
                    "must be finite and >= 2 / fleet.pose_timeout_s = {floor} Hz (got {})",
                    self.min_hz
                ),
            ));
        }
        if !(self.warn_hz.is_finite() && self.warn_hz >= self.min_hz && self.warn_hz <= 1000.0) {
            return Err((
                "fleet.pose_rate_warn_hz",
                format!(
                    "must be in [fleet.pose_rate_min_hz = {}, 1000] Hz (got {})",
                    self.min_hz, self.warn_hz
                ),
            ));
        }
        Ok(())
    }
}

/// What [`FrameCheck::check`] found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FrameVerdict {
    /// The pose is in the expected frame: use it.
    Ok,
    /// Wrong frame: drop the pose. `log` is the error to log now (first time per drone and
    /// topic, then at most every [`FrameCheck::REPEAT_S`] with the count), else `None`.
    Wrong { log: Option<String> },
}

#[derive(Debug, Clone)]
struct Mismatch<T> {
    dropped: u64,
    logged_at: Option<T>,
}

impl<T> Default for Mismatch<T> {
    fn default() -> Self {
        Self {
            dropped: 0,
            logged_at: None,
        }
    }
}

/// The expected `header.frame_id` of every pose, and a count of the others per drone and
/// topic. An empty frame_id is refused like any other: crazyswarm2 and
/// motion_capture_tracking always fill it, so an empty one comes from a publisher that does
/// not say where its poses are, which is what the check is for.
#[derive(Debug, Clone)]
pub struct FrameCheck<T: Stamp> {
    expected: String,
    seen: BTreeMap<(String, String), Mismatch<T>>,
}

impl<T: Stamp> FrameCheck<T> {
    /// After the first error, a drone's wrong frame is logged again at most this often, s.
    pub const REPEAT_S: f64 = 10.0;

    /// Poses must carry `expected`.
    pub fn new(expected: &str) -> Self {
        Self {
            expected: expected.to_string(),
            seen: BTreeMap::new(),
        }
    }

    /// The frame poses must carry.
    pub fn expected(&self) -> &str {
        &self.expected
    }

    /// Judges drone `id`'s pose from `topic` in frame `frame_id`, at `now`.
    pub fn check(&mut self, id: &str, topic: &str, frame_id: &str, now: T) -> FrameVerdict {
        if frame_id == self.expected {
            return FrameVerdict::Ok;
        }
        let m = self
            .seen
            .entry((id.to_string(), topic.to_string()))
            .or_default();
        m.dropped += 1;
        let due = m.logged_at.is_none_or(|t| now - t >= Self::REPEAT_S);
        if !due {
            return FrameVerdict::Wrong { log: None };
        }
        m.logged_at = Some(now);
        let log = format!(
            "WRONG FRAME: drone {id}'s pose on {topic} has header.frame_id {frame_id:?}, \
             expected {:?} (fleet.pose_frame_id); {} such pose(s) dropped so far",
            self.expected, m.dropped
        );
        FrameVerdict::Wrong { log: Some(log) }
    }

    /// Poses of drone `id` dropped for their frame, over every topic.
    pub fn dropped(&self, id: &str) -> u64 {
        self.seen
            .iter()
            .filter(|((d, _), _)| d == id)
            .map(|(_, m)| m.dropped)
            .sum()
    }
}

/// Measured pose rate per drone over a sliding window.
#[derive(Debug, Clone)]
pub struct PoseRateMeter<T: Stamp> {
    window_s: f64,
    arrivals: BTreeMap<String, VecDeque<T>>,
    /// When the meter began to listen: a rate is known once a full window has passed.
    since: Option<T>,
}

impl<T: Stamp> PoseRateMeter<T> {
    /// Rates over the last `window_s` s (> 0).
    pub fn new(window_s: f64) -> Self {
        Self {
            window_s: window_s.max(1e-3),
            arrivals: BTreeMap::new(),
            since: None,
        }
    }

    /// The meter listens from `now` (before it, no rate is known).
    pub fn start(&mut self, now: T) {
        self.since.get_or_insert(now);
    }

    /// Drone `id`'s pose accepted at `now`.
    pub fn record(&mut self, id: &str, now: T) {
        self.start(now);
        let q = self.arrivals.entry(id.to_string()).or_default();
        q.push_back(now);
        while q.front().is_some_and(|&t| t <= now - self.window_s) {
            q.pop_front();
        }
    }

    /// Poses per second of drone `id` over the window ending at `now`, Hz; `None` until a full
    /// window has passed since [`PoseRateMeter::start`]. A drone never heard from reads 0.
    pub fn rate_hz(&self, id: &str, now: T) -> Option<f64> {
        let since = self.since?;
        if now - since < self.window_s - 1e-9 {
            return None;
        }
        let n = self.arrivals.get(id).map_or(0, |q| {
            q.iter().filter(|&&t| t > now - self.window_s).count()
        });
        Some(n as f64 / self.window_s)
    }
}

/// One drone's rate against the bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RateVerdict {
    /// At or above `warn_hz`.
    Ok,
    /// Below `warn_hz`, at or above `min_hz`: fly, with a warning.
    Low { rate_hz: f64 },
    /// Below `min_hz` (0 = no pose at all): the formation is refused.
    BelowFloor { rate_hz: f64 },
}

/// Judges a measured rate (Hz) against `s`'s bounds.
pub fn rate_verdict(rate_hz: f64, s: &PoseSourceSettings) -> RateVerdict {
    // NaN (no measurement) is below every floor
    if rate_hz.is_nan() || rate_hz < s.min_hz {
        RateVerdict::BelowFloor { rate_hz }
    } else if rate_hz < s.warn_hz {
        RateVerdict::Low { rate_hz }
    } else {
        RateVerdict::Ok
    }
}

/// The formation's pre-flight check: every drone's measured pose rate (Hz) against `s`.
/// `Ok` holds the warnings (one line per slow drone); `Err` the refusal, naming every drone
/// below the floor, its rate, the floor, the source and the topic.
pub fn check_formation_rates<'a>(
    rates: impl IntoIterator<Item = (&'a str, f64)>,
    s: &PoseSourceSettings,
) -> Result<Vec<String>, String> {
    let mut warnings = Vec::new();
    let mut refused = Vec::new();
    for (id, r) in rates {
        let topic = s.source.topic(id);
        match rate_verdict(r, s) {
            RateVerdict::Ok => {}
            RateVerdict::Low { rate_hz } => warnings.push(format!(
                "drone {id}: pose rate {rate_hz:.1} Hz on {topic} is below \
                 fleet.pose_rate_warn_hz = {} Hz",
                s.warn_hz
            )),
            RateVerdict::BelowFloor { rate_hz } => {
                refused.push(format!("{id} {rate_hz:.1} Hz on {topic}"))
            }
        }
    }
    match refused.is_empty() {
        true => Ok(warnings),
        false => Err(format!(
            "pose rate below fleet.pose_rate_min_hz = {} Hz (pose_source {}, frame {:?}): {}; \
             the controllers and the separation guard need a fresh pose (check the mocap \
             rate, or firmware_logging.default_topics.pose.frequency for per_drone)",
            s.min_hz,
            s.source.as_str(),
            s.frame_id,
            refused.join(", ")
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use timebase::{MonoTime, WallTime};

    #[test]
    fn the_source_names_its_topics() {
        assert_eq!(PoseSource::PerDrone.topic("cf3"), "/cf3/pose");
        assert_eq!(PoseSource::Mocap.topic("cf3"), "/poses");
        assert_eq!(PoseSource::default(), PoseSource::PerDrone);
    }

    #[test]
    fn the_default_floor_is_the_one_derived_from_the_default_lab() {
        let d = derived_min_rate_hz(1.5, 0.3);
        assert!(d.is_some_and(|f| (f - DEFAULT_POSE_RATE_MIN_HZ).abs() < 1e-9));
        assert_eq!(derived_min_rate_hz(1.5, 0.0), None);
    }

    #[test]
    fn a_wrong_frame_is_dropped_and_logged_once_per_drone_and_topic_then_rate_limited() {
        let mut c = FrameCheck::<WallTime>::new("world");
        assert_eq!(
            c.check("cf1", "/poses", "world", WallTime(0.0)),
            FrameVerdict::Ok
        );
        let first = c.check("cf1", "/poses", "mocap", WallTime(0.0));
        let FrameVerdict::Wrong { log: Some(text) } = first else {
            panic!("first wrong frame not logged: {first:?}");
        };
        assert!(text.contains("WRONG FRAME") && text.contains("cf1") && text.contains("\"mocap\""));
        assert!(text.contains("fleet.pose_frame_id"), "{text}");
        for k in 1..100 {
            let v = c.check("cf1", "/poses", "mocap", WallTime(k as f64 * 0.01));
            assert_eq!(v, FrameVerdict::Wrong { log: None }, "logged again at {k}");
        }
        // another drone is logged on its own
        assert!(matches!(
            c.check("cf2", "/poses", "", WallTime(0.5)),
            FrameVerdict::Wrong { log: Some(_) }
        ));
        // and the first again after REPEAT_S, with its count
        let again = c.check(
            "cf1",
            "/poses",
            "mocap",
            WallTime(FrameCheck::<WallTime>::REPEAT_S),
        );
        assert!(
            matches!(&again, FrameVerdict::Wrong { log: Some(t) } if t.contains("101 such")),
            "{again:?}"
        );
        assert_eq!(c.dropped("cf1"), 101);
        assert_eq!(c.dropped("cf2"), 1);
        assert_eq!(c.dropped("cf3"), 0);
    }

    #[test]
    fn the_rate_is_counted_over_a_full_window_and_falls_to_zero_when_poses_stop() {
        let mut m = PoseRateMeter::<MonoTime>::new(1.0);
        m.start(MonoTime(0.0));
        for k in 0..120 {
            m.record("cf1", MonoTime(k as f64 / 120.0));
        }
        assert_eq!(
            m.rate_hz("cf1", MonoTime(0.99)),
            None,
            "window not full yet"
        );
        let r = m.rate_hz("cf1", MonoTime(1.0));
        assert!(r.is_some_and(|r| (r - 119.0).abs() <= 1.0), "{r:?}");
        assert_eq!(
            m.rate_hz("cf2", MonoTime(1.0)),
            Some(0.0),
            "never heard from"
        );
        assert_eq!(m.rate_hz("cf1", MonoTime(3.0)), Some(0.0), "stopped");
    }

    #[test]
    fn ten_hz_is_refused_thirty_warned_and_a_hundred_flies() {
        let s = PoseSourceSettings::default();
        assert_eq!(rate_verdict(100.0, &s), RateVerdict::Ok);
        assert_eq!(rate_verdict(30.0, &s), RateVerdict::Low { rate_hz: 30.0 });
        assert_eq!(
            rate_verdict(10.0, &s),
            RateVerdict::BelowFloor { rate_hz: 10.0 }
        );
        assert!(matches!(
            rate_verdict(f64::NAN, &s),
            RateVerdict::BelowFloor { .. }
        ));
        let ok = check_formation_rates([("cf1", 120.0), ("cf2", 30.0)], &s);
        assert!(
            matches!(&ok, Ok(w) if w.len() == 1 && w[0].contains("cf2")),
            "{ok:?}"
        );
        let refused = check_formation_rates([("cf1", 120.0), ("cf2", 10.0), ("cf3", 0.0)], &s);
        let Err(e) = refused else {
            panic!("10 Hz flew: {refused:?}");
        };
        assert!(
            e.contains("cf2 10.0 Hz on /cf2/pose") && e.contains("cf3 0.0 Hz"),
            "{e}"
        );
        assert!(!e.contains("cf1"), "{e}");
    }

    #[test]
    fn settings_are_validated_with_units_and_the_timeout() {
        let ok = PoseSourceSettings::default();
        assert_eq!(ok.validate(0.5), Ok(()));
        let bad = |f: fn(&mut PoseSourceSettings)| {
            let mut s = PoseSourceSettings::default();
            f(&mut s);
            s.validate(0.5).err().map(|e| e.0)
        };
        assert_eq!(bad(|s| s.frame_id.clear()), Some("fleet.pose_frame_id"));
        assert_eq!(
            bad(|s| s.frame_id = "a b".into()),
            Some("fleet.pose_frame_id")
        );
        assert_eq!(bad(|s| s.min_hz = 3.0), Some("fleet.pose_rate_min_hz"));
        assert_eq!(bad(|s| s.min_hz = f64::NAN), Some("fleet.pose_rate_min_hz"));
        assert_eq!(bad(|s| s.warn_hz = 10.0), Some("fleet.pose_rate_warn_hz"));
        assert_eq!(bad(|s| s.warn_hz = 1e4), Some("fleet.pose_rate_warn_hz"));
    }
}
