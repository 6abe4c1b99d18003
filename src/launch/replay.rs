//! Bag → [`Recording`]: turns a launched flight's `/<id>/pose` + `/<id>/controller_status` (+ health)
//! into the per-agent samples the offline simulator's summary and figures take.
//!
//! Time: t = 0 at the start of formation flight, i.e. the first `/<id>/health` with state
//! FLYING of any drone (else the first `/<id>/controller_status`); samples end at the first health
//! LANDING (the formation is over). Each status (fleet rate) becomes one sample, placed at the
//! drone's latest pose received before it (lab ENU → model plane via
//! [`fleet::LabFrame`]); a status without a pose fresher than the fleet's
//! `pose_timeout_s` is skipped.

use std::collections::BTreeMap;
#[cfg(test)]
use std::path::Path;

use bag::BagReader;
use fleet::FleetFile;
use fleet::LabFrame;
use msg::anseroids_msgs::msg::{ControllerStatus, DroneHealth};
use msg::geometry_msgs::msg::PoseStamped;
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
    /// (log ns, lab x m, lab y m, lab yaw rad).
    poses: Vec<(u64, f64, f64, f64)>,
    statuses: Vec<(u64, ControllerStatus)>,
    /// First FLYING / first LANDING health, log ns.
    flying_ns: Option<u64>,
    landing_ns: Option<u64>,
    /// FLYING health reports, and those whose reason is the separation guard's.
    flying_reports: u64,
    separation_reports: u64,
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
    for m in bag.messages() {
        let m = m.map_err(bag_err)?;
        let Some((id, suffix)) = split_topic(&m.topic) else {
            continue;
        };
        let t = m.log_time_ns;
        match suffix {
            "pose" => match msg::cdr::from_slice::<PoseStamped>(&m.data) {
                Ok(p) => {
                    // a pose the nodes dropped (NaN, no orientation) is dropped here too
                    if let Ok(pose) = ros_io::convert::pose_from_msg(&p) {
                        let s = streams.entry(id.to_owned()).or_default();
                        s.poses.push((t, pose.x, pose.y, pose.yaw));
                    }
                }
                Err(_) => undecodable += 1,
            },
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
                    if h.state == DroneHealth::STATE_FLYING {
                        s.flying_ns.get_or_insert(t);
                        s.flying_reports += 1;
                        if h.reason.starts_with("separation_clip") {
                            s.separation_reports += 1;
                        }
                    }
                    if h.state == DroneHealth::STATE_LANDING && s.landing_ns.is_none() {
                        s.landing_ns = Some(t);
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
        .filter_map(|s| s.landing_ns)
        .min()
        .unwrap_or(u64::MAX);
    let frame = LabFrame::of_fleet(fleet);
    let timeout_ns = (fleet.fleet.pose_timeout_s * 1e9) as u64;
    let separation_guard = streams
        .iter()
        .filter(|(_, s)| s.separation_reports > 0)
        .map(|(id, s)| (id.clone(), (s.separation_reports, s.flying_reports)))
        .collect();
    let mut agents = Vec::new();
    for (id, mut s) in streams {
        s.poses.sort_by_key(|p| p.0);
        s.statuses.sort_by_key(|p| p.0);
        let mut samples = Vec::new();
        let mut k = 0usize;
        for (t, st) in &s.statuses {
            if *t < t0_ns || *t >= t_stop {
                continue;
            }
            while k + 1 < s.poses.len() && s.poses[k + 1].0 <= *t {
                k += 1;
            }
            let Some(&(tp, x, y, yaw)) = s.poses.get(k).filter(|p| p.0 <= *t) else {
                continue;
            };
            if t - tp > timeout_ns {
                continue;
            }
            let (mx, my) = frame.lab_to_model_xy(x, y);
            samples.push(Sample {
                t: (t - t0_ns) as f64 * 1e-9,
                x: mx,
                y: my,
                theta: frame.lab_to_model_heading(yaw),
                v: st.v_cmd,
                omega: st.omega_cmd,
                w: st.w,
                m: st.m,
                e: st.e,
                mode: if st.mode == ControllerStatus::MODE_RELAXED {
                    model::Mode::Relaxed
                } else {
                    model::Mode::Nominal
                },
            });
        }
        if !samples.is_empty() {
            agents.push(RecordedAgent { id, samples });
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
