//! The pipeline of one asset (`architecture.md`, data flow): validated frames → twin prediction
//! → sliding window → diagnosis and signature match → alarm state machine. Pure with respect to
//! time: everything depends on the frames and commands in their order, never on the wall clock,
//! so a replay of a recording gives the diagnoses and alarms of the live run.

use std::sync::Arc;

use serde_json::json;

use super::bank::{BankAnswer, BankCache};
pub use super::outputs::Emitted;
use super::outputs::Outputs;
pub use super::predictor::quantize;
use super::predictor::{ChannelComparison, OperatingPointSi, Predictor};
use super::prognostics::{Prognostics, WindowTimes};
use super::retained::{AssetState, STATE_VERSION};
use super::settings::TwinSettings;
use super::validate::{Accepted, FrameValidator, Rejection};
use super::view::{asset_view, ViewInput};
use super::window::{SignalBlock, SignalWindow};
use crate::alarm::{
    AlarmCommand, AlarmEvent, AlarmInput, AlarmNode, Evidence, Level, Location, Operating,
    SensorFault,
};
use crate::daq::Channel;
use crate::diagnostics::cost::{timed, Stage};
use crate::diagnostics::pipeline::{
    diagnose_channels, diagnose_with_traces, SignalInput, SpeedSource,
};
use crate::diagnostics::report::Diagnosis;
use crate::diagnostics::report::Verdict;
use crate::diagnostics::signatures::{combine_estimates, DefectEstimate};
use crate::model::DefectGear;
use crate::record::foxglove::LogLevel;
use crate::stream::keys;
use crate::stream::messages::{
    AlarmStatus, AssetCounters, AssetStatus, ChannelDiagnosis, DiagnosisMessage, LatestDiagnosis,
    OperatingPoint, PrognosisMessage, TwinChannelState, TwinState, VibrationFrame, SCHEMA_VERSION,
};
use crate::stream::schemas::{self, FrameEncoding, SchemaDef};
use crate::twin::signatures::verdict_with_limits;

/// The per-asset pipeline.
pub struct AssetPipeline {
    asset: String,
    settings: Arc<TwinSettings>,
    /// The asset's bank cache (its steady periods; each channel's banks are `channel_banks`).
    banks: Arc<BankCache>,
    validator: FrameValidator,
    /// Every monitored channel's window, in channel order, with the pinion tach.
    window: SignalWindow,
    /// The bank cache of each monitored channel, in channel order.
    channel_banks: Vec<Arc<BankCache>>,
    window_fs_hz: f64,
    predictor: Option<Predictor>,
    alarms: AlarmNode,
    /// (frame start ns, rpm, N·m) of the frames of the current window, for its mean point and
    /// spread.
    op_history: std::collections::VecDeque<(u64, f64, f64)>,
    counters: AssetCounters,
    latest: Option<LatestDiagnosis>,
    window_index: u64,
    stream_time_ns: u64,
    last_pinion_pulse_ns: Option<u64>,
    tach_rpm: Option<f64>,
    torque_nm: Option<f64>,
    frame_op_rpm: Option<f64>,
    /// Per monitored channel: Σ of the frames' measured/predicted RMS ratios (dB) since the
    /// last window.
    rms_ratio_db_sums: Vec<f64>,
    rms_ratio_frames: u32,
    lost_since_window_s: f64,
    prediction_error: Option<String>,
    /// The monitored channels, the primary first.
    channels: Vec<Channel>,
    /// The twin's comparison of each channel with the latest frame (kept to reuse its memory).
    compared: Vec<ChannelComparison>,
    /// The operating point of the latest frame, quantized, and for how many frames in a row it
    /// has not changed.
    last_quantized: Option<OperatingPointSi>,
    steady_frames: u32,
    /// The node and ownership epoch stamped on every output (none offline).
    owner: Option<(String, u64)>,
    /// The retained state changed since [`AssetPipeline::take_state_changed`] (an alarm event or
    /// a diagnosis).
    state_changed: bool,
    /// Changes of the retained state (carried across restarts and handovers).
    revision: u64,
    /// The twin's prediction of the primary channel over the latest window length of frames it
    /// ran for without a break (for the [`AssetView`]).
    predicted_tail: std::collections::VecDeque<f64>,
    /// Each gear's severity history and remaining life.
    prognostics: Prognostics,
}

impl std::fmt::Debug for AssetPipeline {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AssetPipeline")
            .field("asset", &self.asset)
            .field("counters", &self.counters)
            .finish()
    }
}

impl AssetPipeline {
    /// A pipeline for `asset`.
    pub fn new(asset: &str, settings: Arc<TwinSettings>, banks: Arc<BankCache>) -> Self {
        let fs = settings.fs_hz();
        let len = (settings.window_s() * fs).round() as usize;
        let hop = (settings.hop_s() * fs).round() as usize;
        let channels = settings.channels().to_vec();
        let channel_banks = channels
            .iter()
            .map(|c| banks.for_channel(&settings.signatures_of(*c)))
            .collect();
        Self {
            asset: asset.to_string(),
            validator: FrameValidator::new(asset, settings.limits()),
            window: SignalWindow::new(len, hop),
            channel_banks,
            window_fs_hz: fs,
            predictor: None,
            // TwinSettings::new refused every alarm config that AlarmNode::new would refuse,
            // and the settings cannot change after it.
            alarms: AlarmNode::new(*settings.alarm())
                .expect("TwinSettings::new validated the alarm config"),
            op_history: std::collections::VecDeque::new(),
            counters: AssetCounters::default(),
            latest: None,
            window_index: 0,
            stream_time_ns: 0,
            last_pinion_pulse_ns: None,
            tach_rpm: None,
            torque_nm: None,
            frame_op_rpm: None,
            rms_ratio_db_sums: vec![0.0; channels.len()],
            rms_ratio_frames: 0,
            lost_since_window_s: 0.0,
            prediction_error: None,
            compared: Vec::with_capacity(channels.len()),
            channels,
            last_quantized: None,
            steady_frames: 0,
            owner: None,
            state_changed: false,
            revision: 0,
            predicted_tail: std::collections::VecDeque::with_capacity(len),
            prognostics: Prognostics::new(settings.prognosis().clone()),
            settings,
            banks,
        }
    }

