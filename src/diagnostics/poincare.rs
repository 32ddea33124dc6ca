//! Poincaré structure of a measured signal (spec "Poincaré structure from measured signals").
//!
//! The sections themselves (which samples, delay coordinates) are the crate's one definition in
//! [`crate::analysis::poincare`], shared with the model; this module turns the section clouds of
//! measured angle-domain signals into diagnostic features. It differs from the model's sections
//! only in coordinates: a measured record has one scalar, not the state, hence the delay
//! embedding.
//!
//! Section: the angle-resampled signal a(θ) of the pinion shaft, with `m` samples per mesh period
//! (`samples_per_rev = Z·m`), is sampled once per mesh period at a fixed mesh phase (the start of
//! each mesh period after the revolution's pulse), and embedded with a delay of a quarter mesh
//! period: p_k = (a(k·m), a(k·m + round(m/4))). The delay never crosses a revolution boundary, so
//! tach gaps do not join unrelated samples.
//!
//! Features:
//! * `clusters`: single-linkage clusters ([`crate::analysis::clusters`]) at a linking radius of
//!   `rel_tol` × the cloud's diameter, for all points and for the first half of them;
//!   `clusters_stable` says whether the two counts agree (the count must not change as the
//!   number of points doubles).
//! * `spread`: RMS distance of the points from their cluster centroid divided by the RMS of the
//!   (mean-removed) angle-domain signal — the cloud's spread relative to the signal amplitude
//!   (≈ 0 for a clean periodic signal, ≈ √2 for white noise in one cluster).
//! * `correlation_dimension`: Grassberger–Procaccia D₂ of the 2-D points
//!   ([`crate::analysis::correlation_dim`]).
//! * `zero_one_k`: the Gottwald–Melbourne 0-1 test K on the section samples a(k·m) (never on the
//!   oversampled signal) ([`crate::analysis::zero_one`]).
//! * `chaotic`: claimed only when K ≥ `chaos_k` **and** a surrogate-data test agrees: the
//!   nearest-neighbour one-step prediction error of the section series (delay vectors
//!   (s_i, s_{i+1}) predicting s_{i+2}, Theiler window 2, normalised by the series' standard
//!   deviation; ≈ √2 for white noise, ≪ 1 for low-dimensional determinism) must be lower than
//!   that of every one of `n_surrogates` phase-randomised surrogates (same amplitude spectrum,
//!   uniform random phases: a linear Gaussian process with the same autocorrelation). With 19
//!   surrogates that is a one-sided rank test at p = 0.05 (Theiler et al., "Testing for
//!   nonlinearity in time series: the method of surrogate data", Physica D 58, 1992). Noise gives
//!   K ≈ 1 but fails the surrogate test, which is why K alone never suffices.
//!
//!   The test is run sequentially and stops at the first surrogate that predicts at least as
//!   well as the data: from then on the data can no longer beat every surrogate, so the window
//!   cannot be called chaotic, and the decision is the full test's. Its p-value is then Besag
//!   and Clifford's sequential Monte Carlo p-value with h = 1 ("Sequential Monte Carlo
//!   p-values", Biometrika 78, 1991): 1/L when surrogate L is the first not beaten, 1/(n + 1)
//!   when the data beats all n. A noise window (the usual one) costs about two surrogates, not
//!   nineteen.
//!
//! Long records are capped at `max_points` section points (the first ones) for the O(N²)
//! estimators.

