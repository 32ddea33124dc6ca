//! Online commissioning: an asset learns its healthy baseline from its own operation
//! (issue 31, item 5), bin by bin, with the statistics of [`super::drivetrain_baseline`].
//!
//! Every node window that no armed bin covers is kept in a *pending bin* of its operating point
//! (its load, and its reference speed within [`DrivetrainLearnConfig::speed_cluster`] of the
//! speed that opened the bin). Its verdict is `commissioning`, and nothing damage-related
//! alarms. A pending bin is *armed* once it holds [`CommissionConfig::windows`] node windows from
//! at least [`CommissionConfig::periods`] separate periods: it is then learned exactly as
//! `geartwin baseline learn` learns a bin with no neighbour (each period is one "run", so the
//! between-run spread is that of the periods), frozen, and every later window of that operating
//! point is judged against it. Armed bins never learn again: a fault developing after arming
//! must not become part of the healthy reference.
//!
//! Periods. Runs of one machine at one operating point differ by more than the windows of one
//! run do (temperature, mounting, a slightly different speed), and a baseline from one stretch of
//! operation cannot know by how much. A new period starts where the stream restarted (a sequence
//! restart or a time jump), where more than [`CommissionConfig::period_gap_s`] passed since the
//! previous window, and where the previous window was of another operating point (the machine
//! left the bin and came back).
//!
//! Memory is bounded: a pending bin keeps at most `windows` node windows of each period (the
//! newest), and at most [`MAX_PENDING_BINS`] pending bins are kept (the least recently fed is
//! dropped and counted).
//!
//! Commands: `finish` arms every pending bin with at least
//! [`DrivetrainLearnConfig::min_windows`] baseline windows (one period is then allowed: the
//! operator says the machine was healthy; its between-run spread is the repeatability τ alone),
//! drops the rest and stops learning (an operating point no bin covers is then `unknown`);
//! `reset` forgets every commissioned bin and learns again from the next window.

use super::drivetrain::{DrivetrainSpec, DrivetrainWindow, FeatureKey};
use super::drivetrain_baseline::{
    key_mismatch, same_load, DrivetrainBaseline, DrivetrainLearnConfig, OperatingBin,
};
use super::error::{DiagError, DiagResult};
use crate::analysis::stats::median;
use serde::{Deserialize, Serialize};

/// Pending bins kept at most (operating points seen but not yet armed).
pub const MAX_PENDING_BINS: usize = 64;

/// Fewest separate periods a bin may be armed from ([`CommissionConfig::periods`] is at least
/// this).
pub const MIN_PERIODS: usize = 2;

/// Settings of an asset's commissioning (`commission = { … }` in the assets file).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CommissionConfig {
    /// Node windows a bin is armed from.
    pub windows: usize,
    /// Separate periods those windows must come from (≥ [`MIN_PERIODS`]).
    pub periods: usize,
    /// A pause longer than this between two windows starts a new period (s).
    pub period_gap_s: f64,
    /// Length of the baseline windows the features are taken on (s).
    pub window_s: f64,
}

/// Default of [`CommissionConfig::period_gap_s`]: ten minutes, the usual averaging period of
/// a wind turbine's SCADA data; two periods are then two separate stretches of operation.
pub const DEFAULT_PERIOD_GAP_S: f64 = 600.0;

/// Whether the asset still learns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum CommissionPhase {
    /// Operating points no bin covers are learned.
    Learning,
    /// `finish` was given: nothing more is learned until `reset`.
    Finished,
}

/// How a commissioned bin was armed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum ArmedBy {
    /// It reached its windows from enough periods.
    Windows,
    /// The `finish` command armed it as it was.
    Finish,
}

/// One node window kept in a pending bin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PendingWindow {
    /// Its period.
    pub period: u64,
    /// When it ended (ns, the stream's time).
    pub end_ns: u64,
    /// Its baseline windows' features (`run` = the period).
    pub windows: Vec<DrivetrainWindow>,
}

/// An operating point seen but not yet armed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PendingBin {
    /// Stable id (to tell whether the previous window was of this bin).
    pub id: u64,
    /// Its load (none: not stated).
    pub load_nm: Option<f64>,
    /// The reference speed that opened it (Hz).
    pub anchor_hz: f64,
    /// The node windows kept, oldest first.
    pub windows: Vec<PendingWindow>,
}

