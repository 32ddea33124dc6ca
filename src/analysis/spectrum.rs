//! The crate's one amplitude spectrum: single-sided, amplitude-correct, with its taper window and
//! spectral peaks. The model's studies ([`crate::analysis`]) and the measured-signal diagnostics
//! ([`crate::diagnostics`]) both use these types, so a spectrum means the same numbers everywhere.
//!
//! For samples `x_n`, `n = 0…N−1`, window `w_n`, zero padding to `N_fft = oversample · N` points
//! and `X_k = Σ_n w_n x_n e^{−2πikn/N_fft}`:
//!
//! ```text
//! A_0 = |X_0| / Σw,   A_k = 2 |X_k| / Σw  (0 < k < N_fft/2),   A_{N_fft/2} = |X_{N_fft/2}| / Σw,
//! f_k = k Δf,   Δf = f_s / N_fft,   k = 0…⌊N_fft/2⌋
//! ```
//!
//! so a sinusoid `A cos(2π f_k t + θ)` exactly on a natural bin reads `A_k = A` and a constant
//! reads `A_0` = its value ("amplitude-correct" or coherent-gain scaling, F. J. Harris, "On the
//! use of windows for harmonic analysis with the discrete Fourier transform", Proc. IEEE 66 (1978)
//! 51–83). `Σw = N` for the rectangular window and `N/2` for the periodic Hann window. The DC and
//! Nyquist bins have no negative-frequency twin, hence no factor 2.
//!
//! Two ways in:
//! * [`SpectrumAnalyzer`] / [`amplitude_spectrum`]: a time signal with [`SpectrumOptions`] (window,
//!   mean removal), no padding — the model's DTE and acceleration spectra.
//! * [`AmplitudeSpectrum::from_tsa`] (order spectrum of a time-synchronous average, rectangular:
//!   every order line of the one-period record is exactly on a bin, resolution `1/R` orders) and
//!   [`AmplitudeSpectrum::from_time_signal`] (Hann, optional zero padding) — the diagnostics.
//!
//! The transform is the real-input FFT of [`crate::analysis::fft`] (cached plans, reused buffers).

use super::fft::{real_forward_in_place, real_forward_plan};
use realfft::RealToComplex;
use rustfft::num_complex::Complex;
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::f64::consts::PI;
use std::sync::Arc;
use thiserror::Error;

/// Errors reported by the spectrum analyser.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SpectrumError {
    /// At least two samples are needed for a spectrum.
    #[error("signal has {0} samples, at least 2 are needed")]
    TooShort(usize),
    /// The record is shorter than this kind of spectrum needs.
    #[error("record has {got} samples, at least {need} are needed")]
    RecordTooShort {
        /// Minimum length.
        need: usize,
        /// Actual length.
        got: usize,
    },
    /// The sampling rate is not finite and positive.
    #[error("sample rate must be finite and positive, got {0}")]
    InvalidSampleRate(f64),
    /// A sample is NaN or infinite.
    #[error("sample {index} is not finite")]
    NonFinite {
        /// Index of the offending sample.
        index: usize,
    },
    /// A setting out of its domain.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Why it is invalid.
        reason: &'static str,
    },
    /// A requested frequency lies outside `0…max` (or the spectrum is empty).
    #[error("frequency {freq} outside the spectrum (0..{max})")]
    OutOfBand {
        /// Requested frequency (spectrum unit).
        freq: f64,
        /// Highest frequency of the spectrum.
        max: f64,
    },
}

/// Taper window applied before the DFT.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Window {
    /// Periodic Hann, `w_n = ½ (1 − cos(2πn/N))`, `Σw = N/2`. The periodic (DFT-even) form makes
    /// an on-bin sinusoid leak into exactly its two neighbours, so it reads exact.
    #[default]
    Hann,
    /// No window, `w_n = 1`, `Σw = N` (exact only for signals periodic in the record, such as a
    /// TSA spanning whole revolutions).
    Rectangular,
}

