//! The sliding analysis window of one asset: consecutive frames of its monitored channels and
//! tach trains are appended; every `hop` samples once `len` are held, one window is handed out.
//! A discontinuity (lost frames, a restart) empties it, so a window never spans a gap. The twin's
//! gear stage and a drivetrain asset use the same window.

use std::collections::VecDeque;

use crate::signal::Signals;

/// One tach train held by a [`SignalWindow`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HeldTach {
    /// The shaft.
    pub shaft: String,
    /// Pulses per revolution.
    pub pulses_per_rev: u32,
    /// Pulse times (ns).
    pulses_ns: VecDeque<u64>,
}

/// The sliding window of a multichannel asset: named channels sampled together, every tach
/// train by its shaft. A window is `len` samples of every channel, handed out every `hop`
/// samples; a discontinuity empties it (call [`SignalWindow::reset`]).
#[derive(Debug, Clone, Default)]
pub struct SignalWindow {
    len: usize,
    hop: usize,
    held: Signals,
    tachs: Vec<HeldTach>,
    origin_ns: u64,
    first_index: u64,
    frames: VecDeque<(u64, u64)>,
}

/// A window of a [`SignalWindow`], copied out (the buffer moves on while it is diagnosed).
#[derive(Debug, Clone, PartialEq)]
pub struct SignalBlock {
    /// The channels, by name, each `len` samples; on the window's own clock (sample 0 at
    /// `t0_s` = 0 s, as the tach pulses).
    pub signals: Signals,
    /// Time of sample 0 (ns).
    pub start_ns: u64,
    /// Time just after the last sample (ns).
    pub end_ns: u64,
    /// Every tach train: shaft, pulses per revolution, pulse times in s from sample 0.
    pub tachs: Vec<(String, u32, Vec<f64>)>,
    /// Sequence numbers of the first and last frame that contributed.
    pub frame_sequences: [u64; 2],
}

impl SignalBlock {
    /// The pulses (s from sample 0) of the first tach train on `shaft`; empty without one.
    pub fn pulses_s(&self, shaft: &str) -> &[f64] {
        self.tachs
            .iter()
            .find(|t| t.0 == shaft)
            .map_or(&[], |t| t.2.as_slice())
    }
}

impl SignalWindow {
    /// Windows of `len` samples every `hop` samples (`1 ≤ hop ≤ len`; clamped).
    pub fn new(len: usize, hop: usize) -> Self {
        let len = len.max(1);
        Self {
            len,
            hop: hop.clamp(1, len),
            ..Self::default()
        }
    }

    /// Samples per window.
    pub fn window_len(&self) -> usize {
        self.len
    }

    /// Samples held per channel.
    pub fn held(&self) -> usize {
        self.held.len()
    }

    /// Empties the buffer; the next frame starts a new stream.
    pub fn reset(&mut self) {
        self.held
            .channels
            .iter_mut()
            .for_each(|c| c.samples.clear());
        self.tachs.iter_mut().for_each(|t| t.pulses_ns.clear());
        self.frames.clear();
        self.first_index = 0;
    }

    /// Appends one frame: `channels` by name (the same names in every frame of a stream),
    /// `tachs` as (shaft, pulses per revolution, pulse times in ns).
    pub fn push(
        &mut self,
        sequence: u64,
        start_ns: u64,
        fs_hz: f64,
        channels: &[(&str, &[f64])],
        tachs: &[(&str, u32, &[u64])],
    ) {
        if self.held.set_names(channels.iter().map(|c| c.0)) {
            self.tachs.clear();
            self.frames.clear();
        }
        if self.held() == 0 && self.frames.is_empty() {
            self.origin_ns = start_ns;
            self.first_index = 0;
            self.held.fs_hz = fs_hz;
        }
        let index = self.first_index + self.held() as u64;
        self.frames.push_back((sequence, index));
        for (buf, (_, samples)) in self.held.channels.iter_mut().zip(channels) {
            buf.samples.extend_from_slice(samples);
        }
        for (shaft, ppr, pulses) in tachs {
            let held = match self
                .tachs
                .iter()
                .position(|t| t.shaft == *shaft && t.pulses_per_rev == *ppr)
            {
                Some(i) => &mut self.tachs[i],
                None => {
                    self.tachs.push(HeldTach {
                        shaft: shaft.to_string(),
                        pulses_per_rev: *ppr,
                        pulses_ns: VecDeque::new(),
                    });
                    self.tachs.last_mut().expect("just pushed")
                }
            };
            held.pulses_ns.extend(pulses.iter().copied());
        }
    }

