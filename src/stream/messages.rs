//! Message types, one per schema file in `schemas/`.

use serde::{Deserialize, Serialize};

use crate::alarm::{AlarmState, Level, Location};
use crate::diagnostics::report::{Diagnosis, Verdict};
use crate::diagnostics::signatures::DefectEstimate;

/// The JSON Schema of [`VibrationFrame`] (`schemas/VibrationFrame.json`), as written to MCAP and
/// named in Zenoh encodings. Defined here, and taken by `stream::schemas`, so that the message
/// types import nothing of the schema table (which imports them for the frame encodings).
pub const VIBRATION_FRAME_SCHEMA: &str = include_str!("../../schemas/VibrationFrame.json");
/// Its schema name.
pub const VIBRATION_FRAME_NAME: &str = "VibrationFrame";

/// Version of every message schema this build speaks.
pub const SCHEMA_VERSION: u32 = 1;

/// The frame schema versions this build reads: 1 (the rig's pinion and wheel tach, the
/// model's channel names) and 2 (free channel names, a tach on any shaft, a DAQ's operating
/// point).
pub const FRAME_VERSIONS: [u32; 2] = [1, 2];

/// One block of samples of one asset (`schemas/VibrationFrame.json`, versions 1 and 2).
///
/// Version 1 carries `tach` (once-per-revolution pulses of the pinion and the wheel) and an
/// operating point of the pinion; version 2 carries `tachs` (any shaft, any pulses per
/// revolution) and an operating point as a DAQ states it. [`VibrationFrame::tach_trains`] reads
/// the pulses of either.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct VibrationFrame {
    /// 1 or 2 ([`FRAME_VERSIONS`]).
    pub schema_version: u32,
    /// Asset id.
    pub asset: String,
    /// Frame number, +1 per frame.
    pub sequence: u64,
    /// Time of the first sample (ns).
    pub start_time_ns: u64,
    /// Sample rate of every channel (Hz).
    pub sample_rate_hz: f64,
    /// The channels.
    pub channels: Vec<FrameChannel>,
    /// Version 1 (required there): once-per-revolution pulses of pinion and wheel inside the
    /// frame. Absent in version 2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tach: Option<FrameTach>,
    /// Version 2: the tach trains inside the frame, one per shaft that has a tach.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tachs: Vec<ShaftTach>,
    /// Speed and torque when the source knows them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub operating_point: Option<FrameOperatingPoint>,
}

/// One tach train of a version-2 frame.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ShaftTach {
    /// The shaft, as the asset's gearbox file names it.
    pub shaft: String,
    /// Pulses per revolution of that shaft.
    pub pulses_per_rev: u32,
    /// Pulse times inside the frame (ns).
    pub pulse_times_ns: Vec<u64>,
}

impl ShaftTach {
    /// A once-per-revolution train of `shaft`.
    pub fn once_per_rev(shaft: &str, pulse_times_ns: Vec<u64>) -> Self {
        Self {
            shaft: shaft.to_string(),
            pulses_per_rev: 1,
            pulse_times_ns,
        }
    }
}

/// A tach train of a frame of either version, borrowed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TachTrain<'a> {
    /// The shaft.
    pub shaft: &'a str,
    /// Pulses per revolution.
    pub pulses_per_rev: u32,
    /// Pulse times (ns).
    pub pulse_times_ns: &'a [u64],
}

