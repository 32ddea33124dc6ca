//! Varying operation: the pinion speed and torque over time, as a wind turbine's controller
//! reports them, and what they do to the equations of motion.
//!
//! An [`OperatingProfile`] is a list of rows (t, n, T), linearly interpolated between rows and held
//! constant before the first and after the last; two rows at the same time make a step. The model
//! integrates it in the mesh-angle domain ([`crate::model::GearModel::set_operating`]): the
//! excitation tables stay indexed by mesh angle (a constant number of steps per mesh), the time
//! step follows the speed, h_τ = ω_n T_m(n) / steps_per_mesh = h̄_τ n̄ / n, and the
//! speed-dependent coefficients follow it each step:
//!
//! - Ω_w, Ω_p ∝ n (the eccentricity terms R Ω² cos Ω τ and the DTE's R Ω sin Ω τ);
//! - dE/dτ = (dE/dφ)(dφ/dτ) ∝ n (the transmission error's rate);
//! - the load term T2 / (r_b2 k0 b_c) ∝ T.
//!
//! The shaft's angular acceleration itself is not a force of the reduced model: the relative
//! coordinate q is driven by the torque balance, and the rigid-body acceleration of the two gears
//! is common to both (a kinematically driven speed). The tangential eccentricity term ρ α is
//! below 10⁻⁶ of the radial one for the speed changes a turbine makes (α ≲ 1 rad/s²).

use serde::{Deserialize, Serialize};

use super::config::DefectGear;

/// One row of a profile: from `t_s` on the speed and torque move linearly to the next row's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OperatingRow {
    /// Time (s) since the start of the stream.
    pub t_s: f64,
    /// Pinion speed (rpm), > 0.
    pub pinion_rpm: f64,
    /// Pinion torque (N·m), ≥ 0.
    pub pinion_torque_nm: f64,
}

/// Speed and torque at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OperatingSample {
    /// Pinion speed (rpm).
    pub pinion_rpm: f64,
    /// Pinion torque (N·m).
    pub pinion_torque_nm: f64,
}

/// What is wrong with a list of profile rows (rows counted from 0).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OperatingProfileError {
    /// No row at all.
    #[error("the profile has no row")]
    Empty,
    /// A time that is negative or not finite, a speed not finite and > 0, a torque not finite
    /// and ≥ 0.
    #[error("row {row}: need t_s ≥ 0, pinion_rpm > 0 and pinion_torque_nm ≥ 0 (all finite), got t_s = {t_s}, pinion_rpm = {pinion_rpm}, pinion_torque_nm = {pinion_torque_nm}")]
    OutOfRange {
        /// The row.
        row: usize,
        /// Its time.
        t_s: f64,
        /// Its speed.
        pinion_rpm: f64,
        /// Its torque.
        pinion_torque_nm: f64,
    },
    /// A row earlier than the one before it (equal times make a step and are allowed).
    #[error("row {row}: t_s = {t_s} is before the previous row's {previous_s}")]
    Decreasing {
        /// The row.
        row: usize,
        /// Its time.
        t_s: f64,
        /// The previous row's time.
        previous_s: f64,
    },
}

/// Pinion speed and torque over time, linear between rows (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OperatingProfile {
    rows: Vec<OperatingRow>,
}

impl OperatingProfile {
    /// A profile of checked rows: times non-decreasing, speeds > 0, torques ≥ 0, all finite.
    pub fn new(rows: Vec<OperatingRow>) -> Result<Self, OperatingProfileError> {
        if rows.is_empty() {
            return Err(OperatingProfileError::Empty);
        }
        for (row, r) in rows.iter().enumerate() {
            let ok = r.t_s.is_finite()
                && r.t_s >= 0.0
                && r.pinion_rpm.is_finite()
                && r.pinion_rpm > 0.0
                && r.pinion_torque_nm.is_finite()
                && r.pinion_torque_nm >= 0.0;
            if !ok {
                return Err(OperatingProfileError::OutOfRange {
                    row,
                    t_s: r.t_s,
                    pinion_rpm: r.pinion_rpm,
                    pinion_torque_nm: r.pinion_torque_nm,
                });
            }
            if row > 0 && r.t_s < rows[row - 1].t_s {
                return Err(OperatingProfileError::Decreasing {
                    row,
                    t_s: r.t_s,
                    previous_s: rows[row - 1].t_s,
                });
            }
        }
        Ok(Self { rows })
    }

    /// One speed and torque throughout.
    pub fn constant(pinion_rpm: f64, pinion_torque_nm: f64) -> Self {
        Self {
            rows: vec![OperatingRow {
                t_s: 0.0,
                pinion_rpm,
                pinion_torque_nm,
            }],
        }
    }

    /// The rows, in time order.
    pub fn rows(&self) -> &[OperatingRow] {
        &self.rows
    }

    /// Whether speed and torque never change.
    pub fn is_constant(&self) -> bool {
        let first = self.rows[0];
        self.rows.iter().all(|r| {
            r.pinion_rpm == first.pinion_rpm && r.pinion_torque_nm == first.pinion_torque_nm
        })
    }

    /// Speed and torque at `t_s`: linear between the rows around it, the last row of a step
    /// from its time on, the first row before it and the last after.
    pub fn at(&self, t_s: f64) -> OperatingSample {
        let k = self.rows.partition_point(|r| r.t_s <= t_s);
        if k == 0 {
            return sample(&self.rows[0]);
        }
        if k == self.rows.len() {
            return sample(&self.rows[k - 1]);
        }
        let (a, b) = (&self.rows[k - 1], &self.rows[k]);
        let w = (t_s - a.t_s) / (b.t_s - a.t_s);
        OperatingSample {
            pinion_rpm: a.pinion_rpm + w * (b.pinion_rpm - a.pinion_rpm),
            pinion_torque_nm: a.pinion_torque_nm + w * (b.pinion_torque_nm - a.pinion_torque_nm),
        }
    }

