//! The wire: key expressions and message types (`architecture.md`, "Zenoh key expressions").
//!
//! Every payload is JSON described by one schema in `schemas/`, except that vibration frames may
//! also be protobuf ([`protobuf`], `schemas/VibrationFrame.proto`), chosen per message by the Zenoh
//! encoding; the structs here are the only Rust side of those schemas; `session` (with the `zenoh`
//! feature) opens Zenoh sessions and fixes the QoS of each kind.

pub mod keys;
pub mod messages;
pub mod protobuf;
pub mod schemas;
// Unit tests only: compares `schemas/*.json` with the shapes schemars derives from the types.
#[cfg(test)]
mod schema_agreement;
#[cfg(feature = "zenoh")]
pub mod session;
