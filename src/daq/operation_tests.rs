//! Varying operation through the DAQ: a constant profile is the constant-speed model bit for
//! bit, a slow ramp follows the quasi-static solution, and the tach follows the shaft angle.

use super::channel::Channel;
use super::config::SensorConfig;
use super::stream::{acquire, acquire_with_operation};
use crate::model::{
    Config, DefectChange, DefectGear, GearModel, OperatingProfile, OperatingRow, Operation,
};

fn row(t_s: f64, pinion_rpm: f64, pinion_torque_nm: f64) -> OperatingRow {
    OperatingRow {
        t_s,
        pinion_rpm,
        pinion_torque_nm,
    }
}

fn model_at(rpm: f64, torque_nm: f64) -> GearModel {
    let c = Config::paper()
        .with_overrides(&[
            &format!("operating.pinion_rpm={rpm}"),
            &format!("load.pinion_torque_nm={torque_nm}"),
        ])
        .unwrap();
    GearModel::new(&c).unwrap()
}

fn sensor() -> SensorConfig {
    SensorConfig {
        channels: vec!["acc_pinion_x_mps2".into(), "dte_m".into()],
        snr_db: Some(20.0),
        seed: 3,
        ..SensorConfig::default()
    }
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

fn rms_about_mean(x: &[f64]) -> f64 {
    let m = mean(x);
    (x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len() as f64).sqrt()
}

#[test]
fn a_constant_profile_is_the_constant_speed_model_bit_for_bit() {
    let model = model_at(1015.0, 5000.0);
    let plain = acquire(&model, 0.5, &sensor()).unwrap();
    let operation = Operation {
        profile: Some(
            OperatingProfile::new(vec![row(0.0, 1015.0, 5000.0), row(3.0, 1015.0, 5000.0)])
                .unwrap(),
        ),
        defect_changes: vec![],
    };
    let profiled = acquire_with_operation(&model, 0.5, &sensor(), &operation).unwrap();
    assert_eq!(plain.signals.t0_s, profiled.signals.t0_s);
    assert_eq!(plain.signals, profiled.signals);
    assert_eq!(plain.pinion_tach_s, profiled.pinion_tach_s);
    assert_eq!(plain.wheel_tach_s, profiled.wheel_tach_s);
}

#[test]
fn a_defect_change_leaves_the_signal_before_it_and_settles_on_the_defective_model_after() {
    let healthy = model_at(1015.0, 5000.0);
    let mut c = healthy.config.clone();
    c.defect.gear = DefectGear::Pinion;
    c.defect.severity = 0.5;
    let defective = GearModel::new(&c).unwrap();
    let operation = Operation {
        profile: None,
        defect_changes: vec![DefectChange {
            at_s: 0.1,
            gear: DefectGear::Pinion,
            severity: 0.5,
        }],
    };
    // A fixed noise level: an SNR would be calibrated over the first wheel turn, across the
    // onset.
    let sensor = SensorConfig {
        snr_db: None,
        noise_rms: Some(vec![10.0, 1e-7]),
        ..sensor()
    };
    let changed = acquire_with_operation(&healthy, 0.8, &sensor, &operation).unwrap();
    let plain = acquire(&healthy, 0.8, &sensor).unwrap();
    let direct = acquire(&defective, 0.8, &sensor).unwrap();
    let fs = changed.signals.fs_hz;
    // The anti-alias filter reaches 1024 model steps (≈ 5 ms) either side of a sample.
    let k = (0.1 * fs) as usize - 256;
    assert_eq!(
        changed.signals.samples(0)[..k],
        plain.signals.samples(0)[..k]
    );
    assert_ne!(
        changed.signals.samples(0)[k + 512..],
        plain.signals.samples(0)[k + 512..]
    );
    // Same shaft angles, same noise draws: once the onset's transient has died away the
    // record is the defective model's steady state.
    let tail = (0.6 * fs) as usize;
    let scale = rms_about_mean(&direct.signals.samples(0)[tail..]);
    let worst = changed.signals.samples(0)[tail..]
        .iter()
        .zip(&direct.signals.samples(0)[tail..])
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "0.5 s after the onset: max difference {:.2e} of the RMS",
        worst / scale
    );
    assert!(worst < 1e-3 * scale, "{worst} vs RMS {scale}");
}

