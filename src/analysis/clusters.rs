//! Cluster counting for 2-D point clouds (Poincaré-section points).
//!
//! The linking radius is relative to the cloud's size,
//! `ε = max(rel_tol · diam, abs_tol)` with `diam = max_{i,j} ‖p_i − p_j‖`, so the
//! result does not depend on the units of the section coordinates.
//!
//! Two complementary counts are reported:
//!
//! * `clusters` — connected components of the graph "`‖p_i − p_j‖ ≤ ε`"
//!   (single-linkage clustering at cut height `ε`; Sibson, "SLINK: an optimally
//!   efficient algorithm for the single-link cluster method", Comput. J. 16 (1973)).
//!   A period-`k` orbit gives `k`; a densely sampled closed curve (quasi-periodic
//!   torus section) or a connected chaotic attractor gives **one** cluster.
//! * `distinct_points` — leader clustering (Hartigan, *Clustering Algorithms*, 1975):
//!   scanning the points in input order, a point becomes a new representative when it
//!   is farther than `ε` from every earlier representative. A period-`k` orbit gives
//!   `k`; a curve of length `L` gives ≈ `L/ε` (many), a repeated point gives 1.
//!   Representatives are compared rather than all earlier points because an ordered,
//!   densely sampled curve would otherwise chain into a single "distinct" point.
//!
//! Together they separate period-`k` (both = k, `spread` ≈ 0), a closed curve
//! (1 cluster, many distinct points) and scattered/chaotic sections.

use super::plane_grid::PlaneGrid;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use thiserror::Error;

/// Errors reported by [`cluster_points`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ClusterError {
    /// No points were supplied.
    #[error("no points to cluster")]
    Empty,
    /// A coordinate is NaN or infinite.
    #[error("point {index} has a non-finite coordinate")]
    NonFinite {
        /// Index of the offending point.
        index: usize,
    },
    /// A tolerance is negative or not finite.
    #[error(
        "tolerances must be finite and non-negative (rel_tol = {rel_tol}, abs_tol = {abs_tol})"
    )]
    InvalidTolerance {
        /// Relative tolerance supplied.
        rel_tol: f64,
        /// Absolute tolerance supplied.
        abs_tol: f64,
    },
}

/// Linking tolerance, `ε = max(rel_tol · diameter, abs_tol)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClusterOptions {
    /// Tolerance relative to the cloud's diameter (default 1e-3).
    pub rel_tol: f64,
    /// Absolute floor on `ε` (default 0). Set it to the integration accuracy: without
    /// it, a fixed point with round-off jitter has a tiny diameter and its jitter
    /// would look like a spread-out cloud.
    pub abs_tol: f64,
}

impl Default for ClusterOptions {
    fn default() -> Self {
        Self {
            rel_tol: 1e-3,
            abs_tol: 0.0,
        }
    }
}

/// Result of [`cluster_points`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClusterReport {
    /// Number of single-linkage clusters at radius `epsilon`.
    pub clusters: usize,
    /// Number of leader representatives at radius `epsilon`.
    pub distinct_points: usize,
    /// Cloud diameter `max ‖p_i − p_j‖`.
    pub diameter: f64,
    /// Linking radius actually used.
    pub epsilon: f64,
    /// `sqrt(mean_i ‖p_i − c(p_i)‖²) / diameter`, `c` = centroid of `p_i`'s cluster
    /// (0 when the diameter is 0). ≈ 0 for tight period-k clusters.
    pub spread: f64,
    /// Cluster label of every input point, labels `0…clusters−1` in order of first
    /// appearance.
    pub labels: Vec<usize>,
    /// Number of points in each cluster, indexed by label.
    pub cluster_sizes: Vec<usize>,
}

/// Clusters 2-D points (single linkage + leader count, see module docs).
///
/// Diameter via convex hull (`O(n log n)`), linking and the leader count through a
/// [`PlaneGrid`] of cells `ε` wide (pairs in neighbouring cells only: `O(n)` for
/// well-spread clouds, `O(n²)` worst case); comfortable for `n` up to ~10⁴.
pub fn cluster_points(
    points: &[[f64; 2]],
    opts: &ClusterOptions,
) -> Result<ClusterReport, ClusterError> {
    validate(points, opts)?;
    let diameter = diameter(points);
    let epsilon = (opts.rel_tol * diameter).max(opts.abs_tol);
    let labels = single_linkage_labels(points, epsilon);
    let n_clusters = labels.iter().max().map_or(0, |m| m + 1);
    let (cluster_sizes, spread_abs) = sizes_and_spread(points, &labels, n_clusters);
    Ok(ClusterReport {
        clusters: n_clusters,
        distinct_points: leader_count(points, epsilon),
        diameter,
        epsilon,
        spread: if diameter > 0.0 {
            spread_abs / diameter
        } else {
            0.0
        },
        labels,
        cluster_sizes,
    })
}

