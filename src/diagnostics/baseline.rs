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
use serde::{Deserialize, Serialize};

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

/// In-place Cholesky A = L Lᵀ of a row-major p×p symmetric matrix (lower triangle returned).
fn cholesky(a: &mut [f64], p: usize) -> DiagResult<()> {
    for j in 0..p {
        let mut d = a[j * p + j];
        for k in 0..j {
            d -= a[j * p + k] * a[j * p + k];
        }
        if d.is_nan() || d <= 0.0 {
            return Err(DiagError::NotPositiveDefinite { index: j });
        }
        let d = d.sqrt();
        a[j * p + j] = d;
        for i in j + 1..p {
            let mut v = a[i * p + j];
            for k in 0..j {
                v -= a[i * p + k] * a[j * p + k];
            }
            a[i * p + j] = v / d;
        }
        for k in j + 1..p {
            a[j * p + k] = 0.0;
        }
    }
    Ok(())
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
        let mut sigma = vec![0.0; p * p];
        for zi in &z {
            for a in 0..p {
                for b in 0..p {
                    sigma[a * p + b] += (1.0 - lambda) * zi[a] * zi[b] / n1;
                }
            }
        }
        (0..p).for_each(|a| sigma[a * p + a] += lambda);
        cholesky(&mut sigma, p)?;
        let threshold_d2 = chi2_quantile(p, cfg.alarm_quantile)?;
        Ok(Self {
            mean,
            std,
            chol: sigma,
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

    /// Squared Mahalanobis distance D² = ‖L⁻¹ z‖² (forward substitution, whitened distance).
    pub fn mahalanobis_sq(&self, x: &[f64]) -> DiagResult<f64> {
        let mut y = self.z_scores(x)?;
        let p = self.dim();
        for i in 0..p {
            let s: f64 = (0..i).map(|k| self.chol[i * p + k] * y[k]).sum();
            y[i] = (y[i] - s) / self.chol[i * p + i];
        }
        Ok(y.iter().map(|v| v * v).sum())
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

/// ln Γ(x), x > 0 (Lanczos, g = 7, 9 terms; ~1e-15 relative).
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    let x = x - 1.0;
    let t = x + 7.5;
    let s = C[0] + (1..9).map(|i| C[i] / (x + i as f64)).sum::<f64>();
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + s.ln()
}

/// Regularised lower incomplete gamma P(a, x) (series for x < a + 1, Lentz continued fraction
/// for Q otherwise; Numerical Recipes §6.2).
fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let ln_pre = -x + a * x.ln() - ln_gamma(a);
    if x < a + 1.0 {
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..1000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (sum.ln() + ln_pre).exp().min(1.0)
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let (mut c, mut d) = (1.0 / tiny, 1.0 / b);
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            d = if d.abs() < tiny { tiny } else { d };
            c = b + an / c;
            c = if c.abs() < tiny { tiny } else { c };
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (1.0 - (ln_pre.exp() * h)).max(0.0)
    }
}

/// q-quantile of χ² with `dof` degrees of freedom: solves P(dof/2, x/2) = q by bisection.
pub fn chi2_quantile(dof: usize, q: f64) -> DiagResult<f64> {
    if dof == 0 || !(q > 0.0 && q < 1.0) {
        return Err(DiagError::InvalidParameter {
            name: "chi2 quantile",
            reason: format!("need dof >= 1 and 0 < q < 1, got {dof}, {q}"),
        });
    }
    let a = dof as f64 / 2.0;
    let (mut lo, mut hi) = (0.0, dof as f64 + 10.0 * (2.0 * dof as f64).sqrt() + 50.0);
    while gamma_p(a, hi / 2.0) < q {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if gamma_p(a, mid / 2.0) < q {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-12 * hi {
            break;
        }
    }
    Ok(0.5 * (lo + hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn chi2_quantiles_match_tables() {
        for (dof, q, want) in [
            (1, 0.95, 3.841_459),
            (5, 0.999, 20.515_01),
            (10, 0.99, 23.209_25),
            (13, 0.999, 34.528_18),
        ] {
            let got = chi2_quantile(dof, q).unwrap();
            assert!(
                (got - want).abs() < 1e-4,
                "chi2({dof}, {q}) = {got}, want {want}"
            );
        }
        assert!(chi2_quantile(0, 0.9).is_err());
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
