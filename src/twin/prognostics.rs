//! The prognosis stage of a twin asset: each gear's model-based severity, window by window,
//! into its [`DamageHistory`], and the remaining useful life of the gear that fails first
//! ([`crate::diagnostics::prognosis`]). Its histories are part of the asset's retained state,
//! so a restart or a handover continues the fit instead of starting it again.

use std::collections::BTreeMap;

use crate::diagnostics::prognosis::{DamageHistory, DamagePoint, Prognosis, PrognosisConfig};
use crate::diagnostics::signatures::{DefectEstimate, BAND_DELTA_CHI2};
use crate::model::DefectGear;
use crate::stream::messages::{PrognosisMessage, PrognosisStatus};

/// The smallest standard uncertainty given to a severity point: a band narrower than this is
/// the bank's resolution, not the estimate's.
pub const MIN_SEVERITY_SIGMA: f64 = 0.002;

/// The gears a twin stage's defect can sit on, by their alarm names.
const GEARS: [(DefectGear, &str); 2] =
    [(DefectGear::Pinion, "pinion"), (DefectGear::Wheel, "wheel")];

/// One asset's prognosis: the histories of its gears and the latest answer.
#[derive(Debug, Clone, Default)]
pub struct Prognostics {
    config: PrognosisConfig,
    histories: BTreeMap<String, DamageHistory>,
    latest: Option<PrognosisMessage>,
}

/// The times of one diagnosed window (ns).
#[derive(Debug, Clone, Copy)]
pub struct WindowTimes {
    /// The first sample.
    pub start_ns: u64,
    /// Just after the last sample: the diagnosis time, which the remaining life counts from.
    pub end_ns: u64,
}

impl Prognostics {
    /// An empty stage with these settings.
    pub fn new(config: PrognosisConfig) -> Self {
        Self {
            config,
            histories: BTreeMap::new(),
            latest: None,
        }
    }

    /// The settings.
    pub fn config(&self) -> &PrognosisConfig {
        &self.config
    }

    /// Adds a window's estimate and answers for the gear that fails first: its point sits at the
    /// window's middle (the estimate is the window's mean state), its uncertainty is the
    /// severity band (±2σ at Δχ² = [`BAND_DELTA_CHI2`]); `alerted(gear)` says whether the gear's
    /// alert condition holds now. No point without an estimate or outside the bank (the model
    /// does not describe that window); a window located on one gear is S = 0 for the other
    /// (kept only once that gear has been in alert or above the defect level).
    /// `None` until a gear has been in alert.
    pub fn update(
        &mut self,
        times: WindowTimes,
        estimate: Option<&DefectEstimate>,
        alerted: impl Fn(DefectGear) -> bool,
    ) -> Option<PrognosisMessage> {
        let points: Vec<(&str, f64, f64)> = estimate
            .filter(|e| !e.outside_bank)
            .map(|e| {
                let sigma = (0.5 * (e.severity_high - e.severity_low) / BAND_DELTA_CHI2.sqrt())
                    .max(MIN_SEVERITY_SIGMA);
                GEARS
                    .iter()
                    .map(|(gear, name)| {
                        let value = if e.location == *gear { e.severity } else { 0.0 };
                        (*name, value, sigma)
                    })
                    .collect()
            })
            .unwrap_or_default();
        self.update_components(times, &points, |name| {
            GEARS.iter().any(|(gear, n)| *n == name && alerted(*gear))
        })
    }

    /// Adds a window's indicator per component, `(name, value, σ)` (a drivetrain asset's
    /// components' health indicators), and answers for the component that fails first;
    /// `alerted(name)` says whether its alert condition holds now.
    pub fn update_components(
        &mut self,
        times: WindowTimes,
        points: &[(&str, f64, f64)],
        alerted: impl Fn(&str) -> bool,
    ) -> Option<PrognosisMessage> {
        let mid_s = 0.5 * (times.start_ns as f64 + times.end_ns as f64) * 1e-9;
        for &(name, value, sigma) in points {
            let point = DamagePoint {
                t_s: mid_s,
                value,
                sigma,
            };
            self.histories.entry(name.to_string()).or_default().push(
                point,
                alerted(name),
                &self.config,
            );
        }
        self.histories
            .retain(|_, h| !h.points.is_empty() || h.alert_since_s.is_some());
        let answer = self.answer(times.end_ns);
        if answer.is_some() {
            self.latest.clone_from(&answer);
        }
        answer
    }

