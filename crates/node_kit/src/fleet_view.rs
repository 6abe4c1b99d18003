//! The fleet as seen through its pose topics: one [`PoseTracker`] per drone (speed and heading
//! estimation), freshness, bad-input rejection, and the wake [`Source`]s the model needs.
//!
//! Shared by `wake_sim_node` and `anseroid_node` so both estimate speeds, drop stale drones and
//! convert lab poses to the model plane the same way (the lab → model conversion happens here
//! and nowhere else in either node, through [`fleet::LabFrame`]).
//!
//! Times, both [`WallTime`]: `stamp` is the pose's header stamp (publisher clock) and only
//! orders samples and feeds the speed estimate; `now` is the receiving node's clock and decides
//! freshness, so a clock offset between machines cannot make a live drone look stale.

use std::collections::{BTreeMap, VecDeque};

use fleet::FleetFile;
use fleet::{FrameMotion, LabFrame, Pose, PoseError, PoseGate, PoseGateConfig, PoseRejection};
use model::config::NeighbourSpeed;
use model::{AgentModel, Source, Vector2};

use crate::pacing::RateCap;
use crate::WallTime;

/// One accepted pose in the model plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseSample {
    /// Header stamp (publisher clock).
    pub stamp: WallTime,
    /// Model-plane position, model m.
    pub pos: Vector2<f64>,
    /// Model-plane heading, rad, CCW from model +x, in (−π, π].
    pub theta: f64,
}

/// What happened to one incoming pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseVerdict {
    /// Taken in.
    Accepted,
    /// A NaN/inf field (or stamp); dropped before it could reach the controller.
    NonFinite,
    /// Same stamp as the newest sample already held (a re-delivery); ignored.
    Duplicate,
    /// Older than the newest sample already held; ignored.
    OutOfOrder,
    /// Implausible (outside the arena, or a jump no drone could fly): dropped, see
    /// [`fleet::pose_gate`].
    Outlier,
    /// From a second publisher on the drone's pose topic: dropped, see [`fleet::pose_gate`].
    Impostor,
}

/// Counts of incoming poses by verdict, over the node's life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PoseStats {
    pub accepted: u64,
    pub non_finite: u64,
    pub duplicate: u64,
    pub out_of_order: u64,
    pub outlier: u64,
    pub impostor: u64,
}

/// Tuning of the speed estimator and of freshness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerConfig {
    /// Length of the pose history the speed is fitted over, s. Longer = smoother but laggier.
    pub window_s: f64,
    /// Cap on the samples held per drone (bounds memory and work at high pose rates).
    pub max_samples: usize,
    /// A drone whose last pose arrived longer ago than this (receiver clock, s) is stale.
    pub pose_timeout_s: f64,
}

impl TrackerConfig {
    /// Defaults for a fleet: 0.2 s window (20 poses at 100 Hz), the fleet's pose timeout.
    pub fn for_fleet(fleet: &FleetFile) -> Self {
        Self {
            window_s: 0.2,
            max_samples: 64,
            pose_timeout_s: fleet.fleet.pose_timeout_s,
        }
    }
}

/// The pose history of one drone and the speed estimated from it.
#[derive(Debug, Clone)]
pub struct PoseTracker {
    history: VecDeque<PoseSample>,
    last_recv: WallTime,
}

impl PoseTracker {
    fn new() -> Self {
        Self {
            history: VecDeque::new(),
            last_recv: WallTime(f64::NEG_INFINITY),
        }
    }

    /// Why a sample stamped `stamp` may not follow the newest one held, if it may not.
    fn out_of_order(&self, stamp: WallTime) -> Option<PoseVerdict> {
        let last = self.history.back()?;
        if stamp == last.stamp {
            Some(PoseVerdict::Duplicate)
        } else if stamp < last.stamp {
            Some(PoseVerdict::OutOfOrder)
        } else {
            None
        }
    }

