//! [`SensorStream`]: the model, its clock and the resampler state, yielding consecutive
//! [`SensorBlock`]s; and the one-shot [`acquire`].

use std::fmt;

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

use super::channel::Channel;
use super::config::SensorConfig;
use super::error::invalid;
use super::error::SensorError;
use super::record::{SensorBlock, SensorRecord};
use super::resampler::{
    DaqResampler, GridSource, ModelSource, ResamplerInfo, CHUNK, SINC_TAPS_PER_STEP,
};
use super::warp::{FollowError, ProfileWarp, TimeWarp};
use crate::model::{DefectGear, GearModel, OperatingProfile, OperatingSample, Operation};
use crate::signal::Signals;

/// How long a live warp keeps the pieces behind the model's horizon (s): the tach and the
/// resampler look back less than a DAQ chunk.
const FOLLOW_KEEP_S: f64 = 1.0;

/// Defect changes as (first model step, gear, severity).
pub(super) type DefectSteps = Vec<(u64, DefectGear, f64)>;

/// Next tach pulse of one shaft: pulse m is at model time m · period.
#[derive(Debug, Clone, Copy)]
pub(super) struct Tach {
    period_s: f64,
    next: i64,
}

impl Tach {
    /// The first pulse at or after physical time t0.
    pub(super) fn new(period_s: f64, t0: f64, warp: &TimeWarp) -> Self {
        let mut t = Tach {
            period_s,
            next: (warp.model_time(t0) / period_s).ceil() as i64,
        };
        while t.time(t.next - 1, warp) >= t0 {
            t.next -= 1;
        }
        while t.time(t.next, warp) < t0 {
            t.next += 1;
        }
        t
    }

    pub(super) fn time(&self, m: i64, warp: &TimeWarp) -> f64 {
        warp.physical_time(m as f64 * self.period_s)
    }

    /// Appends the pulses before `end` to `out`.
    pub(super) fn collect_before(&mut self, end: f64, warp: &TimeWarp, out: &mut Vec<f64>) {
        loop {
            let t = self.time(self.next, warp);
            if t >= end {
                break;
            }
            out.push(t);
            self.next += 1;
        }
    }
}

/// The simulated DAQ as a stream: owns the model state, its clock and the resampler state, and
/// yields consecutive blocks of DAQ samples with the tach pulses that fall inside them.
pub struct SensorStream {
    stage: DaqResampler<Box<dyn GridSource + Send>>,
    channels: Vec<Channel>,
    fs: f64,
    t0: f64,
    warp: TimeWarp,
    /// Clean samples resampled but not yet emitted: `queue[c][head..]`.
    queue: Vec<Vec<f64>>,
    head: usize,
    emitted: u64,
    noise_rms: Vec<f64>,
    noisy: bool,
    rng: StdRng,
    pinion: Tach,
    wheel: Tach,
}

impl fmt::Debug for SensorStream {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SensorStream")
            .field("channels", &self.channels)
            .field("fs_hz", &self.fs)
            .field("t0_s", &self.t0)
            .field("emitted", &self.emitted)
            .field("noise_rms", &self.noise_rms)
            .field("resampler", &self.stage.info)
            .finish()
    }
}

impl SensorStream {
    /// Sets up the DAQ on `model` (run from its initial state): checks `config`, runs the
    /// transient (when skipped), primes the anti-alias filter and, for `snr_db`, resamples the
    /// calibration window to fix the noise level.
    pub fn new(model: GearModel, config: &SensorConfig) -> Result<Self, SensorError> {
        Self::with_operation(model, config, &Operation::default())
    }

    /// As [`SensorStream::new`], with the machine doing what `operation` says over time: its
    /// speed and torque follow the profile (model time is the shaft angle, the dynamics follow
    /// step by step: see [`crate::model::operation`]), and defects appear at their times. Times
    /// of the operation count from the stream's sample 0 (the end of the skipped transient,
    /// which runs at the profile's first point). The model should be configured at the
    /// profile's first point (its initial state is that point's static one); the speed must
    /// stay within ±50 % of the configured one.
    pub fn with_operation(
        model: GearModel,
        config: &SensorConfig,
        operation: &Operation,
    ) -> Result<Self, SensorError> {
        Self::with_source(
            model,
            config,
            operation,
            |model, channels, warp, defects| {
                Box::new(ModelSource::new(model, channels, warp, defects))
            },
        )
    }

