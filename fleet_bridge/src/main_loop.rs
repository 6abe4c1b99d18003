//! The fixed-rate loop of the `fleet_bridge` node and its startup discovery of crazyswarm2
//! services, generic over I/O and clock: `crate::ros` runs exactly these functions with DDS I/O
//! and the system clock, and the tests run them with fakes and a [`node_kit::MockClock`].
//!
//! The loop is `node_kit`'s event loop ([`event_loop::run`]) on a [`FixedRate`] schedule; the
//! bridge ends it itself ([`NodeLoop::finished`]) when its run is over. One thread ticks every
//! drone in turn and never waits on a drone: a backend only queues work ([`FleetBackend`]'s
//! contract; the crazyswarm2 backend sends a request and polls its answer later), so a drone
//! whose services are slow or silent cannot delay the others' setpoints (guarded by
//! `tests/main_loop.rs`). The loop measures itself ([`LoopStats`]) and logs the figures when it
//! ends, so a run shows whether the bridge itself ever stalled.

use crate::backend::FleetBackend;
use crate::node::{BridgeNode, Exit};
use crate::safety::DroneHealth;
use crazyswarm2::DroneId;
use fleet::FrameMotion;
use msg::geometry_msgs::msg::{PoseStamped, Twist};
use node_kit::event_loop::{self, FixedRate, LoopConfig, LoopEnd, NodeLoop, Woken};
use node_kit::{Clock, MonoTime, WallTime};
use std::cell::Cell;
use std::collections::BTreeMap;
use std::convert::Infallible;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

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
    /// Publishes the model frame (stamped on the loop clock: the I/O restamps it on the wall
    /// clock as it publishes).
    fn publish_frame(&mut self, _frame: &FrameMotion<MonoTime>, _moving: bool) {}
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

/// The bridge as a fixed-rate [`NodeLoop`]: one cycle = restart a dead transport, take the
/// signals and inputs, tick, publish.
struct BridgeLoop<'a, I, B: FleetBackend, C> {
    io: &'a mut I,
    logic: &'a mut BridgeNode<B>,
    clock: &'a C,
    rate: FixedRate,
    /// When the next cycle is due (shared with the loop's wait).
    due: &'a Cell<MonoTime>,
    stats: LoopStats,
    signals_seen: usize,
    prev_start: Option<MonoTime>,
    last_late_warning: Option<MonoTime>,
    last_restart_try: Option<MonoTime>,
    failed_restarts: u32,
    exit: Option<Exit>,
}

