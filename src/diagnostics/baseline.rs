//! Model-free healthy baseline of indicator vectors and a normalised health indicator (HI).
//!
//! Fit: per-feature mean m and sample standard deviation s; z = (x − m)/s; correlation R of z,
//! shrunk towards the identity, Σ = (1 − λ)R + λI, with λ from Ledoit & Wolf (2004, "A
//! well-conditioned estimator for large-dimensional covariance matrices") unless fixed by the
//! caller (λ = 1 gives the per-feature mean/std model). Shrinkage keeps Σ invertible and its
//! inverse sane with few healthy records (n ≈ p).
//!
//! HI = √(D² / χ²_p(q)), D² = zᵀ Σ⁻¹ z the squared Mahalanobis distance and χ²_p(q) the q-quantile
//! of the chi-square law with p = number of features. Scaling: HI = 1.0 is the alarm threshold,
//! reached by a healthy (Gaussian) record with probability 1 − q (q = 0.999 by default); a typical
//! healthy record has D² ≈ p, i.e. HI ≈ √(p/χ²_p(q)) (0.49 for p = 5, 0.61 for p = 13). Like
//! Bechhoefer's HI it is dimensionless with 1.0 meaning "act", but the healthy level is not forced
//! to 0.35: it follows from p and q (see [`HealthyBaseline::typical_healthy_hi`]). With few training
//! records the estimated mean and Σ make healthy D² somewhat heavier-tailed than χ²_p.

use super::error::{DiagError, DiagResult};
use nalgebra::linalg::Cholesky;
use nalgebra::{DMatrix, DMatrixView, DVector};
use serde::{Deserialize, Serialize};
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// Settings of [`HealthyBaseline::fit`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BaselineConfig {
    /// Shrinkage λ ∈ [0, 1] towards the identity correlation; `None`: Ledoit–Wolf estimate.
    pub shrinkage: Option<f64>,
    /// Quantile q of χ²_p that maps to HI = 1 (alarm); 1 − q is the healthy false-alarm rate.
    pub alarm_quantile: f64,
}

impl Default for BaselineConfig {
    /// Ledoit–Wolf shrinkage, q = 0.999.
    fn default() -> Self {
        Self {
            shrinkage: None,
            alarm_quantile: 0.999,
        }
    }
}

/// A learned healthy baseline (one per shaft, speed and load bin — spec: never across bins).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HealthyBaseline {
    /// Per-feature mean.
    pub mean: Vec<f64>,
    /// Per-feature sample standard deviation (n − 1).
    pub std: Vec<f64>,
    /// Lower Cholesky factor L of the shrunk correlation Σ = L Lᵀ, row-major p×p.
    pub chol: Vec<f64>,
    /// Shrinkage λ used.
    pub shrinkage: f64,
    /// Healthy records used.
    pub n_samples: usize,
    /// q of the alarm threshold.
    pub alarm_quantile: f64,
    /// χ²_p(q): the D² that maps to HI = 1.
    pub threshold_d2: f64,
}

fn check_samples<S: AsRef<[f64]>>(samples: &[S]) -> DiagResult<usize> {
    if samples.len() < 2 {
        return Err(DiagError::TooShort {
            what: "healthy baseline records",
            need: 2,
            got: samples.len(),
        });
    }
    let p = samples[0].as_ref().len();
    if p == 0 {
        return Err(DiagError::Empty {
            what: "indicator vector",
        });
    }
    for (i, s) in samples.iter().enumerate() {
        let s = s.as_ref();
        if s.len() != p {
            return Err(DiagError::LengthMismatch {
                what: "baseline record",
                expected: p,
                got: s.len(),
            });
        }
        if let Some(j) = s.iter().position(|v| !v.is_finite()) {
            return Err(DiagError::NonFinite {
                what: "baseline record",
                index: i * p + j,
            });
        }
    }
    Ok(p)
}

