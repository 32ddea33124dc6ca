//! Blocks and records of DAQ samples: what the simulated DAQ yields. Both are [`Signals`], each
//! channel named as [`Channel::name`] names it, with the tach pulses beside them.

use super::channel::Channel;
use super::resampler::ResamplerInfo;
use crate::signal::Signals;

/// A block of consecutive DAQ samples, as the real-time rig publishes it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SensorBlock {
    /// Index of the block's first sample in its stream.
    pub first_index: u64,
    /// The channels; sample k of the block is at `signals.t0_s + k / signals.fs_hz`.
    pub signals: Signals,
    /// Pinion tach pulses (s) with `t0_s ≤ t < t0_s + len / fs_hz`.
    pub pinion_tach_s: Vec<f64>,
    /// Wheel tach pulses (s) in the same interval.
    pub wheel_tach_s: Vec<f64>,
}

impl SensorBlock {
    /// Samples per channel.
    pub fn len(&self) -> usize {
        self.signals.len()
    }

    /// True when the block has no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Time (s) of sample k of the block.
    pub fn time_s(&self, k: usize) -> f64 {
        self.signals.time_s(k)
    }

    /// The samples of one channel, if recorded.
    pub fn channel(&self, channel: Channel) -> Option<&[f64]> {
        self.signals.channel(channel.name())
    }

    /// Appends the next block of the record's stream: its samples and tach pulses.
    pub fn append(&mut self, block: &SensorBlock) {
        self.signals.append(&block.signals);
        self.pinion_tach_s.extend_from_slice(&block.pinion_tach_s);
        self.wheel_tach_s.extend_from_slice(&block.wheel_tach_s);
    }
}

/// A whole acquisition (see [`super::acquire`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SensorRecord {
    /// The channels; `signals.t0_s` is the time of sample 0 since the model's t = 0.
    pub signals: Signals,
    /// Pinion tach pulses (s) inside the record.
    pub pinion_tach_s: Vec<f64>,
    /// Wheel tach pulses (s) inside the record.
    pub wheel_tach_s: Vec<f64>,
    /// The noise RMS that was added to each channel (0 without noise).
    pub noise_rms: Vec<f64>,
    /// The resampler as built.
    pub resampler: ResamplerInfo,
}

impl SensorRecord {
    /// Samples per channel.
    pub fn len(&self) -> usize {
        self.signals.len()
    }

    /// True when the record has no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Time (s) of sample k.
    pub fn time_s(&self, k: usize) -> f64 {
        self.signals.time_s(k)
    }

    /// The samples of one channel, if recorded.
    pub fn channel(&self, channel: Channel) -> Option<&[f64]> {
        self.signals.channel(channel.name())
    }

    /// Appends the next block of the record's stream: its samples and tach pulses.
    pub fn append(&mut self, block: &SensorBlock) {
        self.signals.append(&block.signals);
        self.pinion_tach_s.extend_from_slice(&block.pinion_tach_s);
        self.wheel_tach_s.extend_from_slice(&block.wheel_tach_s);
    }
}
