//! `geartwin acquire`: a simulated DAQ record of the model, written as CSV (gzip for `.gz`).

use anyhow::{bail, Context, Result};
use clap::Args;
use flate2::{write::GzEncoder, Compression};
use std::io::Write;
use std::path::PathBuf;

use super::model_args::{GearboxArg, ModelArgs};
use geartwin::daq::{acquire_with_operation, SensorConfig, SpeedFluctuation};
use geartwin::model::{GearModel, Operation};
use geartwin::rig::{SeverityProfile, SEVERITY_STEP_S};

/// Share of a revolution a tach pulse stays high.
const PULSE_DUTY: f64 = 0.1;

/// Arguments of `geartwin acquire`.
#[derive(Debug, Args)]
#[command(
    after_help = "Columns: t_s, the chosen channels (names as in simulate's timeseries), \
and tach_pinion_v / tach_wheel_v: once-per-revolution pulse trains (0 → 1 V) whose rising edge \
crosses 0.5 V exactly at the revolution instant, as a DAQ records a tach. `geartwin diagnose \
FILE --tach-column tach_pinion_v` reads them back.\n\n--gearbox FILE.toml takes the pinion \
and wheel teeth from the drivetrain file's twin stage (e.g. gearboxes/phm09-spur.toml: 32 → 96 \
teeth).\n\nExample: geartwin acquire --set \
defect.gear=pinion --set defect.severity=0.33 --set operating.pinion_rpm=1100 --snr-db 20 \
--duration-s 10 --out pinion33.csv.gz"
)]
pub struct AcquireArgs {
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    gearbox: GearboxArg,
    /// Asset id of the frames (MCAP output).
    #[arg(long, default_value = "gearbox-1")]
    asset: String,
    /// Output file: .csv, .csv.gz, or .mcap (1-s VibrationFrame messages on
    /// geartwin/<asset>/vibration, JSON with the schema of schemas/VibrationFrame.json).
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Record length (s).
    #[arg(long, default_value_t = 10.0, value_name = "S")]
    duration_s: f64,
    /// Channels, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "acc_pinion_x_mps2")]
    channels: Vec<String>,
    /// DAQ sample rate (Hz).
    #[arg(long, default_value_t = 25_600.0, value_name = "HZ")]
    fs: f64,
    /// Measurement SNR (dB); none without this option.
    #[arg(long, value_name = "DB")]
    snr_db: Option<f64>,
    /// Noise seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Slow speed fluctuation: relative amplitude (e.g. 0.02) …
    #[arg(long, value_name = "FRACTION", requires = "fluctuation_period_s")]
    fluctuation: Option<f64>,
    /// … and its period (s).
    #[arg(long, value_name = "S")]
    fluctuation_period_s: Option<f64>,
    /// A growing defect: CSV rows `t_s,gear,severity` (gear wheel or pinion), linear between
    /// rows of the same gear, held after the last; it replaces the configuration's defect
    /// (`rig --severity-profile` takes the same file).
    #[arg(long, value_name = "FILE.csv")]
    severity_profile: Option<PathBuf>,
}

