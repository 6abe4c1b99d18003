//! When event-driven nodes may publish: a per-key rate cap and the wake node's publish
//! schedule. Pure (times are arguments, on whichever clock the caller runs: [`Stamp`]).

use crate::Stamp;
use std::collections::BTreeMap;

/// Margin of the nodes' rate caps over the configured rate: a cap at exactly the input's rate
/// never recovers from a delay (after one late input every later one is held by the same lag,
/// for good), and a mocap clock a little faster than ours would be held too; at 1.25 × the
/// rate a backlog drains by a quarter period per input, and a flood is still held near the
/// configured rate.
pub const RATE_HEADROOM: f64 = 1.25;

/// At most `rate_hz` events per key per second on average, with up to `burst` back to back
/// (generic cell rate algorithm: each event pushes the key's theoretical arrival time one
/// interval on; an event is allowed while that time is at most `(burst − 1)` intervals ahead).
///
/// A burst of 2 lets a stream at exactly the cap through despite arrival jitter (one input a
/// little early after one a little late), while a flood is held to the cap.
#[derive(Debug, Clone)]
pub struct RateCap<T: Stamp> {
    interval_s: f64,
    tolerance_s: f64,
    tat: BTreeMap<String, T>,
}

impl<T: Stamp> RateCap<T> {
    /// `rate_hz` > 0 (the fleet file validates it; smaller values are clamped to 1 mHz),
    /// `burst` ≥ 1 (0 is taken as 1).
    pub fn new(rate_hz: f64, burst: u32) -> Self {
        let interval_s = 1.0 / rate_hz.max(1e-3);
        Self {
            interval_s,
            tolerance_s: interval_s * f64::from(burst.max(1) - 1),
            tat: BTreeMap::new(),
        }
    }

    /// Minimum mean spacing of events per key, s.
    pub fn interval_s(&self) -> f64 {
        self.interval_s
    }

    /// Earliest time at which [`RateCap::try_acquire`] for `key` succeeds (−∞ s for a key
    /// never seen).
    pub fn next_allowed(&self, key: &str) -> T {
        self.tat
            .get(key)
            .map_or(T::from_secs(f64::NEG_INFINITY), |&t| t - self.tolerance_s)
    }

    /// Takes one event for `key` at `now` if the cap allows it.
    pub fn try_acquire(&mut self, key: &str, now: T) -> bool {
        if now < self.next_allowed(key) {
            return false;
        }
        let held = self.tat.get(key).copied().unwrap_or(now);
        let tat = if held > now { held } else { now } + self.interval_s;
        self.tat.insert(key.to_string(), tat);
        true
    }
}

/// The wake node's schedule: a drone's field is due as soon as a new pose of that drone
/// arrives, unless its [`RateCap`] is exhausted; then it is held (not dropped) until the cap
/// allows it, and published once, from the poses held by then.
#[derive(Debug, Clone)]
pub struct PublishSchedule<T: Stamp> {
    cap: RateCap<T>,
    /// Drones with a pose not yet reflected in a published field → (arrival of the newest
    /// one; already counted as held).
    pending: BTreeMap<String, (T, bool)>,
    held: u64,
}

impl<T: Stamp> PublishSchedule<T> {
    /// Per drone at most `rate_hz` fields per second on average, bursts of `burst`.
    pub fn new(rate_hz: f64, burst: u32) -> Self {
        Self {
            cap: RateCap::new(rate_hz, burst),
            pending: BTreeMap::new(),
            held: 0,
        }
    }

    /// A new pose of `id` arrived at `arrival`.
    pub fn on_input(&mut self, id: &str, arrival: T) {
        let e = self
            .pending
            .entry(id.to_string())
            .or_insert((arrival, false));
        if arrival > e.0 {
            e.0 = arrival;
        }
    }

    /// The drones whose field is to be published at `now`, each with the arrival time of its
    /// newest pose; they leave the pending set (the cap counts them).
    pub fn due(&mut self, now: T) -> Vec<(String, T)> {
        let mut out = Vec::new();
        let cap = &mut self.cap;
        let held = &mut self.held;
        self.pending.retain(|id, (arrival, counted)| {
            if cap.try_acquire(id, now) {
                out.push((id.clone(), *arrival));
                false
            } else {
                *held += u64::from(!*counted);
                *counted = true;
                true
            }
        });
        out
    }

    /// Earliest time a held drone becomes due; `None` if none is held.
    pub fn next_due(&self) -> Option<T> {
        self.pending
            .keys()
            .map(|id| self.cap.next_allowed(id))
            .min_by(|a, b| a.secs().total_cmp(&b.secs()))
    }

