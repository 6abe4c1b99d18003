//! Per-drone flight phases and the fleet-level sequencing rules.
//!
//! `Idle → TakingOff → Hovering → (every active drone up) → Formation → Landing → Landed`.
//! Any airborne phase can go to `Landing` (abort, watchdog, geofence, battery) and any phase to
//! `EmergencyStopped`; a drone whose link is gone becomes `Lost`. The sequencer is pure: it
//! decides transitions; the [`crate::supervisor::Bridge`] performs the backend calls they imply.

use crazyswarm2::DroneId;
use node_kit::MonoTime;
use std::collections::BTreeMap;

/// Flight phase of one drone. Times are on the bridge's monotonic clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FlightPhase {
    /// On the ground, waiting for `start`.
    Idle,
    /// Take-off ordered; `accepted_at` is when the backend accepted it (`None` = not yet sent).
    TakingOff {
        /// Bridge time.
        accepted_at: Option<MonoTime>,
    },
    /// At flight height under the high-level commander, waiting for the others.
    Hovering,
    /// Streaming formation setpoints since `since`.
    Formation {
        /// Bridge time.
        since: MonoTime,
    },
    /// Land ordered; `accepted_at` as for take-off.
    Landing {
        /// Bridge time.
        accepted_at: Option<MonoTime>,
    },
    /// On the ground after a land.
    Landed,
    /// Motors cut by emergency stop (locked until reboot).
    EmergencyStopped,
    /// Link lost; the firmware's own timeouts take over.
    Lost,
}

impl FlightPhase {
    /// True for phases that end a run.
    pub fn is_terminal(&self) -> bool {
        matches!(
            self,
            FlightPhase::Landed | FlightPhase::EmergencyStopped | FlightPhase::Lost
        )
    }
    /// True while the drone may be in the air.
    pub fn is_airborne(&self) -> bool {
        matches!(
            self,
            FlightPhase::TakingOff { .. }
                | FlightPhase::Hovering
                | FlightPhase::Formation { .. }
                | FlightPhase::Landing { .. }
        )
    }
    /// Short name for logs and status messages.
    pub fn name(&self) -> &'static str {
        match self {
            FlightPhase::Idle => "idle",
            FlightPhase::TakingOff { .. } => "taking_off",
            FlightPhase::Hovering => "hovering",
            FlightPhase::Formation { .. } => "formation",
            FlightPhase::Landing { .. } => "landing",
            FlightPhase::Landed => "landed",
            FlightPhase::EmergencyStopped => "emergency_stopped",
            FlightPhase::Lost => "lost",
        }
    }
}

/// Timing of the high-level segments.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SequencerTiming {
    /// Take-off duration, s.
    pub takeoff_s: f64,
    /// Land duration, s.
    pub land_s: f64,
    /// Extra wait after a segment before it counts as done, s.
    pub settle_s: f64,
}

/// Fleet sequencer: phases of every drone plus whether it still belongs to the formation.
#[derive(Debug, Clone)]
pub struct Sequencer {
    timing: SequencerTiming,
    phases: BTreeMap<DroneId, FlightPhase>,
    active: BTreeMap<DroneId, bool>,
    aborted: bool,
}

