//! Simulation time (`use_sim_time`): the [`NodeClock`] a node picks at start-up, and the two
//! clocks behind it besides the [`SystemClock`]:
//!
//! - [`SimClock`]: ROS's `/clock` (rosgraph_msgs/Clock). Both timebases read the latest
//!   `/clock` value and hold between messages, as rclcpp's and rclpy's sim time do: a stamp is
//!   sim s (whatever epoch the simulator counts from), monotonic time is sim s since the first
//!   message. Waits are turned into OS waits by the rate at which `/clock` has been moving.
//! - [`ScaledClock`]: a simulator's own time, `rate` × real time from its start; the mock
//!   fleet runs on it and publishes it on `/clock`.
//!
//! Nothing else in a node knows which clock it runs on: rates, timeouts, watchdogs and stamps
//! all go through [`Clock`].

use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

use crate::clock::{Clock, MonoTime, SystemClock, WallTime, MAX_SLEEP};

/// How long a node waits for its first `/clock` message before it gives up.
pub const FIRST_CLOCK_WAIT: Duration = Duration::from_secs(30);

/// The shortest OS wait a [`SimClock`] asks for while sim time is behind its estimate, so a
/// node waiting for the next `/clock` message does not spin.
const MIN_WAIT: Duration = Duration::from_millis(1);

/// No `/clock` arrived in time.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "use_sim_time is set but nothing was published on /clock (rosgraph_msgs/Clock) within \
     {waited:?}: start the simulator (or `ros2 bag play --clock`, or the mock fleet with \
     --clock-rate) or fly without use_sim_time"
)]
pub struct NoClock {
    pub waited: Duration,
}

#[derive(Debug)]
struct SimState {
    /// Sim time of the first message, s.
    first: Option<f64>,
    /// Latest sim time, s.
    now: f64,
    /// When the latest message moved sim time.
    at: Instant,
    /// Sim s per real s, smoothed over the recent messages.
    rate: f64,
    /// Whether `rate` has been measured (the first measurement replaces the guess of 1).
    rated: bool,
    /// Messages that would have sent time back (dropped).
    backwards: u64,
}

#[derive(Debug)]
struct Shared {
    state: Mutex<SimState>,
    moved: Condvar,
}

/// ROS time from `/clock`. Clones share the time; a `/clock` reader calls
/// [`SimClock::feed`] for each message.
#[derive(Debug, Clone)]
pub struct SimClock {
    shared: Arc<Shared>,
}

impl Default for SimClock {
    fn default() -> Self {
        Self::new()
    }
}

impl SimClock {
    /// A clock that has seen no `/clock` yet (both timebases read 0).
    pub fn new() -> Self {
        Self {
            shared: Arc::new(Shared {
                state: Mutex::new(SimState {
                    first: None,
                    now: 0.0,
                    at: Instant::now(),
                    rate: 1.0,
                    rated: false,
                    backwards: 0,
                }),
                moved: Condvar::new(),
            }),
        }
    }

    fn state(&self) -> MutexGuard<'_, SimState> {
        self.shared
            .state
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
    }

    /// Takes one `/clock` message: sim time `t`, received at `at`. A non-finite time, or one
    /// earlier than the latest (an older message delivered late, or a simulator restarted), is
    /// dropped: a node's time never runs back.
    pub fn feed(&self, t: WallTime, at: Instant) {
        let mut s = self.state();
        if !t.0.is_finite() {
            return;
        }
        match s.first {
            None => {
                s.first = Some(t.0);
                s.now = t.0;
                s.at = at;
            }
            Some(_) if t.0 < s.now => {
                s.backwards += 1;
                if s.backwards == 1 || s.backwards.is_power_of_two() {
                    tracing::warn!(
                        latest_s = s.now,
                        got_s = t.0,
                        dropped = s.backwards,
                        "/clock went back: message dropped (sim time never runs back)"
                    );
                }
                return;
            }
            Some(_) => {
                let real = at.saturating_duration_since(s.at).as_secs_f64();
                let sim = t.0 - s.now;
                if real > 1e-4 && sim > 0.0 {
                    // smoothed, so one late message does not make the node's waits jump
                    let r = sim / real;
                    s.rate = if s.rated { 0.8 * s.rate + 0.2 * r } else { r }.clamp(1e-4, 1e4);
                    s.rated = true;
                }
                if sim > 0.0 {
                    s.now = t.0;
                    s.at = at;
                }
            }
        }
        drop(s);
        self.shared.moved.notify_all();
    }

    /// Whether a `/clock` message has arrived.
    pub fn started(&self) -> bool {
        self.state().first.is_some()
    }

    /// Blocks until the first `/clock` message, at most `timeout`.
    pub fn wait_started(&self, timeout: Duration) -> Result<(), NoClock> {
        let end = Instant::now() + timeout;
        let mut s = self.state();
        while s.first.is_none() {
            let left = end.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(NoClock { waited: timeout });
            }
            s = self
                .shared
                .moved
                .wait_timeout(s, left)
                .unwrap_or_else(PoisonError::into_inner)
                .0;
        }
        Ok(())
    }

    /// Sim s per real s, as `/clock` has been moving (1 before it moved).
    pub fn rate(&self) -> f64 {
        self.state().rate
    }

    fn mono_of(s: &SimState) -> f64 {
        s.first.map_or(0.0, |f| s.now - f)
    }
}

