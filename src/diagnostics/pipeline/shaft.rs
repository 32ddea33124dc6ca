//! Steps 2–4 of the front end for one shaft: order tracking, TSA, indicators, and the Hann
//! spectrum's carriers, sidebands and broadband level.

use super::*;
use crate::analysis::fft::{five_smooth_at_least, is_five_smooth};
use crate::analysis::spectrum::AmplitudeSpectrum;
use crate::diagnostics::cost::{timed, Stage};
use crate::diagnostics::error::{DiagError, DiagResult};
use crate::diagnostics::indicators::{compute_indicators, IndicatorEnsembles, Indicators};
use crate::diagnostics::order::{
    geared_angle_signal, order_track, order_track_channels, AngleModel, AngleSignal, Interpolator,
    OrderTrackConfig,
};
use crate::diagnostics::report::*;
use crate::diagnostics::sidebands::{broadband_level, gear_lines, mesh_sidebands};
use crate::diagnostics::signals::GearOrders;
use crate::diagnostics::tach::ValidatedTach;
use crate::diagnostics::tsa::tsa_of;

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
pub(super) struct ShaftResult {
    pub(super) indicators: Indicators,
    /// (μ2, μ4) of the residual signal r, for NA4* against a frozen baseline.
    pub(super) residual: (f64, f64),
    pub(super) tsa: Vec<f64>,
    pub(super) info: TsaInfo,
    pub(super) angle: AngleSignal,
}

pub(super) fn analyse_shaft(
    input: &SignalInput,
    tach: &ValidatedTach,
    teeth: usize,
    cfg: &PipelineConfig,
    ens: &mut IndicatorEnsembles,
) -> DiagResult<ShaftResult> {
    let ot = shaft_tracking(input, tach, teeth, cfg);
    let (angle, tsa) = timed(Stage::Tsa, || -> DiagResult<_> {
        let angle = order_track(input.samples, input.fs_hz, input.t0_s, tach, &ot)?;
        let tsa = tsa_of(&angle, None)?;
        Ok((angle, tsa))
    })?;
    shaft_indicators(angle, tsa, teeth, cfg, ens)
}

/// [`analyse_shaft`] of signals on one clock (fresh indicator ensembles, as [`diagnose`]
/// takes): the order tracking once for all ([`order_track_channels`]), then each channel's
/// TSA and indicators; the outer error is the shared tracking's.
pub(super) fn analyse_shaft_channels(
    inputs: &[SignalInput],
    tach: &ValidatedTach,
    teeth: usize,
    cfg: &PipelineConfig,
) -> DiagResult<Vec<DiagResult<ShaftResult>>> {
    let first = &inputs[0];
    let ot = shaft_tracking(first, tach, teeth, cfg);
    let samples: Vec<&[f64]> = inputs.iter().map(|x| x.samples).collect();
    let angles = timed(Stage::Tsa, || {
        order_track_channels(&samples, first.fs_hz, first.t0_s, tach, &ot)
    })?;
    Ok(angles
        .into_iter()
        .map(|angle| {
            let tsa = timed(Stage::Tsa, || tsa_of(&angle, None))?;
            shaft_indicators(angle, tsa, teeth, cfg, &mut IndicatorEnsembles::default())
        })
        .collect())
}

/// The wheel's [`analyse_shaft`] from the pinion's angle-domain signal when it holds the
/// wheel's revolutions ([`wheel_from_pinion`]), else by tracking the wheel's own pulses.
pub(super) fn analyse_wheel(
    input: &SignalInput,
    pinion: &ShaftResult,
    wheel_tach: &ValidatedTach,
    cfg: &PipelineConfig,
    ens: &mut IndicatorEnsembles,
) -> DiagResult<ShaftResult> {
    match wheel_from_pinion(input, &pinion.angle, wheel_tach, cfg) {
        Some(angle) => wheel_indicators(input, angle, cfg, ens),
        None => analyse_shaft(input, wheel_tach, input.wheel_teeth, cfg, ens),
    }
}

