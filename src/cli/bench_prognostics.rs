//! `geartwin bench --prognostics`: Saxena et al.'s metrics of the node's prognosis stage on
//! simulated run-to-failure streams: several growth laws from S = 0.05 to beyond 0.7 within
//! 600 s (the frame of issue 35's check), seen every 5 s through Gaussian estimation noise of
//! the size the twin's severity estimate has on the rig, alerted as the node alerts (3 of 5
//! windows at or above 0.2).

use std::time::Instant;

use anyhow::Result;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use serde::Serialize;

use geartwin::diagnostics::prognosis::PrognosisConfig;
use geartwin::diagnostics::prognostic_metrics::{evaluate, PrognosticMetrics, RulPrediction};
use geartwin::diagnostics::signatures::DefectEstimate;
use geartwin::model::DefectGear;
use geartwin::twin::prognostics::{Prognostics, WindowTimes};

/// The window hop of the streams (s), as `twin --hop-s 5`.
const HOP_S: f64 = 5.0;
/// The standard deviation of the severity estimate (the twin on the rig at 20 dB: residuals
/// of 0.005–0.008 against the profile; README).
const NOISE_SIGMA: f64 = 0.007;
/// The band half-width the estimates carry (±2σ).
const BAND_HALF: f64 = 0.01;
/// Noise seeds per law.
const SEEDS: u64 = 20;

/// A growth law: its name and S(t).
struct Law {
    name: &'static str,
    severity: fn(f64) -> f64,
}

const LAWS: [Law; 7] = [
    Law {
        name: "linear",
        severity: |t| 0.05 + 0.65 * t / 550.0,
    },
    Law {
        name: "exponential",
        severity: |t| 0.05 * (t / 208.4).exp(),
    },
    Law {
        name: "Paris m = 2.5",
        severity: |t| {
            let base: f64 = 0.05f64.powf(-1.5) - 1.5 * 0.0962 * t;
            if base > 0.0 {
                base.powf(-1.0 / 1.5)
            } else {
                f64::INFINITY
            }
        },
    },
    Law {
        name: "quadratic",
        severity: |t| 0.05 + 2.149e-6 * t * t,
    },
    Law {
        name: "cubic",
        severity: |t| 0.05 + 3.906e-9 * t * t * t,
    },
    Law {
        name: "logistic",
        severity: |t| 0.9 / (1.0 + 17.0 * (-t / 110.0).exp()),
    },
    Law {
        name: "two rates",
        severity: |t| {
            if t < 300.0 {
                0.05 + 0.0004 * t
            } else {
                0.17 + 0.002 * (t - 300.0)
            }
        },
    },
];

/// One law's figures over the seeds.
#[derive(Debug, Serialize)]
pub struct LawFigures {
    /// The law.
    pub law: String,
    /// When it crosses 0.2 (s).
    pub t_alert_s: f64,
    /// When it crosses the failure threshold (s).
    pub t_failure_s: f64,
    /// Runs whose prediction at λ = 0.5 lies within ±20 % of the truth.
    pub alpha_lambda_pass: usize,
    /// Runs whose 90 % interval at λ = 0.5 holds the truth.
    pub interval_holds: usize,
    /// Runs that pass both (issue 35's check).
    pub both: usize,
    /// Runs.
    pub runs: usize,
    /// Median relative accuracy at λ = 0.5.
    pub relative_accuracy_median: f64,
    /// Median prognostic horizon (s; runs without one count as 0).
    pub horizon_median_s: f64,
    /// Median share of the predictions whose interval holds the truth.
    pub coverage_median: f64,
    /// Median cost of one window's update and prognosis after the first alert (µs).
    pub update_median_us: f64,
}

