//! One run of the model: discard the transient, record the steady state, and reduce it to sections,
//! statistics, the largest Lyapunov exponent and a regime.

use serde::Serialize;

use super::lyapunov::LyapunovAccumulator;
use super::poincare::{on_section, SectionPoint};
use super::regime::{classify, Regime};
use super::zero_one::zero_one_test;
use crate::model::{GearModel, Observation, State, STATE_LEN};

/// Mesh periods over which the tangent vector settles onto its most expanding direction before
/// the Lyapunov average starts.
const LYAPUNOV_SETTLE_MESH_PERIODS: u64 = 100;

/// How long to run and what to keep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunPlan {
    /// Steps discarded before recording.
    pub transient_steps: u64,
    /// Steps recorded.
    pub record_steps: u64,
    /// Keep every n-th recorded step in the time series (1 = all).
    pub decimate: u64,
    /// Keep a time series at all.
    pub keep_timeseries: bool,
    /// Integrate the tangent system for λ1.
    pub lyapunov: bool,
}

impl RunPlan {
    /// The configuration's `[sim]` window, the record rounded up to whole forcing periods (at
    /// least three, so a regime can be told). The defaults (400 mesh periods, forcing period of
    /// one wheel revolution = 100 mesh periods) are kept as they are.
    pub fn from_model(model: &GearModel) -> Self {
        let spm = model.steps_per_mesh();
        let sim = &model.config.sim;
        RunPlan {
            transient_steps: u64::from(sim.transient_mesh_periods) * spm,
            record_steps: whole_forcing_periods(model, u64::from(sim.record_mesh_periods) * spm, 3),
            decimate: 1,
            keep_timeseries: true,
            lyapunov: true,
        }
    }

    /// A plan recording `forcing_periods` forcing periods after the configured transient, without
    /// time series (for sweeps).
    pub fn for_sweep(model: &GearModel, forcing_periods: u64) -> Self {
        RunPlan {
            record_steps: forcing_periods.max(1) * model.steps_per_forcing_period(),
            keep_timeseries: false,
            ..RunPlan::from_model(model)
        }
    }
}

fn whole_forcing_periods(model: &GearModel, steps: u64, at_least: u64) -> u64 {
    let per = model.steps_per_forcing_period();
    steps.div_ceil(per).max(at_least) * per
}

/// The recorded window in SI units, one row per kept step.
#[derive(Debug, Clone, Default)]
pub struct TimeSeries {
    /// Time (s).
    pub t_s: Vec<f64>,
    /// DTE p (m).
    pub dte_m: Vec<f64>,
    /// ṗ (m/s).
    pub dte_vel_mps: Vec<f64>,
    /// Mesh force F (N).
    pub mesh_force_n: Vec<f64>,
    /// Accelerations (m/s²): wheel x, y, z, pinion x, y, z.
    pub acceleration_mps2: [Vec<f64>; 6],
    /// Measured transmission error r_b1 θ1 − r_b2 θ2 (m).
    pub transmission_error_m: Vec<f64>,
}

/// Statistics of the DTE over the recorded window, dimensionless (P = p / b_c).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DteStats {
    /// min P.
    pub min: f64,
    /// max P.
    pub max: f64,
    /// mean P.
    pub mean: f64,
    /// RMS of P about its mean.
    pub rms: f64,
    /// min P′.
    pub rate_min: f64,
    /// max P′.
    pub rate_max: f64,
    /// Share of recorded steps with |p| ≤ b.
    pub contact_loss_fraction: f64,
    /// Share of recorded steps with p < −b.
    pub backside_contact_fraction: f64,
}

#[derive(Debug, Clone, Copy)]
struct StatsAccumulator {
    count: u64,
    mean: f64,
    m2: f64,
    min: f64,
    max: f64,
    rate_min: f64,
    rate_max: f64,
    separated: u64,
    backside: u64,
}

impl StatsAccumulator {
    fn new() -> Self {
        StatsAccumulator {
            count: 0,
            mean: 0.0,
            m2: 0.0,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            rate_min: f64::INFINITY,
            rate_max: f64::NEG_INFINITY,
            separated: 0,
            backside: 0,
        }
    }