use super::cost::{timed, Stage};
use super::error::{DiagError, DiagResult};
use crate::analysis::clusters::{cluster_points, ClusterOptions};
use crate::analysis::correlation_dim::{correlation_dimension_of_points, CorrelationDimOptions};
use crate::analysis::fft::{forward_real, inverse_real};
use crate::analysis::poincare::delay_section;
use crate::analysis::zero_one::zero_one_test;
use rand::{Rng, SeedableRng};
use rustfft::num_complex::Complex;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Settings of [`poincare_features`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoincareConfig {
    /// Cluster linking radius relative to the cloud's diameter.
    pub rel_tol: f64,
    /// At most this many section points enter the O(N²) estimators.
    pub max_points: usize,
    /// K at or above which the surrogate test is run and chaos may be claimed.
    pub chaos_k: f64,
    /// Number of phase-randomised surrogates (19 → p = 0.05).
    pub n_surrogates: usize,
    /// Seed of the surrogates' random phases (results are reproducible).
    pub seed: u64,
}

impl Default for PoincareConfig {
    /// 5 % of the diameter, 2000 points, K ≥ 0.8, 19 surrogates, seed 1.
    fn default() -> Self {
        Self {
            rel_tol: 0.05,
            max_points: 2000,
            chaos_k: 0.8,
            n_surrogates: 19,
            seed: 1,
        }
    }
}

/// Outcome of the surrogate-data test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct SurrogateTest {
    /// Normalised nearest-neighbour prediction error of the section series.
    pub prediction_error: f64,
    /// The same statistic for each surrogate computed, in order: all `n_surrogates` when the
    /// data beats every one, else up to the first that it does not beat (the test stops there).
    pub surrogate_errors: Vec<f64>,
    /// Sequential Monte Carlo p-value (Besag & Clifford 1991, h = 1): 1/L when surrogate L is
    /// the first that the data does not beat, 1/(n + 1) when it beats all n (module docs).
    pub p_value: f64,
    /// True when the data beats every surrogate.
    pub rejects_linear_noise: bool,
}

/// Poincaré features of one record (module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct PoincareFeatures {
    /// Section points (one per mesh period).
    pub n_points: usize,
    /// Samples per mesh period of the angle-domain signal (m).
    pub samples_per_mesh_period: usize,
    /// Delay of the embedding in samples (round(m/4)).
    pub delay_samples: usize,
    /// Single-linkage clusters of all (capped) points.
    pub clusters: usize,
    /// Clusters of the first half of those points.
    pub clusters_half: usize,
    /// `clusters == clusters_half`.
    pub clusters_stable: bool,
    /// RMS distance to the cluster centroid / RMS of the angle-domain signal.
    pub spread: f64,
    /// Grassberger–Procaccia D₂ (`None` where no scaling region was found).
    pub correlation_dimension: Option<f64>,
    /// 0-1 test K on the section samples (`None` with fewer than 100 points).
    pub zero_one_k: Option<f64>,
    /// The surrogate test (run only when K ≥ `chaos_k`).
    pub surrogate: Option<SurrogateTest>,
    /// K high and the surrogate test agrees.
    pub chaotic: bool,
    /// The section once per forcing period (one wheel revolution), when computed.
    #[serde(default)]
    pub forcing: Option<ForcingSection>,
}

/// The Poincaré section once per forcing period (`diagnostics.md`: "once per mesh period and once
/// per forcing period"): the wheel's angle-domain signal sampled once per wheel revolution at a
/// fixed mesh phase, delay-embedded by a quarter mesh period. Period-1 motion with eccentricity
/// or a defect shows as one cluster here, while the mesh section shows a loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct ForcingSection {
    /// Section points (revolutions of the wheel in the record).
    pub n_points: usize,
    /// Points farther than the tolerance from every earlier representative.
    pub distinct_points: usize,
    /// Single-linkage clusters.
    pub clusters: usize,
    /// RMS distance of the points from their centroid, relative to the signal's RMS.
    pub spread: f64,
}

/// Distinct forcing-section points are farther apart than this share of the signal's RMS: 2.5
/// times the noise of a 20 dB SNR record, which single section points do not average away.
pub const FORCING_TOLERANCE_OF_RMS: f64 = 0.25;

/// The forcing section of a wheel angle-domain signal with `samples_per_rev` samples per wheel
/// revolution and `samples_per_mesh_period` per mesh period; `None` with fewer than 3 points.
pub fn forcing_section(
    wheel_angle: &[f64],
    samples_per_rev: usize,
    samples_per_mesh_period: usize,
    _cfg: &PoincareConfig,
) -> Option<ForcingSection> {
    let delay = ((samples_per_mesh_period as f64) / 4.0).round() as usize;
    let pts = delay_section(wheel_angle, samples_per_rev, delay);
    if pts.len() < 3 {
        return None;
    }
    // Tolerance relative to the signal's amplitude, not to the cloud (a period-1 cloud has no
    // size): the diameter of a point is zero.
    let amplitude = centred_rms(wheel_angle).max(f64::MIN_POSITIVE);
    let opts = ClusterOptions {
        rel_tol: 0.0,
        abs_tol: FORCING_TOLERANCE_OF_RMS * amplitude,
    };
    let report = cluster_points(&pts, &opts).ok()?;
    Some(ForcingSection {
        n_points: pts.len(),
        distinct_points: report.distinct_points,
        clusters: report.clusters,
        spread: cloud_radius(&pts) / amplitude,
    })
}

