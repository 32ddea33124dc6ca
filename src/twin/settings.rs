//! The node's settings: one struct every asset pipeline shares.

use std::path::PathBuf;

use super::bank::default_cache_dir;
use super::signatures::SignatureSetup;
use super::validate::FrameLimits;
use crate::alarm::AlarmConfig;
use crate::daq::Channel;
use crate::diagnostics::pipeline::PipelineConfig;
use crate::model::Config;
use crate::stream::keys::DEFAULT_PREFIX;

/// How the node diagnoses.
#[derive(Debug, Clone)]
pub struct TwinSettings {
    /// Key prefix (`geartwin`).
    pub prefix: String,
    /// The gearbox model (geometry, mesh, bearings); speed and torque come from the stream.
    pub base: Config,
    /// The monitored channel (the bank's channel).
    pub channel: Channel,
    /// DAQ rate the windows are sized for (Hz); a stream at another rate is resized.
    pub fs_hz: f64,
    /// Diagnosis window (s); equal to the bank's record length so features compare.
    pub window_s: f64,
    /// Time between windows (s), ≤ `window_s`.
    pub hop_s: f64,
    /// Frame limits.
    pub limits: FrameLimits,
    /// Alarm limits.
    pub alarm: AlarmConfig,
    /// The front end (Poincaré features on).
    pub pipeline: PipelineConfig,
    /// How signatures are measured.
    pub signatures: SignatureSetup,
    /// Signature cache folder.
    pub cache_dir: PathBuf,
    /// Below this pinion speed the machine is idle (rpm).
    pub idle_rpm: f64,
    /// The twin and bank follow the operating point once it moves by more than this (relative).
    pub operating_tolerance: f64,
    /// A window whose RMS is at or below this is a flat sensor (channel unit).
    pub flat_rms: f64,
    /// A window whose RMS exceeds the healthy twin's by more than this is a noisy sensor (dB).
    pub noisy_db: f64,
    /// Hash of the configuration (evidence of every alarm).
    pub config_hash: String,
}

impl Default for TwinSettings {
    /// The paper's gearbox, `acc_pinion_x_mps2` at 25.6 kHz, 10-s windows every 10 s, default
    /// limits and alarms, the default signature setup and cache, idle below 60 rpm, 1 % speed
    /// tolerance, flat below 1 µm/s², noisy above +12 dB.
    fn default() -> Self {
        let signatures = SignatureSetup::default();
        let base = Config::paper();
        let channel = signatures
            .sensor
            .channels
            .first()
            .and_then(|c| c.parse().ok())
            .unwrap_or(Channel::AccPinionX);
        Self {
            prefix: DEFAULT_PREFIX.to_string(),
            config_hash: base.hash_hex(),
            base,
            channel,
            fs_hz: signatures.sensor.fs_hz,
            window_s: signatures.duration_s,
            hop_s: signatures.duration_s,
            limits: FrameLimits::default(),
            alarm: AlarmConfig::default(),
            pipeline: PipelineConfig::default(),
            cache_dir: default_cache_dir(),
            signatures,
            idle_rpm: 60.0,
            operating_tolerance: 0.01,
            flat_rms: 1e-6,
            noisy_db: 12.0,
        }
    }
}
