//! Step 1 of the front end: the pinion shaft speed from the tach, a given value or the
//! tacholess estimate, and the once-per-revolution pulses of both shafts.

use super::*;
use crate::diagnostics::drivetrain_speed::{estimate_stage_speed, DrivetrainSpeedConfig};
use crate::diagnostics::error::{check_positive, DiagError, DiagResult};
use crate::diagnostics::report::*;
use crate::diagnostics::speed::SpeedEstimate;
use crate::diagnostics::tach::{synthetic_pulses, validate_pulses, ValidatedTach};

/// The resolved speed and the pulses of both shafts.
pub(super) struct Speeds {
    pub(super) shaft_hz: f64,
    pub(super) kind: SpeedKind,
    pub(super) estimate: Option<SpeedEstimate>,
    pub(super) pinion: ValidatedTach,
    pub(super) wheel: ValidatedTach,
}

/// Wheel pulses from the pinion's: wheel revolution j starts at pinion angle j·Z_w/Z_p
/// revolutions, t linear within each pinion revolution; none falls strictly inside a tach gap
/// (the validation of the result then reports the wheel's gap).
pub fn derive_wheel_pulses(pinion: &ValidatedTach, pinion_revs_per_wheel_rev: f64) -> Vec<f64> {
    let t = pinion.times_s();
    let mut index = Vec::with_capacity(t.len());
    let mut acc = 0usize;
    for k in 0..t.len() {
        index.push(acc);
        acc += 1 + pinion
            .gaps()
            .iter()
            .find(|g| g.index == k)
            .map_or(0, |g| g.missing);
    }
    let last = index[t.len() - 1] as f64;
    let mut out = Vec::new();
    let mut k = 0;
    for j in 0.. {
        let theta = j as f64 * pinion_revs_per_wheel_rev;
        if theta > last {
            break;
        }
        while k + 1 < t.len() && (index[k + 1] as f64) <= theta {
            k += 1;
        }
        if k + 1 >= t.len() {
            out.push(t[k]);
            break;
        }
        let frac = theta - index[k] as f64;
        if frac.abs() < 1e-9 {
            out.push(t[k]);
        } else if index[k + 1] - index[k] == 1 {
            out.push(t[k] + frac * (t[k + 1] - t[k]));
        }
    }
    out
}

/// Mean speed over validated pulses: revolutions (missing ones included) / time span. Less
/// sensitive than 1/median interval to pulse times quantised by the sample clock.
pub(super) fn mean_shaft_hz(p: &ValidatedTach) -> f64 {
    let t = p.times_s();
    let missing: usize = p.gaps().iter().map(|g| g.missing).sum();
    (t.len() - 1 + missing) as f64 / (t[t.len() - 1] - t[0])
}

pub(super) fn resolve_speed(input: &SignalInput, cfg: &PipelineConfig) -> DiagResult<Speeds> {
    let (zp, zw) = (input.pinion_teeth as f64, input.wheel_teeth as f64);
    let duration = input.samples.len() as f64 / input.fs_hz;
    let synthetic = |shaft_hz: f64| -> DiagResult<(ValidatedTach, ValidatedTach)> {
        let wheel_hz = shaft_hz * zp / zw;
        if duration * wheel_hz < 2.0 {
            return Err(DiagError::InvalidParameter {
                name: "record length",
                reason: format!(
                    "{duration:.3} s holds fewer than 2 wheel revolutions at pinion {shaft_hz:.4} Hz \
                     / wheel {wheel_hz:.4} Hz"
                ),
            });
        }
        let p = synthetic_pulses(shaft_hz, input.t0_s, duration)?;
        let w = synthetic_pulses(wheel_hz, input.t0_s, duration)?;
        Ok((
            validate_pulses(&p, &cfg.tach)?,
            validate_pulses(&w, &cfg.tach)?,
        ))
    };
    let (shaft_hz, kind, estimate, (pinion, wheel)) = match &input.speed {
        SpeedSource::Tach(times) => {
            let end = input.t0_s + duration;
            let inside: Vec<f64> = times
                .iter()
                .copied()
                .filter(|t| *t >= input.t0_s && *t <= end)
                .collect();
            let p = validate_pulses(&inside, &cfg.tach)?;
            let w = validate_pulses(&derive_wheel_pulses(&p, zw / zp), &cfg.tach)?;
            (mean_shaft_hz(&p), SpeedKind::Tachometer, None, (p, w))
        }
        SpeedSource::ShaftHz(f) => {
            check_positive(*f, "shaft_hz")?;
            (*f, SpeedKind::Given, None, synthetic(*f)?)
        }
        SpeedSource::Estimate => {
            let e = estimate_stage_speed(
                input.samples,
                input.fs_hz,
                input.pinion_teeth,
                input.wheel_teeth,
                None,
                &speed_config(cfg),
            )?;
            (
                e.shaft_hz,
                SpeedKind::SpectralMeshComb,
                Some(e),
                synthetic(e.shaft_hz)?,
            )
        }
    };
    Ok(Speeds {
        shaft_hz,
        kind,
        estimate,
        pinion,
        wheel,
    })
}

/// The tacholess estimator's settings: the pipeline's harmonics and zero padding.
fn speed_config(cfg: &PipelineConfig) -> DrivetrainSpeedConfig {
    DrivetrainSpeedConfig {
        harmonics: cfg.speed.harmonics,
        oversample: cfg.speed.oversample,
        ..DrivetrainSpeedConfig::default()
    }
}