impl VibrationFrame {
    /// Every tach train of the frame: version 2's `tachs`, or version 1's pinion and wheel
    /// trains (one pulse per revolution; an empty train is left out).
    pub fn tach_trains(&self) -> Vec<TachTrain<'_>> {
        let v1 = self.tach.iter().flat_map(|t| {
            [
                ("pinion", &t.pinion_pulse_times_ns),
                ("wheel", &t.wheel_pulse_times_ns),
            ]
        });
        let v1 = v1
            .filter(|(_, p)| !p.is_empty())
            .map(|(shaft, p)| TachTrain {
                shaft,
                pulses_per_rev: 1,
                pulse_times_ns: p,
            });
        self.tachs
            .iter()
            .map(|t| TachTrain {
                shaft: &t.shaft,
                pulses_per_rev: t.pulses_per_rev,
                pulse_times_ns: &t.pulse_times_ns,
            })
            .chain(v1)
            .collect()
    }

    /// The once-per-revolution pulses of `shaft` (ns): the v1 train of that name, or a v2 train
    /// of one pulse per revolution; empty when the frame has none.
    pub fn once_per_rev_pulses_ns(&self, shaft: &str) -> &[u64] {
        self.tach_trains()
            .into_iter()
            .find(|t| t.shaft == shaft && t.pulses_per_rev == 1)
            .map_or(&[], |t| t.pulse_times_ns)
    }

    /// The pulse times of `shaft`'s train (v1 `pinion` or `wheel`, or a v2 train of that name)
    /// for editing; `None` when the frame has no such train.
    pub fn pulses_mut(&mut self, shaft: &str) -> Option<&mut Vec<u64>> {
        if let Some(t) = self.tach.as_mut() {
            match shaft {
                "pinion" => return Some(&mut t.pinion_pulse_times_ns),
                "wheel" => return Some(&mut t.wheel_pulse_times_ns),
                _ => {}
            }
        }
        self.tachs
            .iter_mut()
            .find(|t| t.shaft == shaft)
            .map(|t| &mut t.pulse_times_ns)
    }

    /// The pinion's speed (rpm) the source states: v1 `pinion_rpm`, or v2 `speed_rpm` of the
    /// shaft `pinion`.
    pub fn stated_pinion_rpm(&self) -> Option<f64> {
        let op = self.operating_point.as_ref()?;
        op.pinion_rpm.or_else(|| {
            op.speed_rpm
                .filter(|_| op.speed_shaft.as_deref() == Some("pinion"))
        })
    }

    /// The torque the source states (N·m): v1 `pinion_torque_nm` or v2 `torque_nm`.
    pub fn stated_torque_nm(&self) -> Option<f64> {
        let op = self.operating_point.as_ref()?;
        op.pinion_torque_nm.or(op.torque_nm)
    }
}

/// One channel of a frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct FrameChannel {
    /// Name: a model observable (`acc_pinion_x_mps2`) or the DAQ's own (`input_accel`).
    pub name: String,
    /// Unit, e.g. `m/s^2`.
    pub unit: String,
    /// Samples.
    pub samples: Vec<f64>,
}

/// Once-per-revolution pulses of both shafts (ns), version 1.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct FrameTach {
    /// Pinion shaft.
    pub pinion_pulse_times_ns: Vec<u64>,
    /// Wheel shaft.
    pub wheel_pulse_times_ns: Vec<u64>,
}

impl FrameTach {
    /// No pulse on either shaft.
    pub fn is_empty(&self) -> bool {
        self.pinion_pulse_times_ns.is_empty() && self.wheel_pulse_times_ns.is_empty()
    }
}

/// The operating point a frame states: version 1 the pinion's, version 2 as a DAQ knows it.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct FrameOperatingPoint {
    /// v1: pinion speed (rpm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pinion_rpm: Option<f64>,
    /// v1: pinion torque (N·m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pinion_torque_nm: Option<f64>,
    /// v2: torque (N·m, or the unit the asset's baseline was learned in).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_nm: Option<f64>,
    /// v2: power (kW).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub power_kw: Option<f64>,
    /// v2: speed (rpm) of `speed_shaft`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_rpm: Option<f64>,
    /// v2: the shaft `speed_rpm` is of (the gearbox file's name).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_shaft: Option<String>,
}

impl FrameOperatingPoint {
    /// A version-2 operating point of the model's gearbox: the pinion shaft's speed and the
    /// pinion torque, as the rig and `acquire` state them.
    pub fn of_pinion(pinion_rpm: Option<f64>, pinion_torque_nm: Option<f64>) -> Self {
        Self {
            torque_nm: pinion_torque_nm,
            speed_rpm: pinion_rpm,
            speed_shaft: pinion_rpm.map(|_| "pinion".to_string()),
            ..Self::default()
        }
    }
}

/// The operating point of a window, as a diagnosis reports it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct OperatingPoint {
    /// Pinion speed (rpm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pinion_rpm: Option<f64>,
    /// Pinion torque (N·m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pinion_torque_nm: Option<f64>,
}

