//! The node's pipeline over recorded messages, without Zenoh: `replay --diagnose`. The inputs
//! (frames and operator commands) go through the same [`AssetPipeline`]s in file order, so the
//! outputs equal those of the live run that made the recording.

use std::collections::BTreeMap;
use std::sync::Arc;

use super::asset::{AssetPipeline, Emitted};
use super::bank::BankCache;
use super::settings::TwinSettings;
use super::validate::asset_of_key;
use crate::record::reader::{RecordedMessage, Recording};
use crate::stream::messages::AssetCounters;
use crate::stream::schemas::{self, FrameEncoding};

/// True for the schemas a node takes in: vibration frames and alarm commands.
pub fn is_node_input(schema_name: &str) -> bool {
    schema_name == schemas::VIBRATION_FRAME.name || schema_name == schemas::ALARM_COMMAND.name
}

/// The node's inputs in a recording (frames and commands), in the order the live node took them:
/// by log time, then by the recorder's sequence number.
pub fn node_inputs(recording: &Recording) -> Vec<&RecordedMessage> {
    let mut inputs: Vec<&RecordedMessage> = recording
        .messages
        .iter()
        .filter(|m| is_node_input(&m.schema_name))
        .collect();
    inputs.sort_by_key(|m| (m.log_time_ns, m.sequence));
    inputs
}

/// One recorded input message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordedInput<'a> {
    /// Topic (the key expression it arrived on).
    pub topic: &'a str,
    /// Its schema name.
    pub schema_name: &'a str,
    /// The encoding of a frame (from the channel's message encoding; JSON for commands).
    pub encoding: FrameEncoding,
    /// Its payload.
    pub data: &'a [u8],
}

impl<'a> From<&'a RecordedMessage> for RecordedInput<'a> {
    fn from(m: &'a RecordedMessage) -> Self {
        Self {
            topic: &m.topic,
            schema_name: &m.schema_name,
            encoding: m.frame_encoding(),
            data: &m.data,
        }
    }
}

/// Runs the pipelines over recorded inputs.
#[derive(Debug)]
pub struct OfflineTwin {
    settings: Arc<TwinSettings>,
    banks: Arc<BankCache>,
    assets: BTreeMap<String, AssetPipeline>,
    /// Messages on topics that are not node inputs (outputs of the live run), skipped.
    pub skipped: u64,
}

impl OfflineTwin {
    /// An offline twin with `settings`.
    pub fn new(settings: Arc<TwinSettings>, banks: Arc<BankCache>) -> Self {
        Self {
            settings,
            banks,
            assets: BTreeMap::new(),
            skipped: 0,
        }
    }

    /// Feeds one recorded message; returns what the pipeline emitted.
    pub fn feed(&mut self, input: RecordedInput<'_>) -> Vec<Emitted> {
        if !is_node_input(input.schema_name) {
            self.skipped += 1;
            return Vec::new();
        }
        let is_frame = input.schema_name == schemas::VIBRATION_FRAME.name;
        let Some(asset) = asset_of_key(self.settings.prefix(), input.topic) else {
            self.skipped += 1;
            return Vec::new();
        };
        let (settings, banks) = (self.settings.clone(), self.banks.clone());
        let pipeline = self
            .assets
            .entry(asset.to_string())
            .or_insert_with(|| AssetPipeline::new(asset, settings, banks));
        if is_frame {
            pipeline.on_frame_encoded(input.data, input.encoding)
        } else {
            pipeline.on_command(input.data)
        }
    }

    /// Counters per asset.
    pub fn counters(&self) -> BTreeMap<String, AssetCounters> {
        self.assets
            .iter()
            .map(|(k, p)| (k.clone(), p.counters()))
            .collect()
    }
}
