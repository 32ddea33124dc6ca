//! CSV and gzip CSV with a header line (see the parent module's docs for the rules).

use super::{Column, ColumnSelector, InputError};
use flate2::read::MultiGzDecoder;
use std::fs::File;
use std::io::{BufRead, BufReader};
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

/// A header field or value: trimmed, BOM and surrounding double quotes removed.
fn clean(field: &str) -> &str {
    let f = field.trim().trim_start_matches('\u{feff}').trim();
    f.strip_prefix('"')
        .and_then(|s| s.strip_suffix('"'))
        .unwrap_or(f)
        .trim()
}

/// Parses the header line and resolves the selectors to column indices.
fn resolve(
    path: &Path,
    header: &str,
    select: &[ColumnSelector],
) -> Result<Vec<(usize, String)>, InputError> {
    let names: Vec<String> = header.split(',').map(|f| clean(f).to_string()).collect();
    if names.iter().all(|n| n.parse::<f64>().is_ok()) {
        return Err(InputError::NumericHeader {
            path: path.to_path_buf(),
            line: header.trim().to_string(),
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
pub fn read_columns(path: &Path, select: &[ColumnSelector]) -> Result<Vec<Column>, InputError> {
    let mut lines = open(path)?.lines();
    let header = match lines.next() {
        None => {
            return Err(InputError::NoHeader {
                path: path.to_path_buf(),
            })
        }
        Some(h) => h.map_err(|source| InputError::Io {
            path: path.to_path_buf(),
            what: "read error at line 1".into(),
            source,
        })?,
    };
    let cols = resolve(path, &header, select)?;
    let mut out: Vec<Vec<f64>> = vec![Vec::new(); cols.len()];
    let mut bad = BadTally {
        first: None,
        count: 0,
    };
    for (i, line) in lines.enumerate() {
        let line_no = i + 2;
        let line = line.map_err(|source| InputError::Io {
            path: path.to_path_buf(),
            what: format!("read error at line {line_no}"),
            source,
        })?;
        read_row(path, line_no, &line, &cols, &mut out, &mut bad)?;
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
        .map(|((_, name), values)| Column { name, values })
        .collect())
}

/// Parses the selected fields of one data row into `out`, tallying bad values.
fn read_row(
    path: &Path,
    line_no: usize,
    line: &str,
    cols: &[(usize, String)],
    out: &mut [Vec<f64>],
    bad: &mut BadTally,
) -> Result<(), InputError> {
    let fields: Vec<&str> = line.split(',').collect();
    for ((index, name), dst) in cols.iter().zip(out.iter_mut()) {
        let Some(raw) = fields.get(*index).filter(|_| !line.trim().is_empty()) else {
            return Err(InputError::ShortRow {
                path: path.to_path_buf(),
                line: line_no,
                fields: if line.trim().is_empty() {
                    0
                } else {
                    fields.len()
                },
                column: name.clone(),
                index: *index,
            });
        };
        let text = clean(raw);
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => dst.push(v),
            _ => {
                bad.count += 1;
                if bad.first.is_none() {
                    bad.first = Some((line_no, name.clone(), text.to_string()));
                }
            }
        }
    }
    Ok(())
}

/// Reads one column (first if `column` is `None`) of a CSV or gzip CSV file.
pub fn read_column(path: &Path, column: Option<&str>) -> Result<Column, InputError> {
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
            assert_eq!(c[0].values, vec![1.5, -2e-3]);
            assert_eq!(c[1].name, "t");
            assert_eq!(read_column(&p, None).unwrap().values, vec![0.0, 1.0]);
        }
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
