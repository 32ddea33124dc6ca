//! Condition indicators (spec table "Condition indicators"); μk = k-th central moment.
//!
//! Conventions: moments are population (1/N) central moments; kurtosis is Pearson's (Gaussian = 3).
//! A moment ratio of a signal whose variance is at round-off level (μ2 ≤ 1e-24·mean(x²), e.g. a
//! constant) is undefined and returns [`DiagError::ZeroVariance`]; empty inputs return
//! [`DiagError::Empty`]. No function panics or returns NaN on finite input.

use super::error::{check_finite, DiagError, DiagResult};
use super::sidebands::mesh_sidebands;
use super::signals::{separate, GearOrders};
use crate::analysis::spectrum::AmplitudeSpectrum;
use serde::{Deserialize, Serialize};

/// Central moments of a signal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Moments {
    /// Sample count N.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// μ2 = (1/N) Σ (x − mean)².
    pub m2: f64,
    /// μ4.
    pub m4: f64,
    /// μ6.
    pub m6: f64,
    /// μ8.
    pub m8: f64,
}

impl Moments {
    /// μ_k / μ2^(k/2) for k = 4, 6, 8 (the normalised moments), with the zero-variance check.
    fn ratio(&self, mk: f64, k: i32, what: &'static str) -> DiagResult<f64> {
        if self.m2 <= 0.0 {
            return Err(DiagError::ZeroVariance { what });
        }
        Ok(mk / self.m2.powi(k / 2))
    }
}

/// Two-pass central moments μ2, μ4, μ6, μ8 (two passes for accuracy when |mean| ≫ σ).
pub fn central_moments(x: &[f64], what: &'static str) -> DiagResult<Moments> {
    check_finite(x, what)?;
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let (mut s2, mut s4, mut s6, mut s8, mut sq) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &v in x {
        let d2 = (v - mean) * (v - mean);
        let d4 = d2 * d2;
        s2 += d2;
        s4 += d4;
        s6 += d4 * d2;
        s8 += d4 * d4;
        sq += v * v;
    }
    // Spread at round-off level relative to the signal's own magnitude counts as zero.
    let m2 = if s2 <= 1e-24 * sq { 0.0 } else { s2 / n };
    Ok(Moments {
        n: x.len(),
        mean,
        m2,
        m4: s4 / n,
        m6: s6 / n,
        m8: s8 / n,
    })
}

