//! `AlarmCommand`: operator actions received on `geartwin/<asset>/alarm/ack` (ISA-18.2 §5:
//! acknowledge, shelve, unshelve, remove from service, return to service; OPC UA Part 9
//! `Acknowledge`, `OneShotShelve`, `TimedShelve`, `Unshelve`, `RemoveFromService`,
//! `PlaceInService`).

use serde::{Deserialize, Serialize};

use super::types::{Level, Location};

/// How long a shelve lasts (both capped at the maximum shelve time).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ShelveRequest {
    /// Until the condition next returns to normal (or the maximum shelve time).
    OneShot,
    /// For this long.
    Timed {
        /// Duration (s), 1 … `max_shelve_s`.
        duration_s: u64,
    },
}

/// The action of a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(tag = "action", rename_all = "snake_case")]
pub enum CommandAction {
    /// Acknowledge an unacknowledged or returned-unacknowledged alarm.
    Acknowledge,
    /// Shelve an alarm in service.
    Shelve {
        /// One-shot or timed.
        shelve: ShelveRequest,
    },
    /// End a shelve.
    Unshelve,
    /// Take the alarm out of service.
    RemoveFromService,
    /// Put it back in service.
    ReturnToService,
}

impl CommandAction {
    /// The wire word of the action.
    pub fn as_str(self) -> &'static str {
        match self {
            CommandAction::Acknowledge => "acknowledge",
            CommandAction::Shelve { .. } => "shelve",
            CommandAction::Unshelve => "unshelve",
            CommandAction::RemoveFromService => "remove_from_service",
            CommandAction::ReturnToService => "return_to_service",
        }
    }
}

/// One operator command for one alarm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct AlarmCommand {
    /// Asset.
    pub asset: String,
    /// Location of the alarm.
    pub location: Location,
    /// Level of the alarm.
    pub level: Level,
    /// Who sends it.
    pub user: String,
    /// What to do.
    #[serde(flatten)]
    pub action: CommandAction,
    /// Free-text operator comment (OPC UA Part 9 `Comment`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub comment: Option<String>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_parse_from_json() {
        let json = r#"{"asset":"wt01","location":"pinion","level":"danger","user":"ana",
            "action":"shelve","shelve":{"kind":"timed","duration_s":600}}"#;
        let cmd: AlarmCommand = serde_json::from_str(json).expect("parse");
        assert_eq!(
            cmd.action,
            CommandAction::Shelve {
                shelve: ShelveRequest::Timed { duration_s: 600 }
            }
        );
        let ack = r#"{"asset":"wt01","location":"wheel","level":"alert","user":"bo","action":"acknowledge"}"#;
        let cmd: AlarmCommand = serde_json::from_str(ack).expect("parse");
        assert_eq!(cmd.action, CommandAction::Acknowledge);
        let back: AlarmCommand =
            serde_json::from_str(&serde_json::to_string(&cmd).expect("ser")).expect("parse");
        assert_eq!(back, cmd);
    }
}
