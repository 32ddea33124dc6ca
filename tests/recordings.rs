//! The committed recordings (`recordings/`, made by `recordings/make.sh` with the rig and the
//! node as separate processes) replayed through the node's pipeline offline: the diagnoses and
//! alarm events equal the live run's, message for message, and the alarms are the expected ones.

mod common;

use std::path::Path;
use std::sync::Arc;

use geartwin::alarm::{AlarmEvent, AlarmState, Location};
use geartwin::record::migrate::{migrate_recording, strip_producer, upgrade_message};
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
    // The live node's channels (a recording without them is of one channel, the default).
    let channels = match recording
        .metadata
        .iter()
        .find_map(|m| m.entries.get("channels"))
    {
        Some(list) => geartwin::daq::Channel::parse_list(list).expect("recorded channels"),
        None => vec![geartwin::daq::Channel::AccPinionX],
    };
    let settings =
        geartwin::twin::settings::TwinSettings::new(geartwin::twin::settings::TwinOptions {
            channels,
            ..common::twin_settings(hop_s).options().clone()
        })
        .expect("settings");
    let banks = common::banks(&settings);
    let mut twin = OfflineTwin::new(Arc::new(settings), banks);
    let inputs = node_inputs(&recording);
    let mut replayed = Vec::new();
    for m in inputs {
        for e in twin.feed(RecordedInput::from(m)) {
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
        .map(|m| {
            let mut v = serde_json::from_slice(&m.data).expect("json");
            // Recordings older than issue 14 spell the speed source `SpectralMeshComb`.
            upgrade_message(&m.schema_name, &mut v);
            // The live node's name and epoch are not the pipeline's output.
            strip_producer(&mut v);
            v
        })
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
        .map(|e| (e.location.clone(), e.level.as_str()))
        .collect()
}

/// Equal JSON, numbers to 1e-9 relative: the recordings were made before the FFTs moved to
/// realfft (issue 14), whose round-off differs in the last digits; every word, count and
/// structure must still be identical.
fn close(a: &serde_json::Value, b: &serde_json::Value, path: &str) -> bool {
    use serde_json::Value;
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => match (x.as_f64(), y.as_f64()) {
            (Some(x), Some(y)) => {
                let ok = (x - y).abs() <= 1e-9 * x.abs().max(y.abs()) || x == y;
                if !ok {
                    eprintln!("{path}: {x} vs {y}");
                }
                ok
            }
            _ => x == y,
        },
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len()
                && x.iter()
                    .zip(y)
                    .enumerate()
                    .all(|(i, (x, y))| close(x, y, &format!("{path}[{i}]")))
        }
        (Value::Object(x), Value::Object(y)) => {
            x.len() == y.len()
                && x.iter().all(|(k, v)| {
                    y.get(k)
                        .is_some_and(|w| close(v, w, &format!("{path}.{k}")))
                })
        }
        _ => a == b,
    }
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
        ("pinion40-2ch", vec![(Location::Pinion, "alert")]),
    ] {
        let (recorded, replayed, alarms) = replay(name);
        assert_eq!(recorded.len(), replayed.len(), "{name}: message count");
        for (i, (r, p)) in recorded.iter().zip(&replayed).enumerate() {
            assert!(
                close(r, p, "$"),
                "{name}: message {i} differs\n  recorded: {r}\n  replayed: {p}"
            );
        }
        assert_eq!(raised(&alarms), expected, "{name}");
    }
}

const RECORDINGS: [&str; 5] = ["healthy", "wheel40", "pinion40", "pinion60", "pinion40-2ch"];

fn recording_path(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("recordings")
        .join(format!("{name}.mcap"))
}

/// The committed recordings carry today's schemas (migrated by
/// `migrate_the_committed_recordings`), so a Foxglove or Python reader validates them against
/// the words geartwin writes now.
#[test]
fn recordings_carry_the_current_schemas() {
    for name in RECORDINGS {
        let recording = read_recording(&recording_path(name)).expect("read");
        assert!(!recording.schemas.is_empty());
        for s in &recording.schemas {
            let ours = schemas::by_name(&s.name).expect("one of ours");
            assert!(
                s.data == ours.json.as_bytes(),
                "{name}.mcap: schema {} is not schemas/{}.json; run `cargo test --test \
                 recordings -- --ignored migrate_the_committed_recordings`",
                s.name,
                s.name
            );
        }
    }
}

/// Rewrites `recordings/*.mcap` in today's schemas and words (issue 14: the speed source's
/// `SpectralMeshComb`); run by hand after a schema change that re-making the recordings
/// (`recordings/make.sh`) need not follow. Every message keeps its topic, times and bytes
/// unless it needed upgrading.
#[test]
#[ignore = "rewrites the committed recordings"]
fn migrate_the_committed_recordings() {
    for name in RECORDINGS {
        let path = recording_path(name);
        let tmp = path.with_extension("mcap.migrating");
        let _ = std::fs::remove_file(&tmp);
        let before = read_recording(&path).expect("read");
        let m = migrate_recording(&path, &tmp).expect("migrate");
        let after = read_recording(&tmp).expect("read the migrated file");
        assert_eq!(m.messages, before.messages.len() as u64);
        assert_eq!(after.messages.len(), before.messages.len());
        for (a, b) in after.messages.iter().zip(&before.messages) {
            assert_eq!(
                (&a.topic, &a.schema_name, a.log_time_ns, a.publish_time_ns),
                (&b.topic, &b.schema_name, b.log_time_ns, b.publish_time_ns)
            );
        }
        assert_eq!(after.metadata, before.metadata);
        std::fs::rename(&tmp, &path).expect("replace");
        println!("{name}: {m:?}");
    }
}
