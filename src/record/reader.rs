//! Reading a recording back: every message, channel, schema and metadata record, whether the file
//! was finished, and what could not be read.
//!
//! The file is read front to back in blocks (the `mcap` crate's sans-I/O linear reader), one
//! record at a time, so memory holds one chunk and the messages kept, never the file. Nothing in
//! the file is trusted: a record or chunk longer than the file (or than [`MAX_RECORD_BYTES`]
//! once decompressed) is reported, not allocated; a damaged chunk is skipped and reading goes on
//! with the next one; a truncated file yields everything before the damage. Nothing here panics
//! on any input.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{ErrorKind, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use mcap::records::{op, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::error::RecordError;
use crate::stream::messages::{VibrationFrame, VIBRATION_FRAME_NAME};

use crate::stream::schemas::{self, FrameEncoding};

/// The largest record or decompressed chunk read; anything declaring more is reported and
/// skipped. geartwin's chunks hold about 1 MiB.
pub const MAX_RECORD_BYTES: usize = 256 * 1024 * 1024;

/// Bytes read from the file at a time.
const READ_BLOCK: usize = 1024 * 1024;

/// Opcode and record length.
const RECORD_PREFIX: u64 = 9;

/// One message of a recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordedMessage {
    /// The channel's topic.
    pub topic: String,
    /// The channel's schema name (empty when the channel has none): geartwin's name, so a
    /// protobuf `geartwin.VibrationFrame` message is `VibrationFrame` (its encoding says which).
    pub schema_name: String,
    /// The channel's message encoding (`json`, or `protobuf` for frames that arrived so).
    pub message_encoding: String,
    /// The channel id in the file.
    pub channel_id: u16,
    /// The message's sequence number.
    pub sequence: u32,
    /// Log time (ns).
    pub log_time_ns: u64,
    /// Publish time (ns).
    pub publish_time_ns: u64,
    /// The payload.
    pub data: Vec<u8>,
}

impl RecordedMessage {
    /// The encoding of a frame message, from its channel's message encoding (anything but
    /// `protobuf` is taken as JSON, as on the wire).
    pub fn frame_encoding(&self) -> FrameEncoding {
        FrameEncoding::from_mcap_message_encoding(&self.message_encoding).unwrap_or_default()
    }
}

/// One schema of a recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SchemaInfo {
    /// Schema id in the file.
    pub id: u16,
    /// Name, e.g. `VibrationFrame`.
    pub name: String,
    /// Schema encoding (`jsonschema` for geartwin's JSON messages, `protobuf` for protobuf
    /// frames).
    pub encoding: String,
    /// The schema data (JSON Schema text, or an encoded FileDescriptorSet).
    pub data: Vec<u8>,
}

/// One channel of a recording, with the messages read on it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    /// Channel id in the file.
    pub id: u16,
    /// Topic.
    pub topic: String,
    /// Schema name (empty for none): geartwin's name where the schema is one of geartwin's
    /// (`VibrationFrame` for a protobuf `geartwin.VibrationFrame` channel), else the file's.
    pub schema_name: String,
    /// Schema encoding (empty for none).
    pub schema_encoding: String,
    /// Message encoding.
    pub message_encoding: String,
    /// Messages read on this channel.
    pub messages: u64,
}

/// One metadata record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MetadataRecord {
    /// Record name (geartwin writes `geartwin`).
    pub name: String,
    /// Its key-value pairs.
    pub entries: BTreeMap<String, String>,
}

/// What a recording holds, as far as it could be read.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Recording {
    /// The file.
    pub path: PathBuf,
    /// Its size in bytes.
    pub file_len: u64,
    /// The MCAP header's library field, if the header was read.
    pub library: Option<String>,
    /// The messages kept, in file order ([`read_recording`] keeps every message).
    pub messages: Vec<RecordedMessage>,
    /// Messages read (kept or not).
    pub message_count: u64,
    /// Every schema, in id order.
    pub schemas: Vec<SchemaInfo>,
    /// Every channel, in id order, with its message count.
    pub channels: Vec<ChannelInfo>,
    /// Messages read per schema name (empty name: no schema); protobuf and JSON frames both
    /// count under `VibrationFrame`.
    pub schema_counts: BTreeMap<String, u64>,
    /// Every metadata record, in file order.
    pub metadata: Vec<MetadataRecord>,
    /// Earliest log time read (ns).
    pub first_log_time_ns: Option<u64>,
    /// Latest log time read (ns).
    pub last_log_time_ns: Option<u64>,
    /// The file ends properly: data end, summary, footer and end magic all read.
    pub finished: bool,
    /// The file has a summary section (channels, statistics, chunk and metadata indexes) that
    /// indexed readers use.
    pub indexed: bool,
    /// Chunk index records in the summary.
    pub chunk_indexes: u64,
    /// The message count of the summary's statistics record, if there is one.
    pub summary_message_count: Option<u64>,
    /// Bytes from the start of the file that were read as whole records.
    pub bytes_read: u64,
    /// One line for each thing that could not be read, and why.
    pub problems: Vec<String>,
}

