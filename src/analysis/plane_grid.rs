//! A uniform grid over points of the plane, for the pair estimators that need only the pairs
//! closer than a radius (single linkage and the leader count of [`super::clusters`]): with
//! cells at least that radius wide, every such pair lies in one cell or in two
//! neighbouring ones, so visiting those cells finds all of them, each once, and skips the rest
//! of the N²/2 pairs. The answers are those of the all-pairs loops exactly (the tests compare
//! them); only the work changes.

/// At most this many cells a side: a radius far below the cloud's extent widens the cells
/// instead of growing the table (the answers stay exact, the saving smaller).
const MAX_CELLS_PER_SIDE: usize = 256;

/// Relative margin added to the radius for the cell width, so that the rounding of
/// (x − x₀)/w never puts two points within the radius two cells apart.
const CELL_MARGIN: f64 = 1e-9;

/// Points of the plane sorted into square cells (module docs).
pub struct PlaneGrid {
    origin: [f64; 2],
    width: f64,
    nx: usize,
    ny: usize,
    /// The points of cell c are `order[start[c]..start[c + 1]]`, in index order.
    start: Vec<usize>,
    order: Vec<usize>,
}

impl PlaneGrid {
    /// The grid of `points` (finite) with cells at least `radius` wide.
    pub fn new(points: &[[f64; 2]], radius: f64) -> Self {
        let (lo, hi) = bounds(points);
        let span = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        let mut width = (radius * (1.0 + CELL_MARGIN)).max(span / MAX_CELLS_PER_SIDE as f64);
        if !width.is_finite() || width > span {
            // A radius beyond the extent: two cells a side, all neighbours, hold every pair.
            width = span;
        }
        if width <= 0.0 {
            // All points equal: one cell holds them (the width is finite and not NaN here:
            // the points are finite, and `max` passes over a NaN radius).
            width = 1.0;
        }
        let side = |a: usize| (((hi[a] - lo[a]) / width) as usize + 1).min(MAX_CELLS_PER_SIDE + 1);
        let mut grid = PlaneGrid {
            origin: lo,
            width,
            nx: side(0),
            ny: side(1),
            start: Vec::new(),
            order: Vec::new(),
        };
        grid.sort_points(points);
        grid
    }

    /// The grid of `points` (finite) with cells exactly `width` wide; `None` for a width that
    /// is not positive and finite, or that would take more than 256 cells
    /// a side (where [`PlaneGrid::new`] widens the cells instead).
    pub fn with_cell_width(points: &[[f64; 2]], width: f64) -> Option<Self> {
        if !(width.is_finite() && width > 0.0) {
            return None;
        }
        let (lo, hi) = bounds(points);
        let cells = |a: usize| ((hi[a] - lo[a]) / width).floor() + 1.0;
        if cells(0).max(cells(1)) > MAX_CELLS_PER_SIDE as f64 {
            return None;
        }
        let mut grid = PlaneGrid {
            origin: lo,
            width,
            nx: cells(0) as usize,
            ny: cells(1) as usize,
            start: Vec::new(),
            order: Vec::new(),
        };
        grid.sort_points(points);
        Some(grid)
    }

    /// Counting sort of the point indices by cell.
    fn sort_points(&mut self, points: &[[f64; 2]]) {
        let cells: Vec<usize> = points.iter().map(|p| self.cell_of(p)).collect();
        let mut start = vec![0usize; self.nx * self.ny + 1];
        for &c in &cells {
            start[c + 1] += 1;
        }
        for c in 0..self.nx * self.ny {
            start[c + 1] += start[c];
        }
        let mut next = start.clone();
        let mut order = vec![0usize; points.len()];
        for (i, &c) in cells.iter().enumerate() {
            order[next[c]] = i;
            next[c] += 1;
        }
        self.start = start;
        self.order = order;
    }

    /// (column, row) of the cell holding `p`, clamped to the grid.
    fn column_row(&self, p: &[f64; 2]) -> (usize, usize) {
        // Non-negative inside the bounds; `as` saturates below 0 for a point outside.
        let at = |a: usize, n: usize| (((p[a] - self.origin[a]) / self.width) as usize).min(n - 1);
        (at(0, self.nx), at(1, self.ny))
    }