    /// The lowest and highest speed (rpm).
    pub fn rpm_range(&self) -> (f64, f64) {
        range(self.rows.iter().map(|r| r.pinion_rpm))
    }

    /// The lowest and highest torque (N·m).
    pub fn torque_range(&self) -> (f64, f64) {
        range(self.rows.iter().map(|r| r.pinion_torque_nm))
    }

    /// The mean speed and torque over `[t0_s, t1_s)` (trapezoidal over the rows, exact for the
    /// piecewise-linear profile).
    pub fn mean_over(&self, t0_s: f64, t1_s: f64) -> OperatingSample {
        if t1_s <= t0_s {
            return self.at(t0_s);
        }
        let mut knots: Vec<f64> = vec![t0_s];
        knots.extend(
            self.rows
                .iter()
                .map(|r| r.t_s)
                .filter(|t| *t > t0_s && *t < t1_s),
        );
        knots.push(t1_s);
        let (mut rpm, mut torque) = (0.0, 0.0);
        for w in knots.windows(2) {
            let (a, b) = (self.at(w[0]), self.at_left(w[1]));
            let dt = w[1] - w[0];
            rpm += 0.5 * dt * (a.pinion_rpm + b.pinion_rpm);
            torque += 0.5 * dt * (a.pinion_torque_nm + b.pinion_torque_nm);
        }
        let span = t1_s - t0_s;
        OperatingSample {
            pinion_rpm: rpm / span,
            pinion_torque_nm: torque / span,
        }
    }

    /// The value just before `t_s` (before a step at `t_s`).
    fn at_left(&self, t_s: f64) -> OperatingSample {
        let k = self.rows.partition_point(|r| r.t_s < t_s);
        if k == 0 {
            return sample(&self.rows[0]);
        }
        let a = &self.rows[k - 1];
        match self.rows.get(k) {
            Some(b) if b.t_s > a.t_s => {
                let w = (t_s - a.t_s) / (b.t_s - a.t_s);
                OperatingSample {
                    pinion_rpm: a.pinion_rpm + w * (b.pinion_rpm - a.pinion_rpm),
                    pinion_torque_nm: a.pinion_torque_nm
                        + w * (b.pinion_torque_nm - a.pinion_torque_nm),
                }
            }
            _ => sample(a),
        }
    }
}

/// A defect that appears, changes or heals (`none`) at a time of the profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DefectChange {
    /// Time (s) since the start of the stream.
    pub at_s: f64,
    /// The gear (`none` heals the gearbox).
    pub gear: DefectGear,
    /// Severity S from then on.
    pub severity: f64,
}

/// What the machine does over time: its speed and torque, and defects that appear in service.
/// The default is the configured operating point throughout, with the configured defect.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Operation {
    /// Speed and torque over time; `None` holds the configured point.
    pub profile: Option<OperatingProfile>,
    /// Defect changes, in any order.
    pub defect_changes: Vec<DefectChange>,
}

fn sample(r: &OperatingRow) -> OperatingSample {
    OperatingSample {
        pinion_rpm: r.pinion_rpm,
        pinion_torque_nm: r.pinion_torque_nm,
    }
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t_s: f64, pinion_rpm: f64, pinion_torque_nm: f64) -> OperatingRow {
        OperatingRow {
            t_s,
            pinion_rpm,
            pinion_torque_nm,
        }
    }

    #[test]
    fn rows_are_interpolated_linearly_and_equal_times_step() {
        let p = OperatingProfile::new(vec![
            row(0.0, 1000.0, 5000.0),
            row(10.0, 1100.0, 7000.0),
            row(10.0, 950.0, 4500.0),
            row(20.0, 950.0, 4500.0),
        ])
        .unwrap();
        assert_eq!(p.at(-1.0).pinion_rpm, 1000.0);
        assert_eq!(p.at(5.0).pinion_rpm, 1050.0);
        assert_eq!(p.at(5.0).pinion_torque_nm, 6000.0);
        assert_eq!(p.at(10.0).pinion_rpm, 950.0);
        assert_eq!(p.at(99.0).pinion_torque_nm, 4500.0);
        // Mean over the ramp and the step: (1050·10 + 950·5) / 15.
        let m = p.mean_over(0.0, 15.0);
        assert!((m.pinion_rpm - (1050.0 * 10.0 + 950.0 * 5.0) / 15.0).abs() < 1e-9);
        assert_eq!(p.rpm_range(), (950.0, 1100.0));
        assert!(!p.is_constant());
        assert!(OperatingProfile::constant(1015.0, 234.0).is_constant());
    }

    #[test]
    fn bad_rows_are_named() {
        assert_eq!(
            OperatingProfile::new(vec![]),
            Err(OperatingProfileError::Empty)
        );
        let e =
            OperatingProfile::new(vec![row(1.0, 1000.0, 1.0), row(0.5, 1000.0, 1.0)]).unwrap_err();
        assert!(matches!(
            e,
            OperatingProfileError::Decreasing { row: 1, .. }
        ));
        let e = OperatingProfile::new(vec![row(0.0, 0.0, 1.0)]).unwrap_err();
        assert!(e.to_string().contains("row 0"), "{e}");
    }
}
