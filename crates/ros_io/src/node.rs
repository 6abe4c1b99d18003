//! [`RosNode`]: a ROS node with its discovery spinner on the process's DDS participant (its
//! own, or one shared by every node of a composed process: [`share_one_participant`]), and
//! [`RosNode::build`], the guarded start-up that survives the RustDDS discovery deadlock.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use futures::FutureExt as _;
use msg::builtin_interfaces::msg::Time;
use ros2_client::{MessageTypeName, Name, NodeName};

use crate::domain::{domain_id_from_env, MAX_DOMAIN_ID};
use crate::error::create_err;
use crate::{RosError, EXIT_STARTUP_STALLED};

/// The start-up of a node process: [`RosNode::build`] on `ROS_DOMAIN_ID` with the default
/// [`StallGuard`]. `setup` must only create endpoints (it may run more than once). When every
/// attempt stalled, the process exits with [`EXIT_STARTUP_STALLED`] — nothing has been
/// published or commanded yet — so `anseroids launch` starts it again.
pub fn build_node<T, F>(namespace: &str, name: &str, setup: F) -> Result<(RosNode, T), RosError>
where
    T: Send + 'static,
    F: Fn(&mut RosNode) -> Result<T, RosError> + Send + Sync + 'static,
{
    let domain = domain_id_from_env()?;
    match RosNode::build(domain, namespace, name, StallGuard::default(), setup) {
        Err(e @ RosError::Stalled { .. }) => {
            tracing::error!("{e}; exiting with code {EXIT_STARTUP_STALLED}");
            std::process::exit(EXIT_STARTUP_STALLED);
        }
        built => built,
    }
}

/// Set by [`share_one_participant`]: every node of this process joins one DDS participant.
static COMPOSED: AtomicBool = AtomicBool::new(false);
/// The participant the nodes of a composed process share, created by the first of them.
static SHARED: Mutex<Option<SharedParticipant>> = Mutex::new(None);
/// Held while a node of a composed process creates its participant share and endpoints:
/// endpoint creation on two threads at once is one way into the RustDDS discovery deadlock
/// (see [`RosNode::build`]).
static BUILD: Mutex<()> = Mutex::new(());

struct SharedParticipant {
    domain_id: u16,
    context: ros2_client::Context,
    dds_tids: Vec<u32>,
}

/// ROS 2 composition: from now on every [`RosNode`] of this process is a node of one DDS
/// participant (as every node of an rclcpp component container shares its context) instead
/// of bringing its own. Call it before the first node is created. Each node keeps its own
/// name, topics, parameters and spinner; their endpoints are created one node at a time, and a
/// start-up stall then ends the whole process with [`EXIT_STARTUP_STALLED`] (a fresh
/// participant for one node would leave the others on the stalled one).
pub fn share_one_participant() {
    COMPOSED.store(true, Ordering::SeqCst);
}