impl Clock for SimClock {
    fn mono(&self) -> MonoTime {
        MonoTime(Self::mono_of(&self.state()))
    }
    fn wall(&self) -> WallTime {
        WallTime(self.state().now)
    }
    /// When sim time is expected to reach `t`, at the rate `/clock` has been moving; never
    /// earlier than 1 ms (`MIN_WAIT`) from now while `t` is ahead (sim time moves only with
    /// messages), never later than [`MAX_SLEEP`] from now (a stalled simulator must not
    /// keep a node from its stop flag).
    fn instant(&self, t: MonoTime) -> Instant {
        let s = self.state();
        let now = Instant::now();
        let ahead = t.0 - Self::mono_of(&s);
        if ahead.is_nan() || ahead <= 0.0 {
            return now;
        }
        let real = Duration::try_from_secs_f64(ahead / s.rate).unwrap_or(MAX_SLEEP);
        (s.at + real).clamp(now + MIN_WAIT, now + MAX_SLEEP)
    }
    /// Blocks until `/clock` reaches `t`, or [`MAX_SLEEP`] of real time without it doing so
    /// (callers loop: a stalled simulator must not hang them).
    fn sleep_until(&self, t: MonoTime) {
        let end = Instant::now() + MAX_SLEEP;
        let mut s = self.state();
        while Self::mono_of(&s) < t.0 {
            let left = end.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return;
            }
            s = self
                .shared
                .moved
                .wait_timeout(s, left)
                .unwrap_or_else(PoisonError::into_inner)
                .0;
        }
    }
}

/// A simulator's time: `rate` × real time since the clock was made, counted from sim
/// `origin`. Monotonic time is sim s since the start.
#[derive(Debug, Clone, Copy)]
pub struct ScaledClock {
    start: Instant,
    rate: f64,
    origin: WallTime,
}

impl ScaledClock {
    /// `rate` sim s per real s (clamped to 1e-3..=1e3; a non-finite rate is 1).
    pub fn new(rate: f64, origin: WallTime) -> Self {
        let rate = if rate.is_finite() {
            rate.clamp(1e-3, 1e3)
        } else {
            1.0
        };
        Self {
            start: Instant::now(),
            rate,
            origin,
        }
    }
    /// Sim s per real s.
    pub fn rate(&self) -> f64 {
        self.rate
    }
}

impl Clock for ScaledClock {
    fn mono(&self) -> MonoTime {
        MonoTime(self.start.elapsed().as_secs_f64() * self.rate)
    }
    fn wall(&self) -> WallTime {
        self.origin + self.mono().0
    }
    fn instant(&self, t: MonoTime) -> Instant {
        self.start + Duration::try_from_secs_f64(t.0.max(0.0) / self.rate).unwrap_or(MAX_SLEEP)
    }
}

/// The one clock type of every node, chosen at start-up: the system's, `/clock`
/// (`use_sim_time`), or a simulator's own (the mock fleet publishing `/clock`).
#[derive(Debug, Clone)]
pub enum NodeClock {
    System(SystemClock),
    Sim(SimClock),
    Scaled(ScaledClock),
}

