//! From a measured (or simulated) vibration signal to a [`Diagnosis`]: one pure function,
//! [`diagnose`], over the front end of `shared/spec/diagnostics.md`.
//!
//! Conventions. The *pinion* is the gear with `pinion_teeth` teeth, on the shaft whose speed f_p
//! the speed source gives (for the SpectraQuest rig: the 32-tooth input pinion, wheel 80 teeth
//! on the intermediate shaft). Mesh frequency f_m = Z_p·f_p; wheel shaft f_w = f_m / Z_w.
//!
//! Steps:
//! 1. Speed: validated tach pulses of the pinion shaft (f_p = revolutions / time span), a given f_p,
//!    or the tacholess mesh-comb estimate ([`crate::diagnostics::drivetrain_speed::estimate_stage_speed`], then
//!    `speed_estimated = true`).
//! 2. Each shaft is order-tracked and time-synchronously averaged. The pinion is tracked with
//!    the tach (or synthetic constant-speed pulses). The wheel's pulses are derived from the
//!    pinion's angle (θ_w = θ_p·Z_p/Z_w, linear within each pinion revolution, none across tach
//!    gaps) or synthetic. At the same m samples per mesh period both shafts' angle-domain
//!    signals lie on one grid of mesh angle, so the wheel's revolutions are cut from the
//!    pinion's signal (`shaft::analyse_wheel`: the wheel through the pinion's angle model, one
//!    resampling a window) and tracked from their own pulses only where m differs. Samples
//!    per revolution are Z·m with m a multiple of 4 and Z·m·f ≥ fs (no aliasing into the angle
//!    domain) and ≥ `min_samples_per_rev`.
//! 3. Every indicator of the spec table for each TSA ([`crate::diagnostics::indicators::compute_indicators`],
//!    NA4/NB4 against the caller's running ensembles; a fresh ensemble gives M = 1).
//! 4. Hann amplitude spectrum of the mean-removed signal: carrier and sidebands ±1..=6 of both
//!    shafts around mesh harmonics 1..=3 (fewer if 3·f_m + 6·f_p reaches Nyquist), and the
//!    broadband level between the stage's discrete lines.
//! 5. Poincaré features of the pinion's angle-domain signal ([`super::poincare`]).
//!
//! The verdict is `unknown` here: the healthy baseline is the drivetrain's
//! ([`crate::diagnostics::drivetrain_baseline`]), which judges this stage's features with those of
//! every other stage, channel and bearing.

mod shaft;
mod speed;
mod windows;

pub use shaft::samples_per_rev;
pub use speed::derive_wheel_pulses;
pub use windows::{windows, Windowing};

use self::{shaft::*, speed::*};
use crate::diagnostics::cost::{timed, Stage};
use crate::diagnostics::error::{check_finite, check_positive, DiagError, DiagResult};
use crate::diagnostics::features::{feature_names, feature_vector};
use crate::diagnostics::indicators::IndicatorEnsembles;
use crate::diagnostics::poincare::{
    forcing_section, mesh_section, poincare_features, PoincareConfig,
};
use crate::diagnostics::report::*;
use crate::diagnostics::speed::SpeedConfig;
use crate::diagnostics::tach::TachConfig;
use serde::{Deserialize, Serialize};

/// Where the pinion shaft speed comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum SpeedSource {
    /// Once-per-revolution pulse times (s, same clock as the samples) of the pinion shaft.
    Tach(Vec<f64>),
    /// A known, constant pinion shaft frequency (Hz).
    ShaftHz(f64),
    /// Estimated from the spectrum (mesh line, its harmonics and ±f_p sidebands). (A window
    /// of a record searched only around the record's speed is the drivetrain's
    /// [`crate::diagnostics::drivetrain::ReferenceSpeed::EstimateInRange`].)
    Estimate,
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

fn check_input(input: &SignalInput) -> DiagResult<()> {
    check_finite(input.samples, "signal")?;
    crate::diagnostics::channel_check::check_channel("signal", input.samples)?;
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

/// Steps 1–5 of the module docs, with explicit NA4/NB4 ensembles of both shafts.
pub fn analyse(
    input: &SignalInput,
    cfg: &PipelineConfig,
    ens_pinion: &mut IndicatorEnsembles,
    ens_wheel: &mut IndicatorEnsembles,
) -> DiagResult<(Diagnosis, Traces)> {
    check_input(input)?;
    let sp = timed(Stage::Speed, || resolve_speed(input, cfg))?;
    let pin = analyse_shaft(input, &sp.pinion, input.pinion_teeth, cfg, ens_pinion)?;
    let whl = analyse_wheel(input, &pin, &sp.wheel, cfg, ens_wheel)?;
    assemble(input, cfg, &sp, pin, whl)
}

/// Steps 4–5 and the diagnosis of one signal whose shafts are analysed.
fn assemble(
    input: &SignalInput,
    cfg: &PipelineConfig,
    sp: &Speeds,
    pin: ShaftResult,
    whl: ShaftResult,
) -> DiagResult<(Diagnosis, Traces)> {
    let ((spectrum, sidebands, broadband, signal_rms), spectrum_of_samples) =
        timed(Stage::Sidebands, || spectral_of(input, sp, cfg))?;
    let m = pin.info.samples_per_rev / input.pinion_teeth;
    let poincare = timed(Stage::Poincare, || poincare_of(&pin, &whl, m, input, cfg))?;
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
        verdict: Verdict::Unknown,
        verdict_reason: "no baseline given".into(),
        defect: None,
        residual_moments: ResidualMoments {
            pinion_m2: pin.residual.0,
            pinion_m4: pin.residual.1,
            wheel_m2: whl.residual.0,
            wheel_m4: whl.residual.1,
        },
    };
    d.features.values = feature_vector(&d)?;
    let traces = Traces {
        spectrum,
        spectrum_of_samples,
        tsa_pinion: pin.tsa,
        tsa_wheel: whl.tsa,
        section: mesh_section(&pin.angle.data, m).0,
    };
    Ok((d, traces))
}

