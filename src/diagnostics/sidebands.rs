//! Amplitude-correct spectra, mesh-harmonic sidebands and the broadband level between lines.
//!
//! Amplitude scaling (single-sided, peak amplitude): A_k = c·|X_k| · 2 / Σ_n w_n for 0 < k < N/2,
//! and |X_k| / Σ w_n at DC (and at Nyquist for even N), X the DFT of w·x. A sine of amplitude A
//! exactly on bin k therefore reads A at bin k, for both windows (Σ w = N for the rectangular window,
//! N/2 for the periodic Hann window w_n = 0.5 − 0.5 cos(2πn/N)).
//!
//! * Order spectrum of a TSA ([`AmplitudeSpectrum::from_tsa`]): rectangular window — the TSA is one
//!   period of an (integer-revolution) periodic signal, so every order line is exactly on a bin
//!   and has no leakage; resolution = 1/R orders.
//! * Time spectrum ([`AmplitudeSpectrum::from_time_signal`]): Hann window, optional zero padding
//!   (`oversample` interpolated bins per natural bin); line amplitudes are corrected for scalloping
//!   by interpolating the peak (see [`AmplitudeSpectrum::peak_near`]).

use super::error::{check_finite, check_positive, DiagError, DiagResult};
use super::fft::forward_in_place;
use rustfft::num_complex::Complex;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Window applied before the DFT.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Window {
    /// No window (exact-bin TSA order spectra).
    Rectangular,
    /// Periodic Hann.
    Hann,
}

/// A single-sided, amplitude-correct spectrum.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AmplitudeSpectrum {
    /// Peak amplitude per bin, bins 0..=N_fft/2.
    pub amplitudes: Vec<f64>,
    /// Bin spacing in the spectrum's unit (Hz for time spectra, orders for TSA spectra).
    pub resolution: f64,
    /// Window used.
    pub window: Window,
    /// Zero-padding factor: DFT bins per natural (1/record length) bin.
    pub oversample: usize,
}

/// An interpolated spectral peak.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Peak {
    /// Peak frequency (unit of the spectrum).
    pub freq: f64,
    /// Peak amplitude (scalloping-corrected for Hann).
    pub amplitude: f64,
}

/// Carrier and sideband amplitudes around one mesh harmonic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct HarmonicSidebands {
    /// Harmonic number h (carrier at h·f_m).
    pub harmonic: usize,
    /// Carrier amplitude A(h·f_m).
    pub carrier: f64,
    /// A(h·f_m − k·f_s), k = 1..=n (index k−1).
    pub lower: Vec<f64>,
    /// A(h·f_m + k·f_s), k = 1..=n (index k−1).
    pub upper: Vec<f64>,
}

/// Sidebands of one shaft around the mesh harmonics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct SidebandReport {
    /// Mesh frequency f_m (spectrum unit).
    pub mesh_freq: f64,
    /// Modulating shaft frequency f_s (spectrum unit): f_p for the pinion, f_w for the wheel.
    pub shaft_freq: f64,
    /// One entry per mesh harmonic h = 1..=n_harmonics.
    pub harmonics: Vec<HarmonicSidebands>,
}

/// Broadband level between discrete lines.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Broadband {
    /// Median amplitude of the bins away from every line.
    pub median: f64,
    /// √(mean A²) of those bins.
    pub rms: f64,
    /// Number of bins used.
    pub n_bins: usize,
}

/// Single-sided amplitudes from a full complex spectrum, scaled by 1/Σw (×2 off DC/Nyquist).
fn single_sided(spec: &[Complex<f64>], sum_w: f64) -> Vec<f64> {
    let n = spec.len();
    (0..=n / 2)
        .map(|k| {
            let a = spec[k].norm() / sum_w;
            if k == 0 || 2 * k == n {
                a
            } else {
                2.0 * a
            }
        })
        .collect()
}

