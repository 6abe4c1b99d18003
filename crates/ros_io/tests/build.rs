//! `RosNode::build` over real RustDDS: a setup whose creation stalls (injected: it blocks the
//! way the RustDDS discovery deadlock blocks a creation) is abandoned and run again on a fresh
//! participant; a slow setup that keeps making progress is not; errors are not retried.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use msg::geometry_msgs::msg::Twist;
use ros_io::{qos, RosError, RosNode, StallGuard};

/// Own domain per run (ANSEROIDS_TEST_DOMAIN_ID, else from the pid), apart from waiter.rs's.
fn domain() -> u16 {
    std::env::var("ANSEROIDS_TEST_DOMAIN_ID")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(160 + (std::process::id() % 30) as u16)
}

/// Runs `test` on its own thread and fails if it has not finished within 60 s, so a broken
/// stall detection fails the test instead of hanging it.
fn bounded(test: impl FnOnce() + Send + 'static) {
    let (tx, rx) = std::sync::mpsc::channel();
    let h = std::thread::spawn(move || {
        test();
        let _ = tx.send(());
    });
    match rx.recv_timeout(Duration::from_secs(60)) {
        Ok(()) => {}
        Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
            if let Err(panic) = h.join() {
                std::panic::resume_unwind(panic);
            }
        }
        Err(std::sync::mpsc::RecvTimeoutError::Timeout) => panic!("RosNode::build never returned"),
    }
}

fn block_forever() -> ! {
    loop {
        std::thread::sleep(Duration::from_secs(3600));
    }
}

#[test]
fn a_stalled_setup_is_abandoned_and_run_again_on_a_fresh_participant() {
    bounded(|| {
        let calls = Arc::new(AtomicUsize::new(0));
        let c = Arc::clone(&calls);
        let guard = StallGuard {
            stall: Duration::from_millis(500),
            attempts: 3,
        };
        let (node, attempt) =
            RosNode::build(domain(), "/", "build_stall_once", guard, move |node| {
                let attempt = c.fetch_add(1, Ordering::SeqCst) + 1;
                let _p = node.publisher::<Twist>("/build_test/a", &qos::reliable(10))?;
                if attempt == 1 {
                    block_forever();
                }
                Ok(attempt)
            })
            .expect("second attempt succeeds");
        assert_eq!(attempt, 2, "the result is the second attempt's");
        assert_eq!(
            calls.load(Ordering::SeqCst),
            2,
            "setup ran once per attempt"
        );
        assert_eq!(node.fully_qualified_name(), "/build_stall_once");
    });
}

#[test]
fn every_attempt_stalling_ends_in_a_stalled_error() {
    bounded(|| {
        let calls = Arc::new(AtomicUsize::new(0));
        let c = Arc::clone(&calls);
        let guard = StallGuard {
            stall: Duration::from_millis(300),
            attempts: 2,
        };
        let r = RosNode::build(domain(), "/", "build_stall_always", guard, move |_| {
            c.fetch_add(1, Ordering::SeqCst);
            block_forever()
        });
        let r: Result<(RosNode, ()), RosError> = r;
        assert!(
            matches!(&r, Err(RosError::Stalled { attempts: 2, node }) if node == "/build_stall_always"),
            "got {:?}",
            r.as_ref().err()
        );
        assert_eq!(calls.load(Ordering::SeqCst), 2);
    });
}

#[test]
fn a_slow_setup_that_keeps_creating_endpoints_is_not_abandoned() {
    bounded(|| {
        let calls = Arc::new(AtomicUsize::new(0));
        let c = Arc::clone(&calls);
        // 12 steps 200 ms apart: longer in all than the stall bound, never stalled for it.
        let guard = StallGuard {
            stall: Duration::from_secs(2),
            attempts: 3,
        };
        let (_node, n) = RosNode::build(domain(), "/", "build_slow", guard, move |node| {
            c.fetch_add(1, Ordering::SeqCst);
            let mut pubs = Vec::new();
            for k in 0..12 {
                std::thread::sleep(Duration::from_millis(200));
                pubs.push(
                    node.publisher::<Twist>(&format!("/build_test/slow{k}"), &qos::reliable(10))?,
                );
            }
            Ok(pubs.len())
        })
        .expect("slow setup completes");
        assert_eq!(n, 12);
        assert_eq!(
            calls.load(Ordering::SeqCst),
            1,
            "a progressing setup was restarted"
        );
    });
}

#[test]
fn a_setup_error_is_returned_without_retrying() {
    bounded(|| {
        let calls = Arc::new(AtomicUsize::new(0));
        let c = Arc::clone(&calls);
        let r = RosNode::build(
            domain(),
            "/",
            "build_error",
            StallGuard::default(),
            move |node| {
                c.fetch_add(1, Ordering::SeqCst);
                node.publisher::<Twist>("~/private", &qos::reliable(10))
            },
        );
        assert!(
            matches!(r, Err(RosError::BadName { .. })),
            "got {:?}",
            r.err()
        );
        assert_eq!(calls.load(Ordering::SeqCst), 1);
    });
}
