//! One logging set-up for every binary of the suite.

use tracing_subscriber::layer::SubscriberExt as _;
use tracing_subscriber::util::SubscriberInitExt as _;

/// Default filter when `RUST_LOG` is unset: `info`; RustDDS logs every discovery event at
/// info (thousands of lines a second), so it is held to `warn`, and ros2-client to `error`.
pub const DEFAULT_FILTER: &str = "info,rustdds=warn,ros2_client=error";

/// Installs a stderr `tracing` subscriber (`RUST_LOG`, else [`DEFAULT_FILTER`]) unless one is
/// already installed (a process hosting several nodes calls it once per node).
pub fn init_logging() {
    init_logging_with(tracing_subscriber::layer::Identity::new(), None);
}

/// [`init_logging`] with one more layer beside stderr (a node's `/rosout` mirror) behind the
/// same filter, and `level` (a ROS `--log-level`: debug, info, warn, error, fatal) for the
/// suite's own logs when `RUST_LOG` is unset.
pub fn init_logging_with<L>(extra: L, level: Option<&str>)
where
    L: tracing_subscriber::Layer<tracing_subscriber::Registry> + Send + Sync + 'static,
{
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        tracing_subscriber::EnvFilter::new(match level {
            Some(l) => filter_for_level(l),
            None => DEFAULT_FILTER.to_owned(),
        })
    });
    let _ = tracing_subscriber::registry()
        .with(extra)
        .with(tracing_subscriber::fmt::layer().with_writer(std::io::stderr))
        .with(filter)
        .try_init();
}

/// The filter of a ROS log level: that level for the suite, the middleware held as in
/// [`DEFAULT_FILTER`] (`fatal` is `error`: `tracing` has no fatal).
pub fn filter_for_level(level: &str) -> String {
    let l = match level {
        "fatal" => "error",
        other => other,
    };
    format!("{l},rustdds=warn,ros2_client=error")
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_ros_log_level_keeps_the_middleware_quiet() {
        assert_eq!(
            super::filter_for_level("debug"),
            "debug,rustdds=warn,ros2_client=error"
        );
        assert_eq!(
            super::filter_for_level("fatal"),
            "error,rustdds=warn,ros2_client=error"
        );
    }
}
