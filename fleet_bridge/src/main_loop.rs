//! The fixed-rate loop of the `fleet_bridge` node and its startup discovery of crazyswarm2
//! services, generic over I/O and clock: `crate::ros` runs exactly these functions with DDS I/O
//! and the wall clock, and the tests run them with fakes and a simulated clock.
//!
//! One thread ticks every drone in turn and never waits on a drone: a backend only queues work
//! ([`FleetBackend`]'s contract; the crazyswarm2 backend sends a request and polls its answer
//! later), so a drone whose services are slow or silent cannot delay the others' setpoints
//! (guarded by `tests/main_loop.rs`). The loop measures itself ([`LoopStats`]) and logs the
//! figures when it ends, so a run shows whether the bridge itself ever stalled.

use crate::backend::FleetBackend;
use crate::node::{BridgeNode, Exit};
use crate::safety::DroneHealth;
use crazyswarm2::DroneId;
use fleet::FrameMotion;
use msg::geometry_msgs::msg::{PoseStamped, Twist};
use std::collections::BTreeMap;
use std::time::Instant;

/// Monotonic clock of the loop, s since an arbitrary origin.
pub trait Clock {
    /// Current time, s.
    fn now(&mut self) -> f64;
    /// Sleep until `t` s (returns at once if `t` has passed).
    fn sleep_until(&mut self, t: f64);
}

/// The process's monotonic clock, s since [`WallClock::new`].
#[derive(Debug, Clone, Copy)]
pub struct WallClock {
    t0: Instant,
}

impl WallClock {
    /// A clock starting at 0 now.
    pub fn new() -> Self {
        Self { t0: Instant::now() }
    }
}

impl Default for WallClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for WallClock {
    fn now(&mut self) -> f64 {
        self.t0.elapsed().as_secs_f64()
    }
    fn sleep_until(&mut self, t: f64) {
        let dt = t - self.now();
        if dt > 0.0 {
            std::thread::sleep(std::time::Duration::from_secs_f64(dt));
        }
    }
}

/// Everything received since the previous cycle.
#[derive(Debug, Clone, Default)]
pub struct Inputs {
    /// `/<id>/pose` messages with their publisher's GID (`None` if unknown), oldest first.
    pub poses: Vec<(DroneId, PoseStamped, Option<String>)>,
    /// `/<id>/cmd_vel` messages with their writer's GID (`None` if unknown), oldest first.
    pub twists: Vec<(DroneId, Twist, Option<String>)>,
    /// `/emergency_stop` was called or published on.
    pub emergency_stop: bool,
}

/// The node's I/O as the loop sees it. Every method returns at once.
pub trait LoopIo {
    /// SIGINT/SIGTERM received so far by the process.
    fn signals(&self) -> usize;
    /// Messages received since the previous call.
    fn receive(&mut self) -> Inputs;
    /// Publish health records on `/<id>/health`.
    fn publish_health(&mut self, health: &[DroneHealth]);
    /// Publishes the model frame (`frame.stamp_s` is on the loop clock: stamp it now).
    fn publish_frame(&mut self, _frame: &FrameMotion, _moving: bool) {}
    /// Take-off ordered: `connected` of `drones` drones fly.
    fn ready(&mut self, _drones: usize, _connected: usize) {}
    /// The middleware still moves messages (false once its DDS threads ended).
    fn transport_alive(&self) -> bool {
        true
    }
    /// A fresh middleware (participant and every endpoint) in place of a dead one, the drones'
    /// state untouched; `Err` if it could not be made (the loop tries again, then gives up).
    fn restart_transport(&mut self) -> Result<(), String> {
        Err("this I/O cannot restart its transport".into())
    }
    /// The `n`-th restart succeeded (the ROS I/O tells `anseroids launch` on stdout).
    fn transport_restarted(&mut self, _n: u64) {}
}

/// After a failed transport restart, the next attempt comes this much later, s.
const RESTART_RETRY_S: f64 = 0.5;
/// Failed restarts in a row after which the bridge exits ([`Exit::TransportDead`]): with no
/// middleware it can neither command nor hear anything.
const MAX_FAILED_RESTARTS: u32 = 5;