/// Per-feature mean and sample std (n − 1); a constant feature is an error.
fn mean_std<S: AsRef<[f64]>>(samples: &[S], p: usize) -> DiagResult<(Vec<f64>, Vec<f64>)> {
    let n = samples.len() as f64;
    let mut mean = vec![0.0; p];
    for s in samples {
        mean.iter_mut()
            .zip(s.as_ref())
            .for_each(|(m, v)| *m += v / n);
    }
    let mut var = vec![0.0; p];
    for s in samples {
        var.iter_mut()
            .zip(s.as_ref())
            .zip(&mean)
            .for_each(|((q, v), m)| *q += (v - m) * (v - m) / (n - 1.0));
    }
    let mut std = Vec::with_capacity(p);
    for (index, (v, m)) in var.iter().zip(&mean).enumerate() {
        if *v <= 1e-24 * (m * m).max(f64::MIN_POSITIVE) {
            return Err(DiagError::ConstantFeature { index });
        }
        std.push(v.sqrt());
    }
    Ok((mean, std))
}

/// Ledoit–Wolf λ = min(b̄², d²)/d² for standardised rows z_i with S = (1/n) Σ z zᵀ and target μI:
/// d² = ‖S − μI‖²_F, b̄² = n⁻² Σ_i ‖z_i z_iᵀ − S‖²_F.
fn ledoit_wolf(z: &[Vec<f64>], p: usize) -> f64 {
    let n = z.len() as f64;
    let mut s = vec![0.0; p * p];
    for zi in z {
        for a in 0..p {
            for b in 0..p {
                s[a * p + b] += zi[a] * zi[b] / n;
            }
        }
    }
    let mu = (0..p).map(|a| s[a * p + a]).sum::<f64>() / p as f64;
    let d2: f64 = (0..p * p)
        .map(|i| s[i] - if i % (p + 1) == 0 { mu } else { 0.0 })
        .map(|v| v * v)
        .sum();
    let s_fro2: f64 = s.iter().map(|v| v * v).sum();
    let mut b2 = 0.0;
    for zi in z {
        let zz: f64 = zi.iter().map(|v| v * v).sum();
        let zsz: f64 = (0..p)
            .map(|a| zi[a] * (0..p).map(|b| s[a * p + b] * zi[b]).sum::<f64>())
            .sum();
        b2 += (zz * zz - 2.0 * zsz + s_fro2) / (n * n);
    }
    if d2 <= 0.0 {
        1.0
    } else {
        (b2.min(d2) / d2).clamp(0.0, 1.0)
    }
}

/// Lower Cholesky factor L of the symmetric p×p matrix Σ = L Lᵀ, returned row-major (the layout
/// of [`HealthyBaseline::chol`], kept so that saved baselines still load).
///
/// A Σ that is not positive definite is [`DiagError::NotPositiveDefinite`] with the first pivot
/// that is not positive (or NaN): that index tells which feature is (numerically) a combination
/// of the earlier ones.
fn cholesky(sigma: DMatrix<f64>) -> DiagResult<Vec<f64>> {
    match Cholesky::new(sigma.clone()) {
        // Column-major Lᵀ is row-major L.
        Some(c) => Ok(c.unpack().transpose().as_slice().to_vec()),
        None => {
            // nalgebra says only "not positive definite"; the unchecked factorisation runs the
            // same elimination, so its first diagonal entry that is not > 0 (0 or the NaN of
            // √negative; earlier pivots are untouched by later ones) is the failed pivot.
            let l = Cholesky::new_unchecked(sigma).unpack_dirty();
            let index = (0..l.nrows())
                .find(|&j| l[(j, j)].is_nan() || l[(j, j)] <= 0.0)
                .unwrap_or(l.nrows().saturating_sub(1));
            Err(DiagError::NotPositiveDefinite { index })
        }
    }
}

