//! Grassberger–Procaccia correlation dimension of a point cloud.
//!
//! For `N` points `x_i ∈ ℝ^m` the correlation sum is
//!
//! ```text
//! C(r) = 2 / (N (N − 1)) · Σ_{i<j} Θ(r − ‖x_i − x_j‖)     (Euclidean norm)
//! ```
//!
//! and `C(r) ∝ r^{D₂}` in the scaling region, so `D₂` is the least-squares slope of
//! `ln C` against `ln r` there. References: P. Grassberger, I. Procaccia, "Measuring
//! the strangeness of strange attractors", Physica D 9 (1983) 189–208; "Characterization
//! of strange attractors", Phys. Rev. Lett. 50 (1983) 346–349.
//!
//! Scaling region (default): `r ∈ [0.005, 0.1] · diam`. Above ~0.1·diam the finite
//! extent of the set bends `C(r)` over (edge effects: a unit square already has a
//! local slope of ≈ 1.87 at `r` = 0.1·diam), below ~0.005·diam the pair counts of a
//! few thousand points get noisy. For small data sets raise `fit_min_frac`; radii
//! with `C(r) = 0` are skipped. Points can be given flat (`dim` coordinates per
//! point, e.g. a delay embedding, see [`delay_embedding`]) or as `[f64; D]`.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Errors reported by the correlation-dimension estimator.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CorrelationDimError {
    /// Fewer than three points (no slope can be fitted).
    #[error("need at least 3 points, got {0}")]
    TooFewPoints(usize),
    /// `dim` is zero or the flat buffer length is not a multiple of it.
    #[error("flat buffer of length {len} is not a whole number of {dim}-D points")]
    DimensionMismatch {
        /// Buffer length.
        len: usize,
        /// Point dimension.
        dim: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("coordinate {index} is not finite")]
    NonFinite {
        /// Index into the flat buffer.
        index: usize,
    },
    /// All points coincide.
    #[error("all points coincide (diameter 0)")]
    ZeroDiameter,
    /// Options are inconsistent.
    #[error("invalid options: {0}")]
    InvalidOptions(&'static str),
    /// Fewer than two radii with `C(r) > 0` inside the fit range.
    #[error("only {0} radii with C(r) > 0 in the fit range; use more points or a wider range")]
    NoScalingRegion(usize),
    /// Invalid embedding parameters for [`delay_embedding`].
    #[error("series of length {len} too short for embedding m = {m}, tau = {tau}")]
    InvalidEmbedding {
        /// Series length.
        len: usize,
        /// Embedding dimension.
        m: usize,
        /// Delay.
        tau: usize,
    },
}

/// Settings of [`correlation_dimension`]; radii are fractions of the diameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CorrelationDimOptions {
    /// Number of log-spaced radii at which `C(r)` is reported (default 40).
    pub n_radii: usize,
    /// Smallest reported radius / diameter (default 1e-3).
    pub r_min_frac: f64,
    /// Largest reported radius / diameter (default 1).
    pub r_max_frac: f64,
    /// Lower end of the fit (scaling) region / diameter (default 0.005).
    pub fit_min_frac: f64,
    /// Upper end of the fit (scaling) region / diameter (default 0.1).
    pub fit_max_frac: f64,
}

impl Default for CorrelationDimOptions {
    fn default() -> Self {
        Self {
            n_radii: 40,
            r_min_frac: 1e-3,
            r_max_frac: 1.0,
            fit_min_frac: 0.005,
            fit_max_frac: 0.1,
        }
    }
}

/// Result of [`correlation_dimension`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CorrelationDimResult {
    /// Estimated correlation dimension `D₂` (fitted slope).
    pub dimension: f64,
    /// Coefficient of determination of the fit (≈ 1 for a clean power law).
    pub r_squared: f64,
    /// Number of radii used in the fit.
    pub n_fit: usize,
    /// Cloud diameter `max ‖x_i − x_j‖`.
    pub diameter: f64,
    /// Radii `r` (log-spaced, absolute units).
    pub radii: Vec<f64>,
    /// `C(r)` at each radius.
    pub correlation_sum: Vec<f64>,
}

/// Correlation dimension of `[f64; D]` points (Grassberger & Procaccia 1983).
pub fn correlation_dimension_points<const D: usize>(
    points: &[[f64; D]],
    opts: &CorrelationDimOptions,
) -> Result<CorrelationDimResult, CorrelationDimError> {
    correlation_dimension(points.as_flattened(), D, opts)
}

