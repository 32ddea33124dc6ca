//! One real drivetrain monitored live (an `[[asset]]` of the assets file, [`super::assets`]):
//! frames → validation → the window of all its channels and tach trains → the one front end
//! ([`crate::diagnostics::drivetrain::diagnose_drivetrain`]) → the healthy baseline's verdict
//! and suspect → one ISA-18.2 alarm pair per gear and bearing, named as the gearbox file names
//! it. Pure with respect to time: every time is the frames' own.
//!
//! The model-based layer is off for such an asset: the twin is the article's gear stage, not this
//! gearbox, and a severity from a model the machine was not calibrated to is no evidence.

use std::sync::Arc;

use serde::Serialize;

use super::assets::AssetSpec;
use super::outputs::Emitted;
use super::outputs::Outputs;
use super::prognostics::{Prognostics, WindowTimes};
use super::retained::{AssetState, STATE_VERSION};
use super::validate::{Accepted, FrameLimits, FrameValidator, Rejection};
use super::window::{SignalBlock, SignalWindow};
use crate::alarm::{
    AlarmCommand, AlarmError, AlarmEvent, AlarmInput, AlarmNode, ComponentKind, Evidence, Level,
    Location, Operating, SensorFault,
};
use crate::diagnostics::channel_check::check_channel;
use crate::diagnostics::commissioning::{
    CommissionAction, CommissionCommand, CommissionStatus, Commissioning, LearnWindow, Progress,
};
use crate::diagnostics::drivetrain::{
    drivetrain_window_analyses, resolve_reference_speed, windows_of_analyses, DrivetrainAnalysis,
    DrivetrainConfig, DrivetrainInput, ReferenceSpeed, ResolvedSpeed,
};
use crate::diagnostics::drivetrain_baseline::{DrivetrainBaseline, DrivetrainHealth, Suspect};
use crate::diagnostics::pipeline::Windowing;
use crate::diagnostics::prognosis::PrognosisConfig;
use crate::diagnostics::report::Verdict;
use crate::record::foxglove::LogLevel;
use crate::stream::keys;
use crate::stream::messages::{
    AlarmStatus, AssetCounters, AssetStatus, DiagnosisMessage, LatestDiagnosis, OperatingPoint,
    PrognosisMessage, VibrationFrame, SCHEMA_VERSION,
};
use crate::stream::schemas::{self, FrameEncoding, SchemaDef};

/// What the node publishes of a drivetrain window beside the verdict (the `drivetrain` object of
/// a Diagnosis): the speed, every stage, gear and bearing, the envelope bands, the health.
#[derive(Debug, Clone, Serialize)]
pub struct DrivetrainWindowReport {
    /// The reference shaft.
    pub reference_shaft: String,
    /// Its speed (Hz).
    pub reference_hz: f64,
    /// `tachometer` or `spectral_comb`.
    pub reference_speed_source: crate::diagnostics::drivetrain::ReferenceSpeedKind,
    /// The tacholess estimate's evidence, when estimated.
    pub drivetrain_speed: Option<crate::diagnostics::drivetrain_speed::DrivetrainSpeedEstimate>,
    /// Every shaft's speed (of the latest baseline window, as the lines below).
    pub shafts: Vec<crate::diagnostics::drivetrain::ShaftReport>,
    /// Every stage, measured on the latest baseline-length window of the window.
    pub stages: Vec<crate::diagnostics::drivetrain::StageReport>,
    /// Every bearing.
    pub bearings: Vec<crate::diagnostics::drivetrain::BearingReport>,
    /// The envelope band of each channel.
    pub envelope: Vec<crate::diagnostics::drivetrain::EnvelopeReport>,
    /// The channels analysed.
    pub channels: Vec<String>,
    /// The assessment against the baseline (with every component's HI).
    pub health: Option<DrivetrainHealth>,
    /// The envelope spectrum of the first channel (latest baseline window), for the board's
    /// figure with the bearings' fault lines.
    pub envelope_spectrum: Option<EnvelopeSpectrumView>,
}

/// An envelope spectrum cut for a figure: from 0 Hz up to [`envelope_view_max_hz`], at most
/// [`ENVELOPE_VIEW_POINTS`] points (the largest amplitude of each group of bins, so no line is
/// lost).
#[derive(Debug, Clone, Serialize)]
pub struct EnvelopeSpectrumView {
    /// The channel.
    pub channel: String,
    /// Band the envelope was demodulated from (Hz).
    pub band_hz: (f64, f64),
    /// Spacing of the points (Hz).
    pub resolution_hz: f64,
    /// Amplitude of the envelope at k · resolution_hz.
    pub amplitudes: Vec<f64>,
}

