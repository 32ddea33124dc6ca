//! The documented secure configuration (`docs/production/`), in process on loopback: TLS on every
//! link, user/password authentication, access control with default deny.
//!
//! Each test makes a CA and certificates with `docs/production/make-certs.sh`, copies the example
//! users file, and opens the documented JSON5 files through `session::config` (as `--zenoh-config`
//! does) with only `/etc/geartwin/` moved to the temp folder and the endpoints moved to free
//! loopback ports. Multicast scouting is off in every file.
//!
//! - `the_node_refuses_strangers_and_keeps_viewers_from_commanding`: clients straight to the node
//!   (`node.json5`): without credentials, with a wrong password, over plain TCP, or without the
//!   CA no session opens; a `viewer` receives diagnoses, the status reply and the liveliness
//!   token, but its acknowledge and shelve never reach the node; the same commands from the
//!   `operator` do; frames come from a `daq` client.
//! - `the_router_enforces_the_same_roles_for_a_node_behind_it`: the production topology
//!   (`router.json5`, the node a peer of it, the clients connected to the router only).

mod common;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

use geartwin::alarm::{AlarmEvent, AlarmState, Level, Location};
use geartwin::rig::publisher::{publish_rig, Rate};
use geartwin::rig::RigAsset;
use geartwin::stream::keys;
use geartwin::stream::messages::{DiagnosisMessage, NodeStatus};
use geartwin::stream::session::{self, Role, SessionOptions};
use geartwin::twin::node::{NodeConfig, TwinNode};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

const PREFIX: &str = "geartwin";

type Fifo = zenoh::handlers::FifoChannelHandler<Sample>;

// ---------------------------------------------------------------------------------------------
// What zenoh's access control logs (trace level, target
// `zenoh::net::routing::interceptor::access_control`): every decision names the message kind, the
// flow and the key, so a test can tell that a put was dropped by the ACL and not lost elsewhere.

#[derive(Clone)]
struct LogBuffer(Arc<Mutex<Vec<u8>>>);

impl Write for LogBuffer {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if let Ok(mut b) = self.0.lock() {
            b.extend_from_slice(buf);
        }
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

fn acl_log() -> &'static LogBuffer {
    static LOG: OnceLock<LogBuffer> = OnceLock::new();
    LOG.get_or_init(|| {
        let buffer = LogBuffer(Arc::new(Mutex::new(Vec::new())));
        let writer = buffer.clone();
        let _ = tracing_subscriber::fmt()
            .with_env_filter(tracing_subscriber::EnvFilter::new(
                "zenoh::net::routing::interceptor::access_control=trace",
            ))
            .with_ansi(false)
            .with_writer(move || writer.clone())
            .try_init();
        buffer
    })
}

fn acl_log_lines(needle: &str) -> Vec<String> {
    let text = acl_log()
        .0
        .lock()
        .map(|b| String::from_utf8_lossy(&b).into_owned())
        .unwrap_or_default();
    text.lines()
        .filter(|l| l.contains(needle))
        .map(str::to_string)
        .collect()
}

// ---------------------------------------------------------------------------------------------
// The documented files, made runnable in a temp folder.

fn docs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/production")
}

