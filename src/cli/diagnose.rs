//! `geartwin diagnose`: one measured record → indicators of both shafts, sidebands, broadband,
//! Poincaré features and, with a baseline, the health indicator and verdict.

use anyhow::{bail, Context, Result};

use std::path::Path;

use super::diagnose_args::file_title;
pub use super::diagnose_args::DiagnoseArgs;
use geartwin::diagnostics::drivetrain_baseline::{DrivetrainBaseline, DRIVETRAIN_BASELINE_FORMAT};
use geartwin::diagnostics::health::BaselineSet;
use geartwin::diagnostics::pipeline::{diagnose_with_traces, PipelineConfig};
use geartwin::diagnostics::report::Diagnosis;
use geartwin::diagnostics::Indicators;
use geartwin::plot::diagnosis::diagnosis_figures;

/// Runs `geartwin diagnose`.
pub fn run(args: DiagnoseArgs) -> Result<()> {
    let loaded = args.signal.load(&args.input)?;
    let n = span(&args, loaded.samples.len(), loaded.fs(&args.signal))?;
    let baseline = args
        .baseline
        .as_deref()
        .map(load_any_baseline)
        .transpose()?;
    let drivetrain_baseline = match &baseline {
        Some(AnyBaseline::Drivetrain(b)) => Some(b),
        _ => None,
    };
    if args.signal.wants_drivetrain() || drivetrain_baseline.is_some() {
        if matches!(baseline, Some(AnyBaseline::Stage(_))) {
            bail!(
                "this baseline was learned for one stage; with --gearbox (or several --column, or \
                 --tach-ppr) learn it with the same options: geartwin baseline learn --gearbox …"
            );
        }
        let mut g = super::diagnose_drivetrain::run(&args, &loaded, n, drivetrain_baseline)?;
        if args.twin {
            let Some(d) = g.diagnosis.as_mut() else {
                bail!("--twin: the drivetrain has no parallel stage for the twin to model");
            };
            apply_twin(&args, &loaded.column, loaded.fs(&args.signal), n, d)?;
        }
        if args.json {
            println!("{}", serde_json::to_string_pretty(&g)?);
        } else {
            super::diagnose_drivetrain::print_summary(&args.input, &g);
        }
        return Ok(());
    }
    let baseline = match baseline {
        Some(AnyBaseline::Stage(b)) => Some(b),
        _ => None,
    };
    let mut input = args.signal.input(&loaded, &loaded.samples[..n]);
    input.load_nm = args.load_nm.or(loaded.load_nm);
    let (mut d, traces) =
        diagnose_with_traces(&input, &PipelineConfig::default(), baseline.as_ref())
            .with_context(|| format!("diagnosing {}", args.input.display()))?;
    if args.twin {
        apply_twin(&args, &loaded.column, loaded.fs(&args.signal), n, &mut d)?;
    }
    if let Some(dir) = &args.figures {
        let title = file_title(&args.input, &loaded.column);
        let files = diagnosis_figures(dir, &d, &traces, &title)
            .with_context(|| format!("writing figures into {}", dir.display()))?;
        eprintln!(
            "wrote {} figures (PNG and SVG) into {}",
            files.len(),
            dir.display()
        );
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&d)?);
    } else {
        print_table(&args.input, &loaded.column, &d);
    }
    Ok(())
}

