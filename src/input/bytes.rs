//! A bounds-checked byte cursor and numeric decoding shared by the MAT and TDMS readers.
//!
//! Every read that would run past the end is an `Err` with a "truncated" reason naming the
//! offset, never a panic.

/// A cursor over a byte slice with a fixed byte order.
pub(super) struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
    big: bool,
}

/// Reads a fixed-size number in the reader's byte order.
macro_rules! read_num {
    ($name:ident, $ty:ty) => {
        /// Reads one number in the reader's byte order.
        pub(super) fn $name(&mut self) -> Result<$ty, String> {
            let mut a = [0u8; std::mem::size_of::<$ty>()];
            a.copy_from_slice(self.take(std::mem::size_of::<$ty>())?);
            Ok(if self.big {
                <$ty>::from_be_bytes(a)
            } else {
                <$ty>::from_le_bytes(a)
            })
        }
    };
}

impl<'a> Reader<'a> {
    /// A cursor at the start of `buf`; `big` selects big-endian numbers.
    pub(super) fn new(buf: &'a [u8], big: bool) -> Self {
        Self { buf, pos: 0, big }
    }

    /// The offset of the next byte.
    pub(super) fn pos(&self) -> usize {
        self.pos
    }

    /// Bytes left.
    pub(super) fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }

    /// Whether numbers are big-endian.
    pub(super) fn big(&self) -> bool {
        self.big
    }

    /// The next `n` bytes.
    pub(super) fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        if n > self.remaining() {
            return Err(format!(
                "truncated: {n} byte(s) needed at offset {}, only {} left",
                self.pos,
                self.remaining()
            ));
        }
        let out = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(out)
    }

    /// Skips up to `n` bytes (padding that may be missing at the very end).
    pub(super) fn skip_up_to(&mut self, n: usize) {
        self.pos += n.min(self.remaining());
    }

    read_num!(u32, u32);
    read_num!(u64, u64);
}

/// The numeric storage types both formats use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Num {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl Num {
    /// Bytes per value.
    pub(super) fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::I64 | Self::U64 | Self::F64 => 8,
        }
    }
}

/// Decodes one value of `N` bytes.
macro_rules! conv {
    ($chunk:expr, $ty:ty, $big:expr) => {{
        let mut a = [0u8; std::mem::size_of::<$ty>()];
        a.copy_from_slice($chunk);
        (if $big {
            <$ty>::from_be_bytes(a)
        } else {
            <$ty>::from_le_bytes(a)
        }) as f64
    }};
}

/// Decodes `bytes` (a whole number of values of type `ty`) to f64; 64-bit integers beyond 2^53
/// lose precision. A trailing partial value is ignored (callers check the length first).
pub(super) fn decode(bytes: &[u8], ty: Num, big: bool) -> Vec<f64> {
    let chunks = bytes.chunks_exact(ty.size());
    match ty {
        Num::I8 => chunks.map(|c| conv!(c, i8, big)).collect(),
        Num::U8 => chunks.map(|c| conv!(c, u8, big)).collect(),
        Num::I16 => chunks.map(|c| conv!(c, i16, big)).collect(),
        Num::U16 => chunks.map(|c| conv!(c, u16, big)).collect(),
        Num::I32 => chunks.map(|c| conv!(c, i32, big)).collect(),
        Num::U32 => chunks.map(|c| conv!(c, u32, big)).collect(),
        Num::I64 => chunks.map(|c| conv!(c, i64, big)).collect(),
        Num::U64 => chunks.map(|c| conv!(c, u64, big)).collect(),
        Num::F32 => chunks.map(|c| conv!(c, f32, big)).collect(),
        Num::F64 => chunks.map(|c| conv!(c, f64, big)).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_both_byte_orders_and_refuses_overruns() {
        let mut r = Reader::new(&[1, 0, 0, 0, 0, 0, 0, 2], false);
        assert_eq!(r.u32(), Ok(1));
        let mut b = Reader::new(&[0, 0, 0, 2], true);
        assert_eq!(b.u32(), Ok(2));
        let e = r.u64().expect_err("overrun");
        assert!(e.contains("truncated") && e.contains("offset 4"), "{e}");
        assert_eq!(
            decode(&[0xff, 0x7f, 0, 0x80], Num::I16, false),
            vec![32767.0, -32768.0]
        );
        assert_eq!(decode(&1.5f32.to_be_bytes(), Num::F32, true), vec![1.5]);
    }
}
