//! Migration of recorded messages to the current wire words, so that a reader of any recording
//! sees one spelling.
//!
//! Schema version 1 first wrote the tacholess speed estimate's source as the Rust variant name,
//! `SpectralMeshComb`, where every other enum word is snake_case; it is now `spectral_mesh_comb`
//! (issue 14). The Rust types read both (serde aliases), but code that compares recorded JSON as
//! JSON (the replay's check against the live run, `tests/recordings.rs`) needs one spelling:
//! [`upgrade_message`] rewrites an old message in place. [`migrate_recording`] rewrites a whole
//! file, with the current `schemas/` text as the channels' schemas, which is how the committed
//! recordings were migrated. Drop the old spelling here with the alias in the next schema version.

use std::path::Path;

use serde_json::Value;

use super::mcap_file::McapRecorder;
use super::reader::read_recording;
use super::RecordError;
use crate::stream::schemas::{self, FrameEncoding};

/// The old spellings of `Diagnosis.details.speed_estimate.source` and the current ones.
const SPEED_SOURCE_WORDS: [(&str, &str); 2] = [
    ("SpectralMeshComb", "spectral_mesh_comb"),
    ("Tachometer", "tachometer"),
];

/// Rewrites the old spellings in one recorded message of schema `schema_name` to the current
/// ones; true when it changed anything. Messages of other schemas are left as they are.
pub fn upgrade_message(schema_name: &str, message: &mut Value) -> bool {
    if schema_name != schemas::DIAGNOSIS.name {
        return false;
    }
    let Some(source) = message.pointer_mut("/details/speed_estimate/source") else {
        return false;
    };
    match SPEED_SOURCE_WORDS
        .iter()
        .find(|(old, _)| source.as_str() == Some(*old))
    {
        Some((_, new)) => {
            *source = Value::String((*new).to_string());
            true
        }
        None => false,
    }
}

/// Removes the producing node's identity (`node`, `ownership_epoch`) from a message: a live
/// node stamps its outputs with them, an offline replay of the same frames has none, and the
/// pipeline's output is what is compared. True when it removed anything.
pub fn strip_producer(message: &mut Value) -> bool {
    let Some(fields) = message.as_object_mut() else {
        return false;
    };
    let node = fields.remove("node").is_some();
    let epoch = fields.remove("ownership_epoch").is_some();
    node || epoch
}

/// What [`migrate_recording`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Migration {
    /// Messages copied.
    pub messages: u64,
    /// Messages whose JSON [`upgrade_message`] rewrote.
    pub upgraded: u64,
    /// Schemas whose recorded text differed from the current `schemas/` text and was replaced.
    pub schemas_replaced: u64,
}

/// Copies the recording `from` to `to` (a new file) in the current wire words: every message on
/// its topic with its log and publish times, upgraded where needed (unchanged messages keep their
/// bytes), every metadata record, and geartwin's schemas with their current text (others as
/// recorded).
pub fn migrate_recording(from: &Path, to: &Path) -> Result<Migration, RecordError> {
    let recording = read_recording(from)?;
    let mut out = McapRecorder::create(to)?;
    let mut migration = Migration::default();
    for m in &recording.metadata {
        out.write_metadata(&m.name, &m.entries)?;
    }
    for s in &recording.schemas {
        if schemas::by_mcap_schema(&s.name, &s.encoding)
            .is_some_and(|d| d.mcap_schema_data() != s.data)
        {
            migration.schemas_replaced += 1;
        }
    }
    for m in &recording.messages {
        // Protobuf frames have no old words: copied as they are, with the current descriptor.
        if m.frame_encoding() == FrameEncoding::Protobuf
            && m.schema_name == schemas::VIBRATION_FRAME.name
        {
            out.write_schema_message(
                &m.topic,
                &schemas::VIBRATION_FRAME_PROTOBUF,
                &m.data,
                m.log_time_ns,
                m.publish_time_ns,
            )?;
            migration.messages += 1;
            continue;
        }
        let schema_text = match schemas::by_name(&m.schema_name) {
            Some(def) => def.json.to_string(),
            None => recording
                .schemas
                .iter()
                .find(|s| s.name == m.schema_name)
                .map(|s| String::from_utf8_lossy(&s.data).into_owned())
                .unwrap_or_default(),
        };
        let mut data = m.data.clone();
        if let Ok(mut value) = serde_json::from_slice::<Value>(&m.data) {
            if upgrade_message(&m.schema_name, &mut value) {
                data =
                    serde_json::to_vec(&value).map_err(|e| RecordError::Encode(e.to_string()))?;
                migration.upgraded += 1;
            }
        }
        out.write_message(
            &m.topic,
            &m.schema_name,
            &schema_text,
            &data,
            m.log_time_ns,
            m.publish_time_ns,
        )?;
        migration.messages += 1;
    }
    out.finish()?;
    Ok(migration)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_producer_is_stripped_and_nothing_else() {
        let mut v = serde_json::json!({"asset": "a", "node": "n1", "ownership_epoch": 2, "verdict": "healthy"});
        assert!(strip_producer(&mut v));
        assert_eq!(v, serde_json::json!({"asset": "a", "verdict": "healthy"}));
        assert!(!strip_producer(&mut v));
    }
    use crate::diagnostics::speed::{SpeedEstimate, SpeedSource};
    use serde_json::json;

    #[test]
    fn old_speed_source_words_still_read_and_upgrade() {
        // As schema 1 first wrote it.
        let old = json!({"mesh_frequency_hz": 507.5, "shaft_hz": 16.9, "harmonics_used": 3,
                         "mesh_snr_db": 41.0, "source": "SpectralMeshComb"});
        let est: SpeedEstimate = serde_json::from_value(old.clone()).expect("old word reads");
        assert_eq!(est.source, SpeedSource::SpectralMeshComb);
        assert_eq!(
            serde_json::to_value(est).unwrap()["source"],
            "spectral_mesh_comb"
        );
        let new: SpeedSource = serde_json::from_str("\"spectral_mesh_comb\"").unwrap();
        assert_eq!(new, SpeedSource::SpectralMeshComb);
        let tach: SpeedSource = serde_json::from_str("\"Tachometer\"").unwrap();
        assert_eq!(tach, SpeedSource::Tachometer);
        assert!(serde_json::from_str::<SpeedSource>("\"spectralmeshcomb\"").is_err());

        let mut message = json!({"schema_version": 1, "details": {"speed_estimate": old}});
        assert!(upgrade_message("Diagnosis", &mut message));
        assert_eq!(
            message["details"]["speed_estimate"]["source"],
            "spectral_mesh_comb"
        );
        assert!(
            !upgrade_message("Diagnosis", &mut message),
            "already current"
        );
        let mut other = json!({"details": {"speed_estimate": {"source": "SpectralMeshComb"}}});
        assert!(!upgrade_message("TwinState", &mut other));
        let mut none = json!({"details": {"speed_estimate": null}});
        assert!(!upgrade_message("Diagnosis", &mut none));
    }
}