/// `TwinState` (`schemas/TwinState.json`): what the model predicts for one frame at the measured
/// operating point, what was measured, and the residual between them. Amplitudes at the mesh
/// frequency are compared, not samples: the model's mesh phase is not the machine's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct TwinState {
    /// Always [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Asset id.
    pub asset: String,
    /// Sequence number of the frame this state is for.
    pub frame_sequence: u64,
    /// Start of the frame (ns).
    pub time_ns: u64,
    /// Length of the frame (s).
    pub duration_s: f64,
    /// The compared channel, e.g. `acc_pinion_x_mps2`.
    pub channel: String,
    /// Pinion speed the model runs at (rpm).
    pub pinion_rpm: f64,
    /// Pinion torque the model runs at (N·m).
    pub pinion_torque_nm: f64,
    /// The model's prediction over the frame.
    pub predicted: TwinPrediction,
    /// The measured frame.
    pub measured: TwinMeasured,
    /// Measured minus predicted.
    pub residual: TwinResidual,
    /// Every monitored channel of a multi-channel asset, the first (`channel` above) included;
    /// empty (and absent from the JSON) for one channel.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub channels: Vec<TwinChannelState>,
    /// The node that produced this message (absent offline: replay and tests).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub node: Option<String>,
    /// That node's ownership epoch of the asset: 1 for its first owner, +1 at every handover, so
    /// a consumer drops output of a lower epoch than one it has seen (absent offline).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ownership_epoch: Option<u64>,
}

/// One monitored channel of a multi-channel [`TwinState`]: the prediction of that channel by the
/// same model run, what was measured on it, and the residual.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct TwinChannelState {
    /// The channel, e.g. `acc_wheel_y_mps2`.
    pub channel: String,
    /// RMS of the predicted channel about its mean (channel unit).
    pub predicted_acc_rms_mps2: f64,
    /// Amplitude of the predicted channel at the mesh frequency (channel unit).
    pub predicted_mesh_amplitude_mps2: f64,
    /// The measured frame of the channel.
    pub measured: TwinMeasured,
    /// Measured minus predicted.
    pub residual: TwinResidual,
}

/// The model's prediction over one frame (healthy gears, the measured operating point).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct TwinPrediction {
    /// Mean dynamic transmission error (m).
    pub dte_mean_m: f64,
    /// RMS of the DTE about its mean (m).
    pub dte_rms_m: f64,
    /// Smallest DTE (m); below −b the flanks separate on the back side.
    pub dte_min_m: f64,
    /// Largest DTE (m).
    pub dte_max_m: f64,
    /// RMS of the predicted channel about its mean (channel unit; m/s² for accelerations).
    pub acc_rms_mps2: f64,
    /// Amplitude at the mesh frequency of the predicted channel.
    pub mesh_amplitude_mps2: f64,
}

/// The measured frame, reduced as the prediction is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct TwinMeasured {
    /// RMS about the mean.
    pub acc_rms_mps2: f64,
    /// Amplitude at the mesh frequency.
    pub mesh_amplitude_mps2: f64,
}

/// Measured against predicted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct TwinResidual {
    /// Measured − predicted mesh amplitude.
    pub mesh_amplitude_mps2: f64,
    /// 20 log10(measured RMS / predicted RMS) (dB); large values mean noise or damage the
    /// healthy model does not have.
    pub rms_ratio_db: f64,
}

