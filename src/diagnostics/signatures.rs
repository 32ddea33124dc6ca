//! Defect-severity signatures and the model-based estimate of location and severity
//! (`diagnostics.md`, "Signatures and severity").
//!
//! A signature is the feature vector that the model's simulated sensor signal produces at one
//! operating point for one defect, through the same front end as measured data. The bank holds,
//! for one operating point, the healthy signature with its noise spread (several noise seeds) and
//! one curve per location over severity. An observation is located on the curve it lies closest
//! to, in the noise-normalised distance
//! d²(S) = Σ_i ((f_obs,i − f_i(S)) / σ_i)², with f(S) linear between grid severities;
//! the severity is the minimiser and the band is where d² stays within [`BAND_DELTA_CHI2`] of the
//! minimum. Building the bank is independent of how features are extracted: the caller passes a
//! function from a configuration (and a noise seed) to the feature vector.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::model::{Config, DefectGear};

/// Δχ² of the confidence band (about 95 % for one parameter).
pub const BAND_DELTA_CHI2: f64 = 4.0;
/// Mean d² per feature above which the observation is outside the bank.
pub const OUTSIDE_MEAN_CHI2: f64 = 25.0;
/// Mean d² per feature by which linear interpolation may miss a midpoint before the interval
/// is halved.
pub const REFINE_MEAN_CHI2: f64 = 4.0;
/// Finest severity step of the adaptive refinement.
pub const MIN_SEVERITY_STEP: f64 = 0.0125;
/// Resolution of the severity search.
const SEVERITY_STEP: f64 = 0.001;
/// Relative floor of the noise scale σ_i (of the feature's swing over the bank), so a feature
/// that is noise-free in the model does not dominate the distance.
const SIGMA_FLOOR_OF_SWING: f64 = 0.02;

/// What the bank was built for; a bank is reused only for an identical key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BankKey {
    /// Hash of the model configuration at the operating point (defect cleared).
    pub config_hash: String,
    /// Pinion speed (rpm).
    pub pinion_rpm: f64,
    /// Pinion torque (N·m).
    pub pinion_torque_nm: f64,
    /// Severity grid.
    pub severities: Vec<f64>,
    /// A hash of how the signatures were measured (record length, sensor, front end, noise
    /// seeds); empty where the builder does not say.
    #[serde(default)]
    pub measurement: String,
}

impl BankKey {
    /// The key of `config` (its defect section is ignored) with a severity grid.
    pub fn new(config: &Config, severities: &[f64]) -> Self {
        BankKey {
            config_hash: healthy(config).hash_hex(),
            pinion_rpm: config.operating.pinion_rpm,
            pinion_torque_nm: config.load.pinion_torque_nm,
            severities: severities.to_vec(),
            measurement: String::new(),
        }
    }

    /// The same key for signatures measured as `measurement` says (a hash).
    pub fn measured_as(mut self, measurement: String) -> Self {
        self.measurement = measurement;
        self
    }

    /// A file name for the cache: hash, speed, load and (when given) the measurement's hash.
    pub fn file_name(&self) -> String {
        let measured = if self.measurement.is_empty() {
            String::new()
        } else {
            format!("-m{}", self.measurement)
        };
        format!(
            "bank-{}-{:.1}rpm-{:.0}nm{measured}.json",
            self.config_hash, self.pinion_rpm, self.pinion_torque_nm
        )
    }
}

/// One location's signatures over severity (the healthy signature is at S = 0).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DefectCurve {
    /// Location.
    pub gear: DefectGear,
    /// Severities, ascending, starting at 0.
    pub severities: Vec<f64>,
    /// Feature vector per severity.
    pub features: Vec<Vec<f64>>,
}

impl DefectCurve {
    /// Inserts a signature at `severity`, keeping the severities ascending.
    pub fn insert(&mut self, severity: f64, features: Vec<f64>) {
        let k = self.severities.partition_point(|v| *v < severity);
        self.severities.insert(k, severity);
        self.features.insert(k, features);
    }

