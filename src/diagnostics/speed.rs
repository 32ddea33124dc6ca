//! Tacholess speed estimation from the mesh line and its harmonics (spec "Front end" step 1:
//! without a tachometer, estimate the speed from the spectrum and say so).
//!
//! Method:
//! 1. Hann amplitude spectrum, zero-padded `oversample`× (default 4) for sub-bin sampling.
//! 2. Whitening: divide by a piecewise-linear noise floor (medians of blocks of 64 natural bins),
//!    so that harmonics of different levels and the structural resonances weigh alike.
//! 3. Comb score of every candidate mesh frequency f in the search range:
//!    Σ_{h=1..H} [ln max(1, S(h f)) + ½ Σ_± ln max(1, S(h f ± f/Z))], S the whitened spectrum, each
//!    term the maximum within the ±h/2-bin uncertainty of h f. The harmonics reject sub- and
//!    super-harmonic candidates (a harmonic-product spectrum in log form); the first-order
//!    sidebands at ±f/Z around every harmonic tie the line to *this* shaft's gear, which rejects
//!    other meshes of the gearbox and low shaft harmonics (on the real SpectraQuest data, 3× shaft
//!    at 89.3 Hz has a comb of its own harmonics as strong as the mesh's, but no sidebands at ±f/Z).
//! 4. Refinement: each harmonic peak ≥ 10 (20 dB) above the floor is located by log-parabolic
//!    interpolation, and f = Σ w_h f_h/h / Σ w_h with w_h = h² S_h² (inverse variance of f_h/h).
//!    The shaft speed is f/Z.

use super::error::{check_finite, check_positive, DiagError, DiagResult};
use crate::analysis::spectrum::AmplitudeSpectrum;
use serde::{Deserialize, Serialize};

/// How a speed was obtained (carried into outputs, so "estimated" is never mistaken for "measured").
///
/// Written in snake_case like every other enum of the messages (`tachometer`,
/// `spectral_mesh_comb`). Messages written before that change carry the Rust variant names
/// (`Tachometer`, `SpectralMeshComb`); the aliases read those too, so old recordings replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum SpeedSource {
    /// From a validated tachometer.
    // Old spelling, read for one schema version only: drop the alias in the next schema version.
    #[serde(alias = "Tachometer")]
    Tachometer,
    /// Estimated from the mesh line and its harmonics (no tachometer).
    // Old spelling, read for one schema version only: drop the alias in the next schema version.
    #[serde(alias = "SpectralMeshComb")]
    SpectralMeshComb,
}

/// Settings of [`estimate_speed`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpeedConfig {
    /// Mesh harmonics in the comb (H ≥ 1).
    pub harmonics: usize,
    /// Zero-padding factor of the spectrum.
    pub oversample: usize,
}

impl Default for SpeedConfig {
    /// Three harmonics, 4× zero padding.
    fn default() -> Self {
        Self {
            harmonics: 3,
            oversample: 4,
        }
    }
}

/// A tacholess speed estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct SpeedEstimate {
    /// Mesh frequency f_m (Hz).
    pub mesh_frequency_hz: f64,
    /// Shaft speed f_m / Z (Hz).
    pub shaft_hz: f64,
    /// Harmonics that entered the refinement.
    pub harmonics_used: usize,
    /// Whitened level of the fundamental mesh line, 20·log10 S (dB above the floor).
    pub mesh_snr_db: f64,
    /// Always [`SpeedSource::SpectralMeshComb`].
    pub source: SpeedSource,
}

/// Piecewise-linear noise floor: medians of consecutive blocks, interpolated between centres.
pub(crate) fn noise_floor(a: &[f64], block: usize) -> Vec<f64> {
    let tiny = a.iter().fold(0.0f64, |m, &v| m.max(v)) * 1e-12 + f64::MIN_POSITIVE;
    let mut scratch = Vec::with_capacity(block);
    let meds: Vec<f64> = a
        .chunks(block)
        .map(|c| {
            scratch.clear();
            scratch.extend_from_slice(c);
            scratch.sort_by(f64::total_cmp);
            scratch[scratch.len() / 2].max(tiny)
        })
        .collect();
    (0..a.len())
        .map(|k| {
            let pos = (k as f64 + 0.5) / block as f64 - 0.5;
            let i = pos.floor().max(0.0) as usize;
            let j = (i + 1).min(meds.len() - 1);
            let t = (pos - i as f64).clamp(0.0, 1.0);
            meds[i] + t * (meds[j] - meds[i])
        })
        .collect()
}

/// ln max(1, max S over bins c ± w), 0 outside the spectrum.
pub(crate) fn log_peak(s: &[f64], c: f64, w: f64) -> f64 {
    let lo = (c - w).floor().max(0.0) as usize;
    let hi = ((c + w).ceil() as usize).min(s.len().saturating_sub(1));
    if lo > hi {
        return 0.0;
    }
    s[lo..=hi].iter().fold(1.0f64, |m, &v| m.max(v)).ln()
}

