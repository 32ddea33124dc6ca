//! The simulated test rig (the acquisition layer's stand-in): gearboxes whose vibration the model
//! produces through the DAQ model, frame by frame, as a real DAQ would publish it.
//!
//! - [`schedule`]: defect events and operating (speed and torque) profiles;
//! - [`severity`]: a defect severity that grows along any law (`--severity-profile`);
//! - [`generator`]: one asset's frames;
//! - [`wind`]: a turbine-like speed and torque profile from the NREL 5-MW in turbulent wind;
//! - [`publisher`]: publishing the assets' frames on Zenoh in real time (or as fast as possible).

pub mod generator;
#[cfg(feature = "zenoh")]
pub mod publisher;
pub mod schedule;
pub mod severity;
pub mod wind;

pub use generator::{RigAsset, RigSpec};
pub use schedule::{
    parse_duration_s, parse_profile, profile_from_file, DefectEvent, DefectEventProblem,
    DurationError, ProfileError, ScheduleError,
};
pub use severity::{SeverityProfile, SeverityProfileError, SeverityRow, SEVERITY_STEP_S};
pub use wind::{
    steady_state, turbine_profile, turbine_run, StageScaling, SteadyState, TurbineSample,
    WindError, WindSpec,
};
