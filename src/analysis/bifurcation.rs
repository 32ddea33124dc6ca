//! Bifurcation sweeps over backlash, pinion speed or defect severity, with continuation.
//!
//! Each value starts from the state the previous value ended in (continuation), so jumps and
//! coexisting attractors show when the sweep runs up and down. The work is split into independent
//! tasks for rayon: each direction, and within a direction contiguous chunks of the value list
//! when threads outnumber directions; each chunk starts from the model's initial state at its
//! first value, and continues from there.

use rayon::prelude::*;
use serde::Serialize;
use std::fmt;

use super::regime::Regime;
use super::simulation::{simulate, RunPlan};
use crate::model::{Config, ConfigError, GearModel, State};

/// The swept parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum SweepParam {
    /// Half gap b (m): `mesh.backlash_m`.
    BacklashM,
    /// Pinion speed (rpm): `operating.pinion_rpm`.
    PinionRpm,
    /// Defect severity S: `defect.severity` (the defect gear comes from the configuration).
    Severity,
}

impl SweepParam {
    /// Command-line names.
    pub const NAMES: [&'static str; 3] = ["backlash_m", "pinion_rpm", "severity"];

    /// Parses a command-line name.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "backlash_m" => Some(SweepParam::BacklashM),
            "pinion_rpm" => Some(SweepParam::PinionRpm),
            "severity" => Some(SweepParam::Severity),
            _ => None,
        }
    }

    /// The configuration key it sets.
    pub fn key(&self) -> &'static str {
        match self {
            SweepParam::BacklashM => "mesh.backlash_m",
            SweepParam::PinionRpm => "operating.pinion_rpm",
            SweepParam::Severity => "defect.severity",
        }
    }

    /// Axis label with unit.
    pub fn label(&self) -> (&'static str, &'static str) {
        match self {
            SweepParam::BacklashM => ("Backlash b", "m"),
            SweepParam::PinionRpm => ("Pinion speed", "rpm"),
            SweepParam::Severity => ("Defect severity S", ""),
        }
    }
}

impl fmt::Display for SweepParam {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SweepParam::BacklashM => "backlash_m",
            SweepParam::PinionRpm => "pinion_rpm",
            SweepParam::Severity => "severity",
        })
    }
}

/// Which way the sweep runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// From `from` to `to`.
    Up,
    /// From `to` to `from`.
    Down,
}

impl fmt::Display for Direction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Direction::Up => "up",
            Direction::Down => "down",
        })
    }
}

/// A sweep request.
#[derive(Debug, Clone)]
pub struct SweepSpec {
    /// Swept parameter.
    pub param: SweepParam,
    /// The values in increasing ("up") order.
    pub values: Vec<f64>,
    /// Directions to run.
    pub directions: Vec<Direction>,
    /// Forcing periods recorded per value.
    pub forcing_periods: u64,
    /// Compute λ1 per value.
    pub lyapunov: bool,
}

/// `steps` evenly spaced values from `from` to `to` (both included).
pub fn linear_values(from: f64, to: f64, steps: usize) -> Vec<f64> {
    if steps <= 1 {
        return vec![from];
    }
    (0..steps)
        .map(|i| from + (to - from) * i as f64 / (steps - 1) as f64)
        .collect()
}

/// The steady state at one value of one direction.
#[derive(Debug, Clone, Serialize)]
pub struct SweepPoint {
    /// Parameter value.
    pub value: f64,
    /// Direction of the run that reached it.
    pub direction: Direction,
    /// Forcing-section points (P, P′).
    pub section: Vec<(f64, f64)>,
    /// Regime.
    pub regime: Regime,
    /// λ1 (1/s), if computed.
    pub lyapunov_per_s: Option<f64>,
    /// max P − min P over the record.
    pub dte_span: f64,
    /// Share of the record with |p| ≤ b.
    pub contact_loss_fraction: f64,
}

/// Runs the sweep; `progress` is called once per finished value (from any thread).
pub fn sweep(
    base: &Config,
    spec: &SweepSpec,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<SweepPoint>, ConfigError> {
    let values = &spec.values;
    if values.is_empty() {
        return Ok(Vec::new());
    }
    // Fail early, on this thread, for a value the model cannot take.
    for &v in [values.first(), values.last()].into_iter().flatten() {
        GearModel::new(&configure(base, spec.param, v)?)?;
    }
    let threads = rayon::current_num_threads().max(1);
    let chunks_per_direction = (threads / spec.directions.len().max(1)).max(1);
    let chunk_len = values.len().div_ceil(chunks_per_direction);
    let tasks: Vec<(Direction, Vec<f64>)> = spec
        .directions
        .iter()
        .flat_map(|&dir| {
            let mut ordered = values.to_vec();
            if dir == Direction::Down {
                ordered.reverse();
            }
            ordered
                .chunks(chunk_len.max(1))
                .map(|c| (dir, c.to_vec()))
                .collect::<Vec<_>>()
        })
        .collect();
    let results: Result<Vec<Vec<SweepPoint>>, ConfigError> = tasks
        .par_iter()
        .map(|(dir, chunk)| run_branch(base, spec, *dir, chunk, progress))
        .collect();
    let mut points: Vec<SweepPoint> = results?.into_iter().flatten().collect();
    points.sort_by(|a, b| {
        (a.direction as u8)
            .cmp(&(b.direction as u8))
            .then(a.value.total_cmp(&b.value))
    });
    Ok(points)
}

/// One continuation branch: each value starts from the last state of the previous one.
fn run_branch(
    base: &Config,
    spec: &SweepSpec,
    direction: Direction,
    values: &[f64],
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<SweepPoint>, ConfigError> {
    let mut start: Option<(State, u64)> = None;
    let mut out = Vec::with_capacity(values.len());
    for &value in values {
        let model = GearModel::new(&configure(base, spec.param, value)?)?;
        let mut plan = RunPlan::for_sweep(&model, spec.forcing_periods);
        plan.lyapunov = spec.lyapunov;
        // Runs end on a forcing-section boundary (whole forcing periods after a whole number of
        // mesh periods), so the next value's sections stay phase-locked to t = 0.
        let sim = simulate(&model, &plan, start);
        let (span, _) = sim.span();
        out.push(SweepPoint {
            value,
            direction,
            section: sim.forcing_section.iter().map(|p| p.xy()).collect(),
            regime: sim.regime(&model),
            lyapunov_per_s: sim.lyapunov_per_s(&model),
            dte_span: span,
            contact_loss_fraction: sim.stats.contact_loss_fraction,
        });
        start = Some((sim.final_state, sim.final_step));
        progress();
    }
    Ok(out)
}

/// The base configuration with the swept key set to `value`.
pub fn configure(base: &Config, param: SweepParam, value: f64) -> Result<Config, ConfigError> {
    base.with_override(&format!("{}={value:e}", param.key()))
}

/// Share of the swept values whose regime is not periodic, per direction.
pub fn non_periodic_share(points: &[SweepPoint], direction: Direction) -> f64 {
    let of_dir: Vec<&SweepPoint> = points.iter().filter(|p| p.direction == direction).collect();
    if of_dir.is_empty() {
        return 0.0;
    }
    of_dir.iter().filter(|p| p.regime.is_non_periodic()).count() as f64 / of_dir.len() as f64
}
