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
        .clone()
        .expect("the rig states its operating point");
    assert_eq!(
        (frames[0].stated_pinion_rpm(), frames[0].stated_torque_nm()),
        (Some(1015.0), Some(234.0))
    );
    assert_eq!(frames[0].schema_version, 2, "the rig publishes version 2");
    assert_eq!(op.speed_shaft.as_deref(), Some("pinion"));
    let a = geartwin::twin::assembly::assemble(&frames, None, &[]).unwrap();
    assert_eq!(a.load_nm, Some(234.0));
    assert_eq!(
        a.signals.names().collect::<Vec<_>>(),
        [&frames[0].channels[0].name]
    );
    // Both channels at once: one multichannel record, each channel its frames' samples in order.
    let names: Vec<String> = frames[0].channels.iter().map(|c| c.name.clone()).collect();
    let both = geartwin::twin::assembly::assemble(&frames, None, &names).unwrap();
    assert_eq!(both.signals.check(), Ok(frames.len() * 25_600));
    for (k, name) in names.iter().enumerate() {
        let joined: Vec<f64> = frames
            .iter()
            .flat_map(|f| f.channels[k].samples.iter().copied())
            .collect();
        assert_eq!(both.signals.channel(name), Some(joined.as_slice()));
    }
    for (i, f) in frames.iter().enumerate() {
        assert_eq!(f.sequence, i as u64);
        assert_eq!(f.sample_rate_hz, 25_600.0);
        assert_eq!(f.channels.len(), 2);
        assert_eq!(f.channels[0].samples.len(), 25_600);
        // 1015 rpm: 16.92 pinion revolutions per second, one pulse each.
        let pinion = f.once_per_rev_pulses_ns("pinion");
        assert!((16..=17).contains(&pinion.len()));
        let next = f.start_time_ns + 1_000_000_000;
        assert!(pinion.iter().all(|t| *t >= f.start_time_ns && *t < next));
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
    assert_eq!(d["channels"], serde_json::json!(["acc_wheel_y_mps2"]));

    // Both channels of the frames, diagnosed together as one record.
    let mut args = vec!["diagnose", file.to_str().unwrap()];
    for n in &names {
        args.extend(["--column", n.as_str()]);
    }
    args.push("--json");
    let out = geartwin(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let d: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(d["channels"], serde_json::json!(names));
    assert!((d["shaft_hz"].as_f64().unwrap() - 1015.0 / 60.0).abs() < 1e-3);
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
    let a = assemble(&frames, None, &[]).unwrap();
    let text = a.problems.join("\n");
    let bad = format!(
        "frame 3: channel `{}` sample 10 is not finite",
        frames[4].channels[0].name
    );
    assert!(text.contains("frame 1: sequence repeated"), "{text}");
    assert!(text.contains(&bad), "{text}");
    assert!(text.contains("frame 4: does not follow frame 2"), "{text}");
    assert_eq!(a.frames_used, 3, "frames 0, 1, 2 form the longest run");
    assert_eq!(a.signals.len(), 3 * 25_600);
    let err = assemble(&frames, Some("nope"), &[]).unwrap_err();
    assert!(err.to_string().contains("gearbox-1"), "{err}");
}

/// Rig frames of `asset`, written to `file`: the first `json` of them as JSON, the rest as
/// protobuf (one topic, two channels).
fn write_mixed(file: &std::path::Path, asset: &str, n_s: f64, json: usize) -> Vec<VibrationFrame> {
    use geartwin::record::mcap_file::McapRecorder;
    use geartwin::stream::schemas::FrameEncoding;
    let mut rig = common::rig(asset, 3, n_s, vec![]);
    let mut frames: Vec<VibrationFrame> =
        std::iter::from_fn(|| rig.next_frame().expect("frame")).collect();
    // The rig speaks version 2; the last frame comes from a version-1 publisher, so both
    // versions cross each encoding's reader.
    if let Some(last) = frames.last_mut() {
        *last = common::as_version_1(last);
    }
    let mut rec = McapRecorder::create(file).unwrap();
    for (i, f) in frames.iter().enumerate() {
        let encoding = if i < json {
            FrameEncoding::Json
        } else {
            FrameEncoding::Protobuf
        };
        rec.write_frame_encoded(f, encoding).unwrap();
    }
    rec.finish().unwrap();
    frames
}

#[test]
fn protobuf_frames_read_back_with_their_descriptor_set() {
    use geartwin::stream::protobuf::{file_descriptor_set, ProtoVibrationFrame};
    use prost::Message;
    let dir = temp_dir("protobuf");
    let file = dir.join("mixed.mcap");
    let frames = write_mixed(&file, "wt-pb", 1.0, 3);
    assert_eq!(frames.len(), 10);

    // The mcap crate: JSON frames with the JSON Schema, protobuf frames with the
    // FileDescriptorSet of geartwin.VibrationFrame; prost decodes them to the frames written.
    let bytes = std::fs::read(&file).unwrap();
    let mut read = Vec::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        assert_eq!(message.channel.topic, "geartwin/wt-pb/vibration");
        let schema = message.channel.schema.as_ref().expect("a schema");
        let frame: VibrationFrame = match message.channel.message_encoding.as_str() {
            "json" => {
                assert_eq!(
                    (schema.name.as_str(), schema.encoding.as_str()),
                    ("VibrationFrame", "jsonschema")
                );
                serde_json::from_slice(&message.data).unwrap()
            }
            "protobuf" => {
                assert_eq!(
                    (schema.name.as_str(), schema.encoding.as_str()),
                    ("geartwin.VibrationFrame", "protobuf")
                );
                assert_eq!(&schema.data[..], file_descriptor_set());
                let set = prost_types::FileDescriptorSet::decode(&schema.data[..]).unwrap();
                assert_eq!(set.file[0].message_type[0].name(), "VibrationFrame");
                ProtoVibrationFrame::decode(&message.data[..])
                    .unwrap()
                    .into()
            }
            other => panic!("message encoding {other}"),
        };
        assert_eq!(message.log_time, frame.start_time_ns);
        read.push(frame);
    }
    assert_eq!(read, frames);

    // geartwin's own reader: every frame, both encodings, counted as VibrationFrame.
    let reading = geartwin::record::reader::read_frames(&file).unwrap();
    assert!(reading.problems.is_empty(), "{:?}", reading.problems);
    assert_eq!(reading.frames, frames);
    let recording = geartwin::record::reader::read_recording(&file).unwrap();
    assert!(recording.problems.is_empty(), "{:?}", recording.problems);
    assert_eq!(recording.schema_counts["VibrationFrame"], 10);
    assert_eq!(recording.schema_counts.len(), 1);

    // `inspect` shows both channels under the one schema; `diagnose` reads the frames.
    let out = geartwin(&["inspect", file.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("VibrationFrame"), "{text}");
    let out = geartwin(&["diagnose", file.to_str().unwrap(), "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let d: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(d["n_samples"], 10 * 2560);

    // A migrated copy keeps the protobuf frames as protobuf.
    let migrated = dir.join("migrated.mcap");
    geartwin::record::migrate::migrate_recording(&file, &migrated).unwrap();
    let again = geartwin::record::reader::read_recording(&migrated).unwrap();
    assert!(again.problems.is_empty(), "{:?}", again.problems);
    assert_eq!(
        again
            .channels
            .iter()
            .filter(|c| c.message_encoding == "protobuf")
            .count(),
        1
    );
    assert_eq!(
        geartwin::record::reader::read_frames(&migrated)
            .unwrap()
            .frames,
        frames
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Python reads the protobuf frames of a recording with `mcap-protobuf-support` (the message
/// class built from the FileDescriptorSet in the file) and gets the samples written; protoc
/// (`grpcio-tools`) compiles `schemas/VibrationFrame.proto` to the same descriptors (names,
/// numbers, types, labels, oneofs) as the set geartwin writes.
#[test]
fn python_reads_the_protobuf_frames_and_protoc_agrees_with_the_descriptor() {
    const PACKAGES: [&str; 4] = ["mcap", "mcap-protobuf-support", "protobuf", "grpcio-tools"];
    common::ensure_python_packages(
        "import mcap, mcap_protobuf.decoder, google.protobuf, grpc_tools",
        &PACKAGES,
    );
    let dir = temp_dir("python-protobuf");
    let file = dir.join("mixed.mcap");
    let frames = write_mixed(&file, "wt-py", 1.0, 2);
    let proto = concat!(env!("CARGO_MANIFEST_DIR"), "/schemas/VibrationFrame.proto");
    let v = common::python_json("read_protobuf.py", [file.as_os_str(), proto.as_ref()]);
    assert_eq!(v["json_frames"], 2);
    assert_eq!(v["schema"]["name"], "geartwin.VibrationFrame");
    assert_eq!(v["schema"]["encoding"], "protobuf");
    assert_eq!(v["schema"]["message_encoding"], "protobuf");
    assert_eq!(v["descriptor"]["equal"], true, "{}", v["descriptor"]);
    let vf = &v["descriptor"]["recorded"]["geartwin.VibrationFrame"]["fields"];
    assert_eq!(vf[5][0], "channels");
    assert_eq!(vf[5][3], "LABEL_REPEATED");
    let py = v["frames"].as_array().unwrap();
    assert_eq!(py.len(), frames.len() - 2);
    for (p, f) in py.iter().zip(&frames[2..]) {
        assert_eq!(p["asset"], "wt-py");
        assert_eq!(p["sequence"], f.sequence);
        assert_eq!(p["start_time_ns"], f.start_time_ns);
        assert_eq!(p["log_time"], f.start_time_ns);
        assert_eq!(p["sample_rate_hz"], f.sample_rate_hz);
        let samples: Vec<f64> =
            serde_json::from_value(p["channels"][0]["samples"].clone()).unwrap();
        assert_eq!(samples, f.channels[0].samples, "frame {}", f.sequence);
        assert_eq!(p["channels"][0]["name"], f.channels[0].name.as_str());
        assert_eq!(p["schema_version"], f.schema_version);
        let trains: Vec<serde_json::Value> = f
            .tach_trains()
            .iter()
            .map(|t| {
                serde_json::json!({"shaft": t.shaft, "pulses_per_rev": t.pulses_per_rev,
                    "pulse_times_ns": t.pulse_times_ns})
            })
            .collect();
        assert_eq!(
            p["tachs"],
            serde_json::Value::from(trains),
            "frame {}",
            f.sequence
        );
        let op = f
            .operating_point
            .clone()
            .expect("the rig states its operating point");
        assert_eq!(p["operating_point"], serde_json::to_value(&op).unwrap());
    }
    let versions: Vec<u64> = py
        .iter()
        .filter_map(|p| p["schema_version"].as_u64())
        .collect();
    assert!(
        versions.contains(&1) && versions.contains(&2),
        "{versions:?}"
    );
    // The generic reader counts the protobuf frames and flags nothing.
    let g = common::python_json("read_mcap.py", [&file]);
    assert_eq!(g["per_schema"]["geartwin.VibrationFrame"], frames.len() - 2);
    let _ = std::fs::remove_dir_all(&dir);
}
