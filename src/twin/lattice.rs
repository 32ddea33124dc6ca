//! The lattice of envelope cells a node builds for itself where no built envelope reaches.
//!
//! A bank per quantised operating point serves a gearbox that holds its point; under varying
//! operation every window has another point, and such banks never cover the stream. The node
//! then builds the small envelope (2 × 2 banks, see [`super::envelope`]) of the lattice cell
//! that holds the window's mean point, once, and interpolates in it like in any envelope.
//!
//! The lattice is geometric, so that it suits a gearbox of any size: speeds at 2^(k/24) rpm
//! (cells 2.9 % wide, 29 rpm at 1000 rpm), torques at 2^(j/4) N·m (cells 19 % wide). Cell
//! (k, j) spans [2^(k/24), 2^((k+1)/24)] rpm × [2^(j/4), 2^((j+1)/4)] N·m, so neighbouring
//! cells share their edges and every point belongs to exactly one cell.

use super::envelope::EnvelopeSpec;
use super::predictor::OperatingPointSi;

/// Lattice speeds per octave.
pub const SPEEDS_PER_OCTAVE: f64 = 24.0;
/// Lattice torques per octave.
pub const TORQUES_PER_OCTAVE: f64 = 4.0;
/// Below this torque (N·m) the lattice does not reach (a geometric lattice has no zero); the
/// node builds the point's own bank instead.
pub const MIN_CELL_TORQUE_NM: f64 = 10.0;
/// A window whose operating spread (standard deviation) exceeds this fraction of its mean
/// speed or torque is varying: it is given a cell rather than a bank of its own point.
pub const VARYING_SPREAD_FRACTION: f64 = 1e-3;

/// One cell of the lattice, by its lower corner's indices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Cell {
    /// k: the cell's speeds are 2^(k/24) … 2^((k+1)/24) rpm.
    pub speed_index: i32,
    /// j: the cell's torques are 2^(j/4) … 2^((j+1)/4) N·m.
    pub torque_index: i32,
}

impl Cell {
    /// The cell holding `op`; `None` where the lattice does not reach (speed not positive,
    /// torque below [`MIN_CELL_TORQUE_NM`], or not finite).
    pub fn containing(op: OperatingPointSi) -> Option<Cell> {
        let (n, t) = (op.pinion_rpm, op.pinion_torque_nm);
        if !(n.is_finite() && t.is_finite() && n > 0.0 && t >= MIN_CELL_TORQUE_NM) {
            return None;
        }
        let mut cell = Cell {
            speed_index: index_below(n, SPEEDS_PER_OCTAVE)?,
            torque_index: index_below(t, TORQUES_PER_OCTAVE)?,
        };
        // log2 rounds: move to the cell whose closed range does hold the point.
        while cell.speeds_rpm().0 > n {
            cell.speed_index -= 1;
        }
        while cell.speeds_rpm().1 < n {
            cell.speed_index += 1;
        }
        while cell.torques_nm().0 > t {
            cell.torque_index -= 1;
        }
        while cell.torques_nm().1 < t {
            cell.torque_index += 1;
        }
        Some(cell)
    }

    /// Lowest and highest speed (rpm).
    pub fn speeds_rpm(&self) -> (f64, f64) {
        edges(self.speed_index, SPEEDS_PER_OCTAVE)
    }

    /// Lowest and highest torque (N·m).
    pub fn torques_nm(&self) -> (f64, f64) {
        edges(self.torque_index, TORQUES_PER_OCTAVE)
    }

    /// The cell's envelope: its four corners, each interval checked at its midpoint (whose
    /// miss widens the interpolated noise scale), never refined.
    pub fn spec(&self) -> EnvelopeSpec {
        EnvelopeSpec {
            speed_range_rpm: self.speeds_rpm(),
            torque_range_nm: self.torques_nm(),
            max_speed_step_rpm: f64::INFINITY,
            min_speed_step_rpm: 0.0,
            torque_levels: 2,
            max_points: 4,
        }
    }

