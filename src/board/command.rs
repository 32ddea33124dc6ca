//! A browser's acknowledge, shelve or unshelve, checked and turned into the
//! [`AlarmCommand`] that `…/alarm/ack` takes (the same message an operator console sends).

use serde::{Deserialize, Serialize};

use super::auth::{Principal, Role};
use crate::alarm::{AlarmCommand, CommandAction, Level, Location, ShelveRequest};
use crate::stream::keys;

/// The longest reason or name taken.
pub const MAX_TEXT_CHARS: usize = 500;
/// The name a command of the anonymous desk carries when none is typed.
pub const ANONYMOUS_USER: &str = "board";

/// What the board's buttons can do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoardAction {
    /// Acknowledge.
    Acknowledge,
    /// Shelve for `shelve_s` with a reason.
    Shelve,
    /// End a shelve.
    Unshelve,
}

/// The body of `POST /api/command`.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandRequest {
    /// Asset.
    pub asset: String,
    /// Wheel, pinion or sensor.
    pub location: Location,
    /// Alert or danger.
    pub level: Level,
    /// What to do.
    pub action: BoardAction,
    /// Shelve time (s), required to shelve.
    #[serde(default)]
    pub shelve_s: Option<u64>,
    /// The operator's reason, required to shelve.
    #[serde(default)]
    pub reason: Option<String>,
    /// The operator's name, taken only on a board without users (else it is the signed-in
    /// user's).
    #[serde(default)]
    pub user: Option<String>,
}

/// Why a command is refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CommandError {
    /// The role may not act.
    #[error("a {} may not {}: operators only", role.as_str(), action)]
    Forbidden {
        /// Its role.
        role: Role,
        /// The action.
        action: &'static str,
    },
    /// A field is wrong.
    #[error("`{field}`: {reason}")]
    Invalid {
        /// The field.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
}

impl BoardAction {
    /// The wire word.
    pub fn as_str(self) -> &'static str {
        match self {
            BoardAction::Acknowledge => "acknowledge",
            BoardAction::Shelve => "shelve",
            BoardAction::Unshelve => "unshelve",
        }
    }
}

/// The command `who` sends with `request`, shelves capped at `max_shelve_s`.
pub fn to_command(
    request: &CommandRequest,
    who: &Principal,
    max_shelve_s: u64,
) -> Result<AlarmCommand, CommandError> {
    if who.role < Role::Operator {
        return Err(CommandError::Forbidden {
            role: who.role,
            action: request.action.as_str(),
        });
    }
    let invalid = |field: &'static str, reason: String| CommandError::Invalid { field, reason };
    if !keys::is_valid_asset(&request.asset) {
        return Err(invalid(
            "asset",
            format!("`{}` is not an asset id", request.asset),
        ));
    }
    let reason = request
        .reason
        .as_deref()
        .map(str::trim)
        .filter(|r| !r.is_empty())
        .map(str::to_string);
    if let Some(r) = &reason {
        check_text("reason", r)?;
    }
    let action = match request.action {
        BoardAction::Acknowledge => CommandAction::Acknowledge,
        BoardAction::Unshelve => CommandAction::Unshelve,
        BoardAction::Shelve => {
            let duration_s = request
                .shelve_s
                .ok_or_else(|| invalid("shelve_s", "a shelve needs its time (s)".into()))?;
            if !(1..=max_shelve_s).contains(&duration_s) {
                return Err(invalid(
                    "shelve_s",
                    format!("{duration_s} s: between 1 and {max_shelve_s} s"),
                ));
            }
            if reason.is_none() {
                return Err(invalid("reason", "a shelve needs a reason".into()));
            }
            CommandAction::Shelve {
                shelve: ShelveRequest::Timed { duration_s },
            }
        }
    };
    let user = match &who.name {
        Some(name) => name.clone(),
        None => {
            let typed = request.user.as_deref().map(str::trim).unwrap_or_default();
            if typed.is_empty() {
                ANONYMOUS_USER.to_string()
            } else {
                check_text("user", typed)?;
                typed.to_string()
            }
        }
    };
    Ok(AlarmCommand {
        asset: request.asset.clone(),
        location: request.location.clone(),
        level: request.level,
        user,
        action,
        comment: reason,
    })
}