impl Window {
    /// Window value `w_n` of sample `n` of an `len`-sample record (see the variants).
    pub fn value(self, n: usize, len: usize) -> f64 {
        match self {
            Window::Hann => 0.5 - 0.5 * (2.0 * PI * n as f64 / len as f64).cos(),
            Window::Rectangular => 1.0,
        }
    }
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

/// A single-sided, amplitude-correct spectrum (module docs): bins `k = 0…⌊N_fft/2⌋` at `f_k = k Δf`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AmplitudeSpectrum {
    /// Peak amplitude `A_k` per bin (same unit as the signal).
    pub amplitudes: Vec<f64>,
    /// Bin spacing `Δf = f_s / N_fft` in the spectrum's unit (Hz for time spectra, orders for TSA
    /// spectra).
    pub resolution: f64,
    /// Window used (needed for peak interpolation).
    pub window: Window,
    /// Zero-padding factor: DFT bins per natural (1/record length) bin; 1 = no padding.
    pub oversample: usize,
}

impl Default for AmplitudeSpectrum {
    /// An empty, unpadded Hann spectrum.
    fn default() -> Self {
        Self {
            amplitudes: Vec::new(),
            resolution: 0.0,
            window: Window::Hann,
            oversample: 1,
        }
    }
}

/// A spectral peak found by [`AmplitudeSpectrum::peak_near`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Peak {
    /// Index of the largest bin in the search range.
    pub bin: usize,
    /// Frequency of that bin, `bin · Δf`.
    pub frequency: f64,
    /// Amplitude of that bin (biased low by scalloping when the tone is off-bin).
    pub amplitude: f64,
    /// Frequency refined to sub-bin accuracy, `(bin + δ) Δf` (exact for one pure tone on an
    /// unpadded spectrum).
    pub interpolated_frequency: f64,
    /// Amplitude corrected for scalloping with the window's main-lobe shape.
    pub interpolated_amplitude: f64,
}

/// Search range of [`AmplitudeSpectrum::peak_near`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SearchWidth {
    /// `±n` bins around the bin nearest to the frequency (a `usize` converts to this).
    Bins(usize),
    /// The bins nearest to `f − s … f + s`, `s` in the spectrum's unit (an `f64` converts to
    /// this); the lower end is clamped at 0 and the upper at the highest frequency.
    Span(f64),
}

impl From<usize> for SearchWidth {
    fn from(n: usize) -> Self {
        SearchWidth::Bins(n)
    }
}

impl From<f64> for SearchWidth {
    fn from(s: f64) -> Self {
        SearchWidth::Span(s)
    }
}

thread_local! {
    /// Per-thread analyser behind the one-shot constructors, so repeated spectra of equal-length
    /// records (one per TSA, per window, per channel) neither rebuild the window nor reallocate
    /// the FFT buffers.
    static ANALYZER: RefCell<SpectrumAnalyzer> = RefCell::new(SpectrumAnalyzer::new());
    /// The rectangular-window analyser of [`AmplitudeSpectrum::from_tsa`], apart from the Hann
    /// one of [`AmplitudeSpectrum::from_time_signal`]: a window diagnosis alternates TSA spectra
    /// with its long time spectrum, and one shared analyser rebuilt the long Hann window (a
    /// cosine per sample) every window.
    static TSA_ANALYZER: RefCell<SpectrumAnalyzer> = RefCell::new(SpectrumAnalyzer::new());
}

impl AmplitudeSpectrum {
    /// Order spectrum of a TSA spanning `revs_per_block` revolutions: rectangular window, no
    /// padding, `A_k = 2|X_k|/N`, resolution `1/R` orders (bin `k` is order `k/R`).
    pub fn from_tsa(tsa: &[f64], revs_per_block: usize) -> Result<Self, SpectrumError> {
        if tsa.is_empty() {
            return Err(SpectrumError::RecordTooShort { need: 1, got: 0 });
        }
        check_finite(tsa)?;
        if revs_per_block == 0 {
            return Err(SpectrumError::InvalidParameter {
                name: "revs_per_block",
                reason: "must be >= 1",
            });
        }
        let mut out = Self::default();
        TSA_ANALYZER.with(|a| {
            a.borrow_mut()
                .compute(tsa, 1.0, Window::Rectangular, false, 1, &mut out)
        });
        // Set directly rather than as (N/R)/N, which may differ from 1/R in the last digit.
        out.resolution = 1.0 / revs_per_block as f64;
        Ok(out)
    }

