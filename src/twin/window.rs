//! The sliding analysis window of one asset: consecutive frames of the diagnosed channel are
//! appended; every `hop` samples once `len` are held, one window is handed out. A discontinuity
//! (lost frames, a restart) empties it, so a window never spans a gap.

use std::collections::VecDeque;

/// One window ready for diagnosis (borrowed from the buffer).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window<'a> {
    /// The samples.
    pub samples: &'a [f64],
    /// Sample rate (Hz).
    pub fs_hz: f64,
    /// Time of sample 0 (ns).
    pub start_ns: u64,
    /// Time just after the last sample (ns).
    pub end_ns: u64,
    /// Pinion tach pulses inside the window, in seconds from its first sample.
    pub pinion_tach_s: &'a [f64],
    /// Sequence numbers of the first and last frame that contributed.
    pub frame_sequences: [u64; 2],
}

/// The buffer (allocation settles after the first window).
#[derive(Debug, Clone, Default)]
pub struct WindowBuffer {
    len: usize,
    hop: usize,
    fs_hz: f64,
    samples: Vec<f64>,
    /// Global index and time of the stream origin: sample i (global) is at
    /// `origin_ns + i · 10⁹ / fs`.
    origin_ns: u64,
    /// Global index of `samples[0]`.
    first_index: u64,
    pulses_ns: VecDeque<u64>,
    /// (sequence, global index of the frame's first sample).
    frames: VecDeque<(u64, u64)>,
    pulse_scratch: Vec<f64>,
}

impl WindowBuffer {
    /// A buffer of windows of `len` samples every `hop` samples (`1 ≤ hop ≤ len`; clamped).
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

    /// Samples held.
    pub fn held(&self) -> usize {
        self.samples.len()
    }

    /// Empties the buffer; the next frame starts a new stream.
    pub fn reset(&mut self) {
        self.samples.clear();
        self.pulses_ns.clear();
        self.frames.clear();
        self.first_index = 0;
        self.fs_hz = 0.0;
    }

    /// Appends one frame's samples (consecutive with the previous ones unless the buffer is empty).
    pub fn push(
        &mut self,
        sequence: u64,
        start_ns: u64,
        fs_hz: f64,
        samples: &[f64],
        pulses: &[u64],
    ) {
        if self.samples.is_empty() && self.frames.is_empty() {
            self.origin_ns = start_ns;
            self.first_index = 0;
            self.fs_hz = fs_hz;
        }
        let index = self.first_index + self.samples.len() as u64;
        self.frames.push_back((sequence, index));
        self.samples.extend_from_slice(samples);
        self.pulses_ns.extend(pulses.iter().copied());
    }

    /// The next window, if one is due; call until `None` after each push.
    pub fn next_window(&mut self) -> Option<Window<'_>> {
        if self.samples.len() < self.len {
            return None;
        }
        let start_ns = self.time_ns(self.first_index);
        let end_ns = self.time_ns(self.first_index + self.len as u64);
        self.pulse_scratch.clear();
        self.pulse_scratch.extend(
            self.pulses_ns
                .iter()
                .filter(|t| **t >= start_ns && **t < end_ns)
                .map(|t| (t - start_ns) as f64 * 1e-9),
        );
        let first = self.frames.front().map_or(0, |f| f.0);
        let last = self.frames.back().map_or(0, |f| f.0);
        Some(Window {
            samples: &self.samples[..self.len],
            fs_hz: self.fs_hz,
            start_ns,
            end_ns,
            pinion_tach_s: &self.pulse_scratch,
            frame_sequences: [first, last],
        })
    }

    /// Marks the window handed out as consumed: the next is due `hop` samples later.
    pub fn consumed(&mut self) {
        let drop = self.hop.min(self.samples.len());
        self.drop_front(drop);
    }

    fn time_ns(&self, index: u64) -> u64 {
        self.origin_ns
            .saturating_add((index as f64 * 1e9 / self.fs_hz).round() as u64)
    }

    fn drop_front(&mut self, n: usize) {
        self.samples.drain(..n);
        self.first_index += n as u64;
        let t = self.time_ns(self.first_index);
        while self.pulses_ns.front().is_some_and(|p| *p < t) {
            self.pulses_ns.pop_front();
        }
        // Keep the frame that holds the new first sample.
        while self.frames.len() > 1 && self.frames[1].1 <= self.first_index {
            self.frames.pop_front();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_come_every_hop_and_hold_consecutive_samples() {
        let mut w = WindowBuffer::new(10, 4);
        let mut starts = Vec::new();
        for seq in 0..10u64 {
            let samples: Vec<f64> = (0..3).map(|k| (seq * 3 + k) as f64).collect();
            w.push(
                seq,
                seq * 3_000_000,
                1000.0,
                &samples,
                &[seq * 3_000_000 + 500_000],
            );
            while let Some(win) = w.next_window() {
                assert_eq!(win.samples.len(), 10);
                let first = win.samples[0];
                assert!(win
                    .samples
                    .iter()
                    .enumerate()
                    .all(|(k, v)| *v == first + k as f64));
                assert_eq!(win.start_ns, (first as u64) * 1_000_000);
                assert_eq!(win.end_ns - win.start_ns, 10_000_000);
                assert!(win.pinion_tach_s.iter().all(|t| (0.0..0.01).contains(t)));
                starts.push(first as u64);
                w.consumed();
            }
        }
        // 30 samples: windows at 0, 4, 8, …, 20 (the last that fits).
        assert_eq!(starts, vec![0, 4, 8, 12, 16, 20]);
    }

    #[test]
    fn reset_starts_a_new_stream() {
        let mut w = WindowBuffer::new(4, 4);
        w.push(0, 0, 1.0, &[1.0, 2.0, 3.0], &[]);
        w.reset();
        w.push(5, 1_000_000_000_000, 1.0, &[4.0, 5.0, 6.0, 7.0], &[]);
        let win = w.next_window().expect("window");
        assert_eq!(win.samples, &[4.0, 5.0, 6.0, 7.0]);
        assert_eq!(win.frame_sequences, [5, 5]);
        assert_eq!(win.start_ns, 1_000_000_000_000);
    }
}