/// A slow ramp (1000 → 1100 rpm and 4500 → 7700 N·m over 20 s) against the constant-speed
/// model at the ramp's speed and torque of each instant: the static DTE (torque) and the
/// vibration level (speed and torque) agree, the tach follows the shaft angle.
#[test]
fn a_slow_ramp_follows_the_quasi_static_solution_and_the_tach_the_shaft() {
    let ramp =
        OperatingProfile::new(vec![row(0.0, 1000.0, 4500.0), row(20.0, 1100.0, 7700.0)]).unwrap();
    let model = model_at(1000.0, 4500.0);
    let clean = SensorConfig {
        snr_db: None,
        ..sensor()
    };
    let operation = Operation {
        profile: Some(ramp.clone()),
        defect_changes: vec![],
    };
    let rec = acquire_with_operation(&model, 20.0, &clean, &operation).unwrap();
    let fs = rec.signals.fs_hz;
    for t_mid in [4.0, 10.0, 16.0] {
        let at = ramp.at(t_mid);
        let constant = model_at(at.pinion_rpm, at.pinion_torque_nm);
        let reference = acquire(&constant, 0.5, &clean).unwrap();
        let (a, b) = (
            ((t_mid - 0.25) * fs) as usize,
            ((t_mid + 0.25) * fs) as usize,
        );
        let dte = &rec.channel(Channel::Dte).unwrap()[a..b];
        let acc = &rec.channel(Channel::AccPinionX).unwrap()[a..b];
        let dte_ref = reference.channel(Channel::Dte).unwrap();
        let acc_ref = reference.channel(Channel::AccPinionX).unwrap();
        let dte_rel = (mean(dte) - mean(dte_ref)).abs() / mean(dte_ref).abs();
        let acc_rel =
            (rms_about_mean(acc) - rms_about_mean(acc_ref)).abs() / rms_about_mean(acc_ref);
        eprintln!(
            "t = {t_mid} s ({:.1} rpm, {:.0} N·m): mean DTE rel. diff {dte_rel:.2e}, \
             acceleration RMS rel. diff {acc_rel:.2e}",
            at.pinion_rpm, at.pinion_torque_nm
        );
        assert!(dte_rel < 2e-3, "mean DTE {dte_rel}");
        assert!(acc_rel < 0.03, "acceleration RMS {acc_rel}");
    }
    // Each pinion revolution takes 60 / n(t) at the revolution's mid-time (n linear in t, so
    // exact to second order: Δt = 60/n̄ (1 + O((Δn/n)²))).
    let pulses = &rec.pinion_tach_s;
    assert!(pulses.len() > 300);
    for w in pulses.windows(2) {
        let mid = 0.5 * (w[0] + w[1]) - rec.signals.t0_s;
        let expected = 60.0 / ramp.at(mid).pinion_rpm;
        assert!(
            ((w[1] - w[0]) - expected).abs() < 1e-6 * expected,
            "revolution at {mid} s: {} s vs {expected} s",
            w[1] - w[0]
        );
    }
}

