//! `geartwin reproduce`: the article's Tables 2–4 beside what the model gives.

use anyhow::{Context, Result};
use clap::Args;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::progress::bar;
use super::simulate::dte_spectrum;
use geartwin::analysis::article::{
    claims, operating_point_findings, sweep_findings, OperatingPointFindings, Scenario,
    SweepFindings, SCENARIOS,
};
use geartwin::analysis::bifurcation::{linear_values, sweep, Direction, SweepParam, SweepSpec};
use geartwin::analysis::{simulate, RunPlan};
use geartwin::model::{Config, GearModel};
use geartwin::plot::figures::{bifurcation_figure, simulation_figures};

/// Arguments of `geartwin reproduce`.
#[derive(Debug, Args)]
#[command(
    after_help = "Runs the five scenarios (healthy; wheel 40 % and 60 %; pinion 40 % and \
60 %) at 1015 rpm and b = 0.05 mm, and over the backlash sweep 0–0.2 mm (fine below 0.02 mm) and \
the pinion-speed sweep at b = 0.05 mm, up and down. Writes DIR/report.md (the article's claim and \
our result side by side), DIR/report.json and the figures.\n\nExample: geartwin reproduce --out \
out/reproduce   (about 5 minutes on 2 cores; --quick for a coarse pass)"
)]
pub struct ReproduceArgs {
    /// Output folder (created).
    #[arg(long, value_name = "DIR", default_value = "reproduce")]
    out: PathBuf,
    /// A coarse pass: few sweep values and short records (for tests and a first look).
    #[arg(long)]
    quick: bool,
    /// Lowest pinion speed of the speed sweep (rpm).
    #[arg(long, default_value_t = 200.0)]
    speed_from: f64,
    /// Highest pinion speed of the speed sweep (rpm).
    #[arg(long, default_value_t = 5000.0)]
    speed_to: f64,
}

#[derive(Debug, Serialize)]
struct ScenarioReport {
    scenario: Scenario,
    operating_point: OperatingPointFindings,
    backlash: SweepFindings,
    speed: SweepFindings,
    /// The backlash sweep repeated at a speed inside the healthy system's non-periodic window.
    backlash_at_window: Option<SweepFindings>,
}

/// Runs `geartwin reproduce`.
pub fn run(args: ReproduceArgs) -> Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let base = Config::paper();
    let (backlash_values, speed_values, forcing_periods) = sweep_grids(&args);
    let per_scenario = 2 * (2 * backlash_values.len() + speed_values.len()) as u64 + 1;
    let progress = bar(per_scenario * SCENARIOS.len() as u64, "reproduce");
    let mut reports: Vec<ScenarioReport> = Vec::new();
    let mut window_rpm: Option<f64> = None;
    for scenario in SCENARIOS {
        let config = scenario.configure(&base)?;
        let operating_point = operating_point(&args.out, &config, &scenario, forcing_periods)?;
        progress.inc(1);
        let run_sweep = |param: SweepParam, values: &[f64], config: &Config, tag: &str| {
            let spec = SweepSpec {
                param,
                values: values.to_vec(),
                directions: vec![Direction::Up, Direction::Down],
                forcing_periods,
                lyapunov: true,
            };
            let points = sweep(config, &spec, &|| progress.inc(1))?;
            let stem = args
                .out
                .join(format!("bifurcation_{param}{tag}_{}", scenario.name));
            let title = format!(
                "{} — over {param}{}",
                scenario.label(),
                tag.replace('_', " ")
            );
            bifurcation_figure(&stem, param, &points, &title)?;
            anyhow::Ok(sweep_findings(&points))
        };
        let speed = run_sweep(SweepParam::PinionRpm, &speed_values, &config, "")?;
        let backlash = run_sweep(SweepParam::BacklashM, &backlash_values, &config, "")?;
        // The healthy system's widest non-periodic speed window, where the article's backlash
        // statements have a chance to hold: every scenario's backlash sweep is repeated there.
        if scenario.name == "healthy" {
            window_rpm = widest_interval_centre(&speed.non_periodic_intervals);
        }
        let backlash_at_window = match window_rpm {
            Some(rpm) => {
                let at = config.with_override(&format!("operating.pinion_rpm={rpm}"))?;
                let tag = format!("_at_{rpm:.0}rpm");
                Some(run_sweep(
                    SweepParam::BacklashM,
                    &backlash_values,
                    &at,
                    &tag,
                )?)
            }
            None => None,
        };
        reports.push(ScenarioReport {
            scenario,
            operating_point,
            backlash,
            speed,
            backlash_at_window,
        });
    }
    progress.finish_and_clear();
    std::fs::write(
        args.out.join("report.json"),
        serde_json::to_string_pretty(&reports)? + "\n",
    )?;
    let markdown = report_markdown(
        &reports,
        &backlash_values,
        &speed_values,
        forcing_periods,
        window_rpm,
    );
    std::fs::write(args.out.join("report.md"), markdown)?;
    println!("wrote {}", args.out.join("report.md").display());
    Ok(())
}

