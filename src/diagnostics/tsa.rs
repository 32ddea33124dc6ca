//! Time-synchronous average (spec "Front end" step 3).
//!
//! TSA(j) = (1/N) Σ_{k=0}^{N−1} x_θ(k·S + j), j = 0..S−1, over N whole blocks of S angle-domain
//! samples (one block = one revolution, or an integer number of contiguous revolutions). It is a
//! comb filter: components synchronous with the block pass unchanged; asynchronous components are
//! attenuated, incoherent noise by 1/√N in amplitude — attenuated, not removed.

use super::error::{check_finite, DiagError, DiagResult};
use super::order::AngleSignal;
use serde::{Deserialize, Serialize};

/// A time-synchronous average.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tsa {
    /// The averaged block (`samples_per_block` samples).
    pub signal: Vec<f64>,
    /// Number of blocks averaged (N).
    pub n_averages: usize,
    /// Revolutions per block (1 for a per-revolution TSA).
    pub revs_per_block: usize,
}

/// Averages the first `n_blocks` (all if `None`) whole blocks of `samples_per_block` samples of
/// `data`; a trailing partial block is ignored.
pub fn time_synchronous_average(
    data: &[f64],
    samples_per_block: usize,
    n_blocks: Option<usize>,
) -> DiagResult<Vec<f64>> {
    check_finite(data, "angle-domain signal")?;
    if samples_per_block == 0 {
        return Err(DiagError::InvalidParameter {
            name: "samples_per_block",
            reason: "must be > 0".into(),
        });
    }
    let available = data.len() / samples_per_block;
    let n = n_blocks.unwrap_or(available);
    if n == 0 || n > available {
        return Err(DiagError::TooShort {
            what: "angle-domain signal (whole blocks)",
            need: n.max(1) * samples_per_block,
            got: data.len(),
        });
    }
    let mut acc = vec![0.0; samples_per_block];
    for block in data.chunks_exact(samples_per_block).take(n) {
        acc.iter_mut().zip(block).for_each(|(a, v)| *a += v);
    }
    let inv = 1.0 / n as f64;
    acc.iter_mut().for_each(|a| *a *= inv);
    Ok(acc)
}

/// Per-revolution TSA of an order-tracked signal over its first `n_revs` revolutions (all if
/// `None`). Revolutions need not be contiguous for a one-revolution block.
pub fn tsa_of(angle: &AngleSignal, n_revs: Option<usize>) -> DiagResult<Tsa> {
    let signal = time_synchronous_average(&angle.data, angle.samples_per_rev, n_revs)?;
    let n_averages = n_revs.unwrap_or(angle.n_revs());
    Ok(Tsa {
        signal,
        n_averages,
        revs_per_block: 1,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn averages_blocks_and_checks_length() {
        let d = [1.0, 2.0, 3.0, 3.0, 4.0, 5.0, 9.0];
        assert_eq!(
            time_synchronous_average(&d, 3, None).unwrap(),
            vec![2.0, 3.0, 4.0]
        );
        assert_eq!(
            time_synchronous_average(&d, 3, Some(1)).unwrap(),
            vec![1.0, 2.0, 3.0]
        );
        assert!(time_synchronous_average(&d, 3, Some(3)).is_err());
        assert!(time_synchronous_average(&d, 0, None).is_err());
        assert!(time_synchronous_average(&[], 3, None).is_err());
    }
}