impl HealthyBaseline {
    /// Learns the baseline from healthy indicator vectors (all of the same length p ≥ 1, n ≥ 2).
    pub fn fit<S: AsRef<[f64]>>(samples: &[S], cfg: &BaselineConfig) -> DiagResult<Self> {
        let p = check_samples(samples)?;
        if !(cfg.alarm_quantile > 0.0 && cfg.alarm_quantile < 1.0) {
            return Err(DiagError::InvalidParameter {
                name: "alarm_quantile",
                reason: "must be in (0, 1)".into(),
            });
        }
        let (mean, std) = mean_std(samples, p)?;
        let z: Vec<Vec<f64>> = samples
            .iter()
            .map(|s| {
                s.as_ref()
                    .iter()
                    .zip(&mean)
                    .zip(&std)
                    .map(|((v, m), sd)| (v - m) / sd)
                    .collect()
            })
            .collect();
        let lambda = match cfg.shrinkage {
            Some(l) if (0.0..=1.0).contains(&l) => l,
            Some(l) => {
                return Err(DiagError::InvalidParameter {
                    name: "shrinkage",
                    reason: format!("must be in [0, 1], got {l}"),
                })
            }
            None => ledoit_wolf(&z, p),
        };
        let n1 = (samples.len() - 1) as f64;
        let mut sigma = DMatrix::<f64>::zeros(p, p);
        for zi in &z {
            for a in 0..p {
                for b in 0..p {
                    sigma[(a, b)] += (1.0 - lambda) * zi[a] * zi[b] / n1;
                }
            }
        }
        (0..p).for_each(|a| sigma[(a, a)] += lambda);
        let chol = cholesky(sigma)?;
        let threshold_d2 = chi2_quantile(p, cfg.alarm_quantile)?;
        Ok(Self {
            mean,
            std,
            chol,
            shrinkage: lambda,
            n_samples: samples.len(),
            alarm_quantile: cfg.alarm_quantile,
            threshold_d2,
        })
    }

    /// Number of features p.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Per-feature z-scores (x − m)/s.
    pub fn z_scores(&self, x: &[f64]) -> DiagResult<Vec<f64>> {
        if x.len() != self.dim() {
            return Err(DiagError::LengthMismatch {
                what: "indicator vector",
                expected: self.dim(),
                got: x.len(),
            });
        }
        if let Some(index) = x.iter().position(|v| !v.is_finite()) {
            return Err(DiagError::NonFinite {
                what: "indicator vector",
                index,
            });
        }
        Ok(x.iter()
            .zip(&self.mean)
            .zip(&self.std)
            .map(|((v, m), s)| (v - m) / s)
            .collect())
    }

    /// Squared Mahalanobis distance D² = zᵀ Σ⁻¹ z = ‖L⁻¹ z‖² (one triangular solve: the whitened
    /// distance, never an explicit inverse).
    pub fn mahalanobis_sq(&self, x: &[f64]) -> DiagResult<f64> {
        let z = DVector::from_vec(self.z_scores(x)?);
        let p = self.dim();
        // `chol` is public and deserialised, so its shape is checked rather than trusted.
        if self.chol.len() != p * p {
            return Err(DiagError::LengthMismatch {
                what: "baseline Cholesky factor",
                expected: p * p,
                got: self.chol.len(),
            });
        }
        // The row-major L read column-major is U = Lᵀ, so L y = z is Uᵀ y = z.
        let u = DMatrixView::from_slice(&self.chol, p, p);
        let y = u.tr_solve_upper_triangular(&z).ok_or_else(|| {
            let index = (0..p).find(|&j| u[(j, j)] == 0.0).unwrap_or(0);
            DiagError::NotPositiveDefinite { index }
        })?;
        Ok(y.norm_squared())
    }

    /// HI = √(D² / χ²_p(q)); 1.0 is the alarm threshold (module docs).
    pub fn health_indicator(&self, x: &[f64]) -> DiagResult<f64> {
        Ok((self.mahalanobis_sq(x)? / self.threshold_d2).sqrt())
    }

    /// HI of a typical healthy record, √(p / χ²_p(q)).
    pub fn typical_healthy_hi(&self) -> f64 {
        (self.dim() as f64 / self.threshold_d2).sqrt()
    }
}

