//! Respawn (`fleet.respawn`): which node that dies in flight `anseroids launch` starts again,
//! when, and how often, as `ros2 launch`'s `respawn` does. A pure function of the deaths it is
//! told of; the launcher does the spawning and the clock.

use std::collections::BTreeMap;

use fleet::fleet_file::RespawnConfig;

/// What to do with a node that died in flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Decision {
    /// Start it again `after_s` seconds from its death; this is restart number `attempt`.
    Restart {
        /// Delay, s.
        after_s: f64,
        /// 1 for the first restart of this node.
        attempt: u32,
    },
    /// Its restarts are used up: it stays dead (its drone lands after `lab.command_hold_s`).
    GiveUp {
        /// Restarts it had.
        tries: u32,
    },
    /// Not a node that is respawned (the recorder, the mock fleet: their loss ends the
    /// flight's record or its drones, a restart would hide that).
    NotRespawned,
}

/// The nodes respawned: a controller (`<id>/anseroid`), the wake node (`wake_sim`) and the
/// composed process of `per_host` (`host`), each holding no flight state a restart loses
/// (the bridge keeps the drones, the controllers rebuild their V order from the poses).
pub fn is_respawned(name: &str) -> bool {
    name.ends_with("/anseroid") || name == "wake_sim" || name == super::COMPOSED_NAME
}

/// The respawn policy and the restarts given so far, per node.
#[derive(Debug, Clone)]
pub struct Respawner {
    cfg: RespawnConfig,
    done: BTreeMap<String, u32>,
}

impl Respawner {
    /// No restart given yet.
    pub fn new(cfg: RespawnConfig) -> Self {
        Self {
            cfg,
            done: BTreeMap::new(),
        }
    }

    /// Restarts per node.
    pub fn tries(&self) -> u32 {
        self.cfg.tries
    }

    /// Node `name` died in flight: restart it after `backoff_s · 2^(n-1)` for its n-th
    /// restart while it has tries left.
    pub fn on_death(&mut self, name: &str) -> Decision {
        if !is_respawned(name) {
            return Decision::NotRespawned;
        }
        let done = self.done.entry(name.to_string()).or_insert(0);
        if *done >= self.cfg.tries {
            return Decision::GiveUp { tries: *done };
        }
        *done += 1;
        Decision::Restart {
            after_s: self.cfg.backoff_s * f64::from(1u32 << (*done - 1).min(16)),
            attempt: *done,
        }
    }
}

/// One respawn, for summary.json's `respawns`: wall times, ns since the epoch (the bag's log
/// times), turned into flight seconds by the summary.
#[derive(Debug, Clone, PartialEq)]
pub struct Respawned {
    /// Display name of the node, e.g. `cf5/anseroid`.
    pub node: String,
    /// When the launcher saw it dead.
    pub died_ns: u64,
    /// When the new process said READY (None: it never did).
    pub back_ns: Option<u64>,
}

/// summary.json's `respawns` entry: flight seconds (t = 0 at the first FLYING health).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RespawnFigures {
    /// The node.
    pub node: String,
    /// When it died, s.
    pub died_s: f64,
    /// When its new process said READY, s (null: never).
    pub back_s: Option<f64>,
    /// When its drone's `cmd_vel` was first heard again (a controller; the composed process:
    /// the last of its drones to be commanded again), s.
    pub commands_s: Option<f64>,
    /// The first instant from then on the flock's shape is a V again, s.
    pub v_again_s: Option<f64>,
}

