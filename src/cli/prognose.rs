//! `geartwin prognose`: the node's prognosis run again over recordings, with Saxena's metrics
//! and the α–λ chart where the true growth is known.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;

use geartwin::alarm::{AlarmEvent, AlarmState, Level, Location};
use geartwin::diagnostics::prognosis::PrognosisConfig;
use geartwin::diagnostics::prognostic_metrics::{evaluate, PrognosticMetrics, RulPrediction};
use geartwin::model::DefectGear;
use geartwin::plot::{spectrum_chart, ChartSpec, Marker, Series};
use geartwin::record::reader::read_recording;
use geartwin::rig::severity::SeverityProfile;
use geartwin::stream::messages::{DiagnosisMessage, PrognosisMessage};
use geartwin::stream::schemas;
use geartwin::twin::prognostics::{Prognostics, WindowTimes};

/// `geartwin prognose`.
#[derive(Debug, Args)]
#[command(after_long_help = "\
Reads the Diagnosis and AlarmEvent messages of node recordings (rotated files of one run may be \
given together, in any order), runs each asset's prognosis again window by window as the node \
does (each gear's severity from its first alert on, the same laws and seed) and prints the \
remaining life per window beside the one the node published.

--truth growth.csv (the rig's --severity-profile) gives the true failure time (the profile \
reaching --failure-severity, on the frames' clock, which starts at the rig's start), and with it \
Saxena et al.'s metrics (α–λ accuracy, relative accuracy at λ, prognostic horizon, interval \
coverage) and the α–λ chart prognosis-<asset>.png/.svg in --out-dir.

Example: geartwin prognose run.mcap --truth growth.csv --out-dir figures")]
pub struct PrognoseArgs {
    /// Node recordings (MCAP).
    #[arg(required = true, value_name = "FILE.mcap")]
    files: Vec<PathBuf>,
    /// Only this asset (default: every asset with a diagnosis).
    #[arg(long)]
    asset: Option<String>,
    /// The severity counted as failure (default: the recording's, else 0.7).
    #[arg(long, value_name = "S")]
    failure_severity: Option<f64>,
    /// The true growth: a severity profile (`t_s,gear,severity`, as `rig --severity-profile`).
    #[arg(long, value_name = "FILE.csv")]
    truth: Option<PathBuf>,
    /// α of the accuracy cone (relative).
    #[arg(long, default_value_t = 0.2)]
    alpha: f64,
    /// λ of the α–λ check: the share of the time from the first alert to the failure.
    #[arg(long, default_value_t = 0.5)]
    lambda: f64,
    /// Folder of the α–λ charts.
    #[arg(long, default_value = ".", value_name = "DIR")]
    out_dir: PathBuf,
    /// Write every window's prognosis and the metrics as JSON here.
    #[arg(long, value_name = "FILE.json")]
    json: Option<PathBuf>,
}

/// One asset's messages from the recordings.
#[derive(Default)]
struct AssetLog {
    diagnoses: BTreeMap<u64, DiagnosisMessage>,
    first_alert_ns: BTreeMap<String, u64>,
}

/// One window's answer, offline and as recorded.
#[derive(serde::Serialize)]
struct WindowAnswer {
    time_ns: u64,
    severity: Option<f64>,
    offline: Option<PrognosisMessage>,
    recorded: Option<PrognosisMessage>,
    true_rul_s: Option<f64>,
}

/// Runs `geartwin prognose`.
pub fn run(args: PrognoseArgs) -> Result<()> {
    let (assets, recorded_threshold) = read_assets(&args.files, args.asset.as_deref())?;
    if assets.is_empty() {
        bail!("no Diagnosis message in {}", display(&args.files));
    }
    let config = PrognosisConfig {
        failure_threshold: args
            .failure_severity
            .or(recorded_threshold)
            .unwrap_or(PrognosisConfig::default().failure_threshold),
        ..PrognosisConfig::default()
    };
    let truth = args
        .truth
        .as_deref()
        .map(|p| SeverityProfile::from_file(p).with_context(|| format!("--truth {}", p.display())))
        .transpose()?;
    std::fs::create_dir_all(&args.out_dir)
        .with_context(|| format!("cannot create {}", args.out_dir.display()))?;
    let mut report = serde_json::Map::new();
    for (asset, log) in &assets {
        let answers = prognose_asset(log, &config, truth.as_ref());
        print_answers(asset, &answers);
        let metrics = match &truth {
            Some(profile) => metrics_and_chart(asset, &answers, profile, &config, &args)?,
            None => None,
        };
        report.insert(
            asset.clone(),
            serde_json::json!({ "windows": answers, "metrics": metrics }),
        );
    }
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_vec_pretty(&report)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

fn display(files: &[PathBuf]) -> String {
    files
        .iter()
        .map(|f| f.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Every asset's diagnoses (one per time, across files) and each gear's first alert; and the
/// failure severity the live run was started with, if recorded.
fn read_assets(
    files: &[PathBuf],
    only: Option<&str>,
) -> Result<(BTreeMap<String, AssetLog>, Option<f64>)> {
    let mut assets: BTreeMap<String, AssetLog> = BTreeMap::new();
    let mut threshold = None;
    for file in files {
        let recording =
            read_recording(file).with_context(|| format!("cannot read {}", file.display()))?;
        for p in &recording.problems {
            eprintln!("warning: {}: {p}", file.display());
        }
        threshold = threshold.or_else(|| {
            recording
                .metadata
                .iter()
                .filter(|m| m.name == "geartwin")
                .find_map(|m| m.entries.get("failure_severity"))
                .and_then(|v| v.parse().ok())
        });
        for m in &recording.messages {
            if m.schema_name == schemas::DIAGNOSIS.name {
                let Ok(d) = serde_json::from_slice::<DiagnosisMessage>(&m.data) else {
                    eprintln!(
                        "warning: {}: an unreadable Diagnosis at {} ns",
                        file.display(),
                        m.log_time_ns
                    );
                    continue;
                };
                if only.is_none_or(|a| a == d.asset) {
                    assets
                        .entry(d.asset.clone())
                        .or_default()
                        .diagnoses
                        .insert(d.time_ns, d);
                }
            } else if m.schema_name == schemas::ALARM_EVENT.name {
                let Ok(e) = serde_json::from_slice::<AlarmEvent>(&m.data) else {
                    continue;
                };
                if is_raised_alert(&e) && only.is_none_or(|a| a == e.asset) {
                    let first = assets
                        .entry(e.asset.clone())
                        .or_default()
                        .first_alert_ns
                        .entry(e.location.as_str().to_string())
                        .or_insert(e.time_ns);
                    *first = (*first).min(e.time_ns);
                }
            }
        }
    }
    assets.retain(|_, log| !log.diagnoses.is_empty());
    Ok((assets, threshold))
}

/// An alert alarm raised by its condition (not an operator's command).
fn is_raised_alert(e: &AlarmEvent) -> bool {
    e.level == Level::Alert
        && e.user.is_none()
        && e.previous_state == AlarmState::Normal
        && matches!(
            e.state,
            AlarmState::Unacknowledged | AlarmState::Acknowledged
        )
}

/// The node's prognosis stage over the recorded windows: a gear counts as alerted from the
/// window its first alert was raised in (the event's time is the window's).
fn prognose_asset(
    log: &AssetLog,
    config: &PrognosisConfig,
    truth: Option<&SeverityProfile>,
) -> Vec<WindowAnswer> {
    let mut stage = Prognostics::new(config.clone());
    log.diagnoses
        .values()
        .map(|d| {
            let estimate = d.defect.as_ref().filter(|_| d.sensor_fault.is_none());
            let times = WindowTimes {
                start_ns: d.window_start_ns,
                end_ns: d.time_ns,
            };
            let offline = stage.update(times, estimate, |gear| {
                Location::from_defect(gear)
                    .and_then(|l| log.first_alert_ns.get(l.as_str()))
                    .is_some_and(|t| d.time_ns >= *t)
            });
            let true_rul_s = offline.as_ref().zip(truth).and_then(|(p, profile)| {
                failure_time_s(profile, &p.component, config.failure_threshold)
                    .map(|t_f| t_f - d.time_ns as f64 * 1e-9)
            });
            WindowAnswer {
                time_ns: d.time_ns,
                severity: d.defect.as_ref().map(|e| e.severity),
                offline,
                recorded: d.prognosis.clone(),
                true_rul_s,
            }
        })
        .collect()
}

/// When the profile first reaches `threshold` on `component` (s; 10-ms resolution), if it does.
fn failure_time_s(profile: &SeverityProfile, component: &str, threshold: f64) -> Option<f64> {
    let gear = match component {
        "pinion" => DefectGear::Pinion,
        "wheel" => DefectGear::Wheel,
        _ => return None,
    };
    let end_s = profile.rows().last().map_or(0.0, |r| r.t_s);
    (0..=((end_s / 0.01).ceil() as usize))
        .map(|k| k as f64 * 0.01)
        .find(|t| {
            let (on, severity) = profile.at(*t);
            on == gear && severity >= threshold
        })
}

fn fmt_s(v: Option<f64>) -> String {
    v.map_or_else(|| "—".into(), |v| format!("{v:.1}"))
}

/// The table: every window with a prognosis.
fn print_answers(asset: &str, answers: &[WindowAnswer]) {
    println!("asset {asset}");
    println!(
        "{:>10} {:>7} {:<14} {:>8} {:>19} {:<14} {:>9} {:>9}",
        "t_s", "S", "status", "rul_s", "90 % [low, high]", "model", "recorded", "truth"
    );
    let mut same = (0, 0);
    for a in answers {
        let Some(p) = &a.offline else { continue };
        let recorded = a.recorded.as_ref().and_then(|r| r.rul_s);
        if a.recorded.is_some() {
            same.1 += 1;
            same.0 += usize::from(a.recorded.as_ref() == Some(p));
        }
        println!(
            "{:>10.1} {:>7} {:<14} {:>8} {:>19} {:<14} {:>9} {:>9}",
            a.time_ns as f64 * 1e-9,
            a.severity.map_or("—".into(), |s| format!("{s:.3}")),
            serde_json::to_value(p.status)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default(),
            fmt_s(p.rul_s),
            match (p.rul_low_s, p.rul_high_s) {
                (Some(l), Some(h)) => format!("[{l:.1}, {h:.1}]"),
                _ => "—".into(),
            },
            p.model.as_deref().unwrap_or("—"),
            fmt_s(recorded),
            fmt_s(a.true_rul_s),
        );
    }
    if same.1 > 0 {
        println!(
            "{} of {} windows equal the prognosis the node published",
            same.0, same.1
        );
    }
}

/// Saxena's metrics of the gear that failed first and its α–λ chart.
fn metrics_and_chart(
    asset: &str,
    answers: &[WindowAnswer],
    profile: &SeverityProfile,
    config: &PrognosisConfig,
    args: &PrognoseArgs,
) -> Result<Option<PrognosticMetrics>> {
    let Some(first) = answers.iter().find_map(|a| a.offline.as_ref()) else {
        println!("{asset}: no prognosis (no alert): no metrics");
        return Ok(None);
    };
    let component = first.component.clone();
    let Some(eol_s) = failure_time_s(profile, &component, config.failure_threshold) else {
        println!(
            "{asset}: the truth never reaches {} on the {component}",
            config.failure_threshold
        );
        return Ok(None);
    };
    let start_s = first.alert_since_ns as f64 * 1e-9;
    let predictions: Vec<RulPrediction> = answers
        .iter()
        .filter_map(|a| {
            let p = a.offline.as_ref().filter(|p| p.component == component)?;
            Some(RulPrediction {
                t_s: a.time_ns as f64 * 1e-9,
                rul_s: p.rul_s?,
                low_s: p.rul_low_s?,
                high_s: p.rul_high_s?,
            })
        })
        .collect();
    let m = evaluate(&predictions, start_s, eol_s, args.alpha, args.lambda);
    println!(
        "{asset} {component}: failure at {eol_s:.1} s (truth), first alert {start_s:.1} s; α = {}, λ = {}: α–λ {}, RA {:.2}, interval holds at λ: {}, horizon {} s, coverage {:.0} % of {} predictions",
        m.alpha,
        m.lambda,
        m.alpha_lambda_ok.map_or("—", |ok| if ok { "pass" } else { "fail" }),
        m.relative_accuracy.unwrap_or(f64::NAN),
        m.interval_holds_at_lambda.map_or("—", |ok| if ok { "yes" } else { "no" }),
        fmt_s(m.horizon_s),
        100.0 * m.coverage,
        m.predictions
    );
    alpha_lambda_chart(
        &args.out_dir.join(format!("prognosis-{asset}")),
        &predictions,
        start_s,
        eol_s,
        args.alpha,
        args.lambda,
    )?;
    Ok(Some(m))
}

/// The α–λ chart: the true RUL, its ±α cone, the predicted median and 90 % interval, λ marked.
fn alpha_lambda_chart(
    stem: &Path,
    predictions: &[RulPrediction],
    start_s: f64,
    eol_s: f64,
    alpha: f64,
    lambda: f64,
) -> Result<()> {
    let ts: Vec<f64> = (0..=100)
        .map(|k| start_s + (eol_s - start_s) * k as f64 / 100.0)
        .collect();
    let line = |f: f64| ts.iter().map(|t| (*t, f * (eol_s - t))).collect();
    let series = vec![
        Series::line("true RUL", line(1.0)).color(0),
        Series::line(format!("−{:.0} % cone", 100.0 * alpha), line(1.0 - alpha)).color(7),
        Series::line(format!("+{:.0} % cone", 100.0 * alpha), line(1.0 + alpha)).color(7),
        Series::points(
            "predicted median",
            predictions.iter().map(|p| (p.t_s, p.rul_s)).collect(),
            3,
        )
        .color(1),
        Series::line(
            "90 % interval",
            predictions.iter().map(|p| (p.t_s, p.low_s)).collect(),
        )
        .color(2),
        Series::line("", predictions.iter().map(|p| (p.t_s, p.high_s)).collect()).color(2),
    ];
    let spec = ChartSpec::new("α–λ: remaining useful life against the truth")
        .x_axis("Time", "s")
        .y_axis("Remaining useful life", "s");
    let t_lambda = start_s + lambda * (eol_s - start_s);
    let files = spectrum_chart(
        stem,
        &spec,
        &series,
        &[Marker::new(t_lambda, format!("λ = {lambda}"))],
    )
    .with_context(|| format!("cannot draw {}", stem.display()))?;
    println!("wrote {} and {}", files.png.display(), files.svg.display());
    Ok(())
}
