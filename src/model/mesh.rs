//! The mesh: stiffness waves, static transmission error, backlash and the defective-tooth window
//! (`gear-model.md`, "DTE and mesh force", "Mesh stiffness", "Tooth defect").
//!
//! Everything here is a plain function of the mesh phase; [`super::excitation`] tabulates them on the
//! integration grid so the inner loop evaluates no transcendental function.

use std::f64::consts::PI;

use super::config::{Config, DefectGear, StiffnessModel};

/// The backlash function f(p) for a half gap b: p − b above b, 0 inside, p + b below −b.
#[inline(always)]
pub fn backlash(p: f64, b: f64) -> f64 {
    if p > b {
        p - b
    } else if p < -b {
        p + b
    } else {
        0.0
    }
}

/// df/dp of [`backlash`]: 1 in contact (either flank), 0 inside the gap.
#[inline(always)]
pub fn backlash_slope(p: f64, b: f64) -> f64 {
    if p.abs() > b {
        1.0
    } else {
        0.0
    }
}

/// Contact state of the mesh for a DTE p and half gap b.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactState {
    /// p > b: the drive flanks touch.
    Contact,
    /// |p| ≤ b: the teeth are apart.
    Separated,
    /// p < −b: back-side (coast flank) contact.
    BackSide,
}

impl ContactState {
    /// Classifies p against the half gap b.
    pub fn of(p: f64, b: f64) -> Self {
        if p > b {
            ContactState::Contact
        } else if p < -b {
            ContactState::BackSide
        } else {
            ContactState::Separated
        }
    }
}

/// The healthy mesh stiffness k(t)/k0 as a function of the mesh-phase fraction φ ∈ [0, 1)
/// (φ = ω_e t / 2π mod 1; φ = 0 is the instant a new tooth pair enters contact).
#[derive(Debug, Clone)]
pub enum StiffnessWave {
    /// k/k0 = 1 + Σ a_n sin(2π n φ + φ_n), a_n = 2 sin(nπd)/(nπ ε), φ_n = π/2 − nπd.
    Fourier {
        /// (a_n, φ_n) for n = 1..N.
        harmonics: Vec<(f64, f64)>,
    },
    /// (⌊ε⌋+1)/ε on [0, d), ⌊ε⌋/ε on [d, 1).
    Rectangular {
        /// Fractional part d of ε.
        duty: f64,
        /// (⌊ε⌋+1)/ε.
        high: f64,
        /// ⌊ε⌋/ε.
        low: f64,
    },
    /// k/k0 = 1 + Σ 2 sinc(nπε_α) sinc(nπε_β) cos(2π n φ − nπ(ε_α + ε_β)).
    Helical {
        /// (amplitude, phase) for n = 1..N.
        harmonics: Vec<(f64, f64)>,
    },
}

fn sinc(x: f64) -> f64 {
    if x == 0.0 {
        1.0
    } else {
        x.sin() / x
    }
}

impl StiffnessWave {
    /// The wave of the configured stiffness model for contact ratios ε_α and ε_β.
    pub fn new(model: StiffnessModel, harmonics: u32, eps_alpha: f64, eps_beta: f64) -> Self {
        let d = eps_alpha - eps_alpha.floor();
        match model {
            StiffnessModel::Fourier => StiffnessWave::Fourier {
                harmonics: (1..=harmonics)
                    .map(|n| {
                        let n = f64::from(n);
                        (
                            2.0 * (n * PI * d).sin() / (n * PI * eps_alpha),
                            PI / 2.0 - n * PI * d,
                        )
                    })
                    .collect(),
            },
            StiffnessModel::Rectangular => StiffnessWave::Rectangular {
                duty: d,
                high: (eps_alpha.floor() + 1.0) / eps_alpha,
                low: eps_alpha.floor() / eps_alpha,
            },
            StiffnessModel::Helical => StiffnessWave::Helical {
                harmonics: (1..=harmonics)
                    .map(|n| {
                        let n = f64::from(n);
                        (
                            2.0 * sinc(n * PI * eps_alpha) * sinc(n * PI * eps_beta),
                            -n * PI * (eps_alpha + eps_beta),
                        )
                    })
                    .collect(),
            },
        }
    }