/// Most points of an [`EnvelopeSpectrumView`].
pub const ENVELOPE_VIEW_POINTS: usize = 1000;

/// The figure's upper frequency: 3.5 times the highest bearing fault frequency (three
/// harmonics of every line), 500 Hz without bearings.
pub fn envelope_view_max_hz(bearings: &[crate::diagnostics::drivetrain::BearingReport]) -> f64 {
    let top = bearings
        .iter()
        .flat_map(|b| [b.ftf_hz, b.bpfo_hz, b.bpfi_hz, b.bsf_hz])
        .fold(0.0, f64::max);
    if top > 0.0 {
        3.5 * top
    } else {
        500.0
    }
}

fn envelope_view(analysis: &DrivetrainAnalysis, channel: &str) -> Option<EnvelopeSpectrumView> {
    let env = analysis.envelope_spectra.first()?;
    let df = env.spectrum.resolution;
    if df.is_nan() || df <= 0.0 {
        return None;
    }
    let max_hz = envelope_view_max_hz(&analysis.bearings);
    let n = ((max_hz / df).ceil() as usize + 1).min(env.spectrum.amplitudes.len());
    let group = n.div_ceil(ENVELOPE_VIEW_POINTS).max(1);
    let amplitudes = env.spectrum.amplitudes[..n]
        .chunks(group)
        .map(|c| c.iter().copied().fold(0.0, f64::max))
        .collect();
    Some(EnvelopeSpectrumView {
        channel: channel.to_string(),
        band_hz: env.band_hz,
        resolution_hz: df * group as f64,
        amplitudes,
    })
}

/// What a window's analysis gives.
struct Analysed {
    /// The window's speed.
    speed: ResolvedSpeed,
    /// The latest baseline window's analysis (the report's stages, gears, bearings).
    latest: DrivetrainAnalysis,
    /// The verdict over all of them.
    health: DrivetrainHealth,
}

/// The per-asset pipeline of a drivetrain asset.
pub struct DrivetrainAsset {
    spec: Arc<AssetSpec>,
    limits: FrameLimits,
    prefix: String,
    validator: FrameValidator,
    window: SignalWindow,
    window_fs_hz: f64,
    alarms: AlarmNode,
    cfg: DrivetrainConfig,
    counters: AssetCounters,
    window_index: u64,
    latest: Option<LatestDiagnosis>,
    owner: Option<(String, u64)>,
    revision: u64,
    state_changed: bool,
    stream_time_ns: u64,
    /// Torque the frames of the current window state (for the baseline's load bin).
    torque_nm: Option<f64>,
    /// Frames lost by sequence gaps since the last window (s).
    lost_since_window_s: f64,
    warned_tach: bool,
    /// The stream's tach was checked against the spectrum (on its first window): the tach's
    /// pulses per revolution do not change mid-stream, and the check is a whole tacholess
    /// estimate.
    tach_checked: bool,
    /// The online commissioning, when the asset has one.
    commission: Option<Commissioning>,
    /// The stream restarted (sequence restart, gap) since the last window: a new period.
    stream_restarted: bool,
    /// Each component's health-indicator history and remaining life.
    prognostics: Prognostics,
}

/// The standard uncertainty given to a component's health indicator in its history: every
/// window weighs the same (the fit's noise scale comes from the residuals).
pub const HI_SIGMA: f64 = 0.1;

/// Before a component's first alert its HI is fitted from this value on: half the alert level
/// (1), as the twin's severities are from half their alert limit.
pub const HI_MIN_VALUE: f64 = 0.5;

impl std::fmt::Debug for DrivetrainAsset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DrivetrainAsset")
            .field("asset", &self.spec.name)
            .field("window_index", &self.window_index)
            .finish()
    }
}

impl DrivetrainAsset {
    /// The pipeline of `spec`, publishing under `prefix`.
    pub fn new(
        spec: Arc<AssetSpec>,
        prefix: &str,
        limits: FrameLimits,
    ) -> Result<Self, AlarmError> {
        let components = component_names(&spec);
        let alarms = AlarmNode::for_components(spec.alarm, components)?;
        Ok(Self {
            validator: FrameValidator::new(&spec.name, limits),
            limits,
            prefix: prefix.to_string(),
            window: SignalWindow::default(),
            window_fs_hz: 0.0,
            alarms,
            cfg: DrivetrainConfig::default(),
            counters: AssetCounters::default(),
            window_index: 0,
            latest: None,
            owner: None,
            revision: 0,
            state_changed: false,
            stream_time_ns: 0,
            torque_nm: None,
            lost_since_window_s: 0.0,
            warned_tach: false,
            tach_checked: false,
            commission: spec.commission.map(Commissioning::new),
            stream_restarted: false,
            prognostics: Prognostics::new(PrognosisConfig {
                failure_threshold: spec.failure_hi,
                min_value: HI_MIN_VALUE,
                ..PrognosisConfig::default()
            }),
            spec,
        })
    }

