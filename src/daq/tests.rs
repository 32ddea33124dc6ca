//! Tests of the DAQ model: resampler accuracy, time warp, streaming equals one-shot.

use std::f64::consts::PI;

use super::channel::Channel;
use super::config::SensorConfig;
use super::resampler::{DaqResampler, GridSource, SINC_TAPS_PER_STEP};
use super::stream::{acquire, variance, SensorStream};
use super::warp::{SpeedFluctuation, TimeWarp};
use super::*;
use crate::analysis::spectrum::{amplitude_spectrum, SpectrumOptions};
use crate::model::{Config, GearModel};
/// A pure tone on the model grid (in model time).
struct Tone {
    h: f64,
    f: f64,
}

impl GridSource for Tone {
    fn start_at(&mut self, _first: i64) {}
    fn fill(&mut self, first: i64, buf: &mut [Vec<f64>], n: usize) {
        for (i, v) in buf[0][..n].iter_mut().enumerate() {
            *v = (2.0 * PI * self.f * (first + i as i64) as f64 * self.h).sin();
        }
    }
}

const H: f64 = 60.0 / (1015.0 * 25.0 * 512.0);

/// Max |y_j − sin(2π f u(t_j))| and RMS of y over `chunks` chunks of a tone at `f`.
fn tone_through_resampler(f: f64, warp: TimeWarp, chunks: usize) -> (f64, f64) {
    let t0 = 0.05;
    let mut r = DaqResampler::new(
        Tone { h: H, f },
        1,
        H,
        DEFAULT_FS_HZ,
        t0,
        warp.clone(),
        super::resampler::Filter {
            taps_per_step: SINC_TAPS_PER_STEP,
            min_len: super::resampler::MEASUREMENT_MIN_SINC_LEN,
            phase: super::resampler::FilterPhase::Interpolated,
        },
    )
    .unwrap();
    let (mut max_err, mut sum_sq, mut n) = (0.0f64, 0.0, 0usize);
    for _ in 0..chunks {
        let out = r.next_chunk().unwrap()[0].clone();
        for y in out {
            let t = t0 + n as f64 / DEFAULT_FS_HZ;
            let exact = (2.0 * PI * f * warp.model_time(t)).sin();
            max_err = max_err.max((y - exact).abs());
            sum_sq += y * y;
            n += 1;
        }
    }
    (max_err, (sum_sq / n as f64).sqrt())
}

#[test]
fn pass_band_tone_keeps_amplitude_and_timing() {
    let mut worst = 0.0f64;
    for f in [50.0, 422.916_666, 1000.0, 3000.0, 6000.0, 9000.0, 10_000.0] {
        let (err, _) = tone_through_resampler(f, TimeWarp::Identity, 40);
        eprintln!("pass band {f:>9.3} Hz: max |error| = {err:.3e} of unit amplitude");
        // An amplitude error ε or a timing error δ shows as ε or 2πfδ: 0.5 % covers both.
        assert!(err < 5e-3, "{f} Hz: {err}");
        worst = worst.max(err);
    }
    // Far better than asked: the pass band is flat and the delay compensation exact.
    assert!(worst < 1e-4, "{worst}");
    let (err, _) = tone_through_resampler(10_500.0, TimeWarp::Identity, 40);
    eprintln!("pass band edge 10500 Hz: max |error| = {err:.3e}");
    assert!(err < 1e-3, "10.5 kHz: {err}");
}

#[test]
fn tones_above_the_output_nyquist_are_attenuated_60_db() {
    for f in [
        12_900.0, 13_500.0, 15_000.0, 20_000.0, 25_000.0, 51_200.0, 100_000.0,
    ] {
        let (_, rms) = tone_through_resampler(f, TimeWarp::Identity, 40);
        let att_db = 20.0 * (rms * 2f64.sqrt()).log10();
        eprintln!("stop band {f:>8.0} Hz: {att_db:.1} dB");
        assert!(att_db < -60.0, "{f} Hz: {att_db} dB");
    }
}