/// Why a node could not start on sim time.
#[derive(Debug, thiserror::Error)]
pub enum SimStartError {
    #[error("starting the /clock reader: {0}")]
    Reader(String),
    #[error(transparent)]
    NoClock(#[from] NoClock),
}

/// The process's one sim clock: every node of a composed process reads the same `/clock`.
static PROCESS_SIM: std::sync::OnceLock<SimClock> = std::sync::OnceLock::new();
/// Whether the process's `/clock` reader runs.
static READER: Mutex<bool> = Mutex::new(false);

/// The process's sim clock, once a node of it chose `use_sim_time` (a process-wide helper
/// such as a composed process's pose view reads its time there).
pub fn process_sim_clock() -> Option<SimClock> {
    PROCESS_SIM.get().cloned()
}

impl NodeClock {
    /// The clock a node runs on: the system's, or with `use_sim_time` the process's `/clock`
    /// clock. The first node of the process to ask starts the `/clock` reader
    /// (`start_reader` gets the clock to feed); every node then waits for the first message,
    /// at most `first_wait` ([`FIRST_CLOCK_WAIT`]; zero: no wait, the clock reads 0 until
    /// then: a recorder must be READY before the simulator starts).
    pub fn choose<E: std::fmt::Display>(
        use_sim_time: bool,
        first_wait: Duration,
        start_reader: impl FnOnce(SimClock) -> Result<(), E>,
    ) -> Result<Self, SimStartError> {
        if !use_sim_time {
            return Ok(Self::system());
        }
        let sim = PROCESS_SIM.get_or_init(SimClock::new).clone();
        {
            let mut running = READER.lock().unwrap_or_else(PoisonError::into_inner);
            if !*running {
                start_reader(sim.clone()).map_err(|e| SimStartError::Reader(e.to_string()))?;
                *running = true;
            }
        }
        if first_wait.is_zero() {
            return Ok(NodeClock::Sim(sim)); // reads 0 until /clock speaks
        }
        if !sim.started() {
            tracing::info!("use_sim_time: waiting for /clock");
        }
        sim.wait_started(first_wait)?;
        Ok(NodeClock::Sim(sim))
    }

    /// The system clock.
    pub fn system() -> Self {
        NodeClock::System(SystemClock::new())
    }
    /// Whether stamps are sim time.
    pub fn is_sim(&self) -> bool {
        !matches!(self, NodeClock::System(_))
    }
    /// What the node's start-up line says about its time.
    pub fn describe(&self) -> String {
        match self {
            NodeClock::System(_) => "system clock".into(),
            NodeClock::Sim(c) => format!("sim time from /clock (at {:.2}x real time)", c.rate()),
            NodeClock::Scaled(c) => format!("own sim time at {}x real time", c.rate()),
        }
    }
}

impl Clock for NodeClock {
    fn mono(&self) -> MonoTime {
        match self {
            NodeClock::System(c) => c.mono(),
            NodeClock::Sim(c) => c.mono(),
            NodeClock::Scaled(c) => c.mono(),
        }
    }
    fn wall(&self) -> WallTime {
        match self {
            NodeClock::System(c) => c.wall(),
            NodeClock::Sim(c) => c.wall(),
            NodeClock::Scaled(c) => c.wall(),
        }
    }
    fn instant(&self, t: MonoTime) -> Instant {
        match self {
            NodeClock::System(c) => c.instant(t),
            NodeClock::Sim(c) => c.instant(t),
            NodeClock::Scaled(c) => c.instant(t),
        }
    }
    fn sleep_until(&self, t: MonoTime) {
        match self {
            NodeClock::System(c) => c.sleep_until(t),
            NodeClock::Sim(c) => c.sleep_until(t),
            NodeClock::Scaled(c) => c.sleep_until(t),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A /clock feed at `rate` × real time, `hz` messages per real second, from sim `t0`.
    fn feed(clock: &SimClock, t0: f64, rate: f64, hz: f64, n: usize, base: Instant) {
        for k in 0..n {
            let real = k as f64 / hz;
            clock.feed(
                WallTime(t0 + rate * real),
                base + Duration::from_secs_f64(real),
            );
        }
    }

    #[test]
    fn sim_time_is_the_latest_clock_message_and_holds_between_messages() {
        let c = SimClock::new();
        assert!(!c.started());
        let base = Instant::now();
        feed(&c, 100.0, 0.2, 50.0, 11, base); // 0.2 s real, 0.04 s sim
        assert!(c.started());
        assert!((c.wall().secs() - 100.04).abs() < 1e-9);
        assert!((c.mono().secs() - 0.04).abs() < 1e-9);
        let again = c.wall();
        std::thread::sleep(Duration::from_millis(5));
        assert_eq!(c.wall(), again, "no message, no time");
        assert!((c.rate() - 0.2).abs() < 0.01, "rate {}", c.rate());
    }

    #[test]
    fn sim_time_never_runs_back_and_ignores_bad_messages() {
        let c = SimClock::new();
        let base = Instant::now();
        c.feed(WallTime(10.0), base);
        c.feed(WallTime(10.5), base + Duration::from_millis(500));
        c.feed(WallTime(9.0), base + Duration::from_millis(600));
        c.feed(WallTime(f64::NAN), base + Duration::from_millis(700));
        assert_eq!(c.wall(), WallTime(10.5));
        assert_eq!(c.mono(), MonoTime(0.5));
    }

    #[test]
    fn waiting_for_the_first_clock_is_bounded_and_names_clock() {
        let c = SimClock::new();
        let e = c.wait_started(Duration::from_millis(30)).unwrap_err();
        assert!(e.to_string().contains("/clock"), "{e}");
        let c2 = c.clone();
        let t = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(20));
            c2.feed(WallTime(5.0), Instant::now());
        });
        assert_eq!(c.wait_started(Duration::from_secs(5)), Ok(()));
        t.join().expect("feeder");
        assert_eq!(c.wall(), WallTime(5.0));
    }