    /// A stream whose operating point is given as it goes ([`SensorStream::follow`]): the
    /// live twin's. It starts at the model's configured speed and torque and may follow speeds
    /// within ±`amplitude_bound` (relative, < 0.5) of it; the anti-alias filter is set up for
    /// that range.
    pub fn following(
        model: GearModel,
        config: &SensorConfig,
        amplitude_bound: f64,
    ) -> Result<Self, SensorError> {
        let operation = held_at_configured_point(&model);
        Self::with_source_bounded(
            model,
            config,
            &operation,
            amplitude_bound,
            |model, channels, warp, defects| {
                Box::new(ModelSource::new(model, channels, warp, defects))
            },
        )
    }

    /// [`SensorStream::following`] played back from `grid`, the model's steady forcing period
    /// at its configured point ([`PeriodicGrid`](super::PeriodicGrid)): the same DAQ samples
    /// to round-off, with no integration. The grid's channels must be those of `config`, in order.
    pub fn following_periodic(
        model: GearModel,
        config: &SensorConfig,
        amplitude_bound: f64,
        grid: std::sync::Arc<super::PeriodicGrid>,
    ) -> Result<Self, SensorError> {
        if config.validate()? != grid.channels {
            return Err(invalid(
                "channels",
                format!(
                    "the periodic grid holds {:?}, the stream wants {:?}",
                    grid.channels, config.channels
                ),
            ));
        }
        let operation = held_at_configured_point(&model);
        Self::with_source_bounded(model, config, &operation, amplitude_bound, |_, _, _, _| {
            Box::new(super::periodic::PeriodicSource::new(grid))
        })
    }

    /// Makes the machine run at `point` from profile time `t_s` (seconds since sample 0) on:
    /// the speed and torque move linearly from the last point to this one, starting where the
    /// model has already run to (so what was produced never changes), or step there when that
    /// is later than `t_s`. Only a stream made by [`SensorStream::following`] (or with an
    /// operating profile) follows; a speed outside its range is refused.
    pub fn follow(&mut self, t_s: f64, point: OperatingSample) -> Result<(), FollowError> {
        if !matches!(self.warp, TimeWarp::Profile(_)) {
            return Err(FollowError::NoProfile);
        }
        let horizon = self.stage.horizon_s();
        // The three holders let go, so that the warp is extended in place (no allocation).
        let _ = self.stage.take_warp();
        let mut warp = std::mem::replace(&mut self.warp, TimeWarp::Identity);
        let result = match &mut warp {
            TimeWarp::Profile(p) => std::sync::Arc::make_mut(p).extend(
                t_s,
                point.pinion_rpm,
                point.pinion_torque_nm,
                horizon,
                FOLLOW_KEEP_S,
            ),
            _ => unreachable!("checked above"),
        };
        self.stage.set_warp(warp.clone());
        self.warp = warp;
        result
    }

    /// [`SensorStream::with_operation`] on another source of the model grid (`make` gets the
    /// model, the channels, the time warp and the defect changes by step): the hook of the
    /// ensemble acquisition ([`super::ensemble`]), whose lanes read grids integrated together.
    pub(super) fn with_source<M: std::borrow::Borrow<GearModel>>(
        model: M,
        config: &SensorConfig,
        operation: &Operation,
        make: impl FnOnce(M, Vec<Channel>, &TimeWarp, DefectSteps) -> Box<dyn GridSource + Send>,
    ) -> Result<Self, SensorError> {
        Self::with_source_bounded(model, config, operation, 0.0, make)
    }