/// Runs `geartwin acquire`.
pub fn run(args: AcquireArgs) -> Result<()> {
    let mut config = args.gearbox.load(&args.model)?;
    let mut operation = Operation::default();
    if let Some(path) = &args.severity_profile {
        let events = SeverityProfile::from_file(path)
            .with_context(|| format!("--severity-profile {}", path.display()))?
            .defect_events(args.duration_s, SEVERITY_STEP_S);
        // The state at 0 is the model's own (its transient runs with it); the rest are changes.
        if let Some(first) = events.first() {
            config.defect.gear = first.gear;
            config.defect.severity = first.severity;
        }
        operation.defect_changes = events.into_iter().filter(|e| e.at_s > 0.0).collect();
    }
    let model = GearModel::new(&config)?;
    let sensor = SensorConfig {
        fs_hz: args.fs,
        channels: args.channels.clone(),
        snr_db: args.snr_db,
        seed: args.seed,
        speed_fluctuation: match (args.fluctuation, args.fluctuation_period_s) {
            (Some(a), Some(p)) => Some(SpeedFluctuation {
                amplitude_fraction: a,
                period_s: p,
            }),
            _ => None,
        },
        ..SensorConfig::default()
    };
    let record = acquire_with_operation(&model, args.duration_s, &sensor, &operation)?;
    if record.is_empty() {
        bail!(
            "the record is empty: --duration-s {} at {} Hz",
            args.duration_s,
            args.fs
        );
    }
    if args.out.extension().is_some_and(|e| e == "mcap") {
        return write_mcap(&args, &record, &config);
    }
    let file = std::fs::File::create(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let gz = args.out.extension().is_some_and(|e| e == "gz");
    let mut out: Box<dyn Write> = if gz {
        Box::new(std::io::BufWriter::new(GzEncoder::new(
            file,
            Compression::fast(),
        )))
    } else {
        Box::new(std::io::BufWriter::new(file))
    };
    let names: Vec<&str> = record.signals.names().collect();
    writeln!(out, "t_s,{},tach_pinion_v,tach_wheel_v", names.join(","))?;
    let pinion_period = 1.0 / model.derived.speeds.pinion_hz;
    let wheel_period = 1.0 / model.derived.speeds.wheel_hz;
    let dt = 1.0 / record.signals.fs_hz;
    for k in 0..record.len() {
        let t = record.time_s(k);
        write!(out, "{t}")?;
        for ch in &record.signals.channels {
            write!(out, ",{}", ch.samples[k])?;
        }
        let p = pulse_level(t, &record.pinion_tach_s, pinion_period, dt);
        let w = pulse_level(t, &record.wheel_tach_s, wheel_period, dt);
        writeln!(out, ",{p},{w}")?;
    }
    out.flush()?;
    drop(out);
    println!(
        "wrote {} samples × {} channels at {} Hz ({} pinion and {} wheel pulses) to {}",
        record.len(),
        names.len(),
        record.signals.fs_hz,
        record.pinion_tach_s.len(),
        record.wheel_tach_s.len(),
        args.out.display()
    );
    Ok(())
}

/// Writes the record as 1-s `VibrationFrame`s of asset `--asset` into an MCAP file.
fn write_mcap(
    args: &AcquireArgs,
    record: &geartwin::daq::SensorRecord,
    config: &geartwin::model::Config,
) -> Result<()> {
    use geartwin::record::mcap_file::McapRecorder;
    use geartwin::stream::messages::OperatingPoint;
    let op = OperatingPoint {
        pinion_rpm: Some(config.operating.pinion_rpm),
        pinion_torque_nm: Some(config.load.pinion_torque_nm),
    };
    let frame_len = record.signals.fs_hz.round() as usize;
    let frames =
        geartwin::twin::assembly::frames_from_record(record, &args.asset, frame_len, Some(op));
    let mut recorder = McapRecorder::create(&args.out)?;
    for frame in &frames {
        recorder.write_frame(frame)?;
    }
    recorder.finish()?;
    println!(
        "wrote {} frames ({} samples at {} Hz) of asset {} to {}",
        frames.len(),
        record.len(),
        record.signals.fs_hz,
        args.asset,
        args.out.display()
    );
    Ok(())
}

/// The tach voltage at t: a ramp of one sample either side of each pulse instant (so the 0.5 V
/// crossing interpolates to the instant exactly), high for [`PULSE_DUTY`] of the revolution.
fn pulse_level(t: f64, pulses: &[f64], period: f64, dt: f64) -> f64 {
    let k = pulses.partition_point(|p| *p <= t + dt);
    let Some(&p) = k.checked_sub(1).and_then(|i| pulses.get(i)) else {
        return 0.0;
    };
    let since = t - p;
    if since < -dt {
        0.0
    } else if since < dt {
        (0.5 + 0.5 * since / dt).clamp(0.0, 1.0)
    } else if since < PULSE_DUTY * period {
        1.0
    } else {
        0.0
    }
}