#[test]
fn warped_tone_lands_on_the_warped_times() {
    let warp = TimeWarp::Fluctuation(SpeedFluctuation {
        amplitude_fraction: 0.05,
        period_s: 0.2,
    });
    for f in [422.916_666, 2000.0, 8000.0] {
        let (err, _) = tone_through_resampler(f, warp.clone(), 60);
        let timing_ns = err / (2.0 * PI * f) * 1e9;
        eprintln!("warped tone {f:>9.3} Hz: max |error| = {err:.3e} (≈ {timing_ns:.1} ns)");
        // A 5 % fluctuation over 0.2 s (fast): the steered positions stay within 20 ns of
        // u(t) (a 1/230 of a model step).
        assert!(timing_ns < 20.0, "{f} Hz: {err}");
    }
}

fn paper_model(overrides: &[&str]) -> GearModel {
    GearModel::new(&Config::paper().with_overrides(overrides).unwrap()).unwrap()
}

/// Exact DFT amplitude 2|X_k|/N at bin k.
fn dft_amplitude(x: &[f64], k: usize) -> f64 {
    let n = x.len() as f64;
    let (mut re, mut im) = (0.0, 0.0);
    for (i, v) in x.iter().enumerate() {
        let ph = 2.0 * PI * (k as f64) * (i as f64) / n;
        re += v * ph.cos();
        im -= v * ph.sin();
    }
    2.0 * (re * re + im * im).sqrt() / n
}

#[test]
fn pinion_acceleration_peaks_at_mesh_harmonics_with_the_model_amplitude() {
    let model = paper_model(&[]);
    let fm = model.derived.speeds.mesh_hz;
    assert!((fm - 422.92).abs() < 0.01);
    let n = 1 << 16;
    let rec = acquire(&model, n as f64 / DEFAULT_FS_HZ, &SensorConfig::default()).unwrap();
    assert_eq!(rec.len(), n);
    let x = rec.channel(Channel::AccPinionX).unwrap();
    let spec = amplitude_spectrum(x, rec.signals.fs_hz, &SpectrumOptions::default()).unwrap();
    let df = spec.bin_width();
    // The largest line (above 50 Hz) is a mesh harmonic, and every harmonic's peak is
    // within one bin of h·f_m.
    let (kmax, _) = spec
        .amplitudes
        .iter()
        .enumerate()
        .skip((50.0 / df) as usize)
        .max_by(|a, b| a.1.total_cmp(b.1))
        .unwrap();
    let h_of_max = (kmax as f64 * df / fm).round();
    assert!(
        (kmax as f64 - h_of_max * fm / df).abs() <= 1.0,
        "largest line at {} Hz",
        kmax as f64 * df
    );
    for h in 1..=5 {
        let peak = spec.peak_near(h as f64 * fm, 3).unwrap();
        let expected_bin = h as f64 * fm / df;
        eprintln!(
            "mesh harmonic {h}: peak bin {} (expected {expected_bin:.2}), {:.4} m/s²",
            peak.bin, peak.interpolated_amplitude
        );
        assert!((peak.bin as f64 - expected_bin).abs() <= 1.0);
    }
    // The mesh line's amplitude against an exact DFT of the model output over whole
    // forcing periods (1000 mesh periods) of the same steady state.
    let spm = model.steps_per_mesh();
    let mut x_state = model.initial_state();
    let mut clock = model.clock_at_step(0);
    let transient = u64::from(model.config.sim.transient_mesh_periods) * spm;
    for _ in 0..transient {
        model.step(&mut x_state, &mut clock);
    }
    let periods = 1000;
    let model_rate: Vec<f64> = (0..periods * spm)
        .map(|_| {
            let obs = model.step(&mut x_state, &mut clock);
            model.to_si(&obs).acceleration_mps2[3]
        })
        .collect();
    let exact = dft_amplitude(&model_rate, periods as usize);
    let daq = spec.peak_near(fm, 2).unwrap().interpolated_amplitude;
    let rel = (daq - exact).abs() / exact;
    eprintln!("mesh line: DAQ {daq:.6} m/s², model-rate exact DFT {exact:.6} m/s², rel {rel:.2e}");
    assert!(rel < 0.01, "{daq} vs {exact}");
}