    /// The cell's file in the cache, beside the envelopes of `gearbox_hash` (so that a
    /// restarted node finds it among them).
    pub fn file_name(&self, gearbox_hash: &str) -> String {
        format!(
            "envelope-{gearbox_hash}-cell-{}-{}.json",
            self.speed_index, self.torque_index
        )
    }
}

/// Whether a window with mean `op` and operating spread `spread` (rpm, N·m) is varying.
pub fn is_varying(op: OperatingPointSi, spread: (f64, f64)) -> bool {
    spread.0 > VARYING_SPREAD_FRACTION * op.pinion_rpm.abs()
        || spread.1 > VARYING_SPREAD_FRACTION * op.pinion_torque_nm.abs()
}

fn index_below(v: f64, per_octave: f64) -> Option<i32> {
    let k = (v.log2() * per_octave).floor();
    (k.abs() < f64::from(i32::MAX / 2)).then_some(k as i32)
}

fn level(k: i32, per_octave: f64) -> f64 {
    (f64::from(k) / per_octave).exp2()
}

fn edges(k: i32, per_octave: f64) -> (f64, f64) {
    (level(k, per_octave), level(k + 1, per_octave))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn op(n: f64, t: f64) -> OperatingPointSi {
        OperatingPointSi {
            pinion_rpm: n,
            pinion_torque_nm: t,
        }
    }

    #[test]
    fn every_point_lies_in_its_cell_and_neighbours_share_edges() {
        for &n in &[12.5, 940.0, 1000.0, 1024.0, 1110.0, 3600.0] {
            for &t in &[10.0, 16.0, 4500.0, 6000.0, 7700.0] {
                let c = Cell::containing(op(n, t)).expect("inside the lattice");
                let (s0, s1) = c.speeds_rpm();
                let (t0, t1) = c.torques_nm();
                assert!(s0 <= n && n <= s1 && t0 <= t && t <= t1, "{n} {t}: {c:?}");
                // 2.9 % and 19 % wide.
                assert!((s1 / s0 - 2f64.powf(1.0 / 24.0)).abs() < 1e-12);
                assert!((t1 / t0 - 2f64.powf(0.25)).abs() < 1e-12);
                let next = Cell {
                    speed_index: c.speed_index + 1,
                    ..c
                };
                assert_eq!(next.speeds_rpm().0, s1);
            }
        }
        // An exact lattice speed: 1024 rpm = 2^10 is the edge of two cells; either holds it.
        let c = Cell::containing(op(1024.0, 6000.0)).unwrap();
        assert!(c.speed_index == 239 || c.speed_index == 240);
    }

    #[test]
    fn outside_the_lattice_there_is_no_cell() {
        assert!(Cell::containing(op(0.0, 5000.0)).is_none());
        assert!(Cell::containing(op(1000.0, 5.0)).is_none());
        assert!(Cell::containing(op(f64::NAN, 5000.0)).is_none());
        assert!(Cell::containing(op(1000.0, f64::INFINITY)).is_none());
    }

    #[test]
    fn the_cell_spec_has_its_four_corners() {
        let c = Cell::containing(op(1000.0, 6000.0)).unwrap();
        let spec = c.spec();
        assert_eq!(spec.speed_range_rpm, c.speeds_rpm());
        assert_eq!(spec.torque_range_nm, c.torques_nm());
        assert_eq!(spec.max_points, 4);
        assert!(c.file_name("abc").starts_with("envelope-abc-cell-"));
    }

    #[test]
    fn only_a_spread_beyond_the_fraction_is_varying() {
        let p = op(1000.0, 6000.0);
        assert!(!is_varying(p, (0.0, 0.0)));
        assert!(!is_varying(p, (0.9, 5.9)));
        assert!(is_varying(p, (1.1, 0.0)));
        assert!(is_varying(p, (0.0, 6.1)));
    }
}
