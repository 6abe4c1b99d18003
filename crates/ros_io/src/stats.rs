//! DDS samples this process took from its subscriptions, by message type: what the middleware
//! delivered to it, counted so that the cost of a node graph (deliveries per control period,
//! per process) is measured, not argued (`bench_latency` reads the periodic line).
//!
//! Counted at [`crate::Subscription`]'s take (one relaxed atomic add per sample); a sample
//! that a KEEP_LAST reader overwrote before it was taken is not counted. Service requests and
//! replies are not counted.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, Once};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// Period of the [`LINE`] log line.
pub const PERIOD: Duration = Duration::from_secs(10);

/// Message of the periodic log line; its fields: `wall_s` (s since the Unix epoch), `total`
/// and `by_type` (quoted `package/Name:count` pairs, see [`format_by_type`]).
pub const LINE: &str = "DDS samples taken by this process";

/// One counter per message type (`package/Name`), created on a type's first subscription.
static COUNTERS: Mutex<BTreeMap<String, Arc<AtomicU64>>> = Mutex::new(BTreeMap::new());
static REPORTER: Once = Once::new();

/// The counter of samples of type `package/name` (the same one for every subscription of it).
pub(crate) fn counter(package: &str, name: &str) -> Arc<AtomicU64> {
    let mut m = COUNTERS
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    Arc::clone(m.entry(format!("{package}/{name}")).or_default())
}

/// Samples taken so far, by message type (`package/Name`), and their total.
pub fn samples_taken() -> (u64, BTreeMap<String, u64>) {
    let m = COUNTERS
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let by: BTreeMap<String, u64> = m
        .iter()
        .map(|(k, v)| (k.clone(), v.load(Ordering::Relaxed)))
        .collect();
    (by.values().sum(), by)
}

/// `type:count` pairs, space separated (the `by_type` field of the log line).
pub fn format_by_type(by: &BTreeMap<String, u64>) -> String {
    by.iter()
        .filter(|(_, n)| **n > 0)
        .map(|(k, n)| format!("{k}:{n}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// One [`LINE`] read back from a log: (`wall_s`, `total`, `by_type`); `None` for any other line.
pub fn parse_line(line: &str) -> Option<(f64, u64, BTreeMap<String, u64>)> {
    let fields = line.split_once(LINE)?.1;
    let field = |name: &str| {
        let rest = fields.split_once(&format!("{name}="))?.1;
        Some(rest.split_whitespace().next()?.to_string())
    };
    let wall_s = field("wall_s")?.parse().ok()?;
    let total = field("total")?.parse().ok()?;
    let quoted = fields.split_once("by_type=\"")?.1.split_once('"')?.0;
    let by = quoted
        .split_whitespace()
        .filter_map(|kv| {
            let (k, n) = kv.rsplit_once(':')?;
            Some((k.to_string(), n.parse().ok()?))
        })
        .collect();
    Some((wall_s, total, by))
}

/// Starts (once per process) the thread that logs [`LINE`] every [`PERIOD`] while the count
/// grows: cumulative totals with the wall clock (`wall_s`, s since the Unix epoch), so a reader
/// of the log takes the rate between any two lines.
pub(crate) fn start_reporter() {
    REPORTER.call_once(|| {
        let spawned = std::thread::Builder::new()
            .name("ros-io-stats".into())
            .spawn(|| {
                let mut last = 0;
                loop {
                    std::thread::sleep(PERIOD);
                    let (total, by) = samples_taken();
                    if total == last {
                        continue;
                    }
                    last = total;
                    let wall_s = SystemTime::now()
                        .duration_since(UNIX_EPOCH)
                        .map_or(0.0, |d| d.as_secs_f64());
                    tracing::info!(wall_s, total, by_type = ?format_by_type(&by), "{LINE}");
                }
            });
        if let Err(e) = spawned {
            tracing::warn!(error = %e, "no DDS sample counts: the stats thread did not start");
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subscriptions_of_one_type_share_a_counter_and_the_total_sums_the_types() {
        let a = counter("stats_test_pkg", "A");
        let a2 = counter("stats_test_pkg", "A");
        let b = counter("stats_test_pkg", "B");
        a.fetch_add(2, Ordering::Relaxed);
        a2.fetch_add(3, Ordering::Relaxed);
        b.fetch_add(1, Ordering::Relaxed);
        let (total, by) = samples_taken();
        assert_eq!(by["stats_test_pkg/A"], 5);
        assert_eq!(by["stats_test_pkg/B"], 1);
        assert!(total >= 6);
        let line = format_by_type(&by);
        assert!(
            line.contains("stats_test_pkg/A:5 stats_test_pkg/B:1"),
            "{line}"
        );
    }

    /// The line as `tracing_subscriber::fmt` writes it reads back (what `bench_latency` does).
    #[test]
    fn the_logged_line_parses_back() {
        #[derive(Clone, Default)]
        struct Buf(Arc<Mutex<Vec<u8>>>);
        impl std::io::Write for Buf {
            fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
                self.0.lock().expect("buffer").extend_from_slice(b);
                Ok(b.len())
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        let buf = Buf::default();
        let sink = buf.clone();
        let sub = tracing_subscriber::fmt()
            .with_ansi(false)
            .with_writer(move || sink.clone())
            .finish();
        let by: BTreeMap<String, u64> = [
            ("geometry_msgs/PoseStamped".to_string(), 1100),
            ("anseroids_msgs/WakeField".to_string(), 11),
        ]
        .into();
        tracing::subscriber::with_default(sub, || {
            let (wall_s, total) = (1_712_345_678.25_f64, 1111_u64);
            tracing::info!(wall_s, total, by_type = ?format_by_type(&by), "{LINE}");
        });
        let text = String::from_utf8(buf.0.lock().expect("buffer").clone()).expect("utf-8");
        let (wall_s, total, back) = parse_line(text.trim()).expect("parses");
        assert_eq!((wall_s, total), (1_712_345_678.25, 1111));
        assert_eq!(back, by);
        assert!(parse_line("anseroid_node stats published=3").is_none());
    }
}
