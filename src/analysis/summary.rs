//! The reduced result of one run, as `simulate` writes it to `summary.json`.

use serde::Serialize;

use super::simulation::Simulation;
use crate::model::GearModel;

/// SI values and their dimensionless counterparts for one steady-state run.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// "period-N", "quasi-periodic" or "chaotic".
    pub regime: String,
    /// N of a period-N regime, else null.
    pub period: Option<u32>,
    /// Largest Lyapunov exponent λ1 (1/s).
    pub lyapunov_per_s: Option<f64>,
    /// λ1 per forcing period.
    pub lyapunov_per_forcing_period: Option<f64>,
    /// 0-1 test K on the mesh-section DTE samples.
    pub zero_one_k: Option<f64>,
    /// min p over the record (m).
    pub dte_min_m: f64,
    /// max p (m).
    pub dte_max_m: f64,
    /// mean p (m).
    pub dte_mean_m: f64,
    /// RMS of p about its mean (m).
    pub dte_rms_m: f64,
    /// Share of recorded steps with |p| ≤ b.
    pub contact_loss_fraction: f64,
    /// Share of recorded steps with p < −b.
    pub backside_contact_fraction: f64,
    /// Mesh frequency (Hz).
    pub mesh_frequency_hz: f64,
    /// Pinion rotation frequency (Hz).
    pub pinion_hz: f64,
    /// Wheel rotation frequency (Hz).
    pub wheel_hz: f64,
    /// Forcing period T_f (s).
    pub forcing_period_s: f64,
    /// Mesh periods per forcing period.
    pub forcing_mesh_periods: u32,
    /// Ω_e = ω_e / ω_n.
    pub omega_e: f64,
    /// D = b / b_c.
    pub backlash_dimensionless: f64,
    /// min, max, mean and RMS of P = p / b_c.
    pub dte_dimensionless: DimensionlessDte,
    /// Points on each section in the record.
    pub mesh_section_points: usize,
    /// Points on the forcing section.
    pub forcing_section_points: usize,
    /// Recorded window: first and last time (s).
    pub record_t_s: (f64, f64),
    /// RK4 steps per mesh period.
    pub steps_per_mesh: u64,
    /// Configuration hash (FNV-1a of its TOML).
    pub config_hash: String,
    /// geartwin version.
    pub software_version: &'static str,
}

/// The DTE statistics in P = p / b_c and P′ = ṗ / (b_c ω_n).
#[derive(Debug, Clone, Copy, Serialize)]
#[allow(non_snake_case)]
pub struct DimensionlessDte {
    /// min P.
    pub P_min: f64,
    /// max P.
    pub P_max: f64,
    /// mean P.
    pub P_mean: f64,
    /// RMS of P about its mean.
    pub P_rms: f64,
    /// min P′.
    pub P_prime_min: f64,
    /// max P′.
    pub P_prime_max: f64,
}

impl Summary {
    /// Reduces a run of `model`.
    pub fn new(model: &GearModel, sim: &Simulation) -> Self {
        let bc = model.config.sim.characteristic_length_m;
        let s = &sim.stats;
        let regime = sim.regime(model);
        let d = &model.derived;
        let finite = |v: Option<f64>| v.filter(|x| x.is_finite());
        Summary {
            regime: regime.to_string(),
            period: regime.period(),
            lyapunov_per_s: finite(sim.lyapunov_per_s(model)),
            lyapunov_per_forcing_period: finite(sim.lyapunov_per_forcing_period(model)),
            zero_one_k: finite(sim.zero_one_k()),
            dte_min_m: s.min * bc,
            dte_max_m: s.max * bc,
            dte_mean_m: s.mean * bc,
            dte_rms_m: s.rms * bc,
            contact_loss_fraction: s.contact_loss_fraction,
            backside_contact_fraction: s.backside_contact_fraction,
            mesh_frequency_hz: d.speeds.mesh_hz,
            pinion_hz: d.speeds.pinion_hz,
            wheel_hz: d.speeds.wheel_hz,
            forcing_period_s: model.steps_per_forcing_period() as f64 * d.step_s,
            forcing_mesh_periods: d.forcing_mesh_periods,
            omega_e: d.omega_e,
            backlash_dimensionless: d.backlash_dimensionless,
            dte_dimensionless: DimensionlessDte {
                P_min: s.min,
                P_max: s.max,
                P_mean: s.mean,
                P_rms: s.rms,
                P_prime_min: s.rate_min,
                P_prime_max: s.rate_max,
            },
            mesh_section_points: sim.mesh_section.len(),
            forcing_section_points: sim.forcing_section.len(),
            record_t_s: (
                sim.mesh_section.first().map_or(0.0, |p| p.t_s),
                model.time_s(sim.final_step.saturating_sub(1)),
            ),
            steps_per_mesh: model.steps_per_mesh(),
            config_hash: model.config.hash_hex(),
            software_version: env!("CARGO_PKG_VERSION"),
        }
    }
}
