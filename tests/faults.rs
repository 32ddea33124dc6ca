//! Faults around the node, over real loopback Zenoh: the rig stops and restarts, the node
//! restarts while the rig runs, a subscriber stalls, the recording disk fills up. Nothing
//! blocks, gaps and restarts are reported, diagnoses and alarms still flow.

mod common;

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use geartwin::rig::publisher::{publish_rig, Rate};
use geartwin::rig::{RigAsset, RigSpec};
use geartwin::stream::keys;
use geartwin::stream::session::{self, Role, SessionOptions};
use geartwin::twin::node::{NodeConfig, RecordSink, TwinNode};
use zenoh::Wait;

/// The faults tests' rig: [`common::rig_spec`] with 3-digit ADC resolution.
fn rig_with(
    asset: &str,
    duration_s: f64,
    seed: u64,
    defects: Vec<geartwin::rig::DefectEvent>,
) -> RigAsset {
    RigAsset::new(RigSpec {
        resolution_digits: Some(3),
        ..common::rig_spec(asset, seed, duration_s, defects)
    })
    .expect("rig")
}

fn rig(asset: &str, duration_s: f64, seed: u64) -> RigAsset {
    rig_with(asset, duration_s, seed, vec![])
}

/// A node listening on `endpoint`, windows every 5 s, recording to `sink` if any.
fn node_with(endpoint: &str, name: &str, sink: Option<Arc<dyn RecordSink>>) -> TwinNode {
    let settings = common::twin_settings(5.0);
    let banks = common::banks(&settings);
    let s = session::open(Role::Node, &SessionOptions::listen_on(endpoint)).expect("node session");
    TwinNode::start(s, NodeConfig::new(settings, name), banks, sink).expect("node")
}

fn node(endpoint: &str, name: &str) -> TwinNode {
    node_with(endpoint, name, None)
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
    assert!(common::wait_until(Duration::from_secs(10), || counters(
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
    assert!(common::wait_until(Duration::from_secs(10), || counters(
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
        common::wait_until(Duration::from_secs(60), || counters(&node, "wt03")
            .diagnosed
            == 3),
        "{:?}",
        counters(&node, "wt03")
    );
    assert!(started.elapsed() < Duration::from_secs(60));
    assert_eq!(counters(&node, "wt03").accepted, 200);
}

/// Writes zeros to `path` until the file system refuses.
fn fill_disk(path: &std::path::Path) {
    use std::io::Write;
    let mut f = std::fs::File::create(path).expect("filler");
    let block = [0u8; 4096];
    while f.write_all(&block).is_ok() {}
    let _ = f.sync_all();
}

#[test]
fn a_full_disk_under_a_live_node_is_reported_alarms_go_on_and_recording_resumes() {
    use geartwin::alarm::{AlarmEvent, AlarmState, Location};
    use geartwin::record::reader::read_recording;
    use geartwin::record::recorder::{RecordTarget, Recorder, RecorderConfig};

    let mnt = common::temp_dir("node-disk-full").join("mnt");
    let _mount = match common::tmpfs(&mnt, "4m") {
        Ok(m) => m,
        Err(why) => {
            eprintln!(
                "cannot mount a tmpfs ({why}): the node-level full-disk test is skipped \
                 (tests/recorder.rs covers the recorder under a file-size limit)"
            );
            return;
        }
    };
    let mut rc = RecorderConfig::new(RecordTarget::File(mnt.join("node.mcap")));
    rc.flush_interval = Duration::from_millis(100);
    rc.retry_interval = Duration::from_millis(200);
    let recorder = Recorder::start(rc).expect("recorder");
    let sink: Arc<dyn RecordSink> = Arc::new(recorder.handle());

    let endpoint = format!("tcp/127.0.0.1:{}", common::free_port());
    let node = node_with(&endpoint, "n-disk", Some(sink));
    let observer = client(&endpoint);
    let alarms = observer
        .declare_subscriber(keys::alarm("geartwin", "p40"))
        .wait()
        .expect("alarm subscriber");

    // The disk is full before the first frame comes.
    let filler = mnt.join("filler");
    fill_disk(&filler);
    let p40 = rig_with("p40", 30.0, 7, vec![common::pinion_defect(0.4, 0.0)]);
    let rig_session = client(&endpoint);
    let published = publish_rig(
        &rig_session,
        "geartwin",
        &mut [p40],
        Rate::Times(10.0),
        &AtomicBool::new(false),
        &|_, _| {},
    )
    .expect("publish");
    assert_eq!(published["p40"], 300);

    // Diagnosing and alarming go on with the disk full: 5 windows, the pinion alarm raised.
    assert!(
        common::wait_until(Duration::from_secs(120), || counters(&node, "p40")
            .diagnosed
            == 5),
        "{:?}",
        counters(&node, "p40")
    );
    let mut raised = Vec::new();
    assert!(common::wait_until(Duration::from_secs(10), || {
        while let Ok(Some(sample)) = alarms.try_recv() {
            let e: AlarmEvent =
                serde_json::from_slice(&sample.payload().to_bytes()).expect("alarm decodes");
            raised.push(e);
        }
        raised
            .iter()
            .any(|e| e.location == Location::Pinion && e.state == AlarmState::Unacknowledged)
    }));
    // The node reports the full disk in its status and counts what it could not write.
    let full = |r: &geartwin::stream::messages::RecorderStatus| {
        r.dropped > 0
            && r.error
                .as_deref()
                .is_some_and(|e| e.contains("No space left"))
    };
    assert!(
        common::wait_until(Duration::from_secs(5), || node
            .status()
            .recorder
            .is_some_and(|r| full(&r))),
        "{:?}",
        node.status().recorder
    );

    // Space returns: the recorder's next retry opens a new file, what comes now is written, and
    // the error is cleared.
    std::fs::remove_file(&filler).expect("free the disk");
    std::thread::sleep(Duration::from_secs(1));
    let after = publish_rig(
        &rig_session,
        "geartwin",
        &mut [rig("after", 3.0, 8)],
        Rate::Times(10.0),
        &AtomicBool::new(false),
        &|_, _| {},
    )
    .expect("publish after");
    assert_eq!(after["after"], 30);
    assert!(common::wait_until(Duration::from_secs(20), || counters(
        &node, "after"
    )
    .accepted
        == 30));
    let report = node.shutdown();
    let stats = recorder.finish().expect("finish");
    eprintln!("full-disk node recording: {stats:?}");
    // (A broken file that held no flushed message is removed and its name used again, so the
    // recording may be one file or several.)
    assert_eq!(stats.error, None);
    let last = read_recording(stats.files.last().expect("a file")).expect("read back");
    assert!(last.finished, "{:?}", last.problems);
    let after_frames = last
        .messages
        .iter()
        .filter(|m| m.topic == keys::vibration("geartwin", "after"))
        .count();
    assert_eq!(after_frames, 30, "every frame after recovery is recorded");
    // Every message the node handed in is written or counted as dropped.
    let handed: u64 = report.assets.values().map(|c| c.recorded).sum();
    let read_back: u64 = stats
        .files
        .iter()
        .map(|f| read_recording(f).map_or(0, |r| r.message_count))
        .sum();
    assert_eq!(read_back, stats.written, "{stats:?}");
    assert!(
        stats.written + stats.dropped >= handed,
        "{stats:?} vs {handed}"
    );
}