    /// The asset id.
    pub fn asset(&self) -> &str {
        &self.spec.name
    }

    /// Stamps every later output with `node` and its ownership `epoch`.
    pub fn set_owner(&mut self, node: &str, epoch: u64) {
        self.owner = Some((node.to_string(), epoch));
        self.state_changed = true;
    }

    /// The retained state now, taken at wall time `saved_ns`.
    pub fn retained(&self, saved_ns: u64) -> AssetState {
        let (node, epoch) = self
            .owner
            .as_ref()
            .map_or(("", 0), |(n, e)| (n.as_str(), *e));
        AssetState {
            version: STATE_VERSION,
            asset: self.spec.name.clone(),
            node: node.to_string(),
            epoch,
            revision: self.revision,
            saved_ns,
            released: false,
            window_index: self.window_index,
            latest: self.latest.clone(),
            alarms: self.alarms.snapshot(&self.spec.name),
            commission: self.commission.clone(),
            prognosis: self.prognostics.latest().cloned(),
            damage: self.prognostics.histories().clone(),
        }
    }

    /// Continues from a retained state: the component alarms (a snapshot of a component the
    /// gearbox file no longer has is skipped), the latest verdict and the window count.
    pub fn restore(&mut self, state: &AssetState) -> Result<(), AlarmError> {
        if !state.alarms.is_empty() {
            self.alarms.restore(&self.spec.name, &state.alarms)?;
        }
        self.latest = state.latest.clone();
        self.window_index = state.window_index;
        self.prognostics
            .restore(&state.damage, state.prognosis.as_ref());
        // A kept commissioning continues where its settings are still those of the file
        // (another `windows` or window length starts afresh, as a changed asset should).
        if let (Some(mine), Some(kept)) = (&mut self.commission, &state.commission) {
            if kept.config == mine.config {
                *mine = kept.clone();
            } else {
                tracing::warn!(asset = %self.spec.name, "the commissioning settings changed; the kept commissioning is not used");
            }
        }
        self.revision = state.revision;
        self.state_changed = true;
        Ok(())
    }

    /// Whether samples wait in the window.
    pub fn has_partial_window(&self) -> bool {
        self.window.held() > 0
    }

    /// Whether the retained state changed since the last call (and resets the flag).
    pub fn take_state_changed(&mut self) -> bool {
        let changed = std::mem::take(&mut self.state_changed);
        self.revision += u64::from(changed);
        changed
    }

    /// The input counters.
    pub fn counters(&self) -> AssetCounters {
        self.counters
    }

    /// Mutable counters, for the node's drop accounting.
    pub fn counters_mut(&mut self) -> &mut AssetCounters {
        &mut self.counters
    }

    /// The status a late joiner gets.
    pub fn status(&self) -> AssetStatus {
        AssetStatus {
            asset: self.spec.name.clone(),
            counters: self.counters,
            latest: self.latest.clone(),
            alarms: self
                .alarms
                .states(&self.spec.name)
                .into_iter()
                .map(|(k, state)| AlarmStatus {
                    location: k.location,
                    level: k.level,
                    state,
                })
                .collect(),
            prediction_error: None,
            node: self.owner.as_ref().map(|o| o.0.clone()),
            ownership_epoch: self.owner.as_ref().map(|o| o.1),
            commission: self.commission_status(),
        }
    }

    /// What `…/commission` answers (none without commissioning).
    pub fn commission_status(&self) -> Option<CommissionStatus> {
        let c = self.commission.as_ref()?;
        Some(c.status(&self.spec.name, self.spec.baseline.as_deref()))
    }

    /// One payload from `<prefix>/<asset>/vibration`, recorded as it arrived.
    pub fn on_frame_encoded(&mut self, payload: &[u8], encoding: FrameEncoding) -> Vec<Emitted> {
        self.counters.received += 1;
        let mut out = Vec::new();
        match self.validator.accept_encoded(payload, encoding) {
            Ok(accepted) => {
                out.push(Emitted {
                    key: keys::vibration(&self.prefix, &self.spec.name),
                    schema: schemas::vibration_frame(encoding),
                    payload: payload.to_vec(),
                    time_ns: accepted.frame.start_time_ns,
                    publish: false,
                });
                self.on_accepted(accepted, &mut out);
            }
            Err(rejection) => self.on_rejected(&rejection, payload.len(), &mut out),
        }
        out
    }

