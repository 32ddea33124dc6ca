//! MATLAB `.mat` level-5 files (`save -v6`, and `-v7`, MATLAB's default, whose variables are
//! zlib-compressed `miCOMPRESSED` elements, decompressed here with `flate2`).
//!
//! # Columns
//!
//! * A numeric, real 1×N or N×1 variable is a column named after the variable (also selectable
//!   as `name[0]`).
//! * A 2-D numeric, real matrix whose dimensions differ gives one column per row or column
//!   along the longer dimension, which is taken as time: an N×k matrix (N > k) gives the columns
//!   `name[0]` … `name[k-1]`, and so does a k×N matrix (its rows).
//! * double, single and all integer classes are converted to f64 (64-bit integers beyond 2^53
//!   lose precision), whatever type MATLAB chose to store them in.
//! * Skipped, and listed with the reason when a name is not found: complex, logical, sparse,
//!   char, cell, struct, object, function-handle and opaque (`string`, `table`, …) variables,
//!   N-D arrays, square matrices (which dimension is time is ambiguous), empty arrays and
//!   scalars. Unnamed elements (MATLAB's subsystem data) are ignored.
//!
//! # Sample rate
//!
//! The first of these names that is a real numeric scalar gives [`SignalFile::fs_hz`]:
//! `fs`, `Fs`, `FS`, `fs_hz`, `sample_rate`, `SampleRate`, `sampling_rate` ([`FS_NAMES`]). It
//! must be finite and positive.
//!
//! # Why not the `matfile` crate
//!
//! `matfile` 0.5.0 reads compressed variables, but it refuses a whole file that holds an int32
//! variable stored as int32 (its class table maps int32 to uint32), a function handle or an
//! opaque object; it drops struct, cell and char variables without their names, prints to
//! stdout/stderr on unexpected elements and reports every problem as "An error occurred while
//! parsing the file". This reader is small, needs only `flate2`, and names what it skipped.
//! MATLAB v7.3 files are HDF5 and are refused with that reason. Big-endian (`MI`) files are
//! read too.

use super::bytes::{decode, Num, Reader};
use super::{
    finish, pick, ColumnSelector, FileFormat, InputError, Offer, SignalChannel, SignalFile,
};
use flate2::read::ZlibDecoder;
use std::io::Read;
use std::path::Path;

/// Variable names taken as the sample rate (Hz), in order of preference.
pub const FS_NAMES: [&str; 7] = [
    "fs",
    "Fs",
    "FS",
    "fs_hz",
    "sample_rate",
    "SampleRate",
    "sampling_rate",
];

/// Length of the MAT file header.
const HEADER_LEN: usize = 128;
/// Data type tags.
const MI_INT8: u32 = 1;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;

/// One top-level variable.
#[derive(Debug)]
struct Var {
    name: String,
    kind: Kind,
}

/// What a variable holds.
#[derive(Debug)]
enum Kind {
    /// A real numeric 2-D array, column-major.
    Numeric {
        rows: usize,
        cols: usize,
        values: Vec<f64>,
    },
    /// Not readable as a signal, with the reason ("struct", "complex", …).
    Skipped(String),
}

/// Reads the selected variables of a MAT v5 file (module docs).
pub(super) fn read(path: &Path, select: &[ColumnSelector]) -> Result<SignalFile, InputError> {
    let bad = |reason: String| InputError::Format {
        path: path.to_path_buf(),
        format: FileFormat::Mat,
        reason,
    };
    let bytes = std::fs::read(path).map_err(|source| InputError::Io {
        path: path.to_path_buf(),
        what: "cannot read".into(),
        source,
    })?;
    let vars = parse_file(&bytes).map_err(bad)?;
    let fs_hz = sample_rate(&vars).map_err(bad)?;
    let (offers, values, skipped) = catalog(vars);
    let picked = pick(path, FileFormat::Mat, &offers, &skipped, select)?;
    let columns = picked
        .into_iter()
        .map(|i| SignalChannel {
            name: offers[i].name.clone(),
            samples: values[i].clone(),
        })
        .collect();
    finish(path, FileFormat::Mat, columns, fs_hz)
}

