//! End-to-end tests across modules: order tracking + TSA on a varying-speed signal, and the
//! tacholess route (speed estimate → synthetic pulses → order tracking → indicators).

use super::drivetrain_speed::{estimate_stage_speed, DrivetrainSpeedConfig};
use super::indicators::{compute_indicators, IndicatorEnsembles};
use super::order::{order_track, AngleModel, Interpolator, OrderTrackConfig};
use super::signals::GearOrders;
use super::tach::{synthetic_pulses, validate_pulses, TachConfig};
use super::tsa::tsa_of;
use crate::analysis::spectrum::AmplitudeSpectrum;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use std::f64::consts::PI;

const FS: f64 = 10_000.0;

/// Shaft angle in revolutions: f(t) = 20 + 2 sin(0.2πt) Hz ⇒ θ(t) = 20t + (10/π)(1 − cos 0.2πt).
fn theta(t: f64) -> f64 {
    20.0 * t + (10.0 / PI) * (1.0 - (0.2 * PI * t).cos())
}

fn speed_hz(t: f64) -> f64 {
    20.0 + 2.0 * (0.2 * PI * t).sin()
}

/// Pulse times θ(t_k) = k from the exact phase (Newton).
fn exact_pulses(duration_s: f64) -> Vec<f64> {
    let mut out = Vec::new();
    let mut t = 0.0;
    for k in 0.. {
        for _ in 0..30 {
            t -= (theta(t) - k as f64) / speed_hz(t);
        }
        if t > duration_s {
            break;
        }
        out.push(t);
    }
    out
}

/// Shaft-synchronous content: (order, amplitude, phase).
const SYNC: [(f64, f64, f64); 5] = [
    (1.0, 0.5, 0.3),
    (5.0, 0.3, 1.0),
    (23.0, 0.1, -0.5),
    (24.0, 1.0, 0.0),
    (25.0, 0.08, 2.0),
];

fn sync_at(th: f64) -> f64 {
    SYNC.iter()
        .map(|&(o, a, p)| a * (2.0 * PI * o * th + p).cos())
        .sum()
}

fn rel_rms_err(got: &[f64], want: &[f64]) -> f64 {
    let e: f64 = got.iter().zip(want).map(|(g, w)| (g - w).powi(2)).sum();
    let r: f64 = want.iter().map(|w| w * w).sum();
    (e / r).sqrt()
}

#[test]
fn varying_speed_order_tracking_and_tsa_recover_synchronous_part() {
    let dur = 20.0;
    let n = (dur * FS) as usize;
    let t = |i: usize| i as f64 / FS;
    let sync: Vec<f64> = (0..n).map(|i| sync_at(theta(t(i)))).collect();
    // Plus an asynchronous (fixed-frequency) tone: spread over orders 14.4..17.6, averaged out.
    let with_tone: Vec<f64> = sync
        .iter()
        .enumerate()
        .map(|(i, v)| v + 0.5 * (2.0 * PI * 317.0 * t(i)).cos())
        .collect();
    let tach = validate_pulses(&exact_pulses(dur), &TachConfig::default()).unwrap();
    let spr = 256;
    let truth: Vec<f64> = (0..spr).map(|j| sync_at(j as f64 / spr as f64)).collect();
    let mut errs = Vec::new();
    for model in [AngleModel::Cubic, AngleModel::Linear] {
        let cfg = OrderTrackConfig {
            samples_per_rev: spr,
            interpolator: Interpolator::WindowedSinc { half_width: 16 },
            angle_model: model,
        };
        let ang = order_track(&sync, FS, 0.0, &tach, &cfg).unwrap();
        assert!(ang.n_revs() >= 390, "{} revolutions", ang.n_revs());
        errs.push(rel_rms_err(&tsa_of(&ang, None).unwrap().signal, &truth));
        if model == AngleModel::Cubic {
            let ang = order_track(&with_tone, FS, 0.0, &tach, &cfg).unwrap();
            let tsa = tsa_of(&ang, None).unwrap();
            let spec = AmplitudeSpectrum::from_tsa(&tsa.signal, 1).unwrap();
            for &(o, a, _) in &SYNC {
                let got = spec.line_amplitude(o).unwrap();
                assert!((got - a).abs() < 0.01 * a, "order {o}: {got} vs {a}");
            }
        }
    }
    println!(
        "waveform error: cubic {:.2e}, linear {:.2e}",
        errs[0], errs[1]
    );
    // Cubic angle model: waveform within 1 %; the constant-speed-per-rev model is worse.
    assert!(errs[0] < 0.01, "cubic error {}", errs[0]);
    assert!(errs[1] > errs[0], "linear {} vs cubic {}", errs[1], errs[0]);
}

