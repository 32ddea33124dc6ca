//! Tacholess speed of a whole drivetrain: every stage's mesh line, its harmonics and the
//! shaft-order sidebands of both its gears, tied together by the kinematics.
//!
//! A comb of one mesh and its ±shaft sidebands alone (the one-stage estimator this crate once
//! had) can lock onto another stage's mesh or a comb of shaft harmonics; on a gearbox of
//! several stages every candidate reference speed f predicts *all* lines at once (stage i meshes at m_i·f with sidebands at ±r·f for the shafts
//! r of its gears), and only the true speed explains them together. One stage is a drivetrain of
//! one stage ([`estimate_stage_speed`]): its mesh with the sidebands of both its gears' shafts.
//!
//! Method:
//! 1. Hann amplitude spectrum, zero-padded `oversample`×, whitened by the piecewise-linear noise
//!    floor of [`super::speed`] (medians of 64 natural bins), S = A / floor.
//! 2. Candidates f on the grid of the fastest mesh (one bin of m_max·f), score
//!    Σ_i Σ_{h=1..H} [ln max(1, S(h m_i f)) + ½ Σ_r Σ_± ln max(1, S(h m_i f ± r f))], each term the
//!    maximum within the candidate's uncertainty (½·h·m_i/m_max + 1 bins); sidebands closer to the
//!    carrier than 4 natural bins are left out (inside the Hann main lobe they prove nothing).
//! 3. The comb check: the best candidate's *coverage* is the share of its predicted lines standing
//!    ≥ [`LINE_FOUND`] above the floor. A sub-harmonic f/2 misses half of the true lines and
//!    predicts sidebands at half the shaft rates; a super-harmonic 2f misses the odd harmonics and
//!    the first-order sidebands; both score below f. (A pitch-detection rule that prefers f/2
//!    when its extra lines are present does not work on real gearboxes: every line of a
//!    gearbox is a multiple of the common period of its shafts, and on the SpectraQuest rig
//!    the sidebands f/2 predicts stand at 70–90 % of the true ones' level.)
//! 4. Refinement: every carrier ≥ 20 dB above the floor is located by interpolation and
//!    f = Σ w f_h/(h m_i) / Σ w with w = (h m_i S)², as in [`super::speed`].
//! 5. Confidence: the coverage (beside the chance coverage, the median over all candidates), the
//!    runner-up (the best candidate farther than 3 % away) and 1/(1 + e^−Δ), Δ the score margin
//!    over it (a log-likelihood ratio, since scores are sums of log levels). Coverage below [`DrivetrainSpeedConfig::min_coverage`] is an error that names the best
//!    candidates: no speed is better than a confident wrong one.

use super::error::{check_finite, check_positive, DiagError, DiagResult};
use super::speed::{log_peak, noise_floor, SpeedEstimate, SpeedSource};
use crate::analysis::spectrum::AmplitudeSpectrum;
use crate::analysis::stats::median;
use serde::{Deserialize, Serialize};

/// Whitened level (S = A / floor) from which a predicted line counts as found (≈ 9.5 dB).
pub const LINE_FOUND: f64 = 3.0;

/// The lines one stage predicts, as multiples of the reference shaft speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageLines {
    /// The stage's name.
    pub name: String,
    /// Mesh frequency / reference shaft speed.
    pub mesh_ratio: f64,
    /// Speeds of the shafts whose once-per-revolution modulation shows as sidebands (its gears'
    /// shafts; for a planetary stage the planet-pass or carrier rates), / reference speed.
    pub sideband_ratios: Vec<f64>,
}

/// Settings of [`estimate_reference_speed`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DrivetrainSpeedConfig {
    /// Mesh harmonics per stage in the comb.
    pub harmonics: usize,
    /// Zero-padding factor.
    pub oversample: usize,
    /// Fewest share of predicted lines found for an estimate to be accepted.
    pub min_coverage: f64,
}