/// The model-based layer: bank of the measured operating point, estimate, verdict.
fn apply_twin(
    args: &DiagnoseArgs,
    column: &str,
    fs_hz: f64,
    samples: usize,
    d: &mut Diagnosis,
) -> Result<()> {
    let duration_s = samples as f64 / fs_hz;
    use geartwin::diagnostics::report::Verdict;
    use geartwin::twin::bank::{cached_bank, default_cache_dir};
    use geartwin::twin::signatures::{estimate_defect, observable, verdict_of, SignatureSetup};
    // With a drivetrain file the model takes its twin stage's teeth (as the model commands do).
    let gearbox = super::model_args::GearboxArg {
        gearbox: args.signal.gearbox.clone(),
    };
    let config = gearbox.load(&args.model)?;
    let (zp, zw) = (config.pinion.teeth as usize, config.wheel.teeth as usize);
    if (zp, zw) != (d.pinion_teeth, d.wheel_teeth) {
        bail!(
            "--twin: the model has {zp} pinion and {zw} wheel teeth but the signal's stage has \
             {} and {} (--pinion-teeth/--wheel-teeth or the drivetrain file's twin stage); make \
             them agree",
            d.pinion_teeth,
            d.wheel_teeth
        );
    }
    let name = match &args.observable {
        Some(name) => name.clone(),
        None if observable(column).is_some() => column.to_string(),
        None => "acc_pinion_x_mps2".to_string(),
    };
    if observable(&name).is_none() {
        bail!(
            "--observable {name}: not a model observable; allowed: {}",
            geartwin::daq::Channel::ALL
                .iter()
                .map(|c| c.name())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    // The bank is built at the measured speed, rounded to 0.1 rpm so nearby records share it.
    let rpm = (d.shaft_hz * 600.0).round() / 10.0;
    let config = config.with_override(&format!("operating.pinion_rpm={rpm}"))?;
    let mut setup = SignatureSetup::default().with_channel(&name);
    setup.sensor.fs_hz = fs_hz;
    setup.sensor.snr_db = Some(args.twin_snr_db);
    setup.duration_s = duration_s.clamp(2.0, 10.0);
    let cache = args.cache_dir.clone().unwrap_or_else(default_cache_dir);
    let progress = super::progress::bar(2 * setup.severities.len() as u64 + 4, "signatures");
    let (bank, _) = cached_bank(&config, &setup, &cache, &|| progress.inc(1))?;
    progress.finish_and_clear();
    let estimate = estimate_defect(&bank, d);
    if d.verdict == Verdict::Unknown {
        d.verdict = verdict_of(&estimate);
        d.verdict_reason = format!("model-based: signature bank at {rpm} rpm");
    }
    d.defect = Some(estimate);
    Ok(())
}

/// Number of samples to analyse (all, or the first --window-s seconds).
fn span(args: &DiagnoseArgs, len: usize, fs_hz: f64) -> Result<usize> {
    let Some(s) = args.window_s else {
        return Ok(len);
    };
    if !(s.is_finite() && s > 0.0) {
        bail!("--window-s must be positive, got {s}");
    }
    let n = (s * fs_hz).round() as usize;
    if n > len {
        bail!(
            "--window-s {s} s is longer than the record ({:.3} s at {} Hz)",
            len as f64 / fs_hz,
            fs_hz
        );
    }
    Ok(n)
}

/// A baseline of either kind.
pub enum AnyBaseline {
    /// One stage (`geartwin-baseline`).
    Stage(BaselineSet),
    /// A drivetrain (`geartwin-drivetrain-baseline`).
    Drivetrain(DrivetrainBaseline),
}

/// Reads a baseline file of either kind (told by its `format`).
pub fn load_any_baseline(path: &Path) -> Result<AnyBaseline> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read baseline {}", path.display()))?;
    let is_drivetrain = serde_json::from_str::<serde_json::Value>(&text)
        .ok()
        .and_then(|v| v.get("format").and_then(|f| f.as_str()).map(str::to_string))
        .is_some_and(|f| f == DRIVETRAIN_BASELINE_FORMAT);
    if is_drivetrain {
        DrivetrainBaseline::from_json(&text)
            .map(AnyBaseline::Drivetrain)
            .map_err(|e| anyhow::anyhow!("baseline {}: {e}", path.display()))
    } else {
        load_baseline(path).map(AnyBaseline::Stage)
    }
}

/// Reads and checks a baseline file.
pub fn load_baseline(path: &Path) -> Result<BaselineSet> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read baseline {}", path.display()))?;
    BaselineSet::from_json(&text).map_err(|e| anyhow::anyhow!("baseline {}: {e}", path.display()))
}

/// Reads one indicator.
type Getter = fn(&Indicators) -> f64;

const INDICATOR_ROWS: [(&str, Getter); 13] = [
    ("rms", |i| i.rms),
    ("kurtosis", |i| i.kurtosis),
    ("crest_factor", |i| i.crest_factor),
    ("fm0", |i| i.fm0),
    ("fm4", |i| i.fm4),
    ("m6a", |i| i.m6a),
    ("m8a", |i| i.m8a),
    ("na4", |i| i.na4),
    ("nb4", |i| i.nb4),
    ("er", |i| i.er),
    ("si", |i| i.si),
    ("slf", |i| i.slf),
    ("ser", |i| i.ser),
];

