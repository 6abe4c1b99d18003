//! Start-up watchdog of the DDS nodes: a process whose start-up stalls ends itself, so the
//! launcher can start a fresh one.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Ends the process if start-up (creating the DDS endpoints, then finding the services) makes
/// no progress for [`StartupWatchdog::STALL_S`]: RustDDS has been seen to block for good while
/// creating endpoints during a discovery burst, with no CPU used and signals ignored. Nothing
/// has been commanded (or served) yet at that point, so exiting (with the caller's code, `ros_io::EXIT_STARTUP_STALLED` in the nodes)
/// is safe and lets the launcher start a fresh process. `ros_io`'s node build already starts the
/// endpoints over on a fresh participant when that happens (the RustDDS discovery deadlock it
/// documents), so this is the second guard.
#[derive(Debug, Clone)]
pub struct StartupWatchdog {
    t0: Instant,
    last_ms: Arc<AtomicU64>,
    done: Arc<AtomicBool>,
}

impl StartupWatchdog {
    /// Start-up without progress for this long ends the process, s.
    pub const STALL_S: f64 = 15.0;

    /// Start watching; a stall exits the process with `exit_code`.
    pub fn start(exit_code: i32) -> Self {
        let t0 = Instant::now();
        let last_ms = Arc::new(AtomicU64::new(0));
        let done = Arc::new(AtomicBool::new(false));
        let (l, d) = (Arc::clone(&last_ms), Arc::clone(&done));
        std::thread::spawn(move || {
            while !d.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(250));
                let idle = t0.elapsed().as_secs_f64() - l.load(Ordering::SeqCst) as f64 / 1e3;
                if !d.load(Ordering::SeqCst) && idle > Self::STALL_S {
                    tracing::error!(
                        idle_s = idle,
                        "start-up made no progress for {:.0} s (the middleware is stuck creating \
                         endpoints); exiting with code {exit_code} before anything \
                         was commanded",
                        Self::STALL_S
                    );
                    std::process::exit(exit_code);
                }
            }
        });
        Self { t0, last_ms, done }
    }

    /// Start-up made progress (an endpoint was created, a service found).
    pub fn progress(&self) {
        let ms = self.t0.elapsed().as_millis().min(u128::from(u64::MAX)) as u64;
        self.last_ms.store(ms, Ordering::SeqCst);
    }

    /// Start-up is over: stop watching.
    pub fn finish(&self) {
        self.done.store(true, Ordering::SeqCst);
    }
}
