//! The article's scenarios and the statements of its Tables 2–4, with the measurements that test
//! them: shares of non-periodic motion over the sweeps, jumps, and the operating-point features.

use serde::Serialize;

use super::bifurcation::{Direction, SweepPoint};
use super::clusters::{cluster_points, ClusterOptions};
use super::simulation::Simulation;
use super::spectrum::AmplitudeSpectrum;
use crate::model::{Config, ConfigError, DefectGear, GearModel};

/// One of the article's defect scenarios.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Scenario {
    /// Short name, also used for file names.
    pub name: &'static str,
    /// Defect location.
    pub gear: DefectGear,
    /// Severity S (fraction).
    pub severity: f64,
}

impl Scenario {
    /// The base configuration with this scenario's defect.
    pub fn configure(&self, base: &Config) -> Result<Config, ConfigError> {
        base.with_overrides(&[
            format!("defect.gear={}", self.gear.as_str()),
            format!("defect.severity={}", self.severity),
        ])
    }

    /// "healthy", "wheel S = 40 %", …
    pub fn label(&self) -> String {
        match self.gear {
            DefectGear::None => "healthy".into(),
            g => format!("{} S = {:.0} %", g.as_str(), self.severity * 100.0),
        }
    }
}

/// The five scenarios of Tables 2–4.
pub const SCENARIOS: [Scenario; 5] = [
    Scenario {
        name: "healthy",
        gear: DefectGear::None,
        severity: 0.0,
    },
    Scenario {
        name: "wheel40",
        gear: DefectGear::Wheel,
        severity: 0.4,
    },
    Scenario {
        name: "wheel60",
        gear: DefectGear::Wheel,
        severity: 0.6,
    },
    Scenario {
        name: "pinion40",
        gear: DefectGear::Pinion,
        severity: 0.4,
    },
    Scenario {
        name: "pinion60",
        gear: DefectGear::Pinion,
        severity: 0.6,
    },
];

/// The article's words for a scenario in each table.
pub fn claims(scenario: &Scenario) -> [&'static str; 3] {
    match (scenario.gear, (scenario.severity * 100.0).round() as u32) {
        (DefectGear::None, _) => [
            "Primarily periodic-1 motion; multi-periodic or chaotic only in specific backlash ranges.",
            "Smooth period-1 over most speeds; isolated jumps and period-doubling at critical speeds.",
            "Closed orbit, a single Poincaré point, discrete mesh harmonics: stable period-1.",
        ],
        (DefectGear::Wheel, 40) => [
            "Backlash range of quasi-periodic and chaotic motion expands noticeably.",
            "Introduces or amplifies jumps at low and high speeds, each with a bifurcation.",
            "Orbit thickens, small clustered point cloud, more sidebands: weakly modulated or quasi-periodic.",
        ],
        (DefectGear::Wheel, _) => [
            "Further expansion of non-periodic regimes.",
            "Introduces or amplifies jumps at low and high speeds, each with a bifurcation.",
            "(not in Table 4)",
        ],
        (DefectGear::Pinion, 40) => [
            "More dramatic than the wheel defect; more complex at lower backlash.",
            "Even more profound impact than the wheel defect.",
            "Multi-loop orbit, a distorted closed curve, broadband between peaks: quasi-periodic.",
        ],
        (DefectGear::Pinion, _) => [
            "Quasi-periodic and chaotic motion dominate almost the entire backlash range.",
            "Multiple jumps and period-doubling cascades to chaos in several speed ranges.",
            "Space-filling orbit, fractal point cloud, continuous broadband spectrum: chaos.",
        ],
    }
}

/// What one sweep shows for one scenario.
#[derive(Debug, Clone, Serialize)]
pub struct SweepFindings {
    /// Share of (value, direction) pairs that are not periodic.
    pub non_periodic_share: f64,
    /// Share that is chaotic.
    pub chaotic_share: f64,
    /// Share that is period-1.
    pub period1_share: f64,
    /// Values where the DTE span changes by more than [`JUMP_RATIO`] between neighbours.
    pub jumps: Vec<f64>,
    /// Values where the up and down sweeps end on different attractors.
    pub hysteresis: Vec<f64>,
    /// Non-periodic values as contiguous intervals (from, to).
    pub non_periodic_intervals: Vec<(f64, f64)>,
    /// Largest period seen.
    pub max_period: Option<u32>,
}

/// A jump: the DTE span of neighbouring values differs by this factor or more.
pub const JUMP_RATIO: f64 = 1.3;

