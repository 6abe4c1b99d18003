//! Bag → [`sim::recorded::Recording`]: turns a launched flight's `/<id>/pose` + `/<id>/controller_status` (+ health)
//! into the per-agent samples the offline simulator's summary and figures take.
//!
//! Time: t = 0 at the start of formation flight, i.e. the first `/<id>/health` with state
//! FLYING of any drone (else the first `/<id>/controller_status`). The formation ends at the
//! first health LANDING that the whole fleet shares (reason `finished` or `abort`) or at an
//! emergency stop; a drone that leaves before (its health leaves FLYING: watchdog, battery,
//! geofence, link) has its samples end there and its leave time and reason recorded, and the
//! others are judged on to the end. Each status (fleet rate) becomes one sample, placed at the
//! drone's latest pose received before it (lab ENU → model plane via
//! [`fleet::LabFrame`] and, in a moving frame, the bridge's `/anseroids/model_frame` at the
//! pose's stamp, as the nodes convert it); a status without a pose fresher than the fleet's
//! `pose_timeout_s` is skipped. The lab poses of the formation window are kept too: where in
//! the arena the flight actually went.

use std::collections::BTreeMap;
#[cfg(test)]
use std::path::Path;

use bag::BagReader;
use fleet::pose_source::{FrameCheck, FrameVerdict};
use fleet::{FleetFile, FrameMotion, LabFrame, Pose, MODEL_FRAME_TOPIC};
use fleet_bridge::safety::FaultCounts;
use msg::anseroids_msgs::msg::{ControllerStatus, DroneHealth, ModelFrame};
use msg::geometry_msgs::msg::PoseStamped;
use msg::motion_capture_tracking_interfaces::msg::NamedPoseArray;
use msg::tf2_msgs::msg::TFMessage;
use node_kit::WallTime;
use sim::recorded::{RecordedAgent, Sample};

/// Errors reading a flight back from its bag.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The bag could not be opened or a record is damaged.
    #[error("bag {dir}: {source}")]
    Bag {
        /// Bag folder.
        dir: String,
        /// Reader error.
        source: bag::BagError,
    },
    /// No drone has both poses and controller statuses in the formation window.
    #[error(
        "bag {0}: no /<id>/controller_status with a matching /<id>/pose; nothing to summarise"
    )]
    Empty(String),
}

/// Per-drone streams read from a bag (times: log time, ns since the Unix epoch).
#[derive(Debug, Default)]
struct Streams {
    /// (log ns, header stamp, lab pose).
    poses: Vec<(u64, WallTime, Pose)>,
    statuses: Vec<(u64, ControllerStatus)>,
    /// First FLYING health, log ns.
    flying_ns: Option<u64>,
    /// First health after FLYING that is no longer FLYING: (log ns, reason name).
    left: Option<(u64, String)>,
    /// Largest fault counts reported.
    faults: FaultCounts,
    health_seen: bool,
    /// FLYING health reports, and those whose reason is the separation guard's.
    flying_reports: u64,
    separation_reports: u64,
    /// The bridge's measured pose rates in FLYING health reports, Hz.
    pose_rates: Vec<f64>,
    /// `cmd_vel` log times, ns.
    cmd_ns: Vec<u64>,
}

/// A drone's pose rate as the bridge measured it over the flight, Hz (FLYING reports).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PoseRate {
    /// Lowest one-second rate.
    pub min_hz: f64,
    /// Median one-second rate.
    pub median_hz: f64,
}

