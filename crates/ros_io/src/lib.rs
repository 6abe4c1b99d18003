//! Thin typed layer over `ros2-client` 0.12 (RustDDS) for the anseroids nodes.
//!
//! This is the only crate (besides the nodes' `ros.rs` modules) that touches `ros2-client`.
//! It adds what ros2-client leaves to the caller:
//! - `ROS_DOMAIN_ID` handling ([`domain_id_from_env`]; ros2-client itself always uses 0),
//! - a background thread running the node's discovery [`ros2_client::Spinner`] (without
//!   it rclpy never sees our node's graph information and `wait_for_*` never resolve),
//! - QoS profiles that interoperate with rclpy ([`qos`]),
//! - typed [`Publisher`]/[`Subscription`]/[`ServiceClient`]/[`ServiceServer`] over the
//!   generated [`anseroids_msgs`] types, with non-blocking receive and bounded waits,
//! - a [`Waiter`] that blocks until any of several subscriptions has data or a deadline
//!   passes, so a node acts on an input as soon as it arrives instead of on a fixed tick,
//! - [`RosNode::build`]: endpoint creation that survives the RustDDS discovery deadlock
//!   (documented there) by starting over on a fresh participant.
//!
//! ```no_run
//! use msg::geometry_msgs::msg::{PoseStamped, Twist};
//! use ros_io::{qos, RosNode};
//! # fn main() -> Result<(), ros_io::RosError> {
//! let mut node = RosNode::new("/cf1", "anseroid")?; // domain from ROS_DOMAIN_ID
//! let poses = node.subscription::<PoseStamped>("pose", &qos::reliable(10))?; // /cf1/pose
//! let cmd = node.publisher::<Twist>("/cf1/cmd_vel", &qos::reliable(10))?;
//! for rx in poses.try_recv_all()? {
//!     let _ = rx.message.pose.position.x;
//! }
//! cmd.publish(Twist::default())?;
//! # Ok(()) }
//! ```

use std::marker::PhantomData;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use futures::FutureExt as _;
use msg::builtin_interfaces::msg::Time;
use msg::{RosMessage, RosService};
use ros2_client::dds::rustdds::mio1;
use ros2_client::{MessageTypeName, Name, NodeName, NodeOptions, ServiceMapping, ServiceTypeName};
use serde::{Deserialize, Serialize};

pub mod convert;
pub mod pose_inputs;
pub mod qos;

pub use pose_inputs::{pose_topic_id, PoseArrival, PoseInputs, POSE_WAIT_KEY};

/// Highest `ROS_DOMAIN_ID` that maps to valid UDP ports under the default RTPS port mapping
/// (same limit rcl enforces on Linux).
pub const MAX_DOMAIN_ID: u16 = 232;

/// Maximum number of samples [`Subscription::try_recv_all`] drains in one call, so a
/// flooding publisher cannot stall a control loop.
pub const MAX_DRAIN: usize = 1024;

/// Errors from the ROS layer.
#[derive(Debug, thiserror::Error)]
pub enum RosError {
    /// `ROS_DOMAIN_ID` is set but is not an integer in 0..=232.
    #[error("ROS_DOMAIN_ID={value:?} is invalid: expected an integer in 0..={MAX_DOMAIN_ID}")]
    BadDomainId {
        /// The offending environment value.
        value: String,
    },
    /// A node, topic or service name was rejected.
    #[error("invalid ROS name {name:?}: {reason}")]
    BadName {
        /// The name as given.
        name: String,
        /// Why it was rejected.
        reason: String,
    },
    /// Creating the DDS participant, node, topic, publisher, subscription or service failed.
    #[error("could not create {what}: {reason}")]
    Create {
        /// What was being created.
        what: String,
        /// Middleware error text.
        reason: String,
    },
    /// Publishing or sending a request/response failed.
    #[error("write on {topic} failed: {reason}")]
    Write {
        /// Topic or service name.
        topic: String,
        /// Middleware error text.
        reason: String,
    },
    /// Reading from a subscription or service failed (other than a bad sample).
    #[error("read on {topic} failed: {reason}")]
    Read {
        /// Topic or service name.
        topic: String,
        /// Middleware error text.
        reason: String,
    },
    /// A bounded wait ended without the awaited event.
    #[error("timed out after {0:?} waiting for {1}")]
    Timeout(Duration, String),
    /// The spinner thread could not be started.
    #[error("could not start the spinner thread: {0}")]
    Spinner(String),
    /// Every attempt of [`RosNode::build`] stalled inside RustDDS while creating endpoints.
    #[error(
        "creating the DDS endpoints of {node} stalled {attempts} times (RustDDS discovery \
         deadlock, see RosNode::build)"
    )]
    Stalled {
        /// Fully qualified node name.
        node: String,
        /// Attempts made, each on a fresh DDS participant.
        attempts: usize,
    },
}

