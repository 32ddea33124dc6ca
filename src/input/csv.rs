//! CSV and gzip CSV with a header line (see the parent module's docs for the rules), parsed by
//! the `csv` crate, so quoted fields (`"a,b"`, `"1.5"`) are read as CSV defines them.

use super::{ColumnSelector, FileFormat, InputError, SignalChannel};
use ::csv::{ByteRecord, ErrorKind, Reader, ReaderBuilder, Terminator, Trim};
use flate2::read::MultiGzDecoder;
use std::fs::File;
use std::io::{self, BufRead, BufReader, Read};
use std::path::Path;

/// Opens `path`, decompressing if its first bytes are the gzip magic `1f 8b`.
fn open(path: &Path) -> Result<Box<dyn BufRead>, InputError> {
    let io = |what: &str| {
        let what = what.to_string();
        move |source| InputError::Io {
            path: path.to_path_buf(),
            what,
            source,
        }
    };
    let mut reader = BufReader::new(File::open(path).map_err(io("cannot open"))?);
    let head = reader.fill_buf().map_err(io("cannot read"))?;
    let gz = head.len() >= 2 && head[0] == 0x1f && head[1] == 0x8b;
    Ok(if gz {
        Box::new(BufReader::new(MultiGzDecoder::new(reader)))
    } else {
        Box::new(reader) as Box<dyn BufRead>
    })
}

/// The error [`BlankLines`] raises, carried through the csv reader as an I/O error.
#[derive(Debug)]
struct BlankLine {
    /// 1-based line number.
    line: usize,
}

impl std::fmt::Display for BlankLine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "line {} is empty", self.line)
    }
}

impl std::error::Error for BlankLine {}

/// Passes the bytes on and fails at the first empty or whitespace-only line.
///
/// Why: the csv crate skips empty lines without a trace, and the module docs promise that they
/// are errors (a gap in a signal must not close up unnoticed). With them refused, every record
/// starts on the line after the previous one ends, which is what makes the reader's line count
/// the 1-based line number of each record. The final newline of the file ends a line and does
/// not start one. The check is on raw lines, so an empty line inside a quoted multi-line field is
/// refused as well (no signal file has one).
struct BlankLines<R> {
    inner: R,
    /// The line the next byte is on.
    line: usize,
    /// Bytes of that line seen so far, and whether all of them are whitespace.
    line_len: usize,
    line_blank: bool,
    /// Set once a blank line is found: every later read fails.
    failed: Option<usize>,
}

impl<R> BlankLines<R> {
    fn new(inner: R) -> Self {
        Self {
            inner,
            line: 1,
            line_len: 0,
            line_blank: true,
            failed: None,
        }
    }

    fn error(line: usize) -> io::Error {
        io::Error::new(io::ErrorKind::InvalidData, BlankLine { line })
    }
}

impl<R: Read> Read for BlankLines<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if let Some(line) = self.failed {
            return Err(Self::error(line));
        }
        let n = self.inner.read(buf)?;
        if n == 0 && self.line_len > 0 && self.line_blank {
            // A whitespace-only last line without a newline.
            self.failed = Some(self.line);
            return Err(Self::error(self.line));
        }
        let mut line_start = 0;
        for (i, &b) in buf[..n].iter().enumerate() {
            if b == b'\n' {
                if self.line_blank {
                    self.failed = Some(self.line);
                    // Hand on what precedes the blank line, so that the records before it are
                    // parsed (and their errors reported) first; Ok(0) would read as end of file.
                    return if line_start > 0 {
                        Ok(line_start)
                    } else {
                        Err(Self::error(self.line))
                    };
                }
                self.line += 1;
                self.line_len = 0;
                self.line_blank = true;
                line_start = i + 1;
            } else {
                self.line_len += 1;
                self.line_blank &= b.is_ascii_whitespace();
            }
        }
        Ok(n)
    }
}

/// The csv reader over `path` (plain or gzip), guarded by [`BlankLines`].
fn reader(path: &Path) -> Result<Reader<BlankLines<Box<dyn BufRead>>>, InputError> {
    Ok(ReaderBuilder::new()
        // The header is read as the first record, so that its numeric check and errors are ours.
        .has_headers(false)
        // Every row has the header's field count: a ragged row is a malformed file, not data.
        .flexible(false)
        .trim(Trim::All)
        // `\n` alone ends a record (`\r` is trimmed as whitespace): with the default CRLF
        // handling the reader counts a record's `\n` into the next record's position, and the
        // line numbers in error messages would be off by one in CRLF files.
        .terminator(Terminator::Any(b'\n'))
        .from_reader(BlankLines::new(open(path)?)))
}

