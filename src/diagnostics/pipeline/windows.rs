//! A record cut into windows, each analysed on its own (as the drivetrain baseline learns).

use crate::diagnostics::error::{DiagError, DiagResult};

/// How a record is cut into windows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Windowing {
    /// N windows of equal length (the remainder at the end is dropped).
    Count(usize),
    /// Windows of this many samples (the remainder at the end is dropped).
    Length(usize),
}

/// Sample ranges of the windows of a record of `len` samples.
pub fn windows(len: usize, w: Windowing) -> DiagResult<Vec<std::ops::Range<usize>>> {
    let size = match w {
        Windowing::Count(n) if n > 0 => len / n,
        Windowing::Length(s) => s,
        Windowing::Count(_) => 0,
    };
    if size == 0 || size > len {
        return Err(DiagError::TooShort {
            what: "record (for the requested windows)",
            need: size.max(1),
            got: len,
        });
    }
    Ok((0..len / size).map(|k| k * size..(k + 1) * size).collect())
}