    /// f(S), linear between grid severities, clamped to the grid.
    pub fn at(&self, severity: f64, out: &mut [f64]) {
        let s = &self.severities;
        let k = s.partition_point(|v| *v <= severity).clamp(1, s.len() - 1);
        let (s0, s1) = (s[k - 1], s[k]);
        let w = if s1 > s0 {
            ((severity - s0) / (s1 - s0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        for (o, (a, b)) in out
            .iter_mut()
            .zip(self.features[k - 1].iter().zip(&self.features[k]))
        {
            *o = a + w * (b - a);
        }
    }
}

/// The signature bank of one operating point.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SignatureBank {
    /// Format version of the cached file.
    pub version: u32,
    /// What it was built for.
    pub key: BankKey,
    /// Feature names, in order.
    pub feature_names: Vec<String>,
    /// Mean healthy signature over the noise seeds.
    pub healthy: Vec<f64>,
    /// Noise scale σ_i per feature.
    pub sigma: Vec<f64>,
    /// The wheel and pinion curves.
    pub curves: Vec<DefectCurve>,
}

/// Where and how bad: the model-based estimate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct DefectEstimate {
    /// `none`, `wheel` or `pinion`.
    pub location: DefectGear,
    /// Estimated severity S (0 for none).
    pub severity: f64,
    /// Lower end of the confidence band.
    pub severity_low: f64,
    /// Upper end of the confidence band.
    pub severity_high: f64,
    /// Nothing in the bank matches (mean d² per feature above [`OUTSIDE_MEAN_CHI2`]).
    pub outside_bank: bool,
    /// Minimum d² over the bank.
    pub distance_chi2: f64,
}

/// A bank-building failure: the caller's feature extractor failed on one run. The extractor's
/// own error is kept as the [`source`](std::error::Error::source) (downcast it to the caller's
/// error type to inspect it).
#[derive(Debug, thiserror::Error)]
#[error("signature for {gear:?} S = {severity}: {source}")]
pub struct SignatureError {
    /// Location being built.
    pub gear: DefectGear,
    /// Severity being built.
    pub severity: f64,
    /// Noise seed of the failed run.
    pub seed: u64,
    /// What the extractor returned.
    pub source: Box<dyn std::error::Error + Send + Sync + 'static>,
}

fn healthy(config: &Config) -> Config {
    let mut c = config.clone();
    c.defect.gear = DefectGear::None;
    c.defect.severity = 0.0;
    c.defect.tooth = 0;
    c
}

fn with_defect(config: &Config, gear: DefectGear, severity: f64) -> Config {
    let mut c = healthy(config);
    c.defect.gear = gear;
    c.defect.severity = severity;
    c
}

impl SignatureBank {
    /// Current file format (4: the wheel's angle-domain signal cut from the pinion's; 3:
    /// signatures measured through the 128-samples-per-step anti-alias filter of
    /// [`crate::daq`]; older banks are rebuilt).
    pub const VERSION: u32 = 4;

    /// Builds the bank: the healthy signature with `noise_seeds` seeds (its spread sets σ), and
    /// every (location, severity > 0) of `severities` with the first seed, in parallel. Each
    /// interval is then checked at its midpoint: where linear interpolation misses the midpoint's
    /// signature by more than [`REFINE_MEAN_CHI2`] per feature (a bifurcation, a jump), the
    /// interval is halved again, down to [`MIN_SEVERITY_STEP`]. Every midpoint run joins its
    /// curve. `extract(config, seed)` returns the feature vector; `progress` is called per run.
    /// The first extractor failure ends the build as a [`SignatureError`] naming the run.
    pub fn build<F, E>(
        config: &Config,
        severities: &[f64],
        feature_names: Vec<String>,
        noise_seeds: &[u64],
        extract: F,
        progress: &(dyn Fn() + Sync),
    ) -> Result<Self, SignatureError>
    where
        F: Fn(&Config, u64) -> Result<Vec<f64>, E> + Sync,
        E: std::error::Error + Send + Sync + 'static,
    {
        Self::build_batched(
            config,
            severities,
            feature_names,
            noise_seeds,
            1,
            |runs: &[(Config, u64)]| runs.iter().map(|(c, seed)| extract(c, *seed)).collect(),
            progress,
        )
    }

