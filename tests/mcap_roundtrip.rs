//! MCAP recordings: `acquire` writes VibrationFrame messages that the `mcap` crate reads back
//! with their JSON schema, `diagnose` diagnoses them, and a truncated file yields what it holds.

mod common;
use common::{geartwin, temp_dir};

use geartwin::stream::messages::VibrationFrame;

#[test]
fn acquired_recording_reads_back_and_diagnoses() {
    let dir = temp_dir("roundtrip");
    let file = dir.join("rig.mcap");
    let out = geartwin(&[
        "acquire",
        "--duration-s",
        "3",
        "--channels",
        "acc_pinion_x_mps2,acc_wheel_y_mps2",
        "--asset",
        "wt07-hss",
        "--out",
        file.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    // Read with the mcap crate directly: topic, encodings, schema, and the frames' contents.
    let bytes = std::fs::read(&file).unwrap();
    let mut frames = Vec::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        assert_eq!(message.channel.topic, "geartwin/wt07-hss/vibration");
        assert_eq!(message.channel.message_encoding, "json");
        let schema = message.channel.schema.as_ref().expect("a schema");
        assert_eq!(schema.name, "VibrationFrame");
        assert_eq!(schema.encoding, "jsonschema");
        let schema_json: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
        assert_eq!(schema_json["title"], "VibrationFrame");
        let frame: VibrationFrame = serde_json::from_slice(&message.data).unwrap();
        assert_eq!(message.log_time, frame.start_time_ns);
        frames.push(frame);
    }
    assert_eq!(frames.len(), 3);
    let op = frames[0]
        .operating_point
        .expect("the rig states its operating point");
    assert_eq!(
        (op.pinion_rpm, op.pinion_torque_nm),
        (Some(1015.0), Some(234.0))
    );
    let a = geartwin::twin::assembly::assemble(&frames, None, None).unwrap();
    assert_eq!(a.load_nm, Some(234.0));
    for (i, f) in frames.iter().enumerate() {
        assert_eq!(f.sequence, i as u64);
        assert_eq!(f.sample_rate_hz, 25_600.0);
        assert_eq!(f.channels.len(), 2);
        assert_eq!(f.channels[0].samples.len(), 25_600);
        // 1015 rpm: 16.92 pinion revolutions per second, one pulse each.
        assert!((16..=17).contains(&f.tach.pinion_pulse_times_ns.len()));
        let next = f.start_time_ns + 1_000_000_000;
        assert!(f
            .tach
            .pinion_pulse_times_ns
            .iter()
            .all(|t| *t >= f.start_time_ns && *t < next));
    }

    let out = geartwin(&[
        "diagnose",
        file.to_str().unwrap(),
        "--column",
        "acc_wheel_y_mps2",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let d: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(d["speed_estimated"], false, "the frames carry the tach");
    assert!((d["shaft_hz"].as_f64().unwrap() - 1015.0 / 60.0).abs() < 1e-3);
    assert_eq!(d["n_samples"], 3 * 25_600);
}

#[test]
fn a_truncated_recording_gives_what_it_holds() {
    let dir = temp_dir("truncated");
    let file = dir.join("rig.mcap");
    let out = geartwin(&[
        "acquire",
        "--duration-s",
        "4",
        "--out",
        file.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let bytes = std::fs::read(&file).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 3 / 5]).unwrap();
    let reading = geartwin::record::reader::read_frames(&cut).unwrap();
    assert!(
        !reading.frames.is_empty() && reading.frames.len() < 4,
        "{}",
        reading.frames.len()
    );
    assert!(!reading.problems.is_empty(), "the damage is reported");
    let out = geartwin(&["diagnose", cut.to_str().unwrap(), "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("warning"));
}

#[test]
fn assembly_reports_gaps_repeats_and_bad_samples() {
    use geartwin::twin::assembly::assemble;
    let dir = temp_dir("assembly");
    let file = dir.join("rig.mcap");
    assert!(geartwin(&[
        "acquire",
        "--duration-s",
        "5",
        "--out",
        file.to_str().unwrap()
    ])
    .status
    .success());
    let mut frames = geartwin::record::reader::read_frames(&file).unwrap().frames;
    frames[3].channels[0].samples[10] = f64::NAN;
    let repeated = frames[1].clone();
    frames.insert(2, repeated);
    let a = assemble(&frames, None, None).unwrap();
    let text = a.problems.join("\n");
    assert!(text.contains("frame 1: sequence repeated"), "{text}");
    assert!(text.contains("frame 3: sample 10 is not finite"), "{text}");
    assert!(text.contains("frame 4: does not follow frame 2"), "{text}");
    assert_eq!(a.frames_used, 3, "frames 0, 1, 2 form the longest run");
    assert_eq!(a.samples.len(), 3 * 25_600);
    let err = assemble(&frames, Some("nope"), None).unwrap_err();
    assert!(err.to_string().contains("gearbox-1"), "{err}");
}
