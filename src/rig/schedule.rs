//! What the simulated rig does over time: defect events (`pinion:0.4@30s`) and the speed profile
//! (a constant speed, or `t_s,pinion_rpm` steps from a file).

use std::path::Path;

use crate::model::DefectGear;

/// A rig argument that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{what} `{given}`: {why}")]
pub struct ScheduleError {
    /// Which argument.
    pub what: &'static str,
    /// What was given.
    pub given: String,
    /// What is wrong and what is allowed.
    pub why: String,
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
        let err = |why: &str| {
            ScheduleError {
            what: "--defect",
            given: s.to_string(),
            why: format!("{why}; expected GEAR:SEVERITY[@TIME], e.g. pinion:0.4@30s (GEAR: wheel, pinion or none)"),
        }
        };
        let (spec, at) = s.split_once('@').unwrap_or((s, "0"));
        let (gear, severity) = spec.split_once(':').ok_or_else(|| err("no `:`"))?;
        let gear = match gear.trim() {
            "wheel" => DefectGear::Wheel,
            "pinion" => DefectGear::Pinion,
            "none" => DefectGear::None,
            _ => return Err(err("unknown gear")),
        };
        let severity: f64 = severity
            .trim()
            .parse()
            .map_err(|_| err("severity is not a number"))?;
        if !(0.0..1.0).contains(&severity) {
            return Err(err("severity must be in [0, 1)"));
        }
        let at_s = parse_duration_s(at).map_err(|why| err(&why))?;
        Ok(Self {
            gear,
            severity,
            at_s,
        })
    }
}

/// `30s`, `2m`, `1.5h`, `45` (seconds) → seconds.
pub fn parse_duration_s(text: &str) -> Result<f64, String> {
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
        .map_err(|_| format!("`{text}` is not a duration (e.g. 30s, 2m, 1.5h)"))?;
    if !(v.is_finite() && v >= 0.0) {
        return Err(format!("`{text}` must be a finite duration ≥ 0"));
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
        let given = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScheduleError {
            what: "--speed-profile",
            given: given.clone(),
            why: e.to_string(),
        })?;
        Self::parse(&text).map_err(|why| ScheduleError {
            what: "--speed-profile",
            given,
            why,
        })
    }

    /// Parses the CSV text of [`SpeedProfile::from_file`].
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut steps = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') || (i == 0 && line.starts_with('t')) {
                continue;
            }
            let (t, rpm) = line
                .split_once(',')
                .ok_or_else(|| format!("line {}: expected `t_s,pinion_rpm`", i + 1))?;
            let t: f64 = t
                .trim()
                .parse()
                .map_err(|_| format!("line {}: bad time", i + 1))?;
            let rpm: f64 = rpm
                .trim()
                .parse()
                .map_err(|_| format!("line {}: bad speed", i + 1))?;
            if !(t.is_finite() && t >= 0.0 && rpm.is_finite() && rpm > 0.0) {
                return Err(format!("line {}: need t ≥ 0 and rpm > 0", i + 1));
            }
            if steps.last().is_some_and(|(t0, _)| *t0 >= t) {
                return Err(format!("line {}: times must increase", i + 1));
            }
            steps.push((t, rpm));
        }
        match steps.first() {
            None => Err("no `t_s,pinion_rpm` line".into()),
            Some((t, _)) if *t > 0.0 => Err("the first step must be at t = 0".into()),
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
        assert!("pinion:1.2@3s".parse::<DefectEvent>().is_err());
        assert!("pinion:0.2@-3s".parse::<DefectEvent>().is_err());
    }

    #[test]
    fn speed_profiles_are_steps() {
        let p = SpeedProfile::parse("t_s,pinion_rpm\n0,1000\n10,1200\n# c\n20,900\n").expect("p");
        assert_eq!(p.rpm_at(0.0), 1000.0);
        assert_eq!(p.rpm_at(15.0), 1200.0);
        assert_eq!(p.rpm_at(99.0), 900.0);
        assert!(SpeedProfile::parse("5,1000\n").is_err());
        assert!(SpeedProfile::parse("0,1000\n0,1200\n").is_err());
    }
}
