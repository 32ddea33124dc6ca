//! `foxglove.Log` messages (`schemas/foxglove.Log.json`, Foxglove's published JSON schema), so
//! alarm events and node notices show in Foxglove's log panel.

use serde::Serialize;

use crate::alarm::{AlarmEvent, AlarmState, Level};

/// `foxglove.LogLevel`: the numbers Foxglove's schema gives each level.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum LogLevel {
    /// 0.
    Unknown = 0,
    /// 1.
    Debug = 1,
    /// 2.
    Info = 2,
    /// 3.
    Warning = 3,
    /// 4.
    Error = 4,
    /// 5.
    Fatal = 5,
}

impl LogLevel {
    /// The schema's number for this level.
    pub fn number(self) -> u8 {
        self as u8
    }

    /// The schema's title for this level (`UNKNOWN`, `DEBUG`, `INFO`, `WARNING`, `ERROR`, `FATAL`).
    pub fn title(self) -> &'static str {
        match self {
            LogLevel::Unknown => "UNKNOWN",
            LogLevel::Debug => "DEBUG",
            LogLevel::Info => "INFO",
            LogLevel::Warning => "WARNING",
            LogLevel::Error => "ERROR",
            LogLevel::Fatal => "FATAL",
        }
    }
}

/// `foxglove.Log`'s `timestamp` (crate-visible so the schema test can derive its shape).
#[derive(Serialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub(crate) struct Time {
    sec: u64,
    nsec: u32,
}

/// One `foxglove.Log` message as written (crate-visible so the schema test can derive its shape).
#[derive(Serialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub(crate) struct Log<'a> {
    timestamp: Time,
    level: u8,
    message: &'a str,
    name: &'a str,
    file: &'a str,
    line: u32,
}

/// One `foxglove.Log` message as JSON: `time_ns` becomes `{sec, nsec}`; `file` is empty and
/// `line` 0 (the messages come from the node, not from a source line).
pub fn log_json(level: LogLevel, name: &str, message: &str, time_ns: u64) -> Vec<u8> {
    let log = Log {
        timestamp: Time {
            sec: time_ns / 1_000_000_000,
            nsec: (time_ns % 1_000_000_000) as u32,
        },
        level: level.number(),
        message,
        name,
        file: "",
        line: 0,
    };
    // A struct of integers and strings always serialises.
    serde_json::to_vec(&log).unwrap_or_default()
}

/// The log level of an alarm event: `WARNING` when an alert (or the sensor alarm) annunciates
/// (`unacknowledged`), `ERROR` when a danger alarm does, `INFO` for everything else (returns to
/// normal, acknowledgements, shelving, suppression, removal from service).
pub fn alarm_level(event: &AlarmEvent) -> LogLevel {
    match (event.state, event.level) {
        (AlarmState::Unacknowledged, Level::Alert) => LogLevel::Warning,
        (AlarmState::Unacknowledged, Level::Danger) => LogLevel::Error,
        _ => LogLevel::Info,
    }
}

/// The one readable line of an alarm event, e.g.
/// `wt07-hss wheel/danger: normal → unacknowledged, severity 0.520 (limit 0.400): k-of-n 3/5 at or above 0.40`.
pub fn alarm_line(event: &AlarmEvent) -> String {
    let mut line = format!(
        "{} {}/{}: {} → {}, severity {:.3} (limit {:.3})",
        event.asset,
        event.location,
        event.level,
        event.previous_state,
        event.state,
        event.severity,
        event.set_limit
    );
    let reason = event.reason.trim();
    if !reason.is_empty() {
        line.push_str(": ");
        line.push_str(reason);
    }
    if event.chattering {
        line.push_str(" [chattering]");
    }
    if event.flood {
        line.push_str(" [flood]");
    }
    // One line, whatever the reason holds.
    line.replace(['\n', '\r'], " ")
}

