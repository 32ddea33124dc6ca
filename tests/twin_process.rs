//! The node as its users run it: `geartwin twin` and `geartwin rig` as separate processes over
//! loopback Zenoh. SIGTERM finishes the recording (summary and index); SIGKILL leaves a file that
//! the crate's streaming reader and Python's non-seeking reader read up to the last flush;
//! `geartwin replay --diagnose` reproduces the live run's diagnoses and alarms.

mod board;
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

/// Issue 35's check, compressed to 300 s of stream at 5× real time: a pinion defect grows from
/// 0.05 as e^(t/102.3) (0.2 at 141.8 s, 0.7 at 270.0 s); at the window nearest the midpoint of
/// the two crossings the node's published median RUL is within 30 % of the truth and its 90 %
/// interval holds it; `geartwin prognose` over the recording gives the node's answers again.
#[test]
fn a_growing_defect_gets_a_remaining_life_that_holds_the_truth() {
    let dir = temp_dir("prognosis-live");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let profile = dir.join("growth.csv");
    let rows: String = (0..=60)
        .map(|k| {
            let t = 5.0 * k as f64;
            format!("{t},pinion,{:.6}\n", 0.05 * (t / 102.3).exp())
        })
        .collect();
    std::fs::write(&profile, format!("t_s,gear,severity\n{rows}")).expect("profile");
    let (t_a, t_f) = (102.3 * 4f64.ln(), 102.3 * 14f64.ln());
    let mcap = dir.join("life.mcap");
    let twin = start_twin(&endpoint, &mcap, "5");
    wait_for_file(&mcap);
    rig(
        &endpoint,
        &[
            "--duration",
            "300s",
            "--rate",
            "5",
            "--severity-profile",
            profile.to_str().expect("path"),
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

    let json = dir.join("prognose.json");
    let prognose = geartwin(&[
        "prognose",
        mcap.to_str().expect("path"),
        "--truth",
        profile.to_str().expect("path"),
        "--out-dir",
        dir.to_str().expect("path"),
        "--json",
        json.to_str().expect("path"),
    ]);
    let text = String::from_utf8_lossy(&prognose.stdout);
    assert!(
        prognose.status.success(),
        "{}",
        String::from_utf8_lossy(&prognose.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json).expect("json")).expect("json");
    let windows = report["wt01"]["windows"].as_array().expect("windows");
    let dated = windows.iter().filter(|w| !w["recorded"].is_null()).count();
    assert!(
        text.contains(&format!(
            "{dated} of {dated} windows equal the prognosis the node published"
        )),
        "{text}"
    );
    let t_mid = t_a + 0.5 * (t_f - t_a);
    let nearest = windows
        .iter()
        .min_by(|a, b| {
            let d =
                |w: &serde_json::Value| (w["time_ns"].as_f64().unwrap_or(0.0) * 1e-9 - t_mid).abs();
            d(a).total_cmp(&d(b))
        })
        .expect("a window");
    let t = nearest["time_ns"].as_f64().expect("time") * 1e-9;
    let truth = t_f - t;
    let p = &nearest["recorded"];
    let rul = p["rul_s"]
        .as_f64()
        .unwrap_or_else(|| panic!("no date at {t} s: {p}\n{text}"));
    let (low, high) = (
        p["rul_low_s"].as_f64().expect("low"),
        p["rul_high_s"].as_f64().expect("high"),
    );
    assert_eq!(p["component"], "pinion");
    assert!(
        (rul - truth).abs() < 0.3 * truth,
        "at {t} s: median {rul} s vs {truth} s\n{text}"
    );
    assert!(
        low <= truth && truth <= high,
        "at {t} s: [{low}, {high}] s vs {truth} s\n{text}"
    );
    assert!(dir.join("prognosis-wt01.svg").exists(), "the α–λ chart");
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

// ---- a fleet: `geartwin router`, three nodes, a rig of six assets ---------------------------

use geartwin::stream::keys;
use geartwin::stream::session::{self, Role, SessionOptions};
use geartwin::twin::fleet::assignment::{assign, Member};
use std::collections::{BTreeMap, BTreeSet};
use std::sync::{Arc, Mutex};
use zenoh::Wait;

const NODES: [&str; 3] = ["fleet-a", "fleet-b", "fleet-c"];

/// Kills every process it was given when dropped, so a failed assertion leaves no node running
/// (and holding the test's output pipes).
#[derive(Default)]
struct KillOnDrop(Mutex<Vec<u32>>);

impl KillOnDrop {
    fn watch(&self, child: Child) -> Child {
        self.0.lock().expect("lock").push(child.id());
        child
    }
}

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        for pid in self.0.lock().map(|p| p.clone()).unwrap_or_default() {
            let _ = Command::new("kill")
                .args(["-KILL", &pid.to_string()])
                .status();
        }
    }
}

fn start_fleet_node(endpoint: &str, name: &str, dir: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_geartwin"))
        .args([
            "twin",
            "--node",
            name,
            "--connect",
            endpoint,
            "--hop-s",
            "5",
            "--wait-for-banks",
            "--state-dir",
        ])
        .arg(dir.join(name))
        .arg("--cache")
        .arg(shared_cache())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("twin starts")
}

/// (asset → (answering node, epoch, non-normal alarms)) from the status queryables.
type Statuses = BTreeMap<String, (String, u64, Vec<(String, String, String)>)>;

fn statuses(client: &zenoh::Session) -> Statuses {
    let mut out = Statuses::new();
    let replies = client
        .get("geartwin/*/status")
        .timeout(Duration::from_secs(3))
        .wait()
        .expect("status query");
    while let Ok(reply) = replies.recv() {
        let Ok(sample) = reply.result() else { continue };
        let v: serde_json::Value =
            serde_json::from_slice(&sample.payload().to_bytes()).expect("status json");
        for a in v["assets"].as_array().expect("assets") {
            let alarms = a["alarms"]
                .as_array()
                .expect("alarms")
                .iter()
                .filter(|x| x["state"] != "normal")
                .map(|x| {
                    let w = |k: &str| x[k].as_str().unwrap_or_default().to_string();
                    (w("location"), w("level"), w("state"))
                })
                .collect();
            let prev = out.insert(
                a["asset"].as_str().expect("asset").to_string(),
                (
                    v["node"].as_str().expect("node").to_string(),
                    a["ownership_epoch"].as_u64().expect("epoch"),
                    alarms,
                ),
            );
            assert!(prev.is_none(), "two nodes answer for {}", a["asset"]);
        }
    }
    out
}

fn pinion_raised(alarms: &[(String, String, String)], state: &str) -> bool {
    ["alert", "danger"].iter().all(|level| {
        alarms
            .iter()
            .any(|(l, lv, s)| l == "pinion" && lv == level && s == state)
    })
}

/// The fleet as a site runs it, each part its own process (issue 12): a router, three nodes
/// with state folders, a rig of six assets with a pinion defect.
/// - Every asset is diagnosed by exactly the node the pure assignment names, once per window,
///   and every output names that node.
/// - A SIGKILLed node's assets are taken over within the lease with their alarms as they were
///   (unacknowledged, not raised again when frames come back), at epoch 2.
/// - An acknowledgement through the owner stays through a restart of every node: the restarted
///   fleet answers `…/status` with the same alarm states before any frame arrives.
#[test]
fn a_fleet_shares_the_assets_survives_a_sigkill_and_a_full_restart_with_every_alarm() {
    let dir = temp_dir("fleet");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let guard = KillOnDrop::default();
    let mut router = guard.watch(
        Command::new(env!("CARGO_BIN_EXE_geartwin"))
            .args(["router", "--listen", &endpoint])
            .stderr(Stdio::null())
            .spawn()
            .expect("router starts"),
    );
    std::thread::sleep(Duration::from_millis(500));
    let mut nodes: BTreeMap<&str, Child> = NODES
        .iter()
        .map(|n| (*n, guard.watch(start_fleet_node(&endpoint, n, &dir))))
        .collect();
    let client = zenoh::open(
        session::config(Role::Client, &SessionOptions::connect_to(&endpoint)).expect("config"),
    )
    .wait()
    .expect("client session");
    let seen: Arc<Mutex<Vec<serde_json::Value>>> = Arc::default();
    let s = seen.clone();
    let _outputs = client
        .declare_subscriber("geartwin/*/diagnosis")
        .callback(move |sample| {
            if let Ok(v) = serde_json::from_slice(&sample.payload().to_bytes()) {
                s.lock().expect("lock").push(v);
            }
        })
        .wait()
        .expect("subscriber");
    let events: Arc<Mutex<Vec<serde_json::Value>>> = Arc::default();
    let e = events.clone();
    let _alarms = client
        .declare_subscriber("geartwin/*/alarm")
        .callback(move |sample| {
            if let Ok(v) = serde_json::from_slice(&sample.payload().to_bytes()) {
                e.lock().expect("lock").push(v);
            }
        })
        .wait()
        .expect("subscriber");
    let members = || {
        let replies = client
            .liveliness()
            .get(keys::all_fleet_members("geartwin"))
            .timeout(Duration::from_secs(2))
            .wait()
            .expect("liveliness");
        let mut m = Vec::new();
        while let Ok(r) = replies.recv() {
            if let Ok(s) = r.result() {
                if let Some((n, c)) = keys::member_of("geartwin", s.key_expr().as_str()) {
                    m.push(Member {
                        node: n.to_string(),
                        capacity: c,
                    });
                }
            }
        }
        m
    };
    let mut fleet = Vec::new();
    assert!(
        common::wait_until(Duration::from_secs(20), || {
            fleet = members();
            fleet.len() == 3
        }),
        "three members: {fleet:?}"
    );
    let assets: Vec<String> = (1..=6).map(|i| format!("rig-{i:02}")).collect();
    let expected = assign(&fleet, &assets);
    assert!(expected.unowned.is_empty());
    rig_assets(
        &endpoint,
        &["--duration", "30s", "--rate", "2", "--seed", "3"],
    );
    // Every asset's pinion alarms are up (the first windows wait for the bank).
    let mut st = Statuses::new();
    assert!(
        common::wait_until(Duration::from_secs(240), || {
            st = statuses(&client);
            st.len() == 6
                && st
                    .values()
                    .all(|(_, _, a)| pinion_raised(a, "unacknowledged"))
        }),
        "alarms raised on every asset: {st:?}"
    );
    for (asset, (node, epoch, _)) in &st {
        assert_eq!(
            node, &expected.owner[asset],
            "{asset} is answered by its owner"
        );
        assert_eq!(*epoch, 1, "{asset}");
    }
    let diagnoses = seen.lock().expect("lock").clone();
    let mut windows = BTreeSet::new();
    for d in &diagnoses {
        let asset = d["asset"].as_str().expect("asset");
        assert_eq!(
            d["node"].as_str(),
            Some(expected.owner[asset].as_str()),
            "{d}"
        );
        assert_eq!(d["ownership_epoch"], 1);
        let w = d["window_index"].as_u64().expect("window");
        assert!(
            windows.insert((asset.to_string(), w)),
            "{asset} window {w} diagnosed twice"
        );
    }
    assert!(diagnoses.len() >= 6 * 4, "{} diagnoses", diagnoses.len());
    python_late_joiner_sees(&endpoint, &st);

    // SIGKILL the node with the most assets; the survivors take them with their alarms.
    let loads = expected.loads(&fleet);
    let (victim, _) = loads.iter().max_by_key(|(_, n)| **n).expect("a node");
    let victim = victim.clone();
    let moved: Vec<String> = expected.of(&victim).map(str::to_string).collect();
    let mut killed = nodes.remove(victim.as_str()).expect("victim");
    signal(&killed, "-KILL");
    let _ = killed.wait();
    let killed_at = Instant::now();
    let raised_before = events.lock().expect("lock").len();
    assert!(
        common::wait_until(Duration::from_secs(30), || {
            st = statuses(&client);
            st.len() == 6 && moved.iter().all(|a| st[a].0 != victim)
        }),
        "taken over: {st:?}"
    );
    eprintln!(
        "{} assets of {victim} taken over in {:.1} s",
        moved.len(),
        killed_at.elapsed().as_secs_f64()
    );
    for a in &moved {
        let (node, epoch, alarms) = &st[a];
        assert_ne!(node, &victim);
        assert_eq!(*epoch, 2, "{a}: one handover");
        assert!(pinion_raised(alarms, "unacknowledged"), "{a}: {alarms:?}");
    }
    // Frames again: the taken-over alarms go on, and are not raised a second time.
    rig_assets(
        &endpoint,
        &["--duration", "20s", "--rate", "2", "--seed", "4"],
    );
    std::thread::sleep(Duration::from_secs(3));
    let after: Vec<serde_json::Value> = events.lock().expect("lock")[raised_before..].to_vec();
    for e in &after {
        let asset = e["asset"].as_str().expect("asset");
        if moved.iter().any(|a| a == asset) {
            assert_ne!(
                (e["previous_state"].as_str(), e["state"].as_str()),
                (Some("normal"), Some("unacknowledged")),
                "raised again after the handover: {e}"
            );
            assert_eq!(e["ownership_epoch"], 2, "{e}");
        }
    }
    let taken: Vec<serde_json::Value> = seen
        .lock()
        .expect("lock")
        .iter()
        .filter(|d| moved.iter().any(|a| d["asset"] == a.as_str()) && d["ownership_epoch"] == 2)
        .cloned()
        .collect();
    assert!(
        !taken.is_empty(),
        "the new owners diagnose the taken-over assets"
    );

    // An operator acknowledges one alarm; then every node restarts.
    let acked = &moved[0];
    let ack = serde_json::json!({"asset": acked, "location": "pinion", "level": "alert",
        "user": "ana", "action": "acknowledge"});
    client
        .put(keys::alarm_ack("geartwin", acked), ack.to_string())
        .wait()
        .expect("ack");
    assert!(
        common::wait_until(Duration::from_secs(10), || {
            st = statuses(&client);
            st[acked]
                .2
                .iter()
                .any(|(l, lv, s)| l == "pinion" && lv == "alert" && s == "acknowledged")
        }),
        "acknowledged: {st:?}"
    );
    let before: BTreeMap<String, Vec<(String, String, String)>> = st
        .iter()
        .map(|(a, (_, _, al))| (a.clone(), al.clone()))
        .collect();

    // The killed node comes back and takes its share again (the assignment of three members),
    // each asset continuing from its state, the acknowledgement included.
    nodes.insert(
        NODES
            .iter()
            .copied()
            .find(|n| *n == victim)
            .expect("victim"),
        guard.watch(start_fleet_node(&endpoint, &victim, &dir)),
    );
    assert!(
        common::wait_until(Duration::from_secs(30), || {
            st = statuses(&client);
            st.len() == 6 && st.iter().all(|(a, (n, _, _))| *n == expected.owner[a])
        }),
        "the rejoined node took its share back: {st:?}"
    );
    for a in &moved {
        assert_eq!(st[a].1, 3, "{a}: handed back, epoch 3");
    }
    for (asset, alarms) in &before {
        assert_eq!(&st[asset].2, alarms, "{asset} after the handback");
    }

    // A damaged state file on one node: reported and set aside at the restart, never a crash;
    // the other nodes' copies keep the asset's state.
    let damaged = dir.join(NODES[0]).join(format!("{}.state.json", assets[0]));
    for (_, n) in nodes.iter() {
        signal(n, "-TERM");
    }
    for (_, mut n) in std::mem::take(&mut nodes) {
        let out = n.wait().expect("node exits");
        assert!(out.success(), "a node failed on SIGTERM");
    }
    std::fs::write(&damaged, b"{\"version\": 1, \"asset\": \"rig-0").expect("damage a file");
    let nodes: Vec<Child> = NODES
        .iter()
        .map(|n| guard.watch(start_fleet_node(&endpoint, n, &dir)))
        .collect();
    let mut restarted = Statuses::new();
    assert!(
        common::wait_until(Duration::from_secs(20), || {
            restarted = statuses(&client);
            restarted.len() == 6
        }),
        "the restarted fleet answers for every asset: {restarted:?}"
    );
    for (asset, alarms) in &before {
        assert_eq!(&restarted[asset].2, alarms, "{asset} after the restart");
    }
    let set_aside = std::fs::read_dir(dir.join(NODES[0]))
        .expect("state dir")
        .filter_map(|e| e.ok())
        .any(|e| e.file_name().to_string_lossy().contains(".damaged-"));
    assert!(set_aside, "the damaged state file was not set aside");
    for mut n in nodes {
        signal(&n, "-TERM");
        let _ = n.wait();
    }
    signal(&router, "-TERM");
    let _ = router.wait();
}

fn rig_assets(endpoint: &str, extra: &[&str]) {
    let mut args = vec![
        "rig",
        "--connect",
        endpoint,
        "--assets",
        "6",
        "--defect",
        "pinion:0.6@5s",
    ];
    args.extend_from_slice(extra);
    let out = geartwin(&args);
    assert!(
        out.status.success(),
        "rig: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A Python monitoring system that connects late gets the current alarm state of every asset at
/// once, from the owners' status and from the retained states, the same as `st`.
fn python_late_joiner_sees(endpoint: &str, st: &Statuses) {
    common::ensure_python_packages(
        "import importlib.metadata as m, zenoh; assert m.version('eclipse-zenoh').startswith('1.10.')",
        &["eclipse-zenoh==1.10.2"],
    );
    let out = Command::new("python3")
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/python/fleet_client.py"
        ))
        .args(["--connect", endpoint, "--seconds", "1"])
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["errors"], serde_json::json!([]), "{v}");
    for (asset, (node, epoch, alarms)) in st {
        let status = &v["status"][asset];
        assert_eq!(status["node"], node.as_str(), "{v}");
        assert_eq!(status["epoch"], *epoch, "{v}");
        let state = &v["state"][asset];
        assert_eq!(state["node"], node.as_str(), "{v}");
        for (loc, level, shown) in alarms {
            let k = format!("{loc}/{level}");
            assert_eq!(status["alarms"][&k], shown.as_str(), "{asset} {k}: {v}");
            assert_eq!(state["alarms"][&k], shown.as_str(), "{asset} {k}: {v}");
        }
    }
}

