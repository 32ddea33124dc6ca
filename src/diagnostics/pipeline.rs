//! From a measured (or simulated) vibration signal to a [`Diagnosis`]: one pure function,
//! [`diagnose`], over the front end of `shared/spec/diagnostics.md`.
//!
//! Conventions. The *pinion* is the gear with `pinion_teeth` teeth, on the shaft whose speed f_p
//! the speed source gives (for the SpectraQuest rig: the 32-tooth input pinion, wheel 80 teeth
//! on the intermediate shaft). Mesh frequency f_m = Z_p·f_p; wheel shaft f_w = f_m / Z_w.
//!
//! Steps:
//! 1. Speed: validated tach pulses of the pinion shaft (f_p = revolutions / time span), a given f_p,
//!    or the tacholess mesh-comb estimate ([`super::speed::estimate_speed`], then
//!    `speed_estimated = true`).
//! 2. Each shaft is order-tracked with its own once-per-revolution pulses and time-synchronously
//!    averaged: the pinion with the tach (or synthetic constant-speed pulses), the wheel with
//!    pulses derived from the pinion's angle (θ_w = θ_p·Z_p/Z_w, linear within each pinion
//!    revolution, none across tach gaps) or synthetic ones. Samples per revolution are Z·m with
//!    m a multiple of 4 and Z·m·f ≥ fs (no aliasing into the angle domain) and ≥
//!    `min_samples_per_rev`.
//! 3. Every indicator of the spec table for each TSA ([`super::indicators::compute_indicators`],
//!    NA4/NB4 against the caller's running ensembles; a fresh ensemble gives M = 1).
//! 4. Hann amplitude spectrum of the mean-removed signal: carrier and sidebands ±1..=6 of both
//!    shafts around mesh harmonics 1..=3 (fewer if 3·f_m + 6·f_p reaches Nyquist), and the
//!    broadband level between the stage's discrete lines.
//! 5. Poincaré features of the pinion's angle-domain signal ([`super::poincare`]).
//! 6. With a [`BaselineSet`]: the record is cut into windows of the baseline's length, each window
//!    goes through steps 1–4 on its own (as in learning), and the health indicator is the median
//!    window HI against the speed bin that holds the record's shaft speed (none: `unknown`).

use super::error::{check_finite, check_positive, DiagError, DiagResult};
use super::features::{feature_names, feature_vector};
use super::health::{BaselineSet, SpeedBin};
use super::indicators::{compute_indicators, IndicatorEnsembles, Indicators};
use super::order::{order_track, AngleModel, AngleSignal, Interpolator, OrderTrackConfig};
use super::poincare::{
    forcing_section, mesh_section, poincare_features, PoincareConfig, PoincareFeatures,
};
use super::sidebands::{
    broadband_level, gear_lines, mesh_sidebands, AmplitudeSpectrum, SidebandReport,
};
use super::signals::GearOrders;
use super::speed::{estimate_speed, SpeedConfig, SpeedEstimate};
use super::tach::{synthetic_pulses, validate_pulses, Gap, TachConfig, ValidatedTach};
use super::tsa::tsa_of;
use crate::analysis::stats::median;
use serde::{Deserialize, Serialize};

/// Schema tag of the [`Diagnosis`] JSON.
pub const DIAGNOSIS_SCHEMA: &str = "geartwin.diagnosis/1";

/// Where the pinion shaft speed comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum SpeedSource {
    /// Once-per-revolution pulse times (s, same clock as the samples) of the pinion shaft.
    Tach(Vec<f64>),
    /// A known, constant pinion shaft frequency (Hz).
    ShaftHz(f64),
    /// Estimated from the spectrum (mesh line, its harmonics and ±f_p sidebands).
    Estimate,
    /// Estimated as [`SpeedSource::Estimate`], with the mesh line searched only in this range
    /// (Hz). Windows of a record use ±[`WINDOW_SEARCH`] around the whole record's estimate.
    EstimateInRange(f64, f64),
}

/// Relative half-width of the mesh search range of a window around its record's estimate.
pub const WINDOW_SEARCH: f64 = 0.03;

/// How the speed of a [`Diagnosis`] was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpeedKind {
    /// From validated tach pulses.
    Tachometer,
    /// Given by the caller.
    Given,
    /// Estimated from the spectrum (tacholess).
    SpectralMeshComb,
}

/// One signal to diagnose.
#[derive(Debug, Clone, PartialEq)]
pub struct SignalInput<'a> {
    /// Uniform samples.
    pub samples: &'a [f64],
    /// Sample rate (Hz).
    pub fs_hz: f64,
    /// Time of sample 0 (s), on the tach's clock.
    pub t0_s: f64,
    /// Teeth of the pinion (the gear on the shaft the speed refers to).
    pub pinion_teeth: usize,
    /// Teeth of the wheel it meshes with.
    pub wheel_teeth: usize,
    /// The speed source.
    pub speed: SpeedSource,
    /// Pinion torque (N·m) when known: selects the baseline's load bin.
    pub load_nm: Option<f64>,
}

