//! Subcommands. Each module parses its arguments, calls the library and writes files.

mod acquire;
mod baseline;
mod bench;
mod bench_drivetrain;
mod bench_drivetrain_load;
mod bench_prognostics;
mod bench_twin;
mod bench_wire;
mod bifurcate;
mod board;
mod board_args;
mod csv;
mod demo;
mod demo_offline;
mod diagnose;
mod diagnose_args;
mod diagnose_drivetrain;
mod fleet_sim;
mod inspect;
mod model_args;
mod prognose;
mod progress;
mod record;
mod replay;
mod reproduce;
mod rig;
mod router;
mod signal_args;
mod signatures;
mod simulate;
mod twin;
mod zenoh_args;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// geartwin — a condition-monitoring digital twin for the high-speed helical stage of
/// wind-turbine gearboxes.
///
/// The twin runs a nonlinear 8-DOF helical gear-pair model (backlash, time-varying mesh
/// stiffness, transmission error, eccentricity, a tooth defect of severity S) and studies its
/// dynamics with Poincaré sections, spectra, Lyapunov exponents and bifurcation sweeps.
/// Every model command takes `--preset paper|rated`, `--config FILE.toml` and any number of
/// `--set section.key=value` overrides (see `geartwin simulate --print-config` for every key).
#[derive(Debug, Parser)]
#[command(name = "geartwin", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Log level for diagnostics on stderr (error, warn, info, debug, trace).
    #[arg(long, global = true, default_value = "warn")]
    log: String,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The main job: rig → Zenoh → twin → alarms for the article's scenarios, a table, MCAP, figures.
    Demo(demo::DemoArgs),
    /// One run of the model: time series, sections, spectrum, regime and figures.
    Simulate(simulate::SimulateArgs),
    /// A parallel sweep of backlash, pinion speed or severity, up, down or both.
    Bifurcate(bifurcate::BifurcateArgs),
    /// The article's Tables 2–4 beside what the model gives, as a report with figures.
    Reproduce(reproduce::ReproduceArgs),
    /// Throughput figures: RK4 steps per second, real-time factor, sweep wall time.
    Bench(bench::BenchArgs),
    /// Diagnose a measured record: indicators of both shafts, sidebands, Poincaré, health.
    Diagnose(diagnose::DiagnoseArgs),
    /// Learn (`learn`) or print (`show`) a healthy baseline for `diagnose --baseline`.
    Baseline(baseline::BaselineArgs),
    /// The twin's defect-severity signature bank: build, show, evaluate its accuracy.
    Signatures(signatures::SignaturesArgs),
    /// A simulated DAQ record of the model (sensor channels and tachometers) as CSV.
    Acquire(acquire::AcquireArgs),
    /// A simulated test rig publishing gearbox vibration over Zenoh (defects, speed, noise).
    Rig(rig::RigArgs),
    /// The twin node: subscribes, diagnoses, raises alarms, publishes and records.
    Twin(twin::TwinArgs),
    /// The operator board as its own process: a Zenoh client of the nodes, serving the fleet
    /// and asset pages, the alarm buttons and the Foxglove live view.
    Board(board::BoardCommandArgs),
    /// A Zenoh router for a site: the nodes of a fleet, rigs and clients connect to it.
    Router(router::RouterArgs),
    /// The fleet's asset assignment at scale (nodes × assets, joins and leaves): moves, balance.
    FleetSim(fleet_sim::FleetSimArgs),
    /// Record any geartwin traffic (a key expression) to MCAP, without a node.
    Record(record::RecordArgs),
    /// Republish a recording over Zenoh, or diagnose it offline and compare with the live run.
    Replay(replay::ReplayArgs),
    /// A recording's channels, counts, time range, metadata and alarm timeline, finished or not.
    Inspect(inspect::InspectArgs),
    /// Each gear's remaining useful life over recordings, with Saxena's metrics and the α–λ
    /// chart against a known growth.
    Prognose(prognose::PrognoseArgs),
}

/// Parses the command line and runs the subcommand; errors go to stderr with their causes.
pub fn run() -> ExitCode {
    let cli = Cli::parse();
    init_logging(&cli.log);
    if !geartwin::twin::memory::retain_freed_memory() {
        tracing::debug!("the C library kept its allocator settings (not glibc)");
    }
    let result = match cli.command {
        Command::Demo(args) => demo::run(args),
        Command::Simulate(args) => simulate::run(args),
        Command::Bifurcate(args) => bifurcate::run(args),
        Command::Reproduce(args) => reproduce::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Diagnose(args) => diagnose::run(args),
        Command::Baseline(args) => baseline::run(args),
        Command::Signatures(args) => signatures::run(args),
        Command::Acquire(args) => acquire::run(args),
        Command::Rig(args) => rig::run(args),
        Command::Twin(args) => twin::run(args),
        Command::Board(args) => board::run(args),
        Command::Router(args) => router::run(args),
        Command::FleetSim(args) => fleet_sim::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Record(args) => record::run(args),
        Command::Inspect(args) => inspect::run(args),
        Command::Prognose(args) => prognose::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            ExitCode::FAILURE
        }
    }
}

fn init_logging(level: &str) {
    let filter = tracing_subscriber::EnvFilter::try_new(level)
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}
