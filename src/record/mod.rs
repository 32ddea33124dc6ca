//! MCAP recordings: every message with its JSON schema, readable by the `mcap` crate, Python's
//! `mcap` and Foxglove (`architecture.md`).
//!
//! - [`mcap_file`]: one MCAP file of JSON messages (zstd chunks, flush, finish, abandon);
//! - [`recorder`]: the node's recorder, a background thread with rotation, periodic flush and
//!   recovery from full disks;
//! - [`naming`]: the names of a recording's files and the UTC times in them;
//! - [`reader`]: reading a recording back, damaged or not;
//! - [`migrate`]: old wire words of recorded messages rewritten to the current ones;
//! - [`inspect`]: what `geartwin inspect` reports;
//! - [`foxglove`]: `foxglove.Log` messages (alarm events in Foxglove's log panel);
//! - [`error`]: what goes wrong.

pub mod error;
pub mod foxglove;
pub mod inspect;
pub mod mcap_file;
pub mod migrate;
pub mod naming;
pub mod reader;
pub mod recorder;

pub use error::RecordError;
