//! Simulated accuracy of the model-based layer (issue: "Simulated accuracy"): rig signals at
//! operating points and severities that are not on the bank's grid, both gears, SNR 20 dB, noise
//! seeds the bank never saw.

mod common;

use geartwin::model::{Config, DefectGear};
use geartwin::twin::signatures::{evaluate, SignatureSetup};

#[test]
fn location_and_severity_off_the_grid() {
    let setup = SignatureSetup::default();
    let cases = evaluate(
        &Config::paper(),
        &[1100.0, 1800.0],
        &[0.15, 0.33, 0.55],
        &[7001, 7002],
        &setup,
        &|| {},
    )
    .expect("the study runs");
    assert_eq!(cases.len(), 2 * (2 + 6));
    for c in &cases {
        eprintln!(
            "{:>6} rpm  true {:>6} S={:.2}  →  {:>6} S={:.3} [{:.3}, {:.3}] χ²={:.1}{}",
            c.pinion_rpm,
            c.true_location.as_str(),
            c.true_severity,
            c.estimate.location.as_str(),
            c.estimate.severity,
            c.estimate.severity_low,
            c.estimate.severity_high,
            c.estimate.distance_chi2,
            if c.estimate.outside_bank {
                " outside"
            } else {
                ""
            }
        );
    }
    for c in &cases {
        if c.true_location == DefectGear::None {
            assert_eq!(
                c.estimate.location,
                DefectGear::None,
                "healthy flagged: {c:?}"
            );
            continue;
        }
        if c.true_severity >= 0.2 {
            assert_eq!(c.estimate.location, c.true_location, "location: {c:?}");
        }
        if c.estimate.location == c.true_location {
            assert!(
                c.severity_error() <= 0.05,
                "severity error {:.3}: {c:?}",
                c.severity_error()
            );
        }
        assert!(!c.estimate.outside_bank, "{c:?}");
    }
}

// ---- varying operation (issue 11) -------------------------------------------------------------

mod turbulence {
    use std::sync::Arc;

    use geartwin::alarm::{AlarmEvent, AlarmState, Location};
    use geartwin::model::{Config, DefectGear, OperatingProfile, OperatingRow};
    use geartwin::rig::{DefectEvent, RigAsset, RigSpec};
    use geartwin::stream::messages::DiagnosisMessage;
    use geartwin::stream::schemas;
    use geartwin::twin::asset::AssetPipeline;
    use geartwin::twin::bank::BankCache;
    use geartwin::twin::envelope::{EnvelopeBank, EnvelopeSpec};
    use geartwin::twin::settings::{TwinOptions, TwinSettings};
    use rand::{Rng, SeedableRng};

    use super::common;

    const SPEED_RPM: f64 = 1020.0;
    const TORQUE_NM: f64 = 5800.0;

    /// A gusty profile, rows every 0.1 s: the speed an Ornstein–Uhlenbeck process of 1.5 %
    /// standard deviation and 4-s correlation time about 1020 rpm (several per cent within a
    /// 10-s window), the torque on the region-2 law T ∝ n² through it.
    fn gusty(seed: u64, duration_s: f64) -> OperatingProfile {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let (dt, tau, sd): (f64, f64, f64) = (0.1, 4.0, 0.015);
        let a = (-dt / tau).exp();
        let b = sd * (1.0 - a * a).sqrt();
        let mut x = 0.0;
        let rows = (0..=(duration_s / dt) as usize)
            .map(|k| {
                let z: f64 = rng.sample(rand_distr::StandardNormal);
                x = (a * x + b * z).clamp(-0.04, 0.04);
                let n = SPEED_RPM * (1.0 + x);
                OperatingRow {
                    t_s: k as f64 * dt,
                    pinion_rpm: n,
                    pinion_torque_nm: TORQUE_NM * (n / SPEED_RPM).powi(2),
                }
            })
            .collect();
        OperatingProfile::new(rows).expect("profile")
    }

    /// The envelope 975–1065 rpm × 5300–6300 N·m (3 × 2 banks, no refinement: the
    /// interpolation's own error is counted), built once per test build.
    fn settings_with_envelope() -> TwinSettings {
        let dir = common::shared_cache().join("turbulence-3x2");
        let settings = TwinSettings::new(TwinOptions {
            hop_s: 5.0,
            cache_dir: dir.clone(),
            ..TwinOptions::default()
        })
        .expect("settings");
        let base = Config::paper();
        let cache = BankCache::new(settings.signatures().clone(), dir.clone());
        if cache.envelopes(&base).is_empty() {
            let mut spec = EnvelopeSpec::new((975.0, 1065.0), (5300.0, 6300.0));
            spec.max_speed_step_rpm = 45.0;
            spec.torque_levels = 2;
            spec.max_points = 6;
            let env =
                EnvelopeBank::build(&base, settings.signatures(), &spec, &|| {}).expect("envelope");
            eprintln!("envelope: {} banks in {:.0} s", env.points(), env.build_s);
            env.store(&dir).expect("store");
        }
        settings
    }

