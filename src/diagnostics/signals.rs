//! Regular, residual, difference and envelope signals by exact order bins (spec "Front end"
//! steps 4–5).
//!
//! On a TSA that spans an integer number `R` of revolutions of one shaft, shaft order `o` falls
//! exactly on DFT bin `o·R` (bin = order when R = 1), so components are removed by zeroing bins —
//! no filter, no transients. With Z teeth on this shaft's gear:
//! * regular  = shaft orders 1..=K plus mesh harmonics Z·h (h = 1..=H);
//! * residual = TSA − mean − regular;
//! * difference = residual − first-order sidebands Z·h ± 1 of every mesh harmonic;
//! * envelope = |analytic signal of the TSA band-passed to orders Z−1..=Z+1| − its mean (for NB4).
//!
//! The mean (DC bin) belongs to none of regular/residual/difference: it is not a vibration
//! component and would otherwise inflate RMS(regular) in ER.

use super::error::{check_finite, DiagError, DiagResult};
use crate::analysis::fft::{forward_real, inverse_in_place, inverse_real};
use rustfft::num_complex::Complex;
use serde::{Deserialize, Serialize};

/// Gear geometry seen from the TSA's shaft.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GearOrders {
    /// Teeth Z on this shaft's gear (mesh order = Z).
    pub teeth: usize,
    /// Shaft orders 1..=K counted as regular (K = 0: none). Typical: 2–5.
    pub shaft_harmonics: usize,
    /// Mesh harmonics 1..=H counted as regular; `None`: every harmonic below Nyquist.
    pub mesh_harmonics: Option<usize>,
    /// Revolutions R spanned by the TSA (bin = order · R).
    pub revs_per_block: usize,
}

/// The four derived signals, each as long as the TSA.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SignalSet {
    /// Shaft and mesh harmonics.
    pub regular: Vec<f64>,
    /// TSA − mean − regular.
    pub residual: Vec<f64>,
    /// Residual − first-order mesh sidebands.
    pub difference: Vec<f64>,
    /// Hilbert envelope of the mesh band, mean removed.
    pub envelope: Vec<f64>,
}

/// Which bins (0..=N/2) are regular and which are first-order mesh sidebands.
struct BinMasks {
    regular: Vec<bool>,
    sideband: Vec<bool>,
}

impl GearOrders {
    fn validate(&self, n: usize) -> DiagResult<()> {
        if self.teeth < 2 || self.revs_per_block == 0 {
            return Err(DiagError::InvalidParameter {
                name: "teeth/revs_per_block",
                reason: "need teeth >= 2 and revs_per_block >= 1".into(),
            });
        }
        let top_bin = (self.teeth + 1) * self.revs_per_block;
        if 2 * top_bin >= n {
            return Err(DiagError::TooShort {
                what: "TSA (mesh order + 1 must be below Nyquist)",
                need: 2 * top_bin + 1,
                got: n,
            });
        }
        Ok(())
    }

    /// Number of mesh harmonics whose bin lies strictly below Nyquist, capped by `mesh_harmonics`.
    pub fn harmonics_below_nyquist(&self, n: usize) -> usize {
        let max_h = (n - 1) / 2 / (self.teeth * self.revs_per_block).max(1);
        self.mesh_harmonics.map_or(max_h, |h| h.min(max_h))
    }

    fn masks(&self, n: usize) -> BinMasks {
        let half = n / 2;
        let r = self.revs_per_block;
        let mut regular = vec![false; half + 1];
        let mut sideband = vec![false; half + 1];
        let set = |m: &mut Vec<bool>, b: usize| {
            if b > 0 && 2 * b < n {
                m[b] = true;
            }
        };
        for k in 1..=self.shaft_harmonics {
            set(&mut regular, k * r);
        }
        for h in 1..=self.harmonics_below_nyquist(n) {
            let zb = self.teeth * h * r;
            set(&mut regular, zb);
            set(&mut sideband, zb - r);
            set(&mut sideband, zb + r);
        }
        BinMasks { regular, sideband }
    }
}

/// Zeroes bin b and its mirror N − b.
fn zero_pair(spec: &mut [Complex<f64>], b: usize) {
    let n = spec.len();
    spec[b] = Complex::new(0.0, 0.0);
    if b > 0 {
        spec[n - b] = Complex::new(0.0, 0.0);
    }
}

/// Keeps only the bins where `keep[b]` (and mirrors), zeroing all others including DC.
fn keep_only(spec: &[Complex<f64>], keep: &[bool]) -> Vec<Complex<f64>> {
    let n = spec.len();
    let mut out = vec![Complex::new(0.0, 0.0); n];
    for (b, _) in keep.iter().enumerate().filter(|(_, &k)| k) {
        out[b] = spec[b];
        if b > 0 {
            out[n - b] = spec[n - b];
        }
    }
    out
}

