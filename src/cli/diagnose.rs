//! `geartwin diagnose`: one measured record → indicators of both shafts, sidebands, broadband,
//! Poincaré features and, with a baseline, the health indicator and verdict.

use anyhow::{bail, Context, Result};

use std::path::Path;

pub use super::diagnose_args::DiagnoseArgs;
use geartwin::diagnostics::drivetrain_baseline::DrivetrainBaseline;
use geartwin::diagnostics::report::{Diagnosis, Verdict};
use geartwin::diagnostics::DiagError;

/// Runs `geartwin diagnose`: every record goes through the one drivetrain front end (the
/// shorthand flags describe a one-stage drivetrain).
pub fn run(args: DiagnoseArgs) -> Result<()> {
    let loaded = args.signal.load(&args.input)?;
    if args.twin {
        // A wrong option is reported before any analysis.
        check_twin_options(&args, loaded.first_channel())?;
    }
    let fs_hz = loaded.signals.fs_hz;
    let n = span(&args, loaded.signals.len(), fs_hz)?;
    let baseline = args.baseline.as_deref().map(load_baseline).transpose()?;
    let mut g = match super::diagnose_drivetrain::run(&args, &loaded, n, baseline.as_ref()) {
        Ok(g) => g,
        Err(e) if speed_not_established(&e) => {
            // No speed, no verdict: say so in the output rather than fail, so that a
            // monitoring script reads `unknown` and nothing alarms.
            return print_unknown(&args, &e);
        }
        Err(e) => return Err(e),
    };
    if args.twin {
        let Some(d) = g.diagnosis.as_mut() else {
            bail!("--twin: the drivetrain has no parallel stage for the twin to model");
        };
        apply_twin(&args, loaded.first_channel(), fs_hz, n, d)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&g)?);
    } else {
        super::diagnose_drivetrain::print_summary(&args.input, &g);
    }
    Ok(())
}

/// Whether `e` says that the record's speed could not be established.
fn speed_not_established(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        matches!(
            c.downcast_ref::<DiagError>(),
            Some(DiagError::SpeedNotEstablished { .. })
        )
    })
}

/// The output of a record whose speed could not be established: verdict `unknown`, the reason.
fn print_unknown(args: &DiagnoseArgs, e: &anyhow::Error) -> Result<()> {
    let reason = format!("{e:#}");
    if args.json {
        let v = serde_json::json!({
            "verdict": Verdict::Unknown,
            "verdict_reason": reason,
            "speed_established": false,
            "suspect": null,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("{}: verdict unknown: {reason}", args.input.display());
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
    use geartwin::twin::bank::{cached_bank, default_cache_dir};
    use geartwin::twin::signatures::{estimate_defect, verdict_of, SignatureSetup};
    // With a drivetrain file the model takes its twin stage's teeth (as the model commands do).
    let gearbox = super::model_args::GearboxArg {
        gearbox: args.signal.gearbox.clone(),
    };
    let config = gearbox.load(&args.model)?;
    check_twin_teeth(&config, d.pinion_teeth, d.wheel_teeth)?;
    let name = twin_observable(args, column)?;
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

/// The model's teeth must be the twin stage's.
fn check_twin_teeth(
    config: &geartwin::model::config::Config,
    pinion_teeth: usize,
    wheel_teeth: usize,
) -> Result<()> {
    let (zp, zw) = (config.pinion.teeth as usize, config.wheel.teeth as usize);
    if (zp, zw) != (pinion_teeth, wheel_teeth) {
        bail!(
            "--twin: the model has {zp} pinion and {zw} wheel teeth but the signal's stage has \
             {pinion_teeth} and {wheel_teeth} (--pinion-teeth/--wheel-teeth or the drivetrain \
             file's twin stage); make them agree"
        );
    }
    Ok(())
}

/// `--twin`'s options checked before any analysis: the observable, and the model's teeth
/// against the drivetrain's twin stage.
fn check_twin_options(args: &DiagnoseArgs, column: &str) -> Result<()> {
    twin_observable(args, column)?;
    let dt = args.signal.drivetrain()?;
    let spec = geartwin::diagnostics::drivetrain::DrivetrainSpec::from_drivetrain(&dt);
    let Some(stage) = spec.twin_stage.map(|i| &spec.stages[i]) else {
        bail!("--twin: the drivetrain has no parallel stage for the twin to model");
    };
    let gearbox = super::model_args::GearboxArg {
        gearbox: args.signal.gearbox.clone(),
    };
    let config = gearbox.load(&args.model)?;
    check_twin_teeth(&config, stage.gears[0].teeth, stage.gears[1].teeth)
}

/// The model observable `--twin` compares with (module docs of `--observable`), checked.
fn twin_observable(args: &DiagnoseArgs, column: &str) -> Result<String> {
    use geartwin::twin::signatures::observable;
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
    Ok(name)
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

/// Reads and checks a drivetrain baseline file.
pub fn load_baseline(path: &Path) -> Result<DrivetrainBaseline> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read baseline {}", path.display()))?;
    DrivetrainBaseline::from_json(&text)
        .map_err(|e| anyhow::anyhow!("baseline {}: {e}", path.display()))
}
