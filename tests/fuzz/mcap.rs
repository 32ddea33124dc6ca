//! Target `mcap`: the tolerant MCAP reader on damaged copies of a real recording.
//!
//! Two sources: `recordings/pinion40.mcap` as the node wrote it (zstd chunks, every CRC set), and
//! a copy with its chunks stored uncompressed and without CRCs, so that damage inside a chunk
//! reaches the parsing of the records in it instead of stopping at the chunk's CRC.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use geartwin::record::reader::{read_recording, scan_recording, Recording, MAX_RECORD_BYTES};
use geartwin::record::RecordError;
use mcap::records::op;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use proptest::prelude::*;

use crate::support::{self, guard, run, tally};

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// A recording to damage, with what reading it whole gives.
pub struct Source {
    pub name: &'static str,
    pub bytes: Vec<u8>,
    pub messages: u64,
    /// Whether every byte is covered by a CRC the reader checks (then any damage is reported).
    pub checked: bool,
}

/// `recordings/pinion40.mcap`.
pub fn original() -> &'static Source {
    static S: OnceLock<Source> = OnceLock::new();
    S.get_or_init(|| {
        let path = support::repo().join("recordings/pinion40.mcap");
        let bytes = std::fs::read(&path).expect("recordings/pinion40.mcap");
        source("pinion40", bytes, true)
    })
}

/// pinion40 with uncompressed, CRC-less chunks (the data section CRC cleared to match).
pub fn uncompressed() -> &'static Source {
    static S: OnceLock<Source> = OnceLock::new();
    S.get_or_init(|| source("pinion40-raw", decompress_chunks(&original().bytes), false))
}

fn source(name: &'static str, bytes: Vec<u8>, checked: bool) -> Source {
    let path = scratch().join(format!("{name}.mcap"));
    std::fs::write(&path, &bytes).expect("write");
    let r = read_recording(&path).expect("the source reads");
    assert!(r.problems.is_empty(), "{name}: {:?}", r.problems);
    assert!(r.finished && r.message_count > 0, "{name}");
    let _ = std::fs::remove_file(&path);
    Source {
        name,
        bytes,
        messages: r.message_count,
        checked,
    }
}

fn scratch() -> &'static Path {
    static D: OnceLock<PathBuf> = OnceLock::new();
    D.get_or_init(|| support::temp_dir("mcap"))
}

/// One top-level record: where it starts, its opcode and the length of its body.
#[derive(Debug, Clone, Copy)]
pub struct RecordAt {
    pub offset: usize,
    pub opcode: u8,
    pub len: usize,
}

/// The top-level records of a file, as far as their lengths hold.
pub fn records(bytes: &[u8]) -> Vec<RecordAt> {
    let mut out = Vec::new();
    let mut at = MAGIC.len();
    while at + 9 <= bytes.len() {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().expect("8 bytes"));
        let Some(end) = usize::try_from(len)
            .ok()
            .and_then(|l| (at + 9).checked_add(l))
        else {
            break;
        };
        if end > bytes.len() {
            break;
        }
        out.push(RecordAt {
            offset: at,
            opcode: bytes[at],
            len: end - at - 9,
        });
        at = end;
    }
    out
}

fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
    let mut out = vec![opcode];
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(body);
    out
}

/// The records inside one chunk record (opcode, length and body each), decompressed.
fn chunk_contents(chunk_record: &[u8]) -> Vec<u8> {
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true),
    );
    let mut fed = 0;
    let mut out = Vec::new();
    while let Some(event) = reader.next_event() {
        match event.expect("the original chunk reads") {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(chunk_record.len() - fed);
                reader
                    .insert(n)
                    .copy_from_slice(&chunk_record[fed..fed + n]);
                reader.notify_read(n);
                fed += n;
            }
            LinearReadEvent::Record { opcode, data } => out.extend(record(opcode, data)),
        }
    }
    out
}

