//! Poincaré sections of the model (`gear-model.md`, "Sections"): the state sampled once per mesh
//! period (`mesh`) and once per least common period of all excitations (`forcing`).

use serde::Serialize;

/// Which stroboscopic section.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Section {
    /// t = j T_m: the article's once-per-mesh-period map.
    Mesh,
    /// t = j T_f, T_f the least common period of all excitations.
    Forcing,
}

/// One section point, with SI and dimensionless DTE.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SectionPoint {
    /// Step index n (t = n h).
    pub step: u64,
    /// Time (s).
    pub t_s: f64,
    /// DTE p (m).
    pub dte_m: f64,
    /// ṗ (m/s).
    pub dte_vel_mps: f64,
    /// P = p / b_c.
    pub p: f64,
    /// P′ = ṗ / (b_c ω_n).
    pub p_prime: f64,
}

impl SectionPoint {
    /// The dimensionless coordinates (P, P′).
    pub fn xy(&self) -> (f64, f64) {
        (self.p, self.p_prime)
    }
}

/// Whether step n lies on a section of `period_steps` steps (sections are phase-locked to t = 0).
#[inline]
pub fn on_section(step: u64, period_steps: u64) -> bool {
    step % period_steps == 0
}
