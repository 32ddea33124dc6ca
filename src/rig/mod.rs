//! The simulated test rig (the acquisition layer's stand-in): gearboxes whose vibration the model
//! produces through the DAQ model, frame by frame, as a real DAQ would publish it.
//!
//! - [`schedule`]: defect events and operating (speed and torque) profiles;
//! - [`generator`]: one asset's frames;
//! - [`publisher`]: publishing the assets' frames on Zenoh in real time (or as fast as possible).

pub mod generator;
#[cfg(feature = "zenoh")]
pub mod publisher;
pub mod schedule;

pub use generator::{RigAsset, RigSpec};
pub use schedule::{
    parse_duration_s, parse_profile, profile_from_file, DefectEvent, DefectEventProblem,
    DurationError, ProfileError, ScheduleError,
};