/// Rewrites every chunk uncompressed with CRC 0, clears the data section CRC, and moves the
/// footer's offsets and summary CRC to the new layout.
fn decompress_chunks(bytes: &[u8]) -> Vec<u8> {
    let recs = records(bytes);
    let mut out = MAGIC.to_vec();
    let mut summary_start = 0;
    let mut shift: i64 = 0;
    for r in &recs {
        let whole = &bytes[r.offset..r.offset + 9 + r.len];
        let body = &whole[9..];
        match r.opcode {
            op::CHUNK => {
                let inner = chunk_contents(whole);
                let mut b = Vec::new();
                b.extend_from_slice(&body[..16]); // message start and end time
                b.extend_from_slice(&(inner.len() as u64).to_le_bytes());
                b.extend_from_slice(&0u32.to_le_bytes()); // no CRC
                b.extend_from_slice(&0u32.to_le_bytes()); // compression ""
                b.extend_from_slice(&(inner.len() as u64).to_le_bytes());
                b.extend_from_slice(&inner);
                let new = record(op::CHUNK, &b);
                shift += new.len() as i64 - whole.len() as i64;
                out.extend(new);
            }
            op::DATA_END => {
                out.extend(record(op::DATA_END, &0u32.to_le_bytes()));
                summary_start = out.len();
            }
            op::FOOTER => {
                let moved = |at: usize| {
                    let v = u64::from_le_bytes(body[at..at + 8].try_into().expect("8"));
                    if v == 0 {
                        0
                    } else {
                        (v as i64 + shift) as u64
                    }
                };
                let (start, offsets) = (moved(0), moved(8));
                assert_eq!(
                    start as usize, summary_start,
                    "the summary follows the data end"
                );
                let mut b = Vec::new();
                b.extend_from_slice(&start.to_le_bytes());
                b.extend_from_slice(&offsets.to_le_bytes());
                let mut crc = crc32fast::Hasher::new();
                crc.update(&out[summary_start..]);
                crc.update(&[op::FOOTER]);
                crc.update(&20u64.to_le_bytes());
                crc.update(&b);
                b.extend_from_slice(&crc.finalize().to_le_bytes());
                out.extend(record(op::FOOTER, &b));
            }
            _ => out.extend_from_slice(whole),
        }
    }
    out.extend_from_slice(MAGIC);
    out
}

// ---------------------------------------------------------------------------------------------
// Mutations

/// Which length field of a record to inflate.
#[derive(Debug, Clone, Copy)]
pub enum Field {
    /// The record's own length (after the opcode).
    Record,
    /// A chunk's uncompressed size.
    Uncompressed,
    /// A chunk's compressed size.
    Compressed,
    /// The `k`-th u32 length prefix found in the body (strings, byte arrays, maps), also of
    /// the records inside an uncompressed chunk.
    Prefix(usize),
    /// The u64 length of the `k`-th record inside an uncompressed chunk.
    Inner(usize),
}

/// What to write into it.
#[derive(Debug, Clone, Copy)]
pub enum Value {
    Max,
    Huge,
    AtLimit,
    AboveLimit,
    FileLen,
    PlusOne,
    MinusOne,
    Zero,
    Double,
}

/// One mutation of a recording; positions are taken modulo the file or its record list.
#[derive(Debug, Clone)]
pub enum McapMut {
    /// XOR one byte.
    Flip { at: usize, mask: u8 },
    /// XOR one byte of a chosen record (small records are as likely as the big chunks).
    FlipIn { record: usize, at: usize, mask: u8 },
    /// Keep only the first `at` bytes.
    Truncate { at: usize },
    /// Cut the file inside a record.
    TruncateIn { record: usize, at: usize },
    /// Copy a span of the file over, or in front of, another place.
    Splice {
        from: usize,
        len: usize,
        to: usize,
        insert: bool,
    },
    /// Copy a whole record in front of another.
    CopyRecord { record: usize, before: usize },
    /// Remove a whole record.
    DropRecord { record: usize },
    /// Write a length field.
    Inflate {
        record: usize,
        field: Field,
        value: Value,
    },
}

impl McapMut {
    fn copies(&self) -> bool {
        matches!(self, McapMut::Splice { .. } | McapMut::CopyRecord { .. })
    }
}

// The corpus's recipe format: a source name on the first line, then one mutation a line, e.g.
// `flip 1234 0x40`, `inflate 3 uncompressed above-limit`, `splice 10 100 5000 insert`.

