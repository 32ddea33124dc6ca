//! `geartwin signatures build|show|evaluate`: the twin's defect-severity signature bank.

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use std::path::PathBuf;

use super::model_args::{GearboxArg, ModelArgs};
use super::progress::{bar, growing_tick};
use geartwin::diagnostics::signatures::SignatureBank;
use geartwin::model::DefectGear;
use geartwin::twin::bank::{cached_bank, default_cache_dir};
use geartwin::twin::signatures::{evaluate, SignatureSetup};

/// Arguments of `geartwin signatures`.
#[derive(Debug, Args)]
pub struct SignaturesArgs {
    #[command(subcommand)]
    command: SignaturesCommand,
}

#[derive(Debug, Subcommand)]
enum SignaturesCommand {
    /// Build (or take from the cache) the bank of one operating point.
    Build(BuildArgs),
    /// Print a bank file: key, features, curves.
    Show(ShowArgs),
    /// The simulated-accuracy study: confusion table and severity error per case.
    Evaluate(EvaluateArgs),
}

/// How each signature is measured.
#[derive(Debug, Clone, Args)]
pub struct MeasurementArgs {
    /// Seconds of simulated record per signature.
    #[arg(long, default_value_t = 10.0, value_name = "S")]
    pub duration_s: f64,
    /// Measurement SNR of the simulated sensor (dB).
    #[arg(long, default_value_t = 20.0, value_name = "DB")]
    pub snr_db: f64,
    /// Sensor channel (a `simulate` time-series column, e.g. acc_pinion_x_mps2).
    #[arg(long, default_value = "acc_pinion_x_mps2", value_name = "NAME")]
    pub channel: String,
    /// DAQ sample rate (Hz).
    #[arg(long, default_value_t = 25_600.0, value_name = "HZ")]
    pub daq_fs: f64,
    /// Signature cache folder [default: $GEARTWIN_CACHE or ~/.cache/geartwin/signatures].
    #[arg(long, value_name = "DIR")]
    pub cache_dir: Option<PathBuf>,
}

impl MeasurementArgs {
    /// The signature setup these options describe.
    pub fn setup(&self) -> SignatureSetup {
        let mut setup = SignatureSetup::default().with_channel(&self.channel);
        setup.duration_s = self.duration_s;
        setup.sensor.snr_db = Some(self.snr_db);
        setup.sensor.fs_hz = self.daq_fs;
        setup
    }

    /// The cache folder.
    pub fn cache(&self) -> PathBuf {
        self.cache_dir.clone().unwrap_or_else(default_cache_dir)
    }
}

/// Arguments of `geartwin signatures build`.
#[derive(Debug, Args)]
#[command(
    after_help = "The bank holds, for the operating point of the configuration (speed \
operating.pinion_rpm, torque load.pinion_torque_nm), the healthy signature over four noise seeds \
and the wheel and pinion curves over S = 0.1 … 0.8 (refined where the dynamics bifurcate), each \
from a simulated sensor record through the same front end as measured data. It is cached under a \
key of the configuration hash and the operating point.\n\nExample: geartwin signatures build \
--set operating.pinion_rpm=1100\n\n--gearbox FILE.toml builds the bank of the drivetrain file's \
twin stage (its pinion and wheel teeth; the configuration hash, and so the cache key, follows).\n\n\
--speed-range 940:1110 --torque-range 4500:7700 builds one bank for the whole operating envelope: \
banks on a speed × torque grid (speeds at most --max-speed-step apart, three torques), refined \
where the healthy signature bends between grid points (resonances), at most --max-points banks; \
stored in the cache as envelope-<hash>-….json. `geartwin twin` finds it there and interpolates the \
bank of each window's mean operating point from the four grid banks around it."
)]
pub struct BuildArgs {
    /// Build one bank for the whole envelope LOW:HIGH of pinion speed (rpm) instead of the
    /// configuration's point; with --torque-range.
    #[arg(long, value_name = "LOW:HIGH", value_parser = parse_range)]
    speed_range: Option<(f64, f64)>,
    /// Pinion torque envelope LOW:HIGH (N·m) of --speed-range [default: the configuration's
    /// torque].
    #[arg(long, value_name = "LOW:HIGH", value_parser = parse_range, requires = "speed_range")]
    torque_range: Option<(f64, f64)>,
    /// Widest speed step of the envelope's base grid (rpm); refined where signatures bend.
    #[arg(
        long,
        default_value_t = 35.0,
        value_name = "RPM",
        requires = "speed_range"
    )]
    max_speed_step: f64,
    /// Most banks of the envelope grid.
    #[arg(long, default_value_t = 36, value_name = "N", requires = "speed_range")]
    max_points: usize,
    /// Also draw the envelope's signatures over speed (middle torque, S = 0.4) to STEM.png/.svg.
    #[arg(long, value_name = "STEM", requires = "speed_range")]
    figure: Option<PathBuf>,
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    gearbox: GearboxArg,
    #[command(flatten)]
    measurement: MeasurementArgs,
}

