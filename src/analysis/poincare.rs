//! Poincaré sections: which samples lie on a section, for the model and for measured signals.
//!
//! The crate takes the same two stroboscopic sections everywhere (`gear-model.md`, "Sections";
//! `diagnostics.md`): once per mesh period ([`Section::Mesh`]) and once per forcing period
//! ([`Section::Forcing`]), phase-locked to the start of the record — sample `i` is on a section of
//! `P` samples exactly when `i mod P = 0` ([`on_section`]). What differs is the coordinates:
//!
//! * The model's state is known, so a model section point is the state itself, (p, ṗ) and its
//!   dimensionless form (P, P′) ([`SectionPoint`], collected while integrating in
//!   [`crate::analysis::simulation`]).
//! * A measured signal is one scalar a(θ); its section points are delay coordinates
//!   (a(kP), a(kP + d)) ([`delay_section`], Takens embedding), with `d` a quarter mesh period.
//!   [`crate::diagnostics::poincare`] builds those for the angle-domain signals and computes the
//!   features (clusters, correlation dimension, 0-1 test, surrogate test) of the cloud.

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

/// Whether step (or sample) `n` lies on a section of `period_steps` steps: `n mod P = 0`
/// (sections are phase-locked to t = 0). A zero period has no section (and does not panic).
#[inline]
pub fn on_section(step: u64, period_steps: u64) -> bool {
    step.checked_rem(period_steps) == Some(0)
}

/// Delay-coordinate section of a scalar signal: the points (a(kP), a(kP + d)) for every `k` with
/// both samples in the record, `P = period_samples` (a zero period is taken as 1), `d =
/// delay_samples`. The samples `kP` are exactly those for which [`on_section`] holds.
pub fn delay_section(signal: &[f64], period_samples: usize, delay_samples: usize) -> Vec<[f64; 2]> {
    let period = period_samples.max(1);
    (0..signal.len() / period)
        .filter_map(|k| {
            let i = k * period;
            signal.get(i + delay_samples).map(|&y| [signal[i], y])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delay_section_samples_on_the_section() {
        let x: Vec<f64> = (0..10).map(f64::from).collect();
        let pts = delay_section(&x, 4, 1);
        assert_eq!(pts, vec![[0.0, 1.0], [4.0, 5.0]]);
        for p in &pts {
            assert!(on_section(p[0] as u64, 4));
        }
        // The third point would need sample 6 + 4 = 10: dropped, not wrapped.
        assert_eq!(delay_section(&x, 3, 4).len(), 2);
        assert!(!on_section(5, 0));
    }
}
