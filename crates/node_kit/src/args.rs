//! The command-line arguments every node shares, declared once and flattened into each node's
//! own clap struct (`#[command(flatten)] common: CommonArgs`), so `--fleet`, `--duration` and
//! `--log-prefix` mean the same and are checked the same in every node, and a launcher or a
//! composed process builds them as values ([`CommonArgs::to_argv`] for a child process).
//!
//! Numbers are checked as they are parsed ([`duration`], [`seconds`]): NaN, a negative value,
//! infinity or more than [`MAX_SECONDS`] is a clear error naming the argument, before the node
//! starts (clap's exit code 2). A ROS command-line tail (`--ros-args ...`) is split off
//! before clap sees the arguments (`ros_io::ros_args`).

use std::path::PathBuf;
use std::time::Duration;

/// Longest time any node argument may give, s: a week is far beyond any flight, and a larger
/// number is a typo (or `inf`).
pub const MAX_SECONDS: f64 = 7.0 * 24.0 * 3600.0;

/// `--fleet`, `--duration`, `--log-prefix`: what every node's command line has.
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct CommonArgs {
    /// Fleet file (YAML), e.g. config/fleet_testbed5.yaml.
    #[arg(long)]
    pub fleet: PathBuf,
    /// Stop after this long, s (default: run until SIGINT/SIGTERM). The bridge counts it from
    /// when every drone is up (its formation flight), then lands.
    #[arg(long, value_parser = duration, allow_negative_numbers = true)]
    pub duration: Option<Duration>,
    /// Tag added to every log line of this node (default: the node's name).
    #[arg(long)]
    pub log_prefix: Option<String>,
}

impl CommonArgs {
    /// Arguments for `fleet` with no duration and no prefix.
    pub fn new(fleet: impl Into<PathBuf>) -> Self {
        Self {
            fleet: fleet.into(),
            duration: None,
            log_prefix: None,
        }
    }
    /// The same, with `--duration`.
    pub fn with_duration(mut self, d: Option<Duration>) -> Self {
        self.duration = d;
        self
    }
    /// The same, with `--log-prefix`.
    pub fn with_log_prefix(mut self, p: impl Into<String>) -> Self {
        self.log_prefix = Some(p.into());
        self
    }
    /// The prefix, or `default` when none was given.
    pub fn prefix_or(&self, default: &str) -> String {
        self.log_prefix
            .clone()
            .unwrap_or_else(|| default.to_string())
    }
    /// These arguments as a child process gets them (parsed back to the same value).
    pub fn to_argv(&self) -> Vec<String> {
        let mut a = vec!["--fleet".to_string(), self.fleet.display().to_string()];
        if let Some(d) = self.duration {
            a.extend(["--duration".into(), d.as_secs_f64().to_string()]);
        }
        if let Some(p) = &self.log_prefix {
            a.extend(["--log-prefix".into(), p.clone()]);
        }
        a
    }
}

/// `--extra-ids`, `--no-discovery`: the nodes that read every drone's poses.
#[derive(Debug, Clone, PartialEq, Default, clap::Args)]
pub struct DiscoveryArgs {
    /// Further drone names to subscribe `/<id>/pose` for, beyond the fleet file (comma
    /// separated).
    #[arg(long, value_delimiter = ',')]
    pub extra_ids: Vec<String>,
    /// Do not scan DDS discovery for new `/<id>/pose` topics (fleet + --extra-ids only).
    #[arg(long)]
    pub no_discovery: bool,
}

/// Parses a time in s: finite, >= 0, at most [`MAX_SECONDS`].
pub fn seconds(text: &str) -> Result<f64, String> {
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("{text:?} is not a number of seconds"))?;
    if v.is_nan() {
        return Err("NaN is not a number of seconds".into());
    }
    if v < 0.0 {
        return Err(format!("{v} s is negative"));
    }
    if v > MAX_SECONDS {
        return Err(format!(
            "{v} s is more than {MAX_SECONDS} s (a week): give a bounded time"
        ));
    }
    Ok(v)
}

/// Parses a time in s that must be > 0 (a timeout, a deadline), as [`seconds`].
pub fn positive_seconds(text: &str) -> Result<f64, String> {
    let v = seconds(text)?;
    if v == 0.0 {
        return Err("0 s: must be > 0".into());
    }
    Ok(v)
}

/// Parses a duration in s, as [`seconds`].
pub fn duration(text: &str) -> Result<Duration, String> {
    seconds(text).map(Duration::from_secs_f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Node {
        #[command(flatten)]
        common: CommonArgs,
        #[command(flatten)]
        discovery: DiscoveryArgs,
        #[arg(long, value_parser = positive_seconds, default_value_t = 1.0)]
        timeout: f64,
    }

    fn parse(args: &[&str]) -> Result<Node, String> {
        Node::try_parse_from(["node"].iter().chain(args)).map_err(|e| e.to_string())
    }

    #[test]
    fn the_shared_arguments_parse_into_every_node_and_round_trip_through_argv() {
        let n = parse(&[
            "--fleet",
            "f.yaml",
            "--duration",
            "2.5",
            "--extra-ids",
            "a,b",
        ]);
        let Ok(n) = n else { panic!("{n:?}") };
        assert_eq!(n.common.duration, Some(Duration::from_millis(2500)));
        assert_eq!(n.discovery.extra_ids, ["a", "b"]);
        assert_eq!(n.common.prefix_or("wake_sim"), "wake_sim");
        let c = CommonArgs::new("f.yaml")
            .with_duration(Some(Duration::from_secs(60)))
            .with_log_prefix("cf1/anseroid");
        let argv = c.to_argv();
        let back = parse(&argv.iter().map(String::as_str).collect::<Vec<_>>());
        assert_eq!(back.map(|n| n.common), Ok(c));
    }

    #[test]
    fn nan_negative_and_unbounded_durations_are_refused_with_the_reason() {
        for (bad, why) in [
            ("nan", "NaN"),
            ("-5", "negative"),
            ("inf", "a week"),
            ("1e9", "a week"),
            ("soon", "not a number"),
        ] {
            let e = parse(&["--fleet", "f.yaml", "--duration", bad]);
            assert!(
                matches!(&e, Err(t) if t.contains("--duration") && t.contains(why)),
                "{bad}: {e:?}"
            );
        }
        assert!(parse(&["--fleet", "f.yaml", "--duration=-5"]).is_err());
        let e = parse(&["--fleet", "f.yaml", "--timeout", "0"]);
        assert!(
            matches!(&e, Err(t) if t.contains("--timeout") && t.contains("> 0")),
            "{e:?}"
        );
        assert!(
            parse(&["--fleet", "f.yaml", "--duration", "0"]).is_ok(),
            "0 s: stop at once"
        );
    }
}