    /// Hann amplitude spectrum of a time signal sampled at `fs_hz`, zero-padded to
    /// `oversample · N` points (1 = none): resolution `fs/(oversample · N)` Hz,
    /// `A_k = 2|X_k|/Σw`, `Σw = N/2`. The mean is not removed (callers pass centred signals).
    /// Needs at least 4 samples (a peak and its neighbours) and `oversample ≥ 1`.
    pub fn from_time_signal(
        x: &[f64],
        fs_hz: f64,
        oversample: usize,
    ) -> Result<Self, SpectrumError> {
        if x.is_empty() {
            return Err(SpectrumError::RecordTooShort { need: 4, got: 0 });
        }
        check_finite(x)?;
        if !(fs_hz.is_finite() && fs_hz > 0.0) {
            return Err(SpectrumError::InvalidSampleRate(fs_hz));
        }
        if x.len() < 4 {
            return Err(SpectrumError::RecordTooShort {
                need: 4,
                got: x.len(),
            });
        }
        if oversample == 0 {
            return Err(SpectrumError::InvalidParameter {
                name: "oversample",
                reason: "must be >= 1",
            });
        }
        let mut out = Self::default();
        ANALYZER.with(|a| {
            a.borrow_mut()
                .compute(x, fs_hz, Window::Hann, false, oversample, &mut out)
        });
        Ok(out)
    }

    /// Bin spacing `Δf` (the [`AmplitudeSpectrum::resolution`]).
    pub fn bin_width(&self) -> f64 {
        self.resolution
    }

    /// Frequency of bin `k`, `f_k = k Δf`.
    pub fn frequency(&self, k: usize) -> f64 {
        k as f64 * self.resolution
    }

    /// All bin frequencies `f_k = k Δf`, `k = 0…⌊N_fft/2⌋` (computed, not stored, so that a
    /// serialised spectrum carries only its amplitudes and the axis).
    pub fn frequencies(&self) -> Vec<f64> {
        (0..self.amplitudes.len())
            .map(|k| self.frequency(k))
            .collect()
    }

    /// Highest frequency represented (Nyquist), in the spectrum's unit; 0 when empty.
    pub fn max_freq(&self) -> f64 {
        self.amplitudes.len().saturating_sub(1) as f64 * self.resolution
    }

    fn out_of_band(&self, freq: f64) -> SpectrumError {
        SpectrumError::OutOfBand {
            freq,
            max: self.max_freq(),
        }
    }

    fn nearest_bin(&self, f: f64) -> Result<usize, SpectrumError> {
        let b = (f / self.resolution).round();
        if !(f.is_finite() && b >= 0.0 && (b as usize) < self.amplitudes.len()) {
            return Err(self.out_of_band(f));
        }
        Ok(b as usize)
    }