    /// [`SignatureBank::build`] with an extractor that takes up to `batch` runs at once
    /// (configurations that differ only in their defect, with their seeds) and returns one
    /// result per run, in order: the hook of the ensemble integrator, which integrates a
    /// batch's models in SIMD lanes. Batches run in parallel; the bank is the same as
    /// [`SignatureBank::build`]'s for an extractor that gives the same features.
    pub fn build_batched<F, E>(
        config: &Config,
        severities: &[f64],
        feature_names: Vec<String>,
        noise_seeds: &[u64],
        batch: usize,
        extract: F,
        progress: &(dyn Fn() + Sync),
    ) -> Result<Self, SignatureError>
    where
        F: Fn(&[(Config, u64)]) -> Vec<Result<Vec<f64>, E>> + Sync,
        E: std::error::Error + Send + Sync + 'static,
    {
        let grid = severity_grid(severities);
        let seeds: Vec<u64> = if noise_seeds.is_empty() {
            vec![0]
        } else {
            noise_seeds.to_vec()
        };
        let seed = seeds[0];
        let run_batch = |jobs: &[(DefectGear, f64, u64)]| -> Result<Vec<Vec<f64>>, SignatureError> {
            let runs: Vec<(Config, u64)> = jobs
                .iter()
                .map(|&(gear, severity, seed)| (with_defect(config, gear, severity), seed))
                .collect();
            let results = extract(&runs);
            assert_eq!(results.len(), jobs.len(), "one result per run");
            jobs.iter()
                .zip(results)
                .map(|(&(gear, severity, seed), result)| {
                    let features = result.map_err(|e| SignatureError {
                        gear,
                        severity,
                        seed,
                        source: Box::new(e),
                    })?;
                    progress();
                    Ok(features)
                })
                .collect()
        };
        let run = |jobs: &[(DefectGear, f64, u64)]| -> Result<Vec<Vec<f64>>, SignatureError> {
            let batches = jobs
                .par_chunks(batch.max(1))
                .map(run_batch)
                .collect::<Result<Vec<_>, _>>()?;
            Ok(batches.into_iter().flatten().collect())
        };
        let mut jobs: Vec<(DefectGear, f64, u64)> = seeds
            .iter()
            .map(|&seed| (DefectGear::None, 0.0, seed))
            .collect();
        for gear in [DefectGear::Wheel, DefectGear::Pinion] {
            jobs.extend(grid.iter().skip(1).map(|&s| (gear, s, seed)));
        }
        let results = run(&jobs)?;
        let (healthy_runs, defect_runs) = results.split_at(seeds.len());
        let n = feature_names.len();
        let healthy_mean = mean_vector(healthy_runs, n);
        let mut curves: Vec<DefectCurve> = [DefectGear::Wheel, DefectGear::Pinion]
            .iter()
            .zip(defect_runs.chunks(grid.len() - 1))
            .map(|(&gear, runs)| DefectCurve {
                gear,
                severities: grid.clone(),
                features: std::iter::once(healthy_mean.clone())
                    .chain(runs.iter().cloned())
                    .collect(),
            })
            .collect();
        let sigma = noise_scale(healthy_runs, &healthy_mean, &curves);
        let mut pending: Vec<(usize, f64, f64)> = curves
            .iter()
            .enumerate()
            .flat_map(|(c, curve)| curve.severities.windows(2).map(move |w| (c, w[0], w[1])))
            .collect();
        while !pending.is_empty() {
            let jobs: Vec<_> = pending
                .iter()
                .map(|&(c, a, b)| (curves[c].gear, 0.5 * (a + b), seed))
                .collect();
            let mids = run(&jobs)?;
            let mut next = Vec::new();
            for (&(c, a, b), mid) in pending.iter().zip(mids) {
                let m = 0.5 * (a + b);
                let mut predicted = vec![0.0; n];
                curves[c].at(m, &mut predicted);
                let miss = distance_with(&sigma, &mid, &predicted) / n.max(1) as f64;
                curves[c].insert(m, mid);
                if miss > REFINE_MEAN_CHI2 && 0.5 * (b - a) > MIN_SEVERITY_STEP * 1.5 {
                    next.push((c, a, m));
                    next.push((c, m, b));
                }
            }
            pending = next;
        }
        Ok(SignatureBank {
            version: Self::VERSION,
            key: BankKey::new(config, &grid),
            feature_names,
            healthy: healthy_mean,
            sigma,
            curves,
        })
    }

