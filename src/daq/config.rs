//! [`SensorConfig`]: how the DAQ samples the model, and its validation.

use serde::{Deserialize, Serialize};

use super::channel::Channel;
use super::error::invalid;
use super::error::SensorError;
use super::warp::SpeedFluctuation;
use super::{DEFAULT_CHANNEL, DEFAULT_FS_HZ};

/// How the DAQ samples the model (see the module docs for every field's model).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorConfig {
    /// DAQ sampling rate f_s (Hz), > 0.
    pub fs_hz: f64,
    /// Channel names (see [`Channel::name`]), at least one, no repeats.
    pub channels: Vec<String>,
    /// Noise as an SNR (dB) relative to each channel's signal variance over the calibration
    /// window; exclusive with `noise_rms`.
    pub snr_db: Option<f64>,
    /// Noise as an absolute RMS per channel, in the channel's unit (one value per channel, ≥ 0);
    /// exclusive with `snr_db`.
    pub noise_rms: Option<Vec<f64>>,
    /// Length (s) of the window at the start of the record over which the signal power for
    /// `snr_db` is estimated; by default one forcing period or one wheel revolution, whichever is
    /// longer.
    pub snr_window_s: Option<f64>,
    /// Seed of the noise generator (`StdRng`); the same seed gives the same samples.
    pub seed: u64,
    /// Optional slow speed fluctuation (time warp).
    pub speed_fluctuation: Option<SpeedFluctuation>,
    /// Skip the transient before the first sample (default true).
    pub skip_transient: bool,
    /// Mesh periods of transient to skip; `None` = the model's `sim.transient_mesh_periods`.
    pub transient_mesh_periods: Option<u32>,
    /// Anti-alias filter length in taps per model step; `None` = the measurement-grade default
    /// (128, about 1100 taps at 25.6 kHz). The twin's running prediction, which only needs RMS
    /// and the mesh-frequency amplitude, uses a shorter filter (at least 128 taps; the default at
    /// least 256).
    #[serde(default)]
    pub anti_alias_taps_per_step: Option<f64>,
    /// Take the anti-alias filter from the nearest of its sub-sample tables instead of
    /// interpolating between two: half the filter's cost, each sample's time off by at most
    /// half a sub-phase. Off (the measurement's filter) unless set; the twin's running
    /// prediction sets it. Left out of the JSON when off, so that the measurement hashes of
    /// existing banks do not change.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub anti_alias_nearest_phase: bool,
}

impl Default for SensorConfig {
    /// 25.6 kHz, `acc_pinion_x_mps2`, no noise, no fluctuation, transient skipped, seed 0.
    fn default() -> Self {
        SensorConfig {
            fs_hz: DEFAULT_FS_HZ,
            channels: vec![DEFAULT_CHANNEL.to_string()],
            snr_db: None,
            noise_rms: None,
            snr_window_s: None,
            seed: 0,
            speed_fluctuation: None,
            skip_transient: true,
            transient_mesh_periods: None,
            anti_alias_taps_per_step: None,
            anti_alias_nearest_phase: false,
        }
    }
}

impl SensorConfig {
    /// Checks every field and returns the parsed channels.
    pub fn validate(&self) -> Result<Vec<Channel>, SensorError> {
        if let Some(t) = self.anti_alias_taps_per_step {
            if !(t.is_finite() && t > 0.0) {
                return Err(invalid(
                    "anti_alias_taps_per_step",
                    format!("must be finite and > 0, got {t}"),
                ));
            }
        }
        if !(self.fs_hz.is_finite() && self.fs_hz > 0.0) {
            return Err(invalid(
                "fs_hz",
                format!("must be finite and > 0, got {}", self.fs_hz),
            ));
        }
        if self.channels.is_empty() {
            return Err(invalid("channels", "at least one channel is needed".into()));
        }
        let mut channels = Vec::with_capacity(self.channels.len());
        for name in &self.channels {
            let c = Channel::from_name(name)?;
            if channels.contains(&c) {
                return Err(invalid("channels", format!("`{name}` is listed twice")));
            }
            channels.push(c);
        }
        match (self.snr_db, &self.noise_rms) {
            (Some(_), Some(_)) => {
                return Err(invalid(
                    "noise_rms",
                    "set either snr_db or noise_rms, not both".into(),
                ))
            }
            (Some(snr), None) if !snr.is_finite() => {
                return Err(invalid("snr_db", format!("must be finite, got {snr}")))
            }
            (None, Some(rms)) => {
                if rms.len() != channels.len() {
                    return Err(invalid(
                        "noise_rms",
                        format!(
                            "needs one value per channel ({}), got {}",
                            channels.len(),
                            rms.len()
                        ),
                    ));
                }
                if let Some(v) = rms.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
                    return Err(invalid(
                        "noise_rms",
                        format!("must be finite and >= 0, got {v}"),
                    ));
                }
            }
            _ => {}
        }
        if let Some(w) = self.snr_window_s {
            if !(w.is_finite() && w > 0.0) {
                return Err(invalid(
                    "snr_window_s",
                    format!("must be finite and > 0, got {w}"),
                ));
            }
        }
        if let Some(f) = &self.speed_fluctuation {
            f.validate()?;
        }
        Ok(channels)
    }
}