    /// Stamps every later output with `node` and its ownership `epoch` of this asset.
    pub fn set_owner(&mut self, node: &str, epoch: u64) {
        self.owner = Some((node.to_string(), epoch));
        self.state_changed = true;
    }

    /// The node and epoch stamped on the outputs, if any.
    pub fn owner(&self) -> Option<(&str, u64)> {
        self.owner.as_ref().map(|(n, e)| (n.as_str(), *e))
    }

    /// The retained state now ([`crate::twin::retained`]), taken at wall time `saved_ns`.
    pub fn retained(&self, saved_ns: u64) -> AssetState {
        let (node, epoch) = self.owner().unwrap_or(("", 0));
        AssetState {
            version: STATE_VERSION,
            asset: self.asset.clone(),
            node: node.to_string(),
            epoch,
            revision: self.revision,
            saved_ns,
            released: false,
            window_index: self.window_index,
            latest: self.latest.clone(),
            alarms: self.alarms.snapshot(&self.asset),
            commission: None,
            prognosis: self.prognostics.latest().cloned(),
            damage: self.prognostics.histories().clone(),
        }
    }

    /// Continues from a retained state of this asset: its alarms (under this node's
    /// configuration), latest diagnosis and window count. A state that cannot be restored
    /// changes nothing.
    pub fn restore(&mut self, state: &AssetState) -> Result<(), crate::alarm::AlarmError> {
        if !state.alarms.is_empty() {
            self.alarms.restore(&self.asset, &state.alarms)?;
        }
        self.latest = state.latest.clone();
        self.prognostics
            .restore(&state.damage, state.prognosis.as_ref());
        self.window_index = state.window_index;
        self.revision = state.revision;
        self.state_changed = true;
        Ok(())
    }

    /// Whether samples wait in the window for a diagnosis that has not come yet (they are lost
    /// when the asset is handed over now).
    pub fn has_partial_window(&self) -> bool {
        self.window.held() > 0
    }

    /// Whether the retained state changed since the last call (and resets the flag); a change
    /// counts one revision.
    pub fn take_state_changed(&mut self) -> bool {
        let changed = std::mem::take(&mut self.state_changed);
        self.revision += u64::from(changed);
        changed
    }

    /// The asset id.
    pub fn asset(&self) -> &str {
        &self.asset
    }

    /// The input counters.
    pub fn counters(&self) -> AssetCounters {
        self.counters
    }

    /// Counts a frame the node had to drop before it reached the pipeline (queue full).
    pub fn count_overload_drop(&mut self) {
        self.counters.received += 1;
        self.counters.rejected += 1;
        self.counters.dropped_overload += 1;
    }

    /// Counts a frame the node dropped before it reached the pipeline because the asset's queue
    /// held its byte budget.
    pub fn count_byte_budget_drop(&mut self) {
        self.counters.received += 1;
        self.counters.rejected += 1;
        self.counters.dropped_byte_budget += 1;
    }

    /// Counts an alarm command the node dropped because the asset's queue was full.
    pub fn count_command_drop(&mut self) {
        self.counters.dropped_commands += 1;
    }

    /// Counts a message that could not be serialised (or came out empty) and was not sent.
    pub fn count_serialize_failure(&mut self) {
        self.counters.serialize_failures += 1;
    }

    /// Counts `n` messages of this asset handed to the recorder.
    pub fn count_recorded(&mut self, n: u64) {
        self.counters.recorded += n;
    }

    /// The status a late joiner gets.
    pub fn status(&self) -> AssetStatus {
        AssetStatus {
            asset: self.asset.clone(),
            counters: self.counters,
            latest: self.latest.clone(),
            alarms: self
                .alarms
                .states(&self.asset)
                .into_iter()
                .map(|(k, state)| AlarmStatus {
                    location: k.location,
                    level: k.level,
                    state,
                })
                .collect(),
            prediction_error: self.prediction_error.clone(),
            node: self.owner.as_ref().map(|o| o.0.clone()),
            ownership_epoch: self.owner.as_ref().map(|o| o.1),
            commission: None,
        }
    }

    /// One JSON payload from `<prefix>/<asset>/vibration`.
    pub fn on_frame(&mut self, payload: &[u8]) -> Vec<Emitted> {
        self.on_frame_encoded(payload, FrameEncoding::Json)
    }

    /// One payload from `<prefix>/<asset>/vibration` in `encoding` (the sample's Zenoh encoding,
    /// or the recorded channel's message encoding). It is recorded as it arrived, in its encoding.
    pub fn on_frame_encoded(&mut self, payload: &[u8], encoding: FrameEncoding) -> Vec<Emitted> {
        self.counters.received += 1;
        let mut out = Vec::new();
        match self.validator.accept_encoded(payload, encoding) {
            Ok(accepted) => {
                out.push(self.input_record(payload, encoding, accepted.frame.start_time_ns));
                self.on_accepted(accepted, &mut out);
            }
            Err(rejection) => self.on_rejected(&rejection, payload, encoding, &mut out),
        }
        out
    }

    /// A frame the node refused unread because it exceeds the payload limit.
    pub fn on_oversize(&mut self, bytes: usize) -> Vec<Emitted> {
        self.counters.received += 1;
        let mut out = Vec::new();
        let rejection = Rejection::TooLarge {
            bytes,
            limit: self.settings.limits().max_payload_bytes,
        };
        self.on_rejected(&rejection, &[], FrameEncoding::Json, &mut out);
        out
    }

    /// One payload from `<prefix>/<asset>/alarm/ack`.
    /// One payload from `<prefix>/<asset>/commission/command`: refused, and said so, as the
    /// twin's stage is judged against its signature bank and learns no baseline online.
    pub fn on_commission_command(&mut self, payload: &[u8]) -> Vec<Emitted> {
        let why = "commissioning command refused: this asset is the twin's gear stage, which \
                   has no online commissioning (only a drivetrain asset of `--assets` with \
                   `commission = { windows = N }` has)";
        tracing::warn!(asset = %self.asset, "{why}");
        let key = keys::commission_command(self.settings.prefix(), &self.asset);
        vec![
            self.outputs().command(
                key,
                schemas::COMMISSION_COMMAND,
                payload,
                self.stream_time_ns,
            ),
            self.log(LogLevel::Warning, why),
        ]
    }

