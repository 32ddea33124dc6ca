//! `geartwin diagnose --gearbox …` (or several --column, or --tach-ppr): the whole drivetrain —
//! every shaft's speed, every stage's gears, the bearings, the envelope — and, with a drivetrain
//! baseline, the verdict and the suspect gear named as the drivetrain file names it.

use anyhow::{Context, Result};
use serde::Serialize;
use std::path::Path;

use super::diagnose_args::{file_title, DiagnoseArgs};
use super::signal_args::LoadedSignal;
use geartwin::diagnostics::drivetrain::{
    diagnose_drivetrain, BearingReport, DrivetrainAnalysis, DrivetrainConfig, DrivetrainInput,
    DrivetrainSpec, EnvelopeReport, ReferenceSpeedKind, ShaftReport, StageReport,
};
use geartwin::diagnostics::drivetrain_baseline::{DrivetrainBaseline, DrivetrainHealth, Suspect};
use geartwin::diagnostics::drivetrain_speed::DrivetrainSpeedEstimate;
use geartwin::diagnostics::report::{Diagnosis, SpeedKind, Verdict};
use geartwin::drivetrain::Drivetrain;

/// The JSON of `diagnose --gearbox … --json`: the single-stage keys of the twin stage (first
/// channel) with the drivetrain's added.
#[derive(Debug, Serialize)]
pub struct GearboxDiagnosis {
    /// The twin stage's single-stage diagnosis (its `verdict` is the drivetrain's); absent in
    /// an all-planetary drivetrain.
    #[serde(flatten)]
    pub diagnosis: Option<Diagnosis>,
    /// The verdict keys on their own, for a drivetrain without a parallel stage (no single-stage
    /// diagnosis to carry them).
    #[serde(flatten)]
    pub verdict_only: Option<VerdictOnly>,
    /// The reference shaft (the tach's, else the file's first).
    pub reference_shaft: String,
    /// How the reference speed was obtained.
    pub reference_speed_source: ReferenceSpeedKind,
    /// The tacholess comb's evidence, when estimated.
    pub drivetrain_speed: Option<DrivetrainSpeedEstimate>,
    /// Every shaft's speed.
    pub shafts: Vec<ShaftReport>,
    /// Every stage: mesh frequency, both gears' indicators and sideband families per channel.
    pub stages: Vec<StageReport>,
    /// Every bearing: fault frequencies and envelope levels per channel.
    pub bearings: Vec<BearingReport>,
    /// The envelope band of each channel.
    pub envelope: Vec<EnvelopeReport>,
    /// The channels analysed.
    pub channels: Vec<String>,
    /// The suspect gear (null when healthy or unknown).
    pub suspect: Option<Suspect>,
    /// The assessment against the drivetrain baseline (absent without one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub drivetrain_health: Option<DrivetrainHealth>,
}

/// `verdict`, `health_indicator` and `verdict_reason` without a single-stage diagnosis.
#[derive(Debug, Serialize)]
pub struct VerdictOnly {
    /// healthy / alert / danger / unknown.
    pub verdict: Verdict,
    /// The drivetrain health indicator.
    pub health_indicator: Option<f64>,
    /// Why.
    pub verdict_reason: String,
}

/// Runs the drivetrain diagnosis of `loaded` (its first `n` samples).
pub fn run(
    args: &DiagnoseArgs,
    loaded: &LoadedSignal,
    n: usize,
    baseline: Option<&DrivetrainBaseline>,
) -> Result<GearboxDiagnosis> {
    let dt = args.signal.drivetrain()?;
    let spec = DrivetrainSpec::from_drivetrain(&dt);
    let mut input = args.signal.drivetrain_input(loaded, &dt)?;
    input.signals = loaded.signals.slice(0..n);
    input.load_nm = args.load_nm.or(loaded.load_nm);
    let cfg = DrivetrainConfig::default();
    let a = diagnose_drivetrain(&input, &spec, &cfg)
        .with_context(|| format!("diagnosing {}", args.input.display()))?;
    let health = match baseline {
        Some(b) => Some(assess(b, &input, &spec, &cfg, &a)?),
        None => None,
    };
    if let Some(dir) = &args.figures {
        let suspect = health
            .as_ref()
            .and_then(|h| h.suspect.as_ref())
            .and_then(|s| s.gear.as_deref());
        let title = file_title(&args.input, loaded.first_channel());
        let mut files = Vec::new();
        // The twin stage's own figures (TSA of both shafts, Poincaré cloud), then the
        // drivetrain's, whose spectrum marks every stage and bearing.
        let twin = spec.twin_stage.and_then(|i| a.stage_traces[i].as_ref());
        if let (Some(d), Some(traces)) = (&a.twin_stage, twin) {
            files.extend(
                geartwin::plot::diagnosis::diagnosis_figures(dir, d, traces, &title)
                    .with_context(|| format!("writing figures into {}", dir.display()))?,
            );
        }
        files.extend(
            geartwin::plot::drivetrain::drivetrain_figures(dir, &a, suspect, &title)
                .with_context(|| format!("writing figures into {}", dir.display()))?,
        );
        files.sort();
        files.dedup();
        eprintln!(
            "wrote {} figures (PNG and SVG) into {}",
            files.len(),
            dir.display()
        );
    }
    Ok(report(&dt, a, health, &input))
}

