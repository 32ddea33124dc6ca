//! Gottwald–Melbourne 0-1 test for chaos, correlation method.
//!
//! For an observable `φ(j)`, `j = 1…N` (e.g. one coordinate sampled on a Poincaré
//! section) and a frequency `c ∈ (0, π)`, the translation variables
//!
//! ```text
//! p_c(n) = Σ_{j=1}^{n} φ(j) cos(j c),   q_c(n) = Σ_{j=1}^{n} φ(j) sin(j c)
//! ```
//!
//! are bounded for regular dynamics and behave like a Brownian motion for chaotic
//! dynamics. Their mean-square displacement
//!
//! ```text
//! M_c(n) = 1/(N−n) Σ_{j=1}^{N−n} [p_c(j+n) − p_c(j)]² + [q_c(j+n) − q_c(j)]²,
//! ```
//!
//! after removal of the oscillatory term `V_osc(c, n) = (E φ)² (1 − cos n c)/(1 − cos c)`,
//! `D_c(n) = M_c(n) − V_osc(c, n)`, grows linearly in `n` for chaos and stays bounded
//! otherwise. `K_c = corr(n, D_c(n))` over `n = 1…n_cut` (`n_cut = N/10`) and
//! `K = median_c K_c`, which is ≈ 1 for chaotic and ≈ 0 for regular dynamics.
//!
//! References: G. A. Gottwald, I. Melbourne, "A new test for chaos in deterministic
//! systems", Proc. R. Soc. Lond. A 460 (2004) 603–611; G. A. Gottwald, I. Melbourne,
//! "On the implementation of the 0-1 test for chaos", SIAM J. Appl. Dyn. Syst. 8
//! (2009) 129–145 (correlation method, `c ∈ (π/5, 4π/5)`, 100 values, median).

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftDirection};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::sync::Arc;
use thiserror::Error;

use super::fft::complex_plan;

/// Smallest accepted input length; below it `n_cut = N/10` gives too few
/// displacement values for a meaningful correlation coefficient.
pub const MIN_SAMPLES: usize = 100;

/// Errors reported by the 0-1 test.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ZeroOneError {
    /// Fewer samples than [`MIN_SAMPLES`] (or than needed for `n_cut ≥ 2`).
    #[error("0-1 test needs at least {min} samples, got {len}")]
    TooShort {
        /// Number of samples supplied.
        len: usize,
        /// Required minimum.
        min: usize,
    },
    /// A sample is NaN or infinite.
    #[error("sample {index} is not finite")]
    NonFinite {
        /// Index of the offending sample.
        index: usize,
    },
    /// The options are inconsistent (empty `c` range, zero count, bad `n_cut` fraction).
    #[error("invalid 0-1 test options: {0}")]
    InvalidOptions(&'static str),
}

/// Settings of the 0-1 test; [`Default`] gives the values recommended by
/// Gottwald & Melbourne (2009).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ZeroOneOptions {
    /// Number of frequencies `c` (default 100).
    pub n_c: usize,
    /// Lower end of the `c` interval (default π/5, avoids the resonance at c = 0).
    pub c_min: f64,
    /// Upper end of the `c` interval (default 4π/5, avoids the resonance at c = π).
    pub c_max: f64,
    /// `n_cut = floor(fraction · N)` (default 0.1; needs `n_cut ≪ N`).
    pub n_cut_fraction: f64,
}

impl Default for ZeroOneOptions {
    fn default() -> Self {
        Self {
            n_c: 100,
            c_min: PI / 5.0,
            c_max: 4.0 * PI / 5.0,
            n_cut_fraction: 0.1,
        }
    }
}

/// Outcome of [`zero_one_test_with`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ZeroOneResult {
    /// `K = median_c K_c` (≈ 1 chaotic, ≈ 0 regular).
    pub k: f64,
    /// The frequencies `c` used.
    pub c_values: Vec<f64>,
    /// `K_c` for each entry of `c_values`.
    pub k_c: Vec<f64>,
}

/// 0-1 test with the default options; returns `K` only (Gottwald & Melbourne 2009).
pub fn zero_one_test(samples: &[f64]) -> Result<f64, ZeroOneError> {
    zero_one_test_with(samples, &ZeroOneOptions::default()).map(|r| r.k)
}