#[test]
fn tach_intervals_are_the_shaft_periods() {
    let model = paper_model(&[]);
    let tm = model.derived.speeds.mesh_period_s;
    let rec = acquire(&model, 2.0, &SensorConfig::default()).unwrap();
    let (p, w) = (25.0 * tm, 100.0 * tm);
    assert!(rec.pinion_tach_s.len() >= 33 && rec.wheel_tach_s.len() >= 8);
    for (pulses, period) in [(&rec.pinion_tach_s, p), (&rec.wheel_tach_s, w)] {
        for d in pulses.windows(2) {
            assert!(
                (d[1] - d[0] - period).abs() < 1e-9,
                "{} vs {period}",
                d[1] - d[0]
            );
        }
        // At the exact revolution instants m·Z·T_m, and inside the record.
        for t in pulses.iter() {
            let m = t / period;
            assert!((m - m.round()).abs() * period < 1e-9);
            assert!(*t >= rec.signals.t0_s && *t < rec.time_s(rec.len()));
        }
    }
    // Samples start at the end of the transient, in model time.
    assert!((rec.signals.t0_s - 600.0 * tm).abs() < 1e-12);
}

#[test]
fn transient_setting_moves_the_first_sample() {
    let model = paper_model(&[]);
    let tm = model.derived.speeds.mesh_period_s;
    let from_start = SensorConfig {
        skip_transient: false,
        channels: vec!["dte_m".into()],
        ..SensorConfig::default()
    };
    let rec = acquire(&model, 0.1, &from_start).unwrap();
    assert_eq!(rec.signals.t0_s, 0.0);
    assert_eq!(rec.pinion_tach_s[0], 0.0, "t = 0 is a revolution start");
    assert_eq!(rec.wheel_tach_s[0], 0.0);
    // Before the model starts the DTE is held at its initial (static) value.
    let static_dte = model.derived.static_dte_m;
    assert!(
        (rec.signals.samples(0)[0] / static_dte - 1.0).abs() < 0.05,
        "{}",
        rec.signals.samples(0)[0]
    );
    let short = SensorConfig {
        transient_mesh_periods: Some(100),
        ..SensorConfig::default()
    };
    let rec = acquire(&model, 0.1, &short).unwrap();
    assert!((rec.signals.t0_s - 100.0 * tm).abs() < 1e-12);
    assert!(rec.signals.samples(0).iter().all(|v| v.is_finite()));
}

#[test]
fn tach_follows_the_speed_fluctuation() {
    let model = paper_model(&[]);
    let (a, tf) = (0.05, 0.4);
    let cfg = SensorConfig {
        speed_fluctuation: Some(SpeedFluctuation {
            amplitude_fraction: a,
            period_s: tf,
        }),
        ..SensorConfig::default()
    };
    let rec = acquire(&model, 2.0, &cfg).unwrap();
    let rpm = 1015.0;
    let mut worst = 0.0f64;
    for d in rec.pinion_tach_s.windows(2) {
        let measured = 60.0 / (d[1] - d[0]);
        let mid = 0.5 * (d[0] + d[1]);
        let expected = rpm * (1.0 + a * (2.0 * PI * mid / tf).sin());
        worst = worst.max((measured / expected - 1.0).abs());
    }
    eprintln!("tach speed vs n̄(1 + a sin): worst relative deviation {worst:.2e}");
    assert!(worst < 0.005, "{worst}");
}