/// `Diagnosis` (`schemas/Diagnosis.json`): one diagnosed window of one asset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct DiagnosisMessage {
    /// Always [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Asset id.
    pub asset: String,
    /// Window number of this asset, +1 per diagnosis.
    pub window_index: u64,
    /// Time of the window's first sample (ns).
    pub window_start_ns: u64,
    /// Time just after the window's last sample (ns): the time of the diagnosis.
    pub time_ns: u64,
    /// Sequence numbers of the first and last frame in the window.
    pub frame_sequences: [u64; 2],
    /// The diagnosed channel.
    pub channel: String,
    /// Operating point of the window (rpm from the tach, torque as the frames state it).
    pub operating_point: OperatingPoint,
    /// Pinion speed of the signature bank matched against (rpm), if one was.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bank_pinion_rpm: Option<f64>,
    /// The model-based layer is pending: no signature bank covers the window's operating point
    /// yet and one is being built in the background (the model-free indicators still ran).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub model_pending: bool,
    /// Where and how bad, from the signature match (absent without a bank).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub defect: Option<DefectEstimate>,
    /// A sensor fault seen in the window (`flat`, `noisy`, `missing`), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor_fault: Option<crate::alarm::SensorFault>,
    /// healthy / alert / danger / unknown.
    pub verdict: Verdict,
    /// Indicators, sidebands, broadband, Poincaré features and the feature vector (absent when
    /// the window could not be analysed: idle machine, flat sensor, front-end error).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub details: Option<Diagnosis>,
    /// Every monitored channel's own diagnosis, for a multi-channel asset (the primary,
    /// `channel` above, first); then `defect` and `verdict` above are the combination of the
    /// channels' estimates ([`crate::diagnostics::signatures::combine_estimates`]) and
    /// `details` is the primary's. Empty (and absent from the JSON) for one channel.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub channels: Vec<ChannelDiagnosis>,
    /// A drivetrain asset: the health indicator against its baseline (alert at 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub health_indicator: Option<f64>,
    /// A drivetrain asset: why this verdict.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verdict_reason: Option<String>,
    /// A drivetrain asset: the reference shaft's speed (rpm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_rpm: Option<f64>,
    /// A drivetrain asset: the suspect gear or bearing of an alarmed window (null otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suspect: Option<crate::diagnostics::drivetrain_baseline::Suspect>,
    /// A drivetrain asset: every shaft, stage, gear, bearing and envelope band of the window and
    /// the assessment with every component's HI ([`crate::twin::drivetrain_asset`]'s report,
    /// kept as JSON: its shape is the front end's report types).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drivetrain: Option<serde_json::Value>,
    /// The remaining useful life of the gear that fails first, from its severity history
    /// ([`crate::twin::prognostics`]); absent before any gear's first alert.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prognosis: Option<PrognosisMessage>,
    /// The node that produced this message (absent offline: replay and tests).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub node: Option<String>,
    /// That node's ownership epoch of the asset: 1 for its first owner, +1 at every handover, so
    /// a consumer drops output of a lower epoch than one it has seen (absent offline).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ownership_epoch: Option<u64>,
}

/// Whether a [`PrognosisMessage`] gives a date.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum PrognosisStatus {
    /// A remaining life with its 90 % interval.
    Estimate,
    /// The severity does not clearly grow: no date (`note` says why).
    Flat,
    /// Too few windows since the first alert to fit a trend.
    TooFewPoints,
    /// The severity is at or above the failure threshold.
    AtThreshold,
}

/// One component's remaining useful life ([`crate::diagnostics::prognosis`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct PrognosisMessage {
    /// The component: `pinion` or `wheel` of the twin stage, or a drivetrain asset's gear or
    /// bearing as its gearbox file names it (its indicator then is the HI).
    pub component: String,
    /// Whether there is a date.
    pub status: PrognosisStatus,
    /// The growth law with the most evidence (`linear`, `exponential`, `power_m<m>`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// Its share of the evidence (0–1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_weight: Option<f64>,
    /// Median remaining time to the failure threshold from `since_ns` (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rul_s: Option<f64>,
    /// 5 % quantile of the remaining time (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rul_low_s: Option<f64>,
    /// 95 % quantile of the remaining time (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rul_high_s: Option<f64>,
    /// The severity counted as failure (`--failure-severity`).
    pub failure_threshold: f64,
    /// The time the remaining life counts from: the diagnosis time of the window (ns).
    pub since_ns: u64,
    /// The predicted failure date, `since_ns` + `rul_s` (ns).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure_ns: Option<u64>,
    /// The component's first alert (ns): the trend is fitted from there on (and from earlier
    /// points above the defect level).
    pub alert_since_ns: u64,
    /// Points in the component's history.
    pub points: u64,
    /// The fitted curve of the best law, to draw: S(t) = floor + y⁻¹(a + c·(t − t_ref_s)), t in
    /// seconds of the frames' clock.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curve: Option<crate::diagnostics::prognosis::FittedCurve>,
    /// Why there is no date, in words.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// One channel's diagnosis of a window of a multi-channel asset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ChannelDiagnosis {
    /// The channel, e.g. `acc_wheel_y_mps2`.
    pub channel: String,
    /// The channel's own signature match (against the bank measured on this channel).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub defect: Option<DefectEstimate>,
    /// A sensor fault of this channel in the window, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor_fault: Option<crate::alarm::SensorFault>,
    /// The channel's verdict at the node's alarm limits.
    pub verdict: Verdict,
    /// Whether its estimate entered the combined one (no sensor fault, inside its bank).
    pub combined: bool,
    /// The channel's front-end diagnosis (absent when it could not be analysed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub details: Option<Diagnosis>,
}