    fn run(
        profile: OperatingProfile,
        defects: Vec<DefectEvent>,
        duration_s: f64,
    ) -> (Vec<DiagnosisMessage>, Vec<AlarmEvent>) {
        let settings = settings_with_envelope();
        let banks = common::banks(&settings);
        let mut p = AssetPipeline::new("wt01", Arc::new(settings), banks);
        let mut rig = RigAsset::new(RigSpec {
            profile,
            ..common::rig_spec("wt01", 5, duration_s, defects)
        })
        .expect("rig");
        let (mut diagnoses, mut alarms) = (Vec::new(), Vec::new());
        while let Some(f) = rig.next_frame().expect("frame") {
            for e in p.on_frame(&serde_json::to_vec(&f).expect("json")) {
                if e.schema.name == schemas::DIAGNOSIS.name {
                    let d: DiagnosisMessage = serde_json::from_slice(&e.payload).expect("d");
                    eprintln!(
                        "t = {:>5.0} s  {:>7.1} rpm {:>6.0} N·m  {:?} {:?}",
                        d.time_ns as f64 * 1e-9,
                        d.operating_point.pinion_rpm.unwrap_or(0.0),
                        d.operating_point.pinion_torque_nm.unwrap_or(0.0),
                        d.verdict,
                        d.defect.as_ref().map(|e| (
                            e.location,
                            e.severity,
                            e.distance_chi2,
                            e.outside_bank
                        ))
                    );
                    diagnoses.push(d);
                } else if e.schema.name == schemas::ALARM_EVENT.name {
                    alarms.push(serde_json::from_slice(&e.payload).expect("alarm"));
                }
            }
        }
        (diagnoses, alarms)
    }

    fn raised(alarms: &[AlarmEvent]) -> Vec<(Location, u64)> {
        alarms
            .iter()
            .filter(|e| e.state == AlarmState::Unacknowledged)
            .map(|e| (e.location.clone(), e.time_ns))
            .collect()
    }

    #[test]
    fn a_defect_appearing_in_gusts_is_alarmed_after_its_onset_only_and_sized() {
        let onset_s = 60.0;
        let (diagnoses, alarms) = run(
            gusty(11, 120.0),
            vec![DefectEvent {
                gear: DefectGear::Pinion,
                severity: 0.4,
                at_s: onset_s,
            }],
            120.0,
        );
        assert!(diagnoses.iter().all(|d| !d.model_pending));
        let raised = raised(&alarms);
        assert!(
            raised.iter().all(|(_, t)| *t as f64 * 1e-9 > onset_s),
            "alarm before the onset: {raised:?}"
        );
        assert!(
            raised.iter().any(|(l, _)| *l == Location::Pinion),
            "no pinion alarm: {raised:?}"
        );
        assert!(
            raised.iter().all(|(l, _)| *l == Location::Pinion),
            "{raised:?}"
        );
        // Settled: windows wholly after the onset.
        let settled: Vec<f64> = diagnoses
            .iter()
            .filter(|d| d.window_start_ns as f64 * 1e-9 >= onset_s + 1.0)
            .filter_map(|d| d.defect.as_ref())
            .map(|e| {
                assert_eq!(e.location, DefectGear::Pinion);
                e.severity
            })
            .collect();
        assert!(settled.len() >= 8);
        for s in &settled {
            assert!((s - 0.4).abs() <= 0.1, "severity {s} in {settled:?}");
        }
    }

    #[test]
    fn ten_minutes_of_healthy_gusts_raise_no_alarm() {
        let (diagnoses, alarms) = run(gusty(12, 600.0), vec![], 600.0);
        assert!(diagnoses.len() >= 110);
        assert_eq!(raised(&alarms), vec![], "{alarms:?}");
        // Gusts are not damage: every matched window reads below the alert limit. A window
        // whose gust the bank cannot follow reads `unknown` (outside the bank, no alarm); at
        // most one in fifty may (1 of 119 here, at a fast gust).
        let mut outside = 0;
        for d in &diagnoses {
            let e = d.defect.as_ref().expect("a model-based estimate");
            if e.outside_bank {
                outside += 1;
            } else {
                assert!(e.severity < 0.2, "window {}: {e:?}", d.window_index);
            }
        }
        assert!(
            outside * 50 <= diagnoses.len(),
            "{outside} of {} outside",
            diagnoses.len()
        );
    }
}