impl Default for DrivetrainSpeedConfig {
    /// Three harmonics, 4× zero padding, at least 30 % of the predicted lines found.
    fn default() -> Self {
        Self {
            harmonics: 3,
            oversample: 4,
            min_coverage: 0.3,
        }
    }
}

/// A tacholess estimate of the reference shaft speed, with its evidence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DrivetrainSpeedEstimate {
    /// Reference shaft speed (Hz).
    pub reference_hz: f64,
    /// Mesh frequency of each stage (Hz), in stage order.
    pub mesh_frequencies_hz: Vec<f64>,
    /// Lines predicted by the estimate (carriers and sidebands inside the spectrum).
    pub lines_predicted: usize,
    /// Of those, lines standing ≥ [`LINE_FOUND`] above the floor.
    pub lines_found: usize,
    /// lines_found / lines_predicted.
    pub coverage: f64,
    /// Comb score of the estimate.
    pub score: f64,
    /// The best candidate farther than 3 % from the estimate (Hz) and its score.
    pub runner_up_hz: f64,
    /// Its comb score.
    pub runner_up_score: f64,
    /// Carriers that entered the refinement.
    pub carriers_refined: usize,
    /// Median coverage over every candidate of the search: the share of predicted lines that a
    /// speed picked at random finds in this spectrum (dense spectra find many by chance).
    #[serde(default)]
    pub chance_coverage: f64,
    /// 1 / (1 + e^−(score − runner_up_score)): the scores are sums of log line levels, so their
    /// difference is a log-likelihood ratio of the estimate against the best speed farther than
    /// 3 % away, and this the estimate's probability between the two (0.5: a tie).
    #[serde(default)]
    pub confidence: f64,
    /// Whitened level of each stage's first mesh harmonic at the estimate, 20·log10 S (dB above
    /// the floor).
    #[serde(default)]
    pub mesh_snr_db: Vec<f64>,
}

/// The whitened spectrum the comb works on.
struct Whitened {
    spec: AmplitudeSpectrum,
    s: Vec<f64>,
    /// ln max(s, 1) per bin: a line's log peak is the largest of these over its tolerance
    /// (ln is increasing, so this is [`log_peak`] of `s`), taken once per bin instead of once
    /// per line of every candidate of the scan.
    log_s: Vec<f64>,
    /// Natural (unpadded) bin width (Hz).
    natural_hz: f64,
}

fn whiten(x: &[f64], fs_hz: f64, oversample: usize) -> DiagResult<Whitened> {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let centred: Vec<f64> = x.iter().map(|v| v - mean).collect();
    let spec = AmplitudeSpectrum::from_time_signal(&centred, fs_hz, oversample)?;
    let floor = noise_floor(&spec.amplitudes, 64 * oversample);
    let s = spec
        .amplitudes
        .iter()
        .zip(&floor)
        .map(|(a, f)| a / f)
        .collect::<Vec<f64>>();
    let log_s = s.iter().map(|v| v.max(1.0).ln()).collect();
    Ok(Whitened {
        natural_hz: spec.resolution * oversample as f64,
        spec,
        s,
        log_s,
    })
}

/// [`log_peak`] of the whitened spectrum from its per-bin logarithms: ln of the largest value
/// (at least 1) within `w` bins of bin position `c`.
fn log_peak_of(w: &Whitened, c: f64, width: f64) -> f64 {
    let lo = (c - width).floor().max(0.0) as usize;
    let hi = ((c + width).ceil() as usize).min(w.log_s.len().saturating_sub(1));
    if lo > hi {
        return 0.0;
    }
    w.log_s[lo..=hi].iter().fold(0.0f64, |m, &v| m.max(v))
}

