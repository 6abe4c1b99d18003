//! `Waiter` over real RustDDS: two nodes in this process on their own domain (a sample travels
//! the UDP loopback like between processes). Every wait is bounded; no timing is asserted
//! beyond "the deadline was not cut short".

use std::time::{Duration, Instant};

use msg::geometry_msgs::msg::Twist;
use ros_io::{qos, Publisher, RosNode, Subscription, Waiter};

/// Own domain per run (ANSEROIDS_TEST_DOMAIN_ID, else from the pid) so parallel runs and
/// other tests do not cross-talk.
fn domain() -> u16 {
    std::env::var("ANSEROIDS_TEST_DOMAIN_ID")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200 + (std::process::id() % 30) as u16)
}

/// Two nodes on domain `d` (kept alive with the endpoints), a reliable publisher on `topic` and
/// a subscription with `sub_qos` registered under `key`, matched both ways.
struct Pair {
    _nodes: (RosNode, RosNode),
    publisher: Publisher<Twist>,
    sub: Subscription<Twist>,
    waiter: Waiter,
}

fn matched_pair(
    d: u16,
    tag: &str,
    topic: &str,
    sub_qos: &ros_io::qos::QosProfile,
    key: usize,
) -> Pair {
    let mut tx_node = RosNode::with_domain(d, "/", &format!("{tag}_tx")).expect("tx node");
    let mut rx_node = RosNode::with_domain(d, "/", &format!("{tag}_rx")).expect("rx node");
    let publisher = tx_node
        .publisher::<Twist>(topic, &qos::reliable(10))
        .expect("publisher");
    let mut sub = rx_node
        .subscription::<Twist>(topic, sub_qos)
        .expect("subscription");
    let waiter = Waiter::new().expect("waiter");
    waiter.add(&mut sub, key).expect("register");
    rx_node
        .wait_for_publisher(&sub, Duration::from_secs(20))
        .expect("matched publisher");
    tx_node
        .wait_for_subscriber(&publisher, Duration::from_secs(20))
        .expect("matched subscriber");
    Pair {
        _nodes: (tx_node, rx_node),
        publisher,
        sub,
        waiter,
    }
}

#[test]
fn waiter_sleeps_to_the_deadline_without_data_and_wakes_on_a_sample() {
    let mut p = matched_pair(
        domain(),
        "waiter",
        "/waiter_test/cmd",
        &qos::reliable(10),
        7,
    );

    // nothing published: the wait runs to its deadline and reports no key
    let t0 = Instant::now();
    let keys = p
        .waiter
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
    let (mut woken, mut sent) = (false, 0);
    while got.is_empty() && Instant::now() < give_up {
        let mut tw = Twist::default();
        tw.linear.x = 0.25;
        p.publisher.publish(tw).expect("publish");
        sent += 1;
        let keys = p
            .waiter
            .wait_until(Instant::now() + Duration::from_secs(2))
            .expect("wait");
        woken |= keys == vec![7];
        got = p.sub.try_recv_all().expect("take");
    }
    assert!(woken, "the waiter never reported key 7");
    assert_eq!(got.first().map(|r| r.message.linear.x), Some(0.25));
    assert!(
        got[0].received_time.is_some(),
        "RustDDS gives a receive time"
    );
    // Reliable, depth 10: a sample sent before the first arrived is still on its way; take it
    // too, so that nothing is in flight from here on.
    let rest = Instant::now() + Duration::from_secs(10);
    while got.len() < sent && Instant::now() < rest {
        p.waiter
            .wait_until(Instant::now() + Duration::from_millis(200))
            .expect("wait");
        got.extend(p.sub.try_recv_all().expect("take"));
    }
    assert_eq!(got.len(), sent, "every sample sent arrives once");

    // Drained, nothing in flight: one wake-up for a sample already taken may follow (the
    // Waiter's docs), with nothing to take; the wait after it is quiet (edge-triggered: no
    // readiness left standing).
    let first = p
        .waiter
        .wait_until(Instant::now() + Duration::from_millis(100))
        .expect("wait");
    let left = p.sub.try_recv_all().expect("take");
    assert!(left.is_empty(), "{} samples after a full drain", left.len());
    let second = p
        .waiter
        .wait_until(Instant::now() + Duration::from_millis(100))
        .expect("wait");
    assert!(
        second.is_empty(),
        "readiness left standing after a full drain: woken by {first:?}, then {second:?}"
    );
}

#[test]
fn a_removed_subscription_stays_readable_and_wakes_the_waiter_again_once_re_added() {
    let mut p = matched_pair(
        domain() + 1,
        "waiter_rm",
        "/waiter_test/rm",
        &qos::sensor_data(10),
        3,
    );

    // removed: samples arrive and can be taken, but wake nothing
    p.waiter.registrar().remove(&mut p.sub).expect("remove");
    let mut got = Vec::new();
    let give_up = Instant::now() + Duration::from_secs(20);
    while got.is_empty() && Instant::now() < give_up {
        p.publisher.publish(Twist::default()).expect("publish");
        let keys = p
            .waiter
            .wait_until(Instant::now() + Duration::from_millis(200))
            .expect("wait");
        assert!(
            keys.is_empty(),
            "a removed subscription woke the waiter: {keys:?}"
        );
        got = p.sub.try_recv_all().expect("take");
    }
    assert!(!got.is_empty(), "nothing received while removed");

    // a sample that came while removed wakes the waiter as soon as it is added again
    p.publisher.publish(Twist::default()).expect("publish");
    std::thread::sleep(Duration::from_millis(300));
    p.waiter.add(&mut p.sub, 3).expect("register again");
    let keys = p
        .waiter
        .wait_until(Instant::now() + Duration::from_secs(5))
        .expect("wait");
    assert_eq!(keys, vec![3], "not woken after re-adding");
    assert!(!p.sub.try_recv_all().expect("take").is_empty());
}