/// Arguments of `geartwin signatures show`.
#[derive(Debug, Args)]
pub struct ShowArgs {
    /// A bank file (as `signatures build` prints its path).
    file: PathBuf,
}

/// Arguments of `geartwin signatures evaluate`.
#[derive(Debug, Args)]
#[command(
    after_help = "--gearbox FILE.toml evaluates the twin of the drivetrain file's twin stage (its \
pinion and wheel teeth)."
)]
pub struct EvaluateArgs {
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    gearbox: GearboxArg,
    #[command(flatten)]
    measurement: MeasurementArgs,
    /// Pinion speeds (rpm), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1100,1800")]
    rpm: Vec<f64>,
    /// True severities, off the bank's grid, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "0.15,0.33,0.55")]
    severities: Vec<f64>,
    /// Write the cases as JSON.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
}

/// Runs `geartwin signatures`.
pub fn run(args: SignaturesArgs) -> Result<()> {
    match args.command {
        SignaturesCommand::Build(a) => build(a),
        SignaturesCommand::Show(a) => show(a),
        SignaturesCommand::Evaluate(a) => run_evaluate(a),
    }
}

/// `LOW:HIGH` (or one value) → (low, high).
fn parse_range(text: &str) -> std::result::Result<(f64, f64), String> {
    let (a, b) = text.split_once(':').unwrap_or((text, text));
    let number = |t: &str| {
        t.trim()
            .parse::<f64>()
            .map_err(|_| format!("`{text}` is not LOW:HIGH (two numbers, e.g. 940:1110)"))
    };
    let (lo, hi) = (number(a)?, number(b)?);
    if !(lo.is_finite() && hi.is_finite() && lo >= 0.0 && hi >= lo) {
        return Err(format!("`{text}`: need 0 ≤ LOW ≤ HIGH"));
    }
    Ok((lo, hi))
}

fn build_envelope(args: &BuildArgs, speed_range: (f64, f64)) -> Result<()> {
    use geartwin::twin::envelope::{expected_runs, EnvelopeBank, EnvelopeSpec};
    let config = args.gearbox.load(&args.model)?;
    let setup = args.measurement.setup();
    let torque = config.load.pinion_torque_nm;
    let mut spec = EnvelopeSpec::new(speed_range, args.torque_range.unwrap_or((torque, torque)));
    spec.max_speed_step_rpm = args.max_speed_step;
    spec.max_points = args.max_points;
    let cache = args.measurement.cache();
    let progress = bar(expected_runs(&spec, &setup), "envelope runs");
    let envelope = EnvelopeBank::build(&config, &setup, &spec, &growing_tick(&progress))?;
    progress.finish_and_clear();
    let path = envelope.store(&cache)?;
    println!(
        "built envelope {}–{} rpm × {}–{} N·m: {} banks ({} speeds × {} torques) in {:.1} s on {} \
         threads: {}",
        spec.speed_range_rpm.0,
        spec.speed_range_rpm.1,
        spec.torque_range_nm.0,
        spec.torque_range_nm.1,
        envelope.points(),
        envelope.speeds_rpm.len(),
        envelope.torques_nm.len(),
        envelope.build_s,
        rayon::current_num_threads(),
        path.display()
    );
    let fmt = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.1}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    println!("  speeds (rpm):  {}", fmt(&envelope.speeds_rpm));
    println!("  torques (N·m): {}", fmt(&envelope.torques_nm));
    if let Some(stem) = &args.figure {
        let t = &envelope.torques_nm;
        let files = geartwin::plot::figures::envelope_figure(stem, &envelope, t[t.len() / 2], 0.4)?;
        println!("  figure: {}", files.svg.display());
    }
    Ok(())
}

