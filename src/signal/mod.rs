//! The one multichannel signal type: channels sampled together at one rate from one start time,
//! each by its name.
//!
//! A DAQ block and a whole acquisition (`daq`), the selected columns of a file (`input`), an
//! asset's analysis window (`twin`) and the drivetrain diagnosis's input (`diagnostics`) are all
//! [`Signals`]. The storage of the samples is the type parameter: `Signals` (the default,
//! `Vec<f64>` per channel) owns them; [`SignalsView`] (`&[f64]` per channel) borrows them, so a
//! window of a record is a view of the record's samples ([`Signals::slice`]), not a copy.
//!
//! Sample k of every channel is at time `t0_s + k / fs_hz`.

use std::ops::Range;

/// One named channel of uniformly spaced samples.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SignalChannel<S = Vec<f64>> {
    /// Its name: the DAQ channel, the file's column, variable or channel, the frame's channel.
    pub name: String,
    /// Its samples, in the channel's unit.
    pub samples: S,
}

/// Channels sampled together: one rate, one start time, named channels of one length.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Signals<S = Vec<f64>> {
    /// Sample rate (Hz).
    pub fs_hz: f64,
    /// Time of sample 0 (s), on the clock of the source (the model's, the stream's, 0 for a file).
    pub t0_s: f64,
    /// The channels, in the order the source gives them.
    pub channels: Vec<SignalChannel<S>>,
}

/// Borrowed signals: a view of a record's or a window's samples.
pub type SignalsView<'a> = Signals<&'a [f64]>;

/// Why signals are not usable as one multichannel record.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SignalError {
    /// No channel at all.
    #[error("no channel given")]
    NoChannel,
    /// A channel without samples.
    #[error("channel `{0}` has no samples")]
    Empty(String),
    /// Channels of different lengths.
    #[error("channel `{name}` has {len} samples, channel `{first}` {first_len}; channels sampled together have one length")]
    Lengths {
        /// The first channel.
        first: String,
        /// Its length.
        first_len: usize,
        /// The channel that differs.
        name: String,
        /// Its length.
        len: usize,
    },
    /// The same name twice.
    #[error("channel `{0}` is given twice")]
    Duplicate(String),
    /// A sample rate that is not a positive number.
    #[error("sample rate must be a positive number of Hz, got {0}")]
    SampleRate(f64),
}

impl<S: AsRef<[f64]>> Signals<S> {
    /// Samples per channel (the first channel's; [`Signals::check`] makes them one length).
    pub fn len(&self) -> usize {
        self.channels
            .first()
            .map_or(0, |c| c.samples.as_ref().len())
    }

    /// True without samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Time of sample k (s): `t0_s + k / fs_hz`.
    pub fn time_s(&self, k: usize) -> f64 {
        self.t0_s + k as f64 / self.fs_hz
    }

    /// The samples of the channel named `name`, if there is one.
    pub fn channel(&self, name: &str) -> Option<&[f64]> {
        self.channels
            .iter()
            .find(|c| c.name == name)
            .map(|c| c.samples.as_ref())
    }

    /// The samples of channel `i` (in order); empty past the last channel.
    pub fn samples(&self, i: usize) -> &[f64] {
        self.channels.get(i).map_or(&[], |c| c.samples.as_ref())
    }

    /// The channels' names, in order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.channels.iter().map(|c| c.name.as_str())
    }

    /// A view of all samples.
    pub fn view(&self) -> SignalsView<'_> {
        self.map_samples(self.t0_s, |x| x)
    }

    /// A view of samples `range` of every channel, its start time that of sample
    /// `range.start`. Panics when the range runs past [`Signals::len`], as slicing does.
    pub fn slice(&self, range: Range<usize>) -> SignalsView<'_> {
        self.map_samples(self.time_s(range.start), |x| &x[range.clone()])
    }

    /// A copy that owns its samples.
    pub fn copied(&self) -> Signals {
        self.map_samples(self.t0_s, <[f64]>::to_vec)
    }

    /// The same channels and rate, starting at `t0_s`, each channel's samples mapped by `f`.
    fn map_samples<'s, T>(&'s self, t0_s: f64, f: impl Fn(&'s [f64]) -> T) -> Signals<T> {
        Signals {
            fs_hz: self.fs_hz,
            t0_s,
            channels: self
                .channels
                .iter()
                .map(|c| SignalChannel {
                    name: c.name.clone(),
                    samples: f(c.samples.as_ref()),
                })
                .collect(),
        }
    }

    /// Checks that these are usable signals: a positive rate, at least one channel, no name
    /// twice, every channel of one non-zero length. Returns that length.
    pub fn check(&self) -> Result<usize, SignalError> {
        if !(self.fs_hz.is_finite() && self.fs_hz > 0.0) {
            return Err(SignalError::SampleRate(self.fs_hz));
        }
        let first = self.channels.first().ok_or(SignalError::NoChannel)?;
        let n = first.samples.as_ref().len();
        for (i, c) in self.channels.iter().enumerate() {
            let len = c.samples.as_ref().len();
            if len == 0 {
                return Err(SignalError::Empty(c.name.clone()));
            }
            if len != n {
                return Err(SignalError::Lengths {
                    first: first.name.clone(),
                    first_len: n,
                    name: c.name.clone(),
                    len,
                });
            }
            if self.channels[..i].iter().any(|o| o.name == c.name) {
                return Err(SignalError::Duplicate(c.name.clone()));
            }
        }
        Ok(n)
    }
}

