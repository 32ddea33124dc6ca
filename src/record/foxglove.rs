//! TEMPORARY stand-in (replaced by the record branch): foxglove.Log messages.
use crate::alarm::AlarmEvent;

/// Foxglove log levels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogLevel {
    /// 2.
    Info,
    /// 3.
    Warning,
    /// 4.
    Error,
}

/// A foxglove.Log JSON message.
pub fn log_json(level: LogLevel, name: &str, message: &str, time_ns: u64) -> Vec<u8> {
    let level = match level {
        LogLevel::Info => 2,
        LogLevel::Warning => 3,
        LogLevel::Error => 4,
    };
    serde_json::to_vec(&serde_json::json!({
        "timestamp": {"sec": time_ns / 1_000_000_000, "nsec": time_ns % 1_000_000_000},
        "level": level, "message": message, "name": name, "file": "", "line": 0
    }))
    .unwrap_or_default()
}

/// An alarm event as a log line.
pub fn alarm_log(event: &AlarmEvent) -> Vec<u8> {
    log_json(
        LogLevel::Warning,
        &event.asset,
        &format!("{}/{} {:?} -> {:?}", event.location, event.level, event.previous_state, event.state),
        event.time_ns,
    )
}
