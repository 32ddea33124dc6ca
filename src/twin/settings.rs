//! The node's settings: one validated struct every asset pipeline shares.
//!
//! A caller fills [`TwinOptions`] (every field has a sane default) and gets [`TwinSettings`] only
//! through [`TwinSettings::new`], which checks every value and derives the rest: the window of
//! the signature records equals the diagnosis window (features of a window and of the bank's
//! records compare only at equal length), the bank measures the monitored channel at the node's
//! DAQ rate, and the configuration hash that every alarm's evidence carries is the hash of the
//! gearbox model. The derived fields are private, so no caller restates them and none can drift.

use std::path::{Path, PathBuf};

use thiserror::Error;

use super::bank::default_cache_dir;
use super::signatures::SignatureSetup;
use super::validate::FrameLimits;
use crate::alarm::{AlarmConfig, AlarmError};
use crate::daq::Channel;
use crate::diagnostics::pipeline::PipelineConfig;
use crate::diagnostics::prognosis::PrognosisConfig;
use crate::model::Config;
use crate::stream::keys::DEFAULT_PREFIX;

/// What a caller of the node chooses. [`TwinSettings::new`] validates it.
#[derive(Debug, Clone)]
pub struct TwinOptions {
    /// Key prefix (`geartwin`).
    pub prefix: String,
    /// The gearbox model (geometry, mesh, bearings); speed and torque come from the stream.
    pub base: Config,
    /// The monitored channels, each diagnosed on its own against its own bank (measured on the
    /// same channel) and combined into one estimate; the first is the primary one (its
    /// diagnosis details lead the Diagnosis message). At least one, no repeats, never the DTE.
    pub channels: Vec<Channel>,
    /// DAQ rate the windows are sized for (Hz); a stream at another rate is resized.
    pub fs_hz: f64,
    /// Diagnosis window (s); the bank's records have the same length.
    pub window_s: f64,
    /// Time between windows (s), 0 < hop ≤ `window_s`.
    pub hop_s: f64,
    /// Frame limits.
    pub limits: FrameLimits,
    /// Alarm limits.
    pub alarm: AlarmConfig,
    /// The front end (Poincaré features on).
    pub pipeline: PipelineConfig,
    /// How signatures are measured; its record length, channel and rate are set from the
    /// window, channel and rate above.
    pub signatures: SignatureSetup,
    /// Signature cache folder.
    pub cache_dir: PathBuf,
    /// Below this pinion speed the machine is idle (rpm).
    pub idle_rpm: f64,
    /// The twin's model follows the speed and torque frame by frame within ±this (relative
    /// speed) of the point it was started at, and is restarted at the new point beyond.
    pub follow_range: f64,
    /// A window whose RMS is at or below this is a flat sensor (channel unit).
    pub flat_rms: f64,
    /// A window whose RMS exceeds the healthy twin's by more than this is a noisy sensor (dB).
    pub noisy_db: f64,
    /// The prognosis of every gear (its failure threshold is `--failure-severity`).
    pub prognosis: PrognosisConfig,
}

impl Default for TwinOptions {
    /// The paper's gearbox, `acc_pinion_x_mps2` at 25.6 kHz, 10-s windows every 10 s, default
    /// limits and alarms, the default signature setup and cache, idle below 60 rpm, a twin that
    /// follows ±20 % in speed, flat below 1 µm/s², noisy above +12 dB, failure at S = 0.7.
    fn default() -> Self {
        let signatures = SignatureSetup::default();
        Self {
            prefix: DEFAULT_PREFIX.to_string(),
            base: Config::paper(),
            channels: vec![Channel::AccPinionX],
            fs_hz: signatures.sensor.fs_hz,
            window_s: signatures.duration_s,
            hop_s: signatures.duration_s,
            limits: FrameLimits::default(),
            alarm: AlarmConfig::default(),
            pipeline: PipelineConfig::default(),
            cache_dir: default_cache_dir(),
            signatures,
            idle_rpm: 60.0,
            follow_range: 0.2,
            flat_rms: 1e-6,
            noisy_db: 12.0,
            prognosis: PrognosisConfig::default(),
        }
    }
}