impl AmplitudeSpectrum {
    /// Order spectrum of a TSA spanning `revs_per_block` revolutions: rectangular window,
    /// resolution 1/R orders, A_k = 2|X_k|/N.
    pub fn from_tsa(tsa: &[f64], revs_per_block: usize) -> DiagResult<Self> {
        check_finite(tsa, "TSA")?;
        if revs_per_block == 0 {
            return Err(DiagError::InvalidParameter {
                name: "revs_per_block",
                reason: "must be >= 1".into(),
            });
        }
        let mut buf: Vec<Complex<f64>> = tsa.iter().map(|&v| Complex::new(v, 0.0)).collect();
        forward_in_place(&mut buf);
        Ok(Self {
            amplitudes: single_sided(&buf, tsa.len() as f64),
            resolution: 1.0 / revs_per_block as f64,
            window: Window::Rectangular,
            oversample: 1,
        })
    }

    /// Hann-windowed amplitude spectrum of a time signal sampled at `fs_hz`, zero-padded to
    /// `oversample`·N points (1 = none). Resolution fs/(oversample·N) Hz; A_k = 2|X_k|/Σw, Σw = N/2.
    pub fn from_time_signal(x: &[f64], fs_hz: f64, oversample: usize) -> DiagResult<Self> {
        check_finite(x, "signal")?;
        check_positive(fs_hz, "fs_hz")?;
        if x.len() < 4 || oversample == 0 {
            return Err(DiagError::TooShort {
                what: "signal (and oversample >= 1)",
                need: 4,
                got: x.len(),
            });
        }
        let n = x.len();
        let n_fft = n * oversample;
        let mut buf = vec![Complex::new(0.0, 0.0); n_fft];
        let mut sum_w = 0.0;
        for (i, (b, &v)) in buf.iter_mut().zip(x).enumerate() {
            let w = 0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos();
            sum_w += w;
            *b = Complex::new(w * v, 0.0);
        }
        forward_in_place(&mut buf);
        Ok(Self {
            amplitudes: single_sided(&buf, sum_w),
            resolution: fs_hz / n_fft as f64,
            window: Window::Hann,
            oversample,
        })
    }

    /// Highest frequency represented (Nyquist), in the spectrum's unit.
    pub fn max_freq(&self) -> f64 {
        (self.amplitudes.len() - 1) as f64 * self.resolution
    }

    fn nearest_bin(&self, f: f64) -> DiagResult<usize> {
        let b = (f / self.resolution).round();
        if !(f.is_finite() && b >= 0.0 && (b as usize) < self.amplitudes.len()) {
            return Err(DiagError::OutOfBand {
                freq: f,
                max: self.max_freq(),
            });
        }
        Ok(b as usize)
    }

    /// Largest bin within `f ± search` (spectrum unit), refined to sub-bin accuracy:
    /// * Hann, no padding: exact two-bin ratio method — with α = A_{k±1}/A_k (larger neighbour),
    ///   δ = ±(2α − 1)/(α + 1) and A = A_k · πδ(1 − δ²)/sin(πδ) (Hann kernel |W(δ)| =
    ///   |sinc δ| / (1 − δ²)).
    /// * Hann zero-padded: parabola through the log-amplitudes of the three top bins (Gaussian
    ///   interpolation), amplitude = exp of the parabola's vertex.
    /// * Rectangular (exact-bin TSA spectra): the bin itself, no correction.
    pub fn peak_near(&self, f: f64, search: f64) -> DiagResult<Peak> {
        let lo = self.nearest_bin((f - search).max(0.0))?;
        let hi = self.nearest_bin((f + search).min(self.max_freq()))?;
        let k = (lo..=hi)
            .max_by(|&a, &b| self.amplitudes[a].total_cmp(&self.amplitudes[b]))
            .ok_or(DiagError::OutOfBand {
                freq: f,
                max: self.max_freq(),
            })?;
        let (delta, amp) = self.refine(k);
        Ok(Peak {
            freq: (k as f64 + delta) * self.resolution,
            amplitude: amp,
        })
    }