/// Comb score of candidate mesh bin k (see module docs).
fn comb_score(s: &[f64], k: usize, harmonics: usize, teeth: f64) -> f64 {
    let kf = k as f64;
    let sb = kf / teeth;
    (1..=harmonics)
        .map(|h| {
            let c = h as f64 * kf;
            let w = 0.5 * h as f64 + 1.0;
            log_peak(s, c, w) + 0.5 * (log_peak(s, c - sb, w + 0.5) + log_peak(s, c + sb, w + 0.5))
        })
        .sum()
}

fn search_bins(
    range: Option<(f64, f64)>,
    fs_hz: f64,
    teeth: usize,
    cfg: &SpeedConfig,
    res: f64,
    len: usize,
) -> DiagResult<(usize, usize)> {
    // The ±f/Z sidebands only discriminate when resolved: f/Z ≥ 4 natural bins (Hann main lobe
    // ±2 bins), i.e. f ≥ 4·Z·(natural bin). Natural bin = res · oversample.
    let resolvable = 4.0 * teeth as f64 * res * cfg.oversample as f64;
    let default_lo = (teeth as f64).max(resolvable);
    let (lo, hi) = range.unwrap_or((default_lo, 0.45 * fs_hz / cfg.harmonics as f64));
    if !(lo > 0.0 && hi > lo && hi < 0.5 * fs_hz) {
        return Err(DiagError::InvalidParameter {
            name: "search range",
            reason: format!("need 0 < lo < hi < fs/2, got {lo}..{hi} Hz"),
        });
    }
    let (a, b) = (
        (lo / res).ceil() as usize,
        ((hi / res).floor() as usize).min(len - 1),
    );
    if a >= b {
        return Err(DiagError::NoPeak {
            lo_hz: lo,
            hi_hz: hi,
        });
    }
    Ok((a, b))
}

/// Estimates the mesh frequency and the speed of the shaft whose gear has `teeth` teeth from a
/// vibration signal sampled at `fs_hz`; `mesh_range_hz` bounds the search (default
/// max(Z Hz, 4·Z·fs/N) to 0.45·fs/H: below 4·Z·fs/N the ±f/Z sidebands would lie inside the
/// Hann main lobe of the carrier and could not reject shaft-harmonic combs).
pub fn estimate_speed(
    x: &[f64],
    fs_hz: f64,
    teeth: usize,
    mesh_range_hz: Option<(f64, f64)>,
    cfg: &SpeedConfig,
) -> DiagResult<SpeedEstimate> {
    check_finite(x, "signal")?;
    check_positive(fs_hz, "fs_hz")?;
    if teeth < 2 || cfg.harmonics == 0 || cfg.oversample == 0 {
        return Err(DiagError::InvalidParameter {
            name: "teeth/harmonics/oversample",
            reason: "need teeth >= 2, others >= 1".into(),
        });
    }
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let centred: Vec<f64> = x.iter().map(|v| v - mean).collect();
    let spec = AmplitudeSpectrum::from_time_signal(&centred, fs_hz, cfg.oversample)?;
    let floor = noise_floor(&spec.amplitudes, 64 * cfg.oversample);
    let s: Vec<f64> = spec
        .amplitudes
        .iter()
        .zip(&floor)
        .map(|(a, f)| a / f)
        .collect();
    let (a, b) = search_bins(mesh_range_hz, fs_hz, teeth, cfg, spec.resolution, s.len())?;
    let tz = teeth as f64;
    let best = (a..=b)
        .map(|k| (k, comb_score(&s, k, cfg.harmonics, tz)))
        .max_by(|p, q| p.1.total_cmp(&q.1))
        .map(|p| p.0)
        .ok_or(DiagError::NoPeak {
            lo_hz: a as f64 * spec.resolution,
            hi_hz: b as f64 * spec.resolution,
        })?;
    refine(&spec, &s, best, cfg.harmonics, tz)
}