fn print_table(path: &Path, column: &str, d: &Diagnosis) {
    println!(
        "{}: {} samples at {} Hz ({:.3} s)",
        file_title(path, column),
        d.n_samples,
        d.fs_hz,
        d.duration_s
    );
    let how = match &d.speed_estimate {
        Some(e) => format!(
            "estimated from the spectrum, mesh line {:.1} dB",
            e.mesh_snr_db
        ),
        None => format!("{:?}", d.speed_source).to_lowercase(),
    };
    println!(
        "mesh {:.3} Hz | pinion shaft {:.4} Hz ({} teeth) | wheel shaft {:.4} Hz ({} teeth) | speed {how}",
        d.mesh_frequency_hz, d.shaft_hz, d.pinion_teeth, d.wheel_shaft_hz, d.wheel_teeth
    );
    if !d.tach_gaps.is_empty() {
        println!("tach gaps: {}", d.tach_gaps.len());
    }
    println!(
        "\n{:<14} {:>13} {:>13}   (TSA: {} / {} revolutions)",
        "indicator", "pinion", "wheel", d.tsa.pinion.revolutions, d.tsa.wheel.revolutions
    );
    for (name, get) in INDICATOR_ROWS {
        println!(
            "{name:<14} {:>13.5e} {:>13.5e}",
            get(&d.indicators),
            get(&d.indicators_wheel)
        );
    }
    print_sidebands(d);
    println!(
        "\nbroadband between lines ({:.0}–{:.0} Hz): median {:.4e}, rms {:.4e} ({} bins); signal rms {:.4e}",
        d.broadband.band_hz.0, d.broadband.band_hz.1, d.broadband.median, d.broadband.rms,
        d.broadband.n_bins, d.signal_rms
    );
    print_poincare(d);
    let hi = d
        .health_indicator
        .map_or("n/a".to_string(), |h| format!("{h:.3}"));
    let verdict = serde_json::to_value(d.verdict)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default();
    if let Some(e) = &d.defect {
        println!(
            "\nmodel-based defect: {} S = {:.3} [{:.3}, {:.3}]{} (χ² {:.1})",
            e.location.as_str(),
            e.severity,
            e.severity_low,
            e.severity_high,
            if e.outside_bank {
                ", outside the bank"
            } else {
                ""
            },
            e.distance_chi2
        );
    }
    println!(
        "\nhealth indicator {hi} → verdict {verdict} ({})",
        d.verdict_reason
    );
}

fn print_sidebands(d: &Diagnosis) {
    println!("\nsidebands (Hann spectrum amplitudes) around h·f_m, k = 1…6:");
    for (name, r) in [
        ("pinion", &d.sidebands.pinion),
        ("wheel", &d.sidebands.wheel),
    ] {
        for h in &r.harmonics {
            let fmt = |v: &[f64]| {
                v.iter()
                    .map(|a| format!("{a:.3e}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            println!(
                "  {name:<6} h={} carrier {:.4e} @ {:.2} Hz ± k·{:.3} Hz\n    lower {}\n    upper {}",
                h.harmonic,
                h.carrier,
                h.harmonic as f64 * r.mesh_freq,
                r.shaft_freq,
                fmt(&h.lower),
                fmt(&h.upper)
            );
        }
    }
}

fn print_poincare(d: &Diagnosis) {
    let Some(p) = &d.poincare else {
        return;
    };
    let opt = |v: Option<f64>| v.map_or("n/a".to_string(), |x| format!("{x:.3}"));
    println!(
        "Poincaré (mesh section, {} points): {} clusters ({}), spread {:.3}, D2 {}, 0-1 K {}, chaotic {}",
        p.n_points,
        p.clusters,
        if p.clusters_stable { "stable" } else { "not stable as points double" },
        p.spread,
        opt(p.correlation_dimension),
        opt(p.zero_one_k),
        if p.chaotic { "yes (surrogate test agrees)" } else { "no" }
    );
}
