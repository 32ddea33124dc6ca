//! A defect that grows along any law: `--severity-profile FILE.csv`, rows `t_s,gear,severity`
//! (gear `wheel` or `pinion`), linear in time between rows of the same gear, held after the last
//! row (and before the first). The running model takes it as defect changes on a fine grid
//! ([`SeverityProfile::defect_events`]), so a profile is exact at its rows and within half a grid
//! step's growth between them.

use std::path::Path;

use super::schedule::DefectEvent;
use crate::model::DefectGear;

/// The grid (s) on which a profile's severity is handed to the model, of the order of one
/// revolution of the paper's pinion (≈ 0.06 s at 1015 rpm), whose defective tooth meshes once
/// per revolution.
pub const SEVERITY_STEP_S: f64 = 0.05;

/// What is wrong with a severity profile (lines counted from 1).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SeverityProfileError {
    /// The file could not be read.
    #[error("--severity-profile `{path}`: {message}")]
    Read {
        /// The file.
        path: String,
        /// The I/O error's text.
        message: String,
    },
    /// A line without three comma-separated fields.
    #[error("line {line}: expected `t_s,gear,severity` (three fields), found {found}")]
    Fields {
        /// The line.
        line: usize,
        /// Fields found.
        found: usize,
    },
    /// A time that is not a number ≥ 0.
    #[error("line {line}: t_s `{text}` is not a time ≥ 0 (s)")]
    Time {
        /// The line.
        line: usize,
        /// The text given.
        text: String,
    },
    /// A gear that is not `wheel` or `pinion`.
    #[error("line {line}: gear `{text}` is not one of wheel, pinion")]
    Gear {
        /// The line.
        line: usize,
        /// The text given.
        text: String,
    },
    /// A severity outside [0, 1).
    #[error("line {line}: severity `{text}` is not a number in [0, 1)")]
    Severity {
        /// The line.
        line: usize,
        /// The text given.
        text: String,
    },
    /// A row earlier than the one before it.
    #[error("line {line}: t_s {t_s} is earlier than the row before ({before} s); rows go forward in time")]
    Decreasing {
        /// The line.
        line: usize,
        /// Its time.
        t_s: f64,
        /// The previous row's time.
        before: f64,
    },
    /// No row at all.
    #[error("no `t_s,gear,severity` row")]
    Empty,
}

/// One row of a severity profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeverityRow {
    /// Time since the start of the stream (s).
    pub t_s: f64,
    /// The defective gear.
    pub gear: DefectGear,
    /// Severity S (the tooth's relative stiffness loss) at `t_s`.
    pub severity: f64,
}

/// A defect severity over time (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct SeverityProfile {
    rows: Vec<SeverityRow>,
}

impl SeverityProfile {
    /// Reads a profile file.
    pub fn from_file(path: &Path) -> Result<Self, SeverityProfileError> {
        let text = std::fs::read_to_string(path).map_err(|e| SeverityProfileError::Read {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::parse(&text)
    }

    /// Parses CSV text: `t_s,gear,severity` rows; a header line and `#` comments are skipped.
    pub fn parse(text: &str) -> Result<Self, SeverityProfileError> {
        let mut rows: Vec<SeverityRow> = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') || (i == 0 && line.starts_with('t')) {
                continue;
            }
            let row = parse_row(i + 1, line)?;
            if let Some(before) = rows.last().filter(|r| r.t_s > row.t_s) {
                return Err(SeverityProfileError::Decreasing {
                    line: i + 1,
                    t_s: row.t_s,
                    before: before.t_s,
                });
            }
            rows.push(row);
        }
        if rows.is_empty() {
            return Err(SeverityProfileError::Empty);
        }
        Ok(Self { rows })
    }

    /// The rows, in time order.
    pub fn rows(&self) -> &[SeverityRow] {
        &self.rows
    }

    /// The gear and severity at `t_s`: linear between two rows of the same gear; between rows
    /// of different gears the earlier row holds up to the later one; the first row before it,
    /// the last after it.
    pub fn at(&self, t_s: f64) -> (DefectGear, f64) {
        let after = self.rows.partition_point(|r| r.t_s <= t_s);
        let Some(a) = after.checked_sub(1).map(|i| self.rows[i]) else {
            return (self.rows[0].gear, self.rows[0].severity);
        };
        match self.rows.get(after) {
            Some(b) if b.gear == a.gear && b.t_s > a.t_s => {
                let w = (t_s - a.t_s) / (b.t_s - a.t_s);
                (a.gear, a.severity + w * (b.severity - a.severity))
            }
            _ => (a.gear, a.severity),
        }
    }

    /// The profile as defect events for a stream of `duration_s`: the state at 0, then a change
    /// wherever it differs on the grid of `step_s` (each grid interval gets the severity at its
    /// middle, so the staircase is within half a step's growth of the line) and at every row.
    pub fn defect_events(&self, duration_s: f64, step_s: f64) -> Vec<DefectEvent> {
        let event = |at_s: f64, (gear, severity): (DefectGear, f64)| DefectEvent {
            at_s,
            gear,
            severity,
        };
        let mut times: Vec<f64> = (0..)
            .map(|k| k as f64 * step_s)
            .take_while(|t| *t < duration_s)
            .chain(self.rows.iter().map(|r| r.t_s).filter(|t| *t < duration_s))
            .collect();
        times.sort_by(f64::total_cmp);
        times.dedup();
        let mut out: Vec<DefectEvent> = Vec::with_capacity(times.len());
        for (k, &t) in times.iter().enumerate() {
            let end = times.get(k + 1).copied().unwrap_or(t + step_s);
            let e = event(t, self.at(0.5 * (t + end)));
            let same = out
                .last()
                .is_some_and(|p| p.gear == e.gear && p.severity == e.severity);
            if !same {
                out.push(e);
            }
        }
        out
    }
}

