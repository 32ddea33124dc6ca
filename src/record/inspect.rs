//! What `geartwin inspect` shows of a recording: channels, counts, time range, metadata, whether
//! the file was finished, the alarm timeline and what could not be read.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::error::RecordError;
use super::reader::scan_recording;
use crate::alarm::AlarmEvent;
use crate::stream::schemas::ALARM_EVENT;

/// One channel.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ChannelLine {
    /// Topic.
    pub topic: String,
    /// Schema name (empty for none).
    pub schema: String,
    /// Messages read on it.
    pub messages: u64,
}

/// One alarm state change of the timeline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AlarmLine {
    /// Event time (ns).
    pub time_ns: u64,
    /// Asset.
    pub asset: String,
    /// `wheel`, `pinion` or `sensor`.
    pub location: String,
    /// `alert` or `danger`.
    pub level: String,
    /// State before.
    pub previous_state: String,
    /// State after.
    pub state: String,
    /// The evaluated value.
    pub severity: f64,
    /// Why.
    pub reason: String,
}

impl From<&AlarmEvent> for AlarmLine {
    fn from(e: &AlarmEvent) -> Self {
        AlarmLine {
            time_ns: e.time_ns,
            asset: e.asset.clone(),
            location: e.location.to_string(),
            level: e.level.to_string(),
            previous_state: e.previous_state.to_string(),
            state: e.state.to_string(),
            severity: e.severity,
            reason: e.reason.clone(),
        }
    }
}

/// One metadata record.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct MetadataLine {
    /// Record name.
    pub name: String,
    /// Its entries.
    pub entries: BTreeMap<String, String>,
}

/// A recording as `inspect` reports it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Inspection {
    /// The file.
    pub path: PathBuf,
    /// Its size (bytes).
    pub file_len: u64,
    /// The writing library (MCAP header), if read.
    pub library: Option<String>,
    /// Data end, summary, footer and end magic all present.
    pub finished: bool,
    /// A summary section (index) is present.
    pub indexed: bool,
    /// Messages read.
    pub messages: u64,
    /// Every channel.
    pub channels: Vec<ChannelLine>,
    /// Messages per schema name.
    pub per_schema: BTreeMap<String, u64>,
    /// First log time read (ns).
    pub first_log_time_ns: Option<u64>,
    /// Last log time read (ns).
    pub last_log_time_ns: Option<u64>,
    /// Last minus first (ns).
    pub duration_ns: u64,
    /// Every metadata record.
    pub metadata: Vec<MetadataLine>,
    /// Every `AlarmEvent` message, in file order.
    pub alarms: Vec<AlarmLine>,
    /// What could not be read.
    pub problems: Vec<String>,
    /// Anything could be read at all.
    pub readable: bool,
}

/// Reads `path` for `inspect`, keeping only the alarm events' payloads.
pub fn inspect(path: &Path) -> Result<Inspection, RecordError> {
    let mut alarms = Vec::new();
    let mut bad_alarms = Vec::new();
    let mut index = 0u64;
    let recording = scan_recording(path, |m| {
        if m.schema_name == ALARM_EVENT.name {
            match serde_json::from_slice::<AlarmEvent>(&m.data) {
                Ok(e) => alarms.push(AlarmLine::from(&e)),
                Err(e) => bad_alarms.push(format!(
                    "message {index} on {} is not an AlarmEvent: {e}",
                    m.topic
                )),
            }
        }
        index += 1;
        false
    })?;
    let mut problems = recording.problems.clone();
    problems.extend(bad_alarms);
    Ok(Inspection {
        path: recording.path.clone(),
        file_len: recording.file_len,
        library: recording.library.clone(),
        finished: recording.finished,
        indexed: recording.indexed,
        messages: recording.message_count,
        channels: recording
            .channels
            .iter()
            .map(|c| ChannelLine {
                topic: c.topic.clone(),
                // A topic may have a JSON and a protobuf channel of one schema: say which.
                schema: if c.message_encoding == "protobuf" {
                    format!("{} (protobuf)", c.schema_name)
                } else {
                    c.schema_name.clone()
                },
                messages: c.messages,
            })
            .collect(),
        per_schema: recording.schema_counts.clone(),
        first_log_time_ns: recording.first_log_time_ns,
        last_log_time_ns: recording.last_log_time_ns,
        duration_ns: recording.duration_ns(),
        metadata: recording
            .metadata
            .iter()
            .map(|m| MetadataLine {
                name: m.name.clone(),
                entries: m.entries.clone(),
            })
            .collect(),
        alarms,
        problems,
        readable: recording.has_content(),
    })
}

