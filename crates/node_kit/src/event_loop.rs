//! The one event loop every node runs: READY, stop and `--duration`, periodic discovery, a
//! wait until the next input or deadline, and the periodic stats line. A node supplies what
//! differs as a [`NodeLoop`]; the loop owns only when things happen, so it is tested here with
//! a [`crate::MockClock`] and a scripted node, without middleware.
//!
//! Input-driven nodes return the time of their next deadline from [`NodeLoop::next_due`]; a
//! fixed-rate node (the bridge) returns its next period ([`FixedRate`]) and ends its run
//! itself through [`NodeLoop::finished`].

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::clock::{Clock, MonoTime, WallTime, MAX_SLEEP};

/// Which inputs to read in a cycle.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Woken {
    /// Everything: the first cycle, after a wait that timed out, after discovery found an
    /// input, and at least every [`MAX_SLEEP`] (a wake-up can be missed by a registration
    /// made while data was already waiting).
    All,
    /// Only the inputs whose waiter keys signalled.
    Keys(Vec<usize>),
}

impl Woken {
    /// Whether the input with waiter key `key` is to be read.
    pub fn includes(&self, key: usize) -> bool {
        match self {
            Woken::All => true,
            Woken::Keys(k) => k.contains(&key),
        }
    }
}

/// What a node does in the loop. Every method gets the time it runs at; none sleeps.
pub trait NodeLoop {
    /// The node's error (a node's `ros` module uses `anyhow::Error`).
    type Error;

    /// Looks for inputs that appeared since the last call (e.g. a new drone's pose topic);
    /// `true` when it found one. Called every [`LoopConfig::discovery_period`].
    fn discover(&mut self, _now: WallTime) -> Result<bool, Self::Error> {
        Ok(false)
    }

    /// One cycle: read the `woken` inputs, compute, publish.
    fn cycle(&mut self, woken: &Woken, now: WallTime) -> Result<(), Self::Error>;

    /// When the next cycle is due without any input (monotonic); `None`: only on input. The
    /// loop never sleeps longer than [`MAX_SLEEP`] either way.
    fn next_due(&self, now: MonoTime) -> Option<MonoTime>;

    /// Logs the node's periodic stats line (every [`LoopConfig::stats_period`]).
    fn report(&mut self, now: WallTime);
    /// False once the node's middleware can no longer move messages (its DDS threads ended:
    /// `ros_io::RosNode::transport_alive`). Checked on every full cycle (at least every
    /// [`MAX_SLEEP`]); the loop then ends with [`LoopEnd::TransportDead`].
    fn transport_alive(&self) -> bool {
        true
    }
    /// True once the node has done its job (the bridge: every drone down); checked after
    /// every cycle, the loop then ends with [`LoopEnd::Finished`].
    fn finished(&self) -> bool {
        false
    }
}

/// A fixed-rate schedule for [`NodeLoop::next_due`]: the next cycle is due one period after
/// the previous one was due; after an overrun it re-bases on the present instead of bursting
/// to catch up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedRate {
    period_s: f64,
    next: MonoTime,
}

impl FixedRate {
    /// `rate_hz` (clamped to 0.1..=1000 Hz), the first cycle due one period after `now`.
    pub fn new(rate_hz: f64, now: MonoTime) -> Self {
        let period_s = 1.0 / rate_hz.clamp(0.1, 1000.0);
        Self {
            period_s,
            next: now + period_s,
        }
    }
    /// The period, s.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }
    /// When the next cycle is to start, given that a cycle has just ended at `now`; moves the
    /// schedule on by one period.
    pub fn advance(&mut self, now: MonoTime) -> MonoTime {
        if self.next > now {
            let due = self.next;
            self.next = due + self.period_s;
            due
        } else {
            self.next = now + self.period_s;
            now
        }
    }
}

/// When the loop does what.
#[derive(Debug, Clone)]
pub struct LoopConfig {
    /// Printed on stdout before the first cycle (endpoints exist; `anseroids launch` waits for
    /// a line starting with `READY`); `None`: the node announces itself (the bridge, once it
    /// has ordered the take-off).
    pub ready_line: Option<String>,
    /// Stop after this long (monotonic); `None`: until the stop flag.
    pub duration: Option<Duration>,
    /// Period of [`NodeLoop::report`].
    pub stats_period: Duration,
    /// Period of [`NodeLoop::discover`]; `None`: never.
    pub discovery_period: Option<Duration>,
}

