//! The only module of this crate that touches ROS: message ↔ logic mapping and the wake node's
//! event-driven loop.

use std::collections::BTreeMap;
use std::time::Duration;

use fleet::geometry::MODEL_FRAME_ID;
use msg::anseroids_msgs::msg::WakeField;
use msg::geometry_msgs::msg::Vector3;
use msg::std_msgs::msg::Header;
use node_kit::event_loop::{self, LoopConfig, LoopEnd, NodeLoop, Woken};
use node_kit::fleet_view::PoseVerdict;
use node_kit::latency::LatencyWindow;
use node_kit::pacing::{PublishSchedule, RATE_HEADROOM};
use node_kit::{Clock, MonoTime, NodeClock, WallTime};
use ros_io::convert::stamp;
use ros_io::{build_node, qos, PoseInputs, Publisher, RosNode, Waiter};

use crate::logic::{WakeLogic, WakeOutput};

/// Fields a drone may get back to back before the per-drone rate cap holds it
/// ([`PublishSchedule`]): 2 lets a pose stream at the fleet rate through despite jitter.
pub const PUBLISH_BURST: u32 = 2;

fn vec3(v: model::Vector2<f64>) -> Vector3 {
    Vector3 {
        x: v.x,
        y: v.y,
        z: 0.0,
    }
}

/// The WakeField message of one output (model plane, stamped `now`).
pub fn wake_msg(o: &WakeOutput, now: WallTime) -> WakeField {
    let f = &o.fields;
    WakeField {
        header: Header {
            stamp: stamp(now),
            frame_id: MODEL_FRAME_ID.into(),
        },
        agent_id: o.id.clone(),
        w: f.w,
        m: f.m,
        e: o.e,
        grad_w: vec3(f.grad_w),
        grad_m: vec3(f.grad_m),
        grad_e: vec3(o.grad_e),
        dw_dt: f.dw_dt,
        dm_dt: f.dm_dt,
        de_dt: o.de_dt,
        contributors: f.contributors,
        upwash_speed: o.upwash_speed,
    }
}

/// The wake node in the event loop: its endpoints, logic and counters.
struct WakeNode {
    inputs: PoseInputs,
    pubs: BTreeMap<String, Publisher<WakeField>>,
    logic: WakeLogic,
    schedule: PublishSchedule<WallTime>,
    clock: NodeClock,
    /// Freshness is logged once per control period.
    period: Duration,
    last_freshness: MonoTime,
    latency: LatencyWindow,
    /// pose received by RustDDS → this thread runs again
    recv_to_woke: LatencyWindow,
    published: u64,
    /// `/tf`: world → model, the frame the wake fields are in.
    tf: ros_io::tf::TfBroadcaster,
    /// When world → model was last sent (it is sent at most [`MODEL_TF_PERIOD`] apart).
    last_tf: Option<MonoTime>,
    /// Last, so the endpoints above are dropped before it: an endpoint dropped after its
    /// participant logs a RustDDS ERROR as it is removed (a clean stop looked like a failure).
    node: RosNode,
}

/// world → model goes out at 20 Hz at most: TF interpolates between, and the frame moves
/// at the flock's speed (≤ 1 m/s), 5 cm between two transforms.
const MODEL_TF_PERIOD: Duration = Duration::from_millis(50);

impl WakeNode {
    /// Broadcasts world → model at `now` when it is due.
    fn send_model_frame(&mut self, now: WallTime) {
        let mono = self.clock.mono();
        if self
            .last_tf
            .is_some_and(|t| mono.since(t) < MODEL_TF_PERIOD)
        {
            return;
        }
        self.last_tf = Some(mono);
        let view = self.logic.view();
        let f = ros_io::tf::model_frame(view.lab_frame(), view.frame_motion(), now);
        if let Err(e) = self.tf.send(&[f]) {
            tracing::debug!("world -> model publish: {e}");
        }
    }
}

impl NodeLoop for WakeNode {
    type Error = anyhow::Error;

    fn discover(&mut self, _now: WallTime) -> anyhow::Result<bool> {
        let known = self.inputs.len();
        self.inputs.discover(&mut self.node)?;
        Ok(self.inputs.len() != known)
    }

    fn cycle(&mut self, woken: &Woken, now: WallTime) -> anyhow::Result<()> {
        // the loop reads the clock right after waking: the thread runs again
        let woke = now;
        let mono = self.clock.mono();
        if mono.since(self.last_freshness) >= self.period {
            self.last_freshness = mono;
            self.logic.update_freshness(now);
        }
        if let Some(m) = self.inputs.drain_frame() {
            self.logic.on_frame_motion(m);
        }
        self.send_model_frame(now);
        let arrivals = match woken {
            Woken::Keys(keys) => self.inputs.drain_keys(keys, now),
            Woken::All => self.inputs.drain_timed(now),
        };
        for a in arrivals {
            self.recv_to_woke.push_s(woke - a.recv);
            if self
                .logic
                .on_pose_msg(&a.id, a.stamp, a.pose, Some(&a.publisher), now)
                == PoseVerdict::Accepted
            {
                self.schedule.on_input(&a.id, a.recv);
            }
        }
        for (id, arrival) in self.schedule.due(now) {
            let Some(o) = self.logic.field_for(&id, now) else {
                continue;
            };
            if !self.pubs.contains_key(&o.id) {
                let topic = format!("/{}/wake", o.id);
                let p = self
                    .node
                    .publisher::<WakeField>(&topic, &qos::reliable(10))?;
                self.pubs.insert(o.id.clone(), p);
            }
            if let Some(p) = self.pubs.get(&o.id) {
                match p.publish(wake_msg(&o, now)) {
                    Ok(()) => {
                        self.published += 1;
                        self.latency.push_s(self.clock.wall() - arrival);
                    }
                    Err(e) => tracing::warn!(drone = %o.id, error = %e, "wake publish failed"),
                }
            }
        }
        Ok(())
    }

