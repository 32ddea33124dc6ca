//! Single-sided amplitude spectrum with amplitude-correct window scaling.
//!
//! For samples `x_n`, `n = 0…N−1`, window `w_n` and `X_k = Σ_n w_n x_n e^{−2πikn/N}`:
//!
//! ```text
//! A_0 = |X_0| / Σw,   A_k = 2 |X_k| / Σw  (0 < k < N/2),   A_{N/2} = |X_{N/2}| / Σw,
//! f_k = k f_s / N,    k = 0…⌊N/2⌋
//! ```
//!
//! so a sinusoid `A cos(2π f_k t + θ)` exactly on bin `k` reads `A_k = A` and a
//! constant reads `A_0` = its value ("amplitude-correct" or coherent-gain scaling,
//! F. J. Harris, "On the use of windows for harmonic analysis with the discrete
//! Fourier transform", Proc. IEEE 66 (1978) 51–83). The DC and Nyquist bins have no
//! negative-frequency twin, hence no factor 2.

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::sync::Arc;
use thiserror::Error;

/// Errors reported by the spectrum analyser.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SpectrumError {
    /// At least two samples are needed for a spectrum.
    #[error("signal has {0} samples, at least 2 are needed")]
    TooShort(usize),
    /// The sampling rate is not finite and positive.
    #[error("sample rate must be finite and positive, got {0}")]
    InvalidSampleRate(f64),
    /// A sample is NaN or infinite.
    #[error("sample {index} is not finite")]
    NonFinite {
        /// Index of the offending sample.
        index: usize,
    },
}

/// Analysis window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Window {
    /// Periodic Hann, `w_n = ½ (1 − cos(2πn/N))`. The periodic (DFT-even) form makes
    /// an on-bin sinusoid leak into exactly its two neighbours, so it reads exact.
    #[default]
    Hann,
    /// No window, `w_n = 1` (exact only for signals periodic in the record).
    Rectangular,
}

/// Settings of [`SpectrumAnalyzer::amplitude_spectrum`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpectrumOptions {
    /// Window applied before the FFT (default Hann).
    pub window: Window,
    /// Subtract the sample mean first (default true); keeps a large DC offset from
    /// leaking into the low-frequency bins through the window's side lobes.
    pub remove_mean: bool,
}

impl Default for SpectrumOptions {
    fn default() -> Self {
        Self {
            window: Window::Hann,
            remove_mean: true,
        }
    }
}

/// Single-sided amplitude spectrum, bins `k = 0…⌊N/2⌋`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AmplitudeSpectrum {
    /// Bin frequencies `f_k = k f_s / N` (same unit as the sample rate).
    pub frequencies: Vec<f64>,
    /// Amplitudes `A_k` (same unit as the signal).
    pub amplitudes: Vec<f64>,
    /// Sampling rate `f_s`.
    pub sample_rate: f64,
    /// Record length `N`.
    pub n_samples: usize,
    /// Window that was used (needed for peak interpolation).
    pub window: Window,
}

/// A spectral peak found by [`AmplitudeSpectrum::peak_near`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Peak {
    /// Index of the largest bin in the search range.
    pub bin: usize,
    /// Frequency of that bin.
    pub frequency: f64,
    /// Amplitude of that bin (biased low by scalloping when off-bin).
    pub amplitude: f64,
    /// Frequency refined from the two largest bins (exact for one pure tone).
    pub interpolated_frequency: f64,
    /// Amplitude corrected for scalloping with the window's main-lobe shape.
    pub interpolated_amplitude: f64,
}

impl AmplitudeSpectrum {
    /// Bin spacing `Δf = f_s / N`.
    pub fn bin_width(&self) -> f64 {
        if self.n_samples == 0 {
            0.0
        } else {
            self.sample_rate / self.n_samples as f64
        }
    }