/// Calls `line(frequency, tolerance in Hz, weight)` for each predicted line of candidate `f`
/// (Hz), in a fixed order; nothing is allocated, as the scan calls it for every candidate.
fn for_each_predicted_line(
    f: f64,
    lines: &[StageLines],
    m_max: f64,
    w: &Whitened,
    harmonics: usize,
    mut line: impl FnMut(f64, f64, f64),
) {
    let res = w.spec.resolution;
    let top = 0.9 * w.spec.max_freq();
    for st in lines {
        for h in 1..=harmonics {
            let c = h as f64 * st.mesh_ratio * f;
            let tol = (0.5 * h as f64 * st.mesh_ratio / m_max + 1.0) * res;
            if c >= top {
                break;
            }
            line(c, tol, 1.0);
            for r in &st.sideband_ratios {
                let off = r * f;
                if off < 4.0 * w.natural_hz || c - off <= 0.0 {
                    continue;
                }
                line(c - off, tol + 0.5 * res, 0.5);
                line(c + off, tol + 0.5 * res, 0.5);
            }
        }
    }
}

/// Comb score and (found, predicted) line counts of candidate `f`.
fn evaluate(
    f: f64,
    lines: &[StageLines],
    m_max: f64,
    w: &Whitened,
    harmonics: usize,
) -> (f64, usize, usize) {
    let res = w.spec.resolution;
    let found_at = LINE_FOUND.ln();
    let (mut score, mut found, mut predicted) = (0.0, 0, 0);
    for_each_predicted_line(f, lines, m_max, w, harmonics, |c, tol, weight| {
        let lp = log_peak_of(w, c / res, tol / res);
        score += weight * lp;
        found += usize::from(lp >= found_at);
        predicted += 1;
    });
    (score, found, predicted)
}

/// Every candidate within [lo, hi] (Hz) on the grid of the fastest mesh: (f, score,
/// coverage).
fn scan(
    lo: f64,
    hi: f64,
    lines: &[StageLines],
    m_max: f64,
    w: &Whitened,
    harmonics: usize,
) -> Vec<(f64, f64, f64)> {
    let res = w.spec.resolution;
    let (a, b) = (
        (lo * m_max / res).ceil() as usize,
        (hi * m_max / res).floor() as usize,
    );
    (a.max(1)..=b)
        .map(|k| {
            let f = k as f64 * res / m_max;
            let (score, found, n) = evaluate(f, lines, m_max, w, harmonics);
            (f, score, found as f64 / n.max(1) as f64)
        })
        .collect()
}

fn check_lines(lines: &[StageLines]) -> DiagResult<f64> {
    let m_max = lines.iter().map(|l| l.mesh_ratio).fold(0.0, f64::max);
    let ok = lines
        .iter()
        .all(|l| l.mesh_ratio.is_finite() && l.mesh_ratio > 0.0)
        && !lines.is_empty();
    if !ok {
        return Err(DiagError::InvalidParameter {
            name: "stage lines",
            reason: "need at least one stage with a positive mesh ratio".into(),
        });
    }
    Ok(m_max)
}

/// Default reference search range: sidebands of the slowest shaft resolved, the fastest mesh's
/// H-th harmonic below 0.45·fs.
fn default_range(lines: &[StageLines], m_max: f64, w: &Whitened, fs: f64, h: usize) -> (f64, f64) {
    let r_min = lines
        .iter()
        .flat_map(|l| l.sideband_ratios.iter().copied())
        .filter(|r| *r > 0.0)
        .fold(f64::INFINITY, f64::min);
    let lo = if r_min.is_finite() {
        4.0 * w.natural_hz / r_min
    } else {
        4.0 * w.natural_hz
    };
    (lo.max(0.1), 0.45 * fs / (h as f64 * m_max))
}

/// Carrier-interpolated refinement of a coarse estimate (module docs, step 4).
fn refine(f: f64, lines: &[StageLines], w: &Whitened, harmonics: usize) -> (f64, usize) {
    let res = w.spec.resolution;
    let (mut num, mut den, mut used) = (0.0, 0.0, 0);
    for st in lines {
        for h in 1..=harmonics {
            let order = h as f64 * st.mesh_ratio;
            let c = order * f;
            if c >= w.spec.max_freq() * 0.9 {
                break;
            }
            let Ok(p) = w.spec.peak_near(c, (0.5 * h as f64 + 1.0) * res) else {
                continue;
            };
            let bin = ((p.interpolated_frequency / res).round() as usize).min(w.s.len() - 1);
            let snr = w.s[bin];
            if snr >= 10.0 && (p.interpolated_frequency / order - f).abs() < 2.0 * res / order {
                let wt = (order * snr).powi(2);
                num += wt * p.interpolated_frequency / order;
                den += wt;
                used += 1;
            }
        }
    }
    if used == 0 || den <= 0.0 {
        (f, 0)
    } else {
        (num / den, used)
    }
}

