//! What every node's `run` loop needs: logging setup, a stop flag set by SIGINT/SIGTERM, a
//! fixed-rate ticker that sleeps (never spins), and the node clock.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{SystemTime, UNIX_EPOCH};

/// Installs a stderr `tracing` subscriber (`RUST_LOG`; default `info` with the chatty DDS
/// crates at `warn`) unless one is already set (the root `anseroids` CLI installs its own).
pub fn init_logging() {
    let _ = tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
                tracing_subscriber::EnvFilter::new("info,rustdds=warn,ros2_client=warn")
            }),
        )
        .with_writer(std::io::stderr)
        .try_init();
}

static STOP: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// The process-wide stop flag, set on SIGINT, SIGTERM or SIGHUP. The handler is installed once
/// per process; later calls share the flag.
pub fn stop_flag() -> anyhow::Result<Arc<AtomicBool>> {
    if let Some(f) = STOP.get() {
        return Ok(f.clone());
    }
    let flag = Arc::new(AtomicBool::new(false));
    let f2 = flag.clone();
    ctrlc::set_handler(move || f2.store(true, Ordering::SeqCst))
        .map_err(|e| anyhow::anyhow!("cannot install the SIGINT/SIGTERM handler: {e}"))?;
    Ok(STOP.get_or_init(|| flag).clone())
}

/// Node clock: wall-clock seconds since the Unix epoch (the clock ROS header stamps use on this
/// host, so a missing header stamp can be replaced by the receive time).
pub fn now_s() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}
