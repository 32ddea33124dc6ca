//! Typed errors of the diagnostics layer.
//!
//! Every fallible function of `crate::diagnostics` returns [`DiagError`]: each variant says *what*
//! went wrong and, where it applies, *where* (sample or pulse index, frequency range), so that a
//! caller can report a sensor fault instead of a meaningless indicator.

use crate::analysis::spectrum::SpectrumError;
use thiserror::Error;

/// Result alias used throughout `crate::diagnostics`.
pub type DiagResult<T> = Result<T, DiagError>;

/// What is wrong with a channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChannelFault {
    /// Every sample is exactly zero.
    Zero,
    /// At most [`super::channel_check::FLAT_MAX_LEVELS`] distinct values.
    Flat,
    /// Samples pinned at the extreme value in runs.
    Clipped,
}

impl std::fmt::Display for ChannelFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ChannelFault::Zero => "all zeros",
            ChannelFault::Flat => "flat",
            ChannelFault::Clipped => "clipped",
        })
    }
}

/// Everything that can go wrong in the pure signal-processing core.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DiagError {
    /// An input slice was empty.
    #[error("empty input: {what}")]
    Empty {
        /// Which input.
        what: &'static str,
    },
    /// A vibration channel that cannot carry vibration: all zeros, flat or clipped
    /// ([`super::channel_check`]).
    #[error(
        "channel `{channel}` is {fault}: {detail}; check the sensor, its cable and the DAQ's range"
    )]
    DegenerateChannel {
        /// The channel's name.
        channel: String,
        /// What is wrong.
        fault: ChannelFault,
        /// The evidence.
        detail: String,
    },
    /// An input was shorter than the algorithm needs.
    #[error("too few samples in {what}: need at least {need}, got {got}")]
    TooShort {
        /// Which input.
        what: &'static str,
        /// Minimum length.
        need: usize,
        /// Actual length.
        got: usize,
    },
    /// A NaN or infinity in an input.
    #[error("non-finite value in {what} at index {index}")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Index of the first offending value.
        index: usize,
    },
    /// A configuration value out of its domain.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Why it is invalid.
        reason: String,
    },
    /// Channels that are not one multichannel record (lengths, names, rate).
    #[error("{0}")]
    Signals(#[from] crate::signal::SignalError),
    /// Two slices that must have the same length do not.
    #[error("length mismatch in {what}: expected {expected}, got {got}")]
    LengthMismatch {
        /// Which input.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// Tachometer pulse `index` is earlier than pulse `index - 1`.
    #[error("tach pulses not increasing at index {index}: t = {t_s} s after {prev_s} s")]
    NonIncreasingPulse {
        /// Index of the offending pulse.
        index: usize,
        /// Its time.
        t_s: f64,
        /// Time of the previous pulse.
        prev_s: f64,
    },
    /// Tachometer pulse `index` repeats pulse `index - 1` (within the duplicate tolerance).
    #[error("duplicate tach pulse at index {index} (t = {t_s} s)")]
    DuplicatePulse {
        /// Index of the repeated pulse.
        index: usize,
        /// Its time.
        t_s: f64,
    },
    /// The shaft speed implied by pulses `index - 1` and `index` is outside the plausible range.
    #[error(
        "implausible shaft speed {shaft_hz} Hz between pulses {} and {index} (t = {t_s} s); \
         allowed {min_hz}..{max_hz} Hz", index.saturating_sub(1)
    )]
    ImplausibleSpeed {
        /// Index of the later pulse of the interval.
        index: usize,
        /// Time of that pulse.
        t_s: f64,
        /// Implied speed.
        shaft_hz: f64,
        /// Lower plausible bound.
        min_hz: f64,
        /// Upper plausible bound.
        max_hz: f64,
    },
    /// A pulse interval much shorter than the median: a spurious (extra) pulse.
    #[error("spurious tach pulse at index {index} (t = {t_s} s): interval {interval_s} s vs median {median_s} s")]
    SpuriousPulse {
        /// Index of the pulse that ends the short interval.
        index: usize,
        /// Its time.
        t_s: f64,
        /// The short interval.
        interval_s: f64,
        /// The median interval.
        median_s: f64,
    },
    /// A moment ratio is undefined because the signal has no variance (above round-off).
    #[error("zero variance in {what}: the ratio is undefined")]
    ZeroVariance {
        /// Which signal.
        what: &'static str,
    },
    /// A denominator that must be positive is zero (e.g. the mesh carrier amplitude).
    #[error("zero denominator in {what}")]
    ZeroDenominator {
        /// Which quantity.
        what: &'static str,
    },
    /// A requested spectral line lies outside the spectrum.
    #[error("frequency {freq} outside the spectrum (0..{max})")]
    OutOfBand {
        /// Requested frequency (Hz or order).
        freq: f64,
        /// Highest frequency of the spectrum.
        max: f64,
    },
    /// No usable spectral peak in the search range.
    #[error("no spectral peak found between {lo_hz} Hz and {hi_hz} Hz")]
    NoPeak {
        /// Lower search bound.
        lo_hz: f64,
        /// Upper search bound.
        hi_hz: f64,
    },
    /// The speed could not be established from the spectrum (or the tach contradicts it).
    #[error("speed not established: {reason}")]
    SpeedNotEstablished {
        /// What was found and why it is not enough.
        reason: String,
    },
    /// No whole revolution could be resampled.
    #[error("no complete revolution of the signal lies between valid tach pulses")]
    NoRevolutions,
    /// A baseline feature is constant over the healthy population.
    #[error("baseline feature {index} has zero variance over the healthy population")]
    ConstantFeature {
        /// Feature index.
        index: usize,
    },
    /// The (shrunk) covariance is not positive definite.
    #[error("baseline covariance is not positive definite (pivot {index})")]
    NotPositiveDefinite {
        /// Cholesky pivot that failed.
        index: usize,
    },
}