    /// Largest bin within `±half_width_bins` of the bin nearest to `frequency`,
    /// with a two-bin interpolation of the true tone frequency and amplitude.
    ///
    /// With `α = A_{k±1}/A_k` (larger neighbour) the fractional offset `δ` and the
    /// main-lobe gain `W(δ)` are, for a single tone far from DC/Nyquist (Harris 1978),
    /// Hann: `δ = (2α − 1)/(1 + α)`, `W = sinc(δ)/(1 − δ²)`;
    /// rectangular: `δ = α/(1 + α)`, `W = sinc(δ)`; then `A = A_k / W(δ)`.
    /// Returns `None` for an empty spectrum or a negative/non-finite frequency.
    pub fn peak_near(&self, frequency: f64, half_width_bins: usize) -> Option<Peak> {
        let last = self.amplitudes.len().checked_sub(1)?;
        let df = self.bin_width();
        if !(frequency.is_finite() && frequency >= 0.0 && df > 0.0) {
            return None;
        }
        let centre = ((frequency / df).round() as usize).min(last);
        let lo = centre.saturating_sub(half_width_bins);
        let hi = (centre + half_width_bins).min(last);
        let bin = (lo..=hi).max_by(|&a, &b| self.amplitudes[a].total_cmp(&self.amplitudes[b]))?;
        let amplitude = self.amplitudes[bin];
        let (offset, gain) = self.interpolate(bin, last);
        Some(Peak {
            bin,
            frequency: self.frequencies[bin],
            amplitude,
            interpolated_frequency: (bin as f64 + offset) * df,
            interpolated_amplitude: amplitude / gain,
        })
    }

    /// Signed bin offset and window gain at that offset; `(0, 1)` at the edges.
    fn interpolate(&self, bin: usize, last: usize) -> (f64, f64) {
        let peak = self.amplitudes[bin];
        if bin == 0 || bin == last || peak <= 0.0 {
            return (0.0, 1.0);
        }
        let (left, right) = (self.amplitudes[bin - 1], self.amplitudes[bin + 1]);
        let (neighbour, sign) = if right >= left {
            (right, 1.0)
        } else {
            (left, -1.0)
        };
        let alpha = (neighbour / peak).min(1.0);
        let delta = match self.window {
            Window::Hann => ((2.0 * alpha - 1.0) / (1.0 + alpha)).clamp(0.0, 0.5),
            Window::Rectangular => (alpha / (1.0 + alpha)).clamp(0.0, 0.5),
        };
        let gain = match self.window {
            Window::Hann => sinc(delta) / (1.0 - delta * delta),
            Window::Rectangular => sinc(delta),
        };
        (sign * delta, gain)
    }
}

fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-12 {
        1.0
    } else {
        (PI * x).sin() / (PI * x)
    }
}

/// Reusable FFT front end: caches the plan, the window and the work buffers for the
/// last record length and window, so repeated spectra of equal-length records
/// neither re-plan nor reallocate.
pub struct SpectrumAnalyzer {
    planner: FftPlanner<f64>,
    fft: Option<Arc<dyn Fft<f64>>>,
    window_kind: Window,
    window: Vec<f64>,
    window_sum: f64,
    buffer: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl Default for SpectrumAnalyzer {
    fn default() -> Self {
        Self::new()
    }
}

impl std::fmt::Debug for SpectrumAnalyzer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SpectrumAnalyzer")
            .field("planned_len", &self.fft.as_ref().map(|p| p.len()))
            .field("window", &self.window_kind)
            .finish()
    }
}

impl SpectrumAnalyzer {
    /// An analyser with nothing planned yet.
    pub fn new() -> Self {
        Self {
            planner: FftPlanner::new(),
            fft: None,
            window_kind: Window::Hann,
            window: Vec::new(),
            window_sum: 0.0,
            buffer: Vec::new(),
            scratch: Vec::new(),
        }
    }

    /// Amplitude spectrum of `signal` sampled at `sample_rate` (see module docs for
    /// the scaling `A_k = 2|X_k|/Σw`).
    pub fn amplitude_spectrum(
        &mut self,
        signal: &[f64],
        sample_rate: f64,
        opts: &SpectrumOptions,
    ) -> Result<AmplitudeSpectrum, SpectrumError> {
        let mut out = AmplitudeSpectrum::default();
        self.amplitude_spectrum_into(signal, sample_rate, opts, &mut out)?;
        Ok(out)
    }