/// Reduces a sweep to the quantities the article's tables speak of.
pub fn sweep_findings(points: &[SweepPoint]) -> SweepFindings {
    let n = points.len().max(1) as f64;
    let count = |f: &dyn Fn(&SweepPoint) -> bool| points.iter().filter(|p| f(p)).count() as f64 / n;
    let mut jumps = Vec::new();
    for dir in [Direction::Up, Direction::Down] {
        let branch: Vec<&SweepPoint> = points.iter().filter(|p| p.direction == dir).collect();
        for w in branch.windows(2) {
            let (a, b) = (w[0].dte_span.max(1e-12), w[1].dte_span.max(1e-12));
            if a.max(b) / a.min(b) >= JUMP_RATIO {
                jumps.push(0.5 * (w[0].value + w[1].value));
            }
        }
    }
    jumps.sort_by(f64::total_cmp);
    jumps.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    SweepFindings {
        non_periodic_share: count(&|p| p.regime.is_non_periodic()),
        chaotic_share: count(&|p| p.regime == super::Regime::Chaotic),
        period1_share: count(&|p| p.regime.period() == Some(1)),
        jumps,
        hysteresis: hysteresis_values(points),
        non_periodic_intervals: intervals(points),
        max_period: points.iter().filter_map(|p| p.regime.period()).max(),
    }
}

fn hysteresis_values(points: &[SweepPoint]) -> Vec<f64> {
    let up: Vec<&SweepPoint> = points
        .iter()
        .filter(|p| p.direction == Direction::Up)
        .collect();
    let down: Vec<&SweepPoint> = points
        .iter()
        .filter(|p| p.direction == Direction::Down)
        .collect();
    up.iter()
        .filter_map(|u| {
            let d = down
                .iter()
                .find(|d| (d.value - u.value).abs() <= 1e-12 * u.value.abs().max(1.0))?;
            let differ = u.regime != d.regime
                || (u.dte_span - d.dte_span).abs() > 0.05 * u.dte_span.max(d.dte_span);
            differ.then_some(u.value)
        })
        .collect()
}

fn intervals(points: &[SweepPoint]) -> Vec<(f64, f64)> {
    let mut values: Vec<(f64, bool)> = Vec::new();
    for p in points {
        match values.iter_mut().find(|(v, _)| *v == p.value) {
            Some(entry) => entry.1 |= p.regime.is_non_periodic(),
            None => values.push((p.value, p.regime.is_non_periodic())),
        }
    }
    values.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut open: Option<(f64, f64)> = None;
    for (v, non_periodic) in values {
        match (non_periodic, open) {
            (true, None) => open = Some((v, v)),
            (true, Some((a, _))) => open = Some((a, v)),
            (false, Some(iv)) => {
                out.push(iv);
                open = None;
            }
            (false, None) => {}
        }
    }
    out.extend(open);
    out
}

/// The Table 4 features at the operating point.
#[derive(Debug, Clone, Serialize)]
pub struct OperatingPointFindings {
    /// Regime.
    pub regime: String,
    /// λ1 (1/s).
    pub lyapunov_per_s: Option<f64>,
    /// 0-1 test K on the mesh section.
    pub zero_one_k: Option<f64>,
    /// Distinct forcing-section points (1 for period-1).
    pub forcing_distinct_points: usize,
    /// Distinct mesh-section points.
    pub mesh_distinct_points: usize,
    /// Share of the DTE spectrum's energy (AC part) away from the harmonics of the forcing
    /// frequency: ≈ 0 for periodic motion, large for broadband (chaotic) motion.
    pub broadband_energy_fraction: f64,
    /// DTE span (m).
    pub dte_span_m: f64,
}

/// Measures the operating-point features of one run.
pub fn operating_point_findings(
    model: &GearModel,
    sim: &Simulation,
    spectrum: &AmplitudeSpectrum,
) -> OperatingPointFindings {
    let distinct = |pts: &[super::SectionPoint]| {
        let xy: Vec<[f64; 2]> = pts.iter().map(|p| [p.p, p.p_prime]).collect();
        cluster_points(
            &xy,
            &ClusterOptions {
                rel_tol: 1e-4,
                abs_tol: 1e-9,
            },
        )
        .map(|r| r.distinct_points)
        .unwrap_or(0)
    };
    let forcing_hz = 1.0 / (model.steps_per_forcing_period() as f64 * model.derived.step_s);
    OperatingPointFindings {
        regime: sim.regime(model).to_string(),
        lyapunov_per_s: sim.lyapunov_per_s(model).filter(|l| l.is_finite()),
        zero_one_k: sim.zero_one_k(),
        forcing_distinct_points: distinct(&sim.forcing_section),
        mesh_distinct_points: distinct(&sim.mesh_section),
        broadband_energy_fraction: off_comb_energy_fraction(spectrum, forcing_hz),
        dte_span_m: (sim.stats.max - sim.stats.min) * model.config.sim.characteristic_length_m,
    }
}

/// Share of Σ A² (DC excluded) in bins further than two bins from every multiple of `f0`.
pub fn off_comb_energy_fraction(spectrum: &AmplitudeSpectrum, f0: f64) -> f64 {
    let df = spectrum.bin_width();
    let (mut total, mut off) = (0.0, 0.0);
    for (f, a) in spectrum
        .frequencies()
        .iter()
        .zip(&spectrum.amplitudes)
        .skip(1)
    {
        let e = a * a;
        total += e;
        let nearest = (f / f0).round() * f0;
        if (f - nearest).abs() > 2.5 * df {
            off += e;
        }
    }
    if total > 0.0 {
        off / total
    } else {
        0.0
    }
}
