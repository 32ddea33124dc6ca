//! What the simulated rig does over time: defect events (`pinion:0.4@30s`) and the speed profile
//! (a constant speed, or `t_s,pinion_rpm` steps from a file).

use std::path::Path;

use crate::model::DefectGear;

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
    /// A line without the `,` between time and speed.
    #[error("line {line}: expected `t_s,pinion_rpm`")]
    NoComma {
        /// The line.
        line: usize,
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
    /// A negative or non-finite time, or a speed that is not finite and positive.
    #[error("line {line}: need t ≥ 0 and rpm > 0")]
    OutOfRange {
        /// The line.
        line: usize,
    },
    /// A time not after the previous step's.
    #[error("line {line}: times must increase")]
    NotIncreasing {
        /// The line.
        line: usize,
    },
    /// No step at all.
    #[error("no `t_s,pinion_rpm` line")]
    Empty,
    /// The first step is after t = 0, so the speed before it is unknown.
    #[error("the first step must be at t = 0")]
    LateStart,
}

/// From `at_s` on, the gear carries a defect of this severity (a later event replaces it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DefectEvent {
    /// `wheel` or `pinion` (`none` heals the gearbox).
    pub gear: DefectGear,
    /// Severity S ∈ [0, 1).
    pub severity: f64,
    /// Stream time it appears (s).
    pub at_s: f64,
}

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

/// Pinion speed over time: piecewise constant.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedProfile {
    /// (from time s, pinion rpm), sorted by time, the first at 0.
    pub steps: Vec<(f64, f64)>,
}

impl SpeedProfile {
    /// One speed throughout.
    pub fn constant(pinion_rpm: f64) -> Self {
        Self {
            steps: vec![(0.0, pinion_rpm)],
        }
    }

    /// A CSV file of `t_s,pinion_rpm` lines (a header line and `#` comments are skipped).
    pub fn from_file(path: &Path) -> Result<Self, ScheduleError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScheduleError::ProfileRead {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse(&text).map_err(|source| ScheduleError::Profile {
            path: path.display().to_string(),
            source,
        })
    }

    /// Parses the CSV text of [`SpeedProfile::from_file`].
    pub fn parse(text: &str) -> Result<Self, ProfileError> {
        let mut steps = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') || (i == 0 && line.starts_with('t')) {
                continue;
            }
            let n = i + 1;
            let (t, rpm) = line
                .split_once(',')
                .ok_or(ProfileError::NoComma { line: n })?;
            let t: f64 = t
                .trim()
                .parse()
                .map_err(|_| ProfileError::BadTime { line: n })?;
            let rpm: f64 = rpm
                .trim()
                .parse()
                .map_err(|_| ProfileError::BadSpeed { line: n })?;
            if !(t.is_finite() && t >= 0.0 && rpm.is_finite() && rpm > 0.0) {
                return Err(ProfileError::OutOfRange { line: n });
            }
            if steps.last().is_some_and(|(t0, _)| *t0 >= t) {
                return Err(ProfileError::NotIncreasing { line: n });
            }
            steps.push((t, rpm));
        }
        match steps.first() {
            None => Err(ProfileError::Empty),
            Some((t, _)) if *t > 0.0 => Err(ProfileError::LateStart),
            Some(_) => Ok(Self { steps }),
        }
    }

    /// The speed at `t_s`.
    pub fn rpm_at(&self, t_s: f64) -> f64 {
        self.steps
            .iter()
            .rev()
            .find(|(t, _)| *t <= t_s)
            .map_or(self.steps[0].1, |(_, r)| *r)
    }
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
    fn speed_profiles_are_steps() {
        let p = SpeedProfile::parse("t_s,pinion_rpm\n0,1000\n10,1200\n# c\n20,900\n").expect("p");
        assert_eq!(p.rpm_at(0.0), 1000.0);
        assert_eq!(p.rpm_at(15.0), 1200.0);
        assert_eq!(p.rpm_at(99.0), 900.0);
        assert_eq!(
            SpeedProfile::parse("5,1000\n"),
            Err(ProfileError::LateStart)
        );
        assert_eq!(
            SpeedProfile::parse("0,1000\n0,1200\n"),
            Err(ProfileError::NotIncreasing { line: 2 })
        );
        assert_eq!(
            SpeedProfile::parse("0,1000\n5;1200\n")
                .expect_err("comma")
                .to_string(),
            "line 2: expected `t_s,pinion_rpm`"
        );
    }
}
