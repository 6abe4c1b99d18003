//! Node time, typed so that the two timebases a node uses cannot be mixed.
//!
//! - [`WallTime`]: the ROS clock, s since the Unix epoch. Header stamps and pose freshness use
//!   it, so a missing stamp can be replaced by the receive time and a stamp means the same on
//!   every host.
//! - [`MonoTime`]: s on a monotonic clock since the clock's start. Loops, deadlines and rates
//!   use it: it never jumps when NTP steps the wall clock.
//!
//! Nodes take a [`Clock`] (copper-rs's `RobotClock` pattern): [`SystemClock`] in production,
//! [`MockClock`] in tests, where time moves only when the test says so. The time types live in
//! the `timebase` crate (re-exported here) so that crates below `node_kit` use them too.
//!
//! Another time source is another [`Clock`]: a ROS `/clock` (simulation time, `use_sim_time`)
//! clock reads both timebases from the latest `/clock` message and sleeps until `/clock`
//! reaches the wanted time ([`Clock::sleep_until`]); nothing else in a node changes.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

pub use timebase::{MonoTime, Stamp, WallTime};

/// Longest sleep of an event loop, so the stop flag and `--duration` are seen promptly.
pub const MAX_SLEEP: Duration = Duration::from_millis(100);

/// The [`Instant`] an event loop waits until for an event due at wall time `t`: never in the
/// past, never more than [`MAX_SLEEP`] ahead (a NaN `t` means "no event": [`MAX_SLEEP`]).
pub fn wait_deadline(clock: &impl Clock, t: WallTime) -> Instant {
    let now = clock.mono();
    let cap = now.0 + MAX_SLEEP.as_secs_f64();
    let at = if t.0.is_nan() {
        cap
    } else {
        clock.mono_at(t).0.clamp(now.0, cap)
    };
    clock.instant(MonoTime(at))
}

/// A node's source of time.
pub trait Clock: Send + Sync {
    /// Now on the monotonic clock.
    fn mono(&self) -> MonoTime;
    /// Now on the wall (ROS) clock.
    fn wall(&self) -> WallTime;
    /// The [`Instant`] at monotonic time `t`, for OS waits (an [`Instant`] never leaves the
    /// clock: outside it, time is [`MonoTime`]).
    fn instant(&self, t: MonoTime) -> Instant;

    /// Blocks until monotonic time `t` (returns at once if it has passed). A test clock jumps
    /// there instead.
    fn sleep_until(&self, t: MonoTime) {
        let at = self.instant(t);
        let now = Instant::now();
        if at > now {
            std::thread::sleep(at - now);
        }
    }

    /// The monotonic time at which the wall clock reads `t` (assuming it does not step).
    fn mono_at(&self, t: WallTime) -> MonoTime {
        let (w, m) = (self.wall(), self.mono());
        let dt = t.0 - w.0;
        MonoTime(m.0 + if dt.is_finite() { dt } else { 0.0 })
    }
}

/// The operating system's clocks.
#[derive(Debug, Clone, Copy)]
pub struct SystemClock {
    start: Instant,
}

impl SystemClock {
    /// A clock whose monotonic time starts at 0 now.
    pub fn new() -> Self {
        Self {
            start: Instant::now(),
        }
    }
}

impl Default for SystemClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for SystemClock {
    fn mono(&self) -> MonoTime {
        MonoTime(self.start.elapsed().as_secs_f64())
    }
    fn wall(&self) -> WallTime {
        WallTime(
            SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64()),
        )
    }
    fn instant(&self, t: MonoTime) -> Instant {
        self.start + Duration::from_secs_f64(t.0.max(0.0))
    }
}

/// A clock for tests: both timebases stand still until [`MockClock::advance`] (or
/// [`MockClock::set`]) moves them together. Clones share the time.
#[derive(Debug, Clone)]
pub struct MockClock {
    /// Monotonic time, ns.
    now_ns: Arc<AtomicU64>,
    /// Wall time at monotonic 0, s.
    wall_at_zero_s: f64,
    start: Instant,
}

impl MockClock {
    /// Monotonic 0 at wall time `wall_at_zero_s`.
    pub fn new(wall_at_zero_s: f64) -> Self {
        Self {
            now_ns: Arc::new(AtomicU64::new(0)),
            wall_at_zero_s,
            start: Instant::now(),
        }
    }
    /// Moves time on by `d`.
    pub fn advance(&self, d: Duration) {
        self.now_ns.fetch_add(d.as_nanos() as u64, Ordering::SeqCst);
    }
    /// Sets monotonic time to `t` (it may go back: tests of out-of-order input need that).
    pub fn set(&self, t: MonoTime) {
        self.now_ns
            .store((t.0.max(0.0) * 1e9) as u64, Ordering::SeqCst);
    }
}

impl Clock for MockClock {
    fn mono(&self) -> MonoTime {
        MonoTime(self.now_ns.load(Ordering::SeqCst) as f64 * 1e-9)
    }
    /// Jumps to `t` if it is later (time never runs back by sleeping).
    fn sleep_until(&self, t: MonoTime) {
        let ns = (t.0.max(0.0) * 1e9) as u64;
        self.now_ns.fetch_max(ns, Ordering::SeqCst);
    }
    fn wall(&self) -> WallTime {
        WallTime(self.wall_at_zero_s + self.mono().0)
    }
    fn instant(&self, t: MonoTime) -> Instant {
        self.start + Duration::from_secs_f64(t.0.max(0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mock_clock_moves_only_when_told_and_both_timebases_together() {
        let c = MockClock::new(1_000.0);
        assert_eq!(c.mono(), MonoTime(0.0));
        assert_eq!(c.wall(), WallTime(1_000.0));
        c.clone().advance(Duration::from_millis(250));
        assert!((c.mono().secs() - 0.25).abs() < 1e-9);
        assert!((c.wall().secs() - 1_000.25).abs() < 1e-9);
    }

    #[test]
    fn a_wall_deadline_maps_to_the_monotonic_time_it_falls_on() {
        let c = MockClock::new(50.0);
        c.advance(Duration::from_secs(2));
        let m = c.mono_at(WallTime(52.5));
        assert!((m.secs() - 2.5).abs() < 1e-9);
        assert_eq!(c.mono_at(WallTime(f64::NAN)), c.mono());
    }

    #[test]
    fn an_event_loop_waits_at_most_max_sleep_and_never_into_the_past() {
        let c = MockClock::new(100.0);
        let base = c.instant(MonoTime(0.0));
        assert_eq!(wait_deadline(&c, WallTime(99.0)), base);
        assert_eq!(
            wait_deadline(&c, WallTime(100.05)) - base,
            Duration::from_millis(50)
        );
        assert_eq!(wait_deadline(&c, WallTime(105.0)) - base, MAX_SLEEP);
        assert_eq!(wait_deadline(&c, WallTime(f64::NAN)) - base, MAX_SLEEP);
    }

    #[test]
    fn a_mock_clock_sleeps_by_jumping_and_never_back() {
        let c = MockClock::new(0.0);
        c.sleep_until(MonoTime(1.5));
        assert_eq!(c.mono(), MonoTime(1.5));
        c.sleep_until(MonoTime(1.0));
        assert_eq!(c.mono(), MonoTime(1.5));
    }

    #[test]
    fn the_system_clock_is_monotonic() {
        let c = SystemClock::new();
        let a = c.mono();
        let b = c.mono();
        assert!(b >= a);
        assert!(c.wall().secs() > 1.6e9, "wall clock is Unix time");
    }
}