impl PendingBin {
    fn periods(&self) -> usize {
        let mut p: Vec<u64> = self.windows.iter().map(|w| w.period).collect();
        p.sort_unstable();
        p.dedup();
        p.len()
    }

    fn baseline_windows(&self) -> Vec<DrivetrainWindow> {
        self.windows
            .iter()
            .flat_map(|w| w.windows.iter().cloned())
            .collect()
    }

    fn speeds(&self) -> Vec<f64> {
        self.windows
            .iter()
            .flat_map(|w| w.windows.iter().map(|x| x.reference_hz))
            .collect()
    }

    /// Keeps at most `per_period` node windows of `period` (the newest).
    fn bound(&mut self, period: u64, per_period: usize) {
        let of_period = self.windows.iter().filter(|w| w.period == period).count();
        if of_period > per_period {
            if let Some(i) = self.windows.iter().position(|w| w.period == period) {
                self.windows.remove(i);
            }
        }
    }
}

/// A commissioned bin's history, beside the bin itself.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ArmedBin {
    /// Node windows it was learned from.
    pub node_windows: usize,
    /// When it was armed (ns, the stream's time).
    pub armed_ns: u64,
    /// How.
    pub by: ArmedBy,
}

/// One node window to learn from.
#[derive(Debug)]
pub struct LearnWindow<'a> {
    /// Its baseline windows' features.
    pub windows: Vec<DrivetrainWindow>,
    /// What each of their features measures.
    pub keys: &'a [FeatureKey],
    /// The drivetrain.
    pub drivetrain: &'a DrivetrainSpec,
    /// Sample rate (Hz).
    pub fs_hz: f64,
    /// Start and end (ns, the stream's time).
    pub start_ns: u64,
    /// End.
    pub end_ns: u64,
    /// The stream restarted since the previous window (a sequence restart, a gap).
    pub restarted: bool,
    /// Bins from elsewhere (the baseline file's) that a new bin must not reach into.
    pub others: &'a [OperatingBin],
}

/// What learning a window did.
#[derive(Debug, Clone, PartialEq)]
pub enum Progress {
    /// The window was kept; its bin is not armed yet.
    Learning {
        /// Node windows its bin holds.
        windows: usize,
        /// Of how many periods.
        periods: usize,
    },
    /// The window armed its bin.
    Armed(OperatingBin),
}

/// The commissioning of one asset (module docs): the bins it armed and those it is learning.
/// Kept in the asset's retained state, so a restart and a failover continue it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Commissioning {
    /// The settings.
    pub config: CommissionConfig,
    /// Learning or finished.
    pub phase: CommissionPhase,
    /// The armed bins (none until the first window gives the feature names).
    pub learned: Option<DrivetrainBaseline>,
    /// Per armed bin (in `learned.bins` order) how it was armed.
    pub armed: Vec<ArmedBin>,
    /// The pending bins.
    pub pending: Vec<PendingBin>,
    /// The current period.
    pub period: u64,
    /// The next pending bin's id.
    pub next_id: u64,
    /// The end of the previous window (ns).
    pub last_end_ns: Option<u64>,
    /// The pending bin the previous window went to (none: it was judged, or none yet).
    pub last_pending: Option<u64>,
    /// Pending bins dropped to bound memory.
    pub dropped_bins: u64,
}

/// One bin as `…/commission` answers it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct CommissionBin {
    /// `armed` or `learning`.
    pub state: CommissionBinState,
    /// Where it comes from: `file` (the baseline file), `commissioned`, or `pending`.
    pub source: CommissionBinSource,
    /// Lowest reference speed covered (Hz; for a pending bin: seen).
    pub reference_hz_min: f64,
    /// Highest.
    pub reference_hz_max: f64,
    /// Load (none: not stated).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub load_nm: Option<f64>,
    /// Node windows learned from (a file's bin: its baseline windows).
    pub windows: usize,
    /// Separate periods (a file's bin: its runs).
    pub periods: usize,
    /// How it was armed (a commissioned bin).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub armed_by: Option<ArmedBy>,
}

