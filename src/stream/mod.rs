//! The wire: key expressions and message types (`architecture.md`, "Zenoh key expressions").
//!
//! Every payload is JSON described by one schema in `schemas/`; the structs here are the only
//! Rust side of those schemas; [`session`] opens Zenoh sessions and fixes the QoS of each kind.

pub mod keys;
pub mod messages;
pub mod schemas;
// Unit tests only: compares `schemas/*.json` with the shapes schemars derives from the types.
#[cfg(test)]
mod schema_agreement;
#[cfg(feature = "zenoh")]
pub mod session;
