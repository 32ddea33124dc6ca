//! A sensor that goes flat or noisy raises the sensor-fault alarm, and the damage alarms it
//! would corrupt are suppressed (diagnostics.md alarms; ISA-18.2 suppression by design).

mod common;

use std::sync::Arc;

use geartwin::alarm::{AlarmEvent, AlarmState, Location, SensorFault};
use geartwin::rig::{RigAsset, RigSpec};
use geartwin::stream::messages::DiagnosisMessage;
use geartwin::stream::schemas;
use geartwin::twin::asset::AssetPipeline;

/// Runs 30 s of a pinion-40 % rig through a pipeline, `spoil` changing each frame's samples.
fn run(spoil: impl Fn(&mut Vec<f64>, u64)) -> (Vec<DiagnosisMessage>, Vec<AlarmEvent>) {
    let settings = common::twin_settings(5.0);
    let banks = common::banks(&settings);
    let mut p = AssetPipeline::new("wt01", Arc::new(settings), banks);
    let mut rig = RigAsset::new(RigSpec {
        resolution_digits: None,
        ..common::rig_spec("wt01", 21, 30.0, vec![common::pinion_defect(0.4, 0.0)])
    })
    .expect("rig");
    let (mut diagnoses, mut alarms) = (Vec::new(), Vec::new());
    while let Some(mut f) = rig.next_frame().expect("frame") {
        spoil(&mut f.channels[0].samples, f.sequence);
        for e in p.on_frame(&serde_json::to_vec(&f).expect("json")) {
            if e.schema.name == schemas::DIAGNOSIS.name {
                diagnoses.push(serde_json::from_slice(&e.payload).expect("diagnosis"));
            } else if e.schema.name == schemas::ALARM_EVENT.name {
                alarms.push(serde_json::from_slice(&e.payload).expect("alarm"));
            }
        }
    }
    (diagnoses, alarms)
}

fn raised(alarms: &[AlarmEvent]) -> Vec<Location> {
    alarms
        .iter()
        .filter(|e| e.state == AlarmState::Unacknowledged)
        .map(|e| e.location)
        .collect()
}

#[test]
fn a_flat_sensor_raises_the_sensor_alarm_and_suppresses_the_damage_alarms() {
    let (diagnoses, alarms) = run(|s, _| s.iter_mut().for_each(|v| *v = 0.25));
    assert_eq!(diagnoses.len(), 5);
    assert!(
        diagnoses
            .iter()
            .all(|d| d.sensor_fault == Some(SensorFault::Flat)),
        "{diagnoses:?}"
    );
    assert_eq!(raised(&alarms), vec![Location::Sensor], "{alarms:?}");
}

#[test]
fn a_noisy_sensor_raises_the_sensor_alarm_and_the_defect_it_hides_raises_nothing() {
    // Broadband noise 8× the signal's RMS (≈ +18 dB over the healthy twin's prediction).
    let (diagnoses, alarms) = run(|s, seq| {
        let mut state = seq.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        for v in s.iter_mut() {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            *v += 17.5 * 8.0 * 3.46 * u; // uniform with RMS 8 × 17.5 m/s²
        }
    });
    assert!(
        diagnoses
            .iter()
            .all(|d| d.sensor_fault == Some(SensorFault::Noisy)),
        "{:?}",
        diagnoses.iter().map(|d| d.sensor_fault).collect::<Vec<_>>()
    );
    assert_eq!(raised(&alarms), vec![Location::Sensor], "{alarms:?}");
}

#[test]
fn the_same_defect_with_a_good_sensor_raises_the_pinion_alarm() {
    let (diagnoses, alarms) = run(|_, _| {});
    assert!(diagnoses.iter().all(|d| d.sensor_fault.is_none()));
    assert_eq!(raised(&alarms), vec![Location::Pinion], "{alarms:?}");
}
