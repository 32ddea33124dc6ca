//! `geartwin demo --offline`: the model-only demo. It runs the article's four scenarios offline: the model at
//! the operating point, regimes, figures, then the twin's diagnosis of a simulated sensor record
//! of each scenario, and a closing table.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;

use super::simulate::dte_spectrum;
use geartwin::analysis::article::{operating_point_findings, SCENARIOS};
use geartwin::analysis::{simulate, RunPlan};
use geartwin::model::{Config, GearModel};
use geartwin::plot::figures::simulation_figures;
use geartwin::twin::bank::cached_bank;
use geartwin::twin::signatures::{estimate_defect, simulated_diagnosis, SignatureSetup};

/// Arguments of `geartwin demo`.
#[derive(Debug, Args)]
#[command(
    after_help = "Runs healthy, wheel 40 %, pinion 40 % and pinion 60 % at the article's \
operating point (1015 rpm, b = 0.05 mm) and prints a table; figures go to DIR/<scenario>/."
)]
pub struct DemoArgs {
    /// Output folder for figures and summaries.
    #[arg(long, value_name = "DIR", default_value = "geartwin-demo")]
    pub out: PathBuf,
}

/// Runs `geartwin demo`.
pub fn run(args: DemoArgs) -> Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let names = ["healthy", "wheel40", "pinion40", "pinion60"];
    let scenarios: Vec<_> = SCENARIOS
        .iter()
        .filter(|s| names.contains(&s.name))
        .collect();
    let started = Instant::now();
    let mut rows = Vec::new();
    for (i, scenario) in scenarios.iter().enumerate() {
        eprint!(
            "\r[{}/{}] {:<16} simulating…",
            i + 1,
            scenarios.len(),
            scenario.label()
        );
        let config = scenario.configure(&Config::paper())?;
        let model = GearModel::new(&config)?;
        let mut plan = RunPlan::from_model(&model);
        plan.record_steps = plan.record_steps.max(16 * model.steps_per_forcing_period());
        let sim = simulate(&model, &plan, None);
        let spectrum = dte_spectrum(&model, &sim)?;
        let dir = args.out.join(scenario.name);
        std::fs::create_dir_all(&dir)?;
        simulation_figures(&dir, &model, &sim, &spectrum, &scenario.label())?;
        let summary = geartwin::analysis::summary::Summary::new(&model, &sim);
        std::fs::write(
            dir.join("summary.json"),
            serde_json::to_string_pretty(&summary)? + "\n",
        )?;
        rows.push((
            scenario.label(),
            operating_point_findings(&model, &sim, &spectrum),
        ));
    }
    eprint!(
        "\r{:<60}",
        "building the twin's signature bank at 1015 rpm…"
    );
    let setup = SignatureSetup::default();
    let cache = args.out.join("signatures");
    let (bank, _) = cached_bank(&Config::paper(), &setup, &cache, &|| {})?;
    let mut found = Vec::new();
    for (i, scenario) in scenarios.iter().enumerate() {
        eprint!(
            "\r[{}/{}] {:<16} diagnosing a 10-s record…   ",
            i + 1,
            scenarios.len(),
            scenario.label()
        );
        let config = scenario.configure(&Config::paper())?;
        let d = simulated_diagnosis(&config, 500 + i as u64, &setup)?;
        found.push(estimate_defect(&bank, &d));
    }
    eprintln!(
        "\r{:<60}",
        format!("done in {:.1} s", started.elapsed().as_secs_f64())
    );
    println!(
        "\n{:<16} {:<9} {:>8} {:>6} {:>8} {:>5} {:>10} │ {:>7} {:>20}",
        "scenario", "regime", "λ1 (1/s)", "K", "forcing", "mesh", "span (µm)", "found", "severity"
    );
    for ((label, f), e) in rows.iter().zip(&found) {
        println!(
            "{:<16} {:<9} {:>8} {:>6} {:>8} {:>5} {:>10.3} │ {:>7} {:>20}",
            label,
            f.regime,
            f.lyapunov_per_s.map_or("n/a".into(), |l| format!("{l:.1}")),
            f.zero_one_k.map_or("n/a".into(), |k| format!("{k:.2}")),
            f.forcing_distinct_points,
            f.mesh_distinct_points,
            f.dte_span_m * 1e6,
            e.location.as_str(),
            format!(
                "{:.3} [{:.2}, {:.2}]",
                e.severity, e.severity_low, e.severity_high
            ),
        );
    }
    println!(
        "\n(forcing / mesh: distinct points on each Poincaré section; found / severity: the \
         twin's estimate from a simulated 10-s pinion-housing record at 20 dB SNR)"
    );
    println!("figures: {}/<scenario>/overview.png", args.out.display());
    Ok(())
}
