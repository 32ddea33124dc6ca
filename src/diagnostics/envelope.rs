//! Envelope (demodulation) analysis: band-pass around the strongest resonance, Hilbert envelope,
//! amplitude spectrum of the envelope, and line levels at fault frequencies in it.
//!
//! Local faults (a bearing defect, a cracked or chipped tooth) excite the structure with an
//! impulse once per fault period; the impulses ring in the structure's resonances, far above
//! the mesh lines, so their repetition rate shows in the envelope of a band around a resonance
//! (R. B. Randall & J. Antoni, "Rolling element bearing diagnostics — a tutorial", MSSP 25, 2011,
//! section 3). The band here is the one of the fixed-width bands between 0.05·fs and 0.45·fs
//! holding the most energy of the Hann spectrum (the "strongest resonance"); the band-pass and
//! the analytic signal are both taken in the frequency domain (zeroing bins), so no filter
//! transient enters the envelope.

use super::error::{check_finite, check_positive, DiagError, DiagResult};
use crate::analysis::fft::{forward_real, inverse_in_place};
use crate::analysis::spectrum::AmplitudeSpectrum;
use rustfft::num_complex::Complex;
use serde::{Deserialize, Serialize};

/// The envelope spectrum of a signal and the band it was demodulated from.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvelopeSpectrum {
    /// Band-pass limits (Hz).
    pub band_hz: (f64, f64),
    /// Hann amplitude spectrum of the mean-removed envelope (Hz).
    pub spectrum: AmplitudeSpectrum,
}

/// Band-pass limits of the demodulation band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EnvelopeBand {
    /// Lower edge (Hz).
    pub low_hz: f64,
    /// Upper edge (Hz).
    pub high_hz: f64,
}

/// The band of width `width_hz` between 0.05·fs and 0.45·fs with the most spectral energy
/// (bands overlap by half a width).
pub fn strongest_band(x: &[f64], fs_hz: f64, width_hz: f64) -> DiagResult<(f64, f64)> {
    check_finite(x, "signal")?;
    check_positive(fs_hz, "fs_hz")?;
    check_positive(width_hz, "band width")?;
    let spec = AmplitudeSpectrum::from_time_signal(x, fs_hz, 1)?;
    let (lo, hi) = (0.05 * fs_hz, 0.45 * fs_hz);
    if width_hz > hi - lo {
        return Err(DiagError::InvalidParameter {
            name: "band width",
            reason: format!("{width_hz} Hz is wider than 0.05–0.45 fs ({lo}–{hi} Hz)"),
        });
    }
    let res = spec.resolution;
    let energy = |a: f64| -> f64 {
        let (i, j) = ((a / res) as usize, ((a + width_hz) / res) as usize);
        spec.amplitudes[i..=j.min(spec.amplitudes.len() - 1)]
            .iter()
            .map(|v| v * v)
            .sum()
    };
    let mut best = (lo, f64::MIN);
    let mut a = lo;
    while a + width_hz <= hi {
        let e = energy(a);
        if e > best.1 {
            best = (a, e);
        }
        a += 0.5 * width_hz;
    }
    Ok((best.0, best.0 + width_hz))
}

/// Envelope spectrum of `x` demodulated from `band_hz` (module docs): the analytic signal of the
/// band (positive-frequency bins of the band doubled, all others zeroed), its magnitude, mean
/// removed, Hann amplitude spectrum.
pub fn envelope_spectrum(
    x: &[f64],
    fs_hz: f64,
    band_hz: (f64, f64),
) -> DiagResult<EnvelopeSpectrum> {
    check_finite(x, "signal")?;
    check_positive(fs_hz, "fs_hz")?;
    let (lo, hi) = band_hz;
    if !(lo >= 0.0 && hi > lo && hi <= 0.5 * fs_hz) {
        return Err(DiagError::InvalidParameter {
            name: "envelope band",
            reason: format!("need 0 <= low < high <= fs/2, got {lo}–{hi} Hz"),
        });
    }
    let n = x.len();
    let mut spec = forward_real(x);
    let df = fs_hz / n as f64;
    for (k, c) in spec.iter_mut().enumerate() {
        let f = k as f64 * df;
        *c = if k <= n / 2 && f >= lo && f <= hi {
            *c * 2.0
        } else {
            Complex::new(0.0, 0.0)
        };
    }
    inverse_in_place(&mut spec);
    let env: Vec<f64> = spec.iter().map(|c| c.norm()).collect();
    let mean = env.iter().sum::<f64>() / n as f64;
    let centred: Vec<f64> = env.iter().map(|e| e - mean).collect();
    Ok(EnvelopeSpectrum {
        band_hz,
        spectrum: AmplitudeSpectrum::from_time_signal(&centred, fs_hz, 1)?,
    })
}

impl EnvelopeSpectrum {
    /// Largest amplitude within ±`rel` (relative) of `f_hz`, at least ±1 bin: fault frequencies
    /// are known only to the bearing geometry's accuracy (slip moves them by 1–2 %).
    pub fn level_near(&self, f_hz: f64, rel: f64) -> f64 {
        let res = self.spectrum.resolution;
        let w = (rel * f_hz).max(res);
        let a = ((f_hz - w) / res).floor().max(0.0) as usize;
        let b = (((f_hz + w) / res).ceil() as usize).min(self.spectrum.amplitudes.len() - 1);
        if a > b {
            return 0.0;
        }
        self.spectrum.amplitudes[a..=b]
            .iter()
            .fold(0.0f64, |m, &v| m.max(v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// A 3-kHz carrier amplitude-modulated at 87 Hz (depth 0.5) plus a strong low-frequency line:
    /// the band holds the carrier, the envelope spectrum reads the modulation amplitude 0.5 at
    /// 87 Hz (|1 + 0.5 cos| = 1 + 0.5 cos exactly), and nothing at 120 Hz.
    #[test]
    fn envelope_recovers_the_modulation_rate_and_depth() {
        let fs = 20_000.0;
        let n = 40_000;
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / fs;
                (1.0 + 0.5 * (2.0 * PI * 87.0 * t).cos()) * (2.0 * PI * 3000.0 * t).cos()
                    + 2.0 * (2.0 * PI * 120.0 * t).cos()
            })
            .collect();
        let band = strongest_band(&x, fs, 1000.0).unwrap();
        assert!(band.0 <= 2913.0 && band.1 >= 3087.0, "{band:?}");
        let e = envelope_spectrum(&x, fs, band).unwrap();
        let a = e.level_near(87.0, 0.01);
        assert!((a - 0.5).abs() < 0.01, "modulation amplitude {a}");
        assert!(e.level_near(120.0, 0.01) < 0.01);
    }

    #[test]
    fn bad_bands_are_errors() {
        let x = vec![0.0; 1000];
        assert!(envelope_spectrum(&x, 1000.0, (300.0, 200.0)).is_err());
        assert!(envelope_spectrum(&x, 1000.0, (100.0, 600.0)).is_err());
        assert!(strongest_band(&x, 1000.0, 900.0).is_err());
    }
}