/// RMS = √(mean x²) (includes any mean, as the spec defines it).
pub fn rms(x: &[f64]) -> DiagResult<f64> {
    check_finite(x, "signal")?;
    Ok((x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt())
}

/// Pearson kurtosis μ4/μ2² (Gaussian 3, sine 1.5, square wave 1).
pub fn kurtosis(x: &[f64]) -> DiagResult<f64> {
    let m = central_moments(x, "signal")?;
    m.ratio(m.m4, 4, "signal")
}

/// Crest factor max|x| / RMS (not peak-to-peak / RMS).
pub fn crest_factor(x: &[f64]) -> DiagResult<f64> {
    let r = rms(x)?;
    if r <= 0.0 {
        return Err(DiagError::ZeroVariance {
            what: "signal (RMS = 0)",
        });
    }
    Ok(x.iter().fold(0.0f64, |m, v| m.max(v.abs())) / r)
}

/// FM0 = (max x − min x) / Σ_h A(h·f_m), the mesh-harmonic amplitudes of the TSA x (Stewart).
pub fn fm0(x: &[f64], mesh_amplitude_sum: f64) -> DiagResult<f64> {
    check_finite(x, "TSA")?;
    if !(mesh_amplitude_sum > 0.0 && mesh_amplitude_sum.is_finite()) {
        return Err(DiagError::ZeroDenominator {
            what: "FM0: sum of mesh-harmonic amplitudes",
        });
    }
    let (lo, hi) = x
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
    Ok((hi - lo) / mesh_amplitude_sum)
}

/// FM4 = μ4(d)/μ2(d)², d the difference signal (Stewart).
pub fn fm4(d: &[f64]) -> DiagResult<f64> {
    let m = central_moments(d, "difference signal")?;
    m.ratio(m.m4, 4, "difference signal")
}

/// M6A = μ6(d)/μ2(d)³ = N² Σd⁶/(Σd²)³ (Martin).
pub fn m6a(d: &[f64]) -> DiagResult<f64> {
    let m = central_moments(d, "difference signal")?;
    m.ratio(m.m6, 6, "difference signal")
}

/// M8A = μ8(d)/μ2(d)⁴ = N³ Σd⁸/(Σd²)⁴ (Martin; N³, not the N² found in some public code).
pub fn m8a(d: &[f64]) -> DiagResult<f64> {
    let m = central_moments(d, "difference signal")?;
    m.ratio(m.m8, 8, "difference signal")
}

/// ER = RMS(d) / RMS(regular) (energy ratio, Swansson).
pub fn er(d: &[f64], regular: &[f64]) -> DiagResult<f64> {
    let rr = rms(regular)?;
    if rr <= 0.0 {
        return Err(DiagError::ZeroDenominator {
            what: "ER: RMS of the regular signal",
        });
    }
    Ok(rms(d)? / rr)
}

/// SI = (A(f_m − f_s) + A(f_m + f_s)) / 2: first-order sidebands of the first mesh harmonic.
pub fn si(lower1: f64, upper1: f64) -> f64 {
    0.5 * (lower1 + upper1)
}

/// SLF = (A(f_m − f_s) + A(f_m + f_s)) / RMS(x).
pub fn slf(lower1: f64, upper1: f64, rms_x: f64) -> DiagResult<f64> {
    if rms_x.is_nan() || rms_x <= 0.0 {
        return Err(DiagError::ZeroDenominator {
            what: "SLF: RMS of the TSA",
        });
    }
    Ok((lower1 + upper1) / rms_x)
}

/// SER = Σ_{k=1..n} (A(f_m − k f_s) + A(f_m + k f_s)) / A(f_m), n = 6 by the wind-turbine
/// definition (the slices hold k = 1..=n).
pub fn ser(lower: &[f64], upper: &[f64], carrier: f64) -> DiagResult<f64> {
    if lower.len() != upper.len() {
        return Err(DiagError::LengthMismatch {
            what: "SER sidebands",
            expected: lower.len(),
            got: upper.len(),
        });
    }
    if carrier.is_nan() || carrier <= 0.0 {
        return Err(DiagError::ZeroDenominator {
            what: "SER: mesh carrier amplitude",
        });
    }
    Ok((lower.iter().sum::<f64>() + upper.iter().sum::<f64>()) / carrier)
}

/// Welford running mean (and variance) of the per-record variances μ2 — the NA4/NB4 ensemble.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct VarianceEnsemble {
    /// Records M so far.
    pub count: usize,
    /// Mean of μ2 over records 1..M.
    pub mean: f64,
    /// Σ (μ2 − mean)² (Welford's M2), for the spread of μ2 across records.
    pub sum_sq_dev: f64,
}

impl VarianceEnsemble {
    /// Adds one record's variance (Welford update: mean += (v − mean)/M).
    pub fn push(&mut self, variance: f64) {
        self.count += 1;
        let delta = variance - self.mean;
        self.mean += delta / self.count as f64;
        self.sum_sq_dev += delta * (variance - self.mean);
    }
}

/// NA4 (Zakrajsek) over a running ensemble: NA4_M = μ4(r_M) / ((1/M) Σ_{i=1..M} μ2(r_i))².
/// At M = 1 it equals the kurtosis of r. Also used, on envelopes, for NB4.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Na4Ensemble {
    /// The running ensemble of variances.
    pub variances: VarianceEnsemble,
}