/// Correlation dimension of `coords.len() / dim` points stored row-major
/// (Grassberger & Procaccia 1983): `C(r)` at log-spaced radii, then the
/// least-squares slope of `ln C(r)` vs `ln r` over the fit region.
/// Cost `O(N² m)` (two passes over all pairs, no pair storage).
pub fn correlation_dimension(
    coords: &[f64],
    dim: usize,
    opts: &CorrelationDimOptions,
) -> Result<CorrelationDimResult, CorrelationDimError> {
    let (diameter, radii) = diameter_and_radii(coords, dim, opts)?;
    let correlation_sum = correlation_sums(coords, dim, &radii);
    let (dimension, r_squared, n_fit) = fit_slope(&radii, &correlation_sum, diameter, opts)?;
    Ok(CorrelationDimResult {
        dimension,
        r_squared,
        n_fit,
        diameter,
        radii,
        correlation_sum,
    })
}

/// [`correlation_dimension_points`]' dimension alone, equal bit for bit, counting only the
/// pairs that the fit can see: the slope uses `C(r)` at radii up to `fit_max_frac` of the
/// diameter, and `C(r)` there counts only pairs closer than `r`, so the points are swept in
/// order of their first coordinate and pairs farther apart than that in it alone are never
/// visited.
pub fn correlation_dimension_of_points<const D: usize>(
    points: &[[f64; D]],
    opts: &CorrelationDimOptions,
) -> Result<f64, CorrelationDimError> {
    let coords = points.as_flattened();
    let (diameter, radii) = diameter_and_radii(coords, D, opts)?;
    let mut sorted: Vec<[f64; D]> = points.to_vec();
    sorted.sort_by(|a, b| a[0].total_cmp(&b[0]));
    // Only the radii that the fit reads need their sums: those inside its region.
    let (fit_lo, fit_hi) = fit_bounds(diameter, opts);
    let first = radii.partition_point(|&r| r < fit_lo);
    let end = radii.partition_point(|&r| r <= fit_hi).max(first);
    let counts = swept_pair_counts(&sorted, &radii[first..end]);
    let n = points.len() as f64;
    let pairs = n * (n - 1.0) / 2.0;
    let mut correlation_sum = vec![0.0; radii.len()];
    for (c, &count) in correlation_sum[first..end].iter_mut().zip(&counts) {
        *c = count as f64 / pairs;
    }
    fit_slope(&radii, &correlation_sum, diameter, opts).map(|(d, _, _)| d)
}

/// Radii compared with each pair at once by [`swept_pair_counts`]: four AVX registers.
const RADIUS_LANES: usize = 16;

/// For each of `radii` (ascending), the pairs of `points` (sorted by their first coordinate)
/// not farther apart than it, `C(r)·N(N−1)/2`.
///
/// Squared distances are compared with, for each radius, the largest double whose rounded
/// root is within it ([`largest_square_within`]), so no root per pair; each pair is compared
/// with [`RADIUS_LANES`] radii at once, the counts kept in registers: no branch and no
/// histogram in memory (whose increments of the same few bins form a chain through the
/// store). Pairs farther apart in the first coordinate than the largest radius of a group are
/// never visited. One sweep per group of radii; the counts are exact integers.
fn swept_pair_counts<const D: usize>(points: &[[f64; D]], radii: &[f64]) -> Vec<u64> {
    let mut counts = Vec::with_capacity(radii.len());
    for group in radii.chunks(RADIUS_LANES) {
        // Padding thresholds below every squared distance count nothing.
        let mut thresholds = [-1.0; RADIUS_LANES];
        for (t, &r) in thresholds.iter_mut().zip(group) {
            *t = largest_square_within(r);
        }
        let limit = group[group.len() - 1];
        #[cfg(target_arch = "x86_64")]
        let lanes = if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the running CPU has AVX2.
            unsafe { sweep_avx2(points, limit, &thresholds) }
        } else {
            sweep(points, limit, &thresholds)
        };
        #[cfg(not(target_arch = "x86_64"))]
        let lanes = sweep(points, limit, &thresholds);
        counts.extend_from_slice(&lanes[..group.len()]);
    }
    counts
}