/// What [`read_flight`] extracted.
#[derive(Debug)]
pub struct Flight {
    /// One agent per drone with samples, in name order.
    pub agents: Vec<RecordedAgent>,
    /// Whether t0 came from a FLYING health message (else from the first status).
    pub t0_from_health: bool,
    /// Per topic message counts, from the bag's metadata.
    pub topic_counts: BTreeMap<String, u64>,
    /// Messages that failed to decode (skipped).
    pub undecodable: u64,
    /// Per drone that the bridge's separation guard held back: (its FLYING health reports
    /// with reason `separation_clip`, all its FLYING health reports).
    pub separation_guard: BTreeMap<String, (u64, u64)>,
    /// Drones that left the formation before its end: (t s, reason).
    pub left: BTreeMap<String, (f64, String)>,
    /// Emergency stop, t s, if any health reported one.
    pub emergency_stop_s: Option<f64>,
    /// Drones with a health stream that never reached FLYING.
    pub never_flew: Vec<String>,
    /// Per drone, what the bridge refused or cut (only drones with a count above 0).
    pub faults: BTreeMap<String, FaultCounts>,
    /// Per drone, its lab track over the formation window: (t s, lab x m, lab y m).
    pub lab_tracks: BTreeMap<String, Vec<(f64, f64, f64)>>,
    /// The box every drone's lab pose stayed inside over the formation window, m
    /// (min, max corners); `None` without poses.
    pub lab_extent: Option<([f64; 3], [f64; 3])>,
    /// The model frame as last published in the window, with `v_ref_mps` its mean over the
    /// window (`None`: no frame topic in the bag).
    pub frame_last: Option<FrameMotion>,
    /// Whether the bridge said its frame moves.
    pub frame_moving: bool,
    /// Per drone, the pose rate the bridge measured while it flew (drones with a rate).
    pub pose_rates: BTreeMap<String, PoseRate>,
    /// t = 0 of the flight (the first FLYING health, else the first status), log ns.
    pub t0_ns: u64,
    /// Each drone's `cmd_vel` log times, ns (when its controller commanded).
    pub cmd_ns: BTreeMap<String, Vec<u64>>,
}

/// The reason name a health report carries (`"watchdog_land: backend …"` → `watchdog_land`).
fn reason_name(reason: &str) -> String {
    let r = reason.split(':').next().unwrap_or("").trim();
    if r.is_empty() {
        "unknown".into()
    } else {
        r.into()
    }
}

/// Reasons that end the formation for the whole fleet rather than for one drone.
fn ends_the_formation(reason: &str) -> bool {
    matches!(reason, "finished" | "abort" | "emergency_stop")
}

fn split_topic(topic: &str) -> Option<(&str, &str)> {
    let rest = topic.strip_prefix('/')?;
    let (id, suffix) = rest.split_once('/')?;
    (!id.is_empty() && !suffix.contains('/')).then_some((id, suffix))
}