impl<I: LoopIo, B: FleetBackend, C: Clock> BridgeLoop<'_, I, B, C> {
    /// Notes the cycle's start: its interval from the previous one, a warning if it is late.
    fn measure_interval(&mut self, now: MonoTime) {
        self.stats.ticks += 1;
        if let Some(p) = self.prev_start {
            let interval = now - p;
            self.stats.longest_interval_s = self.stats.longest_interval_s.max(interval);
            let period = self.rate.period_s();
            if interval > 2.0 * period {
                self.stats.late_cycles += 1;
                if self.last_late_warning.is_none_or(|t| now - t >= 1.0) {
                    self.last_late_warning = Some(now);
                    tracing::warn!(
                        "bridge cycle late: {:.0} ms since the previous one (period {:.0} ms)",
                        interval * 1e3,
                        period * 1e3
                    );
                }
            }
        }
        self.prev_start = Some(now);
    }

    /// A dead transport is restarted in-process (every [`RESTART_RETRY_S`] while it fails);
    /// `Some` exit after [`MAX_FAILED_RESTARTS`] failures in a row.
    fn keep_transport(&mut self, now: MonoTime) -> Option<Exit> {
        if self.io.transport_alive()
            || self
                .last_restart_try
                .is_some_and(|t| now - t < RESTART_RETRY_S)
        {
            return None;
        }
        self.last_restart_try = Some(now);
        tracing::error!("DDS transport dead (RustDDS threads ended): restarting it in-process");
        match self.io.restart_transport() {
            Ok(()) => {
                self.failed_restarts = 0;
                self.stats.transport_restarts += 1;
                self.io.transport_restarted(self.stats.transport_restarts);
                tracing::warn!(
                    "transport restarted in {:.0} ms ({} so far)",
                    (self.clock.mono() - now) * 1e3,
                    self.stats.transport_restarts
                );
                None
            }
            Err(e) => {
                self.failed_restarts += 1;
                tracing::error!("transport restart failed ({}): {e}", self.failed_restarts);
                (self.failed_restarts >= MAX_FAILED_RESTARTS).then_some(Exit::TransportDead)
            }
        }
    }

    /// Everything of one cycle but the wait; `Some` when the run is over.
    fn run_cycle(&mut self, now: MonoTime) -> Option<Exit> {
        self.measure_interval(now);
        if let Some(e) = self.keep_transport(now) {
            return Some(e);
        }
        let signals = self.io.signals();
        if signals > self.signals_seen {
            self.signals_seen = signals;
            if signals >= 2 {
                tracing::error!("second signal: exiting without waiting for the landing");
                return Some(Exit::LandTimeout);
            }
            self.logic.on_shutdown(now);
        }
        let inputs = self.io.receive();
        if inputs.emergency_stop {
            self.logic.on_emergency_stop();
        }
        for (id, m, from) in &inputs.poses {
            self.logic.on_pose(id, m, from.as_deref(), now);
        }
        for (id, m, from) in &inputs.twists {
            self.logic.on_twist(id, m, from.as_deref(), now);
        }
        let out = self.logic.tick(now);
        if let Some((frame, moving)) = &out.frame {
            self.io.publish_frame(frame, *moving);
        }
        if !out.health.is_empty() {
            self.io.publish_health(&out.health);
        }
        let took = self.clock.mono() - now;
        self.stats.longest_cycle_s = self.stats.longest_cycle_s.max(took);
        out.exit
    }
}

impl<I: LoopIo, B: FleetBackend, C: Clock> NodeLoop for BridgeLoop<'_, I, B, C> {
    type Error = Infallible;

    fn cycle(&mut self, _woken: &Woken, _wall: WallTime) -> Result<(), Infallible> {
        let now = self.clock.mono();
        // A sim clock whose /clock stalled wakes the wait before the cycle is due (so a
        // signal is still seen): no cycle until sim time moves on.
        if now + 1e-6 < self.due.get() && self.io.signals() == self.signals_seen {
            return Ok(());
        }
        self.exit = self.run_cycle(now);
        self.due.set(self.rate.advance(self.clock.mono()));
        Ok(())
    }
    fn next_due(&self, _now: MonoTime) -> Option<MonoTime> {
        Some(self.due.get())
    }
    fn report(&mut self, _now: WallTime) {}
    fn finished(&self) -> bool {
        self.exit.is_some()
    }
}