    /// A frame the node refused unread (larger than the payload limit).
    pub fn on_oversize(&mut self, bytes: usize) -> Vec<Emitted> {
        self.counters.received += 1;
        let mut out = Vec::new();
        let limit = self.limits.max_payload_bytes;
        self.on_rejected(&Rejection::TooLarge { bytes, limit }, bytes, &mut out);
        out
    }

    /// One payload from `<prefix>/<asset>/alarm/ack`.
    pub fn on_command(&mut self, payload: &[u8]) -> Vec<Emitted> {
        let key = keys::alarm_ack(&self.prefix, &self.spec.name);
        let command = self.outputs().command(
            key.clone(),
            schemas::ALARM_COMMAND,
            payload,
            self.stream_time_ns,
        );
        let mut out = vec![command];
        let result = serde_json::from_slice::<AlarmCommand>(payload)
            .map_err(|e| format!("not an AlarmCommand: {e}"))
            .and_then(|cmd| {
                if cmd.asset == self.spec.name {
                    Ok(cmd)
                } else {
                    Err(format!(
                        "command for asset `{}` arrived on `{key}`",
                        cmd.asset
                    ))
                }
            })
            .and_then(|cmd| {
                self.alarms
                    .command(&cmd, self.stream_time_ns)
                    .map_err(|e| e.to_string())
            });
        match result {
            Ok(event) => self.emit_alarm(event, &mut out),
            Err(why) => {
                tracing::warn!(asset = %self.spec.name, "alarm command refused: {why}");
                out.push(self.log(LogLevel::Warning, &format!("alarm command refused: {why}")));
            }
        }
        out
    }

    /// One payload from `<prefix>/<asset>/commission/command` (`finish` or `reset`,
    /// [`crate::diagnostics::commissioning`]).
    pub fn on_commission_command(&mut self, payload: &[u8]) -> Vec<Emitted> {
        let key = keys::commission_command(&self.prefix, &self.spec.name);
        let command = self.outputs().command(
            key.clone(),
            schemas::COMMISSION_COMMAND,
            payload,
            self.stream_time_ns,
        );
        let mut out = vec![command];
        match self.apply_commission_command(payload, &key) {
            Ok(done) => {
                tracing::info!(asset = %self.spec.name, "{done}");
                self.state_changed = true;
                out.push(self.log(LogLevel::Info, &done));
            }
            Err(why) => {
                tracing::warn!(asset = %self.spec.name, "commissioning command refused: {why}");
                out.push(self.log(
                    LogLevel::Warning,
                    &format!("commissioning command refused: {why}"),
                ));
            }
        }
        out
    }

    fn apply_commission_command(&mut self, payload: &[u8], key: &str) -> Result<String, String> {
        let cmd: CommissionCommand =
            serde_json::from_slice(payload).map_err(|e| format!("not a CommissionCommand: {e}"))?;
        if cmd.asset != self.spec.name {
            return Err(format!(
                "command for asset `{}` arrived on `{key}`",
                cmd.asset
            ));
        }
        let Some(commission) = self.commission.as_mut() else {
            return Err(format!(
                "asset `{}` has no commissioning (give `commission = {{ windows = N }}` in the \
                 assets file)",
                self.spec.name
            ));
        };
        let by = &cmd.user;
        match cmd.command {
            CommissionAction::Finish => {
                let others = self
                    .spec
                    .baseline
                    .as_ref()
                    .map_or(&[][..], |b| b.bins.as_slice());
                let (armed, dropped) = commission
                    .finish(self.stream_time_ns, others)
                    .map_err(|e| e.to_string())?;
                Ok(format!(
                    "commissioning finished by {by}: {armed} bin(s) armed as they were, {dropped} \
                     with too few windows dropped; operating points no bin covers are now unknown"
                ))
            }
            CommissionAction::Reset => {
                commission.reset();
                Ok(format!(
                    "commissioning reset by {by}: every commissioned bin forgotten, learning again"
                ))
            }
        }
    }

    fn on_rejected(&mut self, rejection: &Rejection, bytes: usize, out: &mut Vec<Emitted>) {
        self.counters.rejected += 1;
        tracing::warn!(asset = %self.spec.name, kind = rejection.kind(), "frame rejected: {rejection}");
        out.push(self.log(
            LogLevel::Warning,
            &format!(
                "frame rejected ({}): {rejection}; {bytes} bytes",
                rejection.kind()
            ),
        ));
    }