impl Recording {
    /// First and last log time (ns), if any message was read.
    pub fn time_range_ns(&self) -> Option<(u64, u64)> {
        Some((self.first_log_time_ns?, self.last_log_time_ns?))
    }

    /// Last minus first log time (ns); 0 without messages.
    pub fn duration_ns(&self) -> u64 {
        self.time_range_ns().map_or(0, |(a, b)| b.saturating_sub(a))
    }

    /// Anything came out of the file: messages, metadata, or a complete (if empty) recording.
    pub fn has_content(&self) -> bool {
        self.finished || self.message_count > 0 || !self.metadata.is_empty()
    }

    /// The entries of the first metadata record named `name`.
    pub fn metadata_named(&self, name: &str) -> Option<&BTreeMap<String, String>> {
        self.metadata
            .iter()
            .find(|m| m.name == name)
            .map(|m| &m.entries)
    }
}

/// Reads a recording and keeps every message.
pub fn read_recording(path: &Path) -> Result<Recording, RecordError> {
    scan_recording(path, |_| true)
}

/// Reads a recording, handing each message to `keep` as it is read; the messages it returns
/// `true` for are kept in [`Recording::messages`]. Counts, channels, times and problems cover
/// every message either way.
///
/// Errors: the file cannot be opened, or it is not MCAP (empty, shorter than the magic, other
/// magic). Damage after the magic is reported in [`Recording::problems`].
pub fn scan_recording(
    path: &Path,
    keep: impl FnMut(&RecordedMessage) -> bool,
) -> Result<Recording, RecordError> {
    let mut file = File::open(path).map_err(|e| RecordError::io(path, e))?;
    let file_len = file.metadata().map_err(|e| RecordError::io(path, e))?.len();
    let not_mcap = |reason: &str| RecordError::NotMcap {
        path: path.display().to_string(),
        reason: reason.to_string(),
    };
    if file_len == 0 {
        return Err(not_mcap("empty file, not an MCAP recording"));
    }
    let mut head = [0u8; 8];
    if read_full(&mut file, &mut head).map_err(|e| RecordError::io(path, e))? < head.len() {
        return Err(not_mcap(&format!(
            "{file_len} bytes, shorter than the MCAP magic: not an MCAP recording"
        )));
    }
    if head[..] != *mcap::MAGIC {
        return Err(not_mcap(
            "no MCAP magic at the start: not an MCAP recording",
        ));
    }
    file.seek(SeekFrom::Start(0))
        .map_err(|e| RecordError::io(path, e))?;

    let mut scan = Scan::new(path, file_len, keep);
    scan.run(&mut file);
    Ok(scan.finish())
}