/// A bin's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum CommissionBinState {
    /// Judged against.
    Armed,
    /// Still learning: its windows' verdict is `commissioning`.
    Learning,
}

/// Where a bin comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum CommissionBinSource {
    /// The asset's baseline file.
    File,
    /// Armed online.
    Commissioned,
    /// Being learned.
    Pending,
}

/// What `…/commission` answers: the settings, the phase and every bin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct CommissionStatus {
    /// Asset id.
    pub asset: String,
    /// Learning or finished.
    pub phase: CommissionPhase,
    /// Node windows a bin is armed from.
    pub windows_required: usize,
    /// Periods they must come from.
    pub periods_required: usize,
    /// Pause that starts a new period (s).
    pub period_gap_s: f64,
    /// The current period (counts from 1).
    pub period: u64,
    /// Every bin: the file's, the commissioned, the pending.
    pub bins: Vec<CommissionBin>,
    /// Pending bins dropped to bound memory.
    pub dropped_bins: u64,
}

/// What an operator asks of a commissioning.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum CommissionAction {
    /// Arm what can be armed and stop learning (module docs).
    Finish,
    /// Forget every commissioned bin and learn again.
    Reset,
}

/// One command on `<prefix>/<asset>/commission/command` (`schemas/CommissionCommand.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct CommissionCommand {
    /// Asset id.
    pub asset: String,
    /// Who sends it.
    pub user: String,
    /// What to do.
    pub command: CommissionAction,
    /// Free-text comment.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub comment: Option<String>,
}

impl Commissioning {
    /// A commissioning that has learned nothing.
    pub fn new(config: CommissionConfig) -> Self {
        Self {
            config,
            phase: CommissionPhase::Learning,
            learned: None,
            armed: Vec::new(),
            pending: Vec::new(),
            period: 0,
            next_id: 0,
            last_end_ns: None,
            last_pending: None,
            dropped_bins: 0,
        }
    }

    /// The armed bins as a baseline to judge against (none before the first is armed).
    pub fn baseline(&self) -> Option<&DrivetrainBaseline> {
        self.learned.as_ref().filter(|b| !b.bins.is_empty())
    }

    /// Whether operating points no bin covers are still learned.
    pub fn is_learning(&self) -> bool {
        self.phase == CommissionPhase::Learning
    }

    /// A window judged against an armed bin (or refused): the next window kept starts a new
    /// period, as the machine was elsewhere in between.
    pub fn judged_elsewhere(&mut self, end_ns: u64) {
        self.last_pending = None;
        self.last_end_ns = Some(end_ns);
    }

    /// Keeps a window no armed bin covers (module docs) and arms its bin when it is complete.
    pub fn learn(&mut self, w: LearnWindow<'_>) -> DiagResult<Progress> {
        if w.windows.is_empty() {
            return Err(DiagError::Empty {
                what: "baseline windows in the node window",
            });
        }
        self.check_features(&w)?;
        let speeds: Vec<f64> = w.windows.iter().map(|x| x.reference_hz).collect();
        let speed = median(&speeds);
        let load = w.windows[0].load_nm;
        let cluster = self
            .learned
            .as_ref()
            .map_or(DrivetrainLearnConfig::default().speed_cluster, |b| {
                b.learn.speed_cluster
            });
        let index = match self.pending.iter().position(|b| {
            same_load(b.load_nm, load) && (speed / b.anchor_hz - 1.0).abs() <= cluster
        }) {
            Some(i) => i,
            None => self.open_bin(speed, load),
        };
        let id = self.pending[index].id;
        let gap_ns = (self.config.period_gap_s * 1e9) as u64;
        let new_period = w.restarted
            || self.last_pending != Some(id)
            || self
                .last_end_ns
                .is_none_or(|e| w.start_ns.saturating_sub(e) > gap_ns);
        self.period += u64::from(new_period || self.period == 0);
        self.last_pending = Some(id);
        self.last_end_ns = Some(w.end_ns);
        let period = self.period;
        let windows = w
            .windows
            .into_iter()
            .map(|x| DrivetrainWindow {
                run: period as usize,
                ..x
            })
            .collect();
        let bin = &mut self.pending[index];
        bin.windows.push(PendingWindow {
            period,
            end_ns: w.end_ns,
            windows,
        });
        bin.bound(period, self.config.windows);
        let (n, periods) = (bin.windows.len(), bin.periods());
        if n >= self.config.windows && periods >= self.config.periods {
            let armed = self.arm(index, w.end_ns, ArmedBy::Windows, w.others)?;
            return Ok(Progress::Armed(armed));
        }
        Ok(Progress::Learning {
            windows: n,
            periods,
        })
    }