fn validate(points: &[[f64; 2]], opts: &ClusterOptions) -> Result<(), ClusterError> {
    let tol_ok = |t: f64| t.is_finite() && t >= 0.0;
    if !(tol_ok(opts.rel_tol) && tol_ok(opts.abs_tol)) {
        return Err(ClusterError::InvalidTolerance {
            rel_tol: opts.rel_tol,
            abs_tol: opts.abs_tol,
        });
    }
    if points.is_empty() {
        return Err(ClusterError::Empty);
    }
    match points
        .iter()
        .position(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        Some(index) => Err(ClusterError::NonFinite { index }),
        None => Ok(()),
    }
}

fn dist2(a: &[f64; 2], b: &[f64; 2]) -> f64 {
    let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
    dx * dx + dy * dy
}

/// Diameter `max ‖p_i − p_j‖`: the farthest pair lies on the convex hull, so only
/// hull vertices (Andrew's monotone chain) are compared pairwise.
pub fn diameter(points: &[[f64; 2]]) -> f64 {
    let hull = convex_hull(points);
    let mut best = 0.0f64;
    for (i, a) in hull.iter().enumerate() {
        for b in &hull[i + 1..] {
            best = best.max(dist2(a, b));
        }
    }
    best.sqrt()
}

fn cross(o: &[f64; 2], a: &[f64; 2], b: &[f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Andrew's monotone chain; collinear points are dropped.
fn convex_hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut sorted = points.to_vec();
    sorted.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    sorted.dedup();
    if sorted.len() < 3 {
        return sorted;
    }
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * sorted.len());
    half_hull(&mut hull, sorted.iter());
    half_hull(&mut hull, sorted.iter().rev());
    hull
}

/// Appends one monotone chain (lower for ascending x, upper for descending x).
fn half_hull<'a>(hull: &mut Vec<[f64; 2]>, points: impl Iterator<Item = &'a [f64; 2]>) {
    let start = hull.len();
    for p in points {
        while hull.len() >= start + 2
            && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], p) <= 0.0
        {
            hull.pop();
        }
        hull.push(*p);
    }
    hull.pop(); // the chain's last point starts the other chain
}

/// Union–find with path halving and union by size.
struct DisjointSets {
    parent: Vec<usize>,
    size: Vec<usize>,
}

impl DisjointSets {
    fn new(n: usize) -> Self {
        Self {
            parent: (0..n).collect(),
            size: vec![1; n],
        }
    }

    fn find(&mut self, mut i: usize) -> usize {
        while self.parent[i] != i {
            self.parent[i] = self.parent[self.parent[i]];
            i = self.parent[i];
        }
        i
    }

    /// Each element's set as a label 0, 1, … in order of the sets' first elements.
    fn labels(&mut self) -> Vec<usize> {
        let n = self.parent.len();
        let mut root_label = vec![usize::MAX; n];
        let mut next = 0;
        (0..n)
            .map(|i| {
                let root = self.find(i);
                if root_label[root] == usize::MAX {
                    root_label[root] = next;
                    next += 1;
                }
                root_label[root]
            })
            .collect()
    }

    fn union(&mut self, a: usize, b: usize) {
        let (mut ra, mut rb) = (self.find(a), self.find(b));
        if ra == rb {
            return;
        }
        if self.size[ra] < self.size[rb] {
            std::mem::swap(&mut ra, &mut rb);
        }
        self.parent[rb] = ra;
        self.size[ra] += self.size[rb];
    }
}

/// Single-linkage components at radius `eps`. Labels are renumbered in order of first
/// appearance.
///
/// In a [`PlaneGrid`] of cells a little narrower than ε/√2 any two points of a cell are within
/// ε, so each cell is linked whole at once; two cells then need one close pair between them,
/// and none is sought once they are joined. Points within ε lie at most two such cells apart
/// along each axis (ε/w < 1.5). Where that grid would be too fine (ε far below the cloud's
/// extent, or 0), the pairs of cells ε wide are compared one by one instead.
fn single_linkage_labels(points: &[[f64; 2]], eps: f64) -> Vec<usize> {
    let eps2 = eps * eps;
    let close = |i: usize, j: usize| dist2(&points[i], &points[j]) <= eps2;
    let mut sets = DisjointSets::new(points.len());
    let width = eps * std::f64::consts::FRAC_1_SQRT_2 * (1.0 - LINKED_CELL_MARGIN);
    match PlaneGrid::with_cell_width(points, width) {
        Some(grid) => {
            for cell in grid.occupied_cells() {
                cell[1..].iter().for_each(|&j| sets.union(cell[0], j));
            }
            grid.for_each_cell_pair(2, |a, b| {
                if sets.find(a[0]) == sets.find(b[0]) {
                    return;
                }
                let link = a
                    .iter()
                    .find_map(|&i| b.iter().find(|&&j| close(i, j)).map(|&j| (i, j)));
                if let Some((i, j)) = link {
                    sets.union(i, j);
                }
            });
        }
        None => PlaneGrid::new(points, eps).for_each_near_pair(|i, j| {
            if close(i, j) {
                sets.union(i, j);
            }
        }),
    }
    sets.labels()
}