/// Step 4: lines, sidebands and broadband of the window, in the order domain when its speed
/// moved (the window resampled to a uniform shaft angle at its mean speed), so that a gust does
/// not smear the mesh lines that constant-speed signatures and baselines hold sharp; and
/// whether the spectrum is of the samples as given (not resampled).
fn spectral_of(
    input: &SignalInput,
    sp: &Speeds,
    cfg: &PipelineConfig,
) -> DiagResult<(
    (
        crate::analysis::spectrum::AmplitudeSpectrum,
        ShaftSidebands,
        BroadbandLevel,
        f64,
    ),
    bool,
)> {
    match order_domain_signal(input, sp)? {
        Some((samples, fs_hz)) => {
            let resampled = SignalInput {
                samples: &samples,
                fs_hz,
                ..input.clone()
            };
            Ok((spectral_part(&resampled, sp.shaft_hz, cfg)?, false))
        }
        None => Ok((spectral_part(input, sp.shaft_hz, cfg)?, true)),
    }
}

/// Step 5: the Poincaré features of the pinion's angle-domain signal (`m` samples per mesh
/// period) with the forcing section of the wheel's.
fn poincare_of(
    pin: &ShaftResult,
    whl: &ShaftResult,
    m: usize,
    input: &SignalInput,
    cfg: &PipelineConfig,
) -> DiagResult<Option<crate::diagnostics::poincare::PoincareFeatures>> {
    let Some(pc) = &cfg.poincare else {
        return Ok(None);
    };
    let mut p = poincare_features(&pin.angle.data, m, pc)?;
    let per_mesh = whl.info.samples_per_rev / input.wheel_teeth;
    p.forcing = forcing_section(&whl.angle.data, whl.info.samples_per_rev, per_mesh, pc);
    Ok(Some(p))
}

/// The diagnosis of one signal (module docs): indicators of both shafts, sidebands, broadband,
/// Poincaré features. Pure: no I/O.
pub fn diagnose(input: &SignalInput, cfg: &PipelineConfig) -> DiagResult<Diagnosis> {
    diagnose_with_traces(input, cfg).map(|(d, _)| d)
}

/// [`diagnose`], also returning the traces for figures.
pub fn diagnose_with_traces(
    input: &SignalInput,
    cfg: &PipelineConfig,
) -> DiagResult<(Diagnosis, Traces)> {
    analyse(
        input,
        cfg,
        &mut IndicatorEnsembles::default(),
        &mut IndicatorEnsembles::default(),
    )
}

/// The diagnoses of several signals recorded together (a turbine's accelerometers on one
/// clock, with one tach), in input order, without a baseline: each equal bit for bit to
/// [`diagnose`] of that signal alone, except that the Poincaré features (`cfg.poincare`) are
/// computed for the first signal only; the others' are `None`. They are not part of the
/// signature vector, and the section of one channel shows the machine's dynamics as well as
/// eight would, at a fifth of a window's cost each.
///
/// What depends only on the tach and the clock is computed once: the speeds and both shafts'
/// order tracking times and interpolation weights ([`crate::diagnostics::order::order_track_channels`]).
/// That needs one sample rate, start time, length, gear and tach or constant speed for all;
/// otherwise (or where the shared work fails) each signal is diagnosed on its own, with the
/// same Poincaré rule.
pub fn diagnose_channels(
    inputs: &[SignalInput],
    cfg: &PipelineConfig,
) -> Vec<DiagResult<Diagnosis>> {
    let without_poincare = PipelineConfig {
        poincare: None,
        ..*cfg
    };
    let cfg_of = |i: usize| if i == 0 { cfg } else { &without_poincare };
    let one_by_one = || {
        inputs
            .iter()
            .enumerate()
            .map(|(i, input)| diagnose(input, cfg_of(i)))
            .collect()
    };
    if inputs.len() < 2 || !share_clock_and_speed(inputs) {
        return one_by_one();
    }
    let first = &inputs[0];
    let shared = || -> DiagResult<_> {
        for input in inputs {
            check_input(input)?;
        }
        let sp = timed(Stage::Speed, || resolve_speed(first, cfg))?;
        let pins = analyse_shaft_channels(inputs, &sp.pinion, first.pinion_teeth, cfg)?;
        let whls = analyse_wheel_channels(inputs, &pins, &sp.wheel, cfg)?;
        Ok((sp, pins, whls))
    };
    let Ok((sp, pins, whls)) = shared() else {
        return one_by_one();
    };
    inputs
        .iter()
        .zip(pins.into_iter().zip(whls))
        .enumerate()
        .map(|(i, (input, (pin, whl)))| assemble(input, cfg_of(i), &sp, pin?, whl?).map(|(d, _)| d))
        .collect()
}

