//! Diagnosis latencies kept in bounded memory: the last [`LatencyWindow::capacity`] values in a
//! ring (from which the quantiles are read) and, over the node's lifetime, the count and the
//! largest. A node that runs for months holds the same few kilobytes as one that just started.

use std::collections::VecDeque;

/// How many of the latest latencies a node keeps (4096: an hour of 10-s windows on 11 assets).
pub const DEFAULT_LATENCY_WINDOW: usize = 4096;

/// The latest latencies (s), at most `capacity` of them, and lifetime count and maximum.
#[derive(Debug, Clone, PartialEq)]
pub struct LatencyWindow {
    capacity: usize,
    recent: VecDeque<f64>,
    count: u64,
    max_s: f64,
}

impl Default for LatencyWindow {
    fn default() -> Self {
        Self::new(DEFAULT_LATENCY_WINDOW)
    }
}

impl LatencyWindow {
    /// An empty window keeping the last `capacity` values (at least 1).
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(1);
        Self {
            capacity,
            recent: VecDeque::with_capacity(capacity),
            count: 0,
            max_s: f64::NAN,
        }
    }

    /// How many values it keeps.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Adds one latency (s); the oldest kept one goes once the window is full.
    pub fn push(&mut self, latency_s: f64) {
        if self.recent.len() == self.capacity {
            self.recent.pop_front();
        }
        self.recent.push_back(latency_s);
        self.count += 1;
        // NaN-aware: the first value replaces the initial NaN.
        self.max_s = self.max_s.max(latency_s);
    }

    /// The kept values, oldest first.
    pub fn recent(&self) -> Vec<f64> {
        self.recent.iter().copied().collect()
    }

    /// How many values are kept now (≤ capacity).
    pub fn len(&self) -> usize {
        self.recent.len()
    }

    /// True before the first value.
    pub fn is_empty(&self) -> bool {
        self.recent.is_empty()
    }

    /// Values pushed since the start (kept or not).
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The largest value since the start (NaN before the first).
    pub fn max_s(&self) -> f64 {
        self.max_s
    }

    /// The `q` quantile (0 the smallest, 1 the largest, nearest rank) of the kept values; NaN
    /// when empty.
    pub fn quantile(&self, q: f64) -> f64 {
        let mut v = self.recent();
        v.sort_by(f64::total_cmp);
        v.get(((v.len().max(1) - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize)
            .copied()
            .unwrap_or(f64::NAN)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn memory_stays_bounded_after_many_inserts() {
        let mut w = LatencyWindow::new(1000);
        let reserved = w.recent.capacity();
        for i in 0..1_000_000u64 {
            w.push((i % 1000) as f64 * 1e-3);
        }
        assert_eq!(w.len(), 1000);
        assert_eq!(w.count(), 1_000_000);
        assert_eq!(w.recent.capacity(), reserved, "the ring never reallocates");
        assert!((w.max_s() - 0.999).abs() < 1e-12);
    }

    #[test]
    fn quantiles_are_those_of_the_latest_values() {
        let mut w = LatencyWindow::new(100);
        for _ in 0..500 {
            w.push(10.0);
        }
        for i in 0..100 {
            w.push(f64::from(i));
        }
        assert_eq!(w.quantile(0.0), 0.0);
        assert_eq!(w.quantile(0.5), 50.0);
        assert_eq!(w.quantile(0.99), 98.0);
        assert_eq!(w.quantile(1.0), 99.0);
        assert_eq!(w.max_s(), 99.0);
        assert_eq!(w.recent().first(), Some(&0.0));
        assert!(LatencyWindow::new(0).quantile(0.5).is_nan());
    }
}
