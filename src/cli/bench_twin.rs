//! `geartwin bench --twin`: how many assets one node holds in real time at 25.6 kHz on this
//! machine. For each asset count, simulated DAQs publish every asset at real rate (1×) over
//! loopback Zenoh into an in-process node that records everything; one asset develops a pinion
//! defect so the onset-to-alarm time is measured under load. The DAQ streams are simulated once
//! and replayed under each asset's name, so the node, not the simulation, is what is measured.
//! The assets start a fraction of a window apart, as a farm's DAQs do (nothing aligns their
//! windows), so their diagnoses spread over the hop instead of all falling on one instant. The
//! process's resident memory is sampled every second to show that it stays flat.

use anyhow::Result;
use std::sync::Arc;
use std::time::{Duration, Instant};

use geartwin::alarm::{AlarmEvent, AlarmState};
use geartwin::daq::{Channel, SensorConfig};
use geartwin::model::OperatingProfile;
use geartwin::model::{Config, DefectGear};
use geartwin::record::recorder::{RecordTarget, Recorder, RecorderConfig};
use geartwin::rig::wind::{turbine_profile, WindSpec};
use geartwin::rig::{DefectEvent, RigAsset, RigSpec};
use geartwin::stream::schemas::{self, FrameEncoding};
use geartwin::stream::session::{self, Role, SessionOptions};
use geartwin::twin::bank::{default_cache_dir, BankCache};
use geartwin::twin::node::{NodeConfig, RecordSink, TwinNode};
use geartwin::twin::predictor::{config_at, OperatingPointSi};
use geartwin::twin::settings::{TwinOptions, TwinSettings};

/// One load level's figures.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LoadFigures {
    /// Assets.
    pub assets: usize,
    /// Stream seconds per asset.
    pub stream_s: f64,
    /// Wall seconds the DAQs needed to publish them (≈ stream_s when they were not held back).
    pub rig_wall_s: f64,
    /// Frames published, received, accepted, lost by gap, dropped on overload, recorded.
    pub published: u64,
    /// Frames received.
    pub received: u64,
    /// Frames lost by sequence gap.
    pub lost_by_gap: u64,
    /// Frames dropped because a queue was full.
    pub dropped_overload: u64,
    /// Windows diagnosed.
    pub diagnosed: u64,
    /// Messages the recorder wrote / dropped.
    pub recorded: u64,
    /// Recorder drops.
    pub record_dropped: u64,
    /// Vibration frames the recorder wrote.
    pub recorded_frames: u64,
    /// Vibration frames found on reading the finished recording back with the `mcap` crate.
    pub read_back_frames: u64,
    /// Arrival of a window's last frame → its diagnosis published (s): p50, p95, p99, max.
    pub latency_s: [f64; 4],
    /// How late the DAQs put their frames behind the real-rate schedule (s): p50, p99, max. The
    /// node shares the machine with them, so a node that cannot keep up shows here first.
    pub publish_lateness_s: [f64; 3],
    /// Resident memory of the process (MiB) a quarter of the way through the stream, half way,
    /// at its end, and the most seen.
    pub rss_mib: [f64; 4],
    /// Defect onset → first alarm of the defect asset (s).
    pub onset_to_alarm_s: Option<f64>,
    /// Every frame accounted for, none lost or dropped, every diagnosis within one hop of its
    /// window's end, and the DAQs never held back by more than [`MAX_PUBLISH_LATENESS_S`].
    pub real_time: bool,
}

/// What the machines of the load test do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LoadOperation {
    /// The article's gearbox at its constant speed and torque (one healthy stream replayed).
    Constant,
    /// Turbine-like operation ([`geartwin::rig::wind`]): each asset replays one of
    /// [`WIND_PROFILES`] streams of its own wind (seeds 1, 2, …), so that speed and torque move
    /// differently from asset to asset, and windows, twin and bank lookups follow them.
    Wind {
        /// Mean hub-height wind (m/s).
        mean_mps: f64,
        /// Turbulence intensity.
        turbulence: f64,
    },
}

impl LoadOperation {
    /// How the JSON report names it.
    pub fn describe(&self) -> String {
        match self {
            LoadOperation::Constant => "constant".into(),
            LoadOperation::Wind {
                mean_mps,
                turbulence,
            } => format!("wind {mean_mps} m/s, TI {turbulence}"),
        }
    }
}