/// [`sweep`] compiled for AVX2 (the same integer counts).
///
/// # Safety
/// The running CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn sweep_avx2<const D: usize>(
    points: &[[f64; D]],
    limit: f64,
    thresholds: &[f64; RADIUS_LANES],
) -> [u64; RADIUS_LANES] {
    sweep(points, limit, thresholds)
}

/// The pairs of `points` (sorted by their first coordinate) whose squared distance is within
/// each of `thresholds`, visiting only pairs not farther apart than `limit` (at least the
/// largest threshold's root) in the first coordinate: their distance is beyond it.
#[inline(always)]
fn sweep<const D: usize>(
    points: &[[f64; D]],
    limit: f64,
    thresholds: &[f64; RADIUS_LANES],
) -> [u64; RADIUS_LANES] {
    let mut counts = [0u64; RADIUS_LANES];
    let mut end = 0;
    for (i, a) in points.iter().enumerate() {
        end = end.max(i + 1);
        while end < points.len() && points[end][0] - a[0] <= limit {
            end += 1;
        }
        for b in &points[i + 1..end] {
            let d2 = dist2(a, b);
            for (c, &t) in counts.iter_mut().zip(thresholds) {
                *c += u64::from(d2 <= t);
            }
        }
    }
    counts
}

/// The largest double whose correctly rounded square root is at most `r` (r ≥ 0): a squared
/// distance d² is at most it exactly when `d².sqrt() <= r`, since the rounded root is
/// monotone. Found from the rounded r² by stepping an ulp at a time.
fn largest_square_within(r: f64) -> f64 {
    // The adjacent doubles of a non-negative one (its bit pattern ± 1).
    let below = |x: f64| f64::from_bits(x.to_bits() - 1);
    let above = |x: f64| f64::from_bits(x.to_bits() + 1);
    let mut x = r * r;
    while x > 0.0 && x.sqrt() > r {
        x = below(x);
    }
    while above(x).sqrt() <= r {
        x = above(x);
    }
    x
}

/// Delay embedding `y_i = (s_i, s_{i+τ}, …, s_{i+(m−1)τ})` of a scalar series,
/// returned flat (row-major, `m` values per point) for [`correlation_dimension`]
/// (F. Takens, "Detecting strange attractors in turbulence", LNM 898, 1981).
pub fn delay_embedding(
    series: &[f64],
    m: usize,
    tau: usize,
) -> Result<Vec<f64>, CorrelationDimError> {
    let span = m.saturating_sub(1) * tau;
    if m == 0 || tau == 0 || series.len() <= span {
        return Err(CorrelationDimError::InvalidEmbedding {
            len: series.len(),
            m,
            tau,
        });
    }
    let n_points = series.len() - span;
    let mut out = Vec::with_capacity(n_points * m);
    for i in 0..n_points {
        out.extend((0..m).map(|k| series[i + k * tau]));
    }
    Ok(out)
}

fn validate(
    coords: &[f64],
    dim: usize,
    opts: &CorrelationDimOptions,
) -> Result<(), CorrelationDimError> {
    if dim == 0 || !coords.chunks_exact(dim).remainder().is_empty() {
        return Err(CorrelationDimError::DimensionMismatch {
            len: coords.len(),
            dim,
        });
    }
    if coords.len() / dim < 3 {
        return Err(CorrelationDimError::TooFewPoints(coords.len() / dim));
    }
    if let Some(index) = coords.iter().position(|v| !v.is_finite()) {
        return Err(CorrelationDimError::NonFinite { index });
    }
    let ordered = 0.0 < opts.r_min_frac
        && opts.r_min_frac < opts.r_max_frac
        && opts.fit_min_frac < opts.fit_max_frac;
    if !ordered || opts.n_radii < 2 {
        return Err(CorrelationDimError::InvalidOptions(
            "need n_radii ≥ 2, 0 < r_min_frac < r_max_frac, fit_min_frac < fit_max_frac",
        ));
    }
    Ok(())
}

