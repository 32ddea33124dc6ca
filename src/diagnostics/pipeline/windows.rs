//! Step 6: a record cut into windows, each analysed on its own as baselines learn, and the
//! health assessment of the record against a [`BaselineSet`].

use super::{speed::*, *};
use crate::analysis::stats::median;
use crate::diagnostics::error::{DiagError, DiagResult};
use crate::diagnostics::health::{BaselineSet, SpeedBin};
use crate::diagnostics::indicators::IndicatorEnsembles;
use crate::diagnostics::report::*;

/// How a record is cut into windows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Windowing {
    /// N windows of equal length (the remainder at the end is dropped).
    Count(usize),
    /// Windows of this many samples (the remainder at the end is dropped).
    Length(usize),
}

/// Sample ranges of the windows of a record of `len` samples.
pub fn windows(len: usize, w: Windowing) -> DiagResult<Vec<std::ops::Range<usize>>> {
    let size = match w {
        Windowing::Count(n) if n > 0 => len / n,
        Windowing::Length(s) => s,
        Windowing::Count(_) => 0,
    };
    if size == 0 || size > len {
        return Err(DiagError::TooShort {
            what: "record (for the requested windows)",
            need: size.max(1),
            got: len,
        });
    }
    Ok((0..len / size).map(|k| k * size..(k + 1) * size).collect())
}

/// The signal of one window: the same speed source (tach pulses are filtered by time), except
/// that a tacholess estimate searches only ±[`WINDOW_SEARCH`] around `record_mesh_hz`.
pub(super) fn window_input<'a>(
    input: &SignalInput<'a>,
    r: std::ops::Range<usize>,
    record_mesh_hz: Option<f64>,
) -> SignalInput<'a> {
    let speed = match (&input.speed, record_mesh_hz) {
        (SpeedSource::Estimate, Some(f)) => {
            SpeedSource::EstimateInRange(f * (1.0 - WINDOW_SEARCH), f * (1.0 + WINDOW_SEARCH))
        }
        (s, _) => s.clone(),
    };
    SignalInput {
        samples: &input.samples[r.clone()],
        t0_s: input.t0_s + r.start as f64 / input.fs_hz,
        speed,
        ..input.clone()
    }
}

/// Feature vectors of the windows of a record, each window analysed on its own with fresh
/// ensembles and without Poincaré features — exactly as baselines are learned and applied.
pub fn window_features(
    input: &SignalInput,
    cfg: &PipelineConfig,
    w: Windowing,
) -> DiagResult<Vec<WindowFeatures>> {
    check_input(input)?;
    let cfg = PipelineConfig {
        poincare: None,
        ..*cfg
    };
    let ranges = windows(input.samples.len(), w)?;
    let mesh = record_mesh_estimate(input, &cfg)?;
    ranges
        .into_iter()
        .map(|r| {
            let wi = window_input(input, r, mesh);
            let (d, _) = analyse(
                &wi,
                &cfg,
                &mut IndicatorEnsembles::default(),
                &mut IndicatorEnsembles::default(),
            )?;
            Ok(WindowFeatures {
                start_s: wi.t0_s,
                shaft_hz: d.shaft_hz,
                values: d.features.values,
                residual: d.residual_moments,
                load_nm: input.load_nm,
            })
        })
        .collect()
}

/// Window HIs of the record against one bin's baseline, and the windows' NA4* when the bin
/// holds the healthy residual variances.
pub(super) fn window_his(
    input: &SignalInput,
    cfg: &PipelineConfig,
    window_samples: usize,
    bin: &crate::diagnostics::health::SpeedBin,
) -> DiagResult<(Vec<f64>, Option<Na4Star>)> {
    let windows = window_features(input, cfg, Windowing::Length(window_samples))?;
    let his = windows
        .iter()
        .map(|w| bin.baseline.health_indicator(&w.values))
        .collect::<DiagResult<Vec<f64>>>()?;
    let star = bin.residual_variance.map(|[vp, vw]| {
        let of = |m4: &dyn Fn(&ResidualMoments) -> f64, v: f64| {
            median(
                &windows
                    .iter()
                    .map(|w| m4(&w.residual) / (v * v))
                    .collect::<Vec<_>>(),
            )
        };
        Na4Star {
            pinion: of(&|r| r.pinion_m4, vp),
            wheel: of(&|r| r.wheel_m4, vw),
        }
    });
    Ok((his, star))
}

/// Fills the health fields of `d` from the baseline (module docs, step 6).
pub(super) fn assess(
    d: &mut Diagnosis,
    input: &SignalInput,
    cfg: &PipelineConfig,
    set: &BaselineSet,
) -> DiagResult<()> {
    set.check_compatible(input.fs_hz, input.pinion_teeth, input.wheel_teeth)?;
    let Some(bin) = set.bin_for(d.shaft_hz, input.load_nm) else {
        let load = input
            .load_nm
            .map_or(" (load not given)".to_string(), |l| format!(" at {l} N·m"));
        d.verdict_reason = format!(
            "shaft speed {:.4} Hz{load} is outside every baseline bin ({})",
            d.shaft_hz,
            set.describe_bins()
        );
        return Ok(());
    };
    let n = (set.window_s * input.fs_hz).round() as usize;
    if n > input.samples.len() {
        d.verdict_reason = format!(
            "record ({:.3} s) shorter than the baseline window ({:.3} s)",
            d.duration_s, set.window_s
        );
        return Ok(());
    }
    let (his, na4_star) = window_his(input, cfg, n, bin)?;
    d.na4_star = na4_star;
    let hi = median(&his);
    d.health_indicator = Some(hi);
    d.verdict = Verdict::from_hi(hi);
    d.verdict_reason = verdict_reason(hi, his.len(), bin);
    d.health = Some(HealthAssessment {
        bin_shaft_hz: (bin.shaft_hz_min, bin.shaft_hz_max),
        window_s: set.window_s,
        window_hi: his,
        typical_healthy_hi: bin.baseline.typical_healthy_hi(),
    });
    Ok(())
}

pub(super) fn verdict_reason(hi: f64, n: usize, bin: &SpeedBin) -> String {
    format!(
        "median HI {hi:.3} over {n} window(s) against the healthy baseline of {:.3}–{:.3} Hz \
         (healthy < 1, alert >= 1, danger >= 2)",
        bin.shaft_hz_min, bin.shaft_hz_max
    )
}
