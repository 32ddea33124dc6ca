//! Where a node's time goes, stage by stage: per-thread accumulators that the pipeline's
//! stages add their wall time to, read by `geartwin bench --twin` on one thread. Reading the
//! clock twice per stage costs tens of nanoseconds against stages of tens of microseconds, so
//! the accounting is always on; nothing allocates.

use std::cell::Cell;
use std::time::Instant;

/// A stage of the node's work on one asset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Frame payload → message (JSON or protobuf).
    Decode,
    /// Content, tach and stream checks of a decoded frame.
    Validate,
    /// The healthy twin's prediction of the frame.
    Twin,
    /// Window: shaft speed from the tach (or the spectrum).
    Speed,
    /// Window: order tracking and time-synchronous averages of both shafts.
    Tsa,
    /// Window: condition indicators and residual moments of the averages.
    Indicators,
    /// Window: spectrum, sideband families and broadband level.
    Sidebands,
    /// Window: Poincaré sections, clusters, correlation dimension and the 0-1 test.
    Poincare,
    /// Window: the surrogate-data test (only where the 0-1 test allows chaos).
    Surrogates,
    /// Window: the signature-bank lookup and severity estimate.
    BankMatch,
    /// Window: the spectra and sections drawn by the board (`AssetView`).
    View,
}

impl Stage {
    /// Every stage, in pipeline order.
    pub const ALL: [Stage; 11] = [
        Stage::Decode,
        Stage::Validate,
        Stage::Twin,
        Stage::Speed,
        Stage::Tsa,
        Stage::Indicators,
        Stage::Sidebands,
        Stage::Poincare,
        Stage::Surrogates,
        Stage::BankMatch,
        Stage::View,
    ];

    /// The stages of every frame.
    pub const FRAME: [Stage; 3] = [Stage::Decode, Stage::Validate, Stage::Twin];

    /// The stages of a diagnosed window.
    pub const WINDOW: [Stage; 8] = [
        Stage::Speed,
        Stage::Tsa,
        Stage::Indicators,
        Stage::Sidebands,
        Stage::Poincare,
        Stage::Surrogates,
        Stage::BankMatch,
        Stage::View,
    ];

    /// Its name in reports (a JSON key).
    pub fn name(self) -> &'static str {
        match self {
            Stage::Decode => "decode",
            Stage::Validate => "validation",
            Stage::Twin => "twin_prediction",
            Stage::Speed => "speed",
            Stage::Tsa => "tsa",
            Stage::Indicators => "indicators",
            Stage::Sidebands => "sidebands",
            Stage::Poincare => "poincare",
            Stage::Surrogates => "surrogates",
            Stage::BankMatch => "bank_match",
            Stage::View => "view",
        }
    }
}

thread_local! {
    static SPENT_S: Cell<[f64; Stage::ALL.len()]> = const { Cell::new([0.0; Stage::ALL.len()]) };
}

/// Runs `f`, adding its wall time to `stage` on this thread.
#[inline]
pub fn timed<R>(stage: Stage, f: impl FnOnce() -> R) -> R {
    let start = Instant::now();
    let r = f();
    let dt = start.elapsed().as_secs_f64();
    SPENT_S.with(|s| {
        let mut v = s.get();
        v[stage as usize] += dt;
        s.set(v);
    });
    r
}

/// The seconds spent in each stage on this thread since the last call (in [`Stage::ALL`]
/// order), and starts again from zero.
pub fn take() -> [f64; Stage::ALL.len()] {
    SPENT_S.with(|s| s.replace([0.0; Stage::ALL.len()]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_goes_to_its_stage_and_take_starts_again() {
        let _ = take();
        timed(Stage::Tsa, || {
            std::thread::sleep(std::time::Duration::from_millis(5))
        });
        let spent = take();
        assert!(spent[Stage::Tsa as usize] >= 0.005);
        assert_eq!(spent.iter().filter(|s| **s > 0.0).count(), 1);
        assert_eq!(take(), [0.0; Stage::ALL.len()]);
        assert_eq!(Stage::ALL.map(|s| s as usize), std::array::from_fn(|i| i));
        assert_eq!([&Stage::FRAME[..], &Stage::WINDOW[..]].concat(), Stage::ALL);
    }
}
