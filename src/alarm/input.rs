//! What the caller feeds the alarms with, once per diagnosed record, and the evidence that goes
//! into every event (IEC 62682 §12: an alarm record says what caused it).

use serde::{Deserialize, Serialize};

use crate::diagnostics::signatures::DefectEstimate;
use crate::model::config::DefectGear;

/// Why the sensor cannot be trusted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum SensorFault {
    /// Flat (stuck) signal.
    Flat,
    /// Noise far above the baseline's broadband level.
    Noisy,
    /// Missing samples or frames.
    Missing,
}

impl SensorFault {
    /// The wire word.
    pub fn as_str(self) -> &'static str {
        match self {
            SensorFault::Flat => "flat",
            SensorFault::Noisy => "noisy",
            SensorFault::Missing => "missing",
        }
    }
}

/// The machine's operating state as the alarms see it (suppression by design, ISA-18.2 §11).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Operating {
    /// Running inside the operating (speed, load) bins: every alarm evaluates.
    #[default]
    Running,
    /// Stopped or idling: every alarm, the sensor alarm included, is suppressed.
    Idle,
    /// Running outside every baseline or signature bin: the damage alarms are suppressed.
    OutOfBins,
    /// Running in an operating bin still learned online (commissioning): the damage alarms
    /// are suppressed.
    Commissioning,
}

/// The evidence of an event: what the alarm was fed when it changed.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(default)]
pub struct Evidence {
    /// Features of the record (indicators, sidebands, Poincaré features).
    pub features: serde_json::Value,
    /// The signature match (the [`DefectEstimate`] or any summary of it).
    #[serde(rename = "match")]
    pub signature_match: serde_json::Value,
    /// Hash of the configuration the node runs with.
    pub config_hash: String,
    /// Software version of the node.
    pub software_version: String,
}

/// One record's inputs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AlarmInput {
    /// Time of the record (ns); the alarms keep no clock of their own.
    pub time_ns: u64,
    /// Wheel scalar (severity S or normalised HI); `None`: no estimate, the wheel alarms hold.
    pub wheel: Option<f64>,
    /// Pinion scalar; `None`: no estimate, the pinion alarms hold.
    pub pinion: Option<f64>,
    /// A drivetrain's components and their health indicators; a component left out holds.
    pub components: Vec<(String, f64)>,
    /// A sensor fault in this record. It raises the sensor alarm (after its persistence) and
    /// suppresses the damage alarms at once, for this record (unless
    /// `damage_from_healthy_channels`).
    pub sensor_fault: Option<SensorFault>,
    /// The wheel and pinion scalars come from channels without a sensor fault: a
    /// multi-channel asset where only some sensors are at fault. The fault still raises the
    /// sensor alarm, but does not suppress the damage alarms, which the healthy channels feed.
    pub damage_from_healthy_channels: bool,
    /// Operating state.
    pub operating: Operating,
    /// Evidence carried into any event of this record.
    pub evidence: Evidence,
}

impl AlarmInput {
    /// The inputs of a model-based estimate: its severity on its location, 0 on the other, the
    /// estimate itself as the match evidence.
    pub fn from_defect(time_ns: u64, estimate: &DefectEstimate) -> Self {
        let (wheel, pinion) = match estimate.location {
            DefectGear::None => (0.0, 0.0),
            DefectGear::Wheel => (estimate.severity, 0.0),
            DefectGear::Pinion => (0.0, estimate.severity),
        };
        Self {
            time_ns,
            wheel: Some(wheel),
            pinion: Some(pinion),
            evidence: Evidence {
                signature_match: serde_json::to_value(estimate).unwrap_or_default(),
                ..Evidence::default()
            },
            ..Self::default()
        }
    }
}
