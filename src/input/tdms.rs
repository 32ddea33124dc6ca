//! NI TDMS files (LabVIEW, NI DAQ software, `nptdms`), non-interleaved and non-DAQmx.
//!
//! * Each numeric channel `/'group'/'channel'` (i8 … u64, f32, f64, with or without unit) is
//!   a column named by its channel name; `group/channel` selects it too, and is its column
//!   name when two groups hold a channel of that name. Data of all segments is concatenated.
//! * Skipped, and listed with the reason when a name is not found: string, boolean, timestamp
//!   and complex channels, and channels that never carry data.
//! * [`SignalFile::fs_hz`] is 1/`wf_increment` of the selected channels that state it (they
//!   must agree); `None` when none does.
//! * Refused with the reason: interleaved raw data, DAQmx raw data (format-changing scalers),
//!   `.tdms_index` files, and files whose segments end before their stated length (truncated).
//!   A final segment with the "unfinished" length 0xFFFF_FFFF_FFFF_FFFF runs to the file's end.
//!
//! # Why not the `tdms` crate
//!
//! `tdms` 0.3.0 describes itself as a work in progress with most channel types "untested",
//! lists groups and channels per segment only and unwraps on index data; this reader is small
//! and covers the layout that NI software and `nptdms` write for plain acquisitions.

use super::bytes::{decode, Num, Reader};
use super::{
    finish, pick, ColumnSelector, FileFormat, InputError, Offer, SignalChannel, SignalFile,
};
use std::collections::HashMap;
use std::path::Path;

/// Table-of-contents flags of a segment's lead-in.
const TOC_META_DATA: u32 = 1 << 1;
const TOC_NEW_OBJ_LIST: u32 = 1 << 2;
const TOC_RAW_DATA: u32 = 1 << 3;
const TOC_INTERLEAVED: u32 = 1 << 5;
const TOC_BIG_ENDIAN: u32 = 1 << 6;
const TOC_DAQMX: u32 = 1 << 7;
/// Lead-in length.
const LEAD_IN: usize = 28;
/// Raw data index values with a special meaning.
const NO_RAW_DATA: u32 = 0xffff_ffff;
const SAME_AS_BEFORE: u32 = 0;
const DAQMX_INDEX: [u32; 2] = [0x6912_0000, 0x6913_0000];
/// The string data type.
const TDS_STRING: u32 = 0x20;

/// A channel's raw data index: its data type and its bytes per chunk.
#[derive(Debug, Clone, Copy)]
struct Index {
    ty: u32,
    bytes: usize,
}

/// A channel as the file describes it.
#[derive(Debug, Default)]
struct Channel {
    group: String,
    name: String,
    /// The latest raw data index.
    index: Option<Index>,
    /// `wf_increment` (s), if stated.
    increment: Option<f64>,
    /// Where its data lies: (offset, index) per chunk.
    chunks: Vec<(usize, Index, bool)>,
}

/// What the reader knows after the segments read so far.
#[derive(Debug, Default)]
struct State {
    channels: Vec<Channel>,
    by_path: HashMap<String, usize>,
    /// Channels with raw data in the current segment, in data order.
    active: Vec<usize>,
}

/// Reads the selected channels of a TDMS file (module docs).
pub(super) fn read(path: &Path, select: &[ColumnSelector]) -> Result<SignalFile, InputError> {
    let bad = |reason: String| InputError::Format {
        path: path.to_path_buf(),
        format: FileFormat::Tdms,
        reason,
    };
    let bytes = std::fs::read(path).map_err(|source| InputError::Io {
        path: path.to_path_buf(),
        what: "cannot read".into(),
        source,
    })?;
    let state = parse_file(&bytes).map_err(bad)?;
    let (offers, ids, skipped) = catalog(&state);
    let picked = pick(path, FileFormat::Tdms, &offers, &skipped, select)?;
    let chosen: Vec<&Channel> = picked.iter().map(|&i| &state.channels[ids[i]]).collect();
    let fs_hz = sample_rate(path, &chosen)?;
    let columns = picked
        .iter()
        .zip(&chosen)
        .map(|(&i, ch)| SignalChannel {
            name: offers[i].name.clone(),
            samples: values(&bytes, ch),
        })
        .collect();
    finish(path, FileFormat::Tdms, columns, fs_hz)
}