/// `NodeStatus` (`schemas/NodeStatus.json`): what a late joiner or a supervisor needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct NodeStatus {
    /// Always [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Node name (the liveliness token's last chunk).
    pub node: String,
    /// geartwin version.
    pub software_version: String,
    /// Hash of the configuration the node runs with.
    pub config_hash: String,
    /// Wall-clock time of the status (ns since the Unix epoch).
    pub time_ns: u64,
    /// Seconds since the node started.
    pub uptime_s: f64,
    /// The assets (all, or the one asked for).
    pub assets: Vec<AssetStatus>,
    /// The recorder, when recording.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recorder: Option<RecorderStatus>,
    /// Node-wide counters: inputs for no asset and failures of the node itself.
    #[serde(default)]
    pub counters: NodeCounters,
    /// The node's share of the fleet.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fleet: Option<FleetStatus>,
}

/// Node-wide counters of a [`NodeStatus`]: what belongs to no asset pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct NodeCounters {
    /// Frames for an asset the node does not monitor, or on a malformed key.
    pub unknown_asset_frames: u64,
    /// Commands for an asset the node does not know.
    pub unknown_asset_commands: u64,
    /// Asset worker threads that could not be started (the asset is not registered; each
    /// failed attempt counts).
    pub worker_spawn_failures: u64,
    /// Node messages (status replies) not sent because they could not be serialised.
    pub serialize_failures: u64,
}

/// One asset in a [`NodeStatus`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct AssetStatus {
    /// Asset id.
    pub asset: String,
    /// Input counters.
    pub counters: AssetCounters,
    /// The latest diagnosis's time, verdict and defect (absent before the first).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub latest: Option<LatestDiagnosis>,
    /// Every alarm with its state.
    pub alarms: Vec<AlarmStatus>,
    /// Why the twin's latest prediction failed, while it fails (absent when it runs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prediction_error: Option<String>,
    /// The node that owns the asset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub node: Option<String>,
    /// Its ownership epoch of the asset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ownership_epoch: Option<u64>,
    /// A drivetrain asset's online commissioning (what `…/commission` answers); absent
    /// without one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub commission: Option<crate::diagnostics::commissioning::CommissionStatus>,
}

/// Counters of one asset's input, so that every frame is accounted for:
/// `received = accepted + rejected`; `lost_by_gap` counts sequence numbers that never came.
/// Frames dropped by the node (`dropped_overload`, `dropped_byte_budget`) are received and
/// rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct AssetCounters {
    /// Frames received on the vibration key.
    pub received: u64,
    /// Frames accepted into the pipeline.
    pub accepted: u64,
    /// Frames rejected (each logged with its reason).
    pub rejected: u64,
    /// Frames missing by sequence number.
    pub lost_by_gap: u64,
    /// Frames dropped because the asset's queue was full (the node fell behind).
    pub dropped_overload: u64,
    /// Frames dropped because the asset's queue held its byte budget.
    #[serde(default)]
    pub dropped_byte_budget: u64,
    /// Alarm commands dropped because the asset's queue was full (each logged as an error).
    #[serde(default)]
    pub dropped_commands: u64,
    /// Frames the twin could not predict (model or DAQ model error; no `TwinState` for them).
    #[serde(default)]
    pub prediction_failures: u64,
    /// Messages of this asset not published or recorded because they could not be serialised.
    #[serde(default)]
    pub serialize_failures: u64,
    /// Windows diagnosed.
    pub diagnosed: u64,
    /// Messages of this asset handed to the recorder.
    pub recorded: u64,
}

/// The latest diagnosis in brief.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct LatestDiagnosis {
    /// Its time (ns).
    pub time_ns: u64,
    /// Its verdict.
    pub verdict: Verdict,
    /// Its defect estimate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub defect: Option<DefectEstimate>,
}

/// One alarm's state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct AlarmStatus {
    /// `wheel`, `pinion` or `sensor`.
    pub location: Location,
    /// `alert` or `danger`.
    pub level: Level,
    /// The shown state.
    pub state: AlarmState,
}