    /// Adds a sample already checked finite, plausible and in stamp order.
    fn push(&mut self, s: PoseSample, now: WallTime, cfg: &TrackerConfig) {
        self.history.push_back(s);
        self.last_recv = now;
        let oldest_kept = s.stamp - cfg.window_s;
        while self.history.len() > cfg.max_samples.max(2)
            || self.history.front().is_some_and(|f| f.stamp < oldest_kept)
        {
            self.history.pop_front();
        }
    }

    /// Newest accepted sample.
    pub fn latest(&self) -> Option<&PoseSample> {
        self.history.back()
    }

    /// Receiver time of the newest accepted sample (−∞ s if none).
    pub fn last_recv(&self) -> WallTime {
        self.last_recv
    }

    /// Fresh when the newest accepted pose arrived within `timeout_s` of `now`.
    pub fn is_fresh(&self, now: WallTime, timeout_s: f64) -> bool {
        !self.history.is_empty() && now - self.last_recv <= timeout_s
    }

    /// Forward speed, model m/s (≥ 0): the least-squares velocity over the window, projected on
    /// the newest heading (a unicycle moves along its heading; the projection also rejects
    /// sideways noise). `None` until two samples with distinct stamps are held.
    pub fn speed(&self) -> Option<f64> {
        let last = self.history.back()?;
        let n = self.history.len();
        if n < 2 {
            return None;
        }
        let nf = n as f64;
        let (mut st, mut sx, mut sy) = (0.0, 0.0, 0.0);
        for s in &self.history {
            st += s.stamp.secs();
            sx += s.pos.x;
            sy += s.pos.y;
        }
        let (tm, xm, ym) = (st / nf, sx / nf, sy / nf);
        let (mut stt, mut stx, mut sty) = (0.0, 0.0, 0.0);
        for s in &self.history {
            let dt = s.stamp.secs() - tm;
            stt += dt * dt;
            stx += dt * (s.pos.x - xm);
            sty += dt * (s.pos.y - ym);
        }
        if stt <= 0.0 || stt.is_nan() {
            return None;
        }
        let (sn, cs) = last.theta.sin_cos();
        let v = (stx * cs + sty * sn) / stt;
        v.is_finite().then_some(v.max(0.0))
    }
}

/// A fresh drone's planar state, model plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DroneState {
    /// Position, model m.
    pub pos: Vector2<f64>,
    /// Heading (the pose yaw), rad, CCW from model +x.
    pub theta: f64,
    /// Estimated forward speed, model m/s; `None` while fewer than two poses are held.
    pub speed: Option<f64>,
}

/// Speed a neighbour's wake is assumed to move at for ∂W/∂t, ∂M/∂t (paper: constant speed),
/// model m/s, per `controller.neighbour_speed`. An unknown measured speed falls back to v_iso.
pub fn assumed_speed(measured: Option<f64>, rule: NeighbourSpeed, model: &AgentModel) -> f64 {
    match rule {
        NeighbourSpeed::Measured => measured.unwrap_or(model.v_iso),
        NeighbourSpeed::IsolatedOptimum => model.v_iso,
    }
}

/// Every drone seen on a pose topic, keyed (and iterated) by name.
#[derive(Debug, Clone)]
pub struct FleetView {
    frame: LabFrame,
    /// Where the moving model frame is (still until the bridge says otherwise).
    motion: FrameMotion<WallTime>,
    cfg: TrackerConfig,
    drones: BTreeMap<String, PoseTracker>,
    fresh: BTreeMap<String, bool>,
    stats: PoseStats,
    gate: PoseGate<WallTime>,
    /// One warning per drone and kind per second.
    warn: RateCap<WallTime>,
}

impl FleetView {
    pub fn new(frame: LabFrame, cfg: TrackerConfig) -> Self {
        Self {
            frame,
            motion: FrameMotion::still(),
            cfg,
            drones: BTreeMap::new(),
            fresh: BTreeMap::new(),
            stats: PoseStats::default(),
            gate: PoseGate::new(PoseGateConfig::default()),
            warn: RateCap::new(1.0, 1),
        }
    }

    /// The view a node of `fleet` starts with (its lab frame, pose timeout and arena).
    pub fn for_fleet(fleet: &FleetFile) -> Self {
        Self::new(LabFrame::of_fleet(fleet), TrackerConfig::for_fleet(fleet))
            .with_gate(PoseGateConfig::for_fleet(fleet))
    }

