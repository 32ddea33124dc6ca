//! The report types of the single-stage front end: a [`Diagnosis`] and its parts, and the
//! [`Traces`] for figures. Types only: the
//! computations that fill them are in [`super::pipeline`].

use crate::analysis::spectrum::AmplitudeSpectrum;
use crate::diagnostics::indicators::Indicators;
use crate::diagnostics::poincare::PoincareFeatures;
use crate::diagnostics::sidebands::SidebandReport;
use crate::diagnostics::speed::SpeedEstimate;
use crate::diagnostics::tach::Gap;
use serde::{Deserialize, Serialize};

/// Schema tag of the [`Diagnosis`] JSON.
pub const DIAGNOSIS_SCHEMA: &str = "geartwin.diagnosis/1";

/// How the speed of a [`Diagnosis`] was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum SpeedKind {
    /// From validated tach pulses.
    Tachometer,
    /// Given by the caller.
    Given,
    /// Estimated from the spectrum (tacholess).
    SpectralMeshComb,
}

/// TSA bookkeeping of one shaft.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct TsaInfo {
    /// Revolutions averaged.
    pub revolutions: usize,
    /// Samples per revolution.
    pub samples_per_rev: usize,
}

/// TSA bookkeeping of both shafts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct TsaSummary {
    /// Pinion shaft.
    pub pinion: TsaInfo,
    /// Wheel shaft.
    pub wheel: TsaInfo,
}

/// Sideband families of both shafts around the mesh harmonics (Hann spectrum, Hz).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct ShaftSidebands {
    /// Spacing f_p: a pinion defect modulates at the pinion speed.
    pub pinion: SidebandReport,
    /// Spacing f_w: a wheel defect modulates at the wheel speed.
    pub wheel: SidebandReport,
}

/// Broadband level between the stage's discrete lines (Hann spectrum).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct BroadbandLevel {
    /// Median amplitude of the bins away from every line.
    pub median: f64,
    /// √(mean A²) of those bins.
    pub rms: f64,
    /// Bins used.
    pub n_bins: usize,
    /// Band (Hz): f_w/2 … 0.45·fs.
    pub band_hz: (f64, f64),
}

/// Health verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// HI < 1.
    Healthy,
    /// 1 ≤ HI < 2.
    Alert,
    /// HI ≥ 2.
    Danger,
    /// No baseline, or the speed is outside every baseline bin.
    Unknown,
    /// The operating bin is still being learned online (online commissioning,
    /// [`super::commissioning`]): nothing damage-related alarms.
    Commissioning,
}

impl Verdict {
    /// healthy below HI 1.0, alert from 1.0, danger from 2.0.
    pub fn from_hi(hi: f64) -> Self {
        if hi >= 2.0 {
            Self::Danger
        } else if hi >= 1.0 {
            Self::Alert
        } else {
            Self::Healthy
        }
    }
}

/// Central moments of the residual signal of both shafts' TSA.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct ResidualMoments {
    /// μ2 of the pinion residual.
    pub pinion_m2: f64,
    /// μ4 of the pinion residual.
    pub pinion_m4: f64,
    /// μ2 of the wheel residual.
    pub wheel_m2: f64,
    /// μ4 of the wheel residual.
    pub wheel_m4: f64,
}

/// The feature vector of one stage that the twin's signature banks hold (names from
/// [`crate::diagnostics::features`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct FeatureValues {
    /// Names, in order.
    pub names: Vec<String>,
    /// Values, in order.
    pub values: Vec<f64>,
}

/// The diagnosis of one signal. JSON keys are the field names.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct Diagnosis {
    /// [`DIAGNOSIS_SCHEMA`].
    pub schema: String,
    /// Samples analysed.
    pub n_samples: usize,
    /// Sample rate (Hz).
    pub fs_hz: f64,
    /// Record length (s).
    pub duration_s: f64,
    /// Pinion teeth.
    pub pinion_teeth: usize,
    /// Wheel teeth.
    pub wheel_teeth: usize,
    /// f_m = Z_p·f_p (Hz).
    pub mesh_frequency_hz: f64,
    /// Pinion shaft speed f_p (Hz).
    pub shaft_hz: f64,
    /// Wheel shaft speed f_w = f_m/Z_w (Hz).
    pub wheel_shaft_hz: f64,
    /// True when the speed was estimated from the spectrum (no tach, no given speed).
    pub speed_estimated: bool,
    /// How the speed was obtained.
    pub speed_source: SpeedKind,
    /// Details of the tacholess estimate.
    pub speed_estimate: Option<SpeedEstimate>,
    /// Gaps (missing pulses) of the pinion tach.
    pub tach_gaps: Vec<Gap>,
    /// TSA bookkeeping.
    pub tsa: TsaSummary,
    /// Indicators of the pinion-shaft TSA (spec names, lower case).
    pub indicators: Indicators,
    /// Indicators of the wheel-shaft TSA.
    pub indicators_wheel: Indicators,
    /// Sideband families of both shafts.
    pub sidebands: ShaftSidebands,
    /// Broadband level between lines.
    pub broadband: BroadbandLevel,
    /// RMS of the mean-removed signal.
    pub signal_rms: f64,
    /// Poincaré features (`None` when disabled).
    pub poincare: Option<PoincareFeatures>,
    /// The signature-bank feature vector of this signal.
    pub features: FeatureValues,
    /// The drivetrain baseline's health indicator of the window (absent without a baseline or
    /// out of its bins; [`crate::diagnostics::drivetrain_baseline`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub health_indicator: Option<f64>,
    /// healthy / alert / danger / unknown.
    pub verdict: Verdict,
    /// Why the verdict is what it is.
    pub verdict_reason: String,
    /// Model-based defect estimate: always `None` here (hook for the twin).
    pub defect: Option<crate::diagnostics::signatures::DefectEstimate>,
    /// (μ2, μ4) of the residual r of the pinion and of the wheel TSA.
    pub residual_moments: ResidualMoments,
}

/// Angle-domain traces for figures (not part of the JSON).
#[derive(Debug, Clone, PartialEq)]
pub struct Traces {
    /// Hann amplitude spectrum of the signal (Hz).
    pub spectrum: AmplitudeSpectrum,
    /// Whether `spectrum` is of the mean-removed samples as given; false where the window's
    /// speed moved and it is of the order-domain signal, in equivalent Hz.
    pub spectrum_of_samples: bool,
    /// Pinion-shaft TSA (one revolution).
    pub tsa_pinion: Vec<f64>,
    /// Wheel-shaft TSA (one revolution).
    pub tsa_wheel: Vec<f64>,
    /// Poincaré section points (x(θ), x(θ + quarter mesh period)).
    pub section: Vec<[f64; 2]>,
}
