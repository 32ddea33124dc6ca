//! geartwin: a condition-monitoring digital twin for the high-speed helical stage of wind-turbine
//! gearboxes.
//!
//! The library follows the data flow of `architecture.md`:
//! - [`model`]: the nonlinear 8-DOF helical gear pair (physics only, no I/O);
//! - [`analysis`]: Poincaré sections, spectra, Lyapunov exponents, the 0-1 test, regimes and
//!   bifurcation sweeps over the model;
//! - [`drivetrain`]: the description of a gearbox (shafts, stages, bearings, tach) and its
//!   kinematics;
//! - [`diagnostics`]: from a vibration signal to indicators, sidebands and health (state
//!   detection and health assessment);
//! - [`stream`]: key expressions and message types (one per schema in `schemas/`);
//! - [`record`]: MCAP recordings;
//! - [`twin`]: the per-asset pipeline (frame assembly so far);
//! - [`alarm`]: the ISA-18.2 alarm state machine (levels, latching, shelving, suppression, quality);
//! - [`plot`], figures (PNG and SVG) of runs, sweeps and diagnoses.

/// The crate version, as messages and recordings state it.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

pub mod alarm;
pub mod analysis;
pub mod daq;
pub mod diagnostics;
pub mod drivetrain;
pub mod input;
pub mod model;
#[cfg(feature = "plot")]
pub mod plot;
pub mod record;
pub mod rig;
pub mod stream;
pub mod twin;
