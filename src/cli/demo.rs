//! `geartwin demo`: the main job on embedded defaults, live, in one process over loopback Zenoh.
//!
//! A rig runs the article's scenarios in turn (healthy, wheel 40 %, pinion 40 %, pinion 60 %),
//! each as its own asset with the defect appearing mid-run; the twin node diagnoses and records;
//! an alarm subscriber prints the alarms as they arrive; a closing table gives, per scenario, the
//! located defect, its estimated severity and the time from defect onset to the alarm.

use anyhow::{Context, Result};
use clap::Args;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use super::twin::{alarm_line, metadata};
use geartwin::alarm::{AlarmEvent, AlarmState};
use geartwin::daq::SensorConfig;
use geartwin::model::{Config, DefectGear};
use geartwin::plot::{line_chart, ChartSpec, Series};
use geartwin::record::recorder::{RecordTarget, Recorder, RecorderConfig};
use geartwin::rig::publisher::{publish_rig, Rate};
use geartwin::rig::{DefectEvent, RigAsset, RigSpec};
use geartwin::stream::keys;
use geartwin::stream::messages::DiagnosisMessage;
use geartwin::stream::schemas;
use geartwin::stream::session::{self, Role, SessionOptions};
use geartwin::twin::bank::BankCache;
use geartwin::twin::node::{NodeConfig, RecordSink, TwinNode};
use geartwin::twin::predictor::{config_at, OperatingPointSi};
use geartwin::twin::settings::{TwinOptions, TwinSettings};
use zenoh::Wait;

/// Arguments of `geartwin demo`.
#[derive(Debug, Args)]
#[command(
    after_help = "Runs healthy, wheel 40 %, pinion 40 % and pinion 60 % at the article's \
operating point (1015 rpm, b = 0.05 mm), one after another, through rig → Zenoh → twin → alarm \
subscriber, and prints a table. The recording (demo.mcap), a severity figure and the signature \
cache go to DIR. `geartwin demo --offline` runs the earlier model-only demo."
)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(long, value_name = "DIR", default_value = "geartwin-demo")]
    out: PathBuf,
    /// Stream length of each scenario (s).
    #[arg(long, default_value_t = 40.0, value_name = "S")]
    scenario_s: f64,
    /// Defect onset in each scenario (s).
    #[arg(long, default_value_t = 12.0, value_name = "S")]
    onset_s: f64,
    /// Rig speed: N× real time or max.
    #[arg(long, default_value = "6", value_name = "RATE")]
    rate: Rate,
    /// Time between diagnosis windows (s).
    #[arg(long, default_value_t = 2.5, value_name = "S")]
    hop_s: f64,
    /// The node's endpoint (a free loopback port by default).
    #[arg(long, value_name = "ENDPOINT")]
    endpoint: Option<String>,
    /// The model-only demo of the article's scenarios (no streaming).
    #[arg(long)]
    offline: bool,
    /// Serve the operator board here during the run (a free loopback port when this one is
    /// taken).
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8080")]
    http: std::net::SocketAddr,
    /// Run without the operator board.
    #[arg(long)]
    no_board: bool,
    /// Keep the node and the board up after the run, until Ctrl-C, to look at the board.
    #[arg(long)]
    linger: bool,
}

struct Scenario {
    name: &'static str,
    label: &'static str,
    defect: Option<(DefectGear, f64)>,
}

const SCENARIOS: [Scenario; 4] = [
    Scenario {
        name: "healthy",
        label: "healthy",
        defect: None,
    },
    Scenario {
        name: "wheel40",
        label: "wheel 40 %",
        defect: Some((DefectGear::Wheel, 0.4)),
    },
    Scenario {
        name: "pinion40",
        label: "pinion 40 %",
        defect: Some((DefectGear::Pinion, 0.4)),
    },
    Scenario {
        name: "pinion60",
        label: "pinion 60 %",
        defect: Some((DefectGear::Pinion, 0.6)),
    },
];