    /// Drones held back by the cap right now.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }

    /// Fields held back by the cap (published late) so far.
    pub fn held(&self) -> u64 {
        self.held
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::WallTime as W;

    #[test]
    fn stream_at_the_cap_with_jitter_passes_whole() {
        let mut c = RateCap::<W>::new(100.0, 2);
        // 10 ms spacing, alternately 3 ms late and on time
        for k in 0..200 {
            let t = k as f64 * 0.01 + if k % 2 == 1 { 0.003 } else { 0.0 };
            assert!(c.try_acquire("cf1", W(t)), "event {k} at {t} refused");
        }
    }

    #[test]
    fn flood_is_held_to_the_rate_after_the_burst() {
        let mut c = RateCap::<W>::new(100.0, 2);
        // 1 kHz for 1 s: 2 (burst) + one per 10 ms after the first
        let allowed = (0..1000)
            .filter(|k| c.try_acquire("cf1", W(*k as f64 * 0.001)))
            .count();
        assert!((100..=102).contains(&allowed), "{allowed} of 1000 allowed");
        // keys are independent
        assert!(c.try_acquire("cf2", W(0.5)));
    }

    #[test]
    fn a_cap_with_burst_one_allows_one_event_per_interval_per_key() {
        let mut c = RateCap::<W>::new(1.0, 1);
        assert!(c.try_acquire("a", W(0.0)));
        assert!(!c.try_acquire("a", W(0.5)));
        assert!(c.try_acquire("b", W(0.5)));
        assert!(c.try_acquire("a", W(1.0)));
    }

    #[test]
    fn next_allowed_is_when_acquire_succeeds_again() {
        let mut c = RateCap::<W>::new(100.0, 1);
        assert_eq!(c.next_allowed("a"), W(f64::NEG_INFINITY));
        assert!(c.try_acquire("a", W(1.0)));
        assert!(!c.try_acquire("a", W(1.005)));
        let t = c.next_allowed("a");
        assert!((t.secs() - 1.01).abs() < 1e-12, "{t}");
        assert!(c.try_acquire("a", t));
    }

    #[test]
    fn burst_is_published_once_and_a_held_drone_is_due_when_the_cap_allows() {
        let mut s = PublishSchedule::<W>::new(100.0, 1);
        s.on_input("cf1", W(0.0));
        assert_eq!(s.due(W(0.0)), vec![("cf1".to_string(), W(0.0))]);
        // five poses of cf1 within 4 ms, and one of cf2
        for k in 1..=5 {
            s.on_input("cf1", W(0.001 * k as f64));
        }
        s.on_input("cf2", W(0.002));
        assert_eq!(s.due(W(0.005)), vec![("cf2".to_string(), W(0.002))]);
        assert_eq!((s.pending(), s.next_due()), (1, Some(W(0.01))));
        assert!(s.due(W(0.009)).is_empty(), "held until the cap allows");
        assert_eq!(s.held(), 1, "one field held, however often it was refused");
        // one field for the whole burst, with the newest arrival
        assert_eq!(s.due(W(0.01)), vec![("cf1".to_string(), W(0.005))]);
        assert_eq!((s.pending(), s.next_due()), (0, None));
        assert!(s.due(W(0.5)).is_empty(), "nothing due without a new pose");
    }

    #[test]
    fn a_delay_is_not_carried_forward_with_headroom_but_is_at_the_exact_rate() {
        // a 100 Hz pose stream whose 10th pose comes 15 ms late (the rest on time)
        let arrivals: Vec<W> = (0..60)
            .map(|k| W(k as f64 * 0.01 + if k == 10 { 0.015 } else { 0.0 }))
            .collect();
        let lag_after = |cap_hz: f64| {
            let mut s = PublishSchedule::<W>::new(cap_hz, 2);
            let mut last_lag = 0.0;
            for (k, &a) in arrivals.iter().enumerate() {
                s.on_input("cf1", a);
                // publish at the arrival, or when the cap allows (before the next pose)
                let t = if s.due(a).is_empty() {
                    let t = s.next_due().unwrap_or(a);
                    assert_eq!(s.due(t).len(), 1, "pose {k}");
                    t
                } else {
                    a
                };
                last_lag = t - a;
            }
            last_lag
        };
        assert!(lag_after(100.0) > 0.004, "exact cap: the lag stays");
        assert_eq!(
            lag_after(100.0 * RATE_HEADROOM),
            0.0,
            "headroom: the lag drains"
        );
    }
}