    /// As [`SpectrumAnalyzer::amplitude_spectrum`], writing into `out` and reusing
    /// its vectors (no allocation once sizes have settled).
    pub fn amplitude_spectrum_into(
        &mut self,
        signal: &[f64],
        sample_rate: f64,
        opts: &SpectrumOptions,
        out: &mut AmplitudeSpectrum,
    ) -> Result<(), SpectrumError> {
        validate(signal, sample_rate)?;
        let n = signal.len();
        self.prepare(n, opts.window);
        let mean = if opts.remove_mean {
            signal.iter().sum::<f64>() / n as f64
        } else {
            0.0
        };
        for ((b, &x), &w) in self.buffer.iter_mut().zip(signal).zip(&self.window) {
            *b = Complex::new((x - mean) * w, 0.0);
        }
        if let Some(fft) = &self.fft {
            fft.process_with_scratch(&mut self.buffer, &mut self.scratch);
        }
        self.fill_output(sample_rate, opts.window, out);
        Ok(())
    }

    /// (Re)plans and (re)builds the window only when length or window changed.
    fn prepare(&mut self, n: usize, window: Window) {
        let planned = self.fft.as_ref().map(|f| f.len());
        if planned == Some(n) && self.window_kind == window {
            return;
        }
        let fft = self.planner.plan_fft_forward(n);
        self.scratch
            .resize(fft.get_inplace_scratch_len(), Complex::new(0.0, 0.0));
        self.buffer.resize(n, Complex::new(0.0, 0.0));
        self.window.clear();
        self.window
            .extend((0..n).map(|i| window_value(window, i, n)));
        self.window_sum = self.window.iter().sum();
        self.window_kind = window;
        self.fft = Some(fft);
    }

    fn fill_output(&self, sample_rate: f64, window: Window, out: &mut AmplitudeSpectrum) {
        let n = self.buffer.len();
        let half = n / 2;
        out.frequencies.clear();
        out.amplitudes.clear();
        for (k, x) in self.buffer.iter().take(half + 1).enumerate() {
            // DC and (even-N) Nyquist are real bins with no mirror image.
            let single = k == 0 || (2 * half == n && k == half);
            let factor = if single { 1.0 } else { 2.0 };
            out.amplitudes.push(factor * x.norm() / self.window_sum);
            out.frequencies.push(k as f64 * sample_rate / n as f64);
        }
        out.sample_rate = sample_rate;
        out.n_samples = n;
        out.window = window;
    }
}

/// One-shot convenience wrapper around a fresh [`SpectrumAnalyzer`].
pub fn amplitude_spectrum(
    signal: &[f64],
    sample_rate: f64,
    opts: &SpectrumOptions,
) -> Result<AmplitudeSpectrum, SpectrumError> {
    SpectrumAnalyzer::new().amplitude_spectrum(signal, sample_rate, opts)
}

fn window_value(window: Window, i: usize, n: usize) -> f64 {
    match window {
        Window::Hann => 0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos(),
        Window::Rectangular => 1.0,
    }
}

