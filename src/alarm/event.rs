//! `AlarmEvent`: one per state change (ISA-18.2 §16.4 alarm journal; OPC UA Part 9 condition
//! events), published on `geartwin/<asset>/alarm` and written to MCAP.

use serde::{Deserialize, Serialize};

use super::input::Evidence;
use super::types::{AlarmState, ComponentKind, Level, Location};

/// One alarm state change.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct AlarmEvent {
    /// Asset (turbine) name.
    pub asset: String,
    /// `wheel`, `pinion`, `sensor`, or a drivetrain component's name.
    pub location: Location,
    /// A drivetrain component's kind (`gear`, `bearing`); absent for the twin's and the sensor
    /// alarms.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub component_kind: Option<ComponentKind>,
    /// `alert` or `danger`.
    pub level: Level,
    /// The state after the change.
    pub state: AlarmState,
    /// The state before the change.
    pub previous_state: AlarmState,
    /// The latest evaluated value (severity S, normalised HI, or 1/0 for the sensor fault flag).
    pub severity: f64,
    /// The alarm's set limit.
    pub set_limit: f64,
    /// Time of the change (ns): the record's time or the command's.
    pub time_ns: u64,
    /// What caused the change, e.g. `k-of-n 3/5 at or above 0.40`, `acknowledged by ana`.
    pub reason: String,
    /// Operator of a command, if a command caused the change.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub user: Option<String>,
    /// The evidence of the latest record.
    pub evidence: Evidence,
    /// This alarm chatters (alarm quality at the time of the event).
    pub chattering: bool,
    /// The node floods (alarm quality at the time of the event).
    pub flood: bool,
    /// The node that produced this message (absent offline: replay and tests).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub node: Option<String>,
    /// That node's ownership epoch of the asset: 1 for its first owner, +1 at every handover, so
    /// a consumer drops output of a lower epoch than one it has seen (absent offline).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ownership_epoch: Option<u64>,
}
