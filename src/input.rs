//! Reading measured signals, the file edge in front of the pure [`crate::diagnostics`] core:
//! CSV or gzip CSV with a header line ([`read_columns`], [`read_column`]), and, through
//! [`read_signal_file`], also MATLAB `.mat` v5/v7, WAV and NI TDMS files.
//!
//! # Format detection
//!
//! The format is detected from the first bytes, never from the file name:
//!
//! | first bytes | format |
//! | --- | --- |
//! | `1f 8b` (gzip) | CSV inside the gzip stream |
//! | `MATLAB 5.0 MAT-file` (or `MATLAB 7.3 MAT-file`, refused as HDF5) | [`FileFormat::Mat`] |
//! | `RIFF` … `WAVE` | [`FileFormat::Wav`] |
//! | `TDSm` (or `TDSh`, refused as a `.tdms_index` file) | [`FileFormat::Tdms`] |
//! | anything else | [`FileFormat::Csv`] |
//!
//! # CSV
//!
//! * Fields are comma-separated with RFC 4180 quoting (the `csv` crate): a quoted field may hold
//!   commas (`"a,b"`), a quoted number (`"1.5"`) is a number, and surrounding whitespace is
//!   dropped. Lines end in `\n` or `\r\n`.
//! * The first line is the header: the column names (surrounding whitespace, double quotes and a
//!   UTF-8 byte-order mark are stripped). A first line whose fields are all numbers is refused,
//!   since treating it as a header would silently drop a data row.
//! * Columns are selected by name ([`ColumnSelector::Named`]) or as the first column
//!   ([`ColumnSelector::First`]). A missing name lists the available ones.
//! * Every data row has as many fields as the header: one that lacks a selected column is
//!   [`InputError::ShortRow`], any other ragged row [`InputError::Format`], both with the line.
//! * Every selected value must parse as a finite number: a non-numeric, NaN or infinite value is
//!   an error that names the file, the first offending line (1-based, the header is line 1), the
//!   value, and how many bad values the file holds in total. Nothing is dropped or interpolated
//!   silently; empty and whitespace-only lines are errors too (the final newline of the file is
//!   not a line).
//! * A CSV file states no sample rate ([`SignalFile::fs_hz`] is `None`).
//!
//! # MAT (`.mat` v5 and v7, compressed or not)
//!
//! * Each real numeric 1×N or N×1 variable is a column named after the variable (`name[0]`
//!   selects it too); an N×k or k×N matrix (N > k, the longer dimension is time) gives the
//!   columns `name[0]` … `name[k-1]`. Integer and single classes are converted to f64.
//! * The sample rate is the first real scalar named in [`FS_NAMES`]: `fs`, `Fs`, `FS`, `fs_hz`,
//!   `sample_rate`, `SampleRate`, `sampling_rate`.
//! * Complex, logical, sparse, char, cell, struct, object and opaque variables, N-D arrays,
//!   square matrices, empty arrays and scalars are skipped. v7.3 (HDF5) files are refused.
//!
//! # WAV
//!
//! * Channels are the columns `ch1`, `ch2`, … (1-based); the sample rate is the header's.
//! * Integer samples are scaled to ±1.0 full scale (divided by 2^(bits − 1), e.g. i16 / 32768);
//!   32-bit float samples are taken as they are.
//!
//! # TDMS
//!
//! * Each numeric channel is a column named by its channel name, also selectable as
//!   `group/channel` (its name when two groups share a channel name); all segments are joined.
//! * The sample rate is 1/`wf_increment` of the selected channels (which must agree).
//! * String, boolean, timestamp and complex channels are skipped; interleaved and DAQmx raw
//!   data are refused. The reader is this crate's own (the reason is in `tdms.rs`).
//!
//! # Errors common to MAT, WAV and TDMS
//!
//! * A name that is not there is [`InputError::MissingSignal`], which lists what the file
//!   offers and what was skipped and why (e.g. `meta (struct)`).
//! * Every selected sample must be finite, else [`InputError::NonFinite`] names the signal, the
//!   0-based index of its first bad sample and the count over all selected signals.
//! * The selected signals must have one length (and, for TDMS, one sample rate), else
//!   [`InputError::Mismatch`]; an empty signal is [`InputError::Format`].
//! * A file that does not parse as its detected format (truncated, corrupt, a layout this
//!   reader does not handle) is [`InputError::Format`], naming the format and the reason.