    /// Largest bin in the search range around `frequency` (see [`SearchWidth`]: a `usize` is
    /// `±n` bins, an `f64` a span in the spectrum's unit), refined to sub-bin accuracy. With
    /// `α = A_{k±1}/A_k` (the larger neighbour) and `δ` the fractional bin offset
    /// (Harris 1978; exact for one tone far from DC and Nyquist):
    /// * unpadded Hann: `δ = (2α − 1)/(1 + α)`, gain `W(δ) = sinc(δ)/(1 − δ²)`, `A = A_k / W(δ)`;
    /// * unpadded rectangular: `δ = α/(1 + α)`, `W(δ) = sinc(δ)`, `A = A_k / W(δ)` (an exact-bin
    ///   line has `α ≈ 0`, so it reads its bin; use [`AmplitudeSpectrum::line_amplitude`] for
    ///   exact-bin TSA spectra, where neighbours are other lines);
    /// * zero-padded: a parabola through the log-amplitudes of the three top bins (Gaussian
    ///   interpolation), `A` = exp of its vertex.
    ///
    /// At DC, at Nyquist and for a zero bin the bin itself is returned. Errors when the spectrum
    /// is empty, the frequency is not finite or the range lies outside the spectrum.
    pub fn peak_near(
        &self,
        frequency: f64,
        search: impl Into<SearchWidth>,
    ) -> Result<Peak, SpectrumError> {
        let last = self
            .amplitudes
            .len()
            .checked_sub(1)
            .ok_or_else(|| self.out_of_band(frequency))?;
        let df = self.resolution;
        if !(frequency.is_finite() && df > 0.0) {
            return Err(self.out_of_band(frequency));
        }
        let (lo, hi) = match search.into() {
            SearchWidth::Bins(half_width) => {
                if frequency < 0.0 {
                    return Err(self.out_of_band(frequency));
                }
                let centre = ((frequency / df).round() as usize).min(last);
                (
                    centre.saturating_sub(half_width),
                    (centre + half_width).min(last),
                )
            }
            SearchWidth::Span(s) => (
                self.nearest_bin((frequency - s).max(0.0))?,
                self.nearest_bin((frequency + s).min(self.max_freq()))?,
            ),
        };
        let bin = (lo..=hi)
            .max_by(|&a, &b| self.amplitudes[a].total_cmp(&self.amplitudes[b]))
            .ok_or_else(|| self.out_of_band(frequency))?;
        let amplitude = self.amplitudes[bin];
        let (offset, interpolated_amplitude) = self.refine(bin);
        Ok(Peak {
            bin,
            frequency: self.frequency(bin),
            amplitude,
            interpolated_frequency: (bin as f64 + offset) * df,
            interpolated_amplitude,
        })
    }

    /// Signed sub-bin offset and corrected amplitude of the local maximum at bin `k`.
    fn refine(&self, k: usize) -> (f64, f64) {
        let a = &self.amplitudes;
        let ak = a[k];
        if k == 0 || k + 1 >= a.len() || ak <= 0.0 {
            return (0.0, ak);
        }
        let (left, right) = (a[k - 1], a[k + 1]);
        if self.oversample > 1 {
            // Padded bins are closer than the main lobe's width: the two-bin ratio no longer
            // holds, but the log of the lobe is close to a parabola near its top.
            let floor = f64::MIN_POSITIVE;
            let (lm, l0, lp) = (left.max(floor).ln(), ak.ln(), right.max(floor).ln());
            let den = lm - 2.0 * l0 + lp;
            if den >= 0.0 {
                return (0.0, ak);
            }
            let d = (0.5 * (lm - lp) / den).clamp(-0.5, 0.5);
            return (d, (l0 - 0.25 * (lm - lp) * d).exp());
        }
        let (neighbour, sign) = if right >= left {
            (right, 1.0)
        } else {
            (left, -1.0)
        };
        let alpha = (neighbour / ak).min(1.0);
        let (delta, gain) = match self.window {
            Window::Hann => {
                let d = ((2.0 * alpha - 1.0) / (1.0 + alpha)).clamp(0.0, 0.5);
                (d, sinc(d) / (1.0 - d * d))
            }
            Window::Rectangular => {
                let d = (alpha / (1.0 + alpha)).clamp(0.0, 0.5);
                (d, sinc(d))
            }
        };
        (sign * delta, ak / gain)
    }

    /// Amplitude of the line at `f`: the bin at `f` for exact-bin (rectangular) spectra, the
    /// interpolated peak within ±1 natural bin (`oversample` bins) for Hann spectra.
    pub fn line_amplitude(&self, f: f64) -> Result<f64, SpectrumError> {
        match self.window {
            Window::Rectangular => Ok(self.amplitudes[self.nearest_bin(f)?]),
            Window::Hann => Ok(self
                .peak_near(f, self.resolution * self.oversample as f64)?
                .interpolated_amplitude),
        }
    }
}

/// `sin(πx)/(πx)`, 1 at 0.
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-12 {
        1.0
    } else {
        (PI * x).sin() / (PI * x)
    }
}

/// Reusable FFT front end: keeps the (shared, cached) plan, the window and the work buffers of
/// the last record length and window, so repeated spectra of equal-length records neither
/// re-plan, rebuild the window nor reallocate.
pub struct SpectrumAnalyzer {
    plan: Option<Arc<dyn RealToComplex<f64>>>,
    window_kind: Window,
    window: Vec<f64>,
    window_sum: f64,
    input: Vec<f64>,
    output: Vec<Complex<f64>>,
}