/// Settings of the pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PipelineConfig {
    /// Tach validation limits.
    pub tach: TachConfig,
    /// Tacholess speed estimation.
    pub speed: SpeedConfig,
    /// Lower bound on samples per revolution of either shaft.
    pub min_samples_per_rev: usize,
    /// Shaft orders 1..=K counted as regular in the TSA separation.
    pub shaft_harmonics: usize,
    /// Mesh harmonics whose sidebands are reported (1..=H).
    pub sideband_harmonics: usize,
    /// Sidebands per side (±1..=n).
    pub sidebands_per_side: usize,
    /// Broadband: bins within this many natural bins of a line are excluded.
    pub broadband_exclusion_bins: f64,
    /// Poincaré settings; `None` skips the Poincaré features.
    pub poincare: Option<PoincareConfig>,
}

impl Default for PipelineConfig {
    /// Default tach and speed settings, ≥ 512 samples/rev, 3 shaft harmonics, sidebands ±1..6
    /// around 3 mesh harmonics, broadband exclusion ±3 bins, default Poincaré settings.
    fn default() -> Self {
        Self {
            tach: TachConfig::default(),
            speed: SpeedConfig::default(),
            min_samples_per_rev: 512,
            shaft_harmonics: 3,
            sideband_harmonics: 3,
            sidebands_per_side: 6,
            broadband_exclusion_bins: 3.0,
            poincare: Some(PoincareConfig::default()),
        }
    }
}

/// TSA bookkeeping of one shaft.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TsaInfo {
    /// Revolutions averaged.
    pub revolutions: usize,
    /// Samples per revolution.
    pub samples_per_rev: usize,
}

/// TSA bookkeeping of both shafts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TsaSummary {
    /// Pinion shaft.
    pub pinion: TsaInfo,
    /// Wheel shaft.
    pub wheel: TsaInfo,
}

/// Sideband families of both shafts around the mesh harmonics (Hann spectrum, Hz).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShaftSidebands {
    /// Spacing f_p: a pinion defect modulates at the pinion speed.
    pub pinion: SidebandReport,
    /// Spacing f_w: a wheel defect modulates at the wheel speed.
    pub wheel: SidebandReport,
}

/// Broadband level between the stage's discrete lines (Hann spectrum).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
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

/// NA4 with a frozen (healthy-baseline) denominator, both shafts (`diagnostics.md`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Na4Star {
    /// Pinion shaft.
    pub pinion: f64,
    /// Wheel shaft.
    pub wheel: f64,
}

/// The feature vector of the baseline (names from [`super::features`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FeatureValues {
    /// Names, in order.
    pub names: Vec<String>,
    /// Values, in order.
    pub values: Vec<f64>,
}

/// The health assessment against a baseline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HealthAssessment {
    /// Shaft-speed range (Hz) of the bin used.
    pub bin_shaft_hz: (f64, f64),
    /// Window length (s) of the baseline.
    pub window_s: f64,
    /// HI of each window, in time order.
    pub window_hi: Vec<f64>,
    /// HI of a typical healthy window, √(p/χ²_p(q)).
    pub typical_healthy_hi: f64,
}

/// The diagnosis of one signal. JSON keys are the field names.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    /// The baseline feature vector of this signal.
    pub features: FeatureValues,
    /// Median window HI against the baseline (absent without one or out of its bins).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub health_indicator: Option<f64>,
    /// Details of the assessment (absent without one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub health: Option<HealthAssessment>,
    /// healthy / alert / danger / unknown.
    pub verdict: Verdict,
    /// Why the verdict is what it is.
    pub verdict_reason: String,
    /// Model-based defect estimate: always `None` here (hook for the twin).
    pub defect: Option<super::signatures::DefectEstimate>,
    /// (μ2, μ4) of the residual r of the pinion and of the wheel TSA.
    pub residual_moments: ResidualMoments,
    /// NA4* = μ4(r) / (μ2 of the healthy baseline's residuals)², median over the baseline's
    /// windows; present with a baseline that holds residual variances.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub na4_star: Option<Na4Star>,
}

/// Angle-domain traces for figures (not part of the JSON).
#[derive(Debug, Clone, PartialEq)]
pub struct Traces {
    /// Hann amplitude spectrum of the signal (Hz).
    pub spectrum: AmplitudeSpectrum,
    /// Pinion-shaft TSA (one revolution).
    pub tsa_pinion: Vec<f64>,
    /// Wheel-shaft TSA (one revolution).
    pub tsa_wheel: Vec<f64>,
    /// Poincaré section points (x(θ), x(θ + quarter mesh period)).
    pub section: Vec<[f64; 2]>,
}

/// The resolved speed and the pulses of both shafts.
struct Speeds {
    shaft_hz: f64,
    kind: SpeedKind,
    estimate: Option<SpeedEstimate>,
    pinion: ValidatedTach,
    wheel: ValidatedTach,
}

fn check_input(input: &SignalInput) -> DiagResult<()> {
    check_finite(input.samples, "signal")?;
    check_positive(input.fs_hz, "fs_hz")?;
    if input.pinion_teeth < 2 || input.wheel_teeth < 2 {
        return Err(DiagError::InvalidParameter {
            name: "teeth",
            reason: format!(
                "pinion and wheel need >= 2 teeth, got {} and {}",
                input.pinion_teeth, input.wheel_teeth
            ),
        });
    }
    if !input.t0_s.is_finite() {
        return Err(DiagError::InvalidParameter {
            name: "t0_s",
            reason: "must be finite".into(),
        });
    }
    Ok(())
}

