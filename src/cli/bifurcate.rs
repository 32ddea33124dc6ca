//! `geartwin bifurcate`: a parallel continuation sweep of one parameter.

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use std::io::Write;
use std::path::PathBuf;

use super::csv::create;
use super::model_args::ModelArgs;
use super::progress::bar;
use geartwin::analysis::bifurcation::{
    linear_values, non_periodic_share, sweep, Direction, SweepParam, SweepPoint, SweepSpec,
};
use geartwin::plot::figures::bifurcation_figure;

/// Sweep directions on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DirectionArg {
    /// From --from to --to.
    Up,
    /// From --to to --from.
    Down,
    /// Both, so hysteresis and coexisting attractors show.
    Both,
}

impl DirectionArg {
    /// The directions to run.
    pub fn directions(self) -> Vec<Direction> {
        match self {
            DirectionArg::Up => vec![Direction::Up],
            DirectionArg::Down => vec![Direction::Down],
            DirectionArg::Both => vec![Direction::Up, Direction::Down],
        }
    }
}

/// Arguments of `geartwin bifurcate`.
#[derive(Debug, Args)]
#[command(
    after_help = "Writes DIR/bifurcation.csv (value,direction,P,P_prime: the forcing-section \
points of every value), DIR/regimes.csv (value,direction,regime,period,lyapunov_per_s) and \
DIR/bifurcation.png/.svg.\n\nExample: geartwin bifurcate --param pinion_rpm --from 500 --to 4000 \
--steps 100 --direction both --out out/speed"
)]
pub struct BifurcateArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Swept parameter: backlash_m (m), pinion_rpm (rpm) or severity (fraction; the defect gear
    /// comes from --set defect.gear=wheel|pinion).
    #[arg(long, value_name = "NAME")]
    param: String,
    /// First value.
    #[arg(long, allow_hyphen_values = true)]
    from: f64,
    /// Last value.
    #[arg(long, allow_hyphen_values = true)]
    to: f64,
    /// Number of values, evenly spaced.
    #[arg(long, default_value_t = 50)]
    steps: usize,
    /// Sweep direction.
    #[arg(long, value_enum, default_value_t = DirectionArg::Up)]
    direction: DirectionArg,
    /// Forcing periods recorded per value (after the configured transient).
    #[arg(long, default_value_t = 64, value_name = "N")]
    forcing_periods: u64,
    /// Skip the Lyapunov exponent (faster; non-periodic points are then all "quasi-periodic").
    #[arg(long)]
    no_lyapunov: bool,
    /// Output folder (created).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

/// Runs `geartwin bifurcate`.
pub fn run(args: BifurcateArgs) -> Result<()> {
    let config = args.model.load()?;
    let Some(param) = SweepParam::parse(&args.param) else {
        bail!(
            "unknown --param `{}`; allowed: {}",
            args.param,
            SweepParam::NAMES.join(", ")
        );
    };
    if args.steps == 0 {
        bail!("--steps must be at least 1");
    }
    let spec = SweepSpec {
        param,
        values: linear_values(args.from, args.to, args.steps),
        directions: args.direction.directions(),
        forcing_periods: args.forcing_periods,
        lyapunov: !args.no_lyapunov,
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let progress = bar((spec.values.len() * spec.directions.len()) as u64, "sweep");
    let points = sweep(&config, &spec, &|| progress.inc(1))?;
    progress.finish_and_clear();
    write_sweep(&args.out, &points)?;
    let title = format!(
        "Bifurcation diagram over {param} — {}",
        super::simulate::scenario_title(&config)
    );
    bifurcation_figure(&args.out.join("bifurcation"), param, &points, &title)?;
    for dir in &spec.directions {
        println!(
            "{dir}: {:.0} % of the values non-periodic",
            100.0 * non_periodic_share(&points, *dir)
        );
    }
    println!("wrote {}", args.out.display());
    Ok(())
}

/// Writes `bifurcation.csv` and `regimes.csv` of a sweep into `dir`.
pub fn write_sweep(dir: &std::path::Path, points: &[SweepPoint]) -> Result<()> {
    let mut sections = create(&dir.join("bifurcation.csv"))?;
    writeln!(sections, "value,direction,P,P_prime")?;
    let mut regimes = create(&dir.join("regimes.csv"))?;
    writeln!(regimes, "value,direction,regime,period,lyapunov_per_s")?;
    for p in points {
        for (x, v) in &p.section {
            writeln!(sections, "{},{},{x},{v}", p.value, p.direction)?;
        }
        writeln!(
            regimes,
            "{},{},{},{},{}",
            p.value,
            p.direction,
            p.regime,
            p.regime.period().map_or(String::new(), |n| n.to_string()),
            p.lyapunov_per_s
                .filter(|l| l.is_finite())
                .map_or(String::new(), |l| l.to_string())
        )?;
    }
    sections.flush()?;
    regimes.flush()?;
    Ok(())
}