/// Certificates, users file and the five JSON5 files with `/etc/geartwin/` moved to `dir`.
fn prepare(name: &str) -> PathBuf {
    let dir = common::temp_dir(name);
    let tls = dir.join("tls");
    let script = docs().join("make-certs.sh");
    for args in [
        ["node", "node.site-a.example"],
        ["router", "router.site-a.example"],
    ] {
        let out = Command::new("bash")
            .arg(&script)
            .arg("-d")
            .arg(&tls)
            .args(args)
            .args(["localhost", "127.0.0.1"])
            .output()
            .expect("bash runs make-certs.sh");
        assert!(
            out.status.success(),
            "make-certs.sh {args:?} failed (is openssl installed?): {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    std::fs::create_dir_all(dir.join("zenoh")).expect("zenoh dir");
    std::fs::copy(
        docs().join("users.txt.example"),
        dir.join("zenoh/users.txt"),
    )
    .expect("users file");
    let root = format!("{}/", dir.display());
    for file in [
        "node.json5",
        "router.json5",
        "viewer.json5",
        "operator.json5",
        "daq.json5",
    ] {
        let text = std::fs::read_to_string(docs().join(file)).expect("documented config");
        assert!(
            text.contains("/etc/geartwin/"),
            "{file} names no /etc/geartwin/ path"
        );
        std::fs::write(dir.join(file), text.replace("/etc/geartwin/", &root)).expect("write");
    }
    dir
}

/// `file` opened as `--zenoh-config` opens it, then `edits` (key, JSON5 value) applied.
fn config(dir: &Path, file: &str, role: Role, edits: &[(&str, String)]) -> zenoh::Config {
    let options = SessionOptions {
        config_file: Some(dir.join(file)),
        ..SessionOptions::default()
    };
    let mut c = session::config(role, &options).expect("the documented config parses");
    assert_eq!(
        c.get_json("scouting/multicast/enabled").expect("key"),
        "false",
        "{file}"
    );
    for (key, value) in edits {
        c.insert_json5(key, value)
            .unwrap_or_else(|e| panic!("{file}: {key} = {value}: {e}"));
    }
    c
}

fn endpoints(list: &[String]) -> String {
    serde_json::to_string(list).expect("json")
}

fn client_config(
    dir: &Path,
    file: &str,
    endpoint: &str,
    edits: &[(&str, String)],
) -> zenoh::Config {
    let mut all = vec![("connect/endpoints", endpoints(&[endpoint.to_string()]))];
    all.extend(edits.iter().cloned());
    config(dir, file, Role::Client, &all)
}

fn open(what: &str, c: zenoh::Config) -> Session {
    zenoh::open(c)
        .wait()
        .unwrap_or_else(|e| panic!("{what}: session does not open: {e}"))
}

/// A session that must not get in: opening fails, or (if it ever opened) it has no router or peer
/// and nothing answers it.
fn assert_refused(what: &str, c: zenoh::Config) {
    match zenoh::open(c).wait() {
        Err(e) => eprintln!("{what}: refused as expected: {e}"),
        Ok(s) => {
            let linked = common::wait_until(Duration::from_secs(2), || {
                s.info().routers_zid().wait().next().is_some()
                    || s.info().peers_zid().wait().next().is_some()
            });
            assert!(!linked, "{what}: the session reached the node");
            let replies = s
                .get(format!("{PREFIX}/*/status"))
                .timeout(Duration::from_secs(2))
                .wait()
                .expect("query");
            assert!(
                replies
                    .recv_timeout(Duration::from_secs(3))
                    .ok()
                    .flatten()
                    .is_none(),
                "{what}: got a status reply"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Rig, node, helpers (as tests/twin_node.rs).

fn rig(asset: &str, duration_s: f64) -> RigAsset {
    common::rig(asset, 7, duration_s, vec![common::pinion_defect(0.4, 0.0)])
}

fn start_node(session: &Session, name: &str) -> TwinNode {
    let settings = common::twin_settings(5.0);
    let banks = common::banks(&settings);
    TwinNode::start(
        session.clone(),
        NodeConfig::new(settings, name),
        banks,
        None,
    )
    .expect("node")
}

fn decode_all<T: serde::de::DeserializeOwned>(sub: &zenoh::pubsub::Subscriber<Fifo>) -> Vec<T> {
    let mut out = Vec::new();
    while let Ok(Some(sample)) = sub.try_recv() {
        out.push(serde_json::from_slice(&sample.payload().to_bytes()).expect("decodes"));
    }
    out
}

fn alarm_state(
    node: &TwinNode,
    asset: &str,
    location: &Location,
    level: Level,
) -> Option<AlarmState> {
    node.status()
        .assets
        .iter()
        .find(|a| a.asset == asset)?
        .alarms
        .iter()
        .find(|x| x.location == *location && x.level == level)
        .map(|x| x.state)
}

/// The status of `asset` as `client` gets it from the queryable (one reply), if any.
fn query_status(client: &Session, asset: &str) -> Option<NodeStatus> {
    let replies = client
        .get(keys::status(PREFIX, asset))
        .priority(Priority::Data)
        .congestion_control(CongestionControl::Block)
        .timeout(Duration::from_secs(5))
        .wait()
        .expect("query");
    let reply = replies
        .recv_timeout(Duration::from_secs(6))
        .ok()
        .flatten()?;
    let sample = reply.result().ok()?;
    serde_json::from_slice(&sample.payload().to_bytes()).ok()
}

fn command(asset: &str, location: &Location, level: Level, user: &str, action: &str) -> Vec<u8> {
    let mut c = serde_json::json!({"asset": asset, "location": location, "level": level,
        "user": user, "action": action});
    if action == "shelve" {
        c["shelve"] = serde_json::json!({"kind": "one_shot"});
    }
    serde_json::to_vec(&c).expect("json")
}

/// `client` puts a command, then queries the status on the same link, at the same priority: the
/// reply comes back after the node (or router) has routed the put, so whatever the put was going
/// to deliver to the node-side subscribers has been delivered by then.
fn put_command_then_fence(client: &Session, asset: &str, payload: Vec<u8>) {
    client
        .put(keys::alarm_ack(PREFIX, asset), payload)
        .priority(Priority::Data)
        .congestion_control(CongestionControl::Block)
        .wait()
        .expect("the client-side put itself succeeds");
    assert!(
        query_status(client, asset).is_some(),
        "the fence query got no status reply"
    );
}

/// Role checks shared by both topologies: `viewer`, `operator` and `daq` are connected (to the
/// node or to the router in front of it); `acks` is a subscriber on the node's own session.
fn viewers_read_operators_command(
    node: &TwinNode,
    acks: &zenoh::pubsub::Subscriber<Fifo>,
    viewer: &Session,
    operator: &Session,
    daq: &Session,
    asset: &str,
    node_name: &str,
) {
    let diagnoses = viewer
        .declare_subscriber(keys::diagnosis(PREFIX, asset))
        .wait()
        .expect("viewer subscribes to diagnoses");
    let alarms = operator
        .declare_subscriber(keys::alarm(PREFIX, asset))
        .wait()
        .expect("operator subscribes to alarms");

    // Frames from the DAQ (its publisher waits until it matches the node's subscriber, which the
    // ACL shows to DAQs only). Frames are sent with `Drop` congestion control by design, so a
    // few may be lost under load (seen through the router on a busy machine).
    let mut assets = vec![rig(asset, 30.0)];
    let published = publish_rig(
        daq,
        PREFIX,
        &mut assets,
        Rate::Times(10.0),
        &AtomicBool::new(false),
        &|_, _| {},
    )
    .expect("the daq publishes")[asset];
    assert_eq!(published, 300);
    let counters = || {
        node.status()
            .assets
            .iter()
            .find(|a| a.asset == asset)
            .map(|a| a.counters)
    };
    let raised = || {
        node.status()
            .assets
            .iter()
            .find(|a| a.asset == asset)
            .and_then(|a| {
                a.alarms
                    .iter()
                    .find(|x| x.state == AlarmState::Unacknowledged)
            })
            .map(|x| (x.location.clone(), x.level))
    };
    // At least 90 % of the frames taken (a lost last frame shows in no counter), three windows
    // diagnosed, and the pinion defect has raised an alarm (k-of-n 3 of 5 over 5-s hops).
    assert!(
        common::wait_until(Duration::from_secs(60), || {
            counters().is_some_and(|c| {
                c.received >= published * 9 / 10 && c.rejected == 0 && c.diagnosed >= 3
            }) && raised().is_some()
        }),
        "the node did not take the daq's frames or raise an alarm: {:?}",
        node.status()
    );
    let (location, level) = raised().expect("raised");

    // The viewer reads: diagnoses, the status reply, the liveliness token.
    let mut seen: Vec<DiagnosisMessage> = Vec::new();
    assert!(
        common::wait_until(Duration::from_secs(10), || {
            seen.extend(decode_all::<DiagnosisMessage>(&diagnoses));
            !seen.is_empty()
        }),
        "the viewer received no diagnosis"
    );
    assert!(seen.iter().all(|d| d.asset == asset));
    let status = query_status(viewer, asset).expect("the viewer gets the status reply");
    assert_eq!(status.assets.len(), 1);
    assert_eq!(status.assets[0].asset, asset);
    assert!(status.assets[0]
        .alarms
        .iter()
        .any(|a| a.location == location
            && a.level == level
            && a.state == AlarmState::Unacknowledged));
    let token = keys::liveliness(PREFIX, node_name);
    let tokens = viewer
        .liveliness()
        .get(keys::all_liveliness(PREFIX))
        .timeout(Duration::from_secs(3))
        .wait()
        .expect("liveliness get");
    let mut found = false;
    while let Ok(Some(r)) = tokens.recv_timeout(Duration::from_secs(4)) {
        found |= r.result().is_ok_and(|s| s.key_expr().as_str() == token);
    }
    assert!(found, "the viewer does not see {token}");

    // Neither the viewer nor the DAQ may claim assets (a fleet member token) or write an
    // asset's retained state: the node neither counts them as members nor adopts the state.
    let forged = geartwin::twin::retained::AssetState {
        version: geartwin::twin::retained::STATE_VERSION,
        asset: asset.to_string(),
        node: "intruder".into(),
        epoch: 99,
        revision: 1_000_000,
        saved_ns: u64::MAX / 2,
        released: true,
        window_index: 0,
        latest: None,
        alarms: vec![geartwin::alarm::AlarmSnapshot {
            location: location.clone(),
            level,
            own: AlarmState::Normal,
            shelve: None,
            suppressed: false,
            out_of_service: false,
            severity: 0.0,
            active: false,
            window: Vec::new(),
            clear_since_ns: None,
        }],
        commission: None,
        prognosis: None,
        damage: Default::default(),
    };
    let mut claims = Vec::new();
    for (who, session) in [("viewer", viewer), ("daq", daq)] {
        claims.push(
            session
                .liveliness()
                .declare_token(keys::fleet_member(
                    PREFIX,
                    &format!("intruder-{who}"),
                    100_000,
                ))
                .wait(),
        );
        let _ = session
            .put(
                keys::asset_state(PREFIX, asset),
                serde_json::to_vec(&forged).expect("json"),
            )
            .wait();
    }
    std::thread::sleep(Duration::from_secs(2));
    let fleet = node.status().fleet.expect("fleet status");
    assert_eq!(
        fleet.members,
        [node_name],
        "a viewer or DAQ became a member: {fleet:?}"
    );
    assert_eq!(
        alarm_state(node, asset, &location, level),
        Some(AlarmState::Unacknowledged),
        "a forged state reached the node"
    );
    let denied = acl_log_lines(&format!(
        "unauthorized to Put (ingress) on {}",
        keys::asset_state(PREFIX, asset)
    ));
    assert!(
        denied.len() >= 2,
        "no ACL ingress denial logged for the forged states"
    );
    drop(claims);

    // The viewer may not acknowledge or shelve: the node never sees the commands.
    let key = keys::alarm_ack(PREFIX, asset);
    for action in ["acknowledge", "shelve"] {
        put_command_then_fence(
            viewer,
            asset,
            command(asset, &location, level, "viewer", action),
        );
        assert!(
            acks.try_recv().ok().flatten().is_none(),
            "the viewer's {action} reached the node"
        );
        assert_eq!(
            alarm_state(node, asset, &location, level),
            Some(AlarmState::Unacknowledged),
            "the viewer's {action} changed the alarm"
        );
    }
    // … and it is the access control that dropped them, on ingress.
    let denied = acl_log_lines(&format!("unauthorized to Put (ingress) on {key}"));
    assert!(
        denied.len() >= 2,
        "no ACL ingress denial logged for the viewer's puts on {key}"
    );

    // The operator may: acknowledge, then shelve.
    operator
        .put(
            &key,
            command(asset, &location, level, "operator", "acknowledge"),
        )
        .wait()
        .expect("operator ack");
    assert!(
        common::wait_until(Duration::from_secs(10), || alarm_state(
            node, asset, &location, level
        ) == Some(
            AlarmState::Acknowledged
        )),
        "the operator's acknowledge did not reach the node: {:?}",
        node.status()
    );
    operator
        .put(&key, command(asset, &location, level, "operator", "shelve"))
        .wait()
        .expect("operator shelve");
    assert!(
        common::wait_until(Duration::from_secs(10), || alarm_state(
            node, asset, &location, level
        ) == Some(AlarmState::Shelved)),
        "the operator's shelve did not reach the node: {:?}",
        node.status()
    );
    let mut users = Vec::new();
    while let Ok(Some(s)) = acks.try_recv() {
        let c: serde_json::Value = serde_json::from_slice(&s.payload().to_bytes()).expect("json");
        users.push(c["user"].as_str().unwrap_or_default().to_string());
    }
    assert_eq!(users, ["operator", "operator"], "commands seen by the node");
    let mut events: Vec<AlarmEvent> = Vec::new();
    assert!(
        common::wait_until(Duration::from_secs(5), || {
            events.extend(decode_all::<AlarmEvent>(&alarms));
            events.iter().any(|e| e.state == AlarmState::Shelved)
        }),
        "the operator did not see the shelve: {events:?}"
    );
    assert!(events
        .iter()
        .any(|e| e.state == AlarmState::Acknowledged && e.user.as_deref() == Some("operator")));
}

// ---------------------------------------------------------------------------------------------

#[test]
fn the_node_refuses_strangers_and_keeps_viewers_from_commanding() {
    acl_log();
    let dir = prepare("security-node");
    let port = common::free_port();
    let tls = format!("tls/127.0.0.1:{port}");
    let node_session = open(
        "node",
        config(
            &dir,
            "node.json5",
            Role::Node,
            &[
                ("connect/endpoints", "[]".into()),
                ("listen/endpoints", endpoints(std::slice::from_ref(&tls))),
            ],
        ),
    );
    let node = start_node(&node_session, "site-a");
    let acks = node_session
        .declare_subscriber(keys::every_asset(PREFIX, "alarm/ack"))
        .wait()
        .expect("node-side command subscriber");

    // a. No credentials, a wrong password: refused in the handshake.
    let no_credentials = client_config(
        &dir,
        "viewer.json5",
        &tls,
        &[("transport/auth/usrpwd", "{}".into())],
    );
    assert_eq!(
        no_credentials
            .get_json("transport/auth/usrpwd/user")
            .expect("key"),
        "null"
    );
    assert_eq!(
        no_credentials
            .get_json("transport/auth/usrpwd/password")
            .expect("key"),
        "null"
    );
    assert_refused("viewer without credentials", no_credentials);
    assert_refused(
        "viewer with a wrong password",
        client_config(
            &dir,
            "viewer.json5",
            &tls,
            &[(
                "transport/auth/usrpwd/password",
                "\"not-the-password\"".into(),
            )],
        ),
    );
    // c. Plain TCP to the TLS port (the client allows tcp; the node speaks TLS only).
    assert_refused(
        "plain tcp client",
        client_config(
            &dir,
            "viewer.json5",
            &format!("tcp/127.0.0.1:{port}"),
            &[("transport/link/protocols", "[\"tcp\"]".into())],
        ),
    );
    // And a client that does not trust the CA does not take the node's certificate.
    assert_refused(
        "viewer without the CA",
        client_config(
            &dir,
            "viewer.json5",
            &tls,
            &[("transport/link/tls/root_ca_certificate", "null".into())],
        ),
    );
    assert!(
        acks.try_recv().ok().flatten().is_none(),
        "a refused client reached the node"
    );

    // b. Roles.
    let viewer = open("viewer", client_config(&dir, "viewer.json5", &tls, &[]));
    let operator = open("operator", client_config(&dir, "operator.json5", &tls, &[]));
    let daq = open("daq", client_config(&dir, "daq.json5", &tls, &[]));
    viewers_read_operators_command(&node, &acks, &viewer, &operator, &daq, "wt01-hss", "site-a");

    let report = node.shutdown();
    assert_eq!(report.node.unknown_asset_commands, 0);
    eprintln!("wt01-hss at shutdown: {:?}", report.assets["wt01-hss"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_router_enforces_the_same_roles_for_a_node_behind_it() {
    acl_log();
    let dir = prepare("security-router");
    let router_port = common::free_port();
    let node_port = common::free_port();
    let router_tls = format!("tls/127.0.0.1:{router_port}");
    let router = open(
        "router",
        config(
            &dir,
            "router.json5",
            Role::Node,
            &[(
                "listen/endpoints",
                endpoints(std::slice::from_ref(&router_tls)),
            )],
        ),
    );
    let node_session = open(
        "node",
        config(
            &dir,
            "node.json5",
            Role::Node,
            &[
                (
                    "connect/endpoints",
                    endpoints(std::slice::from_ref(&router_tls)),
                ),
                (
                    "listen/endpoints",
                    endpoints(&[format!("tls/127.0.0.1:{node_port}")]),
                ),
            ],
        ),
    );
    // The node authenticates to the router as `geartwin-node` and trusts it by its certificate.
    let router_zid = router.info().zid().wait();
    assert!(
        common::wait_until(Duration::from_secs(20), || node_session
            .info()
            .routers_zid()
            .wait()
            .any(|z| z == router_zid)),
        "the node did not connect to the router"
    );
    let node = start_node(&node_session, "site-b");
    let acks = node_session
        .declare_subscriber(keys::every_asset(PREFIX, "alarm/ack"))
        .wait()
        .expect("node-side command subscriber");

    assert_refused(
        "viewer without credentials at the router",
        client_config(
            &dir,
            "viewer.json5",
            &router_tls,
            &[("transport/auth/usrpwd", "{}".into())],
        ),
    );
    let viewer = open(
        "viewer",
        client_config(&dir, "viewer.json5", &router_tls, &[]),
    );
    let operator = open(
        "operator",
        client_config(&dir, "operator.json5", &router_tls, &[]),
    );
    let daq = open("daq", client_config(&dir, "daq.json5", &router_tls, &[]));
    viewers_read_operators_command(&node, &acks, &viewer, &operator, &daq, "wt02-hss", "site-b");

    let report = node.shutdown();
    eprintln!("wt02-hss at shutdown: {:?}", report.assets["wt02-hss"]);
    let _ = std::fs::remove_dir_all(&dir);
}