    /// `finish` (module docs): returns the bins armed and the pending bins dropped.
    pub fn finish(&mut self, now_ns: u64, others: &[OperatingBin]) -> DiagResult<(usize, usize)> {
        let min = self
            .learned
            .as_ref()
            .map_or(DrivetrainLearnConfig::default().min_windows, |b| {
                b.learn.min_windows
            });
        let (mut armed, mut dropped) = (0, 0);
        while let Some(i) = self.pending.iter().position(|_| true) {
            if self.pending[i].baseline_windows().len() >= min {
                self.arm(i, now_ns, ArmedBy::Finish, others)?;
                armed += 1;
            } else {
                self.pending.remove(i);
                dropped += 1;
            }
        }
        self.phase = CommissionPhase::Finished;
        self.last_pending = None;
        Ok((armed, dropped))
    }

    /// `reset` (module docs).
    pub fn reset(&mut self) {
        if let Some(b) = &mut self.learned {
            b.bins.clear();
        }
        self.armed.clear();
        self.pending.clear();
        self.phase = CommissionPhase::Learning;
        self.last_pending = None;
    }

    /// Every bin with its state, the file's (`file`) first.
    pub fn status(&self, asset: &str, file: Option<&DrivetrainBaseline>) -> CommissionStatus {
        let file_bins = file
            .into_iter()
            .flat_map(|b| &b.bins)
            .map(|b| CommissionBin {
                state: CommissionBinState::Armed,
                source: CommissionBinSource::File,
                reference_hz_min: b.reference_hz_min,
                reference_hz_max: b.reference_hz_max,
                load_nm: b.load_nm,
                windows: b.n_windows,
                periods: b.n_runs,
                armed_by: None,
            });
        let learned = self
            .learned
            .iter()
            .flat_map(|b| &b.bins)
            .zip(&self.armed)
            .map(|(b, a)| CommissionBin {
                state: CommissionBinState::Armed,
                source: CommissionBinSource::Commissioned,
                reference_hz_min: b.reference_hz_min,
                reference_hz_max: b.reference_hz_max,
                load_nm: b.load_nm,
                windows: a.node_windows,
                periods: b.n_runs,
                armed_by: Some(a.by),
            });
        let pending = self.pending.iter().map(|b| {
            let s = b.speeds();
            CommissionBin {
                state: CommissionBinState::Learning,
                source: CommissionBinSource::Pending,
                reference_hz_min: s.iter().copied().fold(f64::INFINITY, f64::min),
                reference_hz_max: s.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                load_nm: b.load_nm,
                windows: b.windows.len(),
                periods: b.periods(),
                armed_by: None,
            }
        });
        CommissionStatus {
            asset: asset.to_string(),
            phase: self.phase,
            windows_required: self.config.windows,
            periods_required: self.config.periods,
            period_gap_s: self.config.period_gap_s,
            period: self.period,
            bins: file_bins.chain(learned).chain(pending).collect(),
            dropped_bins: self.dropped_bins,
        }
    }

    /// The learned baseline's features must stay those of the first window (same channels,
    /// drivetrain and sample rate); the first window sets them.
    fn check_features(&mut self, w: &LearnWindow<'_>) -> DiagResult<()> {
        let learned = self.learned.get_or_insert_with(|| {
            DrivetrainBaseline::without_bins(
                w.keys.to_vec(),
                w.drivetrain.clone(),
                w.fs_hz,
                self.config.window_s,
                vec!["online commissioning".into()],
                &DrivetrainLearnConfig::default(),
            )
        });
        if learned.feature_keys.as_slice() != w.keys {
            return Err(DiagError::InvalidParameter {
                name: "commission",
                reason: format!(
                    "the window's features are not the commissioned bins' (channels or gearbox \
                     changed?): {}; `reset` the commissioning to learn anew",
                    key_mismatch(&learned.feature_keys, w.keys)
                ),
            });
        }
        if (learned.fs_hz - w.fs_hz).abs() > 1e-6 * learned.fs_hz {
            return Err(DiagError::InvalidParameter {
                name: "commission",
                reason: format!(
                    "the commissioned bins were learned at {} Hz, this window is at {} Hz; \
                     `reset` the commissioning to learn anew",
                    learned.fs_hz, w.fs_hz
                ),
            });
        }
        Ok(())
    }