/// True once [`share_one_participant`] was called.
pub fn composed() -> bool {
    COMPOSED.load(Ordering::SeqCst)
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    // a node thread that panicked while holding it left nothing half-done that matters here
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A fresh DDS participant on `domain_id` and the RustDDS threads it started.
fn new_participant(domain_id: u16) -> Result<(ros2_client::Context, Vec<u32>), RosError> {
    let before = dds_threads();
    let context =
        ros2_client::Context::with_options(ros2_client::ContextOptions::new().domain_id(domain_id))
            .map_err(|e| {
                create_err(format!("DDS participant on domain {domain_id}"))(e.to_string())
            })?;
    let dds_tids: Vec<u32> = dds_threads().difference(&before).copied().collect();
    crate::stats::start_reporter();
    Ok((context, dds_tids))
}

/// This process's participant on `domain_id`: the shared one in a composed process (created
/// by its first node), else a fresh one.
fn participant(domain_id: u16) -> Result<(ros2_client::Context, Vec<u32>), RosError> {
    if !composed() {
        return new_participant(domain_id);
    }
    let mut shared = lock(&SHARED);
    match shared.as_ref() {
        Some(p) if p.domain_id == domain_id => Ok((p.context.clone(), p.dds_tids.clone())),
        Some(p) => Err(
            create_err(format!("DDS participant on domain {domain_id}"))(format!(
                "this composed process shares one participant, on domain {}",
                p.domain_id
            )),
        ),
        None => {
            let (context, dds_tids) = new_participant(domain_id)?;
            *shared = Some(SharedParticipant {
                domain_id,
                context: context.clone(),
                dds_tids: dds_tids.clone(),
            });
            Ok((context, dds_tids))
        }
    }
}

/// A ROS 2 node with its discovery spinner running on a background thread.
pub struct RosNode {
    // Declared before `context` so the node is dropped first: its drop signals the spinner
    // to stop (signalling it a second time would log an error), and the spinner thread then
    // ends by itself; its handle is only kept to show the thread belongs to this node.
    pub(crate) node: ros2_client::Node,
    _spinner: JoinHandle<()>,
    /// The process's one DDS participant; graph discovery reads it ([`RosNode::discovered_writers`]).
    pub(crate) context: ros2_client::Context,
    domain_id: u16,
    /// Steps of start-up completed (participant, node, spinner, every endpoint), for
    /// [`RosNode::build`] to tell a stalled creation from a slow one.
    progress: Arc<AtomicU64>,
    /// Kernel thread ids of the participant's RustDDS threads (see [`RosNode::transport_alive`]).
    dds_tids: Vec<u32>,
    /// Request/reply mapping of the clients and servers it creates.
    pub(crate) service_style: crate::ServiceStyle,
    /// Its namespace and name after `--ros-args`; topic and service names resolve against it.
    identity: crate::ros_args::NodeIdentity,
}

/// Thread ids of this process's RustDDS threads (named `RustDDS …`; the kernel keeps 15 bytes
/// of a thread name).
fn dds_threads() -> std::collections::BTreeSet<u32> {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return Default::default();
    };
    tasks
        .filter_map(Result::ok)
        .filter_map(|t| {
            let tid = t.file_name().to_str()?.parse::<u32>().ok()?;
            let comm = std::fs::read_to_string(t.path().join("comm")).ok()?;
            comm.starts_with("RustDDS").then_some(tid)
        })
        .collect()
}

/// How [`RosNode::build`] guards the creation of a node's endpoints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StallGuard {
    /// A creation step (participant, node, one endpoint) that has not returned after this long
    /// is taken as stalled. Normal steps take milliseconds even on a loaded host.
    pub stall: Duration,
    /// Attempts in all, each on a fresh DDS participant.
    pub attempts: usize,
}

impl Default for StallGuard {
    fn default() -> Self {
        Self {
            stall: Duration::from_secs(3),
            attempts: 3,
        }
    }
}

/// Bound on the spinner creating its own readers at start-up.
const SPINNER_START: Duration = Duration::from_secs(10);

/// The node a program creates as `namespace`/`name`, renamed by the process's `--ros-args`
/// (`__ns`, `__node`).
fn node_name(namespace: &str, name: &str) -> Result<NodeName, RosError> {
    let id = crate::ros_args::process_args().identity(namespace, name);
    NodeName::new(&id.namespace, &id.name).map_err(|e| RosError::BadName {
        name: id.fully_qualified(),
        reason: e.to_string(),
    })
}

impl RosNode {
    /// Creates node `name` in `namespace` (e.g. `"/cf1"`, or `"/"` for none) on the domain
    /// given by `ROS_DOMAIN_ID`, and starts its spinner.
    pub fn new(namespace: &str, name: &str) -> Result<Self, RosError> {
        Self::with_domain(domain_id_from_env()?, namespace, name)
    }

    /// Like [`RosNode::new`] with an explicit domain id (0..=232).
    pub fn with_domain(domain_id: u16, namespace: &str, name: &str) -> Result<Self, RosError> {
        let node_name = node_name(namespace, name)?;
        Self::start(domain_id, node_name, Arc::new(AtomicU64::new(0)))
    }