/// Exit code of a node whose start-up stalled inside the middleware (every
/// [`RosNode::build`] attempt stalled, or a start-up watchdog fired) before it published or
/// commanded anything; `anseroids launch` answers it by starting the node again.
pub const EXIT_STARTUP_STALLED: i32 = 6;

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

/// Reads `ROS_DOMAIN_ID` like rcl does: unset or empty means 0, otherwise an integer in
/// 0..=[`MAX_DOMAIN_ID`].
pub fn domain_id_from_env() -> Result<u16, RosError> {
    parse_domain_id(std::env::var("ROS_DOMAIN_ID").ok().as_deref())
}

/// Parses a `ROS_DOMAIN_ID` value (`None` = unset).
pub fn parse_domain_id(value: Option<&str>) -> Result<u16, RosError> {
    let Some(raw) = value else { return Ok(0) };
    let v = raw.trim();
    if v.is_empty() {
        return Ok(0);
    }
    match v.parse::<u16>() {
        Ok(id) if id <= MAX_DOMAIN_ID => Ok(id),
        _ => Err(RosError::BadDomainId {
            value: raw.to_string(),
        }),
    }
}

/// Serde-transparent wrapper so generated messages satisfy `ros2_client::Message`
/// (orphan rule: neither the trait nor the types live in this crate). Same bytes as `T`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Wire<T>(pub T);

impl<T: RosMessage> ros2_client::Message for Wire<T> {}

/// A received message with its DDS metadata.
#[derive(Clone, Debug)]
pub struct Received<T> {
    /// The message.
    pub message: T,
    /// Publisher's source timestamp (wall clock of the sender at publish time, ns since the
    /// Unix epoch as `builtin_interfaces/Time`), when the sender supplied one.
    pub source_time: Option<Time>,
    /// Publisher GID as ROS prints it (hex), to tell publishers apart.
    pub publisher: String,
    /// When RustDDS took the sample off the wire in this process (wall clock, ns since the
    /// Unix epoch), before this node's thread read it; `None` if the middleware gave none.
    pub received_time: Option<Time>,
}

