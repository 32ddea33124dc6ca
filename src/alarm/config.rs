//! Alarm configuration (the alarm philosophy's limits, IEC 62682 §6 and ISA-18.2 §10: set point,
//! deadband, on-delay as k-of-n persistence, off-delay, latching, maximum shelve time).

use serde::{Deserialize, Serialize};

use super::error::AlarmError;
use super::types::{AlarmKey, Level, Location};

/// One level (alert or danger) of one location.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LevelConfig {
    /// The alarm raises on values at or above this limit (severity S, or normalised HI).
    pub set_limit: f64,
    /// The condition clears below `clear_fraction · set_limit` (the deadband, ISA-18.2 §10.4).
    pub clear_fraction: f64,
    /// Raise when `persistence_k` of the last `persistence_n` records are at or above the limit.
    pub persistence_k: usize,
    /// Window of the k-of-n persistence (records).
    pub persistence_n: usize,
    /// The condition must stay below the clear limit this long before it returns to normal (s).
    pub off_delay_s: f64,
    /// Latching (ISA-18.2 "latching alarm"): an unacknowledged alarm stays `unacknowledged` after
    /// the condition clears, instead of `returned_unacknowledged`.
    pub latching: bool,
}

impl Default for LevelConfig {
    fn default() -> Self {
        Self {
            set_limit: 1.0,
            clear_fraction: 0.85,
            persistence_k: 3,
            persistence_n: 5,
            off_delay_s: 60.0,
            latching: true,
        }
    }
}

impl LevelConfig {
    /// A default level with this set limit.
    pub fn with_limit(set_limit: f64) -> Self {
        Self {
            set_limit,
            ..Self::default()
        }
    }

    /// `clear_fraction · set_limit`.
    pub fn clear_limit(&self) -> f64 {
        self.clear_fraction * self.set_limit
    }

    /// The off-delay in ns.
    pub fn off_delay_ns(&self) -> u64 {
        // Validated finite and non-negative; the cast saturates.
        (self.off_delay_s * 1e9) as u64
    }

    /// Checks the limits.
    pub fn validate(&self, what: &str) -> Result<(), AlarmError> {
        let bad = |m: &str| Err(AlarmError::Config(format!("{what}: {m}")));
        if !self.set_limit.is_finite() {
            return bad("set_limit must be finite");
        }
        if !(self.clear_fraction > 0.0 && self.clear_fraction <= 1.0) {
            return bad("clear_fraction must be in (0, 1]");
        }
        if self.persistence_k == 0 || self.persistence_k > self.persistence_n {
            return bad("need 1 <= persistence_k <= persistence_n");
        }
        if !(self.off_delay_s.is_finite() && self.off_delay_s >= 0.0) {
            return bad("off_delay_s must be finite and >= 0");
        }
        Ok(())
    }
}

/// Alert and danger limits of one damage location.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LocationLimits {
    /// Alert level.
    pub alert: LevelConfig,
    /// Danger level.
    pub danger: LevelConfig,
}

impl LocationLimits {
    /// Default levels with these set limits.
    pub fn new(alert: f64, danger: f64) -> Self {
        Self {
            alert: LevelConfig::with_limit(alert),
            danger: LevelConfig::with_limit(danger),
        }
    }
}

impl Default for LocationLimits {
    fn default() -> Self {
        Self::new(SEVERITY_ALERT, SEVERITY_DANGER)
    }
}

/// Default alert limit on the model-based severity S.
pub const SEVERITY_ALERT: f64 = 0.2;
/// Default danger limit on the model-based severity S.
pub const SEVERITY_DANGER: f64 = 0.5;
/// Alert limit on the normalised health indicator (as [`crate::diagnostics::report::Verdict`]).
pub const HI_ALERT: f64 = 1.0;
/// Danger limit on the normalised health indicator.
pub const HI_DANGER: f64 = 2.0;

/// Alarm-quality limits (ISA-18.2 §16 / EEMUA 191 performance metrics).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QualityConfig {
    /// An alarm chatters with this many activations or more ...
    pub chatter_count: usize,
    /// ... within this window (s).
    pub chatter_window_s: u64,
    /// The node floods with more than this many activations ...
    pub flood_count: usize,
    /// ... within this window (s).
    pub flood_window_s: u64,
}

impl Default for QualityConfig {
    fn default() -> Self {
        Self {
            chatter_count: 3,
            chatter_window_s: 60,
            flood_count: 10,
            flood_window_s: 600,
        }
    }
}