/// The centre of the widest interval, rounded to 10 rpm.
fn widest_interval_centre(intervals: &[(f64, f64)]) -> Option<f64> {
    intervals
        .iter()
        .max_by(|a, b| (a.1 - a.0).total_cmp(&(b.1 - b.0)))
        .map(|(a, b)| (0.5 * (a + b) / 10.0).round() * 10.0)
}

fn sweep_grids(args: &ReproduceArgs) -> (Vec<f64>, Vec<f64>, u64) {
    if args.quick {
        let backlash = vec![0.0, 10e-6, 50e-6, 100e-6, 200e-6];
        return (
            backlash,
            linear_values(args.speed_from, args.speed_to, 6),
            8,
        );
    }
    let mut backlash = linear_values(0.0, 20e-6, 11);
    backlash.extend(linear_values(30e-6, 200e-6, 18));
    (
        backlash,
        linear_values(args.speed_from, args.speed_to, 49),
        32,
    )
}

fn operating_point(
    out: &Path,
    config: &Config,
    scenario: &Scenario,
    forcing_periods: u64,
) -> Result<OperatingPointFindings> {
    let model = GearModel::new(config)?;
    let mut plan = RunPlan::from_model(&model);
    plan.record_steps = plan
        .record_steps
        .max(forcing_periods * model.steps_per_forcing_period());
    let sim = simulate(&model, &plan, None);
    let spectrum = dte_spectrum(&model, &sim)?;
    let dir = out.join(scenario.name);
    std::fs::create_dir_all(&dir)?;
    simulation_figures(&dir, &model, &sim, &spectrum, &scenario.label())?;
    Ok(operating_point_findings(&model, &sim, &spectrum))
}

fn pct(x: f64) -> String {
    format!("{:.0} %", 100.0 * x)
}

fn list(values: &[f64], scale: f64, unit: &str) -> String {
    if values.is_empty() {
        return "none".into();
    }
    let shown: Vec<String> = values
        .iter()
        .take(8)
        .map(|v| format!("{}", (v * scale * 10.0).round() / 10.0))
        .collect();
    let more = if values.len() > 8 {
        format!(" (+{} more)", values.len() - 8)
    } else {
        String::new()
    };
    format!("{} {unit}{more}", shown.join(", "))
}

