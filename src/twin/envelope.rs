//! One signature bank for a gearbox's whole operating envelope: banks on a grid over pinion
//! speed × torque (each over severity × location), denser where the signatures change fast, and
//! the bank of any point inside interpolated from the four grid banks around it.
//!
//! # Grid
//! The base grid spaces the speeds at most [`EnvelopeSpec::max_speed_step_rpm`] apart and takes
//! [`EnvelopeSpec::torque_levels`] torques over the range. Each interval is then checked at its
//! midpoint (at the middle torque for speed intervals, the middle speed for torque intervals):
//! the healthy signature simulated there is compared with the linear interpolation of its
//! neighbours' healthy signatures, in the neighbours' noise scale σ; where the mean d² per
//! feature exceeds [`REFINE_MEAN_CHI2`] (a resonance, a bifurcation: the features bend), the
//! midpoint joins the grid (a full row or column of banks) and both halves are checked again,
//! down to [`EnvelopeSpec::min_speed_step_rpm`] and a total of [`EnvelopeSpec::max_points`].
//!
//! # Interpolation
//! For a point (n, T) in the grid cell [n_i, n_i+1] × [T_j, T_j+1] with bilinear weights w, the
//! bank at (n, T) has f(S) = Σ w f_ij(S) for every location (on the union of the corner banks'
//! severities), the healthy signature Σ w h_ij and the noise scale Σ w σ_ij. A window measured
//! while speed and torque moved by standard deviations s_n and s_T is compared with
//! σ_i² + (∂h_i/∂n s_n)² + (∂h_i/∂T s_T)² (the cell's healthy gradient): the spread of
//! operating points inside one window is a spread of the healthy signature that the bank must
//! count as noise, or a gust reads as damage.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::predictor::{config_at, OperatingPointSi};
use super::signatures::{build_bank, simulated_features, SignatureSetup};
use crate::diagnostics::signatures::{
    severity_grid, BankKey, DefectCurve, SignatureBank, SignatureError,
};
use crate::model::Config;

/// Mean d² per feature by which linear interpolation may miss a midpoint's healthy signature
/// before the grid is refined there.
pub const REFINE_MEAN_CHI2: f64 = 1.0;

/// Relative distance outside the envelope within which the edge's banks still answer (a
/// window's mean point just past the built range).
pub const EDGE_MARGIN: f64 = 0.02;

/// The envelope to build.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvelopeSpec {
    /// Lowest and highest pinion speed (rpm).
    pub speed_range_rpm: (f64, f64),
    /// Lowest and highest pinion torque (N·m).
    pub torque_range_nm: (f64, f64),
    /// Widest speed step of the base grid (rpm).
    pub max_speed_step_rpm: f64,
    /// Narrowest speed step of the refinement (rpm).
    pub min_speed_step_rpm: f64,
    /// Torques of the base grid (≥ 2 when the range is not one point).
    pub torque_levels: usize,
    /// Most grid points (banks) in all.
    pub max_points: usize,
}

impl EnvelopeSpec {
    /// The default grid over the ranges: speeds ≤ 35 rpm apart (refined to 8 rpm), three
    /// torques, at most 36 banks.
    pub fn new(speed_range_rpm: (f64, f64), torque_range_nm: (f64, f64)) -> Self {
        Self {
            speed_range_rpm,
            torque_range_nm,
            max_speed_step_rpm: 35.0,
            min_speed_step_rpm: 8.0,
            torque_levels: 3,
            max_points: 36,
        }
    }

    fn validate(&self) -> Result<(), EnvelopeError> {
        let (lo, hi) = self.speed_range_rpm;
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi >= lo) {
            return Err(EnvelopeError::Range {
                option: "--speed-range",
                low: lo,
                high: hi,
            });
        }
        let (lo, hi) = self.torque_range_nm;
        if !(lo.is_finite() && hi.is_finite() && lo >= 0.0 && hi >= lo) {
            return Err(EnvelopeError::Range {
                option: "--torque-range",
                low: lo,
                high: hi,
            });
        }
        Ok(())
    }
}