impl Na4Ensemble {
    /// Adds record r to the ensemble and returns NA4 of r against the updated ensemble. On error
    /// the ensemble is unchanged.
    pub fn push(&mut self, r: &[f64]) -> DiagResult<f64> {
        let m = central_moments(r, "NA4 record")?;
        if m.m2 <= 0.0 {
            return Err(DiagError::ZeroVariance { what: "NA4 record" });
        }
        self.variances.push(m.m2);
        Ok(m.m4 / (self.variances.mean * self.variances.mean))
    }

    /// Mean variance of the ensemble so far (to freeze as the NA4* baseline), `None` if empty.
    pub fn mean_variance(&self) -> Option<f64> {
        (self.variances.count > 0).then_some(self.variances.mean)
    }
}

/// NA4* = μ4(r) / σ²_baseline², the denominator frozen from a healthy baseline (e.g.
/// [`Na4Ensemble::mean_variance`] at the end of the healthy period).
pub fn na4_frozen(r: &[f64], baseline_variance: f64) -> DiagResult<f64> {
    if !(baseline_variance > 0.0 && baseline_variance.is_finite()) {
        return Err(DiagError::ZeroDenominator {
            what: "NA4*: baseline variance",
        });
    }
    let m = central_moments(r, "NA4* record")?;
    Ok(m.m4 / (baseline_variance * baseline_variance))
}

/// The indicator vector of one TSA record (field names are the spec's, lower case).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct Indicators {
    /// √(mean x²) of the TSA.
    pub rms: f64,
    /// Pearson kurtosis of the TSA.
    pub kurtosis: f64,
    /// max|x|/RMS of the TSA.
    pub crest_factor: f64,
    /// Peak-to-peak / Σ mesh-harmonic amplitudes.
    pub fm0: f64,
    /// Kurtosis of the difference signal.
    pub fm4: f64,
    /// μ6/μ2³ of the difference signal.
    pub m6a: f64,
    /// μ8/μ2⁴ of the difference signal.
    pub m8a: f64,
    /// NA4 of the residual against the running ensemble.
    pub na4: f64,
    /// NA4 form on the envelope, own running ensemble.
    pub nb4: f64,
    /// RMS(d)/RMS(regular).
    pub er: f64,
    /// Mean first-order sideband amplitude of the first mesh harmonic.
    pub si: f64,
    /// First-order sidebands / RMS(x).
    pub slf: f64,
    /// Σ_{k=1..6} sidebands / carrier.
    pub ser: f64,
}

/// The running ensembles carried from record to record (one per shaft, speed and load bin).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct IndicatorEnsembles {
    /// NA4's ensemble of residual variances.
    pub na4: Na4Ensemble,
    /// NB4's ensemble of envelope variances.
    pub nb4: Na4Ensemble,
}

/// Fails with `ZeroVariance` when `y` is at round-off level relative to the TSA `x`
/// (RMS ratio < 1e-9): a purely regular synthetic TSA has no residual to take moments of.
fn check_not_roundoff(y: &[f64], rms_x: f64, what: &'static str) -> DiagResult<()> {
    if rms(y)? <= 1e-9 * rms_x {
        return Err(DiagError::ZeroVariance { what });
    }
    Ok(())
}