/// Walks all segments.
fn parse_file(bytes: &[u8]) -> Result<State, String> {
    if bytes.starts_with(b"TDSh") {
        return Err("this is a .tdms_index file; read the .tdms file beside it".into());
    }
    let mut state = State::default();
    let mut pos = 0;
    while pos < bytes.len() {
        pos = segment(bytes, pos, &mut state).map_err(|e| format!("segment at byte {pos}: {e}"))?;
    }
    Ok(state)
}

/// Reads the segment at `pos`; returns where the next one starts.
fn segment(bytes: &[u8], pos: usize, state: &mut State) -> Result<usize, String> {
    let mut lead = Reader::new(&bytes[pos..], false);
    if lead.take(4)? != b"TDSm" {
        return Err("no `TDSm` lead-in".into());
    }
    let toc = lead.u32()?;
    let mut lead = Reader::new(&bytes[pos + 8..], toc & TOC_BIG_ENDIAN != 0);
    let _version = lead.u32()?;
    let (next, raw) = (lead.u64()?, lead.u64()?);
    let start = pos + LEAD_IN;
    let end = if next == u64::MAX {
        bytes.len()
    } else {
        segment_end(start, next, bytes.len())?
    };
    if toc & (TOC_DAQMX | TOC_INTERLEAVED) != 0 {
        return Err("DAQmx or interleaved raw data is not supported".into());
    }
    let raw_start = usize::try_from(raw)
        .ok()
        .and_then(|r| start.checked_add(r))
        .filter(|&r| r <= end)
        .ok_or_else(|| format!("raw data offset {raw} lies beyond the segment's end"))?;
    let big = toc & TOC_BIG_ENDIAN != 0;
    if toc & TOC_META_DATA != 0 {
        let meta = Reader::new(&bytes[start..raw_start], big);
        metadata(meta, toc & TOC_NEW_OBJ_LIST != 0, state)?;
    }
    if toc & TOC_RAW_DATA != 0 {
        raw_chunks(raw_start, end, big, state)?;
    }
    Ok(end)
}

/// The end of a segment whose lead-in states `next` bytes after it, checked against the file.
fn segment_end(start: usize, next: u64, len: usize) -> Result<usize, String> {
    usize::try_from(next)
        .ok()
        .and_then(|n| start.checked_add(n))
        .filter(|&e| e <= len)
        .ok_or_else(|| {
            format!(
                "truncated: the segment states {next} byte(s) after its lead-in, \
                 the file holds {}",
                len.saturating_sub(start)
            )
        })
}

/// Reads a segment's object list and properties into `state`.
fn metadata(mut r: Reader, new_list: bool, state: &mut State) -> Result<(), String> {
    if new_list {
        state.active.clear();
    }
    let n = r.u32()?;
    for _ in 0..n {
        let path = string(&mut r)?;
        object(&mut r, &path, state).map_err(|e| format!("object {path}: {e}"))?;
    }
    Ok(())
}

/// Reads one object's raw data index and properties.
fn object(r: &mut Reader, path: &str, state: &mut State) -> Result<(), String> {
    let parts = split_path(path)?;
    let id = match parts.as_slice() {
        [group, name] => Some(channel_id(state, path, group, name)),
        _ => None,
    };
    let index = r.u32()?;
    match (id, index) {
        (_, i) if DAQMX_INDEX.contains(&i) => return Err("DAQmx raw data is not supported".into()),
        (Some(id), NO_RAW_DATA) => state.active.retain(|&a| a != id),
        (Some(id), SAME_AS_BEFORE) => activate(state, id)?,
        (Some(id), _) => {
            state.channels[id].index = Some(raw_index(r)?);
            activate(state, id)?;
        }
        (None, NO_RAW_DATA) => {}
        (None, _) => return Err("a root or group object with raw data".into()),
    }
    let increment = properties(r)?;
    if let (Some(id), Some(inc)) = (id, increment) {
        state.channels[id].increment = Some(inc);
    }
    Ok(())
}