#[test]
fn tsa_attenuates_asynchronous_noise_as_inverse_sqrt_n() {
    let dur = 42.0;
    let n = (dur * FS) as usize;
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    let g = Normal::new(0.0, 1.0).unwrap();
    let x: Vec<f64> = (0..n).map(|_| g.sample(&mut rng)).collect();
    let tach = validate_pulses(&exact_pulses(dur), &TachConfig::default()).unwrap();
    let cfg = OrderTrackConfig {
        samples_per_rev: 256,
        ..OrderTrackConfig::default()
    };
    let ang = order_track(&x, FS, 0.0, &tach, &cfg).unwrap();
    let rms = |v: &[f64]| (v.iter().map(|a| a * a).sum::<f64>() / v.len() as f64).sqrt();
    let sigma = rms(&ang.data);
    for nrev in [16usize, 64, 256, 800] {
        let tsa = tsa_of(&ang, Some(nrev)).unwrap();
        let ratio = rms(&tsa.signal) * (nrev as f64).sqrt() / sigma;
        // rms of 256 averaged samples: ±~10 % sampling spread (one TSA), tolerance 20 %.
        assert!((ratio - 1.0).abs() < 0.2, "N = {nrev}: rms·√N/σ = {ratio}");
    }
}

#[test]
fn tacholess_route_gives_indicators() {
    // Constant speed 29.7 Hz, 32-tooth pinion on an 80-tooth wheel; the speed is estimated,
    // pulses synthesised. The mesh carries sidebands of both shafts (the comb looks for both).
    let (fs, dur, z, f_shaft) = (12_800.0, 8.0, 32usize, 29.7);
    let n = (fs * dur) as usize;
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let g = Normal::new(0.0, 1.0).unwrap();
    let x: Vec<f64> = (0..n)
        .map(|i| {
            let th = f_shaft * i as f64 / fs;
            let zf = z as f64;
            (2.0 * PI * zf * th).cos()
                + 0.4 * (2.0 * PI * 2.0 * zf * th).cos()
                + 0.1 * (2.0 * PI * (zf - 1.0) * th).cos()
                + 0.1 * (2.0 * PI * (zf + 1.0) * th).cos()
                + 0.2 * (2.0 * PI * 3.0 * zf * th).cos()
                + 0.08 * (2.0 * PI * (zf - 0.4) * th).cos()
                + 0.08 * (2.0 * PI * (zf + 0.4) * th).cos()
                + 0.05 * (2.0 * PI * (2.0 * zf - 1.0) * th).cos()
                + 0.05 * (2.0 * PI * (2.0 * zf + 1.0) * th).cos()
                + 0.05 * g.sample(&mut rng)
        })
        .collect();
    let est = estimate_stage_speed(&x, fs, z, 80, None, &DrivetrainSpeedConfig::default()).unwrap();
    assert!((est.shaft_hz - f_shaft).abs() / f_shaft < 2e-4, "{est:?}");
    let pulses = synthetic_pulses(est.shaft_hz, 0.0, dur).unwrap();
    let tach = validate_pulses(&pulses, &TachConfig::default()).unwrap();
    let ang = order_track(&x, fs, 0.0, &tach, &OrderTrackConfig::default()).unwrap();
    let tsa = tsa_of(&ang, None).unwrap();
    let gear = GearOrders {
        teeth: z,
        shaft_harmonics: 3,
        mesh_harmonics: None,
        revs_per_block: 1,
    };
    let ind = compute_indicators(&tsa.signal, &gear, &mut IndicatorEnsembles::default()).unwrap();
    // Sidebands 0.1 each around a unit carrier: SI = 0.1, SER ≈ 0.2 (plus small noise lines).
    assert!((ind.si - 0.1).abs() < 0.005, "{ind:?}");
    assert!((ind.ser - 0.2).abs() < 0.02, "{ind:?}");
}