/// Wheel pulses from the pinion's: wheel revolution j starts at pinion angle j·Z_w/Z_p
/// revolutions, t linear within each pinion revolution; none falls strictly inside a tach gap
/// (the validation of the result then reports the wheel's gap).
pub fn derive_wheel_pulses(pinion: &ValidatedTach, pinion_revs_per_wheel_rev: f64) -> Vec<f64> {
    let t = pinion.times_s();
    let mut index = Vec::with_capacity(t.len());
    let mut acc = 0usize;
    for k in 0..t.len() {
        index.push(acc);
        acc += 1 + pinion
            .gaps()
            .iter()
            .find(|g| g.index == k)
            .map_or(0, |g| g.missing);
    }
    let last = index[t.len() - 1] as f64;
    let mut out = Vec::new();
    let mut k = 0;
    for j in 0.. {
        let theta = j as f64 * pinion_revs_per_wheel_rev;
        if theta > last {
            break;
        }
        while k + 1 < t.len() && (index[k + 1] as f64) <= theta {
            k += 1;
        }
        if k + 1 >= t.len() {
            out.push(t[k]);
            break;
        }
        let frac = theta - index[k] as f64;
        if frac.abs() < 1e-9 {
            out.push(t[k]);
        } else if index[k + 1] - index[k] == 1 {
            out.push(t[k] + frac * (t[k + 1] - t[k]));
        }
    }
    out
}

/// Mean speed over validated pulses: revolutions (missing ones included) / time span. Less
/// sensitive than 1/median interval to pulse times quantised by the sample clock.
fn mean_shaft_hz(p: &ValidatedTach) -> f64 {
    let t = p.times_s();
    let missing: usize = p.gaps().iter().map(|g| g.missing).sum();
    (t.len() - 1 + missing) as f64 / (t[t.len() - 1] - t[0])
}

fn resolve_speed(input: &SignalInput, cfg: &PipelineConfig) -> DiagResult<Speeds> {
    let (zp, zw) = (input.pinion_teeth as f64, input.wheel_teeth as f64);
    let duration = input.samples.len() as f64 / input.fs_hz;
    let synthetic = |shaft_hz: f64| -> DiagResult<(ValidatedTach, ValidatedTach)> {
        let wheel_hz = shaft_hz * zp / zw;
        if duration * wheel_hz < 2.0 {
            return Err(DiagError::InvalidParameter {
                name: "record length",
                reason: format!(
                    "{duration:.3} s holds fewer than 2 wheel revolutions at pinion {shaft_hz:.4} Hz \
                     / wheel {wheel_hz:.4} Hz"
                ),
            });
        }
        let p = synthetic_pulses(shaft_hz, input.t0_s, duration)?;
        let w = synthetic_pulses(wheel_hz, input.t0_s, duration)?;
        Ok((
            validate_pulses(&p, &cfg.tach)?,
            validate_pulses(&w, &cfg.tach)?,
        ))
    };
    let (shaft_hz, kind, estimate, (pinion, wheel)) = match &input.speed {
        SpeedSource::Tach(times) => {
            let end = input.t0_s + duration;
            let inside: Vec<f64> = times
                .iter()
                .copied()
                .filter(|t| *t >= input.t0_s && *t <= end)
                .collect();
            let p = validate_pulses(&inside, &cfg.tach)?;
            let w = validate_pulses(&derive_wheel_pulses(&p, zw / zp), &cfg.tach)?;
            (mean_shaft_hz(&p), SpeedKind::Tachometer, None, (p, w))
        }
        SpeedSource::ShaftHz(f) => {
            check_positive(*f, "shaft_hz")?;
            (*f, SpeedKind::Given, None, synthetic(*f)?)
        }
        SpeedSource::Estimate | SpeedSource::EstimateInRange(..) => {
            let range = match input.speed {
                SpeedSource::EstimateInRange(lo, hi) => Some((lo, hi)),
                _ => None,
            };
            let e = estimate_speed(
                input.samples,
                input.fs_hz,
                input.pinion_teeth,
                range,
                &cfg.speed,
            )?;
            (
                e.shaft_hz,
                SpeedKind::SpectralMeshComb,
                Some(e),
                synthetic(e.shaft_hz)?,
            )
        }
    };
    Ok(Speeds {
        shaft_hz,
        kind,
        estimate,
        pinion,
        wheel,
    })
}

/// Samples per revolution Z·m: m a multiple of 4 with Z·m·f ≥ fs and Z·m ≥ `min_spr`.
pub fn samples_per_rev(teeth: usize, shaft_hz: f64, fs_hz: f64, min_spr: usize) -> usize {
    let need = (fs_hz / shaft_hz)
        .ceil()
        .max(min_spr as f64)
        .max(8.0 * teeth as f64);
    let m = (need / teeth as f64).ceil() as usize;
    teeth * m.div_ceil(4) * 4
}

