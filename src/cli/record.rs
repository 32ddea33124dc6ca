//! `geartwin record KEYEXPR`: records any geartwin traffic to MCAP on its own, without a node.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use super::zenoh_args::{wait_until_stopped, ZenohArgs};
use geartwin::record::recorder::{RecordMessage, RecordTarget, Recorder, RecorderConfig};
use geartwin::rig::parse_duration_s;
use geartwin::stream::schemas::{self, SchemaDef};
use geartwin::stream::session::{self, Role};
use geartwin::twin::node::wall_ns;
use zenoh::Wait;

/// Arguments of `geartwin record`.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  geartwin record 'geartwin/**' --out all.mcap\n  geartwin \
record 'geartwin/*/alarm' --out alarms.mcap --duration 1h\n\nEach sample is written on its key \
with the schema its encoding names (application/json;<Schema>) or, failing that, the schema of \
its key's last chunk (vibration, twin, diagnosis, alarm, ack, status); others are counted and \
skipped."
)]
pub struct RecordArgs {
    /// Key expression to record, e.g. `geartwin/**`.
    keyexpr: String,
    /// Output file.
    #[arg(long, value_name = "FILE.mcap", default_value = "geartwin-record.mcap")]
    out: PathBuf,
    /// Stop after this long (default: until Ctrl-C / SIGTERM).
    #[arg(long, value_name = "DURATION")]
    duration: Option<String>,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

/// The schema of a sample: its encoding's schema name, else its key's last chunk.
fn schema_of(encoding_schema: Option<&str>, key: &str) -> Option<SchemaDef> {
    if let Some(s) = encoding_schema.and_then(schemas::by_name) {
        return Some(s);
    }
    match key.rsplit('/').next()? {
        "vibration" => Some(schemas::VIBRATION_FRAME),
        "twin" => Some(schemas::TWIN_STATE),
        "diagnosis" => Some(schemas::DIAGNOSIS),
        "alarm" => Some(schemas::ALARM_EVENT),
        "ack" => Some(schemas::ALARM_COMMAND),
        "status" => Some(schemas::NODE_STATUS),
        _ => None,
    }
}

/// Runs `geartwin record`.
pub fn run(args: RecordArgs) -> Result<()> {
    let duration = args.duration.as_deref().map(parse_duration_s).transpose()?;
    let mut config = RecorderConfig::new(RecordTarget::File(args.out.clone()));
    config
        .metadata
        .insert("software_version".into(), geartwin::VERSION.into());
    config
        .metadata
        .insert("recorded_keyexpr".into(), args.keyexpr.clone());
    let recorder = Recorder::start(config).context("cannot start the recorder")?;
    let session = session::open(Role::Client, &args.zenoh.options())?;
    let handle = recorder.handle();
    let skipped = Arc::new(AtomicU64::new(0));
    let sk = skipped.clone();
    let subscriber = session
        .declare_subscriber(&args.keyexpr)
        .callback(move |sample| {
            let key = sample.key_expr().as_str().to_string();
            let enc = sample
                .encoding()
                .to_string()
                .split_once(';')
                .map(|(_, s)| s.to_string());
            let Some(mut schema) = schema_of(enc.as_deref(), &key) else {
                sk.fetch_add(1, Ordering::Relaxed);
                return;
            };
            if schema.name == schemas::VIBRATION_FRAME.name {
                // Recorded as it arrived: a protobuf frame with the protobuf schema.
                schema = schemas::vibration_frame(session::frame_encoding_of(sample.encoding()));
            }
            let now = wall_ns();
            let publish = sample
                .timestamp()
                .map_or(now, |t| t.get_time().to_duration().as_nanos() as u64);
            handle.record(RecordMessage {
                topic: key,
                schema,
                payload: sample.payload().to_bytes().into_owned(),
                log_time_ns: now,
                publish_time_ns: publish,
            });
        })
        .wait()
        .map_err(|e| anyhow::anyhow!("subscriber on `{}`: {e}", args.keyexpr))?;
    eprintln!(
        "recording `{}` to {} (Ctrl-C to stop)",
        args.keyexpr,
        args.out.display()
    );
    wait_until_stopped(duration)?;
    drop(subscriber);
    let stats = recorder.finish()?;
    println!(
        "recorded {} messages ({} dropped, {} skipped: no known schema) to {}",
        stats.written,
        stats.dropped,
        skipped.load(Ordering::Relaxed),
        stats.file.display()
    );
    for (topic, n) in &stats.per_topic {
        println!("  {topic:<40} {n:>8}");
    }
    Ok(())
}
