//! `geartwin twin`: the twin node.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use super::board_args::BoardArgs;
use super::model_args::{GearboxArg, ModelArgs};
use super::zenoh_args::{wait_until_stopped, ZenohArgs};
use geartwin::alarm::AlarmEvent;
use geartwin::diagnostics::prognosis::PrognosisConfig;
use geartwin::record::recorder::{RecordTarget, Recorder, RecorderConfig};
use geartwin::rig::parse_duration_s;
use geartwin::stream::schemas;
use geartwin::stream::session::{self, Role};
use geartwin::twin::bank::BankCache;
use geartwin::twin::node::{NodeConfig, NodeReport, TwinNode};
use geartwin::twin::settings::{TwinOptions, TwinSettings};

/// Arguments of `geartwin twin`.
#[derive(Debug, Args)]
#[command(
    after_help = "Subscribes to <prefix>/*/vibration (or the named assets), publishes \
<prefix>/<asset>/twin, …/diagnosis and …/alarm, takes commands on …/alarm/ack, answers \
…/status queries and holds the liveliness token <prefix>/@live/<node>.\n\nFleet: nodes on one \
Zenoh network (e.g. all connected to `geartwin router`) share the assets. Each holds the token \
<prefix>/@fleet/<node>/<capacity>; all compute the same owner per asset (capacity-bounded \
rendezvous hashing), so each asset is diagnosed by one node; a node that stops or dies is \
noticed by its token and its assets are taken over with their alarm state, which every owner \
publishes on <prefix>/<asset>/state and every node keeps (on disk with --state-dir). Every \
output names its `node` and `ownership_epoch`. Each alarm change is one \
line on stdout; on exit (duration, Ctrl-C or SIGTERM) the recording is finished and the counts of \
every asset are printed.\n\n--gearbox FILE.toml: the twin models the drivetrain file's twin \
stage (its pinion and wheel teeth); the signature bank and the configuration hash follow.\n\n\
--assets FILE.toml: monitor real drivetrains instead, from the DAQ's own channels \
(VibrationFrame version 2: free channel names, `tachs` on any shaft, the DAQ's operating point): \
each asset's window runs the drivetrain front end against its baseline (`geartwin baseline \
learn --gearbox`), publishes the verdict and the suspect gear or bearing, and raises alert and \
danger alarms per gear and bearing, named as the gearbox file names them.\n\n--http ADDR serves the operator board from this process (see `geartwin board --help`); \
--foxglove ADDR the Foxglove WebSocket live view of the same topics."
)]
pub struct TwinArgs {
    /// Record every input and output to this MCAP file.
    #[arg(long, value_name = "FILE.mcap", conflicts_with = "record_dir")]
    record: Option<PathBuf>,
    /// Record into this folder, one file per rotation (geartwin-<UTC>-<n>.mcap).
    #[arg(long, value_name = "DIR")]
    record_dir: Option<PathBuf>,
    /// Start a new recording file after this many MiB.
    #[arg(long, value_name = "MIB")]
    rotate_mib: Option<u64>,
    /// Start a new recording file after this long, e.g. 1h.
    #[arg(long, value_name = "DURATION")]
    rotate_every: Option<String>,
    /// Stop after this long (default: until Ctrl-C / SIGTERM).
    #[arg(long, value_name = "DURATION")]
    duration: Option<String>,
    /// Monitor only these assets (repeatable); default: every asset seen.
    #[arg(long = "asset", value_name = "NAME")]
    assets: Vec<String>,
    /// Monitor the real drivetrains of this assets file instead (one `[[asset]]` per asset:
    /// name, gearbox, channels as the DAQ names them, baseline, window_s, hop_s, alarm; paths
    /// relative to the file). Each window runs the drivetrain front end over all the asset's
    /// channels, judges it against its baseline and raises alarms per gear and bearing.
    #[arg(long = "assets", value_name = "FILE.toml", conflicts_with = "assets")]
    assets_file: Option<PathBuf>,
    /// Node name (liveliness token and node status key).
    #[arg(long, default_value = "twin-1")]
    node: String,
    /// Diagnosis window (s); the signature bank is measured over the same length.
    #[arg(long, default_value_t = 10.0, value_name = "S")]
    window_s: f64,
    /// Time between windows (s), at most the window.
    #[arg(long, default_value_t = 10.0, value_name = "S")]
    hop_s: f64,
    /// The severity at which a gear counts as failed: each gear's remaining useful life is the
    /// time until its fitted severity trend reaches it (Diagnosis `prognosis`, from the gear's
    /// first alert on).
    #[arg(long, default_value_t = 0.7, value_name = "S")]
    failure_severity: f64,
    /// Monitored channels: a count N (the first N of the eight high-speed-stage accelerometers
    /// acc_pinion_{x,y,z,xy45}, acc_wheel_{x,y,z,xy45}, as `geartwin rig --channels N` sends
    /// them) or comma-separated names. Each is diagnosed against its own signature bank and
    /// the estimates are combined; the first is the primary channel.
    #[arg(long, default_value = "acc_pinion_x_mps2", value_name = "N|NAMES")]
    channels: String,
    /// Signature cache folder (default: $GEARTWIN_CACHE or ~/.cache/geartwin/signatures).
    #[arg(long, value_name = "DIR")]
    cache: Option<PathBuf>,
    /// Build missing signature banks on the asset's own thread (the window waits) instead of
    /// in the background (the default: windows at a point no bank covers yet are diagnosed
    /// model-free, their Diagnosis says `model_pending`). For reproducible runs and tests.
    #[arg(long)]
    wait_for_banks: bool,
    /// Frames queued per asset before new ones are dropped (and counted).
    #[arg(long, default_value_t = 1200)]
    queue: usize,
    /// Payload bytes queued per asset before new frames are dropped (and counted), in MiB.
    #[arg(long, default_value_t = 64, value_name = "MIB")]
    queue_mib: usize,
    /// Keep every asset's retained state (alarm states, shelves, acknowledgements, the latest
    /// diagnosis) in this folder, written atomically and read back at start, so a restart
    /// forgets nothing. Default: in memory only (the fleet still keeps it while a node lives).
    #[arg(long, value_name = "DIR")]
    state_dir: Option<PathBuf>,
    /// The most assets this node takes from the fleet (default: 80 % of the cores over the
    /// measured cost of one asset, 3.1 % of a core per channel).
    #[arg(long, value_name = "N")]
    capacity: Option<usize>,
    /// How long the node listens to the fleet (members, retained states) before it takes its
    /// first assets, so that nodes restarted together agree at once and continue from the
    /// newest copy of every state (s).
    #[arg(long, default_value_t = 2.0, value_name = "S")]
    settle_s: f64,
    #[command(flatten)]
    board: BoardArgs,
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    gearbox: GearboxArg,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

/// The node's settings from the command line.
pub fn settings(args: &TwinArgs) -> Result<TwinSettings> {
    let base = args.gearbox.load(&args.model)?;
    let defaults = TwinOptions::default();
    let channels = geartwin::daq::Channel::parse_list(&args.channels)
        .map_err(|e| anyhow::anyhow!("--channels {}: {e}", args.channels))?;
    TwinSettings::new(TwinOptions {
        prefix: args.zenoh.prefix.clone(),
        base,
        channels,
        window_s: args.window_s,
        hop_s: args.hop_s,
        cache_dir: args.cache.clone().unwrap_or(defaults.cache_dir.clone()),
        prognosis: PrognosisConfig {
            failure_threshold: args.failure_severity,
            ..defaults.prognosis.clone()
        },
        ..defaults
    })
    .map_err(|e| {
        anyhow::anyhow!(
            "--window-s {} / --hop-s {} / --channels {} / --failure-severity {}: {e}",
            args.window_s,
            args.hop_s,
            args.channels,
            args.failure_severity
        )
    })
}

/// Prints one alarm change as one line.
pub fn alarm_line(e: &AlarmEvent) -> String {
    // A component alarm evaluates its health indicator; the twin's, the severity S.
    let what = match e.location {
        geartwin::alarm::Location::Component(_) => "HI",
        _ => "S",
    };
    format!(
        "ALARM {:<14} {:>6}/{:<6} {:>24} → {:<24} {what} = {:.3}  t = {:.1} s  {}",
        e.asset,
        e.location.as_str(),
        e.level.as_str(),
        e.previous_state.as_str(),
        e.state.as_str(),
        e.severity,
        e.time_ns as f64 * 1e-9,
        e.reason
    )
}

/// Runs `geartwin twin`.
pub fn run(args: TwinArgs) -> Result<()> {
    let settings = settings(&args)?;
    // The node records the commands it receives: the board in its process records none itself.
    let board_options = args
        .board
        .options(settings.prefix(), *settings.alarm(), None)?;
    let duration = args.duration.as_deref().map(parse_duration_s).transpose()?;
    let recorder = match (&args.record, &args.record_dir) {
        (Some(f), _) => Some(RecordTarget::File(f.clone())),
        (None, Some(d)) => Some(RecordTarget::Dir(d.clone())),
        (None, None) => None,
    }
    .map(|target| {
        let mut c = RecorderConfig::new(target);
        c.rotate_bytes = args.rotate_mib.map(|m| m << 20);
        c.rotate_interval = args
            .rotate_every
            .as_deref()
            .map(parse_duration_s)
            .transpose()?
            .map(Duration::from_secs_f64);
        c.metadata = metadata(&settings, &args.node);
        Recorder::start(c).context("cannot start the recorder")
    })
    .transpose()?;
    let banks = BankCache::new(
        settings.signatures().clone(),
        settings.cache_dir().to_path_buf(),
    );
    let banks = Arc::new(if args.wait_for_banks {
        banks
    } else {
        banks.building_in_background()
    });
    let mut config = NodeConfig::new(settings, &args.node);
    config.assets = args.assets.clone();
    if let Some(path) = &args.assets_file {
        let file = geartwin::twin::assets::load(path)?;
        for a in &file.assets {
            eprintln!(
                "asset `{}`: {} ({} stage(s), {} bearing(s)), channels {}, window {:.3} s every \
                 {:.3} s, {}",
                a.name,
                a.gearbox_path.display(),
                a.spec.stages.len(),
                a.spec.bearings.len(),
                a.channels
                    .iter()
                    .map(|c| c.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
                a.window_s,
                a.hop_s,
                reference_of(a)
            );
        }
        config.assets = file.names();
        config.capacity = config.capacity.max(file.assets.len());
        config.max_known_assets = config.max_known_assets.max(file.assets.len());
        config.drivetrain_assets = Some(Arc::new(file));
    }
    config.queue_capacity = args.queue;
    config.queue_bytes = args.queue_mib.saturating_mul(1 << 20);
    if let Some(c) = args.capacity {
        anyhow::ensure!(c > 0, "--capacity {c}: a node takes at least one asset");
        config.capacity = c;
        config.max_known_assets = config.max_known_assets.max(c);
    }
    config.state_dir = args.state_dir.clone();
    anyhow::ensure!(
        args.settle_s.is_finite() && (0.0..=600.0).contains(&args.settle_s),
        "--settle-s {}: between 0 and 600 s",
        args.settle_s
    );
    config.settle = Duration::from_secs_f64(args.settle_s);
    let capacity = config.capacity;
    config.observer = Some(Arc::new(|e| {
        if e.schema.name == schemas::ALARM_EVENT.name {
            if let Ok(event) = serde_json::from_slice::<AlarmEvent>(&e.payload) {
                println!("{}", alarm_line(&event));
            }
        }
    }));
    let session = session::open(Role::Node, &args.zenoh.options())?;
    let board_session = session.clone();
    let sink = recorder
        .as_ref()
        .map(|r| Arc::new(r.handle()) as Arc<dyn geartwin::twin::node::RecordSink>);
    let node = TwinNode::start(session.clone(), config, banks, sink)?;
    eprintln!(
        "twin node `{}` running, capacity {capacity} assets{} (Ctrl-C to stop){}",
        args.node,
        args.state_dir
            .as_ref()
            .map(|d| format!(", state in {}", d.display()))
            .unwrap_or_default(),
        recorder
            .as_ref()
            .map(|r| format!("; recording to {}", r.stats().file.display()))
            .unwrap_or_default()
    );
    let board = board_options
        .map(|o| geartwin::board::Board::start(board_session, o))
        .transpose()?;
    if let Some(b) = &board {
        eprintln!("operator board on {}", b.url());
        if let Some(f) = b.foxglove_url() {
            eprintln!("Foxglove live view on {f} (layout: docs/foxglove/geartwin.json)");
        }
    }
    wait_until_stopped(duration)?;
    if let Some(b) = board {
        b.shutdown();
    }
    let report = node.shutdown();
    let stats = recorder.map(Recorder::finish).transpose()?;
    print_report(&report);
    if let Some(s) = stats {
        println!(
            "recorded {} messages ({} dropped) to {}",
            s.written,
            s.dropped,
            s.files
                .iter()
                .map(|f| f.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(())
}

/// The metadata record of every recording file.
pub fn metadata(settings: &TwinSettings, node: &str) -> std::collections::BTreeMap<String, String> {
    let mut m = std::collections::BTreeMap::new();
    m.insert("software_version".into(), geartwin::VERSION.to_string());
    m.insert("node".into(), node.to_string());
    m.insert("config_hash".into(), settings.config_hash().to_string());
    m.insert("config_toml".into(), settings.base().to_toml_string());
    m.insert("window_s".into(), settings.window_s().to_string());
    m.insert("hop_s".into(), settings.hop_s().to_string());
    m.insert(
        "failure_severity".into(),
        settings.prognosis().failure_threshold.to_string(),
    );
    let channels: Vec<&str> = settings.channels().iter().map(|c| c.name()).collect();
    m.insert("channels".into(), channels.join(","));
    m.insert("prefix".into(), settings.prefix().to_string());
    m
}

/// The closing table of counts.
pub fn print_report(report: &NodeReport) {
    println!(
        "{:<20} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "asset",
        "received",
        "accepted",
        "rejected",
        "lost-gap",
        "overload",
        "bytes",
        "commands",
        "twin-err",
        "ser-err",
        "diagnosed",
        "recorded"
    );
    for (asset, c) in &report.assets {
        println!(
            "{:<20} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
            asset,
            c.received,
            c.accepted,
            c.rejected,
            c.lost_by_gap,
            c.dropped_overload,
            c.dropped_byte_budget,
            c.dropped_commands,
            c.prediction_failures,
            c.serialize_failures,
            c.diagnosed,
            c.recorded
        );
    }
    if report.node.unknown_asset_frames + report.node.unknown_asset_commands > 0 {
        println!(
            "refused: {} frames and {} commands for assets this node does not monitor",
            report.node.unknown_asset_frames, report.node.unknown_asset_commands
        );
    }
    if report.node.worker_spawn_failures + report.node.serialize_failures > 0 {
        println!(
            "failed: {} asset worker starts, {} status replies not serialised",
            report.node.worker_spawn_failures, report.node.serialize_failures
        );
    }
}

/// What an asset is judged against, for the start-up lines.
fn reference_of(a: &geartwin::twin::assets::AssetSpec) -> String {
    let file = a
        .baseline_path
        .as_ref()
        .map(|p| format!("baseline {}", p.display()));
    let commission = a.commission.map(|c| {
        format!(
            "commissioning online ({} windows of {:.3} s from ≥ {} periods per bin)",
            c.windows, c.window_s, c.periods
        )
    });
    [file, commission]
        .into_iter()
        .flatten()
        .collect::<Vec<_>>()
        .join(" and ")
}