impl Signals {
    /// No channels yet, sampled at `fs_hz` from `t0_s`.
    pub fn new(fs_hz: f64, t0_s: f64) -> Self {
        Self {
            fs_hz,
            t0_s,
            channels: Vec::new(),
        }
    }

    /// Adds a channel (builder style).
    pub fn with_channel(mut self, name: impl Into<String>, samples: Vec<f64>) -> Self {
        self.channels.push(SignalChannel {
            name: name.into(),
            samples,
        });
        self
    }

    /// Makes the channels exactly `names`, in order, keeping their buffers (and so their
    /// capacity) when the names are already these; no allocation on a stream's later blocks.
    /// True when they changed (every channel then starts empty).
    pub fn set_names<'n>(&mut self, names: impl ExactSizeIterator<Item = &'n str> + Clone) -> bool {
        let same = self.channels.len() == names.len()
            && self
                .channels
                .iter()
                .zip(names.clone())
                .all(|(c, n)| c.name == n);
        if !same {
            self.channels = names
                .map(|n| SignalChannel {
                    name: n.to_string(),
                    samples: Vec::new(),
                })
                .collect();
        }
        !same
    }

    /// Appends `other`'s samples channel by channel (same names in the same order; the caller
    /// checks that they are continuous).
    pub fn append<S: AsRef<[f64]>>(&mut self, other: &Signals<S>) {
        for (c, o) in self.channels.iter_mut().zip(&other.channels) {
            c.samples.extend_from_slice(o.samples.as_ref());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two() -> Signals {
        Signals::new(1000.0, 2.0)
            .with_channel("a", (0..10).map(f64::from).collect())
            .with_channel("b", (10..20).map(f64::from).collect())
    }

    #[test]
    fn a_slice_is_the_samples_of_its_range_and_starts_at_their_time() {
        let s = two();
        let v = s.slice(3..7);
        assert_eq!(v.len(), 4);
        assert_eq!(v.channel("b"), Some(&[13.0, 14.0, 15.0, 16.0][..]));
        assert_eq!(v.t0_s, 2.003);
        assert_eq!(v.time_s(1), s.time_s(4));
        assert_eq!(s.view(), s.slice(0..10));
        assert_eq!(v.copied().view(), v);
        assert_eq!(s.channel("c"), None);
        assert_eq!(s.samples(2), &[] as &[f64]);
    }

    #[test]
    fn unusable_signals_are_named() {
        assert_eq!(two().check(), Ok(10));
        let mut s = two();
        s.channels[1].samples.pop();
        assert!(matches!(
            s.check(),
            Err(SignalError::Lengths {
                len: 9,
                first_len: 10,
                ..
            })
        ));
        let s = two().with_channel("a", vec![0.0; 10]);
        assert_eq!(s.check(), Err(SignalError::Duplicate("a".into())));
        assert_eq!(Signals::new(1.0, 0.0).check(), Err(SignalError::NoChannel));
        let s = Signals::new(1.0, 0.0).with_channel("x", vec![]);
        assert_eq!(s.check(), Err(SignalError::Empty("x".into())));
        assert!(matches!(
            two_at(f64::NAN).check(),
            Err(SignalError::SampleRate(_))
        ));
        assert!(matches!(
            two_at(0.0).check(),
            Err(SignalError::SampleRate(_))
        ));
    }

    fn two_at(fs_hz: f64) -> Signals {
        Signals { fs_hz, ..two() }
    }

    #[test]
    fn renaming_to_the_same_names_keeps_the_buffers() {
        let mut s = two();
        s.channels[0].samples.reserve(100);
        let cap = s.channels[0].samples.capacity();
        assert!(!s.set_names(["a", "b"].into_iter()));
        assert_eq!(s.channels[0].samples.capacity(), cap);
        assert!(s.set_names(["a", "c"].into_iter()));
        assert_eq!(s.names().collect::<Vec<_>>(), ["a", "c"]);
        assert!(s.is_empty());
        let mut t = two();
        t.append(&two().slice(0..2));
        assert_eq!(t.len(), 12);
        assert_eq!(t.channel("b").map(|b| b[11]), Some(11.0));
    }
}
