//! `geartwin rig`: a simulated gearbox test rig publishing vibration frames over Zenoh.

use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use super::model_args::{GearboxArg, ModelArgs};
use super::zenoh_args::{stop_on_signals, ZenohArgs};
use geartwin::daq::SensorConfig;
use geartwin::model::OperatingProfile;
use geartwin::rig::publisher::{publish_rig_with, Congestion, PublishOptions, Rate};
use geartwin::rig::{
    parse_duration_s, profile_from_file, turbine_profile, DefectEvent, RigAsset, RigSpec,
    SeverityProfile, WindSpec, SEVERITY_STEP_S,
};
use geartwin::stream::schemas::FrameEncoding;
use geartwin::stream::session::{self, Role};

/// Arguments of `geartwin rig`.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  geartwin rig --duration 60s --defect pinion:0.4@30s\n  \
geartwin rig --assets 20 --rate max --duration 30s\n  geartwin rig --asset wt01 --asset wt02 \
--pinion-rpm 1300 --snr-db 15\n  geartwin rig --gearbox gearboxes/phm09-spur.toml --duration 30s\n  \
geartwin rig --speed-profile gusts.csv --duration 10m\n  geartwin rig --severity-profile \
growth.csv --duration 10m\n  geartwin rig --encoding protobuf \
--duration 60s\n  geartwin rig --channels 8 --duration 60s\n  geartwin rig --wind 9 --turbulence 0.15 \
--duration 10m --defect pinion:0.3@5m\n\n\
--gearbox FILE.toml simulates the drivetrain file's twin stage (its pinion and wheel teeth).\n\n\
--speed-profile FILE: CSV rows `t_s,pinion_rpm[,pinion_torque_nm]` (a header line and # comments \
are skipped), linearly interpolated between rows, held before the first and after the last; two \
rows at the same time make a step. Without the torque column the torque is the configuration's \
load.pinion_torque_nm. The model follows speed and torque step by step (mesh-angle integration); \
each frame carries the frame's mean speed and torque as its operating point, as a CMS gets them \
from the turbine controller.\n\nEach frame goes to <prefix>/<asset>/vibration; a defect appears \
at its time in the running model (no restart: shaft angles, tach and noise carry on)."
)]
pub struct RigArgs {
    /// Asset name (repeatable).
    #[arg(long = "asset", value_name = "NAME")]
    assets: Vec<String>,
    /// Number of assets named rig-01, rig-02, … (when no --asset is given).
    #[arg(long = "assets", value_name = "N", default_value_t = 1)]
    n_assets: usize,
    /// Constant pinion speed (rpm); default: the model configuration's.
    #[arg(long, value_name = "RPM")]
    pinion_rpm: Option<f64>,
    /// Operating profile: CSV of `t_s,pinion_rpm[,pinion_torque_nm]` rows, linear between rows.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["pinion_rpm", "wind"])]
    speed_profile: Option<PathBuf>,
    /// Turbine-like operation: mean hub-height wind (m/s, 3–25) of the NREL 5-MW reference
    /// turbine, its speed and torque scaled to this stage (rated 1173.7 rpm → 1110 rpm,
    /// 43 093.55 N·m → 7700 N·m); see docs/wind-profile.md.
    #[arg(long, value_name = "MEAN_MPS", conflicts_with = "pinion_rpm")]
    wind: Option<f64>,
    /// Turbulence intensity σ_u / U of --wind (0 ≤ TI < 1; IEC class B: 0.14–0.16).
    #[arg(long, value_name = "TI", default_value_t = 0.15, requires = "wind")]
    turbulence: f64,
    /// Seed of the --wind turbulence (the same seed gives the same wind).
    #[arg(long, value_name = "SEED", default_value_t = 1, requires = "wind")]
    wind_seed: u64,
    /// Defect event GEAR:SEVERITY@TIME, e.g. pinion:0.4@30s (repeatable; applies to every asset).
    #[arg(long = "defect", value_name = "GEAR:S@T")]
    defects: Vec<DefectEvent>,
    /// A growing defect: CSV rows `t_s,gear,severity` (gear wheel or pinion; a header line and
    /// # comments are skipped), linear between rows of the same gear, held after the last
    /// (applies to every asset; the model takes it on a 0.05-s grid).
    #[arg(long, value_name = "FILE.csv", conflicts_with = "defects")]
    severity_profile: Option<PathBuf>,
    /// Noise as signal-to-noise ratio (dB).
    #[arg(long, default_value_t = 20.0, value_name = "DB")]
    snr_db: f64,
    /// Stream length, e.g. 60s, 2m.
    #[arg(long, default_value = "60s", value_name = "DURATION")]
    duration: String,
    /// Noise seed (asset i uses seed + i).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// 1 = real time, N = N× faster, max = as fast as possible.
    #[arg(long, default_value = "1", value_name = "RATE")]
    rate: Rate,
    /// Frame length (ms).
    #[arg(long, default_value_t = 100.0, value_name = "MS")]
    frame_ms: f64,
    /// ADC resolution: decimals kept in the channel unit (3: steps of 10⁻³ m/s²).
    #[arg(long, default_value_t = 3, value_name = "DIGITS")]
    resolution_digits: u32,
    /// Drop frames when the network is congested (Zenoh's default for data) instead of waiting.
    #[arg(long)]
    drop_when_congested: bool,
    /// Wire format of the frames: `json` (schemas/VibrationFrame.json, Zenoh encoding
    /// application/json;VibrationFrame) or `protobuf` (schemas/VibrationFrame.proto,
    /// application/protobuf;VibrationFrame: far cheaper to decode; `geartwin bench --wire`
    /// measures both). The node takes either, per message, and records each as it arrived.
    #[arg(long, default_value = "json", value_name = "json|protobuf")]
    encoding: FrameEncoding,
    /// DAQ rate (Hz).
    #[arg(long, default_value_t = 25_600.0, value_name = "HZ")]
    fs_hz: f64,
    /// Channels in each frame: a count N (the first N of the eight high-speed-stage
    /// accelerometers: acc_pinion_{x,y,z,xy45}_mps2, acc_wheel_{x,y,z,xy45}_mps2; 8 is a
    /// turbine's set) or comma-separated names. Each gets its own noise at --snr-db.
    #[arg(long, default_value = "1", value_name = "N|NAMES")]
    channels: String,
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    gearbox: GearboxArg,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

/// Runs `geartwin rig`.
pub fn run(args: RigArgs) -> Result<()> {
    let duration_s = parse_duration_s(&args.duration)?;
    let base = args.gearbox.load(&args.model)?;
    let torque = base.load.pinion_torque_nm;
    let profile = match (&args.speed_profile, args.pinion_rpm) {
        _ if args.wind.is_some() => {
            let mean = args.wind.unwrap_or_default();
            let spec =
                WindSpec::new(mean, args.turbulence, duration_s.max(1.0)).with_seed(args.wind_seed);
            let profile = turbine_profile(&spec)?;
            let (lo, hi) = profile.rpm_range();
            let (tlo, thi) = profile.torque_range();
            eprintln!(
                "wind {mean} m/s, TI {}: pinion {lo:.0}–{hi:.0} rpm, {tlo:.0}–{thi:.0} N·m",
                args.turbulence
            );
            profile
        }
        (Some(path), _) => profile_from_file(path, torque)?,
        (None, Some(rpm)) if rpm > 0.0 && rpm.is_finite() => {
            OperatingProfile::constant(rpm, torque)
        }
        (None, Some(rpm)) => bail!("--pinion-rpm {rpm}: must be > 0"),
        (None, None) => OperatingProfile::constant(base.operating.pinion_rpm, torque),
    };
    if !(args.frame_ms > 0.0 && args.fs_hz > 0.0) {
        bail!("--frame-ms and --fs-hz must be > 0");
    }
    let frame_len = ((args.frame_ms * 1e-3 * args.fs_hz).round() as usize).max(1);
    let defects = match &args.severity_profile {
        Some(path) => SeverityProfile::from_file(path)
            .with_context(|| format!("--severity-profile {}", path.display()))?
            .defect_events(duration_s, SEVERITY_STEP_S),
        None => args.defects.clone(),
    };
    let channels: Vec<String> = geartwin::daq::Channel::parse_list(&args.channels)
        .with_context(|| format!("--channels {}", args.channels))?
        .iter()
        .map(|c| c.name().to_string())
        .collect();
    let names: Vec<String> = if args.assets.is_empty() {
        (1..=args.n_assets.max(1))
            .map(|i| format!("rig-{i:02}"))
            .collect()
    } else {
        args.assets.clone()
    };
    let mut assets = names
        .iter()
        .enumerate()
        .map(|(i, name)| {
            if !geartwin::stream::keys::is_valid_asset(name) {
                bail!("--asset `{name}`: use 1–64 of A–Z a–z 0–9 _ . -");
            }
            RigAsset::new(RigSpec {
                asset: name.clone(),
                base: base.clone(),
                sensor: SensorConfig {
                    fs_hz: args.fs_hz,
                    snr_db: Some(args.snr_db),
                    seed: args.seed + i as u64,
                    channels: channels.clone(),
                    ..SensorConfig::default()
                },
                frame_len,
                profile: profile.clone(),
                defects: defects.clone(),
                duration_s,
                resolution_digits: Some(args.resolution_digits),
            })
            .with_context(|| format!("asset {name}"))
        })
        .collect::<Result<Vec<_>>>()?;
    let session = session::open(Role::Client, &args.zenoh.options())?;
    let stop = Arc::new(AtomicBool::new(false));
    let _signals = stop_on_signals(stop.clone())?;
    let total: u64 = assets.iter().map(RigAsset::total_frames).sum();
    let bar = super::progress::bar(total, "frames");
    let congestion = if args.drop_when_congested {
        Congestion::Drop
    } else {
        Congestion::Block
    };
    let published = publish_rig_with(
        &session,
        &args.zenoh.prefix,
        &mut assets,
        args.rate,
        PublishOptions {
            congestion,
            encoding: args.encoding,
        },
        &stop,
        &|d, _| bar.set_position(d),
    )?;
    bar.finish_and_clear();
    println!("{:<24} {:>10}", "asset", "published");
    for (asset, n) in &published {
        println!("{asset:<24} {n:>10}");
    }
    Ok(())
}