/// The recorder in a [`NodeStatus`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct RecorderStatus {
    /// The file being written.
    pub file: String,
    /// Messages written since the start.
    pub written: u64,
    /// Messages that could not be written (disk full, I/O errors).
    pub dropped: u64,
    /// The latest write error, while it lasts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// Seconds to nanoseconds, rounded (negative times clamp to 0).
pub fn s_to_ns(t_s: f64) -> u64 {
    (t_s * 1e9).round().max(0.0) as u64
}

/// Nanoseconds to seconds.
pub fn ns_to_s(t_ns: u64) -> f64 {
    t_ns as f64 * 1e-9
}

/// The version of [`AssetState`] files and messages this build writes and reads (`crate::twin::retained`).
pub const STATE_VERSION: u32 = 1;

/// `AssetState` (`schemas/AssetState.json`): one asset's retained state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct AssetState {
    /// Always [`STATE_VERSION`].
    pub version: u32,
    /// Asset id.
    pub asset: String,
    /// The node that owned the asset when the state was taken.
    pub node: String,
    /// Its ownership epoch: 1 for the first owner, +1 at every handover.
    pub epoch: u64,
    /// Changes of the state since the asset was first seen: +1 at every alarm change, command
    /// and diagnosis, carried across handovers, so the newest copy wins wherever it is kept.
    pub revision: u64,
    /// Wall-clock time the state was taken (ns since the Unix epoch).
    pub saved_ns: u64,
    /// The owner gave the asset up (to a node that joined) after taking this state.
    #[serde(default)]
    pub released: bool,
    /// Windows diagnosed so far.
    pub window_index: u64,
    /// The latest diagnosis in brief.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub latest: Option<LatestDiagnosis>,
    /// Every alarm's retained state.
    pub alarms: Vec<crate::alarm::AlarmSnapshot>,
    /// A drivetrain asset's online commissioning: the bins it armed and those it is learning
    /// ([`crate::diagnostics::commissioning::Commissioning`]); absent without one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(
        test,
        schemars(with = "Option<serde_json::Map<String, serde_json::Value>>")
    )]
    pub commission: Option<crate::diagnostics::commissioning::Commissioning>,
    /// The latest prognosis ([`DiagnosisMessage::prognosis`]); absent before any alert.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prognosis: Option<PrognosisMessage>,
    /// Every component's severity history, by name, that the prognosis continues from.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub damage: std::collections::BTreeMap<String, crate::diagnostics::prognosis::DamageHistory>,
}

impl AssetState {
    /// Whether `self` is newer than `other`: more changes, or as many taken later. (Not the
    /// epoch: a node restarted alone with an old copy takes a new epoch of an old state.)
    pub fn is_newer_than(&self, other: &AssetState) -> bool {
        (self.revision, self.saved_ns) > (other.revision, other.saved_ns)
    }
}

/// One asset a node took in an [`OwnershipChange`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct GainedAsset {
    /// Asset id.
    pub asset: String,
    /// The node's ownership epoch of it.
    pub epoch: u64,
    /// The owner of the retained state it continues from (absent: a new asset, or no state
    /// was heard).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub previous_node: Option<String>,
}

/// `OwnershipChange` (`schemas/OwnershipChange.json`): what one node took and gave up after a
/// change of the fleet, published on `<prefix>/@node/<node>/ownership` and recorded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct OwnershipChange {
    /// Always [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The node.
    pub node: String,
    /// Wall-clock time (ns since the Unix epoch).
    pub time_ns: u64,
    /// Why: `start`, `member joined: <node>`, `member left: <node>`, `new asset: <asset>`.
    pub reason: String,
    /// The live members after the change, by name.
    pub members: Vec<String>,
    /// Assets taken.
    pub gained: Vec<GainedAsset>,
    /// Assets given up.
    pub lost: Vec<String>,
    /// Assets no member has room for (the fleet's capacity is exhausted).
    pub unowned: Vec<String>,
    /// Partly filled windows of the lost assets, discarded at the handover.
    pub windows_lost: u64,
}