fn intervals(ivs: &[(f64, f64)], scale: f64, unit: &str) -> String {
    if ivs.is_empty() {
        return "none".into();
    }
    ivs.iter()
        .map(|(a, b)| {
            if a == b {
                format!("{} {unit}", (a * scale * 10.0).round() / 10.0)
            } else {
                let (a, b) = (
                    (a * scale * 10.0).round() / 10.0,
                    (b * scale * 10.0).round() / 10.0,
                );
                format!("{a}–{b} {unit}")
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn verdict(ok: bool) -> &'static str {
    if ok {
        "**agrees**"
    } else {
        "**disagrees**"
    }
}

/// A comparison "a is larger than b", with "marginal" when the shares differ by under 5 points.
fn larger(a: f64, b: f64) -> &'static str {
    if a >= b + 0.05 {
        "**agrees**"
    } else if a > b {
        "**marginal** (under 5 points)"
    } else {
        "**disagrees**"
    }
}

fn report_markdown(
    reports: &[ScenarioReport],
    backlash_values: &[f64],
    speed_values: &[f64],
    forcing_periods: u64,
    window_rpm: Option<f64>,
) -> String {
    let find = |name: &str| reports.iter().find(|r| r.scenario.name == name);
    let share = |name: &str, f: &dyn Fn(&ScenarioReport) -> f64| find(name).map_or(0.0, f);
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# geartwin reproduce: the article's Tables 2–4 beside the model\n"
    );
    let _ = writeln!(
        md,
        "Model: `gear-model.md`, preset `paper` (light load 234 N·m, ρ = 90 µm, e1 = 10 µm), \
fixed-step RK4 with 512 steps per mesh period, 600 transient mesh periods, {forcing_periods} \
forcing periods recorded per value. Sweeps run up and down with continuation. A value counts as \
non-periodic when its forcing-section points do not repeat with a period ≤ 64; chaotic when λ1 is \
clearly positive as well. Backlash values: {} from {} to {} µm; speeds: {} from {:.0} to {:.0} rpm.\n",
        backlash_values.len(),
        backlash_values.first().map_or(0.0, |v| v * 1e6),
        backlash_values.last().map_or(0.0, |v| v * 1e6),
        speed_values.len(),
        speed_values.first().copied().unwrap_or(0.0),
        speed_values.last().copied().unwrap_or(0.0),
    );
    table4(&mut md, reports);
    let _ = writeln!(md, "\n## Table 2: backlash sweep at 1015 rpm\n");
    table2(&mut md, reports, &|r| &r.backlash);
    if let Some(rpm) = window_rpm {
        let _ = writeln!(
            md,
            "\n### Table 2 again, at {rpm:.0} rpm: inside the healthy system's widest non-periodic \
speed window\n\nWhere the article's backlash statements can hold, they are tested here.\n"
        );
        table2(&mut md, reports, &|r| {
            r.backlash_at_window.as_ref().unwrap_or(&r.backlash)
        });
    }
    let _ = writeln!(md, "\n## Table 3: pinion-speed sweep at b = 0.05 mm\n");
    let _ = writeln!(
        md,
        "| scenario | article | geartwin | verdict |\n|---|---|---|---|"
    );
    let jumps = |r: &ScenarioReport| r.speed.jumps.len() as f64;
    for r in reports {
        let np_speed = |r: &ScenarioReport| r.speed.non_periodic_share;
        let ok = match r.scenario.name {
            "healthy" => verdict(r.speed.period1_share >= 0.5),
            "wheel40" | "wheel60" => verdict(
                jumps(r) > share("healthy", &jumps) || np_speed(r) > share("healthy", &np_speed),
            ),
            "pinion40" => larger(np_speed(r), share("wheel40", &np_speed)),
            _ => verdict(r.speed.chaotic_share > 0.0 && r.speed.jumps.len() >= 2),
        };
        let _ = writeln!(
            md,
            "| {} | {} | non-periodic {} (chaotic {}), period-1 {}, longest period {}; jumps at {}; \
hysteresis at {}; non-periodic at {} | {} |",
            r.scenario.label(),
            claims(&r.scenario)[1],
            pct(r.speed.non_periodic_share),
            pct(r.speed.chaotic_share),
            pct(r.speed.period1_share),
            r.speed.max_period.map_or("—".into(), |p| p.to_string()),
            list(&r.speed.jumps, 1.0, "rpm"),
            list(&r.speed.hysteresis, 1.0, "rpm"),
            intervals(&r.speed.non_periodic_intervals, 1.0, "rpm"),
            ok
        );
    }
    let _ = writeln!(md, "\n## Figures\n");
    let window = window_rpm.map_or(String::new(), |rpm| format!("_at_{rpm:.0}rpm"));
    for r in reports {
        let n = r.scenario.name;
        let _ = writeln!(
            md,
            "- {}: ![overview]({n}/overview.png) ![backlash](bifurcation_backlash_m_{n}.png) \
![speed](bifurcation_pinion_rpm_{n}.png)",
            r.scenario.label()
        );
        if !window.is_empty() {
            let _ = writeln!(
                md,
                "  ![backlash in the window](bifurcation_backlash_m{window}_{n}.png)"
            );
        }
    }
    let _ = writeln!(
        md,
        "\nThe verdicts are computed, not written by hand: Table 2 compares the non-periodic \
shares between scenarios as the article's sentences do (\"expands\", \"more dramatic\", \
\"dominates\" = at least 80 %); Table 3 counts jumps (neighbouring values whose DTE span differs \
by 30 % or more) and chaotic values; Table 4 compares the regime at the operating point."
    );
    md
}

fn table2(
    md: &mut String,
    reports: &[ScenarioReport],
    pick: &dyn Fn(&ScenarioReport) -> &SweepFindings,
) {
    let _ = writeln!(
        md,
        "| scenario | article | geartwin | verdict |\n|---|---|---|---|"
    );
    let np = |r: &ScenarioReport| pick(r).non_periodic_share;
    let of = |name: &str| {
        reports
            .iter()
            .find(|r| r.scenario.name == name)
            .map_or(0.0, np)
    };
    for r in reports {
        let f = pick(r);
        let ok = match r.scenario.name {
            "healthy" => verdict(f.period1_share >= 0.5 && np(r) < 0.5),
            "wheel40" => larger(np(r), of("healthy")),
            "wheel60" => larger(np(r), of("wheel40")),
            "pinion40" => larger(np(r), of("wheel40")),
            _ => verdict(np(r) >= 0.8),
        };
        let _ = writeln!(
            md,
            "| {} | {} | non-periodic {} (chaotic {}), period-1 {}; non-periodic at {} | {} |",
            r.scenario.label(),
            claims(&r.scenario)[0],
            pct(np(r)),
            pct(f.chaotic_share),
            pct(f.period1_share),
            intervals(&f.non_periodic_intervals, 1e6, "µm"),
            ok
        );
    }
}

fn table4(md: &mut String, reports: &[ScenarioReport]) {
    let _ = writeln!(
        md,
        "## Table 4: the operating point, 1015 rpm and b = 0.05 mm\n"
    );
    let _ = writeln!(
        md,
        "| scenario | article | geartwin | verdict |\n|---|---|---|---|"
    );
    for r in reports.iter().filter(|r| r.scenario.name != "wheel60") {
        let op = &r.operating_point;
        let ok = match r.scenario.name {
            "healthy" => op.regime == "period-1" && op.forcing_distinct_points == 1,
            "wheel40" | "pinion40" => op.regime == "quasi-periodic",
            _ => op.regime == "chaotic",
        };
        let _ = writeln!(
            md,
            "| {} | {} | {}; λ1 = {} 1/s; K = {}; forcing section {} point(s), mesh section {} \
points; broadband energy {:.2e} of the AC spectrum; DTE span {:.2} µm | {} |",
            r.scenario.label(),
            claims(&r.scenario)[2],
            op.regime,
            op.lyapunov_per_s
                .map_or("n/a".into(), |l| format!("{l:.1}")),
            op.zero_one_k.map_or("n/a".into(), |k| format!("{k:.2}")),
            op.forcing_distinct_points,
            op.mesh_distinct_points,
            op.broadband_energy_fraction,
            op.dte_span_m * 1e6,
            verdict(ok)
        );
    }
}
