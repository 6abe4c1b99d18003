//! Transport liveness over real RustDDS: a signal that interrupts a participant thread's
//! `epoll_wait` ends it (RustDDS 0.15.1 breaks out of its loop on any poll error, `EINTR`
//! included, the way SIGSTOP + SIGCONT does to every thread), and
//! `RosNode::transport_alive` sees it.

use std::time::{Duration, Instant};

use ros_io::RosNode;

/// Own domain per run, apart from the other ros_io tests (build.rs 160..190, graph.rs
/// 190..200, waiter.rs 200..230).
fn domain() -> u16 {
    230 + (std::process::id() % 3) as u16
}

extern "C" fn ignore(_: libc::c_int) {}

fn dds_tids() -> Vec<i32> {
    std::fs::read_dir("/proc/self/task")
        .expect("/proc/self/task")
        .filter_map(|t| {
            let t = t.ok()?;
            let comm = std::fs::read_to_string(t.path().join("comm")).ok()?;
            comm.starts_with("RustDDS")
                .then(|| t.file_name().to_str()?.parse().ok())?
        })
        .collect()
}

#[test]
fn an_interrupted_participant_thread_is_seen_as_a_dead_transport() {
    let node = RosNode::with_domain(domain(), "/", "transport_probe").expect("node");
    assert_eq!(
        node.transport_threads(),
        2,
        "event loop and discovery threads"
    );
    assert!(node.transport_alive());
    // SAFETY: a handler that does nothing, without SA_RESTART (epoll_wait never restarts
    // anyway); then signals to each RustDDS thread of this process, repeated because one that
    // lands while the thread is busy rather than blocked in epoll_wait interrupts nothing.
    unsafe {
        let mut act: libc::sigaction = std::mem::zeroed();
        act.sa_sigaction = ignore as *const () as libc::sighandler_t;
        libc::sigemptyset(&mut act.sa_mask);
        libc::sigaction(libc::SIGUSR1, &act, std::ptr::null_mut());
    }
    let t0 = Instant::now();
    while node.transport_alive() {
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "RustDDS survived EINTR: the workaround may be obsolete"
        );
        for tid in dds_tids() {
            // SAFETY: signals one thread of this process.
            unsafe {
                libc::syscall(libc::SYS_tgkill, libc::getpid(), tid, libc::SIGUSR1);
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}
