//! The per-asset pipeline and the node that hosts many (`architecture.md`: manipulation, state
//! detection, health assessment and advisory, in that order).
//!
//! - [`validate`]: decode and check each frame against its asset's stream;
//! - [`assembly`]: frames of a recording → one continuous record (offline tools);
//! - [`window`]: the sliding analysis window;
//! - [`predictor`]: the healthy model in step with the stream (TwinState);
//! - [`signatures`]: the model runs through the DAQ model and the front end that make a bank;
//! - [`envelope`]: one bank over a speed × torque envelope, interpolated between grid points;
//! - [`lattice`]: the envelope cells a node builds for itself under varying operation;
//! - [`bank`]: signature banks per operating point, shared by the assets, and their disk cache;
//! - [`asset`]: one asset's pipeline, from frame to alarm, independent of the wall clock;
//! - [`prognostics`]: each gear's severity history and its remaining useful life;
//! - [`settings`]: what every pipeline shares;
//! - [`latency`]: the node's diagnosis latencies in bounded memory;
//! - [`node`]: the Zenoh node hosting many pipelines;
//! - [`fleet`]: sharing the assets between the nodes of one network;
//! - [`retained`]: the state of an asset that survives restarts and handovers;
//! - [`view`]: what the board and Foxglove draw of a window;
//! - [`offline`]: the same pipelines over a recording.

pub mod assembly;
pub mod asset;
pub mod assets;
pub mod bank;
pub mod drivetrain_asset;
pub mod envelope;
pub mod fleet;
pub mod latency;
pub mod lattice;
pub mod memory;
pub mod monitor;
#[cfg(feature = "zenoh")]
pub mod node;
pub mod offline;
pub mod outputs;
pub mod predictor;
pub mod prognostics;
pub mod retained;
pub mod settings;
pub mod signatures;
pub mod validate;
pub mod view;
pub mod window;