/// Timing of the loop over a run (s on the loop clock).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoopStats {
    /// Cycles run.
    pub ticks: u64,
    /// Longest time one cycle took (receive, tick, publish), s.
    pub longest_cycle_s: f64,
    /// Longest time between the starts of two consecutive cycles, s (one period when healthy).
    pub longest_interval_s: f64,
    /// Cycles that started more than two periods after the previous one.
    pub late_cycles: u64,
    /// Times the transport was found dead and restarted in-process.
    pub transport_restarts: u64,
}

/// Fixed-rate schedule: the next cycle starts at the next multiple of the period; after an
/// overrun it re-bases instead of bursting to catch up.
#[derive(Debug, Clone, Copy)]
struct Rate {
    period: f64,
    next: f64,
}

impl Rate {
    fn new(hz: f64, now: f64) -> Self {
        let period = 1.0 / hz.clamp(0.1, 1000.0);
        Self {
            period,
            next: now + period,
        }
    }
    fn sleep(&mut self, clock: &mut impl Clock) {
        let now = clock.now();
        if self.next > now {
            clock.sleep_until(self.next);
            self.next += self.period;
        } else {
            self.next = now + self.period;
        }
    }
}

/// Connect, order the take-off, then run cycles at `rate_hz` until the node exits. Returns how
/// the run ended and the loop's timing.
pub fn run_loop<B: FleetBackend>(
    io: &mut impl LoopIo,
    logic: &mut BridgeNode<B>,
    rate_hz: f64,
    clock: &mut impl Clock,
) -> (Exit, LoopStats) {
    let mut stats = LoopStats::default();
    if io.signals() > 0 {
        tracing::info!("signal during startup: exiting before take-off");
        return (Exit::Done, stats);
    }
    let drones = logic.bridge().config().drones.len();
    let connected = logic.start(clock.now());
    tracing::info!(connected, drones, "take-off ordered");
    io.ready(drones, connected);
    let mut signals_seen = 0;
    let mut rate = Rate::new(rate_hz, clock.now());
    let mut prev_start: Option<f64> = None;
    let mut last_late_warning: Option<f64> = None;
    let mut last_restart_try: Option<f64> = None;
    let mut failed_restarts = 0u32;
    loop {
        let now = clock.now();
        stats.ticks += 1;
        if let Some(p) = prev_start {
            let interval = now - p;
            stats.longest_interval_s = stats.longest_interval_s.max(interval);
            if interval > 2.0 * rate.period {
                stats.late_cycles += 1;
                if last_late_warning.is_none_or(|t| now - t >= 1.0) {
                    last_late_warning = Some(now);
                    tracing::warn!(
                        "bridge cycle late: {:.0} ms since the previous one (period {:.0} ms)",
                        interval * 1e3,
                        rate.period * 1e3
                    );
                }
            }
        }
        prev_start = Some(now);
        if !io.transport_alive() && last_restart_try.is_none_or(|t| now - t >= RESTART_RETRY_S) {
            last_restart_try = Some(now);
            tracing::error!("DDS transport dead (RustDDS threads ended): restarting it in-process");
            match io.restart_transport() {
                Ok(()) => {
                    failed_restarts = 0;
                    stats.transport_restarts += 1;
                    io.transport_restarted(stats.transport_restarts);
                    tracing::warn!(
                        "transport restarted in {:.0} ms ({} so far)",
                        (clock.now() - now) * 1e3,
                        stats.transport_restarts
                    );
                }
                Err(e) => {
                    failed_restarts += 1;
                    tracing::error!("transport restart failed ({failed_restarts}): {e}");
                    if failed_restarts >= MAX_FAILED_RESTARTS {
                        return (Exit::TransportDead, stats);
                    }
                }
            }
        }
        let signals = io.signals();
        if signals > signals_seen {
            signals_seen = signals;
            if signals >= 2 {
                tracing::error!("second signal: exiting without waiting for the landing");
                return (Exit::LandTimeout, stats);
            }
            logic.on_shutdown(now);
        }
        let inputs = io.receive();
        if inputs.emergency_stop {
            logic.on_emergency_stop();
        }
        for (id, m, from) in &inputs.poses {
            logic.on_pose(id, m, from.as_deref(), now);
        }
        for (id, m, from) in &inputs.twists {
            logic.on_twist(id, m, from.as_deref(), now);
        }
        let out = logic.tick(now);
        if let Some((frame, moving)) = &out.frame {
            io.publish_frame(frame, *moving);
        }
        if !out.health.is_empty() {
            io.publish_health(&out.health);
        }
        stats.longest_cycle_s = stats.longest_cycle_s.max(clock.now() - now);
        if let Some(e) = out.exit {
            tracing::info!(
                ?e,
                ticks = stats.ticks,
                "bridge run ended; loop timing: longest cycle {:.1} ms, longest interval {:.1} ms, \
                 late cycles {}, transport restarts {}",
                stats.longest_cycle_s * 1e3,
                stats.longest_interval_s * 1e3,
                stats.late_cycles,
                stats.transport_restarts
            );
            return (e, stats);
        }
        rate.sleep(clock);
    }
}