impl std::fmt::Display for McapMut {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            McapMut::Flip { at, mask } => write!(f, "flip {at} {mask:#04x}"),
            McapMut::FlipIn { record, at, mask } => write!(f, "flip-in {record} {at} {mask:#04x}"),
            McapMut::Truncate { at } => write!(f, "truncate {at}"),
            McapMut::TruncateIn { record, at } => write!(f, "truncate-in {record} {at}"),
            McapMut::Splice {
                from,
                len,
                to,
                insert,
            } => write!(
                f,
                "splice {from} {len} {to} {}",
                if *insert { "insert" } else { "over" }
            ),
            McapMut::CopyRecord { record, before } => write!(f, "copy-record {record} {before}"),
            McapMut::DropRecord { record } => write!(f, "drop-record {record}"),
            McapMut::Inflate {
                record,
                field,
                value,
            } => {
                let field = match field {
                    Field::Record => "record".to_string(),
                    Field::Uncompressed => "uncompressed".to_string(),
                    Field::Compressed => "compressed".to_string(),
                    Field::Prefix(k) => format!("prefix:{k}"),
                    Field::Inner(k) => format!("inner:{k}"),
                };
                write!(f, "inflate {record} {field} {}", value_name(*value))
            }
        }
    }
}

const VALUES: [(Value, &str); 9] = [
    (Value::Max, "max"),
    (Value::Huge, "huge"),
    (Value::AtLimit, "at-limit"),
    (Value::AboveLimit, "above-limit"),
    (Value::FileLen, "file-len"),
    (Value::PlusOne, "plus-one"),
    (Value::MinusOne, "minus-one"),
    (Value::Zero, "zero"),
    (Value::Double, "double"),
];

fn value_name(v: Value) -> &'static str {
    VALUES
        .iter()
        .find(|(x, _)| std::mem::discriminant(x) == std::mem::discriminant(&v))
        .map_or("?", |(_, n)| n)
}

impl std::str::FromStr for McapMut {
    type Err = String;

    fn from_str(line: &str) -> Result<Self, String> {
        let w: Vec<&str> = line.split_whitespace().collect();
        let num = |i: usize| -> Result<usize, String> {
            let t = w
                .get(i)
                .ok_or_else(|| format!("`{line}`: word {i} missing"))?;
            match t.strip_prefix("0x") {
                Some(hex) => usize::from_str_radix(hex, 16),
                None => t.parse(),
            }
            .map_err(|e| format!("`{line}`: {e}"))
        };
        let mask = |i: usize| -> Result<u8, String> {
            u8::try_from(num(i)?).map_err(|e| format!("`{line}`: {e}"))
        };
        Ok(match w.first().copied() {
            Some("flip") => McapMut::Flip {
                at: num(1)?,
                mask: mask(2)?,
            },
            Some("flip-in") => McapMut::FlipIn {
                record: num(1)?,
                at: num(2)?,
                mask: mask(3)?,
            },
            Some("truncate") => McapMut::Truncate { at: num(1)? },
            Some("truncate-in") => McapMut::TruncateIn {
                record: num(1)?,
                at: num(2)?,
            },
            Some("splice") => McapMut::Splice {
                from: num(1)?,
                len: num(2)?,
                to: num(3)?,
                insert: w.get(4) == Some(&"insert"),
            },
            Some("copy-record") => McapMut::CopyRecord {
                record: num(1)?,
                before: num(2)?,
            },
            Some("drop-record") => McapMut::DropRecord { record: num(1)? },
            Some("inflate") => {
                let field = match w.get(2).copied().unwrap_or("") {
                    "record" => Field::Record,
                    "uncompressed" => Field::Uncompressed,
                    "compressed" => Field::Compressed,
                    other => match other.split_once(':') {
                        Some(("prefix", k)) => {
                            Field::Prefix(k.parse().map_err(|e| format!("{e}"))?)
                        }
                        Some(("inner", k)) => Field::Inner(k.parse().map_err(|e| format!("{e}"))?),
                        _ => return Err(format!("`{line}`: no field `{other}`")),
                    },
                };
                let name = w.get(3).copied().unwrap_or("");
                let value = VALUES
                    .iter()
                    .find(|(_, n)| *n == name)
                    .map(|(v, _)| *v)
                    .ok_or_else(|| format!("`{line}`: no value `{name}`"))?;
                McapMut::Inflate {
                    record: num(1)?,
                    field,
                    value,
                }
            }
            _ => return Err(format!("`{line}`: no such mutation")),
        })
    }
}

/// A recipe's text.
pub fn recipe(source: &Source, muts: &[McapMut]) -> String {
    let mut out = format!("{}\n", source.name);
    for m in muts {
        out.push_str(&format!("{m}\n"));
    }
    out
}