/// A ROS 2 node with its discovery spinner running on a background thread.
pub struct RosNode {
    // Declared before `_context` so the node is dropped first: its drop signals the spinner
    // to stop (signalling it a second time would log an error), and the spinner thread then
    // ends by itself; its handle is only kept to show the thread belongs to this node.
    node: ros2_client::Node,
    _spinner: JoinHandle<()>,
    _context: ros2_client::Context,
    domain_id: u16,
    /// Steps of start-up completed (participant, node, spinner, every endpoint), for
    /// [`RosNode::build`] to tell a stalled creation from a slow one.
    progress: Arc<AtomicU64>,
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

fn node_name(namespace: &str, name: &str) -> Result<NodeName, RosError> {
    let ns = if namespace.is_empty() { "/" } else { namespace };
    NodeName::new(ns, name).map_err(|e| RosError::BadName {
        name: format!("{ns}/{name}"),
        reason: e.to_string(),
    })
}

fn create_err(what: impl Into<String>) -> impl FnOnce(String) -> RosError {
    let what = what.into();
    move |reason| RosError::Create { what, reason }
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
        let context = ros2_client::Context::with_options(
            ros2_client::ContextOptions::new().domain_id(domain_id),
        )
        .map_err(|e| create_err(format!("DDS participant on domain {domain_id}"))(e.to_string()))?;
        step();
        let mut node = context
            .new_node(node_name, NodeOptions::new())
            .map_err(|e| create_err(format!("node {fq}"))(e.to_string()))?;
        step();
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
            _context: context,
            domain_id,
            progress,
        })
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
        let attempts = guard.attempts.max(1);
        for attempt in 1..=attempts {
            let progress = Arc::new(AtomicU64::new(0));
            let (tx, rx) = std::sync::mpsc::channel();
            let (setup, nn, p) = (Arc::clone(&setup), node_name.clone(), Arc::clone(&progress));
            let span = tracing::Span::current();
            std::thread::Builder::new()
                .name("ros-setup".into())
                .spawn(move || {
                    let _span = span.enter();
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
                if now != seen {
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

    /// Counts one completed creation step (see [`RosNode::build`]).
    fn step(&self) {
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

    /// The underlying ros2-client node, for what this wrapper does not cover.
    pub fn inner(&mut self) -> &mut ros2_client::Node {
        &mut self.node
    }

    fn topic(
        &mut self,
        topic: &str,
        type_name: MessageTypeName,
        qos: &ros2_client::QosProfile,
    ) -> Result<ros2_client::dds::rustdds::Topic, RosError> {
        let name = parse_name(topic)?;
        let t = self
            .node
            .create_topic(&name, type_name, qos)
            .map_err(|e| create_err(format!("topic {topic}"))(e.to_string()))?;
        self.step();
        Ok(t)
    }

    /// Publisher of `T` on `topic` (absolute `/cf1/cmd_vel`, or relative to the node
    /// namespace). Use [`qos::reliable`] unless the table in [`qos`] says otherwise.
    pub fn publisher<T: RosMessage>(
        &mut self,
        topic: &str,
        qos: &ros2_client::QosProfile,
    ) -> Result<Publisher<T>, RosError> {
        let t = self.topic(topic, MessageTypeName::new(T::PACKAGE, T::NAME), qos)?;
        let inner = self
            .node
            .create_publisher::<Wire<T>>(&t, Some(qos.clone()))
            .map_err(|e| create_err(format!("publisher {topic}"))(e.to_string()))?;
        self.step();
        Ok(Publisher {
            inner,
            topic: topic.to_string(),
        })
    }

    /// Subscription to `T` on `topic`; see [`RosNode::publisher`] for names and QoS.
    pub fn subscription<T: RosMessage>(
        &mut self,
        topic: &str,
        qos: &ros2_client::QosProfile,
    ) -> Result<Subscription<T>, RosError> {
        let t = self.topic(topic, MessageTypeName::new(T::PACKAGE, T::NAME), qos)?;
        let inner = self
            .node
            .create_subscription::<Wire<T>>(&t, Some(qos.clone()))
            .map_err(|e| create_err(format!("subscription {topic}"))(e.to_string()))?;
        self.step();
        Ok(Subscription {
            inner,
            topic: topic.to_string(),
        })
    }

    /// Client of service `S` at `service` (e.g. `/cf1/takeoff`), with the Fast DDS
    /// ("Enhanced") request/reply mapping that rclpy/rclcpp on Fast DDS use.
    pub fn client<S: RosService>(&mut self, service: &str) -> Result<ServiceClient<S>, RosError> {
        let name = parse_name(service)?;
        let q = qos::services();
        let inner = self
            .node
            .create_client::<Wire<S::Request>, Wire<S::Response>>(
                ServiceMapping::Enhanced,
                &name,
                &ServiceTypeName::new(S::PACKAGE, S::NAME),
                q.clone(),
                q,
            )
            .map_err(|e| create_err(format!("service client {service}"))(e.to_string()))?;
        self.step();
        Ok(ServiceClient {
            inner,
            service: service.to_string(),
            _s: PhantomData,
        })
    }

    /// Server of service `S` at `service`; see [`RosNode::client`].
    pub fn server<S: RosService>(&mut self, service: &str) -> Result<ServiceServer<S>, RosError> {
        let name = parse_name(service)?;
        let q = qos::services();
        let inner = self
            .node
            .create_server::<Wire<S::Request>, Wire<S::Response>>(
                ServiceMapping::Enhanced,
                &name,
                &ServiceTypeName::new(S::PACKAGE, S::NAME),
                q.clone(),
                q,
            )
            .map_err(|e| create_err(format!("service server {service}"))(e.to_string()))?;
        self.step();
        Ok(ServiceServer {
            inner,
            service: service.to_string(),
            _s: PhantomData,
        })
    }

    /// Waits until `publisher` has at least one matched subscriber, at most `timeout`.
    pub fn wait_for_subscriber<T: RosMessage>(
        &self,
        publisher: &Publisher<T>,
        timeout: Duration,
    ) -> Result<(), RosError> {
        retry_until(timeout, |slice| {
            block_on_timeout(publisher.inner.wait_for_subscription(&self.node), slice)
        })
        .ok_or_else(|| RosError::Timeout(timeout, format!("a subscriber of {}", publisher.topic)))
    }

    /// Waits until `subscription` has at least one matched publisher, at most `timeout`.
    pub fn wait_for_publisher<T: RosMessage>(
        &self,
        subscription: &Subscription<T>,
        timeout: Duration,
    ) -> Result<(), RosError> {
        retry_until(timeout, |slice| {
            block_on_timeout(subscription.inner.wait_for_publisher(&self.node), slice)
        })
        .ok_or_else(|| RosError::Timeout(timeout, format!("a publisher of {}", subscription.topic)))
    }

    /// Waits until a server for `client`'s service is matched, at most `timeout`.
    pub fn wait_for_service<S: RosService>(
        &self,
        client: &ServiceClient<S>,
        timeout: Duration,
    ) -> Result<(), RosError> {
        retry_until(timeout, |slice| {
            block_on_timeout(client.inner.wait_for_service(&self.node), slice)
        })
        .ok_or_else(|| RosError::Timeout(timeout, format!("service {}", client.service)))
    }
}

/// Retries a wait in short slices until `timeout`. ros2-client's waits check the match tables
/// once and then follow the node's status events, which a busy discovery (dozens of service
/// endpoints) can overflow; a fresh wait re-reads the tables, so a match is never missed.
fn retry_until(timeout: Duration, mut wait: impl FnMut(Duration) -> Option<()>) -> Option<()> {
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
fn parse_name(name: &str) -> Result<Name, RosError> {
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
fn block_on_timeout<F: std::future::Future>(fut: F, timeout: Duration) -> Option<F::Output> {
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

/// Typed publisher.
pub struct Publisher<T: RosMessage> {
    inner: ros2_client::Publisher<Wire<T>>,
    topic: String,
}

impl<T: RosMessage> Publisher<T> {
    /// Publishes `message` (non-blocking unless a reliable send window is full; then it
    /// waits at most ros2-client's 100 ms and reports an error).
    pub fn publish(&self, message: T) -> Result<(), RosError> {
        self.inner
            .publish(Wire(message))
            .map_err(|e| RosError::Write {
                topic: self.topic.clone(),
                reason: e.to_string(),
            })
    }

    /// Topic name as given at creation.
    pub fn topic(&self) -> &str {
        &self.topic
    }
}

/// Typed subscription.
pub struct Subscription<T: RosMessage> {
    inner: ros2_client::Subscription<Wire<T>>,
    topic: String,
}

impl<T: RosMessage> Subscription<T> {
    /// Takes one received message if any (non-blocking). A sample that fails to
    /// deserialise is dropped with a warning and reported as `Ok(None)`.
    pub fn take(&self) -> Result<Option<Received<T>>, RosError> {
        Ok(match self.take_one()? {
            Take::Message(m) => Some(m),
            Take::Empty | Take::Skipped => None,
        })
    }

    /// Drains everything received so far (oldest first, at most [`MAX_DRAIN`]);
    /// non-blocking. Undecodable samples are skipped with a warning.
    pub fn try_recv_all(&self) -> Result<Vec<Received<T>>, RosError> {
        let mut out = Vec::new();
        for _ in 0..MAX_DRAIN {
            match self.take_one()? {
                Take::Message(m) => out.push(m),
                Take::Skipped => {}
                Take::Empty => break,
            }
        }
        Ok(out)
    }

    fn take_one(&self) -> Result<Take<T>, RosError> {
        match self.inner.take() {
            Ok(Some((Wire(message), info))) => Ok(Take::Message(Received {
                message,
                source_time: info
                    .source_timestamp()
                    .map(|t| Time::from_nanos(t.to_nanos())),
                publisher: format!("{:?}", info.publisher_gid()),
                received_time: info
                    .received_timestamp()
                    .map(|t| Time::from_nanos(t.to_nanos())),
            })),
            Ok(None) => Ok(Take::Empty),
            Err(ros2_client::ReadError::Deserialization { reason }) => {
                tracing::warn!(topic = %self.topic, %reason, "dropping undecodable sample");
                Ok(Take::Skipped)
            }
            Err(e) => Err(RosError::Read {
                topic: self.topic.clone(),
                reason: e.to_string(),
            }),
        }
    }

    /// Topic name as given at creation.
    pub fn topic(&self) -> &str {
        &self.topic
    }
}

enum Take<T> {
    Message(Received<T>),
    Empty,
    Skipped,
}

/// Blocks a node's thread until one of its registered subscriptions has a new sample, or a
/// deadline passes: the event-driven replacement for polling on a fixed tick.
///
/// Built on the mio 1 readiness that RustDDS gives every reader (a socket pair it writes to on
/// each cache change; `take` drains it). Readiness is edge-triggered, so after a wake-up drain
/// every subscription until it is empty ([`Subscription::try_recv_all`]), or the next sample
/// may not wake the waiter again; data that arrived before a subscription was added signals
/// nothing, so drain once after adding. A wake-up for a sample already taken can happen and is
/// harmless.
pub struct Waiter {
    poll: mio1::Poll,
    events: mio1::Events,
    registrar: Registrar,
}

/// A handle that adds subscriptions to a [`Waiter`] (cheap to clone; can be kept by whatever
/// creates subscriptions later, e.g. when a new topic is discovered).
#[derive(Clone)]
pub struct Registrar {
    registry: std::sync::Arc<mio1::Registry>,
}

impl Registrar {
    /// Wakes the waiter whenever `sub` receives a sample; [`Waiter::wait_until`] then reports
    /// `key` (any number: keys need not be unique). A subscription belongs to one waiter.
    pub fn add<T: RosMessage>(
        &self,
        sub: &mut Subscription<T>,
        key: usize,
    ) -> Result<(), RosError> {
        mio1::event::Source::register(
            &mut sub.inner,
            &self.registry,
            mio1::Token(key),
            mio1::Interest::READABLE,
        )
        .map_err(|e| create_err(format!("waiter registration of {}", sub.topic))(e.to_string()))
    }

    /// Stops `sub` waking the waiter (`take` still reads it); [`Registrar::add`] resumes. A
    /// sample already waiting when it is added again wakes the waiter at once (epoll reports a
    /// readable source on registration).
    pub fn remove<T: RosMessage>(&self, sub: &mut Subscription<T>) -> Result<(), RosError> {
        mio1::event::Source::deregister(&mut sub.inner, &self.registry).map_err(|e| {
            RosError::Read {
                topic: sub.topic.clone(),
                reason: format!("waiter deregistration: {e}"),
            }
        })
    }
}

impl Waiter {
    /// A waiter with no subscriptions (one epoll instance).
    pub fn new() -> Result<Self, RosError> {
        let poll = mio1::Poll::new().map_err(|e| create_err("waiter")(e.to_string()))?;
        let registry = poll
            .registry()
            .try_clone()
            .map_err(|e| create_err("waiter")(e.to_string()))?;
        Ok(Self {
            poll,
            events: mio1::Events::with_capacity(64),
            registrar: Registrar {
                registry: std::sync::Arc::new(registry),
            },
        })
    }

    /// See [`Registrar::add`].
    pub fn add<T: RosMessage>(
        &self,
        sub: &mut Subscription<T>,
        key: usize,
    ) -> Result<(), RosError> {
        self.registrar.add(sub, key)
    }

    /// A handle to add subscriptions later.
    pub fn registrar(&self) -> Registrar {
        self.registrar.clone()
    }

    /// Sleeps until a registered subscription is signalled or `deadline` passes, and returns
    /// the keys signalled (sorted, no repeats; empty at the deadline or when a signal
    /// interrupted the wait). The timeout has the kernel's millisecond resolution and is never
    /// early, so a deadline may be overshot by up to ~1 ms; a sample wakes it at once.
    pub fn wait_until(&mut self, deadline: Instant) -> Result<Vec<usize>, RosError> {
        let timeout = deadline.saturating_duration_since(Instant::now());
        match self.poll.poll(&mut self.events, Some(timeout)) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => return Ok(Vec::new()),
            Err(e) => {
                return Err(RosError::Read {
                    topic: "(waiter)".into(),
                    reason: e.to_string(),
                })
            }
        }
        let mut keys: Vec<usize> = self.events.iter().map(|e| e.token().0).collect();
        keys.sort_unstable();
        keys.dedup();
        Ok(keys)
    }
}

/// Request id of a received service request, needed to answer it.
pub type RequestId = ros2_client::RmwRequestId;

/// Typed service client.
pub struct ServiceClient<S: RosService> {
    inner: ros2_client::Client<Wire<S::Request>, Wire<S::Response>>,
    service: String,
    _s: PhantomData<S>,
}

impl<S: RosService> ServiceClient<S> {
    /// Sends `request` and waits at most `timeout` for its response, polling every 5 ms.
    /// Call [`RosNode::wait_for_service`] first: requests sent before the server is
    /// matched are lost.
    pub fn call(&self, request: S::Request, timeout: Duration) -> Result<S::Response, RosError> {
        let id = self.send(request)?;
        let deadline = Instant::now() + timeout;
        loop {
            while let Some((rid, resp)) = self.try_response()? {
                if rid == id {
                    return Ok(resp);
                }
                tracing::debug!(service = %self.service, "discarding response to an older request");
            }
            if Instant::now() >= deadline {
                return Err(RosError::Timeout(
                    timeout,
                    format!("response from {}", self.service),
                ));
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Sends `request` without waiting; match the answer from [`Self::try_response`].
    pub fn send(&self, request: S::Request) -> Result<RequestId, RosError> {
        self.inner
            .send_request(Wire(request))
            .map_err(|e| RosError::Write {
                topic: self.service.clone(),
                reason: e.to_string(),
            })
    }

    /// Takes one received response if any (non-blocking).
    pub fn try_response(&self) -> Result<Option<(RequestId, S::Response)>, RosError> {
        match self.inner.receive_response() {
            Ok(r) => Ok(r.map(|(id, Wire(resp))| (id, resp))),
            Err(e) => Err(RosError::Read {
                topic: self.service.clone(),
                reason: e.to_string(),
            }),
        }
    }
}

/// Typed service server.
pub struct ServiceServer<S: RosService> {
    inner: ros2_client::Server<Wire<S::Request>, Wire<S::Response>>,
    service: String,
    _s: PhantomData<S>,
}

impl<S: RosService> ServiceServer<S> {
    /// Takes one pending request if any (non-blocking).
    pub fn try_request(&self) -> Result<Option<(RequestId, S::Request)>, RosError> {
        match self.inner.receive_request() {
            Ok(r) => Ok(r.map(|(id, Wire(req))| (id, req))),
            Err(e) => Err(RosError::Read {
                topic: self.service.clone(),
                reason: e.to_string(),
            }),
        }
    }

    /// Answers request `id`.
    pub fn respond(&self, id: RequestId, response: S::Response) -> Result<(), RosError> {
        self.inner
            .send_response(id, Wire(response))
            .map_err(|e| RosError::Write {
                topic: self.service.clone(),
                reason: e.to_string(),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn domain_id_unset_or_empty_is_zero() {
        assert_eq!(parse_domain_id(None).ok(), Some(0));
        assert_eq!(parse_domain_id(Some("")).ok(), Some(0));
        assert_eq!(parse_domain_id(Some(" 42 ")).ok(), Some(42));
        assert_eq!(parse_domain_id(Some("232")).ok(), Some(232));
    }

    #[test]
    fn domain_id_out_of_range_or_garbage_is_rejected() {
        for bad in ["233", "-1", "abc", "1.5", "70000"] {
            assert!(
                matches!(
                    parse_domain_id(Some(bad)),
                    Err(RosError::BadDomainId { .. })
                ),
                "{bad} accepted"
            );
        }
    }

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
