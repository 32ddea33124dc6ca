//! geartwin: a condition-monitoring digital twin for the high-speed helical stage of wind-turbine
//! gearboxes.
//!
//! The library follows the data flow of `architecture.md`:
//! - [`model`]: the nonlinear 8-DOF helical gear pair (physics only, no I/O);
//! - [`analysis`]: Poincaré sections, spectra, Lyapunov exponents, the 0-1 test, regimes and
//!   bifurcation sweeps over the model;
//! - [`plot`]: figures.

pub mod analysis;
pub mod model;
pub mod plot;
