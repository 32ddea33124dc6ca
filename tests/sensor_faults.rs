//! A sensor that goes flat or noisy raises the sensor-fault alarm, and the damage alarms it
//! would corrupt are suppressed (diagnostics.md alarms; ISA-18.2 suppression by design). On a
//! multi-channel asset, a faulted sensor is set aside and the others go on.

mod common;

use std::sync::Arc;

use geartwin::alarm::{AlarmEvent, AlarmState, Location, SensorFault};
use geartwin::daq::Channel;
use geartwin::diagnostics::signatures::combine_estimates;
use geartwin::model::DefectGear;
use geartwin::rig::{RigAsset, RigSpec};
use geartwin::stream::messages::{DiagnosisMessage, TwinState, VibrationFrame};
use geartwin::stream::schemas;
use geartwin::twin::asset::AssetPipeline;
use geartwin::twin::settings::{TwinOptions, TwinSettings};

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
        .map(|e| e.location.clone())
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

/// What a pipeline made of a stream: its diagnoses, alarm events and twin states.
#[derive(Default)]
struct Outputs {
    diagnoses: Vec<DiagnosisMessage>,
    alarms: Vec<AlarmEvent>,
    twin: Vec<TwinState>,
}

impl Outputs {
    fn take(&mut self, emitted: Vec<geartwin::twin::asset::Emitted>) {
        for e in emitted {
            let name = e.schema.name;
            if name == schemas::DIAGNOSIS.name {
                self.diagnoses
                    .push(serde_json::from_slice(&e.payload).expect("diagnosis"));
            } else if name == schemas::ALARM_EVENT.name {
                self.alarms
                    .push(serde_json::from_slice(&e.payload).expect("alarm"));
            } else if name == schemas::TWIN_STATE.name {
                self.twin
                    .push(serde_json::from_slice(&e.payload).expect("twin state"));
            }
        }
    }
}

/// A pipeline of the default settings (windows every 5 s) monitoring `channels`, its banks
/// from the tests' shared cache (one per channel, each built once).
fn pipeline_of(channels: &[Channel]) -> AssetPipeline {
    let settings = TwinSettings::new(TwinOptions {
        channels: channels.to_vec(),
        ..common::twin_settings(5.0).options().clone()
    })
    .expect("settings");
    let banks = common::banks(&settings);
    AssetPipeline::new("wt01", Arc::new(settings), banks)
}

/// 20 s of a pinion-40 % rig sending the two channels `TWO`, each frame changed by `spoil`,
/// into each of `pipelines`.
fn feed(pipelines: &mut [(&mut AssetPipeline, &mut Outputs)], spoil: impl Fn(&mut VibrationFrame)) {
    let mut spec = common::rig_spec("wt01", 31, 20.0, vec![common::pinion_defect(0.4, 0.0)]);
    spec.resolution_digits = None;
    spec.sensor.channels = TWO.iter().map(|c| c.name().to_string()).collect();
    let mut rig = RigAsset::new(spec).expect("rig");
    while let Some(mut f) = rig.next_frame().expect("frame") {
        spoil(&mut f);
        let payload = serde_json::to_vec(&f).expect("json");
        for (p, out) in pipelines.iter_mut() {
            out.take(p.on_frame(&payload));
        }
    }
}

/// The pinion-housing x and the wheel-housing y accelerometers.
const TWO: [Channel; 2] = [Channel::AccPinionX, Channel::AccWheelY];