    /// The same view with other plausibility thresholds.
    pub fn with_gate(mut self, cfg: PoseGateConfig) -> Self {
        self.gate = PoseGate::new(cfg);
        self
    }

    pub fn config(&self) -> &TrackerConfig {
        &self.cfg
    }

    /// Takes the bridge's newest model frame (`/anseroids/model_frame`): poses from now on
    /// convert through it. An older or non-finite one is ignored.
    pub fn set_frame_motion(&mut self, m: FrameMotion<WallTime>) {
        if m.is_finite() && m.stamp > self.motion.stamp {
            self.motion = m;
        }
    }

    /// The model frame poses convert through.
    pub fn frame_motion(&self) -> &FrameMotion<WallTime> {
        &self.motion
    }

    /// The model plane's placement in the lab (the fleet file's `lab` transform).
    pub fn lab_frame(&self) -> &LabFrame {
        &self.frame
    }

    /// Takes one pose of drone `id` (header stamp `stamp`, lab pose) received at `now`,
    /// publisher unknown. A drone not seen before is taken in, whether or not the fleet file
    /// lists it.
    pub fn on_pose(&mut self, id: &str, stamp: WallTime, pose: Pose, now: WallTime) -> PoseVerdict {
        self.on_pose_from(id, stamp, pose, None, now)
    }

    /// [`FleetView::on_pose`] for a pose sent by `publisher` (its GID), which the drone's
    /// stream is pinned to (a second publisher is an impostor, see [`fleet::pose_gate`]).
    pub fn on_pose_from(
        &mut self,
        id: &str,
        stamp: WallTime,
        pose: Pose,
        publisher: Option<&str>,
        now: WallTime,
    ) -> PoseVerdict {
        if !(pose.is_finite() && stamp.is_finite()) {
            self.stats.non_finite += 1;
            if self.warn.try_acquire(id, now) {
                tracing::warn!(
                    drone = id,
                    x = pose.x,
                    y = pose.y,
                    z = pose.z,
                    yaw = pose.yaw,
                    stamp_s = stamp.secs(),
                    dropped_so_far = self.stats.non_finite,
                    "non-finite pose dropped"
                );
            }
            return PoseVerdict::NonFinite;
        }
        // Stamp order first: a late or repeated sample must not become the gate's reference.
        match self.drones.get(id).and_then(|t| t.out_of_order(stamp)) {
            Some(v @ PoseVerdict::Duplicate) => {
                self.stats.duplicate += 1;
                return v;
            }
            Some(v) => {
                self.stats.out_of_order += 1;
                return v;
            }
            None => {}
        }
        if let Err(why) = self.gate.check(id, &pose, publisher, now) {
            return self.implausible(id, why, now);
        }
        // at the pose's own stamp: the frame moved on while it travelled
        let (x, y, theta) = self.frame.lab_pose_to_model_at(&pose, &self.motion, stamp);
        let sample = PoseSample {
            stamp,
            pos: Vector2::new(x, y),
            theta,
        };
        let cfg = self.cfg;
        let tracker = self.drones.entry(id.to_string()).or_insert_with(|| {
            tracing::info!(drone = id, "new drone taken in");
            PoseTracker::new()
        });
        tracker.push(sample, now, &cfg);
        self.stats.accepted += 1;
        PoseVerdict::Accepted
    }

    fn implausible(&mut self, id: &str, why: PoseRejection, now: WallTime) -> PoseVerdict {
        match &why {
            PoseRejection::Impostor {
                publisher,
                first_seen,
            } => {
                self.stats.impostor += 1;
                let pinned = self.gate.pinned(id).unwrap_or("?");
                if *first_seen {
                    tracing::error!(drone = id, intruder = %publisher, pinned, "IMPOSTOR: a second publisher on the pose topic; its poses are dropped");
                } else if self.warn.try_acquire(&format!("impostor/{id}"), now) {
                    tracing::warn!(drone = id, intruder = %publisher, dropped_so_far = self.stats.impostor, "impostor poses dropped");
                }
                PoseVerdict::Impostor
            }
            _ => {
                self.stats.outlier += 1;
                if self.warn.try_acquire(&format!("outlier/{id}"), now) {
                    tracing::warn!(
                        drone = id,
                        dropped_so_far = self.stats.outlier,
                        "pose dropped: {why}"
                    );
                }
                PoseVerdict::Outlier
            }
        }
    }

