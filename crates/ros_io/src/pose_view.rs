//! One pose view per composed process: the process subscribes to each pose topic once (or to
//! `/poses` once) and hands every pose, in memory, to each of its nodes that reads poses (the
//! wake node and the controllers), as rclcpp's intra-process communication hands a message to
//! the subscriptions of one process.
//!
//! Why: RustDDS's participant event loop hands each received sample to every matching reader
//! of the participant, one socketpair wake-up each. A composed process of N controllers and
//! the wake node, each with its own reader per drone, took N × (N + 1) samples per control
//! period on that one thread; with the view it takes N (one `/poses` array with motion
//! capture). The view is a hidden ROS node (`/_pose_view`, hidden by ROS's leading-underscore
//! rule) with its own thread; other processes and the recorder still get every pose over DDS.
//!
//! Each node keeps its own [`PoseInputs`](crate::PoseInputs) API, name, topics and
//! parameters: only where its poses come from changes. What each node receives is what its
//! own readers would have received: the same poses, in order per drone, at most
//! [`KEEP_LAST`] per drone waiting (the readers' `sensor_data(10)` depth), the newest model
//! frame, the same frame-id check (logged once per process instead of once per node), and the
//! drones that appear later (discovered once, for every node that discovers).

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use fleet::{FrameMotion, PoseSourceSettings};
use ros2_client::dds::rustdds::mio1;
use timebase::WallTime;

use crate::pose_inputs::{DdsPoses, PoseArrival};
use crate::{RosError, RosNode, Waiter, POSE_WAIT_KEY};

/// Poses held per drone and node until the node drains them; older ones are dropped, as a
/// `KEEP_LAST(10)` reader drops them.
pub const KEEP_LAST: usize = 10;

/// Name of the view's hidden ROS node (namespace `/`).
pub const VIEW_NODE_NAME: &str = "_pose_view";

/// Waiter key of the view's own wake-up (a node asked for more drones).
const REQUEST_KEY: usize = 0;
/// The view drains every subscription at least this often (a registration made while data
/// was waiting signals nothing).
const MAX_SLEEP: Duration = Duration::from_millis(100);

/// The process's view, once made: its settings and its hub.
static VIEW: Mutex<Option<(PoseSourceSettings, Arc<Hub>)>> = Mutex::new(None);

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // a thread that panicked while holding it left nothing half-done that matters here
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// What wakes a node's waiter.
#[derive(Debug, Clone, PartialEq, Eq)]
enum WakeOn {
    /// Every pose (the wake node).
    All,
    /// Only this drone's pose, while `on` (a controller; see `PoseInputs::set_wake_on_own`).
    Only { id: String, on: bool },
}

/// One node's share of the view.
struct SlotState {
    /// Drones this node takes (with `discover`, every drone the view takes joins it).
    ids: BTreeSet<String>,
    discover: bool,
    /// Received, not drained yet, per drone, oldest first.
    pending: BTreeMap<String, VecDeque<PoseArrival>>,
    /// The newest model frame not drained yet.
    frame: Option<FrameMotion>,
    wake: Option<(mio1::Waker, WakeOn)>,
}

impl SlotState {
    fn takes(&mut self, id: &str) -> bool {
        if self.ids.contains(id) {
            return true;
        }
        if self.discover {
            self.ids.insert(id.to_string());
        }
        self.discover
    }

    /// Whether a pose of `id` wakes this node now.
    fn wakes_for(&self, id: &str) -> bool {
        match &self.wake {
            Some((_, WakeOn::All)) => true,
            Some((_, WakeOn::Only { id: own, on })) => *on && own == id,
            None => false,
        }
    }

    fn wake(&self) {
        if let Some((w, _)) = &self.wake {
            if let Err(e) = w.wake() {
                tracing::warn!(error = %e, "pose view: waking a node failed");
            }
        }
    }
}

type Slot = Mutex<SlotState>;

/// What the view and its nodes share.
struct Hub {
    slots: Mutex<Vec<Arc<Slot>>>,
    /// Drones some node asked for that the view has not subscribed yet, and whether a node
    /// asked for discovery.
    requests: Mutex<(BTreeSet<String>, bool)>,
    /// Wakes the view's thread when `requests` changed.
    view_waker: mio1::Waker,
}

