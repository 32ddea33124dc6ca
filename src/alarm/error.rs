//! Typed errors of the alarm layer. An invalid command changes nothing (IEC 62682 §11: the alarm
//! system rejects operator actions that do not apply to the alarm's state).

use thiserror::Error;

use super::types::{AlarmState, Level, Location};

/// Everything an alarm command or configuration can get wrong.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AlarmError {
    /// No such alarm (unknown asset, or a level the location does not have).
    #[error("unknown alarm {asset}/{location}/{level}")]
    UnknownAlarm {
        /// Asset of the command.
        asset: String,
        /// Location of the command.
        location: Location,
        /// Level of the command.
        level: Level,
    },
    /// Acknowledge of an alarm that has nothing to acknowledge (normal or already acknowledged).
    #[error("nothing to acknowledge: the alarm is {state}")]
    NotAcknowledgeable {
        /// State of the alarm.
        state: AlarmState,
    },
    /// The action does not apply while the alarm is shelved, suppressed or out of service.
    #[error("cannot {action} while the alarm is {state}")]
    NotAvailable {
        /// The refused action.
        action: &'static str,
        /// State of the alarm.
        state: AlarmState,
    },
    /// A timed shelve longer than the maximum shelve time (OPC UA Part 9 `MaxTimeShelved`).
    #[error("shelve of {requested_s} s exceeds the maximum shelve time of {max_s} s")]
    ShelveTooLong {
        /// Requested duration (s).
        requested_s: u64,
        /// Configured maximum (s).
        max_s: u64,
    },
    /// A timed shelve of zero seconds.
    #[error("a timed shelve needs a positive duration")]
    InvalidShelveDuration,
    /// A retained alarm state that cannot be restored.
    #[error("retained state of alarm {location}/{level}: {reason}")]
    InvalidSnapshot {
        /// Location of the alarm.
        location: Location,
        /// Level of the alarm.
        level: Level,
        /// What is wrong with it.
        reason: String,
    },
    /// Unshelve of an alarm that is not shelved.
    #[error("the alarm is not shelved")]
    NotShelved,
    /// Return to service of an alarm that is in service.
    #[error("the alarm is in service")]
    NotOutOfService,
    /// An inconsistent configuration.
    #[error("invalid alarm configuration: {0}")]
    Config(String),
}
