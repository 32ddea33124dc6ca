//! Diagnostics: the pure signal-processing core (no I/O, no model), following
//! `shared/spec/diagnostics.md`.
//!
//! Pipeline: [`tach::validate_pulses`] (or [`speed::estimate_speed`] +
//! [`tach::synthetic_pulses`] without a tachometer) → [`order::order_track`] →
//! [`tsa::tsa_of`] → [`signals::separate`] → [`indicators::compute_indicators`], with
//! [`sidebands`] for line amplitudes of either shaft and [`baseline`] for the model-free health
//! indicator. Every function takes plain slices and returns plain structs or a
//! [`error::DiagError`].
//! [`sensor`]: the simulated DAQ (channels, tach, anti-aliased resampling, noise) on the model.

pub mod baseline;
pub mod error;
mod fft;
pub mod indicators;
pub mod order;
pub mod sensor;
pub mod sidebands;
pub mod signals;
pub mod signatures;
pub mod speed;
pub mod tach;
pub mod tsa;

pub use error::{DiagError, DiagResult};
pub use indicators::Indicators;

#[cfg(test)]
mod pipeline_tests;
