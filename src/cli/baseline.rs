//! `geartwin baseline learn|show`: learn a healthy baseline (per shaft-speed bin) from healthy
//! records, and print one.

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use std::path::PathBuf;

use super::signal_args::SignalArgs;
use geartwin::diagnostics::drivetrain::{drivetrain_windows, DrivetrainConfig, DrivetrainSpec};
use geartwin::diagnostics::drivetrain_baseline::{DrivetrainBaseline, DrivetrainLearnConfig};
use geartwin::diagnostics::pipeline::Windowing;

/// Arguments of `geartwin baseline`.
#[derive(Debug, Args)]
pub struct BaselineArgs {
    #[command(subcommand)]
    command: BaselineCommand,
}

#[derive(Debug, Subcommand)]
enum BaselineCommand {
    /// Learn a healthy baseline from healthy records (each split into windows).
    Learn(Box<LearnArgs>),
    /// Print a baseline file: setup, features and speed bins.
    Show(ShowArgs),
}

/// Arguments of `geartwin baseline learn`.
#[derive(Debug, Args)]
#[command(
    after_help = "Each FILE is split into N windows; every window is diagnosed on its \
own (speed, every stage's mesh lines and every gear's sideband family on every channel, bearing \
envelope lines, rms) and gives one feature vector. The baseline holds, per operating bin (speed, \
and load with --load-nm), every feature's mean with its within-run and between-run spread and a \
1.5-dB run-to-run repeatability; bins are sized by how fast the features change with speed. \
The baseline's window length is the median window length; `diagnose --baseline` cuts records \
into windows of that length. Without --gearbox, --pinion-teeth/--wheel-teeth describe a \
one-stage drivetrain.\n\n\
Example (SpectraQuest): geartwin baseline learn h30hz0.csv.gz h30hz10.csv.gz --column a1 --fs \
12800 --pinion-teeth 32 --wheel-teeth 80 --out baseline.json\n\n\
Example (PHM 2009): geartwin baseline learn spur1_30hz_High_1.csv.gz spur1_30hz_High_2.csv.gz \
--gearbox gearboxes/phm09-spur.toml --fs 66666.667 --column input_accel --column output_accel \
--tach-column tach --out spur.json"
)]
pub struct LearnArgs {
    /// Healthy records (CSV or gzip CSV with a header line, .mat, WAV, TDMS, MCAP). With
    /// --gearbox, a record whose speed cannot be established is reported and left out.
    #[arg(value_name = "FILES", required = true, num_args = 1..)]
    files: Vec<PathBuf>,
    #[command(flatten)]
    signal: SignalArgs,
    /// Split each file into N windows of equal length.
    #[arg(long, value_name = "N", default_value_t = 8)]
    windows: usize,
    /// Output baseline file (versioned JSON).
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Fewest windows an operating bin may be learned from.
    #[arg(long, value_name = "N", default_value_t = 4)]
    min_windows: usize,
    /// False-alarm probability per healthy record (the alarm limit is Bonferroni-corrected over
    /// the features).
    #[arg(long, value_name = "P", default_value_t = 0.01)]
    alpha: f64,
    /// Pinion torque of the records (N·m): one value for all files, or one per file
    /// (comma-separated). Records at different loads become separate load bins.
    #[arg(long, value_name = "NM", value_delimiter = ',')]
    load_nm: Vec<f64>,
}

/// Arguments of `geartwin baseline show`.
#[derive(Debug, Args)]
pub struct ShowArgs {
    /// A baseline file written by `baseline learn`.
    #[arg(value_name = "FILE")]
    file: PathBuf,
}

/// Runs `geartwin baseline …`.
pub fn run(args: BaselineArgs) -> Result<()> {
    match args.command {
        BaselineCommand::Learn(a) => learn(*a),
        BaselineCommand::Show(a) => show(a),
    }
}

fn learn(args: LearnArgs) -> Result<()> {
    if args.windows == 0 {
        bail!("--windows must be at least 1");
    }
    if !(args.load_nm.is_empty()
        || args.load_nm.len() == 1
        || args.load_nm.len() == args.files.len())
    {
        bail!(
            "--load-nm takes one value for all files or one per file ({} files, {} values)",
            args.files.len(),
            args.load_nm.len()
        );
    }
    learn_drivetrain(&args)
}

/// The load label of file `i` (--load-nm, one for all or one per file), else the file's own.
fn load_of(args: &LearnArgs, i: usize, file_load: Option<f64>) -> Option<f64> {
    args.load_nm
        .get(i)
        .or(args.load_nm.first())
        .copied()
        .or(file_load)
}