#[test]
fn order_tracking_with_the_tach_removes_the_fluctuation() {
    use crate::analysis::spectrum::AmplitudeSpectrum;
    use crate::diagnostics::order::{order_track, OrderTrackConfig};
    use crate::diagnostics::tach::{validate_pulses, TachConfig};
    use crate::diagnostics::tsa::tsa_of;
    let model = paper_model(&[]);
    let mesh_order_amplitude = |cfg: &SensorConfig| {
        let rec = acquire(&model, 3.0, cfg).unwrap();
        let tach = validate_pulses(&rec.pinion_tach_s, &TachConfig::default()).unwrap();
        let x = rec.channel(Channel::AccPinionX).unwrap();
        let angle = order_track(
            x,
            rec.signals.fs_hz,
            rec.signals.t0_s,
            &tach,
            &OrderTrackConfig::default(),
        )
        .unwrap();
        let tsa = tsa_of(&angle, None).unwrap();
        let spec = AmplitudeSpectrum::from_tsa(&tsa.signal, 1).unwrap();
        (spec.amplitudes[25], rec)
    };
    let (steady, _) = mesh_order_amplitude(&SensorConfig::default());
    let fluct = SensorConfig {
        speed_fluctuation: Some(SpeedFluctuation {
            amplitude_fraction: 0.05,
            period_s: 0.5,
        }),
        ..SensorConfig::default()
    };
    let (tracked, rec) = mesh_order_amplitude(&fluct);
    let fm = model.derived.speeds.mesh_hz;
    let spec = amplitude_spectrum(
        rec.channel(Channel::AccPinionX).unwrap(),
        rec.signals.fs_hz,
        &SpectrumOptions::default(),
    )
    .unwrap();
    let smeared = spec.peak_near(fm, 2).unwrap().interpolated_amplitude;
    eprintln!(
        "mesh order 25: steady {steady:.5}, fluctuating + order tracked {tracked:.5}; \
         plain spectrum at f_m with fluctuation {smeared:.5}"
    );
    assert!(
        (tracked / steady - 1.0).abs() < 0.01,
        "{tracked} vs {steady}"
    );
    assert!(
        smeared < 0.5 * steady,
        "the fluctuation should smear the plain spectrum"
    );
}

#[test]
fn noise_has_the_requested_snr_and_is_reproducible() {
    let model = paper_model(&[]);
    let clean_cfg = SensorConfig {
        channels: vec!["acc_pinion_x_mps2".into(), "transmission_error_m".into()],
        ..SensorConfig::default()
    };
    let duration = 4.0;
    let clean = acquire(&model, duration, &clean_cfg).unwrap();
    for snr_db in [20.0, 0.0] {
        let cfg = SensorConfig {
            snr_db: Some(snr_db),
            seed: 7,
            ..clean_cfg.clone()
        };
        let noisy = acquire(&model, duration, &cfg).unwrap();
        for c in 0..2 {
            let noise: Vec<f64> = noisy
                .signals
                .samples(c)
                .iter()
                .zip(clean.signals.samples(c))
                .map(|(a, b)| a - b)
                .collect();
            let measured = 10.0 * (variance(clean.signals.samples(c)) / variance(&noise)).log10();
            eprintln!(
                "{}: requested SNR {snr_db} dB, measured {measured:.3} dB",
                clean.signals.channels[c].name
            );
            assert!((measured - snr_db).abs() < 0.3, "{measured} vs {snr_db}");
            let mean = noise.iter().sum::<f64>() / noise.len() as f64;
            assert!(mean.abs() < 0.05 * noisy.noise_rms[c]);
        }
        let again = acquire(&model, duration, &cfg).unwrap();
        assert_eq!(again.signals, noisy.signals, "same seed, same samples");
        let other = acquire(&model, duration, &SensorConfig { seed: 8, ..cfg }).unwrap();
        assert_ne!(
            other.signals.samples(0),
            noisy.signals.samples(0),
            "other seed, other noise"
        );
    }
    // Absolute noise RMS.
    let cfg = SensorConfig {
        noise_rms: Some(vec![0.5, 1e-7]),
        seed: 3,
        ..clean_cfg.clone()
    };
    let noisy = acquire(&model, duration, &cfg).unwrap();
    for (c, want) in [0.5, 1e-7].into_iter().enumerate() {
        let noise: Vec<f64> = noisy
            .signals
            .samples(c)
            .iter()
            .zip(clean.signals.samples(c))
            .map(|(a, b)| a - b)
            .collect();
        let rms = variance(&noise).sqrt();
        assert!((rms / want - 1.0).abs() < 0.01, "{rms} vs {want}");
    }
}