#[derive(Default)]
struct Seen {
    diagnoses: BTreeMap<String, Vec<DiagnosisMessage>>,
    alarms: BTreeMap<String, Vec<AlarmEvent>>,
}

/// Runs `geartwin demo`.
pub fn run(args: DemoArgs) -> Result<()> {
    if args.offline {
        return super::demo_offline::run(super::demo_offline::DemoArgs { out: args.out });
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let started = Instant::now();
    let base = Config::paper();
    let settings = TwinSettings::new(TwinOptions {
        hop_s: args.hop_s,
        cache_dir: args.out.join("signatures"),
        ..TwinOptions::default()
    })?;
    let banks = Arc::new(BankCache::new(
        settings.signatures().clone(),
        settings.cache_dir().to_path_buf(),
    ));
    eprintln!(
        "building the twin's signature bank at {} rpm (cached in {})…",
        base.operating.pinion_rpm,
        settings.cache_dir().display()
    );
    let op = OperatingPointSi {
        pinion_rpm: base.operating.pinion_rpm,
        pinion_torque_nm: base.load.pinion_torque_nm,
    };
    banks.bank(&config_at(&base, op))?;

    let endpoint = match &args.endpoint {
        Some(e) => e.clone(),
        None => format!("tcp/127.0.0.1:{}", free_port()?),
    };
    let mcap = args.out.join("demo.mcap");
    let mut rc = RecorderConfig::new(RecordTarget::File(mcap.clone()));
    rc.metadata = metadata(&settings, "demo");
    let recorder = Recorder::start(rc)?;
    let seen = Arc::new(Mutex::new(Seen::default()));
    let mut config = NodeConfig::new(settings.clone(), "demo");
    let s = seen.clone();
    config.observer = Some(Arc::new(move |e| collect(&s, e)));
    let node_session = session::open(Role::Node, &SessionOptions::listen_on(&endpoint))?;
    let board = (!args.no_board)
        .then(|| start_board(node_session.clone(), &settings, args.http))
        .transpose()?;
    let sink: Arc<dyn RecordSink> = Arc::new(recorder.handle());
    let node = TwinNode::start(node_session, config, banks, Some(sink))?;
    if let Some(b) = &board {
        eprintln!("operator board: {}  (open it in a browser)", b.url());
    }

    let client = session::open(Role::Client, &SessionOptions::connect_to(&endpoint))?;
    let _alarm_subscriber = client
        .declare_subscriber(keys::every_asset(settings.prefix(), "alarm"))
        .callback(|sample| {
            if let Ok(e) = serde_json::from_slice::<AlarmEvent>(&sample.payload().to_bytes()) {
                eprint!("\r{:<100}\r", "");
                println!("{}", alarm_line(&e));
            }
        })
        .wait()
        .map_err(|e| anyhow::anyhow!("alarm subscriber: {e}"))?;
    let rig_session = session::open(Role::Client, &SessionOptions::connect_to(&endpoint))?;
    let stop = AtomicBool::new(false);
    let mut published = BTreeMap::new();
    for (i, sc) in SCENARIOS.iter().enumerate() {
        let mut assets = vec![rig_asset(&base, sc, &args, i as u64)?];
        published.extend(publish_rig(
            &rig_session,
            settings.prefix(),
            &mut assets,
            args.rate,
            &stop,
            &|d, n| {
                if d % 10 != 0 && d != n {
                    return;
                }
                eprint!(
                    "\r[{}/{}] {:<12} stream {:>5.1} s of {:.0} s{}   ",
                    i + 1,
                    SCENARIOS.len(),
                    sc.label,
                    d as f64 * 0.1,
                    n as f64 * 0.1,
                    if sc.defect.is_some() && d as f64 * 0.1 >= args.onset_s {
                        "  (defect present)"
                    } else {
                        ""
                    }
                )
            },
        )?);
    }
    eprint!("\r{:<100}\r", "waiting for the last windows…");
    wait_until_done(&node, &published);
    std::thread::sleep(Duration::from_millis(300));
    if let (true, Some(b)) = (args.linger, &board) {
        eprintln!(
            "\rthe run is over; the board stays on {} (Ctrl-C to stop)",
            b.url()
        );
        super::zenoh_args::wait_until_stopped(None)?;
    }
    if let Some(b) = board {
        b.shutdown();
    }
    let report = node.shutdown();
    let stats = recorder.finish()?;
    eprintln!(
        "\r{:<100}",
        format!("done in {:.1} s", started.elapsed().as_secs_f64())
    );
    let seen = seen.lock().map_err(|_| anyhow::anyhow!("lock"))?;
    print_table(&seen, &args);
    let figure = severity_figure(&seen, &args)?;
    let frames: u64 = report.assets.values().map(|c| c.accepted).sum();
    println!(
        "\n{} frames diagnosed in {} windows; recording: {} ({} messages); figure: {}",
        frames,
        report.assets.values().map(|c| c.diagnosed).sum::<u64>(),
        mcap.display(),
        stats.written,
        figure.display()
    );
    println!("inspect it with `geartwin inspect {}`", mcap.display());
    Ok(())
}

fn rig_asset(base: &Config, sc: &Scenario, args: &DemoArgs, i: u64) -> Result<RigAsset> {
    Ok(RigAsset::new(RigSpec {
        asset: sc.name.to_string(),
        base: base.clone(),
        sensor: SensorConfig {
            snr_db: Some(20.0),
            seed: 700 + i,
            ..SensorConfig::default()
        },
        frame_len: 2560,
        profile: geartwin::model::OperatingProfile::constant(
            base.operating.pinion_rpm,
            base.load.pinion_torque_nm,
        ),
        defects: sc
            .defect
            .map(|(gear, severity)| DefectEvent {
                gear,
                severity,
                at_s: args.onset_s,
            })
            .into_iter()
            .collect(),
        duration_s: args.scenario_s,
        resolution_digits: Some(4),
    })?)
}

fn collect(seen: &Mutex<Seen>, e: &geartwin::twin::asset::Emitted) {
    let Ok(mut seen) = seen.lock() else { return };
    if e.schema.name == schemas::DIAGNOSIS.name {
        if let Ok(d) = serde_json::from_slice::<DiagnosisMessage>(&e.payload) {
            seen.diagnoses.entry(d.asset.clone()).or_default().push(d);
        }
    } else if e.schema.name == schemas::ALARM_EVENT.name {
        if let Ok(a) = serde_json::from_slice::<AlarmEvent>(&e.payload) {
            seen.alarms.entry(a.asset.clone()).or_default().push(a);
        }
    }
}

/// Waits until every published frame is accounted for (received, or lost by a sequence gap)
/// in the node's status — each is processed before its count shows — or nothing has moved for
/// five seconds (frames lost at the very end leave no gap behind them).
fn wait_until_done(node: &TwinNode, published: &BTreeMap<String, u64>) {
    let accounted = |node: &TwinNode| -> BTreeMap<String, u64> {
        node.status()
            .assets
            .iter()
            .map(|a| {
                (
                    a.asset.clone(),
                    a.counters.received + a.counters.lost_by_gap,
                )
            })
            .collect()
    };
    let mut last = accounted(node);
    let mut moved = Instant::now();
    while moved.elapsed() < Duration::from_secs(5) {
        if published
            .iter()
            .all(|(a, n)| last.get(a).is_some_and(|m| m >= n))
        {
            return;
        }
        std::thread::sleep(Duration::from_millis(100));
        let now = accounted(node);
        if now != last {
            last = now;
            moved = Instant::now();
        }
    }
}

fn print_table(seen: &Seen, args: &DemoArgs) {
    println!(
        "\n{:<12} {:>9} {:>9} │ {:>9} {:>22} {:>16}",
        "scenario", "true", "true S", "found", "severity [band]", "onset → alarm"
    );
    for sc in &SCENARIOS {
        let diags = seen.diagnoses.get(sc.name).map_or(&[][..], Vec::as_slice);
        // The windows wholly after the onset describe the defect.
        let after: Vec<&DiagnosisMessage> = diags
            .iter()
            .filter(|d| d.window_start_ns as f64 * 1e-9 >= args.onset_s)
            .collect();
        let last = after.last().copied().or(diags.last());
        let (found, sev) = last.and_then(|d| d.defect.as_ref()).map_or(
            ("n/a".to_string(), "n/a".to_string()),
            |e| {
                (
                    e.location.as_str().to_string(),
                    format!(
                        "{:.3} [{:.2}, {:.2}]",
                        e.severity, e.severity_low, e.severity_high
                    ),
                )
            },
        );
        let alarm = seen
            .alarms
            .get(sc.name)
            .and_then(|v| v.iter().find(|e| e.state == AlarmState::Unacknowledged));
        let to_alarm = match (alarm, sc.defect) {
            (Some(a), Some(_)) => format!(
                "{:.1} s ({})",
                a.time_ns as f64 * 1e-9 - args.onset_s,
                a.location.as_str()
            ),
            (Some(a), None) => format!("FALSE ALARM ({})", a.location.as_str()),
            (None, Some(_)) => "no alarm".to_string(),
            (None, None) => "none (correct)".to_string(),
        };
        let (tl, ts) = sc
            .defect
            .map_or(("none".to_string(), "-".to_string()), |(g, s)| {
                (g.as_str().to_string(), format!("{s:.2}"))
            });
        println!(
            "{:<12} {:>9} {:>9} │ {:>9} {:>22} {:>16}",
            sc.label, tl, ts, found, sev, to_alarm
        );
    }
    println!(
        "\n(severity: the signature match of the last 10-s window, 20 dB SNR; onset → alarm: from \
         the defect's appearance at {:.0} s to the first raised alarm, with k-of-n persistence)",
        args.onset_s
    );
}

fn severity_figure(seen: &Seen, args: &DemoArgs) -> Result<PathBuf> {
    let series: Vec<Series> = SCENARIOS
        .iter()
        .enumerate()
        .map(|(i, sc)| {
            let pts = seen
                .diagnoses
                .get(sc.name)
                .map(|v| {
                    v.iter()
                        .filter_map(|d| {
                            d.defect.as_ref().map(|e| {
                                let s = if e.location == DefectGear::None {
                                    0.0
                                } else {
                                    e.severity
                                };
                                (d.time_ns as f64 * 1e-9, s)
                            })
                        })
                        .collect()
                })
                .unwrap_or_default();
            Series::line(sc.label, pts).color(i)
        })
        .collect();
    let spec = ChartSpec::new(format!(
        "Estimated severity per diagnosis window (defect appears at {:.0} s)",
        args.onset_s
    ))
    .x_axis("end of window", "s")
    .y_axis("estimated severity S", "");
    let stem = args.out.join("severity");
    line_chart(&stem, &spec, &series)?;
    Ok(stem.with_extension("png"))
}

/// The board on the node's session at `addr`, or on a free loopback port when `addr` is taken.
fn start_board(
    session: zenoh::Session,
    settings: &TwinSettings,
    addr: std::net::SocketAddr,
) -> Result<geartwin::board::Board> {
    let options = |http| geartwin::board::BoardOptions {
        prefix: settings.prefix().to_string(),
        http,
        config: geartwin::board::BoardConfig::default(),
        limits: *settings.alarm(),
        foxglove: None,
        record: None,
    };
    match geartwin::board::Board::start(session.clone(), options(addr)) {
        Ok(b) => Ok(b),
        Err(e) => {
            eprintln!("board: {e}; taking a free port instead");
            let any = std::net::SocketAddr::new(addr.ip(), 0);
            Ok(geartwin::board::Board::start(session, options(any))?)
        }
    }
}

fn free_port() -> Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port())
}
