//! The process's one stop flag, set by SIGINT, SIGTERM or SIGHUP.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

/// The handler could not be installed (another one owns the signals).
#[derive(Debug, thiserror::Error)]
#[error("cannot install the SIGINT/SIGTERM handler: {0}")]
pub struct StopError(String);

static STOP: OnceLock<Arc<AtomicBool>> = OnceLock::new();
static SIGNALS: AtomicUsize = AtomicUsize::new(0);

/// The process-wide stop flag. The handler is installed by the first call; later calls (every
/// node of a process, the launcher) share the flag.
pub fn stop_flag() -> Result<Arc<AtomicBool>, StopError> {
    if let Some(f) = STOP.get() {
        return Ok(f.clone());
    }
    let flag = Arc::new(AtomicBool::new(false));
    let f2 = flag.clone();
    ctrlc::set_handler(move || {
        SIGNALS.fetch_add(1, Ordering::SeqCst);
        f2.store(true, Ordering::SeqCst);
    })
    .map_err(|e| StopError(e.to_string()))?;
    Ok(STOP.get_or_init(|| flag).clone())
}

/// Signals received since the handler was installed (a second Ctrl-C can mean "now").
pub fn signal_count() -> usize {
    SIGNALS.load(Ordering::SeqCst)
}