    /// Welford's update: the variance stays exact when the mean is large against the spread.
    #[inline]
    fn add(&mut self, p: f64, rate: f64, backlash: f64) {
        self.count += 1;
        let delta = p - self.mean;
        self.mean += delta / self.count as f64;
        self.m2 += delta * (p - self.mean);
        self.min = self.min.min(p);
        self.max = self.max.max(p);
        self.rate_min = self.rate_min.min(rate);
        self.rate_max = self.rate_max.max(rate);
        if p < -backlash {
            self.backside += 1;
        } else if p <= backlash {
            self.separated += 1;
        }
    }

    fn finish(&self) -> DteStats {
        let n = self.count.max(1) as f64;
        DteStats {
            min: self.min,
            max: self.max,
            mean: self.mean,
            rms: (self.m2 / n).sqrt(),
            rate_min: self.rate_min,
            rate_max: self.rate_max,
            contact_loss_fraction: self.separated as f64 / n,
            backside_contact_fraction: self.backside as f64 / n,
        }
    }
}

/// Everything one run produces.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// Mesh-section points of the recorded window.
    pub mesh_section: Vec<SectionPoint>,
    /// Forcing-section points of the recorded window.
    pub forcing_section: Vec<SectionPoint>,
    /// DTE statistics (dimensionless).
    pub stats: DteStats,
    /// λ1 per unit τ = ω_n t, if computed.
    pub lyapunov_per_tau: Option<f64>,
    /// The recorded window, if kept.
    pub timeseries: Option<TimeSeries>,
    /// Full-resolution DTE of the recorded window (m), for spectra, if a time series was kept.
    pub dte_full_m: Vec<f64>,
    /// The state after the last step.
    pub final_state: State,
    /// The step index after the last step.
    pub final_step: u64,
}

impl Simulation {
    /// (span of P, span of P′) over the recorded window.
    pub fn span(&self) -> (f64, f64) {
        (
            self.stats.max - self.stats.min,
            self.stats.rate_max - self.stats.rate_min,
        )
    }

    /// The regime from the forcing section and λ1.
    pub fn regime(&self, model: &GearModel) -> Regime {
        let points: Vec<(f64, f64)> = self.forcing_section.iter().map(|p| p.xy()).collect();
        classify(
            &points,
            self.span(),
            self.lyapunov_per_forcing_period(model),
        )
    }

    /// λ1 in 1/s.
    pub fn lyapunov_per_s(&self, model: &GearModel) -> Option<f64> {
        self.lyapunov_per_tau
            .map(|l| l * model.derived.natural_rad_s)
    }

    /// λ1 per forcing period.
    pub fn lyapunov_per_forcing_period(&self, model: &GearModel) -> Option<f64> {
        let tf = model.steps_per_forcing_period() as f64 * model.derived.step_s;
        self.lyapunov_per_s(model).map(|l| l * tf)
    }

    /// The 0-1 test K on the mesh-section DTE samples (never on the oversampled flow).
    pub fn zero_one_k(&self) -> Option<f64> {
        let samples: Vec<f64> = self.mesh_section.iter().map(|p| p.p).collect();
        zero_one_test(&samples).ok()
    }
}

/// Runs the model from its initial state (or from `start` = (state, step), for continuation).
pub fn simulate(model: &GearModel, plan: &RunPlan, start: Option<(State, u64)>) -> Simulation {
    let (mut x, first_step) = start.unwrap_or((model.initial_state(), 0));
    let mut clock = model.clock_at_step(first_step);
    let record_from = first_step + plan.transient_steps;
    let end = record_from + plan.record_steps;
    let settle = (LYAPUNOV_SETTLE_MESH_PERIODS * model.steps_per_mesh()).min(plan.transient_steps);
    let tangent_from = record_from - settle;

    let mut recorder = Recorder::new(model, plan);
    for _ in first_step..tangent_from {
        model.step(&mut x, &mut clock);
    }
    let lyapunov_per_tau = if plan.lyapunov {
        let mut tangent = [unit_tangent()];
        let mut acc = LyapunovAccumulator::new();
        let spm = model.steps_per_mesh();
        for n in tangent_from..end {
            let obs = model.step_with_tangents(&mut x, &mut tangent, &mut clock);
            if n >= record_from {
                recorder.record(model, n, &obs);
            }
            if (n + 1 - tangent_from) % spm == 0 {
                let growth = renormalise(&mut tangent[0]);
                if n >= record_from {
                    acc.add(growth, spm as f64 * model.derived.step_tau);
                }
            }
        }
        Some(acc.exponent())
    } else {
        for n in tangent_from..end {
            let obs = model.step(&mut x, &mut clock);
            if n >= record_from {
                recorder.record(model, n, &obs);
            }
        }
        None
    };
    recorder.finish(x, end, lyapunov_per_tau)
}