/// [`analyse_wheel`] of signals on one clock, from their pinions' results (fresh indicator
/// ensembles): the wheel's revolutions are cut from each pinion's angle-domain signal when the
/// first one holds them, else tracked once for all ([`analyse_shaft_channels`]).
pub(super) fn analyse_wheel_channels(
    inputs: &[SignalInput],
    pinions: &[DiagResult<ShaftResult>],
    wheel_tach: &ValidatedTach,
    cfg: &PipelineConfig,
) -> DiagResult<Vec<DiagResult<ShaftResult>>> {
    let first = &inputs[0];
    let first_wheel = match pinions.first() {
        Some(Ok(p)) => wheel_from_pinion(first, &p.angle, wheel_tach, cfg),
        _ => None,
    };
    let Some(first_wheel) = first_wheel else {
        return analyse_shaft_channels(inputs, wheel_tach, first.wheel_teeth, cfg);
    };
    let mut first_wheel = Some(first_wheel);
    Ok(inputs
        .iter()
        .zip(pinions)
        .map(|(input, pinion)| {
            let pinion = pinion.as_ref().map_err(Clone::clone)?;
            let angle = match first_wheel.take() {
                Some(angle) => angle,
                None => timed(Stage::Tsa, || {
                    geared_angle_signal(&pinion.angle, input.pinion_teeth, input.wheel_teeth)
                })
                .ok_or(DiagError::NoRevolutions)?,
            };
            wheel_indicators(input, angle, cfg, &mut IndicatorEnsembles::default())
        })
        .collect())
}

/// The wheel's angle-domain signal cut from the pinion's ([`geared_angle_signal`]: both at
/// m samples per mesh period, wheel revolution j starting at mesh period j·Z_w), when that is
/// the wheel's own tracking's rate (Z_w·m samples per revolution, [`samples_per_rev`] at the
/// wheel pulses' speed) and it holds a revolution. The wheel's pulses are the pinion's angle
/// at whole wheel revolutions, so this is the wheel tracked through the pinion's angle model,
/// which follows every pinion pulse where the wheel's own follows one in Z_w/Z_p; and it
/// saves the second resampling of the window. The revolutions are those the pinion's signal
/// covers whole: where a tach gap or the record's end cuts a pinion revolution, the wheel
/// revolution across it is left out, as the wheel's own tracking leaves out one across a
/// missing wheel pulse.
fn wheel_from_pinion(
    input: &SignalInput,
    pinion_angle: &AngleSignal,
    wheel_tach: &ValidatedTach,
    cfg: &PipelineConfig,
) -> Option<AngleSignal> {
    let own = shaft_tracking(input, wheel_tach, input.wheel_teeth, cfg).samples_per_rev;
    let per_mesh = pinion_angle.samples_per_rev / input.pinion_teeth;
    if own != input.wheel_teeth * per_mesh {
        return None;
    }
    let angle = timed(Stage::Tsa, || {
        geared_angle_signal(pinion_angle, input.pinion_teeth, input.wheel_teeth)
    })?;
    (angle.samples_per_rev == own && angle.n_revs() > 0).then_some(angle)
}

/// The wheel's TSA and indicators from its angle-domain signal.
fn wheel_indicators(
    input: &SignalInput,
    angle: AngleSignal,
    cfg: &PipelineConfig,
    ens: &mut IndicatorEnsembles,
) -> DiagResult<ShaftResult> {
    let tsa = timed(Stage::Tsa, || tsa_of(&angle, None))?;
    shaft_indicators(angle, tsa, input.wheel_teeth, cfg, ens)
}

/// The order tracking of a shaft of `teeth` teeth: [`samples_per_rev`] at the tach's median
/// speed, windowed sinc (H = 16), cubic angle.
fn shaft_tracking(
    input: &SignalInput,
    tach: &ValidatedTach,
    teeth: usize,
    cfg: &PipelineConfig,
) -> OrderTrackConfig {
    OrderTrackConfig {
        samples_per_rev: samples_per_rev(
            teeth,
            tach.median_shaft_hz(),
            input.fs_hz,
            cfg.min_samples_per_rev,
        ),
        interpolator: Interpolator::WindowedSinc { half_width: 16 },
        angle_model: AngleModel::Cubic,
    }
}