fn assess(
    b: &DrivetrainBaseline,
    input: &DrivetrainInput,
    spec: &DrivetrainSpec,
    cfg: &DrivetrainConfig,
    a: &DrivetrainAnalysis,
) -> Result<DrivetrainHealth> {
    Ok(b.assess_record(input, spec, cfg, a)?)
}

fn report(
    dt: &Drivetrain,
    a: DrivetrainAnalysis,
    health: Option<DrivetrainHealth>,
    input: &DrivetrainInput,
) -> GearboxDiagnosis {
    let mut diagnosis = a.twin_stage;
    let diagnosis_missing = diagnosis.is_none();
    if let Some(d) = &mut diagnosis {
        if a.speed.kind == ReferenceSpeedKind::SpectralComb {
            d.speed_estimated = true;
            d.speed_source = SpeedKind::SpectralMeshComb;
        }
        d.tach_gaps = a.speed.tach_gaps.clone();
        match &health {
            Some(h) => {
                d.verdict = h.verdict;
                d.health_indicator = h.health_indicator;
                d.verdict_reason = h.reason.clone();
            }
            None => d.verdict_reason = "no baseline given".into(),
        }
    }
    GearboxDiagnosis {
        diagnosis,
        verdict_only: diagnosis_missing.then(|| VerdictOnly {
            verdict: verdict(&health),
            health_indicator: health.as_ref().and_then(|h| h.health_indicator),
            verdict_reason: health
                .as_ref()
                .map_or("no baseline given".into(), |h| h.reason.clone()),
        }),
        reference_shaft: dt.reference_shaft().to_string(),
        reference_speed_source: a.speed.kind,
        drivetrain_speed: a.speed.estimate,
        shafts: a.shafts,
        stages: a.stages,
        bearings: a.bearings,
        envelope: a.envelope,
        channels: input.signals.names().map(String::from).collect(),
        suspect: health.as_ref().and_then(|h| h.suspect.clone()),
        drivetrain_health: health,
    }
}

fn verdict(h: &Option<DrivetrainHealth>) -> Verdict {
    h.as_ref().map_or(Verdict::Unknown, |h| h.verdict)
}

/// The human-readable summary.
pub fn print_summary(path: &Path, g: &GearboxDiagnosis) {
    println!(
        "{}: {} channel(s) [{}]",
        path.display(),
        g.channels.len(),
        g.channels.join(", "),
    );
    let how = match &g.drivetrain_speed {
        Some(e) => format!(
            "estimated from the spectrum: {} of {} predicted lines found ({:.0} %), next best \
             {:.3} Hz",
            e.lines_found,
            e.lines_predicted,
            100.0 * e.coverage,
            e.runner_up_hz
        ),
        None => format!("{:?}", g.reference_speed_source).to_lowercase(),
    };
    println!("speed ({how}):");
    for s in &g.shafts {
        println!("  shaft {:<24} {:>10.4} Hz", s.name, s.speed_hz);
    }
    for st in &g.stages {
        println!("{} — mesh {:.3} Hz", st.name, st.mesh_frequency_hz);
        for gear in &st.gears {
            let sb: Vec<String> = gear
                .channels
                .iter()
                .map(|c| {
                    let k = c.indicators.map_or(String::new(), |i| {
                        format!(", TSA kurtosis {:.2}, FM4 {:.2}", i.kurtosis, i.fm4)
                    });
                    format!("{}: sidebands {:.3e}{k}", c.column, c.sideband_rms)
                })
                .collect();
            println!(
                "  {:<24} {:>4} teeth, fault frequency {:>9.3} Hz | {}",
                gear.name,
                gear.teeth,
                gear.fault_frequency_hz,
                sb.join(" | ")
            );
        }
    }
    for b in &g.bearings {
        println!(
            "bearing {:<28} FTF {:.2} BPFO {:.2} BPFI {:.2} BSF {:.2} Hz",
            b.name, b.ftf_hz, b.bpfo_hz, b.bpfi_hz, b.bsf_hz
        );
    }
    let (hi, reason) = match &g.drivetrain_health {
        Some(h) => (
            h.health_indicator
                .map_or("n/a".to_string(), |x| format!("{x:.2}")),
            h.reason.clone(),
        ),
        None => ("n/a".to_string(), "no baseline given".to_string()),
    };
    println!(
        "\nhealth indicator {hi} → verdict {} ({reason})",
        serde_json::to_value(verdict(&g.drivetrain_health))
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default(),
    );
    if let Some(s) = &g.suspect {
        let what = match (&s.gear, &s.bearing, &s.stage) {
            (Some(g), _, Some(st)) => format!("gear {g} ({st})"),
            (Some(g), _, None) => format!("gear {g}"),
            (None, Some(b), _) if s.alike.is_empty() => format!("bearing {b}"),
            (None, Some(b), _) => format!("bearing {b} (or {})", s.alike.join(", ")),
            (None, None, _) => "none".to_string(),
        };
        let kind = serde_json::to_value(s.fault_kind)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default();
        println!(
            "suspect: {what}, shaft {}, fault kind {kind}",
            s.shaft.as_deref().unwrap_or("-")
        );
        for e in s.evidence.iter().take(6) {
            println!(
                "  {:<48} {:+6.1} dB  z {:+6.1}",
                e.feature, e.change_db, e.z
            );
        }
    }
}