/// Sub-bin refinement over the harmonics of the coarse mesh bin `k` (module docs, step 4).
fn refine(
    spec: &AmplitudeSpectrum,
    s: &[f64],
    k: usize,
    harmonics: usize,
    teeth: f64,
) -> DiagResult<SpeedEstimate> {
    let res = spec.resolution;
    let f0 = k as f64 * res;
    let (mut num, mut den, mut used, mut snr1) = (0.0, 0.0, 0, 1.0);
    for h in 1..=harmonics {
        let hf = h as f64;
        if hf * f0 >= spec.max_freq() {
            break;
        }
        let p = spec.peak_near(hf * f0, (0.5 * hf + 1.0) * res)?;
        let bin = ((p.interpolated_frequency / res).round() as usize).min(s.len() - 1);
        let snr = s[bin];
        if h == 1 {
            snr1 = snr;
        }
        if snr >= 10.0 || h == 1 {
            let w = hf * hf * snr * snr;
            num += w * p.interpolated_frequency / hf;
            den += w;
            used += 1;
        }
    }
    if den.is_nan() || den <= 0.0 {
        return Err(DiagError::NoPeak {
            lo_hz: f0,
            hi_hz: f0,
        });
    }
    let mesh = num / den;
    Ok(SpeedEstimate {
        mesh_frequency_hz: mesh,
        shaft_hz: mesh / teeth,
        harmonics_used: used,
        mesh_snr_db: 20.0 * snr1.max(f64::MIN_POSITIVE).log10(),
        source: SpeedSource::SpectralMeshComb,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    use std::f64::consts::PI;
    use std::path::PathBuf;

    #[test]
    fn synthetic_mesh_with_harmonics_and_noise() {
        let (fs, n, z) = (12_800.0, 65_536, 32usize);
        let shaft = 29.7131;
        let fm = shaft * z as f64;
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let g = Normal::new(0.0, 1.0).unwrap();
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / fs;
                let mut v = 0.0;
                for (h, a) in [(1.0, 1.0), (2.0, 0.5), (3.0, 0.3)] {
                    v += a * (2.0 * PI * h * fm * t + h).cos();
                }
                // A stronger distractor mesh (48 teeth on a 12 Hz shaft) and shaft sidebands.
                v += 1.5 * (2.0 * PI * 571.3 * t).cos();
                v += 0.2 * (2.0 * PI * (fm - shaft) * t).cos()
                    + 0.2 * (2.0 * PI * (fm + shaft) * t).cos();
                v + 0.5 * g.sample(&mut rng)
            })
            .collect();
        let est = estimate_speed(&x, fs, z, None, &SpeedConfig::default()).unwrap();
        let err = (est.mesh_frequency_hz - fm).abs() / fm;
        assert!(err < 5e-4, "{est:?} vs {fm}");
        assert!((est.shaft_hz - shaft).abs() / shaft < 5e-4);
        assert_eq!(est.source, SpeedSource::SpectralMeshComb);
        assert!(est.harmonics_used >= 2);
    }

    #[test]
    fn rejects_bad_input() {
        let cfg = SpeedConfig::default();
        assert!(estimate_speed(&[], 1000.0, 32, None, &cfg).is_err());
        assert!(estimate_speed(&[0.0; 100], 1000.0, 1, None, &cfg).is_err());
        assert!(estimate_speed(&[0.0; 100], 1000.0, 20, Some((300.0, 100.0)), &cfg).is_err());
    }

    /// The data directory: $GEARTWIN_DATA_DIR, else `<crate>/../shared/data`, else /work/shared/data.
    fn data_dir() -> Option<PathBuf> {
        let candidates = [
            std::env::var_os("GEARTWIN_DATA_DIR").map(PathBuf::from),
            Some(PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../shared/data"
            ))),
            Some(PathBuf::from("/work/shared/data")),
        ];
        candidates
            .into_iter()
            .flatten()
            .find(|p| p.join("spectraquest-gfd").is_dir())
    }

    /// The first column (a1) of a gzip CSV with a header line, through the crate's own reader, so
    /// that a bad value fails the test instead of being dropped.
    fn read_gz_column(path: &std::path::Path) -> Vec<f64> {
        crate::input::read_column(path, None)
            .unwrap_or_else(|e| panic!("{e}"))
            .values
    }

    /// Real SpectraQuest data (healthy, 0 % load), channel a1: input 29.754 Hz, mesh 952.1 Hz.
    #[test]
    fn real_spectraquest_h30hz0() {
        let Some(dir) = data_dir() else {
            println!("SKIPPED: no spectraquest-gfd data directory (set GEARTWIN_DATA_DIR)");
            return;
        };
        let x = read_gz_column(&dir.join("spectraquest-gfd/h30hz0.csv.gz"));
        assert!(x.len() > 80_000, "read {} samples", x.len());
        let est = estimate_speed(&x, 12_800.0, 32, None, &SpeedConfig::default()).unwrap();
        println!("h30hz0 a1: {est:?}");
        assert!(
            (est.mesh_frequency_hz - 952.1).abs() / 952.1 < 1e-3,
            "{est:?}"
        );
        assert!((est.shaft_hz - 29.754).abs() / 29.754 < 1e-3, "{est:?}");
    }

    /// All loads, healthy and broken, channel a1: the mesh stays within 0.5 % of 952.1 Hz (README:
    /// speed falls ~0.5 % by 90 % load) and healthy/broken at the same load agree to 0.05 %.
    #[test]
    fn real_spectraquest_all_loads_consistent() {
        let Some(dir) = data_dir() else {
            println!("SKIPPED: no spectraquest-gfd data directory (set GEARTWIN_DATA_DIR)");
            return;
        };
        for load in [0, 10, 20, 30, 40] {
            let mut mesh = [0.0; 2];
            for (i, class) in ["h", "b"].iter().enumerate() {
                let x =
                    read_gz_column(&dir.join(format!("spectraquest-gfd/{class}30hz{load}.csv.gz")));
                mesh[i] = estimate_speed(&x, 12_800.0, 32, None, &SpeedConfig::default())
                    .unwrap()
                    .mesh_frequency_hz;
                assert!(
                    (mesh[i] - 952.1).abs() / 952.1 < 5e-3,
                    "{class}30hz{load}: {}",
                    mesh[i]
                );
            }
            assert!(
                (mesh[0] - mesh[1]).abs() / mesh[0] < 5e-4,
                "load {load}: {mesh:?}"
            );
        }
    }
}