/// Why an envelope could not be built.
#[derive(Debug, thiserror::Error)]
pub enum EnvelopeError {
    /// A range that is empty, reversed, negative or not finite.
    #[error("{option} {low}:{high}: need 0 < LOW ≤ HIGH (finite; torque may be 0)")]
    Range {
        /// The option.
        option: &'static str,
        /// Its low end.
        low: f64,
        /// Its high end.
        high: f64,
    },
    /// A bank of the grid failed.
    #[error("bank at {pinion_rpm} rpm, {pinion_torque_nm} N·m: {source}")]
    Bank {
        /// Speed of the grid point.
        pinion_rpm: f64,
        /// Torque of the grid point.
        pinion_torque_nm: f64,
        /// Why.
        source: SignatureError,
    },
    /// A healthy midpoint run of the refinement failed.
    #[error("refinement run at {pinion_rpm} rpm, {pinion_torque_nm} N·m: {source}")]
    Refine {
        /// Speed of the midpoint.
        pinion_rpm: f64,
        /// Torque of the midpoint.
        pinion_torque_nm: f64,
        /// Why.
        source: super::signatures::SignatureRunError,
    },
}

/// How the signatures of an envelope were measured; a node uses an envelope only when its own
/// measurement is the same.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    /// Record length per signature (s).
    pub duration_s: f64,
    /// The channel.
    pub channel: String,
    /// DAQ rate (Hz).
    pub fs_hz: f64,
    /// SNR of the simulated sensor (dB).
    pub snr_db: Option<f64>,
    /// [`SignatureSetup::measurement_hash`]: everything above and the rest of the sensor, the
    /// front end and the noise seeds, as point banks are keyed (empty in files from before it).
    #[serde(default)]
    pub setup_hash: String,
}

impl Measurement {
    /// The measurement of a signature setup.
    pub fn of(setup: &SignatureSetup) -> Self {
        Self {
            duration_s: setup.duration_s,
            channel: setup.sensor.channels.first().cloned().unwrap_or_default(),
            fs_hz: setup.sensor.fs_hz,
            snr_db: setup.sensor.snr_db,
            setup_hash: setup.measurement_hash(),
        }
    }
}

/// Banks on a speed × torque grid and their interpolation (see the module docs).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EnvelopeBank {
    /// Format version.
    pub version: u32,
    /// [`gearbox_hash`] of the model the banks were built for.
    pub gearbox_hash: String,
    /// How the signatures were measured.
    pub measurement: Measurement,
    /// Grid speeds (rpm), ascending.
    pub speeds_rpm: Vec<f64>,
    /// Grid torques (N·m), ascending.
    pub torques_nm: Vec<f64>,
    /// The bank of (`speeds_rpm[i]`, `torques_nm[j]`) at `i * torques_nm.len() + j`.
    pub banks: Vec<SignatureBank>,
    /// Per speed interval, |healthy signature simulated at its midpoint − the interpolation of
    /// its ends| per feature (empty where the interval was not checked): the interpolation's
    /// own error, which [`EnvelopeBank::bank_at`] counts as noise.
    #[serde(default)]
    pub speed_miss: Vec<Vec<f64>>,
    /// The same per torque interval.
    #[serde(default)]
    pub torque_miss: Vec<Vec<f64>>,
    /// Wall time of the build (s).
    pub build_s: f64,
}

/// The hash of a gearbox model with its operating point and defect cleared: what an envelope
/// is built for, whatever point the configuration happens to name.
pub fn gearbox_hash(config: &Config) -> String {
    let mut c = config_at(
        config,
        OperatingPointSi {
            pinion_rpm: 1000.0,
            pinion_torque_nm: 0.0,
        },
    );
    c.defect.tooth = 0;
    c.hash_hex()
}

impl EnvelopeBank {
    /// Current file format (3: banks of [`SignatureBank::VERSION`] 4).
    pub const VERSION: u32 = 3;