    fn next_due(&self, _now: MonoTime) -> Option<MonoTime> {
        self.schedule.next_due().map(|t| self.clock.mono_at(t))
    }

    fn transport_alive(&self) -> bool {
        self.node.transport_alive()
    }

    fn report(&mut self, now: WallTime) {
        let s = self.logic.view().stats();
        let lat = self.latency.take_summary();
        let rw = self.recv_to_woke.take_summary();
        tracing::info!(
            fresh = ?self.logic.view().fresh_ids(now),
            accepted = s.accepted,
            non_finite = s.non_finite,
            duplicate = s.duplicate,
            out_of_order = s.out_of_order,
            published = self.published,
            held_by_rate_cap = self.schedule.held(),
            pose_to_wake_p50_us = lat.map(|l| l.p50_us.round()),
            pose_to_wake_p99_us = lat.map(|l| l.p99_us.round()),
            pose_to_wake_max_us = lat.map(|l| l.max_us.round()),
            recv_to_woke_p50_us = rw.map(|l| l.p50_us.round()),
            recv_to_woke_p99_us = rw.map(|l| l.p99_us.round()),
            "wake_sim_node stats"
        );
    }
}

/// Runs the wake node until `stop` or `duration`.
///
/// Event-driven: the thread sleeps until a pose arrives; a drone's field is computed (from the
/// newest poses of all) and published as soon as a new pose of that drone is in, at most
/// `rate_hz` × [`RATE_HEADROOM`] per drone on average ([`PublishSchedule`], bursts of
/// [`PUBLISH_BURST`]): a pose burst (say, a mocap hiccup delivering ten at once) gives one
/// field, and a faster stream is held to the cap, each held drone published when its cap
/// allows.
pub(crate) fn run_loop(
    logic: WakeLogic,
    fleet_ids: Vec<String>,
    discover: bool,
    fleet: &fleet::FleetFile,
    duration: Option<Duration>,
    stop: &std::sync::atomic::AtomicBool,
) -> anyhow::Result<()> {
    use anyhow::Context as _;

    let ids = fleet_ids.clone();
    let rate_hz = fleet.fleet.rate_hz;
    let pose = fleet.fleet.pose_settings();
    let use_sim_time = ros_io::clock::use_sim_time(fleet, "/", "wake_sim");
    let (node, (mut inputs, pubs, tf)) = build_node("/", "wake_sim", move |node| {
        let inputs = PoseInputs::new(node, ids.iter().map(String::as_str), discover, &pose)?;
        let tf = ros_io::tf::TfBroadcaster::new(node)?;
        let mut pubs: BTreeMap<String, Publisher<WakeField>> = BTreeMap::new();
        for id in &ids {
            let p = node.publisher::<WakeField>(&format!("/{id}/wake"), &qos::reliable(10))?;
            pubs.insert(id.clone(), p);
        }
        Ok((inputs, pubs, tf))
    })
    .context("starting the ROS node")?;
    let mut node = node;
    let clock = ros_io::clock::node_clock(&mut node, use_sim_time)?;
    let mut waiter = Waiter::new()?;
    inputs.attach(&waiter, None)?;
    tracing::info!(
        node = %node.fully_qualified_name(),
        domain_id = node.domain_id(),
        rate_hz,
        drones = ?fleet_ids,
        discovery = inputs.discovers(),
        "wake_sim_node running (event-driven: a field per new pose of each drone, capped near rate_hz)"
    );
    let mut w = WakeNode {
        node,
        inputs,
        pubs,
        logic,
        schedule: PublishSchedule::new(rate_hz * RATE_HEADROOM, PUBLISH_BURST),
        clock: clock.clone(),
        period: Duration::from_secs_f64(1.0 / rate_hz.max(1e-3)),
        last_freshness: clock.mono(),
        latency: LatencyWindow::default(),
        recv_to_woke: LatencyWindow::default(),
        published: 0,
        tf,
        last_tf: None,
    };
    // Endpoints exist: a later exit is not a start-up stall (see `anseroids launch`).
    let cfg = LoopConfig::new(
        format!("READY wake_sim drones={}", fleet_ids.len()),
        duration,
        discover,
    );
    let end = event_loop::run(
        &mut w,
        &clock,
        |deadline| waiter.wait_until(deadline).context("waiting for poses"),
        &cfg,
        stop,
    )?;
    if end == LoopEnd::TransportDead {
        ros_io::exit_transport_dead("wake_sim_node");
    }
    tracing::info!("wake_sim_node stopping");
    Ok(())
}
