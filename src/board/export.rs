//! The last minutes of one asset as an MCAP file: the messages the board kept (diagnoses, twin
//! states, alarm events, views), on their Zenoh keys as topics with their JSON Schemas, as the
//! node records them, so Foxglove and `geartwin inspect` open the download like a recording.

use std::collections::BTreeMap;

use super::state::AssetBoard;
use crate::record::mcap_file::McapRecorder;
use crate::record::RecordError;

/// The MCAP bytes of the messages of `asset` received in the last `minutes` before `now_ns`,
/// with a `geartwin` metadata record naming the asset, the span and the software.
pub fn recent_as_mcap(
    asset: &AssetBoard,
    minutes: u64,
    now_ns: u64,
) -> Result<Vec<u8>, RecordError> {
    let since_ns = now_ns.saturating_sub(minutes.saturating_mul(60_000_000_000));
    let dir = std::env::temp_dir();
    let path = dir.join(format!(
        "geartwin-board-{}-{}-{now_ns}.mcap",
        std::process::id(),
        asset.asset
    ));
    let written = write(asset, since_ns, minutes, &path)
        .and_then(|()| std::fs::read(&path).map_err(|e| RecordError::io(&path, e)));
    // The file is a staging copy: removed whatever happened.
    let _ = std::fs::remove_file(&path);
    written
}

fn write(
    asset: &AssetBoard,
    since_ns: u64,
    minutes: u64,
    path: &std::path::Path,
) -> Result<(), RecordError> {
    let mut mcap = McapRecorder::create(path)?;
    let mut meta = BTreeMap::new();
    meta.insert("software_version".into(), crate::VERSION.to_string());
    meta.insert("source".into(), "geartwin board".into());
    meta.insert("asset".into(), asset.asset.clone());
    meta.insert("minutes".into(), minutes.to_string());
    if let Some(node) = &asset.node {
        meta.insert("node".into(), node.clone());
    }
    mcap.write_metadata("geartwin", &meta)?;
    for m in asset.history.iter().filter(|m| m.received_ns >= since_ns) {
        mcap.write_schema_message(
            &m.topic,
            &m.schema,
            &m.payload,
            m.received_ns,
            m.received_ns,
        )?;
    }
    mcap.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::alarm::AlarmConfig;
    use crate::board::state::BoardState;
    use crate::record::reader::read_recording;
    use crate::stream::schemas;

    #[test]
    fn the_download_holds_the_asset_s_messages_of_the_span_and_reads_back() {
        let mut b = BoardState::new(AlarmConfig::default());
        let minute = 60_000_000_000u64;
        let diag = |w: u64| {
            serde_json::to_vec(&serde_json::json!({
                "schema_version": 1, "asset": "wt01", "window_index": w, "window_start_ns": 0,
                "time_ns": w, "frame_sequences": [0, 1], "channel": "acc_pinion_x_mps2",
                "operating_point": {"pinion_rpm": 1015.0, "pinion_torque_nm": 234.0},
                "model_pending": false, "verdict": "healthy"
            }))
            .expect("json")
        };
        // Windows received at minutes 0, 1, …, 9.
        for w in 0..10 {
            b.ingest("geartwin", "geartwin/wt01/diagnosis", &diag(w), w * minute)
                .expect("taken");
        }
        let asset = b.asset("wt01").expect("seen").clone();
        // The last 3 minutes before minute 9: received at minutes 6, 7, 8, 9.
        let bytes = recent_as_mcap(&asset, 3, 9 * minute).expect("mcap");
        let path = std::env::temp_dir().join(format!("board-export-{}.mcap", std::process::id()));
        std::fs::write(&path, &bytes).expect("write");
        let r = read_recording(&path).expect("reads");
        let _ = std::fs::remove_file(&path);
        assert!(r.finished && r.problems.is_empty(), "{:?}", r.problems);
        let windows: Vec<u64> = r
            .messages
            .iter()
            .filter(|m| {
                m.topic == "geartwin/wt01/diagnosis" && m.schema_name == schemas::DIAGNOSIS.name
            })
            .map(|m| {
                serde_json::from_slice::<serde_json::Value>(&m.data).expect("json")["window_index"]
                    .as_u64()
                    .expect("index")
            })
            .collect();
        assert_eq!(windows, [6, 7, 8, 9]);
        assert!(r
            .metadata
            .iter()
            .any(|m| m.entries.get("asset").map(String::as_str) == Some("wt01")));
    }
}
