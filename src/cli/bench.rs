//! `geartwin bench`: the throughput figures of the model, as medians over repetitions.

use anyhow::Result;
use clap::Args;
use std::time::Instant;

use super::progress::{bar, growing_tick};
use geartwin::analysis::bifurcation::{linear_values, sweep, Direction, SweepParam, SweepSpec};
use geartwin::analysis::stats;
use geartwin::model::{Config, Ensemble, GearModel};

/// Lanes of the ensemble measured by `geartwin bench` (one 4-wide AVX register, 2 × SSE2).
const ENSEMBLE_LANES: usize = 4;

/// Decodes of each frame per encoding in the wire figures.
const WIRE_REPEAT: usize = 50;

/// Arguments of `geartwin bench`.
#[derive(Debug, Args)]
#[command(
    after_help = "Reports, for the default configuration: RK4 steps per second on one \
thread (plain and with one tangent vector), the ensemble integrator's lane-steps per second \
on one thread (4 lanes with different defects) and its ratio to the plain steps per second, \
the real-time factor (simulated seconds per wall \
second) at 512 steps per mesh period, and the wall time of a pinion-speed sweep 500–4000 rpm \
(600 transient mesh periods, 64 forcing periods recorded, λ1 on) on all cores, and the wire \
figures (bytes and decode time of a 2560-sample rig frame in JSON and protobuf; `--wire` for \
those alone). Medians of --repeat runs; the machine is noisy, so compare ratios."
)]
pub struct BenchArgs {
    /// Repetitions of each single-thread measurement.
    #[arg(long, default_value_t = 7)]
    repeat: usize,
    /// RK4 steps per single-thread measurement.
    #[arg(long, default_value_t = 5_000_000)]
    steps: u64,
    /// Values in the sweep (0 skips it).
    #[arg(long, default_value_t = 100)]
    sweep_points: usize,
    /// Skip the diagnostics figures (10-s diagnosis, signature bank build).
    #[arg(long)]
    no_diagnostics: bool,
    /// Instead: the twin node under load, at these asset counts (e.g. 10,20,30), real rate.
    #[arg(long, value_name = "N,N,…", value_delimiter = ',')]
    twin: Vec<usize>,
    /// Stream seconds per load level of --twin.
    #[arg(long, default_value_t = 60.0, value_name = "S")]
    twin_seconds: f64,
    /// Varying operation for --twin: each asset on a turbine-like profile of this mean wind
    /// (m/s; the NREL 5-MW turbine of `rig --wind`, a different wind per asset). The
    /// envelope over the winds' range is taken from the default signature cache, or built and
    /// stored there first (minutes, once).
    #[arg(long, value_name = "MEAN_MPS", requires = "twin")]
    twin_wind: Option<f64>,
    /// Turbulence intensity of --twin-wind.
    #[arg(long, value_name = "TI", default_value_t = 0.1, requires = "twin_wind")]
    twin_turbulence: f64,
    /// Also build the envelope 940–1110 rpm × 4500–7700 N·m from scratch (as `signatures
    /// build --speed-range 940:1110 --torque-range 4500:7700` does, without storing it) and
    /// report its wall time and grid: minutes on 2 cores.
    #[arg(long)]
    envelope: bool,
    /// Instead: only the wire figures (also part of the default run): bytes per frame and
    /// median decode cost of a rig frame in JSON and in protobuf, and their ratios.
    #[arg(long, conflicts_with = "twin")]
    wire: bool,
    /// Wire format of the --twin DAQs' frames: json or protobuf.
    #[arg(
        long,
        value_name = "json|protobuf",
        default_value = "json",
        requires = "twin"
    )]
    twin_encoding: geartwin::stream::schemas::FrameEncoding,
    /// Channels per --twin asset: a count N (the first N of the eight high-speed-stage
    /// accelerometers, 8 being a turbine's set) or comma-separated names. Each channel is
    /// diagnosed against its own bank (built first, once per channel).
    #[arg(long, value_name = "N|NAMES", default_value = "1", requires = "twin")]
    channels: String,
    /// Instead: the window cost of a two-channel PHM-like drivetrain asset of an assets file
    /// (the PHM 2009 helical gearbox, 66 666.667 Hz, 3.99-s windows, 10-pulse input tach, four
    /// 1-s JSON v2 frames per window, the baseline's verdict and the component alarms) and how
    /// many such assets one node holds in real time on all cores.
    #[arg(long, conflicts_with_all = ["twin", "wire"])]
    drivetrain: bool,
    /// Windows timed by --drivetrain (after one warm-up window).
    #[arg(long, default_value_t = 9, value_name = "N", requires = "drivetrain")]
    drivetrain_windows: usize,
    /// With --drivetrain: also run a node holding this many such assets (a comma-separated
    /// list of counts, each a level), fed in real time over loopback Zenoh and recording
    /// everything; reports the diagnosis latency (p50, p95, p99, max) and whether every frame
    /// was taken and recorded.
    #[arg(
        long,
        value_name = "N,N,…",
        value_delimiter = ',',
        requires = "drivetrain"
    )]
    drivetrain_assets: Vec<usize>,
    /// Wire format of the --drivetrain-assets DAQs' frames: json or protobuf.
    #[arg(
        long,
        value_name = "json|protobuf",
        default_value = "json",
        requires = "drivetrain"
    )]
    drivetrain_encoding: geartwin::stream::schemas::FrameEncoding,
    /// Stream seconds per level of --drivetrain-assets.
    #[arg(
        long,
        default_value_t = 60.0,
        value_name = "S",
        requires = "drivetrain"
    )]
    drivetrain_stream_s: f64,
    /// Instead: Saxena et al.'s prognostic metrics (α–λ accuracy, relative accuracy, prognostic
    /// horizon, interval coverage) of the node's prognosis on simulated run-to-failure streams,
    /// seven growth laws × 20 noise seeds, and the cost of one window's prognosis.
    #[arg(long, conflicts_with_all = ["twin", "wire", "drivetrain"])]
    prognostics: bool,
    /// Write the figures as JSON to this file as well.
    #[arg(long, value_name = "FILE")]
    json: Option<std::path::PathBuf>,
}

