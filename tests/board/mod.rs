//! The operator board and the Foxglove live view as users meet them: `geartwin twin --http
//! --foxglove --board-config` and `geartwin rig` as separate processes, the pages in a real
//! headless Chromium (`tests/python/board_browser.py`, Playwright for Python driving Debian's
//! /usr/bin/chromium), the live view through a Foxglove WebSocket client
//! (`tests/python/foxglove_client.py`), and the node's alarm state checked through `…/status`.

use std::io::Write;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use geartwin::alarm::{AlarmCommand, AlarmState, CommandAction, Level, Location};
use geartwin::record::reader::read_recording;
use geartwin::stream::keys;
use geartwin::stream::messages::NodeStatus;
use geartwin::stream::schemas;
use geartwin::stream::session::{self, Role, SessionOptions};
use zenoh::Wait;

use super::common::{ensure_python_packages, free_port, shared_cache, temp_dir, wait_until};

const BOARD_TOML: &str = r#"
[[user]]
name = "anna"
password = "operator-password"
role = "operator"

[[user]]
name = "victor"
password = "viewer-password"
role = "viewer"
"#;

/// Kills the child when the test ends, passed or not.
struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn python(script: &str, args: &[&str], timeout: Duration) -> serde_json::Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/python/");
    let mut child = Command::new("python3")
        .arg(format!("{path}{script}"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python3 runs");
    let started = Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if started.elapsed() > timeout {
            let _ = child.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    let out = child.wait_with_output().expect("output");
    assert!(
        out.status.success(),
        "{script}: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().last().expect("a JSON line");
    serde_json::from_str(line).unwrap_or_else(|e| panic!("{script} printed {line}: {e}"))
}

/// One HTTP/1.1 request on loopback, `Connection: close`: (status, body).
fn http_request(port: u16, method: &str, path: &str, body: &str) -> (u16, String) {
    use std::io::Read;
    let mut s = std::net::TcpStream::connect(("127.0.0.1", port)).expect("connect");
    s.set_read_timeout(Some(Duration::from_secs(10)))
        .expect("timeout");
    let request = format!(
        "{method} {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    s.write_all(request.as_bytes()).expect("send");
    let mut answer = String::new();
    let _ = s.read_to_string(&mut answer);
    let status = answer
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = answer
        .split_once("\r\n\r\n")
        .map(|(_, b)| b.to_string())
        .unwrap_or_default();
    (status, body)
}

fn wait_for_port(port: u16) {
    let ok = wait_until(Duration::from_secs(60), || {
        std::net::TcpStream::connect(("127.0.0.1", port)).is_ok()
    });
    assert!(ok, "nothing listens on {port}");
}

fn pinion_alarm_states(endpoint: &str, asset: &str) -> Vec<(Level, AlarmState)> {
    let client =
        session::open(Role::Client, &SessionOptions::connect_to(endpoint)).expect("client");
    let replies = client
        .get(keys::status("geartwin", asset))
        .timeout(Duration::from_secs(5))
        .wait()
        .expect("status query");
    let mut states = Vec::new();
    while let Ok(reply) = replies.recv() {
        if let Ok(sample) = reply.result() {
            let status: NodeStatus =
                serde_json::from_slice(&sample.payload().to_bytes()).expect("NodeStatus");
            for a in status.assets.iter().filter(|a| a.asset == asset) {
                states.extend(
                    a.alarms
                        .iter()
                        .filter(|x| x.location == Location::Pinion)
                        .map(|x| (x.level, x.state)),
                );
            }
        }
    }
    states
}

#[test]
fn the_board_in_chromium_shows_the_alarm_acknowledges_it_and_refuses_a_viewer() {
    ensure_python_packages(
        "import playwright.sync_api, websockets.sync.client",
        &["playwright==1.66.1", "websockets==13.1"],
    );
    assert!(
        std::path::Path::new("/usr/bin/chromium").exists(),
        "Debian's chromium is needed (apt-get install chromium; .ci/run installs it)"
    );
    let dir = temp_dir("board");
    let config = dir.join("board.toml");
    std::fs::File::create(&config)
        .and_then(|mut f| f.write_all(BOARD_TOML.as_bytes()))
        .expect("board.toml");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let (http, foxglove) = (free_port(), free_port());
    let mcap = dir.join("board.mcap");
    let twin = Killed(
        Command::new(env!("CARGO_BIN_EXE_geartwin"))
            .args([
                "twin",
                "--listen",
                &endpoint,
                "--node",
                "board-node",
                "--hop-s",
                "2.5",
            ])
            .args(["--wait-for-banks", "--cache"])
            .arg(shared_cache())
            .arg("--record")
            .arg(&mcap)
            .args(["--http", &format!("127.0.0.1:{http}")])
            .args(["--foxglove", &format!("127.0.0.1:{foxglove}")])
            .arg("--board-config")
            .arg(&config)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("twin starts"),
    );
    wait_for_port(http);
    // A pinion defect of 0.35 from 3 s: above the alert limit (0.2), below danger (0.5).
    let _rig = Killed(
        Command::new(env!("CARGO_BIN_EXE_geartwin"))
            .args([
                "rig",
                "--connect",
                &endpoint,
                "--asset",
                "wt01",
                "--seed",
                "5",
            ])
            .args([
                "--duration",
                "120s",
                "--rate",
                "2",
                "--defect",
                "pinion:0.35@3s",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("rig starts"),
    );
    let out = dir.join("shots");
    std::fs::create_dir_all(&out).expect("shots dir");
    let url = format!("http://127.0.0.1:{http}/");
    let seen = python(
        "board_browser.py",
        &[
            "--url",
            &url,
            "--asset",
            "wt01",
            "--out",
            out.to_str().expect("path"),
            "--operator",
            "anna:operator-password",
            "--viewer",
            "victor:viewer-password",
        ],
        Duration::from_secs(300),
    );
    eprintln!("browser saw: {seen}");
    assert_eq!(seen["errors"], serde_json::json!([]), "console errors");
    assert_eq!(seen["page_mentions_pinion_alarm"], true);
    assert!(seen["alarm_row"]
        .as_str()
        .is_some_and(|r| r.contains("pinion")));
    assert!(seen["fleet_canvas_svg"].as_u64() >= Some(2), "{seen}");
    assert!(seen["asset_canvas_svg"].as_u64() >= Some(6), "{seen}");
    // A drawn chart has its axes, grid, series and labels: many colours; a blank one one or two.
    for chart in [
        "fleet_trend_colours",
        "sparkline_colours",
        "severity-chart_colours",
        "hi-chart_colours",
        "spectrum-chart_colours",
        "residual-chart_colours",
        "poincare-mesh_colours",
        "poincare-forcing_colours",
        "prognosis-chart_colours",
    ] {
        assert!(
            seen[chart].as_u64() > Some(4),
            "{chart} looks blank: {seen}"
        );
    }
    // The pinion's prognosis is shown: no date yet, or (the step at the defect's onset reads
    // as growth over the first windows after the alert; README, "Prognostics") a date with its
    // interval against the threshold.
    assert!(
        seen["prognosis_text"]
            .as_str()
            .is_some_and(|t| t.starts_with("pinion: ")
                && (t.contains("no date") || t.contains("fails (S = 0.70) in"))),
        "{seen}"
    );
    assert_eq!(seen["download_status"], 200);
    assert_eq!(seen["download_magic"], "894d434150300d0a", "MCAP magic");
    assert!(
        seen["after_ack"]
            .as_str()
            .is_some_and(|t| t.replace("unacknowledged", "").contains("acknowledged")),
        "{seen}"
    );
    assert!(
        seen["command_result"]
            .as_str()
            .is_some_and(|r| r.contains("sent as anna")),
        "{seen}"
    );
    assert_eq!(
        seen["viewer_buttons"], 0,
        "a viewer is offered no Acknowledge"
    );
    assert_eq!(seen["viewer_post_status"], 403);
    assert_eq!(seen["anonymous_status"], 401);

    // The click reached the node: its status says acknowledged (or a later state the alarm
    // took after it, never unacknowledged at the alert level).
    let acknowledged = wait_until(Duration::from_secs(20), || {
        pinion_alarm_states(&endpoint, "wt01")
            .iter()
            .any(|&(level, state)| level == Level::Alert && state == AlarmState::Acknowledged)
    });
    assert!(
        acknowledged,
        "node status: {:?}",
        pinion_alarm_states(&endpoint, "wt01")
    );

    let fox = python(
        "foxglove_client.py",
        &[
            "--url",
            &format!("ws://127.0.0.1:{foxglove}"),
            "--asset",
            "wt01",
        ],
        Duration::from_secs(120),
    );
    eprintln!("Foxglove client saw: {fox}");
    for (topic, schema) in [
        ("geartwin/wt01/diagnosis", "Diagnosis"),
        ("geartwin/wt01/view", "AssetView"),
        ("geartwin/wt01/twin", "TwinState"),
    ] {
        let c = &fox["channels"][topic];
        assert_eq!(c["encoding"], "json", "{topic}: {fox}");
        assert_eq!(c["schemaEncoding"], "jsonschema", "{topic}");
        assert_eq!(c["schemaName"], schema, "{topic}");
        assert_eq!(c["schema_title"], schema, "{topic}");
    }
    for topic in ["geartwin/wt01/diagnosis", "geartwin/wt01/view"] {
        let m = &fox["messages"][topic];
        assert!(m["count"].as_u64() >= Some(1), "{topic}: {fox}");
        assert_eq!(
            m["missing"],
            serde_json::json!([]),
            "{topic}: required fields"
        );
    }
    assert_eq!(fox["messages"]["geartwin/wt01/view"]["parallel"], true);

    // `geartwin board` as its own process, started after the alarm: it learns the state from
    // the node's status, and its Shelve reaches the node.
    let board_port = free_port();
    let _board = Killed(
        Command::new(env!("CARGO_BIN_EXE_geartwin"))
            .args(["board", "--connect", &endpoint])
            .args(["--http", &format!("127.0.0.1:{board_port}")])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("board starts"),
    );
    wait_for_port(board_port);
    let learnt = wait_until(Duration::from_secs(30), || {
        let (status, body) = http_request(board_port, "GET", "/api/fleet", "");
        let fleet: serde_json::Value = serde_json::from_str(&body).unwrap_or_default();
        status == 200
            && fleet["alarms"].as_array().is_some_and(|rows| {
                rows.iter().any(|r| {
                    r["asset"] == "wt01"
                        && r["location"] == "pinion"
                        && r["state"] == "acknowledged"
                })
            })
    });
    assert!(
        learnt,
        "{:?}",
        http_request(board_port, "GET", "/api/fleet", "")
    );
    let shelve = r#"{"asset":"wt01","location":"pinion","level":"alert","action":"shelve","shelve_s":600,"reason":"inspection booked","user":"ben"}"#;
    let (status, body) = http_request(board_port, "POST", "/api/command", shelve);
    assert_eq!(status, 202, "{body}");
    let (status, body) = http_request(
        board_port,
        "POST",
        "/api/command",
        r#"{"asset":"wt01","location":"pinion","level":"alert","action":"shelve","shelve_s":600}"#,
    );
    assert_eq!(status, 422, "a shelve without a reason: {body}");
    assert!(body.contains("reason"), "{body}");
    let (status, _) = http_request(board_port, "POST", "/api/command", "{not json");
    assert_eq!(status, 400);
    let (status, _) = http_request(
        board_port,
        "GET",
        "/api/assets/wt01/recording.mcap?minutes=0",
        "",
    );
    assert_eq!(status, 400);
    let shelved = wait_until(Duration::from_secs(20), || {
        pinion_alarm_states(&endpoint, "wt01")
            .iter()
            .any(|&(level, state)| level == Level::Alert && state == AlarmState::Shelved)
    });
    assert!(shelved, "{:?}", pinion_alarm_states(&endpoint, "wt01"));

    // The commands are in the node's recording with the users' names.
    let mut twin = twin;
    let _ = Command::new("kill")
        .args(["-TERM", &twin.0.id().to_string()])
        .status();
    let ok = wait_until(Duration::from_secs(30), || {
        twin.0.try_wait().ok().flatten().is_some()
    });
    assert!(ok, "twin stops on SIGTERM");
    let recording = read_recording(&mcap).expect("recording reads");
    let commands: Vec<AlarmCommand> = recording
        .messages
        .iter()
        .filter(|m| m.schema_name == schemas::ALARM_COMMAND.name)
        .filter_map(|m| serde_json::from_slice(&m.data).ok())
        .collect();
    assert!(
        commands
            .iter()
            .any(|c| c.user == "anna" && c.action == CommandAction::Acknowledge),
        "{commands:?}"
    );
    assert!(
        commands
            .iter()
            .any(|c| c.user == "ben" && c.comment.as_deref() == Some("inspection booked")),
        "{commands:?}"
    );
    std::mem::drop(twin);
}
