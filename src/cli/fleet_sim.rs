//! `geartwin fleet-sim`: the asset assignment at internet scale, as a pure simulation (no
//! network): what each join or leave moves, how the assets spread, and whether any is left
//! without an owner while capacity remains. A table, JSON and a figure.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

use geartwin::plot::{grid_chart, ChartSpec, Panel, Series};
use geartwin::twin::fleet::simulation::{simulate, SimulationConfig, SimulationStep};

/// Arguments of `geartwin fleet-sim`.
#[derive(Debug, Args)]
#[command(
    after_help = "Runs the assignment every fleet node computes (capacity-bounded \
rendezvous hashing over the live members, src/twin/fleet/assignment.rs) through a sequence of \
leaves and joins, one after the other, starting with a leave. Each node's capacity is the fair \
share assets/nodes times --headroom, so a leave makes the capacities bind. Prints per change the \
assets moved against the ideal share (assets / members), the largest and smallest load, the \
unowned assets and the spare capacity; --json writes the steps, --plot DIR the figure \
fleet-assignment.png/.svg."
)]
pub struct FleetSimArgs {
    /// Members at the start.
    #[arg(long, default_value_t = 100)]
    nodes: usize,
    /// Assets.
    #[arg(long, default_value_t = 10_000)]
    assets: usize,
    /// Membership changes (leaves and joins in turn).
    #[arg(long, default_value_t = 40)]
    changes: usize,
    /// Each node's capacity over the fair share assets/nodes.
    #[arg(long, default_value_t = 1.25)]
    headroom: f64,
    /// Seed of who leaves.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write the steps as JSON here.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Write the figure into this folder.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
}

/// Runs `geartwin fleet-sim`.
pub fn run(args: FleetSimArgs) -> Result<()> {
    anyhow::ensure!(
        args.nodes > 0 && args.assets > 0,
        "--nodes and --assets must be at least 1"
    );
    anyhow::ensure!(
        args.headroom.is_finite() && args.headroom >= 1.0,
        "--headroom {}: at least 1 (each node must hold its fair share)",
        args.headroom
    );
    let cfg = SimulationConfig {
        nodes: args.nodes,
        assets: args.assets,
        changes: args.changes,
        capacity_headroom: args.headroom,
        seed: args.seed,
    };
    let started = std::time::Instant::now();
    let steps = simulate(&cfg);
    let elapsed = started.elapsed().as_secs_f64();
    print_table(&steps);
    summarise(&steps, elapsed);
    if let Some(path) = &args.json {
        let json = serde_json::json!({"config": cfg, "steps": steps});
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
        println!("steps written to {}", path.display());
    }
    if let Some(dir) = &args.plot {
        std::fs::create_dir_all(dir)?;
        let stem = dir.join("fleet-assignment");
        figure(&stem, &cfg, &steps)?;
        println!("figure: {}", stem.with_extension("png").display());
    }
    Ok(())
}

fn print_table(steps: &[SimulationStep]) {
    println!(
        "{:>4} {:<6} {:<10} {:>7} {:>7} {:>7} {:>6} {:>6} {:>7} {:>7} {:>8}",
        "step",
        "change",
        "node",
        "members",
        "moved",
        "ideal",
        "ratio",
        "max",
        "min",
        "unowned",
        "spare"
    );
    for (i, s) in steps.iter().enumerate() {
        let ratio = if s.ideal_moved > 0.0 {
            format!("{:.2}", s.moved as f64 / s.ideal_moved)
        } else {
            "-".into()
        };
        println!(
            "{:>4} {:<6} {:<10} {:>7} {:>7} {:>7.0} {:>6} {:>6} {:>7} {:>7} {:>8}",
            i,
            s.change,
            s.node,
            s.members,
            s.moved,
            s.ideal_moved,
            ratio,
            s.max_load,
            s.min_load,
            s.unowned,
            s.spare_capacity
        );
    }
}

fn summarise(steps: &[SimulationStep], elapsed_s: f64) {
    let mut ratios: Vec<f64> = steps[1..]
        .iter()
        .filter(|s| s.ideal_moved > 0.0)
        .map(|s| s.moved as f64 / s.ideal_moved)
        .collect();
    ratios.sort_by(f64::total_cmp);
    let median = ratios.get(ratios.len() / 2).copied().unwrap_or(f64::NAN);
    let worst = ratios.last().copied().unwrap_or(f64::NAN);
    let unowned_with_room = steps
        .iter()
        .filter(|s| s.unowned > 0 && s.spare_capacity > 0)
        .count();
    let balance = steps
        .iter()
        .map(|s| s.max_load as f64 / s.mean_load.max(f64::MIN_POSITIVE))
        .fold(0.0, f64::max);
    println!(
        "moved per change / ideal share: median {median:.2}, worst {worst:.2}; max load / mean at most {balance:.2}; changes with an unowned asset while capacity remained: {unowned_with_room}; {} assignments in {elapsed_s:.1} s",
        steps.len()
    );
}

fn figure(stem: &std::path::Path, cfg: &SimulationConfig, steps: &[SimulationStep]) -> Result<()> {
    let xs: Vec<f64> = (0..steps.len()).map(|i| i as f64).collect();
    let series = |label: &str, f: &dyn Fn(&SimulationStep) -> f64, color: usize| {
        Series::from_xy(label, &xs, &steps.iter().map(f).collect::<Vec<_>>()).color(color)
    };
    let moved = Panel::new(
        ChartSpec::new("Assets moved by each join or leave")
            .x_axis("membership change", "")
            .y_axis("assets moved", ""),
        vec![
            series("moved", &|s| s.moved as f64, 0),
            series("ideal: assets / members", &|s| s.ideal_moved, 1),
        ],
    );
    let capacity = (cfg.assets as f64 / cfg.nodes as f64 * cfg.capacity_headroom).ceil();
    let loads = Panel::new(
        ChartSpec::new("Assets per member")
            .x_axis("membership change", "")
            .y_axis("assets", ""),
        vec![
            series("largest", &|s| s.max_load as f64, 0),
            series("mean", &|s| s.mean_load, 1),
            series("smallest", &|s| s.min_load as f64, 2),
            series("capacity", &|_| capacity, 3),
        ],
    );
    let unowned = Panel::new(
        ChartSpec::new("Unowned assets and spare capacity")
            .x_axis("membership change", "")
            .y_axis("assets", ""),
        vec![
            series("unowned", &|s| s.unowned as f64, 0),
            series("spare capacity", &|s| s.spare_capacity as f64, 1),
        ],
    );
    grid_chart(
        stem,
        &format!(
            "Capacity-bounded rendezvous hashing: {} nodes, {} assets, capacity {:.2} × fair share",
            cfg.nodes, cfg.assets, cfg.capacity_headroom
        ),
        (1500, 1000),
        &[moved, loads, unowned],
    )?;
    Ok(())
}