/// How startup looks for each drone's crazyswarm2 services.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscoveryPolicy {
    /// Give up on the drones still missing after this long, s.
    pub deadline_s: f64,
    /// First retry of a missing drone after this long, s; doubled per miss.
    pub first_retry_s: f64,
    /// Longest interval between two probes of one drone, s.
    pub max_retry_s: f64,
    /// A drone still missing this long after the start is reported by name, s (discovery of
    /// a healthy fleet takes a moment; no warning for that).
    pub first_report_s: f64,
    /// ... and again this often, s.
    pub report_every_s: f64,
}

impl Default for DiscoveryPolicy {
    fn default() -> Self {
        Self {
            deadline_s: 30.0,
            first_retry_s: 0.1,
            max_retry_s: 1.0,
            first_report_s: 2.0,
            report_every_s: 5.0,
        }
    }
}

/// Result of [`discover`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Discovered {
    /// Drones whose services were all found, with the time it took, s.
    pub found: BTreeMap<DroneId, f64>,
    /// Drones still missing at the deadline, with what was missing last.
    pub missing: BTreeMap<DroneId, String>,
    /// Startup was cancelled (signal) before the end.
    pub cancelled: bool,
}

#[derive(Debug, Clone)]
struct Probe {
    next_at: f64,
    backoff: f64,
    reported_at: Option<f64>,
    last_miss: String,
}