impl Sequencer {
    /// All drones idle and active.
    pub fn new(ids: impl IntoIterator<Item = DroneId>, timing: SequencerTiming) -> Self {
        let phases: BTreeMap<_, _> = ids.into_iter().map(|id| (id, FlightPhase::Idle)).collect();
        let active = phases.keys().map(|id| (id.clone(), true)).collect();
        Self {
            timing,
            phases,
            active,
            aborted: false,
        }
    }
    /// Phase of one drone.
    pub fn phase(&self, id: &DroneId) -> Option<FlightPhase> {
        self.phases.get(id).copied()
    }
    /// Whether the drone still belongs to the formation.
    pub fn is_active(&self, id: &DroneId) -> bool {
        self.active.get(id).copied().unwrap_or(false)
    }
    /// All drones in order.
    pub fn ids(&self) -> impl Iterator<Item = &DroneId> {
        self.phases.keys()
    }
    /// Set a phase (used by the bridge when a backend call was accepted).
    pub fn set_phase(&mut self, id: &DroneId, phase: FlightPhase) {
        if let Some(p) = self.phases.get_mut(id) {
            *p = phase;
        }
    }
    /// Take a drone out of the formation (it no longer holds the others back).
    pub fn drop_out(&mut self, id: &DroneId) {
        if let Some(a) = self.active.get_mut(id) {
            *a = false;
        }
    }
    /// Begin the run: every idle active drone starts taking off.
    pub fn start(&mut self) {
        if self.aborted {
            return;
        }
        for (id, p) in self.phases.iter_mut() {
            if *p == FlightPhase::Idle && self.active.get(id).copied().unwrap_or(false) {
                *p = FlightPhase::TakingOff { accepted_at: None };
            }
        }
    }
    /// End the run: airborne drones land, idle ones count as landed.
    pub fn abort(&mut self) {
        self.aborted = true;
        for p in self.phases.values_mut() {
            *p = match *p {
                FlightPhase::Idle => FlightPhase::Landed,
                FlightPhase::TakingOff { .. }
                | FlightPhase::Hovering
                | FlightPhase::Formation { .. } => FlightPhase::Landing { accepted_at: None },
                other => other,
            };
        }
    }
    /// True once `abort` was called.
    pub fn is_aborted(&self) -> bool {
        self.aborted
    }
    /// Land one drone (no-op unless airborne and not already landing).
    pub fn land(&mut self, id: &DroneId) {
        if let Some(p) = self.phases.get_mut(id) {
            if matches!(
                p,
                FlightPhase::TakingOff { .. }
                    | FlightPhase::Hovering
                    | FlightPhase::Formation { .. }
            ) {
                *p = FlightPhase::Landing { accepted_at: None };
            }
        }
    }
    /// Time-driven transitions: finished take-offs → Hovering, finished lands → Landed, and
    /// Hovering → Formation for every active drone once all active drones are up.
    pub fn advance(&mut self, now: MonoTime) {
        let t = self.timing;
        for p in self.phases.values_mut() {
            match *p {
                FlightPhase::TakingOff {
                    accepted_at: Some(at),
                } if now - at >= t.takeoff_s + t.settle_s => {
                    *p = FlightPhase::Hovering;
                }
                FlightPhase::Landing {
                    accepted_at: Some(at),
                } if now - at >= t.land_s + t.settle_s => {
                    *p = FlightPhase::Landed;
                }
                _ => {}
            }
        }
        if !self.aborted && self.all_active_up() {
            for (id, p) in self.phases.iter_mut() {
                if *p == FlightPhase::Hovering && self.active.get(id).copied().unwrap_or(false) {
                    *p = FlightPhase::Formation { since: now };
                }
            }
        }
    }
    /// True when at least one drone is active and every active drone hovers or flies formation.
    pub fn all_active_up(&self) -> bool {
        let mut any = false;
        for (id, p) in &self.phases {
            if self.is_active(id) {
                any = true;
                if !matches!(p, FlightPhase::Hovering | FlightPhase::Formation { .. }) {
                    return false;
                }
            }
        }
        any
    }
    /// True when every drone is in a terminal phase.
    pub fn is_finished(&self) -> bool {
        self.phases.values().all(FlightPhase::is_terminal)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use node_kit::MonoTime as M;

    fn seq() -> Sequencer {
        Sequencer::new(
            ["a", "b"].map(DroneId::from),
            SequencerTiming {
                takeoff_s: 2.0,
                land_s: 2.0,
                settle_s: 0.5,
            },
        )
    }

    #[test]
    fn formation_waits_until_every_active_drone_hovers() {
        let mut s = seq();
        let (a, b) = (DroneId::from("a"), DroneId::from("b"));
        s.start();
        s.set_phase(
            &a,
            FlightPhase::TakingOff {
                accepted_at: Some(M(0.0)),
            },
        );
        s.set_phase(
            &b,
            FlightPhase::TakingOff {
                accepted_at: Some(M(1.0)),
            },
        );
        s.advance(M(2.6));
        assert_eq!(s.phase(&a), Some(FlightPhase::Hovering));
        assert!(matches!(s.phase(&b), Some(FlightPhase::TakingOff { .. })));
        s.advance(M(3.5));
        assert_eq!(s.phase(&a), Some(FlightPhase::Formation { since: M(3.5) }));
        assert_eq!(s.phase(&b), Some(FlightPhase::Formation { since: M(3.5) }));
    }

    #[test]
    fn dropped_drone_does_not_hold_back_formation() {
        let mut s = seq();
        let (a, b) = (DroneId::from("a"), DroneId::from("b"));
        s.start();
        s.set_phase(
            &a,
            FlightPhase::TakingOff {
                accepted_at: Some(M(0.0)),
            },
        );
        s.drop_out(&b);
        s.set_phase(&b, FlightPhase::Lost);
        s.advance(M(3.0));
        assert!(matches!(s.phase(&a), Some(FlightPhase::Formation { .. })));
    }

    #[test]
    fn abort_lands_airborne_and_finishes_idle() {
        let mut s = seq();
        let (a, b) = (DroneId::from("a"), DroneId::from("b"));
        s.set_phase(&a, FlightPhase::Formation { since: M(0.0) });
        s.abort();
        assert_eq!(
            s.phase(&a),
            Some(FlightPhase::Landing { accepted_at: None })
        );
        assert_eq!(s.phase(&b), Some(FlightPhase::Landed));
        s.start();
        assert_eq!(
            s.phase(&b),
            Some(FlightPhase::Landed),
            "no restart after abort"
        );
        s.set_phase(
            &a,
            FlightPhase::Landing {
                accepted_at: Some(M(1.0)),
            },
        );
        s.advance(M(3.4));
        assert!(!s.is_finished());
        s.advance(M(3.5));
        assert!(s.is_finished());
    }
}
