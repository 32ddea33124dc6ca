//! `geartwin bench --drivetrain --drivetrain-assets N,…`: N two-channel PHM-like drivetrain
//! assets of an assets file in one in-process node, fed in real time over loopback Zenoh, the
//! node recording everything, as `twin --assets … --record` runs in service.
//!
//! One synthetic healthy stream ([`super::bench_drivetrain::Fixture`]) is encoded once as
//! 1-s v2 frames (JSON, as the DAQ sends them, or protobuf) and published under every
//! asset's name. The DAQs' clocks are not
//! aligned: asset `i` publishes `i/N` of a window after asset 0, so the assets' windows fall due
//! spread over the hop, as on a farm. A frame's latency here is the DAQ's put of a window's
//! last frame → the node's diagnosis of that window (transport, queue, decode, validation,
//! assembly, the front end on both channels, the baseline, the alarms).

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::Result;

use super::bench_drivetrain::{frames, Fixture, FRAME_S, WINDOW_S};
use super::bench_twin::{frames_in, frames_read_back, named, percentiles, TEMPLATE_ASSET};
use geartwin::record::recorder::{RecordTarget, Recorder, RecorderConfig};
use geartwin::stream::schemas::{self, FrameEncoding};
use geartwin::stream::session::{self, Role, SessionOptions};
use geartwin::twin::assets::AssetsFile;
use geartwin::twin::bank::BankCache;
use geartwin::twin::node::{NodeConfig, RecordSink, TwinNode};
use geartwin::twin::settings::{TwinOptions, TwinSettings};

/// The real-time target: 99 % of the windows diagnosed within this of their last
/// frame (s).
pub const P99_TARGET_S: f64 = 1.0;

/// One asset count's figures.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DrivetrainLoad {
    /// Assets in the node.
    pub assets: usize,
    /// Stream seconds per asset.
    pub stream_s: f64,
    /// Cores of this machine.
    pub cores: usize,
    /// Wire format of the frames.
    pub encoding: String,
    /// Frames the DAQs put.
    pub published: u64,
    /// Frames the node received.
    pub received: u64,
    /// Frames lost by sequence gap.
    pub lost_by_gap: u64,
    /// Frames dropped because an asset's queue held its frames or its byte budget.
    pub dropped_overload: u64,
    /// Windows diagnosed.
    pub diagnosed: u64,
    /// Windows whose verdict was `unknown` (not analysed: they would cost nothing).
    pub unknown_verdicts: u64,
    /// Vibration frames the recorder wrote, and found on reading the recording back.
    pub recorded_frames: [u64; 2],
    /// Each stream's first window (which checks the tach against the spectrum once): p50, max
    /// of its latency (s).
    pub first_window_latency_s: [f64; 2],
    /// Every later window's latency (s): p50, p95, p99, max. The first windows of all assets
    /// fall due within one hop of the start, so their backlog shows here until it drains.
    pub latency_s: [f64; 4],
    /// The windows whose last frame was put in the second half of the stream, once the
    /// start-up backlog had half the stream to drain: p50, p95, p99, max (s).
    pub steady_latency_s: [f64; 4],
    /// How late the DAQs put their frames behind their schedule (s): p99, max.
    pub publish_lateness_s: [f64; 2],
    /// Every frame received and recorded, none lost or dropped, no `unknown` verdict, and in
    /// the steady state the p99 under [`P99_TARGET_S`] and every window within one hop.
    pub real_time: bool,
}

