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
