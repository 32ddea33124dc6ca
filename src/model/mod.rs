//! The physics: the nonlinear 8-DOF helical gear pair of `gear-model.md`.
//!
//! - [`config`]: the TOML configuration, presets and overrides;
//! - [`params`]: derived geometry, speeds and scales;
//! - [`mesh`]: stiffness waves, transmission error, backlash and the defect window;
//! - [`excitation`]: those excitations tabulated on the integration grid;
//! - [`eom`]: the non-dimensional equations of motion and their Jacobian;
//! - [`operation`]: speed and torque over time (varying operation);
//! - [`rk4`]: the classical Runge–Kutta scheme;
//! - [`system`]: the gear pair as one integrable system, with its tangent twin;
//! - [`ensemble`]: many runs of one model (different defects) stepped together in SIMD lanes;
//! - [`torsional`]: the 1-DOF torsional reduction (parametric resonance);
//! - [`linear`]: the linearised system as matrices, for frequency responses and modes.
//!
//! No I/O happens here.

pub mod config;
pub mod ensemble;
pub mod eom;
pub mod error;
pub mod excitation;
pub mod linear;
pub mod mesh;
pub mod operation;
pub mod params;
pub mod rk4;
pub mod system;
pub mod torsional;

pub use config::{Config, DefectGear, Preset};
pub use ensemble::{avx_available, Ensemble, EnsembleError};
pub use eom::{State, STATE_LEN};
pub use error::ConfigError;
pub use operation::{DefectChange, OperatingProfile, OperatingRow, OperatingSample, Operation};
pub use params::Derived;
pub use system::{GearModel, Observation, ObservationSi};