    fn on_accepted(&mut self, accepted: Accepted, out: &mut Vec<Emitted>) {
        let Accepted {
            frame,
            gap,
            discontinuity,
            warnings,
        } = accepted;
        let positions: Vec<Option<usize>> = self
            .spec
            .channels
            .iter()
            .map(|ch| frame.channels.iter().position(|c| c.name == ch.name))
            .collect();
        if positions.iter().any(Option::is_none) {
            self.counters.rejected += 1;
            let missing: Vec<String> = self
                .spec
                .channels
                .iter()
                .zip(&positions)
                .filter(|(_, p)| p.is_none())
                .map(|(c, _)| format!("`{}`", c.name))
                .collect();
            let names: Vec<&str> = frame.channels.iter().map(|c| c.name.as_str()).collect();
            out.push(self.log(
                LogLevel::Warning,
                &format!(
                    "frame {} rejected: no channel {} (the assets file lists it); the frame has {}",
                    frame.sequence,
                    missing.join(", "),
                    names.join(", ")
                ),
            ));
            return;
        }
        self.counters.accepted += 1;
        self.counters.lost_by_gap += gap;
        let n = frame.channels[0].samples.len();
        self.lost_since_window_s += gap as f64 * n as f64 / frame.sample_rate_hz;
        for w in &warnings {
            out.push(self.log(LogLevel::Warning, w));
        }
        if gap > 0 {
            out.push(self.log(
                LogLevel::Warning,
                &format!(
                    "{gap} frame(s) lost before frame {} (sequence gap); the window restarts",
                    frame.sequence
                ),
            ));
        }
        if frame.sample_rate_hz != self.window_fs_hz {
            self.window_fs_hz = frame.sample_rate_hz;
            let len = (self.spec.window_s * frame.sample_rate_hz).round() as usize;
            let hop = (self.spec.hop_s * frame.sample_rate_hz).round() as usize;
            self.window = SignalWindow::new(len, hop);
        } else if discontinuity {
            self.window.reset();
            self.tach_checked = false;
        }
        self.stream_restarted |= discontinuity || gap > 0;
        self.stream_time_ns = frame.start_time_ns;
        if let Some(t) = frame.stated_torque_nm() {
            self.torque_nm = Some(t);
        }
        self.push_frame(&frame, &positions);
        let end_ns = frame.start_time_ns + super::validate::frame_duration_ns(&frame);
        for event in self.alarms.tick(end_ns) {
            self.emit_alarm(event, out);
        }
        while let Some(block) = self.window.next_block() {
            self.diagnose_block(&block, out);
        }
    }

    fn push_frame(&mut self, frame: &VibrationFrame, positions: &[Option<usize>]) {
        let channels: Vec<(&str, &[f64])> = positions
            .iter()
            .flatten()
            .map(|&i| {
                (
                    frame.channels[i].name.as_str(),
                    frame.channels[i].samples.as_slice(),
                )
            })
            .collect();
        let trains = frame.tach_trains();
        let tachs: Vec<(&str, u32, &[u64])> = trains
            .iter()
            .map(|t| (t.shaft, t.pulses_per_rev, t.pulse_times_ns))
            .collect();
        self.window.push(
            frame.sequence,
            frame.start_time_ns,
            frame.sample_rate_hz,
            &channels,
            &tachs,
        );
    }

    /// The speed source of a window: the tach train on the reference shaft, else the spectrum.
    fn speed_of(&mut self, block: &SignalBlock, out: &mut Vec<Emitted>) -> ReferenceSpeed {
        let reference = &self.spec.spec.reference_shaft;
        if let Some((_, ppr, pulses)) = block
            .tachs
            .iter()
            .find(|(shaft, _, p)| shaft == reference && p.len() >= 2)
        {
            return ReferenceSpeed::Tach {
                pulses_s: pulses.clone(),
                pulses_per_rev: *ppr as usize,
            };
        }
        let other: Vec<&str> = block
            .tachs
            .iter()
            .filter(|t| !t.2.is_empty())
            .map(|t| t.0.as_str())
            .collect();
        if !other.is_empty() && !self.warned_tach {
            self.warned_tach = true;
            out.push(self.log(
                LogLevel::Warning,
                &format!(
                    "tach on shaft(s) {} but the baseline's speeds are of shaft `{reference}`: \
                     the speed is estimated from the spectrum",
                    other.join(", ")
                ),
            ));
        }
        ReferenceSpeed::Estimate
    }