/// Distinct wind streams of [`LoadOperation::Wind`] (asset i replays stream i mod this; asset
/// 0 the defective one, on the first wind).
pub const WIND_PROFILES: usize = 6;

/// Length of the winds whose range the envelope of [`LoadOperation::Wind`] covers (s).
const WIND_RANGE_S: f64 = 600.0;

/// When the defect of asset `load-000` appears (s of its stream).
const ONSET_S: f64 = 10.0;

/// How far behind its schedule a DAQ may be pushed before the node is said not to keep up (s).
pub const MAX_PUBLISH_LATENESS_S: f64 = 0.5;

/// Runs the load levels.
pub fn run(
    levels: &[usize],
    stream_s: f64,
    operation: LoadOperation,
    encoding: FrameEncoding,
    channels: &[Channel],
    dir: &std::path::Path,
) -> Result<Vec<LoadFigures>> {
    std::fs::create_dir_all(dir)?;
    let base = Config::paper();
    let profiles = load_profiles(operation, stream_s)?;
    let cache_dir = load_cache_dir(operation, dir);
    let settings = TwinSettings::new(TwinOptions {
        cache_dir,
        channels: channels.to_vec(),
        ..TwinOptions::default()
    })?;
    let banks = Arc::new(
        BankCache::new(
            settings.signatures().clone(),
            settings.cache_dir().to_path_buf(),
        )
        .building_in_background(),
    );
    prepare_banks(&base, &profiles, &settings, &banks)?;
    eprintln!(
        "simulating the DAQ streams ({stream_s} s, {} healthy and pinion 40 % from {ONSET_S} s)…",
        profiles.len()
    );
    let (healthy, defective) =
        simulate_templates(&profiles, stream_s, ONSET_S, encoding, channels)?;
    let held_bytes: usize = healthy
        .iter()
        .flatten()
        .chain(&defective)
        .map(Vec::len)
        .sum();
    eprintln!(
        "  {} frames of DAQ streams held in memory: {:.0} MiB",
        healthy.iter().map(Vec::len).sum::<usize>() + defective.len(),
        held_bytes as f64 / (1024.0 * 1024.0)
    );
    let templates = (healthy.as_slice(), defective.as_slice());
    let mut out = Vec::new();
    for &n in levels {
        eprintln!("{n} assets, {stream_s} s at real rate…");
        let f = level(n, stream_s, (templates, encoding), &settings, &banks, dir)?;
        println!(
            "  {:>3} assets: published {:>6} received {:>6} lost {:>4} overload {:>4} diagnosed {:>4} \
             recorded {:>7} (frames {}, read back {}, dropped {}) · latency p50 {:.3} s p95 {:.3} s p99 {:.3} s max {:.3} s · \
             DAQ lateness p99 {:.3} s max {:.3} s · RSS {:.0}/{:.0}/{:.0} MiB (¼, ½, end) · \
             rig {:.1} s for {:.0} s · onset→alarm {} · {}",
            f.assets, f.published, f.received, f.lost_by_gap, f.dropped_overload, f.diagnosed,
            f.recorded, f.recorded_frames, f.read_back_frames, f.record_dropped, f.latency_s[0], f.latency_s[1], f.latency_s[2], f.latency_s[3],
            f.publish_lateness_s[1], f.publish_lateness_s[2], f.rss_mib[0], f.rss_mib[1], f.rss_mib[2],
            f.rig_wall_s, f.stream_s,
            f.onset_to_alarm_s.map_or("none".into(), |t| format!("{t:.1} s")),
            if f.real_time { "REAL TIME" } else { "falls behind" }
        );
        out.push(f);
    }
    Ok(out)
}