    fn with_source_bounded<M: std::borrow::Borrow<GearModel>>(
        model: M,
        config: &SensorConfig,
        operation: &Operation,
        amplitude_bound: f64,
        make: impl FnOnce(M, Vec<Channel>, &TimeWarp, DefectSteps) -> Box<dyn GridSource + Send>,
    ) -> Result<Self, SensorError> {
        let m = model.borrow();
        let channels = config.validate()?;
        let spm = m.steps_per_mesh();
        let h = m.derived.step_s;
        let mesh_period = m.derived.speeds.mesh_period_s;
        let transient = u64::from(
            config
                .transient_mesh_periods
                .unwrap_or(m.config.sim.transient_mesh_periods),
        );
        let transient_u = if config.skip_transient {
            m.time_s(transient * spm)
        } else {
            0.0
        };
        let warp = match &operation.profile {
            None => TimeWarp::fluctuation(config.speed_fluctuation),
            Some(_) if config.speed_fluctuation.is_some() => {
                return Err(invalid(
                    "speed_fluctuation",
                    "a speed fluctuation and an operating profile cannot be combined (put the \
                     fluctuation into the profile)"
                        .to_string(),
                ))
            }
            Some(p) => {
                let w = ProfileWarp::new(p.clone(), m.config.operating.pinion_rpm, transient_u)
                    .with_amplitude_bound(amplitude_bound);
                if w.amplitude_bound() >= 0.5 {
                    return Err(invalid(
                        "operating profile",
                        format!(
                            "speeds {:?} rpm are more than ±50 % from the model's {} rpm",
                            p.rpm_range(),
                            m.config.operating.pinion_rpm
                        ),
                    ));
                }
                TimeWarp::Profile(std::sync::Arc::new(w))
            }
        };
        let t0 = if config.skip_transient {
            warp.physical_time(transient_u)
        } else {
            0.0
        };
        let defect_changes = operation
            .defect_changes
            .iter()
            .map(|c| {
                let u = warp.model_time(t0 + c.at_s);
                ((u / h).ceil().max(0.0) as u64, c.gear, c.severity)
            })
            .collect();
        let pinion_period = f64::from(m.config.pinion.teeth) * mesh_period;
        let wheel_period = f64::from(m.config.wheel.teeth) * mesh_period;
        let calibration_s = config.snr_window_s.unwrap_or_else(|| {
            let forcing = f64::from(m.derived.forcing_mesh_periods) * mesh_period;
            forcing.max(wheel_period)
        });
        let source = make(model, channels.clone(), &warp, defect_changes);
        let taps = config
            .anti_alias_taps_per_step
            .unwrap_or(SINC_TAPS_PER_STEP);
        let stage = DaqResampler::new(
            source,
            channels.len(),
            h,
            config.fs_hz,
            t0,
            warp.clone(),
            super::resampler::Filter {
                taps_per_step: taps,
                min_len: if config.anti_alias_taps_per_step.is_some() {
                    super::resampler::MIN_SINC_LEN
                } else {
                    super::resampler::MEASUREMENT_MIN_SINC_LEN
                },
                phase: if config.anti_alias_nearest_phase {
                    super::resampler::FilterPhase::Nearest
                } else {
                    super::resampler::FilterPhase::Interpolated
                },
            },
        )?;
        let n_ch = channels.len();
        let pinion = Tach::new(pinion_period, t0, &warp);
        let wheel = Tach::new(wheel_period, t0, &warp);
        let mut stream = SensorStream {
            stage,
            fs: config.fs_hz,
            t0,
            warp,
            queue: vec![Vec::new(); n_ch],
            head: 0,
            emitted: 0,
            noise_rms: config.noise_rms.clone().unwrap_or_else(|| vec![0.0; n_ch]),
            noisy: false,
            rng: StdRng::seed_from_u64(config.seed),
            pinion,
            wheel,
            channels,
        };
        if let Some(snr_db) = config.snr_db {
            let window = ((calibration_s * config.fs_hz).ceil() as usize).max(2);
            stream.fill_queue(window)?;
            let scale = 10f64.powf(-snr_db / 10.0);
            for (rms, q) in stream.noise_rms.iter_mut().zip(&stream.queue) {
                *rms = (variance(&q[..window]) * scale).sqrt();
            }
        }
        stream.noisy = stream.noise_rms.iter().any(|r| *r > 0.0);
        Ok(stream)
    }

    /// The recorded channels, in block order.
    pub fn channels(&self) -> &[Channel] {
        &self.channels
    }

    /// Sampling rate (Hz).
    pub fn fs_hz(&self) -> f64 {
        self.fs
    }

    /// Time (s) of the stream's sample 0.
    pub fn t0_s(&self) -> f64 {
        self.t0
    }

    /// Time (s) of the next sample to be emitted.
    pub fn next_time_s(&self) -> f64 {
        self.t0 + self.emitted as f64 / self.fs
    }

    /// Samples emitted so far (per channel).
    pub fn samples_emitted(&self) -> u64 {
        self.emitted
    }

    /// The noise RMS added to each channel (fixed at construction).
    pub fn noise_rms(&self) -> &[f64] {
        &self.noise_rms
    }

    /// The resampler as built.
    pub fn resampler_info(&self) -> ResamplerInfo {
        self.stage.info
    }

