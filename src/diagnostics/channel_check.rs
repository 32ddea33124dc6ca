//! A channel that cannot carry vibration, named as such before any analysis: all zeros (a
//! disconnected or never-written channel), flat (a stuck sensor or ADC: at most
//! [`FLAT_MAX_LEVELS`] distinct values), or clipped (the ADC's range exceeded: a share of the
//! samples pinned at the record's extreme value, many times more than at the level next to it).
//!
//! Without this check such a channel reaches the speed search and fails there with an error
//! about a spectral peak or a zero variance that names no sensor, or, worse, a clipped channel
//! yields indicators of the clipping rather than of the gears.

pub use super::error::ChannelFault;
use super::error::{DiagError, DiagResult};

/// A flat channel takes at most this many distinct values (a stuck ADC toggling one bit).
pub const FLAT_MAX_LEVELS: usize = 3;

/// A channel is clipped when at least this share of its samples sits at exactly its maximum
/// (or its minimum)…
pub const CLIP_MIN_SHARE: f64 = 0.001;

/// …and that extreme holds at least this many times the samples of the nearest level inside
/// it. An unclipped signal's extreme is reached by few samples, about as many as the level next
/// to it (a quantised sine, densest at its peaks, has a ratio near 1.4); clipping piles every
/// sample beyond the range onto one level.
pub const CLIP_MIN_RATIO: f64 = 4.0;

/// Checks one vibration channel (module docs); `name` goes into the error.
pub fn check_channel(name: &str, x: &[f64]) -> DiagResult<()> {
    let fault = |fault, detail: String| {
        Err(DiagError::DegenerateChannel {
            channel: name.to_string(),
            fault,
            detail,
        })
    };
    if x.is_empty() {
        return Err(DiagError::Empty { what: "channel" });
    }
    if x.iter().all(|v| *v == 0.0) {
        return fault(ChannelFault::Zero, format!("all {} samples are 0", x.len()));
    }
    let mut levels: Vec<f64> = Vec::with_capacity(FLAT_MAX_LEVELS + 1);
    for v in x {
        if !levels.contains(v) {
            levels.push(*v);
            if levels.len() > FLAT_MAX_LEVELS {
                break;
            }
        }
    }
    if levels.len() <= FLAT_MAX_LEVELS {
        levels.sort_by(f64::total_cmp);
        return fault(
            ChannelFault::Flat,
            format!("its {} samples take only the values {levels:?}", x.len()),
        );
    }
    let clipped = [Extreme::Max, Extreme::Min]
        .into_iter()
        .map(|e| (e, pile_at_extreme(x, e)))
        .find(|(_, p)| {
            p.at as f64 >= CLIP_MIN_SHARE * x.len() as f64
                && p.at as f64 >= CLIP_MIN_RATIO * p.next as f64
        });
    if let Some((e, p)) = clipped {
        return fault(
            ChannelFault::Clipped,
            format!(
                "{} of {} samples ({:.2} %) sit at its {} {}, {} at the next level {}",
                p.at,
                x.len(),
                100.0 * p.at as f64 / x.len() as f64,
                e.name(),
                p.level,
                p.next,
                p.next_level
            ),
        );
    }
    Ok(())
}

/// Which end of the range.
#[derive(Debug, Clone, Copy)]
enum Extreme {
    Max,
    Min,
}

impl Extreme {
    fn name(self) -> &'static str {
        match self {
            Extreme::Max => "maximum",
            Extreme::Min => "minimum",
        }
    }

    /// `v` mapped so that this extreme is the largest value.
    fn oriented(self, v: f64) -> f64 {
        match self {
            Extreme::Max => v,
            Extreme::Min => -v,
        }
    }
}

/// The samples at an extreme and at the nearest level inside it.
struct Pile {
    level: f64,
    at: usize,
    next_level: f64,
    next: usize,
}

fn pile_at_extreme(x: &[f64], e: Extreme) -> Pile {
    let (mut top, mut at) = (f64::NEG_INFINITY, 0);
    let (mut second, mut next) = (f64::NEG_INFINITY, 0);
    for v in x.iter().map(|v| e.oriented(*v)) {
        if v > top {
            (second, next) = (top, at);
            (top, at) = (v, 1);
        } else if v == top {
            at += 1;
        } else if v > second {
            (second, next) = (v, 1);
        } else if v == second {
            next += 1;
        }
    }
    Pile {
        level: e.oriented(top),
        at,
        next_level: e.oriented(second),
        next,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(n: usize, a: f64) -> Vec<f64> {
        // A sine quantised to 2^-12, as an ADC gives it.
        (0..n)
            .map(|i| (a * (0.0137 * i as f64).sin() * 4096.0).round() / 4096.0)
            .collect()
    }

    fn fault_of(x: &[f64]) -> Option<ChannelFault> {
        match check_channel("a1", x) {
            Ok(()) => None,
            Err(DiagError::DegenerateChannel { fault, channel, .. }) => {
                assert_eq!(channel, "a1");
                Some(fault)
            }
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn a_clean_quantised_sine_passes() {
        assert_eq!(fault_of(&sine(50_000, 1.0)), None);
    }

    #[test]
    fn zeros_constants_and_a_toggling_bit_are_named() {
        assert_eq!(fault_of(&vec![0.0; 1000]), Some(ChannelFault::Zero));
        assert_eq!(fault_of(&vec![2.5; 1000]), Some(ChannelFault::Flat));
        let toggling: Vec<f64> = (0..1000).map(|i| 0.1 + 0.001 * (i % 2) as f64).collect();
        assert_eq!(fault_of(&toggling), Some(ChannelFault::Flat));
        let e = check_channel("input_accel", &[0.0; 10]).unwrap_err();
        assert!(e.to_string().contains("input_accel"), "{e}");
        assert!(e.to_string().contains("all zeros"), "{e}");
    }

    #[test]
    fn a_sine_beyond_the_adc_range_is_clipped() {
        // Amplitude 1.5 through a ±1 range: a third of every period pinned.
        let clipped: Vec<f64> = sine(50_000, 1.5)
            .iter()
            .map(|v| v.clamp(-1.0, 1.0))
            .collect();
        assert_eq!(fault_of(&clipped), Some(ChannelFault::Clipped));
        // A clean sine that reaches full scale at every peak is not clipped: its quantised
        // peak level holds about 1.4 times the samples of the level below.
        assert_eq!(fault_of(&sine(50_000, 1.0)), None);
        // One-sided clipping is found too.
        let one_sided: Vec<f64> = sine(50_000, 1.5).iter().map(|v| v.min(1.2)).collect();
        assert_eq!(fault_of(&one_sided), Some(ChannelFault::Clipped));
    }
}