fn unit_tangent() -> State {
    let v = 1.0 / (STATE_LEN as f64).sqrt();
    [v; STATE_LEN]
}

/// Scales v to unit length and returns ln of its length before.
fn renormalise(v: &mut State) -> f64 {
    let norm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
    v.iter_mut().for_each(|a| *a /= norm);
    norm.ln()
}

/// Collects sections, statistics and (optionally) the time series of the recorded window.
struct Recorder {
    mesh_steps: u64,
    forcing_steps: u64,
    decimate: u64,
    backlash: f64,
    stats: StatsAccumulator,
    mesh_section: Vec<SectionPoint>,
    forcing_section: Vec<SectionPoint>,
    timeseries: Option<TimeSeries>,
    dte_full_m: Vec<f64>,
}

impl Recorder {
    fn new(model: &GearModel, plan: &RunPlan) -> Self {
        let rows = if plan.keep_timeseries {
            (plan.record_steps / plan.decimate.max(1)) as usize + 1
        } else {
            0
        };
        let mut ts = TimeSeries::default();
        if plan.keep_timeseries {
            for v in [
                &mut ts.t_s,
                &mut ts.dte_m,
                &mut ts.dte_vel_mps,
                &mut ts.mesh_force_n,
                &mut ts.transmission_error_m,
            ] {
                v.reserve_exact(rows);
            }
            ts.acceleration_mps2
                .iter_mut()
                .for_each(|v| v.reserve_exact(rows));
        }
        Recorder {
            mesh_steps: model.steps_per_mesh(),
            forcing_steps: model.steps_per_forcing_period(),
            decimate: plan.decimate.max(1),
            backlash: model.derived.backlash_dimensionless,
            stats: StatsAccumulator::new(),
            mesh_section: Vec::new(),
            forcing_section: Vec::new(),
            timeseries: plan.keep_timeseries.then_some(ts),
            dte_full_m: Vec::with_capacity(if plan.keep_timeseries {
                plan.record_steps as usize
            } else {
                0
            }),
        }
    }

    #[inline]
    fn record(&mut self, model: &GearModel, step: u64, obs: &Observation) {
        let m = &obs.mesh;
        self.stats.add(m.dte, m.dte_rate, self.backlash);
        let on_mesh = on_section(step, self.mesh_steps);
        let on_forcing = on_section(step, self.forcing_steps);
        if on_mesh || on_forcing {
            let si = model.to_si(obs);
            let point = SectionPoint {
                step,
                t_s: model.time_s(step),
                dte_m: si.dte_m,
                dte_vel_mps: si.dte_rate_mps,
                p: m.dte,
                p_prime: m.dte_rate,
            };
            if on_mesh {
                self.mesh_section.push(point);
            }
            if on_forcing {
                self.forcing_section.push(point);
            }
        }
        if let Some(ts) = self.timeseries.as_mut() {
            let si = model.to_si(obs);
            self.dte_full_m.push(si.dte_m);
            if step % self.decimate == 0 {
                ts.t_s.push(model.time_s(step));
                ts.dte_m.push(si.dte_m);
                ts.dte_vel_mps.push(si.dte_rate_mps);
                ts.mesh_force_n.push(si.mesh_force_n);
                ts.transmission_error_m.push(si.transmission_error_m);
                for (col, a) in ts.acceleration_mps2.iter_mut().zip(si.acceleration_mps2) {
                    col.push(a);
                }
            }
        }
    }

    fn finish(
        self,
        final_state: State,
        final_step: u64,
        lyapunov_per_tau: Option<f64>,
    ) -> Simulation {
        Simulation {
            mesh_section: self.mesh_section,
            forcing_section: self.forcing_section,
            stats: self.stats.finish(),
            lyapunov_per_tau,
            timeseries: self.timeseries,
            dte_full_m: self.dte_full_m,
            final_state,
            final_step,
        }
    }
}