/// The channel for `path`, created on first sight.
fn channel_id(state: &mut State, path: &str, group: &str, name: &str) -> usize {
    if let Some(&id) = state.by_path.get(path) {
        return id;
    }
    state.channels.push(Channel {
        group: group.to_string(),
        name: name.to_string(),
        ..Channel::default()
    });
    let id = state.channels.len() - 1;
    state.by_path.insert(path.to_string(), id);
    id
}

/// Puts a channel in the current segment's data list (once); it must have an index.
fn activate(state: &mut State, id: usize) -> Result<(), String> {
    if state.channels[id].index.is_none() {
        return Err("raw data index `same as before`, but there is no earlier one".into());
    }
    if !state.active.contains(&id) {
        state.active.push(id);
    }
    Ok(())
}

/// A raw data index after its length field: type, dimension, count (and size for strings).
fn raw_index(r: &mut Reader) -> Result<Index, String> {
    let ty = r.u32()?;
    let dim = r.u32()?;
    if dim != 1 {
        return Err(format!("array dimension {dim}, 1 expected"));
    }
    let count = usize::try_from(r.u64()?).map_err(|_| "value count too large".to_string())?;
    let bytes = match (ty, type_size(ty)) {
        (TDS_STRING, _) => usize::try_from(r.u64()?).map_err(|_| "string size too large")?,
        (_, Some(size)) => count
            .checked_mul(size)
            .ok_or_else(|| format!("{count} values overflow"))?,
        (_, None) => return Err(format!("unsupported data type 0x{ty:x}")),
    };
    Ok(Index { ty, bytes })
}

/// Reads an object's properties; returns `wf_increment` if among them.
fn properties(r: &mut Reader) -> Result<Option<f64>, String> {
    let mut increment = None;
    for _ in 0..r.u32()? {
        let name = string(r)?;
        let ty = r.u32()?;
        let value = property_value(r, ty).map_err(|e| format!("property `{name}`: {e}"))?;
        if name == "wf_increment" {
            increment = value;
        }
    }
    Ok(increment)
}

/// Reads a property value of type `ty`; numeric ones are returned as f64.
fn property_value(r: &mut Reader, ty: u32) -> Result<Option<f64>, String> {
    if ty == TDS_STRING {
        string(r)?;
        return Ok(None);
    }
    let size = type_size(ty).ok_or_else(|| format!("unsupported type 0x{ty:x}"))?;
    let data = r.take(size)?;
    Ok(numeric_type(ty).and_then(|num| decode(data, num, r.big()).first().copied()))
}

/// A length-prefixed UTF-8 string.
fn string(r: &mut Reader) -> Result<String, String> {
    let n = r.u32()? as usize;
    Ok(String::from_utf8_lossy(r.take(n)?).into_owned())
}

/// Splits `/'group'/'channel'` into its names (`''` is a quote inside a name).
fn split_path(path: &str) -> Result<Vec<String>, String> {
    let mut parts = Vec::new();
    if path == "/" {
        return Ok(parts);
    }
    let mut chars = path.chars().peekable();
    while let Some(c) = chars.next() {
        if c != '/' || chars.next() != Some('\'') {
            return Err(format!("malformed object path `{path}`"));
        }
        let mut name = String::new();
        loop {
            match chars.next() {
                Some('\'') if chars.peek() == Some(&'\'') => {
                    chars.next();
                    name.push('\'');
                }
                Some('\'') => break,
                Some(c) => name.push(c),
                None => return Err(format!("unterminated name in object path `{path}`")),
            }
        }
        parts.push(name);
    }
    Ok(parts)
}

