//! Writing one MCAP file of JSON messages with `jsonschema` schemas, and of protobuf vibration
//! frames with their `protobuf` schema (a FileDescriptorSet) where frames arrived so.
//!
//! Every chunk ends with a flush: a chunk is compressed in memory and reaches the file whole,
//! followed by its message indexes, so the file on disk always ends at a record boundary that the
//! streaming readers (the `mcap` crate's, Python's non-seeking reader) can read up to.

use std::collections::BTreeMap;
use std::collections::HashMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

pub use super::error::RecordError;
use crate::stream::keys;
use crate::stream::messages::VibrationFrame;
use crate::stream::schemas::{self, FrameEncoding, SchemaDef};

/// The uncompressed size at which a chunk ends (and the file is flushed) by default.
pub const DEFAULT_CHUNK_BYTES: u64 = 1024 * 1024;

/// The MCAP header's `library` field of every file geartwin writes.
pub fn library_name() -> String {
    format!(
        "geartwin/{} ({})",
        env!("CARGO_PKG_VERSION"),
        mcap::LIBRARY_IDENTIFIER
    )
}

/// How an MCAP channel's messages are described: its schema record and message encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelSchema<'a> {
    /// The schema record's name (`Diagnosis`, `geartwin.VibrationFrame`, …).
    pub name: &'a str,
    /// The schema encoding (`jsonschema`, `protobuf`).
    pub schema_encoding: &'a str,
    /// The schema data (JSON Schema text, encoded FileDescriptorSet).
    pub data: &'a [u8],
    /// The channel's message encoding (`json`, `protobuf`).
    pub message_encoding: &'a str,
}

impl<'a> ChannelSchema<'a> {
    /// A JSON channel of schema `name` with JSON Schema text `schema`.
    pub fn json(name: &'a str, schema: &'a str) -> Self {
        Self {
            name,
            schema_encoding: FrameEncoding::Json.mcap_schema_encoding(),
            data: schema.as_bytes(),
            message_encoding: FrameEncoding::Json.mcap_message_encoding(),
        }
    }
}

impl From<&SchemaDef> for ChannelSchema<'static> {
    fn from(s: &SchemaDef) -> Self {
        Self {
            name: s.mcap_schema_name(),
            schema_encoding: s.encoding.mcap_schema_encoding(),
            data: s.mcap_schema_data(),
            message_encoding: s.encoding.mcap_message_encoding(),
        }
    }
}

/// One channel of an open file: its id and the next sequence number.
struct OpenChannel {
    id: u16,
    sequence: u32,
}

/// An MCAP writer of JSON messages: one `jsonschema` schema per message type, one channel per
/// topic (`json` message encoding), zstd-compressed chunks that end at `chunk_bytes` of
/// messages or at [`McapRecorder::flush`], whichever comes first. Protobuf frames get the
/// `protobuf` schema `geartwin.VibrationFrame` and a channel of their own on the same topic
/// (`protobuf` message encoding), since an MCAP channel has one encoding.
pub struct McapRecorder {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    /// A second handle on the file, to ask its size.
    file: File,
    /// Schema ids by (name, schema encoding).
    schemas: HashMap<(String, String), u16>,
    /// Channels by (topic, schema name, message encoding).
    channels: HashMap<(String, String, String), OpenChannel>,
    chunk_bytes: u64,
    messages: u64,
    flushed_messages: u64,
    unflushed_bytes: u64,
    /// The file's size after the last flush (or metadata record).
    flushed_len: u64,
}

impl McapRecorder {
    /// Creates (or replaces) the file, with chunks of [`DEFAULT_CHUNK_BYTES`].
    pub fn create(path: &Path) -> Result<Self, RecordError> {
        Self::create_with_chunk_bytes(path, DEFAULT_CHUNK_BYTES)
    }

    /// Creates (or replaces) the file; chunks end once they hold `chunk_bytes` of messages.
    pub fn create_with_chunk_bytes(path: &Path, chunk_bytes: u64) -> Result<Self, RecordError> {
        let file = File::create(path).map_err(|e| RecordError::io(path, e))?;
        Self::from_file(path, file, chunk_bytes)
    }

    /// Creates the file, failing if it exists already; chunks as in
    /// [`Self::create_with_chunk_bytes`].
    pub fn create_new(path: &Path, chunk_bytes: u64) -> Result<Self, RecordError> {
        let file = File::options()
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(|e| RecordError::io(path, e))?;
        Self::from_file(path, file, chunk_bytes)
    }

