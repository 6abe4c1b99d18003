//! Latency percentiles over a reporting window, for the nodes' periodic stats lines.

/// Latencies collected over a reporting window (for the nodes' periodic stats lines).
#[derive(Debug, Clone, Default)]
pub struct LatencyWindow {
    samples_us: Vec<f64>,
}

/// Percentiles of one window, µs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatencySummary {
    pub n: usize,
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
}

impl LatencyWindow {
    /// One latency, s (non-finite values are ignored).
    pub fn push_s(&mut self, latency_s: f64) {
        if latency_s.is_finite() {
            self.samples_us.push(latency_s * 1e6);
        }
    }

    /// Nearest-rank percentiles of the window so far, and a fresh window; `None` if empty.
    pub fn take_summary(&mut self) -> Option<LatencySummary> {
        let mut v = std::mem::take(&mut self.samples_us);
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let at = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
        Some(LatencySummary {
            n: v.len(),
            p50_us: at(0.5),
            p99_us: at(0.99),
            max_us: at(1.0),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latency_window_percentiles_then_resets() {
        let mut w = LatencyWindow::default();
        assert_eq!(w.take_summary(), None);
        for k in (1..=100).rev() {
            w.push_s(k as f64 * 1e-6);
        }
        w.push_s(f64::NAN);
        let s = w.take_summary().expect("samples");
        assert_eq!(s.n, 100);
        assert!(
            (s.p50_us - 51.0).abs() < 1e-9 && (s.p99_us - 99.0).abs() < 1e-9,
            "{s:?}"
        );
        assert!((s.max_us - 100.0).abs() < 1e-9);
        assert_eq!(w.take_summary(), None, "window restarts empty");
    }
}