/// The checked input's diameter and the log-spaced radii at which C(r) is counted.
fn diameter_and_radii(
    coords: &[f64],
    dim: usize,
    opts: &CorrelationDimOptions,
) -> Result<(f64, Vec<f64>), CorrelationDimError> {
    validate(coords, dim, opts)?;
    let diameter = if dim == 2 {
        // The farthest pair of a planar cloud are vertices of its convex hull: the same
        // maximum of the same squared distances over the hull's few vertices, O(N log N)
        // instead of all N²/2 pairs (a Poincaré section has 2000 points).
        let points: Vec<[f64; 2]> = coords.chunks_exact(2).map(|p| [p[0], p[1]]).collect();
        super::clusters::diameter(&points)
    } else {
        max_pair_distance(coords, dim)
    };
    if diameter <= 0.0 {
        return Err(CorrelationDimError::ZeroDiameter);
    }
    let radii = log_spaced(
        opts.r_min_frac * diameter,
        opts.r_max_frac * diameter,
        opts.n_radii,
    );
    Ok((diameter, radii))
}

fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

fn max_pair_distance(coords: &[f64], dim: usize) -> f64 {
    let mut best = 0.0f64;
    for (i, a) in coords.chunks_exact(dim).enumerate() {
        for b in coords[(i + 1) * dim..].chunks_exact(dim) {
            best = best.max(dist2(a, b));
        }
    }
    best.sqrt()
}

fn log_spaced(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let step = (hi / lo).ln() / (n - 1) as f64;
    let mut radii: Vec<f64> = (0..n).map(|k| lo * (k as f64 * step).exp()).collect();
    // Exact end point, so that C(diam) = 1 when r_max_frac = 1.
    radii[n - 1] = hi;
    radii
}

/// `C(r_k)` for all radii in one pass: each pair is histogrammed by the first
/// radius that contains it (binary search), then a cumulative sum. Distances (not
/// squared distances) are compared so the farthest pair is counted at `r = diam`.
fn correlation_sums(coords: &[f64], dim: usize, radii: &[f64]) -> Vec<f64> {
    let mut counts = vec![0u64; radii.len() + 1];
    for (i, a) in coords.chunks_exact(dim).enumerate() {
        for b in coords[(i + 1) * dim..].chunks_exact(dim) {
            let d = dist2(a, b).sqrt();
            // First k with d ≤ r_k (Θ(0) = 1 convention: r = d counts).
            counts[radii.partition_point(|&r| r < d)] += 1;
        }
    }
    let n = (coords.len() / dim) as f64;
    let pairs = n * (n - 1.0) / 2.0;
    let mut cumulative = 0u64;
    counts[..radii.len()]
        .iter()
        .map(|&c| {
            cumulative += c;
            cumulative as f64 / pairs
        })
        .collect()
}

/// Ordinary least squares of `ln C` on `ln r` for radii inside the fit region with
/// `C > 0`; returns (slope, R², number of radii used).
/// The fit region's radii bounds: `fit_min_frac` and `fit_max_frac` of the diameter, widened
/// by a small relative slack so that radii generated exactly at the bounds are included.
fn fit_bounds(diameter: f64, opts: &CorrelationDimOptions) -> (f64, f64) {
    (
        opts.fit_min_frac * diameter * (1.0 - 1e-9),
        opts.fit_max_frac * diameter * (1.0 + 1e-9),
    )
}

fn fit_slope(
    radii: &[f64],
    c: &[f64],
    diameter: f64,
    opts: &CorrelationDimOptions,
) -> Result<(f64, f64, usize), CorrelationDimError> {
    let (lo, hi) = fit_bounds(diameter, opts);
    let inside = |r: f64| r >= lo && r <= hi;
    let xy: Vec<(f64, f64)> = radii
        .iter()
        .zip(c)
        .filter(|&(&r, &cv)| inside(r) && cv > 0.0)
        .map(|(&r, &cv)| (r.ln(), cv.ln()))
        .collect();
    if xy.len() < 2 {
        return Err(CorrelationDimError::NoScalingRegion(xy.len()));
    }
    let n = xy.len() as f64;
    let mx = xy.iter().map(|p| p.0).sum::<f64>() / n;
    let my = xy.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = xy.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = xy.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = xy.iter().map(|p| (p.1 - my).powi(2)).sum();
    let slope = sxy / sxx;
    let r_squared = if syy > 0.0 {
        sxy * sxy / (sxx * syy)
    } else {
        1.0
    };
    Ok((slope, r_squared, xy.len()))
}

#[cfg(test)]
mod tests {