/// A header field or value: trimmed, BOM and surrounding double quotes removed.
///
/// The csv reader has already unquoted and trimmed; this also catches what it leaves as text,
/// e.g. a quote after leading whitespace (` "t"`) or a BOM that is not at the file's start.
fn clean(field: &[u8]) -> String {
    let text = String::from_utf8_lossy(field);
    let f = text.trim().trim_start_matches('\u{feff}').trim();
    f.strip_prefix('"')
        .and_then(|s| s.strip_suffix('"'))
        .unwrap_or(f)
        .trim()
        .to_string()
}

/// A csv reader error at `line` (not a ragged row, see [`ragged_row`]) as an [`InputError`].
/// `first_column` is the first selected column, `None` while the header is read.
fn read_error(
    path: &Path,
    line: usize,
    e: ::csv::Error,
    first_column: Option<&(usize, String)>,
) -> InputError {
    let reason = e.to_string();
    match e.into_kind() {
        ErrorKind::Io(source) => {
            let blank = source
                .get_ref()
                .and_then(|inner| inner.downcast_ref::<BlankLine>())
                .map(|b| b.line);
            match (blank, first_column) {
                (Some(line), Some((index, column))) => InputError::ShortRow {
                    path: path.to_path_buf(),
                    line,
                    fields: 0,
                    column: column.clone(),
                    index: *index,
                },
                (Some(line), None) => InputError::Format {
                    path: path.to_path_buf(),
                    format: FileFormat::Csv,
                    reason: format!(
                        "line {line} is empty; the first line must be the header with column names"
                    ),
                },
                (None, _) => InputError::Io {
                    path: path.to_path_buf(),
                    what: format!("read error at line {line}"),
                    source,
                },
            }
        }
        _ => InputError::Format {
            path: path.to_path_buf(),
            format: FileFormat::Csv,
            reason: format!("line {line}: {reason}"),
        },
    }
}

/// A row whose field count differs from the header's: [`InputError::ShortRow`] when it lacks a
/// selected column, else [`InputError::Format`].
fn ragged_row(
    path: &Path,
    line: usize,
    fields: usize,
    header: usize,
    cols: &[(usize, String)],
) -> InputError {
    match cols.iter().find(|(index, _)| *index >= fields) {
        Some((index, column)) => InputError::ShortRow {
            path: path.to_path_buf(),
            line,
            fields,
            column: column.clone(),
            index: *index,
        },
        None => InputError::Format {
            path: path.to_path_buf(),
            format: FileFormat::Csv,
            reason: format!("line {line}: {fields} field(s), but the header has {header}"),
        },
    }
}

/// Parses the header record and resolves the selectors to column indices.
fn resolve(
    path: &Path,
    header: &ByteRecord,
    select: &[ColumnSelector],
) -> Result<Vec<(usize, String)>, InputError> {
    let names: Vec<String> = header.iter().map(clean).collect();
    if names.iter().all(|n| n.parse::<f64>().is_ok()) {
        return Err(InputError::NumericHeader {
            path: path.to_path_buf(),
            line: names.join(","),
        });
    }
    select
        .iter()
        .map(|s| match s {
            ColumnSelector::First => Ok((0, names[0].clone())),
            ColumnSelector::Named(want) => names
                .iter()
                .position(|n| n == want.trim())
                .map(|i| (i, names[i].clone()))
                .ok_or_else(|| InputError::MissingColumn {
                    path: path.to_path_buf(),
                    column: want.clone(),
                    available: names.clone(),
                }),
        })
        .collect()
}

/// The first bad value seen and the running count.
struct BadTally {
    first: Option<(usize, String, String)>,
    count: usize,
}

/// Reads the selected columns of a CSV or gzip CSV file with a header line (module docs).
pub fn read_columns(
    path: &Path,
    select: &[ColumnSelector],
) -> Result<Vec<SignalChannel>, InputError> {
    let mut rdr = reader(path)?;
    let mut record = ByteRecord::new();
    match rdr.read_byte_record(&mut record) {
        Ok(true) => {}
        Ok(false) => {
            return Err(InputError::NoHeader {
                path: path.to_path_buf(),
            })
        }
        Err(e) => return Err(read_error(path, 1, e, None)),
    }
    let header_len = record.len();
    let cols = resolve(path, &record, select)?;
    let mut out: Vec<Vec<f64>> = vec![Vec::new(); cols.len()];
    let mut bad = BadTally {
        first: None,
        count: 0,
    };
    loop {
        // No blank lines (BlankLines) and `\n` terminators: the record starts on this line.
        let line = usize::try_from(rdr.position().line()).unwrap_or(usize::MAX);
        match rdr.read_byte_record(&mut record) {
            Ok(true) => read_row(line, &record, &cols, &mut out, &mut bad),
            Ok(false) => break,
            Err(e) => {
                return Err(match e.kind() {
                    ErrorKind::UnequalLengths { len, .. } => ragged_row(
                        path,
                        line,
                        usize::try_from(*len).unwrap_or(usize::MAX),
                        header_len,
                        &cols,
                    ),
                    _ => read_error(path, line, e, cols.first()),
                })
            }
        }
    }
    if let Some((line, column, value)) = bad.first {
        return Err(InputError::BadValue {
            path: path.to_path_buf(),
            line,
            column,
            value,
            count: bad.count,
        });
    }
    if out.first().is_some_and(|c| c.is_empty()) {
        return Err(InputError::NoData {
            path: path.to_path_buf(),
        });
    }
    Ok(cols
        .into_iter()
        .zip(out)
        .map(|((_, name), values)| SignalChannel {
            name,
            samples: values,
        })
        .collect())
}

