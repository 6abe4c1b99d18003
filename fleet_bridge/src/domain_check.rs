//! Before take-off: nobody else on the ROS domain commands or impersonates this fleet. A second
//! launch on the same domain, a crazyswarm2 server answering a mock flight, or a script
//! streaming setpoints would otherwise fly these drones too (or these commands would fly
//! theirs). Pure: `crate::ros` feeds it the writers its participant discovered.

use crazyswarm2::DroneId;
use std::collections::{BTreeMap, BTreeSet};

/// Setpoint topics only the bridge of a fleet writes (crazyswarm2's names).
const SETPOINT_TOPICS: [&str; 5] = [
    "cmd_velocity_world",
    "cmd_hover",
    "cmd_full_state",
    "cmd_position",
    "cmd_vel_legacy",
];

/// Why this bridge must not take off, one line per finding, naming the participant(s); empty
/// when the domain is clear. `writers` are (DDS topic name, participant) of every writer of
/// the *other* participants (e.g. `("rt/cf1/pose", "GuidPrefix(…)")`).
pub fn conflicts<'a>(
    ids: &[DroneId],
    writers: impl IntoIterator<Item = (&'a str, &'a str)>,
) -> Vec<String> {
    let mut by_topic: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    for (topic, participant) in writers {
        by_topic.entry(topic).or_default().insert(participant);
    }
    let names = |t: &str| {
        by_topic
            .get(t)
            .map(|p| p.iter().copied().collect::<Vec<_>>().join(", "))
            .unwrap_or_default()
    };
    let count = |t: &str| by_topic.get(t).map_or(0, BTreeSet::len);
    let mut out = Vec::new();
    for id in ids {
        for s in SETPOINT_TOPICS {
            let t = format!("rt/{id}/{s}");
            if count(&t) > 0 {
                out.push(format!(
                    "/{id}/{s} is already written by {} (another bridge or launch on this domain)",
                    names(&t)
                ));
            }
        }
        for (what, t) in [
            ("/pose", format!("rt/{id}/pose")),
            ("/cmd_vel", format!("rt/{id}/cmd_vel")),
            // a service server writes its replies on `rr/<service>Reply` (both DDS mappings)
            ("/takeoff server", format!("rr/{id}/takeoffReply")),
        ] {
            if count(&t) > 1 {
                out.push(format!(
                    "{} participants publish {id}'s {what}: {} (a second mock fleet, crazyswarm2 \
                     server or controller, or an impostor)",
                    count(&t),
                    names(&t)
                ));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ids() -> Vec<DroneId> {
        vec![DroneId::from("cf1"), DroneId::from("cf2")]
    }

    #[test]
    fn one_mock_fleet_and_one_controller_per_drone_is_clear() {
        let w = [
            ("rt/cf1/pose", "mock"),
            ("rt/cf2/pose", "mock"),
            ("rr/cf1/takeoffReply", "mock"),
            ("rt/cf1/cmd_vel", "ctrl1"),
            ("rt/cf2/cmd_vel", "ctrl2"),
            ("rt/other/cmd_velocity_world", "someone"),
        ];
        assert!(conflicts(&ids(), w).is_empty());
    }

    #[test]
    fn another_bridge_a_second_pose_source_and_a_second_server_are_named() {
        let w = [
            ("rt/cf1/cmd_velocity_world", "bridge2"),
            ("rt/cf2/pose", "mock"),
            ("rt/cf2/pose", "mock2"),
            ("rr/cf1/takeoffReply", "mock"),
            ("rr/cf1/takeoffReply", "crazyswarm2"),
        ];
        let c = conflicts(&ids(), w);
        assert_eq!(c.len(), 3, "{c:#?}");
        assert!(c[0].contains("/cf1/cmd_velocity_world") && c[0].contains("bridge2"));
        assert!(c
            .iter()
            .any(|l| l.contains("cf2's /pose") && l.contains("mock2")));
        assert!(c
            .iter()
            .any(|l| l.contains("takeoff") && l.contains("crazyswarm2")));
    }
}