fn build(args: BuildArgs) -> Result<()> {
    if let Some(range) = args.speed_range {
        return build_envelope(&args, range);
    }
    let config = args.gearbox.load(&args.model)?;
    let setup = args.measurement.setup();
    let progress = bar(2 * setup.severities.len() as u64 + 4, "signatures");
    let started = std::time::Instant::now();
    let (bank, cached) = cached_bank(&config, &setup, &args.measurement.cache(), &|| {
        progress.inc(1)
    })?;
    progress.finish_and_clear();
    let path = args.measurement.cache().join(bank.key.file_name());
    println!(
        "{} bank for {} rpm, {} N·m: {} ({:.1} s)",
        if cached { "cached" } else { "built" },
        bank.key.pinion_rpm,
        bank.key.pinion_torque_nm,
        path.display(),
        started.elapsed().as_secs_f64()
    );
    print_bank(&bank);
    Ok(())
}

fn show(args: ShowArgs) -> Result<()> {
    let text = std::fs::read_to_string(&args.file)
        .with_context(|| format!("cannot read {}", args.file.display()))?;
    let bank: SignatureBank = serde_json::from_str(&text)
        .with_context(|| format!("{} is not a signature bank", args.file.display()))?;
    println!(
        "bank v{} for {} rpm, {} N·m, configuration {}",
        bank.version, bank.key.pinion_rpm, bank.key.pinion_torque_nm, bank.key.config_hash
    );
    print_bank(&bank);
    Ok(())
}

/// A few telling features along each curve.
fn print_bank(bank: &SignatureBank) {
    let show = [
        "ln_pinion_ser",
        "ln_wheel_ser",
        "ln_pinion_fm4",
        "ln_wheel_fm4",
        "ln_mesh1",
    ];
    let idx: Vec<(usize, &str)> = show
        .iter()
        .filter_map(|n| {
            bank.feature_names
                .iter()
                .position(|f| f == n)
                .map(|i| (i, *n))
        })
        .collect();
    for curve in &bank.curves {
        println!(
            "\n{} curve ({} signatures)",
            curve.gear.as_str(),
            curve.severities.len()
        );
        print!("{:>8}", "S");
        for (_, n) in &idx {
            print!(" {:>14}", n);
        }
        println!();
        for (s, f) in curve.severities.iter().zip(&curve.features) {
            print!("{s:>8.4}");
            for (i, _) in &idx {
                print!(" {:>14.4}", f[*i]);
            }
            println!();
        }
    }
}

fn run_evaluate(args: EvaluateArgs) -> Result<()> {
    let base = args.gearbox.load(&args.model)?;
    let setup = args.measurement.setup();
    let per_speed = 2 * setup.severities.len() as u64 + 4 + 2 + 2 * args.severities.len() as u64;
    let progress = bar(per_speed * args.rpm.len() as u64, "evaluate");
    let cases = evaluate(
        &base,
        &args.rpm,
        &args.severities,
        &[7001, 7002],
        &setup,
        &|| progress.inc(1),
    )?;
    progress.finish_and_clear();
    println!(
        "{:>7} {:>7} {:>5} → {:>7} {:>7} {:>17} {:>7}",
        "rpm", "true", "S", "found", "S", "band", "error"
    );
    for c in &cases {
        println!(
            "{:>7} {:>7} {:>5.2} → {:>7} {:>7.3} [{:>6.3}, {:>6.3}] {:>7.3}{}",
            c.pinion_rpm,
            c.true_location.as_str(),
            c.true_severity,
            c.estimate.location.as_str(),
            c.estimate.severity,
            c.estimate.severity_low,
            c.estimate.severity_high,
            c.severity_error(),
            if c.estimate.outside_bank {
                "  outside the bank"
            } else {
                ""
            }
        );
    }
    let gears = [DefectGear::None, DefectGear::Wheel, DefectGear::Pinion];
    println!("\nconfusion table (rows: true location, columns: found)");
    println!("{:>8} {:>6} {:>6} {:>6}", "", "none", "wheel", "pinion");
    for t in gears {
        let row: Vec<usize> = gears
            .iter()
            .map(|f| {
                cases
                    .iter()
                    .filter(|c| c.true_location == t && c.estimate.location == *f)
                    .count()
            })
            .collect();
        println!(
            "{:>8} {:>6} {:>6} {:>6}",
            t.as_str(),
            row[0],
            row[1],
            row[2]
        );
    }
    let worst = cases
        .iter()
        .filter(|c| c.true_location != DefectGear::None && c.estimate.location == c.true_location)
        .map(|c| c.severity_error())
        .fold(0.0, f64::max);
    println!("\nlargest severity error of a located defect: {worst:.3}");
    if let Some(path) = args.json {
        std::fs::write(&path, serde_json::to_string_pretty(&cases)? + "\n")
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