    /// d²(observed, f) in units of σ.
    pub fn distance(&self, observed: &[f64], signature: &[f64]) -> f64 {
        distance_with(&self.sigma, observed, signature)
    }

    /// Locates the defect and estimates its severity with a confidence band.
    pub fn estimate(&self, observed: &[f64]) -> DefectEstimate {
        let d_healthy = self.distance(observed, &self.healthy);
        let mut best = (DefectGear::None, 0.0, d_healthy, 0.0, 0.0);
        let mut work = vec![0.0; self.healthy.len()];
        for curve in &self.curves {
            let (s, d, lo, hi) = self.best_on_curve(curve, observed, &mut work);
            if d < best.2 {
                best = (curve.gear, s, d, lo, hi);
            }
        }
        let (mut location, mut severity, distance, mut lo, mut hi) = best;
        // Not distinguishable from healthy within the band: no defect is claimed.
        if d_healthy - distance <= BAND_DELTA_CHI2 || lo <= 0.0 {
            location = DefectGear::None;
            severity = 0.0;
            lo = 0.0;
            hi = hi.max(0.0);
        }
        DefectEstimate {
            location,
            severity,
            severity_low: lo,
            severity_high: hi,
            outside_bank: distance / self.healthy.len().max(1) as f64 > OUTSIDE_MEAN_CHI2,
            distance_chi2: distance,
        }
    }

    /// (S*, d²(S*), band low, band high) on one curve, by a fine scan of S.
    fn best_on_curve(
        &self,
        curve: &DefectCurve,
        observed: &[f64],
        work: &mut [f64],
    ) -> (f64, f64, f64, f64) {
        let max_s = curve.severities.last().copied().unwrap_or(0.0);
        let steps = (max_s / SEVERITY_STEP).round() as usize;
        let scan: Vec<(f64, f64)> = (0..=steps)
            .map(|i| {
                let s = i as f64 * SEVERITY_STEP;
                curve.at(s, work);
                (s, self.distance(observed, work))
            })
            .collect();
        let (s_best, d_best) = scan
            .iter()
            .copied()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0.0, f64::INFINITY));
        let inside = |(_, d): &(f64, f64)| *d <= d_best + BAND_DELTA_CHI2;
        let lo = scan.iter().find(|p| inside(p)).map_or(s_best, |p| p.0);
        let hi = scan
            .iter()
            .rev()
            .find(|p| inside(p))
            .map_or(s_best, |p| p.0);
        (s_best, d_best, lo, hi)
    }
}

/// The grid a bank stores: 0 first, then the positive severities, ascending, without repeats.
pub fn severity_grid(severities: &[f64]) -> Vec<f64> {
    let mut grid: Vec<f64> = std::iter::once(0.0)
        .chain(severities.iter().copied().filter(|s| *s > 0.0))
        .collect();
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    grid
}

/// Σ (o_i − f_i)² / (2 σ_i²): the observation and each signature are both one noisy
/// measurement of the same σ, so their difference has variance 2σ².
fn distance_with(sigma: &[f64], observed: &[f64], signature: &[f64]) -> f64 {
    observed
        .iter()
        .zip(signature)
        .zip(sigma)
        .map(|((o, f), s)| (o - f).powi(2) / (2.0 * s * s))
        .sum()
}