/// Whether `inputs` share what [`diagnose_channels`] computes once: rate, start, length,
/// gear, and a speed source that does not depend on the samples (a tach or a given speed).
fn share_clock_and_speed(inputs: &[SignalInput]) -> bool {
    let first = &inputs[0];
    let independent = matches!(first.speed, SpeedSource::Tach(_) | SpeedSource::ShaftHz(_));
    independent
        && inputs.iter().all(|x| {
            x.fs_hz == first.fs_hz
                && x.t0_s == first.t0_s
                && x.samples.len() == first.samples.len()
                && x.pinion_teeth == first.pinion_teeth
                && x.wheel_teeth == first.wheel_teeth
                && x.speed == first.speed
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnostics::sidebands::SidebandReport;
    use crate::diagnostics::tach::validate_pulses;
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
            let d = diagnose(&input(&x, SpeedSource::ShaftHz(FP)), &cfg).unwrap();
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
        let given = diagnose(&input(&x, SpeedSource::ShaftHz(FP)), &cfg).unwrap();
        let est = diagnose(&input(&x, SpeedSource::Estimate), &cfg).unwrap();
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
        let d = diagnose(&input(&x, SpeedSource::Tach(pulses.clone())), &cfg).unwrap();
        let g = diagnose(&input(&x, SpeedSource::ShaftHz(FP)), &cfg).unwrap();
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
    /// Signals diagnosed together equal each diagnosed alone, bit for bit, but for the
    /// Poincaré features, which only the first has; a signal of another length, or a speed to
    /// be estimated from the samples, is diagnosed on its own, by the same rule.
    #[test]
    fn channels_diagnosed_together_equal_each_alone() {
        let signals = [
            gear_signal(4.0, (0.2, 0.15), (0.04, 0.03)),
            gear_signal(4.0, (0.02, 0.01), (0.3, 0.2)),
            gear_signal(4.0, (0.1, 0.1), (0.1, 0.1))
                .iter()
                .map(|v| 2.0 * v)
                .collect(),
        ];
        let pulses: Vec<f64> = (0..=(4.0 * FP) as usize).map(|k| k as f64 / FP).collect();
        let cfg = PipelineConfig::default();
        let no_poincare = PipelineConfig {
            poincare: None,
            ..cfg
        };
        for speed in [SpeedSource::Tach(pulses), SpeedSource::ShaftHz(FP)] {
            let inputs: Vec<SignalInput> =
                signals.iter().map(|x| input(x, speed.clone())).collect();
            let together = diagnose_channels(&inputs, &cfg);
            assert_eq!(together.len(), 3);
            for (i, (got, x)) in together.iter().zip(&inputs).enumerate() {
                let alone = diagnose(x, if i == 0 { &cfg } else { &no_poincare }).unwrap();
                let got = got.as_ref().unwrap();
                assert_eq!(got.poincare.is_some(), i == 0);
                assert_eq!(
                    serde_json::to_string(got).unwrap(),
                    serde_json::to_string(&alone).unwrap(),
                    "channel {i}"
                );
            }
        }
        // Not shareable: lengths differ, or the speed is estimated per signal.
        let short = &signals[1][..signals[1].len() - 7];
        let mixed = [
            input(&signals[0], SpeedSource::ShaftHz(FP)),
            input(short, SpeedSource::ShaftHz(FP)),
        ];
        let got = diagnose_channels(&mixed, &cfg);
        let alone = diagnose(&mixed[1], &no_poincare).unwrap();
        assert_eq!(got[1].as_ref().unwrap(), &alone);
        let estimated = [
            input(&signals[0], SpeedSource::Estimate),
            input(&signals[1], SpeedSource::Estimate),
        ];
        let got = diagnose_channels(&estimated, &cfg);
        assert_eq!(
            got[1].as_ref().unwrap(),
            &diagnose(&estimated[1], &no_poincare).unwrap()
        );
        assert!(got[0].as_ref().unwrap().poincare.is_some());
    }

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
        let _ = diagnose(&inp, &cfg).unwrap();
        let runs = 3;
        let t = std::time::Instant::now();
        for _ in 0..runs {
            let d = diagnose(&inp, &cfg).unwrap();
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
