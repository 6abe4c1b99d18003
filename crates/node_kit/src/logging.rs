//! One logging set-up for every binary of the suite.

/// Default filter when `RUST_LOG` is unset: `info`; RustDDS logs every discovery event at
/// info (thousands of lines a second), so it is held to `warn`, and ros2-client to `error`.
pub const DEFAULT_FILTER: &str = "info,rustdds=warn,ros2_client=error";

/// Installs a stderr `tracing` subscriber (`RUST_LOG`, else [`DEFAULT_FILTER`]) unless one is
/// already installed (a process hosting several nodes calls it once per node).
pub fn init_logging() {
    let _ = tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(DEFAULT_FILTER)),
        )
        .with_writer(std::io::stderr)
        .try_init();
}