/// A log time in words: UTC for wall-clock times (after 1973), seconds from zero otherwise
/// (simulated streams start at 0).
pub fn format_time_ns(t: u64) -> String {
    if t >= 100_000_000 * 1_000_000_000 {
        let at = std::time::UNIX_EPOCH + std::time::Duration::from_nanos(t);
        let (y, mo, d, h, mi, s, ns) = super::naming::utc_parts(at);
        format!("{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}.{ns:09}Z")
    } else {
        format!("{:.9} s", t as f64 * 1e-9)
    }
}

impl Inspection {
    /// The human-readable report.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut o = String::new();
        let _ = writeln!(o, "{}: {} bytes", self.path.display(), self.file_len);
        if let Some(lib) = &self.library {
            let _ = writeln!(o, "written by: {lib}");
        }
        let state = match (self.finished, self.indexed) {
            (true, true) => "finished, with summary and index",
            (true, false) => "finished, without a summary",
            (false, _) => {
                "NOT finished: no summary or index (the writer stopped, or the file is cut)"
            }
        };
        let _ = writeln!(o, "state: {state}");
        match (self.first_log_time_ns, self.last_log_time_ns) {
            (Some(a), Some(b)) => {
                let _ = writeln!(
                    o,
                    "log time: {} → {} ({:.3} s)",
                    format_time_ns(a),
                    format_time_ns(b),
                    self.duration_ns as f64 * 1e-9
                );
            }
            _ => {
                let _ = writeln!(o, "log time: no messages");
            }
        }
        let _ = writeln!(o, "messages: {}", self.messages);
        if !self.channels.is_empty() {
            let tw = self
                .channels
                .iter()
                .map(|c| c.topic.len())
                .max()
                .unwrap_or(5)
                .max(5);
            let sw = self
                .channels
                .iter()
                .map(|c| c.schema.len())
                .max()
                .unwrap_or(6)
                .max(6);
            let _ = writeln!(o, "\nchannels ({}):", self.channels.len());
            let _ = writeln!(o, "  {:tw$}  {:sw$}  {:>9}", "topic", "schema", "messages");
            for c in &self.channels {
                let schema = if c.schema.is_empty() { "-" } else { &c.schema };
                let _ = writeln!(o, "  {:tw$}  {:sw$}  {:>9}", c.topic, schema, c.messages);
            }
        }
        if !self.per_schema.is_empty() {
            let w = self
                .per_schema
                .keys()
                .map(|k| k.len())
                .max()
                .unwrap_or(6)
                .max(6);
            let _ = writeln!(o, "\nmessages per schema:");
            for (schema, n) in &self.per_schema {
                let schema = if schema.is_empty() { "(none)" } else { schema };
                let _ = writeln!(o, "  {schema:w$}  {n:>9}");
            }
        }
        if !self.metadata.is_empty() {
            let _ = writeln!(o, "\nmetadata:");
            for m in &self.metadata {
                let _ = writeln!(o, "  {}:", m.name);
                for (k, v) in &m.entries {
                    let _ = writeln!(o, "    {k} = {}", shorten(v, 160));
                }
            }
        }
        let _ = writeln!(o, "\nalarm timeline ({} events):", self.alarms.len());
        for a in &self.alarms {
            let _ = writeln!(
                o,
                "  {}  {} {}/{}  {} → {}  severity {:.3}  {}",
                format_time_ns(a.time_ns),
                a.asset,
                a.location,
                a.level,
                a.previous_state,
                a.state,
                a.severity,
                a.reason.replace(['\n', '\r'], " ")
            );
        }
        if self.problems.is_empty() {
            let _ = writeln!(o, "\nproblems: none");
        } else {
            let _ = writeln!(o, "\ncould not read ({} problems):", self.problems.len());
            for p in &self.problems {
                let _ = writeln!(o, "  - {p}");
            }
        }
        o
    }
}

/// `s` cut to `max` characters, with its length when cut; one line.
fn shorten(s: &str, max: usize) -> String {
    let one_line = s.replace(['\n', '\r'], " ");
    if one_line.chars().count() <= max {
        return one_line;
    }
    let cut: String = one_line.chars().take(max).collect();
    format!("{cut}… ({} bytes)", s.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_read_as_utc_or_seconds() {
        assert_eq!(format_time_ns(1_500_000_000), "1.500000000 s");
        assert_eq!(
            format_time_ns(1_748_779_200_250_000_000),
            "2025-06-01T12:00:00.250000000Z"
        );
        assert_eq!(shorten("a\nb", 10), "a b");
        assert_eq!(shorten("abcdef", 3), "abc… (6 bytes)");
    }
}