impl Default for SpectrumAnalyzer {
    fn default() -> Self {
        Self::new()
    }
}

impl std::fmt::Debug for SpectrumAnalyzer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SpectrumAnalyzer")
            .field("planned_len", &self.plan.as_ref().map(|p| p.len()))
            .field("window", &self.window_kind)
            .field("window_len", &self.window.len())
            .finish()
    }
}

impl SpectrumAnalyzer {
    /// An analyser with nothing planned yet.
    pub fn new() -> Self {
        Self {
            plan: None,
            window_kind: Window::Hann,
            window: Vec::new(),
            window_sum: 0.0,
            input: Vec::new(),
            output: Vec::new(),
        }
    }

    /// Amplitude spectrum of `signal` sampled at `sample_rate`, no padding (module docs:
    /// `A_k = 2|X_k|/Σw`, `Δf = f_s/N`).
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
        self.compute(signal, sample_rate, opts.window, opts.remove_mean, 1, out);
        Ok(())
    }

    /// The spectrum of validated input: window over the `N` samples, zero padding to
    /// `oversample · N`, real FFT, single-sided scaling by `1/Σw`.
    fn compute(
        &mut self,
        signal: &[f64],
        sample_rate: f64,
        window: Window,
        remove_mean: bool,
        oversample: usize,
        out: &mut AmplitudeSpectrum,
    ) {
        let n = signal.len();
        let n_fft = n * oversample;
        self.prepare(n, n_fft, window);
        let mean = if remove_mean {
            signal.iter().sum::<f64>() / n as f64
        } else {
            0.0
        };
        for ((b, &x), &w) in self.input.iter_mut().zip(signal).zip(&self.window) {
            *b = (x - mean) * w;
        }
        self.input[n..].iter_mut().for_each(|b| *b = 0.0);
        if let Some(plan) = &self.plan {
            real_forward_in_place(plan.as_ref(), &mut self.input, &mut self.output);
        }
        let half = n_fft / 2;
        out.amplitudes.clear();
        out.amplitudes
            .extend(self.output.iter().enumerate().map(|(k, x)| {
                // DC and (even-N) Nyquist are real bins with no mirror image.
                let single = k == 0 || (2 * half == n_fft && k == half);
                let factor = if single { 1.0 } else { 2.0 };
                // √(re² + im²), not `norm` (libm's hypot, ~10× the cost): the amplitudes are
                // far from overflow, and this is the O(N) loop of every window.
                factor * (x.re * x.re + x.im * x.im).sqrt() / self.window_sum
            }));
        out.resolution = sample_rate / n_fft as f64;
        out.window = window;
        out.oversample = oversample;
    }

    /// Fetches the plan and rebuilds the window only when a length or the window changed.
    fn prepare(&mut self, n: usize, n_fft: usize, window: Window) {
        if self.plan.as_ref().map(|p| p.len()) != Some(n_fft) {
            let plan = real_forward_plan(n_fft);
            self.input.resize(n_fft, 0.0);
            self.output.resize(n_fft / 2 + 1, Complex::new(0.0, 0.0));
            self.plan = Some(plan);
        }
        if self.window.len() != n || self.window_kind != window {
            self.window.clear();
            self.window.extend((0..n).map(|i| window.value(i, n)));
            self.window_sum = self.window.iter().sum();
            self.window_kind = window;
        }
    }
}

/// One-shot convenience wrapper: [`SpectrumAnalyzer::amplitude_spectrum`] on this thread's
/// shared analyser.
pub fn amplitude_spectrum(
    signal: &[f64],
    sample_rate: f64,
    opts: &SpectrumOptions,
) -> Result<AmplitudeSpectrum, SpectrumError> {
    ANALYZER.with(|a| a.borrow_mut().amplitude_spectrum(signal, sample_rate, opts))
}

fn check_finite(signal: &[f64]) -> Result<(), SpectrumError> {
    match signal.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(SpectrumError::NonFinite { index }),
        None => Ok(()),
    }
}

