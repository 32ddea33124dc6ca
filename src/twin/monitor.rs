//! What the node asks of an asset's pipeline, whichever kind it is: the twin's gear stage
//! ([`super::asset::AssetPipeline`]) or a real drivetrain of the assets file
//! ([`super::drivetrain_asset::DrivetrainAsset`]).

use super::asset::{AssetPipeline, Emitted};
use super::drivetrain_asset::DrivetrainAsset;
use super::retained::AssetState;
use crate::alarm::AlarmError;
use crate::stream::messages::{AssetCounters, AssetStatus};
use crate::stream::schemas::FrameEncoding;

/// One asset's pipeline as the node runs it on the asset's worker thread.
pub trait AssetMonitor: Send {
    /// The asset id.
    fn asset(&self) -> &str;
    /// Stamps every later output with `node` and its ownership `epoch`.
    fn set_owner(&mut self, node: &str, epoch: u64);
    /// The retained state now, taken at wall time `saved_ns`.
    fn retained(&self, saved_ns: u64) -> AssetState;
    /// Continues from a retained state; one that cannot be restored changes nothing.
    fn restore(&mut self, state: &AssetState) -> Result<(), AlarmError>;
    /// Whether samples wait in the window for a diagnosis not yet made.
    fn has_partial_window(&self) -> bool;
    /// Whether the retained state changed since the last call (and resets the flag).
    fn take_state_changed(&mut self) -> bool;
    /// The input counters.
    fn counters(&self) -> AssetCounters;
    /// Counts a frame dropped before it reached the pipeline (queue full).
    fn count_overload_drop(&mut self);
    /// Counts a frame dropped because the asset's queue held its byte budget.
    fn count_byte_budget_drop(&mut self);
    /// Counts an alarm command dropped because the queue was full.
    fn count_command_drop(&mut self);
    /// Counts a message that could not be serialised.
    fn count_serialize_failure(&mut self);
    /// Counts `n` messages handed to the recorder.
    fn count_recorded(&mut self, n: u64);
    /// The status a late joiner gets.
    fn status(&self) -> AssetStatus;
    /// One frame payload in `encoding`.
    fn on_frame_encoded(&mut self, payload: &[u8], encoding: FrameEncoding) -> Vec<Emitted>;
    /// A frame refused unread (larger than the payload limit).
    fn on_oversize(&mut self, bytes: usize) -> Vec<Emitted>;
    /// One alarm command payload.
    fn on_command(&mut self, payload: &[u8]) -> Vec<Emitted>;
    /// One commissioning command payload.
    fn on_commission_command(&mut self, payload: &[u8]) -> Vec<Emitted>;
}

impl AssetMonitor for AssetPipeline {
    fn asset(&self) -> &str {
        AssetPipeline::asset(self)
    }
    fn set_owner(&mut self, node: &str, epoch: u64) {
        AssetPipeline::set_owner(self, node, epoch);
    }
    fn retained(&self, saved_ns: u64) -> AssetState {
        AssetPipeline::retained(self, saved_ns)
    }
    fn restore(&mut self, state: &AssetState) -> Result<(), AlarmError> {
        AssetPipeline::restore(self, state)
    }
    fn has_partial_window(&self) -> bool {
        AssetPipeline::has_partial_window(self)
    }
    fn take_state_changed(&mut self) -> bool {
        AssetPipeline::take_state_changed(self)
    }
    fn counters(&self) -> AssetCounters {
        AssetPipeline::counters(self)
    }
    fn count_overload_drop(&mut self) {
        AssetPipeline::count_overload_drop(self);
    }
    fn count_byte_budget_drop(&mut self) {
        AssetPipeline::count_byte_budget_drop(self);
    }
    fn count_command_drop(&mut self) {
        AssetPipeline::count_command_drop(self);
    }
    fn count_serialize_failure(&mut self) {
        AssetPipeline::count_serialize_failure(self);
    }
    fn count_recorded(&mut self, n: u64) {
        AssetPipeline::count_recorded(self, n);
    }
    fn status(&self) -> AssetStatus {
        AssetPipeline::status(self)
    }
    fn on_frame_encoded(&mut self, payload: &[u8], encoding: FrameEncoding) -> Vec<Emitted> {
        AssetPipeline::on_frame_encoded(self, payload, encoding)
    }
    fn on_oversize(&mut self, bytes: usize) -> Vec<Emitted> {
        AssetPipeline::on_oversize(self, bytes)
    }
    fn on_command(&mut self, payload: &[u8]) -> Vec<Emitted> {
        AssetPipeline::on_command(self, payload)
    }
    fn on_commission_command(&mut self, payload: &[u8]) -> Vec<Emitted> {
        AssetPipeline::on_commission_command(self, payload)
    }
}

impl AssetMonitor for DrivetrainAsset {
    fn asset(&self) -> &str {
        DrivetrainAsset::asset(self)
    }
    fn set_owner(&mut self, node: &str, epoch: u64) {
        DrivetrainAsset::set_owner(self, node, epoch);
    }
    fn retained(&self, saved_ns: u64) -> AssetState {
        DrivetrainAsset::retained(self, saved_ns)
    }
    fn restore(&mut self, state: &AssetState) -> Result<(), AlarmError> {
        DrivetrainAsset::restore(self, state)
    }
    fn has_partial_window(&self) -> bool {
        DrivetrainAsset::has_partial_window(self)
    }
    fn take_state_changed(&mut self) -> bool {
        DrivetrainAsset::take_state_changed(self)
    }
    fn counters(&self) -> AssetCounters {
        DrivetrainAsset::counters(self)
    }
    fn count_overload_drop(&mut self) {
        let c = self.counters_mut();
        c.received += 1;
        c.rejected += 1;
        c.dropped_overload += 1;
    }
    fn count_byte_budget_drop(&mut self) {
        let c = self.counters_mut();
        c.received += 1;
        c.rejected += 1;
        c.dropped_byte_budget += 1;
    }
    fn count_command_drop(&mut self) {
        self.counters_mut().dropped_commands += 1;
    }
    fn count_serialize_failure(&mut self) {
        self.counters_mut().serialize_failures += 1;
    }
    fn count_recorded(&mut self, n: u64) {
        self.counters_mut().recorded += n;
    }
    fn status(&self) -> AssetStatus {
        DrivetrainAsset::status(self)
    }
    fn on_frame_encoded(&mut self, payload: &[u8], encoding: FrameEncoding) -> Vec<Emitted> {
        DrivetrainAsset::on_frame_encoded(self, payload, encoding)
    }
    fn on_oversize(&mut self, bytes: usize) -> Vec<Emitted> {
        DrivetrainAsset::on_oversize(self, bytes)
    }
    fn on_command(&mut self, payload: &[u8]) -> Vec<Emitted> {
        DrivetrainAsset::on_command(self, payload)
    }
    fn on_commission_command(&mut self, payload: &[u8]) -> Vec<Emitted> {
        DrivetrainAsset::on_commission_command(self, payload)
    }
}