mod bytes;
mod csv;
mod mat;
mod tdms;
mod wav;

pub use csv::{read_column, read_columns};
pub use mat::FS_NAMES;

use std::fmt;
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};
use thiserror::Error;

use crate::signal::{SignalChannel, Signals};

/// Errors while reading a signal file; each names the file and, where it applies, the line.
#[derive(Debug, Error)]
pub enum InputError {
    /// The file could not be opened or read (or the gzip stream is corrupt).
    #[error("{path}: {what}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done (e.g. "cannot open", "read error at line 12").
        what: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file has no header line.
    #[error("{path}: empty file (a header line with column names is required)")]
    NoHeader {
        /// The file.
        path: PathBuf,
    },
    /// The first line is numeric, so it is data, not a header.
    #[error("{path}: line 1 is numeric (`{line}`); a header line with column names is required")]
    NumericHeader {
        /// The file.
        path: PathBuf,
        /// The first line.
        line: String,
    },
    /// A requested column is not in the header.
    #[error("{path}: no column `{column}`; available columns: {}", available.join(", "))]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The requested name.
        column: String,
        /// The header's names.
        available: Vec<String>,
    },
    /// A row lacks a selected column (or is empty).
    #[error("{path}: line {line}: {fields} field(s), but column `{column}` is field {}", index + 1)]
    ShortRow {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// Fields found on the line.
        fields: usize,
        /// The column that is missing.
        column: String,
        /// Its 0-based index.
        index: usize,
    },
    /// Values that are not finite numbers.
    #[error(
        "{path}: line {line}, column `{column}`: `{value}` is not a finite number \
         ({count} bad value(s) in the selected columns in total; the first is shown)"
    )]
    BadValue {
        /// The file.
        path: PathBuf,
        /// 1-based line number of the first bad value.
        line: usize,
        /// Its column.
        column: String,
        /// The text found there.
        value: String,
        /// Number of bad values in all selected columns of the file.
        count: usize,
    },
    /// The header is there, but no data rows follow.
    #[error("{path}: no data rows after the header")]
    NoData {
        /// The file.
        path: PathBuf,
    },
    /// The file is not readable as the format its first bytes announce.
    #[error("{path}: not a readable {format} file: {reason}")]
    Format {
        /// The file.
        path: PathBuf,
        /// The detected format.
        format: FileFormat,
        /// What is wrong (truncated, corrupt, unsupported layout), with the offset or variable.
        reason: String,
    },
    /// A requested variable or channel is not in a MAT, WAV or TDMS file.
    #[error(
        "{path}: no {} `{column}` in this {format} file; available: {}{}",
        format.item(),
        list_or_none(available),
        skipped_note(skipped)
    )]
    MissingSignal {
        /// The file.
        path: PathBuf,
        /// The file's format.
        format: FileFormat,
        /// The requested name (`(first)` for [`ColumnSelector::First`]).
        column: String,
        /// The names that can be selected.
        available: Vec<String>,
        /// What the file holds that cannot be read as a signal, each with the reason.
        skipped: Vec<String>,
    },
    /// Samples that are not finite in a MAT, WAV or TDMS signal.
    #[error(
        "{path}: {format} {} `{column}`, index {index}: {value} is not a finite number \
         ({count} bad value(s) in the selected signals in total; the first is shown)",
        format.item()
    )]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// The file's format.
        format: FileFormat,
        /// The signal holding the first bad sample.
        column: String,
        /// Its 0-based sample index.
        index: usize,
        /// The sample (NaN or ±infinity).
        value: f64,
        /// Number of bad samples in all selected signals.
        count: usize,
    },
    /// The selected signals differ in length or sample rate.
    #[error("{path}: the selected signals differ in {what}")]
    Mismatch {
        /// The file.
        path: PathBuf,
        /// What differs, with each signal's value (e.g. "length (a1: 1000, x: 10)").
        what: String,
    },
}

