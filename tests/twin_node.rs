//! In-process Zenoh tests of the twin node: rig → node → subscribers on loopback (peer mode,
//! multicast scouting off, explicit endpoints).

mod common;

use std::sync::atomic::AtomicBool;
use std::time::Duration;

use geartwin::alarm::{AlarmEvent, AlarmState, Level, Location};
use geartwin::model::DefectGear;
use geartwin::rig::publisher::{publish_rig, Rate};
use geartwin::rig::{DefectEvent, RigAsset};
use geartwin::stream::keys;
use geartwin::stream::messages::{DiagnosisMessage, NodeStatus};
use geartwin::stream::session::{self, Role, SessionOptions};
use geartwin::twin::node::{NodeConfig, TwinNode};
use zenoh::Wait;

const PREFIX: &str = "geartwin";

fn rig(asset: &str, defect: Option<DefectEvent>, duration_s: f64, seed: u64) -> RigAsset {
    common::rig(asset, seed, duration_s, defect.into_iter().collect())
}

fn start_node(port: u16, name: &str) -> (TwinNode, zenoh::Session) {
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let session =
        session::open(Role::Node, &SessionOptions::listen_on(&endpoint)).expect("node session");
    let settings = common::twin_settings(5.0);
    let banks = common::banks(&settings);
    let node = TwinNode::start(
        session.clone(),
        NodeConfig::new(settings, name),
        banks,
        None,
    )
    .expect("node");
    (node, session)
}

fn client(port: u16) -> zenoh::Session {
    session::open(
        Role::Client,
        &SessionOptions::connect_to(&format!("tcp/127.0.0.1:{port}")),
    )
    .expect("client session")
}

fn drain<T: serde::de::DeserializeOwned>(
    sub: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
) -> Vec<T> {
    let mut out = Vec::new();
    while let Ok(Some(sample)) = sub.try_recv() {
        let bytes = sample.payload().to_bytes();
        out.push(serde_json::from_slice(&bytes).expect("decodes"));
    }
    out
}

