//! `geartwin bench --drivetrain`: the cost of one window of a two-channel PHM-like drivetrain
//! asset (the PHM 2009 helical gearbox, 66 666.667 Hz, 4-s windows, a 10-pulse input tach,
//! 1-s JSON v2 frames) through the node's own pipeline, and how many such assets one node
//! holds in real time on this machine.
//!
//! The records are synthesised (the bench runs anywhere): both stages' mesh harmonics with
//! sidebands at their shafts' speeds, bearing-band noise, on two channels of different
//! transfer; the baseline is learned from three such healthy records with other noise.

use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result};
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

use geartwin::analysis::stats;
use geartwin::diagnostics::drivetrain::{
    drivetrain_windows, DrivetrainConfig, DrivetrainInput, DrivetrainSpec, ReferenceSpeed,
};
use geartwin::diagnostics::drivetrain_baseline::{DrivetrainBaseline, DrivetrainLearnConfig};
use geartwin::diagnostics::pipeline::Windowing;
use geartwin::drivetrain::Drivetrain;
use geartwin::signal::{SignalChannel, Signals};
use geartwin::stream::messages::{FrameChannel, FrameOperatingPoint, ShaftTach, VibrationFrame};
use geartwin::stream::schemas::FrameEncoding;
use geartwin::twin::assets::{AssetChannel, AssetSpec, TwinMode};
use geartwin::twin::drivetrain_asset::DrivetrainAsset;
use geartwin::twin::validate::FrameLimits;

/// The PHM 2009 helical gearbox file, compiled in.
const GEARBOX: &str = include_str!("../../gearboxes/phm09-helical.toml");
const FS_HZ: f64 = 66_666.667;
const INPUT_HZ: f64 = 30.0;
pub(super) const WINDOW_S: f64 = 3.99;
pub(super) const FRAME_S: f64 = 1.0;
const CHANNELS: [&str; 2] = ["input_accel", "output_accel"];

/// The figures of `bench --drivetrain`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DrivetrainBench {
    /// Windows timed.
    pub windows: usize,
    /// Median wall time of one window: four frames decoded, validated and assembled, the front
    /// end on both channels, the baseline's assessment, the alarms (s).
    pub window_median_s: f64,
    /// The slowest window timed (s): with so few windows, the bound on the p99.
    pub window_max_s: f64,
    /// Cores of this machine.
    pub cores: usize,
    /// Assets one node holds in real time at one window per 3.99 s on all cores.
    pub assets_in_real_time: f64,
}

/// Two channels of `seconds` of the gearbox at `INPUT_HZ`, and the tach pulse times (s).
fn synthetic_record(spec: &DrivetrainSpec, seconds: f64, seed: u64) -> (Vec<Vec<f64>>, Vec<f64>) {
    let n = (seconds * FS_HZ) as usize;
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 0.02).expect("finite sd");
    let gains = [1.0, 0.6];
    let mut channels = vec![vec![0.0; n]; 2];
    // Each stage's mesh lines, modulated by both its gears' shafts (their sideband families).
    let lines: Vec<(f64, f64, f64)> = spec
        .stages
        .iter()
        .flat_map(|st| {
            let f_mesh = st.mesh_ratio * INPUT_HZ;
            let mods: Vec<f64> = st.gears.iter().map(|g| g.shaft_ratio * INPUT_HZ).collect();
            (1..=3).flat_map(move |h| {
                mods.clone()
                    .into_iter()
                    .map(move |fm| (h as f64 * f_mesh, fm, 0.1 / h as f64))
            })
        })
        .collect();
    let phases: Vec<f64> = lines
        .iter()
        .map(|_| rng.gen::<f64>() * std::f64::consts::TAU)
        .collect();
    for (c, ch) in channels.iter_mut().enumerate() {
        for (k, x) in ch.iter_mut().enumerate() {
            let t = k as f64 / FS_HZ;
            let mut v = 0.0;
            for ((f, fm, a), ph) in lines.iter().zip(&phases) {
                v += a
                    * (1.0 + 0.2 * (std::f64::consts::TAU * fm * t).cos())
                    * (std::f64::consts::TAU * f * t + ph).cos();
            }
            *x = gains[c] * v + noise.sample(&mut rng);
        }
    }
    let ppr = 10.0;
    let pulses = (0..(seconds * INPUT_HZ * ppr) as usize)
        .map(|i| i as f64 / (INPUT_HZ * ppr))
        .collect();
    (channels, pulses)
}

