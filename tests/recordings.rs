//! The committed recordings (`recordings/`, made by `recordings/make.sh` with the rig and the
//! node as separate processes) replayed through the node's pipeline offline: the diagnoses and
//! alarm events equal the live run's, message for message, and the alarms are the expected ones.

mod common;

use std::path::Path;
use std::sync::Arc;

use geartwin::alarm::{AlarmEvent, AlarmState, Location};
use geartwin::record::reader::read_recording;
use geartwin::stream::schemas;
use geartwin::twin::offline::{node_inputs, OfflineTwin, RecordedInput};

fn replay(
    name: &str,
) -> (
    Vec<serde_json::Value>,
    Vec<serde_json::Value>,
    Vec<AlarmEvent>,
) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("recordings")
        .join(format!("{name}.mcap"));
    let recording = read_recording(&path).expect("recording reads");
    assert!(recording.problems.is_empty(), "{:?}", recording.problems);
    assert!(recording.finished, "{name} was finished on SIGTERM");
    let hop_s: f64 = recording
        .metadata
        .iter()
        .find_map(|m| m.entries.get("hop_s"))
        .and_then(|v| v.parse().ok())
        .expect("hop_s in the metadata");
    let settings = common::twin_settings(hop_s);
    let banks = common::banks(&settings);
    let mut twin = OfflineTwin::new(Arc::new(settings), banks);
    let inputs = node_inputs(&recording);
    let mut replayed = Vec::new();
    for m in inputs {
        for e in twin.feed(RecordedInput {
            topic: &m.topic,
            schema_name: &m.schema_name,
            data: &m.data,
        }) {
            if e.schema.name == schemas::DIAGNOSIS.name
                || e.schema.name == schemas::ALARM_EVENT.name
            {
                replayed
                    .push(serde_json::from_slice::<serde_json::Value>(&e.payload).expect("json"));
            }
        }
    }
    let recorded: Vec<serde_json::Value> = recording
        .messages
        .iter()
        .filter(|m| {
            m.schema_name == schemas::DIAGNOSIS.name || m.schema_name == schemas::ALARM_EVENT.name
        })
        .map(|m| serde_json::from_slice(&m.data).expect("json"))
        .collect();
    let alarms = recording
        .messages
        .iter()
        .filter(|m| m.schema_name == schemas::ALARM_EVENT.name)
        .map(|m| serde_json::from_slice(&m.data).expect("AlarmEvent"))
        .collect();
    (recorded, replayed, alarms)
}

fn raised(alarms: &[AlarmEvent]) -> Vec<(Location, &'static str)> {
    alarms
        .iter()
        .filter(|e| e.state == AlarmState::Unacknowledged)
        .map(|e| (e.location, e.level.as_str()))
        .collect()
}

#[test]
fn replays_equal_the_live_runs_and_raise_the_expected_alarms() {
    for (name, expected) in [
        ("healthy", vec![]),
        ("wheel40", vec![(Location::Wheel, "alert")]),
        ("pinion40", vec![(Location::Pinion, "alert")]),
        (
            "pinion60",
            vec![(Location::Pinion, "alert"), (Location::Pinion, "danger")],
        ),
    ] {
        let (recorded, replayed, alarms) = replay(name);
        assert_eq!(recorded.len(), replayed.len(), "{name}: message count");
        for (i, (r, p)) in recorded.iter().zip(&replayed).enumerate() {
            assert_eq!(r, p, "{name}: message {i} differs");
        }
        assert_eq!(raised(&alarms), expected, "{name}");
    }
}
