//! `geartwin replay FILE.mcap`: republish a recording over Zenoh, or run the twin's pipeline over
//! it offline and compare with what the live run published.

use anyhow::{bail, Context, Result};
use clap::Args;
use geartwin::twin::settings::{TwinOptions as NodeOptions, TwinSettings};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::zenoh_args::ZenohArgs;
use geartwin::alarm::AlarmEvent;
use geartwin::record::migrate::{strip_producer, upgrade_message};
use geartwin::record::reader::{read_recording, RecordedMessage, Recording};
use geartwin::record::recorder::{RecordMessage, RecordTarget, Recorder, RecorderConfig};
use geartwin::rig::publisher::Rate;
use geartwin::stream::schemas;
use geartwin::stream::session::{self, put_frame, put_json, Qos, Role};
use geartwin::twin::bank::BankCache;
use geartwin::twin::offline::{node_inputs, OfflineTwin, RecordedInput};

/// Arguments of `geartwin replay`.
#[derive(Debug, Args)]
#[command(
    after_help = "--diagnose (the default) runs the node's pipeline over the recorded \
frames and commands and checks that its diagnoses and alarm events equal the recorded ones. \
--publish puts the recorded frames and commands back on their keys with the original timing \
(--rate N: N× faster, max: no waiting)."
)]
pub struct ReplayArgs {
    /// The recording.
    file: PathBuf,
    /// 1 = original timing, N = N× faster, max = as fast as possible (with --publish).
    #[arg(long, default_value = "1", value_name = "RATE")]
    rate: Rate,
    /// Republish the recorded inputs over Zenoh.
    #[arg(long, conflicts_with = "diagnose")]
    publish: bool,
    /// Run the twin pipeline offline (default).
    #[arg(long)]
    diagnose: bool,
    /// With --diagnose: write the outputs to this MCAP file.
    #[arg(long, value_name = "FILE.mcap")]
    out: Option<PathBuf>,
    #[command(flatten)]
    twin: TwinOptions,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

/// The pipeline options of `replay --diagnose` (as `geartwin twin` takes them).
#[derive(Debug, Args)]
struct TwinOptions {
    /// Diagnosis window (s).
    #[arg(long, default_value_t = 10.0, value_name = "S")]
    window_s: f64,
    /// Time between windows (s).
    #[arg(long, value_name = "S")]
    hop_s: Option<f64>,
    /// Signature cache folder.
    #[arg(long, value_name = "DIR")]
    cache: Option<PathBuf>,
    /// The failure severity of the prognosis (default: the live run's, else 0.7).
    #[arg(long, value_name = "S")]
    failure_severity: Option<f64>,
    #[command(flatten)]
    model: super::model_args::ModelArgs,
}

/// Runs `geartwin replay`.
pub fn run(args: ReplayArgs) -> Result<()> {
    let recording = read_recording(&args.file)
        .with_context(|| format!("cannot read {}", args.file.display()))?;
    for p in &recording.problems {
        eprintln!("warning: {}: {p}", args.file.display());
    }
    if recording.messages.is_empty() {
        bail!("{}: no message could be read", args.file.display());
    }
    let inputs = node_inputs(&recording);
    if args.publish {
        publish(&args, &inputs)
    } else {
        diagnose(&args, &recording, &inputs)
    }
}

fn publish(args: &ReplayArgs, inputs: &[&RecordedMessage]) -> Result<()> {
    let session = session::open(Role::Client, &args.zenoh.options())?;
    // Give the peers a moment to connect and declare their subscribers.
    std::thread::sleep(Duration::from_millis(500));
    let first = inputs.first().map_or(0, |m| m.log_time_ns);
    let started = Instant::now();
    let bar = super::progress::bar(inputs.len() as u64, "messages");
    for m in inputs {
        if let Rate::Times(factor) = args.rate {
            let due = Duration::from_secs_f64((m.log_time_ns - first) as f64 * 1e-9 / factor);
            if let Some(wait) = due.checked_sub(started.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        if m.schema_name == schemas::VIBRATION_FRAME.name {
            // Frames go out in the encoding they were recorded in.
            put_frame(&session, &m.topic, m.frame_encoding(), m.data.clone())?;
        } else {
            put_json(
                &session,
                &m.topic,
                schemas::ALARM_COMMAND,
                m.data.clone(),
                Qos::Events,
            )?;
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    println!(
        "republished {} messages from {}",
        inputs.len(),
        args.file.display()
    );
    Ok(())
}

fn diagnose(args: &ReplayArgs, recording: &Recording, inputs: &[&RecordedMessage]) -> Result<()> {
    let all = &recording.messages;
    let base = args.twin.model.load()?;
    // The live run's hop, unless given.
    let hop_s = args
        .twin
        .hop_s
        .or_else(|| recorded_setting(recording, "hop_s"))
        .unwrap_or(args.twin.window_s);
    let defaults = NodeOptions::default();
    // The live run's channels (recordings before multi-channel assets have none: its default).
    let recorded_channels = recording
        .metadata
        .iter()
        .filter(|m| m.name == "geartwin")
        .find_map(|m| m.entries.get("channels"));
    let channels = match recorded_channels {
        Some(list) => geartwin::daq::Channel::parse_list(list)
            .map_err(|e| anyhow::anyhow!("the recording's channels `{list}`: {e}"))?,
        None => defaults.channels.clone(),
    };
    let settings = TwinSettings::new(NodeOptions {
        prefix: args.zenoh.prefix.clone(),
        base,
        channels,
        window_s: args.twin.window_s,
        hop_s,
        cache_dir: args
            .twin
            .cache
            .clone()
            .unwrap_or(defaults.cache_dir.clone()),
        prognosis: geartwin::diagnostics::prognosis::PrognosisConfig {
            failure_threshold: args
                .twin
                .failure_severity
                .or_else(|| recorded_setting(recording, "failure_severity"))
                .unwrap_or(defaults.prognosis.failure_threshold),
            ..defaults.prognosis.clone()
        },
        ..defaults
    })?;
    let banks = Arc::new(BankCache::new(
        settings.signatures().clone(),
        settings.cache_dir().to_path_buf(),
    ));
    let mut twin = OfflineTwin::new(Arc::new(settings), banks);
    let mut recorder = args
        .out
        .as_ref()
        .map(|p| Recorder::start(RecorderConfig::new(RecordTarget::File(p.clone()))))
        .transpose()?;
    let mut produced: Vec<(String, Vec<u8>)> = Vec::new();
    let bar = super::progress::bar(inputs.len() as u64, "inputs");
    for m in inputs {
        let emitted = twin.feed(RecordedInput::from(*m));
        for e in emitted {
            if e.schema.name == schemas::ALARM_EVENT.name {
                if let Ok(ev) = serde_json::from_slice::<AlarmEvent>(&e.payload) {
                    bar.suspend(|| println!("{}", super::twin::alarm_line(&ev)));
                }
            }
            if let Some(r) = recorder.as_mut() {
                r.handle().record(RecordMessage {
                    topic: e.key.clone(),
                    schema: e.schema,
                    payload: e.payload.clone(),
                    log_time_ns: e.time_ns,
                    publish_time_ns: e.time_ns,
                });
            }
            if e.publish {
                produced.push((e.schema.name.to_string(), e.payload));
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    if let Some(r) = recorder {
        let s = r.finish()?;
        println!(
            "outputs written to {} ({} messages)",
            s.file.display(),
            s.written
        );
    }
    for (asset, c) in twin.counters() {
        println!(
            "{asset:<20} frames {:>6} accepted {:>6} rejected {:>4} diagnosed {:>4}",
            c.received, c.accepted, c.rejected, c.diagnosed
        );
    }
    compare_with_recording(all, &produced);
    Ok(())
}

/// A numeric setting of the live run, from the recording's `geartwin` metadata.
fn recorded_setting(recording: &Recording, key: &str) -> Option<f64> {
    recording
        .metadata
        .iter()
        .filter(|m| m.name == "geartwin")
        .find_map(|m| m.entries.get(key))
        .and_then(|v| v.parse().ok())
}

/// Prints whether the replay's diagnoses and alarm events equal the recorded ones.
fn compare_with_recording(all: &[RecordedMessage], produced: &[(String, Vec<u8>)]) {
    for name in [schemas::DIAGNOSIS.name, schemas::ALARM_EVENT.name] {
        let recorded: Vec<serde_json::Value> = all
            .iter()
            .filter(|m| m.schema_name == name)
            .filter_map(|m| serde_json::from_slice(&m.data).ok())
            // Old recordings spell some words as schema 1 first did; compare in today's words.
            .map(|mut v| {
                upgrade_message(name, &mut v);
                strip_producer(&mut v);
                v
            })
            .collect();
        if recorded.is_empty() {
            continue;
        }
        let replayed: Vec<serde_json::Value> = produced
            .iter()
            .filter(|(n, _)| n == name)
            .filter_map(|(_, d)| serde_json::from_slice(d).ok())
            .map(|mut v| {
                strip_producer(&mut v);
                v
            })
            .collect();
        let same = recorded.iter().filter(|r| replayed.contains(r)).count();
        println!(
            "{name}: {same} of {} recorded equal the replay's ({} replayed)",
            recorded.len(),
            replayed.len()
        );
    }
}