/// `geartwin bench --twin`: single-frame costs, then the node under load at each asset count.
/// The scratch folder (signature cache, recordings) is removed afterwards.
fn run_twin_load(args: &BenchArgs) -> Result<()> {
    let dir = std::env::temp_dir().join(format!("geartwin-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let result = twin_load_in(args, &dir);
    let _ = std::fs::remove_dir_all(&dir);
    result
}

fn twin_load_in(args: &BenchArgs, dir: &std::path::Path) -> Result<()> {
    let operation = match args.twin_wind {
        Some(mean_mps) => super::bench_twin::LoadOperation::Wind {
            mean_mps,
            turbulence: args.twin_turbulence,
        },
        None => super::bench_twin::LoadOperation::Constant,
    };
    let channels = geartwin::daq::Channel::parse_list(&args.channels)
        .map_err(|e| anyhow::anyhow!("--channels {}: {e}", args.channels))?;
    let costs = super::bench_twin::frame_costs(operation, &channels, args.twin_encoding, dir)?;
    print_costs(&costs);
    let levels = super::bench_twin::run(
        &args.twin,
        args.twin_seconds,
        operation,
        args.twin_encoding,
        &channels,
        dir,
    )?;
    let most = super::bench_twin::most_in_real_time(&levels);
    println!(
        "most assets held in real time: {}",
        most.map_or("none".into(), |n| n.to_string())
    );
    if let Some(path) = &args.json {
        let report = serde_json::json!({
            "rig_frame_s": costs.rig_frame_s,
            "node_frame_s": costs.frame_s,
            "node_window_diagnosis_s": costs.window_s,
            "cost_per_asset": costs,
            "most_assets_in_real_time": most,
            "operation": operation.describe(),
            "encoding": args.twin_encoding.as_str(),
            "channels": channels.iter().map(|c| c.name()).collect::<Vec<_>>(),
            "levels": levels,
        });
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")?;
    }
    Ok(())
}

/// The cost table of one asset (`--twin`): per frame, per window, by stage.
fn print_costs(c: &super::bench_twin::AssetCosts) {
    println!(
        "per asset, one thread (medians of {} frames, {} windows):",
        c.frames, c.windows
    );
    println!(
        "  rig producing a 100-ms frame   {:>8.3} ms (the DAQ's, not the node's)",
        c.rig_frame_s * 1e3
    );
    println!(
        "  node taking a frame            {:>8.3} ms",
        c.frame_s * 1e3
    );
    for (k, v) in &c.frame_stages_s {
        println!("    {k:<27}{:>8.3} ms", v * 1e3);
    }
    println!(
        "  recording a frame              {:>8.3} ms",
        c.record_frame_s * 1e3
    );
    println!(
        "  diagnosing a window            {:>8.3} ms (every {} s)",
        c.window_s * 1e3,
        c.hop_s
    );
    for (k, v) in &c.window_stages_s {
        println!("    {k:<27}{:>8.3} ms", v * 1e3);
    }
    println!(
        "  one asset at real rate needs {:.1} % of a core ({:.0} assets per core)",
        c.core_share * 100.0,
        1.0 / c.core_share
    );
}

/// `geartwin bench --drivetrain [--drivetrain-assets N,…]`.
fn run_drivetrain(args: &BenchArgs) -> Result<()> {
    let d = super::bench_drivetrain::run(args.drivetrain_windows.max(1))?;
    println!(
        "drivetrain asset (2 channels × 66 666.667 Hz, 3.99-s window, JSON v2 frames): \
         median {:.3} s per window, slowest of {} {:.3} s; {} cores hold {:.1} such assets \
         in real time by throughput",
        d.window_median_s, d.windows, d.window_max_s, d.cores, d.assets_in_real_time
    );
    let levels = super::bench_drivetrain_load::run(
        &args.drivetrain_assets,
        args.drivetrain_stream_s,
        args.drivetrain_encoding,
    )?;
    for l in &levels {
        println!(
            "{:>4} drivetrain assets in one node, {:.0} s of {} frames: frames {} put, {} received, {} lost, \
             {} dropped, {}/{} recorded/read back; {} windows ({} unknown); latency p50 {:.3} s \
             p99 {:.3} s max {:.3} s; second half (steady) p50 {:.3} s p95 {:.3} s p99 {:.3} s \
             max {:.3} s; first windows p50 {:.3} s max {:.3} s; DAQ lateness p99 {:.3} s; real \
             time (steady p99 < {} s): {}",
            l.assets,
            l.stream_s,
            l.encoding,
            l.published,
            l.received,
            l.lost_by_gap,
            l.dropped_overload,
            l.recorded_frames[0],
            l.recorded_frames[1],
            l.diagnosed,
            l.unknown_verdicts,
            l.latency_s[0],
            l.latency_s[2],
            l.latency_s[3],
            l.steady_latency_s[0],
            l.steady_latency_s[1],
            l.steady_latency_s[2],
            l.steady_latency_s[3],
            l.first_window_latency_s[0],
            l.first_window_latency_s[1],
            l.publish_lateness_s[0],
            super::bench_drivetrain_load::P99_TARGET_S,
            if l.real_time { "yes" } else { "no" }
        );
    }
    if let Some(path) = &args.json {
        let json = serde_json::json!({ "drivetrain": d, "drivetrain_load": levels });
        std::fs::write(path, serde_json::to_string_pretty(&json)? + "\n")?;
    }
    Ok(())
}

/// Runs `geartwin bench`.
pub fn run(args: BenchArgs) -> Result<()> {
    if !args.twin.is_empty() {
        return run_twin_load(&args);
    }
    if args.drivetrain {
        return run_drivetrain(&args);
    }
    if args.prognostics {
        return super::bench_prognostics::run(args.json.as_deref());
    }
    if args.wire {
        let wire = super::bench_wire::measure(WIRE_REPEAT)?;
        super::bench_wire::print(&wire);
        if let Some(path) = &args.json {
            let json = serde_json::json!({ "wire": wire });
            std::fs::write(path, serde_json::to_string_pretty(&json)? + "\n")?;
        }
        return Ok(());
    }
    let model = GearModel::new(&Config::paper())?;
    let lanes = ensemble_models()?;
    // Scalar and ensemble alternate, so that both see the same load on a noisy machine.
    let mut plain_runs = Vec::new();
    let mut ensemble_runs = Vec::new();
    for _ in 0..args.repeat.max(1) {
        plain_runs.push(steps_per_second(&model, args.steps, false));
        ensemble_runs.push(lane_steps_per_second(&lanes, args.steps)?);
    }
    // The ratio per pair, then its median: a pair sees one load, the next pair another.
    let speedup = median_of(
        plain_runs
            .iter()
            .zip(&ensemble_runs)
            .map(|(p, e)| e / p)
            .collect(),
    );
    let plain = median_of(plain_runs);
    let ensemble = median_of(ensemble_runs);
    let avx = Ensemble::<ENSEMBLE_LANES>::new(&lanes)?.uses_avx();
    let tangent = median_of(
        (0..args.repeat.max(1))
            .map(|_| steps_per_second(&model, args.steps / 2, true))
            .collect(),
    );
    let realtime = plain * model.derived.step_s;
    println!(
        "geartwin bench (median of {} runs, default configuration)",
        args.repeat
    );
    println!(
        "  RK4 steps per second, one thread         {:>10.2} M",
        plain / 1e6
    );
    println!(
        "  time per step                            {:>10.1} ns",
        1e9 / plain
    );
    println!(
        "  RK4 + tangent steps per second           {:>10.2} M",
        tangent / 1e6
    );
    println!(
        "  ensemble lane-steps per second, one thread {:>8.2} M ({} lanes, {})",
        ensemble / 1e6,
        ENSEMBLE_LANES,
        if avx { "AVX" } else { "SSE2" }
    );
    println!(
        "  ensemble speed-up over RK4 steps          {:>9.2} ×",
        speedup
    );
    println!(
        "  real-time factor at 512 steps/mesh       {:>10.1} ×",
        realtime
    );
    let mut sweep_s = None;
    if args.sweep_points > 0 {
        let s = speed_sweep_seconds(args.sweep_points)?;
        println!(
            "  {}-point speed sweep 500–4000 rpm, {} threads {:>7.1} s ({:.2} s per value)",
            args.sweep_points,
            rayon::current_num_threads(),
            s,
            s / args.sweep_points as f64
        );
        sweep_s = Some(s);
    }
    let mut diag = None;
    let mut run_split = None;
    let mut bank_unbatched = None;
    if !args.no_diagnostics {
        let (diagnosis_s, bank_s) = diagnostics_seconds(args.repeat.clamp(1, 5))?;
        println!(
            "  diagnosis of a 10-s window at 25.6 kHz, one thread {:>6.3} s",
            diagnosis_s
        );
        let unbatched_s = unbatched_bank_seconds()?;
        println!(
            "  signature bank, one operating point, {} threads {:>9.1} s ({:.1} s one run per \
             thread: {:.2} × with the ensemble)",
            rayon::current_num_threads(),
            bank_s,
            unbatched_s,
            unbatched_s / bank_s
        );
        bank_unbatched = Some(unbatched_s);
        diag = Some((diagnosis_s, bank_s));
        let (integrate_s, daq_s, front_s) = signature_run_split(args.repeat.clamp(1, 5))?;
        let total = daq_s + front_s;
        println!(
            "  one signature run, one thread           {:>10.3} s: model {:.3} s ({:.0} %), \
             resampling and noise {:.3} s ({:.0} %), front end {:.3} s ({:.0} %)",
            total,
            integrate_s,
            100.0 * integrate_s / total,
            daq_s - integrate_s,
            100.0 * (daq_s - integrate_s) / total,
            front_s,
            100.0 * front_s / total
        );
        run_split = Some((integrate_s, daq_s - integrate_s, front_s));
    }
    let envelope = if args.envelope {
        let e = envelope_build()?;
        println!(
            "  envelope 940–1110 rpm × 4500–7700 N·m from scratch, {} threads {:>6.1} s: {} banks \
             ({} speeds × {} torques)",
            rayon::current_num_threads(),
            e.build_s,
            e.banks,
            e.speeds_rpm.len(),
            e.torques_nm.len()
        );
        Some(e)
    } else {
        None
    };
    let wire = super::bench_wire::measure(WIRE_REPEAT)?;
    super::bench_wire::print(&wire);
    if let Some(path) = args.json {
        let json = serde_json::json!({
            "wire": wire,
            "envelope": envelope,
            "diagnosis_10s_window_s": diag.map(|d| d.0),
            "signature_bank_build_s": diag.map(|d| d.1),
            "signature_bank_unbatched_s": bank_unbatched,
            "signature_run_model_s": run_split.map(|r| r.0),
            "signature_run_resampling_s": run_split.map(|r| r.1),
            "signature_run_front_end_s": run_split.map(|r| r.2),
            "rk4_steps_per_s": plain,
            "rk4_tangent_steps_per_s": tangent,
            "ensemble_lane_steps_per_s": ensemble,
            "ensemble_speedup": speedup,
            "ensemble_lanes": ENSEMBLE_LANES,
            "ensemble_avx": avx,
            "real_time_factor": realtime,
            "sweep_points": args.sweep_points,
            "sweep_wall_s": sweep_s,
            "threads": rayon::current_num_threads(),
        });
        std::fs::write(path, serde_json::to_string_pretty(&json)? + "\n")?;
    }
    Ok(())
}

/// The envelope of `--envelope`, as built.
#[derive(serde::Serialize)]
struct EnvelopeFigures {
    build_s: f64,
    banks: usize,
    speeds_rpm: Vec<f64>,
    torques_nm: Vec<f64>,
}

/// Builds the default paper gearbox's envelope 940–1110 rpm × 4500–7700 N·m with the default
/// grid and signature setup, in memory.
fn envelope_build() -> Result<EnvelopeFigures> {
    use geartwin::twin::envelope::{expected_runs, EnvelopeBank, EnvelopeSpec};
    use geartwin::twin::signatures::SignatureSetup;
    let spec = EnvelopeSpec::new((940.0, 1110.0), (4500.0, 7700.0));
    let setup = SignatureSetup::default();
    let progress = bar(expected_runs(&spec, &setup), "envelope");
    let envelope = EnvelopeBank::build(&Config::paper(), &setup, &spec, &growing_tick(&progress))?;
    progress.finish_and_clear();
    Ok(EnvelopeFigures {
        build_s: envelope.build_s,
        banks: envelope.points(),
        speeds_rpm: envelope.speeds_rpm,
        torques_nm: envelope.torques_nm,
    })
}

fn steps_per_second(model: &GearModel, steps: u64, with_tangent: bool) -> f64 {
    let mut x = model.initial_state();
    let mut clock = model.clock_at_step(0);
    let mut tangent = [[1e-3; 14]];
    let start = Instant::now();
    let mut sink = 0.0;
    for _ in 0..steps {
        let obs = if with_tangent {
            model.step_with_tangents(&mut x, &mut tangent, &mut clock)
        } else {
            model.step(&mut x, &mut clock)
        };
        sink += obs.mesh.dte;
    }
    let elapsed = start.elapsed().as_secs_f64();
    std::hint::black_box(sink);
    steps as f64 / elapsed
}

/// The default configuration with the four defects of a small bank: none, wheel 0.3,
/// pinion 0.5, pinion 0.8.
fn ensemble_models() -> Result<Vec<GearModel>> {
    let defects = [
        ("none", "0"),
        ("wheel", "0.3"),
        ("pinion", "0.5"),
        ("pinion", "0.8"),
    ];
    defects
        .iter()
        .map(|(gear, severity)| {
            let config = Config::paper()
                .with_override(&format!("defect.gear={gear}"))?
                .with_override(&format!("defect.severity={severity}"))?;
            Ok(GearModel::new(&config)?)
        })
        .collect()
}

/// Lane-steps per second of the ensemble over `lane_steps` lane-steps (lane_steps / L steps).
fn lane_steps_per_second(models: &[GearModel], lane_steps: u64) -> Result<f64> {
    let mut ensemble = Ensemble::<ENSEMBLE_LANES>::new(models)?;
    let steps = (lane_steps / ENSEMBLE_LANES as u64).max(1);
    let start = Instant::now();
    let mut sink = 0.0;
    for _ in 0..steps {
        let obs = ensemble.step();
        // Every lane's observation is used, as the scalar loop uses its one.
        sink += obs.iter().map(|o| o.mesh.dte).sum::<f64>();
    }
    let elapsed = start.elapsed().as_secs_f64();
    std::hint::black_box(sink);
    Ok((steps * ENSEMBLE_LANES as u64) as f64 / elapsed)
}

fn speed_sweep_seconds(points: usize) -> Result<f64> {
    let spec = SweepSpec {
        param: SweepParam::PinionRpm,
        values: linear_values(500.0, 4000.0, points),
        directions: vec![Direction::Up],
        forcing_periods: 64,
        lyapunov: true,
    };
    let progress = bar(points as u64, "sweep");
    let start = Instant::now();
    sweep(&Config::paper(), &spec, &|| progress.inc(1))?;
    progress.finish_and_clear();
    Ok(start.elapsed().as_secs_f64())
}

/// (median wall time of diagnosing a 10-s, 25.6-kHz record with its tach on one thread,
/// wall time of building the default signature bank at 1015 rpm on all threads).
fn diagnostics_seconds(repeat: usize) -> Result<(f64, f64)> {
    use geartwin::daq::acquire;
    use geartwin::diagnostics::pipeline::diagnose;
    use geartwin::twin::signatures::{build_bank, record_input, SignatureSetup};
    let config = Config::paper();
    let model = GearModel::new(&config)?;
    let setup = SignatureSetup::default();
    let record = acquire(&model, 10.0, &setup.sensor)?;
    let input = record_input(&record, &config).ok_or_else(|| anyhow::anyhow!("no channel"))?;
    let pipeline = geartwin::diagnostics::pipeline::PipelineConfig::default();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let times: Result<Vec<f64>> = (0..repeat)
        .map(|_| {
            pool.install(|| {
                let start = Instant::now();
                diagnose(&input, &pipeline)?;
                Ok(start.elapsed().as_secs_f64())
            })
        })
        .collect();
    let diagnosis_s = median_of(times?);
    let progress = bar(2 * setup.severities.len() as u64 + 4, "bank");
    let start = Instant::now();
    build_bank(&config, &setup, &|| progress.inc(1))?;
    progress.finish_and_clear();
    Ok((diagnosis_s, start.elapsed().as_secs_f64()))
}

/// Wall time of the default bank at 1015 rpm built one run per thread (each run integrated on
/// its own), to set beside [`diagnostics_seconds`]' ensemble-batched build: the same bank bit
/// for bit.
fn unbatched_bank_seconds() -> Result<f64> {
    use geartwin::diagnostics::features::feature_names;
    use geartwin::diagnostics::signatures::SignatureBank;
    use geartwin::twin::signatures::{simulated_features, SignatureSetup};
    let config = Config::paper();
    let setup = SignatureSetup::default();
    let progress = bar(2 * setup.severities.len() as u64 + 4, "bank, unbatched");
    let start = Instant::now();
    SignatureBank::build(
        &config,
        &setup.severities,
        feature_names(),
        &setup.noise_seeds,
        |c, seed| simulated_features(c, seed, &setup),
        &|| progress.inc(1),
    )?;
    progress.finish_and_clear();
    Ok(start.elapsed().as_secs_f64())
}

/// One signature run of the default bank split into its parts, on one thread, medians of
/// `repeat`: (integrating the model over the transient and the 10-s record, the whole DAQ
/// pass — integration, anti-alias resampling to 25.6 kHz, noise, tach —, the front end on
/// the record as the bank runs it) in seconds.
fn signature_run_split(repeat: usize) -> Result<(f64, f64, f64)> {
    use geartwin::daq::acquire;
    use geartwin::diagnostics::pipeline::diagnose;
    use geartwin::twin::signatures::{record_input, SignatureSetup};
    let config = Config::paper();
    let model = GearModel::new(&config)?;
    let setup = SignatureSetup::default();
    let transient = u64::from(config.sim.transient_mesh_periods) * model.steps_per_mesh();
    let record_steps = (setup.duration_s / model.derived.step_s).ceil() as u64;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let (mut integrate, mut daq, mut front) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..repeat.max(1) {
        pool.install(|| -> Result<()> {
            let start = Instant::now();
            std::hint::black_box(steps_per_second(&model, transient + record_steps, false));
            integrate.push(start.elapsed().as_secs_f64());
            let start = Instant::now();
            let record = acquire(&model, setup.duration_s, &setup.sensor)?;
            daq.push(start.elapsed().as_secs_f64());
            let input =
                record_input(&record, &config).ok_or_else(|| anyhow::anyhow!("no channel"))?;
            let start = Instant::now();
            diagnose(&input, &setup.pipeline)?;
            front.push(start.elapsed().as_secs_f64());
            Ok(())
        })?;
    }
    Ok((median_of(integrate), median_of(daq), median_of(front)))
}

/// The median of a list of measurements.
fn median_of(values: Vec<f64>) -> f64 {
    stats::median(&values)
}