/// Records where each active channel's data lies in the segment's raw data.
fn raw_chunks(start: usize, end: usize, big: bool, state: &mut State) -> Result<(), String> {
    let chunk = state
        .active
        .iter()
        .filter_map(|&id| state.channels[id].index)
        .try_fold(0usize, |sum, i| sum.checked_add(i.bytes))
        .ok_or("the raw data indices overflow")?;
    let len = end - start;
    if chunk == 0 {
        return Ok(());
    }
    if len % chunk != 0 {
        return Err(format!(
            "truncated or corrupt: {len} byte(s) of raw data is not a whole number of \
             {chunk}-byte chunks"
        ));
    }
    for c in 0..len / chunk {
        let mut offset = start + c * chunk;
        for &id in &state.active {
            let ch = &mut state.channels[id];
            if let Some(index) = ch.index {
                ch.chunks.push((offset, index, big));
                offset += index.bytes;
            }
        }
    }
    Ok(())
}

/// Bytes per value of a TDMS data type (strings: `None`, their size is in the index).
fn type_size(ty: u32) -> Option<usize> {
    match ty {
        0x21 | 0x01 | 0x05 => Some(1),
        0x02 | 0x06 => Some(2),
        0x03 | 0x07 | 0x09 | 0x19 => Some(4),
        0x04 | 0x08 | 0x0a | 0x1a | 0x08_000c => Some(8),
        0x44 | 0x10_000d => Some(16),
        _ => None,
    }
}

/// The numeric type of a TDMS data type that is read as samples.
fn numeric_type(ty: u32) -> Option<Num> {
    Some(match ty {
        0x01 => Num::I8,
        0x02 => Num::I16,
        0x03 => Num::I32,
        0x04 => Num::I64,
        0x05 => Num::U8,
        0x06 => Num::U16,
        0x07 => Num::U32,
        0x08 => Num::U64,
        0x09 | 0x19 => Num::F32,
        0x0a | 0x1a => Num::F64,
        _ => return None,
    })
}

/// A name for a non-numeric data type.
fn type_name(ty: u32) -> String {
    match ty {
        TDS_STRING => "string".into(),
        0x21 => "boolean".into(),
        0x44 => "timestamp".into(),
        0x08_000c | 0x10_000d => "complex".into(),
        other => format!("type 0x{other:x}"),
    }
}

/// The numeric channels (offers and their ids) and the skipped ones.
fn catalog(state: &State) -> (Vec<Offer>, Vec<usize>, Vec<String>) {
    let mut count: HashMap<&str, usize> = HashMap::new();
    for ch in &state.channels {
        *count.entry(ch.name.as_str()).or_default() += 1;
    }
    let (mut offers, mut ids, mut skipped) = (Vec::new(), Vec::new(), Vec::new());
    for (id, ch) in state.channels.iter().enumerate() {
        let full = format!("{}/{}", ch.group, ch.name);
        match ch.index.map(|i| i.ty) {
            None => skipped.push(format!("{full} (no data)")),
            Some(ty) if numeric_type(ty).is_none() => {
                skipped.push(format!("{full} ({})", type_name(ty)));
            }
            Some(_) => {
                let unique = count.get(ch.name.as_str()) == Some(&1);
                let name = if unique {
                    ch.name.clone()
                } else {
                    full.clone()
                };
                offers.push(Offer {
                    name,
                    aliases: vec![full],
                });
                ids.push(id);
            }
        }
    }
    (offers, ids, skipped)
}