/// The profiles the assets of the load test replay (one for constant operation).
fn load_profiles(operation: LoadOperation, stream_s: f64) -> Result<Vec<OperatingProfile>> {
    let base = Config::paper();
    Ok(match operation {
        LoadOperation::Constant => vec![OperatingProfile::constant(
            base.operating.pinion_rpm,
            base.load.pinion_torque_nm,
        )],
        LoadOperation::Wind {
            mean_mps,
            turbulence,
        } => (1..=WIND_PROFILES as u64)
            .map(|seed| {
                // At least ten minutes of wind, of which the streams play the first stream_s:
                // the envelope's range then does not depend on the bench's length, and the
                // one built for a first run serves the next.
                let wind_s = stream_s.max(WIND_RANGE_S);
                turbine_profile(&WindSpec::new(mean_mps, turbulence, wind_s).with_seed(seed))
            })
            .collect::<Result<Vec<_>, _>>()?,
    })
}

/// Constant operation measures with a scratch cache (one point bank, built here); varying
/// operation with the default cache, where an envelope over the winds' range is kept for the
/// next run (building it takes minutes).
fn load_cache_dir(operation: LoadOperation, dir: &std::path::Path) -> std::path::PathBuf {
    match operation {
        LoadOperation::Constant => dir.join("signatures"),
        LoadOperation::Wind { .. } => default_cache_dir(),
    }
}

/// The banks the load test needs before it starts, so that it measures the node and not a
/// bank build, for each monitored channel: the point bank at constant operation; an envelope
/// over the winds' speeds and torques (found in the cache, else built and stored there).
fn prepare_banks(
    base: &Config,
    profiles: &[OperatingProfile],
    settings: &TwinSettings,
    banks: &Arc<BankCache>,
) -> Result<()> {
    for &channel in settings.channels() {
        if settings.channels().len() > 1 {
            eprintln!("channel {channel}:");
        }
        let cache = banks.for_channel(&settings.signatures_of(channel));
        prepare_channel_banks(base, profiles, settings, &cache)?;
    }
    Ok(())
}

/// [`prepare_banks`] for one channel's cache.
fn prepare_channel_banks(
    base: &Config,
    profiles: &[OperatingProfile],
    settings: &TwinSettings,
    banks: &BankCache,
) -> Result<()> {
    use geartwin::twin::envelope::{expected_runs, EnvelopeBank, EnvelopeSpec};
    if profiles.iter().all(OperatingProfile::is_constant) && profiles.len() == 1 {
        let row = profiles[0].rows()[0];
        let op = OperatingPointSi {
            pinion_rpm: row.pinion_rpm,
            pinion_torque_nm: row.pinion_torque_nm,
        };
        eprintln!("signature bank at {} rpm…", op.pinion_rpm);
        banks.bank(&config_at(base, op))?;
        return Ok(());
    }
    let span = |f: fn(&OperatingProfile) -> (f64, f64)| {
        profiles
            .iter()
            .map(f)
            .fold((f64::INFINITY, 0.0_f64), |a, b| {
                (a.0.min(b.0), a.1.max(b.1))
            })
    };
    // Rounded outward (10 rpm, 100 N·m), so that nearby winds share one envelope.
    let (rpm_lo, rpm_hi) = span(OperatingProfile::rpm_range);
    let (t_lo, t_hi) = span(OperatingProfile::torque_range);
    let speeds = (
        (rpm_lo / 10.0).floor() * 10.0,
        (rpm_hi / 10.0).ceil() * 10.0,
    );
    let torques = (
        (t_lo / 100.0).floor() * 100.0,
        (t_hi / 100.0).ceil() * 100.0,
    );
    eprintln!(
        "the winds run at {rpm_lo:.0}–{rpm_hi:.0} rpm, {t_lo:.0}–{t_hi:.0} N·m; envelope in {}",
        settings.cache_dir().display()
    );
    let corners = [
        (speeds.0, torques.0),
        (speeds.0, torques.1),
        (speeds.1, torques.0),
        (speeds.1, torques.1),
    ]
    .map(|(pinion_rpm, pinion_torque_nm)| OperatingPointSi {
        pinion_rpm,
        pinion_torque_nm,
    });
    // One envelope must hold the whole rectangle (two that share its corners need not cover
    // its inside).
    if banks
        .envelopes(base)
        .iter()
        .any(|e| corners.iter().all(|c| e.covers(*c)))
    {
        eprintln!("  an envelope in the cache covers them");
        return Ok(());
    }
    let spec = EnvelopeSpec::new(speeds, torques);
    let total = expected_runs(&spec, banks.setup());
    eprintln!(
        "  building the envelope {:.0}–{:.0} rpm × {:.0}–{:.0} N·m (about {total} runs, more where it \
         refines; stored for the next bench)…",
        speeds.0, speeds.1, torques.0, torques.1
    );
    let done = std::sync::atomic::AtomicU64::new(0);
    let started = Instant::now();
    let tick = || {
        let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        if k % 50 == 0 || k == total {
            eprintln!(
                "  … {k}/{total} runs, {:.0} s",
                started.elapsed().as_secs_f64()
            );
        }
    };
    let envelope = EnvelopeBank::build(base, banks.setup(), &spec, &tick)?;
    let path = envelope.store(settings.cache_dir())?;
    eprintln!(
        "  {} banks in {:.0} s: {}",
        envelope.points(),
        envelope.build_s,
        path.display()
    );
    // The node's cache read its folder before the build: it is given the new envelope.
    banks.add_envelope(base, envelope);
    Ok(())
}