    /// Index of the cell holding `p` (row-major).
    pub fn cell_of(&self, p: &[f64; 2]) -> usize {
        let (cx, cy) = self.column_row(p);
        cy * self.nx + cx
    }

    /// The indices of the points in cell (cx, cy), in index order.
    fn points_in(&self, cx: usize, cy: usize) -> &[usize] {
        let c = cy * self.nx + cx;
        &self.order[self.start[c]..self.start[c + 1]]
    }

    /// Calls `visit(i, j)` once for each unordered pair of distinct points that share a cell
    /// or lie in neighbouring cells (i before j in the grid's order): among them, every pair
    /// closer than the radius.
    pub fn for_each_near_pair(&self, mut visit: impl FnMut(usize, usize)) {
        // Each cell with itself and with the four neighbours after it (east, and the row
        // above: west, north, east), so that each neighbouring pair of cells is met once.
        const FORWARD: [(isize, isize); 4] = [(1, 0), (-1, 1), (0, 1), (1, 1)];
        for cy in 0..self.ny {
            for cx in 0..self.nx {
                let here = self.points_in(cx, cy);
                for (k, &i) in here.iter().enumerate() {
                    for &j in &here[k + 1..] {
                        visit(i, j);
                    }
                }
                for (dx, dy) in FORWARD {
                    let (Some(nx), Some(ny)) =
                        (cx.checked_add_signed(dx), cy.checked_add_signed(dy))
                    else {
                        continue;
                    };
                    if nx >= self.nx || ny >= self.ny {
                        continue;
                    }
                    for &i in here {
                        for &j in self.points_in(nx, ny) {
                            visit(i, j);
                        }
                    }
                }
            }
        }
    }

    /// The points of each cell that holds any, cell by cell (each in index order).
    pub fn occupied_cells(&self) -> impl Iterator<Item = &[usize]> + '_ {
        self.start
            .windows(2)
            .filter(|w| w[1] > w[0])
            .map(|w| &self.order[w[0]..w[1]])
    }

    /// Calls `visit(a, b)` with the points of each unordered pair of distinct occupied cells
    /// at most `reach` cells apart along each axis, once per pair.
    pub fn for_each_cell_pair(&self, reach: usize, mut visit: impl FnMut(&[usize], &[usize])) {
        let reach = reach as isize;
        // The cells after each one: east on its row, then every column of the rows above.
        let forward: Vec<(isize, isize)> = (1..=reach)
            .map(|dx| (dx, 0))
            .chain((1..=reach).flat_map(|dy| (-reach..=reach).map(move |dx| (dx, dy))))
            .collect();
        for cy in 0..self.ny {
            for cx in 0..self.nx {
                let here = self.points_in(cx, cy);
                if here.is_empty() {
                    continue;
                }
                for &(dx, dy) in &forward {
                    let (Some(x), Some(y)) = (cx.checked_add_signed(dx), cy.checked_add_signed(dy))
                    else {
                        continue;
                    };
                    if x < self.nx && y < self.ny {
                        let there = self.points_in(x, y);
                        if !there.is_empty() {
                            visit(here, there);
                        }
                    }
                }
            }
        }
    }

    /// The cells (by index) of the 3 × 3 block around the cell of `p`, which hold every point
    /// of the grid closer to `p` than the radius.
    pub fn cells_around(&self, p: &[f64; 2]) -> impl Iterator<Item = usize> + '_ {
        let (cx, cy) = self.column_row(p);
        let span = |c: usize, n: usize| c.saturating_sub(1)..=(c + 1).min(n - 1);
        span(cy, self.ny).flat_map(move |y| span(cx, self.nx).map(move |x| y * self.nx + x))
    }
}