/// RMS distance of 2-D points from their centroid.
fn cloud_radius(pts: &[[f64; 2]]) -> f64 {
    let n = pts.len().max(1) as f64;
    let (cx, cy) = pts
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p[0] / n, y + p[1] / n));
    (pts.iter()
        .map(|p| (p[0] - cx).powi(2) + (p[1] - cy).powi(2))
        .sum::<f64>()
        / n)
        .sqrt()
}

/// The section points p_k = (a(k·m), a(k·m + delay)) of an angle-domain signal.
pub fn mesh_section(angle: &[f64], samples_per_mesh_period: usize) -> (Vec<[f64; 2]>, usize) {
    let m = samples_per_mesh_period.max(1);
    let delay = ((m as f64) / 4.0).round() as usize;
    (delay_section(angle, m, delay), delay)
}

/// Poincaré features of the angle-domain signal `angle` with `m` samples per mesh period.
pub fn poincare_features(
    angle: &[f64],
    samples_per_mesh_period: usize,
    cfg: &PoincareConfig,
) -> DiagResult<PoincareFeatures> {
    let (mut pts, delay) = mesh_section(angle, samples_per_mesh_period);
    if pts.len() < 8 {
        return Err(DiagError::TooShort {
            what: "Poincaré section points",
            need: 8,
            got: pts.len(),
        });
    }
    pts.truncate(cfg.max_points.max(8));
    let opts = ClusterOptions {
        rel_tol: cfg.rel_tol,
        abs_tol: 0.0,
    };
    let cluster_err = |e: crate::analysis::clusters::ClusterError| DiagError::InvalidParameter {
        name: "poincare clusters",
        reason: e.to_string(),
    };
    let full = cluster_points(&pts, &opts).map_err(cluster_err)?;
    let half = cluster_points(&pts[..pts.len() / 2], &opts).map_err(cluster_err)?;
    let spread = full.spread * full.diameter / centred_rms(angle).max(f64::MIN_POSITIVE);
    let xs: Vec<f64> = pts.iter().map(|p| p[0]).collect();
    let d2_opts = CorrelationDimOptions {
        fit_min_frac: 0.01,
        ..CorrelationDimOptions::default()
    };
    let correlation_dimension = correlation_dimension_of_points(&pts, &d2_opts).ok();
    let zero_one_k = zero_one_test(&xs).ok();
    let surrogate = match zero_one_k {
        Some(k) if k >= cfg.chaos_k => Some(timed(Stage::Surrogates, || surrogate_test(&xs, cfg))),
        _ => None,
    };
    let chaotic = surrogate.as_ref().is_some_and(|s| s.rejects_linear_noise);
    Ok(PoincareFeatures {
        n_points: pts.len(),
        samples_per_mesh_period,
        delay_samples: delay,
        clusters: full.clusters,
        clusters_half: half.clusters,
        clusters_stable: full.clusters == half.clusters,
        spread,
        correlation_dimension,
        zero_one_k,
        surrogate,
        chaotic,
        forcing: None,
    })
}