    fn start(
        domain_id: u16,
        node_name: NodeName,
        progress: Arc<AtomicU64>,
    ) -> Result<Self, RosError> {
        if domain_id > MAX_DOMAIN_ID {
            return Err(RosError::BadDomainId {
                value: domain_id.to_string(),
            });
        }
        let step = || progress.fetch_add(1, Ordering::SeqCst);
        let fq = node_name.fully_qualified_name();
        let identity = crate::ros_args::NodeIdentity {
            namespace: node_name.namespace().to_owned(),
            name: node_name.base_name().to_owned(),
        };
        let (context, dds_tids) = participant(domain_id)?;
        step();
        let mut node = context
            .new_node(node_name, crate::parameters::node_options(&identity))
            .map_err(|e| create_err(format!("node {fq}"))(e.to_string()))?;
        step();
        crate::rosout::offer(&node);
        let spinner = node
            .spinner()
            .map_err(|e| create_err("spinner")(e.to_string()))?;
        step();
        // The spinner creates two readers of its own on its first poll. Endpoint creation on
        // two threads at once is one way into the RustDDS discovery deadlock (see
        // `RosNode::build`), so the caller's endpoints wait until the spinner's exist.
        let (init_tx, init_rx) = std::sync::mpsc::sync_channel::<()>(1);
        let spin_fq = fq.clone();
        let handle = std::thread::Builder::new()
            .name(format!("ros-spin{}", fq.replace('/', "-")))
            .spawn(move || {
                let mut spin = std::pin::pin!(spinner.spin());
                let mut init_tx = Some(init_tx);
                let run = futures::future::poll_fn(|cx| {
                    let poll = std::future::Future::poll(spin.as_mut(), cx);
                    if let Some(tx) = init_tx.take() {
                        let _ = tx.send(());
                    }
                    poll
                });
                if let Err(e) = futures::executor::block_on(run) {
                    tracing::error!(node = %spin_fq, error = %e, "ROS spinner stopped with an error");
                }
            })
            .map_err(|e| RosError::Spinner(e.to_string()))?;
        if init_rx.recv_timeout(SPINNER_START).is_err() {
            // The spinner is stuck in RustDDS; dropping the node and participant could block on
            // the same locks, so they are leaked with it.
            std::mem::forget(node);
            std::mem::forget(context);
            return Err(RosError::Timeout(
                SPINNER_START,
                format!("the spinner of {fq}"),
            ));
        }
        step();
        tracing::info!(node = %fq, domain_id, "ROS node started");
        Ok(Self {
            node,
            _spinner: handle,
            context,
            domain_id,
            progress,
            dds_tids,
            service_style: crate::ServiceStyle::default(),
            identity,
        })
    }

    /// False once a thread of this node's DDS participant (RustDDS's event loop or discovery
    /// thread) has ended: the process then runs on with dead messaging, publishing and hearing
    /// nothing. RustDDS 0.15.1 ends both threads on any `poll` error, and `epoll_wait` returns
    /// `EINTR` to every thread of a process resumed after SIGSTOP (signal(7)); see docs/faults.md.
    /// Linux only (reads `/proc/self/task`); elsewhere always true. Costs one `stat`
    /// per thread.
    pub fn transport_alive(&self) -> bool {
        self.dds_tids
            .iter()
            .all(|tid| std::path::Path::new(&format!("/proc/self/task/{tid}")).exists())
    }

    /// How many DDS threads [`RosNode::transport_alive`] watches (0: unknown on this system).
    pub fn transport_threads(&self) -> usize {
        self.dds_tids.len()
    }