#[test]
fn blocks_of_any_size_concatenate_to_the_one_shot_record() {
    let model = paper_model(&[]);
    let cfg = SensorConfig {
        channels: vec![
            "acc_pinion_x_mps2".into(),
            "acc_wheel_z_mps2".into(),
            "dte_m".into(),
        ],
        snr_db: Some(30.0),
        seed: 11,
        speed_fluctuation: Some(SpeedFluctuation {
            amplitude_fraction: 0.03,
            period_s: 0.3,
        }),
        ..SensorConfig::default()
    };
    let total = 20_000;
    let one_shot = acquire(&model, total as f64 / cfg.fs_hz, &cfg).unwrap();
    let mut stream = SensorStream::new(model.clone(), &cfg).unwrap();
    let sizes = [1usize, 7, 256, 1000, 3, 4097, 255, 513];
    let mut signals = one_shot.signals.clone();
    signals.channels.iter_mut().for_each(|c| c.samples.clear());
    let (mut pinion, mut wheel) = (Vec::new(), Vec::new());
    let mut got = 0;
    let mut i = 0;
    while got < total {
        let n = sizes[i % sizes.len()].min(total - got);
        let b = stream.next_block(n).unwrap();
        assert_eq!(b.first_index, got as u64);
        assert_eq!(b.signals.t0_s, one_shot.time_s(got));
        for t in b.pinion_tach_s.iter().chain(&b.wheel_tach_s) {
            assert!(*t >= b.signals.t0_s && *t < b.time_s(n));
        }
        signals.append(&b.signals);
        pinion.extend_from_slice(&b.pinion_tach_s);
        wheel.extend_from_slice(&b.wheel_tach_s);
        got += n;
        i += 1;
    }
    assert_eq!(signals, one_shot.signals, "bit-exact");
    assert_eq!(pinion, one_shot.pinion_tach_s);
    assert_eq!(wheel, one_shot.wheel_tach_s);
}

#[test]
fn bad_settings_are_clear_errors() {
    let model = paper_model(&[]);
    let field_of = |r: Result<SensorRecord, SensorError>| match r {
        Err(SensorError::InvalidSetting { field, .. }) => field.to_string(),
        Err(SensorError::UnknownChannel { name, .. }) => format!("channel {name}"),
        other => panic!("expected an error, got {other:?}"),
    };
    // 1 Hz and below: far more model steps per sample than the filter may span (the
    // filter would need gigabytes), refused before anything is allocated.
    for fs in [0.0, -1.0, f64::NAN, 1.0, 1e-3, 5e-324] {
        let cfg = SensorConfig {
            fs_hz: fs,
            ..SensorConfig::default()
        };
        assert_eq!(field_of(acquire(&model, 0.1, &cfg)), "fs_hz", "{fs}");
    }
    let cfg = SensorConfig {
        channels: vec!["acc_pinion_w_mps2".into()],
        ..SensorConfig::default()
    };
    let err = acquire(&model, 0.1, &cfg).unwrap_err();
    assert!(err.to_string().contains("acc_pinion_w_mps2"), "{err}");
    assert!(
        err.to_string().contains("acc_pinion_x_mps2"),
        "lists the known names: {err}"
    );
    assert_eq!(field_of(Err(err)), "channel acc_pinion_w_mps2");
    let err = acquire(&model, -1.0, &SensorConfig::default()).unwrap_err();
    assert!(err.to_string().contains("duration_s"), "{err}");
    let both = SensorConfig {
        snr_db: Some(10.0),
        noise_rms: Some(vec![1.0]),
        ..SensorConfig::default()
    };
    assert_eq!(field_of(acquire(&model, 0.1, &both)), "noise_rms");
    let wrong_len = SensorConfig {
        noise_rms: Some(vec![1.0, 2.0]),
        ..SensorConfig::default()
    };
    assert_eq!(field_of(acquire(&model, 0.1, &wrong_len)), "noise_rms");
    let fluct = SensorConfig {
        speed_fluctuation: Some(SpeedFluctuation {
            amplitude_fraction: 0.7,
            period_s: 1.0,
        }),
        ..SensorConfig::default()
    };
    assert_eq!(
        field_of(acquire(&model, 0.1, &fluct)),
        "speed_fluctuation.amplitude_fraction"
    );
    let twice = SensorConfig {
        channels: vec!["dte_m".into(), "dte_m".into()],
        ..SensorConfig::default()
    };
    assert_eq!(field_of(acquire(&model, 0.1, &twice)), "channels");
    assert!(acquire(&model, 0.0, &SensorConfig::default())
        .unwrap()
        .is_empty());
}

