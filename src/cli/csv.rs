//! Plain CSV writing: a header and rows of numbers in Rust's shortest round-trip form.

use anyhow::{Context, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// Writes `header` and one row per call of `rows` (each a slice of numbers).
pub fn write_numbers<'a>(
    path: &Path,
    header: &str,
    rows: impl Iterator<Item = &'a [f64]>,
) -> Result<()> {
    let mut out = create(path)?;
    writeln!(out, "{header}")?;
    for row in rows {
        write_row(&mut out, row)?;
    }
    out.flush()
        .with_context(|| format!("writing {}", path.display()))
}

/// Opens a buffered file for writing, naming the path on failure.
pub fn create(path: &Path) -> Result<BufWriter<File>> {
    let file = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    Ok(BufWriter::new(file))
}

/// One comma-separated row of numbers.
pub fn write_row(out: &mut impl Write, row: &[f64]) -> Result<()> {
    for (i, v) in row.iter().enumerate() {
        if i > 0 {
            out.write_all(b",")?;
        }
        write!(out, "{v}")?;
    }
    out.write_all(b"\n")?;
    Ok(())
}