/// One shaft's order tracking, TSA and indicators.
struct ShaftResult {
    indicators: Indicators,
    /// (μ2, μ4) of the residual signal r, for NA4* against a frozen baseline.
    residual: (f64, f64),
    tsa: Vec<f64>,
    info: TsaInfo,
    angle: AngleSignal,
}

fn analyse_shaft(
    input: &SignalInput,
    tach: &ValidatedTach,
    teeth: usize,
    cfg: &PipelineConfig,
    ens: &mut IndicatorEnsembles,
) -> DiagResult<ShaftResult> {
    let spr = samples_per_rev(
        teeth,
        tach.median_shaft_hz(),
        input.fs_hz,
        cfg.min_samples_per_rev,
    );
    let ot = OrderTrackConfig {
        samples_per_rev: spr,
        interpolator: Interpolator::WindowedSinc { half_width: 16 },
        angle_model: AngleModel::Cubic,
    };
    let angle = order_track(input.samples, input.fs_hz, input.t0_s, tach, &ot)?;
    let tsa = tsa_of(&angle, None)?;
    let gear = GearOrders {
        teeth,
        shaft_harmonics: cfg.shaft_harmonics,
        mesh_harmonics: None,
        revs_per_block: 1,
    };
    let indicators = compute_indicators(&tsa.signal, &gear, ens)?;
    let r = super::signals::separate(&tsa.signal, &gear)?.residual;
    let m = super::indicators::central_moments(&r, "residual")?;
    Ok(ShaftResult {
        indicators,
        residual: (m.m2, m.m4),
        info: TsaInfo {
            revolutions: tsa.n_averages,
            samples_per_rev: spr,
        },
        tsa: tsa.signal,
        angle,
    })
}

/// Mesh harmonics (≤ `wanted`) whose outermost sideband stays below 0.45·fs.
fn usable_harmonics(mesh: f64, shaft: f64, n_sb: usize, fs: f64, wanted: usize) -> usize {
    (1..=wanted)
        .take_while(|&h| h as f64 * mesh + n_sb as f64 * shaft < 0.45 * fs)
        .count()
}

/// Spectrum, sideband families of both shafts and the broadband level.
fn spectral_part(
    input: &SignalInput,
    f_p: f64,
    cfg: &PipelineConfig,
) -> DiagResult<(AmplitudeSpectrum, ShaftSidebands, BroadbandLevel, f64)> {
    let x = input.samples;
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let centred: Vec<f64> = x.iter().map(|v| v - mean).collect();
    let signal_rms = (centred.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
    let spec = AmplitudeSpectrum::from_time_signal(&centred, input.fs_hz, 1)?;
    let f_m = f_p * input.pinion_teeth as f64;
    let f_w = f_m / input.wheel_teeth as f64;
    let n_sb = cfg.sidebands_per_side;
    let n_h = usable_harmonics(f_m, f_p.max(f_w), n_sb, input.fs_hz, cfg.sideband_harmonics);
    if n_h == 0 || f_m - n_sb as f64 * f_p.max(f_w) <= 0.0 {
        return Err(DiagError::OutOfBand {
            freq: f_m + n_sb as f64 * f_p,
            max: 0.45 * input.fs_hz,
        });
    }
    let sidebands = ShaftSidebands {
        pinion: mesh_sidebands(&spec, f_m, f_p, n_h, n_sb)?,
        wheel: mesh_sidebands(&spec, f_m, f_w, n_h, n_sb)?,
    };
    let lines = gear_lines(f_m, &[f_p, f_w], n_h, n_sb, 5);
    let band = (0.5 * f_w, 0.45 * input.fs_hz);
    let bb = broadband_level(&spec, &lines, cfg.broadband_exclusion_bins, band)?;
    let broadband = BroadbandLevel {
        median: bb.median,
        rms: bb.rms,
        n_bins: bb.n_bins,
        band_hz: band,
    };
    Ok((spec, sidebands, broadband, signal_rms))
}

/// Steps 1–5 of the module docs, with explicit NA4/NB4 ensembles of both shafts.
pub fn analyse(
    input: &SignalInput,
    cfg: &PipelineConfig,
    ens_pinion: &mut IndicatorEnsembles,
    ens_wheel: &mut IndicatorEnsembles,
) -> DiagResult<(Diagnosis, Traces)> {
    check_input(input)?;
    let sp = resolve_speed(input, cfg)?;
    let pin = analyse_shaft(input, &sp.pinion, input.pinion_teeth, cfg, ens_pinion)?;
    let whl = analyse_shaft(input, &sp.wheel, input.wheel_teeth, cfg, ens_wheel)?;
    let (spectrum, sidebands, broadband, signal_rms) = spectral_part(input, sp.shaft_hz, cfg)?;
    let m = pin.info.samples_per_rev / input.pinion_teeth;
    let poincare = match &cfg.poincare {
        Some(pc) => {
            let mut p = poincare_features(&pin.angle.data, m, pc)?;
            let per_mesh = whl.info.samples_per_rev / input.wheel_teeth;
            p.forcing = forcing_section(&whl.angle.data, whl.info.samples_per_rev, per_mesh, pc);
            Some(p)
        }
        None => None,
    };
    let mesh = sp.shaft_hz * input.pinion_teeth as f64;
    let mut d = Diagnosis {
        schema: DIAGNOSIS_SCHEMA.into(),
        n_samples: input.samples.len(),
        fs_hz: input.fs_hz,
        duration_s: input.samples.len() as f64 / input.fs_hz,
        pinion_teeth: input.pinion_teeth,
        wheel_teeth: input.wheel_teeth,
        mesh_frequency_hz: mesh,
        shaft_hz: sp.shaft_hz,
        wheel_shaft_hz: mesh / input.wheel_teeth as f64,
        speed_estimated: sp.kind == SpeedKind::SpectralMeshComb,
        speed_source: sp.kind,
        speed_estimate: sp.estimate,
        tach_gaps: sp.pinion.gaps().to_vec(),
        tsa: TsaSummary {
            pinion: pin.info,
            wheel: whl.info,
        },
        indicators: pin.indicators,
        indicators_wheel: whl.indicators,
        sidebands,
        broadband,
        signal_rms,
        poincare,
        features: FeatureValues {
            names: feature_names(),
            values: Vec::new(),
        },
        health_indicator: None,
        health: None,
        verdict: Verdict::Unknown,
        verdict_reason: "no baseline given".into(),
        defect: None,
        residual_moments: ResidualMoments {
            pinion_m2: pin.residual.0,
            pinion_m4: pin.residual.1,
            wheel_m2: whl.residual.0,
            wheel_m4: whl.residual.1,
        },
        na4_star: None,
    };
    d.features.values = feature_vector(&d)?;
    let traces = Traces {
        spectrum,
        tsa_pinion: pin.tsa,
        tsa_wheel: whl.tsa,
        section: mesh_section(&pin.angle.data, m).0,
    };
    Ok((d, traces))
}

/// How a record is cut into windows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Windowing {
    /// N windows of equal length (the remainder at the end is dropped).
    Count(usize),
    /// Windows of this many samples (the remainder at the end is dropped).
    Length(usize),
}