fn centred_rms(x: &[f64]) -> f64 {
    let n = x.len().max(1) as f64;
    let mean = x.iter().sum::<f64>() / n;
    (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt()
}

/// Nearest-neighbour one-step prediction error of `s` (module docs), normalised by std(s).
///
/// The neighbour of delay vector i is the j (|i − j| > 2, first in index order among equal
/// distances) that minimises (s_i − s_j)² + (s_{i+1} − s_{j+1})²: the brute-force definition
/// (the tests' brute force), found here exactly in a uniform grid of about two vectors a cell
/// in the cloud's core (`NeighbourGrid`): rings of cells around i's, stopping once a ring is
/// farther than the best distance. O(N) for a cloud instead of O(N²), same result bit for bit.
pub fn prediction_error(s: &[f64]) -> f64 {
    let n = s.len();
    let sd = centred_rms(s);
    if n < 8 || sd <= 0.0 {
        return 0.0;
    }
    let m = n - 2;
    let grid = NeighbourGrid::new(s, m);
    let mut se = 0.0;
    for i in 0..m {
        let best = grid.nearest(s, i);
        se += (s[best + 2] - s[i + 2]).powi(2);
    }
    (se / m as f64).sqrt() / sd
}

/// Cells across one axis of the neighbour grid, for coordinates `v` spanning `width`: as many
/// that the middle half of the values (the interquartile range) holds √(m/8) of them, so that
/// a cloud's core, where most searches are, has about two vectors a cell whatever its tails
/// (a Gaussian cloud spans five interquartile ranges; cells from the extent alone would hold
/// fifteen at its centre). `per_side` (two vectors a cell over the bounding box) where the
/// range is 0, and at most [`MAX_NEIGHBOUR_CELLS`].
fn cells_across(v: &[f64], width: f64, per_side: usize) -> usize {
    if v.len() < 8 || width.is_nan() || width <= 0.0 {
        return per_side;
    }
    let mut sorted = v.to_vec();
    let (q1, q3) = (sorted.len() / 4, 3 * sorted.len() / 4);
    let upper = *sorted.select_nth_unstable_by(q3, f64::total_cmp).1;
    let lower = *sorted[..q3].select_nth_unstable_by(q1, f64::total_cmp).1;
    let iqr = upper - lower;
    if iqr.is_nan() || iqr <= 0.0 {
        return per_side;
    }
    let across_iqr = (v.len() as f64 / 8.0).sqrt();
    ((width / iqr * across_iqr).ceil() as usize).clamp(per_side, MAX_NEIGHBOUR_CELLS)
}

/// At most this many neighbour-grid cells across an axis.
const MAX_NEIGHBOUR_CELLS: usize = 512;

/// The delay vectors (s_i, s_{i+1}), i < m, bucketed by a uniform grid over their bounding box.
struct NeighbourGrid {
    origin: [f64; 2],
    /// Cells per unit length on each axis (0 for an axis of one cell).
    per_unit: [f64; 2],
    cells: [usize; 2],
    /// The smallest side of a cell across an axis of more than one cell (∞ if none): points
    /// `r + 1` rings away are at least `r` of these away.
    side: f64,
    /// Rounding allowance of that bound (cell assignment may be an ulp off at a border).
    slack: f64,
    /// Vector indices by cell (row-major, ascending index within a cell).
    items: Vec<usize>,
    /// The vectors themselves, in the order of `items`.
    vectors: Vec<[f64; 2]>,
    /// Cell c holds `items[start[c]..start[c + 1]]`.
    start: Vec<usize>,
}

impl NeighbourGrid {
    fn new(s: &[f64], m: usize) -> Self {
        let axis = |k: usize| {
            let v = &s[k..k + m];
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            (lo, hi - lo)
        };
        let (extent_x, extent_y) = (axis(0), axis(1));
        let per_side = ((m as f64 / 2.0).sqrt().ceil() as usize).max(1);
        let mut origin = [0.0; 2];
        let mut per_unit = [0.0; 2];
        let mut cells = [1usize; 2];
        let mut side = f64::INFINITY;
        for (k, (lo, width)) in [extent_x, extent_y].into_iter().enumerate() {
            origin[k] = lo;
            let n = cells_across(&s[k..k + m], width, per_side);
            if width > 0.0 && n > 1 {
                cells[k] = n;
                per_unit[k] = n as f64 / width;
                side = side.min(width / n as f64);
            }
        }
        let slack = 1e-9 * (extent_x.1 + extent_y.1);
        let mut grid = NeighbourGrid {
            origin,
            per_unit,
            cells,
            side,
            slack,
            items: vec![0; m],
            vectors: vec![[0.0; 2]; m],
            start: vec![0; cells[0] * cells[1] + 1],
        };
        // Counting sort by cell: indices stay ascending within each cell.
        for i in 0..m {
            let c = grid.cell_of(s, i);
            grid.start[c + 1] += 1;
        }
        for c in 1..grid.start.len() {
            grid.start[c] += grid.start[c - 1];
        }
        let mut fill = grid.start.clone();
        for i in 0..m {
            let c = grid.cell_of(s, i);
            grid.items[fill[c]] = i;
            grid.vectors[fill[c]] = [s[i], s[i + 1]];
            fill[c] += 1;
        }
        grid
    }

    fn axis_cell(&self, k: usize, v: f64) -> usize {
        (((v - self.origin[k]) * self.per_unit[k]) as usize).min(self.cells[k] - 1)
    }

    fn cell_of(&self, s: &[f64], i: usize) -> usize {
        self.axis_cell(1, s[i + 1]) * self.cells[0] + self.axis_cell(0, s[i])
    }

    /// Offers the vectors of cells `first..=last` (of one row) as neighbours of vector `i` at
    /// `p`: `best` is (squared distance, index), the smaller index among equal distances.
    #[inline]
    fn visit(&self, (i, p): (usize, [f64; 2]), first: usize, last: usize, best: &mut (f64, usize)) {
        let range = self.start[first]..self.start[last + 1];
        for (&j, q) in self.items[range.clone()].iter().zip(&self.vectors[range]) {
            let d = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
            if (d < best.0 || (d == best.0 && j < best.1)) && i.abs_diff(j) > 2 {
                *best = (d, j);
            }
        }
    }

    /// A lower bound on the distance from vector `i` (in cell (cx, cy)) to any vector outside
    /// the block of cells within `r` rings of its own: the distance to the block's nearest
    /// side that has cells beyond it (at least `r` cell sides, and usually more, since the
    /// vector need not sit on its cell's edge; ∞ where the block covers the grid).
    fn clearance(&self, s: &[f64], i: usize, (cx, cy): (usize, usize), r: usize) -> f64 {
        let mut clear = f64::INFINITY;
        for (k, (c, v)) in [(cx, s[i]), (cy, s[i + 1])].into_iter().enumerate() {
            if self.cells[k] == 1 {
                continue;
            }
            let edge = |cell: usize| self.origin[k] + cell as f64 / self.per_unit[k];
            if c > r {
                clear = clear.min(v - edge(c - r));
            }
            if c + r + 1 < self.cells[k] {
                clear = clear.min(edge(c + r + 1) - v);
            }
        }
        // Never below the ring count's own bound.
        clear.max(r as f64 * self.side)
    }

    /// The neighbour of delay vector `i` as [`prediction_error`] defines it.
    fn nearest(&self, s: &[f64], i: usize) -> usize {
        let (cx, cy) = (self.axis_cell(0, s[i]), self.axis_cell(1, s[i + 1]));
        let [nx, ny] = self.cells;
        let reach = cx.max(nx - 1 - cx).max(cy).max(ny - 1 - cy);
        let mut best = (f64::MAX, i);
        let me = (i, [s[i], s[i + 1]]);
        // Rings 0 and 1 together: the own cell alone rarely settles the search.
        let first = reach.min(1);
        for r in first..=reach {
            let (xlo, xhi) = (cx.saturating_sub(r), (cx + r).min(nx - 1));
            for y in cy.saturating_sub(r)..=(cy + r).min(ny - 1) {
                let row = y * nx;
                if r == first || y + r == cy || y == cy + r {
                    // The first block's rows, and the ring's top and bottom rows: all their
                    // cells, one run of vectors.
                    self.visit(me, row + xlo, row + xhi, &mut best);
                } else {
                    // Rows between: the ring's two end cells, where the grid has them.
                    if cx >= r {
                        self.visit(me, row + cx - r, row + cx - r, &mut best);
                    }
                    if cx + r < nx {
                        self.visit(me, row + cx + r, row + cx + r, &mut best);
                    }
                }
            }
            if r == reach {
                break;
            }
            let bound = (self.clearance(s, i, (cx, cy), r) - self.slack).max(0.0);
            if bound * bound > best.0 {
                break;
            }
        }
        best.1
    }
}

/// The former neighbour search (sorted sweep), kept as a second reference.
#[cfg(test)]
fn prediction_error_sweep(s: &[f64]) -> f64 {
    let n = s.len();
    let sd = centred_rms(s);
    if n < 8 || sd <= 0.0 {
        return 0.0;
    }
    let m = n - 2;
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| s[a].total_cmp(&s[b]).then(a.cmp(&b)));
    let mut rank = vec![0; m];
    for (r, &i) in order.iter().enumerate() {
        rank[i] = r;
    }
    let mut se = 0.0;
    for i in 0..m {
        let best = nearest_neighbour(s, &order, rank[i], i);
        se += (s[best + 2] - s[i + 2]).powi(2);
    }
    (se / m as f64).sqrt() / sd
}