/// 0-1 test, correlation method (Gottwald & Melbourne 2009, section 3):
/// `K = median_c corr(n, D_c(n))`, `n = 1…n_cut`.
///
/// The frequencies are the deterministic Weyl (golden-ratio) sequence
/// `c_i = c_min + (c_max − c_min)·frac(1/2 + i·(√5−1)/2)`, which covers the interval
/// evenly without an RNG, so results are reproducible across platforms and crate
/// versions. A constant input is regular by definition and gives `K = 0` (there
/// `D_c ≡ 0` up to rounding and the correlation would be meaningless).
/// Cost `O(n_c · N log N)` (the mean-square displacements by FFT autocorrelation).
pub fn zero_one_test_with(
    samples: &[f64],
    opts: &ZeroOneOptions,
) -> Result<ZeroOneResult, ZeroOneError> {
    validate(samples, opts)?;
    let n_cut = n_cut(samples.len(), opts)?;
    let c_values = frequencies(opts);
    if is_constant(samples) {
        return Ok(ZeroOneResult {
            k: 0.0,
            k_c: vec![0.0; c_values.len()],
            c_values,
        });
    }
    let mut work = Workspace::new(samples.len(), n_cut);
    let k_c: Vec<f64> = c_values.iter().map(|&c| work.k_c(samples, c)).collect();
    Ok(ZeroOneResult {
        k: median(&k_c),
        c_values,
        k_c,
    })
}

fn validate(samples: &[f64], opts: &ZeroOneOptions) -> Result<(), ZeroOneError> {
    if opts.n_c == 0 {
        return Err(ZeroOneError::InvalidOptions("n_c must be positive"));
    }
    let c_ok = opts.c_min > 0.0 && opts.c_max < PI && opts.c_min < opts.c_max;
    if !c_ok {
        return Err(ZeroOneError::InvalidOptions("need 0 < c_min < c_max < π"));
    }
    if !(opts.n_cut_fraction > 0.0 && opts.n_cut_fraction < 1.0) {
        return Err(ZeroOneError::InvalidOptions(
            "n_cut_fraction must lie in (0, 1)",
        ));
    }
    if samples.len() < MIN_SAMPLES {
        return Err(ZeroOneError::TooShort {
            len: samples.len(),
            min: MIN_SAMPLES,
        });
    }
    match samples.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(ZeroOneError::NonFinite { index }),
        None => Ok(()),
    }
}

fn n_cut(len: usize, opts: &ZeroOneOptions) -> Result<usize, ZeroOneError> {
    let n_cut = (opts.n_cut_fraction * len as f64).floor() as usize;
    if n_cut < 2 {
        // A correlation coefficient needs at least two displacement values.
        let min = (2.0 / opts.n_cut_fraction).ceil() as usize;
        return Err(ZeroOneError::TooShort { len, min });
    }
    Ok(n_cut)
}

fn frequencies(opts: &ZeroOneOptions) -> Vec<f64> {
    let golden = (5f64.sqrt() - 1.0) / 2.0;
    (0..opts.n_c)
        .map(|i| {
            let u = (0.5 + i as f64 * golden).fract();
            opts.c_min + (opts.c_max - opts.c_min) * u
        })
        .collect()
}

fn is_constant(samples: &[f64]) -> bool {
    let first = samples[0];
    let scale = first.abs().max(f64::MIN_POSITIVE);
    samples.iter().all(|&v| (v - first).abs() <= 1e-12 * scale)
}

