//! The node's recorder end to end: what it writes reads back with geartwin's reader, the `mcap`
//! crate's streaming and summary readers and Python's `mcap`; rotation; a file copied or cut
//! after a flush; full disks (a small tmpfs where mounting is allowed, a file-size limit in a
//! child process everywhere); `geartwin inspect` on good, cut and garbage files.

mod common;
use common::{geartwin, temp_dir};

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use geartwin::alarm::{AlarmEvent, AlarmState, Evidence, Level, Location};
use geartwin::record::foxglove::alarm_log;
use geartwin::record::reader::read_recording;
use geartwin::record::recorder::{
    metadata_keys, RecordMessage, RecordTarget, Recorder, RecorderConfig, RecorderStats,
};
use geartwin::stream::messages::{FrameChannel, FrameTach, NodeStatus, VibrationFrame};
use geartwin::stream::schemas::{self, SchemaDef, ALARM_EVENT, FOXGLOVE_LOG, NODE_STATUS};

const T0: u64 = 1_750_000_000_000_000_000;

fn alarm_event(i: u64) -> AlarmEvent {
    let (previous, state) = match i % 3 {
        0 => (AlarmState::Normal, AlarmState::Unacknowledged),
        1 => (AlarmState::Unacknowledged, AlarmState::Acknowledged),
        _ => (AlarmState::Acknowledged, AlarmState::Normal),
    };
    AlarmEvent {
        asset: "wt07-hss".into(),
        location: Location::Wheel,
        component_kind: None,
        level: Level::Alert,
        state,
        previous_state: previous,
        severity: 0.25 + 0.01 * (i % 10) as f64,
        set_limit: 0.2,
        time_ns: T0 + i * 1_000_000,
        reason: format!("event {i}"),
        user: None,
        evidence: Evidence::default(),
        chattering: false,
        flood: false,
        node: Some("twin-1".into()),
        ownership_epoch: Some(1),
    }
}

/// Message `i` of a test stream: frames, alarm events, their log lines and node status in turn.
fn message(i: u64, samples: usize) -> RecordMessage {
    let t = T0 + i * 1_000_000;
    match i % 4 {
        0 => {
            let frame = VibrationFrame {
                schema_version: 1,
                asset: "wt07-hss".into(),
                sequence: i,
                start_time_ns: t,
                sample_rate_hz: 25_600.0,
                channels: vec![FrameChannel {
                    name: "acc_pinion_x_mps2".into(),
                    unit: "m/s^2".into(),
                    samples: (0..samples)
                        .map(|k| ((i * 7919 + k as u64 * 104_729) % 10_007) as f64 * 1e-3)
                        .collect(),
                }],
                tach: Some(FrameTach::default()),
                tachs: Vec::new(),
                operating_point: None,
            };
            RecordMessage::json(
                "geartwin/wt07-hss/vibration",
                schemas::VIBRATION_FRAME,
                &frame,
                t,
            )
            .unwrap()
        }
        1 => {
            RecordMessage::json("geartwin/wt07-hss/alarm", ALARM_EVENT, &alarm_event(i), t).unwrap()
        }
        2 => RecordMessage {
            topic: "geartwin/wt07-hss/log".into(),
            schema: FOXGLOVE_LOG,
            payload: alarm_log(&alarm_event(i)),
            log_time_ns: t,
            publish_time_ns: t - 5,
        },
        _ => {
            let status = NodeStatus {
                schema_version: 1,
                node: "test-node".into(),
                software_version: env!("CARGO_PKG_VERSION").into(),
                config_hash: "abc123".into(),
                time_ns: t,
                uptime_s: i as f64,
                assets: vec![],
                recorder: Some(RecorderStats::default().status()),
                counters: Default::default(),
                fleet: None,
            };
            RecordMessage::json("geartwin/@node/test-node/status", NODE_STATUS, &status, t).unwrap()
        }
    }
}

fn config(target: RecordTarget) -> RecorderConfig {
    let mut c = RecorderConfig::new(target);
    c.metadata
        .insert(metadata_keys::NODE.into(), "test-node".into());
    c.metadata.insert(
        metadata_keys::CONFIG.into(),
        r#"{"prefix":"geartwin"}"#.into(),
    );
    c.metadata
        .insert(metadata_keys::CONFIG_HASH.into(), "abc123".into());
    c
}

