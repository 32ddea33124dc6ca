//! Faults around the node, over real loopback Zenoh: the rig stops and restarts, the node
//! restarts while the rig runs, a subscriber stalls. Nothing blocks, gaps and restarts are
//! reported, diagnoses still flow.

mod common;

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use geartwin::diagnostics::sensor::SensorConfig;
use geartwin::model::Config;
use geartwin::rig::{RigAsset, RigSpec, SpeedProfile};
use geartwin::stream::keys;
use geartwin::stream::rig_publisher::{publish_rig, Rate};
use geartwin::stream::session::{self, Role, SessionOptions};
use geartwin::twin::bank::BankCache;
use geartwin::twin::node::{NodeConfig, TwinNode};
use geartwin::twin::settings::TwinSettings;
use zenoh::Wait;

fn rig(asset: &str, duration_s: f64, seed: u64) -> RigAsset {
    RigAsset::new(RigSpec {
        asset: asset.into(),
        base: Config::paper(),
        sensor: SensorConfig {
            snr_db: Some(20.0),
            seed,
            ..SensorConfig::default()
        },
        frame_len: 2560,
        speed: SpeedProfile::constant(1015.0),
        defects: vec![],
        duration_s,
        resolution_digits: Some(3),
    })
    .expect("rig")
}

fn node(endpoint: &str, name: &str) -> TwinNode {
    let settings = TwinSettings {
        hop_s: 5.0,
        cache_dir: common::shared_cache(),
        ..TwinSettings::default()
    };
    let banks = Arc::new(BankCache::new(
        settings.signatures.clone(),
        settings.cache_dir.clone(),
    ));
    let s = session::open(Role::Node, &SessionOptions::listen_on(endpoint)).expect("node session");
    TwinNode::start(s, NodeConfig::new(settings, name), banks, None).expect("node")
}

fn client(endpoint: &str) -> zenoh::Session {
    session::open(Role::Client, &SessionOptions::connect_to(endpoint)).expect("client")
}

fn counters(node: &TwinNode, asset: &str) -> geartwin::stream::messages::AssetCounters {
    node.status()
        .assets
        .iter()
        .find(|a| a.asset == asset)
        .map(|a| a.counters)
        .unwrap_or_default()
}

fn wait_for(timeout: Duration, mut done: impl FnMut() -> bool) -> bool {
    let t = Instant::now();
    while t.elapsed() < timeout {
        if done() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    done()
}

#[test]
fn a_rig_that_stops_and_restarts_begins_a_new_stream() {
    let endpoint = format!("tcp/127.0.0.1:{}", common::free_port());
    let node = node(&endpoint, "n-restart");
    let stop = AtomicBool::new(false);
    for seed in [1, 2] {
        let s = client(&endpoint);
        publish_rig(
            &s,
            "geartwin",
            &mut [rig("wt01", 3.0, seed)],
            Rate::Times(10.0),
            &stop,
            &|_, _| {},
        )
        .expect("publish");
        drop(s);
        std::thread::sleep(Duration::from_millis(300));
    }
    assert!(wait_for(Duration::from_secs(10), || counters(
        &node, "wt01"
    )
    .received
        == 60));
    let c = counters(&node, "wt01");
    assert_eq!((c.accepted, c.rejected, c.lost_by_gap), (60, 0, 0), "{c:?}");
}

#[test]
fn the_node_restarts_while_the_rig_runs_and_the_rig_never_blocks() {
    let endpoint = format!("tcp/127.0.0.1:{}", common::free_port());
    let first = node(&endpoint, "n-a");
    let published = Arc::new(AtomicU64::new(0));
    let p = published.clone();
    let e = endpoint.clone();
    let rig_thread = std::thread::spawn(move || {
        let s = client(&e);
        let started = Instant::now();
        let out = publish_rig(
            &s,
            "geartwin",
            &mut [rig("wt02", 8.0, 3)],
            Rate::Times(1.0),
            &AtomicBool::new(false),
            &|d, _| p.store(d, Ordering::Relaxed),
        )
        .expect("publish");
        (out["wt02"], started.elapsed())
    });
    assert!(wait_for(Duration::from_secs(10), || counters(
        &first, "wt02"
    )
    .received
        >= 20));
    let report = first.shutdown();
    let seen_by_first = report.assets["wt02"].received;
    std::thread::sleep(Duration::from_millis(500));
    let second = node(&endpoint, "n-b");
    let (sent, took) = rig_thread.join().expect("rig thread");
    assert_eq!(sent, 80);
    assert!(
        took < Duration::from_secs(12),
        "the rig was held up: {took:?}"
    );
    std::thread::sleep(Duration::from_millis(500));
    let c = counters(&second, "wt02");
    assert!(
        c.received > 0,
        "the restarted node gets the stream again: {c:?}"
    );
    assert_eq!(c.rejected, 0);
    assert!(seen_by_first + c.received <= 80);
}

#[test]
fn a_stalled_subscriber_does_not_hold_the_node() {
    let endpoint = format!("tcp/127.0.0.1:{}", common::free_port());
    let node = node(&endpoint, "n-stall");
    let slow = client(&endpoint);
    let got = Arc::new(AtomicU64::new(0));
    let g = got.clone();
    let _stalled = slow
        .declare_subscriber(keys::every_asset("geartwin", "*"))
        .callback(move |_| {
            g.fetch_add(1, Ordering::Relaxed);
            std::thread::sleep(Duration::from_millis(500));
        })
        .wait()
        .expect("subscriber");
    let s = client(&endpoint);
    let started = Instant::now();
    publish_rig(
        &s,
        "geartwin",
        &mut [rig("wt03", 20.0, 4)],
        Rate::Times(10.0),
        &AtomicBool::new(false),
        &|_, _| {},
    )
    .expect("publish");
    // 20 s of stream, 10-s windows every 5 s: 3 diagnoses, produced while the subscriber sleeps.
    assert!(
        wait_for(Duration::from_secs(60), || counters(&node, "wt03")
            .diagnosed
            == 3),
        "{:?}",
        counters(&node, "wt03")
    );
    assert!(started.elapsed() < Duration::from_secs(60));
    assert_eq!(counters(&node, "wt03").accepted, 200);
}
