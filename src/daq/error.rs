//! Errors of the DAQ model.

use thiserror::Error;

/// What can go wrong when the simulated data-acquisition system of
/// [`crate::daq`] is set up or run.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SensorError {
    /// A [`super::SensorConfig`] field (or an argument) out of its domain.
    #[error("invalid sensor setting `{field}`: {reason}")]
    InvalidSetting {
        /// The field or argument, e.g. `fs_hz` or `duration_s`.
        field: &'static str,
        /// Why it is invalid, with the value found.
        reason: String,
    },
    /// A channel name that the sensor model does not have.
    #[error("unknown channel `{name}` in `channels`; known channels: {known}")]
    UnknownChannel {
        /// The name as given.
        name: String,
        /// The names that exist.
        known: String,
    },
    /// The resampler (rubato) refused its construction or a processing call.
    #[error("resampler: {0}")]
    Resampler(String),
}

/// A [`SensorError::InvalidSetting`] for `field`.
pub(super) fn invalid(field: &'static str, reason: String) -> SensorError {
    SensorError::InvalidSetting { field, reason }
}
