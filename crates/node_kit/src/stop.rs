//! The process's one stop flag, set by SIGINT, SIGTERM or SIGHUP.
//!
//! Signals are taken by one dedicated thread (`sigwait`), and blocked in the calling thread
//! before any other thread exists, so every thread created later — RustDDS's event-loop and
//! discovery threads above all — inherits the block. A handled signal delivered to one of those
//! threads would make its `epoll_wait` return `EINTR`, and RustDDS 0.15 ends the thread on any
//! poll error, leaving the process alive with dead messaging (docs/faults.md). A handler is
//! installed as well, for a thread created before [`stop_flag`] that does not block the signals:
//! it counts the same way instead of letting the default action kill the process.
//!
//! Stop signals (SIGSTOP, SIGTSTP) cannot be blocked and still return `EINTR` to every blocked
//! `epoll_wait` on resume (signal(7)); that case is caught by the transport liveness check
//! (`ros_io::RosNode::transport_alive`).

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

/// The signal thread could not be set up.
#[derive(Debug, thiserror::Error)]
#[error("cannot set up SIGINT/SIGTERM handling: {0}")]
pub struct StopError(String);

static STOP: OnceLock<Arc<AtomicBool>> = OnceLock::new();
static SIGNALS: AtomicUsize = AtomicUsize::new(0);

const STOP_SIGNALS: [libc::c_int; 3] = [libc::SIGINT, libc::SIGTERM, libc::SIGHUP];

/// Counts a signal and raises the flag (set before any handler or signal thread exists).
fn take(_sig: libc::c_int) {
    SIGNALS.fetch_add(1, Ordering::SeqCst);
    if let Some(f) = STOP.get() {
        f.store(true, Ordering::SeqCst);
    }
}

extern "C" fn on_signal(sig: libc::c_int) {
    // async-signal-safe: atomic loads and stores only (OnceLock::get is one acquire load)
    take(sig);
}

fn signal_set() -> libc::sigset_t {
    // SAFETY: sigemptyset/sigaddset initialise and fill a plain C struct we own.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        for s in STOP_SIGNALS {
            libc::sigaddset(&mut set, s);
        }
        set
    }
}

/// The process-wide stop flag. The first call blocks SIGINT/SIGTERM/SIGHUP in the calling
/// thread and starts the signal thread, so call it first thing in `main`, before any thread is
/// spawned; later calls (every node of a process, the launcher) share the flag.
pub fn stop_flag() -> Result<Arc<AtomicBool>, StopError> {
    if let Some(f) = STOP.get() {
        return Ok(f.clone());
    }
    let flag = STOP
        .get_or_init(|| Arc::new(AtomicBool::new(false)))
        .clone();
    let set = signal_set();
    // SAFETY: sigaction with a handler that only touches atomics; pthread_sigmask on the
    // calling thread with a set built above.
    unsafe {
        let mut act: libc::sigaction = std::mem::zeroed();
        act.sa_sigaction = on_signal as *const () as libc::sighandler_t;
        act.sa_flags = libc::SA_RESTART;
        libc::sigemptyset(&mut act.sa_mask);
        for s in STOP_SIGNALS {
            if libc::sigaction(s, &act, std::ptr::null_mut()) != 0 {
                return Err(StopError(format!(
                    "sigaction({s}): {}",
                    std::io::Error::last_os_error()
                )));
            }
        }
        let rc = libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
        if rc != 0 {
            return Err(StopError(format!(
                "pthread_sigmask: {}",
                std::io::Error::from_raw_os_error(rc)
            )));
        }
    }
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || loop {
            let mut sig: libc::c_int = 0;
            // SAFETY: sigwait on the set the thread inherited blocked.
            if unsafe { libc::sigwait(&set, &mut sig) } == 0 {
                take(sig);
            }
        })
        .map_err(|e| StopError(format!("signal thread: {e}")))?;
    Ok(flag)
}

/// Signals received since [`stop_flag`] was first called (a second Ctrl-C can mean "now").
pub fn signal_count() -> usize {
    SIGNALS.load(Ordering::SeqCst)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    #[test]
    fn sigterm_sets_the_flag_and_threads_created_later_block_it() {
        let flag = stop_flag().expect("signal thread");
        let blocked = std::thread::spawn(|| {
            // SAFETY: reads the calling thread's mask into a zeroed set.
            unsafe {
                let mut cur: libc::sigset_t = std::mem::zeroed();
                libc::pthread_sigmask(libc::SIG_BLOCK, std::ptr::null(), &mut cur);
                libc::sigismember(&cur, libc::SIGTERM) == 1
            }
        })
        .join()
        .expect("thread");
        assert!(
            blocked,
            "a thread created after stop_flag inherits the block"
        );
        let before = signal_count();
        // SAFETY: signals this process.
        unsafe {
            libc::kill(libc::getpid(), libc::SIGTERM);
        }
        let t0 = Instant::now();
        while !(flag.load(Ordering::SeqCst) && signal_count() > before) {
            assert!(t0.elapsed() < Duration::from_secs(5), "SIGTERM not taken");
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}