/// Parses the header and all top-level elements.
fn parse_file(bytes: &[u8]) -> Result<Vec<Var>, String> {
    let big = parse_header(bytes)?;
    let mut r = Reader::new(bytes, big);
    r.take(HEADER_LEN)?;
    let mut vars = Vec::new();
    while r.remaining() > 0 {
        let at = r.pos();
        let var = top_element(&mut r).map_err(|e| format!("element at byte {at}: {e}"))?;
        if let Some(var) = var.filter(|v| !v.name.is_empty()) {
            keep_last(&mut vars, var);
        }
    }
    Ok(vars)
}

/// Adds `var`, replacing an earlier variable of the same name in its place: MATLAB's `load`
/// and SciPy's `loadmat` keep the last copy of a repeated name, and some DAQ software writes
/// every variable twice, the first copy all zeros.
fn keep_last(vars: &mut Vec<Var>, var: Var) {
    match vars.iter_mut().find(|v| v.name == var.name) {
        Some(earlier) => *earlier = var,
        None => vars.push(var),
    }
}

/// Checks the 128-byte header; returns whether the file is big-endian.
fn parse_header(bytes: &[u8]) -> Result<bool, String> {
    if bytes.starts_with(b"MATLAB 7.3 MAT-file") {
        return Err(
            "MATLAB v7.3 files are HDF5, which this reader does not read; \
                    save with `save -v7` instead"
                .into(),
        );
    }
    let Some(head) = bytes.get(..HEADER_LEN) else {
        return Err(format!(
            "truncated: the header needs {HEADER_LEN} bytes, the file has {}",
            bytes.len()
        ));
    };
    let big = match &head[126..128] {
        b"IM" => false,
        b"MI" => true,
        other => return Err(format!("bad endian indicator {other:?} at byte 126")),
    };
    let version = if big {
        u16::from_be_bytes([head[124], head[125]])
    } else {
        u16::from_le_bytes([head[124], head[125]])
    };
    if version != 0x0100 {
        return Err(format!("unknown version 0x{version:04x} (0x0100 expected)"));
    }
    Ok(big)
}

/// Reads one data element: its type and its data (small-element format included).
fn element<'a>(r: &mut Reader<'a>) -> Result<(u32, &'a [u8]), String> {
    let first = r.u32()?;
    if first >> 16 != 0 {
        let data = r.take(4)?;
        return Ok((first & 0xffff, &data[..((first >> 16) as usize).min(4)]));
    }
    let n = r.u32()? as usize;
    let data = r.take(n)?;
    if first != MI_COMPRESSED {
        r.skip_up_to((8 - n % 8) % 8);
    }
    Ok((first, data))
}

/// Reads a top-level element: a variable, or `None` for an element that is not one.
fn top_element(r: &mut Reader) -> Result<Option<Var>, String> {
    let big = r.big();
    match element(r)? {
        (MI_MATRIX, data) => matrix(data, big).map(Some),
        (MI_COMPRESSED, data) => {
            let inflated = inflate(data)?;
            let mut inner = Reader::new(&inflated, big);
            match element(&mut inner)? {
                (MI_MATRIX, data) => matrix(data, big).map(Some),
                (ty, _) => Err(format!("compressed element of type {ty}, not a matrix")),
            }
        }
        _ => Ok(None),
    }
}

/// Decompresses a `miCOMPRESSED` element.
fn inflate(data: &[u8]) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    ZlibDecoder::new(data)
        .read_to_end(&mut out)
        .map_err(|e| format!("corrupt or truncated compressed variable: {e}"))?;
    Ok(out)
}