fn mean_vector(runs: &[Vec<f64>], n: usize) -> Vec<f64> {
    let mut mean = vec![0.0; n];
    for run in runs {
        for (m, v) in mean.iter_mut().zip(run) {
            *m += v / runs.len() as f64;
        }
    }
    mean
}

/// σ_i: the healthy spread over noise seeds, floored at a share of the feature's swing over the
/// bank (and at a tiny absolute value).
fn noise_scale(healthy_runs: &[Vec<f64>], mean: &[f64], curves: &[DefectCurve]) -> Vec<f64> {
    (0..mean.len())
        .map(|i| {
            let spread = if healthy_runs.len() > 1 {
                let var = healthy_runs
                    .iter()
                    .map(|r| (r[i] - mean[i]).powi(2))
                    .sum::<f64>()
                    / (healthy_runs.len() - 1) as f64;
                var.sqrt()
            } else {
                0.0
            };
            let (lo, hi) = curves
                .iter()
                .flat_map(|c| c.features.iter().map(move |f| f[i]))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                    (l.min(v), h.max(v))
                });
            let swing = if hi > lo { hi - lo } else { 0.0 };
            spread.max(SIGMA_FLOOR_OF_SWING * swing).max(1e-9)
        })
        .collect()
}

/// Smallest half-width of a severity band that [`combine_estimates`] weighs by: an estimate
/// whose band has collapsed (a healthy match, S = 0 … 0) counts as if its band were ±0.01 wide,
/// not infinitely sure.
pub const MIN_COMBINED_HALF_WIDTH: f64 = 0.01;

