//! The speed's provenance and the tacholess estimate's types ([`SpeedSource`], [`SpeedEstimate`]),
//! and the two spectral helpers of the estimator: the whitening noise floor and the line level
//! within a tolerance. The estimator itself is [`super::drivetrain_speed`], one for a single
//! stage ([`super::drivetrain_speed::estimate_stage_speed`]) as for a whole drivetrain: an
//! earlier comb of its own here, with only the ±f sidebands, locked on a real SpectraQuest
//! record's 3× shaft line (88.9 Hz) at high load, where the drivetrain comb's ±f and ±f_wheel
//! sidebands hold.

use serde::{Deserialize, Serialize};

/// How a speed was obtained (carried into outputs, so "estimated" is never mistaken for "measured").
///
/// Written in snake_case like every other enum of the messages (`tachometer`,
/// `spectral_mesh_comb`). Messages written before that change carry the Rust variant names
/// (`Tachometer`, `SpectralMeshComb`); the aliases read those too, so old recordings replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum SpeedSource {
    /// From a validated tachometer.
    // Old spelling, read for one schema version only: drop the alias in the next schema version.
    #[serde(alias = "Tachometer")]
    Tachometer,
    /// Estimated from the mesh line and its harmonics (no tachometer).
    // Old spelling, read for one schema version only: drop the alias in the next schema version.
    #[serde(alias = "SpectralMeshComb")]
    SpectralMeshComb,
}

/// Settings of the tacholess estimate in the single-stage pipeline (the drivetrain comb's
/// harmonics and zero padding).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpeedConfig {
    /// Mesh harmonics in the comb (H ≥ 1).
    pub harmonics: usize,
    /// Zero-padding factor of the spectrum.
    pub oversample: usize,
}

impl Default for SpeedConfig {
    /// Three harmonics, 4× zero padding.
    fn default() -> Self {
        Self {
            harmonics: 3,
            oversample: 4,
        }
    }
}

/// A tacholess speed estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct SpeedEstimate {
    /// Mesh frequency f_m (Hz).
    pub mesh_frequency_hz: f64,
    /// Shaft speed f_m / Z (Hz).
    pub shaft_hz: f64,
    /// Harmonics that entered the refinement.
    pub harmonics_used: usize,
    /// Whitened level of the fundamental mesh line, 20·log10 S (dB above the floor).
    pub mesh_snr_db: f64,
    /// Always [`SpeedSource::SpectralMeshComb`].
    pub source: SpeedSource,
}

/// Piecewise-linear noise floor: medians of consecutive blocks, interpolated between centres.
pub(crate) fn noise_floor(a: &[f64], block: usize) -> Vec<f64> {
    let tiny = a.iter().fold(0.0f64, |m, &v| m.max(v)) * 1e-12 + f64::MIN_POSITIVE;
    let mut scratch = Vec::with_capacity(block);
    let meds: Vec<f64> = a
        .chunks(block)
        .map(|c| {
            scratch.clear();
            scratch.extend_from_slice(c);
            scratch.sort_by(f64::total_cmp);
            scratch[scratch.len() / 2].max(tiny)
        })
        .collect();
    (0..a.len())
        .map(|k| {
            let pos = (k as f64 + 0.5) / block as f64 - 0.5;
            let i = pos.floor().max(0.0) as usize;
            let j = (i + 1).min(meds.len() - 1);
            let t = (pos - i as f64).clamp(0.0, 1.0);
            meds[i] + t * (meds[j] - meds[i])
        })
        .collect()
}

/// ln max(1, max S over bins c ± w), 0 outside the spectrum.
pub(crate) fn log_peak(s: &[f64], c: f64, w: f64) -> f64 {
    let lo = (c - w).floor().max(0.0) as usize;
    let hi = ((c + w).ceil() as usize).min(s.len().saturating_sub(1));
    if lo > hi {
        return 0.0;
    }
    s[lo..=hi].iter().fold(1.0f64, |m, &v| m.max(v)).ln()
}