/// The source and mutations of a recipe (`#` starts a comment line).
pub fn parse_recipe(text: &str) -> Result<(&'static Source, Vec<McapMut>), String> {
    let mut lines = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'));
    let source = match lines.next() {
        Some("pinion40") => original(),
        Some("pinion40-raw") => uncompressed(),
        other => return Err(format!("no source {other:?} (pinion40, pinion40-raw)")),
    };
    let muts = lines.map(str::parse).collect::<Result<Vec<_>, _>>()?;
    Ok((source, muts))
}

/// Applies a recipe and reads the result with every check.
pub fn replay_recipe(source: &'static Source, muts: &[McapMut], path: &Path) {
    let mut bytes = source.bytes.clone();
    apply(&mut bytes, muts);
    let copies = muts.iter().filter(|m| m.copies()).count() as u64;
    let damaged = source.checked && bytes != source.bytes;
    read_checked(&bytes, path, damaged, source.messages * (1 + copies));
}

fn field() -> impl Strategy<Value = Field> {
    prop_oneof![
        3 => Just(Field::Record),
        2 => Just(Field::Uncompressed),
        2 => Just(Field::Compressed),
        3 => (0..32usize).prop_map(Field::Prefix),
        2 => (0..64usize).prop_map(Field::Inner),
    ]
}

fn value() -> impl Strategy<Value = Value> {
    prop::sample::select(vec![
        Value::Max,
        Value::Huge,
        Value::AtLimit,
        Value::AboveLimit,
        Value::FileLen,
        Value::PlusOne,
        Value::MinusOne,
        Value::Zero,
        Value::Double,
    ])
}

pub fn mcap_mut() -> impl Strategy<Value = McapMut> {
    prop_oneof![
        3 => (any::<usize>(), 1..=255u8).prop_map(|(at, mask)| McapMut::Flip { at, mask }),
        4 => (any::<usize>(), any::<usize>(), 1..=255u8)
            .prop_map(|(record, at, mask)| McapMut::FlipIn { record, at, mask }),
        2 => any::<usize>().prop_map(|at| McapMut::Truncate { at }),
        2 => (any::<usize>(), any::<usize>()).prop_map(|(record, at)| McapMut::TruncateIn { record, at }),
        1 => (any::<usize>(), 1..4096usize, any::<usize>(), any::<bool>())
            .prop_map(|(from, len, to, insert)| McapMut::Splice { from, len, to, insert }),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(record, before)| McapMut::CopyRecord { record, before }),
        1 => any::<usize>().prop_map(|record| McapMut::DropRecord { record }),
        4 => (any::<usize>(), field(), value())
            .prop_map(|(record, field, value)| McapMut::Inflate { record, field, value }),
    ]
}

/// Applies the mutations in order.
pub fn apply(bytes: &mut Vec<u8>, muts: &[McapMut]) {
    for m in muts {
        let n = bytes.len();
        if n == 0 {
            return;
        }
        let recs = records(bytes);
        let pick = |i: usize| (!recs.is_empty()).then(|| recs[i % recs.len()]);
        match *m {
            McapMut::Flip { at, mask } => bytes[at % n] ^= mask,
            McapMut::FlipIn { record, at, mask } => {
                if let Some(r) = pick(record) {
                    bytes[r.offset + at % (9 + r.len)] ^= mask;
                }
            }
            McapMut::Truncate { at } => bytes.truncate(at % n),
            McapMut::TruncateIn { record, at } => {
                if let Some(r) = pick(record) {
                    bytes.truncate(r.offset + at % (9 + r.len));
                }
            }
            McapMut::Splice {
                from,
                len,
                to,
                insert,
            } => {
                let a = from % n;
                let span = bytes[a..(a + len).min(n)].to_vec();
                let t = to % n;
                if insert {
                    bytes.splice(t..t, span);
                } else {
                    let end = (t + span.len()).min(n);
                    bytes.splice(t..end, span[..end - t].iter().copied());
                }
            }
            McapMut::CopyRecord { record, before } => {
                if let (Some(r), Some(b)) = (pick(record), pick(before)) {
                    let whole = bytes[r.offset..r.offset + 9 + r.len].to_vec();
                    bytes.splice(b.offset..b.offset, whole);
                }
            }
            McapMut::DropRecord { record } => {
                if let Some(r) = pick(record) {
                    bytes.drain(r.offset..r.offset + 9 + r.len);
                }
            }
            McapMut::Inflate {
                record,
                field,
                value,
            } => {
                if let Some(r) = pick(record) {
                    inflate(bytes, r, field, value);
                }
            }
        }
    }
}