fn input<'a>(channels: &'a [Vec<f64>], pulses: &[f64]) -> DrivetrainInput<'a> {
    DrivetrainInput {
        signals: Signals {
            fs_hz: FS_HZ,
            t0_s: 0.0,
            channels: channels
                .iter()
                .zip(CHANNELS)
                .map(|(s, name)| SignalChannel {
                    name: name.to_string(),
                    samples: s.as_slice(),
                })
                .collect(),
        },
        speed: ReferenceSpeed::Tach {
            pulses_s: pulses.to_vec(),
            pulses_per_rev: 10,
        },
        load_nm: Some(20.0),
    }
}

fn baseline(spec: &DrivetrainSpec, cfg: &DrivetrainConfig) -> Result<DrivetrainBaseline> {
    let (mut all, mut keys) = (Vec::new(), Vec::new());
    for seed in 1..=3 {
        let (ch, pulses) = synthetic_record(spec, 4.0, seed);
        let (w, k) = drivetrain_windows(
            &input(&ch, &pulses),
            spec,
            cfg,
            seed as usize,
            Windowing::Count(8),
        )?;
        all.extend(w);
        keys = k;
    }
    Ok(DrivetrainBaseline::learn(
        &all,
        keys,
        spec.clone(),
        FS_HZ,
        0.5,
        vec!["synthetic".into()],
        Vec::new(),
        &DrivetrainLearnConfig::default(),
    )?)
}

/// The v2 frames of `asset` of one record in `encoding`, from `t0_ns` on, numbered from
/// `sequence`.
pub(super) fn frames(
    asset: &str,
    (channels, pulses): (&[Vec<f64>], &[f64]),
    (t0_ns, sequence): (u64, u64),
    encoding: FrameEncoding,
) -> Result<Vec<Vec<u8>>> {
    let per = (FRAME_S * FS_HZ).round() as usize;
    let n = channels[0].len();
    (0..n / per)
        .map(|i| {
            let (a, b) = (i * per, (i + 1) * per);
            let start_ns = t0_ns + (a as f64 / FS_HZ * 1e9).round() as u64;
            let end_ns = t0_ns + (b as f64 / FS_HZ * 1e9).round() as u64;
            let frame = VibrationFrame {
                schema_version: 2,
                asset: asset.into(),
                sequence: sequence + i as u64,
                start_time_ns: start_ns,
                sample_rate_hz: FS_HZ,
                channels: channels
                    .iter()
                    .zip(CHANNELS)
                    .map(|(s, name)| FrameChannel {
                        name: name.into(),
                        unit: "V".into(),
                        samples: s[a..b].to_vec(),
                    })
                    .collect(),
                tach: None,
                tachs: vec![ShaftTach {
                    shaft: "input".into(),
                    pulses_per_rev: 10,
                    pulse_times_ns: pulses
                        .iter()
                        .filter(|t| **t < (n / per * per) as f64 / FS_HZ)
                        .map(|t| t0_ns + (t * 1e9).round() as u64)
                        .filter(|t| (start_ns..end_ns).contains(t))
                        .collect(),
                }],
                operating_point: Some(FrameOperatingPoint {
                    torque_nm: Some(20.0),
                    ..FrameOperatingPoint::default()
                }),
            };
            Ok(encoding.encode_frame(&frame)?)
        })
        .collect()
}

/// What both drivetrain benches run: the gearbox, and an asset of it with a baseline learned
/// from three synthetic healthy records.
pub(super) struct Fixture {
    /// The gearbox's diagnosis spec.
    pub spec: DrivetrainSpec,
    /// The asset `bench`: both channels, 3.99-s windows every 3.99 s, the baseline, the
    /// health-indicator alarms, no twin.
    pub asset: AssetSpec,
}