    /// An empty record of this stream's channels, with room for `total` samples each.
    pub(super) fn empty_record(&self, total: usize) -> SensorRecord {
        let mut signals = Signals::new(self.fs, self.t0);
        signals.set_names(self.channels.iter().map(|c| c.name()));
        for c in &mut signals.channels {
            c.samples.reserve(total);
        }
        SensorRecord {
            signals,
            pinion_tach_s: Vec::new(),
            wheel_tach_s: Vec::new(),
            noise_rms: self.noise_rms.clone(),
            resampler: self.stage.info,
        }
    }

    /// The next `n` samples per channel.
    pub fn next_block(&mut self, n: usize) -> Result<SensorBlock, SensorError> {
        let mut block = SensorBlock::default();
        self.next_block_into(n, &mut block)?;
        Ok(block)
    }

    /// As [`SensorStream::next_block`], reusing `block`'s vectors (no allocation once their
    /// capacities have settled).
    pub fn next_block_into(
        &mut self,
        n: usize,
        block: &mut SensorBlock,
    ) -> Result<(), SensorError> {
        self.fill_queue(n)?;
        block.first_index = self.emitted;
        block.signals.t0_s = self.next_time_s();
        block.signals.fs_hz = self.fs;
        block
            .signals
            .set_names(self.channels.iter().map(|c| c.name()));
        for (out, q) in block.signals.channels.iter_mut().zip(&self.queue) {
            out.samples.clear();
            out.samples.extend_from_slice(&q[self.head..self.head + n]);
        }
        if self.noisy {
            for j in 0..n {
                for (out, rms) in block.signals.channels.iter_mut().zip(&self.noise_rms) {
                    let z: f64 = self.rng.sample(StandardNormal);
                    out.samples[j] += rms * z;
                }
            }
        }
        self.head += n;
        self.emitted += n as u64;
        let end = self.next_time_s();
        block.pinion_tach_s.clear();
        block.wheel_tach_s.clear();
        self.pinion
            .collect_before(end, &self.warp, &mut block.pinion_tach_s);
        self.wheel
            .collect_before(end, &self.warp, &mut block.wheel_tach_s);
        Ok(())
    }

    /// Makes at least `n` clean samples wait in the queue.
    pub(super) fn fill_queue(&mut self, n: usize) -> Result<(), SensorError> {
        if self.queue[0].len() - self.head >= n {
            return Ok(());
        }
        if self.head > 0 {
            for q in &mut self.queue {
                q.drain(..self.head);
            }
            self.head = 0;
        }
        while self.queue[0].len() < n {
            let chunk = self.stage.next_chunk()?;
            for (q, c) in self.queue.iter_mut().zip(chunk) {
                q.extend_from_slice(c);
            }
        }
        Ok(())
    }
}

/// The operation of a following stream: a profile held at the model's configured speed and
/// torque, which [`SensorStream::follow`] then extends.
fn held_at_configured_point(model: &GearModel) -> Operation {
    Operation {
        profile: Some(OperatingProfile::constant(
            model.config.operating.pinion_rpm,
            model.config.load.pinion_torque_nm,
        )),
        defect_changes: Vec::new(),
    }
}

/// Variance (mean removed, 1/N) by two passes.
pub(super) fn variance(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n
}

/// Records `duration_s` seconds (round(duration_s · f_s) samples per channel) of `model` from its
/// initial state through the DAQ of `config`; the concatenation of [`SensorStream`] blocks.
pub fn acquire(
    model: &GearModel,
    duration_s: f64,
    config: &SensorConfig,
) -> Result<SensorRecord, SensorError> {
    acquire_with_operation(model, duration_s, config, &Operation::default())
}

/// As [`acquire`], with the machine doing what `operation` says (see
/// [`SensorStream::with_operation`]).
pub fn acquire_with_operation(
    model: &GearModel,
    duration_s: f64,
    config: &SensorConfig,
    operation: &Operation,
) -> Result<SensorRecord, SensorError> {
    if !(duration_s.is_finite() && duration_s >= 0.0) {
        return Err(invalid(
            "duration_s",
            format!("must be finite and >= 0, got {duration_s}"),
        ));
    }
    let mut stream = SensorStream::with_operation(model.clone(), config, operation)?;
    let total = (duration_s * stream.fs).round() as usize;
    let mut record = stream.empty_record(total);
    let mut block = SensorBlock::default();
    let mut left = total;
    while left > 0 {
        let n = left.min(16 * CHUNK);
        stream.next_block_into(n, &mut block)?;
        record.append(&block);
        left -= n;
    }
    Ok(record)
}
