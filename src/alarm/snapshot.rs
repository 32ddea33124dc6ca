//! An alarm's whole state as data, so that it survives a restart and moves with its asset to
//! another node (issue 12; ISA-18.2 §11 and OPC UA Part 9 treat alarm state as retained).
//!
//! A snapshot holds what the configuration does not: the own state, the covers (a shelve with
//! its expiry), the latest value and the level detector's window and off-delay timer. Restored
//! under the current configuration, an alarm continues as if it had never stopped: it is not
//! raised a second time, an acknowledgement or shelve stays, a timed shelve ends when it would
//! have.

use serde::{Deserialize, Serialize};

use super::error::AlarmError;
use super::types::{AlarmKey, AlarmState, Level, Location};

/// A timed or one-shot shelve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ShelveSnapshot {
    /// Ends when the condition clears (one-shot), else at `until_ns`.
    pub one_shot: bool,
    /// Expiry (ns, the stream clock; the maximum shelve time for a one-shot shelve).
    pub until_ns: u64,
}

/// One alarm's retained state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct AlarmSnapshot {
    /// `wheel`, `pinion` or `sensor`.
    pub location: Location,
    /// `alert` or `danger`.
    pub level: Level,
    /// The own (active × acknowledged) state: `normal`, `unacknowledged`, `acknowledged` or
    /// `returned_unacknowledged`.
    pub own: AlarmState,
    /// The shelve, if shelved.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shelve: Option<ShelveSnapshot>,
    /// Suppressed by design at the latest record.
    pub suppressed: bool,
    /// Removed from service.
    pub out_of_service: bool,
    /// The latest evaluated value.
    pub severity: f64,
    /// The condition is active (the level detector's state).
    pub active: bool,
    /// The detector's k-of-n window, oldest first (true: at or above the set limit).
    pub window: Vec<bool>,
    /// When the value went below the clear limit, while the off-delay runs (ns).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clear_since_ns: Option<u64>,
}

impl AlarmSnapshot {
    /// The alarm it is of.
    pub fn key(&self) -> AlarmKey {
        AlarmKey::new(self.location.clone(), self.level)
    }

    /// Refuses a snapshot whose own state is a cover word.
    pub fn check(&self) -> Result<(), AlarmError> {
        match self.own {
            AlarmState::Normal
            | AlarmState::Unacknowledged
            | AlarmState::Acknowledged
            | AlarmState::ReturnedUnacknowledged => Ok(()),
            other => Err(AlarmError::InvalidSnapshot {
                location: self.location.clone(),
                level: self.level,
                reason: format!(
                    "own state `{other}` is a cover, not one of normal, unacknowledged, acknowledged, returned_unacknowledged"
                ),
            }),
        }
    }
}
