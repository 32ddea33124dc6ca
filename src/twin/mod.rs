//! The per-asset pipeline. So far its first stage: assembling and validating vibration frames.

pub mod assembly;
