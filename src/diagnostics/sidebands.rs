//! Mesh-harmonic sidebands and the broadband level between lines, read from the crate's one
//! amplitude spectrum ([`crate::analysis::spectrum::AmplitudeSpectrum`]; its module docs give the
//! scaling `A_k = 2|X_k|/Σw`).
//!
//! * Order spectrum of a TSA ([`AmplitudeSpectrum::from_tsa`]): rectangular window — the TSA is one
//!   period of an (integer-revolution) periodic signal, so every order line is exactly on a bin
//!   and has no leakage; resolution = 1/R orders.
//! * Time spectrum ([`AmplitudeSpectrum::from_time_signal`]): Hann window, optional zero padding
//!   (`oversample` interpolated bins per natural bin); line amplitudes are corrected for scalloping
//!   by interpolating the peak (see [`AmplitudeSpectrum::peak_near`]).

use super::error::{check_positive, DiagError, DiagResult};
use crate::analysis::spectrum::AmplitudeSpectrum;
use serde::{Deserialize, Serialize};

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
    let median = median_in_place(&mut vals);
    Ok(Broadband {
        median,
        rms,
        n_bins: vals.len(),
    })
}

/// Median of non-empty `v` (the mean of the two middle values for an even count), by selection:
/// the middle element in `total_cmp` order, and for an even count the largest of the elements
/// below it, the same values a full sort puts there, in O(n) instead of O(n log n) (a window's
/// spectrum has ~10⁵ broadband bins). Reorders `v`.
fn median_in_place(v: &mut [f64]) -> f64 {
    let m = v.len();
    let (below, &mut upper, _) = v.select_nth_unstable_by(m / 2, f64::total_cmp);
    if m % 2 == 1 {
        return upper;
    }
    let lower = below
        .iter()
        .copied()
        .max_by(f64::total_cmp)
        .unwrap_or(upper);
    0.5 * (lower + upper)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The former median (full sort), the reference of [`median_in_place`].
    fn median_by_sort(v: &[f64]) -> f64 {
        let mut v = v.to_vec();
        v.sort_by(f64::total_cmp);
        let m = v.len();
        if m % 2 == 1 {
            v[m / 2]
        } else {
            0.5 * (v[m / 2 - 1] + v[m / 2])
        }
    }

    /// Selection gives the sorted median bit for bit: odd and even counts, ties, one and two
    /// values.
    #[test]
    fn selection_median_equals_sorted_median() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for n in [1usize, 2, 3, 4, 5, 100, 101, 4096, 4097] {
            for quantised in [false, true] {
                let v: Vec<f64> = (0..n)
                    .map(|_| {
                        let x = rng.gen::<f64>();
                        if quantised {
                            (x * 4.0).round()
                        } else {
                            x
                        }
                    })
                    .collect();
                let mut w = v.clone();
                assert_eq!(
                    median_in_place(&mut w).to_bits(),
                    median_by_sort(&v).to_bits(),
                    "n {n} quantised {quantised}"
                );
            }
        }
    }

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
                (p.interpolated_amplitude - 1.7).abs() < 0.01 * 1.7,
                "f0 {f0} os {os}: {p:?}"
            );
            assert!(
                (p.interpolated_frequency - f0).abs() < 0.02,
                "f0 {f0}: {p:?}"
            );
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