    /// Sub-bin offset and corrected amplitude of the local maximum at bin k.
    fn refine(&self, k: usize) -> (f64, f64) {
        let a = &self.amplitudes;
        let ak = a[k];
        if self.window == Window::Rectangular || k == 0 || k + 1 >= a.len() || ak <= 0.0 {
            return (0.0, ak);
        }
        let (am, ap) = (a[k - 1], a[k + 1]);
        if self.oversample == 1 {
            let (alpha, sign) = if ap > am {
                (ap / ak, 1.0)
            } else {
                (am / ak, -1.0)
            };
            let d = ((2.0 * alpha - 1.0) / (alpha + 1.0)).clamp(0.0, 0.5);
            let gain = if d < 1e-9 {
                1.0
            } else {
                (PI * d).sin() / (PI * d * (1.0 - d * d))
            };
            (sign * d, ak / gain)
        } else {
            let floor = f64::MIN_POSITIVE;
            let (lm, l0, lp) = (am.max(floor).ln(), ak.ln(), ap.max(floor).ln());
            let den = lm - 2.0 * l0 + lp;
            if den >= 0.0 {
                return (0.0, ak);
            }
            let d = (0.5 * (lm - lp) / den).clamp(-0.5, 0.5);
            (d, (l0 - 0.25 * (lm - lp) * d).exp())
        }
    }

    /// Amplitude of the line at `f`: the bin at `f` for exact-bin (rectangular) spectra, the
    /// interpolated peak within ±1 natural bin for Hann spectra.
    pub fn line_amplitude(&self, f: f64) -> DiagResult<f64> {
        match self.window {
            Window::Rectangular => Ok(self.amplitudes[self.nearest_bin(f)?]),
            Window::Hann => Ok(self
                .peak_near(f, self.resolution * self.oversample as f64)?
                .amplitude),
        }
    }
}

/// Carrier and ±1..=n_sidebands sideband amplitudes (spacing `shaft_freq`) around mesh harmonics
/// h = 1..=n_harmonics of `mesh_freq`. Use the pinion frequency for pinion defects and the wheel
/// frequency for wheel defects (spec: location is told apart by the modulating shaft).
pub fn mesh_sidebands(
    spec: &AmplitudeSpectrum,
    mesh_freq: f64,
    shaft_freq: f64,
    n_harmonics: usize,
    n_sidebands: usize,
) -> DiagResult<SidebandReport> {
    check_positive(mesh_freq, "mesh_freq")?;
    check_positive(shaft_freq, "shaft_freq")?;
    let mut harmonics = Vec::with_capacity(n_harmonics);
    for h in 1..=n_harmonics {
        let fc = h as f64 * mesh_freq;
        let mut lower = Vec::with_capacity(n_sidebands);
        let mut upper = Vec::with_capacity(n_sidebands);
        for k in 1..=n_sidebands {
            let off = k as f64 * shaft_freq;
            if fc - off <= 0.0 {
                return Err(DiagError::OutOfBand {
                    freq: fc - off,
                    max: spec.max_freq(),
                });
            }
            lower.push(spec.line_amplitude(fc - off)?);
            upper.push(spec.line_amplitude(fc + off)?);
        }
        harmonics.push(HarmonicSidebands {
            harmonic: h,
            carrier: spec.line_amplitude(fc)?,
            lower,
            upper,
        });
    }
    Ok(SidebandReport {
        mesh_freq,
        shaft_freq,
        harmonics,
    })
}

/// The discrete lines of a gear stage: harmonics 1..=shaft_harmonics of every shaft, mesh
/// harmonics 1..=n_harmonics, and their sidebands ±1..=n_sidebands of every shaft.
pub fn gear_lines(
    mesh_freq: f64,
    shaft_freqs: &[f64],
    n_harmonics: usize,
    n_sidebands: usize,
    shaft_harmonics: usize,
) -> Vec<f64> {
    let mut lines = Vec::new();
    for &fs in shaft_freqs {
        lines.extend((1..=shaft_harmonics).map(|k| k as f64 * fs));
    }
    for h in 1..=n_harmonics {
        let fc = h as f64 * mesh_freq;
        lines.push(fc);
        for &fs in shaft_freqs {
            for k in 1..=n_sidebands {
                lines.push(fc - k as f64 * fs);
                lines.push(fc + k as f64 * fs);
            }
        }
    }
    lines
}