/// Sample ranges of the windows of a record of `len` samples.
pub fn windows(len: usize, w: Windowing) -> DiagResult<Vec<std::ops::Range<usize>>> {
    let size = match w {
        Windowing::Count(n) if n > 0 => len / n,
        Windowing::Length(s) => s,
        Windowing::Count(_) => 0,
    };
    if size == 0 || size > len {
        return Err(DiagError::TooShort {
            what: "record (for the requested windows)",
            need: size.max(1),
            got: len,
        });
    }
    Ok((0..len / size).map(|k| k * size..(k + 1) * size).collect())
}

/// The signal of one window: the same speed source (tach pulses are filtered by time), except
/// that a tacholess estimate searches only ±[`WINDOW_SEARCH`] around `record_mesh_hz`.
fn window_input<'a>(
    input: &SignalInput<'a>,
    r: std::ops::Range<usize>,
    record_mesh_hz: Option<f64>,
) -> SignalInput<'a> {
    let speed = match (&input.speed, record_mesh_hz) {
        (SpeedSource::Estimate, Some(f)) => {
            SpeedSource::EstimateInRange(f * (1.0 - WINDOW_SEARCH), f * (1.0 + WINDOW_SEARCH))
        }
        (s, _) => s.clone(),
    };
    SignalInput {
        samples: &input.samples[r.clone()],
        t0_s: input.t0_s + r.start as f64 / input.fs_hz,
        speed,
        ..input.clone()
    }
}

/// The whole record's tacholess mesh estimate (Hz), when its speed source is [`SpeedSource::Estimate`].
fn record_mesh_estimate(input: &SignalInput, cfg: &PipelineConfig) -> DiagResult<Option<f64>> {
    if input.speed != SpeedSource::Estimate {
        return Ok(None);
    }
    let e = estimate_speed(
        input.samples,
        input.fs_hz,
        input.pinion_teeth,
        None,
        &cfg.speed,
    )?;
    Ok(Some(e.mesh_frequency_hz))
}

/// Shaft speed and feature vector of one window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindowFeatures {
    /// Start of the window (s).
    pub start_s: f64,
    /// Pinion shaft speed of the window (Hz).
    pub shaft_hz: f64,
    /// The feature vector ([`super::features::FEATURES`]).
    pub values: Vec<f64>,
    /// Residual moments of the window's TSAs (for NA4* baselines).
    #[serde(default)]
    pub residual: ResidualMoments,
    /// The record's load label (N·m), when known.
    #[serde(default)]
    pub load_nm: Option<f64>,
}

/// Feature vectors of the windows of a record, each window analysed on its own with fresh
/// ensembles and without Poincaré features — exactly as baselines are learned and applied.
pub fn window_features(
    input: &SignalInput,
    cfg: &PipelineConfig,
    w: Windowing,
) -> DiagResult<Vec<WindowFeatures>> {
    check_input(input)?;
    let cfg = PipelineConfig {
        poincare: None,
        ..*cfg
    };
    let ranges = windows(input.samples.len(), w)?;
    let mesh = record_mesh_estimate(input, &cfg)?;
    ranges
        .into_iter()
        .map(|r| {
            let wi = window_input(input, r, mesh);
            let (d, _) = analyse(
                &wi,
                &cfg,
                &mut IndicatorEnsembles::default(),
                &mut IndicatorEnsembles::default(),
            )?;
            Ok(WindowFeatures {
                start_s: wi.t0_s,
                shaft_hz: d.shaft_hz,
                values: d.features.values,
                residual: d.residual_moments,
                load_nm: input.load_nm,
            })
        })
        .collect()
}