fn parse_row(line: usize, text: &str) -> Result<SeverityRow, SeverityProfileError> {
    let fields: Vec<&str> = text.split(',').map(str::trim).collect();
    let [t, gear, severity] = fields[..] else {
        return Err(SeverityProfileError::Fields {
            line,
            found: fields.len(),
        });
    };
    let t_s = t
        .parse::<f64>()
        .ok()
        .filter(|t| t.is_finite() && *t >= 0.0)
        .ok_or_else(|| SeverityProfileError::Time {
            line,
            text: t.into(),
        })?;
    let gear = match gear {
        "wheel" => DefectGear::Wheel,
        "pinion" => DefectGear::Pinion,
        _ => {
            return Err(SeverityProfileError::Gear {
                line,
                text: gear.into(),
            })
        }
    };
    let severity = severity
        .parse::<f64>()
        .ok()
        .filter(|s| (0.0..1.0).contains(s))
        .ok_or_else(|| SeverityProfileError::Severity {
            line,
            text: severity.into(),
        })?;
    Ok(SeverityRow {
        t_s,
        gear,
        severity,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const GROWTH: &str = "t_s,gear,severity\n# a pinion crack\n0,pinion,0.05\n100,pinion,0.25\n\
                          100,pinion,0.3\n200,pinion,0.5\n";

    #[test]
    fn severity_is_linear_between_rows_held_outside_and_steps_where_rows_share_a_time() {
        let p = SeverityProfile::parse(GROWTH).expect("profile");
        assert_eq!(p.rows().len(), 4);
        let s = |t: f64| p.at(t).1;
        assert_eq!(p.at(0.0), (DefectGear::Pinion, 0.05));
        assert!((s(50.0) - 0.15).abs() < 1e-15);
        assert!((s(99.999) - (0.25 - 0.002 * 0.001)).abs() < 1e-12);
        assert_eq!(s(100.0), 0.3);
        assert!((s(150.0) - 0.4).abs() < 1e-15);
        assert_eq!(s(200.0), 0.5);
        assert_eq!(s(1e6), 0.5);
        let late = SeverityProfile::parse("10,wheel,0.2\n20,wheel,0.4").expect("profile");
        assert_eq!(late.at(3.0), (DefectGear::Wheel, 0.2));
    }

    #[test]
    fn a_change_of_gear_holds_the_earlier_row_up_to_the_later_one() {
        let p = SeverityProfile::parse("0,pinion,0.1\n10,wheel,0.4\n20,wheel,0.6").expect("p");
        assert_eq!(p.at(9.9), (DefectGear::Pinion, 0.1));
        assert_eq!(p.at(10.0), (DefectGear::Wheel, 0.4));
        assert!((p.at(15.0).1 - 0.5).abs() < 1e-15);
    }

    #[test]
    fn the_events_follow_the_line_within_half_a_step_and_hit_every_row() {
        let p = SeverityProfile::parse(GROWTH).expect("profile");
        let step = 0.05;
        let events = p.defect_events(300.0, step);
        assert_eq!(events[0].at_s, 0.0);
        assert!(events.windows(2).all(|w| w[0].at_s < w[1].at_s));
        // Flat after the last row: no event after 200 s.
        assert!(events.last().is_some_and(|e| e.at_s <= 200.0));
        // At every grid point the staircase is within half a step's growth of the line
        // (slope 0.002 /s here), except across the step at 100 s, which is exact.
        let slope = 0.002;
        for k in 0..6000 {
            let t = k as f64 * step + 0.01;
            if (t - 100.0).abs() < step {
                continue;
            }
            let i = events.partition_point(|e| e.at_s <= t) - 1;
            let err = (events[i].severity - p.at(t).1).abs();
            assert!(err <= 0.5 * slope * step + 1e-12, "t {t}: {err}");
        }
        let at_100 = events
            .iter()
            .find(|e| e.at_s == 100.0)
            .expect("an event at the row");
        assert!((at_100.severity - p.at(100.0 + 0.5 * step).1).abs() < 1e-12);
    }

    #[test]
    fn bad_profiles_name_the_line_and_what_is_allowed() {
        let err = |text: &str| SeverityProfile::parse(text).unwrap_err().to_string();
        assert_eq!(
            err("0,pinion\n"),
            "line 1: expected `t_s,gear,severity` (three fields), found 2"
        );
        assert!(err("0,gear,0.1").contains("gear `gear` is not one of wheel, pinion"));
        assert!(err("0,pinion,1.0").contains("severity `1.0` is not a number in [0, 1)"));
        assert!(err("-1,pinion,0.1").contains("t_s `-1` is not a time"));
        assert!(err("0,pinion,0.1\n5,pinion,0.2\n4,pinion,0.3").contains("line 3: t_s 4"));
        assert_eq!(err("t_s,gear,severity\n"), "no `t_s,gear,severity` row");
    }
}