    fn diagnose_block(&mut self, block: &SignalBlock, out: &mut Vec<Emitted>) {
        let time_ns = block.end_ns;
        let window_s = (block.end_ns - block.start_ns) as f64 * 1e-9;
        let missing = self.lost_since_window_s > super::asset::MISSING_FRACTION * window_s;
        self.lost_since_window_s = 0.0;
        let flat: Option<String> = block.signals.channels.iter().find_map(|c| {
            check_channel(&c.name, &c.samples)
                .err()
                .map(|e| e.to_string())
        });
        let sensor_fault = match (&flat, missing) {
            (Some(_), _) => Some(SensorFault::Flat),
            (None, true) => Some(SensorFault::Missing),
            (None, false) => None,
        };
        let speed = self.speed_of(block, out);
        let input = DrivetrainInput {
            signals: block.signals.view(),
            speed,
            load_nm: self.torque_nm,
        };
        let result = match &flat {
            Some(why) => Err(why.clone()),
            None => self.analyse(&input, block),
        };
        let (analysis, health, reason) = match result {
            Ok(a) => {
                let reason = a.health.reason.clone();
                let health = Some(a.health.clone());
                (Some(a), health, reason)
            }
            Err(why) => {
                out.push(self.log(
                    LogLevel::Warning,
                    &format!("window {} not diagnosed: {why}", self.window_index),
                ));
                (None, None, why)
            }
        };
        let verdict = health.as_ref().map_or(Verdict::Unknown, |h| h.verdict);
        self.counters.diagnosed += 1;
        let mut message = self.diagnosis_message(
            block,
            &input,
            analysis,
            health.clone(),
            verdict,
            &reason,
            sensor_fault,
        );
        self.latest = Some(LatestDiagnosis {
            time_ns,
            verdict,
            defect: None,
        });
        self.state_changed = true;
        let alarm_input = self.alarm_input(time_ns, health.as_ref(), sensor_fault, &message);
        // The alarms first: the window that raises a component's first alert starts its
        // prognosis.
        let events = self.alarms.evaluate(&self.spec.name, &alarm_input);
        message.prognosis = self.prognose(block, health.as_ref(), sensor_fault.is_some());
        self.push_json(
            out,
            keys::diagnosis(&self.prefix, &self.spec.name),
            schemas::DIAGNOSIS,
            &message,
            time_ns,
            true,
        );
        self.window_index += 1;
        for event in events {
            self.emit_alarm(event, out);
        }
    }

    /// The window's point in every unmasked component's HI history and the prognosis of the
    /// component that fails first; a window with a sensor fault or no health adds no point.
    fn prognose(
        &mut self,
        block: &SignalBlock,
        health: Option<&DrivetrainHealth>,
        sensor_fault: bool,
    ) -> Option<PrognosisMessage> {
        let points: Vec<(&str, f64, f64)> = health
            .filter(|h| !sensor_fault && h.verdict != Verdict::Unknown)
            .map(|h| {
                h.components
                    .iter()
                    .filter(|c| !c.masked && c.health_indicator.is_finite())
                    .map(|c| (c.name.as_str(), c.health_indicator, HI_SIGMA))
                    .collect()
            })
            .unwrap_or_default();
        let (alarms, asset) = (&self.alarms, self.spec.name.as_str());
        let times = WindowTimes {
            start_ns: block.start_ns,
            end_ns: block.end_ns,
        };
        self.prognostics.update_components(times, &points, |name| {
            alarms.condition_active(asset, &Location::named(name), Level::Alert)
        })
    }

    /// The window's speed, its baseline windows (the verdict) and the latest of them (the
    /// report). The front end runs on the baseline windows only: a second analysis of the whole
    /// window would double the cost of an asset for a report of the same lines.
    fn analyse(
        &mut self,
        input: &DrivetrainInput,
        block: &SignalBlock,
    ) -> Result<Analysed, String> {
        let spec = self.spec.clone();
        let tach = matches!(input.speed, ReferenceSpeed::Tach { .. });
        let cfg = DrivetrainConfig {
            check_tach: !self.tach_checked,
            ..self.cfg
        };
        let text = |e: crate::diagnostics::error::DiagError| e.to_string();
        let speed =
            resolve_reference_speed(input, &spec.spec, &cfg, cfg.check_tach).map_err(text)?;
        self.tach_checked |= tach;
        let w = self.analysis_window_len(input).map_err(text)?;
        let analysed =
            drivetrain_window_analyses(input, &spec.spec, &cfg, Windowing::Length(w), &speed)
                .map_err(text)?;
        let latest = analysed.last().map(|(_, a)| a.clone());
        let (windows, keys) = windows_of_analyses(analysed, 0, input.load_nm);
        let health = self
            .judge(windows, &keys, input.signals.fs_hz, block)
            .map_err(text)?;
        let latest = latest.ok_or("no baseline window in the window")?;
        Ok(Analysed {
            speed,
            latest,
            health,
        })
    }

    /// The baseline window in samples: the file's (checked against the record), else the
    /// commissioning's.
    fn analysis_window_len(
        &self,
        input: &DrivetrainInput,
    ) -> crate::diagnostics::error::DiagResult<usize> {
        if let Some(b) = &self.spec.baseline {
            return b.check_record(input, &self.spec.spec, b.feature_keys.len());
        }
        let len = input.signals.len();
        let w = (self.spec.analysis_window_s * input.signals.fs_hz).round() as usize;
        if w == 0 || w > len {
            return Err(crate::diagnostics::error::DiagError::InvalidParameter {
                name: "window_s",
                reason: format!(
                    "the window ({:.3} s) is shorter than the commissioning's baseline window \
                     ({:.3} s)",
                    len as f64 / input.signals.fs_hz,
                    self.spec.analysis_window_s
                ),
            });
        }
        Ok(w)
    }

