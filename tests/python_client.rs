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

    let counts = common::python_json("read_mcap.py", [&mcap]);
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

/// The PHM 2009 records, from `$GEARTWIN_DATA_DIR` or `<crate>/../shared/data` (required in CI).
fn phm_dir() -> Option<std::path::PathBuf> {
    common::shared_data("phm09-gearbox", "helical1_30hz_High_1.csv.gz")
}

/// `geartwin twin --assets FILE` in its own process, listening on `endpoint`, with `extra`
/// arguments, for at most 300 s; given 3 s to declare itself.
fn start_assets_node(
    endpoint: &str,
    assets: &std::path::Path,
    extra: &[&std::ffi::OsStr],
) -> std::process::Child {
    assets_node(&["--listen".as_ref(), endpoint.as_ref()], assets, extra)
}

/// `geartwin twin --assets FILE` in its own process with the Zenoh arguments `zenoh` and
/// `extra`, for at most 300 s; given 3 s to declare itself.
fn assets_node(
    zenoh: &[&std::ffi::OsStr],
    assets: &std::path::Path,
    extra: &[&std::ffi::OsStr],
) -> std::process::Child {
    let child = Command::new(env!("CARGO_BIN_EXE_geartwin"))
        .arg("twin")
        .args(zenoh)
        .args(["--settle-s", "0", "--assets"])
        .arg(assets)
        .args(extra)
        .args(["--duration", "300s"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("twin starts");
    std::thread::sleep(Duration::from_secs(3));
    child
}

/// Stops a node as an operator does (SIGTERM) and returns what it wrote on stderr.
fn stop_node(child: std::process::Child) -> String {
    let _ = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status();
    let out = child.wait_with_output().expect("twin exits");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A real DAQ streams to the node: `geartwin twin --assets` (its own process) monitors three PHM
/// 2009 helical runs published by an independent Python client as VibrationFrame v2 (the DAQ's
/// channel names, the 10-pulse input tach, the load), against a baseline `geartwin baseline
/// learn` made of other healthy runs. The held-out healthy repeat raises no damage alarm; the
/// chipped and the broken idler pinion each raise an alarm on that gear, by its gearbox-file
/// name, with `component_kind` gear; every frame is recorded (`inspect --json`).
#[test]
fn a_python_daq_streams_real_phm_runs_to_the_drivetrain_node() {
    let Some(data) = phm_dir() else { return };
    ensure_python_packages();
    let dir = common::temp_dir("daq-v2");
    let gearbox = concat!(env!("CARGO_MANIFEST_DIR"), "/gearboxes/phm09-helical.toml");
    let record = |name: &str| data.join(format!("{name}.csv.gz"));
    // The healthy repeat helical1_30hz_High_2 is held out of the baseline.
    let mut learn = vec!["baseline".to_string(), "learn".into()];
    for r in [
        "helical1_30hz_High_1",
        "helical1_40hz_High_1",
        "helical1_50hz_High_1",
    ] {
        learn.push(record(r).display().to_string());
    }
    let baseline = dir.join("helical.json");
    learn.extend(
        [
            "--load-nm",
            "20,20,20",
            "--gearbox",
            gearbox,
            "--fs",
            "66666.667",
            "--column",
            "input_accel",
            "--column",
            "output_accel",
            "--tach-column",
            "tach",
            "--out",
        ]
        .map(String::from),
    );
    learn.push(baseline.display().to_string());
    let args: Vec<&str> = learn.iter().map(String::as_str).collect();
    let out = common::geartwin(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let runs = [
        ("healthy", "helical1_30hz_High_2"),
        ("chipped", "helical2_30hz_High_1"),
        ("broken", "helical5_30hz_High_1"),
    ];
    let mut assets = String::new();
    for (name, _) in runs {
        // The baseline's path is relative to the assets file.
        assets.push_str(&format!(
            "[[asset]]\nname = \"{name}\"\ngearbox = \"{gearbox}\"\n\
             channels = [\"input_accel\", \"output_accel\"]\nbaseline = \"helical.json\"\n\
             window_s = 3.99\nhop_s = 3.99\nalarm = {{ persistence_k = 1, persistence_n = 1 }}\n\n"
        ));
    }
    let assets_file = dir.join("assets.toml");
    std::fs::write(&assets_file, assets).expect("assets file");

    let endpoint = format!("tcp/127.0.0.1:{}", common::free_port());
    let mcap = dir.join("run.mcap");
    let http = format!("127.0.0.1:{}", common::free_port());
    let twin = start_assets_node(
        &endpoint,
        &assets_file,
        &[
            "--record".as_ref(),
            mcap.as_ref(),
            "--http".as_ref(),
            http.as_ref(),
        ],
    );
    let seen_path = dir.join("seen.json");
    let mut daq = Command::new("python3");
    daq.arg(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/python/daq_v2.py"
    ))
    .args(["--connect", &endpoint, "--out"])
    .arg(&seen_path);
    for (name, file) in runs {
        daq.arg(format!("{name}={}", record(file).display()));
    }
    let daq = daq.output().expect("python DAQ runs");
    let page = drivetrain_page(&format!("http://{http}/"), "broken", &dir);
    let log = stop_node(twin);
    assert!(
        daq.status.success(),
        "DAQ: {}\ntwin: {log}",
        String::from_utf8_lossy(&daq.stderr)
    );
    check_drivetrain_page(&page, &log);
    let seen: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&seen_path).expect("seen.json")).expect("json");
    assert_eq!(seen["errors"].as_array().map(Vec::len), Some(0), "{seen}");
    let damage_alarms = |asset: &str| -> Vec<String> {
        seen["alarm"]
            .as_array()
            .into_iter()
            .flatten()
            .filter(|a| a["asset"] == asset && a["location"] != "sensor")
            .filter(|a| a["state"] == "unacknowledged")
            .map(|a| format!("{}/{}/{}", a["location"], a["level"], a["component_kind"]))
            .collect()
    };
    let verdict = |asset: &str| seen["diagnosis"][asset][0]["verdict"].clone();
    assert_eq!(verdict("healthy"), "healthy", "{seen}");
    assert!(damage_alarms("healthy").is_empty(), "{seen}");
    for asset in ["chipped", "broken"] {
        assert!(
            ["alert", "danger"].contains(&verdict(asset).as_str().unwrap_or("")),
            "{seen}"
        );
        assert_eq!(
            seen["diagnosis"][asset][0]["suspect"]["gear"], "idler pinion 24T",
            "{seen}"
        );
        let alarms = damage_alarms(asset);
        assert!(
            alarms
                .iter()
                .any(|a| a.starts_with("\"idler pinion 24T\"/\"alert\"/\"gear\"")),
            "{asset}: {alarms:?}"
        );
    }
    // Every frame is in the recording (4 per run), read back by `inspect`.
    let out = common::geartwin(&["inspect", &mcap.display().to_string(), "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let inspected: serde_json::Value = serde_json::from_slice(&out.stdout).expect("inspect json");
    assert_eq!(inspected["per_schema"]["VibrationFrame"], 12, "{inspected}");
}

/// What a headless Chromium saw of the board's page of the drivetrain asset `asset`
/// (`tests/python/board_drivetrain.py`).
fn drivetrain_page(url: &str, asset: &str, dir: &std::path::Path) -> serde_json::Value {
    common::ensure_python_packages("import playwright.sync_api", &["playwright==1.66.1"]);
    assert!(
        std::path::Path::new("/usr/bin/chromium").exists(),
        "Debian's chromium is needed (apt-get install chromium; .ci/run installs it)"
    );
    let shots = dir.join("shots");
    std::fs::create_dir_all(&shots).expect("shots dir");
    let shots = shots.to_string_lossy();
    common::python_json(
        "board_drivetrain.py",
        ["--url", url, "--asset", asset, "--out", &shots],
    )
}

/// The page of the broken idler pinion's asset: every gear (4) and bearing (6) of the helical
/// gearbox file, the broken gear with HI ≥ 1 and its alert, the twin's sections hidden, the
/// envelope spectrum drawn with the bearings' legend, no console error.
fn check_drivetrain_page(page: &serde_json::Value, log: &str) {
    assert_eq!(page["errors"], serde_json::json!([]), "{page}");
    let rows = page["components"].as_array().expect("component rows");
    assert_eq!(rows.len(), 10, "{page}\n{log}");
    let idler = rows
        .iter()
        .find(|r| r["component"] == "idler pinion 24T")
        .expect("the idler pinion's row");
    let cell = |k: usize| idler["cells"][k].as_str().unwrap_or_default().to_string();
    let hi: f64 = cell(2).parse().unwrap_or(f64::NAN);
    assert!(hi >= 1.0, "{idler}");
    assert!(cell(3).contains("alert"), "{idler}");
    assert!(
        rows.iter()
            .filter(|r| r["component"] != "idler pinion 24T")
            .all(|r| !r["cells"][3]
                .as_str()
                .unwrap_or("")
                .contains("unacknowledged")),
        "only the broken gear alarms: {page}"
    );
    assert_eq!(page["twin_sections_visible"], 0, "{page}");
    for line in ["FTF", "BPFO", "BPFI", "BSF"] {
        assert!(
            page["legend"].as_str().unwrap_or("").contains(line),
            "{page}"
        );
    }
    assert!(page["envelope_colours"].as_u64() > Some(4), "{page}");
}

/// Online commissioning through the node, from an independent Python client over Zenoh, in
/// separate processes: an asset with no baseline file (`commission = { windows = 4 }`) learns
/// its 30 Hz bin from two healthy PHM runs streamed hours apart (two periods); Python's query
/// of `geartwin/c30/commission` shows it armed from 4 windows of 2 periods; `finish` on
/// `…/commission/command` ends the learning; the node is stopped and started again on the same
/// `--state-dir`, and the commissioning it answers is the one it had.
/// `tests/python/commission_client.py` on `asset` through `endpoint` with `extra` arguments (the
/// records it streams, the diagnoses it waits for, a command): what it saw.
fn commission_client(
    endpoint: &str,
    asset: &str,
    out: &std::path::Path,
    extra: &[String],
) -> serde_json::Value {
    let run = Command::new("python3")
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/python/commission_client.py"
        ))
        .args(["--connect", endpoint, "--asset", asset, "--out"])
        .arg(out)
        .args(extra)
        .output()
        .expect("python client runs");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    serde_json::from_slice(&std::fs::read(out).expect("client output")).expect("json")
}

/// The assets file of the commissioning tests: the PHM helical gearbox as asset `c30`, both
/// accelerometers, 1.9-s node windows, a bin armed after 4 windows of 0.475 s.
fn commissioning_assets(dir: &std::path::Path) -> std::path::PathBuf {
    let gearbox = concat!(env!("CARGO_MANIFEST_DIR"), "/gearboxes/phm09-helical.toml");
    let path = dir.join("assets.toml");
    std::fs::write(
        &path,
        format!(
            "[[asset]]\nname = \"c30\"\ngearbox = \"{gearbox}\"\n\
             channels = [\"input_accel\", \"output_accel\"]\nwindow_s = 1.9\n\
             commission = {{ windows = 4, window_s = 0.475 }}\n"
        ),
    )
    .expect("assets file");
    path
}

#[test]
fn a_python_client_commissions_a_drivetrain_and_the_node_keeps_it_over_a_restart() {
    let Some(data) = phm_dir() else { return };
    ensure_python_packages();
    let dir = common::temp_dir("commission");
    let assets_file = commissioning_assets(&dir);
    let state_dir = dir.join("state");
    let endpoint = format!("tcp/127.0.0.1:{}", common::free_port());
    let start_node = || {
        start_assets_node(
            &endpoint,
            &assets_file,
            &["--state-dir".as_ref(), state_dir.as_ref()],
        )
    };
    let client = |out: &std::path::Path, extra: &[String]| -> serde_json::Value {
        commission_client(&endpoint, "c30", out, extra)
    };

    let node = start_node();
    let mut args: Vec<String> = ["--expect-diagnoses", "4", "--command", "finish"]
        .map(String::from)
        .to_vec();
    for r in ["helical1_30hz_High_1", "helical1_30hz_High_2"] {
        args.push(data.join(format!("{r}.csv.gz")).display().to_string());
    }
    let seen = client(&dir.join("learn.json"), &args);
    let log = stop_node(node);
    assert_eq!(seen["errors"].as_array().map(Vec::len), Some(0), "{seen}");
    let verdicts: Vec<&str> = seen["diagnosis"]
        .as_array()
        .expect("diagnoses")
        .iter()
        .filter_map(|d| d["verdict"].as_str())
        .collect();
    assert_eq!(verdicts, ["commissioning"; 4], "{seen}\n{log}");
    let before = &seen["before"][0];
    assert_eq!(before["asset"], "c30", "{seen}");
    assert_eq!(before["phase"], "learning", "{seen}");
    let bins = before["bins"].as_array().expect("bins");
    assert_eq!(bins.len(), 1, "{seen}");
    assert_eq!(
        (
            &bins[0]["state"],
            &bins[0]["source"],
            &bins[0]["windows"],
            &bins[0]["periods"]
        ),
        (
            &serde_json::json!("armed"),
            &serde_json::json!("commissioned"),
            &serde_json::json!(4),
            &serde_json::json!(2)
        ),
        "{seen}"
    );
    let after = &seen["after"][0];
    assert_eq!(after["phase"], "finished", "{seen}\n{log}");

    // Restarted on the same state folder: the node answers the same commissioning.
    let node = start_node();
    let again = client(&dir.join("again.json"), &[]);
    let log = stop_node(node);
    assert_eq!(&again["before"][0], after, "{again}\n{log}");
}

/// Which node answers for `asset` on `geartwin/*/status` (none yet: `None`).
fn owner_of(client: &zenoh::Session, asset: &str) -> Option<String> {
    use zenoh::Wait;
    let replies = client
        .get("geartwin/*/status")
        .timeout(Duration::from_secs(2))
        .wait()
        .ok()?;
    let mut owners = Vec::new();
    while let Ok(reply) = replies.recv() {
        let Ok(sample) = reply.result() else { continue };
        let Ok(v) = serde_json::from_slice::<serde_json::Value>(&sample.payload().to_bytes())
        else {
            continue;
        };
        let runs = v["assets"]
            .as_array()
            .is_some_and(|a| a.iter().any(|x| x["asset"] == asset));
        if runs {
            owners.push(v["node"].as_str().unwrap_or_default().to_string());
        }
    }
    (owners.len() == 1).then(|| owners.remove(0))
}

/// A commissioning survives the failover of its node: two nodes (own processes, own state
/// folders, one router) share the assets file; the owner learns one period of a PHM run and is
/// SIGKILLed; the other takes the asset over with the pending windows it heard as the
/// retained state, answers the same commissioning, and arms the bin on the second period
/// streamed to it.
#[test]
fn a_commissioning_survives_the_failover_of_its_node() {
    let Some(data) = phm_dir() else { return };
    ensure_python_packages();
    let dir = common::temp_dir("commission-failover");
    let assets_file = commissioning_assets(&dir);
    let endpoint = format!("tcp/127.0.0.1:{}", common::free_port());
    let mut router = Command::new(env!("CARGO_BIN_EXE_geartwin"))
        .args(["router", "--listen", &endpoint])
        .stderr(Stdio::null())
        .spawn()
        .expect("router starts");
    std::thread::sleep(Duration::from_millis(500));
    let mut nodes: std::collections::BTreeMap<String, std::process::Child> = ["na", "nb"]
        .into_iter()
        .map(|name| {
            let state = dir.join(name);
            let zenoh = [
                "--connect".as_ref(),
                endpoint.as_ref(),
                "--node".as_ref(),
                name.as_ref(),
            ];
            let extra = ["--state-dir".as_ref(), state.as_os_str()];
            (name.to_string(), assets_node(&zenoh, &assets_file, &extra))
        })
        .collect();
    let client = {
        use zenoh::Wait;
        zenoh::open(
            session::config(Role::Client, &SessionOptions::connect_to(&endpoint)).expect("config"),
        )
        .wait()
        .expect("client session")
    };
    let mut owner = None;
    common::wait_until(Duration::from_secs(20), || {
        owner = owner_of(&client, "c30");
        owner.is_some()
    });
    let owner = owner.expect("one node owns c30");
    let record = |r: &str| data.join(format!("{r}.csv.gz")).display().to_string();

    // The first period, learned by the owner.
    let args = [
        "--expect-diagnoses".into(),
        "4".into(),
        record("helical1_30hz_High_1"),
    ];
    let first = commission_client(&endpoint, "c30", &dir.join("first.json"), &args);
    let pending = first["before"][0].clone();
    assert_eq!(pending["phase"], "learning", "{first}");
    assert_eq!(pending["bins"][0]["state"], "learning", "{first}");
    assert_eq!(pending["bins"][0]["source"], "pending", "{first}");
    assert_eq!(pending["bins"][0]["periods"], 1, "{first}");

    // The owner dies; the survivor takes the asset with what it heard.
    let mut killed = nodes.remove(&owner).expect("the owner's process");
    let _ = killed.kill();
    let _ = killed.wait();
    let survivor = nodes.keys().next().expect("a survivor").clone();
    assert!(
        common::wait_until(Duration::from_secs(30), || owner_of(&client, "c30")
            .as_deref()
            == Some(survivor.as_str())),
        "{survivor} did not take c30 over from {owner}"
    );
    let taken = commission_client(&endpoint, "c30", &dir.join("taken.json"), &[]);
    assert_eq!(taken["before"][0], pending, "{taken}");

    // The second period, streamed to the survivor, arms the bin with both periods.
    let args = [
        "--expect-diagnoses".into(),
        "4".into(),
        record("helical1_30hz_High_2"),
    ];
    let second = commission_client(&endpoint, "c30", &dir.join("second.json"), &args);
    let bin = &second["before"][0]["bins"][0];
    assert_eq!(
        (&bin["state"], &bin["periods"]),
        (&serde_json::json!("armed"), &serde_json::json!(2)),
        "{second}"
    );
    for (_, child) in nodes {
        let log = stop_node(child);
        assert!(!log.contains("panicked"), "{log}");
    }
    let _ = router.kill();
    let _ = router.wait();
}