impl Hub {
    /// Hands `arrivals` (drained in order per drone) and the newest `frame` to every node that
    /// takes them, waking those whose wake rule a pose meets.
    fn fan_out(&self, arrivals: &[PoseArrival], frame: Option<FrameMotion>) {
        let slots: Vec<Arc<Slot>> = lock(&self.slots).clone();
        for slot in slots {
            let mut s = lock(&slot);
            if let Some(f) = frame {
                s.frame = Some(f);
            }
            let mut wake = false;
            for a in arrivals {
                if !s.takes(&a.id) {
                    continue;
                }
                wake |= s.wakes_for(&a.id);
                let q = s.pending.entry(a.id.clone()).or_default();
                if q.len() >= KEEP_LAST {
                    q.pop_front();
                }
                q.push_back(a.clone());
            }
            if wake {
                s.wake();
            }
        }
    }

    fn request(&self, ids: &BTreeSet<String>, discover: bool) {
        let mut r = lock(&self.requests);
        r.0.extend(ids.iter().cloned());
        r.1 |= discover;
        drop(r);
        if let Err(e) = self.view_waker.wake() {
            tracing::warn!(error = %e, "pose view: waking the view failed");
        }
    }
}

/// A node's poses from the process's view (the in-memory side of [`crate::PoseInputs`]).
pub(crate) struct Feed {
    slot: Arc<Slot>,
}

impl Feed {
    /// The feed of a node of a composed process that reads `ids` (and with `discover` every
    /// drone found later) from `pose`: the process's view, made on first use with `node`'s
    /// participant and start-up guard; `None` if the view reads another source or frame (this
    /// node then subscribes on its own).
    pub(crate) fn join<'a>(
        node: &mut RosNode,
        ids: impl IntoIterator<Item = &'a str>,
        discover: bool,
        pose: &PoseSourceSettings,
    ) -> Result<Option<Self>, RosError> {
        let ids: BTreeSet<String> = ids.into_iter().map(str::to_string).collect();
        let mut view = lock(&VIEW);
        let hub = match view.as_ref() {
            Some((settings, hub)) if settings == pose => Arc::clone(hub),
            Some((settings, _)) => {
                tracing::warn!(
                    view = ?settings,
                    node = ?pose,
                    "this node reads poses from another source or frame than the process's \
                     pose view: it subscribes on its own"
                );
                return Ok(None);
            }
            None => {
                let hub = start(node, &ids, discover, pose)?;
                *view = Some((pose.clone(), Arc::clone(&hub)));
                hub
            }
        };
        drop(view);
        let slot = Arc::new(Mutex::new(SlotState {
            ids: ids.clone(),
            discover,
            pending: BTreeMap::new(),
            frame: None,
            wake: None,
        }));
        lock(&hub.slots).push(Arc::clone(&slot));
        hub.request(&ids, discover);
        Ok(Some(Self { slot }))
    }

    /// Wakes `waiter` with [`POSE_WAIT_KEY`] on every pose, or with `only` on that drone's
    /// (while [`Feed::set_wake_on_own`] leaves it on). Poses already waiting wake it at once.
    pub(crate) fn attach(&self, waiter: &Waiter, only: Option<&str>) -> Result<(), RosError> {
        let waker = waiter.registrar().waker(POSE_WAIT_KEY)?;
        let mut s = lock(&self.slot);
        let rule = match only {
            Some(id) => WakeOn::Only {
                id: id.to_string(),
                on: true,
            },
            None => WakeOn::All,
        };
        s.wake = Some((waker, rule));
        let waiting = s.pending.keys().any(|id| s.wakes_for(id));
        if waiting {
            s.wake();
        }
        Ok(())
    }

    /// Whether the own drone's pose wakes the waiter (see `PoseInputs::set_wake_on_own`); an
    /// own pose already waiting wakes it at once when turned on.
    pub(crate) fn set_wake_on_own(&self, on: bool) {
        let mut s = lock(&self.slot);
        let own = match &mut s.wake {
            Some((_, WakeOn::Only { id, on: now })) if *now != on => {
                *now = on;
                id.clone()
            }
            _ => return,
        };
        if on && s.pending.get(&own).is_some_and(|q| !q.is_empty()) {
            s.wake();
        }
    }

    pub(crate) fn discovers(&self) -> bool {
        lock(&self.slot).discover
    }

    pub(crate) fn ids(&self) -> Vec<String> {
        lock(&self.slot).ids.iter().cloned().collect()
    }

    pub(crate) fn drain_frame(&self) -> Option<FrameMotion> {
        lock(&self.slot).frame.take()
    }

    pub(crate) fn drain_where(&self, pick: impl Fn(&str) -> bool) -> Vec<PoseArrival> {
        let mut s = lock(&self.slot);
        let mut out = Vec::new();
        for (_, q) in s.pending.iter_mut().filter(|(id, _)| pick(id)) {
            out.extend(q.drain(..));
        }
        out
    }
}

