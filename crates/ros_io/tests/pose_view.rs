//! The pose view of a composed process over real RustDDS: two nodes that read every drone's
//! pose (a wake node and a controller) each get every pose, woken as their own readers would
//! wake them, while the process takes each pose sample from DDS once (not once per node). A
//! test binary of its own: composition and the sample counts are process-wide. (A drone that
//! appears later must be on another participant to be discovered: tests/interop/test_nodes.py
//! flies one from rclpy against a composed process.)

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use msg::geometry_msgs::msg::PoseStamped;
use ros_io::{qos, PoseInputs, RosNode, StallGuard, Waiter};
use timebase::WallTime;

mod support;
use support::participants_in_process;

/// Own domain per run, apart from the other test binaries' (service_style.rs 20..80, build.rs
/// 160..190, graph.rs 190..200, waiter.rs 200..230, composed.rs 230..233).
fn domain() -> u16 {
    80 + (std::process::id() % 20) as u16
}

fn pose_samples_taken() -> u64 {
    ros_io::stats::samples_taken()
        .1
        .get("geometry_msgs/PoseStamped")
        .copied()
        .unwrap_or(0)
}

fn pose(x: f64) -> PoseStamped {
    let mut m = PoseStamped::default();
    m.header.frame_id = "world".into();
    m.header.stamp = msg::builtin_interfaces::msg::Time { sec: 1, nanosec: 0 };
    m.pose.position.x = x;
    m.pose.position.z = 0.5;
    m.pose.orientation.w = 1.0;
    m
}

#[test]
fn composed_nodes_get_every_pose_while_the_process_takes_each_sample_once() {
    ros_io::share_one_participant();
    let d = domain();
    let inputs = |name: &'static str| {
        RosNode::build(d, "/", name, StallGuard::default(), |node| {
            PoseInputs::new(node, ["pv1", "pv2"], true, &Default::default())
        })
        .expect("node builds")
    };
    let (_wake_node, mut wake) = inputs("pv_wake");
    let (_ctrl_node, mut ctrl) = inputs("pv_ctrl");
    assert!(
        wake.from_view() && ctrl.from_view(),
        "composed: both read the view"
    );
    let (_drone, (p1, p2)) = RosNode::build(d, "/", "pv_drone", StallGuard::default(), |n| {
        Ok((
            n.publisher::<PoseStamped>("/pv1/pose", &qos::reliable(10))?,
            n.publisher::<PoseStamped>("/pv2/pose", &qos::reliable(10))?,
        ))
    })
    .expect("drone node builds");
    assert_eq!(
        participants_in_process(),
        1,
        "one participant for the process"
    );
    let (mut wake_w, mut ctrl_w) = (
        Waiter::new().expect("waiter"),
        Waiter::new().expect("waiter"),
    );
    wake.attach(&wake_w, None).expect("attach");
    ctrl.attach(&ctrl_w, Some("pv1")).expect("attach");

    let taken0 = pose_samples_taken();
    let (mut wake_got, mut ctrl_got) = (BTreeMap::new(), BTreeMap::new());
    let (mut ctrl_woken_on_own, mut sent) = (0, 0u64);
    let deadline = Instant::now() + Duration::from_secs(30);
    // until each node holds 20 poses of each drone
    let enough = |m: &BTreeMap<String, u32>| {
        ["pv1", "pv2"]
            .iter()
            .all(|d| m.get(*d).is_some_and(|n| *n >= 20))
    };
    while !(enough(&wake_got) && enough(&ctrl_got)) {
        assert!(
            Instant::now() < deadline,
            "poses did not reach both nodes: wake {wake_got:?}, controller {ctrl_got:?}"
        );
        p1.publish(pose(sent as f64)).expect("publish");
        p2.publish(pose(sent as f64)).expect("publish");
        sent += 1;
        let keys = wake_w
            .wait_until(Instant::now() + Duration::from_millis(20))
            .expect("wait");
        for a in wake.drain_keys(&keys, WallTime(0.0)) {
            *wake_got.entry(a.id).or_insert(0) += 1;
        }
        if !ctrl_w.wait_until(Instant::now()).expect("wait").is_empty() {
            ctrl_woken_on_own += 1;
        }
        for a in ctrl.drain_timed(WallTime(0.0)) {
            assert!(a.pose.is_ok(), "{a:?}");
            *ctrl_got.entry(a.id).or_insert(0) += 1;
        }
    }
    assert!(
        ctrl_woken_on_own > 0,
        "the controller is woken by its own pose"
    );
    // Each node drained every pose it got; the process took each sample from DDS once.
    let taken = pose_samples_taken() - taken0;
    assert!(
        taken <= 2 * sent,
        "{taken} pose samples taken for {sent} poses of 2 drones: more than one reader per topic"
    );
}
