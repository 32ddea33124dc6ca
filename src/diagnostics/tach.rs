//! Tachometer pulse validation (spec "Front end" step 1).
//!
//! Once-per-revolution pulse times must be strictly increasing, free of duplicates and imply a
//! plausible shaft speed. A missing pulse shows as an interval much longer than the median
//! (> `gap_ratio` x median, 1.5 by default); it is *reported* as a [`Gap`] and the affected interval
//! is excluded from order tracking — it is never interpolated, since an interpolated pulse would
//! inject a phase error into every sample of two revolutions.

use super::error::{check_positive, DiagError, DiagResult};
use crate::analysis::stats::median;
use serde::{Deserialize, Serialize};

/// Limits used by [`validate_pulses`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TachConfig {
    /// Lowest plausible shaft speed (Hz).
    pub min_shaft_hz: f64,
    /// Highest plausible shaft speed (Hz).
    pub max_shaft_hz: f64,
    /// An interval longer than `gap_ratio` x median interval is a gap (missing pulses).
    pub gap_ratio: f64,
    /// An interval shorter than `spurious_ratio` x median interval is a spurious pulse (error).
    pub spurious_ratio: f64,
    /// Two pulses closer than this (s) are duplicates rather than a (tiny) interval.
    pub duplicate_tol_s: f64,
}

impl Default for TachConfig {
    /// 0.1–500 Hz shaft, gaps at 1.5x median, spurious below 0.5x median, duplicates within 1 ns.
    fn default() -> Self {
        Self {
            min_shaft_hz: 0.1,
            max_shaft_hz: 500.0,
            gap_ratio: 1.5,
            spurious_ratio: 0.5,
            duplicate_tol_s: 1e-9,
        }
    }
}

/// One reported gap: the interval between pulses `index` and `index + 1` is too long.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct Gap {
    /// Index (into the pulse list) of the last pulse before the gap.
    pub index: usize,
    /// Time of that pulse (s).
    pub start_s: f64,
    /// Time of the next pulse after the gap (s).
    pub end_s: f64,
    /// Estimated number of missing pulses: round(interval / median) − 1, at least 1.
    pub missing: usize,
}

/// Pulse times that passed validation, with the gaps found in them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ValidatedTach {
    times_s: Vec<f64>,
    gaps: Vec<Gap>,
    median_period_s: f64,
}

impl ValidatedTach {
    /// The pulse times (s), unchanged.
    pub fn times_s(&self) -> &[f64] {
        &self.times_s
    }

    /// The gaps (missing pulses), in time order.
    pub fn gaps(&self) -> &[Gap] {
        &self.gaps
    }

    /// Median pulse interval (s); its inverse is a robust mean shaft speed.
    pub fn median_period_s(&self) -> f64 {
        self.median_period_s
    }

    /// Robust shaft speed f = 1 / median interval (Hz).
    pub fn median_shaft_hz(&self) -> f64 {
        1.0 / self.median_period_s
    }

    /// True if interval `k` (pulses `k` → `k + 1`) is a gap.
    pub fn is_gap(&self, k: usize) -> bool {
        self.gaps.binary_search_by(|g| g.index.cmp(&k)).is_ok()
    }

    /// Contiguous runs of pulses without gaps, as index ranges `[first, last]` (inclusive) into
    /// [`Self::times_s`]. Each run of `m` pulses holds `m − 1` whole revolutions.
    pub fn segments(&self) -> Vec<(usize, usize)> {
        let mut out = Vec::with_capacity(self.gaps.len() + 1);
        let mut first = 0;
        for g in &self.gaps {
            out.push((first, g.index));
            first = g.index + 1;
        }
        out.push((first, self.times_s.len() - 1));
        out
    }
}

fn check_config(cfg: &TachConfig) -> DiagResult<()> {
    check_positive(cfg.min_shaft_hz, "min_shaft_hz")?;
    check_positive(cfg.max_shaft_hz, "max_shaft_hz")?;
    if cfg.max_shaft_hz <= cfg.min_shaft_hz {
        return Err(DiagError::InvalidParameter {
            name: "max_shaft_hz",
            reason: "must exceed min_shaft_hz".into(),
        });
    }
    if !(cfg.gap_ratio > 1.0 && cfg.spurious_ratio > 0.0 && cfg.spurious_ratio < 1.0) {
        return Err(DiagError::InvalidParameter {
            name: "gap_ratio/spurious_ratio",
            reason: "need gap_ratio > 1 and 0 < spurious_ratio < 1".into(),
        });
    }
    Ok(())
}

/// Ordering checks: finite, no duplicates (|Δt| ≤ tol), strictly increasing.
fn check_order(t: &[f64], tol_s: f64) -> DiagResult<()> {
    if let Some(index) = t.iter().position(|v| !v.is_finite()) {
        return Err(DiagError::NonFinite {
            what: "tach pulse times",
            index,
        });
    }
    for i in 1..t.len() {
        let dt = t[i] - t[i - 1];
        if dt.abs() <= tol_s {
            return Err(DiagError::DuplicatePulse {
                index: i,
                t_s: t[i],
            });
        }
        if dt < 0.0 {
            return Err(DiagError::NonIncreasingPulse {
                index: i,
                t_s: t[i],
                prev_s: t[i - 1],
            });
        }
    }
    Ok(())
}