/// All indicators of one TSA record of the shaft described by `gear` (sidebands at ±k shaft
/// orders of this shaft; SER uses k = 1..=min(6, Z − 1)). The ensembles are updated only when
/// every indicator could be computed.
pub fn compute_indicators(
    tsa: &[f64],
    gear: &GearOrders,
    ens: &mut IndicatorEnsembles,
) -> DiagResult<Indicators> {
    let sig = separate(tsa, gear)?;
    let spec = AmplitudeSpectrum::from_tsa(tsa, gear.revs_per_block)?;
    let z = gear.teeth as f64;
    let n_h = gear.harmonics_below_nyquist(tsa.len()).max(1);
    let n_sb = 6.min(gear.teeth - 1);
    let report = mesh_sidebands(&spec, z, 1.0, 1, n_sb)?;
    let first = &report.harmonics[0];
    let mesh_sum = (1..=n_h)
        .map(|h| spec.line_amplitude(z * h as f64).map_err(DiagError::from))
        .sum::<DiagResult<f64>>()?;
    let rms_x = rms(tsa)?;
    for (y, what) in [
        (&sig.residual, "residual (round-off only)"),
        (&sig.difference, "difference (round-off only)"),
    ] {
        check_not_roundoff(y, rms_x, what)?;
    }
    check_not_roundoff(&sig.envelope, rms_x, "envelope (round-off only)")?;
    let mut next = *ens;
    let out = Indicators {
        rms: rms_x,
        kurtosis: kurtosis(tsa)?,
        crest_factor: crest_factor(tsa)?,
        fm0: fm0(tsa, mesh_sum)?,
        fm4: fm4(&sig.difference)?,
        m6a: m6a(&sig.difference)?,
        m8a: m8a(&sig.difference)?,
        na4: next.na4.push(&sig.residual)?,
        nb4: next.nb4.push(&sig.envelope)?,
        er: er(&sig.difference, &sig.regular)?,
        si: si(first.lower[0], first.upper[0]),
        slf: slf(first.lower[0], first.upper[0], rms_x)?,
        ser: ser(&first.lower, &first.upper, first.carrier)?,
    };
    *ens = next;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    use std::f64::consts::PI;

    fn sine(n: usize, periods: usize) -> Vec<f64> {
        (0..n)
            .map(|i| (2.0 * PI * periods as f64 * i as f64 / n as f64 + 0.3).sin())
            .collect()
    }

    fn gaussian(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let g = Normal::new(0.0, 1.0).unwrap();
        (0..n).map(|_| g.sample(&mut rng)).collect()
    }

    #[test]
    fn sine_oracles() {
        let x = sine(4096, 7);
        assert!((kurtosis(&x).unwrap() - 1.5).abs() < 1e-12);
        assert!((fm4(&x).unwrap() - 1.5).abs() < 1e-12);
        assert!((m6a(&x).unwrap() - 2.5).abs() < 1e-12);
        assert!((m8a(&x).unwrap() - 4.375).abs() < 1e-12);
        // max|x| of a sampled sine is within cos(π·7/4096)-ish of 1; use exact peak sampling.
        let y: Vec<f64> = (0..4096)
            .map(|i| (2.0 * PI * 8.0 * i as f64 / 4096.0).cos())
            .collect();
        assert!((crest_factor(&y).unwrap() - 2f64.sqrt()).abs() < 1e-12);
        assert!((rms(&y).unwrap() - 0.5f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn square_wave_kurtosis_is_one() {
        let x: Vec<f64> = (0..1000)
            .map(|i| if (i / 50) % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        assert!((kurtosis(&x).unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn gaussian_oracles() {
        // N = 2e6: sd of the kurtosis estimate ≈ √(24/N) ≈ 0.0035, of M6A ≈ √(10170/N)... use
        // ~5σ-wide tolerances (M6A, M8A have heavy sampling tails).
        let x = gaussian(2_000_000, 42);
        let k = kurtosis(&x).unwrap();
        let m6 = m6a(&x).unwrap();
        let m8 = m8a(&x).unwrap();
        assert!((k - 3.0).abs() < 0.02, "kurtosis {k}");
        assert!((m6 - 15.0).abs() < 0.5, "m6a {m6}");
        assert!((m8 - 105.0).abs() < 8.0, "m8a {m8}");
    }

    #[test]
    fn impulse_kurtosis_exact() {
        // One impulse in N zeros: kurtosis = (N² − 3N + 3)/(N − 1) ≈ N − 2.
        for n in [10usize, 100, 1000] {
            let mut x = vec![0.0; n];
            x[3] = 5.0;
            let nf = n as f64;
            let exact = (nf * nf - 3.0 * nf + 3.0) / (nf - 1.0);
            assert!((kurtosis(&x).unwrap() - exact).abs() < 1e-9 * exact);
        }
    }

    #[test]
    fn na4_tends_to_three_and_equals_kurtosis_at_m1() {
        let mut ens = Na4Ensemble::default();
        let r1 = gaussian(4096, 1);
        let first = ens.push(&r1).unwrap();
        assert!((first - kurtosis(&r1).unwrap()).abs() < 1e-12);
        let mut last = 0.0;
        let mut avg = 0.0;
        for s in 2..=200 {
            last = ens.push(&gaussian(4096, s)).unwrap();
            avg += last / 199.0;
        }
        assert_eq!(ens.variances.count, 200);
        assert!((avg - 3.0).abs() < 0.03, "mean NA4 {avg}");
        assert!((last - 3.0).abs() < 0.3, "last NA4 {last}");
        // NA4* with the frozen baseline equals NA4's form with a fixed denominator.
        let base = ens.mean_variance().unwrap();
        let r = gaussian(4096, 999);
        let m = central_moments(&r, "r").unwrap();
        assert!((na4_frozen(&r, base).unwrap() - m.m4 / (base * base)).abs() < 1e-12);
        // A variance step (damage) raises NA4 against the ensemble, kurtosis does not.
        let loud: Vec<f64> = r.iter().map(|v| 2.0 * v).collect();
        assert!(ens.push(&loud).unwrap() > 10.0);
    }

    #[test]
    fn degenerate_inputs_are_errors_not_nan() {
        assert!(matches!(kurtosis(&[]), Err(DiagError::Empty { .. })));
        assert!(matches!(
            kurtosis(&[2.0; 64]),
            Err(DiagError::ZeroVariance { .. })
        ));
        assert!(matches!(
            m8a(&[0.0; 64]),
            Err(DiagError::ZeroVariance { .. })
        ));
        assert!(matches!(
            crest_factor(&[0.0; 8]),
            Err(DiagError::ZeroVariance { .. })
        ));
        assert!(matches!(
            kurtosis(&[1.0, f64::NAN]),
            Err(DiagError::NonFinite { index: 1, .. })
        ));
        assert!(ser(&[1.0], &[1.0], 0.0).is_err());
        assert!(slf(1.0, 1.0, 0.0).is_err());
        assert!(fm0(&[1.0, 2.0], 0.0).is_err());
        assert!(na4_frozen(&[1.0, 2.0], 0.0).is_err());
        let mut ens = Na4Ensemble::default();
        assert!(ens.push(&[3.0; 10]).is_err());
        assert_eq!(
            ens.variances.count, 0,
            "a rejected record leaves the ensemble unchanged"
        );
    }

    /// Carrier at Z with ±1, ±2 sidebands, plus a shaft order and noise, in a one-rev TSA.
    fn gear_tsa(n: usize, z: usize, a: [f64; 5], noise: &[f64]) -> Vec<f64> {
        let zf = z as f64;
        (0..n)
            .map(|j| {
                let th = 2.0 * PI * j as f64 / n as f64;
                a[0] * (zf * th).cos()
                    + a[1] * ((zf - 1.0) * th + 0.2).cos()
                    + a[2] * ((zf + 1.0) * th + 1.1).cos()
                    + a[3] * ((zf - 2.0) * th - 0.4).cos()
                    + a[4] * ((zf + 2.0) * th + 2.0).cos()
                    + 0.4 * (th + 0.5).cos()
                    + noise[j]
            })
            .collect()
    }

    /// Sideband indicators against hand values, for a pinion (Z = 32) and a wheel (Z = 80) TSA.
    #[test]
    fn sideband_indicators_match_hand_computation_both_shafts() {
        for (z, seed) in [(32usize, 7u64), (80, 8)] {
            let n = 4096;
            let amps = [1.0, 0.12, 0.08, 0.05, 0.03];
            let noise: Vec<f64> = gaussian(n, seed).iter().map(|v| 0.003 * v).collect();
            let x = gear_tsa(n, z, amps, &noise);
            let gear = GearOrders {
                teeth: z,
                shaft_harmonics: 3,
                mesh_harmonics: None,
                revs_per_block: 1,
            };
            let mut ens = IndicatorEnsembles::default();
            let ind = compute_indicators(&x, &gear, &mut ens).unwrap();
            // RMS by hand: Σ A²/2 over the tones (incl. the 0.4 shaft order) plus the noise variance.
            let rms_x =
                ((amps.iter().map(|a| a * a).sum::<f64>() + 0.16) / 2.0 + 0.003f64.powi(2)).sqrt();
            let si_hand = (0.12 + 0.08) / 2.0;
            let slf_hand = (0.12 + 0.08) / rms_x;
            let ser_hand = (0.12 + 0.08 + 0.05 + 0.03) / 1.0;
            // Noise moves each line by ~0.003·√(2/N) ≈ 7e-5: within 1 % of the smallest (0.03).
            assert!(
                (ind.si - si_hand).abs() < 0.01 * si_hand,
                "z {z}: si {} vs {si_hand}",
                ind.si
            );
            assert!((ind.slf - slf_hand).abs() < 0.01 * slf_hand, "z {z}: slf");
            // SER sums 12 lines; 8 are noise-only (~1e-4 each).
            assert!(
                (ind.ser - ser_hand).abs() < 0.02 * ser_hand,
                "z {z}: ser {} vs {ser_hand}",
                ind.ser
            );
            // Each line recovered to 1 %.
            let spec = AmplitudeSpectrum::from_tsa(&x, 1).unwrap();
            let r = mesh_sidebands(&spec, z as f64, 1.0, 1, 2).unwrap();
            let h = &r.harmonics[0];
            for (got, want) in [
                (h.carrier, 1.0),
                (h.lower[0], 0.12),
                (h.upper[0], 0.08),
                (h.lower[1], 0.05),
                (h.upper[1], 0.03),
            ] {
                assert!((got - want).abs() < 0.01 * want, "z {z}: {got} vs {want}");
            }
            // With the ±1 sidebands in the residual, NA4 at M = 1 is the kurtosis of the residual.
            let sig = separate(&x, &gear).unwrap();
            assert!((ind.na4 - kurtosis(&sig.residual).unwrap()).abs() < 1e-9);
            // The difference signal is the noise (plus ±2 sidebands): FM4 of the difference.
            assert!((ind.fm4 - fm4(&sig.difference).unwrap()).abs() < 1e-12);
            // FM0: peak-to-peak / carrier (only the first harmonic has energy, others ~noise).
            assert!(ind.fm0 > 0.0 && ind.er > 0.0 && ind.nb4 > 0.0);
            // Serialises with the spec's field names.
            let json = serde_json::to_string(&ind).unwrap();
            for f in [
                "rms",
                "kurtosis",
                "crest_factor",
                "fm0",
                "fm4",
                "m6a",
                "m8a",
                "na4",
                "nb4",
                "er",
                "si",
                "slf",
                "ser",
            ] {
                assert!(json.contains(&format!("\"{f}\":")), "{f}");
            }
        }
    }

    #[test]
    fn purely_regular_tsa_is_reported_not_garbage() {
        let n = 1024;
        let x: Vec<f64> = (0..n)
            .map(|j| (2.0 * PI * 20.0 * j as f64 / n as f64).cos())
            .collect();
        let gear = GearOrders {
            teeth: 20,
            shaft_harmonics: 2,
            mesh_harmonics: None,
            revs_per_block: 1,
        };
        let mut ens = IndicatorEnsembles::default();
        assert!(matches!(
            compute_indicators(&x, &gear, &mut ens),
            Err(DiagError::ZeroVariance { .. })
        ));
        assert_eq!(ens, IndicatorEnsembles::default());
    }
}
