//! Interop with the Python ecosystem: an `eclipse-zenoh` 1.10.2 client subscribes to the node's
//! diagnosis and alarm keys and decodes them; Python's `mcap` reads the node's recording with
//! its non-seeking reader, every message validates against its schema, and the counts match what
//! was published and recorded. Missing Python packages are installed with pip first.

mod common;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::{Duration, Instant};

use geartwin::model::DefectGear;
use geartwin::record::recorder::{RecordTarget, Recorder, RecorderConfig};
use geartwin::rig::publisher::{publish_rig, Rate};
use geartwin::rig::{DefectEvent, RigAsset};
use geartwin::stream::session::{self, Role, SessionOptions};
use geartwin::twin::node::{NodeConfig, RecordSink, TwinNode};

const PACKAGES: [&str; 3] = ["eclipse-zenoh==1.10.2", "mcap", "jsonschema"];

fn ensure_python_packages() {
    common::ensure_python_packages(
        "import importlib.metadata as m, zenoh, mcap, jsonschema; \
         assert m.version('eclipse-zenoh').startswith('1.10.')",
        &PACKAGES,
    );
}

fn rig(asset: &str, defect: Option<DefectEvent>, seed: u64) -> RigAsset {
    common::rig(asset, seed, 30.0, defect.into_iter().collect())
}

#[test]
fn python_subscribes_and_reads_the_recording() {
    ensure_python_packages();
    let dir = common::temp_dir("python");
    let port = common::free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mcap = dir.join("node.mcap");
    let recorder =
        Recorder::start(RecorderConfig::new(RecordTarget::File(mcap.clone()))).expect("recorder");
    let settings = common::twin_settings(5.0);
    let banks = common::banks(&settings);
    let node_session =
        session::open(Role::Node, &SessionOptions::listen_on(&endpoint)).expect("node session");
    let sink: Arc<dyn RecordSink> = Arc::new(recorder.handle());
    let node = TwinNode::start(
        node_session,
        NodeConfig::new(settings, "py-node"),
        banks,
        Some(sink),
    )
    .expect("node");

    let seen_path = dir.join("seen.json");
    let stop_file = dir.join("stop");
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/python/client.py");
    let mut client = Command::new("python3")
        .arg(script)
        .args(["--connect", &endpoint, "--seconds", "240", "--out"])
        .arg(&seen_path)
        .arg("--until-file")
        .arg(&stop_file)
        .stdout(Stdio::piped())
        .spawn()
        .expect("python client starts");
    let mut line = String::new();
    BufReader::new(client.stdout.take().expect("stdout"))
        .read_line(&mut line)
        .expect("ready line");
    assert_eq!(line.trim(), "ready");
    std::thread::sleep(Duration::from_millis(500));

    let onset = DefectEvent {
        gear: DefectGear::Pinion,
        severity: 0.4,
        at_s: 0.0,
    };
    let mut assets = vec![rig("py-healthy", None, 11), rig("py-p40", Some(onset), 12)];
    let rig_session =
        session::open(Role::Client, &SessionOptions::connect_to(&endpoint)).expect("rig");
    publish_rig(
        &rig_session,
        "geartwin",
        &mut assets,
        Rate::Times(10.0),
        &AtomicBool::new(false),
        &|_, _| {},
    )
    .expect("publish");
    let started = Instant::now();
    while started.elapsed() < Duration::from_secs(120)
        && !node
            .status()
            .assets
            .iter()
            .all(|a| a.counters.diagnosed == 5)
    {
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_millis(500));
    std::fs::write(&stop_file, b"").expect("stop file");
    assert!(client.wait().expect("client exits").success());
    let report = node.shutdown();
    let stats = recorder.finish().expect("recording finished");

    let seen: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&seen_path).expect("seen.json")).expect("json");
    assert_eq!(seen["errors"].as_array().map(Vec::len), Some(0), "{seen}");
    for asset in ["py-healthy", "py-p40"] {
        assert_eq!(report.assets[asset].diagnosed, 5);
        assert_eq!(seen["diagnosis"][asset], 5, "{seen}");
        let recorded = stats
            .per_topic
            .get(&format!("geartwin/{asset}/alarm"))
            .copied()
            .unwrap_or(0);
        assert_eq!(
            seen["alarm"][asset].as_u64().unwrap_or(0),
            recorded,
            "{seen}"
        );
    }
    assert!(
        seen["alarm"]["py-p40"].as_u64().unwrap_or(0) >= 1,
        "no alarm for py-p40: {seen}"
    );

    let out = Command::new("python3")
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/python/read_mcap.py"
        ))
        .arg(&mcap)
        .output()
        .expect("python reader runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let counts: serde_json::Value = serde_json::from_slice(&out.stdout).expect("counts json");
    for (topic, n) in &stats.per_topic {
        assert_eq!(
            counts["per_topic"][topic].as_u64(),
            Some(*n),
            "topic {topic}: {counts}"
        );
    }
    assert_eq!(counts["messages"].as_u64(), Some(stats.written), "{counts}");
    assert_eq!(
        counts["invalid"].as_array().map(Vec::len),
        Some(0),
        "{counts}"
    );
}