/// Connect, order the take-off, then run cycles at `rate_hz` until the node exits. Returns how
/// the run ended and the loop's timing.
pub fn run_loop<B: FleetBackend>(
    io: &mut impl LoopIo,
    logic: &mut BridgeNode<B>,
    rate_hz: f64,
    clock: &impl Clock,
) -> (Exit, LoopStats) {
    if io.signals() > 0 {
        tracing::info!("signal during startup: exiting before take-off");
        return (Exit::Done, LoopStats::default());
    }
    let drones = logic.bridge().config().drones.len();
    let connected = logic.start(clock.mono());
    tracing::info!(connected, drones, "take-off ordered");
    io.ready(drones, connected);
    let due = Cell::new(clock.mono());
    let mut node = BridgeLoop {
        io,
        logic,
        clock,
        rate: FixedRate::new(rate_hz, clock.mono()),
        due: &due,
        stats: LoopStats::default(),
        signals_seen: 0,
        prev_start: None,
        last_late_warning: None,
        last_restart_try: None,
        failed_restarts: 0,
        exit: None,
    };
    // The bridge announces itself (`io.ready`), stops on its own signal rule (first: land,
    // second: give up) and has no stats line of its own: the loop only paces it.
    let cfg = LoopConfig {
        ready_line: None,
        duration: None,
        stats_period: Duration::MAX,
        discovery_period: None,
    };
    let never = AtomicBool::new(false);
    let wait = |_deadline| {
        clock.sleep_until(due.get());
        Ok(Vec::new())
    };
    let end = event_loop::run(&mut node, clock, wait, &cfg, &never);
    let (stats, exit) = (node.stats, node.exit);
    let exit = match (end, exit) {
        (Ok(LoopEnd::Finished), Some(e)) => e,
        // nothing else ends this loop: no duration, a stop flag never set, a transport the
        // bridge restarts itself
        (Ok(other), _) => {
            tracing::error!(?other, "bridge loop ended without an exit");
            Exit::TransportDead
        }
        (Err(never), _) => match never {},
    };
    tracing::info!(
        ?exit,
        ticks = stats.ticks,
        "bridge run ended; loop timing: longest cycle {:.1} ms, longest interval {:.1} ms, \
         late cycles {}, transport restarts {}",
        stats.longest_cycle_s * 1e3,
        stats.longest_interval_s * 1e3,
        stats.late_cycles,
        stats.transport_restarts
    );
    (exit, stats)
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
            deadline_s: crate::config::WAIT_SERVICES_S,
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
    next_at: MonoTime,
    backoff: f64,
    reported_at: Option<MonoTime>,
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
    clock: &impl Clock,
    mut probe: impl FnMut(&DroneId) -> Result<(), String>,
    mut cancelled: impl FnMut() -> bool,
) -> Discovered {
    let t0 = clock.mono();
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
        let now = clock.mono();
        let due: Vec<DroneId> = pending
            .iter()
            .filter(|(_, p)| p.next_at <= now)
            .map(|(id, _)| id.clone())
            .collect();
        for id in due {
            let r = probe(&id);
            let now = clock.mono();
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
        let now = clock.mono();
        if pending.is_empty() || now - t0 >= policy.deadline_s {
            break;
        }
        let next = pending
            .values()
            .map(|p| p.next_at.secs())
            .fold(f64::INFINITY, f64::min)
            .min((t0 + policy.deadline_s).secs());
        // Short naps keep a signal from waiting for a long backoff.
        clock.sleep_until(MonoTime(next.min((now + 0.1).secs())));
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
    use node_kit::MockClock;

    /// Simulated clock shared with the probe: sleeping jumps to the wake-up time.
    fn sim_clock() -> MockClock {
        MockClock::new(0.0)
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
        let clock = sim_clock();
        let t = clock.clone();
        let mut seen = Vec::new();
        // cf1..cf10 show up one second apart (discovery under load); cf11 never does.
        let r = discover(
            &ids(11),
            &policy,
            &clock,
            |id| {
                seen.push((id.clone(), t.mono().secs()));
                if number(id) <= 10.0 && t.mono().secs() >= number(id) {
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
        let end = clock.mono().secs();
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
        let clock = sim_clock();
        let r = discover(&ids(5), &policy, &clock, |_| Ok(()), || false);
        assert_eq!(r.found.len(), 5);
        assert_eq!(clock.mono().secs(), 0.0, "no wait when everything is there");

        let clock = sim_clock();
        let t = clock.clone();
        let r = discover(
            &ids(2),
            &policy,
            &clock,
            |_| Err("/x/takeoff".into()),
            || t.mono().secs() >= 3.0,
        );
        assert!(r.cancelled && r.found.is_empty() && r.missing.len() == 2);
        assert!(
            clock.mono().secs() < 3.2,
            "a signal ends the wait within a nap"
        );
    }
}