/// Reads into `buf` until it is full or the file ends; returns the bytes read.
fn read_full(file: &mut File, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match file.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

/// A record kind in words, for problems.
fn record_name(opcode: u8) -> String {
    match opcode {
        op::HEADER => "header".into(),
        op::FOOTER => "footer".into(),
        op::SCHEMA => "schema".into(),
        op::CHANNEL => "channel".into(),
        op::MESSAGE => "message".into(),
        op::CHUNK => "chunk".into(),
        op::MESSAGE_INDEX => "message index".into(),
        op::CHUNK_INDEX => "chunk index".into(),
        op::ATTACHMENT => "attachment".into(),
        op::ATTACHMENT_INDEX => "attachment index".into(),
        op::STATISTICS => "statistics".into(),
        op::METADATA => "metadata".into(),
        op::METADATA_INDEX => "metadata index".into(),
        op::SUMMARY_OFFSET => "summary offset".into(),
        op::DATA_END => "data end".into(),
        other => format!("opcode 0x{other:02x}"),
    }
}

struct Scan<K> {
    keep: K,
    out: Recording,
    schemas: BTreeMap<u16, SchemaInfo>,
    channels: BTreeMap<u16, ChannelInfo>,
    /// Messages on channel ids never defined.
    orphans: BTreeMap<u16, u64>,
    /// Offset of the next record.
    pos: u64,
    /// CRC of the data section so far (magic and every record before data end).
    data_crc: crc32fast::Hasher,
    in_summary: bool,
    /// Offset of the summary section (just after the data end record), once read.
    summary_at: Option<u64>,
    /// CRC of the summary section so far (every record after data end).
    summary_crc: crc32fast::Hasher,
    saw_footer: bool,
}

impl<K: FnMut(&RecordedMessage) -> bool> Scan<K> {
    fn new(path: &Path, file_len: u64, keep: K) -> Self {
        let mut data_crc = crc32fast::Hasher::new();
        data_crc.update(mcap::MAGIC);
        Scan {
            keep,
            out: Recording {
                path: path.to_path_buf(),
                file_len,
                ..Recording::default()
            },
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            orphans: BTreeMap::new(),
            pos: mcap::MAGIC.len() as u64,
            data_crc,
            in_summary: false,
            summary_at: None,
            summary_crc: crc32fast::Hasher::new(),
            saw_footer: false,
        }
    }

    fn problem(&mut self, p: String) {
        self.out.problems.push(p);
    }

    fn run(&mut self, file: &mut File) {
        let limit = usize::try_from(self.out.file_len)
            .unwrap_or(usize::MAX)
            .min(MAX_RECORD_BYTES);
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_emit_chunks(true)
                .with_record_length_limit(limit),
        );
        let mut at_eof = false;
        loop {
            let event = match reader.next_event() {
                None => {
                    self.out.finished = self.saw_footer;
                    break;
                }
                Some(event) => event,
            };
            match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    if at_eof {
                        self.problem(format!(
                            "the reader wants more bytes after the end of the file at byte {}",
                            self.pos
                        ));
                        break;
                    }
                    let buf = reader.insert(need.clamp(1, READ_BLOCK));
                    match read_full(file, buf) {
                        Ok(n) => {
                            at_eof = n == 0;
                            reader.notify_read(n);
                        }
                        Err(e) => {
                            reader.notify_read(0);
                            self.problem(format!(
                                "read error near byte {}: {e}; the rest of the file is unread",
                                self.pos
                            ));
                            break;
                        }
                    }
                }
                Ok(LinearReadEvent::Record { opcode, data }) => {
                    let start = self.pos;
                    self.record(opcode, data, start);
                    self.pos = start
                        .saturating_add(RECORD_PREFIX)
                        .saturating_add(data.len() as u64);
                    self.out.bytes_read = self.pos;
                }
                Err(e) => {
                    let p = self.stop_reason(file, &e);
                    self.problem(p);
                    break;
                }
            }
        }
    }

    /// Why reading stopped at `self.pos`, in words; a chunk cut by the end of the file gives
    /// the messages that decompress from the part present first.
    fn stop_reason(&mut self, file: &mut File, e: &mcap::McapError) -> String {
        let pos = self.pos;
        let len = self.out.file_len;
        let read = self.out.message_count;
        if pos >= len {
            return if self.in_summary {
                format!("file ends inside its summary section at byte {pos}; all {read} messages of the data section read")
            } else {
                format!("file ends after byte {pos} without a summary: the recording was not finished; {read} messages read")
            };
        }
        // The record the reader was in: its opcode and declared length, from the file.
        let mut prefix = [0u8; 9];
        let have = file
            .seek(SeekFrom::Start(pos))
            .and_then(|_| read_full(file, &mut prefix))
            .unwrap_or(0);
        if have < prefix.len() {
            return format!(
                "file ends inside a record header at byte {pos} ({have} of 9 bytes); {read} messages read before it"
            );
        }
        let opcode = prefix[0];
        let mut len_bytes = [0u8; 8];
        len_bytes.copy_from_slice(&prefix[1..]);
        let declared = u64::from_le_bytes(len_bytes);
        let present = len - pos - RECORD_PREFIX;
        if declared <= present {
            return format!(
                "unreadable from byte {pos} ({} record): {e}; {read} messages read before it",
                record_name(opcode)
            );
        }
        if self.in_summary {
            return format!(
                "file ends inside its summary section, in a {} record at byte {pos} ({present} of its {declared} bytes present); all {read} messages of the data section read",
                record_name(opcode)
            );
        }
        if opcode != op::CHUNK {
            return format!(
                "file ends inside a {} record at byte {pos} ({present} of its {declared} bytes present); {read} messages read before it",
                record_name(opcode)
            );
        }
        // Salvage: decompress what is present of the cut chunk (no CRC to check it by).
        let mut body = Vec::new();
        if present <= MAX_RECORD_BYTES as u64 {
            let _ = file.by_ref().take(present).read_to_end(&mut body);
        }
        if let Some(why) = plain_chunk_damage(&body) {
            return format!(
                "file ends inside a chunk at byte {pos} ({present} of its {declared} bytes present), which is damaged: {why}; {read} messages read before it"
            );
        }
        let mut offset = 0usize;
        let mut fill = |buf: &mut [u8]| -> usize {
            let n = buf.len().min(prefix.len() + body.len() - offset);
            copy_concat(&prefix, &body, offset, &mut buf[..n]);
            offset += n;
            n
        };
        let _ = self.chunk_records(pos, &mut fill, false);
        let salvaged = self.out.message_count - read;
        format!(
            "file ends inside a chunk at byte {pos} ({present} of its {declared} bytes present); {read} messages read before it{}",
            if salvaged > 0 {
                format!(", {salvaged} more decompressed from the part present (unchecked: a cut chunk has no CRC to check)")
            } else {
                String::new()
            }
        )
    }

    fn record(&mut self, opcode: u8, data: &[u8], start: u64) {
        if opcode == op::DATA_END {
            // The data section CRC covers every byte before the data end record.
            let calculated = self.data_crc.clone().finalize();
            self.in_summary = true;
            self.summary_at = Some(
                start
                    .saturating_add(RECORD_PREFIX)
                    .saturating_add(data.len() as u64),
            );
            match mcap::parse_record(opcode, data) {
                Ok(Record::DataEnd(end)) => {
                    if end.data_section_crc != 0 && end.data_section_crc != calculated {
                        self.problem(format!(
                            "data section CRC mismatch (the file says {:08x}, its bytes give {calculated:08x}): the file changed after it was written",
                            end.data_section_crc
                        ));
                    }
                }
                _ => self.problem(format!("data end record at byte {start} unreadable")),
            }
            return;
        }
        if !self.in_summary {
            self.data_crc.update(&[opcode]);
            self.data_crc.update(&(data.len() as u64).to_le_bytes());
            self.data_crc.update(data);
        } else if opcode != op::FOOTER {
            self.summary_crc.update(&[opcode]);
            self.summary_crc.update(&(data.len() as u64).to_le_bytes());
            self.summary_crc.update(data);
        }
        if opcode == op::CHUNK {
            self.chunk(data, start);
            return;
        }
        let record = match mcap::parse_record(opcode, data) {
            Ok(r) => r,
            Err(e) => {
                self.problem(format!(
                    "{} record at byte {start} unreadable: {e}; skipped",
                    record_name(opcode)
                ));
                return;
            }
        };
        match record {
            Record::Header(h) => self.out.library = Some(h.library),
            Record::ChunkIndex(_) => self.out.chunk_indexes += 1,
            Record::Statistics(s) => self.out.summary_message_count = Some(s.message_count),
            Record::Metadata(m) => self.out.metadata.push(MetadataRecord {
                name: m.name,
                entries: m.metadata,
            }),
            Record::Footer(f) => {
                self.saw_footer = true;
                self.out.indexed = f.summary_start != 0;
                self.check_summary(&f, data, start);
            }
            Record::Unknown { opcode, .. } if opcode < 0x80 => self.problem(format!(
                "record of unknown opcode 0x{opcode:02x} at byte {start}; skipped"
            )),
            other => self.content_record(other, start),
        }
    }

    /// The footer against the summary section read before it: where it starts, and its CRC
    /// (which covers the summary and the footer up to the CRC field).
    fn check_summary(&mut self, f: &mcap::records::Footer, data: &[u8], start: u64) {
        let Some(summary_at) = self.summary_at else {
            self.problem(format!(
                "footer at byte {start} without a data end record before it: the data section CRC could not be checked"
            ));
            return;
        };
        if f.summary_start == 0 && start != summary_at {
            self.problem(format!(
                "the footer says there is no summary section, yet {} bytes of records lie between the data end and the footer",
                start.saturating_sub(summary_at)
            ));
        } else if f.summary_start != 0 && f.summary_start != summary_at {
            self.problem(format!(
                "the footer puts the summary section at byte {}, it starts at byte {summary_at}",
                f.summary_start
            ));
        }
        if f.summary_crc != 0 {
            let mut crc = self.summary_crc.clone();
            crc.update(&[op::FOOTER]);
            crc.update(&(data.len() as u64).to_le_bytes());
            crc.update(&data[..data.len().min(16)]);
            let calculated = crc.finalize();
            if calculated != f.summary_crc {
                self.problem(format!(
                    "summary section CRC mismatch (the footer says {:08x}, its bytes give {calculated:08x}): the summary changed after it was written",
                    f.summary_crc
                ));
            }
        }
    }

    /// Schemas, channels and messages, at the top level or inside a chunk.
    fn content_record(&mut self, record: Record<'_>, at: u64) {
        match record {
            Record::Schema { header, data } => {
                if header.id == 0 {
                    self.problem(format!("schema record with id 0 near byte {at}; skipped"));
                    return;
                }
                self.schemas.entry(header.id).or_insert_with(|| SchemaInfo {
                    id: header.id,
                    name: header.name,
                    encoding: header.encoding,
                    data: data.into_owned(),
                });
            }
            Record::Channel(c) => {
                if self.channels.contains_key(&c.id) {
                    return;
                }
                let (file_schema_name, schema_encoding) = match self.schemas.get(&c.schema_id) {
                    Some(s) => (s.name.clone(), s.encoding.clone()),
                    None => (String::new(), String::new()),
                };
                // Ours, by the schema record: a protobuf `geartwin.VibrationFrame` channel is
                // the `VibrationFrame` message in another encoding, and is named so here.
                let ours = schemas::by_mcap_schema(&file_schema_name, &schema_encoding);
                let schema_name = ours.map_or(file_schema_name.clone(), |d| d.name.to_string());
                let mut notes = Vec::new();
                if c.schema_id == 0 {
                    notes.push("has no schema".to_string());
                } else if file_schema_name.is_empty() && schema_encoding.is_empty() {
                    notes.push(format!(
                        "refers to schema id {} that the file never defines",
                        c.schema_id
                    ));
                } else if ours.is_none() {
                    notes.push(format!(
                        "has schema `{file_schema_name}`, not one of geartwin's (schemas/)"
                    ));
                    if schema_encoding != "jsonschema" && schema_encoding != "protobuf" {
                        notes.push(format!(
                            "has schema encoding `{schema_encoding}`, not jsonschema or protobuf"
                        ));
                    }
                }
                let expected = ours.map_or(FrameEncoding::Json, |d| d.encoding);
                if c.message_encoding != expected.mcap_message_encoding() {
                    notes.push(format!(
                        "has message encoding `{}`, not {}",
                        c.message_encoding,
                        expected.mcap_message_encoding()
                    ));
                }
                if !notes.is_empty() {
                    self.problem(format!(
                        "channel {} ({}): {}",
                        c.id,
                        c.topic,
                        notes.join("; ")
                    ));
                }
                self.channels.insert(
                    c.id,
                    ChannelInfo {
                        id: c.id,
                        topic: c.topic,
                        schema_name,
                        schema_encoding,
                        message_encoding: c.message_encoding,
                        messages: 0,
                    },
                );
            }
            Record::Message { header, data } => {
                let Some(channel) = self.channels.get_mut(&header.channel_id) else {
                    *self.orphans.entry(header.channel_id).or_insert(0) += 1;
                    return;
                };
                channel.messages += 1;
                let message = RecordedMessage {
                    topic: channel.topic.clone(),
                    schema_name: channel.schema_name.clone(),
                    message_encoding: channel.message_encoding.clone(),
                    channel_id: header.channel_id,
                    sequence: header.sequence,
                    log_time_ns: header.log_time,
                    publish_time_ns: header.publish_time,
                    data: data.into_owned(),
                };
                self.out.message_count += 1;
                *self
                    .out
                    .schema_counts
                    .entry(message.schema_name.clone())
                    .or_insert(0) += 1;
                let t = message.log_time_ns;
                self.out.first_log_time_ns =
                    Some(self.out.first_log_time_ns.map_or(t, |f| f.min(t)));
                self.out.last_log_time_ns = Some(self.out.last_log_time_ns.map_or(t, |l| l.max(t)));
                if (self.keep)(&message) {
                    self.out.messages.push(message);
                }
            }
            _ => {}
        }
    }

    /// One chunk record: decompressed in memory (at most [`MAX_RECORD_BYTES`]), its CRC checked
    /// before any of its records is used; a damaged chunk is skipped whole.
    fn chunk(&mut self, data: &[u8], start: u64) {
        let header = match mcap::parse_record(op::CHUNK, data) {
            Ok(Record::Chunk { header, .. }) => header,
            Ok(_) => return,
            Err(e) => {
                self.problem(format!("chunk at byte {start} unreadable: {e}; skipped"));
                return;
            }
        };
        if header.uncompressed_size > MAX_RECORD_BYTES as u64 {
            self.problem(format!(
                "chunk at byte {start} declares {} bytes uncompressed, above the {MAX_RECORD_BYTES}-byte limit; skipped",
                header.uncompressed_size
            ));
            return;
        }
        if let Some(why) = plain_chunk_damage(data) {
            self.problem(format!(
                "chunk at byte {start} is damaged: {why}; all of its messages skipped"
            ));
            return;
        }
        let mut prefix = [0u8; 9];
        prefix[0] = op::CHUNK;
        prefix[1..].copy_from_slice(&(data.len() as u64).to_le_bytes());
        let mut offset = 0usize;
        let mut fill = |buf: &mut [u8]| -> usize {
            let total = prefix.len() + data.len();
            let n = buf.len().min(total - offset);
            copy_concat(&prefix, data, offset, &mut buf[..n]);
            offset += n;
            n
        };
        let before = self.out.message_count;
        if let Err(what) = self.chunk_records(start, &mut fill, true) {
            let read = self.out.message_count - before;
            self.problem(format!(
                "chunk at byte {start} is damaged: {what}; {} of its messages skipped",
                if read == 0 {
                    "all".to_string()
                } else {
                    format!("those after the first {read}")
                }
            ));
        }
    }

    /// Reads the records of the one chunk record that `fill` supplies (opcode and length first),
    /// with the CRC checked before any record is used when `checked`.
    fn chunk_records(
        &mut self,
        start: u64,
        fill: &mut dyn FnMut(&mut [u8]) -> usize,
        checked: bool,
    ) -> Result<(), String> {
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_start_magic(true)
                .with_skip_end_magic(true)
                .with_prevalidate_chunk_crcs(checked)
                .with_record_length_limit(MAX_RECORD_BYTES),
        );
        let mut eof_sent = false;
        loop {
            match reader.next_event() {
                None => return Ok(()),
                Some(Ok(LinearReadEvent::ReadRequest(need))) => {
                    if eof_sent {
                        return Err("the reader stalled at its end".into());
                    }
                    let buf = reader.insert(need.clamp(1, READ_BLOCK));
                    let n = fill(buf);
                    eof_sent = n == 0;
                    reader.notify_read(n);
                }
                Some(Ok(LinearReadEvent::Record { opcode, data })) => {
                    match mcap::parse_record(opcode, data) {
                        Ok(r) => self.content_record(r, start),
                        Err(e) => self.problem(format!(
                            "chunk at byte {start}: a {} record inside it is unreadable: {e}; skipped",
                            record_name(opcode)
                        )),
                    }
                }
                Some(Err(e)) => {
                    return Err(match e {
                        mcap::McapError::BadChunkCrc { saved, calculated } => format!(
                            "CRC mismatch (the chunk says {saved:08x}, its bytes give {calculated:08x})"
                        ),
                        other => other.to_string(),
                    })
                }
            }
        }
    }

    fn finish(mut self) -> Recording {
        for (id, n) in std::mem::take(&mut self.orphans) {
            self.problem(format!(
                "{n} messages on channel id {id}, which the file never defines; skipped"
            ));
        }
        if self.out.finished {
            if let Some(n) = self.out.summary_message_count {
                if n != self.out.message_count {
                    self.problem(format!(
                        "the summary counts {n} messages, {} were read",
                        self.out.message_count
                    ));
                }
            }
        }
        self.out.schemas = self.schemas.into_values().collect();
        self.out.channels = self.channels.into_values().collect();
        self.out
    }
}