    /// Builds the envelope of `base` (its operating point and defect are ignored); `progress`
    /// is called once per simulated run.
    pub fn build(
        base: &Config,
        setup: &SignatureSetup,
        spec: &EnvelopeSpec,
        progress: &(dyn Fn() + Sync),
    ) -> Result<Self, EnvelopeError> {
        spec.validate()?;
        let started = std::time::Instant::now();
        let mut speeds = even_grid(spec.speed_range_rpm, spec.max_speed_step_rpm, 2);
        let mut torques = even_grid(spec.torque_range_nm, f64::INFINITY, spec.torque_levels);
        let mut banks = build_grid(
            base,
            setup,
            &speeds,
            &torques,
            &Default::default(),
            progress,
        )?;
        let memo = MidpointRuns::default();
        let (speed_miss, torque_miss) = loop {
            let points = speeds.len() * torques.len();
            let along_speed = midpoint_misses(
                base,
                setup,
                &memo,
                &speeds,
                spec.min_speed_step_rpm,
                |i| (i, torques.len() / 2),
                &banks,
                &torques,
                true,
                progress,
            )?;
            let along_torque = midpoint_misses(
                base,
                setup,
                &memo,
                &torques,
                (spec.torque_range_nm.1 - spec.torque_range_nm.0) / 16.0,
                |j| (speeds.len() / 2, j),
                &banks,
                &torques,
                false,
                progress,
            )?;
            let new_speeds = bending(
                &speeds,
                &along_speed,
                &banks,
                |k| (k, torques.len() / 2),
                torques.len(),
            );
            let new_torques = bending(
                &torques,
                &along_torque,
                &banks,
                |k| (speeds.len() / 2, k),
                torques.len(),
            );
            let grown = (speeds.len() + new_speeds.len()) * (torques.len() + new_torques.len());
            if (new_speeds.is_empty() && new_torques.is_empty()) || grown > spec.max_points {
                if grown > spec.max_points && points < spec.max_points {
                    tracing::info!(
                        "envelope refinement stopped at {points} banks (limit {})",
                        spec.max_points
                    );
                }
                let abs = |m: Vec<Option<Vec<f64>>>| -> Vec<Vec<f64>> {
                    m.into_iter().map(Option::unwrap_or_default).collect()
                };
                break (abs(along_speed), abs(along_torque));
            }
            let mut all_speeds = speeds.clone();
            all_speeds.extend(&new_speeds);
            all_speeds.sort_by(f64::total_cmp);
            let mut all_torques = torques.clone();
            all_torques.extend(&new_torques);
            all_torques.sort_by(f64::total_cmp);
            let old = GridBanks {
                speeds: speeds.clone(),
                torques: torques.clone(),
                banks,
            };
            banks = build_grid(base, setup, &all_speeds, &all_torques, &old, progress)?;
            speeds = all_speeds;
            torques = all_torques;
        };
        Ok(EnvelopeBank {
            version: Self::VERSION,
            gearbox_hash: gearbox_hash(base),
            measurement: Measurement::of(setup),
            speeds_rpm: speeds,
            torques_nm: torques,
            banks,
            speed_miss,
            torque_miss,
            build_s: started.elapsed().as_secs_f64(),
        })
    }

    /// Whether (n, T) lies inside the grid, or within [`EDGE_MARGIN`] of it.
    pub fn covers(&self, op: OperatingPointSi) -> bool {
        let inside = |v: f64, grid: &[f64]| {
            let (lo, hi) = (grid[0], grid[grid.len() - 1]);
            let margin = EDGE_MARGIN * hi.abs().max(1.0);
            v >= lo - margin && v <= hi + margin
        };
        inside(op.pinion_rpm, &self.speeds_rpm) && inside(op.pinion_torque_nm, &self.torques_nm)
    }

    fn bank(&self, i: usize, j: usize) -> &SignatureBank {
        &self.banks[i * self.torques_nm.len() + j]
    }

