//! What the simulated rig does over time: defect events (`pinion:0.4@30s`) and the operating
//! profile (a constant point, or `t_s,pinion_rpm[,pinion_torque_nm]` rows from a file, linear
//! between rows).

use std::path::Path;

use crate::model::{DefectChange, DefectGear, OperatingProfile, OperatingRow};

/// A rig argument that does not parse: the argument, the text given, what is wrong and what is
/// allowed.
#[derive(Debug, thiserror::Error)]
pub enum ScheduleError {
    /// A `--defect` event that is not `GEAR:SEVERITY[@TIME]`.
    #[error(
        "--defect `{given}`: {problem}; expected GEAR:SEVERITY[@TIME], e.g. pinion:0.4@30s \
         (GEAR: wheel, pinion or none)"
    )]
    Defect {
        /// The event as given.
        given: String,
        /// What is wrong with it.
        problem: DefectEventProblem,
    },
    /// The `--speed-profile` file could not be read.
    #[error("--speed-profile `{path}`: {source}")]
    ProfileRead {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The `--speed-profile` file is not a profile.
    #[error("--speed-profile `{path}`: {source}")]
    Profile {
        /// The file.
        path: String,
        /// What is wrong with its text.
        source: ProfileError,
    },
}

/// What is wrong with a `GEAR:SEVERITY[@TIME]` defect event.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DefectEventProblem {
    /// There is no `:` between gear and severity.
    #[error("no `:`")]
    NoColon,
    /// The gear is not `wheel`, `pinion` or `none`.
    #[error("unknown gear")]
    UnknownGear,
    /// The severity is not a number.
    #[error("severity is not a number")]
    SeverityNotANumber,
    /// The severity is outside [0, 1).
    #[error("severity must be in [0, 1)")]
    SeverityOutOfRange,
    /// The time after `@` is not a duration.
    #[error(transparent)]
    Time(#[from] DurationError),
}

/// A duration (`30s`, `2m`, `1.5h`, `45`) that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DurationError {
    /// The text is not a number with an optional unit `ms`, `s`, `m` or `h`.
    #[error("`{text}` is not a duration (e.g. 30s, 2m, 1.5h)")]
    NotADuration {
        /// The text given.
        text: String,
    },
    /// The number is negative or not finite.
    #[error("`{text}` must be a finite duration ≥ 0")]
    OutOfRange {
        /// The text given.
        text: String,
    },
}

/// What is wrong with the CSV text of a speed profile (lines counted from 1).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ProfileError {
    /// A line that is not two or three comma-separated fields.
    #[error("line {line}: expected `t_s,pinion_rpm` or `t_s,pinion_rpm,pinion_torque_nm`")]
    Fields {
        /// The line.
        line: usize,
    },
    /// A line with another number of fields than the first row.
    #[error("line {line}: {found} fields, but the first row has {expected} (torque in every row or in none)")]
    FieldCount {
        /// The line.
        line: usize,
        /// Fields of the first row.
        expected: usize,
        /// Fields of this one.
        found: usize,
    },
    /// A time that is not a number.
    #[error("line {line}: bad time")]
    BadTime {
        /// The line.
        line: usize,
    },
    /// A speed that is not a number.
    #[error("line {line}: bad speed")]
    BadSpeed {
        /// The line.
        line: usize,
    },
    /// A torque that is not a number.
    #[error("line {line}: bad torque")]
    BadTorque {
        /// The line.
        line: usize,
    },
    /// A negative or non-finite time, a speed that is not finite and positive, a torque that
    /// is not finite and ≥ 0.
    #[error("line {line}: need t_s ≥ 0, pinion_rpm > 0 and pinion_torque_nm ≥ 0")]
    OutOfRange {
        /// The line.
        line: usize,
    },
    /// A time before the previous row's (equal times make a step).
    #[error("line {line}: times must not decrease (two rows at the same time make a step)")]
    Decreasing {
        /// The line.
        line: usize,
    },
    /// No row at all.
    #[error("no `t_s,pinion_rpm[,pinion_torque_nm]` row")]
    Empty,
}

