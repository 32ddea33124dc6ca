//! The node as its users run it: `geartwin twin` and `geartwin rig` as separate processes over
//! loopback Zenoh. SIGTERM finishes the recording (summary and index); SIGKILL leaves a file that
//! the crate's streaming reader and Python's non-seeking reader read up to the last flush;
//! `geartwin replay --diagnose` reproduces the live run's diagnoses and alarms.

mod common;

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::{free_port, geartwin, shared_cache, temp_dir};

fn start_twin(endpoint: &str, record: &Path, hop: &str) -> Child {
    Command::new(env!("CARGO_BIN_EXE_geartwin"))
        .args([
            "twin",
            "--listen",
            endpoint,
            "--node",
            "proc",
            "--hop-s",
            hop,
            "--wait-for-banks",
            "--cache",
        ])
        .arg(shared_cache())
        .arg("--record")
        .arg(record)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("twin starts")
}

fn rig(endpoint: &str, extra: &[&str]) {
    let mut args = vec![
        "rig",
        "--connect",
        endpoint,
        "--asset",
        "wt01",
        "--seed",
        "9",
    ];
    args.extend_from_slice(extra);
    let out = geartwin(&args);
    assert!(
        out.status.success(),
        "rig: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("wt01"), "{text}");
}

fn signal(child: &Child, sig: &str) {
    let status = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(status.success());
}

fn wait_for_file(path: &Path) {
    let started = Instant::now();
    while !path.exists() && started.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn sigterm_finishes_the_recording_and_replay_equals_the_live_run() {
    let dir = temp_dir("sigterm");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mcap = dir.join("live.mcap");
    let twin = start_twin(&endpoint, &mcap, "5");
    wait_for_file(&mcap);
    rig(
        &endpoint,
        &[
            "--duration",
            "25s",
            "--rate",
            "10",
            "--defect",
            "pinion:0.5@2s",
        ],
    );
    std::thread::sleep(Duration::from_secs(3));
    signal(&twin, "-TERM");
    let out = twin.wait_with_output().expect("twin exits");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("ALARM wt01") && stdout.contains("pinion/alert"),
        "{stdout}"
    );
    let row = stdout
        .lines()
        .find(|l| l.starts_with("wt01"))
        .expect("count row");
    let n: Vec<&str> = row.split_whitespace().collect();
    assert_eq!(&n[1..3], &["250", "250"], "received/accepted: {row}");

    let inspect = geartwin(&["inspect", mcap.to_str().expect("path")]);
    let text = String::from_utf8_lossy(&inspect.stdout);
    assert!(
        inspect.status.success() && text.contains("finished, with summary and index"),
        "{text}"
    );
    assert!(text.contains("pinion/alert"), "{text}");

    let replay = geartwin(&[
        "replay",
        mcap.to_str().expect("path"),
        "--diagnose",
        "--cache",
        shared_cache().to_str().expect("p"),
    ]);
    let text = String::from_utf8_lossy(&replay.stdout);
    assert!(
        replay.status.success(),
        "{}",
        String::from_utf8_lossy(&replay.stderr)
    );
    assert!(
        text.contains("Diagnosis: 4 of 4 recorded equal the replay's (4 replayed)"),
        "{text}"
    );
    assert!(
        text.contains("AlarmEvent: ") && !text.contains("AlarmEvent: 0 of"),
        "{text}"
    );
}

#[test]
fn sigkill_leaves_a_file_readable_up_to_the_last_flush() {
    let dir = temp_dir("sigkill");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mcap = dir.join("killed.mcap");
    let twin = start_twin(&endpoint, &mcap, "10");
    wait_for_file(&mcap);
    rig(&endpoint, &["--duration", "6s", "--rate", "2"]);
    // More than one flush interval (1 s) after the last frame.
    std::thread::sleep(Duration::from_millis(2500));
    signal(&twin, "-KILL");
    let _ = twin.wait_with_output();

    let bytes = std::fs::read(&mcap).expect("file");
    let mut frames = 0;
    for m in mcap::MessageStream::new(&bytes).expect("magic") {
        match m {
            Ok(m) if m.channel.topic == "geartwin/wt01/vibration" => frames += 1,
            Ok(_) => {}
            Err(_) => break,
        }
    }
    assert_eq!(frames, 60, "the crate's streaming reader");
    let py = Command::new("python3")
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/python/read_mcap.py"
        ))
        .arg(&mcap)
        .arg("--allow-truncated")
        .output();
    if let Ok(out) = py {
        if out.status.code() != Some(3) {
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
            assert_eq!(v["per_topic"]["geartwin/wt01/vibration"], 60, "{v}");
        }
    }
}