/// Validates once-per-revolution pulse times.
///
/// Checks, in order: at least 3 pulses; finite; no duplicates; strictly increasing; each interval
/// Δt_k either ≈ the median (a revolution), > `gap_ratio`·median (a [`Gap`] of
/// round(Δt/median) − 1 missing pulses) or < `spurious_ratio`·median (error); the speed implied by
/// every interval, (missing + 1)/Δt, must lie in `[min_shaft_hz, max_shaft_hz]`.
pub fn validate_pulses(times_s: &[f64], cfg: &TachConfig) -> DiagResult<ValidatedTach> {
    check_config(cfg)?;
    if times_s.len() < 3 {
        return Err(DiagError::TooShort {
            what: "tach pulse times",
            need: 3,
            got: times_s.len(),
        });
    }
    check_order(times_s, cfg.duplicate_tol_s)?;
    let intervals: Vec<f64> = times_s.windows(2).map(|w| w[1] - w[0]).collect();
    let med = median(&intervals);
    let mut gaps = Vec::new();
    for (k, &dt) in intervals.iter().enumerate() {
        let index = k + 1;
        if dt < cfg.spurious_ratio * med {
            return Err(DiagError::SpuriousPulse {
                index,
                t_s: times_s[index],
                interval_s: dt,
                median_s: med,
            });
        }
        let mut revs = 1usize;
        if dt > cfg.gap_ratio * med {
            revs = ((dt / med).round() as usize).max(2);
            gaps.push(Gap {
                index: k,
                start_s: times_s[k],
                end_s: times_s[index],
                missing: revs - 1,
            });
        }
        let shaft_hz = revs as f64 / dt;
        if !(cfg.min_shaft_hz..=cfg.max_shaft_hz).contains(&shaft_hz) {
            return Err(DiagError::ImplausibleSpeed {
                index,
                t_s: times_s[index],
                shaft_hz,
                min_hz: cfg.min_shaft_hz,
                max_hz: cfg.max_shaft_hz,
            });
        }
    }
    Ok(ValidatedTach {
        times_s: times_s.to_vec(),
        gaps,
        median_period_s: med,
    })
}

/// Synthetic once-per-revolution pulses for a constant shaft speed (the tacholess case):
/// t_k = t0 + k / f_shaft for all t_k in `[t0, t0 + duration_s]`.
///
/// Use it with a speed from [`crate::diagnostics::drivetrain_speed::estimate_stage_speed`]; the outputs then carry the
/// caveat that speed was estimated, not measured (spec step 1).
pub fn synthetic_pulses(shaft_hz: f64, t0_s: f64, duration_s: f64) -> DiagResult<Vec<f64>> {
    check_positive(shaft_hz, "shaft_hz")?;
    check_positive(duration_s, "duration_s")?;
    if !t0_s.is_finite() {
        return Err(DiagError::InvalidParameter {
            name: "t0_s",
            reason: "must be finite".into(),
        });
    }
    // floor with a tiny tolerance so that an exact multiple includes the end pulse.
    let n = (duration_s * shaft_hz * (1.0 + 1e-12)).floor() as usize;
    Ok((0..=n).map(|k| t0_s + k as f64 / shaft_hz).collect())
}