/// The neighbour of delay vector `i` (at `rank` in `order`, the vectors by first coordinate)
/// by the sorted sweep.
#[cfg(test)]
fn nearest_neighbour(s: &[f64], order: &[usize], rank: usize, i: usize) -> usize {
    let mut best = (f64::MAX, i);
    let mut consider = |j: usize| -> bool {
        let dx2 = (s[i] - s[j]).powi(2);
        if dx2 > best.0 {
            return false;
        }
        if i.abs_diff(j) > 2 {
            let d = dx2 + (s[i + 1] - s[j + 1]).powi(2);
            if d < best.0 || (d == best.0 && j < best.1) {
                best = (d, j);
            }
        }
        true
    };
    let (mut up, mut down) = (rank + 1, rank);
    let (mut up_open, mut down_open) = (true, true);
    while up_open || down_open {
        if up_open {
            up_open = up < order.len() && consider(order[up]);
            up += 1;
        }
        if down_open {
            down_open = down > 0 && consider(order[down - 1]);
            down = down.saturating_sub(1);
        }
    }
    best.1
}

/// [`prediction_error`] by its definition, comparing every pair: the reference of the tests.
#[cfg(test)]
fn prediction_error_brute_force(s: &[f64]) -> f64 {
    let n = s.len();
    let sd = centred_rms(s);
    if n < 8 || sd <= 0.0 {
        return 0.0;
    }
    let mut se = 0.0;
    for i in 0..n - 2 {
        let mut best = (f64::MAX, i);
        for j in 0..n - 2 {
            if i.abs_diff(j) <= 2 {
                continue;
            }
            let d = (s[i] - s[j]).powi(2) + (s[i + 1] - s[j + 1]).powi(2);
            if d < best.0 {
                best = (d, j);
            }
        }
        se += (s[best.1 + 2] - s[i + 2]).powi(2);
    }
    (se / (n - 2) as f64).sqrt() / sd
}