#[test]
fn a_pinion_defect_raises_the_pinion_alarm_and_a_healthy_asset_none() {
    let port = common::free_port();
    let (node, _node_session) = start_node(port, "node-a");
    let observer = client(port);
    let alarms = observer
        .declare_subscriber(keys::every_asset(PREFIX, "alarm"))
        .wait()
        .expect("alarm subscriber");
    let diagnoses = observer
        .declare_subscriber(keys::every_asset(PREFIX, "diagnosis"))
        .wait()
        .expect("diagnosis subscriber");
    let onset = DefectEvent {
        gear: DefectGear::Pinion,
        severity: 0.4,
        at_s: 0.0,
    };
    let mut assets = vec![
        rig("healthy", None, 30.0, 1),
        rig("p40", Some(onset), 30.0, 2),
    ];
    let rig_session = client(port);
    let published = publish_rig(
        &rig_session,
        PREFIX,
        &mut assets,
        Rate::Times(10.0),
        &AtomicBool::new(false),
        &|_, _| {},
    )
    .expect("rig publishes");
    assert_eq!(published["healthy"], 300);
    assert_eq!(published["p40"], 300);
    // 30 s of stream, 10-s windows every 5 s: 5 windows per asset.
    let all_diagnosed = common::wait_until(Duration::from_secs(120), || {
        node.status()
            .assets
            .iter()
            .filter(|a| a.counters.diagnosed == 5)
            .count()
            == 2
    });
    assert!(all_diagnosed, "status: {:?}", node.status());
    std::thread::sleep(Duration::from_millis(300));

    let events: Vec<AlarmEvent> = drain(&alarms);
    let raised: Vec<&AlarmEvent> = events
        .iter()
        .filter(|e| e.state == AlarmState::Unacknowledged)
        .collect();
    assert!(
        raised
            .iter()
            .any(|e| e.asset == "p40" && e.location == Location::Pinion && e.level == Level::Alert),
        "events: {events:?}"
    );
    assert!(
        raised.iter().all(|e| e.asset == "p40"),
        "healthy alarmed: {events:?}"
    );
    let diags: Vec<DiagnosisMessage> = drain(&diagnoses);
    assert_eq!(diags.len(), 10);
    for d in diags.iter().filter(|d| d.asset == "p40") {
        let defect = d.defect.as_ref().expect("estimate");
        assert_eq!(defect.location, DefectGear::Pinion);
        assert!((defect.severity - 0.4).abs() < 0.1, "{defect:?}");
    }

    // A late joiner gets the current state from the queryable.
    let late = client(port);
    let replies = late.get(keys::status(PREFIX, "p40")).wait().expect("query");
    let reply = replies
        .recv_timeout(Duration::from_secs(5))
        .expect("a reply")
        .expect("some");
    let sample = reply.result().expect("ok reply");
    let status: NodeStatus =
        serde_json::from_slice(&sample.payload().to_bytes()).expect("NodeStatus");
    assert_eq!(status.assets.len(), 1);
    let p40 = &status.assets[0];
    assert_eq!(p40.counters.received, 300);
    assert_eq!(p40.counters.accepted, 300);
    assert!(p40.alarms.iter().any(|a| a.location == Location::Pinion
        && a.level == Level::Alert
        && a.state == AlarmState::Unacknowledged));

    // Acknowledge, then shelve the acknowledged alarm: the state follows the spec.
    let ack = serde_json::json!({"asset": "p40", "location": "pinion", "level": "alert",
        "user": "ana", "action": "acknowledge"});
    late.put(
        keys::alarm_ack(PREFIX, "p40"),
        serde_json::to_vec(&ack).expect("json"),
    )
    .wait()
    .expect("ack");
    let state_of = |node: &TwinNode| {
        node.status()
            .assets
            .iter()
            .find(|a| a.asset == "p40")
            .and_then(|a| {
                a.alarms
                    .iter()
                    .find(|x| x.location == Location::Pinion && x.level == Level::Alert)
                    .map(|x| x.state)
            })
    };
    assert!(common::wait_until(Duration::from_secs(5), || state_of(
        &node
    ) == Some(
        AlarmState::Acknowledged
    )));
    let shelve = serde_json::json!({"asset": "p40", "location": "pinion", "level": "alert",
        "user": "ana", "action": "shelve", "shelve": {"kind": "one_shot"}});
    late.put(
        keys::alarm_ack(PREFIX, "p40"),
        serde_json::to_vec(&shelve).expect("json"),
    )
    .wait()
    .expect("shelve");
    assert!(common::wait_until(Duration::from_secs(5), || state_of(
        &node
    ) == Some(
        AlarmState::Shelved
    )));
    let events: Vec<AlarmEvent> = drain(&alarms);
    assert!(events
        .iter()
        .any(|e| e.state == AlarmState::Acknowledged && e.user.as_deref() == Some("ana")));
    assert!(events.iter().any(|e| e.state == AlarmState::Shelved));

    let report = node.shutdown();
    assert_eq!(report.assets["healthy"].accepted, 300);
    assert_eq!(report.assets["p40"].lost_by_gap, 0);
}

#[test]
fn the_liveliness_token_appears_and_goes() {
    let port = common::free_port();
    let (node, _s) = start_node(port, "node-live");
    let watcher = client(port);
    let key = keys::liveliness(PREFIX, "node-live");
    let present = common::wait_until(Duration::from_secs(5), || {
        let replies = watcher
            .liveliness()
            .get(keys::all_liveliness(PREFIX))
            .wait()
            .expect("liveliness get");
        let mut found = false;
        while let Ok(Some(r)) = replies.recv_timeout(Duration::from_millis(500)) {
            if let Ok(s) = r.result() {
                found |= s.key_expr().as_str() == key;
            }
        }
        found
    });
    assert!(present, "token {key} not seen");
    let sub = watcher
        .liveliness()
        .declare_subscriber(keys::all_liveliness(PREFIX))
        .wait()
        .expect("liveliness subscriber");
    drop(node.shutdown());
    let gone = sub
        .recv_timeout(Duration::from_secs(5))
        .ok()
        .flatten()
        .is_some_and(|s| {
            s.kind() == zenoh::sample::SampleKind::Delete && s.key_expr().as_str() == key
        });
    assert!(gone, "no Delete for {key}");
}