#[test]
fn channel_names_and_units_round_trip() {
    for c in Channel::ALL {
        assert_eq!(c.name().parse::<Channel>().unwrap(), c);
        assert_eq!(
            c.unit(),
            if c.name().ends_with("_m") {
                "m"
            } else {
                "m/s^2"
            }
        );
    }
    assert_eq!(
        SensorConfig::default().validate().unwrap(),
        vec![Channel::AccPinionX]
    );
}

#[test]
fn channel_lists_are_a_count_of_accelerometers_or_names() {
    assert_eq!(Channel::parse_list("1").unwrap(), vec![Channel::AccPinionX]);
    let eight = Channel::parse_list("8").unwrap();
    assert_eq!(eight.len(), 8);
    let distinct: std::collections::HashSet<_> = eight.iter().collect();
    assert_eq!(distinct.len(), 8);
    assert!(eight.iter().all(|c| c.unit() == "m/s^2"));
    assert_eq!(
        Channel::parse_list("acc_wheel_y_mps2, acc_pinion_xy45_mps2").unwrap(),
        vec![Channel::AccWheelY, Channel::AccPinionXy45]
    );
    for bad in ["0", "9", "acc_pinion_w_mps2"] {
        let e = Channel::parse_list(bad).expect_err(bad).to_string();
        assert!(e.contains(bad) || e.contains("1 to 8"), "{e}");
    }
}

/// The oblique accelerometers read (ẍ + ÿ)/√2 of their housing, sample by sample.
#[test]
fn the_45_degree_accelerometers_combine_x_and_y() {
    let model = paper_model(&[]);
    let cfg = SensorConfig {
        channels: [
            Channel::AccPinionX,
            Channel::AccPinionY,
            Channel::AccPinionXy45,
            Channel::AccWheelX,
            Channel::AccWheelY,
            Channel::AccWheelXy45,
        ]
        .map(|c| c.name().to_string())
        .to_vec(),
        ..SensorConfig::default()
    };
    let record = acquire(&model, 0.05, &cfg).unwrap();
    let s: Vec<&[f64]> = (0..6).map(|i| record.signals.samples(i)).collect();
    let peak = s[2].iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let r2 = std::f64::consts::FRAC_1_SQRT_2;
    for (x, y, xy) in [(0, 1, 2), (3, 4, 5)] {
        for ((a, b), c) in s[x].iter().zip(s[y]).zip(s[xy]) {
            assert!((c - (a + b) * r2).abs() <= 1e-12 * peak);
        }
    }
}

#[test]
fn speed_fluctuation_warp_inverts() {
    let f = SpeedFluctuation {
        amplitude_fraction: 0.1,
        period_s: 0.7,
    };
    for t in [0.0, 0.01, 0.3, 1.234, 10.0] {
        let u = f.model_time(t);
        assert!((f.physical_time(u) - t).abs() < 1e-12);
        // u' = speed factor.
        let d = 1e-6;
        let du = (f.model_time(t + d) - f.model_time(t - d)) / (2.0 * d);
        assert!((du - f.speed_factor(t)).abs() < 1e-8);
    }
}

/// DAQ samples generated per second of one core (run with `--ignored --nocapture`).
#[test]
#[ignore]
fn throughput() {
    let model = paper_model(&[]);
    for channels in [
        vec![DEFAULT_CHANNEL.to_string()],
        Channel::ALL.map(|c| c.name().to_string()).to_vec(),
    ] {
        let cfg = SensorConfig {
            channels,
            snr_db: Some(20.0),
            ..SensorConfig::default()
        };
        let mut stream = SensorStream::new(model.clone(), &cfg).unwrap();
        let n = 25_600 * 10;
        let start = std::time::Instant::now();
        let mut block = SensorBlock::default();
        for _ in 0..n / 2560 {
            stream.next_block_into(2560, &mut block).unwrap();
        }
        let s = start.elapsed().as_secs_f64();
        eprintln!(
            "{} channel(s): {:.0} DAQ samples/s ({:.2}x real time at 25.6 kHz)",
            cfg.channels.len(),
            n as f64 / s,
            n as f64 / s / 25_600.0
        );
    }
}