/// Parses the selected fields of one data row (as long as the header: `flexible(false)`) into
/// `out`, tallying bad values.
fn read_row(
    line: usize,
    record: &ByteRecord,
    cols: &[(usize, String)],
    out: &mut [Vec<f64>],
    bad: &mut BadTally,
) {
    for ((index, name), dst) in cols.iter().zip(out.iter_mut()) {
        let text = clean(record.get(*index).unwrap_or_default());
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => dst.push(v),
            _ => {
                bad.count += 1;
                if bad.first.is_none() {
                    bad.first = Some((line, name.clone(), text));
                }
            }
        }
    }
}

/// Reads one column (first if `column` is `None`) of a CSV or gzip CSV file.
pub fn read_column(path: &Path, column: Option<&str>) -> Result<SignalChannel, InputError> {
    let mut cols = read_columns(path, &[ColumnSelector::from_option(column)])?;
    Ok(cols.remove(0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use flate2::write::GzEncoder;
    use std::io::Write;
    use std::path::PathBuf;

    fn temp(name: &str, bytes: &[u8]) -> PathBuf {
        let p = std::env::temp_dir().join(format!("geartwin-input-{}-{name}", std::process::id()));
        std::fs::write(&p, bytes).unwrap();
        p
    }

    fn gz(text: &str) -> Vec<u8> {
        let mut e = GzEncoder::new(Vec::new(), flate2::Compression::fast());
        e.write_all(text.as_bytes()).unwrap();
        e.finish().unwrap()
    }

    #[test]
    fn reads_plain_and_gzip_by_magic_not_extension() {
        let text = "\u{feff}\"t\", a1 ,a2\r\n0,1.5,2\r\n1,-2e-3,3\r\n";
        for (name, bytes) in [
            ("plain.gz", text.as_bytes().to_vec()),
            ("zipped.csv", gz(text)),
        ] {
            let p = temp(name, &bytes);
            let c = read_columns(
                &p,
                &[ColumnSelector::Named("a1".into()), ColumnSelector::First],
            )
            .unwrap();
            assert_eq!(c[0].name, "a1");
            assert_eq!(c[0].samples, vec![1.5, -2e-3]);
            assert_eq!(c[1].name, "t");
            assert_eq!(read_column(&p, None).unwrap().samples, vec![0.0, 1.0]);
        }
    }

    #[test]
    fn quoted_fields_with_commas_and_quoted_numbers() {
        let text = "t,\"a,b\", \"a2\"\n0,\"1.5\",\"x,y\"\n1,\" -2e-3 \",3\n";
        let p = temp("quoted.csv", text.as_bytes());
        let c = read_columns(
            &p,
            &[ColumnSelector::Named("a,b".into()), ColumnSelector::First],
        )
        .unwrap();
        assert_eq!(c[0].name, "a,b");
        assert_eq!(c[0].samples, vec![1.5, -2e-3]);
        assert_eq!(c[1].samples, vec![0.0, 1.0]);
        // The quoted comma in row 2 is one field, so `a2` reads `x,y` there: a bad value.
        match read_column(&p, Some("a2")).unwrap_err() {
            InputError::BadValue { line, value, .. } => {
                assert_eq!((line, value.as_str()), (2, "x,y"))
            }
            e => panic!("{e}"),
        }
    }

    #[test]
    fn crlf_line_numbers_and_ragged_rows() {
        let p = temp("crlf.csv", b"a1,a2\r\n1,2\r\n3,x\r\n4,5\r\n");
        let e = read_column(&p, Some("a2")).unwrap_err();
        assert!(
            matches!(
                e,
                InputError::BadValue {
                    line: 3,
                    count: 1,
                    ..
                }
            ),
            "{e}"
        );
        let p = temp("crlf-blank.csv", b"a1,a2\r\n1,2\r\n\r\n4,5\r\n");
        let e = read_column(&p, Some("a1")).unwrap_err();
        assert!(
            matches!(
                e,
                InputError::ShortRow {
                    line: 3,
                    fields: 0,
                    ..
                }
            ),
            "{e}"
        );
        // A quoted field over two lines: the next record's line number still counts both.
        let p = temp("multiline.csv", b"a1,note\n1,\"two\nlines\"\nx,ok\n");
        let e = read_column(&p, Some("a1")).unwrap_err();
        assert!(matches!(e, InputError::BadValue { line: 4, .. }), "{e}");
        // Too many fields, or too few while the selected column is there: malformed, named.
        for (name, bytes) in [
            ("long.csv", &b"a1,a2\n1,2\n3,4,5\n"[..]),
            ("ragged.csv", b"a1,a2,a3\n1,2,3\n4,5\n"),
        ] {
            let p = temp(name, bytes);
            let e = read_column(&p, Some("a1")).unwrap_err();
            assert!(matches!(e, InputError::Format { .. }), "{e}");
            let msg = e.to_string();
            assert!(msg.contains(name) && msg.contains("line 3"), "{msg}");
        }
        // Whitespace-only lines, also as the last line without a newline, and a blank first line.
        for (name, bytes, line) in [
            ("ws.csv", &b"a1\n1\n  \n2\n"[..], 3),
            ("ws-end.csv", b"a1\n1\n \t", 3),
        ] {
            let p = temp(name, bytes);
            let e = read_column(&p, None).unwrap_err();
            assert!(
                matches!(e, InputError::ShortRow { line: l, .. } if l == line),
                "{name}: {e}"
            );
        }
        let p = temp("blank-first.csv", b"\na1\n1\n");
        let e = read_column(&p, None).unwrap_err();
        assert!(
            matches!(e, InputError::Format { .. }) && e.to_string().contains("line 1"),
            "{e}"
        );
        // A short row before a blank line in the same read is the error reported: the guard hands
        // on the bytes before the blank line first.
        let p = temp("order.csv", b"a1,a2\n1,2\n3\n\n4,5\n");
        let e = read_column(&p, Some("a2")).unwrap_err();
        assert!(
            matches!(
                e,
                InputError::ShortRow {
                    line: 3,
                    fields: 1,
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn missing_column_lists_available() {
        let p = temp("missing.csv", b"a1,a2\n1,2\n");
        let e = read_column(&p, Some("a9")).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("a9") && msg.contains("a1, a2"), "{msg}");
        assert!(msg.contains("missing.csv"), "{msg}");
    }

    #[test]
    fn bad_values_report_first_line_and_count() {
        let p = temp("nan.csv", b"a1,a2\n1,2\n3,x\nNaN,4\ninf,5\n6,7\n");
        match read_column(&p, Some("a1")).unwrap_err() {
            InputError::BadValue {
                line, count, value, ..
            } => {
                assert_eq!((line, count, value.as_str()), (4, 2, "NaN"));
            }
            e => panic!("{e}"),
        }
        // Selecting both columns counts the bad value of a2 as well (line 3 first).
        let e = read_columns(
            &p,
            &[
                ColumnSelector::Named("a1".into()),
                ColumnSelector::Named("a2".into()),
            ],
        )
        .unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
        assert!(e.to_string().contains("3 bad value"), "{e}");
    }

    #[test]
    fn short_rows_empty_lines_and_headers_are_errors() {
        let p = temp("short.csv", b"a1,a2\n1,2\n3\n");
        let e = read_column(&p, Some("a2")).unwrap_err();
        assert!(matches!(e, InputError::ShortRow { line: 3, .. }), "{e}");
        let p = temp("blank.csv", b"a1\n1\n\n2\n");
        assert!(matches!(
            read_column(&p, None).unwrap_err(),
            InputError::ShortRow { line: 3, .. }
        ));
        let p = temp("numeric.csv", b"1,2\n3,4\n");
        assert!(matches!(
            read_column(&p, None).unwrap_err(),
            InputError::NumericHeader { .. }
        ));
        let p = temp("empty.csv", b"");
        assert!(matches!(
            read_column(&p, None).unwrap_err(),
            InputError::NoHeader { .. }
        ));
        let p = temp("header.csv", b"a1\n");
        assert!(matches!(
            read_column(&p, None).unwrap_err(),
            InputError::NoData { .. }
        ));
        let e = read_column(Path::new("/nonexistent/x.csv"), None).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/x.csv"));
        // A truncated gzip stream is a read error with its line, not a silent short read.
        let mut text = String::from("a1\n");
        (0..20_000).for_each(|i| text.push_str(&format!("{i}\n")));
        let mut bytes = gz(&text);
        bytes.truncate(bytes.len() / 2);
        let p = temp("trunc.csv.gz", &bytes);
        assert!(matches!(
            read_column(&p, None).unwrap_err(),
            InputError::Io { .. }
        ));
    }
}