/// Two nodes building the same signature bank at once (two `geartwin signatures build` into one
/// fresh cache folder): both finish, the folder holds one whole bank and no temporary file, and
/// a third run takes it from the cache with the same signatures as both builders printed.
#[test]
fn two_processes_building_the_same_bank_at_once_leave_one_whole_file() {
    let dir = temp_dir("bank-race");
    let cache = dir.join("cache");
    let build = || {
        Command::new(env!("CARGO_BIN_EXE_geartwin"))
            .args(["signatures", "build", "--duration-s", "2", "--cache-dir"])
            .arg(&cache)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("build starts")
    };
    let (a, b) = (build(), build());
    let outputs: Vec<String> = [a, b]
        .into_iter()
        .map(|c| {
            let out = c.wait_with_output().expect("build ends");
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            String::from_utf8_lossy(&out.stdout).into_owned()
        })
        .collect();
    let files: Vec<String> = std::fs::read_dir(&cache)
        .expect("cache")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    assert!(
        files[0].starts_with("bank-") && files[0].ends_with(".json"),
        "{files:?}"
    );
    let text = std::fs::read_to_string(cache.join(&files[0])).expect("bank");
    serde_json::from_str::<serde_json::Value>(&text).expect("a whole JSON bank");
    let third = geartwin(&[
        "signatures",
        "build",
        "--duration-s",
        "2",
        "--cache-dir",
        cache.to_str().expect("path"),
    ]);
    let third = String::from_utf8_lossy(&third.stdout).into_owned();
    assert!(third.starts_with("cached bank"), "{third}");
    let table = |s: &str| s.lines().skip(1).collect::<Vec<_>>().join("\n");
    for built in &outputs {
        assert!(
            built.starts_with("built bank") || built.starts_with("cached bank"),
            "{built}"
        );
        assert_eq!(table(built), table(&third));
    }
}