/// Two DAQs with the same stream, one speaking JSON and one protobuf, on one node: both are
/// accepted and diagnosed alike, each frame is recorded in the encoding it arrived in (protobuf
/// with the `geartwin.VibrationFrame` FileDescriptorSet), and the offline replay of the recording
/// gives the live diagnoses for both.
#[test]
fn json_and_protobuf_frames_are_accepted_diagnosed_alike_and_recorded_as_they_came() {
    use geartwin::record::reader::read_recording;
    use geartwin::record::recorder::{RecordTarget, Recorder, RecorderConfig};
    use geartwin::rig::publisher::{publish_rig_with, PublishOptions};
    use geartwin::stream::schemas::{self, FrameEncoding};
    use geartwin::twin::node::RecordSink;
    use geartwin::twin::offline::{node_inputs, OfflineTwin, RecordedInput};
    use std::sync::Arc;

    let dir = common::temp_dir("twin-node-protobuf");
    let file = dir.join("mixed.mcap");
    let recorder =
        Recorder::start(RecorderConfig::new(RecordTarget::File(file.clone()))).expect("recorder");
    let port = common::free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let settings = common::twin_settings(5.0);
    let banks = common::banks(&settings);
    let sink: Arc<dyn RecordSink> = Arc::new(recorder.handle());
    let node = TwinNode::start(
        session::open(Role::Node, &SessionOptions::listen_on(&endpoint)).expect("node session"),
        NodeConfig::new(settings.clone(), "node-pb"),
        banks.clone(),
        Some(sink),
    )
    .expect("node");
    let observer = client(port);
    let diagnoses = observer
        .declare_subscriber(keys::every_asset(PREFIX, "diagnosis"))
        .wait()
        .expect("diagnosis subscriber");
    let onset = common::pinion_defect(0.4, 0.0);
    // One rig per encoding, the same seed and defect: the same samples under two names.
    let publish = |asset: &str, encoding: FrameEncoding| {
        let mut assets = vec![rig(asset, Some(onset), 20.0, 7)];
        let session = client(port);
        publish_rig_with(
            &session,
            PREFIX,
            &mut assets,
            Rate::Times(10.0),
            PublishOptions {
                encoding,
                ..PublishOptions::default()
            },
            &AtomicBool::new(false),
            &|_, _| {},
        )
        .expect("rig publishes")
    };
    let (json, proto) = std::thread::scope(|s| {
        let j = s.spawn(|| publish("as-json", FrameEncoding::Json));
        let p = s.spawn(|| publish("as-pb", FrameEncoding::Protobuf));
        (j.join().expect("json rig"), p.join().expect("protobuf rig"))
    });
    assert_eq!(json["as-json"], 200);
    assert_eq!(proto["as-pb"], 200);
    // 20 s of stream, 10-s windows every 5 s: 3 windows per asset.
    let done = common::wait_until(Duration::from_secs(120), || {
        node.status()
            .assets
            .iter()
            .filter(|a| a.counters.diagnosed == 3)
            .count()
            == 2
    });
    assert!(done, "status: {:?}", node.status());
    std::thread::sleep(Duration::from_millis(300));
    let live: Vec<DiagnosisMessage> = drain(&diagnoses);
    let report = node.shutdown();
    for asset in ["as-json", "as-pb"] {
        let c = &report.assets[asset];
        assert_eq!(
            (c.received, c.accepted, c.rejected, c.lost_by_gap),
            (200, 200, 0, 0),
            "{asset}: {c:?}"
        );
    }
    let of = |d: &[DiagnosisMessage], asset: &str| -> Vec<serde_json::Value> {
        d.iter()
            .filter(|m| m.asset == asset)
            .map(|m| {
                let mut v = serde_json::to_value(m).expect("json");
                v["asset"] = serde_json::Value::Null;
                // The live node's name and epoch; the offline replay has none.
                geartwin::record::migrate::strip_producer(&mut v);
                v
            })
            .collect()
    };
    assert_eq!(of(&live, "as-json").len(), 3);
    assert_eq!(
        of(&live, "as-json"),
        of(&live, "as-pb"),
        "the two encodings diagnose alike"
    );

    // The recording: protobuf frames on a protobuf channel, JSON frames on a JSON one, both
    // counted as VibrationFrame.
    recorder.finish().expect("recorder finishes");
    let recording = read_recording(&file).expect("reads");
    assert!(recording.problems.is_empty(), "{:?}", recording.problems);
    assert_eq!(recording.schema_counts["VibrationFrame"], 400);
    let channel = |topic: &str| {
        recording
            .channels
            .iter()
            .find(|c| c.topic == topic)
            .unwrap_or_else(|| panic!("no channel {topic}"))
    };
    let pb = channel(&keys::vibration(PREFIX, "as-pb"));
    assert_eq!(
        (pb.schema_encoding.as_str(), pb.message_encoding.as_str()),
        ("protobuf", "protobuf")
    );
    let js = channel(&keys::vibration(PREFIX, "as-json"));
    assert_eq!(
        (js.schema_encoding.as_str(), js.message_encoding.as_str()),
        ("jsonschema", "json")
    );
    let descriptor = recording
        .schemas
        .iter()
        .find(|s| s.encoding == "protobuf")
        .expect("a protobuf schema");
    assert_eq!(descriptor.name, "geartwin.VibrationFrame");
    assert_eq!(
        descriptor.data,
        geartwin::stream::protobuf::file_descriptor_set()
    );

    // Replayed offline (as `geartwin replay --diagnose` does): the live diagnoses, both assets.
    let mut twin = OfflineTwin::new(Arc::new(settings), banks);
    let mut replayed = Vec::new();
    for m in node_inputs(&recording) {
        for e in twin.feed(RecordedInput::from(m)) {
            if e.schema.name == schemas::DIAGNOSIS.name {
                replayed
                    .push(serde_json::from_slice::<DiagnosisMessage>(&e.payload).expect("json"));
            }
        }
    }
    for asset in ["as-json", "as-pb"] {
        assert_eq!(of(&replayed, asset), of(&live, asset), "{asset} replayed");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn threads_of_this_process() -> usize {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("Threads:"))
                .and_then(|n| n.trim().parse().ok())
        })
        .unwrap_or(0)
}