    fn from_file(path: &Path, file: File, chunk_bytes: u64) -> Result<Self, RecordError> {
        let probe = file.try_clone().map_err(|e| RecordError::io(path, e))?;
        let writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            // Level 1: about 1.5× the speed of zstd's default 3 (measured with `zstd -b1 -e3`
            // on this project's 2-core machine, on synthetic 3-digit doubles: 75 against
            // 50 MB/s, for a ratio of 2.7 instead of 3.3); the recorder is one thread for every
            // asset of a node, and at eight channels it is the first thing to fall behind.
            .compression_level(1)
            .profile("")
            .library(library_name())
            // Chunks end where this type says (chunk_bytes or flush), never inside the writer,
            // so every chunk end is a flush.
            .chunk_size(None)
            // The chunk is built in memory and written whole: the file never holds a
            // half-written chunk with a placeholder header.
            .disable_seeking(true)
            // The caller's thread compresses; no zstd worker threads.
            .compression_threads(0)
            .create(BufWriter::new(file))
            .map_err(|e| RecordError::mcap(path, e))?;
        Ok(McapRecorder {
            path: path.to_path_buf(),
            writer,
            file: probe,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            chunk_bytes: chunk_bytes.max(1),
            messages: 0,
            flushed_messages: 0,
            unflushed_bytes: 0,
            flushed_len: 0,
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Messages written so far (flushed or not).
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Messages written since the last flush: what a crash now would lose.
    pub fn unflushed_messages(&self) -> u64 {
        self.messages - self.flushed_messages
    }

    /// Message bytes (uncompressed) written since the last flush.
    pub fn unflushed_bytes(&self) -> u64 {
        self.unflushed_bytes
    }

    /// The size of the file on disk now (what has been flushed, and any buffer that went out).
    pub fn file_len(&self) -> Result<u64, RecordError> {
        self.file
            .metadata()
            .map(|m| m.len())
            .map_err(|e| RecordError::io(&self.path, e))
    }

    fn mcap_err(&self, e: mcap::McapError) -> RecordError {
        RecordError::mcap(&self.path, e)
    }

    /// Writes a metadata record (it ends the current chunk first) and flushes.
    pub fn write_metadata(
        &mut self,
        name: &str,
        entries: &BTreeMap<String, String>,
    ) -> Result<(), RecordError> {
        let metadata = mcap::records::Metadata {
            name: name.to_string(),
            metadata: entries.clone(),
        };
        self.writer
            .write_metadata(&metadata)
            .map_err(|e| self.mcap_err(e))?;
        self.flush()
    }

    /// Writes one JSON message of schema `schema_name` (JSON Schema text `schema`) on `topic`,
    /// with the log time as publish time.
    pub fn write_json(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &str,
        json: &[u8],
        log_time_ns: u64,
    ) -> Result<(), RecordError> {
        self.write_message(topic, schema_name, schema, json, log_time_ns, log_time_ns)
    }

    /// Writes one message of `schema` (in the schema's encoding) on `topic`.
    pub fn write_schema_message(
        &mut self,
        topic: &str,
        schema: &SchemaDef,
        payload: &[u8],
        log_time_ns: u64,
        publish_time_ns: u64,
    ) -> Result<(), RecordError> {
        self.write_encoded(
            topic,
            ChannelSchema::from(schema),
            payload,
            log_time_ns,
            publish_time_ns,
        )
    }

    fn channel_for(
        &mut self,
        topic: &str,
        schema: ChannelSchema<'_>,
    ) -> Result<&mut OpenChannel, RecordError> {
        let key = (
            topic.to_string(),
            schema.name.to_string(),
            schema.message_encoding.to_string(),
        );
        if !self.channels.contains_key(&key) {
            let schema_key = (schema.name.to_string(), schema.schema_encoding.to_string());
            let schema_id = match self.schemas.get(&schema_key) {
                Some(id) => *id,
                None => {
                    let id = self
                        .writer
                        .add_schema(schema.name, schema.schema_encoding, schema.data)
                        .map_err(|e| self.mcap_err(e))?;
                    self.schemas.insert(schema_key, id);
                    id
                }
            };
            let id = self
                .writer
                .add_channel(schema_id, topic, schema.message_encoding, &BTreeMap::new())
                .map_err(|e| self.mcap_err(e))?;
            self.channels
                .insert(key.clone(), OpenChannel { id, sequence: 0 });
        }
        self.channels
            .get_mut(&key)
            .ok_or_else(|| RecordError::Encode(format!("channel {topic} vanished")))
    }

    /// Writes one JSON message of schema `schema_name` (JSON Schema text `schema`) on `topic`
    /// with its own log and publish times (a migrated recording keeps both).
    pub fn write_message(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &str,
        json: &[u8],
        log_time_ns: u64,
        publish_time_ns: u64,
    ) -> Result<(), RecordError> {
        self.write_encoded(
            topic,
            ChannelSchema::json(schema_name, schema),
            json,
            log_time_ns,
            publish_time_ns,
        )
    }

    /// Writes one message described by `schema` (schema record and message encoding) on
    /// `topic` with its own log and publish times.
    pub fn write_encoded(
        &mut self,
        topic: &str,
        schema: ChannelSchema<'_>,
        payload: &[u8],
        log_time_ns: u64,
        publish_time_ns: u64,
    ) -> Result<(), RecordError> {
        let channel = self.channel_for(topic, schema)?;
        let header = mcap::records::MessageHeader {
            channel_id: channel.id,
            sequence: channel.sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        channel.sequence = channel.sequence.wrapping_add(1);
        self.writer
            .write_to_known_channel(&header, payload)
            .map_err(|e| self.mcap_err(e))?;
        self.messages += 1;
        // Opcode, length and message header.
        self.unflushed_bytes += payload.len() as u64 + 9 + 22;
        if self.unflushed_bytes >= self.chunk_bytes {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes a vibration frame on `<prefix>/<asset>/vibration` as JSON.
    pub fn write_frame(&mut self, frame: &VibrationFrame) -> Result<(), RecordError> {
        self.write_frame_encoded(frame, FrameEncoding::Json)
    }

    /// Writes a vibration frame on `<prefix>/<asset>/vibration` in `encoding`.
    pub fn write_frame_encoded(
        &mut self,
        frame: &VibrationFrame,
        encoding: FrameEncoding,
    ) -> Result<(), RecordError> {
        let payload = encoding
            .encode_frame(frame)
            .map_err(|e| RecordError::Encode(e.to_string()))?;
        let topic = keys::vibration(keys::DEFAULT_PREFIX, &frame.asset);
        let schema = schemas::vibration_frame(encoding);
        self.write_schema_message(
            &topic,
            &schema,
            &payload,
            frame.start_time_ns,
            frame.start_time_ns,
        )
    }

    /// Ends the current chunk (with its message indexes) and hands every byte to the operating
    /// system (`mcap::Writer::flush`), so the file is readable up to here if the process dies
    /// (not a `sync`: a power cut can still lose what the OS holds).
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.writer.flush().map_err(|e| self.mcap_err(e))?;
        self.flushed_messages = self.messages;
        self.unflushed_bytes = 0;
        self.flushed_len = self.file_len()?;
        Ok(())
    }

    /// The file's size after the last flush: where a crash now would cut it.
    pub fn flushed_len(&self) -> u64 {
        self.flushed_len
    }

    /// Writes the summary and index and closes the file. If that fails the file is left as
    /// [`Self::abandon`] leaves it: cut back to its last flush.
    pub fn finish(mut self) -> Result<(), RecordError> {
        if let Err(e) = self.writer.finish() {
            let error = self.mcap_err(e);
            self.abandon();
            return Err(error);
        }
        // finish() leaves the summary in the BufWriter; into_inner() hands it over and
        // reports what the last write said.
        let buffered = self.writer.into_inner();
        if let Err(e) = buffered.into_inner() {
            let (error, buffered) = e.into_parts();
            let (file, _unwritten) = buffered.into_parts();
            cut_back(&file, self.flushed_len, &self.path);
            return Err(RecordError::io(&self.path, error));
        }
        Ok(())
    }

    /// Closes the file without the summary and without what was written since the last flush:
    /// for a file whose writes failed. Whatever part of a later chunk reached the disk is cut
    /// off again (which also gives the space back), so the file ends exactly at its last flush
    /// and reads back as the messages flushed into it.
    pub fn abandon(self) {
        let buffered = self.writer.into_inner();
        // Drop the unwritten buffer rather than try again to write it.
        let (file, _unwritten) = buffered.into_parts();
        cut_back(&file, self.flushed_len, &self.path);
    }
}

/// Truncates a broken file to `len`, the end of its last flush.
fn cut_back(file: &File, len: u64, path: &Path) {
    if let Err(e) = file.set_len(len) {
        tracing::debug!("{}: cannot cut back to the last flush: {e}", path.display());
    }
}
