//! The wire: key expressions and message types (`architecture.md`, "Zenoh key expressions").
//!
//! Every payload is JSON described by one schema in `schemas/`; the structs here are the only
//! Rust side of those schemas. The Zenoh session itself arrives with the twin node.

pub mod keys;
pub mod messages;
pub mod schemas;