fn counts_by_topic_mcap_stream(bytes: &[u8]) -> (BTreeMap<String, u64>, Option<String>) {
    let mut counts = BTreeMap::new();
    let mut error = None;
    for m in mcap::MessageStream::new(bytes).expect("MCAP magic") {
        match m {
            Ok(m) => *counts.entry(m.channel.topic.clone()).or_insert(0) += 1,
            Err(e) => {
                error = Some(e.to_string());
                break;
            }
        }
    }
    (counts, error)
}

/// Python's non-seeking reader on `path` (`mcap` and `jsonschema` installed first where they
/// are missing; a failed install fails the test, it never skips the check).
fn python_read(path: &Path, allow_truncated: bool) -> serde_json::Value {
    common::ensure_python_packages("import mcap, jsonschema", &["mcap", "jsonschema"]);
    let mut args = vec![path.as_os_str()];
    if allow_truncated {
        args.push("--allow-truncated".as_ref());
    }
    common::python_json("read_mcap.py", args)
}

fn validator(schema: &SchemaDef) -> jsonschema::Validator {
    let s: serde_json::Value = serde_json::from_str(schema.json).unwrap();
    jsonschema::validator_for(&s).unwrap()
}

#[test]
fn messages_of_several_schemas_read_back_with_every_reader() {
    let dir = temp_dir("rec-roundtrip");
    let path = dir.join("out.mcap");
    let recorder = Recorder::start(config(RecordTarget::File(path.clone()))).unwrap();
    // Four producer threads, as the node's pipelines would be.
    let n = 800u64;
    std::thread::scope(|s| {
        for k in 0..4u64 {
            let handle = recorder.handle();
            s.spawn(move || {
                for i in (k..n).step_by(4) {
                    // The queue holds 4096: nothing is dropped here.
                    assert!(handle.record(message(i, 64)));
                }
            });
        }
    });
    let stats = recorder.finish().unwrap();
    assert_eq!((stats.written, stats.dropped), (n, 0));
    assert_eq!(stats.files, vec![path.clone()]);
    assert_eq!(stats.error, None);
    let expected: BTreeMap<String, u64> = [
        ("geartwin/wt07-hss/vibration", 200),
        ("geartwin/wt07-hss/alarm", 200),
        ("geartwin/wt07-hss/log", 200),
        ("geartwin/@node/test-node/status", 200),
    ]
    .into_iter()
    .map(|(t, c)| (t.to_string(), c))
    .collect();
    assert_eq!(stats.per_topic, expected);

    // geartwin's reader.
    let r = read_recording(&path).unwrap();
    assert!(r.problems.is_empty(), "{:?}", r.problems);
    assert!(r.finished && r.indexed);
    assert_eq!(r.message_count, n);
    let ours: BTreeMap<String, u64> = r
        .channels
        .iter()
        .map(|c| (c.topic.clone(), c.messages))
        .collect();
    assert_eq!(ours, expected);
    let meta = r
        .metadata_named("geartwin")
        .expect("the geartwin metadata record");
    assert_eq!(meta["node"], "test-node");
    assert_eq!(meta["config_hash"], "abc123");
    assert_eq!(meta["config"], r#"{"prefix":"geartwin"}"#);
    assert_eq!(meta["software_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(meta["file_index"], "0");
    assert!(meta["started_at"].ends_with('Z'), "{}", meta["started_at"]);
    for m in &r.messages {
        let schema = schemas::by_name(&m.schema_name).expect("one of ours");
        let json: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        assert!(validator(&schema).is_valid(&json), "{}", m.topic);
    }

    // The mcap crate's streaming reader.
    let bytes = std::fs::read(&path).unwrap();
    let (counts, error) = counts_by_topic_mcap_stream(&bytes);
    assert_eq!((counts, error), (expected.clone(), None));
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.channel.message_encoding, "json");
        let schema = m.channel.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "jsonschema");
        let ours = schemas::by_name(&schema.name).unwrap();
        assert_eq!(&schema.data[..], ours.json.as_bytes());
    }

    // The summary: statistics, chunk indexes and the metadata index.
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let stats_record = summary.stats.as_ref().unwrap();
    assert_eq!(stats_record.message_count, n);
    let mut indexed = BTreeMap::new();
    for chunk in &summary.chunk_indexes {
        for m in summary.stream_chunk(&bytes, chunk).unwrap() {
            *indexed
                .entry(m.unwrap().channel.topic.clone())
                .or_insert(0u64) += 1;
        }
    }
    assert_eq!(indexed, expected);
    assert_eq!(summary.metadata_indexes.len(), 1);
    let meta = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
    assert_eq!(meta.name, "geartwin");
    assert_eq!(meta.metadata["node"], "test-node");

    // Python's non-seeking reader, each message validated against its schema.
    let py = python_read(&path, false);
    assert_eq!(py["messages"], n);
    assert_eq!(py["per_topic"], serde_json::to_value(&expected).unwrap());
    assert_eq!(py["encodings"], serde_json::json!([["jsonschema", "json"]]));
    assert_eq!(py["metadata"]["geartwin"]["node"], "test-node");
}