    /// The latest answer (kept in the retained state).
    pub fn latest(&self) -> Option<&PrognosisMessage> {
        self.latest.as_ref()
    }

    /// The prognosis of every gear in alert at `now_ns`, and the one to act on: the earliest
    /// failure among the estimates, else the gear in alert longest.
    fn answer(&self, now_ns: u64) -> Option<PrognosisMessage> {
        let now_s = now_ns as f64 * 1e-9;
        let answers: Vec<PrognosisMessage> = self
            .histories
            .iter()
            .filter_map(|(name, h)| {
                let since_s = h.alert_since_s?;
                let p = h.prognose_at(now_s, &self.config);
                Some(message(name, &p, h, since_s, now_ns, &self.config))
            })
            .collect();
        let earliest = answers.iter().filter(|m| m.rul_s.is_some()).min_by(|a, b| {
            a.rul_s
                .unwrap_or(f64::INFINITY)
                .total_cmp(&b.rul_s.unwrap_or(f64::INFINITY))
        });
        earliest
            .or_else(|| answers.iter().min_by_key(|m| m.alert_since_ns))
            .cloned()
    }

    /// The histories, by gear name (the retained part).
    pub fn histories(&self) -> &BTreeMap<String, DamageHistory> {
        &self.histories
    }

    /// Continues from retained histories and the latest answer.
    pub fn restore(
        &mut self,
        histories: &BTreeMap<String, DamageHistory>,
        latest: Option<&PrognosisMessage>,
    ) {
        self.histories = histories.clone();
        self.latest = latest.cloned();
    }
}

