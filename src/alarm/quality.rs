//! Alarm quality measured by the node itself (ISA-18.2 §16 and EEMUA 191 performance metrics):
//! chattering alarms (3 or more activations of one alarm within 60 s) and floods (more than 10
//! activations across the node within 10 minutes). Windows are inclusive: activations `w` seconds
//! apart are within a `w` s window.

use std::collections::{BTreeMap, VecDeque};

use serde::{Deserialize, Serialize};

use super::config::QualityConfig;
use super::types::AlarmKey;

const NS_PER_S: u64 = 1_000_000_000;

/// An alarm of the node: asset and key.
pub type NodeAlarm = (String, AlarmKey);

/// One chattering alarm in a [`QualityReport`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChatteringAlarm {
    /// Asset.
    pub asset: String,
    /// Which alarm.
    pub alarm: AlarmKey,
    /// Its activations within the chatter window.
    pub activations: usize,
}

/// The node's alarm quality at one time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QualityReport {
    /// Time of the report (ns).
    pub time_ns: u64,
    /// Alarms chattering now.
    pub chattering: Vec<ChatteringAlarm>,
    /// Activations across the node within the flood window.
    pub flood_window_activations: usize,
    /// The node floods now.
    pub flood: bool,
    /// Annunciated activations since start.
    pub total_activations: u64,
    /// Times an alarm started chattering.
    pub chattering_episodes: u64,
    /// Times the node started flooding.
    pub flood_episodes: u64,
}

/// Counts activations.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct QualityMonitor {
    config: QualityConfig,
    per_alarm: BTreeMap<NodeAlarm, VecDeque<u64>>,
    node: VecDeque<u64>,
    total: u64,
    chattering_episodes: u64,
    flood_episodes: u64,
}

fn prune(times: &mut VecDeque<u64>, now_ns: u64, window_s: u64) {
    let start = now_ns.saturating_sub(window_s.saturating_mul(NS_PER_S));
    while times.front().is_some_and(|&t| t < start) {
        times.pop_front();
    }
}

fn count_since(times: &VecDeque<u64>, now_ns: u64, window_s: u64) -> usize {
    let start = now_ns.saturating_sub(window_s.saturating_mul(NS_PER_S));
    times.iter().filter(|&&t| t >= start && t <= now_ns).count()
}

impl QualityMonitor {
    /// An empty monitor.
    pub fn new(config: QualityConfig) -> Self {
        Self {
            config,
            ..Self::default()
        }
    }

    /// Records one annunciated activation (times must not go backwards).
    pub fn record_activation(&mut self, alarm: &NodeAlarm, time_ns: u64) {
        let c = self.config;
        let times = self.per_alarm.entry(alarm.clone()).or_default();
        prune(times, time_ns, c.chatter_window_s);
        times.push_back(time_ns);
        if times.len() == c.chatter_count {
            self.chattering_episodes += 1;
        }
        prune(&mut self.node, time_ns, c.flood_window_s);
        self.node.push_back(time_ns);
        if self.node.len() == c.flood_count + 1 {
            self.flood_episodes += 1;
        }
        self.total += 1;
    }

    /// True while this alarm has `chatter_count` or more activations within the window ending now.
    pub fn is_chattering(&self, alarm: &NodeAlarm, time_ns: u64) -> bool {
        self.per_alarm.get(alarm).is_some_and(|t| {
            count_since(t, time_ns, self.config.chatter_window_s) >= self.config.chatter_count
        })
    }

    /// True while the node has more than `flood_count` activations within the window ending now.
    pub fn is_flood(&self, time_ns: u64) -> bool {
        count_since(&self.node, time_ns, self.config.flood_window_s) > self.config.flood_count
    }

    /// The report at `time_ns`.
    pub fn report(&self, time_ns: u64) -> QualityReport {
        let window = self.config.chatter_window_s;
        let chattering = self
            .per_alarm
            .iter()
            .map(|((asset, alarm), t)| ChatteringAlarm {
                asset: asset.clone(),
                alarm: alarm.clone(),
                activations: count_since(t, time_ns, window),
            })
            .filter(|c| c.activations >= self.config.chatter_count)
            .collect();
        QualityReport {
            time_ns,
            chattering,
            flood_window_activations: count_since(&self.node, time_ns, self.config.flood_window_s),
            flood: self.is_flood(time_ns),
            total_activations: self.total,
            chattering_episodes: self.chattering_episodes,
            flood_episodes: self.flood_episodes,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::alarm::types::{Level, Location};

    const S: u64 = NS_PER_S;

    fn alarm(location: Location) -> NodeAlarm {
        ("wt01".into(), AlarmKey::new(location, Level::Alert))
    }

    #[test]
    fn three_in_sixty_seconds_chatter_three_in_sixty_one_do_not() {
        let mut q = QualityMonitor::new(QualityConfig::default());
        let a = alarm(Location::Wheel);
        for t in [0, 30, 60] {
            q.record_activation(&a, t * S);
        }
        assert!(q.is_chattering(&a, 60 * S));
        assert_eq!(q.report(60 * S).chattering.len(), 1);
        assert_eq!(q.report(60 * S).chattering_episodes, 1);
        assert!(!q.is_chattering(&a, 61 * S), "the first left the window");

        let mut q = QualityMonitor::new(QualityConfig::default());
        for t in [0, 30, 61] {
            q.record_activation(&a, t * S);
        }
        assert!(!q.is_chattering(&a, 61 * S));
        assert!(q.report(61 * S).chattering.is_empty());
        assert_eq!(q.report(61 * S).chattering_episodes, 0);
    }

    #[test]
    fn eleven_in_ten_minutes_flood_ten_do_not() {
        let mut q = QualityMonitor::new(QualityConfig::default());
        let locations = [Location::Wheel, Location::Pinion, Location::Sensor];
        for i in 0..10u64 {
            q.record_activation(&alarm(locations[i as usize % 3].clone()), i * 60 * S);
        }
        assert!(!q.is_flood(540 * S), "10 is not more than 10");
        q.record_activation(&alarm(Location::Wheel), 600 * S);
        assert!(q.is_flood(600 * S));
        let r = q.report(600 * S);
        assert!(r.flood);
        assert_eq!(r.flood_window_activations, 11);
        assert_eq!(r.flood_episodes, 1);
        assert!(!q.is_flood(601 * S));
    }
}