#[test]
fn a_full_queue_drops_and_counts_never_blocks() {
    let dir = temp_dir("rec-queue");
    let path = dir.join("q.mcap");
    let mut c = config(RecordTarget::File(path.clone()));
    c.queue_capacity = 4;
    let recorder = Recorder::start(c).unwrap();
    let n = 20_000u64;
    let refused: u64 = std::thread::scope(|s| {
        let workers: Vec<_> = (0..4u64)
            .map(|k| {
                let handle = recorder.handle();
                s.spawn(move || {
                    let t = Instant::now();
                    let refused = (k..n)
                        .step_by(4)
                        .filter(|&i| !handle.record(message(i * 4 + 2, 0)))
                        .count() as u64;
                    // 5000 non-blocking calls.
                    assert!(t.elapsed() < Duration::from_secs(20));
                    refused
                })
            })
            .collect();
        workers.into_iter().map(|w| w.join().unwrap()).sum()
    });
    let stats = recorder.finish().unwrap();
    assert_eq!(stats.written + stats.dropped, n);
    assert_eq!(stats.dropped, refused);
    assert_eq!(read_recording(&path).unwrap().message_count, stats.written);
}

#[test]
fn rotation_by_size_gives_finished_files_that_add_up() {
    let dir = temp_dir("rec-rotate-size");
    let path = dir.join("out.mcap");
    let mut c = config(RecordTarget::File(path.clone()));
    c.rotate_bytes = Some(24 * 1024);
    let recorder = Recorder::start(c).unwrap();
    let n = 1200u64;
    let handle = recorder.handle();
    for i in 0..n {
        assert!(handle.record(message(i, 16)));
        if i % 512 == 511 {
            // Let the queue drain.
            recorder.flush().unwrap();
        }
    }
    let stats = recorder.finish().unwrap();
    assert_eq!((stats.written, stats.dropped), (n, 0));
    assert!(stats.files.len() >= 3, "{:?}", stats.files);
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let expected: Vec<String> = std::iter::once("out.mcap".to_string())
        .chain((1..stats.files.len()).map(|i| format!("out-{i:04}.mcap")))
        .collect();
    let mut expected_sorted = expected.clone();
    expected_sorted.sort();
    assert_eq!(names, expected_sorted);
    let listed: Vec<String> = stats
        .files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(listed, expected);
    let mut total = 0;
    let mut next_time = T0;
    for (i, file) in stats.files.iter().enumerate() {
        let r = read_recording(file).unwrap();
        assert!(
            r.finished && r.indexed,
            "{}: {:?}",
            file.display(),
            r.problems
        );
        assert!(r.problems.is_empty(), "{:?}", r.problems);
        assert_eq!(r.summary_message_count, Some(r.message_count));
        assert_eq!(
            r.metadata_named("geartwin").unwrap()["file_index"],
            i.to_string()
        );
        // The files follow each other without a gap or an overlap.
        assert_eq!(r.first_log_time_ns, Some(next_time), "{}", file.display());
        next_time = r.last_log_time_ns.unwrap() + 1_000_000;
        if i + 1 < stats.files.len() {
            // A file ends at the first chunk end past the limit: at most about half over, plus
            // the schema records every file carries (they grow with the schemas).
            let schemas: usize = [
                schemas::VIBRATION_FRAME,
                ALARM_EVENT,
                FOXGLOVE_LOG,
                NODE_STATUS,
            ]
            .iter()
            .map(|s| s.json.len())
            .sum();
            let len = std::fs::metadata(file).unwrap().len() as usize;
            assert!(len < 24 * 1024 * 2 + schemas, "{}: {len}", file.display());
        }
        total += r.message_count;
    }
    assert_eq!(total, n);
}