/// From `at_s` on, the gear carries a defect of this severity (a later event replaces it): the
/// model's [`DefectChange`], parsed from `--defect GEAR:SEVERITY@TIME`.
pub type DefectEvent = DefectChange;

impl std::str::FromStr for DefectEvent {
    type Err = ScheduleError;

    /// `GEAR:SEVERITY@TIME`, e.g. `pinion:0.4@30s`, `wheel:0.25@1m`, `none:0@90`; time in s
    /// (suffix `s`, `m` or none); `GEAR:SEVERITY` alone starts at 0.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = |problem| ScheduleError::Defect {
            given: s.to_string(),
            problem,
        };
        let (spec, at) = s.split_once('@').unwrap_or((s, "0"));
        let (gear, severity) = spec
            .split_once(':')
            .ok_or_else(|| err(DefectEventProblem::NoColon))?;
        let gear = match gear.trim() {
            "wheel" => DefectGear::Wheel,
            "pinion" => DefectGear::Pinion,
            "none" => DefectGear::None,
            _ => return Err(err(DefectEventProblem::UnknownGear)),
        };
        let severity: f64 = severity
            .trim()
            .parse()
            .map_err(|_| err(DefectEventProblem::SeverityNotANumber))?;
        if !(0.0..1.0).contains(&severity) {
            return Err(err(DefectEventProblem::SeverityOutOfRange));
        }
        let at_s = parse_duration_s(at).map_err(|e| err(e.into()))?;
        Ok(Self {
            gear,
            severity,
            at_s,
        })
    }
}

/// `30s`, `2m`, `1.5h`, `45` (seconds) → seconds.
pub fn parse_duration_s(text: &str) -> Result<f64, DurationError> {
    let t = text.trim();
    let (number, scale) = if let Some(v) = t.strip_suffix("ms") {
        (v, 1e-3)
    } else if let Some(v) = t.strip_suffix('s') {
        (v, 1.0)
    } else if let Some(v) = t.strip_suffix('m') {
        (v, 60.0)
    } else if let Some(v) = t.strip_suffix('h') {
        (v, 3600.0)
    } else {
        (t, 1.0)
    };
    let v: f64 = number
        .trim()
        .parse()
        .map_err(|_| DurationError::NotADuration {
            text: text.to_string(),
        })?;
    if !(v.is_finite() && v >= 0.0) {
        return Err(DurationError::OutOfRange {
            text: text.to_string(),
        });
    }
    Ok(v * scale)
}

/// The operating profile of a CSV file of `t_s,pinion_rpm[,pinion_torque_nm]` rows (a header
/// line and `#` comments are skipped), linear between rows; without a torque column the torque is
/// `default_torque_nm` throughout.
pub fn profile_from_file(
    path: &Path,
    default_torque_nm: f64,
) -> Result<OperatingProfile, ScheduleError> {
    let text = std::fs::read_to_string(path).map_err(|source| ScheduleError::ProfileRead {
        path: path.display().to_string(),
        source,
    })?;
    parse_profile(&text, default_torque_nm).map_err(|source| ScheduleError::Profile {
        path: path.display().to_string(),
        source,
    })
}

