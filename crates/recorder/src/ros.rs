//! The only recorder module touching ROS: one typed subscription per suite topic per drone,
//! drained every few milliseconds into [`Recorder`].

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anseroids_bag::BagSummary;
use anseroids_msgs::anseroids_msgs::msg::{ControllerStatus, DroneHealth, WakeField};
use anseroids_msgs::crazyflie_interfaces::msg::VelocityWorld;
use anseroids_msgs::geometry_msgs::msg::{PoseStamped, Twist};
use anseroids_msgs::RosMessage;
use anseroids_ros::{qos, RosNode, Subscription};

use crate::logic::{Recorder, Stamped, SuiteTopic};

/// How often subscriptions are drained. Receive times are taken at the drain, so they are
/// late by up to this much (s).
pub const DRAIN_PERIOD: Duration = Duration::from_millis(5);

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
        .unwrap_or(0)
}

struct Subs<T: RosMessage>(Vec<Subscription<T>>);

impl<T: RosMessage + Stamped> Subs<T> {
    fn new(node: &mut RosNode, ids: &[String], t: SuiteTopic) -> anyhow::Result<Self> {
        let q = if t.best_effort_subscription() {
            qos::sensor_data(10)
        } else {
            qos::reliable(10)
        };
        let mut v = Vec::new();
        for id in ids {
            v.push(node.subscription::<T>(&t.topic(id), &q)?);
        }
        Ok(Self(v))
    }

    fn drain(&self, rec: &mut Recorder) -> anyhow::Result<usize> {
        let mut n = 0;
        for s in &self.0 {
            let batch = s.try_recv_all()?;
            let recv = now_ns();
            for m in batch {
                let src = m.source_time.and_then(|t| u64::try_from(t.to_nanos()).ok());
                rec.record(s.topic(), &m.message, recv, src)?;
                n += 1;
            }
        }
        Ok(n)
    }
}

/// Subscribes to every suite topic of `ids`, records until `stop` is set or `duration_s`
/// has passed, then finishes the bag (metadata.yaml, MCAP summary).
pub fn run_loop(
    mut rec: Recorder,
    ids: &[String],
    duration_s: Option<f64>,
    stop: &AtomicBool,
) -> anyhow::Result<BagSummary> {
    let mut node = RosNode::new("/", "anseroids_recorder")?;
    let poses = Subs::<PoseStamped>::new(&mut node, ids, SuiteTopic::Pose)?;
    let wakes = Subs::<WakeField>::new(&mut node, ids, SuiteTopic::Wake)?;
    let cmds = Subs::<Twist>::new(&mut node, ids, SuiteTopic::CmdVel)?;
    let status = Subs::<ControllerStatus>::new(&mut node, ids, SuiteTopic::Status)?;
    let vw = Subs::<VelocityWorld>::new(&mut node, ids, SuiteTopic::CmdVelocityWorld)?;
    let health = Subs::<DroneHealth>::new(&mut node, ids, SuiteTopic::Health)?;
    tracing::info!(
        domain = node.domain_id(),
        drones = ids.len(),
        topics = ids.len() * SuiteTopic::ALL.len(),
        "recorder subscribed"
    );
    // Launchers wait for this line before starting the publishers.
    println!(
        "READY recorder topics={}",
        ids.len() * SuiteTopic::ALL.len()
    );
    let start = Instant::now();
    let mut last_report = Instant::now();
    let drain_all = |rec: &mut Recorder| -> anyhow::Result<usize> {
        Ok(poses.drain(rec)?
            + wakes.drain(rec)?
            + cmds.drain(rec)?
            + status.drain(rec)?
            + vw.drain(rec)?
            + health.drain(rec)?)
    };
    loop {
        if stop.load(Ordering::SeqCst) {
            break;
        }
        if duration_s.is_some_and(|d| start.elapsed().as_secs_f64() >= d) {
            break;
        }
        let t0 = Instant::now();
        drain_all(&mut rec)?;
        rec.tick(start.elapsed().as_secs_f64())?;
        if last_report.elapsed() >= Duration::from_secs(5) {
            last_report = Instant::now();
            tracing::info!(messages = rec.message_count(), "recording");
        }
        let spent = t0.elapsed();
        if spent < DRAIN_PERIOD {
            std::thread::sleep(DRAIN_PERIOD - spent);
        }
    }
    // What arrived between the last drain and the stop request.
    drain_all(&mut rec)?;
    let summary = rec.finish()?;
    tracing::info!(
        messages = summary.metadata.message_count,
        bag = %summary.dir.display(),
        "bag finished"
    );
    Ok(summary)
}