/// A phase-randomised surrogate of the series whose DFT is `spectrum` (a test's surrogates
/// share the data's one transform): same DFT amplitudes, uniform random phases (Hermitian, so
/// the surrogate is real); DC and Nyquist keep their values.
fn phase_randomised(spectrum: &[Complex<f64>], rng: &mut impl Rng) -> Vec<f64> {
    let mut spec = spectrum.to_vec();
    let n = spec.len();
    for k in 1..n.div_ceil(2) {
        let phi = rng.gen::<f64>() * 2.0 * PI;
        let c = Complex::from_polar(spec[k].norm(), phi);
        spec[k] = c;
        spec[n - k] = c.conj();
    }
    inverse_real(spec)
}

/// Prediction error of the data against up to `n_surrogates` phase-randomised surrogates,
/// stopping at the first that predicts at least as well as the data (module docs).
fn surrogate_test(s: &[f64], cfg: &PoincareConfig) -> SurrogateTest {
    let mut rng = rand::rngs::StdRng::seed_from_u64(cfg.seed);
    let e0 = prediction_error(s);
    let spectrum = forward_real(s);
    let mut errs = Vec::with_capacity(cfg.n_surrogates);
    for _ in 0..cfg.n_surrogates {
        let e = prediction_error(&phase_randomised(&spectrum, &mut rng));
        errs.push(e);
        if e <= e0 {
            break;
        }
    }
    sequential_outcome(e0, errs, cfg.n_surrogates)
}