/// Estimates the reference shaft speed (Hz) of a drivetrain from one vibration signal (module
/// docs). `range_hz` bounds the reference speed searched (default: sidebands of the slowest
/// shaft resolvable up to the fastest mesh's H-th harmonic at 0.45·fs).
pub fn estimate_reference_speed(
    x: &[f64],
    fs_hz: f64,
    lines: &[StageLines],
    range_hz: Option<(f64, f64)>,
    cfg: &DrivetrainSpeedConfig,
) -> DiagResult<DrivetrainSpeedEstimate> {
    check_finite(x, "signal")?;
    check_positive(fs_hz, "fs_hz")?;
    let m_max = check_lines(lines)?;
    let h = cfg.harmonics.max(1);
    let w = whiten(x, fs_hz, cfg.oversample.max(1))?;
    let (lo, hi) = range_hz.unwrap_or_else(|| default_range(lines, m_max, &w, fs_hz, h));
    if !(lo > 0.0 && hi > lo) {
        return Err(DiagError::InvalidParameter {
            name: "speed search range",
            reason: format!("need 0 < lo < hi, got {lo}..{hi} Hz"),
        });
    }
    let grid = scan(lo, hi, lines, m_max, &w, h);
    let best = grid
        .iter()
        .max_by(|p, q| p.1.total_cmp(&q.1))
        .map(|p| p.0)
        .ok_or(DiagError::NoPeak {
            lo_hz: lo * m_max,
            hi_hz: hi * m_max,
        })?;
    let (score, found, predicted) = evaluate(best, lines, m_max, &w, h);
    let coverage = found as f64 / predicted.max(1) as f64;
    let runner = grid
        .iter()
        .filter(|p| (p.0 - best).abs() > 0.03 * best)
        .max_by(|p, q| p.1.total_cmp(&q.1))
        .map_or((f64::NAN, f64::NAN), |p| (p.0, p.1));
    let chance_coverage = median(&grid.iter().map(|p| p.2).collect::<Vec<_>>());
    if coverage < cfg.min_coverage {
        return Err(DiagError::SpeedNotEstablished {
            reason: format!(
                "the best candidate, reference shaft {best:.4} Hz, explains only {found} of its \
                 {predicted} predicted mesh and sideband lines ({:.0} %, need {:.0} %); the next \
                 best farther than 3 % is {:.4} Hz (score {:.1} vs {score:.1}); give the speed \
                 (--shaft-hz) or a tach",
                100.0 * coverage,
                100.0 * cfg.min_coverage,
                runner.0,
                runner.1
            ),
        });
    }
    let (reference_hz, carriers_refined) = refine(best, lines, &w, h);
    let margin = score - runner.1;
    let confidence = if margin.is_nan() {
        1.0
    } else {
        1.0 / (1.0 + (-margin).exp())
    };
    let mesh_snr_db = lines
        .iter()
        .map(|l| {
            let c = l.mesh_ratio * reference_hz / w.spec.resolution;
            20.0 * log_peak(&w.s, c, 1.0) / std::f64::consts::LN_10
        })
        .collect();
    Ok(DrivetrainSpeedEstimate {
        reference_hz,
        mesh_frequencies_hz: lines.iter().map(|l| l.mesh_ratio * reference_hz).collect(),
        lines_predicted: predicted,
        lines_found: found,
        coverage,
        score,
        runner_up_hz: runner.0,
        runner_up_score: runner.1,
        carriers_refined,
        chance_coverage,
        confidence,
        mesh_snr_db,
    })
}