/// The figures of respawn `r` from the flight's t = 0 (`t0_ns`), each drone's `cmd_vel` log
/// times and the flight's shape samples `(t s, is a V)`.
pub fn figures(
    r: &Respawned,
    t0_ns: u64,
    cmd_ns: &BTreeMap<String, Vec<u64>>,
    drones: &[String],
    shapes: &[(f64, bool)],
) -> RespawnFigures {
    let secs = |ns: u64| (ns as f64 - t0_ns as f64) * 1e-9;
    let first_after = |id: &str| {
        cmd_ns
            .get(id)
            .and_then(|v| v.iter().copied().filter(|t| *t > r.died_ns).min())
    };
    let commanded: Vec<&String> = match r.node.strip_suffix("/anseroid") {
        Some(id) => drones.iter().filter(|d| *d == id).collect(),
        None if r.node == super::COMPOSED_NAME => drones.iter().collect(),
        None => Vec::new(),
    };
    let commands_ns = commanded
        .iter()
        .map(|id| first_after(id))
        .collect::<Option<Vec<u64>>>()
        .and_then(|v| v.into_iter().max());
    let commands_s = commands_ns.map(secs);
    let from = commands_s
        .or(r.back_ns.map(secs))
        .unwrap_or(secs(r.died_ns));
    let v_again_s = shapes
        .iter()
        .find(|(t, v)| *v && *t >= from)
        .map(|(t, _)| *t);
    RespawnFigures {
        node: r.node.clone(),
        died_s: secs(r.died_ns),
        back_s: r.back_ns.map(secs),
        commands_s,
        v_again_s,
    }
}

/// Now as ns since the epoch (the bag's log-time clock).
pub fn wall_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn policy(tries: u32, backoff_s: f64) -> Respawner {
        Respawner::new(RespawnConfig { tries, backoff_s })
    }

    #[test]
    fn a_dead_controller_is_restarted_with_a_doubling_delay_until_its_tries_are_used_up() {
        let mut r = policy(3, 0.2);
        let d: Vec<Decision> = (0..4).map(|_| r.on_death("cf5/anseroid")).collect();
        assert_eq!(
            d,
            vec![
                Decision::Restart {
                    after_s: 0.2,
                    attempt: 1
                },
                Decision::Restart {
                    after_s: 0.4,
                    attempt: 2
                },
                Decision::Restart {
                    after_s: 0.8,
                    attempt: 3
                },
                Decision::GiveUp { tries: 3 },
            ]
        );
    }

    #[test]
    fn each_node_has_its_own_tries() {
        let mut r = policy(1, 0.5);
        assert!(matches!(
            r.on_death("cf1/anseroid"),
            Decision::Restart { .. }
        ));
        assert!(matches!(
            r.on_death("cf2/anseroid"),
            Decision::Restart { .. }
        ));
        assert!(matches!(r.on_death("wake_sim"), Decision::Restart { .. }));
        assert!(matches!(r.on_death("host"), Decision::Restart { .. }));
        assert_eq!(r.on_death("cf1/anseroid"), Decision::GiveUp { tries: 1 });
    }

    #[test]
    fn the_recorder_the_mock_fleet_and_the_bridge_are_never_respawned() {
        let mut r = policy(3, 0.2);
        for n in ["recorder", "mock_fleet", "fleet_bridge"] {
            assert_eq!(r.on_death(n), Decision::NotRespawned, "{n}");
        }
    }

    #[test]
    fn figures_time_the_controllers_return_to_commands_and_the_next_v_after_it() {
        const S: u64 = 1_000_000_000;
        let t0 = 100 * S;
        let r = Respawned {
            node: "cf5/anseroid".into(),
            died_ns: t0 + 10 * S,
            back_ns: Some(t0 + 11 * S),
        };
        let cmd: BTreeMap<String, Vec<u64>> = [
            (
                "cf5".to_string(),
                vec![t0 + 9 * S, t0 + 12 * S, t0 + 13 * S],
            ),
            ("cf4".to_string(), vec![t0 + 10 * S + 1]),
        ]
        .into();
        let drones = ["cf4".to_string(), "cf5".to_string()];
        let shapes = [
            (9.0, true),
            (11.0, false),
            (12.5, false),
            (14.0, true),
            (15.0, true),
        ];
        let f = figures(&r, t0, &cmd, &drones, &shapes);
        assert_eq!(f.died_s, 10.0);
        assert_eq!(f.back_s, Some(11.0));
        assert_eq!(
            f.commands_s,
            Some(12.0),
            "its own first command after the death"
        );
        assert_eq!(f.v_again_s, Some(14.0), "not the V before the death");
        let none = figures(&r, t0, &BTreeMap::new(), &drones, &shapes);
        assert_eq!(none.commands_s, None);
        assert_eq!(none.v_again_s, Some(14.0), "from its READY on");
    }

    #[test]
    fn zero_tries_turns_respawn_off() {
        let mut r = policy(0, 0.2);
        assert_eq!(r.on_death("cf3/anseroid"), Decision::GiveUp { tries: 0 });
    }
}