/// `a, b, c`, or `none` for an empty list.
fn list_or_none(names: &[String]) -> String {
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

/// `; skipped: x (why), …`, or nothing when nothing was skipped.
fn skipped_note(skipped: &[String]) -> String {
    if skipped.is_empty() {
        String::new()
    } else {
        format!("; skipped: {}", skipped.join(", "))
    }
}

/// Which column to read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ColumnSelector {
    /// The first column of the header (MAT: the first readable variable; WAV: `ch1`; TDMS: the
    /// first numeric channel).
    First,
    /// The column with this exact (trimmed) name.
    Named(String),
}

impl ColumnSelector {
    /// `Named(name)` for `Some(name)`, `First` for `None`.
    pub fn from_option(name: Option<&str>) -> Self {
        name.map_or(Self::First, |n| Self::Named(n.to_string()))
    }
}

/// The file formats [`read_signal_file`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileFormat {
    /// CSV with a header line, plain or gzip-compressed.
    Csv,
    /// MATLAB `.mat` level 5 (written by `save -v6`/`-v7`, compressed or not).
    Mat,
    /// RIFF/WAVE audio (PCM integer or 32-bit float).
    Wav,
    /// National Instruments TDMS.
    Tdms,
}

impl FileFormat {
    /// What one signal is called in this format ("column", "variable", "channel").
    pub fn item(self) -> &'static str {
        match self {
            Self::Csv => "column",
            Self::Mat => "variable",
            Self::Wav | Self::Tdms => "channel",
        }
    }
}

impl fmt::Display for FileFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Csv => "CSV",
            Self::Mat => "MAT",
            Self::Wav => "WAV",
            Self::Tdms => "TDMS",
        })
    }
}

/// The selected signals of a file, with the sample rate the file states.
#[derive(Debug, Clone, PartialEq)]
pub struct SignalFile {
    /// The selected columns, variables or channels, in the order of the selectors.
    pub channels: Vec<SignalChannel>,
    /// The sample rate stated in the file (Hz): MAT `fs` variable, WAV header, TDMS
    /// `1/wf_increment`; `None` for CSV or when the file states none.
    pub fs_hz: Option<f64>,
    /// The detected format.
    pub format: FileFormat,
}

impl SignalFile {
    /// The file's channels as signals sampled at `fs_hz` from 0 s.
    pub fn into_signals(self, fs_hz: f64) -> Signals {
        Signals {
            fs_hz,
            t0_s: 0.0,
            channels: self.channels,
        }
    }
}

/// Reads the selected signals of a CSV, gzip CSV, MAT, WAV or TDMS file, detecting the format
/// from its first bytes (module docs).
pub fn read_signal_file(path: &Path, select: &[ColumnSelector]) -> Result<SignalFile, InputError> {
    match detect(path)? {
        FileFormat::Csv => Ok(SignalFile {
            channels: read_columns(path, select)?,
            fs_hz: None,
            format: FileFormat::Csv,
        }),
        FileFormat::Mat => mat::read(path, select),
        FileFormat::Wav => wav::read(path, select),
        FileFormat::Tdms => tdms::read(path, select),
    }
}

/// Detects the format from the first 128 bytes (gzip counts as CSV).
fn detect(path: &Path) -> Result<FileFormat, InputError> {
    let mut head = Vec::with_capacity(128);
    File::open(path)
        .and_then(|f| f.take(128).read_to_end(&mut head))
        .map_err(|source| InputError::Io {
            path: path.to_path_buf(),
            what: "cannot read".into(),
            source,
        })?;
    Ok(format_of(&head))
}

/// The format announced by a file's first bytes.
fn format_of(head: &[u8]) -> FileFormat {
    if head.starts_with(b"MATLAB 5.0 MAT-file") || head.starts_with(b"MATLAB 7.3 MAT-file") {
        FileFormat::Mat
    } else if head.starts_with(b"RIFF") && head.get(8..12) == Some(b"WAVE") {
        FileFormat::Wav
    } else if head.starts_with(b"TDSm") || head.starts_with(b"TDSh") {
        FileFormat::Tdms
    } else {
        FileFormat::Csv
    }
}

/// A signal a MAT, WAV or TDMS file offers: its column name and every name that selects it.
#[derive(Debug, Clone)]
struct Offer {
    /// The name the column gets.
    name: String,
    /// Further names that select it (e.g. `acc[0]` for a vector `acc`, `group/channel`).
    aliases: Vec<String>,
}