/// The lines of one parallel stage whose pinion turns at the reference speed: mesh at Z_p·f,
/// sidebands at the pinion's and the wheel's shaft speeds.
pub fn one_stage_lines(pinion_teeth: usize, wheel_teeth: usize) -> Vec<StageLines> {
    let zp = pinion_teeth as f64;
    vec![StageLines {
        name: "stage".into(),
        mesh_ratio: zp,
        sideband_ratios: vec![1.0, zp / wheel_teeth as f64],
    }]
}

/// The tacholess speed of one stage's pinion shaft: [`estimate_reference_speed`] on
/// [`one_stage_lines`] (the one estimator, for one stage as for a drivetrain), with the search
/// bounded by `mesh_range_hz` when given, as the single-stage [`SpeedEstimate`].
pub fn estimate_stage_speed(
    x: &[f64],
    fs_hz: f64,
    pinion_teeth: usize,
    wheel_teeth: usize,
    mesh_range_hz: Option<(f64, f64)>,
    cfg: &DrivetrainSpeedConfig,
) -> DiagResult<SpeedEstimate> {
    if pinion_teeth < 2 || wheel_teeth < 2 {
        return Err(DiagError::InvalidParameter {
            name: "teeth",
            reason: format!("need >= 2 teeth, got {pinion_teeth} and {wheel_teeth}"),
        });
    }
    let zp = pinion_teeth as f64;
    let range = mesh_range_hz.map(|(lo, hi)| (lo / zp, hi / zp));
    let lines = one_stage_lines(pinion_teeth, wheel_teeth);
    let e = estimate_reference_speed(x, fs_hz, &lines, range, cfg)?;
    Ok(SpeedEstimate {
        mesh_frequency_hz: e.reference_hz * zp,
        shaft_hz: e.reference_hz,
        harmonics_used: e.carriers_refined,
        mesh_snr_db: e.mesh_snr_db[0],
        source: SpeedSource::SpectralMeshComb,
    })
}