#[test]
fn extending_a_live_warp_leaves_its_past_alone() {
    use super::warp::{FollowError, ProfileWarp};
    let start = OperatingProfile::constant(1000.0, 5000.0);
    let mut warp = ProfileWarp::new(start, 1000.0, 0.3).with_amplitude_bound(0.2);
    // The past the warp keeps: the last second before the horizon.
    let probes: Vec<f64> = (0..400).map(|k| -0.5 + 0.01 * k as f64).collect();
    let mut horizon = 0.2;
    for (k, rpm) in [1010.0, 1040.0, 990.0, 1150.0, 1150.0, 880.0]
        .iter()
        .enumerate()
    {
        let before: Vec<_> = probes
            .iter()
            .filter(|t| **t < horizon && **t >= horizon - 1.0)
            .map(|t| (warp.model_time(*t), warp.operating_at(*t)))
            .collect();
        let t_row = 0.1 * k as f64 + 0.25;
        let torque = 5000.0 + 100.0 * k as f64;
        warp.extend(t_row, *rpm, torque, horizon, 1.0).unwrap();
        let after: Vec<_> = probes
            .iter()
            .filter(|t| **t < horizon && **t >= horizon - 1.0)
            .map(|t| (warp.model_time(*t), warp.operating_at(*t)))
            .collect();
        assert_eq!(before, after, "point {k}: the past moved");
        // The point is reached at its row (or at the horizon, whichever is later) and held.
        let reached = (0.3 + t_row).max(horizon) + 1e-9;
        let (ratio, t) = warp.operating_at(reached + 0.05);
        assert!(
            (ratio - rpm / 1000.0).abs() < 1e-12 && t == torque,
            "{ratio} {t}"
        );
        // u is continuous and increasing, and its inverse is exact.
        let mut last = warp.model_time(horizon - 0.1);
        for j in 1..2000 {
            let t = horizon - 0.1 + 1e-3 * j as f64;
            let u = warp.model_time(t);
            assert!(
                u > last && u - last < 1.25e-3,
                "t = {t}: u jumps {last} → {u}"
            );
            assert!((warp.physical_time(u) - t).abs() < 1e-12, "t = {t}");
            last = u;
        }
        // The model's stepping lookup agrees with the physical-time one.
        let mut hint = 0;
        for j in 0..3000 {
            let u = warp.model_time(horizon - 1.0) + 1e-3 * j as f64;
            let (r, t) = warp.operating_at_model_time(u, &mut hint);
            let (r_t, t_t) = warp.operating_at(warp.physical_time(u));
            assert!((r - r_t).abs() < 1e-12 && (t - t_t).abs() < 1e-9, "u = {u}");
        }
        horizon += 0.25;
    }
    assert_eq!(
        warp.extend(2.0, 1300.0, 5000.0, horizon, 1.0),
        Err(FollowError::OutOfRange {
            pinion_rpm: 1300.0,
            nominal_rpm: 1000.0,
            bound: 0.2
        })
    );
    assert!(matches!(
        warp.extend(2.0, f64::NAN, 5000.0, horizon, 1.0),
        Err(FollowError::Invalid { .. })
    ));
}

#[test]
fn a_live_warp_stays_small_while_it_follows_for_hours() {
    use super::warp::ProfileWarp;
    let mut warp = ProfileWarp::new(OperatingProfile::constant(1000.0, 5000.0), 1000.0, 0.0)
        .with_amplitude_bound(0.2);
    for k in 0..36_000 {
        let t = 0.1 * k as f64;
        let rpm = 1000.0 + 50.0 * (0.01 * (t + 0.05)).sin();
        warp.extend(t + 0.05, rpm, 5000.0, t, 1.0).unwrap();
    }
    // u = ∫ n/n̄ dt, less what holding each point to the horizon (50 ms) lags: about
    // 0.05 s × (r(T) − r(0)) / 2 ≈ 1.2e-3 s.
    let t: f64 = 3600.0;
    let expected_u = t - 50.0 / 1000.0 / 0.01 * ((0.01 * t).cos() - 1.0);
    assert!(
        (warp.model_time(t) - expected_u).abs() < 2e-3,
        "{}",
        warp.model_time(t)
    );
    assert!(warp.piece_count() <= 32, "{} pieces", warp.piece_count());
}

#[test]
fn a_following_stream_runs_the_tach_at_the_speed_it_is_given() {
    use super::stream::SensorStream;
    use crate::model::OperatingSample;
    let mut stream = SensorStream::following(model_at(1000.0, 5000.0), &sensor(), 0.2).unwrap();
    let fs = stream.fs_hz();
    let mut pulses = Vec::new();
    for frame in 0..40 {
        let rpm = if frame < 10 { 1000.0 } else { 1100.0 };
        let middle_s = (frame as f64 + 0.5) * 0.1;
        stream
            .follow(
                middle_s,
                OperatingSample {
                    pinion_rpm: rpm,
                    pinion_torque_nm: 5000.0,
                },
            )
            .unwrap();
        let block = stream.next_block((0.1 * fs) as usize).unwrap();
        pulses.extend(block.pinion_tach_s.iter().map(|t| t - stream.t0_s()));
    }
    let periods: Vec<f64> = pulses.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(periods.len() > 60);
    for (t, p) in pulses.iter().zip(&periods) {
        if *t < 0.9 {
            assert!((p - 0.06).abs() < 1e-9, "at {t}: {p}");
        } else if *t > 1.3 {
            assert!((p - 60.0 / 1100.0).abs() < 1e-9, "at {t}: {p}");
        }
    }
}
