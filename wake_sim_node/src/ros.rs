//! The only module of this crate that touches ROS: message ↔ logic mapping and the wake node's
//! event-driven loop.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use fleet::geometry::MODEL_FRAME_ID;
use msg::anseroids_msgs::msg::WakeField;
use msg::geometry_msgs::msg::Vector3;
use msg::std_msgs::msg::Header;
use node_kit::fleet_view::PoseVerdict;
use node_kit::latency::LatencyWindow;
use node_kit::pacing::{PublishSchedule, RATE_HEADROOM};
use node_kit::{wait_deadline, Clock, SystemClock, WallTime, MAX_SLEEP};
use ros_io::convert::stamp;
use ros_io::{build_node, qos, PoseInputs, Publisher, Waiter};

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
pub fn wake_msg(o: &WakeOutput, now: f64) -> WakeField {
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

/// Runs the wake node until `stop` or `duration_s`.
///
/// Event-driven: the thread sleeps until a pose arrives; a drone's field is computed (from the
/// newest poses of all) and published as soon as a new pose of that drone is in, at most
/// `rate_hz` × [`RATE_HEADROOM`] per drone on average ([`PublishSchedule`], bursts of
/// [`PUBLISH_BURST`]): a pose burst (say, a mocap hiccup delivering ten at once) gives one
/// field, and a faster stream is held to the cap, each held drone published when its cap
/// allows.
pub(crate) fn run_loop(
    mut logic: WakeLogic,
    fleet_ids: Vec<String>,
    rate_hz: f64,
    discover: bool,
    duration_s: Option<f64>,
    stop: &std::sync::atomic::AtomicBool,
) -> anyhow::Result<()> {
    use anyhow::Context as _;
    use std::sync::atomic::Ordering;

    let ids = fleet_ids.clone();
    let (mut node, (mut inputs, mut pubs)) = build_node("/", "wake_sim", move |node| {
        let inputs = PoseInputs::new(node, ids.iter().map(String::as_str), discover)?;
        let mut pubs: BTreeMap<String, Publisher<WakeField>> = BTreeMap::new();
        for id in &ids {
            let p = node.publisher::<WakeField>(&format!("/{id}/wake"), &qos::reliable(10))?;
            pubs.insert(id.clone(), p);
        }
        Ok((inputs, pubs))
    })
    .context("starting the ROS node")?;
    let mut waiter = Waiter::new()?;
    inputs.attach(&waiter, None)?;
    tracing::info!(
        node = %node.fully_qualified_name(),
        domain_id = node.domain_id(),
        rate_hz,
        drones = ?fleet_ids,
        discovery = discover && inputs.discovers(),
        "wake_sim_node running (event-driven: a field per new pose of each drone, capped near rate_hz)"
    );
    // Endpoints exist: a later exit is not a start-up stall (see `anseroids launch`).
    println!("READY wake_sim drones={}", fleet_ids.len());
    let start = Instant::now();
    let period = Duration::from_secs_f64(1.0 / rate_hz.max(1e-3));
    let mut schedule = PublishSchedule::new(rate_hz * RATE_HEADROOM, PUBLISH_BURST);
    let mut latency = LatencyWindow::default();
    // pose received by RustDDS → this thread runs again
    let mut recv_to_woke = LatencyWindow::default();
    let clock = SystemClock::new();
    let now_s = || clock.wall().secs();
    let mut woke_s = now_s();
    let mut published: u64 = 0;
    let mut last_freshness = Instant::now();
    let mut last_report = Instant::now();
    // Everything is drained first, after a timeout and after discovery; otherwise only the
    // subscriptions the wake-up names.
    let mut woken: Option<Vec<usize>> = None;
    let mut last_full_drain = Instant::now();
    loop {
        if stop.load(Ordering::SeqCst)
            || duration_s.is_some_and(|d| start.elapsed().as_secs_f64() >= d)
        {
            break;
        }
        let known = inputs.len();
        inputs.discover(&mut node)?;
        if inputs.len() != known || last_full_drain.elapsed() >= MAX_SLEEP {
            woken = None;
        }
        let now = now_s();
        if last_freshness.elapsed() >= period {
            last_freshness = Instant::now();
            logic.update_freshness(now);
        }
        let arrivals = match woken.take() {
            Some(keys) => inputs.drain_keys(&keys, now),
            None => {
                last_full_drain = Instant::now();
                inputs.drain_timed(now)
            }
        };
        for a in arrivals {
            recv_to_woke.push_s(woke_s - a.recv_s);
            if logic.on_pose_msg(&a.id, a.stamp_s, a.pose, now) == PoseVerdict::Accepted {
                schedule.on_input(&a.id, a.recv_s);
            }
        }
        for (id, arrival_s) in schedule.due(now) {
            let Some(o) = logic.field_for(&id, now) else {
                continue;
            };
            if !pubs.contains_key(&o.id) {
                let p =
                    node.publisher::<WakeField>(&format!("/{}/wake", o.id), &qos::reliable(10))?;
                pubs.insert(o.id.clone(), p);
            }
            if let Some(p) = pubs.get(&o.id) {
                match p.publish(wake_msg(&o, now)) {
                    Ok(()) => {
                        published += 1;
                        latency.push_s(now_s() - arrival_s);
                    }
                    Err(e) => tracing::warn!(drone = %o.id, error = %e, "wake publish failed"),
                }
            }
        }
        if last_report.elapsed() >= Duration::from_secs(10) {
            last_report = Instant::now();
            let s = logic.view().stats();
            let lat = latency.take_summary();
            let rw = recv_to_woke.take_summary();
            tracing::info!(
                fresh = ?logic.view().fresh_ids(now),
                accepted = s.accepted,
                non_finite = s.non_finite,
                duplicate = s.duplicate,
                out_of_order = s.out_of_order,
                published,
                held_by_rate_cap = schedule.held(),
                pose_to_wake_p50_us = lat.map(|l| l.p50_us.round()),
                pose_to_wake_p99_us = lat.map(|l| l.p99_us.round()),
                pose_to_wake_max_us = lat.map(|l| l.max_us.round()),
                recv_to_woke_p50_us = rw.map(|l| l.p50_us.round()),
                recv_to_woke_p99_us = rw.map(|l| l.p99_us.round()),
                "wake_sim_node stats"
            );
        }
        let deadline = wait_deadline(&clock, WallTime(schedule.next_due().unwrap_or(f64::NAN)));
        let keys = waiter.wait_until(deadline).context("waiting for poses")?;
        woke_s = now_s();
        woken = (!keys.is_empty()).then_some(keys);
    }
    tracing::info!("wake_sim_node stopping");
    Ok(())
}