fn inflate(bytes: &mut [u8], r: RecordAt, field: Field, value: Value) {
    let body = r.offset + 9;
    let chunk_compression_len = || -> Option<usize> {
        let at = body + 28;
        (r.opcode == op::CHUNK && at + 4 <= bytes.len())
            .then(|| u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4")) as usize)
    };
    // (offset, width) of the field.
    let place = match field {
        Field::Record => Some((r.offset + 1, 8)),
        Field::Uncompressed if r.opcode == op::CHUNK => Some((body + 16, 8)),
        Field::Compressed => chunk_compression_len()
            .map(|c| (body + 32 + c, 8))
            .filter(|(at, _)| at + 8 <= body + r.len),
        Field::Prefix(k) => {
            let p = prefixes(&bytes[body..body + r.len], r.opcode);
            (!p.is_empty()).then(|| (body + p[k % p.len()], 4))
        }
        Field::Inner(k) => {
            let inner = inner_records(&bytes[body..body + r.len]);
            (!inner.is_empty()).then(|| (body + inner[k % inner.len()].0 + 1, 8))
        }
        _ => None,
    };
    let Some((at, width)) = place else {
        return;
    };
    let old = if width == 8 {
        u64::from_le_bytes(bytes[at..at + 8].try_into().expect("8"))
    } else {
        u64::from(u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4")))
    };
    let max = if width == 8 {
        u64::MAX
    } else {
        u64::from(u32::MAX)
    };
    let new = match value {
        Value::Max => max,
        Value::Huge => 1 << 40,
        Value::AtLimit => MAX_RECORD_BYTES as u64,
        Value::AboveLimit => MAX_RECORD_BYTES as u64 + 1,
        Value::FileLen => bytes.len() as u64,
        Value::PlusOne => old.wrapping_add(1),
        Value::MinusOne => old.wrapping_sub(1),
        Value::Zero => 0,
        Value::Double => old.wrapping_mul(2),
    }
    .min(max);
    if width == 8 {
        bytes[at..at + 8].copy_from_slice(&new.to_le_bytes());
    } else {
        bytes[at..at + 4].copy_from_slice(&(new as u32).to_le_bytes());
    }
}

/// Where the u32 length prefixes (strings, byte arrays, maps) of a record body are, for the
/// records whose layout is known (header, schema, channel, metadata; in an uncompressed chunk,
/// those of the records inside it), at most 32.
fn prefixes(body: &[u8], opcode: u8) -> Vec<usize> {
    let u32_at = |at: usize| -> Option<usize> {
        Some(u32::from_le_bytes(body.get(at..at + 4)?.try_into().ok()?) as usize)
    };
    let mut out = Vec::new();
    // `count` length-prefixed strings from `at`; returns the offset after them.
    let strings = |mut at: usize, count: usize, out: &mut Vec<usize>| -> Option<usize> {
        for _ in 0..count {
            let len = u32_at(at)?;
            out.push(at);
            at = at.checked_add(4 + len)?;
        }
        Some(at)
    };
    match opcode {
        op::HEADER => {
            strings(0, 2, &mut out);
        }
        op::SCHEMA => {
            strings(2, 3, &mut out);
        }
        op::CHANNEL => {
            if let Some(at) = strings(4, 2, &mut out) {
                out.push(at); // the metadata map's byte length
            }
        }
        op::METADATA => {
            if let Some(at) = strings(0, 1, &mut out) {
                out.push(at);
            }
        }
        op::CHUNK => {
            for (at, opc, len) in inner_records(body) {
                let inner = &body[at + 9..at + 9 + len];
                out.extend(prefixes(inner, opc).into_iter().map(|p| at + 9 + p));
                if out.len() >= 32 {
                    break;
                }
            }
        }
        _ => {}
    }
    out.truncate(32);
    out
}

/// The records inside an uncompressed chunk's body, as far as their lengths hold: (offset in
/// the body, opcode, length), at most 64.
fn inner_records(body: &[u8]) -> Vec<(usize, u8, usize)> {
    let mut out = Vec::new();
    let Some(c) = body
        .get(28..32)
        .map(|b| u32::from_le_bytes(b.try_into().expect("4")))
    else {
        return out;
    };
    if c != 0 {
        return out;
    }
    let mut at = 40;
    while at + 9 <= body.len() && out.len() < 64 {
        let len = u64::from_le_bytes(body[at + 1..at + 9].try_into().expect("8"));
        let Some(end) = usize::try_from(len)
            .ok()
            .and_then(|l| (at + 9).checked_add(l))
        else {
            break;
        };
        if end > body.len() {
            break;
        }
        out.push((at, body[at], end - at - 9));
        at = end;
    }
    out
}

// ---------------------------------------------------------------------------------------------
// The contract

/// What any reading of any file must give.
pub fn check_recording(r: &Recording, kept_all: bool, most: u64) {
    assert!(
        r.bytes_read <= r.file_len,
        "read {} of {} bytes",
        r.bytes_read,
        r.file_len
    );
    assert!(r.messages.len() as u64 <= r.message_count);
    if kept_all {
        assert_eq!(r.messages.len() as u64, r.message_count);
    } else {
        assert!(r.messages.is_empty());
    }
    assert!(
        r.message_count <= most,
        "{} messages read, at most {most} could be there",
        r.message_count
    );
    let on_channels: u64 = r.channels.iter().map(|c| c.messages).sum();
    assert_eq!(on_channels, r.message_count, "messages on channels");
    assert_eq!(
        r.schema_counts.values().sum::<u64>(),
        r.message_count,
        "messages per schema"
    );
    match r.time_range_ns() {
        Some((a, b)) => assert!(a <= b && r.message_count > 0),
        None => assert_eq!(r.message_count, 0),
    }
    assert!(
        r.problems.iter().all(|p| !p.trim().is_empty()),
        "an empty problem"
    );
    if r.finished {
        assert!(
            r.bytes_read + 8 == r.file_len,
            "finished, {} of {} bytes read",
            r.bytes_read,
            r.file_len
        );
    }
}

/// Reads `bytes` from a file both ways and checks the answers; `damaged` when the bytes differ
/// from the source's and every byte of the source is CRC-checked.
pub fn read_checked(bytes: &[u8], path: &Path, damaged: bool, most: u64) {
    std::fs::write(path, bytes).expect("write the damaged file");
    let all = read_recording(path);
    let none = scan_recording(path, |_| false);
    match (&all, &none) {
        (Ok(a), Ok(b)) => {
            check_recording(a, true, most);
            check_recording(b, false, most);
            assert_eq!(
                a.message_count, b.message_count,
                "read and scan count alike"
            );
            assert_eq!(
                a.problems, b.problems,
                "read and scan see the same problems"
            );
            if damaged {
                assert!(!a.problems.is_empty(), "damage went unreported");
            }
        }
        (Err(a), Err(b)) => {
            assert_eq!(a.to_string(), b.to_string());
            assert!(matches!(a, RecordError::NotMcap { .. }), "{a}");
            assert!(!a.to_string().trim().is_empty());
            assert!(
                bytes.len() < 8 || &bytes[..8] != MAGIC,
                "an error for a file with the magic: {a}"
            );
        }
        _ => panic!("read and scan disagree: {all:?} / {none:?}"),
    }
}

// ---------------------------------------------------------------------------------------------
// The properties

fn damage(source: &'static Source, block: &'static str) {
    let strategy = prop::collection::vec(mcap_mut(), 1..5);
    let path = scratch().join(format!("{block}-{:?}.mcap", std::thread::current().id()));
    let rss_before = support::rss_kib();
    run(block, support::mcap_cases(), strategy, |muts| {
        guard("mcap", "txt", recipe(source, &muts).as_bytes(), || {
            replay_recipe(source, &muts, &path);
            // A reading keeps what it reads and nothing else: the process does not grow.
            let rss = support::rss_kib();
            assert!(
                rss < rss_before + 1024 * 1024,
                "RSS {rss} KiB after a read, {rss_before} KiB before the block"
            );
        });
        tally(block, 1);
    });
    let _ = std::fs::remove_file(&path);
}

/// pinion40 as written, damaged: no panic, bounded memory, every damage reported, never more
/// messages than the file can hold.
#[test]
fn mcap_reader_on_damaged_recording() {
    damage(original(), "mcap.compressed");
}

/// pinion40 with plain chunks and no CRCs, damaged: the records inside chunks are parsed
/// damaged.
#[test]
fn mcap_reader_on_damaged_plain_chunks() {
    damage(uncompressed(), "mcap.plain");
}