    /// A squared distance is within the square threshold of a radius exactly when its root is
    /// within the radius: at and around every threshold and at random.
    #[test]
    fn square_thresholds_compare_as_the_roots() {
        let mut rng = StdRng::seed_from_u64(4);
        let mut radii = log_spaced(1e-3 * 2.7, 2.7, 40);
        radii.extend((0..2000).map(|_| rng.gen::<f64>() * 10.0));
        radii.extend([1.0, 2.0, 0.1, 1e-150, 1e150, f64::MIN_POSITIVE]);
        for r in radii {
            let t = largest_square_within(r);
            assert!(t.sqrt() <= r && t.next_up().sqrt() > r, "{r}");
            let near = [
                t,
                t.next_up(),
                t.next_down(),
                r * r,
                (r * r).next_up(),
                (r * r).next_down(),
            ];
            // Squared distances are never negative (below the smallest radius² is −0's ulp).
            for d2 in near.into_iter().filter(|&d2| d2 >= 0.0) {
                assert_eq!(d2 <= t, d2.sqrt() <= r, "{r} {d2}");
            }
        }
    }

    /// The swept count gives the full count's dimension bit for bit: a noisy cloud, a
    /// circle, a cloud with repeated points and a Gaussian one, for one, two and several
    /// groups of radii, and the same error where one radius is inside the fit region.
    #[test]
    fn dimension_from_the_fit_region_equals_the_full_count() {
        let mut rng = StdRng::seed_from_u64(5);
        let cloud: Vec<[f64; 2]> = (0..1_500)
            .map(|_| [rng.gen(), rng.gen::<f64>() * 0.3])
            .collect();
        let circle: Vec<[f64; 2]> = (0..1_200)
            .map(|k| {
                let a = k as f64 * 0.01;
                [a.cos() + 1e-4 * rng.gen::<f64>(), a.sin()]
            })
            .collect();
        let repeated: Vec<[f64; 2]> = (0..900).map(|k| [(k % 7) as f64, (k % 5) as f64]).collect();
        // Gaussian (Box-Muller): a dense core, where most pairs of the fit region are.
        let gaussian: Vec<[f64; 2]> = (0..1_500)
            .map(|_| {
                let (u, v) = (1.0 - rng.gen::<f64>(), rng.gen::<f64>());
                let r = (-2.0 * u.ln()).sqrt();
                let a = 2.0 * std::f64::consts::PI * v;
                [r * a.cos(), r * a.sin()]
            })
            .collect();
        // One group of radii (the diagnosis's 14), two (the default's 17), several (200
        // radii), and a single radius inside the fit region (no slope either way).
        for opts in [
            CorrelationDimOptions::default(),
            CorrelationDimOptions {
                fit_min_frac: 0.01,
                ..CorrelationDimOptions::default()
            },
            CorrelationDimOptions {
                n_radii: 200,
                ..CorrelationDimOptions::default()
            },
            CorrelationDimOptions {
                n_radii: 3,
                ..CorrelationDimOptions::default()
            },
        ] {
            for pts in [&cloud, &circle, &repeated, &gaussian] {
                let full = correlation_dimension_points(pts, &opts).map(|r| r.dimension);
                let swept = correlation_dimension_of_points(pts, &opts);
                match (full, swept) {
                    (Ok(a), Ok(b)) => assert_eq!(a.to_bits(), b.to_bits()),
                    (a, b) => assert_eq!(a.is_err(), b.is_err(), "{a:?} {b:?}"),
                }
            }
        }
    }
    use super::*;
    use rand::{rngs::StdRng, Rng, SeedableRng};

    /// The hull diameter of planar clouds equals the all-pairs one bit for bit: random,
    /// on a circle, on a grid (ties, collinear hull points), on a line, repeated points.
    #[test]
    fn planar_diameter_by_hull_equals_all_pairs() {
        let mut rng = StdRng::seed_from_u64(5);
        let random: Vec<f64> = (0..2 * 1500).map(|_| rng.gen::<f64>() - 0.3).collect();
        let circle: Vec<f64> = (0..700)
            .flat_map(|k| {
                let a = 2.0 * std::f64::consts::PI * k as f64 / 700.0;
                [3.0 * a.cos(), 3.0 * a.sin()]
            })
            .collect();
        let grid: Vec<f64> = (0..400)
            .flat_map(|k| [(k % 20) as f64 * 0.1, (k / 20) as f64 * 0.1])
            .collect();
        let line: Vec<f64> = (0..300).flat_map(|k| [k as f64, 2.0 * k as f64]).collect();
        let repeated = [1.5, -2.0, 1.5, -2.0, 1.5, -2.0, 0.5, 4.0];
        let opts = CorrelationDimOptions::default();
        for coords in [&random[..], &circle, &grid, &line, &repeated] {
            let (diameter, _) = diameter_and_radii(coords, 2, &opts).unwrap();
            assert_eq!(
                diameter.to_bits(),
                max_pair_distance(coords, 2).to_bits(),
                "{} points",
                coords.len() / 2
            );
        }
    }