fn level(
    n: usize,
    stream_s: f64,
    (templates, encoding): (Templates<'_>, FrameEncoding),
    settings: &TwinSettings,
    banks: &Arc<BankCache>,
    dir: &std::path::Path,
) -> Result<LoadFigures> {
    let port = std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mcap = dir.join(format!("load-{n}.mcap"));
    let recorder = Recorder::start(RecorderConfig::new(RecordTarget::File(mcap.clone())))?;
    let alarms: Arc<std::sync::Mutex<Vec<AlarmEvent>>> = Arc::default();
    let mut config = NodeConfig::new(settings.clone(), "bench");
    // The bench measures how many assets one node holds: its capacity must not decide it.
    config.capacity = config.capacity.max(n);
    config.max_known_assets = config.max_known_assets.max(n);
    let a = alarms.clone();
    config.observer = Some(Arc::new(move |e| {
        if e.schema.name == schemas::ALARM_EVENT.name {
            if let (Ok(ev), Ok(mut v)) =
                (serde_json::from_slice::<AlarmEvent>(&e.payload), a.lock())
            {
                v.push(ev);
            }
        }
    }));
    let node_session = session::open(Role::Node, &SessionOptions::listen_on(&endpoint))?;
    let sink: Arc<dyn RecordSink> = Arc::new(recorder.handle());
    let node = TwinNode::start(node_session, config, banks.clone(), Some(sink))?;
    let rig_session = session::open(Role::Client, &SessionOptions::connect_to(&endpoint))?;
    let memory = RssSampler::start();
    let daq = publish_prerecorded(
        &rig_session,
        settings.prefix(),
        n,
        (templates, encoding),
        settings.window_s(),
    )?;
    let rig_wall_s = daq.wall_s;
    let rss = memory.stop();
    let published = daq.published;
    let total: u64 = published;
    let deadline = Instant::now() + Duration::from_secs(30);
    let accounted = |node: &TwinNode| -> u64 {
        node.status()
            .assets
            .iter()
            .map(|a| a.counters.received + a.counters.lost_by_gap)
            .sum()
    };
    while accounted(&node) < total && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(100));
    }
    let latencies = node.diagnosis_latencies_s();
    let report = node.shutdown();
    let stats = recorder.finish()?;
    let recorded_frames = frames_in(stats.per_topic.iter().map(|(t, n)| (t.as_str(), *n)));
    let read_back_frames = frames_read_back(&stats.files)?;
    for f in &stats.files {
        let _ = std::fs::remove_file(f);
    }
    let sum = |f: fn(&geartwin::stream::messages::AssetCounters) -> u64| -> u64 {
        report.assets.values().map(f).sum()
    };
    let onset_to_alarm_s = alarms.lock().ok().and_then(|v| {
        v.iter()
            .find(|e| e.asset == "load-000" && e.state == AlarmState::Unacknowledged)
            .map(|e| e.time_ns as f64 * 1e-9 - ONSET_S)
    });
    let lost = sum(|c| c.lost_by_gap);
    let overload = sum(|c| c.dropped_overload);
    let received = sum(|c| c.received);
    let latency_s = percentiles(latencies, [0.5, 0.95, 0.99, 1.0]);
    let publish_lateness_s = percentiles(daq.lateness_s, [0.5, 0.99, 1.0]);
    // The memory samples are in time order: a quarter of the way, half way, the end, the most.
    let rss_mib = [
        at_fraction(&rss, 0.25),
        at_fraction(&rss, 0.5),
        at_fraction(&rss, 1.0),
        rss.iter().copied().fold(f64::NAN, f64::max),
    ];
    Ok(LoadFigures {
        assets: n,
        stream_s,
        rig_wall_s,
        published: total,
        received,
        lost_by_gap: lost,
        dropped_overload: overload,
        diagnosed: sum(|c| c.diagnosed),
        recorded: stats.written,
        recorded_frames,
        read_back_frames,
        record_dropped: stats.dropped,
        latency_s,
        publish_lateness_s,
        rss_mib,
        onset_to_alarm_s,
        real_time: received == total
            && recorded_frames == total
            && read_back_frames == total
            && lost == 0
            && overload == 0
            && stats.dropped == 0
            && latency_s[3] < settings.hop_s()
            && publish_lateness_s[2] < MAX_PUBLISH_LATENESS_S,
    })
}