/// The test's outcome from the data's error `e0` and the surrogates' errors in the order
/// computed (the last possibly the first not beaten) out of `n` planned.
fn sequential_outcome(e0: f64, errs: Vec<f64>, n: usize) -> SurrogateTest {
    let beaten_all = errs.len() == n && errs.iter().all(|&e| e > e0);
    let p_value = if beaten_all {
        1.0 / (n + 1) as f64
    } else {
        1.0 / errs.len().max(1) as f64
    };
    SurrogateTest {
        prediction_error: e0,
        p_value,
        rejects_linear_noise: beaten_all && n > 0,
        surrogate_errors: errs,
    }
}

#[cfg(test)]
mod tests {

    /// The grid (and the former sorted sweep) find the brute-force neighbours: the same error
    /// bit for bit on noise, on a periodic series (many exact ties), on a chaotic map, on
    /// quantised noise, on a constant, on a line (one-dimensional clouds) and on Gaussian noise.
    #[test]
    fn prediction_error_sweep_equals_brute_force() {
        use rand::SeedableRng;
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let noise: Vec<f64> = (0..1500).map(|_| rand::Rng::gen::<f64>(&mut rng)).collect();
        let periodic: Vec<f64> = (0..800).map(|i| [0.0, 1.0, 0.5, -1.0][i % 4]).collect();
        let mut x = 0.3;
        let logistic: Vec<f64> = (0..1200)
            .map(|_| {
                x = 4.0 * x * (1.0 - x);
                x
            })
            .collect();
        let quantised: Vec<f64> = noise.iter().map(|v| (v * 8.0).round()).collect();
        let constant = vec![0.25; 300];
        let line: Vec<f64> = (0..500).map(|i| i as f64).collect();
        // Gaussian (Box-Muller): a cloud dense at its centre and sparse at the grid's edges,
        // where the clearance bound stops the rings early.
        let gaussian: Vec<f64> = noise
            .chunks_exact(2)
            .map(|p| (-2.0 * (1.0 - p[0]).ln()).sqrt() * (2.0 * std::f64::consts::PI * p[1]).cos())
            .collect();
        // Cauchy: tails so far out that the cells across the interquartile range reach their
        // cap, and most of the grid is empty.
        let heavy: Vec<f64> = noise
            .iter()
            .map(|p| (std::f64::consts::PI * (p - 0.5)).tan())
            .collect();
        for s in [
            &noise, &periodic, &logistic, &quantised, &constant, &line, &gaussian, &heavy,
        ] {
            let brute = super::prediction_error_brute_force(s).to_bits();
            assert_eq!(super::prediction_error(s).to_bits(), brute);
            assert_eq!(super::prediction_error_sweep(s).to_bits(), brute);
        }
        // Small series (one cell, few rings) and every length near the minimum.
        for n in 8..40 {
            let s = &noise[..n];
            assert_eq!(
                super::prediction_error(s).to_bits(),
                super::prediction_error_brute_force(s).to_bits(),
                "n {n}"
            );
        }
    }

    #[test]
    fn forcing_section_is_one_point_for_a_repeating_revolution_and_a_cloud_otherwise() {
        let (rev, per_mesh) = (400, 4);
        let periodic: Vec<f64> = (0..rev * 20)
            .map(|i| (2.0 * std::f64::consts::PI * (i % rev) as f64 / rev as f64 * 7.0).sin())
            .collect();
        let f = forcing_section(&periodic, rev, per_mesh, &PoincareConfig::default()).unwrap();
        assert_eq!((f.n_points, f.distinct_points), (20, 1));
        assert!(f.spread < 1e-9);
        // Each revolution starts from a different phase: a cloud of distinct points.
        let drifting: Vec<f64> = (0..rev * 20)
            .map(|i| (2.0 * std::f64::consts::PI * i as f64 / rev as f64 * 7.37).sin())
            .collect();
        let f = forcing_section(&drifting, rev, per_mesh, &PoincareConfig::default()).unwrap();
        assert!(f.distinct_points > 5 && f.spread > 0.5, "{f:?}");
        assert!(forcing_section(
            &periodic[..2 * rev],
            rev,
            per_mesh,
            &PoincareConfig::default()
        )
        .is_none());
    }