/// The wire form of one gear's prognosis.
fn message(
    component: &str,
    p: &Prognosis,
    history: &DamageHistory,
    since_s: f64,
    now_ns: u64,
    config: &PrognosisConfig,
) -> PrognosisMessage {
    let mut m = PrognosisMessage {
        component: component.to_string(),
        status: PrognosisStatus::Estimate,
        model: None,
        model_weight: None,
        rul_s: None,
        rul_low_s: None,
        rul_high_s: None,
        failure_threshold: config.failure_threshold,
        since_ns: now_ns,
        failure_ns: None,
        alert_since_ns: (since_s * 1e9).round().max(0.0) as u64,
        points: history.points.len() as u64,
        curve: None,
        note: None,
    };
    match p {
        Prognosis::Estimate(e) => {
            m.model = Some(e.model.clone());
            m.model_weight = Some(e.model_weight);
            m.rul_s = Some(e.rul_s);
            m.rul_low_s = Some(e.rul_low_s);
            m.rul_high_s = Some(e.rul_high_s);
            m.failure_ns = Some(now_ns.saturating_add((e.rul_s * 1e9).round() as u64));
            m.curve = Some(e.curve);
        }
        Prognosis::Flat { never_share } => {
            m.status = PrognosisStatus::Flat;
            m.note = Some(format!(
                "no date: the severity does not clearly grow ({:.0} % of the fitted trends never reach {})",
                100.0 * never_share,
                config.failure_threshold
            ));
        }
        Prognosis::TooFewPoints { points, needed } => {
            m.status = PrognosisStatus::TooFewPoints;
            m.note = Some(format!(
                "no date yet: {points} of {needed} windows since the first alert"
            ));
        }
        Prognosis::AtThreshold => {
            m.status = PrognosisStatus::AtThreshold;
            m.rul_s = Some(0.0);
            m.rul_low_s = Some(0.0);
            m.rul_high_s = Some(0.0);
            m.failure_ns = Some(now_ns);
            m.note = Some(format!(
                "the severity is at or above the failure threshold {}",
                config.failure_threshold
            ));
        }
        Prognosis::BeforeAlert => {
            m.status = PrognosisStatus::TooFewPoints;
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn estimate(gear: DefectGear, s: f64) -> DefectEstimate {
        DefectEstimate {
            location: gear,
            severity: s,
            severity_low: s - 0.01,
            severity_high: s + 0.01,
            outside_bank: false,
            distance_chi2: 1.0,
        }
    }

    fn window(k: u64) -> WindowTimes {
        let start_ns = 1_700_000_000_000_000_000 + k * 5_000_000_000;
        WindowTimes {
            start_ns,
            end_ns: start_ns + 10_000_000_000,
        }
    }

    #[test]
    fn nothing_before_the_alert_then_the_gear_in_alert_with_its_date() {
        let mut stage = Prognostics::new(PrognosisConfig::default());
        // A linear rise with a deterministic ±0.003 wobble (noise the fit must see).
        let law = |k: u64| 0.05 + 0.004 * k as f64 + 0.003 * (k as f64 * 2.1).sin();
        let mut last = None;
        for k in 0..80 {
            let s = law(k);
            let out = stage.update(window(k), Some(&estimate(DefectGear::Pinion, s)), |g| {
                g == DefectGear::Pinion && s >= 0.2
            });
            if law(k) < 0.2 && last.is_none() {
                assert_eq!(out, None, "window {k}: no prognosis before the first alert");
            }
            last = out.or(last);
        }
        let m = last.expect("a prognosis after the alert");
        assert_eq!(
            (m.component.as_str(), m.status),
            ("pinion", PrognosisStatus::Estimate)
        );
        // S = 0.05 + 0.004 k at window k's middle, 5 s after its start: 0.7 at k = 162.5, which
        // is (162.5 − 79)·5 − 5 s after the end of the last window (k = 79).
        let truth_s = (162.5 - 79.0) * 5.0 - 5.0;
        let rul = m.rul_s.expect("estimate");
        assert!((rul - truth_s).abs() < 0.1 * truth_s, "{rul} vs {truth_s}");
        assert!(
            m.rul_low_s.unwrap() <= truth_s && truth_s <= m.rul_high_s.unwrap(),
            "{m:?}"
        );
        assert_eq!(m.since_ns, window(79).end_ns);
        assert_eq!(m.failure_ns, Some(m.since_ns + (rul * 1e9).round() as u64));
        assert_eq!(m.failure_threshold, 0.7);
        // The wheel, S = 0 throughout and never in alert, keeps nothing (bounded state).
        assert_eq!(stage.histories().keys().collect::<Vec<_>>(), ["pinion"]);
    }

    #[test]
    fn a_restored_stage_answers_as_the_one_it_was_taken_from() {
        let mut a = Prognostics::new(PrognosisConfig::default());
        let mut b = Prognostics::new(PrognosisConfig::default());
        for k in 0..60 {
            let s = 0.05 * (k as f64 / 25.0).exp();
            let e = estimate(DefectGear::Pinion, s);
            let alerted = |g| g == DefectGear::Pinion && s >= 0.2;
            let out_a = a.update(window(k), Some(&e), alerted);
            if k == 45 {
                let text = serde_json::to_string(a.histories()).expect("json");
                b.restore(&serde_json::from_str(&text).expect("json"), a.latest());
            } else if k > 45 {
                assert_eq!(b.update(window(k), Some(&e), alerted), out_a, "window {k}");
            }
        }
    }

    #[test]
    fn a_drivetrain_component_gets_the_date_its_health_indicator_reaches_the_threshold() {
        let cfg = PrognosisConfig {
            failure_threshold: 2.0,
            min_value: 0.5,
            ..PrognosisConfig::default()
        };
        let mut stage = Prognostics::new(cfg);
        let mut last = None;
        for k in 0..60u64 {
            // The bearing's HI rises 0.02 per window from 0.3 (alert at 1 from k = 35 on);
            // the gear stays at 0.4.
            let hi = 0.3 + 0.02 * k as f64 + 0.01 * (k as f64 * 1.7).sin();
            let points = [("input bearing", hi, 0.1), ("input pinion 16T", 0.4, 0.1)];
            last = stage
                .update_components(window(k), &points, |name| {
                    name == "input bearing" && hi >= 1.0
                })
                .or(last);
        }
        let m = last.expect("a prognosis");
        assert_eq!(m.component, "input bearing");
        assert_eq!(m.failure_threshold, 2.0);
        // 2.0 at k = 85 (middle 5 s after its start), from the end of window 59.
        let truth_s = (85.0 - 59.0) * 5.0 - 5.0;
        let rul = m.rul_s.expect("estimate");
        assert!(
            (rul - truth_s).abs() < 0.15 * truth_s,
            "{rul} vs {truth_s}: {m:?}"
        );
        assert!(
            !stage.histories().contains_key("input pinion 16T"),
            "a component below half the alert level and never alerted keeps nothing"
        );
    }

    #[test]
    fn windows_outside_the_bank_add_no_point() {
        let mut stage = Prognostics::new(PrognosisConfig::default());
        let mut e = estimate(DefectGear::Pinion, 0.3);
        e.outside_bank = true;
        assert_eq!(stage.update(window(0), Some(&e), |_| true), None);
        assert!(stage.histories().is_empty());
        assert_eq!(stage.update(window(1), None, |_| true), None);
    }
}