impl Offer {
    /// Whether `want` (trimmed) names this signal.
    fn is(&self, want: &str) -> bool {
        let want = want.trim();
        self.name == want || self.aliases.iter().any(|a| a == want)
    }
}

/// Resolves the selectors to indices into `offers`, or lists what there is.
fn pick(
    path: &Path,
    format: FileFormat,
    offers: &[Offer],
    skipped: &[String],
    select: &[ColumnSelector],
) -> Result<Vec<usize>, InputError> {
    let missing = |column: &str| InputError::MissingSignal {
        path: path.to_path_buf(),
        format,
        column: column.to_string(),
        available: offers.iter().map(|o| o.name.clone()).collect(),
        skipped: skipped.to_vec(),
    };
    select
        .iter()
        .map(|s| match s {
            ColumnSelector::First if offers.is_empty() => Err(missing("(first)")),
            ColumnSelector::First => Ok(0),
            ColumnSelector::Named(want) => offers
                .iter()
                .position(|o| o.is(want))
                .ok_or_else(|| missing(want)),
        })
        .collect()
}

/// Checks the selected columns (non-empty, finite, one length) and builds the [`SignalFile`].
fn finish(
    path: &Path,
    format: FileFormat,
    columns: Vec<SignalChannel>,
    fs_hz: Option<f64>,
) -> Result<SignalFile, InputError> {
    if let Some(c) = columns.iter().find(|c| c.samples.is_empty()) {
        return Err(InputError::Format {
            path: path.to_path_buf(),
            format,
            reason: format!("{} `{}` holds no samples", format.item(), c.name),
        });
    }
    check_finite(path, format, &columns)?;
    let len = columns.first().map_or(0, |c| c.samples.len());
    if columns.iter().any(|c| c.samples.len() != len) {
        let each: Vec<String> = columns
            .iter()
            .map(|c| format!("{}: {}", c.name, c.samples.len()))
            .collect();
        return Err(InputError::Mismatch {
            path: path.to_path_buf(),
            what: format!("length ({})", each.join(", ")),
        });
    }
    Ok(SignalFile {
        channels: columns,
        fs_hz,
        format,
    })
}

/// [`InputError::NonFinite`] for the first non-finite sample, counting all of them.
fn check_finite(
    path: &Path,
    format: FileFormat,
    columns: &[SignalChannel],
) -> Result<(), InputError> {
    let count: usize = columns
        .iter()
        .map(|c| c.samples.iter().filter(|v| !v.is_finite()).count())
        .sum();
    let first = columns.iter().find_map(|c| {
        let i = c.samples.iter().position(|v| !v.is_finite())?;
        Some((c, i))
    });
    match first {
        None => Ok(()),
        Some((c, index)) => Err(InputError::NonFinite {
            path: path.to_path_buf(),
            format,
            column: c.name.clone(),
            index,
            value: c.samples[index],
            count,
        }),
    }
}

/// Shared helpers of the format tests.
#[cfg(test)]
mod test_util {
    use super::ColumnSelector;
    use std::path::PathBuf;

    /// Selectors for these signal names.
    pub(super) fn named(names: &[&str]) -> Vec<ColumnSelector> {
        names
            .iter()
            .map(|n| ColumnSelector::Named(n.to_string()))
            .collect()
    }

    /// A committed fixture in `tests/fixtures/formats/`.
    pub(super) fn fixture(name: &str) -> PathBuf {
        PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/fixtures/formats/"
        ))
        .join(name)
    }

    /// Writes `bytes` to a fresh temp file.
    pub(super) fn temp(name: &str, bytes: &[u8]) -> PathBuf {
        let p = std::env::temp_dir().join(format!("geartwin-fmt-{}-{name}", std::process::id()));
        std::fs::write(&p, bytes).expect("temp file");
        p
    }

    /// The first `keep` bytes of a fixture, written to a temp file.
    pub(super) fn truncated(name: &str, keep: usize) -> PathBuf {
        let bytes = std::fs::read(fixture(name)).expect("fixture");
        temp(
            &format!("trunc-{keep}-{name}"),
            &bytes[..keep.min(bytes.len())],
        )
    }

    /// `round(x · 2^bits) / 2^bits`, as the fixture script writes it; checks the value is one.
    pub(super) fn assert_quantised(got: f64, x: f64, bits: i32) {
        let scale = 2f64.powi(bits);
        assert_eq!(
            (got * scale).fract(),
            0.0,
            "{got} is not a multiple of 2^-{bits}"
        );
        assert!((got - x).abs() <= 0.5 / scale + 1e-12, "{got} vs {x}");
    }

    /// `sin(2π f i / fs)`.
    pub(super) fn sine(f: f64, fs: f64, i: usize) -> f64 {
        (2.0 * std::f64::consts::PI * f * i as f64 / fs).sin()
    }
}