/// Windows of every record through the drivetrain diagnosis (the shorthand flags make a
/// one-stage drivetrain); a record whose speed cannot be established is reported and left out,
/// the others learned.
fn learn_drivetrain(args: &LearnArgs) -> Result<()> {
    let dt = args.signal.drivetrain()?;
    let spec = DrivetrainSpec::from_drivetrain(&dt);
    let cfg = DrivetrainConfig::default();
    let mut all = Vec::new();
    let mut keys = Vec::new();
    let (mut sources, mut skipped, mut lengths) = (Vec::new(), Vec::new(), Vec::new());
    let mut fs = None;
    let progress = super::progress::bar(args.files.len() as u64, "records");
    for (i, path) in args.files.iter().enumerate() {
        progress.inc(1);
        let loaded = match args.signal.load(path) {
            Ok(l) => l,
            Err(e) => {
                progress.suspend(|| eprintln!("{}: left out: {e:#}", path.display()));
                skipped.push(format!("{}: {e:#}", path.display()));
                continue;
            }
        };
        let mut input = args.signal.drivetrain_input(&loaded, &dt)?;
        input.load_nm = load_of(args, i, loaded.load_nm);
        if fs.is_some_and(|f: f64| (f - input.signals.fs_hz).abs() > 1e-6 * f) {
            bail!(
                "{}: sample rate {} Hz differs from the first record's {} Hz",
                path.display(),
                input.signals.fs_hz,
                fs.unwrap_or_default()
            );
        }
        fs = Some(input.signals.fs_hz);
        match drivetrain_windows(&input, &spec, &cfg, i, Windowing::Count(args.windows)) {
            Ok((_, k)) if !keys.is_empty() && k != keys => {
                let why = "its features differ from the first record's (another channel list?)";
                progress.suspend(|| eprintln!("{}: left out: {why}", path.display()));
                skipped.push(format!("{}: {why}", path.display()));
            }
            Ok((w, k)) => {
                let lo = w.iter().map(|x| x.reference_hz).fold(f64::MAX, f64::min);
                let hi = w.iter().map(|x| x.reference_hz).fold(f64::MIN, f64::max);
                progress.suspend(|| {
                    eprintln!(
                        "{}: {} windows, {} {lo:.4}–{hi:.4} Hz",
                        path.display(),
                        w.len(),
                        spec.reference_shaft
                    )
                });
                lengths.push(loaded.signals.len() / args.windows);
                all.extend(w);
                keys = k;
                sources.push(path.display().to_string());
            }
            Err(e) => {
                progress.suspend(|| eprintln!("{}: left out: {e}", path.display()));
                skipped.push(format!("{}: {e}", path.display()));
            }
        }
    }
    progress.finish_and_clear();
    let Some(fs) = fs.filter(|_| !lengths.is_empty()) else {
        bail!(
            "no record could be used ({} left out):\n  {}",
            skipped.len(),
            skipped.join("\n  ")
        );
    };
    lengths.sort_unstable();
    let window_s = lengths[lengths.len() / 2] as f64 / fs;
    if !(args.alpha > 0.0 && args.alpha < 1.0) {
        bail!(
            "--alpha must be a probability in (0, 1), got {}",
            args.alpha
        );
    }
    let learn_cfg = DrivetrainLearnConfig {
        min_windows: args.min_windows,
        alpha: args.alpha,
        ..DrivetrainLearnConfig::default()
    };
    let n_skipped = skipped.len();
    let set =
        DrivetrainBaseline::learn(&all, keys, spec, fs, window_s, sources, skipped, &learn_cfg)?;
    std::fs::write(&args.out, serde_json::to_string_pretty(&set)? + "\n")
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    println!(
        "drivetrain baseline: {} windows from {} records ({n_skipped} left out), {} bin(s): {}; \
         window {:.3} s, {} features, alarm at |z| ≥ {:.2} → {}",
        all.len(),
        set.sources.len(),
        set.bins.len(),
        set.describe_bins(),
        set.window_s,
        set.feature_keys.len(),
        set.z_limit()?,
        args.out.display()
    );
    Ok(())
}

fn show(args: ShowArgs) -> Result<()> {
    let set = super::diagnose::load_baseline(&args.file)?;
    let path = &args.file;
    println!(
        "{} (format {} v{}): fs {} Hz, window {:.3} s, reference shaft `{}`",
        path.display(),
        set.format,
        set.version,
        set.fs_hz,
        set.window_s,
        set.drivetrain.reference_shaft
    );
    println!("sources: {}", set.sources.join(", "));
    for s in &set.skipped {
        println!("left out: {s}");
    }
    println!(
        "features ({}), alarm at |z| >= {:.2}; bins: {}",
        set.feature_keys.len(),
        set.z_limit()?,
        set.describe_bins()
    );
    Ok(())
}