/// Spectrum errors in the diagnostics' terms (the spectrum lives in `crate::analysis`, which
/// cannot know this type). Fields are carried over; the input is named "spectrum input".
impl From<SpectrumError> for DiagError {
    fn from(e: SpectrumError) -> Self {
        const WHAT: &str = "spectrum input";
        match e {
            SpectrumError::TooShort(got) => DiagError::TooShort {
                what: WHAT,
                need: 2,
                got,
            },
            SpectrumError::RecordTooShort { got: 0, .. } => DiagError::Empty { what: WHAT },
            SpectrumError::RecordTooShort { need, got } => DiagError::TooShort {
                what: WHAT,
                need,
                got,
            },
            SpectrumError::InvalidSampleRate(v) => DiagError::InvalidParameter {
                name: "fs_hz",
                reason: format!("must be finite and > 0, got {v}"),
            },
            SpectrumError::NonFinite { index } => DiagError::NonFinite { what: WHAT, index },
            SpectrumError::InvalidParameter { name, reason } => DiagError::InvalidParameter {
                name,
                reason: reason.into(),
            },
            SpectrumError::OutOfBand { freq, max } => DiagError::OutOfBand { freq, max },
        }
    }
}

/// Returns `Err(Empty)` for an empty slice and `Err(NonFinite)` at the first NaN/inf.
pub(crate) fn check_finite(x: &[f64], what: &'static str) -> DiagResult<()> {
    if x.is_empty() {
        return Err(DiagError::Empty { what });
    }
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(DiagError::NonFinite { what, index }),
        None => Ok(()),
    }
}

/// Returns `Err(InvalidParameter)` unless `v` is finite and strictly positive.
pub(crate) fn check_positive(v: f64, name: &'static str) -> DiagResult<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(DiagError::InvalidParameter {
            name,
            reason: format!("must be finite and > 0, got {v}"),
        })
    }
}
