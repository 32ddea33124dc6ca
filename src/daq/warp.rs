//! Speed fluctuation as a time warp of the constant-speed model output (see [`super`],
//! "Speed fluctuation"): physical time ↔ model time.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use super::error::invalid;
use super::error::SensorError;

/// A slow sinusoidal fluctuation of the shaft speed, n(t) = n̄ (1 + a sin(2π t / T_f)), applied
/// as a quasi-static time warp of the constant-speed model output (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpeedFluctuation {
    /// a: the relative amplitude of the speed fluctuation, 0 ≤ a < 0.5.
    pub amplitude_fraction: f64,
    /// T_f: its period (s), > 0.
    pub period_s: f64,
}

impl SpeedFluctuation {
    /// n(t) / n̄ = 1 + a sin(2π t / T_f).
    pub fn speed_factor(&self, t_s: f64) -> f64 {
        1.0 + self.amplitude_fraction * (2.0 * PI * t_s / self.period_s).sin()
    }

    /// The model (constant-speed) time reached at physical time t:
    /// u(t) = ∫₀ᵗ n/n̄ dt' = t + a T_f/(2π) (1 − cos(2π t / T_f)).
    pub fn model_time(&self, t_s: f64) -> f64 {
        let w = 2.0 * PI / self.period_s;
        t_s + self.amplitude_fraction / w * (1.0 - (w * t_s).cos())
    }

    /// The physical time at which model time u is reached, u⁻¹ (Newton's method; u' ≥ 1 − a > 0).
    pub fn physical_time(&self, u_s: f64) -> f64 {
        let mut t = u_s;
        for _ in 0..60 {
            let dt = (self.model_time(t) - u_s) / self.speed_factor(t);
            t -= dt;
            if dt.abs() <= 1e-15 * t.abs().max(1e-3) {
                break;
            }
        }
        t
    }

    pub(super) fn validate(&self) -> Result<(), SensorError> {
        let a = self.amplitude_fraction;
        if !(a.is_finite() && (0.0..0.5).contains(&a)) {
            return Err(invalid(
                "speed_fluctuation.amplitude_fraction",
                format!("must be in [0, 0.5), got {a}"),
            ));
        }
        let p = self.period_s;
        if !(p.is_finite() && p > 0.0) {
            return Err(invalid(
                "speed_fluctuation.period_s",
                format!("must be finite and > 0, got {p}"),
            ));
        }
        Ok(())
    }
}

/// Physical time ↔ model time, the identity without a fluctuation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct TimeWarp(pub(super) Option<SpeedFluctuation>);

impl TimeWarp {
    pub(super) fn model_time(&self, t_s: f64) -> f64 {
        self.0.map_or(t_s, |f| f.model_time(t_s))
    }
    pub(super) fn physical_time(&self, u_s: f64) -> f64 {
        self.0.map_or(u_s, |f| f.physical_time(u_s))
    }
    pub(super) fn amplitude(&self) -> f64 {
        self.0.map_or(0.0, |f| f.amplitude_fraction)
    }
}