/// Buffers reused across all frequencies `c` (no allocation per `c`).
struct Workspace {
    /// z(n) = p_c(n) + i q_c(n), zero-padded to the FFT length.
    z: Vec<Complex<f64>>,
    /// Prefix sums of |z|²: `energy[k] = Σ_{j<k} |z_j|²`.
    energy: Vec<f64>,
    d: Vec<f64>,
    forward: Arc<dyn Fft<f64>>,
    inverse: Arc<dyn Fft<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl Workspace {
    fn new(len: usize, n_cut: usize) -> Self {
        // Lags up to n_cut without wrap-around: at least len + n_cut points.
        let fft_len = super::fft::five_smooth_at_least(len + n_cut);
        let forward = complex_plan(fft_len, FftDirection::Forward);
        let inverse = complex_plan(fft_len, FftDirection::Inverse);
        let scratch_len = forward
            .get_inplace_scratch_len()
            .max(inverse.get_inplace_scratch_len());
        Self {
            z: vec![Complex::new(0.0, 0.0); fft_len],
            energy: vec![0.0; len + 1],
            d: vec![0.0; n_cut],
            forward,
            inverse,
            scratch: vec![Complex::new(0.0, 0.0); scratch_len],
        }
    }

    /// `K_c = corr(n, D_c(n))` for one frequency.
    fn k_c(&mut self, phi: &[f64], c: f64) -> f64 {
        self.translation_variables(phi, c);
        self.modified_msd(phi, c);
        correlation_with_index(&self.d)
    }

    /// `p_c(n)`, `q_c(n)` for `n = 1…N` (stored at index `n − 1`), and the prefix sums of
    /// their squared modulus. cos(jc), sin(jc) by rotation, re-anchored on the exact values
    /// every [`ROTATION_ANCHOR`] terms (the displacements then agree with the direct sums to
    /// 10⁻⁹ of their largest value, tested).
    fn translation_variables(&mut self, phi: &[f64], c: f64) {
        let step = Complex::from_polar(1.0, c);
        let mut z = Complex::new(0.0, 0.0);
        let mut turn = step;
        self.energy[0] = 0.0;
        for (j, &v) in phi.iter().enumerate() {
            if j % ROTATION_ANCHOR == 0 {
                let (s, co) = ((j + 1) as f64 * c).sin_cos();
                turn = Complex::new(co, s);
            }
            z += turn * v;
            self.z[j] = z;
            self.energy[j + 1] = self.energy[j] + z.norm_sqr();
            turn *= step;
        }
        for v in &mut self.z[phi.len()..] {
            *v = Complex::new(0.0, 0.0);
        }
    }

    /// `D_c(n) = M_c(n) − V_osc(c, n)` for `n = 1…n_cut` (stored at `n − 1`), with
    /// Σ_j |z_{j+n} − z_j|² = Σ_{j≥n} |z_j|² + Σ_{j<N−n} |z_j|² − 2 Re R(n) and the
    /// autocorrelation R(n) = Σ_j z_{j+n} z̄_j by FFT: O(N log N) per c instead of O(N n_cut).
    fn modified_msd(&mut self, phi: &[f64], c: f64) {
        let len = phi.len();
        let mean = phi.iter().sum::<f64>() / len as f64;
        let osc_scale = mean * mean / (1.0 - c.cos());
        self.forward
            .process_with_scratch(&mut self.z, &mut self.scratch);
        for v in &mut self.z {
            *v = Complex::new(v.norm_sqr(), 0.0);
        }
        self.inverse
            .process_with_scratch(&mut self.z, &mut self.scratch);
        let scale = 1.0 / self.z.len() as f64;
        let total = self.energy[len];
        for (idx, d) in self.d.iter_mut().enumerate() {
            let n = idx + 1;
            let m = len - n;
            // R(n) = Σ_j z_{j+n} z̄_j is bin n of IFFT(|Z|²)… conjugated: the transform gives
            // Σ_j z̄_{j+n} z_j at lag −n, whose real part is the same.
            let cross = self.z[n].re * scale;
            let sum = (total - self.energy[n]) + self.energy[m] - 2.0 * cross;
            let v_osc = osc_scale * (1.0 - (n as f64 * c).cos());
            *d = sum / m as f64 - v_osc;
        }
    }

    /// The MSD by its definition, O(N n_cut): the reference of the tests.
    #[cfg(test)]
    fn modified_msd_direct(&self, phi: &[f64], c: f64) -> Vec<f64> {
        let len = phi.len();
        let mean = phi.iter().sum::<f64>() / len as f64;
        let osc_scale = mean * mean / (1.0 - c.cos());
        (1..=self.d.len())
            .map(|n| {
                let m = len - n;
                let sum: f64 = (0..m).map(|j| (self.z[j + n] - self.z[j]).norm_sqr()).sum();
                sum / m as f64 - osc_scale * (1.0 - (n as f64 * c).cos())
            })
            .collect()
    }
}

/// Terms of the rotation recurrence between exact values of cos(jc), sin(jc).
const ROTATION_ANCHOR: usize = 64;

/// Pearson correlation of `values[i]` with `ξ = i + 1`; 0 when `values` is
/// constant (no growth at all is regular behaviour).
fn correlation_with_index(values: &[f64]) -> f64 {
    let n = values.len() as f64;
    let mean_x = (n + 1.0) / 2.0;
    let mean_y = values.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (i, &y) in values.iter().enumerate() {
        let dx = (i + 1) as f64 - mean_x;
        let dy = y - mean_y;
        sxy += dx * dy;
        sxx += dx * dx;
        syy += dy * dy;
    }
    if syy > 0.0 {
        sxy / (sxx * syy).sqrt()
    } else {
        0.0
    }
}

use super::stats::median;

#[cfg(test)]
mod tests {