/// q-quantile of χ² with `dof` degrees of freedom (statrs's `inverse_cdf`).
///
/// statrs 0.18 brackets, bisects and finishes with Newton steps on its regularised incomplete
/// gamma; against a Newton polish on the survival function it agrees to 3e-12 relative for
/// dof 1–200 and q up to 1 − 1e-6, so no polish is added here (the unit test holds it to the
/// published tables).
pub fn chi2_quantile(dof: usize, q: f64) -> DiagResult<f64> {
    let invalid = || DiagError::InvalidParameter {
        name: "chi2 quantile",
        reason: format!("need dof >= 1 and 0 < q < 1, got {dof}, {q}"),
    };
    // Checked here, not left to statrs: its inverse_cdf panics outside [0, 1] and returns the
    // support's ends (0, ∞) at q = 0 and 1, which are no threshold.
    if dof == 0 || !(q > 0.0 && q < 1.0) {
        return Err(invalid());
    }
    let x = ChiSquared::new(dof as f64)
        .map_err(|_| invalid())?
        .inverse_cdf(q);
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(invalid())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// Published 7-digit table values to 1e-6 relative, and 12-digit references (SciPy's
    /// `chi2.ppf`, an independent implementation) to 1e-10. χ²₀.₉₉₉(50) is 86.660815; 86.660803,
    /// seen quoted, is 1.4e-7 off.
    #[test]
    fn chi2_quantiles_match_tables() {
        for (dof, q, want) in [
            (1, 0.95, 3.841_459),
            (1, 0.99, 6.634_897),
            (5, 0.999, 20.515_006),
            (10, 0.95, 18.307_038),
            (10, 0.99, 23.209_251),
            (13, 0.999, 34.528_179),
            (21, 0.99, 38.932_173),
            (50, 0.999, 86.660_815),
        ] {
            let got = chi2_quantile(dof, q).unwrap();
            assert!(
                ((got - want) / want).abs() < 1e-6,
                "chi2({dof}, {q}) = {got}, want {want}"
            );
        }
        for (dof, q, want) in [
            (1, 0.99, 6.634_896_601_021),
            (3, 0.999, 16.266_236_196_238),
            (21, 0.99, 38.932_172_683_516),
            (50, 0.999, 86.660_815_190_403),
        ] {
            let got = chi2_quantile(dof, q).unwrap();
            assert!(
                ((got - want) / want).abs() < 1e-10,
                "chi2({dof}, {q}) = {got}, want {want}"
            );
        }
        assert!(chi2_quantile(0, 0.9).is_err());
        assert!(chi2_quantile(3, 1.0).is_err());
        assert!(chi2_quantile(3, f64::NAN).is_err());
    }

    /// A hand-checked 3×3: Σ = L Lᵀ with L = [[2, 0, 0], [1, 1, 0], [0.2, 0.4, 0.5]] and
    /// x = L (1, 2, 2) = (2, 3, 2), so D² = xᵀ Σ⁻¹ x = ‖(1, 2, 2)‖² = 9.
    #[test]
    fn mahalanobis_of_a_known_spd_matrix() {
        let sigma = DMatrix::from_row_slice(3, 3, &[4.0, 2.0, 0.4, 2.0, 2.0, 0.6, 0.4, 0.6, 0.45]);
        let chol = cholesky(sigma).unwrap();
        let want_l = [2.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.2, 0.4, 0.5];
        for (got, want) in chol.iter().zip(want_l) {
            assert!((got - want).abs() < 1e-15, "{chol:?}");
        }
        let bl = HealthyBaseline {
            mean: vec![0.0; 3],
            std: vec![1.0; 3],
            chol,
            shrinkage: 0.0,
            n_samples: 10,
            alarm_quantile: 0.999,
            threshold_d2: chi2_quantile(3, 0.999).unwrap(),
        };
        let d2 = bl.mahalanobis_sq(&[2.0, 3.0, 2.0]).unwrap();
        assert!((d2 - 9.0).abs() < 1e-13, "D² = {d2}");
        // χ²₀.₉₉₉(3) = 16.266236.
        let hi = bl.health_indicator(&[2.0, 3.0, 2.0]).unwrap();
        assert!(
            (hi - (9.0f64 / 16.266_236).sqrt()).abs() < 1e-7,
            "HI = {hi}"
        );
        // A factor of the wrong shape (a hand-edited file) is an error, not a panic.
        let bad = HealthyBaseline {
            chol: vec![1.0; 4],
            ..bl
        };
        assert!(bad.mahalanobis_sq(&[2.0, 3.0, 2.0]).is_err());
    }

    #[test]
    fn indefinite_covariance_names_the_failed_pivot() {
        // Eigenvalues 3 and −1: the second pivot is 1 − 4 < 0.
        let sigma = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
        assert_eq!(
            cholesky(sigma).unwrap_err(),
            DiagError::NotPositiveDefinite { index: 1 }
        );
        // Singular (third = first + second) fails at the third pivot, exactly 0 here.
        let sigma = DMatrix::from_row_slice(3, 3, &[1.0, 0.0, 1.0, 0.0, 1.0, 1.0, 1.0, 1.0, 2.0]);
        assert_eq!(
            cholesky(sigma).unwrap_err(),
            DiagError::NotPositiveDefinite { index: 2 }
        );
        let sigma = DMatrix::from_row_slice(2, 2, &[f64::NAN, 0.0, 0.0, 1.0]);
        assert_eq!(
            cholesky(sigma).unwrap_err(),
            DiagError::NotPositiveDefinite { index: 0 }
        );
        // Through fit: λ = 0 with two identical features.
        let train: Vec<Vec<f64>> = (0..10)
            .map(|i| vec![i as f64, i as f64, (i * i % 7) as f64])
            .collect();
        let cfg = BaselineConfig {
            shrinkage: Some(0.0),
            ..BaselineConfig::default()
        };
        assert!(matches!(
            HealthyBaseline::fit(&train, &cfg).unwrap_err(),
            DiagError::NotPositiveDefinite { .. }
        ));
    }

    /// Correlated 5-feature "healthy" vectors: x = m + A g, plus an optional shift.
    fn population(n: usize, seed: u64, shift: [f64; 5]) -> Vec<Vec<f64>> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let g = Normal::new(0.0, 1.0).unwrap();
        let m = [1.0, 3.0, 0.2, 10.0, 5.0];
        let sd = [0.1, 0.5, 0.02, 2.0, 0.3];
        (0..n)
            .map(|_| {
                let c: f64 = g.sample(&mut rng);
                (0..5)
                    .map(|i| m[i] + shift[i] * sd[i] + sd[i] * (0.6 * c + 0.8 * g.sample(&mut rng)))
                    .collect()
            })
            .collect()
    }

    #[test]
    fn healthy_below_one_shifted_above() {
        let train = population(60, 1, [0.0; 5]);
        let bl = HealthyBaseline::fit(&train, &BaselineConfig::default()).unwrap();
        assert!(
            bl.shrinkage > 0.0 && bl.shrinkage < 1.0,
            "λ = {}",
            bl.shrinkage
        );
        let healthy = population(2000, 2, [0.0; 5]);
        let his: Vec<f64> = healthy
            .iter()
            .map(|x| bl.health_indicator(x).unwrap())
            .collect();
        let below = his.iter().filter(|&&h| h < 1.0).count() as f64 / his.len() as f64;
        let mut sorted = his.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[his.len() / 2];
        assert!(below > 0.97, "healthy below 1: {below}");
        assert!(
            (median - bl.typical_healthy_hi()).abs() < 0.15,
            "median {median}"
        );
        // A 6σ shift of one feature against its correlated partners.
        let shifted = population(500, 3, [6.0, 0.0, 0.0, 0.0, 0.0]);
        let above = shifted
            .iter()
            .filter(|x| bl.health_indicator(x).unwrap() > 1.0)
            .count() as f64
            / 500.0;
        assert!(above > 0.95, "shifted above 1: {above}");
        // Serde round trip keeps the model.
        let json = serde_json::to_string(&bl).unwrap();
        let back: HealthyBaseline = serde_json::from_str(&json).unwrap();
        assert_eq!(back.health_indicator(&healthy[0]).unwrap(), his[0]);
    }

    #[test]
    fn diagonal_model_and_errors() {
        let train = population(10, 4, [0.0; 5]);
        let cfg = BaselineConfig {
            shrinkage: Some(1.0),
            ..BaselineConfig::default()
        };
        let bl = HealthyBaseline::fit(&train, &cfg).unwrap();
        // λ = 1: D² = Σ z².
        let x = &train[0];
        let z2: f64 = bl.z_scores(x).unwrap().iter().map(|v| v * v).sum();
        assert!((bl.mahalanobis_sq(x).unwrap() - z2).abs() < 1e-12);
        assert!(HealthyBaseline::fit(&train[..1], &cfg).is_err());
        let constant = vec![vec![1.0, 2.0], vec![1.0, 3.0], vec![1.0, 4.0]];
        assert_eq!(
            HealthyBaseline::fit(&constant, &cfg).unwrap_err(),
            DiagError::ConstantFeature { index: 0 }
        );
        assert!(bl.health_indicator(&[1.0, 2.0]).is_err());
    }
}