/// The estimate of several channels of one gear stage, each matched against the bank measured
/// on its own channel: a confidence-weighted vote and mean.
///
/// Channel i weighs w_i = 1/h_i², h_i = max((S_hi − S_lo)/2, [`MIN_COMBINED_HALF_WIDTH`]), the
/// inverse variance of its severity band. The location is the one of largest Σ w_i over the
/// channels that locate the defect there (`none` included, so healthy channels vote against a
/// defect by their confidence); the severity, the band ends and the distance are the w-weighted
/// means over the channels of that location. The band is *not* narrowed by √n: the channels see
/// one mesh through one model, so their errors are not independent. Channels outside their
/// bank take part only when all are, and then the closest match is returned; where one channel
/// alone locates the defect, its estimate is returned as it is. `None` for no estimate.
pub fn combine_estimates(estimates: &[DefectEstimate]) -> Option<DefectEstimate> {
    let inside: Vec<&DefectEstimate> = estimates.iter().filter(|e| !e.outside_bank).collect();
    if inside.is_empty() {
        return estimates
            .iter()
            .min_by(|a, b| a.distance_chi2.total_cmp(&b.distance_chi2))
            .cloned();
    }
    let weight = |e: &DefectEstimate| {
        let half = (0.5 * (e.severity_high - e.severity_low)).max(MIN_COMBINED_HALF_WIDTH);
        1.0 / (half * half)
    };
    let support = |gear: DefectGear| -> f64 {
        inside
            .iter()
            .filter(|e| e.location == gear)
            .map(|e| weight(e))
            .sum()
    };
    // Ties go to the defect (a missed defect costs more than a false alert): pinion, wheel, none.
    let location = [DefectGear::Pinion, DefectGear::Wheel, DefectGear::None]
        .into_iter()
        .fold((DefectGear::None, f64::NEG_INFINITY), |best, gear| {
            let w = support(gear);
            if w > best.1 {
                (gear, w)
            } else {
                best
            }
        })
        .0;
    let voters: Vec<&&DefectEstimate> = inside.iter().filter(|e| e.location == location).collect();
    if let [only] = voters[..] {
        // One channel decides: its estimate as it is (a weighted mean of one rounds).
        return Some((*only).clone());
    }
    let total: f64 = voters.iter().map(|e| weight(e)).sum();
    let mean = |pick: fn(&DefectEstimate) -> f64| {
        voters.iter().map(|e| weight(e) * pick(e)).sum::<f64>() / total
    };
    Some(DefectEstimate {
        location,
        severity: mean(|e| e.severity),
        severity_low: mean(|e| e.severity_low),
        severity_high: mean(|e| e.severity_high),
        outside_bank: false,
        distance_chi2: mean(|e| e.distance_chi2),
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A synthetic extractor with known curves: feature 0 grows with a wheel defect, feature 1
    /// with a pinion defect, feature 2 with either; seeds add a small deterministic jitter.
    fn synthetic(config: &Config, seed: u64) -> Result<Vec<f64>, std::convert::Infallible> {
        let s = config.defect.severity;
        let jitter = 1e-3 * ((seed as f64) * 1.7).sin();
        let (w, p) = match config.defect.gear {
            DefectGear::Wheel => (s, 0.0),
            DefectGear::Pinion => (0.0, s),
            DefectGear::None => (0.0, 0.0),
        };
        Ok(vec![
            1.0 + 2.0 * w * w + jitter,
            1.0 + 3.0 * p + jitter,
            (w + p) * 0.5 - jitter,
        ])
    }

    /// A bank over the synthetic extractor (also used by the disk-cache tests of the twin).
    pub(crate) fn bank() -> SignatureBank {
        let grid: Vec<f64> = (0..=8).map(|i| i as f64 / 10.0).collect();
        SignatureBank::build(
            &Config::paper(),
            &grid,
            vec!["a".into(), "b".into(), "c".into()],
            &[1, 2, 3, 4],
            synthetic,
            &|| {},
        )
        .unwrap()
    }

    #[test]
    fn severities_between_grid_points_are_found() {
        let bank = bank();
        for (gear, s) in [
            (DefectGear::Pinion, 0.33),
            (DefectGear::Wheel, 0.55),
            (DefectGear::Pinion, 0.15),
        ] {
            let config = with_defect(&Config::paper(), gear, s);
            let obs = synthetic(&config, 9).unwrap();
            let e = bank.estimate(&obs);
            assert_eq!(e.location, gear, "{gear:?} {s}: {e:?}");
            // The wheel curve is quadratic: linear interpolation between 0.5 and 0.6 is off
            // by at most (0.1)²/4·2 = 0.005 in feature, ≈ 0.002 in S.
            assert!((e.severity - s).abs() < 0.01, "{gear:?} {s}: {e:?}");
            assert!(e.severity_low <= s && s <= e.severity_high, "{e:?}");
            assert!(!e.outside_bank);
        }
    }

    #[test]
    fn an_extractor_failure_names_the_run_and_keeps_its_error() {
        #[derive(Debug, thiserror::Error)]
        #[error("no pinion today")]
        struct Refused;
        let err = SignatureBank::build(
            &Config::paper(),
            &[0.0, 0.5],
            vec!["a".into()],
            &[7],
            |c: &Config, _| {
                if c.defect.gear == DefectGear::Pinion {
                    Err(Refused)
                } else {
                    Ok(vec![c.defect.severity])
                }
            },
            &|| {},
        )
        .expect_err("the pinion runs fail");
        assert_eq!(
            (err.gear, err.severity, err.seed),
            (DefectGear::Pinion, 0.5, 7)
        );
        assert!(err.source.downcast_ref::<Refused>().is_some());
        assert_eq!(
            err.to_string(),
            "signature for Pinion S = 0.5: no pinion today"
        );
    }

    #[test]
    fn healthy_is_not_flagged_and_strangers_are_outside() {
        let bank = bank();
        let obs = synthetic(&Config::paper(), 11).unwrap();
        let e = bank.estimate(&obs);
        assert_eq!(e.location, DefectGear::None, "{e:?}");
        let e = bank.estimate(&[50.0, -40.0, 10.0]);
        assert!(e.outside_bank, "{e:?}");
    }

    #[test]
    fn the_key_ignores_the_defect_and_follows_the_operating_point() {
        let grid = [0.0, 0.1];
        let a = BankKey::new(&Config::paper(), &grid);
        let b = BankKey::new(
            &with_defect(&Config::paper(), DefectGear::Wheel, 0.3),
            &grid,
        );
        assert_eq!(a, b);
        let c = BankKey::new(
            &Config::paper()
                .with_override("operating.pinion_rpm=1100")
                .unwrap(),
            &grid,
        );
        assert_ne!(a, c);
        assert!(c.file_name().contains("1100.0rpm"));
    }

    fn estimate(location: DefectGear, s: f64, lo: f64, hi: f64) -> DefectEstimate {
        DefectEstimate {
            location,
            severity: s,
            severity_low: lo,
            severity_high: hi,
            outside_bank: false,
            distance_chi2: 1.0,
        }
    }

    #[test]
    fn one_estimate_combines_to_itself_and_none_to_none() {
        // A band of ±0.25: weight 16, a power of two, so the weighted means are exact.
        let e = estimate(DefectGear::Pinion, 0.4, 0.15, 0.65);
        assert_eq!(combine_estimates(std::slice::from_ref(&e)), Some(e));
        assert_eq!(combine_estimates(&[]), None);
    }

    /// Two pinion channels, bands ±0.05 and ±0.10: weights 400 and 100, so S = (400·0.4 +
    /// 100·0.5)/500 = 0.42; a healthy channel with a ±0.2 band (weight 25) is outvoted, one with
    /// ±0.01 (weight 10⁴) is not.
    #[test]
    fn channels_vote_by_their_confidence_and_average_their_severity() {
        let sure = estimate(DefectGear::Pinion, 0.4, 0.35, 0.45);
        let loose = estimate(DefectGear::Pinion, 0.5, 0.4, 0.6);
        let vague_healthy = estimate(DefectGear::None, 0.0, 0.0, 0.4);
        let c = combine_estimates(&[sure.clone(), loose.clone(), vague_healthy]).expect("one");
        assert_eq!(c.location, DefectGear::Pinion);
        assert!((c.severity - 0.42).abs() < 1e-12, "{}", c.severity);
        assert!((c.severity_low - 0.36).abs() < 1e-12 && (c.severity_high - 0.48).abs() < 1e-12);
        let sure_healthy = estimate(DefectGear::None, 0.0, 0.0, 0.0);
        let c = combine_estimates(&[sure, loose, sure_healthy]).expect("one");
        assert_eq!((c.location, c.severity), (DefectGear::None, 0.0));
    }

    #[test]
    fn channels_outside_their_bank_count_only_when_all_are() {
        let mut outside = estimate(DefectGear::Wheel, 0.8, 0.7, 0.8);
        outside.outside_bank = true;
        outside.distance_chi2 = 40.0;
        // A band of ±0.25: weight 16, a power of two, so the weighted means are exact.
        let inside = estimate(DefectGear::None, 0.0, 0.0, 0.5);
        let c = combine_estimates(&[outside.clone(), inside.clone()]).expect("one");
        assert_eq!(c, inside);
        let mut closer = outside.clone();
        closer.distance_chi2 = 30.0;
        assert_eq!(combine_estimates(&[outside, closer.clone()]), Some(closer));
    }

    /// Equal support: the defect wins over health, the pinion over the wheel.
    #[test]
    fn a_tie_goes_to_the_defect() {
        let p = estimate(DefectGear::Pinion, 0.3, 0.2, 0.4);
        let w = estimate(DefectGear::Wheel, 0.3, 0.2, 0.4);
        let h = estimate(DefectGear::None, 0.0, 0.0, 0.2);
        assert_eq!(
            combine_estimates(&[h.clone(), w.clone()]).map(|c| c.location),
            Some(DefectGear::Wheel)
        );
        assert_eq!(
            combine_estimates(&[w, p, h]).map(|c| c.location),
            Some(DefectGear::Pinion)
        );
    }
}