/// A two-channel asset diagnoses each channel exactly as a one-channel asset of that channel
/// does (its front end, its own bank, its twin prediction, bit for bit; the Poincaré features
/// are the primary channel's only), and its estimate is the combination of the two: a 40 %
/// pinion defect, located and sized.
#[test]
fn each_channel_of_a_multi_channel_asset_is_diagnosed_as_its_own_asset() {
    let (mut both, mut only_x, mut only_y) = (
        pipeline_of(&TWO),
        pipeline_of(&TWO[..1]),
        pipeline_of(&TWO[1..]),
    );
    let (mut b, mut x, mut y) = (Outputs::default(), Outputs::default(), Outputs::default());
    feed(
        &mut [
            (&mut both, &mut b),
            (&mut only_x, &mut x),
            (&mut only_y, &mut y),
        ],
        |_| {},
    );
    assert_eq!(b.diagnoses.len(), 3);
    for (k, d) in b.diagnoses.iter().enumerate() {
        assert_eq!(d.channels.len(), 2);
        for (i, (lane, single)) in d
            .channels
            .iter()
            .zip([&x.diagnoses[k], &y.diagnoses[k]])
            .enumerate()
        {
            assert_eq!(lane.channel, single.channel);
            // The Poincaré features are the primary channel's only; the rest bit for bit.
            let mut alone = single.details.clone();
            if i > 0 {
                let lane_details = lane.details.as_ref().expect("details");
                assert!(
                    lane_details.poincare.is_none(),
                    "window {k} {}",
                    lane.channel
                );
                assert!(alone.as_ref().is_some_and(|a| a.poincare.is_some()));
                if let Some(a) = alone.as_mut() {
                    a.poincare = None;
                }
            }
            assert_eq!(lane.details, alone, "window {k} {}", lane.channel);
            assert_eq!(lane.defect, single.defect, "window {k} {}", lane.channel);
            assert!(lane.combined && lane.sensor_fault.is_none());
            assert!(single.channels.is_empty());
        }
        assert_eq!(d.details, x.diagnoses[k].details);
        let estimates: Vec<_> = d.channels.iter().filter_map(|c| c.defect.clone()).collect();
        assert_eq!(estimates.len(), 2);
        assert_eq!(d.defect, combine_estimates(&estimates));
        let combined = d.defect.clone().expect("an estimate");
        println!(
            "window {k}: {:?} → {:?} S = {:.3}",
            estimates
                .iter()
                .map(|e| (e.location, (e.severity * 1e3).round() / 1e3))
                .collect::<Vec<_>>(),
            combined.location,
            combined.severity
        );
        assert_eq!(combined.location, DefectGear::Pinion);
        assert!((combined.severity - 0.4).abs() < 0.1, "{combined:?}");
    }
    // The twin: one model run predicts both channels as each one-channel twin does.
    assert_eq!(b.twin.len(), x.twin.len());
    for (k, t) in b.twin.iter().enumerate() {
        assert_eq!(t.channels.len(), 2);
        for (lane, single) in t.channels.iter().zip([&x.twin[k], &y.twin[k]]) {
            assert_eq!(lane.channel, single.channel);
            assert_eq!(lane.measured, single.measured);
            assert_eq!(lane.residual, single.residual, "frame {k}");
            assert_eq!(lane.predicted_acc_rms_mps2, single.predicted.acc_rms_mps2);
        }
        assert_eq!(t.predicted, x.twin[k].predicted);
    }
}

/// A flat wheel sensor on a two-channel asset raises the sensor alarm, and the pinion sensor
/// goes on diagnosing: its estimate is the asset's, and the pinion alarms rise.
#[test]
fn one_flat_sensor_of_a_multi_channel_asset_raises_the_sensor_alarm_and_the_other_diagnoses() {
    let mut both = pipeline_of(&TWO);
    let mut out = Outputs::default();
    feed(&mut [(&mut both, &mut out)], |f| {
        f.channels[1].samples.iter_mut().for_each(|v| *v = 0.25);
    });
    assert_eq!(out.diagnoses.len(), 3);
    for d in &out.diagnoses {
        assert_eq!(d.sensor_fault, Some(SensorFault::Flat));
        assert_eq!(d.channels[1].sensor_fault, Some(SensorFault::Flat));
        assert!(!d.channels[1].combined && d.channels[0].combined);
        assert_eq!(d.defect, d.channels[0].defect);
        assert_eq!(d.verdict, d.channels[0].verdict);
    }
    let up = raised(&out.alarms);
    assert!(up.contains(&Location::Sensor), "{up:?}");
    assert!(up.contains(&Location::Pinion), "{up:?}");
    assert!(out.alarms.iter().all(|e| e.state != AlarmState::Suppressed));
}