#[test]
fn rotation_by_time_in_a_folder() {
    let dir = temp_dir("rec-rotate-time").join("recordings");
    let mut c = config(RecordTarget::Dir(dir.clone()));
    c.rotate_interval = Some(Duration::from_millis(150));
    c.flush_interval = Duration::from_millis(50);
    let recorder = Recorder::start(c).unwrap();
    let handle = recorder.handle();
    let n = 120u64;
    for i in 0..n {
        assert!(handle.record(message(i, 8)));
        std::thread::sleep(Duration::from_millis(4));
    }
    let stats = recorder.finish().unwrap();
    assert_eq!((stats.written, stats.dropped), (n, 0));
    assert!(stats.files.len() >= 2, "{:?}", stats.files);
    let mut total = 0;
    for (i, file) in stats.files.iter().enumerate() {
        assert_eq!(file.parent(), Some(dir.as_path()));
        let name = file.file_name().unwrap().to_string_lossy().into_owned();
        // geartwin-yyyymmddThhmmssZ-nnnn.mcap
        let b = name.as_bytes();
        assert_eq!(
            name.len(),
            "geartwin-20250101T000000Z-0000.mcap".len(),
            "{name}"
        );
        assert!(name.starts_with("geartwin-20") && name.ends_with(&format!("-{i:04}.mcap")));
        assert_eq!((b[17], b[24]), (b'T', b'Z'), "{name}");
        assert!(
            b[9..17].iter().chain(&b[18..24]).all(u8::is_ascii_digit),
            "{name}"
        );
        let r = read_recording(file).unwrap();
        assert!(r.finished, "{name}: {:?}", r.problems);
        total += r.message_count;
    }
    assert_eq!(total, n);
}

#[test]
fn a_copy_taken_after_a_flush_holds_every_flushed_message() {
    let dir = temp_dir("rec-copy");
    let path = dir.join("live.mcap");
    let mut c = config(RecordTarget::File(path.clone()));
    c.flush_interval = Duration::from_secs(3600);
    let recorder = Recorder::start(c).unwrap();
    let handle = recorder.handle();
    for i in 0..40 {
        assert!(handle.record(message(i, 32)));
    }
    recorder.flush().unwrap();
    let at_flush = std::fs::read(&path).unwrap();
    for i in 40..80 {
        assert!(handle.record(message(i, 32)));
    }
    // Queued messages after the flush are written (into the open chunk) but not flushed.
    std::thread::sleep(Duration::from_millis(100));
    let later = std::fs::read(&path).unwrap();
    assert_eq!(later, at_flush, "nothing reaches the file between flushes");
    let copy = dir.join("copy.mcap");
    std::fs::write(&copy, &at_flush).unwrap();

    // As if the process had been killed there.
    let r = read_recording(&copy).unwrap();
    assert_eq!(r.message_count, 40);
    assert!(!r.finished);
    assert!(
        r.problems[0].contains("without a summary: the recording was not finished"),
        "{:?}",
        r.problems
    );
    assert!(r.metadata_named("geartwin").is_some());
    let (counts, error) = counts_by_topic_mcap_stream(&at_flush);
    assert_eq!(counts.values().sum::<u64>(), 40);
    assert!(
        error.is_some(),
        "the crate's streaming reader reports the missing end"
    );
    let py = python_read(&copy, true);
    assert_eq!(py["messages"], 40);
    assert!(py["invalid"].as_array().unwrap().is_empty());

    let stats = recorder.finish().unwrap();
    assert_eq!(stats.written, 80);
    assert_eq!(read_recording(&path).unwrap().message_count, 80);
}