/// Parses a `miMATRIX` element's sub-elements.
fn matrix(data: &[u8], big: bool) -> Result<Var, String> {
    let mut r = Reader::new(data, big);
    let (flags, class) = array_flags(&mut r)?;
    let dims = dimensions(&mut r)?;
    let name = array_name(&mut r)?;
    let kind = match skip_reason(flags, class, &dims) {
        Some(why) => Kind::Skipped(why),
        None => numeric(&mut r, &dims).map_err(|e| format!("variable `{name}`: {e}"))?,
    };
    Ok(Var { name, kind })
}

/// The array flags sub-element: (flags, class).
fn array_flags(r: &mut Reader) -> Result<(u32, u32), String> {
    let big = r.big();
    match element(r)? {
        (MI_UINT32, d) if d.len() >= 4 => {
            let mut a = [0u8; 4];
            a.copy_from_slice(&d[..4]);
            let flags = if big {
                u32::from_be_bytes(a)
            } else {
                u32::from_le_bytes(a)
            };
            Ok((flags, flags & 0xff))
        }
        (ty, d) => Err(format!(
            "array flags of type {ty} and {} byte(s), uint32 × 2 expected",
            d.len()
        )),
    }
}

/// The dimensions sub-element.
fn dimensions(r: &mut Reader) -> Result<Vec<usize>, String> {
    let big = r.big();
    match element(r)? {
        (MI_INT32, d) => Ok(decode(d, Num::I32, big)
            .into_iter()
            .map(|v| v.max(0.0) as usize)
            .collect()),
        (ty, _) => Err(format!("dimensions of type {ty}, int32 expected")),
    }
}

/// The array name sub-element.
fn array_name(r: &mut Reader) -> Result<String, String> {
    match element(r)? {
        (MI_INT8, d) => Ok(String::from_utf8_lossy(d)
            .trim_end_matches('\0')
            .to_string()),
        (ty, _) => Err(format!("array name of type {ty}, int8 expected")),
    }
}

/// Why a variable with these flags, class and dimensions is not read, if it is not.
fn skip_reason(flags: u32, class: u32, dims: &[usize]) -> Option<String> {
    let what = match class {
        1 => "cell",
        2 => "struct",
        3 => "object",
        4 => "char",
        5 => "sparse",
        6..=15 if flags & 0x0800 != 0 => "complex",
        6..=15 if flags & 0x0200 != 0 => "logical",
        6..=15 if dims.len() != 2 => return Some(format!("{}-D array", dims.len())),
        6..=15 => return None,
        16 => "function handle",
        17 => "opaque object such as string or table",
        other => return Some(format!("unknown class {other}")),
    };
    Some(what.to_string())
}

/// The real part of a numeric 2-D array.
fn numeric(r: &mut Reader, dims: &[usize]) -> Result<Kind, String> {
    let big = r.big();
    let (ty, data) = element(r)?;
    let ty = storage_type(ty).ok_or_else(|| format!("unsupported storage type {ty}"))?;
    let (rows, cols) = (dims[0], dims[1]);
    let n = rows.saturating_mul(cols);
    if data.len() != n.saturating_mul(ty.size()) {
        return Err(format!(
            "{rows}×{cols} needs {n} value(s), the data holds {} byte(s) of {ty:?}",
            data.len()
        ));
    }
    Ok(Kind::Numeric {
        rows,
        cols,
        values: decode(data, ty, big),
    })
}

/// The numeric type of a data-type tag.
fn storage_type(ty: u32) -> Option<Num> {
    Some(match ty {
        1 => Num::I8,
        2 => Num::U8,
        3 => Num::I16,
        4 => Num::U16,
        5 => Num::I32,
        6 => Num::U32,
        7 => Num::F32,
        9 => Num::F64,
        12 => Num::I64,
        13 => Num::U64,
        _ => return None,
    })
}

/// The sample rate from the first scalar named in [`FS_NAMES`].
fn sample_rate(vars: &[Var]) -> Result<Option<f64>, String> {
    let found = FS_NAMES.iter().find_map(|&want| {
        vars.iter().find_map(|v| match &v.kind {
            Kind::Numeric { values, .. } if v.name == want && values.len() == 1 => {
                Some((want, values[0]))
            }
            _ => None,
        })
    });
    match found {
        None => Ok(None),
        Some((_, fs)) if fs.is_finite() && fs > 0.0 => Ok(Some(fs)),
        Some((name, fs)) => Err(format!(
            "sample rate `{name}` = {fs} is not a positive finite number"
        )),
    }
}

