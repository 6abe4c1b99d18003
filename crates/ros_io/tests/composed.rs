//! ROS 2 composition over real RustDDS: after `share_one_participant`, the nodes of a process
//! are separate ROS nodes (own names, own endpoints) on one DDS participant, and a message
//! one of them publishes reaches a subscription of another in the same process. A test binary
//! of its own: composition is process-wide.

use std::time::{Duration, Instant};

use msg::geometry_msgs::msg::PoseStamped;
use ros_io::{qos, RosNode, StallGuard};

mod support;
use support::participants_in_process;

/// Own domain per run, apart from the other test binaries' (build.rs 160..190, graph.rs
/// 190..200, waiter.rs 200..230).
fn domain() -> u16 {
    230 + (std::process::id() % 3) as u16
}

#[test]
fn composed_nodes_share_one_participant_and_hear_each_other() {
    ros_io::share_one_participant();
    assert!(ros_io::composed());
    let d = domain();
    let build = move |ns: &'static str, name: &'static str| {
        RosNode::build(d, ns, name, StallGuard::default(), |_node| Ok(()))
            .map(|(n, ())| n)
            .expect("node builds")
    };
    let mut talker = build("/cf1", "anseroid");
    let mut listener = build("/", "wake_sim");
    let mut third = std::thread::spawn(move || build("/cf2", "anseroid"))
        .join()
        .expect("a node built on another thread");
    assert_eq!(
        participants_in_process(),
        1,
        "one DDS participant for three nodes"
    );
    assert_eq!(talker.transport_threads(), third.transport_threads());
    assert!(talker.transport_alive() && listener.transport_alive() && third.transport_alive());
    assert_eq!(
        (
            talker.fully_qualified_name(),
            listener.fully_qualified_name(),
            third.fully_qualified_name()
        ),
        (
            "/cf1/anseroid".to_string(),
            "/wake_sim".to_string(),
            "/cf2/anseroid".to_string()
        )
    );

    let pose = talker
        .publisher::<PoseStamped>("/cf1/pose", &qos::reliable(10))
        .expect("publisher");
    let sub = listener
        .subscription::<PoseStamped>("/cf1/pose", &qos::reliable(10))
        .expect("subscription");
    let other = third
        .subscription::<PoseStamped>("/cf1/pose", &qos::sensor_data(10))
        .expect("best-effort subscription");
    let deadline = Instant::now() + Duration::from_secs(20);
    let (mut heard, mut heard_other) = (false, false);
    while !(heard && heard_other) {
        assert!(
            Instant::now() < deadline,
            "no sample within the process (reliable {heard}, best effort {heard_other})"
        );
        let mut m = PoseStamped::default();
        m.pose.position.x = 1.5;
        pose.publish(m).expect("publish");
        std::thread::sleep(Duration::from_millis(50));
        heard |= sub
            .try_recv_all()
            .expect("read")
            .iter()
            .any(|r| r.message.pose.position.x == 1.5);
        heard_other |= other
            .try_recv_all()
            .expect("read")
            .iter()
            .any(|r| r.message.pose.position.x == 1.5);
    }
}
