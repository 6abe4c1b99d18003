//! Graph discovery over real RustDDS: a node finds another participant's pose topic through
//! its own participant, and `PoseInputs` opens no participant of its own to do so. The
//! "drone" node lives in this process on a private domain (discovery still travels the UDP
//! loopback like between processes).

use std::time::{Duration, Instant};

use msg::geometry_msgs::msg::PoseStamped;
use ros_io::{qos, PoseInputs, RosNode};

mod support;
use support::participants_in_process;

/// Own domain per run (ANSEROIDS_TEST_DOMAIN_ID, else from the pid), apart from build.rs's
/// (160..190) and waiter.rs's (200..230).
fn domain() -> u16 {
    std::env::var("ANSEROIDS_TEST_DOMAIN_ID")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(190 + (std::process::id() % 10) as u16)
}

#[test]
fn pose_discovery_finds_a_late_drone_through_the_nodes_own_participant() {
    let d = domain();
    let id = "graph_drone";
    let mut node = RosNode::with_domain(d, "/", "graph_listener").expect("listener node");
    let mut inputs =
        PoseInputs::new(&mut node, [], true, &Default::default()).expect("pose inputs");
    assert!(inputs.discovers());
    // The drone appears after the inputs were made, like a late drone in a launch.
    let mut drone = RosNode::with_domain(d, "/", "graph_drone").expect("drone node");
    let _pose = drone
        .publisher::<PoseStamped>(&format!("/{id}/pose"), &qos::reliable(10))
        .expect("pose publisher");

    let deadline = Instant::now() + Duration::from_secs(30);
    while !inputs.ids().any(|i| i == id) {
        assert!(
            Instant::now() < deadline,
            "/{id}/pose never discovered; writers seen: {:?}",
            node.discovered_writers()
        );
        inputs.discover(&mut node).expect("discover");
        std::thread::sleep(Duration::from_millis(100));
    }

    let seen = node.discovered_writers();
    assert!(
        seen.iter().any(|w| w.topic_name == format!("rt/{id}/pose")
            && w.type_name == "geometry_msgs::msg::dds_::PoseStamped_"),
        "the pose writer is listed with its DDS names: {seen:?}"
    );
    assert_eq!(
        participants_in_process(),
        2,
        "one DDS participant per RosNode (listener, drone); PoseInputs must not add one"
    );
}
