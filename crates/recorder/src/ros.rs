//! The only recorder module touching ROS: one typed subscription per suite topic per drone,
//! drained every few milliseconds into [`Recorder`].

use std::sync::atomic::AtomicBool;
use std::time::Duration;

use bag::BagSummary;
use msg::anseroids_msgs::msg::{ControllerStatus, DroneHealth, ModelFrame, WakeField};
use msg::crazyflie_interfaces::msg::{FullState, VelocityWorld};
use msg::geometry_msgs::msg::{PoseStamped, Twist};
use msg::motion_capture_tracking_interfaces::msg::NamedPoseArray;
use msg::tf2_msgs::msg::TFMessage;
use msg::RosMessage;
use node_kit::event_loop::{self, LoopConfig, LoopEnd, NodeLoop, Woken};
use node_kit::{Clock, MonoTime, NodeClock, WallTime};
use ros_io::{qos, RosError, RosNode, Subscription};

use crate::logic::{Recorder, Stamped, SuiteTopic};

/// How often subscriptions are drained. Receive times are taken at the drain, so they are
/// late by up to this much (s).
pub const DRAIN_PERIOD: Duration = Duration::from_millis(5);

/// `t` in ns (the bag's receive times: the node clock, sim time with `use_sim_time`).
fn ns_of(t: WallTime) -> u64 {
    let ns = t.secs() * 1e9;
    if ns.is_finite() && ns > 0.0 {
        ns.min(u64::MAX as f64) as u64
    } else {
        0
    }
}

struct Subs<T: RosMessage>(Vec<Subscription<T>>);

impl<T: RosMessage + Stamped> Subs<T> {
    fn new(node: &mut RosNode, ids: &[String], t: SuiteTopic) -> Result<Self, RosError> {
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

    /// The one fleet-wide `topic` (latched: the newest message on joining too).
    fn fleet_wide(node: &mut RosNode, topic: &str) -> Result<Self, RosError> {
        Ok(Self(
            vec![node.subscription::<T>(topic, &qos::latched(10))?],
        ))
    }

    fn drain(&self, rec: &mut Recorder, clock: &NodeClock) -> anyhow::Result<usize> {
        let mut n = 0;
        for s in &self.0 {
            let batch = s.try_recv_all()?;
            let recv = ns_of(clock.wall());
            for m in batch {
                let src = m.source_time.and_then(|t| u64::try_from(t.to_nanos()).ok());
                rec.record(s.topic(), &m.message, recv, src)?;
                n += 1;
            }
        }
        Ok(n)
    }
}

pub use ros_io::EXIT_STARTUP_STALLED;

/// The recorder's node and its subscriptions to every suite topic of the fleet.
pub struct RecorderIo {
    subs: SuiteSubs,
    /// Last, so the endpoints above are dropped before it: an endpoint dropped after its
    /// participant logs a RustDDS ERROR as it is removed (a clean stop looked like a failure).
    node: RosNode,
}

/// One subscription per drone to each suite topic.
struct SuiteSubs {
    poses: Subs<PoseStamped>,
    wakes: Subs<WakeField>,
    cmds: Subs<Twist>,
    status: Subs<ControllerStatus>,
    vw: Subs<VelocityWorld>,
    full: Subs<FullState>,
    health: Subs<DroneHealth>,
    frame: Subs<ModelFrame>,
    /// `/poses`, best effort like the per-drone poses (empty unless `pose_source: mocap`).
    mocap: Subs<NamedPoseArray>,
    /// `/tf`, best effort (empty unless `pose_source: tf`).
    tf: Subs<TFMessage>,
}

/// Creates the recorder node on `ROS_DOMAIN_ID` with a subscription to every suite topic of
/// `ids`, through [`RosNode::build`] (the guard against the RustDDS discovery deadlock). When
/// every attempt stalled, exits with [`EXIT_STARTUP_STALLED`]; nothing has been written yet
/// (the bag is created after this), so a fresh process can start over. With `mocap`, also
/// the motion capture's `/poses`; with `tf`, `/tf`.
pub fn subscribe(ids: &[String], source: fleet::PoseSource) -> anyhow::Result<RecorderIo> {
    let (mocap, tf) = (
        source == fleet::PoseSource::Mocap,
        source == fleet::PoseSource::Tf,
    );
    use anyhow::Context as _;
    let ids = ids.to_vec();
    let (node, subs) = ros_io::build_node("/", "recorder", move |node| {
        Ok(SuiteSubs {
            poses: Subs::new(node, &ids, SuiteTopic::Pose)?,
            wakes: Subs::new(node, &ids, SuiteTopic::Wake)?,
            cmds: Subs::new(node, &ids, SuiteTopic::CmdVel)?,
            status: Subs::new(node, &ids, SuiteTopic::Status)?,
            vw: Subs::new(node, &ids, SuiteTopic::CmdVelocityWorld)?,
            full: Subs::new(node, &ids, SuiteTopic::CmdFullState)?,
            health: Subs::new(node, &ids, SuiteTopic::Health)?,
            frame: Subs::fleet_wide(node, fleet::MODEL_FRAME_TOPIC)?,
            mocap: match mocap {
                true => Subs(vec![node.subscription::<NamedPoseArray>(
                    fleet::MOCAP_POSES_TOPIC,
                    &qos::sensor_data(10),
                )?]),
                false => Subs(Vec::new()),
            },
            tf: match tf {
                true => Subs(vec![node.subscription::<TFMessage>(
                    ros_io::tf::TF_TOPIC,
                    &ros_io::tf::tf_reader_qos(),
                )?]),
                false => Subs(Vec::new()),
            },
        })
    })
    .context("starting the ROS node")?;
    Ok(RecorderIo { node, subs })
}

/// The recorder in the event loop.
struct Recording<'a> {
    rec: &'a mut Recorder,
    subs: &'a SuiteSubs,
    node: &'a RosNode,
    clock: NodeClock,
    last_cycle: MonoTime,
}