    #[test]
    fn line_segment_has_dimension_one() {
        let mut rng = StdRng::seed_from_u64(1);
        // A tilted segment in 3-D: the embedding dimension must not matter.
        let pts: Vec<[f64; 3]> = (0..2_000)
            .map(|_| {
                let t: f64 = rng.gen();
                [t, 2.0 * t - 1.0, 0.5 * t]
            })
            .collect();
        let r =
            correlation_dimension_points(&pts, &CorrelationDimOptions::default()).expect("valid");
        println!(
            "segment: D2 = {:.4} (R² {:.5}, {} radii)",
            r.dimension, r.r_squared, r.n_fit
        );
        assert!((r.dimension - 1.0).abs() < 0.1, "{}", r.dimension);
    }

    #[test]
    fn unit_square_has_dimension_two() {
        let mut rng = StdRng::seed_from_u64(2);
        let pts: Vec<[f64; 2]> = (0..3_000).map(|_| [rng.gen(), rng.gen()]).collect();
        let r =
            correlation_dimension_points(&pts, &CorrelationDimOptions::default()).expect("valid");
        println!(
            "square: D2 = {:.4} (R² {:.5}, {} radii)",
            r.dimension, r.r_squared, r.n_fit
        );
        assert!((r.dimension - 2.0).abs() < 0.15, "{}", r.dimension);
    }

    #[test]
    fn henon_attractor_dimension() {
        let (a, b) = (1.4, 0.3);
        let (mut x, mut y) = (0.1, 0.1);
        for _ in 0..1_000 {
            (x, y) = (1.0 - a * x * x + y, b * x);
        }
        let pts: Vec<[f64; 2]> = (0..5_000)
            .map(|_| {
                (x, y) = (1.0 - a * x * x + y, b * x);
                [x, y]
            })
            .collect();
        let r =
            correlation_dimension_points(&pts, &CorrelationDimOptions::default()).expect("valid");
        println!(
            "Hénon: D2 = {:.4} (R² {:.5}, {} radii)",
            r.dimension, r.r_squared, r.n_fit
        );
        assert!((r.dimension - 1.2).abs() < 0.1, "{}", r.dimension);
    }

    #[test]
    fn correlation_sum_is_monotone_and_reaches_one() {
        let pts: Vec<[f64; 2]> = (0..50).map(|i| [i as f64, (i * i % 7) as f64]).collect();
        let r =
            correlation_dimension_points(&pts, &CorrelationDimOptions::default()).expect("valid");
        assert!(r.correlation_sum.windows(2).all(|w| w[0] <= w[1]));
        assert_eq!(r.correlation_sum.last().copied(), Some(1.0));
    }

    #[test]
    fn delay_embedding_layout() {
        let e = delay_embedding(&[0.0, 1.0, 2.0, 3.0, 4.0], 2, 2).expect("valid");
        assert_eq!(e, vec![0.0, 2.0, 1.0, 3.0, 2.0, 4.0]);
        assert!(delay_embedding(&[0.0, 1.0], 3, 1).is_err());
    }

    #[test]
    fn invalid_inputs_are_errors() {
        let opts = CorrelationDimOptions::default();
        assert_eq!(
            correlation_dimension(&[0.0; 5], 2, &opts),
            Err(CorrelationDimError::DimensionMismatch { len: 5, dim: 2 })
        );
        assert_eq!(
            correlation_dimension(&[0.0; 4], 2, &opts),
            Err(CorrelationDimError::TooFewPoints(2))
        );
        assert_eq!(
            correlation_dimension(&[1.0; 6], 2, &opts),
            Err(CorrelationDimError::ZeroDiameter)
        );
        assert_eq!(
            correlation_dimension(&[0.0, 1.0, f64::NAN, 2.0, 3.0, 4.0], 2, &opts),
            Err(CorrelationDimError::NonFinite { index: 2 })
        );
    }
}