    /// k/k0 at mesh-phase fraction φ ∈ [0, 1).
    pub fn at(&self, phase: f64) -> f64 {
        match self {
            StiffnessWave::Fourier { harmonics } => 1.0 + harmonic_sum(harmonics, phase, f64::sin),
            StiffnessWave::Rectangular { duty, high, low } => {
                if phase < *duty {
                    *high
                } else {
                    *low
                }
            }
            StiffnessWave::Helical { harmonics } => 1.0 + harmonic_sum(harmonics, phase, f64::cos),
        }
    }
}

fn harmonic_sum(harmonics: &[(f64, f64)], phase: f64, wave: fn(f64) -> f64) -> f64 {
    harmonics
        .iter()
        .enumerate()
        .map(|(i, (a, ph))| a * wave(2.0 * PI * (i as f64 + 1.0) * phase + ph))
        .sum()
}

/// The static transmission error e(t) = e0 + Σ e_n sin(n ω_e t + ψ_n) as a function of the mesh
/// phase fraction, with its derivative with respect to the mesh angle ω_e t.
#[derive(Debug, Clone)]
pub struct TransmissionError {
    mean_m: f64,
    harmonics: Vec<(f64, f64)>,
}

impl TransmissionError {
    /// From the `[transmission_error]` section.
    pub fn from_config(config: &Config) -> Self {
        let te = &config.transmission_error;
        TransmissionError {
            mean_m: te.mean_m,
            harmonics: te
                .amplitudes_m
                .iter()
                .copied()
                .zip(te.phases_rad.iter().copied())
                .collect(),
        }
    }

    /// e (m) at mesh-phase fraction φ.
    pub fn at(&self, phase: f64) -> f64 {
        self.mean_m + harmonic_sum(&self.harmonics, phase, f64::sin)
    }

    /// de/d(ω_e t) (m per radian of mesh angle) at φ: Σ n e_n cos(2π n φ + ψ_n).
    pub fn slope_at(&self, phase: f64) -> f64 {
        self.harmonics
            .iter()
            .enumerate()
            .map(|(i, (a, ph))| {
                let n = i as f64 + 1.0;
                n * a * (2.0 * PI * n * phase + ph).cos()
            })
            .sum()
    }
}

/// The defective tooth: which gear, which tooth, and the stiffness factor (1 − S) in its window.
#[derive(Debug, Clone, Copy)]
pub struct DefectWindow {
    /// Teeth of the defective gear (its tooth index cycles with this period in mesh periods).
    pub gear_teeth: u32,
    /// Index of the defective tooth.
    pub tooth: u32,
    /// k_defect / k_healthy = 1 − S.
    pub factor: f64,
}

impl DefectWindow {
    /// The window of the configured defect, or `None` for no defect (or severity 0).
    pub fn from_config(config: &Config) -> Option<Self> {
        let d = &config.defect;
        let gear_teeth = match d.gear {
            DefectGear::None => return None,
            DefectGear::Wheel => config.wheel.teeth,
            DefectGear::Pinion => config.pinion.teeth,
        };
        (d.severity > 0.0).then_some(DefectWindow {
            gear_teeth,
            tooth: d.tooth,
            factor: 1.0 - d.severity,
        })
    }

    /// Whether the tooth is in mesh during mesh period number `mesh_count` (= ⌊t / T_m⌋): the
    /// half-open window ⌊m⌋ mod Z = tooth.
    #[inline]
    pub fn in_mesh(&self, mesh_count: u64) -> bool {
        mesh_count % u64::from(self.gear_teeth) == u64::from(self.tooth)
    }
}