/// Runs each asset count of `levels` for `stream_s` seconds of stream, the frames in
/// `encoding`.
pub fn run(
    levels: &[usize],
    stream_s: f64,
    encoding: FrameEncoding,
) -> Result<Vec<DrivetrainLoad>> {
    let fixture = Fixture::new()?;
    anyhow::ensure!(
        stream_s >= 3.0 * WINDOW_S,
        "--drivetrain-stream-s {stream_s}: at least {} s (three windows)",
        3.0 * WINDOW_S
    );
    eprintln!("synthesising and encoding {stream_s} s of the stream …");
    let (channels, pulses) = fixture.record(stream_s, 99);
    let template = frames(
        TEMPLATE_ASSET,
        (&channels, &pulses),
        (1_000_000_000_000, 0),
        encoding,
    )?;
    drop(channels);
    let dir = std::env::temp_dir().join(format!("geartwin-bench-dt-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let result = levels
        .iter()
        .map(|&n| {
            eprintln!("{n} drivetrain assets, {stream_s} s in real time …");
            level(n, &fixture, (&template, encoding), &dir)
        })
        .collect();
    let _ = std::fs::remove_dir_all(&dir);
    result
}

/// The asset names of a level: 8 bytes each, as long as [`TEMPLATE_ASSET`].
fn asset_name(i: usize) -> String {
    format!("load-{i:03}")
}

/// What the observer saw of one diagnosis.
#[derive(Debug, Clone, Copy)]
struct SeenWindow {
    /// The asset's window number (0: its stream's first).
    index: u64,
    /// When the window's last frame was put (s after the start).
    put_s: f64,
    /// That put → the diagnosis (s).
    latency_s: f64,
    /// Its verdict was `unknown`.
    unknown: bool,
}

/// What the observer saw of every diagnosis.
type Seen = Arc<Mutex<Vec<SeenWindow>>>;

/// When each asset's frames were put (ns after the start, +1; 0 not yet).
type PutTimes = Arc<Vec<Vec<AtomicU64>>>;

fn level(
    n: usize,
    fixture: &Fixture,
    (template, encoding): (&[Vec<u8>], FrameEncoding),
    dir: &std::path::Path,
) -> Result<DrivetrainLoad> {
    anyhow::ensure!((1..=999).contains(&n), "--drivetrain-assets {n}: 1 to 999");
    let port = std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let settings = TwinSettings::new(TwinOptions {
        cache_dir: dir.join("signatures"),
        ..TwinOptions::default()
    })?;
    let banks = Arc::new(BankCache::new(
        settings.signatures().clone(),
        settings.cache_dir().to_path_buf(),
    ));
    let assets = AssetsFile {
        path: dir.join("assets.toml"),
        assets: (0..n)
            .map(|i| {
                Arc::new(geartwin::twin::assets::AssetSpec {
                    name: asset_name(i),
                    ..fixture.asset.clone()
                })
            })
            .collect(),
    };
    let started = Instant::now();
    let put_at: PutTimes = Arc::new(
        (0..n)
            .map(|_| template.iter().map(|_| AtomicU64::new(0)).collect())
            .collect(),
    );
    let seen: Seen = Arc::default();
    let mut config = NodeConfig::new(settings.clone(), "bench");
    config.assets = assets.names();
    config.capacity = config.capacity.max(n);
    config.max_known_assets = config.max_known_assets.max(n);
    config.drivetrain_assets = Some(Arc::new(assets));
    config.observer = Some(observer(started, put_at.clone(), seen.clone()));
    let mcap = dir.join(format!("drivetrain-{n}.mcap"));
    let recorder = Recorder::start(RecorderConfig::new(RecordTarget::File(mcap)))?;
    let sink: Arc<dyn RecordSink> = Arc::new(recorder.handle());
    let node_session = session::open(Role::Node, &SessionOptions::listen_on(&endpoint))?;
    let node = TwinNode::start(node_session, config, banks, Some(sink))?;
    let daq_session = session::open(Role::Client, &SessionOptions::connect_to(&endpoint))?;
    let (lateness_s, begin_s) = publish(
        &daq_session,
        settings.prefix(),
        (template, encoding),
        (started, &put_at),
    )?;
    let published = lateness_s.len() as u64;
    let deadline = Instant::now() + Duration::from_secs(60);
    let accounted = |node: &TwinNode| -> u64 {
        node.status()
            .assets
            .iter()
            .map(|a| a.counters.received + a.counters.lost_by_gap)
            .sum()
    };
    while accounted(&node) < published && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(100));
    }
    // The node drains its queues before it stops: every window is diagnosed by then.
    let report = node.shutdown();
    drop(daq_session);
    let stats = recorder.finish()?;
    let recorded = frames_in(stats.per_topic.iter().map(|(t, n)| (t.as_str(), *n)));
    let read_back = frames_read_back(&stats.files)?;
    for f in &stats.files {
        let _ = std::fs::remove_file(f);
    }
    let sum = |f: fn(&geartwin::stream::messages::AssetCounters) -> u64| -> u64 {
        report.assets.values().map(f).sum()
    };
    let seen = seen.lock().map(|v| v.clone()).unwrap_or_default();
    let latencies = |keep: &dyn Fn(&SeenWindow) -> bool| -> Vec<f64> {
        seen.iter()
            .filter(|w| keep(w))
            .map(|w| w.latency_s)
            .collect()
    };
    let first = percentiles(latencies(&|w| w.index == 0), [0.5, 1.0]);
    let q = [0.5, 0.95, 0.99, 1.0];
    let latency_s = percentiles(latencies(&|w| w.index > 0), q);
    let half_s = begin_s + WINDOW_S + 0.5 * template.len() as f64 * FRAME_S;
    let steady_latency_s = percentiles(latencies(&|w| w.index > 0 && w.put_s >= half_s), q);
    let publish_lateness_s = percentiles(lateness_s, [0.99, 1.0]);
    let unknown_verdicts = seen.iter().filter(|w| w.unknown).count() as u64;
    let (received, lost, overload) = (
        sum(|c| c.received),
        sum(|c| c.lost_by_gap),
        sum(|c| c.dropped_overload + c.dropped_byte_budget),
    );
    Ok(DrivetrainLoad {
        assets: n,
        stream_s: template.len() as f64 * FRAME_S,
        cores: std::thread::available_parallelism().map_or(1, usize::from),
        encoding: format!("{encoding:?}").to_lowercase(),
        published,
        received,
        lost_by_gap: lost,
        dropped_overload: overload,
        diagnosed: sum(|c| c.diagnosed),
        unknown_verdicts,
        recorded_frames: [recorded, read_back],
        first_window_latency_s: first,
        latency_s,
        steady_latency_s,
        publish_lateness_s,
        real_time: received == published
            && recorded == published
            && read_back == published
            && lost == 0
            && overload == 0
            && unknown_verdicts == 0
            && steady_latency_s[2] < P99_TARGET_S
            && steady_latency_s[3] < WINDOW_S,
    })
}