/// Window HIs of the record against one bin's baseline, and the windows' NA4* when the bin
/// holds the healthy residual variances.
fn window_his(
    input: &SignalInput,
    cfg: &PipelineConfig,
    window_samples: usize,
    bin: &super::health::SpeedBin,
) -> DiagResult<(Vec<f64>, Option<Na4Star>)> {
    let windows = window_features(input, cfg, Windowing::Length(window_samples))?;
    let his = windows
        .iter()
        .map(|w| bin.baseline.health_indicator(&w.values))
        .collect::<DiagResult<Vec<f64>>>()?;
    let star = bin.residual_variance.map(|[vp, vw]| {
        let of = |m4: &dyn Fn(&ResidualMoments) -> f64, v: f64| {
            median(
                &windows
                    .iter()
                    .map(|w| m4(&w.residual) / (v * v))
                    .collect::<Vec<_>>(),
            )
        };
        Na4Star {
            pinion: of(&|r| r.pinion_m4, vp),
            wheel: of(&|r| r.wheel_m4, vw),
        }
    });
    Ok((his, star))
}

/// Fills the health fields of `d` from the baseline (module docs, step 6).
fn assess(
    d: &mut Diagnosis,
    input: &SignalInput,
    cfg: &PipelineConfig,
    set: &BaselineSet,
) -> DiagResult<()> {
    set.check_compatible(input.fs_hz, input.pinion_teeth, input.wheel_teeth)?;
    let Some(bin) = set.bin_for(d.shaft_hz, input.load_nm) else {
        let load = input
            .load_nm
            .map_or(" (load not given)".to_string(), |l| format!(" at {l} N·m"));
        d.verdict_reason = format!(
            "shaft speed {:.4} Hz{load} is outside every baseline bin ({})",
            d.shaft_hz,
            set.describe_bins()
        );
        return Ok(());
    };
    let n = (set.window_s * input.fs_hz).round() as usize;
    if n > input.samples.len() {
        d.verdict_reason = format!(
            "record ({:.3} s) shorter than the baseline window ({:.3} s)",
            d.duration_s, set.window_s
        );
        return Ok(());
    }
    let (his, na4_star) = window_his(input, cfg, n, bin)?;
    d.na4_star = na4_star;
    let hi = median(&his);
    d.health_indicator = Some(hi);
    d.verdict = Verdict::from_hi(hi);
    d.verdict_reason = verdict_reason(hi, his.len(), bin);
    d.health = Some(HealthAssessment {
        bin_shaft_hz: (bin.shaft_hz_min, bin.shaft_hz_max),
        window_s: set.window_s,
        window_hi: his,
        typical_healthy_hi: bin.baseline.typical_healthy_hi(),
    });
    Ok(())
}

fn verdict_reason(hi: f64, n: usize, bin: &SpeedBin) -> String {
    format!(
        "median HI {hi:.3} over {n} window(s) against the healthy baseline of {:.3}–{:.3} Hz \
         (healthy < 1, alert >= 1, danger >= 2)",
        bin.shaft_hz_min, bin.shaft_hz_max
    )
}

/// The diagnosis of one signal (module docs): indicators of both shafts, sidebands, broadband,
/// Poincaré features and, with a baseline, the health indicator and verdict. Pure: no I/O.
pub fn diagnose(
    input: &SignalInput,
    cfg: &PipelineConfig,
    baseline: Option<&BaselineSet>,
) -> DiagResult<Diagnosis> {
    diagnose_with_traces(input, cfg, baseline).map(|(d, _)| d)
}