/// The whole alarm configuration of a node.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AlarmConfig {
    /// Wheel damage levels.
    pub wheel: LocationLimits,
    /// Pinion damage levels.
    pub pinion: LocationLimits,
    /// The levels of every component of a drivetrain asset (gear or bearing), on its health
    /// indicator: alert 1.0, danger 2.0 by default.
    pub component: LocationLimits,
    /// The sensor-fault alarm, on the fault flag (1 faulted, 0 healthy): set at 1.0.
    pub sensor: LevelConfig,
    /// Maximum shelve time, one-shot and timed (s) (OPC UA Part 9 `MaxTimeShelved`).
    pub max_shelve_s: u64,
    /// Chattering and flood limits.
    pub quality: QualityConfig,
}

impl Default for AlarmConfig {
    /// Limits on the model-based severity: alert 0.2, danger 0.5; latching damage alarms; a
    /// non-latching sensor alarm that raises on the first faulty record and clears on the first
    /// good one; 8 h maximum shelve time.
    fn default() -> Self {
        Self {
            wheel: LocationLimits::default(),
            pinion: LocationLimits::default(),
            component: LocationLimits::new(HI_ALERT, HI_DANGER),
            sensor: LevelConfig {
                set_limit: 1.0,
                clear_fraction: 0.5,
                persistence_k: 1,
                persistence_n: 1,
                off_delay_s: 0.0,
                latching: false,
            },
            max_shelve_s: 8 * 3600,
            quality: QualityConfig::default(),
        }
    }
}

impl AlarmConfig {
    /// The defaults with limits on the normalised health indicator: alert 1.0, danger 2.0.
    pub fn health_indicator() -> Self {
        Self {
            wheel: LocationLimits::new(HI_ALERT, HI_DANGER),
            pinion: LocationLimits::new(HI_ALERT, HI_DANGER),
            ..Self::default()
        }
    }

    /// The level configuration of an alarm; `None` for a level the location lacks (sensor danger).
    pub fn level(&self, key: &AlarmKey) -> Option<&LevelConfig> {
        match (&key.location, key.level) {
            (Location::Component(_), Level::Alert) => Some(&self.component.alert),
            (Location::Component(_), Level::Danger) => Some(&self.component.danger),
            (Location::Wheel, Level::Alert) => Some(&self.wheel.alert),
            (Location::Wheel, Level::Danger) => Some(&self.wheel.danger),
            (Location::Pinion, Level::Alert) => Some(&self.pinion.alert),
            (Location::Pinion, Level::Danger) => Some(&self.pinion.danger),
            (Location::Sensor, Level::Alert) => Some(&self.sensor),
            (Location::Sensor, Level::Danger) => None,
        }
    }

    /// Checks every level and the quality limits.
    pub fn validate(&self) -> Result<(), AlarmError> {
        let component = [Level::Alert, Level::Danger]
            .map(|l| AlarmKey::new(Location::Component("component".into()), l));
        for key in AlarmKey::ALL.into_iter().chain(component) {
            if let Some(level) = self.level(&key) {
                level.validate(&key.to_string())?;
            }
        }
        if self.max_shelve_s == 0 {
            return Err(AlarmError::Config("max_shelve_s must be positive".into()));
        }
        let q = &self.quality;
        if q.chatter_count == 0 || q.chatter_window_s == 0 || q.flood_window_s == 0 {
            return Err(AlarmError::Config(
                "quality windows and counts must be positive".into(),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_round_trip() {
        let c = AlarmConfig::default();
        assert!(c.validate().is_ok());
        assert!(AlarmConfig::health_indicator().validate().is_ok());
        assert_eq!(c.wheel.alert.set_limit, 0.2);
        assert_eq!(c.pinion.danger.set_limit, 0.5);
        assert!((c.wheel.alert.clear_limit() - 0.17).abs() < 1e-12);
        assert_eq!(c.wheel.alert.off_delay_ns(), 60_000_000_000);
        let toml = toml::to_string(&c).expect("serialise");
        let back: AlarmConfig = toml::from_str(&toml).expect("parse");
        assert_eq!(back, c);
        let partial: AlarmConfig =
            toml::from_str("max_shelve_s = 60\n[wheel.alert]\nset_limit = 0.3\n")
                .expect("parse partial");
        assert_eq!(partial.wheel.alert.set_limit, 0.3);
        assert_eq!(partial.wheel.alert.persistence_k, 3);
        assert_eq!(partial.max_shelve_s, 60);
    }

    #[test]
    fn bad_configs_are_rejected() {
        let mut c = AlarmConfig::default();
        c.pinion.alert.persistence_k = 6;
        assert!(matches!(c.validate(), Err(AlarmError::Config(_))));
        let mut c = AlarmConfig::default();
        c.wheel.danger.clear_fraction = 1.5;
        assert!(c.validate().is_err());
        let mut c = AlarmConfig::default();
        c.sensor.off_delay_s = f64::NAN;
        assert!(c.validate().is_err());
    }
}