/// Splits the variables into offered columns (with their values) and skipped descriptions.
fn catalog(vars: Vec<Var>) -> (Vec<Offer>, Vec<Vec<f64>>, Vec<String>) {
    let mut offers = Vec::new();
    let mut values = Vec::new();
    let mut skipped = Vec::new();
    for var in vars {
        match var.kind {
            Kind::Skipped(why) => skipped.push(format!("{} ({why})", var.name)),
            Kind::Numeric {
                rows,
                cols,
                values: v,
            } => match columns_of(&var.name, rows, cols, v) {
                Ok(cols) => cols.into_iter().for_each(|(o, v)| {
                    offers.push(o);
                    values.push(v);
                }),
                Err(why) => skipped.push(format!("{} ({why})", var.name)),
            },
        }
    }
    (offers, values, skipped)
}

/// The columns of a numeric `rows`×`cols` array (column-major `v`), or why there are none.
fn columns_of(
    name: &str,
    rows: usize,
    cols: usize,
    v: Vec<f64>,
) -> Result<Vec<(Offer, Vec<f64>)>, String> {
    let offer = |n: String, aliases: Vec<String>| Offer { name: n, aliases };
    match (rows, cols) {
        (0, _) | (_, 0) => Err(format!("empty {rows}×{cols}")),
        (1, 1) if FS_NAMES.contains(&name) => Err("scalar, taken as the sample rate".into()),
        (1, 1) => Err("scalar".into()),
        (1, _) | (_, 1) => Ok(vec![(offer(name.into(), vec![format!("{name}[0]")]), v)]),
        (r, c) if r == c => Err(format!(
            "square {r}×{c}: which dimension is time is ambiguous"
        )),
        (r, c) => Ok((0..r.min(c))
            .map(|j| {
                let col: Vec<f64> = if r > c {
                    v[j * r..(j + 1) * r].to_vec()
                } else {
                    v.iter().skip(j).step_by(r).copied().collect()
                };
                (offer(format!("{name}[{j}]"), Vec::new()), col)
            })
            .collect()),
    }
}

#[cfg(test)]
mod tests {
    use super::super::read_signal_file;
    use super::super::test_util::{assert_quantised, fixture, named, sine, temp, truncated};
    use super::*;

    #[test]
    fn reads_uncompressed_and_compressed_scipy_files() {
        for name in ["mat_v5_uncompressed.mat", "mat_v5_compressed.mat"] {
            let sel = named(&[
                "a1", "acc[0]", "acc[1]", "raw16", "tach", "count", "raw16[0]",
            ]);
            let f = read_signal_file(&fixture(name), &sel).expect(name);
            assert_eq!(f.format, FileFormat::Mat);
            assert_eq!(f.fs_hz, Some(12800.0));
            let c = &f.channels;
            assert_eq!(c[0].name, "a1");
            assert_eq!(c[1].name, "acc[0]");
            for i in 0..1000 {
                let s = sine(50.0, 12800.0, i);
                let cos = (2.0 * std::f64::consts::PI * 120.0 * i as f64 / 12800.0).cos();
                assert_quantised(c[0].samples[i], s, 20);
                assert_eq!(c[1].samples[i], c[0].samples[i]);
                assert_quantised(c[2].samples[i], cos, 20);
                assert_quantised(c[3].samples[i], 16384.0 * s, 0);
                assert_eq!(c[4].samples[i], if i % 64 < 4 { 5.0 } else { 0.0 });
                assert_eq!(c[5].samples[i], 100_000.0 * i as f64 - 5e7);
            }
            assert_eq!(c[6].samples, c[3].samples);
            let first = read_signal_file(&fixture(name), &[ColumnSelector::First]).expect("first");
            assert_eq!(first.channels[0].name, "a1");
        }
    }