    /// The verdict of a window's baseline windows: against the file's bin that covers its
    /// operating point, else a commissioned one, else (while commissioning) learned from.
    fn judge(
        &mut self,
        windows: Vec<crate::diagnostics::drivetrain::DrivetrainWindow>,
        keys: &[crate::diagnostics::drivetrain::FeatureKey],
        fs_hz: f64,
        block: &SignalBlock,
    ) -> crate::diagnostics::error::DiagResult<DrivetrainHealth> {
        let speed = crate::analysis::stats::median(
            &windows.iter().map(|w| w.reference_hz).collect::<Vec<_>>(),
        );
        let load = windows.first().and_then(|w| w.load_nm);
        let file = self.spec.baseline.clone();
        let covered = |b: &DrivetrainBaseline| b.bin_for(speed, load).is_some();
        let Some(commission) = self.commission.as_mut() else {
            let file = file.ok_or(crate::diagnostics::error::DiagError::Empty {
                what: "baseline (neither a file nor commissioning)",
            })?;
            return file.assess(&windows, keys);
        };
        let judged_by = file
            .as_deref()
            .filter(|b| covered(b))
            .or(commission.baseline().filter(|b| covered(b)));
        if let Some(b) = judged_by {
            let health = b.assess(&windows, keys);
            commission.judged_elsewhere(block.end_ns);
            return health;
        }
        if !commission.is_learning() {
            commission.judged_elsewhere(block.end_ns);
            let b = file.as_deref().or(commission.baseline());
            return match b {
                Some(b) => b.assess(&windows, keys),
                None => Ok(commissioning_health(
                    Verdict::Unknown,
                    windows.len(),
                    format!(
                        "commissioning finished with no bin armed: reference speed {speed:.4} \
                         Hz is outside every bin; `reset` the commissioning to learn again"
                    ),
                    commission,
                )),
            };
        }
        let restarted = std::mem::take(&mut self.stream_restarted);
        let others = file.as_ref().map_or(&[][..], |b| b.bins.as_slice());
        let n = windows.len();
        let progress = commission.learn(LearnWindow {
            windows,
            keys,
            drivetrain: &self.spec.spec,
            fs_hz,
            start_ns: block.start_ns,
            end_ns: block.end_ns,
            restarted,
            others,
        })?;
        self.state_changed = true;
        let load_text = load.map_or(" (load not stated)".to_string(), |l| format!(" at {l} N·m"));
        let reason = match progress {
            Progress::Learning { windows, periods } => format!(
                "commissioning: the bin of {speed:.3} Hz{load_text} holds {windows}/{} windows \
                 from {periods}/{} periods; nothing damage-related alarms until it is armed",
                commission.config.windows, commission.config.periods
            ),
            Progress::Armed(bin) => format!(
                "commissioning: this window armed the bin {:.3}–{:.3} Hz{load_text} ({} windows, \
                 {} periods); later windows there are judged against it",
                bin.reference_hz_min, bin.reference_hz_max, bin.n_windows, bin.n_runs
            ),
        };
        Ok(commissioning_health(
            Verdict::Commissioning,
            n,
            reason,
            commission,
        ))
    }

    #[allow(clippy::too_many_arguments)]
    fn diagnosis_message(
        &self,
        block: &SignalBlock,
        input: &DrivetrainInput,
        analysis: Option<Analysed>,
        health: Option<DrivetrainHealth>,
        verdict: Verdict,
        reason: &str,
        sensor_fault: Option<SensorFault>,
    ) -> DiagnosisMessage {
        let suspect: Option<Suspect> = health.as_ref().and_then(|h| h.suspect.clone());
        let first = input.signals.names().next().unwrap_or_default();
        let drivetrain = analysis.map(|a| DrivetrainWindowReport {
            envelope_spectrum: envelope_view(&a.latest, first),
            reference_shaft: self.spec.spec.reference_shaft.clone(),
            reference_hz: a.speed.reference_hz,
            reference_speed_source: a.speed.kind,
            drivetrain_speed: a.speed.estimate,
            shafts: a.latest.shafts,
            stages: a.latest.stages,
            bearings: a.latest.bearings,
            envelope: a.latest.envelope,
            channels: input.signals.names().map(String::from).collect(),
            health: health.clone(),
        });
        let reference_rpm = drivetrain.as_ref().map(|d| d.reference_hz * 60.0);
        DiagnosisMessage {
            schema_version: SCHEMA_VERSION,
            asset: self.spec.name.clone(),
            window_index: self.window_index,
            window_start_ns: block.start_ns,
            time_ns: block.end_ns,
            frame_sequences: block.frame_sequences,
            channel: block.signals.names().next().unwrap_or_default().into(),
            operating_point: OperatingPoint {
                pinion_rpm: None,
                pinion_torque_nm: self.torque_nm,
            },
            bank_pinion_rpm: None,
            model_pending: false,
            defect: None,
            sensor_fault,
            verdict,
            details: None,
            channels: Vec::new(),
            health_indicator: health.as_ref().and_then(|h| h.health_indicator),
            verdict_reason: Some(reason.to_string()),
            reference_rpm,
            suspect,
            drivetrain: drivetrain.and_then(|d| serde_json::to_value(d).ok()),
            prognosis: None,
            node: self.owner.as_ref().map(|o| o.0.clone()),
            ownership_epoch: self.owner.as_ref().map(|o| o.1),
        }
    }