/// A flood of new asset names (500 in a few seconds, as a misconfigured DAQ or an attacker
/// sends them) cannot make a node start unbounded threads or remember unbounded names: it runs
/// at most its capacity, remembers at most its maximum of names, and reports the rest (status
/// and counters), while it keeps running.
#[test]
fn a_flood_of_asset_names_is_bounded_by_capacity_and_reported() {
    let port = common::free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let session =
        session::open(Role::Node, &SessionOptions::listen_on(&endpoint)).expect("node session");
    let settings = common::twin_settings(5.0);
    let banks = common::banks(&settings);
    let mut config = NodeConfig::new(settings, "node-flood");
    config.capacity = 5;
    config.max_known_assets = 50;
    let threads_before = threads_of_this_process();
    let node = TwinNode::start(session, config, banks, None).expect("node");
    let c = client(port);
    std::thread::sleep(Duration::from_millis(500));
    for i in 0..500 {
        c.put(keys::vibration(PREFIX, &format!("flood-{i:03}")), "{}")
            .wait()
            .expect("put");
    }
    let mut status = node.status();
    let settled = common::wait_until(Duration::from_secs(10), || {
        status = node.status();
        status
            .fleet
            .as_ref()
            .is_some_and(|f| f.refused_asset_names + f.known_assets as u64 == 500)
    });
    assert!(settled, "{:?}", status.fleet);
    let fleet = status.fleet.clone().expect("fleet status");
    assert_eq!(fleet.owned, 5);
    assert_eq!(status.assets.len(), 5, "five workers");
    assert_eq!(fleet.known_assets, 50);
    assert_eq!(fleet.refused_asset_names, 450);
    assert_eq!(fleet.unowned_count, 45);
    assert_eq!(fleet.unowned.len(), 45);
    assert!(
        status.counters.unknown_asset_frames >= 450,
        "{:?}",
        status.counters
    );
    let grown = threads_of_this_process().saturating_sub(threads_before);
    // Five asset workers and Zenoh's own threads for the new sessions, never one per name.
    assert!(grown < 60, "{grown} more threads for 500 names");
    drop(node.shutdown());
}