/// ⌊m⌋ for the RK4 stage time t = (n + c) h, c ∈ {0, ½, 1}, in integers so boundaries are exact:
/// ⌊(2n + 2c) / (2 · steps_per_mesh)⌋, with `half_steps` = 2n + 2c.
#[inline]
pub fn mesh_count_at(half_steps: u64, steps_per_mesh: u32) -> u64 {
    half_steps / (2 * u64::from(steps_per_mesh))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backlash_is_continuous_piecewise_linear() {
        let b = 2.0;
        assert_eq!(backlash(3.0, b), 1.0);
        assert_eq!(backlash(2.0, b), 0.0);
        assert_eq!(backlash(-2.0, b), 0.0);
        assert_eq!(backlash(-3.5, b), -1.5);
        assert_eq!(backlash_slope(0.0, b), 0.0);
        assert_eq!(backlash_slope(-2.1, b), 1.0);
        assert_eq!(ContactState::of(-2.1, b), ContactState::BackSide);
        assert_eq!(ContactState::of(2.0, b), ContactState::Separated);
    }

    /// Check 7: the rectangular wave has the levels (⌊ε⌋+1)/ε and ⌊ε⌋/ε, duty d and mean 1, and
    /// its exact Fourier coefficients (by quadrature of the discontinuous wave) are the series'
    /// a_n, φ_n, so the Fourier model converges to it.
    #[test]
    fn rectangular_wave_is_what_the_series_approximates() {
        let eps = 1.647;
        let d = eps - 1.0;
        let rect = StiffnessWave::new(StiffnessModel::Rectangular, 0, eps, 0.0);
        assert_eq!(rect.at(0.0), 2.0 / eps);
        assert_eq!(rect.at(d - 1e-12), 2.0 / eps);
        assert_eq!(rect.at(d), 1.0 / eps);
        assert_eq!(rect.at(0.999), 1.0 / eps);
        // Measured duty and mean on a fine grid.
        let n = 1_000_000;
        let samples: Vec<f64> = (0..n).map(|i| rect.at(i as f64 / n as f64)).collect();
        let duty = samples.iter().filter(|&&k| k > 1.5 / eps).count() as f64 / n as f64;
        assert!((duty - d).abs() < 2.0 / n as f64, "duty {duty}");
        let mean = samples.iter().sum::<f64>() / n as f64;
        assert!((mean - 1.0).abs() < 1e-5, "mean {mean}");
        // Exact Fourier coefficients of the pulse (closed-form integrals over [0, d)).
        let fourier = StiffnessWave::new(StiffnessModel::Fourier, 5, eps, 0.0);
        let StiffnessWave::Fourier { harmonics } = &fourier else {
            unreachable!()
        };
        for (i, (a, ph)) in harmonics.iter().enumerate() {
            let w = 2.0 * PI * (i as f64 + 1.0);
            // (1/ε)·2∫0^d sin(wφ) dφ and (1/ε)·2∫0^d cos(wφ) dφ: the b_n, a_n of the pulse.
            let b_n = 2.0 / eps * (1.0 - (w * d).cos()) / w;
            let a_n = 2.0 / eps * (w * d).sin() / w;
            // a sin(wφ + ph) = a cos(ph) sin(wφ) + a sin(ph) cos(wφ)
            assert!((a * ph.cos() - b_n).abs() < 1e-14, "harmonic {}", i + 1);
            assert!((a * ph.sin() - a_n).abs() < 1e-14, "harmonic {}", i + 1);
        }
        // The partial sum with many harmonics approaches the levels away from the jumps.
        let many = StiffnessWave::new(StiffnessModel::Fourier, 4000, eps, 0.0);
        assert!((many.at(d / 2.0) - 2.0 / eps).abs() < 2e-3);
        assert!((many.at((1.0 + d) / 2.0) - 1.0 / eps).abs() < 2e-3);
    }

    #[test]
    fn helical_wave_has_small_ripple() {
        let w = StiffnessWave::new(StiffnessModel::Helical, 3, 1.647, 2.16);
        let (lo, hi) = (0..1000)
            .map(|i| w.at(i as f64 / 1000.0))
            .fold((f64::MAX, f64::MIN), |(l, h), k| (l.min(k), h.max(k)));
        assert!(hi - lo < 0.06 && hi - lo > 0.01, "ripple {}", hi - lo);
    }

    #[test]
    fn transmission_error_slope_is_the_derivative() {
        let mut c = Config::paper();
        c.transmission_error.amplitudes_m = vec![10e-6, 3e-6];
        c.transmission_error.phases_rad = vec![0.3, -1.0];
        let te = TransmissionError::from_config(&c);
        let phase = 0.37;
        let dphi = 1e-6;
        let numeric = (te.at(phase + dphi) - te.at(phase - dphi)) / (2.0 * dphi) / (2.0 * PI);
        assert!((numeric - te.slope_at(phase)).abs() < 1e-12);
    }

    #[test]
    fn defect_window_is_half_open_in_integers() {
        let spm = 512;
        // Stage time exactly at the start of mesh period 25 belongs to period 25.
        assert_eq!(mesh_count_at(2 * 25 * 512, spm), 25);
        assert_eq!(mesh_count_at(2 * 25 * 512 - 1, spm), 24);
        let w = DefectWindow {
            gear_teeth: 25,
            tooth: 3,
            factor: 0.6,
        };
        assert!(w.in_mesh(3) && w.in_mesh(28) && !w.in_mesh(4) && !w.in_mesh(2));
    }
}
