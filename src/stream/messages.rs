//! Message types, one per schema file in `schemas/`.

use serde::{Deserialize, Serialize};

/// The JSON Schema of [`VibrationFrame`], as written to MCAP and Zenoh encodings.
pub const VIBRATION_FRAME_SCHEMA: &str = include_str!("../../schemas/VibrationFrame.json");
/// Its schema name.
pub const VIBRATION_FRAME_NAME: &str = "VibrationFrame";

/// One block of samples of one asset (`schemas/VibrationFrame.json`, version 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VibrationFrame {
    /// Always 1.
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
    /// Tachometer pulses inside the frame.
    pub tach: FrameTach,
    /// Speed and torque when the source knows them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub operating_point: Option<OperatingPoint>,
}

/// One channel of a frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameChannel {
    /// Name, e.g. `acc_pinion_x_mps2`.
    pub name: String,
    /// Unit, e.g. `m/s^2`.
    pub unit: String,
    /// Samples.
    pub samples: Vec<f64>,
}

/// Once-per-revolution pulses of both shafts (ns).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameTach {
    /// Pinion shaft.
    pub pinion_pulse_times_ns: Vec<u64>,
    /// Wheel shaft.
    pub wheel_pulse_times_ns: Vec<u64>,
}

/// The operating point of a frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatingPoint {
    /// Pinion speed (rpm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pinion_rpm: Option<f64>,
    /// Pinion torque (N·m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pinion_torque_nm: Option<f64>,
}

/// Seconds to nanoseconds, rounded (negative times clamp to 0).
pub fn s_to_ns(t_s: f64) -> u64 {
    (t_s * 1e9).round().max(0.0) as u64
}

/// Nanoseconds to seconds.
pub fn ns_to_s(t_ns: u64) -> f64 {
    t_ns as f64 * 1e-9
}