/// Relative narrowing of the linked cells below ε/√2: their diagonal stays below ε by far
/// more than the rounding of a point's cell and of its squared distances.
const LINKED_CELL_MARGIN: f64 = 1e-9;

/// Cluster sizes and the RMS distance of points from their cluster centroid.
fn sizes_and_spread(points: &[[f64; 2]], labels: &[usize], n_clusters: usize) -> (Vec<usize>, f64) {
    let mut sizes = vec![0usize; n_clusters];
    let mut centroids = vec![[0.0f64; 2]; n_clusters];
    for (p, &l) in points.iter().zip(labels) {
        sizes[l] += 1;
        centroids[l][0] += p[0];
        centroids[l][1] += p[1];
    }
    for (c, &s) in centroids.iter_mut().zip(&sizes) {
        c[0] /= s as f64;
        c[1] /= s as f64;
    }
    let sum: f64 = points
        .iter()
        .zip(labels)
        .map(|(p, &l)| dist2(p, &centroids[l]))
        .sum();
    (sizes, (sum / points.len() as f64).sqrt())
}

/// Leader count: points farther than `eps` from every earlier representative. The
/// representatives are kept by the [`PlaneGrid`] cell they fall in, and a point is compared
/// with those of the 3 × 3 cells around its own, which hold every one within `eps`.
fn leader_count(points: &[[f64; 2]], eps: f64) -> usize {
    let eps2 = eps * eps;
    let grid = PlaneGrid::new(points, eps);
    let mut leaders: HashMap<usize, Vec<[f64; 2]>> = HashMap::new();
    let mut count = 0;
    for p in points {
        let near = grid.cells_around(p).any(|c| {
            leaders
                .get(&c)
                .is_some_and(|ls| ls.iter().any(|l| dist2(l, p) <= eps2))
        });
        if !near {
            leaders.entry(grid.cell_of(p)).or_default().push(*p);
            count += 1;
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{rngs::StdRng, Rng, SeedableRng};
    use std::f64::consts::PI;

    #[test]
    fn well_separated_blobs() {
        let mut rng = StdRng::seed_from_u64(7);
        let centres = [
            [0.0, 0.0],
            [10.0, 0.0],
            [0.0, 10.0],
            [10.0, 10.0],
            [5.0, 5.0],
        ];
        let points: Vec<[f64; 2]> = (0..1000)
            .map(|i| {
                let c = centres[i % centres.len()];
                [
                    c[0] + rng.gen_range(-0.01..0.01),
                    c[1] + rng.gen_range(-0.01..0.01),
                ]
            })
            .collect();
        let opts = ClusterOptions {
            rel_tol: 0.01,
            abs_tol: 0.0,
        };
        let r = cluster_points(&points, &opts).expect("valid");
        println!(
            "blobs: {} clusters, {} distinct, spread {:.2e}",
            r.clusters, r.distinct_points, r.spread
        );
        assert_eq!(r.clusters, 5);
        assert_eq!(r.distinct_points, 5);
        assert_eq!(r.cluster_sizes, vec![200; 5]);
        assert!(r.spread < 1e-3);
        assert!((r.diameter - 200f64.sqrt()).abs() < 0.05);
    }

    #[test]
    fn repeated_point_is_one_cluster() {
        let r = cluster_points(&[[1.5, -2.0]; 50], &ClusterOptions::default()).expect("valid");
        assert_eq!((r.clusters, r.distinct_points), (1, 1));
        assert_eq!((r.diameter, r.spread), (0.0, 0.0));
    }

    /// The grid's linkage labels and leader count equal the all-pairs definitions exactly:
    /// a noise cloud, clusters with chained points, a lattice on the cell edges, and radii
    /// below, at and above the points' spacing.
    #[test]
    fn grid_linkage_and_leaders_equal_all_pairs() {
        fn all_pairs_labels(points: &[[f64; 2]], eps: f64) -> Vec<usize> {
            let mut sets = DisjointSets::new(points.len());
            for i in 0..points.len() {
                for j in i + 1..points.len() {
                    if dist2(&points[i], &points[j]) <= eps * eps {
                        sets.union(i, j);
                    }
                }
            }
            sets.labels()
        }
        fn all_leaders(points: &[[f64; 2]], eps: f64) -> usize {
            let mut leaders: Vec<[f64; 2]> = Vec::new();
            for p in points {
                if !leaders.iter().any(|l| dist2(l, p) <= eps * eps) {
                    leaders.push(*p);
                }
            }
            leaders.len()
        }
        let mut rng = StdRng::seed_from_u64(11);
        let noise: Vec<[f64; 2]> = (0..1500)
            .map(|_| [rng.gen::<f64>() - 0.5, 2.0 * rng.gen::<f64>()])
            .collect();
        let blobs: Vec<[f64; 2]> = (0..900)
            .map(|k| {
                let c = (k % 3) as f64;
                [c + 0.05 * rng.gen::<f64>(), -c + 0.05 * rng.gen::<f64>()]
            })
            .collect();
        let lattice: Vec<[f64; 2]> = (0..625)
            .map(|k| [0.04 * (k % 25) as f64, 0.04 * (k / 25) as f64])
            .collect();
        // A dense core with a sparse halo, where most cells are linked whole.
        let core: Vec<[f64; 2]> = (0..2000)
            .map(|k| {
                let r = if k % 10 == 0 { 1.0 } else { 0.05 } * rng.gen::<f64>().sqrt();
                let a = 2.0 * PI * rng.gen::<f64>();
                [r * a.cos(), r * a.sin()]
            })
            .collect();
        // 0.01 over the noise's extent of 2 needs more than 256 cells of ε/√2 a side, as 0 does:
        // those take the pair-by-pair path; the lattice's diagonal is 0.04·√2.
        for points in [&noise, &blobs, &lattice, &core] {
            for eps in [
                0.0,
                0.01,
                0.04,
                0.04 * std::f64::consts::SQRT_2,
                0.05,
                0.3,
                10.0,
            ] {
                assert_eq!(
                    single_linkage_labels(points, eps),
                    all_pairs_labels(points, eps),
                    "eps {eps}"
                );
                assert_eq!(
                    leader_count(points, eps),
                    all_leaders(points, eps),
                    "eps {eps}"
                );
            }
        }
    }

    fn circle(n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| {
                let t = 2.0 * PI * i as f64 / n as f64;
                [3.0 + 2.0 * t.cos(), -1.0 + 2.0 * t.sin()]
            })
            .collect()
    }

    #[test]
    fn dense_circle_is_one_cluster_with_many_distinct_points() {
        // Neighbour spacing 2π·2/400 ≈ 0.031 = 0.0079·diam < ε = 0.02·diam.
        let opts = ClusterOptions {
            rel_tol: 0.02,
            abs_tol: 0.0,
        };
        let r = cluster_points(&circle(400), &opts).expect("valid");
        println!(
            "circle tol 0.02: {} clusters, {} distinct, spread {:.3}",
            r.clusters, r.distinct_points, r.spread
        );
        assert_eq!(r.clusters, 1);
        assert!(r.distinct_points > 50, "{}", r.distinct_points);
        assert!((r.spread - 0.5).abs() < 1e-3); // radius / diameter
    }

    #[test]
    fn sparse_circle_points_are_all_distinct() {
        let r = cluster_points(&circle(400), &ClusterOptions::default()).expect("valid");
        assert_eq!((r.clusters, r.distinct_points), (400, 400));
        assert!((r.diameter - 4.0).abs() < 1e-12);
    }

    #[test]
    fn absolute_floor_merges_jitter() {
        let points = [[1.0, 1.0], [1.0 + 1e-13, 1.0], [1.0, 1.0 - 1e-13]];
        let rel = cluster_points(&points, &ClusterOptions::default()).expect("valid");
        assert_eq!(rel.clusters, 3);
        let opts = ClusterOptions {
            rel_tol: 1e-3,
            abs_tol: 1e-9,
        };
        assert_eq!(cluster_points(&points, &opts).expect("valid").clusters, 1);
    }

    #[test]
    fn invalid_inputs_are_errors() {
        let opts = ClusterOptions::default();
        assert_eq!(cluster_points(&[], &opts), Err(ClusterError::Empty));
        assert_eq!(
            cluster_points(&[[0.0, 0.0], [f64::NAN, 1.0]], &opts),
            Err(ClusterError::NonFinite { index: 1 })
        );
        let bad = ClusterOptions {
            rel_tol: -1.0,
            abs_tol: 0.0,
        };
        assert!(matches!(
            cluster_points(&[[0.0, 0.0]], &bad),
            Err(ClusterError::InvalidTolerance { .. })
        ));
    }
}
