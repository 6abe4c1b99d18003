//! `Waiter` over real RustDDS: two nodes in this process on their own domain (a sample travels
//! the UDP loopback like between processes). Every wait is bounded; no timing is asserted
//! beyond "the deadline was not cut short".

use std::time::{Duration, Instant};

use anseroids_msgs::geometry_msgs::msg::Twist;
use anseroids_ros::{qos, RosNode, Waiter};

/// Own domain per run (ANSEROIDS_TEST_DOMAIN_ID, else from the pid) so parallel runs and
/// other tests do not cross-talk.
fn domain() -> u16 {
    std::env::var("ANSEROIDS_TEST_DOMAIN_ID")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200 + (std::process::id() % 30) as u16)
}

#[test]
fn waiter_sleeps_to_the_deadline_without_data_and_wakes_on_a_sample() {
    let d = domain();
    let mut tx_node = RosNode::with_domain(d, "/", "waiter_tx").expect("tx node");
    let mut rx_node = RosNode::with_domain(d, "/", "waiter_rx").expect("rx node");
    let publisher = tx_node
        .publisher::<Twist>("/waiter_test/cmd", &qos::reliable(10))
        .expect("publisher");
    let mut sub = rx_node
        .subscription::<Twist>("/waiter_test/cmd", &qos::reliable(10))
        .expect("subscription");
    let mut waiter = Waiter::new().expect("waiter");
    waiter.add(&mut sub, 7).expect("register");
    rx_node
        .wait_for_publisher(&sub, Duration::from_secs(20))
        .expect("matched publisher");
    tx_node
        .wait_for_subscriber(&publisher, Duration::from_secs(20))
        .expect("matched subscriber");

    // nothing published: the wait runs to its deadline and reports no key
    let t0 = Instant::now();
    let keys = waiter
        .wait_until(t0 + Duration::from_millis(150))
        .expect("wait");
    assert!(keys.is_empty(), "woken by {keys:?} with nothing sent");
    assert!(
        t0.elapsed() >= Duration::from_millis(150),
        "deadline cut short"
    );

    // a sample wakes it with the subscription's key, and is then there to take
    let mut got = Vec::new();
    let give_up = Instant::now() + Duration::from_secs(20);
    let mut woken = false;
    while got.is_empty() && Instant::now() < give_up {
        let mut tw = Twist::default();
        tw.linear.x = 0.25;
        publisher.publish(tw).expect("publish");
        let keys = waiter
            .wait_until(Instant::now() + Duration::from_secs(2))
            .expect("wait");
        woken |= keys == vec![7];
        got = sub.try_recv_all().expect("take");
    }
    assert!(woken, "the waiter never reported key 7");
    assert_eq!(got.first().map(|r| r.message.linear.x), Some(0.25));
    assert!(
        got[0].received_time.is_some(),
        "RustDDS gives a receive time"
    );

    // drained: the next wait is quiet again (edge-triggered, no stale readiness)
    let keys = waiter
        .wait_until(Instant::now() + Duration::from_millis(100))
        .expect("wait");
    assert!(
        keys.is_empty() || sub.try_recv_all().map(|v| v.is_empty()).unwrap_or(false),
        "woken by {keys:?} with data left after a full drain"
    );
}
