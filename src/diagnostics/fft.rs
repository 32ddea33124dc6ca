//! Thin wrappers over `rustfft` (unnormalised forward DFT X_k = Σ x_n e^{−2πikn/N}; the inverse
//! here divides by N so that `inverse(forward(x)) = x`).

use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

/// Complex spectrum of a real signal (length N, all bins).
pub(crate) fn forward_real(x: &[f64]) -> Vec<Complex<f64>> {
    let mut buf: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v, 0.0)).collect();
    forward_in_place(&mut buf);
    buf
}

/// Forward DFT in place.
pub(crate) fn forward_in_place(buf: &mut [Complex<f64>]) {
    if buf.is_empty() {
        return;
    }
    FftPlanner::new().plan_fft_forward(buf.len()).process(buf);
}

/// Inverse DFT (÷N) in place.
pub(crate) fn inverse_in_place(buf: &mut [Complex<f64>]) {
    if buf.is_empty() {
        return;
    }
    FftPlanner::new().plan_fft_inverse(buf.len()).process(buf);
    let inv = 1.0 / buf.len() as f64;
    buf.iter_mut().for_each(|c| *c *= inv);
}

/// Real part of the inverse DFT of a (Hermitian) spectrum; consumes the buffer.
pub(crate) fn inverse_real(mut spec: Vec<Complex<f64>>) -> Vec<f64> {
    inverse_in_place(&mut spec);
    spec.into_iter().map(|c| c.re).collect()
}