#[test]
fn the_flush_timer_bounds_what_a_kill_loses() {
    let dir = temp_dir("rec-timer");
    let path = dir.join("live.mcap");
    let mut c = config(RecordTarget::File(path.clone()));
    c.flush_interval = Duration::from_millis(100);
    let recorder = Recorder::start(c).unwrap();
    let handle = recorder.handle();
    for i in 0..30 {
        assert!(handle.record(message(i, 32)));
    }
    std::thread::sleep(Duration::from_millis(600));
    let copy = dir.join("copy.mcap");
    std::fs::copy(&path, &copy).unwrap();
    let r = read_recording(&copy).unwrap();
    assert_eq!(r.message_count, 30, "{:?}", r.problems);
    let py = python_read(&copy, true);
    assert_eq!(py["messages"], 30);
    recorder.finish().unwrap();
}

#[test]
fn a_finished_file_cut_anywhere_reads_what_was_flushed_before_the_cut() {
    let dir = temp_dir("rec-cuts");
    let path = dir.join("out.mcap");
    let mut c = config(RecordTarget::File(path.clone()));
    c.flush_interval = Duration::from_secs(3600);
    let recorder = Recorder::start(c).unwrap();
    let handle = recorder.handle();
    // (file length after a flush, messages written before it)
    let mut flushes = vec![(std::fs::metadata(&path).unwrap().len(), 0u64)];
    for i in 0..60u64 {
        assert!(handle.record(message(i, 24)));
        if i % 6 == 5 {
            recorder.flush().unwrap();
            flushes.push((std::fs::metadata(&path).unwrap().len(), i + 1));
        }
    }
    recorder.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let mut points: Vec<usize> = (8..bytes.len()).step_by(97).collect();
    for (at, _) in &flushes {
        let at = *at as usize;
        points.extend([at.saturating_sub(1), at, at + 1, at + 30]);
    }
    points.retain(|p| (8..=bytes.len()).contains(p));
    for len in points {
        // A new file each time: rewriting one in place can wait on writeback (ext4).
        let cut = dir.join(format!("cut-{len}.mcap"));
        std::fs::write(&cut, &bytes[..len]).unwrap();
        let flushed = flushes
            .iter()
            .filter(|(at, _)| *at as usize <= len)
            .map(|(_, n)| *n)
            .max()
            .unwrap_or(0);
        let r = read_recording(&cut).unwrap();
        assert!(
            r.message_count >= flushed,
            "cut at {len}: {}",
            r.message_count
        );
        for (i, m) in r.messages.iter().enumerate() {
            assert_eq!(m.log_time_ns, T0 + i as u64 * 1_000_000, "cut at {len}");
        }
        let (counts, _) = counts_by_topic_mcap_stream(&bytes[..len]);
        assert!(counts.values().sum::<u64>() >= flushed, "cut at {len}");
        let _ = std::fs::remove_file(&cut);
    }
}

/// A real kill: a child process records, flushes, says so, keeps recording and is SIGKILLed.
#[test]
fn a_killed_recorder_leaves_every_flushed_message() {
    use std::io::BufRead;
    let dir = temp_dir("rec-kill");
    let exe = std::env::current_exe().unwrap();
    let mut child = Command::new(exe)
        .args([
            "--exact",
            "child_recording_until_killed",
            "--ignored",
            "--nocapture",
            "--test-threads",
            "1",
        ])
        .env("GEARTWIN_KILL_CHILD_DIR", &dir)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let mut flushed = None;
    for line in std::io::BufReader::new(stdout).lines() {
        let line = line.unwrap();
        // The harness prints the test's name on the same line.
        if let Some((_, n)) = line.split_once("FLUSHED ") {
            flushed = Some(n.trim().parse::<u64>().unwrap());
            break;
        }
    }
    let flushed = flushed.expect("the child flushed");
    child.kill().unwrap();
    child.wait().unwrap();
    let path = dir.join("killed.mcap");
    // A chunk that filled up after the flush (a slow kill) may add messages; none is missing.
    let r = read_recording(&path).unwrap();
    assert!(r.message_count >= flushed, "{:?}", r.problems);
    for (i, m) in r.messages.iter().enumerate() {
        assert_eq!(m.log_time_ns, T0 + i as u64 * 1_000_000);
    }
    assert!(!r.finished);
    assert!(r.metadata_named("geartwin").is_some());
    let bytes = std::fs::read(&path).unwrap();
    let (counts, _) = counts_by_topic_mcap_stream(&bytes);
    assert_eq!(counts.values().sum::<u64>(), r.message_count);
    let py = python_read(&path, true);
    assert_eq!(py["messages"], r.message_count);
}