fn validate(signal: &[f64], sample_rate: f64) -> Result<(), SpectrumError> {
    if signal.len() < 2 {
        return Err(SpectrumError::TooShort(signal.len()));
    }
    if !(sample_rate.is_finite() && sample_rate > 0.0) {
        return Err(SpectrumError::InvalidSampleRate(sample_rate));
    }
    check_finite(signal)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn window_value(window: Window, i: usize, n: usize) -> f64 {
        window.value(i, n)
    }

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
        assert_eq!(spec.frequencies().len(), 6);
        for (k, f) in spec.frequencies().iter().enumerate() {
            assert!((f - k as f64 * 0.5).abs() < 1e-15);
        }
        assert_eq!(spec.bin_width(), 0.5);
        let odd = amplitude_spectrum(&[1.0; 9], 9.0, &SpectrumOptions::default()).expect("valid");
        assert_eq!(odd.frequencies().len(), 5);
        assert!((odd.frequencies()[4] - 4.0).abs() < 1e-15);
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

    /// The real-input FFT gives the amplitudes of the former complex-FFT path (full complex
    /// buffer, fresh planner) to round-off, for odd and even, padded and unpadded records.
    #[test]
    fn real_fft_spectrum_equals_former_complex_path() {
        use rand::{Rng, SeedableRng};
        use rustfft::FftPlanner;
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        for (n, os) in [(1001usize, 1usize), (1024, 1), (999, 4), (1000, 3)] {
            let x: Vec<f64> = (0..n).map(|_| rng.gen::<f64>() - 0.5).collect();
            let spec = AmplitudeSpectrum::from_time_signal(&x, 100.0, os).expect("valid");
            let n_fft = n * os;
            let mut buf = vec![Complex::new(0.0, 0.0); n_fft];
            let mut sum_w = 0.0;
            for (i, (b, &v)) in buf.iter_mut().zip(&x).enumerate() {
                let w = 0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos();
                sum_w += w;
                *b = Complex::new(w * v, 0.0);
            }
            FftPlanner::new().plan_fft_forward(n_fft).process(&mut buf);
            assert_eq!(spec.amplitudes.len(), n_fft / 2 + 1);
            let scale = spec.amplitudes.iter().cloned().fold(0.0, f64::max);
            for (k, &a) in spec.amplitudes.iter().enumerate() {
                let factor = if k == 0 || 2 * k == n_fft { 1.0 } else { 2.0 };
                let former = factor * buf[k].norm() / sum_w;
                assert!(
                    (a - former).abs() <= 1e-12 * scale,
                    "n {n} os {os} bin {k}: {a} vs {former}"
                );
            }
            assert!((spec.resolution - 100.0 / n_fft as f64).abs() < 1e-15);
        }
    }

    /// A TSA spectrum between two time spectra leaves the time spectra's Hann window built
    /// (the window diagnosis alternates them), and both read as from fresh analysers.
    #[test]
    fn tsa_spectra_keep_the_time_spectrum_window() {
        let x = tone(4096, 1000.0, 50.0, 1.0, 0.3);
        let first = AmplitudeSpectrum::from_time_signal(&x, 1000.0, 1).unwrap();
        let tsa = AmplitudeSpectrum::from_tsa(&x[..512], 1).unwrap();
        ANALYZER.with(|a| {
            let a = a.borrow();
            assert_eq!((a.window_kind, a.window.len()), (Window::Hann, 4096));
        });
        assert_eq!(
            AmplitudeSpectrum::from_time_signal(&x, 1000.0, 1).unwrap(),
            first
        );
        let fresh_tsa = SpectrumAnalyzer::new()
            .amplitude_spectrum(
                &x[..512],
                1.0,
                &SpectrumOptions {
                    window: Window::Rectangular,
                    remove_mean: false,
                },
            )
            .unwrap();
        assert_eq!(tsa.amplitudes, fresh_tsa.amplitudes);
        let fresh = SpectrumAnalyzer::new()
            .amplitude_spectrum(
                &x,
                1000.0,
                &SpectrumOptions {
                    window: Window::Hann,
                    remove_mean: false,
                },
            )
            .unwrap();
        assert_eq!(first.amplitudes, fresh.amplitudes);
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