/// When `law` first reaches `level` (bisection; the laws grow).
fn crossing(law: fn(f64) -> f64, level: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 2000.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if law(mid) >= level {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// One run: the stage over the noisy stream until the true failure; the metrics and the
/// update costs (µs).
fn run_one(law: &Law, seed: u64, config: &PrognosisConfig) -> (PrognosticMetrics, Vec<f64>) {
    let t_f = crossing(law.severity, config.failure_threshold);
    let noise = Normal::new(0.0, NOISE_SIGMA).expect("σ > 0");
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut stage = Prognostics::new(config.clone());
    let (mut above, mut predictions, mut costs) = (Vec::new(), Vec::new(), Vec::new());
    let mut start_s = None;
    let mut k = 0u64;
    loop {
        // Window k covers [k·hop, k·hop + 2·hop); its estimate is S at its middle.
        let end_s = k as f64 * HOP_S + 2.0 * HOP_S;
        let mid_s = end_s - HOP_S;
        if end_s >= t_f {
            break;
        }
        let s = ((law.severity)(mid_s) + noise.sample(&mut rng)).max(0.0);
        above.push(s >= 0.2);
        let alerted = above.iter().rev().take(5).filter(|a| **a).count() >= 3;
        let estimate = DefectEstimate {
            location: DefectGear::Pinion,
            severity: s,
            severity_low: s - BAND_HALF,
            severity_high: s + BAND_HALF,
            outside_bank: false,
            distance_chi2: 1.0,
        };
        let times = WindowTimes {
            start_ns: ((end_s - 2.0 * HOP_S) * 1e9) as u64,
            end_ns: (end_s * 1e9) as u64,
        };
        let started = Instant::now();
        let answer = stage.update(times, Some(&estimate), |g| {
            g == DefectGear::Pinion && alerted
        });
        if answer.is_some() {
            costs.push(started.elapsed().as_secs_f64() * 1e6);
        }
        if let Some(p) = answer {
            start_s.get_or_insert(p.alert_since_ns as f64 * 1e-9);
            if let (Some(rul_s), Some(low_s), Some(high_s)) = (p.rul_s, p.rul_low_s, p.rul_high_s) {
                predictions.push(RulPrediction {
                    t_s: end_s,
                    rul_s,
                    low_s,
                    high_s,
                });
            }
        }
        k += 1;
    }
    let start_s = start_s.unwrap_or(t_f);
    (evaluate(&predictions, start_s, t_f, 0.2, 0.5), costs)
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Every law over [`SEEDS`] seeds, in parallel.
pub fn measure() -> Vec<LawFigures> {
    let config = PrognosisConfig::default();
    LAWS.par_iter()
        .map(|law| {
            let runs: Vec<(PrognosticMetrics, Vec<f64>)> = (0..SEEDS)
                .into_par_iter()
                .map(|seed| run_one(law, seed, &config))
                .collect();
            let count =
                |f: &dyn Fn(&PrognosticMetrics) -> bool| runs.iter().filter(|r| f(&r.0)).count();
            LawFigures {
                law: law.name.to_string(),
                t_alert_s: crossing(law.severity, 0.2),
                t_failure_s: crossing(law.severity, config.failure_threshold),
                alpha_lambda_pass: count(&|m| m.alpha_lambda_ok == Some(true)),
                interval_holds: count(&|m| m.interval_holds_at_lambda == Some(true)),
                both: count(&|m| {
                    m.alpha_lambda_ok == Some(true) && m.interval_holds_at_lambda == Some(true)
                }),
                runs: runs.len(),
                relative_accuracy_median: median(
                    runs.iter().filter_map(|r| r.0.relative_accuracy).collect(),
                ),
                horizon_median_s: median(
                    runs.iter().map(|r| r.0.horizon_s.unwrap_or(0.0)).collect(),
                ),
                coverage_median: median(runs.iter().map(|r| r.0.coverage).collect()),
                update_median_us: median(runs.iter().flat_map(|r| r.1.iter().copied()).collect()),
            }
        })
        .collect()
}

/// The table.
pub fn print(figures: &[LawFigures]) {
    println!(
        "prognostics: {SEEDS} noise seeds per law (σ = {NOISE_SIGMA}), windows every {HOP_S} s, failure at S = {}; α = 0.2, λ = 0.5",
        PrognosisConfig::default().failure_threshold
    );
    println!(
        "{:<14} {:>8} {:>8} {:>10} {:>10} {:>8} {:>8} {:>8} {:>9} {:>10}",
        "law",
        "t_0.2 s",
        "t_0.7 s",
        "α–λ pass",
        "in 90 %",
        "both",
        "RA",
        "PH s",
        "coverage",
        "update µs"
    );
    for f in figures {
        println!(
            "{:<14} {:>8.0} {:>8.0} {:>7}/{:<2} {:>7}/{:<2} {:>5}/{:<2} {:>8.2} {:>8.0} {:>8.0}% {:>10.0}",
            f.law,
            f.t_alert_s,
            f.t_failure_s,
            f.alpha_lambda_pass,
            f.runs,
            f.interval_holds,
            f.runs,
            f.both,
            f.runs,
            f.relative_accuracy_median,
            f.horizon_median_s,
            100.0 * f.coverage_median,
            f.update_median_us
        );
    }
}

/// Runs `bench --prognostics`, writing the figures as JSON too when asked.
pub fn run(json: Option<&std::path::Path>) -> Result<()> {
    let figures = measure();
    print(&figures);
    if let Some(path) = json {
        let text = serde_json::to_string_pretty(&serde_json::json!({ "prognostics": figures }))?;
        std::fs::write(path, text + "\n")?;
    }
    Ok(())
}