/// Broadband level in `band` = (lo, hi): median and RMS of the amplitudes of the bins farther than
/// `exclusion` natural bins (× `oversample`) from DC and from every line in `lines`. Use 1 for
/// exact-bin TSA spectra and ≥ 2 for Hann (its main lobe is ±2 bins).
pub fn broadband_level(
    spec: &AmplitudeSpectrum,
    lines: &[f64],
    exclusion: f64,
    band: (f64, f64),
) -> DiagResult<Broadband> {
    let excl_bins = exclusion * spec.oversample as f64;
    let mut excluded = vec![false; spec.amplitudes.len()];
    for &f in lines.iter().chain(std::iter::once(&0.0)) {
        let c = f / spec.resolution;
        let lo = (c - excl_bins).ceil().max(0.0) as usize;
        let hi = ((c + excl_bins).floor().max(-1.0) + 1.0) as usize;
        for e in excluded.iter_mut().take(hi).skip(lo) {
            *e = true;
        }
    }
    let (b_lo, b_hi) = (band.0 / spec.resolution, band.1 / spec.resolution);
    let mut vals: Vec<f64> = spec
        .amplitudes
        .iter()
        .enumerate()
        .filter(|&(k, _)| !excluded[k] && (k as f64) >= b_lo && (k as f64) <= b_hi)
        .map(|(_, &a)| a)
        .collect();
    if vals.is_empty() {
        return Err(DiagError::Empty {
            what: "broadband bins (every bin is near a line)",
        });
    }
    let rms = (vals.iter().map(|a| a * a).sum::<f64>() / vals.len() as f64).sqrt();
    vals.sort_by(f64::total_cmp);
    let m = vals.len();
    let median = if m % 2 == 1 {
        vals[m / 2]
    } else {
        0.5 * (vals[m / 2 - 1] + vals[m / 2])
    };
    Ok(Broadband {
        median,
        rms,
        n_bins: m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Carrier at mesh order Z with ±1, ±2 sidebands of chosen amplitudes, in a one-rev TSA.
    fn modulated_tsa(n: usize, z: usize, carrier: f64, sb: [(f64, f64); 2]) -> Vec<f64> {
        (0..n)
            .map(|j| {
                let th = 2.0 * PI * j as f64 / n as f64;
                let mut v = carrier * (z as f64 * th).cos();
                for (k, &(lo, up)) in sb.iter().enumerate() {
                    let k = (k + 1) as f64;
                    v += lo * ((z as f64 - k) * th + 0.3).cos()
                        + up * ((z as f64 + k) * th - 0.7).cos();
                }
                v
            })
            .collect()
    }

    #[test]
    fn tsa_order_spectrum_recovers_sidebands_exactly() {
        let sb = [(0.3, 0.25), (0.12, 0.08)];
        let x = modulated_tsa(1024, 32, 2.0, sb);
        let spec = AmplitudeSpectrum::from_tsa(&x, 1).unwrap();
        let r = mesh_sidebands(&spec, 32.0, 1.0, 1, 6).unwrap();
        let h = &r.harmonics[0];
        assert!((h.carrier - 2.0).abs() < 1e-9);
        assert!((h.lower[0] - 0.3).abs() < 1e-9 && (h.upper[0] - 0.25).abs() < 1e-9);
        assert!((h.lower[1] - 0.12).abs() < 1e-9 && (h.upper[1] - 0.08).abs() < 1e-9);
        assert!(h.lower[2..]
            .iter()
            .chain(&h.upper[2..])
            .all(|a| a.abs() < 1e-9));
    }

    #[test]
    fn hann_time_spectrum_is_amplitude_correct_on_and_off_bin() {
        let (fs, n) = (1000.0, 1000);
        for (f0, os) in [(100.0, 1), (100.37, 1), (123.77, 4)] {
            let x: Vec<f64> = (0..n)
                .map(|i| 1.7 * (2.0 * PI * f0 * i as f64 / fs + 0.4).sin())
                .collect();
            let spec = AmplitudeSpectrum::from_time_signal(&x, fs, os).unwrap();
            let p = spec.peak_near(f0, 2.0).unwrap();
            assert!(
                (p.amplitude - 1.7).abs() < 0.01 * 1.7,
                "f0 {f0} os {os}: {p:?}"
            );
            assert!((p.freq - f0).abs() < 0.02, "f0 {f0}: {p:?}");
            if os == 1 && f0 == 100.0 {
                assert!(
                    (spec.amplitudes[100] - 1.7).abs() < 1e-9,
                    "on-bin reads A exactly"
                );
            }
        }
    }

    #[test]
    fn broadband_excludes_lines() {
        let n = 1024;
        let mut x = modulated_tsa(n, 20, 1.0, [(0.5, 0.5), (0.0, 0.0)]);
        // A flat floor of 0.01 on every order 12..200 except the lines 19..21 and their ±1 bins.
        for o in (12..200).filter(|o| !(18..=22).contains(o)) {
            for (j, v) in x.iter_mut().enumerate() {
                *v += 0.01 * (2.0 * PI * o as f64 * j as f64 / n as f64 + o as f64).cos();
            }
        }
        let spec = AmplitudeSpectrum::from_tsa(&x, 1).unwrap();
        let lines = gear_lines(20.0, &[1.0], 1, 1, 0);
        let bb = broadband_level(&spec, &lines, 1.0, (12.0, 199.0)).unwrap();
        assert!(
            (bb.median - 0.01).abs() < 1e-9 && (bb.rms - 0.01).abs() < 1e-9,
            "{bb:?}"
        );
        assert_eq!(bb.n_bins, 188 - 5);
    }

    /// One time signal, one mesh, sidebands of both shafts (pinion 29.75 Hz, wheel 11.9 Hz, 32/80
    /// teeth) at off-bin frequencies: each family is recovered to 1 % from the Hann spectrum, and
    /// SER per shaft matches the hand value.
    #[test]
    fn time_spectrum_separates_pinion_and_wheel_sidebands() {
        let (fs, n) = (12_800.0, 51_200);
        let f_p = 29.7531;
        let f_w = f_p * 32.0 / 80.0;
        let f_m = 32.0 * f_p;
        let pin = [(0.20, 0.15), (0.10, 0.05)];
        let whl = [(0.12, 0.09), (0.06, 0.03)];
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / fs;
                let mut v = 1.0 * (2.0 * PI * f_m * t).cos();
                for (fs_, fam) in [(f_p, &pin), (f_w, &whl)] {
                    for (k, &(lo, up)) in fam.iter().enumerate() {
                        let d = (k + 1) as f64 * fs_;
                        v += lo * (2.0 * PI * (f_m - d) * t + 0.4).cos()
                            + up * (2.0 * PI * (f_m + d) * t - 1.0).cos();
                    }
                }
                v
            })
            .collect();
        let spec = AmplitudeSpectrum::from_time_signal(&x, fs, 1).unwrap();
        for (shaft, fam) in [(f_p, pin), (f_w, whl)] {
            let r = mesh_sidebands(&spec, f_m, shaft, 1, 6).unwrap();
            let h = &r.harmonics[0];
            assert!((h.carrier - 1.0).abs() < 0.01);
            for (k, &(lo, up)) in fam.iter().enumerate() {
                assert!(
                    (h.lower[k] - lo).abs() < 0.01 * lo,
                    "shaft {shaft} k {k}: {} vs {lo}",
                    h.lower[k]
                );
                assert!(
                    (h.upper[k] - up).abs() < 0.01 * up,
                    "shaft {shaft} k {k}: {} vs {up}",
                    h.upper[k]
                );
            }
            // SER by hand. 32/80 share the factor 16, so 5·f_w = 2·f_p: the wheel's 5th sidebands
            // sit on the pinion's 2nd and SER(wheel) contains them — location needs k ≤ 4 here.
            let ser = crate::diagnostics::indicators::ser(&h.lower, &h.upper, h.carrier).unwrap();
            let mut hand: f64 = fam.iter().map(|&(a, b)| a + b).sum();
            if shaft == f_w {
                hand += pin[1].0 + pin[1].1;
            }
            assert!(
                (ser - hand).abs() < 0.02 * hand,
                "shaft {shaft}: SER {ser} vs {hand}"
            );
        }
    }
}
