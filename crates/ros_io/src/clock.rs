//! `/clock` (rosgraph_msgs/Clock) both ways: a node with `use_sim_time` reads its time from
//! it ([`ClockReader`], which hands each message to the node's sim clock), and the mock fleet,
//! as a simulator, publishes its own time on it ([`ClockPublisher`]).
//!
//! QoS as ROS uses it (rclcpp's `ClockQoS`): BEST_EFFORT / VOLATILE / KEEP_LAST 1 both ways;
//! only the newest time matters, and a best-effort reader matches any simulator's writer.

use std::time::{Duration, Instant};

use msg::rosgraph_msgs::msg::Clock;
use node_kit::{NodeClock, SimStartError, FIRST_CLOCK_WAIT};
use timebase::WallTime;

use crate::convert::{stamp, wall_time};
use crate::{qos, Publisher, RosError, RosNode, Subscription, Waiter};

/// The topic ROS time comes from under `use_sim_time`.
pub const CLOCK_TOPIC: &str = "/clock";

/// BEST_EFFORT / VOLATILE / KEEP_LAST 1 (rclcpp's `ClockQoS`).
pub fn clock_qos() -> qos::QosProfile {
    qos::sensor_data(1)
}

/// Whether the node a program creates as `namespace`/`name` runs on sim time: its ROS parameter
/// `use_sim_time` if `--ros-args` set it, else the fleet file's `fleet.use_sim_time`.
pub fn use_sim_time(fleet: &fleet::FleetFile, namespace: &str, name: &str) -> bool {
    crate::parameters::use_sim_time(namespace, name).unwrap_or(fleet.fleet.use_sim_time)
}

/// The clock `node` runs on ([`NodeClock::choose`]): with `use_sim_time`, the process's
/// `/clock` clock (its reader on `node` if it is the process's first), once `/clock` has
/// spoken (at most [`FIRST_CLOCK_WAIT`]; then an error naming `/clock`).
pub fn node_clock(node: &mut RosNode, use_sim_time: bool) -> Result<NodeClock, SimStartError> {
    node_clock_with_progress(node, use_sim_time, &|| {})
}

/// [`node_clock`], calling `progress` about every second while it waits for `/clock` (a node
/// under a start-up watchdog).
pub fn node_clock_with_progress(
    node: &mut RosNode,
    use_sim_time: bool,
    progress: &dyn Fn(),
) -> Result<NodeClock, SimStartError> {
    let slice = Duration::from_secs(1);
    let mut waited = Duration::ZERO;
    let clock = loop {
        match NodeClock::choose(use_sim_time, slice, |sim| {
            ClockReader::new(node)?.spawn(move |t, at| sim.feed(t, at))
        }) {
            Ok(c) => break c,
            Err(SimStartError::NoClock(_)) if waited + slice < FIRST_CLOCK_WAIT => {
                waited += slice;
                progress();
            }
            Err(SimStartError::NoClock(_)) => {
                return Err(node_kit::NoClock {
                    waited: FIRST_CLOCK_WAIT,
                }
                .into())
            }
            Err(e) => return Err(e),
        }
    };
    if clock.is_sim() {
        tracing::info!(node = %node.fully_qualified_name(), time_s = node_kit::Clock::wall(&clock).secs(), "use_sim_time: running on /clock");
    }
    Ok(clock)
}

/// The clock of a node that must not wait for `/clock` (the recorder is READY before any
/// simulator starts): with `use_sim_time` it reads 0 until the first message.
pub fn node_clock_nowait(
    node: &mut RosNode,
    use_sim_time: bool,
) -> Result<NodeClock, SimStartError> {
    NodeClock::choose(use_sim_time, Duration::ZERO, |sim| {
        ClockReader::new(node)?.spawn(move |t, at| sim.feed(t, at))
    })
}

/// After a transport restart (a fresh participant): reads `/clock` again on `node` into the
/// same clock, so sim time goes on. Nothing to do on the system clock.
pub fn reattach(node: &mut RosNode, clock: &NodeClock) -> Result<(), RosError> {
    match clock {
        NodeClock::Sim(sim) => {
            let sim = sim.clone();
            ClockReader::new(node)?.spawn(move |t, at| sim.feed(t, at))
        }
        _ => Ok(()),
    }
}

/// Longest wait of the reader thread between looks at its subscription.
const READER_WAIT: Duration = Duration::from_millis(100);

/// A node's `/clock` subscription (create it with the node's other endpoints).
pub struct ClockReader {
    sub: Subscription<Clock>,
}

impl ClockReader {
    pub fn new(node: &mut RosNode) -> Result<Self, RosError> {
        Ok(Self {
            sub: node.subscription::<Clock>(CLOCK_TOPIC, &clock_qos())?,
        })
    }

    /// Reads `/clock` on a thread of its own for the rest of the process, handing each
    /// message's time and receive instant to `feed` as it arrives (the node's loop may be
    /// waiting for exactly that).
    pub fn spawn(
        mut self,
        feed: impl Fn(WallTime, Instant) + Send + 'static,
    ) -> Result<(), RosError> {
        let mut waiter = Waiter::new()?;
        waiter.add(&mut self.sub, 0)?;
        std::thread::Builder::new()
            .name("ros-clock".into())
            .spawn(move || loop {
                match self.sub.try_recv_all() {
                    Ok(msgs) => {
                        for m in msgs {
                            feed(wall_time(&m.message.clock), Instant::now());
                        }
                    }
                    Err(e) => tracing::debug!("/clock read: {e}"),
                }
                if let Err(e) = waiter.wait_until(Instant::now() + READER_WAIT) {
                    tracing::error!("/clock reader stopped: {e}");
                    return;
                }
            })
            .map_err(|e| RosError::Spinner(e.to_string()))?;
        Ok(())
    }
}

/// A simulator's `/clock` writer.
pub struct ClockPublisher {
    publisher: Publisher<Clock>,
}

impl ClockPublisher {
    pub fn new(node: &mut RosNode) -> Result<Self, RosError> {
        Ok(Self {
            publisher: node.publisher::<Clock>(CLOCK_TOPIC, &clock_qos())?,
        })
    }

    /// Publishes sim time `t`.
    pub fn publish(&self, t: WallTime) -> Result<(), RosError> {
        self.publisher.publish(Clock { clock: stamp(t) })
    }
}