    /// The bank at (n, T), interpolated bilinearly from the grid (clamped to its edges), its
    /// noise scale widened by the window's operating spread `spread` = (s_n rpm, s_T N·m);
    /// `None` outside [`EnvelopeBank::covers`].
    pub fn bank_at(&self, op: OperatingPointSi, spread: (f64, f64)) -> Option<SignatureBank> {
        if !self.covers(op) {
            return None;
        }
        let (i, wi) = cell(&self.speeds_rpm, op.pinion_rpm);
        let (j, wj) = cell(&self.torques_nm, op.pinion_torque_nm);
        let i1 = (i + 1).min(self.speeds_rpm.len() - 1);
        let j1 = (j + 1).min(self.torques_nm.len() - 1);
        let corners = [
            (self.bank(i, j), (1.0 - wi) * (1.0 - wj)),
            (self.bank(i1, j), wi * (1.0 - wj)),
            (self.bank(i, j1), (1.0 - wi) * wj),
            (self.bank(i1, j1), wi * wj),
        ];
        let first = corners[0].0;
        let n = first.healthy.len();
        let blend = |pick: &dyn Fn(&SignatureBank) -> &[f64]| -> Vec<f64> {
            let mut out = vec![0.0; n];
            for (bank, w) in &corners {
                for (o, v) in out.iter_mut().zip(pick(bank)) {
                    *o += w * v;
                }
            }
            out
        };
        let healthy = blend(&|b| &b.healthy);
        let mut sigma = blend(&|b| &b.sigma);
        let dn = self.speeds_rpm[i1] - self.speeds_rpm[i];
        let dt = self.torques_nm[j1] - self.torques_nm[j];
        for (k, s) in sigma.iter_mut().enumerate() {
            let gn = if dn > 0.0 {
                (self.bank(i1, j).healthy[k] - self.bank(i, j).healthy[k]) / dn
            } else {
                0.0
            };
            let gt = if dt > 0.0 {
                (self.bank(i, j1).healthy[k] - self.bank(i, j).healthy[k]) / dt
            } else {
                0.0
            };
            // The interpolation's own error, largest mid-cell (4w(1−w) of the midpoint miss).
            let miss = |m: &[Vec<f64>], c: usize, w: f64| {
                m.get(c)
                    .and_then(|v| v.get(k))
                    .map_or(0.0, |d| 4.0 * w * (1.0 - w) * d)
            };
            let (mn, mt) = (
                miss(&self.speed_miss, i, wi),
                miss(&self.torque_miss, j, wj),
            );
            *s = (*s * *s + (gn * spread.0).powi(2) + (gt * spread.1).powi(2) + mn * mn + mt * mt)
                .sqrt();
        }
        let curves = first
            .curves
            .iter()
            .enumerate()
            .map(|(c, curve)| {
                let mut severities: Vec<f64> = corners
                    .iter()
                    .flat_map(|(b, _)| b.curves[c].severities.iter().copied())
                    .collect();
                severities.sort_by(f64::total_cmp);
                severities.dedup();
                let mut work = vec![0.0; n];
                let features = severities
                    .iter()
                    .map(|&s| {
                        let mut f = vec![0.0; n];
                        for (bank, w) in &corners {
                            bank.curves[c].at(s, &mut work);
                            for (o, v) in f.iter_mut().zip(&work) {
                                *o += w * v;
                            }
                        }
                        f
                    })
                    .collect();
                DefectCurve {
                    gear: curve.gear,
                    severities,
                    features,
                }
            })
            .collect();
        Some(SignatureBank {
            version: first.version,
            key: BankKey {
                config_hash: self.gearbox_hash.clone(),
                pinion_rpm: op.pinion_rpm,
                pinion_torque_nm: op.pinion_torque_nm,
                severities: first.key.severities.clone(),
                measurement: first.key.measurement.clone(),
            },
            feature_names: first.feature_names.clone(),
            healthy,
            sigma,
            curves,
        })
    }

    /// A file name for the cache: the gearbox hash and the ranges.
    pub fn file_name(&self) -> String {
        format!(
            "envelope-{}-{:.0}-{:.0}rpm-{:.0}-{:.0}nm.json",
            self.gearbox_hash,
            self.speeds_rpm[0],
            self.speeds_rpm[self.speeds_rpm.len() - 1],
            self.torques_nm[0],
            self.torques_nm[self.torques_nm.len() - 1]
        )
    }

    /// Grid points (banks).
    pub fn points(&self) -> usize {
        self.banks.len()
    }
}

/// The grid cell of `v` in ascending `grid`: (index of its lower end, weight of the upper),
/// clamped to the grid.
fn cell(grid: &[f64], v: f64) -> (usize, f64) {
    if grid.len() < 2 || v <= grid[0] {
        return (0, 0.0);
    }
    let k = grid.partition_point(|g| *g <= v).min(grid.len() - 1);
    let (a, b) = (grid[k - 1], grid[k]);
    if v >= b {
        return (k - 1, 1.0);
    }
    (k - 1, (v - a) / (b - a))
}

/// `levels` or more evenly spaced values over `range`, at most `max_step` apart.
fn even_grid(range: (f64, f64), max_step: f64, levels: usize) -> Vec<f64> {
    let (lo, hi) = range;
    if hi <= lo {
        return vec![lo];
    }
    let by_step = ((hi - lo) / max_step).ceil() as usize + 1;
    let n = by_step.max(levels).max(2);
    (0..n)
        .map(|k| lo + (hi - lo) * k as f64 / (n - 1) as f64)
        .collect()
}

#[derive(Debug, Default)]
struct GridBanks {
    speeds: Vec<f64>,
    torques: Vec<f64>,
    banks: Vec<SignatureBank>,
}

