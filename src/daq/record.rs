//! Blocks and records of DAQ samples: what the simulated DAQ yields.

use super::channel::Channel;
use super::resampler::ResamplerInfo;

/// A block of consecutive DAQ samples, as the real-time rig publishes it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SensorBlock {
    /// Index of the block's first sample in its stream.
    pub first_index: u64,
    /// Time (s) of the block's first sample; sample k is at `t0_s + k / fs_hz`.
    pub t0_s: f64,
    /// Sampling rate (Hz).
    pub fs_hz: f64,
    /// The channels, in the order of `samples`.
    pub channels: Vec<Channel>,
    /// Samples per channel, in the channel's unit.
    pub samples: Vec<Vec<f64>>,
    /// Pinion tach pulses (s) with `t0_s ≤ t < t0_s + len / fs_hz`.
    pub pinion_tach_s: Vec<f64>,
    /// Wheel tach pulses (s) in the same interval.
    pub wheel_tach_s: Vec<f64>,
}

impl SensorBlock {
    /// Samples per channel.
    pub fn len(&self) -> usize {
        self.samples.first().map_or(0, Vec::len)
    }

    /// True when the block has no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Time (s) of sample k of the block.
    pub fn time_s(&self, k: usize) -> f64 {
        self.t0_s + k as f64 / self.fs_hz
    }

    /// The samples of one channel, if recorded.
    pub fn channel(&self, channel: Channel) -> Option<&[f64]> {
        let i = self.channels.iter().position(|c| *c == channel)?;
        Some(&self.samples[i])
    }
}

/// A whole acquisition (see [`super::acquire`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SensorRecord {
    /// Sampling rate (Hz).
    pub fs_hz: f64,
    /// Time (s) of sample 0 (since the model's t = 0); sample k is at `t0_s + k / fs_hz`.
    pub t0_s: f64,
    /// The channels, in the order of `samples`.
    pub channels: Vec<Channel>,
    /// Samples per channel, in the channel's unit.
    pub samples: Vec<Vec<f64>>,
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
        self.samples.first().map_or(0, Vec::len)
    }

    /// True when the record has no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Time (s) of sample k.
    pub fn time_s(&self, k: usize) -> f64 {
        self.t0_s + k as f64 / self.fs_hz
    }

    /// The samples of one channel, if recorded.
    pub fn channel(&self, channel: Channel) -> Option<&[f64]> {
        let i = self.channels.iter().position(|c| *c == channel)?;
        Some(&self.samples[i])
    }
}