/// [`diagnose`], also returning the traces for figures.
pub fn diagnose_with_traces(
    input: &SignalInput,
    cfg: &PipelineConfig,
    baseline: Option<&BaselineSet>,
) -> DiagResult<(Diagnosis, Traces)> {
    let (mut d, traces) = analyse(
        input,
        cfg,
        &mut IndicatorEnsembles::default(),
        &mut IndicatorEnsembles::default(),
    )?;
    if let Some(set) = baseline {
        assess(&mut d, input, cfg, set)?;
    }
    Ok((d, traces))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    use std::f64::consts::PI;

    const FS: f64 = 12_800.0;
    const ZP: usize = 32;
    const ZW: usize = 80;
    const FP: f64 = 29.75;

    /// Mesh (harmonics 1.0, 0.5, 0.3) with first-order sidebands of both shafts around the first
    /// mesh harmonic, amplitudes (lower, upper), a pinion shaft line and 1 % white noise.
    fn gear_signal(secs: f64, pinion_sb: (f64, f64), wheel_sb: (f64, f64)) -> Vec<f64> {
        let (fm, fw) = (FP * ZP as f64, FP * ZP as f64 / ZW as f64);
        let mut rng = rand::rngs::StdRng::seed_from_u64(9);
        let g = Normal::new(0.0, 0.01).unwrap();
        (0..(secs * FS) as usize)
            .map(|i| {
                let t = i as f64 / FS;
                let c = |f: f64, a: f64, ph: f64| a * (2.0 * PI * f * t + ph).cos();
                c(fm, 1.0, 0.1)
                    + c(2.0 * fm, 0.5, 0.7)
                    + c(3.0 * fm, 0.3, -0.4)
                    + c(fm - FP, pinion_sb.0, 0.3)
                    + c(fm + FP, pinion_sb.1, 1.3)
                    + c(fm - fw, wheel_sb.0, -0.8)
                    + c(fm + fw, wheel_sb.1, 2.1)
                    + c(FP, 0.2, 0.0)
                    + g.sample(&mut rng)
            })
            .collect()
    }

    fn input(x: &[f64], speed: SpeedSource) -> SignalInput<'_> {
        SignalInput {
            samples: x,
            fs_hz: FS,
            t0_s: 0.0,
            pinion_teeth: ZP,
            wheel_teeth: ZW,
            speed,
            load_nm: None,
        }
    }

    fn close(got: f64, want: f64, tol: f64, what: &str) {
        assert!(
            (got - want).abs() <= tol * want.abs(),
            "{what}: {got} vs {want}"
        );
    }

    fn first(r: &SidebandReport) -> (f64, f64) {
        (r.harmonics[0].lower[0], r.harmonics[0].upper[0])
    }

    /// Pinion-rate sidebands show in the pinion family and the pinion TSA, wheel-rate ones in the
    /// wheel family and the wheel TSA, each recovered to 1 %.
    #[test]
    fn sidebands_are_told_apart_by_shaft() {
        for (psb, wsb) in [((0.2, 0.15), (0.04, 0.03)), ((0.03, 0.05), (0.25, 0.12))] {
            let x = gear_signal(8.0, psb, wsb);
            let cfg = PipelineConfig {
                poincare: None,
                ..PipelineConfig::default()
            };
            let d = diagnose(&input(&x, SpeedSource::ShaftHz(FP)), &cfg, None).unwrap();
            let (pl, pu) = first(&d.sidebands.pinion);
            let (wl, wu) = first(&d.sidebands.wheel);
            for (got, want, what) in [
                (pl, psb.0, "pinion lower"),
                (pu, psb.1, "pinion upper"),
                (wl, wsb.0, "wheel lower"),
                (wu, wsb.1, "wheel upper"),
            ] {
                close(got, want, 0.01, what);
            }
            assert_eq!(pl + pu > wl + wu, psb.0 + psb.1 > wsb.0 + wsb.1);
            // The TSAs separate them too: SI of each shaft is the mean of its own sidebands.
            close(d.indicators.si, 0.5 * (psb.0 + psb.1), 0.01, "pinion SI");
            close(
                d.indicators_wheel.si,
                0.5 * (wsb.0 + wsb.1),
                0.01,
                "wheel SI",
            );
            close(
                d.sidebands.pinion.harmonics[0].carrier,
                1.0,
                0.01,
                "carrier",
            );
            close(
                d.sidebands.pinion.harmonics[2].carrier,
                0.3,
                0.01,
                "3x mesh",
            );
        }
    }

    /// The tacholess path finds the speed and agrees with the given-speed path.
    #[test]
    fn estimated_and_given_speed_agree() {
        let x = gear_signal(8.0, (0.2, 0.15), (0.04, 0.03));
        let cfg = PipelineConfig::default();
        let given = diagnose(&input(&x, SpeedSource::ShaftHz(FP)), &cfg, None).unwrap();
        let est = diagnose(&input(&x, SpeedSource::Estimate), &cfg, None).unwrap();
        assert!(est.speed_estimated && !given.speed_estimated);
        assert_eq!(est.speed_source, SpeedKind::SpectralMeshComb);
        close(est.shaft_hz, FP, 2e-4, "estimated shaft speed");
        close(est.mesh_frequency_hz, FP * 32.0, 2e-4, "mesh");
        close(est.wheel_shaft_hz, FP * 32.0 / 80.0, 2e-4, "wheel speed");
        for (a, b, what) in [
            (est.indicators.si, given.indicators.si, "si"),
            (est.indicators.rms, given.indicators.rms, "rms"),
            (
                est.indicators_wheel.si,
                given.indicators_wheel.si,
                "wheel si",
            ),
            (est.indicators.ser, given.indicators.ser, "ser"),
        ] {
            close(a, b, 0.01, what);
        }
        let (a, b) = (first(&est.sidebands.pinion), first(&given.sidebands.pinion));
        close(a.0, b.0, 0.01, "pinion lower");
        close(a.1, b.1, 0.01, "pinion upper");
        assert_eq!(est.features.values.len(), given.features.values.len());
    }

    /// A tach pulse list gives the same diagnosis as the given speed, and the wheel pulses
    /// derived from it are 2.5 pinion revolutions apart.
    #[test]
    fn tach_path_and_derived_wheel_pulses() {
        let x = gear_signal(4.0, (0.2, 0.15), (0.04, 0.03));
        let pulses: Vec<f64> = (0..=(4.0 * FP) as usize).map(|k| k as f64 / FP).collect();
        let cfg = PipelineConfig {
            poincare: None,
            ..PipelineConfig::default()
        };
        let d = diagnose(&input(&x, SpeedSource::Tach(pulses.clone())), &cfg, None).unwrap();
        let g = diagnose(&input(&x, SpeedSource::ShaftHz(FP)), &cfg, None).unwrap();
        assert_eq!(d.speed_source, SpeedKind::Tachometer);
        close(d.shaft_hz, FP, 1e-9, "tach speed");
        close(d.indicators.si, g.indicators.si, 0.01, "si");
        close(
            d.indicators_wheel.si,
            g.indicators_wheel.si,
            0.01,
            "wheel si",
        );
        // A missing pulse: the wheel pulse inside the gap is dropped, not invented.
        let mut gappy = pulses.clone();
        gappy.remove(6);
        let tach = validate_pulses(&gappy, &TachConfig::default()).unwrap();
        let w = derive_wheel_pulses(&tach, 2.5);
        let step = 2.5 / FP;
        assert!((w[1] - step).abs() < 1e-12, "{w:?}");
        assert!(
            w.iter().all(|t| !(t > &pulses[5] && t < &pulses[7])),
            "{w:?}"
        );
        assert!((w[2] - 2.0 * step).abs() < 1e-12, "{w:?}");
        assert!((w[3] - 3.0 * step).abs() < 1e-12, "{w:?}");
    }

    #[test]
    fn json_has_the_documented_keys_and_null_defect() {
        let x = gear_signal(3.0, (0.2, 0.15), (0.04, 0.03));
        let d = diagnose(
            &input(&x, SpeedSource::ShaftHz(FP)),
            &PipelineConfig::default(),
            None,
        )
        .unwrap();
        let v = serde_json::to_value(&d).unwrap();
        for k in [
            "mesh_frequency_hz",
            "shaft_hz",
            "wheel_shaft_hz",
            "speed_estimated",
            "indicators",
            "indicators_wheel",
            "sidebands",
            "broadband",
            "poincare",
            "verdict",
            "defect",
        ] {
            assert!(v.get(k).is_some(), "missing {k}");
        }
        assert!(v.get("health_indicator").is_none());
        assert_eq!(v["verdict"], "unknown");
        assert!(v["defect"].is_null());
        for k in [
            "rms",
            "kurtosis",
            "crest_factor",
            "fm0",
            "fm4",
            "m6a",
            "m8a",
        ] {
            assert!(v["indicators_wheel"][k].is_number(), "{k}");
        }
        assert!(v["poincare"]["clusters"].is_number());
    }

    /// Timing of one 10-s window at 25.6 kHz (wind-turbine stage: pinion 25 teeth at 25 Hz,
    /// wheel 100 teeth), tacholess, with Poincaré features. Run with
    /// `cargo test --release --lib timing_10s -- --ignored --nocapture`.
    #[test]
    #[ignore = "timing, run on demand"]
    fn timing_10s_window_at_25k6() {
        let fs = 25_600.0;
        let mut rng = rand::rngs::StdRng::seed_from_u64(4);
        let g = Normal::new(0.0, 0.3).unwrap();
        let (fp, fm) = (25.0, 625.0);
        let x: Vec<f64> = (0..(10.0 * fs) as usize)
            .map(|i| {
                let t = i as f64 / fs;
                (2.0 * PI * fm * t).cos()
                    + 0.4 * (4.0 * PI * fm * t).cos()
                    + 0.1 * (2.0 * PI * (fm - fp) * t).cos()
                    + g.sample(&mut rng)
            })
            .collect();
        let inp = SignalInput {
            samples: &x,
            fs_hz: fs,
            t0_s: 0.0,
            pinion_teeth: 25,
            wheel_teeth: 100,
            speed: SpeedSource::Estimate,
            load_nm: None,
        };
        let cfg = PipelineConfig::default();
        let _ = diagnose(&inp, &cfg, None).unwrap();
        let runs = 3;
        let t = std::time::Instant::now();
        for _ in 0..runs {
            let d = diagnose(&inp, &cfg, None).unwrap();
            assert!((d.shaft_hz - fp).abs() < 1e-2);
        }
        let per = t.elapsed().as_secs_f64() / runs as f64;
        println!("diagnosis of a 10 s window at 25.6 kHz: {per:.3} s (one thread)");
    }

    #[test]
    fn samples_per_rev_avoids_aliasing_and_is_a_mesh_multiple() {
        let s = samples_per_rev(80, 11.9, 12_800.0, 512);
        assert!(s as f64 * 11.9 >= 12_800.0 && s % (80 * 4) == 0, "{s}");
        assert_eq!(samples_per_rev(32, 29.75, 12_800.0, 512), 512);
        assert!(windows(100, Windowing::Count(0)).is_err());
        assert_eq!(windows(10, Windowing::Count(3)).unwrap().len(), 3);
    }
}