impl GridBanks {
    fn take(&self, rpm: f64, torque: f64) -> Option<SignatureBank> {
        let i = self.speeds.iter().position(|s| *s == rpm)?;
        let j = self.torques.iter().position(|t| *t == torque)?;
        self.banks.get(i * self.torques.len() + j).cloned()
    }
}

/// The banks of every grid point, in parallel, reusing those `old` already has.
fn build_grid(
    base: &Config,
    setup: &SignatureSetup,
    speeds: &[f64],
    torques: &[f64],
    old: &GridBanks,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<SignatureBank>, EnvelopeError> {
    let points: Vec<(f64, f64)> = speeds
        .iter()
        .flat_map(|&n| torques.iter().map(move |&t| (n, t)))
        .collect();
    points
        .par_iter()
        .map(|&(n, t)| {
            if let Some(bank) = old.take(n, t) {
                return Ok(bank);
            }
            let config = config_at(
                base,
                OperatingPointSi {
                    pinion_rpm: n,
                    pinion_torque_nm: t,
                },
            );
            build_bank(&config, setup, progress).map_err(|source| EnvelopeError::Bank {
                pinion_rpm: n,
                pinion_torque_nm: t,
                source,
            })
        })
        .collect()
}

/// Per interval of `grid` (wider than twice `min_step`; `None` for narrower ones), the
/// healthy signature simulated at its midpoint against the mean of its ends' healthy
/// signatures: the absolute miss per feature. `at(k)` is the (speed, torque) grid index of end
/// k; `along_speed` says which axis `grid` is. The healthy midpoint runs are kept in `memo`
/// by operating point: a later refinement round checks an interval it did not split again
/// without simulating it again.
#[allow(clippy::too_many_arguments)]
fn midpoint_misses(
    base: &Config,
    setup: &SignatureSetup,
    memo: &MidpointRuns,
    grid: &[f64],
    min_step: f64,
    at: impl Fn(usize) -> (usize, usize) + Sync,
    banks: &[SignatureBank],
    torques: &[f64],
    along_speed: bool,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<Option<Vec<f64>>>, EnvelopeError> {
    let bank = |k: usize| {
        let (i, j) = at(k);
        &banks[i * torques.len() + j]
    };
    let seed = setup.noise_seeds.first().copied().unwrap_or(0);
    (0..grid.len().saturating_sub(1))
        .into_par_iter()
        .map(|k| {
            if grid[k + 1] - grid[k] <= 2.0 * min_step {
                return Ok(None);
            }
            let mid = 0.5 * (grid[k] + grid[k + 1]);
            let (a, b) = (bank(k), bank(k + 1));
            let op = if along_speed {
                OperatingPointSi {
                    pinion_rpm: mid,
                    pinion_torque_nm: a.key.pinion_torque_nm,
                }
            } else {
                OperatingPointSi {
                    pinion_rpm: a.key.pinion_rpm,
                    pinion_torque_nm: mid,
                }
            };
            let key = (op.pinion_rpm.to_bits(), op.pinion_torque_nm.to_bits());
            let known = memo
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .get(&key)
                .cloned();
            let f = match known {
                Some(f) => f,
                None => {
                    let f = simulated_features(&config_at(base, op), seed, setup).map_err(
                        |source| EnvelopeError::Refine {
                            pinion_rpm: op.pinion_rpm,
                            pinion_torque_nm: op.pinion_torque_nm,
                            source,
                        },
                    )?;
                    progress();
                    memo.lock()
                        .unwrap_or_else(std::sync::PoisonError::into_inner)
                        .insert(key, f.clone());
                    f
                }
            };
            Ok(Some(
                f.iter()
                    .enumerate()
                    .map(|(i, v)| (v - 0.5 * (a.healthy[i] + b.healthy[i])).abs())
                    .collect(),
            ))
        })
        .collect()
}

/// Healthy features simulated at interval midpoints, by (speed, torque) bits.
type MidpointRuns = std::sync::Mutex<std::collections::HashMap<(u64, u64), Vec<f64>>>;

/// The midpoints of the intervals that bend: whose miss has a mean d² per feature above
/// [`REFINE_MEAN_CHI2`] in the ends' mean noise scale.
fn bending(
    grid: &[f64],
    misses: &[Option<Vec<f64>>],
    banks: &[SignatureBank],
    at: impl Fn(usize) -> (usize, usize),
    n_torques: usize,
) -> Vec<f64> {
    let bank = |k: usize| {
        let (i, j) = at(k);
        &banks[i * n_torques + j]
    };
    misses
        .iter()
        .enumerate()
        .filter_map(|(k, m)| {
            let m = m.as_ref()?;
            let (a, b) = (bank(k), bank(k + 1));
            let n = m.len().max(1) as f64;
            let chi2 = m
                .iter()
                .enumerate()
                .map(|(i, d)| {
                    let s = 0.5 * (a.sigma[i] + b.sigma[i]);
                    d * d / (2.0 * s * s)
                })
                .sum::<f64>()
                / n;
            (chi2 > REFINE_MEAN_CHI2).then(|| 0.5 * (grid[k] + grid[k + 1]))
        })
        .collect()
}

/// Runs an envelope build will make at most (for a progress bar): every bank's base runs and
/// one refinement run per interval, an estimate (each bank's severity refinement adds more).
pub fn expected_runs(spec: &EnvelopeSpec, setup: &SignatureSetup) -> u64 {
    let speeds = even_grid(spec.speed_range_rpm, spec.max_speed_step_rpm, 2).len();
    let torques = even_grid(spec.torque_range_nm, f64::INFINITY, spec.torque_levels).len();
    let per_bank = setup.noise_seeds.len() + 4 * (severity_grid(&setup.severities).len() - 1);
    (speeds * torques * per_bank + speeds + torques) as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_and_grids() {
        assert_eq!(cell(&[1.0, 2.0, 4.0], 3.0), (1, 0.5));
        assert_eq!(cell(&[1.0, 2.0, 4.0], 0.0), (0, 0.0));
        assert_eq!(cell(&[1.0, 2.0, 4.0], 9.0), (1, 1.0));
        assert_eq!(cell(&[1.0, 2.0, 4.0], 2.0), (1, 0.0));
        let g = even_grid((940.0, 1110.0), 35.0, 2);
        assert_eq!(g.len(), 6);
        assert_eq!((g[0], g[5]), (940.0, 1110.0));
        assert_eq!(
            even_grid((4500.0, 7700.0), f64::INFINITY, 3),
            vec![4500.0, 6100.0, 7700.0]
        );
        assert_eq!(even_grid((5.0, 5.0), 1.0, 3), vec![5.0]);
    }

    /// Two synthetic banks a speed step apart: the interpolated bank halfway is their mean,
    /// at a grid point it is that bank, and a spread widens σ by the healthy gradient.
    #[test]
    fn the_bank_between_grid_points_is_interpolated() {
        let mut low = crate::diagnostics::signatures::tests::bank();
        low.key.pinion_rpm = 1000.0;
        low.key.pinion_torque_nm = 5000.0;
        let mut high = low.clone();
        high.key.pinion_rpm = 1100.0;
        for v in high.healthy.iter_mut() {
            *v += 1.0;
        }
        for c in &mut high.curves {
            for f in &mut c.features {
                for v in f.iter_mut() {
                    *v += 1.0;
                }
            }
        }
        let env = EnvelopeBank {
            version: EnvelopeBank::VERSION,
            gearbox_hash: "x".into(),
            measurement: Measurement::of(&SignatureSetup::default()),
            speeds_rpm: vec![1000.0, 1100.0],
            torques_nm: vec![5000.0],
            banks: vec![low.clone(), high.clone()],
            speed_miss: vec![],
            torque_miss: vec![],
            build_s: 0.0,
        };
        let op = |n| OperatingPointSi {
            pinion_rpm: n,
            pinion_torque_nm: 5000.0,
        };
        let mid = env.bank_at(op(1050.0), (0.0, 0.0)).expect("inside");
        for (k, v) in mid.healthy.iter().enumerate() {
            assert!((v - (low.healthy[k] + 0.5)).abs() < 1e-12);
        }
        let at_low = env.bank_at(op(1000.0), (0.0, 0.0)).expect("grid point");
        assert_eq!(at_low.healthy, low.healthy);
        assert_eq!(at_low.estimate(&low.healthy), low.estimate(&low.healthy));
        let spread = env.bank_at(op(1050.0), (10.0, 0.0)).expect("inside");
        for (k, s) in spread.sigma.iter().enumerate() {
            let expected = (mid.sigma[k].powi(2) + (0.01f64 * 10.0).powi(2)).sqrt();
            assert!((s - expected).abs() < 1e-12);
        }
        assert!(env.covers(op(1110.0)) && !env.covers(op(1200.0)));
        assert!(env.bank_at(op(1200.0), (0.0, 0.0)).is_none());
    }
}