    fn open_bin(&mut self, speed: f64, load: Option<f64>) -> usize {
        if self.pending.len() >= MAX_PENDING_BINS {
            let stalest = self
                .pending
                .iter()
                .enumerate()
                .min_by_key(|(_, b)| b.windows.last().map_or(0, |w| w.end_ns))
                .map_or(0, |(i, _)| i);
            self.pending.remove(stalest);
            self.dropped_bins += 1;
        }
        self.pending.push(PendingBin {
            id: self.next_id,
            load_nm: load,
            anchor_hz: speed,
            windows: Vec::new(),
        });
        self.next_id += 1;
        self.pending.len() - 1
    }

    fn arm(
        &mut self,
        index: usize,
        now_ns: u64,
        by: ArmedBy,
        others: &[OperatingBin],
    ) -> DiagResult<OperatingBin> {
        let bin = self.pending.remove(index);
        let learned = self.learned.as_mut().ok_or(DiagError::Empty {
            what: "features of the commissioned baseline",
        })?;
        let armed = learned.arm_bin(&bin.baseline_windows(), others)?.clone();
        self.armed.push(ArmedBin {
            node_windows: bin.windows.len(),
            armed_ns: now_ns,
            by,
        });
        if self.last_pending == Some(bin.id) {
            self.last_pending = None;
        }
        Ok(armed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnostics::drivetrain_baseline::tests::{self as baseline_tests, spec};
    use crate::diagnostics::report::Verdict;

    fn config() -> CommissionConfig {
        CommissionConfig {
            windows: 4,
            periods: 2,
            period_gap_s: 600.0,
            window_s: 1.0,
        }
    }

    /// Two baseline windows of a node window at `hz`, features alternating ±0.01 around
    /// `level` (so the spread is known).
    fn node_window(hz: f64, level: f64, k: u64) -> Vec<DrivetrainWindow> {
        (0..2)
            .map(|i| {
                let e = if (k + i) % 2 == 0 { 0.01 } else { -0.01 };
                DrivetrainWindow {
                    run: 0,
                    start_s: i as f64,
                    reference_hz: hz,
                    load_nm: Some(20.0),
                    values: vec![level + e, level - e, level + e],
                }
            })
            .collect()
    }

    fn feed(c: &mut Commissioning, hz: f64, level: f64, k: u64, t_s: u64) -> Progress {
        let keys = baseline_tests::keys();
        let spec = spec();
        c.learn(LearnWindow {
            windows: node_window(hz, level, k),
            keys: &keys,
            drivetrain: &spec,
            fs_hz: 1000.0,
            start_ns: t_s * 1_000_000_000,
            end_ns: (t_s + 2) * 1_000_000_000,
            restarted: false,
            others: &[],
        })
        .expect("learn")
    }

    #[test]
    fn a_bin_arms_after_its_windows_from_two_periods_only() {
        let mut c = Commissioning::new(config());
        // Six contiguous windows: one period, never armed; memory keeps 4 of it.
        for k in 0..6 {
            let p = feed(&mut c, 30.0, 1.0, k, 2 * k);
            assert_eq!(
                p,
                Progress::Learning {
                    windows: (k as usize + 1).min(4),
                    periods: 1
                }
            );
        }
        assert!(c.baseline().is_none());
        // After a pause longer than period_gap_s: the second period arms the bin.
        let p = feed(&mut c, 30.0, 1.0, 6, 12 + 601);
        let Progress::Armed(bin) = p else {
            panic!("not armed: {p:?}")
        };
        assert_eq!(bin.n_runs, 2);
        assert_eq!(bin.n_windows, 10);
        assert!(bin.reference_hz_min < 30.0 && bin.reference_hz_max > 30.0);
        assert!((bin.mean[0] - 1.0).abs() < 1e-12, "{:?}", bin.mean);
        let b = c.baseline().expect("armed");
        assert_eq!(b.bins.len(), 1);
        assert!(c.pending.is_empty());
        // The same operating point is now judged: healthy at the learned level, alarmed at
        // +6 dB on the pinion's family.
        let keys = baseline_tests::keys();
        let healthy = b.assess(&node_window(30.0, 1.0, 0), &keys).expect("assess");
        assert_eq!(healthy.verdict, Verdict::Healthy, "{}", healthy.reason);
        let mut w = node_window(30.0, 1.0, 0);
        for x in &mut w {
            x.values[1] += 0.69;
        }
        let faulty = b.assess(&w, &keys).expect("assess");
        assert_ne!(faulty.verdict, Verdict::Healthy, "{}", faulty.reason);
        assert_eq!(
            faulty.suspect.and_then(|s| s.gear).as_deref(),
            Some("pinion 20T")
        );
    }

    #[test]
    fn leaving_the_bin_and_coming_back_is_a_new_period() {
        let mut c = Commissioning::new(config());
        feed(&mut c, 30.0, 1.0, 0, 0);
        feed(&mut c, 30.0, 1.0, 1, 2);
        // Another speed (≥ 2 % away) opens a bin of its own.
        assert_eq!(
            feed(&mut c, 40.0, 1.5, 2, 4),
            Progress::Learning {
                windows: 1,
                periods: 1
            }
        );
        assert_eq!(c.pending.len(), 2);
        feed(&mut c, 30.0, 1.0, 3, 6);
        assert!(matches!(feed(&mut c, 30.0, 1.0, 4, 8), Progress::Armed(_)));
        assert_eq!(c.pending.len(), 1, "the 40 Hz bin still learns");
    }

    #[test]
    fn finish_arms_what_has_enough_windows_and_reset_forgets() {
        let mut c = Commissioning::new(config());
        feed(&mut c, 30.0, 1.0, 0, 0);
        feed(&mut c, 30.0, 1.0, 1, 2);
        feed(&mut c, 45.0, 1.0, 2, 4);
        // 4 baseline windows at 30 Hz (min_windows), 2 at 45 Hz.
        let (armed, dropped) = c.finish(10, &[]).expect("finish");
        assert_eq!((armed, dropped), (1, 1));
        assert_eq!(c.phase, CommissionPhase::Finished);
        let s = c.status("a", None);
        assert_eq!(s.bins.len(), 1);
        assert_eq!(s.bins[0].armed_by, Some(ArmedBy::Finish));
        assert_eq!(s.bins[0].periods, 1);
        c.reset();
        assert!(c.baseline().is_none());
        assert!(c.is_learning());
        assert!(c.status("a", None).bins.is_empty());
    }

    #[test]
    fn a_new_bin_stops_at_a_neighbouring_armed_bin() {
        let mut c = Commissioning::new(config());
        for (k, t) in [(0, 0), (1, 2), (2, 1000), (3, 1002)] {
            feed(&mut c, 30.0, 1.0, k, t);
        }
        let first = c.baseline().expect("armed").bins[0].clone();
        for (k, t) in [(0, 3000), (1, 3002), (2, 5000), (3, 5002)] {
            feed(&mut c, 34.0, 1.0, k, t);
        }
        let b = c.baseline().expect("armed");
        assert_eq!(b.bins.len(), 2);
        assert_eq!(b.bins[1].reference_hz_min, first.reference_hz_max);
        assert_eq!(b.bins[0], first, "an armed bin does not move");
    }

    #[test]
    fn survives_a_json_round_trip_exactly() {
        let mut c = Commissioning::new(config());
        for (k, t) in [(0, 0), (1, 2), (2, 1000)] {
            feed(&mut c, 30.0, 1.0, k, t);
        }
        let text = serde_json::to_string(&c).expect("json");
        let back: Commissioning = serde_json::from_str(&text).expect("read");
        assert_eq!(back, c);
    }
}
