//! Fuzzing harness (issue: reliability). `cargo fuzz` needs a nightly toolchain and libFuzzer, so
//! the targets are proptest properties that run under `cargo test` on stable:
//!
//! * `frames`: [`FrameValidator::accept_payload`] on arbitrary bytes, mutated valid frames and
//!   streams of frames with random sequence, time, rate, channel and tach changes; the whole
//!   per-asset pipeline ([`AssetPipeline::on_frame`], [`AssetPipeline::on_command`]) on the same.
//! * `config`: [`Config::from_toml_str`], [`Config::load`] and [`Config::with_override`] on
//!   arbitrary text, mutated defaults, unknown keys, wrong types and out-of-range values; every
//!   configuration they accept is built into a [`GearModel`].
//! * `mcap`: [`read_recording`] / [`scan_recording`] on flipped, truncated, spliced and
//!   length-inflated copies of `recordings/pinion40.mcap`, with the process's memory watched.
//!
//! Each proptest block runs `GEARTWIN_FUZZ_CASES` cases (default 256, so that the file takes
//! well under a minute in `cargo test --release`); the MCAP blocks run
//! `GEARTWIN_FUZZ_MCAP_CASES` (default an eighth of that, at least 8). A long run is one command:
//!
//! ```text
//! GEARTWIN_FUZZ_CASES=100000 GEARTWIN_FUZZ_MCAP_CASES=4000 \
//!     cargo test --release --test fuzz -- --nocapture --test-threads 2
//! ```
//!
//! Every block prints how many inputs it fed (`fuzz <target>: …`). An input that makes a target
//! panic is also written under `target/tmp/fuzz-crashes/<target>/` (every shrinking step; the
//! minimal one is the one proptest reports). Failures worth keeping go into
//! `tests/fuzz-corpus/<target>/`, which [`corpus`] replays through its target on every run.
//!
//! [`FrameValidator::accept_payload`]: geartwin::twin::validate::FrameValidator::accept_payload
//! [`AssetPipeline::on_frame`]: geartwin::twin::asset::AssetPipeline::on_frame
//! [`AssetPipeline::on_command`]: geartwin::twin::asset::AssetPipeline::on_command
//! [`Config::from_toml_str`]: geartwin::model::Config::from_toml_str
//! [`Config::load`]: geartwin::model::Config::load
//! [`Config::with_override`]: geartwin::model::Config::with_override
//! [`GearModel`]: geartwin::model::GearModel
//! [`read_recording`]: geartwin::record::reader::read_recording
//! [`scan_recording`]: geartwin::record::reader::scan_recording

mod config;
mod corpus;
mod frames;
mod mcap;
mod mutate;
mod support;