impl Fixture {
    /// Learns the baseline (a few seconds).
    pub fn new() -> Result<Self> {
        let drivetrain = Drivetrain::from_toml_str(GEARBOX).context("the PHM helical gearbox")?;
        let spec = DrivetrainSpec::from_drivetrain(&drivetrain);
        let cfg = DrivetrainConfig::default();
        eprintln!("learning a baseline from 3 synthetic healthy records …");
        let baseline = baseline(&spec, &cfg)?;
        let asset = AssetSpec {
            name: "bench".into(),
            gearbox_path: "gearboxes/phm09-helical.toml".into(),
            drivetrain,
            spec: spec.clone(),
            channels: CHANNELS
                .iter()
                .map(|c| AssetChannel {
                    name: c.to_string(),
                    on: None,
                })
                .collect(),
            window_s: WINDOW_S,
            hop_s: WINDOW_S,
            analysis_window_s: baseline.window_s,
            baseline: Some(Arc::new(baseline)),
            baseline_path: Some("synthetic".into()),
            commission: None,
            alarm: geartwin::alarm::AlarmConfig::health_indicator(),
            twin: TwinMode::Off,
            failure_hi: geartwin::twin::assets::DEFAULT_FAILURE_HI,
        };
        Ok(Self { spec, asset })
    }

    /// `seconds` of both channels of a healthy record of noise seed `seed`, and its tach
    /// pulse times (s).
    pub fn record(&self, seconds: f64, seed: u64) -> (Vec<Vec<f64>>, Vec<f64>) {
        synthetic_record(&self.spec, seconds, seed)
    }
}

/// Runs the bench: `windows` windows timed after one warm-up window.
pub fn run(windows: usize) -> Result<DrivetrainBench> {
    let Fixture { spec, asset } = Fixture::new()?;
    let mut pipeline = DrivetrainAsset::new(Arc::new(asset), "geartwin", FrameLimits::default())?;
    let (channels, _) = synthetic_record(&spec, 4.0, 99);
    let mut costs = Vec::new();
    let progress = super::progress::bar(windows as u64 + 1, "windows");
    // One continuing stream, as a DAQ sends it: the record's frames again and again, each
    // batch where the previous ended. A window's cost is that of every frame since the last
    // window (decode, validation, assembly) and of its diagnosis; the first (the tach checked
    // against the spectrum once per stream) is the warm-up.
    let (mut batch_index, mut since_last, mut diagnosed) = (0u64, 0.0, 0usize);
    while diagnosed <= windows {
        let per = (FRAME_S * FS_HZ).round() as u64;
        let per_batch = channels[0].len() as u64 / per;
        // Batches follow each other sample for sample (the frames' own clock).
        let batch_ns = (per_batch * per) as f64 / FS_HZ * 1e9;
        let t0 = 1_000_000_000_000 + (batch_index as f64 * batch_ns).round() as u64;
        // The tach runs on across batches: its pulses in this batch, from the batch's start (s).
        let start_s = batch_index as f64 * batch_ns * 1e-9;
        let period_s = 1.0 / (INPUT_HZ * 10.0);
        let first = (start_s / period_s).ceil() as u64;
        let batch_pulses: Vec<f64> = (first..)
            .map(|k| k as f64 * period_s - start_s)
            .take_while(|t| *t < batch_ns * 1e-9)
            .collect();
        let batch = frames(
            "bench",
            (&channels, &batch_pulses),
            (t0, batch_index * per_batch),
            FrameEncoding::Json,
        )?;
        batch_index += 1;
        for f in &batch {
            let started = Instant::now();
            let out = pipeline.on_frame_encoded(f, FrameEncoding::Json);
            since_last += started.elapsed().as_secs_f64();
            if let Some(d) = out.iter().find(|e| e.schema.name == "Diagnosis") {
                let d: serde_json::Value = serde_json::from_slice(&d.payload)?;
                // A window the front end could not analyse costs nothing: it must not count.
                anyhow::ensure!(
                    d["verdict"] != "unknown",
                    "the bench's window was not diagnosed: {}",
                    d["verdict_reason"]
                );
                if diagnosed > 0 {
                    costs.push(since_last);
                }
                since_last = 0.0;
                diagnosed += 1;
                progress.inc(1);
            }
        }
        anyhow::ensure!(
            batch_index < 4 * windows as u64 + 8,
            "the stream produced no diagnosis"
        );
    }
    progress.finish_and_clear();
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    let median = stats::median(&costs);
    Ok(DrivetrainBench {
        windows,
        window_median_s: median,
        window_max_s: costs.iter().copied().fold(0.0, f64::max),
        cores,
        assets_in_real_time: cores as f64 * WINDOW_S / median,
    })
}