/// Probe every drone until all are found, the deadline passes or `cancelled()`; a missing drone is
/// retried with exponential backoff and reported by name (what is missing, for how long) at
/// [`DiscoveryPolicy::report_every_s`]. `probe` returns `Err(what is missing)`; it must be short
/// (a bounded wait of a few ms). Drones are probed round-robin, so one missing drone never keeps
/// the others from being found.
pub fn discover(
    ids: &[DroneId],
    policy: &DiscoveryPolicy,
    clock: &mut impl Clock,
    mut probe: impl FnMut(&DroneId) -> Result<(), String>,
    mut cancelled: impl FnMut() -> bool,
) -> Discovered {
    let t0 = clock.now();
    let mut out = Discovered::default();
    let mut pending: BTreeMap<DroneId, Probe> = ids
        .iter()
        .map(|id| {
            (
                id.clone(),
                Probe {
                    next_at: t0,
                    backoff: policy.first_retry_s,
                    reported_at: None,
                    last_miss: String::from("not probed yet"),
                },
            )
        })
        .collect();
    while !pending.is_empty() {
        if cancelled() {
            out.cancelled = true;
            break;
        }
        let now = clock.now();
        let due: Vec<DroneId> = pending
            .iter()
            .filter(|(_, p)| p.next_at <= now)
            .map(|(id, _)| id.clone())
            .collect();
        for id in due {
            let r = probe(&id);
            let now = clock.now();
            let Some(p) = pending.get_mut(&id) else {
                continue;
            };
            match r {
                Ok(()) => {
                    tracing::info!(drone = %id, after_s = now - t0, "crazyswarm2 services found");
                    out.found.insert(id.clone(), now - t0);
                    pending.remove(&id);
                }
                Err(miss) => {
                    if p.reported_at
                        .is_none_or(|t| now - t >= policy.report_every_s)
                    {
                        tracing::warn!(
                            drone = %id,
                            "waiting for the crazyswarm2 services of /{id}: {miss} ({:.1} s of {:.0} s)",
                            now - t0,
                            policy.deadline_s
                        );
                        p.reported_at = Some(now);
                    }
                    p.last_miss = miss;
                    p.next_at = now + p.backoff;
                    p.backoff = (p.backoff * 2.0).min(policy.max_retry_s);
                }
            }
        }
        let now = clock.now();
        if pending.is_empty() || now - t0 >= policy.deadline_s {
            break;
        }
        let next = pending
            .values()
            .map(|p| p.next_at)
            .fold(f64::INFINITY, f64::min)
            .min(t0 + policy.deadline_s);
        // Short naps keep a signal from waiting for a long backoff.
        clock.sleep_until(next.min(now + 0.1));
    }
    for (id, p) in pending {
        if !out.cancelled {
            tracing::error!(
                drone = %id,
                "crazyswarm2 services of /{id} not found within {:.0} s ({}): it stays on the \
                 ground and is never commanded",
                policy.deadline_s,
                p.last_miss
            );
        }
        out.missing.insert(id, p.last_miss);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;
    use std::rc::Rc;

    /// Simulated clock shared with the probe: sleeping jumps to the wake-up time.
    #[derive(Debug, Clone, Default)]
    struct SimClock(Rc<Cell<f64>>);

    impl Clock for SimClock {
        fn now(&mut self) -> f64 {
            self.0.get()
        }
        fn sleep_until(&mut self, t: f64) {
            self.0.set(self.0.get().max(t));
        }
    }

    fn ids(n: usize) -> Vec<DroneId> {
        (1..=n).map(|i| DroneId::new(format!("cf{i}"))).collect()
    }

    fn number(id: &DroneId) -> f64 {
        id.as_str()[2..].parse().unwrap_or(0.0)
    }

    #[test]
    fn discovery_waits_for_late_drones_and_gives_up_only_on_the_missing_one() {
        let policy = DiscoveryPolicy {
            deadline_s: 20.0,
            ..DiscoveryPolicy::default()
        };
        let mut clock = SimClock::default();
        let t = clock.0.clone();
        let mut seen = Vec::new();
        // cf1..cf10 show up one second apart (discovery under load); cf11 never does.
        let r = discover(
            &ids(11),
            &policy,
            &mut clock,
            |id| {
                seen.push((id.clone(), t.get()));
                if number(id) <= 10.0 && t.get() >= number(id) {
                    Ok(())
                } else {
                    Err(format!("/{id}/takeoff"))
                }
            },
            || false,
        );
        assert_eq!(r.found.len(), 10, "{r:?}");
        assert_eq!(
            r.missing.keys().map(DroneId::as_str).collect::<Vec<_>>(),
            vec!["cf11"]
        );
        assert!(r.missing.values().all(|m| m.contains("/cf11/takeoff")));
        for (id, after) in &r.found {
            let n = number(id);
            assert!(
                (n..=n + 1.0 + 1e-9).contains(after),
                "{id} found {after} s in: retried at least every second"
            );
        }
        let end = clock.0.get();
        assert!(
            (20.0..20.2).contains(&end),
            "gives up at the deadline: {end}"
        );
        let cf11 = seen.iter().filter(|(id, _)| id.as_str() == "cf11").count();
        assert!(
            (15..=30).contains(&cf11),
            "a missing drone is retried with backoff, not spun on: {cf11} probes in 20 s"
        );
        assert!(!r.cancelled);
    }

    #[test]
    fn discovery_ends_as_soon_as_every_drone_is_found_or_on_a_signal() {
        let policy = DiscoveryPolicy::default();
        let mut clock = SimClock::default();
        let r = discover(&ids(5), &policy, &mut clock, |_| Ok(()), || false);
        assert_eq!(r.found.len(), 5);
        assert_eq!(clock.0.get(), 0.0, "no wait when everything is there");

        let mut clock = SimClock::default();
        let t = clock.0.clone();
        let r = discover(
            &ids(2),
            &policy,
            &mut clock,
            |_| Err("/x/takeoff".into()),
            || t.get() >= 3.0,
        );
        assert!(r.cancelled && r.found.is_empty() && r.missing.len() == 2);
        assert!(clock.0.get() < 3.2, "a signal ends the wait within a nap");
    }
}