/// Analytic-signal envelope of bins lo..=hi (positive side doubled, negatives zero), mean removed.
fn band_envelope(spec: &[Complex<f64>], lo: usize, hi: usize) -> Vec<f64> {
    let n = spec.len();
    let mut z = vec![Complex::new(0.0, 0.0); n];
    for b in lo..=hi {
        z[b] = spec[b] * 2.0;
    }
    inverse_in_place(&mut z);
    let mut env: Vec<f64> = z.iter().map(|c| c.norm()).collect();
    let mean = env.iter().sum::<f64>() / n as f64;
    env.iter_mut().for_each(|e| *e -= mean);
    env
}

/// Splits a TSA into regular, residual, difference and envelope signals by exact bins.
pub fn separate(tsa: &[f64], gear: &GearOrders) -> DiagResult<SignalSet> {
    check_finite(tsa, "TSA")?;
    let n = tsa.len();
    gear.validate(n)?;
    let spec = forward_real(tsa);
    let masks = gear.masks(n);
    let regular = inverse_real(keep_only(&spec, &masks.regular));
    let mut res_spec = spec.clone();
    zero_pair(&mut res_spec, 0);
    for (b, _) in masks.regular.iter().enumerate().filter(|(_, &k)| k) {
        zero_pair(&mut res_spec, b);
    }
    let mut diff_spec = res_spec.clone();
    let residual = inverse_real(res_spec);
    for (b, _) in masks.sideband.iter().enumerate().filter(|(_, &k)| k) {
        zero_pair(&mut diff_spec, b);
    }
    let difference = inverse_real(diff_spec);
    let r = gear.revs_per_block;
    let envelope = band_envelope(&spec, (gear.teeth - 1) * r, (gear.teeth + 1) * r);
    Ok(SignalSet {
        regular,
        residual,
        difference,
        envelope,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn tone(n: usize, order: f64, amp: f64, phase: f64) -> Vec<f64> {
        (0..n)
            .map(|j| amp * (2.0 * PI * order * j as f64 / n as f64 + phase).cos())
            .collect()
    }

    fn add(a: &mut [f64], b: &[f64]) {
        a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
    }

    #[test]
    fn separates_exact_orders() {
        let n = 256;
        let gear = GearOrders {
            teeth: 20,
            shaft_harmonics: 3,
            mesh_harmonics: None,
            revs_per_block: 1,
        };
        let shaft = tone(n, 1.0, 0.5, 0.1);
        let mesh = tone(n, 20.0, 2.0, 0.3);
        let mesh2 = tone(n, 40.0, 1.0, 1.3);
        let sb = tone(n, 21.0, 0.2, 0.7);
        let other = tone(n, 7.0, 0.1, 0.0); // residual and difference content
        let mut x = vec![3.0; n]; // DC goes nowhere
        for s in [&shaft, &mesh, &mesh2, &sb, &other] {
            add(&mut x, s);
        }
        let s = separate(&x, &gear).unwrap();
        for j in 0..n {
            assert!((s.regular[j] - (shaft[j] + mesh[j] + mesh2[j])).abs() < 1e-12);
            assert!((s.residual[j] - (sb[j] + other[j])).abs() < 1e-12);
            assert!((s.difference[j] - other[j]).abs() < 1e-12);
        }
        // Envelope of the band 19..21: |2 e^{i20θ} + 0.2 e^{i21θ}| − mean, amplitude ≈ 0.2.
        let max = s.envelope.iter().cloned().fold(f64::MIN, f64::max);
        let mean: f64 = s.envelope.iter().sum::<f64>() / n as f64;
        assert!(mean.abs() < 1e-12);
        assert!((max - 0.2).abs() < 0.02, "max {max}");
    }

    #[test]
    fn multi_rev_tsa_uses_bin_order_times_r() {
        let n = 512;
        let gear = GearOrders {
            teeth: 10,
            shaft_harmonics: 1,
            mesh_harmonics: Some(2),
            revs_per_block: 2,
        };
        let mesh = tone(n, 20.0, 1.0, 0.0); // order 10 at bin 20
        let half_order = tone(n, 3.0, 0.3, 0.0); // order 1.5: residual
        let mut x = mesh.clone();
        add(&mut x, &half_order);
        let s = separate(&x, &gear).unwrap();
        for j in 0..n {
            assert!((s.regular[j] - mesh[j]).abs() < 1e-12);
            assert!((s.residual[j] - half_order[j]).abs() < 1e-12);
        }
    }

    #[test]
    fn rejects_short_tsa() {
        let gear = GearOrders {
            teeth: 20,
            shaft_harmonics: 3,
            mesh_harmonics: None,
            revs_per_block: 1,
        };
        assert!(matches!(
            separate(&[0.0; 40], &gear),
            Err(DiagError::TooShort { .. })
        ));
        assert!(separate(&[], &gear).is_err());
    }
}