/// The node's observer: for each diagnosis, its window index, the time since its last frame
/// was put, and whether its verdict is `unknown`.
fn observer(started: Instant, put_at: PutTimes, seen: Seen) -> geartwin::twin::node::Observer {
    #[derive(serde::Deserialize)]
    struct Head {
        asset: String,
        window_index: u64,
        frame_sequences: [u64; 2],
        verdict: geartwin::diagnostics::report::Verdict,
    }
    Arc::new(move |e| {
        if e.schema.name != schemas::DIAGNOSIS.name {
            return;
        }
        let now_ns = started.elapsed().as_nanos() as u64;
        let Ok(d) = serde_json::from_slice::<Head>(&e.payload) else {
            return;
        };
        let asset = d
            .asset
            .strip_prefix("load-")
            .and_then(|i| i.parse::<usize>().ok());
        let put = asset
            .and_then(|i| put_at.get(i))
            .and_then(|frames| frames.get(d.frame_sequences[1] as usize))
            .map(|t| t.load(Ordering::Acquire));
        if let (Some(put), Ok(mut v)) = (put.filter(|t| *t > 0), seen.lock()) {
            v.push(SeenWindow {
                index: d.window_index,
                put_s: (put - 1) as f64 * 1e-9,
                latency_s: now_ns.saturating_sub(put - 1) as f64 * 1e-9,
                unknown: d.verdict == geartwin::diagnostics::report::Verdict::Unknown,
            });
        }
    })
}

/// Publishes `template` under every asset's name at real rate, asset `i` starting `i/N` of a
/// window after asset 0 (frame `k` of it put `(k + 1)` frames after its start, once its
/// second is acquired); records each put's time; returns each put's lateness behind its
/// schedule (s) and when the schedule began (s after `started`).
fn publish(
    session: &zenoh::Session,
    prefix: &str,
    (template, encoding): (&[Vec<u8>], FrameEncoding),
    (started, put_at): (Instant, &PutTimes),
) -> Result<(Vec<f64>, f64)> {
    use zenoh::Wait;
    let n = put_at.len();
    let publishers = (0..n)
        .map(|i| {
            session
                .declare_publisher(geartwin::stream::keys::vibration(prefix, &asset_name(i)))
                .encoding(session::frame_encoding(encoding))
                .congestion_control(zenoh::qos::CongestionControl::Block)
                .wait()
                .map_err(|e| anyhow::anyhow!("publisher: {e}"))
        })
        .collect::<Result<Vec<_>>>()?;
    geartwin::rig::publisher::wait_for_subscribers(&publishers, Duration::from_secs(10));
    let mut schedule: Vec<(f64, usize, usize)> = (0..n)
        .flat_map(|i| {
            let offset_s = i as f64 * WINDOW_S / n as f64;
            (0..template.len()).map(move |k| (offset_s + (k + 1) as f64 * FRAME_S, i, k))
        })
        .collect();
    schedule.sort_by(|a, b| a.0.total_cmp(&b.0));
    let begin = started.elapsed();
    let mut lateness_s = Vec::with_capacity(schedule.len());
    let progress = super::progress::bar(schedule.len() as u64, "frames");
    for (due_s, i, k) in schedule {
        let due = begin + Duration::from_secs_f64(due_s);
        if let Some(wait) = due.checked_sub(started.elapsed()) {
            std::thread::sleep(wait);
        }
        // Renamed at the put (a byte splice): N copies of the stream would not fit in memory.
        let payload = named(&template[k], &asset_name(i))?;
        let at = started.elapsed();
        put_at[i][k].store(at.as_nanos() as u64 + 1, Ordering::Release);
        publishers[i]
            .put(payload)
            .wait()
            .map_err(|e| anyhow::anyhow!("put: {e}"))?;
        lateness_s.push(at.saturating_sub(due).as_secs_f64());
        progress.inc(1);
    }
    progress.finish_and_clear();
    Ok((lateness_s, begin.as_secs_f64()))
}