#[cfg(test)]
mod tests {
    use super::test_util::{fixture, temp};
    use super::*;

    #[test]
    fn detects_format_from_bytes_not_name() {
        assert_eq!(format_of(b"MATLAB 5.0 MAT-file, Platform"), FileFormat::Mat);
        assert_eq!(format_of(b"RIFF\x24\0\0\0WAVEfmt "), FileFormat::Wav);
        assert_eq!(format_of(b"RIFF\x24\0\0\0AVI "), FileFormat::Csv);
        assert_eq!(format_of(b"TDSm\x0e\0\0\0"), FileFormat::Tdms);
        assert_eq!(format_of(b"\x1f\x8b\x08"), FileFormat::Csv);
        assert_eq!(format_of(b"t,a1\n"), FileFormat::Csv);
        let bytes = std::fs::read(fixture("wav_f32_mono.wav")).expect("fixture");
        let p = temp("looks-like.csv", &bytes);
        let f = read_signal_file(&p, &[ColumnSelector::First]).expect("wav");
        assert_eq!((f.format, f.fs_hz), (FileFormat::Wav, Some(12800.0)));
        assert_eq!(FileFormat::Tdms.to_string(), "TDMS");
    }

    #[test]
    fn truncated_or_corrupted_fixtures_give_errors_not_panics() {
        let names = [
            "mat_v5_uncompressed.mat",
            "mat_v5_compressed.mat",
            "wav_i16_stereo.wav",
            "wav_f32_mono.wav",
            "tdms_vibration.tdms",
        ];
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        for name in names {
            let bytes = std::fs::read(fixture(name)).expect("fixture");
            for keep in (0..bytes.len()).step_by(499) {
                let p = temp(&format!("cut-{name}"), &bytes[..keep]);
                let _ = read_signal_file(&p, &[ColumnSelector::First]);
            }
            for _ in 0..60 {
                let mut b = bytes.clone();
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                let at = 8 + (seed as usize) % (b.len() - 8);
                b[at] ^= (seed >> 40) as u8 | 1;
                let p = temp(&format!("flip-{name}"), &b);
                let _ = read_signal_file(&p, &[ColumnSelector::First]);
            }
        }
    }

    #[test]
    fn csv_through_read_signal_file() {
        let p = temp("sig.csv", b"t,a1\n0,1.5\n1,2.5\n");
        let f = read_signal_file(&p, &[ColumnSelector::Named("a1".into())]).expect("csv");
        assert_eq!(f.format, FileFormat::Csv);
        assert_eq!(f.fs_hz, None);
        assert_eq!(f.channels[0].samples, vec![1.5, 2.5]);
    }

    #[test]
    fn finish_checks_lengths_and_finiteness() {
        let p = Path::new("x.mat");
        let col = |name: &str, values: Vec<f64>| SignalChannel {
            name: name.into(),
            samples: values,
        };
        let e = finish(
            p,
            FileFormat::Mat,
            vec![col("a", vec![1.0, 2.0]), col("b", vec![1.0])],
            None,
        )
        .expect_err("lengths");
        assert!(e.to_string().contains("length (a: 2, b: 1)"), "{e}");
        let e = finish(
            p,
            FileFormat::Mat,
            vec![
                col("a", vec![1.0, f64::NAN]),
                col("b", vec![f64::INFINITY, 0.0]),
            ],
            None,
        )
        .expect_err("nan");
        let msg = e.to_string();
        assert!(
            msg.contains("variable `a`, index 1: NaN") && msg.contains("2 bad"),
            "{msg}"
        );
    }
}