    #[test]
    fn a_sleep_ends_when_clock_reaches_the_time_and_a_stalled_clock_does_not_hang_it() {
        let c = SimClock::new();
        c.feed(WallTime(0.0), Instant::now());
        // a feeder at 0.5x: 10 ms sim every 20 ms real
        let f = c.clone();
        let t = std::thread::spawn(move || {
            for k in 1..=20 {
                std::thread::sleep(Duration::from_millis(20));
                f.feed(WallTime(k as f64 * 0.01), Instant::now());
            }
        });
        c.sleep_until(MonoTime(0.03));
        assert!(c.mono() >= MonoTime(0.03));
        t.join().expect("feeder");
        let t0 = Instant::now();
        c.sleep_until(MonoTime(10.0)); // the feed has ended
        let waited = t0.elapsed();
        assert!(waited >= MAX_SLEEP && waited < MAX_SLEEP * 3, "{waited:?}");
    }

    #[test]
    fn os_waits_follow_the_clock_rate_within_bounds() {
        let c = SimClock::new();
        // the feed's last message arrived just now
        let base = Instant::now()
            .checked_sub(Duration::from_millis(200))
            .unwrap_or_else(Instant::now);
        feed(&c, 0.0, 0.5, 100.0, 21, base); // sim 0.1 s at 0.5x
        assert!(
            c.instant(MonoTime(0.05)) <= Instant::now(),
            "a past time is now"
        );
        let now = Instant::now();
        // 10 ms sim ahead of the last message is ~20 ms real after it (or at least 1 ms on)
        let at = c.instant(c.mono() + 0.01);
        assert!(at >= now + MIN_WAIT && at <= Instant::now() + MAX_SLEEP);
        assert!(c.instant(c.mono() + 100.0) <= Instant::now() + MAX_SLEEP);
    }

    #[test]
    fn a_scaled_clock_runs_at_its_rate_from_its_origin() {
        let c = ScaledClock::new(0.5, WallTime(1000.0));
        std::thread::sleep(Duration::from_millis(40));
        let m = c.mono().secs();
        assert!((0.019..0.2).contains(&m), "{m}");
        assert!((c.wall().secs() - 1000.0 - c.mono().secs()).abs() < 0.01);
        let at = c.instant(MonoTime(1.0));
        let real = at.duration_since(c.start).as_secs_f64();
        assert!((real - 2.0).abs() < 1e-6, "{real}");
    }

    #[test]
    fn nodes_of_one_process_share_one_clock_reader_and_wait_for_clock() {
        assert!(!NodeClock::choose(false, Duration::ZERO, |_| Err("unused"))
            .unwrap()
            .is_sim());
        let mut starts = 0;
        let first = NodeClock::choose(true, Duration::from_secs(5), |c| {
            starts += 1;
            std::thread::spawn(move || {
                std::thread::sleep(Duration::from_millis(10));
                c.feed(WallTime(7.0), Instant::now());
            });
            Ok::<(), String>(())
        })
        .expect("a /clock message arrives");
        let second = NodeClock::choose(true, Duration::from_secs(5), |_| {
            starts += 1;
            Ok::<(), String>(())
        })
        .expect("the same clock");
        assert_eq!(starts, 1, "one reader per process");
        assert_eq!(first.wall(), WallTime(7.0));
        assert_eq!(second.wall(), WallTime(7.0));
    }

    #[test]
    fn the_node_clock_reads_the_clock_it_was_given() {
        let sim = SimClock::new();
        sim.feed(WallTime(42.0), Instant::now());
        let n = NodeClock::Sim(sim.clone());
        assert!(n.is_sim());
        assert_eq!(n.wall(), WallTime(42.0));
        assert!(!NodeClock::system().is_sim());
        assert!(NodeClock::system().wall().secs() > 1.6e9);
    }
}