/// A node's share of the fleet in a [`NodeStatus`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct FleetStatus {
    /// The most assets this node takes.
    pub capacity: usize,
    /// The live members it sees, by name, itself included.
    pub members: Vec<String>,
    /// Assets it owns.
    pub owned: usize,
    /// Assets known to the node (seen on the wire or retained).
    pub known_assets: usize,
    /// Assets no member has room for (at most the first 100 names).
    pub unowned: Vec<String>,
    /// How many assets are unowned.
    pub unowned_count: usize,
    /// New asset names refused because the node knows its maximum of names.
    pub refused_asset_names: u64,
    /// Frames for assets another node owns (ignored here).
    pub frames_for_other_owners: u64,
    /// Assets taken over since the start (after the first assignment).
    pub handovers_in: u64,
    /// Assets given up since the start.
    pub handovers_out: u64,
    /// Partly filled windows discarded at handovers since the start.
    pub windows_lost_in_handovers: u64,
}

/// `AssetView` (`schemas/AssetView.json`): what the operator board and Foxglove draw of one
/// diagnosed window of the primary channel, published on `<prefix>/<asset>/view` after its
/// Diagnosis (`crate::twin::view` computes it). Arrays are parallel, so a Foxglove Plot panel
/// draws `spectrum.measured` against `spectrum.frequency_hz`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct AssetView {
    /// Always [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Asset id.
    pub asset: String,
    /// The Diagnosis window it belongs to.
    pub window_index: u64,
    /// End of the window (stream time, ns).
    pub time_ns: u64,
    /// The channel drawn (the primary monitored channel).
    pub channel: String,
    /// Mesh frequency f_m = Z_pinion · f_pinion at the window's mean speed (Hz).
    pub mesh_frequency_hz: f64,
    /// Pinion shaft speed f_pinion (Hz).
    pub pinion_shaft_hz: f64,
    /// Wheel shaft speed f_wheel = f_m / Z_wheel (Hz).
    pub wheel_shaft_hz: f64,
    /// Measured and twin-predicted amplitude spectra around the mesh harmonics.
    pub spectrum: ViewSpectrum,
    /// The lines a reader looks for: the mesh harmonics and both gears' sideband families.
    pub lines: Vec<SpectrumLine>,
    /// Poincaré sections of the measured window and of the healthy twin's prediction.
    pub poincare: ViewPoincare,
    /// The node that produced it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub node: Option<String>,
    /// Its ownership epoch of the asset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ownership_epoch: Option<u64>,
}

/// Amplitude spectra on one frequency axis (peak-hold decimated: each point is the largest bin
/// of its span, so no line is lost).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ViewSpectrum {
    /// Frequency of each point (Hz).
    pub frequency_hz: Vec<f64>,
    /// Measured peak amplitude (channel unit, m/s² for the accelerometers).
    pub measured: Vec<f64>,
    /// The healthy twin's predicted amplitude over the same span; empty when the twin did not
    /// run (idle, no operating point).
    pub predicted: Vec<f64>,
    /// 20·log10((measured + n)/(predicted + n)) (dB), n the median measured amplitude (the
    /// noise floor); empty with `predicted`.
    pub residual_db: Vec<f64>,
}

/// One line of the spectrum to mark.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct SpectrumLine {
    /// `mesh` for a mesh harmonic, else the gear whose shaft modulates it.
    pub family: LineFamily,
    /// Mesh harmonic h (1, 2, 3, …).
    pub harmonic: u32,
    /// Sideband order k (0 for the harmonic itself): f = h·f_m + k·f_shaft.
    pub order: i32,
    /// Its frequency (Hz).
    pub frequency_hz: f64,
}

/// Which family a [`SpectrumLine`] belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum LineFamily {
    /// A mesh harmonic h·f_m.
    Mesh,
    /// A sideband at the pinion shaft speed.
    Pinion,
    /// A sideband at the wheel shaft speed.
    Wheel,
}

/// Poincaré sections: points (x(t_k), x(t_k + T_m/4)) at t_k = k·T (T the mesh period, or the
/// wheel revolution for the forcing section), sampled in time at the window's mean speed.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ViewPoincare {
    /// Measured, once per mesh period.
    pub mesh: SectionPoints,
    /// Measured, once per wheel revolution.
    pub forcing: SectionPoints,
    /// The healthy twin, once per mesh period.
    pub healthy_mesh: SectionPoints,
    /// The healthy twin, once per wheel revolution.
    pub healthy_forcing: SectionPoints,
}

/// Points of a section as two parallel arrays (channel unit).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct SectionPoints {
    /// x(t_k).
    pub x: Vec<f64>,
    /// x(t_k + T_m/4).
    pub y: Vec<f64>,
}