    /// One pose message of drone `id` received at `now`: the pose, or why it held none
    /// (counted and warned about, see [`FleetView::reject`]).
    pub fn on_pose_msg(
        &mut self,
        id: &str,
        stamp: WallTime,
        pose: Result<Pose, PoseError>,
        publisher: Option<&str>,
        now: WallTime,
    ) -> PoseVerdict {
        match pose {
            Ok(p) => self.on_pose_from(id, stamp, p, publisher, now),
            Err(e) => self.reject(id, e, now),
        }
    }

    /// Counts a pose message of drone `id` that held no pose (NaN/inf, no orientation), with a
    /// warning at most once a second per drone.
    pub fn reject(&mut self, id: &str, why: PoseError, now: WallTime) -> PoseVerdict {
        self.stats.non_finite += 1;
        if self.warn.try_acquire(id, now) {
            let what = match why {
                PoseError::NonFinite => "non-finite pose dropped",
                PoseError::ZeroQuaternion => "pose without orientation (zero quaternion) dropped",
            };
            tracing::warn!(drone = id, dropped_so_far = self.stats.non_finite, "{what}");
        }
        PoseVerdict::NonFinite
    }

    /// Logs drones going stale or coming back since the last call; call once per tick.
    pub fn update_freshness(&mut self, now: WallTime) {
        for (id, t) in &self.drones {
            let fresh = t.is_fresh(now, self.cfg.pose_timeout_s);
            let was = self.fresh.insert(id.clone(), fresh);
            match (was, fresh) {
                (Some(true), false) => tracing::warn!(
                    drone = %id,
                    age_s = now - t.last_recv(),
                    timeout_s = self.cfg.pose_timeout_s,
                    "pose stale; drone dropped from the fleet"
                ),
                (Some(false), true) => tracing::info!(drone = %id, "pose fresh again; drone back"),
                _ => {}
            }
        }
    }

    /// Counts of incoming poses by verdict.
    pub fn stats(&self) -> PoseStats {
        self.stats
    }

    /// Every drone ever seen, by name.
    pub fn known_ids(&self) -> impl Iterator<Item = &str> {
        self.drones.keys().map(String::as_str)
    }

    /// The tracker of `id`, if it was ever seen.
    pub fn tracker(&self, id: &str) -> Option<&PoseTracker> {
        self.drones.get(id)
    }

    /// State of `id` if its pose is fresh at `now`.
    pub fn state(&self, id: &str, now: WallTime) -> Option<DroneState> {
        let t = self.drones.get(id)?;
        if !t.is_fresh(now, self.cfg.pose_timeout_s) {
            return None;
        }
        let s = t.latest()?;
        Some(DroneState {
            pos: s.pos,
            theta: s.theta,
            speed: t.speed(),
        })
    }

    /// Names of the fresh drones at `now`, in name order.
    pub fn fresh_ids(&self, now: WallTime) -> Vec<&str> {
        self.drones
            .iter()
            .filter(|(_, t)| t.is_fresh(now, self.cfg.pose_timeout_s))
            .map(|(k, _)| k.as_str())
            .collect()
    }