impl LoopConfig {
    /// 10 s stats, discovery every second when `discover` (a `--duration` is checked as it
    /// is parsed: [`crate::args::duration`]).
    pub fn new(ready_line: impl Into<String>, duration: Option<Duration>, discover: bool) -> Self {
        Self {
            ready_line: Some(ready_line.into()),
            duration,
            stats_period: Duration::from_secs(10),
            discovery_period: discover.then_some(Duration::from_secs(1)),
        }
    }
}

/// Why [`run`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopEnd {
    /// The stop flag was set (SIGINT, SIGTERM).
    Stopped,
    /// `duration` elapsed.
    DurationElapsed,
    /// [`NodeLoop::transport_alive`] said no: the node publishes and hears nothing any more.
    TransportDead,
    /// [`NodeLoop::finished`] said yes.
    Finished,
}

/// Runs `node` until `stop` or the configured duration. `wait` blocks until an input
/// signals or the deadline passes and returns the keys that signalled (a node's
/// `ros_io::Waiter::wait_until`; in tests, a function that moves a mock clock).
pub fn run<N, C, W>(
    node: &mut N,
    clock: &C,
    mut wait: W,
    cfg: &LoopConfig,
    stop: &AtomicBool,
) -> Result<LoopEnd, N::Error>
where
    N: NodeLoop,
    C: Clock,
    W: FnMut(Instant) -> Result<Vec<usize>, N::Error>,
{
    let start = clock.mono();
    if let Some(line) = &cfg.ready_line {
        crate::ready::announce(line);
    }
    let mut woken = Woken::All;
    let mut last_full = start;
    let mut last_report = start;
    let mut last_discovery: Option<MonoTime> = None;
    loop {
        if stop.load(Ordering::SeqCst) {
            return Ok(LoopEnd::Stopped);
        }
        let mono = clock.mono();
        if cfg.duration.is_some_and(|d| mono.since(start) >= d) {
            return Ok(LoopEnd::DurationElapsed);
        }
        if let Some(period) = cfg.discovery_period {
            if last_discovery.is_none_or(|t| mono.since(t) >= period) {
                last_discovery = Some(mono);
                if node.discover(clock.wall())? {
                    woken = Woken::All;
                }
            }
        }
        if mono.since(last_full) >= MAX_SLEEP {
            woken = Woken::All;
        }
        if woken == Woken::All {
            last_full = mono;
            if !node.transport_alive() {
                return Ok(LoopEnd::TransportDead);
            }
        }
        node.cycle(&woken, clock.wall())?;
        if node.finished() {
            return Ok(LoopEnd::Finished);
        }
        let mono = clock.mono();
        if mono.since(last_report) >= cfg.stats_period {
            last_report = mono;
            node.report(clock.wall());
        }
        let cap = mono.after(MAX_SLEEP);
        let due = node.next_due(mono).map_or(cap, |t| {
            if t.0.is_nan() {
                cap
            } else {
                MonoTime(t.0.clamp(mono.0, cap.0))
            }
        });
        let keys = wait(clock.instant(due))?;
        woken = if keys.is_empty() {
            Woken::All
        } else {
            Woken::Keys(keys)
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::MockClock;

    /// A node that records what the loop asked of it and is due every `period`.
    struct Scripted {
        period: Option<Duration>,
        cycles: Vec<(Woken, f64)>,
        discoveries: Vec<f64>,
        reports: Vec<f64>,
        discover_finds_at: Option<usize>,
        fail_at_cycle: Option<usize>,
        last_cycle: MonoTime,
        clock: MockClock,
    }

    impl Scripted {
        fn new(clock: &MockClock, period: Option<Duration>) -> Self {
            Self {
                period,
                cycles: Vec::new(),
                discoveries: Vec::new(),
                reports: Vec::new(),
                discover_finds_at: None,
                fail_at_cycle: None,
                last_cycle: MonoTime(0.0),
                clock: clock.clone(),
            }
        }
    }

    impl NodeLoop for Scripted {
        type Error = String;
        fn discover(&mut self, now: WallTime) -> Result<bool, String> {
            self.discoveries.push(now.secs());
            Ok(self.discover_finds_at == Some(self.discoveries.len()))
        }
        fn cycle(&mut self, woken: &Woken, now: WallTime) -> Result<(), String> {
            self.cycles.push((woken.clone(), now.secs()));
            self.last_cycle = self.clock.mono();
            if self.fail_at_cycle == Some(self.cycles.len()) {
                return Err("publish failed".into());
            }
            Ok(())
        }
        fn next_due(&self, _now: MonoTime) -> Option<MonoTime> {
            self.period.map(|p| self.last_cycle.after(p))
        }
        fn report(&mut self, now: WallTime) {
            self.reports.push(now.secs());
        }
    }

    /// A wait with no input: time jumps to the deadline.
    fn idle(clock: &MockClock) -> impl FnMut(Instant) -> Result<Vec<usize>, String> + '_ {
        move |deadline| {
            let now = clock.instant(clock.mono());
            clock.advance(deadline.saturating_duration_since(now));
            Ok(Vec::new())
        }
    }

    fn cfg(duration_s: f64) -> LoopConfig {
        LoopConfig::new(
            "READY test",
            Some(Duration::from_secs_f64(duration_s)),
            true,
        )
    }

    #[test]
    fn a_fixed_rate_node_cycles_at_its_rate_until_the_duration_ends() {
        let clock = MockClock::new(1_000.0);
        let mut n = Scripted::new(&clock, Some(Duration::from_millis(10)));
        let stop = AtomicBool::new(false);
        let end = run(&mut n, &clock, idle(&clock), &cfg(1.0), &stop);
        assert_eq!(end, Ok(LoopEnd::DurationElapsed));
        assert_eq!(n.cycles.len(), 100, "one cycle per 10 ms for 1 s");
        assert!(
            (n.cycles[0].1 - 1_000.0).abs() < 1e-9,
            "cycles get wall time"
        );
        assert!((clock.mono().secs() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn an_input_driven_node_sleeps_at_most_max_sleep_and_reads_everything_after_a_timeout() {
        let clock = MockClock::new(0.0);
        let mut n = Scripted::new(&clock, None);
        let stop = AtomicBool::new(false);
        run(&mut n, &clock, idle(&clock), &cfg(1.0), &stop).expect("runs");
        assert_eq!(n.cycles.len(), 10, "1 s in waits of MAX_SLEEP (100 ms)");
        assert!(n.cycles.iter().all(|(w, _)| *w == Woken::All));
    }

    #[test]
    fn woken_keys_are_passed_on_and_discovery_runs_once_a_second() {
        let clock = MockClock::new(0.0);
        let mut n = Scripted::new(&clock, None);
        n.discover_finds_at = Some(2);
        let stop = AtomicBool::new(false);
        // an input with key 3 every 20 ms
        let wait = |_deadline: Instant| {
            clock.advance(Duration::from_millis(20));
            Ok(vec![3])
        };
        run(&mut n, &clock, wait, &cfg(2.5), &stop).expect("runs");
        assert_eq!(
            n.discoveries.len(),
            3,
            "at 0, 1 and 2 s: {:?}",
            n.discoveries
        );
        assert_eq!(n.cycles[1].0, Woken::Keys(vec![3]));
        // the cycle after the discovery that found something reads everything
        let at_1s = n
            .cycles
            .iter()
            .position(|(_, t)| (*t - 1.0).abs() < 1e-9)
            .expect("a cycle at 1 s");
        assert_eq!(n.cycles[at_1s].0, Woken::All);
        // and otherwise a full read at least every MAX_SLEEP
        let full = n.cycles.iter().filter(|(w, _)| *w == Woken::All).count();
        assert!((25..=27).contains(&full), "{full} full reads in 2.5 s");
    }

    #[test]
    fn the_stats_line_comes_every_stats_period() {
        let clock = MockClock::new(0.0);
        let mut n = Scripted::new(&clock, Some(Duration::from_millis(50)));
        let stop = AtomicBool::new(false);
        run(&mut n, &clock, idle(&clock), &cfg(35.0), &stop).expect("runs");
        assert_eq!(n.reports.len(), 3, "at 10, 20, 30 s: {:?}", n.reports);
    }

    #[test]
    fn the_stop_flag_ends_the_loop_before_the_next_cycle() {
        let clock = MockClock::new(0.0);
        let mut n = Scripted::new(&clock, Some(Duration::from_millis(10)));
        let stop = AtomicBool::new(false);
        let mut waits = 0;
        let wait = |_d: Instant| {
            waits += 1;
            clock.advance(Duration::from_millis(10));
            if waits == 5 {
                stop.store(true, Ordering::SeqCst);
            }
            Ok(Vec::new())
        };
        let end = run(
            &mut n,
            &clock,
            wait,
            &LoopConfig::new("READY", None, false),
            &stop,
        );
        assert_eq!(end, Ok(LoopEnd::Stopped));
        assert_eq!(n.cycles.len(), 5);
        assert!(n.discoveries.is_empty(), "discovery off");
    }

    #[test]
    fn a_dead_transport_ends_the_loop_within_one_full_cycle() {
        struct Dies {
            cycles: usize,
        }
        impl NodeLoop for Dies {
            type Error = String;
            fn cycle(&mut self, _: &Woken, _: WallTime) -> Result<(), String> {
                self.cycles += 1;
                Ok(())
            }
            fn next_due(&self, now: MonoTime) -> Option<MonoTime> {
                Some(now.after(Duration::from_millis(10)))
            }
            fn report(&mut self, _: WallTime) {}
            fn transport_alive(&self) -> bool {
                self.cycles < 3
            }
        }
        let clock = MockClock::new(0.0);
        let mut node = Dies { cycles: 0 };
        let stop = AtomicBool::new(false);
        let end = run(&mut node, &clock, idle(&clock), &cfg(10.0), &stop);
        assert_eq!(end, Ok(LoopEnd::TransportDead));
        assert_eq!(node.cycles, 3);
    }

    #[test]
    fn a_node_that_is_finished_ends_the_loop_after_that_cycle() {
        struct Lands {
            cycles: usize,
            rate: FixedRate,
            due: MonoTime,
            clock: MockClock,
        }
        impl NodeLoop for Lands {
            type Error = String;
            fn cycle(&mut self, _: &Woken, _: WallTime) -> Result<(), String> {
                self.cycles += 1;
                self.due = self.rate.advance(self.clock.mono());
                Ok(())
            }
            fn next_due(&self, _now: MonoTime) -> Option<MonoTime> {
                Some(self.due)
            }
            fn report(&mut self, _: WallTime) {}
            fn finished(&self) -> bool {
                self.cycles == 50
            }
        }
        let clock = MockClock::new(0.0);
        let mut node = Lands {
            cycles: 0,
            rate: FixedRate::new(100.0, clock.mono()),
            due: MonoTime(0.0),
            clock: clock.clone(),
        };
        let stop = AtomicBool::new(false);
        let end = run(&mut node, &clock, idle(&clock), &cfg(10.0), &stop);
        assert_eq!(end, Ok(LoopEnd::Finished));
        assert_eq!(node.cycles, 50);
        assert!(
            (clock.mono().secs() - 0.49).abs() < 1e-6,
            "{:?}",
            clock.mono()
        );
    }

    #[test]
    fn a_fixed_rate_keeps_its_period_and_rebases_after_an_overrun() {
        let mut r = FixedRate::new(100.0, MonoTime(0.0));
        assert_eq!(r.advance(MonoTime(0.002)), MonoTime(0.01));
        assert!((r.advance(MonoTime(0.012)).secs() - 0.02).abs() < 1e-12);
        // a 50 ms overrun: due at once, then one period on, no burst of missed cycles
        assert_eq!(r.advance(MonoTime(0.07)), MonoTime(0.07));
        assert!((r.advance(MonoTime(0.071)).secs() - 0.08).abs() < 1e-12);
        assert_eq!(FixedRate::new(1e6, MonoTime(0.0)).period_s(), 1e-3);
    }

    #[test]
    fn an_error_in_a_cycle_ends_the_loop_with_that_error() {
        let clock = MockClock::new(0.0);
        let mut n = Scripted::new(&clock, Some(Duration::from_millis(10)));
        n.fail_at_cycle = Some(3);
        let stop = AtomicBool::new(false);
        let end = run(&mut n, &clock, idle(&clock), &cfg(10.0), &stop);
        assert_eq!(end, Err("publish failed".to_string()));
        assert_eq!(n.cycles.len(), 3);
    }
}