    #[test]
    fn missing_variable_lists_variables_and_skipped() {
        let e = read_signal_file(&fixture("mat_v5_compressed.mat"), &named(&["acc"]))
            .expect_err("acc is a matrix");
        let msg = e.to_string();
        assert!(msg.contains("mat_v5_compressed.mat"), "{msg}");
        assert!(msg.contains("no variable `acc` in this MAT file"), "{msg}");
        assert!(
            msg.contains("available: a1, acc[0], acc[1], raw16, tach, count;"),
            "{msg}"
        );
        assert!(msg.contains("meta (struct)"), "{msg}");
        assert!(msg.contains("z (complex)"), "{msg}");
        assert!(msg.contains("unit (char)"), "{msg}");
        assert!(
            msg.contains("fs (scalar, taken as the sample rate)"),
            "{msg}"
        );
    }

    #[test]
    fn non_finite_values_name_variable_index_and_count() {
        let e = read_signal_file(&fixture("mat_nonfinite.mat"), &named(&["x"])).expect_err("nan");
        match e {
            InputError::NonFinite {
                ref column,
                index,
                count,
                ..
            } => assert_eq!((column.as_str(), index, count), ("x", 3, 2)),
            ref other => panic!("{other}"),
        }
        assert!(e.to_string().contains("variable `x`, index 3: NaN"), "{e}");
    }

    #[test]
    fn truncated_and_foreign_files_are_format_errors() {
        for (name, keep) in [
            ("mat_v5_compressed.mat", 3000),
            ("mat_v5_uncompressed.mat", 20_000),
            ("mat_v5_uncompressed.mat", 100),
        ] {
            let p = truncated(name, keep);
            let e = read_signal_file(&p, &named(&["a1"])).expect_err("truncated");
            assert!(
                matches!(
                    e,
                    InputError::Format {
                        format: FileFormat::Mat,
                        ..
                    }
                ),
                "{e}"
            );
            assert!(e.to_string().contains("truncated"), "{e}");
        }
        let mut v73 = b"MATLAB 7.3 MAT-file, Platform: GLNXA64".to_vec();
        v73.resize(512, b' ');
        let e = read_signal_file(&temp("v73.mat", &v73), &named(&["a1"])).expect_err("hdf5");
        assert!(e.to_string().contains("HDF5"), "{e}");
    }

    #[test]
    fn a_repeated_variable_is_its_last_copy_as_matlab_reads_it() {
        // Each variable twice, the first copy all zeros (make_fixtures.py, `mat_repeated`).
        let f = read_signal_file(&fixture("mat_repeated.mat"), &named(&["ch1", "ch2"]))
            .expect("repeated names");
        assert_eq!(f.fs_hz, Some(25600.0), "the first copy's fs is 0");
        for i in 0..1000 {
            assert_quantised(f.channels[0].samples[i], sine(50.0, 25600.0, i), 20);
            let cos = (2.0 * std::f64::consts::PI * 120.0 * i as f64 / 25600.0).cos();
            assert_quantised(f.channels[1].samples[i], cos, 20);
        }
        let first = read_signal_file(&fixture("mat_repeated.mat"), &[ColumnSelector::First])
            .expect("first");
        assert_eq!(first.channels[0].name, "ch1");
        assert!(first.channels[0].samples.iter().any(|v| *v != 0.0));
    }

    #[test]
    fn wide_matrices_give_rows_and_square_ones_are_skipped() {
        let cols = columns_of("m", 2, 3, vec![1.0, 4.0, 2.0, 5.0, 3.0, 6.0]).expect("2x3");
        assert_eq!(cols[0].1, vec![1.0, 2.0, 3.0]);
        assert_eq!(cols[1].0.name, "m[1]");
        assert_eq!(cols[1].1, vec![4.0, 5.0, 6.0]);
        assert!(columns_of("m", 2, 2, vec![0.0; 4]).is_err());
    }
}