    /// The wake sources of every fresh drone except `receiver`, in name order, with their names
    /// (same index). Every drone flies the fleet's `model` (heterogeneous fleets are not
    /// described by fleet files yet); speeds follow `rule`.
    pub fn sources_except(
        &self,
        receiver: &str,
        now: WallTime,
        model: &AgentModel,
        rule: NeighbourSpeed,
    ) -> (Vec<String>, Vec<Source>) {
        let mut ids = Vec::new();
        let mut sources = Vec::new();
        for id in self.fresh_ids(now) {
            if id == receiver {
                continue;
            }
            if let Some(s) = self.state(id, now) {
                ids.push(id.to_string());
                sources.push(Source::new(
                    s.pos,
                    s.theta,
                    assumed_speed(s.speed, rule, model),
                    model.wake,
                ));
            }
        }
        (ids, sources)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::WallTime as W;

    fn cfg() -> TrackerConfig {
        TrackerConfig {
            window_s: 0.2,
            max_samples: 64,
            pose_timeout_s: 0.5,
        }
    }

    fn pose(x: f64, y: f64, yaw: f64) -> Pose {
        Pose { x, y, z: 0.5, yaw }
    }

    #[test]
    fn constant_velocity_stream_gives_its_forward_speed() {
        let mut v = FleetView::new(LabFrame::default(), cfg());
        // 0.4 m/s along a 30° heading, 100 Hz
        let th = 30f64.to_radians();
        for k in 0..50 {
            let t = k as f64 * 0.01;
            let d = 0.4 * t;
            v.on_pose("cf1", W(t), pose(d * th.cos(), d * th.sin(), th), W(t));
        }
        let s = v.state("cf1", W(0.49)).expect("fresh");
        let sp = s.speed.expect("speed");
        assert!((sp - 0.4).abs() < 1e-9, "speed {sp}");
        assert!((s.theta - th).abs() < 1e-12);
    }

    #[test]
    fn speed_needs_two_samples_and_is_never_negative() {
        let mut v = FleetView::new(LabFrame::default(), cfg());
        v.on_pose("cf1", W(0.0), pose(0.0, 0.0, 0.0), W(0.0));
        assert_eq!(v.state("cf1", W(0.0)).and_then(|s| s.speed), None);
        // flying backwards relative to the yaw reads as 0, not a negative speed
        v.on_pose("cf1", W(0.1), pose(-0.05, 0.0, 0.0), W(0.1));
        assert_eq!(v.state("cf1", W(0.1)).and_then(|s| s.speed), Some(0.0));
    }

    #[test]
    fn out_of_order_and_duplicate_stamps_are_ignored() {
        let mut v = FleetView::new(LabFrame::default(), cfg());
        for k in 0..10 {
            let t = k as f64 * 0.01;
            assert_eq!(
                v.on_pose("cf1", W(t), pose(0.5 * t, 0.0, 0.0), W(t)),
                PoseVerdict::Accepted
            );
        }
        // a late, wildly wrong sample with an old stamp, and a re-delivery of the newest
        assert_eq!(
            v.on_pose("cf1", W(0.03), pose(9.0, 9.0, 1.0), W(0.1)),
            PoseVerdict::OutOfOrder
        );
        assert_eq!(
            v.on_pose("cf1", W(0.09), pose(7.0, 7.0, 1.0), W(0.1)),
            PoseVerdict::Duplicate
        );
        let s = v.state("cf1", W(0.1)).expect("fresh");
        assert!((s.speed.expect("speed") - 0.5).abs() < 1e-9);
        assert!((s.pos.x - 0.045).abs() < 1e-12 && s.theta == 0.0);
        let st = v.stats();
        assert_eq!((st.accepted, st.out_of_order, st.duplicate), (10, 1, 1));
    }

    #[test]
    fn nan_pose_is_dropped_and_counted() {
        let mut v = FleetView::new(LabFrame::default(), cfg());
        v.on_pose("cf1", W(0.0), pose(1.0, 2.0, 0.0), W(0.0));
        for bad in [
            pose(f64::NAN, 0.0, 0.0),
            pose(0.0, f64::INFINITY, 0.0),
            pose(0.0, 0.0, f64::NAN),
        ] {
            assert_eq!(
                v.on_pose("cf1", W(0.01), bad, W(0.01)),
                PoseVerdict::NonFinite
            );
        }
        assert_eq!(
            v.on_pose("cf1", W(f64::NAN), pose(0.0, 0.0, 0.0), W(0.01)),
            PoseVerdict::NonFinite
        );
        assert_eq!(v.stats().non_finite, 4);
        let s = v
            .state("cf1", W(0.02))
            .expect("still fresh from the good pose");
        assert_eq!(s.pos, Vector2::new(1.0, 2.0));
    }

    #[test]
    fn stale_drone_drops_out_after_the_timeout() {
        let mut v = FleetView::new(LabFrame::default(), cfg());
        v.on_pose("cf1", W(0.0), pose(0.0, 0.0, 0.0), W(0.0));
        assert!(
            v.state("cf1", W(0.5)).is_some(),
            "at the timeout: still fresh"
        );
        assert!(
            v.state("cf1", W(0.5001)).is_none(),
            "past the timeout: dropped"
        );
        assert!(v.fresh_ids(W(0.6)).is_empty());
    }

    #[test]
    fn spoofed_and_impostor_poses_never_reach_the_fleet() {
        let mut v = FleetView::new(LabFrame::default(), cfg());
        for k in 0..10 {
            let t = k as f64 * 0.01;
            v.on_pose_from("cf2", W(t), pose(0.4 * t, 0.0, 0.0), Some("mocap"), W(t));
        }
        let far = v.on_pose_from("cf2", W(0.1), pose(1e30, 0.0, 0.0), Some("mocap"), W(0.1));
        assert_eq!(far, PoseVerdict::Outlier);
        let fake = v.on_pose_from(
            "cf2",
            W(0.11),
            pose(0.05, 0.2, 0.0),
            Some("impostor"),
            W(0.11),
        );
        assert_eq!(fake, PoseVerdict::Impostor);
        let s = v.state("cf2", W(0.11)).expect("fresh");
        assert!((s.pos.x - 0.036).abs() < 1e-12 && s.pos.y == 0.0, "{s:?}");
        let st = v.stats();
        assert_eq!((st.accepted, st.outlier, st.impostor), (10, 1, 1));
    }

    #[test]
    fn lab_poses_enter_the_model_plane_through_the_lab_frame() {
        let frame = LabFrame {
            origin_x_m: 1.0,
            origin_y_m: 0.0,
            heading_rad: std::f64::consts::FRAC_PI_2,
            scale: 2.0,
        };
        let mut v = FleetView::new(frame, cfg());
        // lab (1, 2) = origin + 2·R(90°)·(1, 0); lab yaw 90° = model heading 0
        v.on_pose(
            "cf1",
            W(0.0),
            pose(1.0, 2.0, std::f64::consts::FRAC_PI_2),
            W(0.0),
        );
        // moving 0.4 lab m/s along lab +y = 0.2 model m/s along model +x
        v.on_pose(
            "cf1",
            W(0.1),
            pose(1.0, 2.04, std::f64::consts::FRAC_PI_2),
            W(0.1),
        );
        let s = v.state("cf1", W(0.1)).expect("fresh");
        assert!(
            (s.pos.x - 1.02).abs() < 1e-12 && s.pos.y.abs() < 1e-12,
            "{s:?}"
        );
        assert!(s.theta.abs() < 1e-12);
        assert!((s.speed.expect("speed") - 0.2).abs() < 1e-9);
    }

    #[test]
    fn a_drone_held_still_in_a_moving_frame_flies_at_the_frames_speed_in_the_model() {
        let mut v = FleetView::new(LabFrame::default(), cfg());
        v.set_frame_motion(FrameMotion {
            stamp: WallTime(0.05),
            theta_g_rad: 0.0,
            travelled_m: 2.0,
            v_ref_mps: 0.4,
        });
        for k in 0..10 {
            let t = k as f64 * 0.01;
            v.on_pose("cf1", W(t), pose(0.5, 0.0, 0.0), W(t));
        }
        let s = v.state("cf1", W(0.09)).expect("fresh");
        assert!(
            (s.pos.x - (2.5 + 0.4 * (0.09 - 0.05))).abs() < 1e-12,
            "{s:?}"
        );
        assert!((s.speed.expect("speed") - 0.4).abs() < 1e-9);
        // an older frame message (a re-delivery) does not move the frame back
        v.set_frame_motion(FrameMotion {
            stamp: WallTime(0.01),
            ..FrameMotion::still()
        });
        assert_eq!(v.frame_motion().travelled_m, 2.0);
    }
}
