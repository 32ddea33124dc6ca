//! Writing and reading MCAP files of JSON messages with `jsonschema` schemas.

use std::collections::BTreeMap;
use std::collections::HashMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use crate::stream::keys;
use crate::stream::messages::{VibrationFrame, VIBRATION_FRAME_NAME, VIBRATION_FRAME_SCHEMA};

/// What can go wrong with a recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// File system.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// The MCAP layer.
    #[error("{path}: MCAP: {message}")]
    Mcap {
        /// The file.
        path: String,
        /// What the mcap crate said.
        message: String,
    },
    /// A message could not be encoded.
    #[error("encoding a message: {0}")]
    Encode(String),
}

/// The 8 bytes every MCAP file starts with.
pub const MCAP_MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Whether `path` starts with the MCAP magic.
pub fn is_mcap(path: &Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; 8];
    File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .is_ok_and(|_| &head == MCAP_MAGIC)
}

/// An MCAP writer of JSON messages: one schema per message type, one channel per topic,
/// zstd-compressed chunks.
pub struct McapRecorder {
    path: String,
    writer: mcap::Writer<BufWriter<File>>,
    schemas: HashMap<&'static str, u16>,
    channels: HashMap<String, u16>,
    sequence: u32,
}

impl McapRecorder {
    /// Creates the file.
    pub fn create(path: &Path) -> Result<Self, RecordError> {
        let name = path.display().to_string();
        let file = File::create(path).map_err(|source| RecordError::Io {
            path: name.clone(),
            source,
        })?;
        let writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .create(BufWriter::new(file))
            .map_err(|e| RecordError::Mcap {
                path: name.clone(),
                message: e.to_string(),
            })?;
        Ok(McapRecorder {
            path: name,
            writer,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            sequence: 0,
        })
    }

    fn mcap_err(&self, e: mcap::McapError) -> RecordError {
        RecordError::Mcap {
            path: self.path.clone(),
            message: e.to_string(),
        }
    }

    /// Writes one JSON message of schema `schema_name` on `topic` at `log_time_ns`.
    pub fn write_json(
        &mut self,
        topic: &str,
        schema_name: &'static str,
        schema: &str,
        json: &[u8],
        log_time_ns: u64,
    ) -> Result<(), RecordError> {
        let schema_id = match self.schemas.get(schema_name) {
            Some(id) => *id,
            None => {
                let id = self
                    .writer
                    .add_schema(schema_name, "jsonschema", schema.as_bytes())
                    .map_err(|e| self.mcap_err(e))?;
                self.schemas.insert(schema_name, id);
                id
            }
        };
        let channel_id = match self.channels.get(topic) {
            Some(id) => *id,
            None => {
                let id = self
                    .writer
                    .add_channel(schema_id, topic, "json", &BTreeMap::new())
                    .map_err(|e| self.mcap_err(e))?;
                self.channels.insert(topic.to_string(), id);
                id
            }
        };
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        self.writer
            .write_to_known_channel(&header, json)
            .map_err(|e| self.mcap_err(e))
    }

    /// Writes a vibration frame on `<prefix>/<asset>/vibration`.
    pub fn write_frame(&mut self, frame: &VibrationFrame) -> Result<(), RecordError> {
        let json = serde_json::to_vec(frame).map_err(|e| RecordError::Encode(e.to_string()))?;
        let topic = keys::vibration(keys::DEFAULT_PREFIX, &frame.asset);
        self.write_json(
            &topic,
            VIBRATION_FRAME_NAME,
            VIBRATION_FRAME_SCHEMA,
            &json,
            frame.start_time_ns,
        )
    }

    /// Writes the summary and index and closes the file.
    pub fn finish(mut self) -> Result<(), RecordError> {
        self.writer
            .finish()
            .map(|_| ())
            .map_err(|e| RecordError::Mcap {
                path: self.path.clone(),
                message: e.to_string(),
            })
    }
}

/// Frames read from a recording, with what could not be read.
#[derive(Debug, Default)]
pub struct FrameReading {
    /// Every vibration frame that decoded, in file order.
    pub frames: Vec<VibrationFrame>,
    /// One line per message or part of the file that could not be read.
    pub problems: Vec<String>,
}

/// Reads every `VibrationFrame` of a recording; a truncated or corrupted file yields what could
/// be read up to the damage, and the damage is reported in `problems`.
pub fn read_frames(path: &Path) -> Result<FrameReading, RecordError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| RecordError::Io {
        path: name.clone(),
        source,
    })?;
    let mut out = FrameReading::default();
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| RecordError::Mcap {
        path: name.clone(),
        message: e.to_string(),
    })?;
    for (i, message) in stream.enumerate() {
        let message = match message {
            Ok(m) => m,
            Err(e) => {
                out.problems.push(format!(
                    "after message {i}: {e}; the rest of the file is unreadable"
                ));
                break;
            }
        };
        let is_frame = message
            .channel
            .schema
            .as_ref()
            .is_some_and(|s| s.name == VIBRATION_FRAME_NAME);
        if !is_frame {
            continue;
        }
        match serde_json::from_slice::<VibrationFrame>(&message.data) {
            Ok(frame) => out.frames.push(frame),
            Err(e) => out
                .problems
                .push(format!("message {i} on {}: {e}", message.channel.topic)),
        }
    }
    Ok(out)
}