/// Vibration frames among `(topic, count)` pairs.
pub(super) fn frames_in<'a>(per_topic: impl Iterator<Item = (&'a str, u64)>) -> u64 {
    per_topic
        .filter(|(t, _)| t.ends_with("/vibration"))
        .map(|(_, n)| n)
        .sum()
}

/// Vibration frames in the files of a finished recording, read back.
pub(super) fn frames_read_back(files: &[std::path::PathBuf]) -> Result<u64> {
    let mut frames = 0;
    for f in files {
        let recording = geartwin::record::reader::scan_recording(f, |_| false)?;
        anyhow::ensure!(
            recording.problems.is_empty(),
            "{}: {:?}",
            f.display(),
            recording.problems
        );
        frames += recording
            .schema_counts
            .get(schemas::VIBRATION_FRAME.name)
            .copied()
            .unwrap_or(0);
    }
    Ok(frames)
}

/// The values of `v` at the quantiles `q` (nearest rank; NaN when empty).
pub(super) fn percentiles<const N: usize>(mut v: Vec<f64>, q: [f64; N]) -> [f64; N] {
    v.sort_by(f64::total_cmp);
    q.map(|q| at_fraction(&v, q))
}

/// The element `q` of the way through `v` (0 the first, 1 the last; NaN when empty).
fn at_fraction(v: &[f64], q: f64) -> f64 {
    v.get(((v.len().max(1) - 1) as f64 * q).round() as usize)
        .copied()
        .unwrap_or(f64::NAN)
}

/// Samples the process's resident memory (`VmRSS`, MiB) once a second on its own thread.
struct RssSampler {
    stop: Arc<std::sync::atomic::AtomicBool>,
    thread: std::thread::JoinHandle<Vec<f64>>,
}

impl RssSampler {
    fn start() -> Self {
        let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let s = stop.clone();
        let thread = std::thread::spawn(move || {
            let mut samples = Vec::new();
            while !s.load(std::sync::atomic::Ordering::Relaxed) {
                if let Some(mib) = resident_mib() {
                    samples.push(mib);
                }
                std::thread::sleep(Duration::from_secs(1));
            }
            samples
        });
        Self { stop, thread }
    }

    fn stop(self) -> Vec<f64> {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        self.thread.join().unwrap_or_default()
    }
}

/// The process's resident set (MiB), from `/proc/self/status`; `None` off Linux.
fn resident_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

/// What the simulated DAQs did.
struct DaqRun {
    published: u64,
    /// Each put's delay behind its real-rate schedule (s).
    lateness_s: Vec<f64>,
    /// Wall time from the first put's schedule to the last put (s).
    wall_s: f64,
}