    /// Creates node `name` in `namespace` on `domain_id` and runs `setup` on it (create the
    /// endpoints there), guarded against a RustDDS deadlock: on a fresh DDS participant again
    /// if a creation step stalls for `guard.stall`, at most `guard.attempts` times.
    ///
    /// The deadlock (RustDDS 0.15): the discovery thread handles a new local endpoint in
    /// `Discovery::add_local_reader`/`add_local_writer` holding the discovery-DB *read* guard
    /// while it sends one notification per endpoint already on that topic into a 32-slot
    /// channel that only the participant event loop drains. In a discovery burst that channel
    /// is full; the next endpoint creation (`create_datawriter`/`create_datareader`) then waits
    /// for the DB *write* lock, std's RwLock queues the event loop's next *read* behind that
    /// waiting writer, and none of the three threads ever moves again (no CPU, and the caller,
    /// blocked in the lock, never sees a signal). Nothing outside RustDDS can release it, so
    /// the stalled attempt is abandoned: its threads stay blocked and its participant stays
    /// silent until the peers' lease on it runs out. `setup` must therefore only create
    /// endpoints and report progress: it may run more than once.
    pub fn build<T, F>(
        domain_id: u16,
        namespace: &str,
        name: &str,
        guard: StallGuard,
        setup: F,
    ) -> Result<(RosNode, T), RosError>
    where
        T: Send + 'static,
        F: Fn(&mut RosNode) -> Result<T, RosError> + Send + Sync + 'static,
    {
        let node_name = node_name(namespace, name)?;
        let fq = node_name.fully_qualified_name();
        let setup = Arc::new(setup);
        // the shared participant of a composed process cannot be swapped for one node
        let attempts = if composed() { 1 } else { guard.attempts.max(1) };
        for attempt in 1..=attempts {
            let progress = Arc::new(AtomicU64::new(0));
            // Waiting for another node of a composed process to finish its endpoints is not a
            // stall: the clock starts when this node's turn comes.
            let turn = Arc::new(AtomicBool::new(false));
            let (tx, rx) = std::sync::mpsc::channel();
            let (setup, nn, p) = (Arc::clone(&setup), node_name.clone(), Arc::clone(&progress));
            let my_turn = Arc::clone(&turn);
            let span = tracing::Span::current();
            std::thread::Builder::new()
                .name("ros-setup".into())
                .spawn(move || {
                    let _span = span.enter();
                    let _one_at_a_time = composed().then(|| lock(&BUILD));
                    my_turn.store(true, Ordering::SeqCst);
                    let built = RosNode::start(domain_id, nn, p).and_then(|mut node| {
                        let t = setup(&mut node)?;
                        Ok((node, t))
                    });
                    // The receiver is gone if this attempt was given up as stalled.
                    let _ = tx.send(built);
                })
                .map_err(|e| RosError::Spinner(e.to_string()))?;
            let (mut seen, mut since) = (progress.load(Ordering::SeqCst), Instant::now());
            loop {
                match rx.recv_timeout(Duration::from_millis(50)) {
                    Ok(built) => return built,
                    Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                        return Err(create_err(format!("node {fq}"))(
                            "the setup thread ended without a result (panic)".into(),
                        ))
                    }
                    Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
                }
                let now = progress.load(Ordering::SeqCst);
                if now != seen || !turn.load(Ordering::SeqCst) {
                    (seen, since) = (now, Instant::now());
                } else if since.elapsed() >= guard.stall {
                    tracing::warn!(
                        node = %fq,
                        attempt,
                        attempts,
                        steps = now,
                        "DDS endpoint creation stalled (RustDDS discovery deadlock); abandoning \
                         this participant and starting over on a fresh one"
                    );
                    break;
                }
            }
        }
        Err(RosError::Stalled { node: fq, attempts })
    }

    /// Another node on this node's participant, created as a step of this node's start-up
    /// (its steps count as this node's progress for the [`StallGuard`]): the hidden node of a
    /// composed process's pose view.
    pub(crate) fn sibling(&self, namespace: &str, name: &str) -> Result<RosNode, RosError> {
        Self::start(
            self.domain_id,
            node_name(namespace, name)?,
            Arc::clone(&self.progress),
        )
    }

    /// Counts one completed creation step (see [`RosNode::build`]).
    pub(crate) fn step(&self) {
        self.progress.fetch_add(1, Ordering::SeqCst);
    }

    /// DDS domain id this node lives on.
    pub fn domain_id(&self) -> u16 {
        self.domain_id
    }

    /// Fully qualified node name, e.g. `/cf1/anseroid`.
    pub fn fully_qualified_name(&self) -> String {
        self.node.fully_qualified_name()
    }

    /// Current ROS time (sim time when the node's `use_sim_time` parameter is set) as a
    /// message stamp, ns since the Unix epoch.
    pub fn now(&self) -> Time {
        Time::from_nanos(self.node.time_now().to_nanos())
    }

    /// The name a topic or service `name` of this node is created on: resolved against its
    /// namespace and remapped by the process's `--ros-args -r` rules.
    pub fn resolve_name(&self, name: &str) -> String {
        crate::ros_args::process_args().remap(&self.identity, name)
    }

    pub(crate) fn topic(
        &mut self,
        topic: &str,
        type_name: MessageTypeName,
        qos: &ros2_client::QosProfile,
    ) -> Result<ros2_client::dds::rustdds::Topic, RosError> {
        let name = parse_name(&self.resolve_name(topic))?;
        let t = self
            .node
            .create_topic(&name, type_name, qos)
            .map_err(|e| create_err(format!("topic {topic}"))(e.to_string()))?;
        self.step();
        Ok(t)
    }
}