/// Makes the view's hidden node on this process's participant (as part of `node`'s guarded
/// start-up), its subscriptions, and its thread.
fn start(
    node: &mut RosNode,
    ids: &BTreeSet<String>,
    discover: bool,
    pose: &PoseSourceSettings,
) -> Result<Arc<Hub>, RosError> {
    let mut view_node = node.sibling("/", VIEW_NODE_NAME)?;
    let mut inputs = DdsPoses::new(
        &mut view_node,
        ids.iter().map(String::as_str),
        discover,
        pose,
    )?;
    let waiter = Waiter::new()?;
    inputs.attach(&waiter, None)?;
    let hub = Arc::new(Hub {
        slots: Mutex::new(Vec::new()),
        requests: Mutex::new((BTreeSet::new(), false)),
        view_waker: waiter.registrar().waker(REQUEST_KEY)?,
    });
    tracing::info!(
        node = %view_node.fully_qualified_name(),
        source = pose.source.as_str(),
        drones = ids.len(),
        discovery = discover,
        "pose view: this process subscribes to the poses once and hands them to its nodes"
    );
    let h = Arc::clone(&hub);
    std::thread::Builder::new()
        .name("pose-view".into())
        .spawn(move || run(view_node, inputs, waiter, &h))
        .map_err(|e| RosError::Spinner(e.to_string()))?;
    Ok(hub)
}