/// Step 3 of one shaft: indicators and residual moments of its TSA.
fn shaft_indicators(
    angle: AngleSignal,
    tsa: crate::diagnostics::tsa::Tsa,
    teeth: usize,
    cfg: &PipelineConfig,
    ens: &mut IndicatorEnsembles,
) -> DiagResult<ShaftResult> {
    let spr = angle.samples_per_rev;
    let gear = GearOrders {
        teeth,
        shaft_harmonics: cfg.shaft_harmonics,
        mesh_harmonics: None,
        revs_per_block: 1,
    };
    let (indicators, m) = timed(Stage::Indicators, || -> DiagResult<_> {
        let indicators = compute_indicators(&tsa.signal, &gear, ens)?;
        let r = crate::diagnostics::signals::separate(&tsa.signal, &gear)?.residual;
        let m = crate::diagnostics::indicators::central_moments(&r, "residual")?;
        Ok((indicators, m))
    })?;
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
pub(super) fn usable_harmonics(
    mesh: f64,
    shaft: f64,
    n_sb: usize,
    fs: f64,
    wanted: usize,
) -> usize {
    (1..=wanted)
        .take_while(|&h| h as f64 * mesh + n_sb as f64 * shaft < 0.45 * fs)
        .count()
}

/// Spectrum, sideband families of both shafts and the broadband level.
pub(super) fn spectral_part(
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

/// Relative standard deviation of the shaft speed (over blocks of [`SPEED_BLOCK_REVS`]
/// revolutions) above which a window's lines are read in the order domain. A 10-s window's
/// spectrum has 0.1-Hz bins, so the third mesh harmonic (≈ 1.3 kHz) smears once the speed moves
/// by 10⁻⁴; a wind turbine's gusts move it by several per cent. A constant-speed rig (and the
/// signatures) stays in the time domain exactly as before.
pub const ORDER_DOMAIN_SPEED_SPREAD: f64 = 1e-4;

/// Revolutions per block of the speed-spread measure: the tach's timing jitter cancels inside a
/// block (its duration is the difference of two pulse times).
pub const SPEED_BLOCK_REVS: usize = 8;

/// The window resampled to a uniform pinion angle (computed order tracking, windowed sinc,
/// cubic angle model) at as many samples per revolution as the DAQ takes at the mean speed,
/// with that equivalent rate f_s' = S · f_p; `None` when the tach shows the speed steady
/// (spread at most [`ORDER_DOMAIN_SPEED_SPREAD`]) or there is no tach.
pub(super) fn order_domain_signal(
    input: &SignalInput,
    sp: &super::speed::Speeds,
) -> DiagResult<Option<(Vec<f64>, f64)>> {
    if !matches!(
        input.speed,
        crate::diagnostics::pipeline::SpeedSource::Tach(_)
    ) {
        return Ok(None);
    }
    let t = sp.pinion.times_s();
    let blocks: Vec<f64> = sp
        .pinion
        .segments()
        .iter()
        .flat_map(|&(first, last)| {
            (first..last)
                .step_by(SPEED_BLOCK_REVS)
                .filter(move |k| k + SPEED_BLOCK_REVS <= last)
                .map(|k| t[k + SPEED_BLOCK_REVS] - t[k])
        })
        .collect();
    if blocks.len() < 3 {
        return Ok(None);
    }
    let n = blocks.len() as f64;
    let mean = blocks.iter().sum::<f64>() / n;
    let sd = (blocks.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / n).sqrt();
    if sd <= ORDER_DOMAIN_SPEED_SPREAD * mean {
        return Ok(None);
    }
    let samples_per_rev =
        five_smooth_at_least((input.fs_hz / sp.shaft_hz).round().max(8.0) as usize);
    let cfg = OrderTrackConfig {
        samples_per_rev,
        interpolator: Interpolator::WindowedSinc { half_width: 16 },
        angle_model: AngleModel::Cubic,
    };
    let mut angle = order_track(input.samples, input.fs_hz, input.t0_s, &sp.pinion, &cfg)?;
    let revs = five_smooth_at_most(angle.n_revs());
    angle.data.truncate(revs * samples_per_rev);
    Ok(Some((angle.data, samples_per_rev as f64 * sp.shaft_hz)))
}

/// The largest 5-smooth number ≤ n (1 for n = 0): the whole revolutions the order-domain
/// spectrum takes, so that its length S · R is 5-smooth and every shaft order still falls on
/// a bin (the bin width stays f_p / R). From 100 on a 5-smooth number lies within 10 % below
/// any n (…, 150, 160, 162, 180, …), so at most that share of a 10-s window's ≈ 170
/// revolutions is left out.
fn five_smooth_at_most(n: usize) -> usize {
    (1..=n.max(1))
        .rev()
        .find(|&k| is_five_smooth(k))
        .unwrap_or(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A record of a 20-Hz pinion with a tach, mesh and shaft tones and noise.
    fn record(pinion_teeth: usize, wheel_teeth: usize, fs_hz: f64) -> (Vec<f64>, Vec<f64>) {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(9);
        let (f_p, n) = (20.0, (4.0 * fs_hz) as usize);
        let f_m = f_p * pinion_teeth as f64;
        let f_w = f_m / wheel_teeth as f64;
        let x = (0..n)
            .map(|i| {
                let t = i as f64 / fs_hz;
                let c = |f: f64, a: f64| a * (2.0 * std::f64::consts::PI * f * t).cos();
                c(f_m, 1.0) + c(f_m - f_w, 0.2) + c(f_p, 0.3) + 0.1 * (rng.gen::<f64>() - 0.5)
            })
            .collect();
        let pulses = (0..80)
            .map(|k| 0.013 + k as f64 / f_p)
            .filter(|t| *t < 3.99)
            .collect();
        (x, pulses)
    }

    /// The wheel is cut from the pinion's signal where both take m samples per mesh period (as
    /// many revolutions, at the rate its own tracking takes), and tracked from its own pulses
    /// where they differ (a pinion of more teeth than its wheel at a high mesh frequency:
    /// m = 8 for the pinion, 16 for the wheel), giving the old path's result exactly.
    #[test]
    fn the_wheel_is_cut_from_the_pinion_where_the_rates_agree() {
        for (pinion_teeth, wheel_teeth, fs_hz, cut) in [
            (25, 100, 25_600.0, true),
            (32, 80, 25_600.0, true),
            (80, 32, 12_800.0, false),
        ] {
            let (x, pulses) = record(pinion_teeth, wheel_teeth, fs_hz);
            let input = SignalInput {
                samples: &x,
                fs_hz,
                t0_s: 0.0,
                pinion_teeth,
                wheel_teeth,
                speed: SpeedSource::Tach(pulses),
                load_nm: None,
            };
            let cfg = PipelineConfig::default();
            let sp = resolve_speed(&input, &cfg).unwrap();
            let fresh = IndicatorEnsembles::default;
            let pin = analyse_shaft(&input, &sp.pinion, pinion_teeth, &cfg, &mut fresh()).unwrap();
            let own = analyse_shaft(&input, &sp.wheel, wheel_teeth, &cfg, &mut fresh()).unwrap();
            let wheel = analyse_wheel(&input, &pin, &sp.wheel, &cfg, &mut fresh()).unwrap();
            let from_pinion = wheel_from_pinion(&input, &pin.angle, &sp.wheel, &cfg);
            assert_eq!(from_pinion.is_some(), cut, "{pinion_teeth}/{wheel_teeth}");
            assert_eq!(wheel.info.samples_per_rev, own.info.samples_per_rev);
            assert_eq!(wheel.info.revolutions, own.info.revolutions);
            if cut {
                let m = pin.info.samples_per_rev / pinion_teeth;
                assert_eq!(wheel.info.samples_per_rev, wheel_teeth * m);
                // The same averages to the two angle models' difference over constant-speed
                // pulses: round-off.
                let worst = wheel
                    .tsa
                    .iter()
                    .zip(&own.tsa)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                assert!(worst < 1e-9, "{pinion_teeth}/{wheel_teeth}: {worst:e}");
            } else {
                assert_eq!(wheel.tsa, own.tsa);
            }
        }
    }

    #[test]
    fn order_domain_lengths_are_five_smooth() {
        assert!(is_five_smooth(1) && is_five_smooth(1536) && is_five_smooth(162));
        assert!(!is_five_smooth(0) && !is_five_smooth(7) && !is_five_smooth(1537));
        assert_eq!(five_smooth_at_least(1536), 1536);
        assert_eq!(five_smooth_at_least(1537), 1600);
        assert_eq!(five_smooth_at_most(166), 162);
        assert_eq!(five_smooth_at_most(161), 160);
        assert_eq!(five_smooth_at_most(0), 1);
        // Within 10 % from 100 on: no window loses more revolutions than that.
        for n in 100..5000 {
            let k = five_smooth_at_most(n);
            assert!(
                is_five_smooth(k) && k <= n && (n - k) as f64 <= 0.1 * n as f64,
                "{n}"
            );
        }
    }
}