    /// The FFT autocorrelation gives the mean-square displacements of the definition to
    /// round-off, for a chaotic, a periodic and a biased series.
    #[test]
    fn msd_by_fft_equals_the_definition() {
        let chaotic = logistic(4.0, 0.3, 1_000, 2_000);
        let periodic: Vec<f64> = (0..1_500).map(|j| (0.3 * j as f64).sin() + 2.0).collect();
        for phi in [&chaotic, &periodic] {
            let n_cut = phi.len() / 10;
            let mut w = Workspace::new(phi.len(), n_cut);
            for c in [0.7, 1.3, 2.2] {
                w.translation_variables(phi, c);
                let direct = w.modified_msd_direct(phi, c);
                w.modified_msd(phi, c);
                let scale = direct.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                for (a, b) in w.d.iter().zip(&direct) {
                    assert!((a - b).abs() <= 1e-9 * scale, "{a} vs {b}");
                }
            }
        }
    }
    use super::*;

    fn logistic(r: f64, x0: f64, transient: usize, n: usize) -> Vec<f64> {
        let mut x = x0;
        for _ in 0..transient {
            x = r * x * (1.0 - x);
        }
        (0..n)
            .map(|_| {
                x = r * x * (1.0 - x);
                x
            })
            .collect()
    }

    #[test]
    fn logistic_r4_is_chaotic() {
        let k = zero_one_test(&logistic(4.0, 0.3, 1_000, 2_000)).expect("valid input");
        println!("logistic r=4: K = {k:.4}");
        assert!(k > 0.9, "K = {k}");
    }

    #[test]
    fn periodic_sequences_are_regular() {
        let n = 2_000;
        let period1 = vec![0.7; n];
        let period2: Vec<f64> = (0..n).map(|j| if j % 2 == 0 { 0.2 } else { 0.9 }).collect();
        let period3: Vec<f64> = (0..n).map(|j| [0.1, 0.5, 0.95][j % 3]).collect();
        // Period-3 window of the logistic map (r = 3.83).
        let logistic3 = logistic(3.83, 0.3, 10_000, n);
        for (name, s) in [
            ("period 1", period1),
            ("period 2", period2),
            ("period 3", period3),
            ("logistic r=3.83", logistic3),
        ] {
            let k = zero_one_test(&s).expect("valid input");
            println!("{name}: K = {k:.4}");
            assert!(k.abs() < 0.1, "{name}: K = {k}");
        }
    }

    #[test]
    fn quasi_periodic_sequence_is_regular() {
        let s: Vec<f64> = (0..5_000)
            .map(|j| {
                let j = j as f64;
                (2.0 * PI * 2f64.sqrt() * j).cos() + (2.0 * PI * 3f64.sqrt() * j).cos()
            })
            .collect();
        let k = zero_one_test(&s).expect("valid input");
        println!("quasi-periodic: K = {k:.4}");
        assert!(k.abs() < 0.1, "K = {k}");
    }

    #[test]
    fn returns_k_c_list_and_is_deterministic() {
        let s = logistic(4.0, 0.3, 1_000, 1_000);
        let a = zero_one_test_with(&s, &ZeroOneOptions::default()).expect("valid");
        let b = zero_one_test_with(&s, &ZeroOneOptions::default()).expect("valid");
        assert_eq!(a, b);
        assert_eq!(a.k_c.len(), 100);
        assert!(a
            .c_values
            .iter()
            .all(|&c| c > PI / 5.0 && c < 4.0 * PI / 5.0));
    }

    #[test]
    fn invalid_inputs_are_errors() {
        assert_eq!(
            zero_one_test(&[0.5; 10]),
            Err(ZeroOneError::TooShort {
                len: 10,
                min: MIN_SAMPLES
            })
        );
        let mut s = vec![0.5; 200];
        s[17] = f64::NAN;
        assert_eq!(
            zero_one_test(&s),
            Err(ZeroOneError::NonFinite { index: 17 })
        );
        let opts = ZeroOneOptions {
            c_min: 2.0,
            c_max: 1.0,
            ..ZeroOneOptions::default()
        };
        assert!(matches!(
            zero_one_test_with(&[0.5; 200], &opts),
            Err(ZeroOneError::InvalidOptions(_))
        ));
    }
}