fn check_text(field: &'static str, text: &str) -> Result<(), CommandError> {
    if text.chars().count() > MAX_TEXT_CHARS {
        return Err(CommandError::Invalid {
            field,
            reason: format!("at most {MAX_TEXT_CHARS} characters"),
        });
    }
    if text.chars().any(char::is_control) {
        return Err(CommandError::Invalid {
            field,
            reason: "no control characters".into(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(action: BoardAction) -> CommandRequest {
        CommandRequest {
            asset: "wt07-hss".into(),
            location: Location::Pinion,
            level: Level::Alert,
            action,
            shelve_s: None,
            reason: None,
            user: None,
        }
    }

    fn operator() -> Principal {
        Principal {
            name: Some("anna".into()),
            role: Role::Operator,
        }
    }

    #[test]
    fn an_operator_acknowledges_under_her_own_name() {
        let mut r = request(BoardAction::Acknowledge);
        r.user = Some("somebody else".into());
        let c = to_command(&r, &operator(), 3600).expect("allowed");
        assert_eq!(c.user, "anna");
        assert_eq!(c.action, CommandAction::Acknowledge);
        assert_eq!((&c.location, c.level), (&Location::Pinion, Level::Alert));
        // The same JSON an operator console puts on …/alarm/ack.
        let wire = serde_json::to_value(&c).expect("json");
        assert_eq!(wire["action"], "acknowledge");
        assert_eq!(wire["user"], "anna");
    }

    #[test]
    fn a_viewer_cannot_act() {
        let viewer = Principal {
            name: Some("v".into()),
            role: Role::Viewer,
        };
        for a in [
            BoardAction::Acknowledge,
            BoardAction::Shelve,
            BoardAction::Unshelve,
        ] {
            assert!(matches!(
                to_command(&request(a), &viewer, 3600),
                Err(CommandError::Forbidden { .. })
            ));
        }
    }

    #[test]
    fn a_shelve_needs_a_time_within_the_maximum_and_a_reason() {
        let mut r = request(BoardAction::Shelve);
        let field = |r: &CommandRequest| match to_command(r, &operator(), 3600) {
            Err(CommandError::Invalid { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(field(&r), "shelve_s");
        r.shelve_s = Some(7200);
        assert_eq!(field(&r), "shelve_s");
        r.shelve_s = Some(600);
        assert_eq!(field(&r), "reason");
        r.reason = Some("  ".into());
        assert_eq!(field(&r), "reason");
        r.reason = Some("gearbox inspection booked".into());
        let c = to_command(&r, &operator(), 3600).expect("allowed");
        assert_eq!(
            c.action,
            CommandAction::Shelve {
                shelve: ShelveRequest::Timed { duration_s: 600 }
            }
        );
        assert_eq!(c.comment.as_deref(), Some("gearbox inspection booked"));
        r.reason = Some("x".repeat(MAX_TEXT_CHARS + 1));
        assert_eq!(field(&r), "reason");
    }

    #[test]
    fn the_anonymous_desk_takes_the_typed_name_and_checks_the_asset() {
        let desk = Principal {
            name: None,
            role: Role::Operator,
        };
        let mut r = request(BoardAction::Acknowledge);
        assert_eq!(
            to_command(&r, &desk, 3600).expect("ok").user,
            ANONYMOUS_USER
        );
        r.user = Some("Ben (night shift)".into());
        assert_eq!(
            to_command(&r, &desk, 3600).expect("ok").user,
            "Ben (night shift)"
        );
        r.user = Some("a\nb".into());
        assert!(to_command(&r, &desk, 3600).is_err());
        r.user = None;
        r.asset = "wt07/../x".into();
        assert!(matches!(
            to_command(&r, &desk, 3600),
            Err(CommandError::Invalid { field: "asset", .. })
        ));
    }
}