    use super::*;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn periodic_signal_gives_tight_clusters_and_no_chaos() {
        // Mesh period of 16 samples, a period-2 modulation: two clusters.
        let m = 16;
        let a: Vec<f64> = (0..m * 1200)
            .map(|i| {
                let th = 2.0 * PI * i as f64 / m as f64;
                let period2 = if (i / m) % 2 == 0 { 1.0 } else { 1.3 };
                period2 * th.cos() + 0.3 * (2.0 * th).sin()
            })
            .collect();
        let f = poincare_features(&a, m, &PoincareConfig::default()).unwrap();
        assert_eq!(f.clusters, 2, "{f:?}");
        assert!(f.clusters_stable && f.spread < 1e-9, "{f:?}");
        assert!(!f.chaotic);
        assert_eq!(f.delay_samples, 4);
    }

    #[test]
    fn noise_has_k_near_one_but_is_not_called_chaotic() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let g = Normal::new(0.0, 1.0).unwrap();
        let a: Vec<f64> = (0..16 * 1500).map(|_| g.sample(&mut rng)).collect();
        let f = poincare_features(&a, 16, &PoincareConfig::default()).unwrap();
        assert!(f.zero_one_k.unwrap() > 0.8, "{f:?}");
        assert!(!f.chaotic, "{:?}", f.surrogate);
        assert!(f.spread > 1.0, "{f:?}");
    }

    /// The full test's errors: all `n_surrogates`, in the sequential test's random order.
    fn all_surrogate_errors(s: &[f64], cfg: &PoincareConfig) -> (f64, Vec<f64>) {
        let mut rng = rand::rngs::StdRng::seed_from_u64(cfg.seed);
        let spectrum = forward_real(s);
        let errs = (0..cfg.n_surrogates)
            .map(|_| prediction_error(&phase_randomised(&spectrum, &mut rng)))
            .collect();
        (prediction_error(s), errs)
    }

    /// The sequential test decides as the full rank test, keeps the full test's errors up to
    /// the first not beaten, and reports Besag and Clifford's p-value: on noise (it stops
    /// early, for several seeds) and on the logistic map (it runs all 19, p = 1/20).
    #[test]
    fn the_sequential_surrogate_test_decides_as_the_full_test() {
        let g = Normal::new(0.0, 1.0).unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let noise: Vec<f64> = (0..1500).map(|_| g.sample(&mut rng)).collect();
        let mut v = 0.3;
        let logistic: Vec<f64> = (0..1500)
            .map(|_| {
                v = 3.9 * v * (1.0 - v);
                v
            })
            .collect();
        let mut stopped_early = 0;
        for (series, seed) in [
            (&noise, 1),
            (&noise, 2),
            (&noise, 3),
            (&noise, 4),
            (&logistic, 1),
        ] {
            let cfg = PoincareConfig {
                seed,
                ..PoincareConfig::default()
            };
            let (e0, all) = all_surrogate_errors(series, &cfg);
            let test = surrogate_test(series, &cfg);
            let first_not_beaten = all.iter().position(|&e| e <= e0);
            let run = first_not_beaten.map_or(all.len(), |k| k + 1);
            assert_eq!(test.prediction_error, e0);
            assert_eq!(test.surrogate_errors, all[..run]);
            assert_eq!(test.rejects_linear_noise, first_not_beaten.is_none());
            let p = match first_not_beaten {
                Some(k) => 1.0 / (k + 1) as f64,
                None => 1.0 / 20.0,
            };
            assert_eq!(test.p_value, p, "{test:?}");
            stopped_early += usize::from(run < all.len());
        }
        assert_eq!(
            stopped_early, 4,
            "noise stops early, the logistic map does not"
        );
    }

    #[test]
    fn logistic_map_section_is_chaotic_by_the_surrogate_test() {
        // Section samples from the logistic map at r = 3.9, each held for one mesh period.
        let mut v = 0.3;
        let mut a = Vec::new();
        for _ in 0..1500 {
            v = 3.9 * v * (1.0 - v);
            a.extend(std::iter::repeat_n(v, 8));
        }
        let f = poincare_features(&a, 8, &PoincareConfig::default()).unwrap();
        assert!(f.zero_one_k.unwrap() > 0.8, "{f:?}");
        let s = f.surrogate.as_ref().unwrap();
        assert!(s.prediction_error < 0.3, "{s:?}");
        assert!(f.chaotic, "{s:?}");
    }
}
