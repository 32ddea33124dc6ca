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

use super::asset::Emitted;
use super::assets::AssetSpec;
use super::retained::{AssetState, STATE_VERSION};
use super::validate::{Accepted, FrameLimits, FrameValidator, Rejection};
use super::window::{SignalBlock, SignalWindow};
use crate::alarm::{
    AlarmCommand, AlarmError, AlarmEvent, AlarmInput, AlarmNode, ComponentKind, Evidence,
    Operating, SensorFault,
};
use crate::diagnostics::channel_check::check_channel;
use crate::diagnostics::drivetrain::{
    drivetrain_window_analyses, resolve_reference_speed, windows_of_analyses, ChannelInput,
    DrivetrainAnalysis, DrivetrainConfig, DrivetrainInput, ReferenceSpeed, ResolvedSpeed,
};
use crate::diagnostics::drivetrain_baseline::{DrivetrainHealth, Suspect};
use crate::diagnostics::pipeline::Windowing;
use crate::diagnostics::report::Verdict;
use crate::record::foxglove::{alarm_log, log_json, LogLevel};
use crate::stream::keys;
use crate::stream::messages::{
    AlarmStatus, AssetCounters, AssetStatus, DiagnosisMessage, LatestDiagnosis, OperatingPoint,
    VibrationFrame, SCHEMA_VERSION,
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
}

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
        }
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
        let mut out = vec![Emitted {
            key: key.clone(),
            schema: schemas::ALARM_COMMAND,
            payload: payload.to_vec(),
            time_ns: self.stream_time_ns,
            publish: false,
        }];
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
        let flat: Option<String> = block
            .channels
            .iter()
            .find_map(|(name, x)| check_channel(name, x).err().map(|e| e.to_string()));
        let sensor_fault = match (&flat, missing) {
            (Some(_), _) => Some(SensorFault::Flat),
            (None, true) => Some(SensorFault::Missing),
            (None, false) => None,
        };
        let speed = self.speed_of(block, out);
        let input = DrivetrainInput {
            channels: block
                .channels
                .iter()
                .map(|(name, samples)| ChannelInput {
                    name: name.clone(),
                    samples,
                })
                .collect(),
            fs_hz: block.fs_hz,
            t0_s: 0.0,
            speed,
            load_nm: self.torque_nm,
        };
        let result = match &flat {
            Some(why) => Err(why.clone()),
            None => self.analyse(&input),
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
        let message = self.diagnosis_message(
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
        self.push_json(
            out,
            keys::diagnosis(&self.prefix, &self.spec.name),
            schemas::DIAGNOSIS,
            &message,
            time_ns,
            true,
        );
        self.window_index += 1;
        let input = self.alarm_input(time_ns, health.as_ref(), sensor_fault, &message);
        for event in self.alarms.evaluate(&self.spec.name, &input) {
            self.emit_alarm(event, out);
        }
    }

    /// The window's speed, its baseline windows (the verdict) and the latest of them (the
    /// report). The front end runs on the baseline windows only: a second analysis of the whole
    /// window would double the cost of an asset for a report of the same lines.
    fn analyse(&mut self, input: &DrivetrainInput) -> Result<Analysed, String> {
        let spec = &self.spec.spec;
        let baseline = &self.spec.baseline;
        let tach = matches!(input.speed, ReferenceSpeed::Tach { .. });
        let cfg = DrivetrainConfig {
            check_tach: !self.tach_checked,
            ..self.cfg
        };
        let text = |e: crate::diagnostics::error::DiagError| e.to_string();
        let speed = resolve_reference_speed(input, spec, &cfg, cfg.check_tach).map_err(text)?;
        self.tach_checked |= tach;
        let w = baseline
            .check_record(input, spec, baseline.feature_names.len())
            .map_err(text)?;
        let analysed = drivetrain_window_analyses(input, spec, &cfg, Windowing::Length(w), &speed)
            .map_err(text)?;
        let latest = analysed.last().map(|(_, a)| a.clone());
        let (windows, names, _) = windows_of_analyses(analysed, 0, input.load_nm);
        let health = baseline.assess(&windows, &names).map_err(text)?;
        let latest = latest.ok_or("no baseline window in the window")?;
        Ok(Analysed {
            speed,
            latest,
            health,
        })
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
        let drivetrain = analysis.map(|a| DrivetrainWindowReport {
            reference_shaft: self.spec.spec.reference_shaft.clone(),
            reference_hz: a.speed.reference_hz,
            reference_speed_source: a.speed.kind,
            drivetrain_speed: a.speed.estimate,
            shafts: a.latest.shafts,
            stages: a.latest.stages,
            bearings: a.latest.bearings,
            envelope: a.latest.envelope,
            channels: input.channels.iter().map(|c| c.name.clone()).collect(),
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
            channel: block
                .channels
                .first()
                .map(|c| c.0.clone())
                .unwrap_or_default(),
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
        let key = keys::alarm(&self.prefix, &self.spec.name);
        self.state_changed = true;
        let stamped = AlarmEvent {
            node: self.owner.as_ref().map(|o| o.0.clone()),
            ownership_epoch: self.owner.as_ref().map(|o| o.1),
            ..event
        };
        out.push(Emitted {
            key: keys::log(&self.prefix, &self.spec.name),
            schema: schemas::FOXGLOVE_LOG,
            payload: alarm_log(&stamped),
            time_ns: stamped.time_ns,
            publish: false,
        });
        let time_ns = stamped.time_ns;
        self.push_json(out, key, schemas::ALARM_EVENT, &stamped, time_ns, true);
    }

    fn log(&self, level: LogLevel, message: &str) -> Emitted {
        Emitted {
            key: keys::log(&self.prefix, &self.spec.name),
            schema: schemas::FOXGLOVE_LOG,
            payload: log_json(level, &self.spec.name, message, self.stream_time_ns),
            time_ns: self.stream_time_ns,
            publish: false,
        }
    }

    fn push_json<T: Serialize>(
        &mut self,
        out: &mut Vec<Emitted>,
        key: String,
        schema: SchemaDef,
        value: &T,
        time_ns: u64,
        publish: bool,
    ) {
        match serde_json::to_vec(value) {
            Ok(payload) => out.push(Emitted {
                key,
                schema,
                payload,
                time_ns,
                publish,
            }),
            Err(e) => {
                self.counters.serialize_failures += 1;
                tracing::error!(asset = %self.spec.name, %key, "message not sent: it cannot be serialised: {e}");
            }
        }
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