/// The view's thread: waits for poses, drains them, hands them out; subscribes the drones
/// nodes ask for and discovers new ones. Ends when the participant's transport died (every
/// node sees that itself and ends) or the waiter fails.
fn run(mut node: RosNode, mut inputs: DdsPoses, mut waiter: Waiter, hub: &Hub) {
    // the process's sim time once its nodes run on /clock (`use_sim_time`)
    let wall = || match node_kit::sim_time::process_sim_clock() {
        Some(c) => node_kit::Clock::wall(&c),
        None => WallTime(
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64()),
        ),
    };
    let mut keys: Option<Vec<usize>> = None;
    loop {
        let pending = std::mem::take(&mut *lock(&hub.requests));
        if let Err(e) = inputs.request(&mut node, &pending.0, pending.1) {
            tracing::warn!(error = %e, "pose view: subscribing a drone failed");
        }
        if let Err(e) = inputs.discover(&mut node) {
            tracing::warn!(error = %e, "pose view: discovery failed");
        }
        let now = wall();
        let frame = inputs.drain_frame();
        let arrivals = match &keys {
            Some(k) => inputs.drain_keys(k, now),
            None => inputs.drain_timed(now),
        };
        if !arrivals.is_empty() || frame.is_some() {
            hub.fan_out(&arrivals, frame);
        }
        if !node.transport_alive() {
            tracing::error!("pose view: the DDS transport ended; the view stops");
            return;
        }
        keys = match waiter.wait_until(Instant::now() + MAX_SLEEP) {
            Ok(k) if k.is_empty() => None,
            Ok(k) => Some(k),
            Err(e) => {
                tracing::error!(error = %e, "pose view: waiting failed; the view stops");
                return;
            }
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet::Pose;

    fn arrival(id: &str, stamp_s: f64) -> PoseArrival {
        PoseArrival {
            id: id.into(),
            stamp: WallTime(stamp_s),
            pose: Ok(Pose {
                x: stamp_s,
                y: 0.0,
                z: 0.5,
                yaw: 0.0,
            }),
            recv: WallTime(stamp_s),
            publisher: "gid".into(),
        }
    }

    /// A hub without a view thread (its own waker on a poll nobody waits on), and a feed of it.
    fn hub_and_poll() -> (Arc<Hub>, mio1::Poll) {
        let poll = mio1::Poll::new().expect("poll");
        let hub = Arc::new(Hub {
            slots: Mutex::new(Vec::new()),
            requests: Mutex::new((BTreeSet::new(), false)),
            view_waker: mio1::Waker::new(poll.registry(), mio1::Token(REQUEST_KEY)).expect("waker"),
        });
        (hub, poll)
    }

    fn feed(hub: &Hub, ids: &[&str], discover: bool) -> Feed {
        let slot = Arc::new(Mutex::new(SlotState {
            ids: ids.iter().map(|s| s.to_string()).collect(),
            discover,
            pending: BTreeMap::new(),
            frame: None,
            wake: None,
        }));
        lock(&hub.slots).push(Arc::clone(&slot));
        Feed { slot }
    }

    /// Keys the waiter reports within `ms` (empty: not woken).
    fn woken(w: &mut Waiter, ms: u64) -> Vec<usize> {
        w.wait_until(Instant::now() + Duration::from_millis(ms))
            .expect("wait")
    }

    #[test]
    fn every_node_gets_every_pose_it_takes_in_order_and_the_newest_frame() {
        let (hub, _poll) = hub_and_poll();
        let wake = feed(&hub, &["cf1", "cf2"], false);
        let ctrl = feed(&hub, &["cf1", "cf2"], false);
        let only_cf1 = feed(&hub, &["cf1"], false);
        let frame = FrameMotion {
            stamp: WallTime(1.0),
            ..FrameMotion::still()
        };
        hub.fan_out(&[arrival("cf1", 1.0), arrival("cf2", 1.0)], Some(frame));
        hub.fan_out(&[arrival("cf1", 2.0), arrival("cf3", 2.0)], None);
        let stamps = |v: Vec<PoseArrival>| {
            v.iter()
                .map(|a| (a.id.clone(), a.stamp.secs()))
                .collect::<Vec<_>>()
        };
        assert_eq!(
            stamps(wake.drain_where(|_| true)),
            [
                ("cf1".into(), 1.0),
                ("cf1".into(), 2.0),
                ("cf2".into(), 1.0)
            ],
            "cf3 is no drone of a node without discovery"
        );
        assert_eq!(
            stamps(ctrl.drain_where(|d| d == "cf2")),
            [("cf2".into(), 1.0)]
        );
        assert_eq!(
            stamps(ctrl.drain_where(|_| true)),
            [("cf1".into(), 1.0), ("cf1".into(), 2.0)],
            "the other drone's poses waited for the next drain"
        );
        assert_eq!(stamps(only_cf1.drain_where(|_| true)).len(), 2);
        assert_eq!(wake.drain_frame(), Some(frame));
        assert_eq!(wake.drain_frame(), None, "a frame is drained once");
        assert_eq!(
            ctrl.drain_frame(),
            Some(frame),
            "each node gets its own copy"
        );
    }

    #[test]
    fn a_discovering_node_takes_new_drones_and_at_most_keep_last_poses_wait() {
        let (hub, _poll) = hub_and_poll();
        let f = feed(&hub, &["cf1"], true);
        let many: Vec<PoseArrival> = (0..25).map(|k| arrival("cf6", f64::from(k))).collect();
        hub.fan_out(&many, None);
        assert_eq!(f.ids(), ["cf1", "cf6"]);
        let got = f.drain_where(|_| true);
        assert_eq!(
            got.len(),
            KEEP_LAST,
            "a KEEP_LAST(10) reader would hold the newest 10"
        );
        assert_eq!(got[0].stamp, WallTime(15.0));
        assert_eq!(got[KEEP_LAST - 1].stamp, WallTime(24.0));
    }

    #[test]
    fn a_controller_wakes_on_its_own_pose_only_and_only_while_it_asks_to() {
        let (hub, _poll) = hub_and_poll();
        let f = feed(&hub, &["cf1", "cf2"], false);
        let mut w = Waiter::new().expect("waiter");
        f.attach(&w, Some("cf1")).expect("attach");
        hub.fan_out(&[arrival("cf2", 1.0)], None);
        assert!(
            woken(&mut w, 50).is_empty(),
            "a neighbour's pose does not wake it"
        );
        hub.fan_out(&[arrival("cf1", 1.0)], None);
        assert_eq!(woken(&mut w, 500), [POSE_WAIT_KEY]);
        f.set_wake_on_own(false);
        hub.fan_out(&[arrival("cf1", 2.0)], None);
        assert!(
            woken(&mut w, 50).is_empty(),
            "off while its wake field streams in"
        );
        f.set_wake_on_own(true);
        assert_eq!(
            woken(&mut w, 500),
            [POSE_WAIT_KEY],
            "turned on with an own pose waiting: woken at once"
        );
        let mut all = Waiter::new().expect("waiter");
        let g = feed(&hub, &["cf1", "cf2"], false);
        g.attach(&all, None).expect("attach");
        hub.fan_out(&[arrival("cf2", 3.0)], None);
        assert_eq!(
            woken(&mut all, 500),
            [POSE_WAIT_KEY],
            "the wake node: every pose"
        );
    }
}