/// Reads the bag in `dir` into per-agent model-plane samples (see the module doc).
pub fn read_flight(dir: &std::path::Path, fleet: &FleetFile) -> Result<Flight, ReplayError> {
    let bag_err = |source| ReplayError::Bag {
        dir: dir.display().to_string(),
        source,
    };
    let bag = BagReader::open(dir).map_err(bag_err)?;
    let topic_counts = bag
        .topics()
        .iter()
        .map(|t| (t.name.clone(), t.message_count))
        .collect();
    let mut streams: BTreeMap<String, Streams> = BTreeMap::new();
    let mut undecodable = 0u64;
    // the nodes' own plausibility check: a spoofed pose the nodes dropped is not judged either
    let mut gate = fleet::PoseGate::new(fleet::PoseGateConfig::for_fleet(fleet));
    let mut frames: Vec<FrameMotion> = Vec::new();
    let mut frame_moving = false;
    let mut pose_frames = FrameCheck::new(&fleet.fleet.pose_frame_id);
    // `/poses` also carries other rigid bodies: only the fleet's drones are judged
    let drone_names: Vec<String> = fleet.drones().iter().map(|d| d.name.clone()).collect();
    for m in bag.messages() {
        let m = m.map_err(bag_err)?;
        if &*m.topic == MODEL_FRAME_TOPIC {
            match msg::cdr::from_slice::<ModelFrame>(&m.data) {
                Ok(f) => {
                    frame_moving |= f.moving;
                    frames.extend(ros_io::convert::frame_from_msg(&f));
                }
                Err(_) => undecodable += 1,
            }
            continue;
        }
        let t = m.log_time_ns;
        // a pose the nodes dropped (wrong frame, NaN, no orientation, outlier) is dropped here too
        let mut take_pose = |id: &str, p: &PoseStamped| {
            let logged = WallTime(t as f64 * 1e-9);
            if pose_frames.check(id, "", &p.header.frame_id, logged) != FrameVerdict::Ok {
                return;
            }
            if let Ok(pose) = ros_io::convert::pose_from_msg(p) {
                if gate.check(id, &pose, None, logged).is_ok() {
                    let stamp = ros_io::convert::stamp_or(&p.header.stamp, logged);
                    let s = streams.entry(id.to_owned()).or_default();
                    s.poses.push((t, stamp, pose));
                }
            }
        };
        if &*m.topic == fleet::MOCAP_POSES_TOPIC {
            match msg::cdr::from_slice::<NamedPoseArray>(&m.data) {
                Ok(a) => {
                    for e in a.poses.iter().filter(|e| drone_names.contains(&e.name)) {
                        let p = PoseStamped {
                            header: a.header.clone(),
                            pose: e.pose.clone(),
                        };
                        take_pose(&e.name, &p);
                    }
                }
                Err(_) => undecodable += 1,
            }
            continue;
        }
        if &*m.topic == fleet::pose_source::TF_TOPIC {
            match msg::cdr::from_slice::<TFMessage>(&m.data) {
                Ok(tf) => {
                    for (child, p) in ros_io::tf::poses_of(&tf) {
                        if drone_names.iter().any(|d| d == child) {
                            take_pose(child, &p);
                        }
                    }
                }
                Err(_) => undecodable += 1,
            }
            continue;
        }
        let Some((id, suffix)) = split_topic(&m.topic) else {
            continue;
        };
        match suffix {
            "pose" => match msg::cdr::from_slice::<PoseStamped>(&m.data) {
                Ok(p) => take_pose(id, &p),
                Err(_) => undecodable += 1,
            },
            "cmd_vel" => streams.entry(id.to_owned()).or_default().cmd_ns.push(t),
            "controller_status" => match msg::cdr::from_slice::<ControllerStatus>(&m.data) {
                Ok(st) => streams
                    .entry(id.to_owned())
                    .or_default()
                    .statuses
                    .push((t, st)),
                Err(_) => undecodable += 1,
            },
            "health" => match msg::cdr::from_slice::<DroneHealth>(&m.data) {
                Ok(h) => {
                    let s = streams.entry(id.to_owned()).or_default();
                    s.health_seen = true;
                    let f = &mut s.faults;
                    f.limited_commands = f.limited_commands.max(h.limited_commands.into());
                    f.intruder_commands = f.intruder_commands.max(h.intruder_commands.into());
                    f.outlier_poses = f.outlier_poses.max(h.outlier_poses.into());
                    f.impostor_poses = f.impostor_poses.max(h.impostor_poses.into());
                    if h.state == DroneHealth::STATE_FLYING {
                        s.flying_ns.get_or_insert(t);
                        s.flying_reports += 1;
                        if h.pose_rate_hz.is_finite() {
                            s.pose_rates.push(h.pose_rate_hz);
                        }
                        if h.reason.starts_with("separation_clip") {
                            s.separation_reports += 1;
                        }
                    } else if h.state == DroneHealth::STATE_EMERGENCY {
                        s.left.get_or_insert((t, "emergency_stop".into()));
                    } else if s.flying_ns.is_some() && s.left.is_none() {
                        s.left = Some((t, reason_name(&h.reason)));
                    }
                }
                Err(_) => undecodable += 1,
            },
            _ => {}
        }
    }
    let flying = streams.values().filter_map(|s| s.flying_ns).min();
    let first_status = streams
        .values()
        .filter_map(|s| s.statuses.iter().map(|(t, _)| *t).min())
        .min();
    let (t0_ns, t0_from_health) = match (flying, first_status) {
        (Some(f), _) => (f, true),
        (None, Some(s)) => (s, false),
        (None, None) => return Err(ReplayError::Empty(dir.display().to_string())),
    };
    let t_stop = streams
        .values()
        .filter_map(|s| s.left.as_ref())
        .filter(|(_, why)| ends_the_formation(why))
        .map(|(t, _)| *t)
        .min()
        .unwrap_or(u64::MAX);
    let secs = |t: u64| t.saturating_sub(t0_ns) as f64 * 1e-9;
    let emergency_stop_s = streams
        .values()
        .filter_map(|s| s.left.as_ref())
        .filter(|(_, why)| why == "emergency_stop")
        .map(|(t, _)| secs(*t))
        .reduce(f64::min);
    let left = streams
        .iter()
        .filter_map(|(id, s)| {
            let (t, why) = s.left.as_ref()?;
            (*t < t_stop).then(|| (id.clone(), (secs(*t), why.clone())))
        })
        .collect();
    let never_flew = streams
        .iter()
        .filter(|(_, s)| s.health_seen && s.flying_ns.is_none())
        .map(|(id, _)| id.clone())
        .collect();
    let faults = streams
        .iter()
        .filter(|(_, s)| s.faults.any())
        .map(|(id, s)| (id.clone(), s.faults))
        .collect();
    let pose_rates = streams
        .iter()
        .filter_map(|(id, s)| {
            let mut r = s.pose_rates.clone();
            r.sort_by(f64::total_cmp);
            let rate = PoseRate {
                min_hz: *r.first()?,
                median_hz: r[r.len() / 2],
            };
            Some((id.clone(), rate))
        })
        .collect();
    let frame = LabFrame::of_fleet(fleet);
    frames.sort_by(|a, b| a.stamp.secs().total_cmp(&b.stamp.secs()));
    let still = FrameMotion {
        theta_g_rad: fleet.controller.theta_g,
        ..FrameMotion::still()
    };
    // the frame a node held when the pose stamped `at` arrived: the newest stamped before it
    let motion_at = |at: WallTime| -> &FrameMotion {
        match frames.partition_point(|f| f.stamp <= at) {
            0 => &still,
            k => &frames[k - 1],
        }
    };
    let mut lab_tracks: BTreeMap<String, Vec<(f64, f64, f64)>> = BTreeMap::new();
    let mut lab_extent: Option<([f64; 3], [f64; 3])> = None;
    let (start, stop) = (
        WallTime(t0_ns as f64 * 1e-9),
        WallTime(t_stop as f64 * 1e-9),
    );
    let in_window: Vec<&FrameMotion> = frames
        .iter()
        .filter(|f| start <= f.stamp && f.stamp < stop)
        .collect();
    // the frame stops in the tick the fleet lands: its speed over the window is the mean
    let frame_last = in_window.last().map(|f| FrameMotion {
        v_ref_mps: in_window.iter().map(|f| f.v_ref_mps).sum::<f64>() / in_window.len() as f64,
        ..**f
    });
    let timeout_ns = (fleet.fleet.pose_timeout_s * 1e9) as u64;
    let separation_guard = streams
        .iter()
        .filter(|(_, s)| s.separation_reports > 0)
        .map(|(id, s)| (id.clone(), (s.separation_reports, s.flying_reports)))
        .collect();
    let mut agents = Vec::new();
    let cmd_ns = streams
        .iter_mut()
        .map(|(id, s)| (id.clone(), std::mem::take(&mut s.cmd_ns)))
        .collect();
    for (id, mut s) in streams {
        s.poses.sort_by_key(|p| p.0);
        s.statuses.sort_by_key(|p| p.0);
        let mut samples = Vec::new();
        let mut k = 0usize;
        let own_stop = s.left.as_ref().map_or(t_stop, |(t, _)| t_stop.min(*t));
        let track = lab_tracks.entry(id.clone()).or_default();
        for &(t, _, p) in s.poses.iter().filter(|p| p.0 >= t0_ns && p.0 < own_stop) {
            track.push(((t - t0_ns) as f64 * 1e-9, p.x, p.y));
            let q = [p.x, p.y, p.z];
            let (lo, hi) = lab_extent.get_or_insert((q, q));
            for i in 0..3 {
                lo[i] = lo[i].min(q[i]);
                hi[i] = hi[i].max(q[i]);
            }
        }
        for (t, st) in &s.statuses {
            if *t < t0_ns || *t >= own_stop {
                continue;
            }
            while k + 1 < s.poses.len() && s.poses[k + 1].0 <= *t {
                k += 1;
            }
            let Some(&(tp, stamp, pose)) = s.poses.get(k).filter(|p| p.0 <= *t) else {
                continue;
            };
            if t - tp > timeout_ns {
                continue;
            }
            let (mx, my, theta) = frame.lab_pose_to_model_at(&pose, motion_at(stamp), stamp);
            samples.push(Sample {
                t: (t - t0_ns) as f64 * 1e-9,
                x: mx,
                y: my,
                theta,
                v: st.v_cmd,
                omega: st.omega_cmd,
                w: st.w,
                m: st.m,
                e: st.e,
                mode: match st.mode {
                    ControllerStatus::MODE_RELAXED => model::Mode::Relaxed,
                    ControllerStatus::MODE_SEEKING => model::Mode::Seeking,
                    _ => model::Mode::Nominal,
                },
            });
        }
        if !samples.is_empty() {
            let left_reason = s
                .left
                .as_ref()
                .filter(|(t, _)| *t < t_stop)
                .map(|(_, why)| why.clone());
            agents.push(RecordedAgent {
                id,
                samples,
                left_reason,
            });
        }
    }
    if agents.is_empty() {
        return Err(ReplayError::Empty(dir.display().to_string()));
    }
    Ok(Flight {
        agents,
        t0_from_health,
        topic_counts,
        undecodable,
        separation_guard,
        left,
        emergency_stop_s,
        never_flew,
        faults,
        lab_tracks,
        lab_extent,
        frame_last,
        frame_moving,
        pose_rates,
        t0_ns,
        cmd_ns,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use msg::builtin_interfaces::msg::Time;
    use recorder::{Recorder, RecorderOptions};

    const T0: u64 = 1_700_000_000_000_000_000;
    const MS: u64 = 1_000_000;

    #[test]
    fn samples_start_at_first_flying_health_and_stop_at_landing() {
        let fleet = FleetFile::load(Path::new("config/fleet_testbed5.yaml")).unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("bag");
        let mut rec = Recorder::create(&dir, &["cf1".into()], RecorderOptions::default()).unwrap();
        let health = |state: u8| DroneHealth {
            state,
            ..Default::default()
        };
        // 0..2 s take-off, FLYING at 1 s, LANDING at 3 s; pose + status every 100 ms.
        rec.record(
            "/cf1/health",
            &health(DroneHealth::STATE_TAKING_OFF),
            T0,
            None,
        )
        .unwrap();
        rec.record(
            "/cf1/health",
            &health(DroneHealth::STATE_FLYING),
            T0 + 1000 * MS,
            None,
        )
        .unwrap();
        let held = DroneHealth {
            reason: "separation_clip".into(),
            ..health(DroneHealth::STATE_FLYING)
        };
        rec.record("/cf1/health", &held, T0 + 2000 * MS, None)
            .unwrap();
        rec.record(
            "/cf1/health",
            &health(DroneHealth::STATE_LANDING),
            T0 + 3000 * MS,
            None,
        )
        .unwrap();
        for k in 0..40u64 {
            let t = T0 + k * 100 * MS;
            let mut p = PoseStamped::default();
            p.header.frame_id = "world".into(); // fleet.pose_frame_id: other frames are dropped
            p.header.stamp = Time::from_nanos(t as i64);
            p.pose.position.x = 0.1 * k as f64;
            // yaw 90°: quaternion (0, 0, sin 45°, cos 45°)
            p.pose.orientation.z = std::f64::consts::FRAC_1_SQRT_2;
            p.pose.orientation.w = std::f64::consts::FRAC_1_SQRT_2;
            rec.record("/cf1/pose", &p, t, None).unwrap();
            let st = ControllerStatus {
                v_cmd: 0.4,
                mode: u8::from(k == 15),
                ..Default::default()
            };
            rec.record("/cf1/controller_status", &st, t + MS, None)
                .unwrap();
        }
        rec.finish().unwrap();
        let f = read_flight(&dir, &fleet).unwrap();
        assert!(f.t0_from_health);
        assert_eq!(f.agents.len(), 1);
        assert_eq!(
            f.separation_guard,
            BTreeMap::from([("cf1".to_string(), (1, 2))]),
            "one of two FLYING reports held back by the separation guard"
        );
        let s = &f.agents[0].samples;
        // statuses at 1.001 .. 2.901 s → 20 samples, t from 0.001 s
        assert_eq!(s.len(), 20);
        assert!((s[0].t - 0.001).abs() < 1e-9, "{}", s[0].t);
        assert!(
            (s[0].x - 1.0).abs() < 1e-9,
            "pose at 1.0 s has x = 1.0, got {}",
            s[0].x
        );
        assert!((s[0].theta - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        assert_eq!(
            s.iter().filter(|x| x.mode == model::Mode::Relaxed).count(),
            1
        );
        assert!(s.iter().all(|x| x.v == 0.4));
    }

    #[test]
    fn a_mocap_bag_reads_the_drones_entries_of_poses_in_the_fleets_frame_and_their_rates() {
        use msg::motion_capture_tracking_interfaces::msg::NamedPose;
        let fleet = FleetFile::load(Path::new("config/fleet_mocap.yaml")).unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("bag");
        let mut rec = Recorder::create(&dir, &["cf1".into()], RecorderOptions::default()).unwrap();
        rec.add_mocap().unwrap();
        let flying = |rate| DroneHealth {
            state: DroneHealth::STATE_FLYING,
            pose_rate_hz: rate,
            ..Default::default()
        };
        rec.record("/cf1/health", &flying(f64::NAN), T0, None)
            .unwrap();
        rec.record("/cf1/health", &flying(118.0), T0 + 1000 * MS, None)
            .unwrap();
        rec.record("/cf1/health", &flying(60.0), T0 + 2000 * MS, None)
            .unwrap();
        for k in 0..30u64 {
            let t = T0 + k * 100 * MS;
            let entry = |name: &str, x: f64| {
                let mut p = NamedPose {
                    name: name.into(),
                    ..Default::default()
                };
                p.pose.position.x = x;
                p.pose.orientation.w = 1.0;
                p
            };
            let mut a = NamedPoseArray::default();
            a.header.stamp = Time::from_nanos(t as i64);
            // from 2 s on the frame is wrong: those poses are dropped as the nodes drop them
            a.header.frame_id = if k < 20 { "world" } else { "mocap" }.into();
            a.poses = vec![entry("wand", 9.0), entry("cf1", 0.1 * k as f64)];
            rec.record(fleet::MOCAP_POSES_TOPIC, &a, t, None).unwrap();
            let st = ControllerStatus {
                v_cmd: 0.4,
                ..Default::default()
            };
            rec.record("/cf1/controller_status", &st, t + MS, None)
                .unwrap();
        }
        rec.finish().unwrap();
        let f = read_flight(&dir, &fleet).unwrap();
        assert_eq!(f.agents.len(), 1, "`wand` is no drone");
        let s = &f.agents[0].samples;
        assert!(
            (s[10].x - 1.0).abs() < 1e-9,
            "cf1's entry at 1.0 s: {}",
            s[10].x
        );
        let last_x = s.iter().map(|x| x.x).fold(f64::MIN, f64::max);
        assert!(
            last_x < 1.95,
            "a pose in frame `mocap` was used: x {last_x}"
        );
        let r = f.pose_rates.get("cf1").copied();
        assert_eq!(
            r.map(|r| (r.min_hz, r.median_hz)),
            Some((60.0, 118.0)),
            "NaN (not measured yet) is skipped"
        );
    }

    /// Two drones, statuses and poses every 100 ms for 4 s, FLYING at 1 s; `events` are
    /// (drone, log ms, state, reason) health reports on top.
    fn two_drone_bag(events: &[(&str, u64, u8, &str)]) -> Flight {
        let fleet = FleetFile::load(Path::new("config/fleet_testbed5.yaml")).unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("bag");
        let ids = ["cf1".to_string(), "cf2".to_string()];
        let mut rec = Recorder::create(&dir, &ids, RecorderOptions::default()).unwrap();
        for id in &ids {
            let h = DroneHealth {
                state: DroneHealth::STATE_FLYING,
                ..Default::default()
            };
            rec.record(&format!("/{id}/health"), &h, T0 + 1000 * MS, None)
                .unwrap();
        }
        for (id, ms, state, reason) in events {
            let h = DroneHealth {
                state: *state,
                reason: reason.to_string(),
                limited_commands: 3,
                ..Default::default()
            };
            rec.record(&format!("/{id}/health"), &h, T0 + ms * MS, None)
                .unwrap();
        }
        for k in 0..40u64 {
            let t = T0 + k * 100 * MS;
            for (j, id) in ids.iter().enumerate() {
                let mut p = PoseStamped::default();
                p.header.frame_id = "world".into(); // fleet.pose_frame_id: other frames are dropped
                p.header.stamp = Time::from_nanos(t as i64);
                p.pose.position.x = 0.04 * k as f64;
                p.pose.position.y = j as f64;
                p.pose.orientation.w = 1.0;
                rec.record(&format!("/{id}/pose"), &p, t, None).unwrap();
                let st = ControllerStatus {
                    v_cmd: 0.4,
                    ..Default::default()
                };
                rec.record(&format!("/{id}/controller_status"), &st, t + MS, None)
                    .unwrap();
            }
        }
        rec.finish().unwrap();
        read_flight(&dir, &fleet).unwrap()
    }

    fn last_t(f: &Flight, id: &str) -> f64 {
        let a = f.agents.iter().find(|a| a.id == id);
        a.and_then(|a| a.samples.last()).map_or(-1.0, |s| s.t)
    }

    #[test]
    fn a_drone_that_lands_early_leaves_the_judging_and_the_others_fly_on() {
        let f = two_drone_bag(&[
            ("cf2", 2000, DroneHealth::STATE_LANDING, "watchdog_land"),
            ("cf1", 3500, DroneHealth::STATE_LANDING, "finished"),
            ("cf2", 3500, DroneHealth::STATE_LANDED, "watchdog_land"),
        ]);
        assert!(
            (last_t(&f, "cf1") - 2.401).abs() < 1e-6,
            "{}",
            last_t(&f, "cf1")
        );
        assert!(
            (last_t(&f, "cf2") - 0.901).abs() < 1e-6,
            "{}",
            last_t(&f, "cf2")
        );
        assert_eq!(f.left.len(), 1);
        let (t, why) = &f.left["cf2"];
        assert!((t - 1.0).abs() < 1e-9 && why == "watchdog_land");
        assert_eq!(f.agents[1].left_reason.as_deref(), Some("watchdog_land"));
        assert_eq!(f.emergency_stop_s, None);
        assert_eq!(f.faults["cf1"].limited_commands, 3);
    }

    #[test]
    fn an_emergency_stop_ends_the_formation_and_is_reported() {
        let f = two_drone_bag(&[
            ("cf1", 2500, DroneHealth::STATE_EMERGENCY, "emergency_stop"),
            ("cf2", 2500, DroneHealth::STATE_EMERGENCY, "emergency_stop"),
        ]);
        assert_eq!(f.emergency_stop_s, Some(1.5));
        assert!(f.left.is_empty(), "{:?}", f.left);
        assert!(last_t(&f, "cf1") < 1.5 && last_t(&f, "cf2") < 1.5);
    }

    #[test]
    fn a_drone_grounded_at_start_still_gives_a_summary_of_the_others() {
        let fleet = FleetFile::load(Path::new("config/fleet_testbed5.yaml")).unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("bag");
        let ids = ["cf1".to_string(), "cf2".to_string()];
        let mut rec = Recorder::create(&dir, &ids, RecorderOptions::default()).unwrap();
        let h = |state| DroneHealth {
            state,
            reason: "link_lost".into(),
            ..Default::default()
        };
        rec.record("/cf2/health", &h(DroneHealth::STATE_FAILED), T0, None)
            .unwrap();
        rec.record(
            "/cf1/health",
            &h(DroneHealth::STATE_FLYING),
            T0 + 500 * MS,
            None,
        )
        .unwrap();
        for k in 0..20u64 {
            let t = T0 + k * 100 * MS;
            let mut p = PoseStamped::default();
            p.header.frame_id = "world".into(); // fleet.pose_frame_id: other frames are dropped
            p.pose.orientation.w = 1.0;
            rec.record("/cf1/pose", &p, t, None).unwrap();
            rec.record(
                "/cf1/controller_status",
                &ControllerStatus::default(),
                t + MS,
                None,
            )
            .unwrap();
        }
        rec.finish().unwrap();
        let f = read_flight(&dir, &fleet).unwrap();
        assert_eq!(f.never_flew, vec!["cf2".to_string()]);
        assert_eq!(f.agents.len(), 1);
        assert!(last_t(&f, "cf1") > 1.3);
    }

    #[test]
    fn bag_without_status_is_reported_empty() {
        let fleet = FleetFile::load(Path::new("config/fleet_testbed5.yaml")).unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("bag");
        Recorder::create(&dir, &["cf1".into()], RecorderOptions::default())
            .unwrap()
            .finish()
            .unwrap();
        assert!(matches!(
            read_flight(&dir, &fleet),
            Err(ReplayError::Empty(_))
        ));
    }
}