/// Settings that [`TwinSettings::new`] refused: the option, the value and what is allowed.
#[derive(Debug, Error)]
pub enum SettingsError {
    /// A number out of its domain.
    #[error("twin setting `{option}` = {value}: {allowed}")]
    OutOfRange {
        /// The option (the [`TwinOptions`] field, as the command line names it).
        option: &'static str,
        /// The value given.
        value: f64,
        /// What is allowed.
        allowed: String,
    },
    /// The monitored channels are not a usable set.
    #[error("twin setting `channels` = [{given}]: {allowed}")]
    Channels {
        /// The channels given, by name.
        given: String,
        /// What is allowed.
        allowed: String,
    },
    /// The alarm configuration is invalid.
    #[error("twin setting `alarm`: {0}")]
    Alarm(#[from] AlarmError),
}

/// Refuses an empty set, a repeated channel, and the DTE (the model's own coordinate, which no
/// sensor measures).
fn validate_channels(channels: &[Channel]) -> Result<(), SettingsError> {
    let refuse = |allowed: &str| SettingsError::Channels {
        given: channels
            .iter()
            .map(|c| c.name())
            .collect::<Vec<_>>()
            .join(", "),
        allowed: format!(
            "{allowed}; known channels: {}",
            Channel::ALL
                .iter()
                .filter(|c| **c != Channel::Dte)
                .map(|c| c.name())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    if channels.is_empty() {
        return Err(refuse("at least one channel"));
    }
    if channels.contains(&Channel::Dte) {
        return Err(refuse("the DTE is not measurable"));
    }
    let mut seen = std::collections::HashSet::new();
    if !channels.iter().all(|c| seen.insert(*c)) {
        return Err(refuse("each channel at most once"));
    }
    Ok(())
}

/// How the node diagnoses: validated [`TwinOptions`] and what follows from them.
#[derive(Debug, Clone)]
pub struct TwinSettings {
    options: TwinOptions,
    config_hash: String,
}

impl Default for TwinSettings {
    /// [`TwinSettings::new`] of the default [`TwinOptions`], which are valid.
    fn default() -> Self {
        let options = TwinOptions::default();
        let config_hash = options.base.hash_hex();
        Self {
            options: Self::derive(options),
            config_hash,
        }
    }
}

impl TwinSettings {
    /// Checks `options` (window, hop, rate, thresholds, alarm limits) and derives the
    /// signature setup (record length = window, channel, rate) and the configuration hash.
    pub fn new(options: TwinOptions) -> Result<Self, SettingsError> {
        let positive = |option: &'static str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(SettingsError::OutOfRange {
                    option,
                    value,
                    allowed: "a finite number > 0".into(),
                })
            }
        };
        positive("window_s", options.window_s)?;
        positive("hop_s", options.hop_s)?;
        positive("fs_hz", options.fs_hz)?;
        positive("flat_rms", options.flat_rms)?;
        positive("noisy_db", options.noisy_db)?;
        if !(options.follow_range.is_finite() && (0.0..0.5).contains(&options.follow_range)) {
            return Err(SettingsError::OutOfRange {
                option: "follow_range",
                value: options.follow_range,
                allowed: "0 ≤ follow_range < 0.5".to_string(),
            });
        }
        if options.hop_s > options.window_s {
            return Err(SettingsError::OutOfRange {
                option: "hop_s",
                value: options.hop_s,
                allowed: format!("0 < hop_s ≤ window_s ({} s)", options.window_s),
            });
        }
        if !(options.idle_rpm.is_finite() && options.idle_rpm >= 0.0) {
            return Err(SettingsError::OutOfRange {
                option: "idle_rpm",
                value: options.idle_rpm,
                allowed: "a finite number ≥ 0".into(),
            });
        }
        let failure = options.prognosis.failure_threshold;
        if !(failure.is_finite() && failure > 0.0 && failure <= 1.0) {
            return Err(SettingsError::OutOfRange {
                option: "failure_severity",
                value: failure,
                allowed: "a severity 0 < S ≤ 1".into(),
            });
        }
        validate_channels(&options.channels)?;
        options.alarm.validate()?;
        let config_hash = options.base.hash_hex();
        Ok(Self {
            options: Self::derive(options),
            config_hash,
        })
    }

    /// The signature setup follows the window, the channel and the rate.
    fn derive(mut options: TwinOptions) -> TwinOptions {
        options.signatures.duration_s = options.window_s;
        options.signatures.sensor.fs_hz = options.fs_hz;
        let primary = options
            .channels
            .first()
            .copied()
            .unwrap_or(Channel::AccPinionX);
        options.signatures = options.signatures.with_channel(primary.name());
        options
    }

    /// The options these settings were made from (with the derived signature setup).
    pub fn options(&self) -> &TwinOptions {
        &self.options
    }

    /// Key prefix (`geartwin`).
    pub fn prefix(&self) -> &str {
        &self.options.prefix
    }
    /// The gearbox model.
    pub fn base(&self) -> &Config {
        &self.options.base
    }
    /// The primary monitored channel (the first of [`TwinSettings::channels`]).
    pub fn channel(&self) -> Channel {
        self.options.channels[0]
    }
    /// Every monitored channel, the primary first.
    pub fn channels(&self) -> &[Channel] {
        &self.options.channels
    }
    /// How the bank of `channel` is measured: the primary's setup on that channel.
    pub fn signatures_of(&self, channel: Channel) -> SignatureSetup {
        self.options.signatures.clone().with_channel(channel.name())
    }
    /// DAQ rate the windows are sized for (Hz).
    pub fn fs_hz(&self) -> f64 {
        self.options.fs_hz
    }
    /// Diagnosis window (s), also the bank's record length.
    pub fn window_s(&self) -> f64 {
        self.options.window_s
    }
    /// Time between windows (s).
    pub fn hop_s(&self) -> f64 {
        self.options.hop_s
    }
    /// Frame limits.
    pub fn limits(&self) -> FrameLimits {
        self.options.limits
    }
    /// Alarm limits (validated).
    pub fn alarm(&self) -> &AlarmConfig {
        &self.options.alarm
    }
    /// The front end.
    pub fn pipeline(&self) -> &PipelineConfig {
        &self.options.pipeline
    }
    /// How signatures are measured (record length = window).
    pub fn signatures(&self) -> &SignatureSetup {
        &self.options.signatures
    }
    /// The prognosis settings.
    pub fn prognosis(&self) -> &PrognosisConfig {
        &self.options.prognosis
    }

    /// Signature cache folder.
    pub fn cache_dir(&self) -> &Path {
        &self.options.cache_dir
    }
    /// Below this pinion speed the machine is idle (rpm).
    pub fn idle_rpm(&self) -> f64 {
        self.options.idle_rpm
    }
    /// Relative speed range the twin's model follows before it is restarted.
    pub fn follow_range(&self) -> f64 {
        self.options.follow_range
    }
    /// Flat-sensor RMS threshold (channel unit).
    pub fn flat_rms(&self) -> f64 {
        self.options.flat_rms
    }
    /// Noisy-sensor threshold above the healthy twin's RMS (dB).
    pub fn noisy_db(&self) -> f64 {
        self.options.noisy_db
    }
    /// Hash of the gearbox model (evidence of every alarm).
    pub fn config_hash(&self) -> &str {
        &self.config_hash
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A node with default settings finds the banks and envelopes that `geartwin signatures
    /// build` makes with its defaults (10 s, 20 dB, `acc_pinion_x_mps2`, 25.6 kHz): the two
    /// setups hash alike.
    #[test]
    fn the_default_node_measures_as_the_default_build() {
        let node = TwinSettings::new(TwinOptions::default()).expect("defaults");
        let mut build = SignatureSetup::default().with_channel("acc_pinion_x_mps2");
        build.duration_s = 10.0;
        build.sensor.snr_db = Some(20.0);
        build.sensor.fs_hz = 25_600.0;
        assert_eq!(
            node.signatures().measurement_hash(),
            build.measurement_hash()
        );
    }

    #[test]
    fn the_bank_follows_the_window_channel_and_rate() {
        let s = TwinSettings::new(TwinOptions {
            window_s: 4.0,
            hop_s: 2.0,
            fs_hz: 12_800.0,
            channels: vec![Channel::AccWheelY, Channel::AccPinionZ],
            ..TwinOptions::default()
        })
        .expect("valid");
        assert_eq!(s.signatures().duration_s, 4.0);
        assert_eq!(s.signatures().sensor.fs_hz, 12_800.0);
        assert_eq!(
            s.signatures().sensor.channels,
            vec![Channel::AccWheelY.name()]
        );
        assert_eq!(
            s.signatures_of(Channel::AccPinionZ).sensor.channels,
            vec![Channel::AccPinionZ.name()]
        );
        assert_eq!(
            s.signatures_of(Channel::AccPinionZ).duration_s,
            s.signatures().duration_s
        );
        assert_eq!(s.config_hash(), Config::paper().hash_hex());
    }

    #[test]
    fn channel_sets_that_cannot_be_diagnosed_are_refused_by_name() {
        for (channels, why) in [
            (vec![], "at least one"),
            (vec![Channel::AccPinionX, Channel::Dte], "DTE"),
            (
                vec![Channel::AccPinionX, Channel::AccPinionX],
                "at most once",
            ),
        ] {
            let e = TwinSettings::new(TwinOptions {
                channels,
                ..TwinOptions::default()
            })
            .expect_err("refused")
            .to_string();
            assert!(e.contains("`channels`") && e.contains(why), "{e}");
            assert!(e.contains("acc_wheel_xy45_mps2"), "{e}");
        }
    }

    #[test]
    fn the_default_is_what_new_makes_of_the_default_options() {
        let d = TwinSettings::default();
        let n = TwinSettings::new(TwinOptions::default()).expect("valid");
        assert_eq!(format!("{d:?}"), format!("{n:?}"));
    }

    #[test]
    fn a_hop_longer_than_the_window_is_refused() {
        let e = TwinSettings::new(TwinOptions {
            window_s: 2.0,
            hop_s: 3.0,
            ..TwinOptions::default()
        })
        .unwrap_err();
        assert!(e.to_string().contains("hop_s"), "{e}");
        assert!(e.to_string().contains("≤ window_s"), "{e}");
    }

    #[test]
    fn non_positive_or_nan_numbers_name_their_option() {
        for (name, options) in [
            (
                "window_s",
                TwinOptions {
                    window_s: 0.0,
                    ..TwinOptions::default()
                },
            ),
            (
                "hop_s",
                TwinOptions {
                    hop_s: f64::NAN,
                    ..TwinOptions::default()
                },
            ),
            (
                "fs_hz",
                TwinOptions {
                    fs_hz: -1.0,
                    ..TwinOptions::default()
                },
            ),
            (
                "idle_rpm",
                TwinOptions {
                    idle_rpm: -5.0,
                    ..TwinOptions::default()
                },
            ),
        ] {
            let e = TwinSettings::new(options).unwrap_err();
            assert!(e.to_string().contains(&format!("`{name}`")), "{e}");
        }
    }

    #[test]
    fn an_invalid_alarm_config_is_an_error_not_the_defaults() {
        let alarm = AlarmConfig {
            max_shelve_s: 0,
            ..AlarmConfig::default()
        };
        let e = TwinSettings::new(TwinOptions {
            alarm,
            ..TwinOptions::default()
        })
        .unwrap_err();
        assert!(matches!(e, SettingsError::Alarm(_)), "{e}");
    }
}