/// Share of the lines that reference speed `f_hz` predicts which stand ≥ [`LINE_FOUND`] above
/// the floor: how well a speed (from a tach, say) explains the spectrum.
pub fn coverage_at(
    x: &[f64],
    fs_hz: f64,
    lines: &[StageLines],
    f_hz: f64,
    cfg: &DrivetrainSpeedConfig,
) -> DiagResult<f64> {
    check_finite(x, "signal")?;
    check_positive(f_hz, "reference speed")?;
    let m_max = check_lines(lines)?;
    let w = whiten(x, fs_hz, cfg.oversample.max(1))?;
    let (_, found, n) = evaluate(f_hz, lines, m_max, &w, cfg.harmonics.max(1));
    Ok(found as f64 / n.max(1) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    use std::f64::consts::PI;

    /// Two stages 32/96 and 48/80 (mesh 32 f and 16 f, shafts f, f/3, f/5), with a comb of
    /// input-shaft harmonics stronger than any mesh line, as on real gearboxes.
    fn two_stage_signal(f: f64, fs: f64, secs: f64, seed: u64) -> Vec<f64> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let g = Normal::new(0.0, 0.5).unwrap();
        let (m1, m2, fi, fo) = (32.0 * f, 16.0 * f, f / 3.0, f / 5.0);
        (0..(secs * fs) as usize)
            .map(|i| {
                let t = i as f64 / fs;
                let c = |fr: f64, a: f64| a * (2.0 * PI * fr * t + fr).cos();
                let mut v = 0.0;
                for h in 1..=3 {
                    let h = h as f64;
                    v += c(h * m1, 1.0 / h) + c(h * m2, 0.6 / h);
                    for (r, a) in [(f, 0.15), (fi, 0.1)] {
                        v += c(h * m1 - r, a) + c(h * m1 + r, a);
                    }
                    for (r, a) in [(fi, 0.1), (fo, 0.1)] {
                        v += c(h * m2 - r, a) + c(h * m2 + r, a);
                    }
                }
                for k in 1..=12 {
                    v += c(k as f64 * 3.0 * f, 1.5);
                }
                v + g.sample(&mut rng)
            })
            .collect()
    }

    fn lines() -> Vec<StageLines> {
        vec![
            StageLines {
                name: "stage 1".into(),
                mesh_ratio: 32.0,
                sideband_ratios: vec![1.0, 1.0 / 3.0],
            },
            StageLines {
                name: "stage 2".into(),
                mesh_ratio: 16.0,
                sideband_ratios: vec![1.0 / 3.0, 0.2],
            },
        ]
    }

    #[test]
    fn the_per_bin_logarithms_give_the_log_peak_of_the_spectrum_exactly() {
        use rand::Rng;
        let x = two_stage_signal(29.3, 12_800.0, 2.0, 7);
        let w = whiten(&x, 12_800.0, 4).unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let n = w.s.len() as f64;
        for _ in 0..20_000 {
            let c = rng.gen_range(-5.0..n + 5.0);
            let width = rng.gen_range(0.0..6.0);
            assert_eq!(
                log_peak_of(&w, c, width).to_bits(),
                log_peak(&w.s, c, width).to_bits(),
                "bin {c}, width {width}"
            );
        }
    }

    #[test]
    fn finds_the_reference_speed_through_both_stages() {
        for (f, seed) in [(29.91, 1), (41.3, 2), (17.2, 3)] {
            let fs = 20_000.0;
            let x = two_stage_signal(f, fs, 4.0, seed);
            let e = estimate_reference_speed(&x, fs, &lines(), None, &Default::default()).unwrap();
            assert!(
                (e.reference_hz - f).abs() / f < 2e-4,
                "{f}: got {} ({e:?})",
                e.reference_hz
            );
            assert!(e.coverage > 0.8, "{e:?}");
            assert!(e.score > e.runner_up_score, "{e:?}");
            let cov = coverage_at(&x, fs, &lines(), f * 2.0, &Default::default()).unwrap();
            assert!(
                cov < e.coverage,
                "twice the speed explains fewer lines: {cov}"
            );
        }
    }

    #[test]
    fn noise_alone_is_not_a_speed() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let g = Normal::new(0.0, 1.0).unwrap();
        let x: Vec<f64> = (0..80_000).map(|_| g.sample(&mut rng)).collect();
        let err = estimate_reference_speed(&x, 20_000.0, &lines(), None, &Default::default())
            .unwrap_err();
        assert!(
            matches!(err, DiagError::SpeedNotEstablished { .. }),
            "{err}"
        );
        assert!(err.to_string().contains("predicted"), "{err}");
    }
}

#[cfg(test)]
mod stage_speed_tests {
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
        let est =
            estimate_stage_speed(&x, fs, z, 80, None, &DrivetrainSpeedConfig::default()).unwrap();
        let err = (est.mesh_frequency_hz - fm).abs() / fm;
        assert!(err < 5e-4, "{est:?} vs {fm}");
        assert!((est.shaft_hz - shaft).abs() / shaft < 5e-4);
        assert_eq!(est.source, SpeedSource::SpectralMeshComb);
        assert!(est.harmonics_used >= 2);
    }

    #[test]
    fn rejects_bad_input() {
        let cfg = DrivetrainSpeedConfig::default();
        assert!(estimate_stage_speed(&[], 1000.0, 32, 80, None, &cfg).is_err());
        assert!(estimate_stage_speed(&[0.0; 100], 1000.0, 1, 80, None, &cfg).is_err());
        let range = Some((300.0, 100.0));
        assert!(estimate_stage_speed(&[0.0; 100], 1000.0, 20, 50, range, &cfg).is_err());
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
            .samples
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
        let est = estimate_stage_speed(
            &x,
            12_800.0,
            32,
            80,
            None,
            &DrivetrainSpeedConfig::default(),
        )
        .unwrap();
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
                mesh[i] = estimate_stage_speed(
                    &x,
                    12_800.0,
                    32,
                    80,
                    None,
                    &DrivetrainSpeedConfig::default(),
                )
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