/// The child of the test above, run by it (ignored by a plain run: alone it has no folder).
#[test]
#[ignore = "the child process of a_killed_recorder_leaves_every_flushed_message"]
fn child_recording_until_killed() {
    let dir = std::env::var_os("GEARTWIN_KILL_CHILD_DIR").expect("started by its parent test");
    let path = PathBuf::from(dir).join("killed.mcap");
    let mut c = config(RecordTarget::File(path));
    c.flush_interval = Duration::from_secs(3600);
    let recorder = Recorder::start(c).unwrap();
    let handle = recorder.handle();
    for i in 0..50 {
        assert!(handle.record(message(i, 32)));
    }
    recorder.flush().unwrap();
    println!("FLUSHED 50");
    // Until killed (or, if the parent is gone, for at most 30 s).
    let until = Instant::now() + Duration::from_secs(30);
    let mut i = 50;
    while Instant::now() < until {
        handle.record(message(i, 0));
        i += 1;
        std::thread::sleep(Duration::from_millis(2));
    }
}

// ---- disk full -------------------------------------------------------------------------------

/// Records messages until the recorder reports an error; then `while_broken` more.
fn record_until_error(recorder: &Recorder, next: &mut u64, while_broken: u64) -> String {
    let handle = recorder.handle();
    let deadline = Instant::now() + Duration::from_secs(20);
    let error = loop {
        assert!(Instant::now() < deadline, "no write error came");
        handle.record(message(*next, 64));
        *next += 1;
        std::thread::sleep(Duration::from_millis(1));
        if let Some(e) = handle.stats().error {
            break e;
        }
    };
    for _ in 0..while_broken {
        handle.record(message(*next, 64));
        *next += 1;
    }
    error
}