/// Parses the CSV text of [`profile_from_file`].
pub fn parse_profile(text: &str, default_torque_nm: f64) -> Result<OperatingProfile, ProfileError> {
    let mut rows: Vec<OperatingRow> = Vec::new();
    let mut fields_per_row = None;
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') || (i == 0 && line.starts_with('t')) {
            continue;
        }
        let n = i + 1;
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if !(2..=3).contains(&fields.len()) {
            return Err(ProfileError::Fields { line: n });
        }
        let expected = *fields_per_row.get_or_insert(fields.len());
        if fields.len() != expected {
            return Err(ProfileError::FieldCount {
                line: n,
                expected,
                found: fields.len(),
            });
        }
        let number = |k: usize, err: ProfileError| fields[k].parse::<f64>().map_err(|_| err);
        let t_s = number(0, ProfileError::BadTime { line: n })?;
        let pinion_rpm = number(1, ProfileError::BadSpeed { line: n })?;
        let pinion_torque_nm = if fields.len() == 3 {
            number(2, ProfileError::BadTorque { line: n })?
        } else {
            default_torque_nm
        };
        let ok = t_s.is_finite()
            && t_s >= 0.0
            && pinion_rpm.is_finite()
            && pinion_rpm > 0.0
            && pinion_torque_nm.is_finite()
            && pinion_torque_nm >= 0.0;
        if !ok {
            return Err(ProfileError::OutOfRange { line: n });
        }
        if rows.last().is_some_and(|r| r.t_s > t_s) {
            return Err(ProfileError::Decreasing { line: n });
        }
        rows.push(OperatingRow {
            t_s,
            pinion_rpm,
            pinion_torque_nm,
        });
    }
    OperatingProfile::new(rows).map_err(|_| ProfileError::Empty)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defect_events_parse_and_refuse_clearly() {
        let e: DefectEvent = "pinion:0.4@30s".parse().expect("parse");
        assert_eq!(
            (e.gear, e.severity, e.at_s),
            (DefectGear::Pinion, 0.4, 30.0)
        );
        let e: DefectEvent = "wheel:0.25@1.5m".parse().expect("parse");
        assert_eq!((e.gear, e.at_s), (DefectGear::Wheel, 90.0));
        let e: DefectEvent = "wheel:0.1".parse().expect("parse");
        assert_eq!(e.at_s, 0.0);
        let bad = "gear:0.4@3s".parse::<DefectEvent>().expect_err("gear");
        assert!(
            bad.to_string().contains("unknown gear") && bad.to_string().contains("wheel, pinion")
        );
        assert!(matches!(
            "pinion:1.2@3s".parse::<DefectEvent>(),
            Err(ScheduleError::Defect {
                problem: DefectEventProblem::SeverityOutOfRange,
                ..
            })
        ));
        let bad = "pinion:0.2@-3s".parse::<DefectEvent>().expect_err("time");
        assert!(matches!(
            &bad,
            ScheduleError::Defect {
                problem: DefectEventProblem::Time(DurationError::OutOfRange { .. }),
                ..
            }
        ));
        assert_eq!(
            bad.to_string(),
            "--defect `pinion:0.2@-3s`: `-3s` must be a finite duration ≥ 0; expected \
             GEAR:SEVERITY[@TIME], e.g. pinion:0.4@30s (GEAR: wheel, pinion or none)"
        );
        assert_eq!(
            parse_duration_s("3q").expect_err("unit").to_string(),
            "`3q` is not a duration (e.g. 30s, 2m, 1.5h)"
        );
    }

    #[test]
    fn profiles_are_linear_between_rows_and_step_at_equal_times() {
        let p = parse_profile(
            "t_s,pinion_rpm,pinion_torque_nm\n0,1000,5000\n10,1200,7000\n# c\n10,900,4000\n",
            234.0,
        )
        .expect("p");
        assert_eq!(p.at(0.0).pinion_rpm, 1000.0);
        assert_eq!(p.at(5.0).pinion_rpm, 1100.0);
        assert_eq!(p.at(5.0).pinion_torque_nm, 6000.0);
        assert_eq!(p.at(10.0).pinion_rpm, 900.0);
        assert_eq!(p.at(99.0).pinion_torque_nm, 4000.0);
        let p = parse_profile("0,1000\n10,1100\n", 234.0).expect("no torque");
        assert_eq!(p.at(3.0).pinion_torque_nm, 234.0);
        assert_eq!(
            parse_profile("0,1000\n5,1200,3\n", 1.0),
            Err(ProfileError::FieldCount {
                line: 2,
                expected: 2,
                found: 3
            })
        );
        assert_eq!(
            parse_profile("1,1000\n0,1200\n", 1.0),
            Err(ProfileError::Decreasing { line: 2 })
        );
        assert_eq!(
            parse_profile("0,1000\n5;1200\n", 1.0)
                .expect_err("comma")
                .to_string(),
            "line 2: expected `t_s,pinion_rpm` or `t_s,pinion_rpm,pinion_torque_nm`"
        );
        assert_eq!(parse_profile("# nothing\n", 1.0), Err(ProfileError::Empty));
        assert_eq!(
            parse_profile("0,1000,-5\n", 1.0),
            Err(ProfileError::OutOfRange { line: 1 })
        );
    }
}
