//! Diagnostics: the pure signal-processing core (no I/O, no model), following
//! `shared/spec/diagnostics.md`.
//!
//! Pipeline: [`tach::validate_pulses`] (or [`drivetrain_speed::estimate_stage_speed`] +
//! [`tach::synthetic_pulses`] without a tachometer) → [`order::order_track`] →
//! [`tsa::tsa_of`] → [`signals::separate`] → [`indicators::compute_indicators`], with
//! [`sidebands`] for line amplitudes of either shaft. Every function takes plain slices and returns plain structs or a
//! [`error::DiagError`].
//!
//! [`pipeline::diagnose`] runs the whole chain on one stage's signal (with [`poincare`] features
//! and the [`features`] vector), filling the types of [`report`]; [`drivetrain`] runs it on every
//! stage of a gearbox, and [`drivetrain_baseline`] learns the healthy baseline of a drivetrain
//! (its limit from [`chi2`]) and judges a window against it.
//! [`signatures`] holds the model-based defect-severity bank and the estimate against it (the
//! model runs that fill a bank are in [`crate::twin::signatures`], files are read by
//! [`crate::input`], the simulated DAQ is [`crate::daq`]).

pub mod channel_check;
pub mod chi2;
pub mod commissioning;
pub mod cost;
pub mod drivetrain;
pub mod drivetrain_baseline;
pub mod drivetrain_speed;
pub mod envelope;
pub mod error;
pub mod features;
pub mod indicators;

pub mod order;
pub mod pipeline;
pub mod poincare;
pub mod prognosis;
pub mod prognostic_metrics;
pub mod report;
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