/// Records a message every 20 ms until the recorder has no error (a message was written to a
/// new file).
fn wait_for_recovery(recorder: &Recorder, next: &mut u64) {
    let handle = recorder.handle();
    let deadline = Instant::now() + Duration::from_secs(20);
    while recorder.stats().error.is_some() {
        assert!(Instant::now() < deadline, "recording did not resume");
        handle.record(message(*next, 64));
        *next += 1;
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Every file holds exactly what the recorder counts as written; every message handed in is
/// written or dropped; abandoned files read up to their last flush, the last one is finished.
fn check_accounting(stats: &RecorderStats, handed_in: u64) {
    assert_eq!(stats.written + stats.dropped, handed_in, "{stats:?}");
    let mut total = 0;
    for (i, file) in stats.files.iter().enumerate() {
        let r = read_recording(file).unwrap();
        let last = i + 1 == stats.files.len();
        assert_eq!(r.finished, last, "{}: {:?}", file.display(), r.problems);
        assert!(r.metadata_named("geartwin").is_some());
        if !last {
            assert!(r.problems[0].contains("not finished"), "{:?}", r.problems);
        }
        total += r.message_count;
    }
    assert_eq!(total, stats.written, "{stats:?}");
}

#[test]
fn a_full_disk_drops_counts_and_recording_resumes_on_a_tmpfs() {
    let dir = temp_dir("rec-tmpfs").join("mnt");
    let _mount = match common::tmpfs(&dir, "256k") {
        Ok(m) => m,
        Err(why) => {
            eprintln!(
                "cannot mount a tmpfs here ({why}): the tmpfs disk-full test is skipped; \
                 the file-size-limit test covers the same path"
            );
            return;
        }
    };
    let path = dir.join("rec.mcap");
    let mut c = config(RecordTarget::File(path.clone()));
    c.flush_interval = Duration::from_millis(20);
    c.retry_interval = Duration::from_millis(100);
    let recorder = Recorder::start(c).unwrap();
    let handle = recorder.handle();
    let mut next = 0;
    for _ in 0..20 {
        assert!(handle.record(message(next, 64)));
        next += 1;
    }
    recorder.flush().unwrap();
    // Fill the disk to the last page.
    let filler = dir.join("filler");
    {
        use std::io::Write;
        let mut f = std::fs::File::create(&filler).unwrap();
        let block = [0u8; 4096];
        while f.write_all(&block).is_ok() {}
    }
    let error = record_until_error(&recorder, &mut next, 200);
    assert!(error.contains("No space left"), "{error}");
    // Retries fail while the disk stays full; everything is dropped, and said so.
    std::thread::sleep(Duration::from_millis(350));
    let broken = recorder.stats();
    assert!(broken.dropped >= 200, "{broken:?}");
    assert!(broken.error.is_some(), "{broken:?}");
    assert_eq!(
        broken.files,
        vec![path.clone()],
        "failed retries leave no files"
    );

    // Free the space: the next retry opens a new file and recording resumes.
    std::fs::remove_file(&filler).unwrap();
    wait_for_recovery(&recorder, &mut next);
    let handle = recorder.handle();
    for _ in 0..100 {
        assert!(handle.record(message(next, 64)));
        next += 1;
    }
    recorder.flush().unwrap();
    let stats = recorder.finish().unwrap();
    eprintln!("tmpfs recording: {stats:?}");
    assert!(stats.files.len() >= 2, "{stats:?}");
    assert_eq!(stats.error, None);
    check_accounting(&stats, next);
    let last = read_recording(stats.files.last().unwrap()).unwrap();
    assert!(last.message_count >= 100);
    let py = python_read(&stats.files[0], true);
    let ours = read_recording(&stats.files[0]).unwrap().message_count;
    assert_eq!(py["messages"], ours);
}

/// Runs the recorder under a file-size limit (RLIMIT_FSIZE, SIGXFSZ ignored) in a child
/// process: each file fails at the limit, the next file starts small and works, so the recorder
/// goes through failure and recovery repeatedly. Needs no privileges.
#[test]
fn a_file_size_limit_drops_counts_and_recording_resumes() {
    let dir = temp_dir("rec-fsize");
    let exe = std::env::current_exe().unwrap();
    let out = Command::new("sh")
        .arg("-c")
        .arg(r#"trap '' XFSZ; ulimit -f 128 && exec "$0" "$@""#)
        .arg(&exe)
        .args([
            "--exact",
            "child_recording_under_a_file_size_limit",
            "--ignored",
            "--nocapture",
            "--test-threads",
            "1",
        ])
        .env("GEARTWIN_FSIZE_CHILD_DIR", &dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && stdout.contains("1 passed"),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("stats.json")).unwrap()).unwrap();
    assert!(stats["dropped"].as_u64().unwrap() > 0, "{stats}");
    assert!(stats["files"].as_array().unwrap().len() >= 3, "{stats}");
}

/// The child of the test above, run by it (ignored by a plain run: alone it has no folder).
#[test]
#[ignore = "the child process of a_file_size_limit_drops_counts_and_recording_resumes"]
fn child_recording_under_a_file_size_limit() {
    let dir = std::env::var_os("GEARTWIN_FSIZE_CHILD_DIR").expect("started by its parent test");
    let dir = PathBuf::from(dir);
    // This process is the child's own: a global subscriber sees the recorder thread's warnings.
    let log = Captured::default();
    tracing_subscriber::fmt()
        .with_writer(log.clone())
        .with_max_level(tracing::Level::WARN)
        .with_ansi(false)
        .init();
    let path = dir.join("limited.mcap");
    let mut c = config(RecordTarget::File(path));
    c.flush_interval = Duration::from_millis(10);
    c.retry_interval = Duration::from_millis(50);
    let recorder = Recorder::start(c).unwrap();
    let mut next = 0;
    for _ in 0..2 {
        let error = record_until_error(&recorder, &mut next, 50);
        assert!(error.contains("File too large"), "{error}");
        wait_for_recovery(&recorder, &mut next);
    }
    let handle = recorder.handle();
    for _ in 0..20 {
        assert!(handle.record(message(next, 16)));
        next += 1;
    }
    recorder.flush().unwrap();
    let stats = recorder.finish().unwrap();
    check_accounting(&stats, next);
    // Two outages, each reported once however many retries failed.
    let warnings = String::from_utf8_lossy(&log.0.lock().unwrap()).into_owned();
    assert_eq!(
        warnings.matches("recording impossible").count(),
        2,
        "{warnings}"
    );
    assert!(warnings.contains("File too large"), "{warnings}");
    std::fs::write(
        dir.join("stats.json"),
        serde_json::to_string(&stats).unwrap(),
    )
    .unwrap();
}

/// A log sink for the child's subscriber.
#[derive(Clone, Default)]
struct Captured(std::sync::Arc<std::sync::Mutex<Vec<u8>>>);

impl std::io::Write for Captured {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl<'a> tracing_subscriber::fmt::MakeWriter<'a> for Captured {
    type Writer = Captured;
    fn make_writer(&'a self) -> Captured {
        self.clone()
    }
}

// ---- inspect ---------------------------------------------------------------------------------

fn recording_with_alarms(dir: &Path) -> (PathBuf, Vec<u64>) {
    let path = dir.join("alarms.mcap");
    let mut c = config(RecordTarget::File(path.clone()));
    c.flush_interval = Duration::from_secs(3600);
    let recorder = Recorder::start(c).unwrap();
    let handle = recorder.handle();
    let mut flushes = vec![];
    for i in 0..24u64 {
        assert!(handle.record(message(i, 32)));
        if i % 8 == 7 {
            recorder.flush().unwrap();
            flushes.push(std::fs::metadata(&path).unwrap().len());
        }
    }
    recorder.finish().unwrap();
    (path, flushes)
}

#[test]
fn inspect_a_good_recording() {
    let dir = temp_dir("inspect-good");
    let (path, _) = recording_with_alarms(&dir);
    let out = geartwin(&["inspect", path.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for expected in [
        "state: finished, with summary and index",
        "messages: 24",
        "geartwin/wt07-hss/vibration",
        "VibrationFrame",
        "foxglove.Log",
        "node = test-node",
        "config_hash = abc123",
        "alarm timeline (6 events):",
        "wt07-hss wheel/alert  unacknowledged → acknowledged  severity 0.260  event 1",
        "wt07-hss wheel/alert  normal → unacknowledged  severity 0.340  event 9",
        "problems: none",
        "log time: 2025-06-15T15:06:40.000000000Z → 2025-06-15T15:06:40.023000000Z (0.023 s)",
    ] {
        assert!(text.contains(expected), "missing `{expected}` in\n{text}");
    }
    let out = geartwin(&["inspect", path.to_str().unwrap(), "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["messages"], 24);
    assert_eq!(v["finished"], true);
    assert_eq!(v["readable"], true);
    assert_eq!(v["alarms"].as_array().unwrap().len(), 6);
    assert_eq!(v["alarms"][0]["state"], "acknowledged");
    assert_eq!(v["alarms"][0]["previous_state"], "unacknowledged");
    assert_eq!(v["per_schema"]["AlarmEvent"], 6);
    assert_eq!(v["channels"].as_array().unwrap().len(), 4);
    assert_eq!(v["duration_ns"], 23_000_000);
}

#[test]
fn inspect_a_cut_recording_shows_what_it_holds() {
    let dir = temp_dir("inspect-cut");
    let (path, flushes) = recording_with_alarms(&dir);
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.mcap");
    // Inside the chunk that the second flush wrote.
    let at = flushes[0] as usize + 50;
    std::fs::write(&cut, &bytes[..at]).unwrap();
    let out = geartwin(&["inspect", cut.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for expected in [
        "state: NOT finished",
        "messages: 8",
        "alarm timeline (2 events):",
        "could not read (1 problems):",
        &format!("file ends inside a chunk at byte {}", flushes[0]),
        "8 messages read before it",
    ] {
        assert!(text.contains(expected), "missing `{expected}` in\n{text}");
    }
    let out = geartwin(&["inspect", cut.to_str().unwrap(), "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        (v["messages"].as_u64(), v["finished"].as_bool()),
        (Some(8), Some(false))
    );
}

#[test]
fn inspect_refuses_what_holds_nothing() {
    let dir = temp_dir("inspect-bad");
    let garbage = dir.join("garbage.mcap");
    std::fs::write(&garbage, b"PK\x03\x04 this is a zip file, not a recording").unwrap();
    let empty = dir.join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    let magic_only = dir.join("magic.mcap");
    std::fs::write(&magic_only, b"\x89MCAP0\r\n\x01\xff\xff").unwrap();
    for (file, why) in [
        (&garbage, "not an MCAP recording"),
        (&empty, "empty file"),
        (&magic_only, "nothing could be read from this recording"),
        (&dir.join("missing.mcap"), "No such file"),
    ] {
        let out = geartwin(&["inspect", file.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{}", file.display());
        assert!(stderr.contains(why), "{}: {stderr}", file.display());
    }
}
