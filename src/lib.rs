//! geartwin: a condition-monitoring digital twin for the high-speed helical stage of wind-turbine
//! gearboxes.
//!
//! # Layers
//!
//! The modules follow the data flow of `architecture.md`; each imports only from the layers
//! before it (checked by a test on the source, `architecture_tests`), and `docs/architecture.md`
//! draws the picture:
//!
//! ```text
//! model ─┬─ analysis ──────────────┐
//!        ├─ daq (sensor model) ────┼─ diagnostics ─ alarm ─ stream ─ record ─ rig ─ twin ─ cli
//! drivetrain ──────────────────────┘        ▲
//!                            input (files) ─┘        plot (figures of analysis and diagnostics)
//! ```
//!
//! - [`signal`]: the one multichannel signal type (rate, start time, named channels), owned or
//!   borrowed, that DAQ blocks, files, windows and the drivetrain input all are;
//! - [`model`]: the nonlinear 8-DOF helical gear pair (physics only, no I/O);
//! - [`drivetrain`]: the description of a gearbox (shafts, stages, bearings, tach) and its
//!   kinematics;
//! - [`analysis`]: Poincaré sections, spectra, Lyapunov exponents, the 0-1 test, regimes and
//!   bifurcation sweeps over the model;
//! - [`daq`]: the simulated data-acquisition system on the model (channels, tach, anti-aliased
//!   resampling, noise, speed fluctuation);
//! - [`diagnostics`]: pure signal processing from a vibration signal to indicators, sidebands,
//!   health and the signature match (no I/O, no model runs);
//! - [`input`]: the file edge: CSV, MATLAB, WAV and TDMS signals;
//! - [`alarm`]: the ISA-18.2 alarm state machine (levels, latching, shelving, suppression,
//!   quality);
//! - [`stream`]: key expressions, message types (one per schema in `schemas/`) and, with the
//!   `zenoh` feature, sessions;
//! - [`record`]: MCAP recordings, written and read back;
//! - [`rig`]: the simulated test rig that publishes frames like a real DAQ;
//! - [`twin`]: the per-asset pipeline, the signature banks and, with `zenoh`, the node;
//! - `board` (feature `board`, in `cli`): the operator board (HTTP, live updates) and the
//!   Foxglove live view, fed from Zenoh;
//! - `plot` (feature `plot`): figures (PNG and SVG) of runs, sweeps and diagnoses.
//!
//! # Features
//!
//! `cli` (default) builds the `geartwin` binary and enables `zenoh` (sessions, rig publisher,
//! node) and `plot` (figures). `cargo check --lib --no-default-features` builds the library
//! without any of them: model, DAQ, analysis, diagnostics, alarms, messages and recordings.
//!
//! # Example
//!
//! Simulate two seconds of the paper's gearbox through the DAQ model and diagnose the pinion
//! housing's accelerometer with the tach, as a measured signal would be:
//!
//! ```
//! use geartwin::{acquire, diagnose, Config, GearModel, PipelineConfig, SensorConfig};
//! use geartwin::{SignalInput, SpeedSource};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let config = Config::paper();
//! let model = GearModel::new(&config)?;
//! let record = acquire(&model, 2.0, &SensorConfig::default())?;
//! let input = SignalInput {
//!     samples: record.signals.samples(0),
//!     fs_hz: record.signals.fs_hz,
//!     t0_s: record.signals.t0_s,
//!     pinion_teeth: config.pinion.teeth as usize,
//!     wheel_teeth: config.wheel.teeth as usize,
//!     speed: SpeedSource::Tach(record.pinion_tach_s.clone()),
//!     load_nm: Some(config.load.pinion_torque_nm),
//! };
//! let diagnosis = diagnose(&input, &PipelineConfig::default())?;
//! // The mesh frequency is Z_pinion times the pinion's shaft speed.
//! let mesh_hz = config.pinion.teeth as f64 * config.operating.pinion_rpm / 60.0;
//! assert!((diagnosis.mesh_frequency_hz - mesh_hz).abs() < 1e-6 * mesh_hz);
//! # Ok(())
//! # }
//! ```

#![warn(missing_docs)]

/// The crate version, as messages and recordings state it.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

pub mod alarm;
pub mod analysis;
#[cfg(feature = "board")]
pub mod board;
pub mod daq;
pub mod diagnostics;
pub mod drivetrain;
pub mod input;
pub mod model;
#[cfg(feature = "plot")]
pub mod plot;
pub mod record;
pub mod rig;
pub mod signal;
pub mod stream;
pub mod twin;

pub use daq::{acquire, SensorConfig, SensorRecord};
pub use diagnostics::pipeline::{diagnose, PipelineConfig, SignalInput, SpeedSource};
pub use diagnostics::report::{Diagnosis, Verdict};
pub use drivetrain::Drivetrain;
pub use model::{Config, GearModel};

#[cfg(test)]
mod architecture_tests;