impl SuiteSubs {
    fn drain_all(&self, rec: &mut Recorder, c: &NodeClock) -> anyhow::Result<usize> {
        Ok(self.poses.drain(rec, c)?
            + self.wakes.drain(rec, c)?
            + self.cmds.drain(rec, c)?
            + self.status.drain(rec, c)?
            + self.vw.drain(rec, c)?
            + self.full.drain(rec, c)?
            + self.health.drain(rec, c)?
            + self.frame.drain(rec, c)?
            + self.mocap.drain(rec, c)?
            + self.tf.drain(rec, c)?)
    }
}

impl NodeLoop for Recording<'_> {
    type Error = anyhow::Error;

    fn cycle(&mut self, _woken: &Woken, _now: WallTime) -> anyhow::Result<()> {
        self.last_cycle = self.clock.mono();
        self.subs.drain_all(self.rec, &self.clock)?;
        self.rec.tick(self.clock.mono())?;
        Ok(())
    }

    fn next_due(&self, _now: MonoTime) -> Option<MonoTime> {
        Some(self.last_cycle.after(DRAIN_PERIOD))
    }

    fn report(&mut self, _now: WallTime) {
        tracing::info!(messages = self.rec.message_count(), "recording");
    }

    fn transport_alive(&self) -> bool {
        self.node.transport_alive()
    }
}

/// Records what `io` receives into `rec` until `stop` is set or `duration` has passed,
/// then finishes the bag (metadata.yaml, MCAP summary).
pub fn run_loop(
    mut rec: Recorder,
    io: RecorderIo,
    duration: Option<std::time::Duration>,
    use_sim_time: bool,
    stop: &AtomicBool,
) -> anyhow::Result<BagSummary> {
    let RecorderIo { mut node, subs } = io;
    // READY before any simulator runs: the clock reads 0 until /clock speaks
    let clock = ros_io::clock::node_clock_nowait(&mut node, use_sim_time)?;
    let drones = subs.poses.0.len();
    tracing::info!(
        domain = node.domain_id(),
        drones,
        topics = drones * SuiteTopic::ALL.len(),
        "recorder subscribed"
    );
    let mut r = Recording {
        rec: &mut rec,
        subs: &subs,
        node: &node,
        clock: clock.clone(),
        last_cycle: clock.mono(),
    };
    // Launchers wait for the READY line before starting the publishers.
    let mut cfg = LoopConfig::new(
        format!("READY recorder topics={}", drones * SuiteTopic::ALL.len()),
        duration,
        false,
    );
    cfg.stats_period = Duration::from_secs(5);
    // No waiter: the recorder drains every DRAIN_PERIOD, sleeping in between.
    let end = event_loop::run(
        &mut r,
        &clock,
        |deadline| {
            std::thread::sleep(deadline.saturating_duration_since(std::time::Instant::now()));
            Ok(Vec::new())
        },
        &cfg,
        stop,
    )?;
    // What arrived between the last drain and the stop request.
    subs.drain_all(&mut rec, &clock)?;
    let summary = rec.finish()?;
    tracing::info!(
        messages = summary.metadata.message_count,
        bag = %summary.dir.display(),
        "bag finished"
    );
    // the subscriptions before their participant (see `RecorderIo::node`)
    drop(subs);
    drop(node);
    // the bag keeps what was heard; then the launcher hears that nothing more was
    if end == LoopEnd::TransportDead {
        ros_io::exit_transport_dead("recorder");
    }
    Ok(summary)
}