/// The lower and upper corners of the points' bounding box (the origin for none).
fn bounds(points: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
    if points.is_empty() {
        return ([0.0; 2], [0.0; 2]);
    }
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in points {
        for a in 0..2 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{rngs::StdRng, Rng, SeedableRng};

    fn dist(a: &[f64; 2], b: &[f64; 2]) -> f64 {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
    }

    /// The near pairs hold every pair closer than the radius exactly once, and no pair twice:
    /// a random cloud, points on cell edges (a lattice of the radius' spacing), a radius far
    /// below the extent (capped cells), repeated points and a zero radius.
    #[test]
    fn near_pairs_hold_every_close_pair_once() {
        let mut rng = StdRng::seed_from_u64(3);
        let cloud: Vec<[f64; 2]> = (0..600)
            .map(|_| [rng.gen::<f64>() * 3.0 - 1.0, rng.gen::<f64>()])
            .collect();
        let lattice: Vec<[f64; 2]> = (0..400)
            .map(|k| [0.1 * (k % 20) as f64, 0.1 * (k / 20) as f64])
            .collect();
        let repeated = vec![[0.5, -0.25]; 30];
        for (points, radius) in [
            (&cloud, 0.07),
            (&cloud, 1e-6),
            (&cloud, 5.0),
            (&lattice, 0.1),
            (&repeated, 0.0),
            (&repeated, 0.3),
        ] {
            let grid = PlaneGrid::new(points, radius);
            let n = points.len();
            let mut seen = vec![0u32; n * n];
            grid.for_each_near_pair(|i, j| {
                assert_ne!(i, j);
                seen[i.min(j) * n + i.max(j)] += 1;
            });
            for i in 0..n {
                for j in i + 1..n {
                    let count = seen[i * n + j];
                    assert!(count <= 1, "pair ({i}, {j}) visited {count} times");
                    if dist(&points[i], &points[j]) <= radius {
                        assert_eq!(count, 1, "close pair ({i}, {j}) at radius {radius} missed");
                    }
                }
            }
            for (i, p) in points.iter().enumerate() {
                let around: Vec<usize> = grid.cells_around(p).collect();
                for (j, q) in points.iter().enumerate() {
                    if dist(p, q) <= radius {
                        assert!(around.contains(&grid.cell_of(q)), "{i} {j}");
                    }
                }
            }
        }
    }

    /// Cells of a given width: every pair of distinct occupied cells within the reach is met
    /// once and no other pair; the occupied cells hold every point once; a width too fine for
    /// the table, zero or NaN gives no grid.
    #[test]
    fn cell_pairs_within_reach_are_met_once() {
        let mut rng = StdRng::seed_from_u64(5);
        let points: Vec<[f64; 2]> = (0..300)
            .map(|_| [rng.gen::<f64>() * 2.0, rng.gen::<f64>()])
            .collect();
        let grid = PlaneGrid::with_cell_width(&points, 0.1).unwrap();
        let mut held: Vec<usize> = grid.occupied_cells().flatten().copied().collect();
        held.sort_unstable();
        assert_eq!(held, (0..points.len()).collect::<Vec<_>>());
        let cell = |i: usize| grid.column_row(&points[i]);
        for reach in [1, 2, 3] {
            let mut met = std::collections::HashMap::new();
            grid.for_each_cell_pair(reach, |a, b| {
                let (ca, cb) = (cell(a[0]), cell(b[0]));
                assert!(ca != cb && ca.0.abs_diff(cb.0) <= reach && ca.1.abs_diff(cb.1) <= reach);
                *met.entry((ca.min(cb), ca.max(cb))).or_insert(0) += 1;
            });
            let occupied: Vec<(usize, usize)> = grid.occupied_cells().map(|c| cell(c[0])).collect();
            let mut want = 0;
            for (k, &a) in occupied.iter().enumerate() {
                for &b in &occupied[k + 1..] {
                    if a.0.abs_diff(b.0) <= reach && a.1.abs_diff(b.1) <= reach {
                        want += 1;
                        assert_eq!(met.get(&(a.min(b), a.max(b))), Some(&1), "{a:?} {b:?}");
                    }
                }
            }
            assert_eq!(met.len(), want);
        }
        assert!(PlaneGrid::with_cell_width(&points, 1e-3).is_none());
        assert!(PlaneGrid::with_cell_width(&points, 0.0).is_none());
        assert!(PlaneGrid::with_cell_width(&points, f64::NAN).is_none());
    }
}