/// In an uncompressed chunk (its body, or the part of it present), a record that runs past the
/// records' declared length, in words. The `mcap` reader subtracts each record's length from what
/// the chunk declares without checking (an overflow panic in debug builds), so such a chunk is
/// not handed to it. `None` for compressed chunks (their records are read from the decompressed
/// bytes, which are checked) and for chunks whose header is not all there.
fn plain_chunk_damage(body: &[u8]) -> Option<String> {
    let u64_at = |at: usize| Some(u64::from_le_bytes(body.get(at..at + 8)?.try_into().ok()?));
    let compression = u32::from_le_bytes(body.get(28..32)?.try_into().ok()?);
    if compression != 0 {
        return None;
    }
    let declared = u64_at(32)?;
    let records = &body[40..];
    let mut at = 0u64;
    while at < declared {
        let left = declared - at;
        if left < RECORD_PREFIX {
            return Some(format!(
                "its records end {left} bytes into a record header (the chunk declares {declared} bytes of records)"
            ));
        }
        let Some(head) = usize::try_from(at).ok().and_then(|a| records.get(a..a + 9)) else {
            return None; // cut by the end of the file: what is there is read
        };
        let len = u64::from_le_bytes(head[1..].try_into().ok()?);
        if len > left - RECORD_PREFIX {
            return Some(format!(
                "a {} record of {len} bytes at byte {at} of its records runs past their declared {declared} bytes",
                record_name(head[0])
            ));
        }
        at += RECORD_PREFIX + len;
    }
    None
}