    /// One payload from `<prefix>/<asset>/alarm/ack`.
    pub fn on_command(&mut self, payload: &[u8]) -> Vec<Emitted> {
        let key = keys::alarm_ack(self.settings.prefix(), &self.asset);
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
                if cmd.asset == self.asset {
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
            Ok(event) => self.emit_alarm(&event, &mut out),
            Err(why) => {
                tracing::warn!(asset = %self.asset, "alarm command refused: {why}");
                out.push(self.log(LogLevel::Warning, &format!("alarm command refused: {why}")));
            }
        }
        out
    }

    fn on_rejected(
        &mut self,
        rejection: &Rejection,
        payload: &[u8],
        encoding: FrameEncoding,
        out: &mut Vec<Emitted>,
    ) {
        self.counters.rejected += 1;
        tracing::warn!(asset = %self.asset, kind = rejection.kind(), %encoding, "frame rejected: {rejection}");
        // JSON is shown as text; protobuf as hex, which is what one compares with a dump.
        let head: String = match encoding {
            FrameEncoding::Json => {
                format!(
                    "{:?}",
                    String::from_utf8_lossy(&payload[..payload.len().min(160)])
                )
            }
            FrameEncoding::Protobuf => payload[..payload.len().min(48)]
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect(),
        };
        out.push(self.log(
            LogLevel::Warning,
            &format!(
                "frame rejected ({}): {rejection}; {} bytes of {encoding}, starting {head}",
                rejection.kind(),
                payload.len()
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
            .channels
            .iter()
            .map(|ch| frame.channels.iter().position(|c| c.name == ch.name()))
            .collect();
        if positions.iter().any(Option::is_none) {
            self.counters.rejected += 1;
            let missing: Vec<String> = self
                .channels
                .iter()
                .zip(&positions)
                .filter(|(_, p)| p.is_none())
                .map(|(c, _)| format!("`{}`", c.name()))
                .collect();
            let names: Vec<&str> = frame.channels.iter().map(|c| c.name.as_str()).collect();
            out.push(self.log(
                LogLevel::Warning,
                &format!(
                    "frame {} rejected: no channel {} (monitored); has {}",
                    frame.sequence,
                    missing.join(", "),
                    names.join(", ")
                ),
            ));
            return;
        }
        let positions: Vec<usize> = positions.into_iter().flatten().collect();
        let index = positions[0];
        self.counters.accepted += 1;
        self.counters.lost_by_gap += gap;
        // Lost frames are taken to be as long as the one that follows them (the validator
        // expects its start time on that assumption).
        let frame_s = frame.channels[index].samples.len() as f64 / frame.sample_rate_hz;
        self.lost_since_window_s += gap as f64 * frame_s;
        for w in &warnings {
            out.push(self.log(LogLevel::Warning, w));
        }
        if gap > 0 {
            out.push(self.log(
                LogLevel::Warning,
                &format!(
                    "{gap} frame(s) lost before frame {} (sequence gap)",
                    frame.sequence
                ),
            ));
        }
        if frame.sample_rate_hz != self.window_fs_hz {
            self.resize_window(frame.sample_rate_hz);
        }
        if discontinuity {
            self.window.reset();
            self.last_pinion_pulse_ns = None;
        }
        self.stream_time_ns = frame.start_time_ns;
        self.update_operating_point(&frame);
        let measured: Vec<&[f64]> = positions
            .iter()
            .map(|&i| frame.channels[i].samples.as_slice())
            .collect();
        timed(Stage::Twin, || self.twin_state(&frame, &measured, out));
        let named: Vec<(&str, &[f64])> = self
            .channels
            .iter()
            .zip(&measured)
            .map(|(c, samples)| (c.name(), *samples))
            .collect();
        self.window.push(
            frame.sequence,
            frame.start_time_ns,
            frame.sample_rate_hz,
            &named,
            &[(PINION, 1, frame.once_per_rev_pulses_ns(PINION))],
        );
        let end_ns = frame.start_time_ns + super::validate::frame_duration_ns(&frame);
        for event in self.alarms.tick(end_ns) {
            self.emit_alarm(&event, out);
        }
        self.diagnose_due_windows(out);
    }

    fn resize_window(&mut self, fs_hz: f64) {
        let len = (self.settings.window_s() * fs_hz).round() as usize;
        let hop = (self.settings.hop_s() * fs_hz).round() as usize;
        self.window = SignalWindow::new(len, hop);
        self.window_fs_hz = fs_hz;
    }

    fn update_operating_point(&mut self, frame: &VibrationFrame) {
        for &t in frame.once_per_rev_pulses_ns(PINION) {
            if let Some(prev) = self.last_pinion_pulse_ns {
                if t > prev {
                    self.tach_rpm = Some(60e9 / (t - prev) as f64);
                }
            }
            self.last_pinion_pulse_ns = Some(t);
        }
        self.frame_op_rpm = frame.stated_pinion_rpm().or(self.frame_op_rpm);
        self.torque_nm = frame.stated_torque_nm().or(self.torque_nm);
        if let Some(op) = self.operating_point() {
            self.op_history
                .push_back((frame.start_time_ns, op.pinion_rpm, op.pinion_torque_nm));
            // Bounded by time: frames older than two windows are dropped.
            let window_ns = (self.settings.window_s() * 1e9) as u64;
            while self.op_history.len() > 1
                && self
                    .op_history
                    .front()
                    .is_some_and(|f| f.0 + 2 * window_ns < frame.start_time_ns)
            {
                self.op_history.pop_front();
            }
        }
    }

    /// The mean operating point of the frames that started in `[start_ns, end_ns)` and the
    /// standard deviations of their speed and torque; the latest point when none did.
    fn window_operating_point(
        &self,
        start_ns: u64,
        end_ns: u64,
    ) -> Option<(OperatingPointSi, (f64, f64))> {
        let inside: Vec<(f64, f64)> = self
            .op_history
            .iter()
            .filter(|f| f.0 >= start_ns && f.0 < end_ns)
            .map(|f| (f.1, f.2))
            .collect();
        if inside.is_empty() {
            return self.operating_point().map(|op| (op, (0.0, 0.0)));
        }
        let n = inside.len() as f64;
        let rpm = inside.iter().map(|p| p.0).sum::<f64>() / n;
        let torque = inside.iter().map(|p| p.1).sum::<f64>() / n;
        let sd = |mean: f64, pick: &dyn Fn(&(f64, f64)) -> f64| {
            (inside.iter().map(|p| (pick(p) - mean).powi(2)).sum::<f64>() / n).sqrt()
        };
        Some((
            OperatingPointSi {
                pinion_rpm: rpm,
                pinion_torque_nm: torque,
            },
            (sd(rpm, &|p| p.0), sd(torque, &|p| p.1)),
        ))
    }

    /// The operating point as measured: the frames' stated speed, else the tach's; the frames'
    /// torque, else the model's nominal one.
    fn operating_point(&self) -> Option<OperatingPointSi> {
        let rpm = self.frame_op_rpm.or(self.tach_rpm)?;
        Some(OperatingPointSi {
            pinion_rpm: rpm,
            pinion_torque_nm: self
                .torque_nm
                .unwrap_or(self.settings.base().load.pinion_torque_nm),
        })
    }

    /// The twin at `quantized`: played back from the point's steady period when there is one
    /// (the point held still and its motion is periodic), else integrated.
    fn start_predictor(
        &self,
        quantized: OperatingPointSi,
        fs_hz: f64,
        steady: Option<Arc<crate::daq::PeriodicGrid>>,
    ) -> Result<Predictor, crate::daq::SensorError> {
        let base = self.settings.base();
        let follow = self.settings.follow_range();
        match steady {
            Some(grid) => Predictor::playing(base, quantized, &self.channels, fs_hz, follow, grid),
            None => Predictor::new(base, quantized, &self.channels, fs_hz, follow),
        }
    }

    fn twin_state(&mut self, frame: &VibrationFrame, measured: &[&[f64]], out: &mut Vec<Emitted>) {
        let Some(op) = self.operating_point() else {
            self.predicted_tail.clear();
            return;
        };
        if op.pinion_rpm < self.settings.idle_rpm() {
            self.predicted_tail.clear();
            return;
        }
        let quantized = quantize(op);
        self.steady_frames = if self.last_quantized == Some(quantized) {
            self.steady_frames.saturating_add(1)
        } else {
            0
        };
        self.last_quantized = Some(quantized);
        // The model follows the point frame by frame; it is restarted only when the speed
        // leaves the range it was started for, or played back once the point holds still.
        let stale = self.predictor.as_ref().is_none_or(|p| !p.can_follow(&op));
        let steady = (self.steady_frames >= STEADY_FRAMES_FOR_PLAYBACK
            && self.predictor.as_ref().is_none_or(|p| !p.is_playback()))
        .then(|| {
            self.banks
                .steady_periods()
                .grid(self.settings.base(), quantized, &self.channels)
        })
        .flatten();
        if stale || steady.is_some() {
            match self.start_predictor(quantized, frame.sample_rate_hz, steady) {
                Ok(p) => self.predictor = Some(p),
                Err(e) => {
                    self.predictor = None;
                    let why = format!(
                        "twin model at {} rpm, {} N·m: {e}",
                        quantized.pinion_rpm, quantized.pinion_torque_nm
                    );
                    self.prediction_failed(frame.sequence, why, out);
                    return;
                }
            }
        }
        let Some(predictor) = self.predictor.as_mut() else {
            return;
        };
        let predicted = match predictor.step_channels(measured, op, &mut self.compared) {
            Ok(predicted) => predicted,
            Err(e) => {
                self.predictor = None;
                self.predicted_tail.clear();
                self.prediction_failed(frame.sequence, format!("twin prediction: {e}"), out);
                return;
            }
        };
        if self.prediction_error.take().is_some() {
            tracing::info!(asset = %self.asset, "twin prediction runs again at frame {}", frame.sequence);
            out.push(self.log(
                LogLevel::Info,
                &format!("twin prediction runs again at frame {}", frame.sequence),
            ));
        }
        self.keep_prediction();
        for (sum, c) in self.rms_ratio_db_sums.iter_mut().zip(&self.compared) {
            *sum += c.residual.rms_ratio_db;
        }
        self.rms_ratio_frames += 1;
        let channels = if self.channels.len() > 1 {
            self.channels
                .iter()
                .zip(&self.compared)
                .map(|(ch, c)| TwinChannelState {
                    channel: ch.name().to_string(),
                    predicted_acc_rms_mps2: c.predicted_rms,
                    predicted_mesh_amplitude_mps2: c.predicted_mesh_amplitude,
                    measured: c.measured,
                    residual: c.residual,
                })
                .collect()
        } else {
            Vec::new()
        };
        let state = TwinState {
            schema_version: SCHEMA_VERSION,
            asset: self.asset.clone(),
            frame_sequence: frame.sequence,
            time_ns: frame.start_time_ns,
            duration_s: measured[0].len() as f64 / frame.sample_rate_hz,
            channel: self.channels[0].name().to_string(),
            pinion_rpm: op.pinion_rpm,
            pinion_torque_nm: op.pinion_torque_nm,
            predicted,
            measured: self.compared[0].measured,
            residual: self.compared[0].residual,
            channels,
            node: self.owner.as_ref().map(|o| o.0.clone()),
            ownership_epoch: self.owner.as_ref().map(|o| o.1),
        };
        let key = keys::twin(self.settings.prefix(), &self.asset);
        self.push_json(
            out,
            key,
            schemas::TWIN_STATE,
            &state,
            frame.start_time_ns,
            true,
        );
    }

    /// Appends the latest frame's prediction of the primary channel to the window-long tail.
    fn keep_prediction(&mut self) {
        let Some(predictor) = self.predictor.as_ref() else {
            return;
        };
        let len = self.window.window_len();
        self.predicted_tail
            .extend(predictor.last_prediction(0).iter().copied());
        let excess = self.predicted_tail.len().saturating_sub(len);
        self.predicted_tail.drain(..excess);
    }

    /// Counts a frame the twin could not predict; logs (and records a log) when the failure
    /// starts or its reason changes, so that a persistent failure does not flood the log.
    fn prediction_failed(&mut self, sequence: u64, why: String, out: &mut Vec<Emitted>) {
        self.counters.prediction_failures += 1;
        if self.prediction_error.as_deref() != Some(why.as_str()) {
            tracing::warn!(
                asset = %self.asset,
                frame = sequence,
                failures = self.counters.prediction_failures,
                "no twin state: {why}"
            );
            out.push(self.log(
                LogLevel::Warning,
                &format!("frame {sequence}: no twin state: {why}"),
            ));
            self.prediction_error = Some(why);
        }
    }

    fn diagnose_due_windows(&mut self, out: &mut Vec<Emitted>) {
        while let Some(window) = self.window.next_block() {
            self.diagnose_window(&window, out);
        }
    }

    fn diagnose_window(&mut self, w: &SignalBlock, out: &mut Vec<Emitted>) {
        let faults: Vec<Option<SensorFault>> = (0..self.channels.len())
            .map(|i| self.sensor_fault(w.signals.samples(i), i))
            .collect();
        self.rms_ratio_db_sums.iter_mut().for_each(|s| *s = 0.0);
        self.rms_ratio_frames = 0;
        self.lost_since_window_s = 0.0;
        let window_op = self.window_operating_point(w.start_ns, w.end_ns);
        let op = window_op.map(|(op, _)| op);
        let spread = window_op.map_or((0.0, 0.0), |(_, s)| s);
        let idle = op.is_none_or(|op| op.pinion_rpm < self.settings.idle_rpm())
            || w.pulses_s(PINION).len() < 2;
        let diagnosed: Vec<usize> = (0..faults.len())
            .filter(|&i| !idle && faults[i] != Some(SensorFault::Flat))
            .collect();
        let mut analysed = self.analyse(&diagnosed, w, op, spread).into_iter();
        let mut lanes: Vec<ChannelResult> = faults
            .iter()
            .enumerate()
            .map(|(i, &fault)| {
                let analysed = if diagnosed.contains(&i) {
                    analysed.next().unwrap_or_default()
                } else {
                    Analysed::default()
                };
                let verdict = match (&analysed.defect, fault) {
                    (Some(d), None) => self.verdict_at_alarm_limits(d),
                    _ => Verdict::Unknown,
                };
                ChannelResult {
                    fault,
                    analysed,
                    verdict,
                }
            })
            .collect();
        let spectrum = lanes
            .first_mut()
            .and_then(|lane| lane.analysed.spectrum.take());
        let summary = self.summarise(lanes);
        let mut message = DiagnosisMessage {
            schema_version: SCHEMA_VERSION,
            asset: self.asset.clone(),
            window_index: self.window_index,
            window_start_ns: w.start_ns,
            time_ns: w.end_ns,
            frame_sequences: w.frame_sequences,
            channel: self.channels[0].name().to_string(),
            operating_point: OperatingPoint {
                pinion_rpm: op.map(|o| o.pinion_rpm),
                pinion_torque_nm: op.map(|o| o.pinion_torque_nm),
            },
            bank_pinion_rpm: summary.bank_rpm,
            model_pending: summary.model_pending,
            defect: summary.defect.clone(),
            sensor_fault: summary.fault,
            verdict: summary.verdict,
            details: summary.details,
            channels: summary.channels,
            health_indicator: None,
            verdict_reason: None,
            reference_rpm: None,
            suspect: None,
            drivetrain: None,
            prognosis: None,
            node: self.owner.as_ref().map(|o| o.0.clone()),
            ownership_epoch: self.owner.as_ref().map(|o| o.1),
        };
        self.window_index += 1;
        self.counters.diagnosed += 1;
        self.state_changed = true;
        self.latest = Some(LatestDiagnosis {
            time_ns: w.end_ns,
            verdict: summary.verdict,
            defect: summary.defect,
        });
        let input = self.alarm_input(&message, idle, summary.fault, summary.partial_fault);
        // The alarms first: the window that raises a gear's first alert starts its prognosis.
        let events = self.alarms.evaluate(&self.asset, &input);
        message.prognosis = self.prognose(w, &message);
        let key = keys::diagnosis(self.settings.prefix(), &self.asset);
        self.push_json(out, key, schemas::DIAGNOSIS, &message, w.end_ns, true);
        if let Some(op) = op.filter(|_| !idle) {
            timed(Stage::View, || {
                self.emit_view(w, op, message.window_index, spectrum.as_ref(), out)
            });
        }
        for event in events {
            self.emit_alarm(&event, out);
        }
    }

    /// The window's point in every gear's severity history and the prognosis of the gear that
    /// fails first; a window with a sensor fault adds no point.
    fn prognose(
        &mut self,
        w: &SignalBlock,
        message: &DiagnosisMessage,
    ) -> Option<PrognosisMessage> {
        let (alarms, asset) = (&self.alarms, self.asset.as_str());
        let estimate = message
            .defect
            .as_ref()
            .filter(|_| message.sensor_fault.is_none());
        let times = WindowTimes {
            start_ns: w.start_ns,
            end_ns: w.end_ns,
        };
        self.prognostics.update(times, estimate, |gear| {
            Location::from_defect(gear)
                .is_some_and(|l| alarms.condition_active(asset, &l, Level::Alert))
        })
    }

    /// The window's [`AssetView`] on `<prefix>/<asset>/view`.
    fn emit_view(
        &mut self,
        w: &SignalBlock,
        op: OperatingPointSi,
        window_index: u64,
        measured_spectrum: Option<&crate::analysis::spectrum::AmplitudeSpectrum>,
        out: &mut Vec<Emitted>,
    ) {
        let base = self.settings.base();
        let predicted = self.predicted_tail.make_contiguous();
        let input = ViewInput {
            asset: &self.asset,
            window_index,
            time_ns: w.end_ns,
            channel: self.channels[0].name(),
            measured: w.signals.samples(0),
            measured_spectrum,
            predicted: Some(&*predicted),
            fs_hz: w.signals.fs_hz,
            pinion_rpm: op.pinion_rpm,
            pinion_teeth: base.pinion.teeth as usize,
            wheel_teeth: base.wheel.teeth as usize,
        };
        let Some(mut view) = asset_view(&input) else {
            return;
        };
        view.node = self.owner.as_ref().map(|o| o.0.clone());
        view.ownership_epoch = self.owner.as_ref().map(|o| o.1);
        let key = keys::view(self.settings.prefix(), &self.asset);
        self.push_json(out, key, schemas::ASSET_VIEW, &view, w.end_ns, true);
    }

    /// The window's diagnosis from its channels' results. One channel: its own, as it is. Several:
    /// the combined estimate of the channels without a fault ([`combine_estimates`]) and its
    /// verdict, the primary's details, every channel's result listed; a fault of some channels
    /// is reported (it raises the sensor alarm) without silencing the healthy ones.
    fn summarise(&self, mut lanes: Vec<ChannelResult>) -> WindowSummary {
        if lanes.len() == 1 {
            let lane = lanes.remove(0);
            return WindowSummary {
                defect: lane.analysed.defect,
                bank_rpm: lane.analysed.bank_rpm,
                model_pending: lane.analysed.model_pending,
                fault: lane.fault,
                partial_fault: false,
                verdict: lane.verdict,
                details: lane.analysed.details,
                channels: Vec::new(),
            };
        }
        let candidates =
            |lane: &ChannelResult| lane.fault.is_none() && lane.analysed.defect.is_some();
        let any_inside = lanes
            .iter()
            .any(|l| candidates(l) && l.analysed.defect.as_ref().is_some_and(|d| !d.outside_bank));
        let entered = |lane: &ChannelResult| {
            candidates(lane)
                && (!any_inside
                    || lane
                        .analysed
                        .defect
                        .as_ref()
                        .is_some_and(|d| !d.outside_bank))
        };
        let estimates: Vec<DefectEstimate> = lanes
            .iter()
            .filter(|l| entered(l))
            .filter_map(|l| l.analysed.defect.clone())
            .collect();
        let defect = combine_estimates(&estimates);
        let healthy_channels = lanes.iter().filter(|l| l.fault.is_none()).count();
        let fault = lanes.iter().find_map(|l| l.fault);
        let verdict = match (&defect, healthy_channels) {
            (Some(d), 1..) => self.verdict_at_alarm_limits(d),
            _ => Verdict::Unknown,
        };
        let summary = WindowSummary {
            bank_rpm: lanes.iter().find_map(|l| l.analysed.bank_rpm),
            model_pending: lanes.iter().any(|l| l.analysed.model_pending),
            partial_fault: fault.is_some() && healthy_channels > 0,
            fault,
            verdict,
            defect,
            details: lanes[0].analysed.details.clone(),
            channels: Vec::with_capacity(lanes.len()),
        };
        let channels = lanes
            .into_iter()
            .zip(&self.channels)
            .map(|(lane, ch)| ChannelDiagnosis {
                channel: ch.name().to_string(),
                combined: entered(&lane),
                defect: lane.analysed.defect,
                sensor_fault: lane.fault,
                verdict: lane.verdict,
                details: lane.analysed.details,
            })
            .collect();
        WindowSummary {
            channels,
            ..summary
        }
    }

    /// The monitored channels `channels` of the window diagnosed (one alone as [`crate::diagnostics::pipeline::diagnose`]
    /// does; several together, [`diagnose_channels`]: the tach's work once, the Poincaré
    /// features of the first only) and matched against their banks, in that order.
    fn analyse(
        &mut self,
        channels: &[usize],
        w: &SignalBlock,
        op: Option<OperatingPointSi>,
        spread: (f64, f64),
    ) -> Vec<Analysed> {
        let base = self.settings.base();
        let inputs: Vec<SignalInput> = channels
            .iter()
            .map(|&channel| SignalInput {
                samples: w.signals.samples(channel),
                fs_hz: w.signals.fs_hz,
                t0_s: 0.0,
                pinion_teeth: base.pinion.teeth as usize,
                wheel_teeth: base.wheel.teeth as usize,
                speed: SpeedSource::Tach(w.pulses_s(PINION).to_vec()),
                load_nm: op.map(|o| o.pinion_torque_nm),
            })
            .collect();
        let (results, spectrum) = match inputs.as_slice() {
            [one] => match diagnose_with_traces(one, self.settings.pipeline()) {
                Ok((d, t)) => (vec![Ok(d)], t.spectrum_of_samples.then_some(t.spectrum)),
                Err(e) => (vec![Err(e)], None),
            },
            many => (diagnose_channels(many, self.settings.pipeline()), None),
        };
        let mut analysed: Vec<Analysed> = channels
            .iter()
            .zip(results)
            .map(|(&channel, result)| self.match_bank(channel, result, op, spread))
            .collect();
        // The view draws channel 0.
        if let (Some(first), Some(0)) = (analysed.first_mut(), channels.first()) {
            first.spectrum = spectrum;
        }
        analysed
    }

    /// One channel's diagnosis (or why there is none) with its bank's severity estimate.
    fn match_bank(
        &mut self,
        channel: usize,
        result: Result<Diagnosis, crate::diagnostics::DiagError>,
        op: Option<OperatingPointSi>,
        spread: (f64, f64),
    ) -> Analysed {
        let mut details = match result {
            Ok(d) => d,
            Err(e) => {
                tracing::warn!(
                    asset = %self.asset,
                    channel = self.channels[channel].name(),
                    "window {} not diagnosed: {e}",
                    self.window_index
                );
                return Analysed::default();
            }
        };
        let Some(op) = op else {
            return Analysed {
                details: Some(details),
                ..Analysed::default()
            };
        };
        let answer = timed(Stage::BankMatch, || self.bank_for(channel, op, spread));
        let (bank, bank_rpm) = match answer {
            BankAnswer::Ready { bank, pinion_rpm } => (bank, pinion_rpm),
            BankAnswer::Pending => {
                return Analysed {
                    details: Some(details),
                    model_pending: true,
                    ..Analysed::default()
                }
            }
            BankAnswer::Failed(e) => {
                tracing::warn!(asset = %self.asset, "no signature bank at {} rpm: {e}", op.pinion_rpm);
                return Analysed {
                    details: Some(details),
                    ..Analysed::default()
                };
            }
        };
        let estimate = timed(Stage::BankMatch, || bank.estimate(&details.features.values));
        details.defect = Some(estimate.clone());
        Analysed {
            details: Some(details),
            spectrum: None,
            defect: Some(estimate),
            bank_rpm: Some(bank_rpm),
            model_pending: false,
        }
    }

    /// The bank of the window's point for monitored channel `channel` (measured on that
    /// channel): an envelope's (interpolated, widened by the window's operating spread), else,
    /// when the operation varies, its lattice cell's, else the quantised point's (see
    /// [`BankCache::lookup`]).
    fn bank_for(&mut self, channel: usize, op: OperatingPointSi, spread: (f64, f64)) -> BankAnswer {
        let config = super::predictor::config_at(self.settings.base(), quantize(op));
        self.channel_banks[channel].lookup(&config, op, spread)
    }

    /// Flat: (almost) no variation or mostly repeated samples. Noisy: the window's RMS is far
    /// above the healthy twin's prediction of monitored channel `channel`. Missing: more than
    /// [`MISSING_FRACTION`] of the window's time lost by sequence gaps since the last window,
    /// each lost frame as long as the frames received (samples / sample rate).
    fn sensor_fault(&self, samples: &[f64], channel: usize) -> Option<SensorFault> {
        let (_, rms) = super::predictor::mean_rms(samples);
        let repeats = samples.windows(2).filter(|p| p[0] == p[1]).count();
        if rms <= self.settings.flat_rms() || repeats * 2 > samples.len() {
            return Some(SensorFault::Flat);
        }
        if self.rms_ratio_frames > 0
            && self.rms_ratio_db_sums[channel] / f64::from(self.rms_ratio_frames)
                > self.settings.noisy_db()
        {
            return Some(SensorFault::Noisy);
        }
        if self.lost_since_window_s > MISSING_FRACTION * self.settings.window_s() {
            return Some(SensorFault::Missing);
        }
        None
    }

    /// The model-based verdict at this node's alarm set limits for the located gear.
    fn verdict_at_alarm_limits(&self, d: &DefectEstimate) -> Verdict {
        let alarm = self.settings.alarm();
        let limits = match d.location {
            DefectGear::Wheel => &alarm.wheel,
            _ => &alarm.pinion,
        };
        verdict_with_limits(d, limits.alert.set_limit, limits.danger.set_limit)
    }

    fn alarm_input(
        &self,
        message: &DiagnosisMessage,
        idle: bool,
        fault: Option<SensorFault>,
        partial_fault: bool,
    ) -> AlarmInput {
        let mut input = match &message.defect {
            Some(d) => AlarmInput::from_defect(message.time_ns, d),
            None => AlarmInput {
                time_ns: message.time_ns,
                ..AlarmInput::default()
            },
        };
        input.sensor_fault = fault;
        input.damage_from_healthy_channels = partial_fault;
        input.operating = if idle {
            Operating::Idle
        } else {
            Operating::Running
        };
        let features = message.details.as_ref().map_or(json!(null), |d| {
            let map: serde_json::Map<String, serde_json::Value> = d
                .features
                .names
                .iter()
                .zip(&d.features.values)
                .map(|(n, v)| (n.clone(), json!(v)))
                .collect();
            serde_json::Value::Object(map)
        });
        input.evidence = Evidence {
            features,
            signature_match: message
                .defect
                .as_ref()
                .map_or(json!(null), |d| serde_json::to_value(d).unwrap_or_default()),
            config_hash: self.settings.config_hash().to_string(),
            software_version: crate::VERSION.to_string(),
        };
        input
    }

    fn emit_alarm(&mut self, event: &AlarmEvent, out: &mut Vec<Emitted>) {
        self.state_changed = true;
        let outputs = Outputs {
            prefix: self.settings.prefix(),
            asset: &self.asset,
        };
        outputs.push_alarm(
            out,
            &mut self.counters.serialize_failures,
            event,
            self.owner.as_ref(),
        );
    }

    fn input_record(&self, payload: &[u8], encoding: FrameEncoding, time_ns: u64) -> Emitted {
        Emitted {
            key: keys::vibration(self.settings.prefix(), &self.asset),
            schema: schemas::vibration_frame(encoding),
            payload: payload.to_vec(),
            time_ns,
            publish: false,
        }
    }

    fn log(&self, level: LogLevel, message: &str) -> Emitted {
        self.outputs().log(level, message, self.stream_time_ns)
    }

    fn outputs(&self) -> Outputs<'_> {
        Outputs {
            prefix: self.settings.prefix(),
            asset: &self.asset,
        }
    }

    /// Pushes `value` as JSON onto `out` ([`Outputs::push_json`]).
    fn push_json<T: serde::Serialize>(
        &mut self,
        out: &mut Vec<Emitted>,
        key: String,
        schema: SchemaDef,
        value: &T,
        time_ns: u64,
        publish: bool,
    ) {
        let outputs = Outputs {
            prefix: self.settings.prefix(),
            asset: &self.asset,
        };
        let failures = &mut self.counters.serialize_failures;
        outputs.push_json(out, failures, key, schema, value, time_ns, publish);
    }
}

/// A window is `missing` when sequence gaps since the previous one lost more than this fraction
/// of its length.
pub const MISSING_FRACTION: f64 = 0.1;

/// The twin's pinion shaft, as frames name its tach train.
const PINION: &str = "pinion";

/// Frames in a row at one quantized operating point after which the twin is played back from
/// the point's steady period instead of integrated (1 s of 100-ms frames): a point that moves
/// keeps the integrating twin, which follows it.
pub const STEADY_FRAMES_FOR_PLAYBACK: u32 = 10;

/// What the front end and the bank made of one channel's window.
#[derive(Debug, Clone, Default)]
struct Analysed {
    details: Option<crate::diagnostics::report::Diagnosis>,
    /// The spectrum of the channel's samples, where its diagnosis took one (for the view).
    spectrum: Option<crate::analysis::spectrum::AmplitudeSpectrum>,
    defect: Option<DefectEstimate>,
    bank_rpm: Option<f64>,
    model_pending: bool,
}

/// One monitored channel's result for a window.
#[derive(Debug, Clone)]
struct ChannelResult {
    fault: Option<SensorFault>,
    analysed: Analysed,
    verdict: Verdict,
}

/// The window's diagnosis over its channels ([`AssetPipeline::summarise`]).
#[derive(Debug, Clone)]
struct WindowSummary {
    defect: Option<DefectEstimate>,
    bank_rpm: Option<f64>,
    model_pending: bool,
    fault: Option<SensorFault>,
    /// Some channels are at fault, not all.
    partial_fault: bool,
    verdict: Verdict,
    details: Option<crate::diagnostics::report::Diagnosis>,
    channels: Vec<ChannelDiagnosis>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stream::messages::{FrameChannel, FrameTach, VibrationFrame};

    fn pipeline(settings: TwinSettings) -> AssetPipeline {
        let banks = Arc::new(BankCache::new(
            settings.signatures().clone(),
            std::env::temp_dir(),
        ));
        AssetPipeline::new("wt01", Arc::new(settings), banks)
    }

    /// Frame `sequence` of `n` samples at 1 kHz on `channel`, each frame as long as the others.
    fn frame(channel: Channel, sequence: u64, n: usize, op: Option<OperatingPoint>) -> Vec<u8> {
        let fs = 1000.0;
        let start = sequence * n as u64 * 1_000_000;
        let samples = (0..n)
            .map(|k| ((sequence as usize * n + k) as f64 * 0.37).sin())
            .collect();
        let f = VibrationFrame {
            schema_version: SCHEMA_VERSION,
            asset: "wt01".into(),
            sequence,
            start_time_ns: start,
            sample_rate_hz: fs,
            channels: vec![FrameChannel {
                name: channel.name().into(),
                unit: channel.unit().into(),
                samples,
            }],
            tach: Some(FrameTach::default()),
            tachs: Vec::new(),
            operating_point: op.map(|op| crate::stream::messages::FrameOperatingPoint {
                pinion_rpm: op.pinion_rpm,
                pinion_torque_nm: op.pinion_torque_nm,
                ..Default::default()
            }),
        };
        serde_json::to_vec(&f).expect("json")
    }

    fn diagnoses(out: &[Emitted]) -> Vec<DiagnosisMessage> {
        out.iter()
            .filter(|e| e.schema.name == schemas::DIAGNOSIS.name)
            .map(|e| serde_json::from_slice(&e.payload).expect("diagnosis"))
            .collect()
    }

    /// Sends `sequences` of `n`-sample frames and returns the diagnoses.
    fn run(n: usize, sequences: impl Iterator<Item = u64>) -> (Vec<DiagnosisMessage>, u64) {
        let mut p = pipeline(TwinSettings::default());
        let mut out = Vec::new();
        for s in sequences {
            out.extend(p.on_frame(&frame(p.channels[0], s, n, None)));
        }
        assert_eq!(p.counters().rejected, 0, "{:?}", p.counters());
        (diagnoses(&out), p.counters().lost_by_gap)
    }

    #[test]
    fn missing_frames_are_measured_in_time_of_the_frames_received() {
        // 1-s frames, 10-s windows: 2 frames lost are 20 % of the window (a 100-ms frame
        // length would make them 2 % of it).
        let (d, lost) = run(1000, (0..3).chain(5..15));
        assert_eq!(lost, 2);
        assert_eq!(d.len(), 1);
        assert_eq!(d[0].sensor_fault, Some(SensorFault::Missing), "{:?}", d[0]);
        // 20-ms frames: 20 frames lost are 0.4 s, 4 % of the window (not 20 % of it).
        let (d, lost) = run(20, (0..3).chain(23..523));
        assert_eq!(lost, 20);
        assert_eq!(d.len(), 1);
        assert_eq!(d[0].sensor_fault, None, "{:?}", d[0]);
        // 20-ms frames: 60 lost are 1.2 s, 12 %.
        let (d, _) = run(20, (0..3).chain(63..563));
        assert_eq!(d[0].sensor_fault, Some(SensorFault::Missing));
    }

    #[test]
    fn a_failing_twin_is_counted_logged_once_and_shown_in_the_status() {
        // One transmission-error phase too many: the twin's model cannot be built at any point.
        let mut base = crate::model::Config::paper();
        let phases = base.transmission_error.amplitudes_m.len() + 1;
        base.transmission_error.phases_rad = vec![0.0; phases];
        let settings = TwinSettings::new(crate::twin::settings::TwinOptions {
            base,
            ..Default::default()
        })
        .expect("valid settings");
        let mut p = pipeline(settings);
        let op = Some(OperatingPoint {
            pinion_rpm: Some(1015.0),
            pinion_torque_nm: Some(2500.0),
        });
        let mut out = Vec::new();
        for s in 0..5 {
            out.extend(p.on_frame(&frame(Channel::AccPinionX, s, 100, op)));
        }
        let c = p.counters();
        assert_eq!((c.accepted, c.prediction_failures), (5, 5), "{c:?}");
        assert!(out
            .iter()
            .all(|e| e.schema.name != schemas::TWIN_STATE.name));
        let logs: Vec<String> = out
            .iter()
            .filter(|e| e.schema.name == schemas::FOXGLOVE_LOG.name)
            .map(|e| String::from_utf8_lossy(&e.payload).into_owned())
            .filter(|l| l.contains("no twin state"))
            .collect();
        assert_eq!(
            logs.len(),
            1,
            "logged when it starts, not per frame: {logs:?}"
        );
        let why = p.status().prediction_error.expect("the status says why");
        assert!(why.contains("twin model at 1015 rpm"), "{why}");
    }

    struct Unserialisable;

    impl serde::Serialize for Unserialisable {
        fn serialize<S: serde::Serializer>(&self, _: S) -> Result<S::Ok, S::Error> {
            Err(serde::ser::Error::custom("refuses"))
        }
    }

    #[test]
    fn a_message_that_cannot_be_serialised_is_counted_and_logged_not_sent_empty() {
        let mut p = pipeline(TwinSettings::default());
        let mut out = Vec::new();
        let key = keys::diagnosis("geartwin", "wt01");
        p.push_json(
            &mut out,
            key.clone(),
            schemas::DIAGNOSIS,
            &Unserialisable,
            0,
            true,
        );
        assert_eq!(p.counters().serialize_failures, 1);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].schema.name, schemas::FOXGLOVE_LOG.name);
        assert!(!out[0].publish && !out[0].payload.is_empty());
        p.push_json(&mut out, key, schemas::DIAGNOSIS, &p.status(), 0, true);
        assert_eq!(p.counters().serialize_failures, 1);
        assert!(out.iter().all(|e| !e.payload.is_empty()));
    }
}
