//! MCAP recordings: every message with its JSON schema, readable by the `mcap` crate, Python's
//! `mcap` and Foxglove (`architecture.md`).

pub mod mcap_file;
pub mod foxglove;