fn validate(signal: &[f64], sample_rate: f64) -> Result<(), SpectrumError> {
    if signal.len() < 2 {
        return Err(SpectrumError::TooShort(signal.len()));
    }
    if !(sample_rate.is_finite() && sample_rate > 0.0) {
        return Err(SpectrumError::InvalidSampleRate(sample_rate));
    }
    match signal.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(SpectrumError::NonFinite { index }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tone(n: usize, fs: f64, f: f64, a: f64, phase: f64) -> Vec<f64> {
        (0..n)
            .map(|i| a * (2.0 * PI * f * i as f64 / fs + phase).cos())
            .collect()
    }

    #[test]
    fn on_bin_sine_reads_its_amplitude() {
        let (n, fs) = (1024, 2048.0);
        let f = 50.0 * fs / n as f64;
        let s = tone(n, fs, f, 1.7, 0.3);
        let spec = amplitude_spectrum(&s, fs, &SpectrumOptions::default()).expect("valid");
        assert!(
            (spec.amplitudes[50] - 1.7).abs() < 1e-9,
            "{}",
            spec.amplitudes[50]
        );
        let peak = spec.peak_near(f, 3).expect("peak");
        assert_eq!(peak.bin, 50);
        assert!((peak.interpolated_frequency - f).abs() < 1e-9);
        assert!((peak.interpolated_amplitude - 1.7).abs() < 1e-9);
    }

    #[test]
    fn two_sines_and_dc() {
        let (n, fs) = (4096, 1000.0);
        let df = fs / n as f64;
        let mut s = tone(n, fs, 100.0 * df, 2.0, 0.0);
        for (x, y) in s.iter_mut().zip(tone(n, fs, 333.0 * df, 0.5, 1.0)) {
            *x += y + 0.25;
        }
        let opts = SpectrumOptions {
            remove_mean: false,
            ..SpectrumOptions::default()
        };
        let mut analyzer = SpectrumAnalyzer::new();
        let spec = analyzer.amplitude_spectrum(&s, fs, &opts).expect("valid");
        assert!((spec.amplitudes[100] - 2.0).abs() < 1e-9);
        assert!((spec.amplitudes[333] - 0.5).abs() < 1e-9);
        assert!((spec.amplitudes[0] - 0.25).abs() < 1e-9);
        // Removing the mean kills the DC bin without touching the tones.
        let spec = analyzer
            .amplitude_spectrum(&s, fs, &SpectrumOptions::default())
            .expect("valid");
        assert!(spec.amplitudes[0] < 1e-12);
        assert!((spec.amplitudes[100] - 2.0).abs() < 1e-9);
    }

    #[test]
    fn frequency_axis() {
        let spec = amplitude_spectrum(&[1.0; 10], 5.0, &SpectrumOptions::default()).expect("valid");
        assert_eq!(spec.frequencies.len(), 6);
        for (k, f) in spec.frequencies.iter().enumerate() {
            assert!((f - k as f64 * 0.5).abs() < 1e-15);
        }
        assert_eq!(spec.bin_width(), 0.5);
        let odd = amplitude_spectrum(&[1.0; 9], 9.0, &SpectrumOptions::default()).expect("valid");
        assert_eq!(odd.frequencies.len(), 5);
        assert!((odd.frequencies[4] - 4.0).abs() < 1e-15);
    }

    #[test]
    fn off_bin_peak_interpolation() {
        let (n, fs) = (2048, 1.0);
        let f = 200.37 / n as f64;
        let spec = amplitude_spectrum(&tone(n, fs, f, 1.0, 0.0), fs, &SpectrumOptions::default())
            .expect("valid");
        let peak = spec.peak_near(f, 2).expect("peak");
        println!(
            "off-bin: raw {:.4}, interpolated {:.6}",
            peak.amplitude, peak.interpolated_amplitude
        );
        assert!(peak.amplitude < 0.95, "scalloping expected");
        assert!((peak.interpolated_amplitude - 1.0).abs() < 1e-3);
        assert!((peak.interpolated_frequency - f).abs() < 1e-3 / n as f64);
    }

    #[test]
    fn parseval_identity_holds_for_any_window() {
        // Σ (w x)² = (Σw)²/N · (A_0² + Σ' A_k²/2 + A_{N/2}²), exact for any window.
        let n = 1000;
        let s: Vec<f64> = (0..n)
            .map(|i| ((i * 7919 % 1013) as f64 / 1013.0 - 0.3) + (i as f64 * 0.37).sin())
            .collect();
        for window in [Window::Hann, Window::Rectangular] {
            let opts = SpectrumOptions {
                window,
                remove_mean: false,
            };
            let spec = amplitude_spectrum(&s, 1.0, &opts).expect("valid");
            let w: Vec<f64> = (0..n).map(|i| window_value(window, i, n)).collect();
            let sw: f64 = w.iter().sum();
            let time: f64 = s.iter().zip(&w).map(|(x, w)| (x * w).powi(2)).sum();
            let a = &spec.amplitudes;
            let inner: f64 = a[1..n / 2].iter().map(|v| v * v / 2.0).sum();
            let freq = sw * sw / n as f64 * (a[0] * a[0] + inner + a[n / 2] * a[n / 2]);
            assert!(
                (time - freq).abs() < 1e-9 * time,
                "{window:?}: {time} vs {freq}"
            );
        }
    }

    #[test]
    fn invalid_inputs_are_errors() {
        let opts = SpectrumOptions::default();
        assert_eq!(
            amplitude_spectrum(&[1.0], 1.0, &opts),
            Err(SpectrumError::TooShort(1))
        );
        assert_eq!(
            amplitude_spectrum(&[1.0, 2.0], 0.0, &opts),
            Err(SpectrumError::InvalidSampleRate(0.0))
        );
        assert_eq!(
            amplitude_spectrum(&[1.0, f64::INFINITY], 1.0, &opts),
            Err(SpectrumError::NonFinite { index: 1 })
        );
    }
}