/// A channel's samples from all its chunks (chunks of non-numeric type are left out).
fn values(bytes: &[u8], ch: &Channel) -> Vec<f64> {
    ch.chunks
        .iter()
        .filter_map(|(offset, index, big)| {
            let num = numeric_type(index.ty)?;
            let data = bytes.get(*offset..offset + index.bytes)?;
            Some(decode(data, num, *big))
        })
        .flatten()
        .collect()
}

/// fs = 1/`wf_increment` of the chosen channels that state one; they must agree.
fn sample_rate(path: &Path, chosen: &[&Channel]) -> Result<Option<f64>, InputError> {
    let stated: Vec<(&str, f64)> = chosen
        .iter()
        .filter_map(|c| Some((c.name.as_str(), c.increment?)))
        .collect();
    let Some(&(name, first)) = stated.first() else {
        return Ok(None);
    };
    if !(first.is_finite() && first > 0.0) {
        return Err(InputError::Format {
            path: path.to_path_buf(),
            format: FileFormat::Tdms,
            reason: format!("channel `{name}`: wf_increment = {first} is not positive"),
        });
    }
    if stated
        .iter()
        .any(|&(_, d)| (d - first).abs() > 1e-9 * first)
    {
        let each: Vec<String> = stated
            .iter()
            .map(|(n, d)| format!("{n}: {} Hz", 1.0 / d))
            .collect();
        return Err(InputError::Mismatch {
            path: path.to_path_buf(),
            what: format!("sample rate ({})", each.join(", ")),
        });
    }
    Ok(Some(1.0 / first))
}

#[cfg(test)]
mod tests {
    use super::super::read_signal_file;
    use super::super::test_util::{assert_quantised, fixture, named, sine, truncated};
    use super::*;

    #[test]
    fn reads_nptdms_file_across_segments() {
        let sel = named(&["input_accel", "Vibration/tach", "counter"]);
        let f = read_signal_file(&fixture("tdms_vibration.tdms"), &sel).expect("tdms");
        assert_eq!(f.format, FileFormat::Tdms);
        let fs = f.fs_hz.expect("fs");
        assert!((fs - 66666.67).abs() < 1e-6, "{fs}");
        assert_eq!(f.channels[1].name, "tach");
        for i in 0..1000 {
            assert_quantised(f.channels[0].samples[i], sine(50.0, 66666.67, i), 20);
            assert_eq!(f.channels[1].samples[i], if i % 64 < 4 { 5.0 } else { 0.0 });
            assert_eq!(f.channels[2].samples[i], i as f64 - 500.0);
        }
        let first = read_signal_file(&fixture("tdms_vibration.tdms"), &[ColumnSelector::First]);
        assert_eq!(first.expect("first").channels[0].name, "input_accel");
    }

    #[test]
    fn missing_channel_lists_channels() {
        let e = read_signal_file(&fixture("tdms_vibration.tdms"), &named(&["Vibration"]))
            .expect_err("a group");
        let msg = e.to_string();
        assert!(
            msg.contains("no channel `Vibration` in this TDMS file"),
            "{msg}"
        );
        assert!(
            msg.contains("available: input_accel, tach, counter"),
            "{msg}"
        );
    }

    #[test]
    fn truncated_tdms_is_an_error() {
        for keep in [17_000, 9000, 600, 20] {
            let p = truncated("tdms_vibration.tdms", keep);
            let e = read_signal_file(&p, &[ColumnSelector::First]).expect_err("truncated");
            assert!(
                matches!(
                    e,
                    InputError::Format {
                        format: FileFormat::Tdms,
                        ..
                    }
                ),
                "{keep}: {e}"
            );
            assert!(e.to_string().contains("truncated"), "{keep}: {e}");
        }
    }

    #[test]
    fn object_paths_unquote() {
        assert_eq!(
            split_path("/'Vib''s'/'a/b'").expect("path"),
            vec!["Vib's".to_string(), "a/b".to_string()]
        );
        assert!(split_path("/'open").is_err());
        assert_eq!(split_path("/").expect("root"), Vec::<String>::new());
    }
}
