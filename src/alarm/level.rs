//! Level evaluation of one alarm on a scalar (ISA-18.2 §10.4–10.5): set limit, deadband, k-of-n
//! persistence as the on-delay, and an off-delay.

use std::collections::VecDeque;

use super::config::LevelConfig;

/// What one record did to the condition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LevelChange {
    /// k of the last n records were at or above the set limit.
    Raised {
        /// Records at or above the limit in the window.
        above: usize,
        /// Records in the window (n).
        n: usize,
    },
    /// The value stayed below the clear limit for the off-delay.
    Cleared {
        /// How long it stayed below (ns).
        held_ns: u64,
    },
}

/// The debounced condition of one alarm.
///
/// Inactive: each record pushes `value >= set_limit` into a window of the last n records; k in the
/// window raise it. Active: a value below `clear_fraction · set_limit` starts the off-delay timer,
/// a value at or above the clear limit (the deadband included) stops it; when the timer reaches
/// the off-delay the condition clears and the window empties, so the next raise needs k fresh
/// records. Non-finite values carry no evidence and are ignored.
#[derive(Debug, Clone, PartialEq)]
pub struct LevelDetector {
    config: LevelConfig,
    window: VecDeque<bool>,
    active: bool,
    clear_since_ns: Option<u64>,
}

impl LevelDetector {
    /// An inactive detector with an empty window.
    pub fn new(config: LevelConfig) -> Self {
        Self {
            config,
            window: VecDeque::with_capacity(config.persistence_n),
            active: false,
            clear_since_ns: None,
        }
    }

    /// True while the condition is active.
    pub fn is_active(&self) -> bool {
        self.active
    }

    /// The retained parts: (window oldest first, active, off-delay start).
    pub fn parts(&self) -> (Vec<bool>, bool, Option<u64>) {
        (
            self.window.iter().copied().collect(),
            self.active,
            self.clear_since_ns,
        )
    }

    /// A detector under `config` in the retained state of [`LevelDetector::parts`]; a window
    /// longer than the configuration's n keeps its newest n records.
    pub fn from_parts(
        config: LevelConfig,
        window: &[bool],
        active: bool,
        clear_since_ns: Option<u64>,
    ) -> Self {
        let keep = window.len().min(config.persistence_n);
        Self {
            config,
            window: window[window.len() - keep..].iter().copied().collect(),
            active,
            clear_since_ns,
        }
    }

    /// Forgets the window and the off-delay timer (after suppression or out of service), keeping
    /// whether the condition was active.
    pub fn restart(&mut self) {
        self.window.clear();
        self.clear_since_ns = None;
    }

    /// One record.
    pub fn update(&mut self, value: f64, time_ns: u64) -> Option<LevelChange> {
        if !value.is_finite() {
            return None;
        }
        if self.active {
            self.update_active(value, time_ns)
        } else {
            self.update_inactive(value)
        }
    }

    fn update_inactive(&mut self, value: f64) -> Option<LevelChange> {
        self.window.push_back(value >= self.config.set_limit);
        while self.window.len() > self.config.persistence_n {
            self.window.pop_front();
        }
        let above = self.window.iter().filter(|&&a| a).count();
        if above < self.config.persistence_k {
            return None;
        }
        self.active = true;
        self.clear_since_ns = None;
        Some(LevelChange::Raised {
            above,
            n: self.config.persistence_n,
        })
    }

    fn update_active(&mut self, value: f64, time_ns: u64) -> Option<LevelChange> {
        if value >= self.config.clear_limit() {
            self.clear_since_ns = None;
            return None;
        }
        let since = *self.clear_since_ns.get_or_insert(time_ns);
        let held_ns = time_ns.saturating_sub(since);
        if held_ns < self.config.off_delay_ns() {
            return None;
        }
        self.active = false;
        self.restart();
        Some(LevelChange::Cleared { held_ns })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000_000;

    fn detector() -> LevelDetector {
        LevelDetector::new(LevelConfig::with_limit(0.4))
    }

    #[test]
    fn two_of_five_do_not_raise_the_third_does() {
        let mut d = detector();
        for (i, v) in [0.5, 0.1, 0.5, 0.1].into_iter().enumerate() {
            assert_eq!(d.update(v, i as u64 * S), None);
        }
        assert_eq!(
            d.update(0.45, 4 * S),
            Some(LevelChange::Raised { above: 3, n: 5 })
        );
        assert!(d.is_active());
    }

    #[test]
    fn old_records_leave_the_window() {
        let mut d = detector();
        for (i, v) in [0.5, 0.5, 0.1, 0.1, 0.1, 0.1].into_iter().enumerate() {
            assert_eq!(d.update(v, i as u64 * S), None);
        }
        // The first two left the window: one more above is 1 of 5.
        assert_eq!(d.update(0.5, 6 * S), None);
    }

    #[test]
    fn deadband_holds_an_active_condition_and_does_not_raise() {
        let mut d = detector();
        // Clear limit 0.34, set 0.40: 0.38 is in the deadband.
        for i in 0..5 {
            assert_eq!(d.update(0.38, i * S), None);
        }
        assert!(!d.is_active());
        for i in 5..8 {
            d.update(0.5, i * S);
        }
        assert!(d.is_active());
        for i in 8..200 {
            assert_eq!(d.update(0.38, i * S), None);
        }
        assert!(d.is_active());
    }

    #[test]
    fn off_delay_must_elapse_uninterrupted() {
        let mut d = detector();
        for i in 0..3 {
            d.update(0.5, i * S);
        }
        assert_eq!(d.update(0.1, 10 * S), None);
        assert_eq!(d.update(0.1, 69 * S), None); // 59 s clear
        assert_eq!(d.update(0.36, 70 * S), None); // back above the clear limit: timer stops
        assert_eq!(d.update(0.1, 80 * S), None);
        assert_eq!(d.update(0.1, 139 * S), None);
        assert_eq!(
            d.update(0.1, 140 * S),
            Some(LevelChange::Cleared { held_ns: 60 * S })
        );
        assert!(!d.is_active());
    }

    #[test]
    fn non_finite_values_are_ignored() {
        let mut d = detector();
        d.update(0.5, 0);
        d.update(0.5, S);
        assert_eq!(d.update(f64::NAN, 2 * S), None);
        assert_eq!(d.update(f64::INFINITY, 3 * S), None);
        assert!(!d.is_active());
        assert!(d.update(0.5, 4 * S).is_some());
    }
}