    fn alarm_input(
        &self,
        time_ns: u64,
        health: Option<&DrivetrainHealth>,
        sensor_fault: Option<SensorFault>,
        message: &DiagnosisMessage,
    ) -> AlarmInput {
        let operating = match health {
            Some(h) if h.verdict == Verdict::Unknown => Operating::OutOfBins,
            Some(h) if h.verdict == Verdict::Commissioning => Operating::Commissioning,
            _ => Operating::Running,
        };
        AlarmInput {
            time_ns,
            wheel: None,
            pinion: None,
            components: health.map_or_else(Vec::new, |h| {
                // A masked component holds: its evidence is the suspect gear's.
                h.components
                    .iter()
                    .filter(|c| !c.masked)
                    .map(|c| (c.name.clone(), c.health_indicator))
                    .collect()
            }),
            sensor_fault,
            damage_from_healthy_channels: false,
            operating,
            evidence: Evidence {
                features: health
                    .and_then(|h| serde_json::to_value(&h.deviations).ok())
                    .unwrap_or_default(),
                signature_match: message
                    .suspect
                    .as_ref()
                    .and_then(|s| serde_json::to_value(s).ok())
                    .unwrap_or_default(),
                config_hash: String::new(),
                software_version: crate::VERSION.to_string(),
            },
        }
    }

    fn emit_alarm(&mut self, event: AlarmEvent, out: &mut Vec<Emitted>) {
        self.state_changed = true;
        let outputs = Outputs {
            prefix: &self.prefix,
            asset: &self.spec.name,
        };
        let failures = &mut self.counters.serialize_failures;
        outputs.push_alarm(out, failures, &event, self.owner.as_ref());
    }

    fn log(&self, level: LogLevel, message: &str) -> Emitted {
        self.outputs().log(level, message, self.stream_time_ns)
    }

    fn outputs(&self) -> Outputs<'_> {
        Outputs {
            prefix: &self.prefix,
            asset: &self.spec.name,
        }
    }

    /// Pushes `value` as JSON onto `out` ([`Outputs::push_json`]).
    fn push_json<T: Serialize>(
        &mut self,
        out: &mut Vec<Emitted>,
        key: String,
        schema: SchemaDef,
        value: &T,
        time_ns: u64,
        publish: bool,
    ) {
        let outputs = Outputs {
            prefix: &self.prefix,
            asset: &self.spec.name,
        };
        let failures = &mut self.counters.serialize_failures;
        outputs.push_json(out, failures, key, schema, value, time_ns, publish);
    }
}

/// The health of a window not judged against a bin (commissioning, or none armed).
fn commissioning_health(
    verdict: Verdict,
    windows: usize,
    reason: String,
    commission: &Commissioning,
) -> DrivetrainHealth {
    DrivetrainHealth {
        verdict,
        health_indicator: None,
        reason,
        z_limit: commission
            .learned
            .as_ref()
            .and_then(|b| b.z_limit().ok())
            .unwrap_or(0.0),
        bin_reference_hz: None,
        windows,
        deviations: Vec::new(),
        suspect: None,
        components: Vec::new(),
    }
}

/// Every gear and bearing of the asset's gearbox, with its kind: the alarms' components.
pub fn component_names(spec: &AssetSpec) -> Vec<(String, ComponentKind)> {
    let gears = spec.spec.stages.iter().flat_map(|s| {
        s.gears
            .iter()
            .map(|g| (g.name.clone(), ComponentKind::Gear))
    });
    let bearings = spec
        .spec
        .bearings
        .iter()
        .map(|b| (b.name.clone(), ComponentKind::Bearing));
    gears.chain(bearings).collect()
}