/// Retries a wait in short slices until `timeout`. ros2-client's waits check the match tables
/// once and then follow the node's status events, which a busy discovery (dozens of service
/// endpoints) can overflow; a fresh wait re-reads the tables, so a match is never missed.
pub(crate) fn retry_until(
    timeout: Duration,
    mut wait: impl FnMut(Duration) -> Option<()>,
) -> Option<()> {
    let deadline = Instant::now() + timeout;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if wait(left.min(Duration::from_millis(250))).is_some() {
            return Some(());
        }
        if left.is_zero() {
            return None;
        }
    }
}

/// Parses a topic/service name; `~` (private) names are not supported by ros2-client.
pub(crate) fn parse_name(name: &str) -> Result<Name, RosError> {
    if name.starts_with('~') {
        return Err(RosError::BadName {
            name: name.to_string(),
            reason: "private (~) names are not supported; use a relative name".into(),
        });
    }
    Name::parse(name).map_err(|e| RosError::BadName {
        name: name.to_string(),
        reason: e.to_string(),
    })
}

/// Runs `fut` on this thread until it completes or `timeout` passes (`None` then).
pub(crate) fn block_on_timeout<F: std::future::Future>(
    fut: F,
    timeout: Duration,
) -> Option<F::Output> {
    let (tx, rx) = futures::channel::oneshot::channel::<()>();
    // A sleeper thread is the simplest timer that works with any executor.
    let _sleeper = std::thread::spawn(move || {
        std::thread::sleep(timeout);
        let _ = tx.send(());
    });
    let fut = std::pin::pin!(fut.fuse());
    match futures::executor::block_on(futures::future::select(fut, rx)) {
        futures::future::Either::Left((out, _)) => Some(out),
        futures::future::Either::Right(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn private_and_malformed_names_are_rejected() {
        assert!(matches!(
            parse_name("~/pose"),
            Err(RosError::BadName { .. })
        ));
        assert!(matches!(
            parse_name("/cf1//pose"),
            Err(RosError::BadName { .. })
        ));
        assert!(matches!(parse_name("/cf1/"), Err(RosError::BadName { .. })));
        assert_eq!(
            parse_name("/cf1/pose")
                .map(|n| n.to_string())
                .ok()
                .as_deref(),
            Some("/cf1/pose")
        );
        assert_eq!(
            parse_name("pose").map(|n| n.is_absolute()).ok(),
            Some(false)
        );
    }

    #[test]
    fn timeout_helper_returns_none_after_timeout_and_value_when_ready() {
        let t0 = Instant::now();
        assert!(
            block_on_timeout(futures::future::pending::<()>(), Duration::from_millis(50)).is_none()
        );
        assert!(t0.elapsed() >= Duration::from_millis(50));
        assert_eq!(
            block_on_timeout(async { 7 }, Duration::from_secs(5)),
            Some(7)
        );
    }
}