    /// The next window, copied out, if one is due; the buffer then moves on by `hop`.
    pub fn next_block(&mut self) -> Option<SignalBlock> {
        if self.held() < self.len || self.held.channels.is_empty() {
            return None;
        }
        let start_ns = self.time_ns(self.first_index);
        let end_ns = self.time_ns(self.first_index + self.len as u64);
        let block = SignalBlock {
            signals: Signals {
                t0_s: 0.0,
                ..self.held.slice(0..self.len).copied()
            },
            start_ns,
            end_ns,
            tachs: self
                .tachs
                .iter()
                .map(|t| {
                    let inside = t
                        .pulses_ns
                        .iter()
                        .filter(|p| **p >= start_ns && **p < end_ns)
                        .map(|p| (p - start_ns) as f64 * 1e-9)
                        .collect();
                    (t.shaft.clone(), t.pulses_per_rev, inside)
                })
                .collect(),
            frame_sequences: [
                self.frames.front().map_or(0, |f| f.0),
                self.frames.back().map_or(0, |f| f.0),
            ],
        };
        let drop = self.hop.min(self.held());
        for c in &mut self.held.channels {
            c.samples.drain(..drop);
        }
        self.first_index += drop as u64;
        let t = self.time_ns(self.first_index);
        for tach in &mut self.tachs {
            while tach.pulses_ns.front().is_some_and(|p| *p < t) {
                tach.pulses_ns.pop_front();
            }
        }
        while self.frames.len() > 1 && self.frames[1].1 <= self.first_index {
            self.frames.pop_front();
        }
        Some(block)
    }

    fn time_ns(&self, index: u64) -> u64 {
        self.origin_ns
            .saturating_add((index as f64 * 1e9 / self.held.fs_hz).round() as u64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reset_starts_a_new_stream() {
        let mut w = SignalWindow::new(4, 4);
        w.push(
            0,
            0,
            1.0,
            &[("a", &[1.0, 2.0, 3.0])],
            &[("pinion", 1, &[0])],
        );
        w.reset();
        w.push(
            5,
            1_000_000_000_000,
            1.0,
            &[("a", &[4.0, 5.0, 6.0, 7.0])],
            &[(
                "pinion",
                1,
                &[1_000_000_000_000, 1_000_000_000_000 + 2_000_000_000],
            )],
        );
        let block = w.next_block().expect("window");
        assert_eq!(block.signals.samples(0), &[4.0, 5.0, 6.0, 7.0]);
        assert_eq!(block.frame_sequences, [5, 5]);
        assert_eq!(block.start_ns, 1_000_000_000_000);
        assert_eq!(block.pulses_s("pinion"), &[0.0, 2.0]);
        assert!(block.pulses_s("wheel").is_empty());
        assert!(w.next_block().is_none());
    }

    #[test]
    fn a_signal_window_holds_every_channel_and_tach_and_moves_by_the_hop() {
        let mut w = SignalWindow::new(10, 5);
        let mut blocks = Vec::new();
        for seq in 0..6u64 {
            let a: Vec<f64> = (0..4).map(|k| (seq * 4 + k) as f64).collect();
            let b: Vec<f64> = a.iter().map(|x| -x).collect();
            // One pulse per frame, at its second sample (1 kHz: 1 ms per sample).
            let pulse = [(seq * 4 + 1) * 1_000_000];
            w.push(
                seq,
                seq * 4_000_000,
                1000.0,
                &[("a", &a), ("b", &b)],
                &[("input", 10, &pulse)],
            );
            while let Some(block) = w.next_block() {
                blocks.push(block);
            }
        }
        // 24 samples: windows at 0, 5, 10 (the last that fits is 10..20).
        let starts: Vec<f64> = blocks.iter().map(|b| b.signals.samples(0)[0]).collect();
        assert_eq!(starts, vec![0.0, 5.0, 10.0]);
        for b in &blocks {
            let first = b.signals.samples(0)[0];
            assert_eq!(b.signals.names().collect::<Vec<_>>(), ["a", "b"]);
            assert_eq!(b.signals.fs_hz, 1000.0);
            assert!(b
                .signals
                .channel("b")
                .unwrap_or_default()
                .iter()
                .zip(b.signals.samples(0))
                .all(|(x, y)| *x == -*y));
            assert_eq!(b.start_ns, first as u64 * 1_000_000);
            // Pulses at samples 1, 5, 9, … inside [first, first + 10), in s from the start.
            let expected: Vec<f64> = (0..6u64)
                .map(|s| (s * 4 + 1) as f64)
                .filter(|p| *p >= first && *p < first + 10.0)
                .map(|p| (p - first) * 1e-3)
                .collect();
            assert_eq!(b.tachs.len(), 1);
            assert_eq!((b.tachs[0].0.as_str(), b.tachs[0].1), ("input", 10));
            assert_eq!(b.tachs[0].2.len(), expected.len());
            assert!(b.tachs[0]
                .2
                .iter()
                .zip(&expected)
                .all(|(x, y)| (x - y).abs() < 1e-12));
        }
        assert_eq!(blocks[0].frame_sequences, [0, 2]);
    }
}