/// An alarm event as a `foxglove.Log` message: the line of [`alarm_line`] at the level of
/// [`alarm_level`], named after the asset, at the event's time.
pub fn alarm_log(event: &AlarmEvent) -> Vec<u8> {
    log_json(
        alarm_level(event),
        &event.asset,
        &alarm_line(event),
        event.time_ns,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::alarm::{Evidence, Location};
    use crate::stream::schemas::FOXGLOVE_LOG;

    fn event(level: Level, previous: AlarmState, state: AlarmState) -> AlarmEvent {
        AlarmEvent {
            asset: "wt07-hss".into(),
            location: Location::Wheel,
            component_kind: None,
            level,
            state,
            previous_state: previous,
            severity: 0.52,
            set_limit: 0.4,
            time_ns: 12_345_678_901,
            reason: "k-of-n 3/5 at or above 0.40".into(),
            user: None,
            evidence: Evidence::default(),
            chattering: false,
            flood: false,
            node: None,
            ownership_epoch: None,
        }
    }

    fn validator() -> jsonschema::Validator {
        let schema: serde_json::Value =
            serde_json::from_str(FOXGLOVE_LOG.json).expect("the schema is JSON");
        jsonschema::validator_for(&schema).expect("the schema compiles")
    }

    #[test]
    fn the_schema_is_foxgloves() {
        let schema: serde_json::Value = serde_json::from_str(FOXGLOVE_LOG.json).unwrap();
        assert_eq!(FOXGLOVE_LOG.name, "foxglove.Log");
        assert_eq!(schema["title"], "foxglove.Log");
        assert_eq!(schema["properties"]["level"]["title"], "foxglove.LogLevel");
        let levels: Vec<(String, u64)> = schema["properties"]["level"]["oneOf"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| {
                (
                    l["title"].as_str().unwrap().to_string(),
                    l["const"].as_u64().unwrap(),
                )
            })
            .collect();
        let ours: Vec<(String, u64)> = [
            LogLevel::Unknown,
            LogLevel::Debug,
            LogLevel::Info,
            LogLevel::Warning,
            LogLevel::Error,
            LogLevel::Fatal,
        ]
        .iter()
        .map(|l| (l.title().to_string(), u64::from(l.number())))
        .collect();
        assert_eq!(levels, ours);
        for field in ["timestamp", "level", "message", "name", "file", "line"] {
            assert!(schema["properties"].get(field).is_some(), "{field}");
        }
    }

    #[test]
    fn log_messages_validate_against_the_schema() {
        let v = validator();
        for (level, t) in [
            (LogLevel::Unknown, 0),
            (LogLevel::Info, 1_999_999_999),
            (LogLevel::Fatal, u64::MAX),
        ] {
            let json: serde_json::Value =
                serde_json::from_slice(&log_json(level, "node \"a\"", "line\nbreak", t)).unwrap();
            assert!(v.is_valid(&json), "{json}");
            assert_eq!(json["level"], level.number());
            assert_eq!(json["timestamp"]["sec"], t / 1_000_000_000);
            assert_eq!(json["timestamp"]["nsec"], t % 1_000_000_000);
        }
        // The validator does reject what Foxglove would not read.
        let bad = serde_json::json!({"timestamp": {"sec": 1, "nsec": 1_000_000_000}, "level": 6});
        assert!(!v.is_valid(&bad));
    }

    #[test]
    fn alarm_events_become_one_line_at_their_level() {
        use AlarmState::*;
        let v = validator();
        let cases = [
            (Level::Alert, Normal, Unacknowledged, LogLevel::Warning),
            (Level::Danger, Normal, Unacknowledged, LogLevel::Error),
            (Level::Danger, Unacknowledged, Acknowledged, LogLevel::Info),
            (Level::Alert, Acknowledged, Normal, LogLevel::Info),
            (
                Level::Alert,
                Unacknowledged,
                ReturnedUnacknowledged,
                LogLevel::Info,
            ),
            (Level::Danger, Normal, Shelved, LogLevel::Info),
        ];
        for (level, previous, state, expected) in cases {
            let mut e = event(level, previous, state);
            e.reason = "two\nlines".into();
            e.flood = true;
            let json: serde_json::Value = serde_json::from_slice(&alarm_log(&e)).unwrap();
            assert!(v.is_valid(&json), "{json}");
            assert_eq!(json["level"], expected.number(), "{level:?} {state:?}");
            assert_eq!(json["name"], "wt07-hss");
            assert_eq!(json["timestamp"]["sec"], 12);
            assert_eq!(json["timestamp"]["nsec"], 345_678_901);
            let message = json["message"].as_str().unwrap();
            assert!(!message.contains('\n'), "{message}");
            assert!(message.contains(&format!("wheel/{level}")), "{message}");
            assert!(
                message.contains(&format!("{previous} → {state}")),
                "{message}"
            );
            assert!(message.ends_with("two lines [flood]"), "{message}");
        }
        let line = alarm_line(&event(Level::Danger, Normal, Unacknowledged));
        assert_eq!(
            line,
            "wt07-hss wheel/danger: normal → unacknowledged, severity 0.520 (limit 0.400): \
             k-of-n 3/5 at or above 0.40"
        );
    }
}