/// Rising-edge times of a once-per-revolution pulse train (a tach voltage channel as a DAQ
/// records it), sampled at `fs_hz` with sample 0 at `t0_s`.
///
/// Threshold at the mid-level (min + max)/2 with hysteresis: an edge is an upward crossing of the
/// mid-level by a signal that was below mid − 10 % of the range since the previous edge, so
/// noise around the threshold or on the plateaus does not double-count. A record that starts
/// high gives no edge until it has been low once.
/// The crossing time is interpolated linearly between the two samples around the mid-level.
/// A flat channel (range at round-off level) is an error: it carries no pulses. The times still
/// need [`validate_pulses`].
pub fn pulse_train_rising_edges(x: &[f64], fs_hz: f64, t0_s: f64) -> DiagResult<Vec<f64>> {
    super::error::check_finite(x, "tach pulse train")?;
    check_positive(fs_hz, "fs_hz")?;
    let (lo, hi) = x
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
    let range = hi - lo;
    if range <= 1e-12 * hi.abs().max(lo.abs()).max(f64::MIN_POSITIVE) {
        return Err(DiagError::ZeroVariance {
            what: "tach pulse train (flat channel, no pulses)",
        });
    }
    let mid = 0.5 * (lo + hi);
    let low = mid - 0.1 * range;
    let mut armed = false;
    let mut edges = Vec::new();
    for i in 0..x.len() {
        if x[i] < low {
            armed = true;
        } else if armed && i > 0 && x[i - 1] < mid && x[i] >= mid {
            let frac = (mid - x[i - 1]) / (x[i] - x[i - 1]);
            edges.push(t0_s + (i as f64 - 1.0 + frac) / fs_hz);
            armed = false;
        }
    }
    Ok(edges)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uniform(n: usize, f: f64) -> Vec<f64> {
        (0..n).map(|k| 0.01 + k as f64 / f).collect()
    }

    #[test]
    fn clean_pulses_validate() {
        let t = uniform(50, 25.0);
        let v = validate_pulses(&t, &TachConfig::default()).unwrap();
        assert!(v.gaps().is_empty());
        assert!((v.median_shaft_hz() - 25.0).abs() < 1e-9);
        assert_eq!(v.segments(), vec![(0, 49)]);
    }

    #[test]
    fn duplicate_is_reported_with_index() {
        let mut t = uniform(20, 25.0);
        t.insert(7, t[6]);
        let e = validate_pulses(&t, &TachConfig::default()).unwrap_err();
        assert_eq!(
            e,
            DiagError::DuplicatePulse {
                index: 7,
                t_s: t[6]
            }
        );
    }

    #[test]
    fn non_increasing_is_reported_with_index() {
        let mut t = uniform(20, 25.0);
        t.swap(10, 11);
        match validate_pulses(&t, &TachConfig::default()).unwrap_err() {
            DiagError::NonIncreasingPulse { index, .. } => assert_eq!(index, 11),
            e => panic!("wrong error {e}"),
        }
    }

    #[test]
    fn missing_pulse_is_a_gap_not_interpolated() {
        let full = uniform(30, 20.0);
        let mut t = full.clone();
        t.remove(12); // pulses 11 -> (12 missing) -> 13
        let v = validate_pulses(&t, &TachConfig::default()).unwrap();
        assert_eq!(v.times_s().len(), 29, "nothing interpolated");
        assert_eq!(v.gaps().len(), 1);
        let g = v.gaps()[0];
        assert_eq!(g.index, 11);
        assert_eq!(g.missing, 1);
        assert!((g.start_s - full[11]).abs() < 1e-12 && (g.end_s - full[13]).abs() < 1e-12);
        assert!(v.is_gap(11) && !v.is_gap(10));
        assert_eq!(v.segments(), vec![(0, 11), (12, 28)]);
        // Two consecutive missing pulses.
        let mut t2 = full.clone();
        t2.drain(5..7);
        let v2 = validate_pulses(&t2, &TachConfig::default()).unwrap();
        assert_eq!(v2.gaps()[0].missing, 2);
        assert_eq!(v2.gaps()[0].index, 4);
    }

    #[test]
    fn implausible_speed_and_spurious_pulse() {
        let t = uniform(20, 25.0);
        let cfg = TachConfig {
            max_shaft_hz: 20.0,
            ..TachConfig::default()
        };
        assert!(matches!(
            validate_pulses(&t, &cfg),
            Err(DiagError::ImplausibleSpeed { index: 1, .. })
        ));
        let mut t2 = t.clone();
        t2.insert(5, 0.5 * (t[4] + t[5]));
        assert!(matches!(
            validate_pulses(&t2, &TachConfig::default()),
            Err(DiagError::SpuriousPulse { index: 5, .. })
        ));
        assert!(matches!(
            validate_pulses(&t[..2], &TachConfig::default()),
            Err(DiagError::TooShort { .. })
        ));
        let mut t3 = t.clone();
        t3[3] = f64::NAN;
        assert!(matches!(
            validate_pulses(&t3, &TachConfig::default()),
            Err(DiagError::NonFinite { index: 3, .. })
        ));
    }

    #[test]
    fn pulse_train_edges_are_interpolated_and_debounced() {
        let fs = 1000.0;
        let f = 7.3;
        // 0–5 V square pulses with 20 % duty and ±0.4 V ripple near the threshold: one edge each.
        let x: Vec<f64> = (0..3000)
            .map(|i| {
                let ph = (i as f64 / fs * f).fract();
                let v = if ph < 0.2 { 5.0 } else { 0.0 };
                v + 0.4 * (i as f64 * 2.1).sin()
            })
            .collect();
        let e = pulse_train_rising_edges(&x, fs, 0.5).unwrap();
        assert_eq!(e.len(), 21, "{e:?}");
        for (k, t) in e.iter().enumerate() {
            let want = 0.5 + (k + 1) as f64 / f;
            assert!((t - want).abs() < 1.5 / fs, "edge {k}: {t} vs {want}");
        }
        assert!(pulse_train_rising_edges(&[1.0; 10], fs, 0.0).is_err());
    }

    #[test]
    fn synthetic_pulses_are_uniform() {
        let p = synthetic_pulses(10.0, 0.5, 2.0).unwrap();
        assert_eq!(p.len(), 21);
        assert!((p[20] - 2.5).abs() < 1e-12);
        assert!(synthetic_pulses(0.0, 0.0, 1.0).is_err());
    }
}