/// The DAQs of the load test, made cheap so that the node is what is measured: one healthy and
/// one defective stream are simulated once, and each asset publishes the healthy one (asset 0
/// the defective one) under its own name, at real rate, with Zenoh `Block`. Asset `i` starts
/// `i/n` of a window late (its first frames are not sent), so the windows of the assets end at
/// different instants.
fn publish_prerecorded(
    session: &zenoh::Session,
    prefix: &str,
    n: usize,
    ((healthy, defective), encoding): (Templates<'_>, FrameEncoding),
    window_s: f64,
) -> Result<DaqRun> {
    use zenoh::Wait;
    let publishers = (0..n)
        .map(|i| {
            session
                .declare_publisher(geartwin::stream::keys::vibration(
                    prefix,
                    &format!("load-{i:03}"),
                ))
                .encoding(geartwin::stream::session::frame_encoding(encoding))
                .congestion_control(zenoh::qos::CongestionControl::Block)
                .wait()
                .map_err(|e| anyhow::anyhow!("publisher: {e}"))
        })
        .collect::<Result<Vec<_>>>()?;
    geartwin::rig::publisher::wait_for_subscribers(&publishers, Duration::from_secs(10));
    let frames_per_window = (window_s / FRAME_S).round() as usize;
    let first_frame = |i: usize| i * frames_per_window / n.max(1);
    let started = Instant::now();
    let mut published = 0;
    let frames = defective.len();
    let mut lateness_s = Vec::with_capacity(frames * n);
    let mut last_progress = Instant::now();
    for k in 0..frames {
        let due = Duration::from_secs_f64(k as f64 * FRAME_S);
        if let Some(wait) = due.checked_sub(started.elapsed()) {
            std::thread::sleep(wait);
        }
        if last_progress.elapsed() >= Duration::from_secs(60) {
            last_progress = Instant::now();
            eprintln!(
                "  … {:.0} of {:.0} s, {published} frames put, RSS {:.0} MiB",
                due.as_secs_f64(),
                frames as f64 * FRAME_S,
                resident_mib().unwrap_or(f64::NAN)
            );
        }
        for (i, p) in publishers.iter().enumerate() {
            if k < first_frame(i) {
                continue;
            }
            let template = if i == 0 {
                &defective[k]
            } else {
                &healthy[i % healthy.len()][k]
            };
            let payload = named(template, &format!("load-{i:03}"))?;
            p.put(payload)
                .wait()
                .map_err(|e| anyhow::anyhow!("put: {e}"))?;
            lateness_s.push(started.elapsed().saturating_sub(due).as_secs_f64());
            published += 1;
        }
    }
    Ok(DaqRun {
        published,
        lateness_s,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// One DAQ stream of the load test: its frame payloads, in order.
type Stream = Vec<Vec<u8>>;

/// The DAQ streams of the load test (healthy streams, defective stream).
type Templates<'a> = (&'a [Stream], &'a [Vec<u8>]);

/// The asset name of the templates: 8 bytes, as long as `load-NNN`, so that renaming a payload
/// changes no length (JSON or protobuf) and is a byte splice.
pub(super) const TEMPLATE_ASSET: &str = "TEMPLATE";

/// `template` with its asset renamed to `asset` (as long as [`TEMPLATE_ASSET`]).
pub(super) fn named(template: &[u8], asset: &str) -> Result<Vec<u8>> {
    let from = TEMPLATE_ASSET.as_bytes();
    anyhow::ensure!(
        asset.len() == from.len(),
        "asset `{asset}` is not 8 bytes long"
    );
    let at = template
        .windows(from.len())
        .position(|w| w == from)
        .ok_or_else(|| anyhow::anyhow!("a template without its asset name"))?;
    let mut out = template.to_vec();
    out[at..at + from.len()].copy_from_slice(asset.as_bytes());
    Ok(out)
}

/// The DAQ streams of the load test, as frame payloads in `encoding` for asset `TEMPLATE`: one
/// healthy stream per profile (simulated in parallel), and the first profile's with a pinion
/// defect of severity 0.4 from `onset_s`.
fn simulate_templates(
    profiles: &[OperatingProfile],
    stream_s: f64,
    onset_s: f64,
    encoding: FrameEncoding,
    channels: &[Channel],
) -> Result<(Vec<Stream>, Stream)> {
    use rayon::prelude::*;
    let make = |profile: &OperatingProfile, defects: Vec<DefectEvent>| -> Result<Stream> {
        let mut rig = daq_rig(
            TEMPLATE_ASSET,
            1000,
            (stream_s, profile.clone()),
            defects,
            channels,
        )?;
        let mut out = Vec::new();
        while let Some(f) = rig.next_frame()? {
            out.push(encoding.encode_frame(&f)?);
        }
        Ok(out)
    };
    let defect = vec![DefectEvent {
        gear: DefectGear::Pinion,
        severity: 0.4,
        at_s: onset_s,
    }];
    let mut streams = std::iter::once((&profiles[0], defect))
        .chain(profiles.iter().map(|p| (p, vec![])))
        .collect::<Vec<_>>()
        .into_par_iter()
        .map(|(p, d)| make(p, d))
        .collect::<Result<Vec<_>>>()?;
    let defective = streams.remove(0);
    Ok((streams, defective))
}

/// A simulated DAQ of the bench: the article's gearbox on `profile` for `duration_s`
/// (configured at its first point), `channels` at 20 dB SNR each, 100-ms frames, 3-digit ADC
/// resolution.
pub(super) fn daq_rig(
    asset: &str,
    seed: u64,
    (duration_s, profile): (f64, OperatingProfile),
    defects: Vec<DefectEvent>,
    channels: &[Channel],
) -> Result<RigAsset> {
    let base = Config::paper();
    Ok(RigAsset::new(RigSpec {
        asset: asset.into(),
        profile,
        base,
        sensor: SensorConfig {
            snr_db: Some(20.0),
            seed,
            channels: channels.iter().map(|c| c.name().to_string()).collect(),
            ..SensorConfig::default()
        },
        frame_len: 2560,
        defects,
        duration_s,
        resolution_digits: Some(3),
    })?)
}

/// The length of one DAQ frame (s): 2560 samples at 25.6 kHz.
const FRAME_S: f64 = 0.1;

/// Summary of the levels: the most assets held in real time.
pub fn most_in_real_time(levels: &[LoadFigures]) -> Option<usize> {
    levels
        .iter()
        .filter(|f| f.real_time)
        .map(|f| f.assets)
        .max()
}

/// Single-thread costs of one asset under `operation` (the first wind's profile): medians of
/// the rig producing a 100-ms frame and of the node's pipeline taking it, split by stage
/// ([`Stage`]), of one diagnosed window and its stages, and of recording a frame.
#[derive(Debug, Clone, serde::Serialize)]
pub struct AssetCosts {
    /// The rig producing one frame (s; the DAQ's work, not the node's).
    pub rig_frame_s: f64,
    /// The node taking one frame that completes no window (s): decode, validation, twin
    /// prediction, windowing.
    pub frame_s: f64,
    /// Its stages (s, medians over frames): `decode`, `validation`, `twin_prediction`.
    pub frame_stages_s: std::collections::BTreeMap<&'static str, f64>,
    /// The node taking a frame that completes a window, less a plain frame's cost: the window's
    /// diagnosis, bank match and alarm update (s).
    pub window_s: f64,
    /// Its stages (s, medians over windows): `speed`, `tsa`, `indicators`, `sidebands`,
    /// `poincare` (sections, clusters, correlation dimension, 0-1 test; the surrogate test
    /// not counted), `surrogates`, `bank_match`, `view` (the board's spectra and sections).
    pub window_stages_s: std::collections::BTreeMap<&'static str, f64>,
    /// The recorder writing one frame's messages to MCAP (s, on its own thread).
    pub record_frame_s: f64,
    /// Hop between diagnosed windows (s).
    pub hop_s: f64,
    /// Share of one core one asset needs at real rate: frames per second × (frame + record)
    /// plus window ÷ hop.
    pub core_share: f64,
    /// Frames and windows measured.
    pub frames: usize,
    /// Windows measured.
    pub windows: usize,
}

/// Stream seconds of [`frame_costs`]: enough windows at the default hop for a median.
const COST_STREAM_S: f64 = 60.0;

/// Measures [`AssetCosts`] on this thread, at the node's default settings monitoring
/// `channels`, with frames arriving in `encoding` (decoded and recorded as such).
pub fn frame_costs(
    operation: LoadOperation,
    channels: &[Channel],
    encoding: FrameEncoding,
    dir: &std::path::Path,
) -> Result<AssetCosts> {
    use geartwin::diagnostics::cost::{self, Stage};
    use geartwin::twin::asset::AssetPipeline;
    let settings = TwinSettings::new(TwinOptions {
        cache_dir: load_cache_dir(operation, dir),
        channels: channels.to_vec(),
        ..TwinOptions::default()
    })?;
    let hop_s = settings.hop_s();
    let banks = Arc::new(BankCache::new(
        settings.signatures().clone(),
        settings.cache_dir().to_path_buf(),
    ));
    // The banks of every asset's profile, as the load levels take them: one envelope serves
    // both (the first wind's own range would be a second, smaller one).
    let mut profiles = load_profiles(operation, COST_STREAM_S)?;
    prepare_banks(&Config::paper(), &profiles, &settings, &banks)?;
    let profile = profiles.remove(0);
    let mut rig = daq_rig("cost", 1, (COST_STREAM_S, profile), vec![], channels)?;
    let mut pipeline = AssetPipeline::new("cost", Arc::new(settings), banks);
    let (mut gen, mut take, mut window) = (Vec::new(), Vec::new(), Vec::new());
    let mut frame_stages: Vec<[f64; Stage::ALL.len()]> = Vec::new();
    let mut window_stages: Vec<[f64; Stage::ALL.len()]> = Vec::new();
    let mut emitted = Vec::new();
    loop {
        let t = Instant::now();
        let Some(frame) = rig.next_frame()? else {
            break;
        };
        let payload = encoding.encode_frame(&frame)?;
        gen.push(t.elapsed().as_secs_f64());
        let _ = cost::take();
        let t = Instant::now();
        let out = pipeline.on_frame_encoded(&payload, encoding);
        let dt = t.elapsed().as_secs_f64();
        let mut stages = cost::take();
        // The surrogate test runs inside the Poincaré stage: each reported on its own.
        stages[Stage::Poincare as usize] -= stages[Stage::Surrogates as usize];
        if out.iter().any(|e| e.schema.name == schemas::DIAGNOSIS.name) {
            window.push(dt);
            window_stages.push(stages);
        } else {
            take.push(dt);
            frame_stages.push(stages);
        }
        emitted.extend(out);
    }
    let med = |v: &[f64]| geartwin::analysis::stats::median(v);
    let stage_medians = |rows: &[[f64; Stage::ALL.len()]], wanted: &[Stage]| {
        wanted
            .iter()
            .map(|&st| {
                let v: Vec<f64> = rows.iter().map(|r| r[st as usize]).collect();
                (st.name(), med(&v))
            })
            .collect::<std::collections::BTreeMap<_, _>>()
    };
    let frame_stages_s = stage_medians(&frame_stages, &Stage::FRAME);
    let window_stages_s = stage_medians(&window_stages, &Stage::WINDOW);
    let frame_s = med(&take);
    let window_s = (med(&window) - frame_s).max(0.0);
    let record_frame_s = record_cost(&emitted, dir)? / (take.len() + window.len()).max(1) as f64;
    Ok(AssetCosts {
        rig_frame_s: med(&gen),
        frame_s,
        frame_stages_s,
        window_s,
        window_stages_s,
        record_frame_s,
        hop_s,
        core_share: (frame_s + record_frame_s) / FRAME_S + window_s / hop_s,
        frames: take.len() + window.len(),
        windows: window.len(),
    })
}

/// Wall time of the recorder writing `messages` to an MCAP file (its thread does the work;
/// this one only queues), from the first message queued to the file closed (s).
fn record_cost(messages: &[geartwin::twin::asset::Emitted], dir: &std::path::Path) -> Result<f64> {
    let path = dir.join("cost.mcap");
    let recorder = Recorder::start(RecorderConfig::new(RecordTarget::File(path)))?;
    let handle = recorder.handle();
    let started = Instant::now();
    for m in messages {
        handle.record(geartwin::record::recorder::RecordMessage {
            topic: m.key.clone(),
            schema: m.schema,
            payload: m.payload.clone(),
            log_time_ns: m.time_ns,
            publish_time_ns: m.time_ns,
        });
    }
    let stats = recorder.finish()?;
    let spent = started.elapsed().as_secs_f64();
    for f in &stats.files {
        let _ = std::fs::remove_file(f);
    }
    anyhow::ensure!(
        stats.dropped == 0,
        "the cost recording dropped {} messages",
        stats.dropped
    );
    Ok(spent)
}