/// Copies `out.len()` bytes of `prefix ++ data` from `offset` into `out`.
fn copy_concat(prefix: &[u8], data: &[u8], offset: usize, out: &mut [u8]) {
    let mut written = 0;
    if offset < prefix.len() {
        let take = (prefix.len() - offset).min(out.len());
        out[..take].copy_from_slice(&prefix[offset..offset + take]);
        written = take;
    }
    let data_offset = (offset + written).saturating_sub(prefix.len());
    let rest = out.len() - written;
    out[written..].copy_from_slice(&data[data_offset..data_offset + rest]);
}

/// Whether `path` starts with the MCAP magic.
pub fn is_mcap(path: &Path) -> bool {
    let mut head = [0u8; 8];
    File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .is_ok_and(|_| head[..] == *mcap::MAGIC)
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
    let mut out = FrameReading::default();
    let mut index = 0u64;
    let recording = scan_recording(path, |message| {
        if message.schema_name == VIBRATION_FRAME_NAME {
            match message.frame_encoding().decode_frame(&message.data) {
                Ok(frame) => out.frames.push(frame),
                Err(e) => out
                    .problems
                    .push(format!("message {index} on {}: {e}", message.topic)),
            }
        }
        index += 1;
        false
    })?;
    out.problems.extend(recording.problems);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::mcap_file::McapRecorder;
    use crate::stream::schemas::{ALARM_EVENT, DIAGNOSIS, FOXGLOVE_LOG, VIBRATION_FRAME};
    use proptest::prelude::*;

    fn temp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("geartwin-reader-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        dir.join(name)
    }

    /// A file of `n` messages on three topics, flushed every 5 messages; returns the file size
    /// after each flush and the messages written before it.
    fn sample(path: &Path, n: u64) -> Vec<(u64, u64)> {
        let mut rec = McapRecorder::create(path).unwrap();
        let mut meta = BTreeMap::new();
        meta.insert("node".to_string(), "test".to_string());
        rec.write_metadata("geartwin", &meta).unwrap();
        let mut flushes = vec![(rec.file_len().unwrap(), 0)];
        for i in 0..n {
            let (topic, schema) = match i % 3 {
                0 => ("a/vibration", VIBRATION_FRAME),
                1 => ("a/diagnosis", DIAGNOSIS),
                _ => ("a/log", FOXGLOVE_LOG),
            };
            let json = format!("{{\"i\":{i},\"pad\":\"{}\"}}", "x".repeat(i as usize % 50));
            rec.write_schema_message(topic, &schema, json.as_bytes(), 1_000 + i, 2_000 + i)
                .unwrap();
            if i % 5 == 4 {
                rec.flush().unwrap();
                flushes.push((rec.file_len().unwrap(), i + 1));
            }
        }
        rec.finish().unwrap();
        flushes
    }

    #[test]
    fn a_finished_file_reads_back_whole() {
        let path = temp("whole.mcap");
        sample(&path, 31);
        let r = read_recording(&path).unwrap();
        assert!(r.problems.is_empty(), "{:?}", r.problems);
        assert!(r.finished && r.indexed);
        assert_eq!(r.message_count, 31);
        assert_eq!(r.messages.len(), 31);
        assert_eq!(r.summary_message_count, Some(31));
        assert!(r.chunk_indexes >= 6);
        assert_eq!(r.time_range_ns(), Some((1_000, 1_030)));
        assert_eq!(r.duration_ns(), 30);
        let counts: Vec<(&str, u64)> = r
            .channels
            .iter()
            .map(|c| (c.topic.as_str(), c.messages))
            .collect();
        assert_eq!(
            counts,
            [("a/vibration", 11), ("a/diagnosis", 10), ("a/log", 10)]
        );
        assert!(r
            .channels
            .iter()
            .all(|c| c.schema_encoding == "jsonschema" && c.message_encoding == "json"));
        assert_eq!(r.schema_counts["foxglove.Log"], 10);
        assert_eq!(r.metadata_named("geartwin").unwrap()["node"], "test");
        for (i, m) in r.messages.iter().enumerate() {
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            assert_eq!(v["i"], i as u64);
            assert_eq!(m.log_time_ns, 1_000 + i as u64);
            assert_eq!(m.publish_time_ns, 2_000 + i as u64);
        }
        // Sequence numbers count per channel.
        assert_eq!(r.messages[3].sequence, 1);
        assert!(r.library.unwrap().starts_with("geartwin/"));
    }

    #[test]
    fn every_cut_reads_what_was_flushed_before_it() {
        let path = temp("cut-src.mcap");
        let flushes = sample(&path, 23);
        let bytes = std::fs::read(&path).unwrap();
        let mut last = 0;
        // Every third byte, and every byte around each flush.
        let mut points: Vec<usize> = (8..=bytes.len()).step_by(3).collect();
        for (at, _) in &flushes {
            let at = *at as usize;
            points.extend(at.saturating_sub(2)..=at + 2);
        }
        points.push(bytes.len());
        points.retain(|p| (8..=bytes.len()).contains(p));
        points.sort_unstable();
        points.dedup();
        for len in points {
            // A new file each time: rewriting one in place can wait on writeback (ext4).
            let cut = temp(&format!("cut-{len}.mcap"));
            std::fs::write(&cut, &bytes[..len]).unwrap();
            let r = read_recording(&cut).unwrap();
            let _ = std::fs::remove_file(&cut);
            let flushed = flushes
                .iter()
                .filter(|(at, _)| *at as usize <= len)
                .map(|(_, n)| *n)
                .max()
                .unwrap_or(0);
            assert!(
                r.message_count >= flushed,
                "cut at {len}: {} read, {flushed} flushed before",
                r.message_count
            );
            assert!(r.message_count >= last, "cut at {len}");
            last = r.message_count;
            // What is read is exactly the start of what was written.
            for (i, m) in r.messages.iter().enumerate() {
                assert_eq!(m.log_time_ns, 1_000 + i as u64);
            }
            if len < bytes.len() {
                assert!(!r.finished, "cut at {len}");
                assert!(!r.problems.is_empty(), "cut at {len}");
            }
        }
        assert_eq!(last, 23);
    }

    #[test]
    fn a_cut_inside_a_chunk_says_where() {
        let path = temp("where.mcap");
        let flushes = sample(&path, 10);
        let bytes = std::fs::read(&path).unwrap();
        // Just after the first flush: the second chunk has started but is not whole.
        let at = flushes[1].0 as usize + 40;
        let cut = temp("where-cut.mcap");
        std::fs::write(&cut, &bytes[..at]).unwrap();
        let r = read_recording(&cut).unwrap();
        assert_eq!(r.message_count, 5);
        let p = r.problems.join("\n");
        assert!(
            p.contains(&format!(
                "file ends inside a chunk at byte {}",
                flushes[1].0
            )),
            "{p}"
        );
        assert!(p.contains("5 messages read before it"), "{p}");
    }

    #[test]
    fn a_damaged_chunk_is_skipped_and_reading_goes_on() {
        let path = temp("crc.mcap");
        sample(&path, 20);
        let mut bytes = std::fs::read(&path).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let chunk = &summary.chunk_indexes[1];
        let at = (chunk.compressed_data_offset().unwrap() + chunk.compressed_size / 2) as usize;
        bytes[at] ^= 0x40;
        let bad = temp("crc-bad.mcap");
        std::fs::write(&bad, &bytes).unwrap();
        let r = read_recording(&bad).unwrap();
        let p = r.problems.join("\n");
        assert!(
            p.contains(&format!(
                "chunk at byte {} is damaged",
                chunk.chunk_start_offset
            )),
            "{p}"
        );
        assert!(p.contains("data section CRC mismatch"), "{p}");
        assert_eq!(r.message_count, 15, "the other chunks read: {p}");
        assert!(r.finished, "the summary is intact");
        assert!(
            p.contains("the summary counts 20 messages, 15 were read"),
            "{p}"
        );
    }

    #[test]
    fn a_damaged_summary_is_reported() {
        let path = temp("summary.mcap");
        sample(&path, 10);
        let bytes = std::fs::read(&path).unwrap();
        let footer = mcap::read::footer(&bytes).unwrap();
        let bad = temp("summary-bad.mcap");
        // A byte of the first summary record, then the footer's summary start.
        let mut flipped = bytes.clone();
        flipped[footer.summary_start as usize + 12] ^= 0x01;
        std::fs::write(&bad, &flipped).unwrap();
        let r = read_recording(&bad).unwrap();
        assert!(r.finished && r.message_count == 10);
        let p = r.problems.join("\n");
        assert!(p.contains("summary section CRC mismatch"), "{p}");
        let mut moved = bytes.clone();
        let at = bytes.len() - 8 - 20;
        moved[at] ^= 0x01;
        std::fs::write(&bad, &moved).unwrap();
        let p = read_recording(&bad).unwrap().problems.join("\n");
        assert!(
            p.contains("the footer puts the summary section at byte"),
            "{p}"
        );
        assert!(p.contains("summary section CRC mismatch"), "{p}");
    }

    #[test]
    fn channels_of_unknown_schemas_are_reported() {
        let path = temp("unknown.mcap");
        let mut rec = McapRecorder::create(&path).unwrap();
        rec.write_json("x/thing", "Thing", "{}", b"{}", 5).unwrap();
        rec.write_schema_message("x/alarm", &ALARM_EVENT, b"{}", 6, 6)
            .unwrap();
        rec.finish().unwrap();
        let r = read_recording(&path).unwrap();
        assert_eq!(r.message_count, 2);
        assert_eq!(r.problems.len(), 1, "{:?}", r.problems);
        assert!(r.problems[0].contains("`Thing`, not one of geartwin's"));
    }

    #[test]
    fn what_is_not_mcap_is_an_error() {
        for (name, bytes) in [
            ("empty.mcap", &b""[..]),
            ("short.mcap", &b"\x89MC"[..]),
            ("text.mcap", &b"hello, this is not a recording"[..]),
        ] {
            let path = temp(name);
            std::fs::write(&path, bytes).unwrap();
            let e = read_recording(&path).unwrap_err();
            assert!(matches!(e, RecordError::NotMcap { .. }), "{name}: {e}");
        }
        assert!(matches!(
            read_recording(&temp("missing.mcap")).unwrap_err(),
            RecordError::Io { .. }
        ));
    }

    #[test]
    fn huge_length_fields_are_reported_not_allocated() {
        let path = temp("huge.mcap");
        let cases: Vec<Vec<u8>> = vec![
            // A chunk claiming 2^64-1 bytes.
            [mcap::MAGIC, &[op::CHUNK], &u64::MAX.to_le_bytes()].concat(),
            // A header claiming 2^40 bytes.
            [
                mcap::MAGIC,
                &[op::HEADER],
                &(1u64 << 40).to_le_bytes(),
                b"abc",
            ]
            .concat(),
            // A whole chunk record whose header claims 2^60 bytes uncompressed.
            {
                let mut body = Vec::new();
                body.extend_from_slice(&0u64.to_le_bytes());
                body.extend_from_slice(&0u64.to_le_bytes());
                body.extend_from_slice(&(1u64 << 60).to_le_bytes());
                body.extend_from_slice(&0u32.to_le_bytes());
                body.extend_from_slice(&4u32.to_le_bytes());
                body.extend_from_slice(b"zstd");
                body.extend_from_slice(&8u64.to_le_bytes());
                body.extend_from_slice(&[0u8; 8]);
                [
                    mcap::MAGIC,
                    &[op::CHUNK],
                    &(body.len() as u64).to_le_bytes(),
                    &body,
                ]
                .concat()
            },
            // A chunk whose compressed size claims more than the record holds.
            {
                let mut body = Vec::new();
                body.extend_from_slice(&[0u8; 28]);
                body.extend_from_slice(&0u32.to_le_bytes());
                body.extend_from_slice(&u64::MAX.to_le_bytes());
                [
                    mcap::MAGIC,
                    &[op::CHUNK],
                    &(body.len() as u64).to_le_bytes(),
                    &body,
                ]
                .concat()
            },
        ];
        for (i, bytes) in cases.iter().enumerate() {
            std::fs::write(&path, bytes).unwrap();
            let r = read_recording(&path).unwrap();
            assert_eq!(r.message_count, 0, "case {i}");
            assert!(!r.problems.is_empty(), "case {i}");
            assert!(!r.has_content(), "case {i}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        #[test]
        fn garbage_after_the_magic_never_panics(tail in proptest::collection::vec(any::<u8>(), 0..2000)) {
            let path = temp("garbage.mcap");
            std::fs::write(&path, [mcap::MAGIC, &tail].concat()).unwrap();
            let r = read_recording(&path).unwrap();
            prop_assert!(r.bytes_read <= r.file_len);
        }

        #[test]
        fn damaged_files_never_panic(flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..8)) {
            let src = temp("damage-src.mcap");
            if !src.exists() {
                sample(&src, 12);
            }
            let mut bytes = std::fs::read(&src).unwrap();
            let n = bytes.len();
            for (at, x) in flips {
                bytes[8 + at % (n - 8)] ^= x | 1;
            }
            let path = temp("damaged.mcap");
            std::fs::write(&path, &bytes).unwrap();
            let r = read_recording(&path).unwrap();
            prop_assert!(r.message_count <= 12 || !r.problems.is_empty());
        }
    }
}
