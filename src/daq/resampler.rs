//! The anti-aliased resampler from the model grid onto the DAQ grid: rubato's asynchronous
//! windowed-sinc resampler with its delay compensated (see [`super`], "Resampler delay").

use std::fmt;

use rubato::audioadapter_buffers::direct::SequentialSliceOfVecs;
use rubato::{
    Adjustable, Async, FixedAsync, Resampler, SincInterpolationParameters, SincInterpolationType,
    WindowFunction,
};
use serde::Serialize;

use super::channel::Channel;
use super::error::invalid;
use super::error::SensorError;
use std::sync::Arc;

use super::warp::{ProfileWarp, TimeWarp};
use crate::model::excitation::Clock;
use crate::model::{DefectGear, GearModel, State};

/// How the resampler takes its filter at a sample's fractional position between the sinc
/// tables of its sub-sample phases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(super) enum FilterPhase {
    /// Linear interpolation between the two nearest tables: the measurement's.
    #[default]
    Interpolated,
    /// The nearest table alone: one dot product per sample instead of two, with the sample's
    /// time off by at most half a sub-phase (1/256 of a model step at 25.6 kHz); the twin's
    /// prediction, which reads RMS and one spectral line.
    Nearest,
}

/// The anti-alias filter of a [`DaqResampler`]: its length and how it takes its phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Filter {
    /// Filter length in model steps per DAQ sample (at least `min_len` taps in all).
    pub taps_per_step: f64,
    /// Shortest filter in taps: [`MEASUREMENT_MIN_SINC_LEN`] for the measurement-grade
    /// default, [`MIN_SINC_LEN`] for an explicit (shorter) filter.
    pub min_len: usize,
    /// Interpolated between sub-phase tables, or the nearest one.
    pub phase: FilterPhase,
}

/// DAQ samples per resampler call (rubato chunk, fixed output size).
pub(super) const CHUNK: usize = 64;
/// Filter length in model samples per DAQ sample (1088 taps at 216.5 kHz → 25.6 kHz; see
/// [`super`] for what it passes and stops).
pub(super) const SINC_TAPS_PER_STEP: f64 = 128.0;
/// Shortest filter of the measurement-grade default.
pub(super) const MEASUREMENT_MIN_SINC_LEN: usize = 256;
/// Shortest filter of an explicit length (the twin's prediction: 128 taps at 25.6 kHz, 15 DAQ
/// samples; the twin module says what it keeps).
pub(super) const MIN_SINC_LEN: usize = 128;
/// Most model steps per DAQ sample. The filter and its table grow with the ratio (16 · 128
/// entries per step: 67 MB at this limit), so a DAQ rate far below the model's is refused
/// rather than allocated.
pub(super) const MAX_STEPS_PER_OUTPUT: f64 = 4096.0;
/// Cutoff relative to the lower of the two Nyquist frequencies, before the fluctuation margin.
pub(super) const CUTOFF: f64 = 0.9;
/// The window of the sinc.
pub(super) const WINDOW: WindowFunction = WindowFunction::BlackmanHarris2;

pub(super) fn resampler_error(e: impl fmt::Display) -> SensorError {
    SensorError::Resampler(e.to_string())
}

/// The anti-alias resampler's settings as built.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ResamplerInfo {
    /// The model grid's rate 1/h (Hz).
    pub input_rate_hz: f64,
    /// The DAQ rate (Hz).
    pub output_rate_hz: f64,
    /// Windowed-sinc length L in model samples.
    pub sinc_len: usize,
    /// Sub-sample positions F of the tabulated sinc (linear interpolation between them).
    pub oversampling: usize,
    /// −6 dB cutoff (Hz of model time; physical at the mean speed).
    pub cutoff_hz: f64,
    /// DAQ samples discarded at the start while the filter fills.
    pub warmup_samples: usize,
}

/// Consecutive samples on the model grid t_n = n h, for the resampler.
pub(super) trait GridSource {
    /// Prepares to deliver grid sample `first` next (`first` may be negative).
    fn start_at(&mut self, first: i64);
    /// Writes the next `n` grid samples (indices `first`, `first + 1`, …) of every channel into
    /// `buf[c][..n]`.
    fn fill(&mut self, first: i64, buf: &mut [Vec<f64>], n: usize);
    /// Follows `profile` from the next step on (a live warp that grew, see
    /// [`ProfileWarp::extend`]), or stops following one (`None`). Sources without an
    /// operating point of their own ignore it.
    fn set_profile(&mut self, _profile: Option<Arc<ProfileWarp>>) {}
}

/// The gear model as a grid source: the state, its clock, the channels, and what the
/// operation changes on the way (speed and torque per step, defects at their steps).
pub(super) struct ModelSource {
    model: GearModel,
    x: State,
    clock: Clock,
    next_step: u64,
    channels: Vec<Channel>,
    /// The channels at t = 0, held for negative grid indices.
    hold: Vec<f64>,
    /// The profile the model's speed and torque follow, step by step.
    profile: Option<Arc<ProfileWarp>>,
    /// Where in the profile the model is (a piece index, see
    /// [`ProfileWarp::operating_at_model_time`]).
    piece: usize,
    /// The operating point last given to the model (speed ratio, torque).
    operating: (f64, f64),
    /// Defect changes as (first step, gear, severity), latest first.
    defect_changes: Vec<(u64, DefectGear, f64)>,
}

impl ModelSource {
    /// The model from its initial state; `warp` sets its speed and torque per step when it is
    /// a profile; `defect_changes` are (first step, gear, severity).
    pub(super) fn new(
        model: GearModel,
        channels: Vec<Channel>,
        warp: &TimeWarp,
        mut defect_changes: Vec<(u64, DefectGear, f64)>,
    ) -> Self {
        let x = model.initial_state();
        let clock = model.clock_at_step(0);
        let obs = model.to_si(&model.observe(&x, &clock));
        let hold = channels.iter().map(|c| c.value(&obs)).collect();
        defect_changes.sort_by_key(|c| std::cmp::Reverse(c.0));
        ModelSource {
            model,
            x,
            clock,
            next_step: 0,
            channels,
            hold,
            profile: match warp {
                TimeWarp::Profile(p) => Some(p.clone()),
                _ => None,
            },
            piece: 0,
            operating: (f64::NAN, f64::NAN),
            defect_changes,
        }
    }

    /// One RK4 step from grid index `next_step`, at the operating point and with the defect
    /// in force at its start.
    #[inline]
    fn advance(&mut self) -> crate::model::Observation {
        if let Some(p) = &self.profile {
            let u = self.next_step as f64 * self.model.derived.step_s;
            let point = p.operating_at_model_time(u, &mut self.piece);
            if point != self.operating {
                self.model.set_operating(point.0, point.1);
                self.operating = point;
            }
        }
        while let Some(&(at, gear, severity)) = self.defect_changes.last() {
            if at > self.next_step {
                break;
            }
            self.model.set_defect(gear, severity);
            self.defect_changes.pop();
        }
        let obs = self.model.step(&mut self.x, &mut self.clock);
        self.next_step += 1;
        obs
    }
}

impl GridSource for ModelSource {
    fn set_profile(&mut self, profile: Option<Arc<ProfileWarp>>) {
        self.profile = profile;
        // The pieces may have been forgotten at the front: search afresh.
        self.piece = usize::MAX;
    }

    fn start_at(&mut self, first: i64) {
        let target = first.max(0) as u64;
        while self.next_step < target {
            self.advance();
        }
    }

    fn fill(&mut self, first: i64, buf: &mut [Vec<f64>], n: usize) {
        for i in 0..n {
            if first + (i as i64) < 0 {
                for (b, v) in buf.iter_mut().zip(&self.hold) {
                    b[i] = *v;
                }
                continue;
            }
            debug_assert_eq!(first + i as i64, self.next_step as i64);
            let obs = self.advance();
            let si = self.model.to_si(&obs);
            for (b, c) in buf.iter_mut().zip(&self.channels) {
                b[i] = c.value(&si);
            }
        }
    }
}

/// rubato's asynchronous sinc resampler from the model grid to DAQ times t0 + j/f_s (physical),
/// with the exact delay compensation and the time warp of the module docs.
pub(super) struct DaqResampler<S: GridSource> {
    source: S,
    rs: Async<f64>,
    warp: TimeWarp,
    h: f64,
    fs: f64,
    t0: f64,
    /// rubato outputs discarded at the start (whole chunks).
    warmup: u64,
    /// Grid index of rubato's input frame 0.
    grid_origin: i64,
    /// Input position of an output relative to rubato's index: L/2 − 1 + 1/F.
    tap_offset: f64,
    /// Grid samples fed so far.
    consumed: u64,
    /// Mirror of rubato's `last_index` (its index relative to the next input chunk).
    last_index: f64,
    /// rubato outputs produced so far.
    produced: u64,
    inbuf: Vec<Vec<f64>>,
    outbuf: Vec<Vec<f64>>,
    pub(super) info: ResamplerInfo,
}

impl<S: GridSource> DaqResampler<S> {
    /// A resampler from the grid of step `h` (s) to `fs` (Hz) whose first kept output is at
    /// physical time `t0`.
    pub(super) fn new(
        source: S,
        n_channels: usize,
        h: f64,
        fs: f64,
        t0: f64,
        warp: TimeWarp,
        filter: Filter,
    ) -> Result<Self, SensorError> {
        let Filter {
            taps_per_step,
            min_len,
            phase,
        } = filter;
        let ratio = fs * h;
        let steps_per_output = 1.0 / ratio;
        if steps_per_output.is_nan() || steps_per_output > MAX_STEPS_PER_OUTPUT {
            return Err(invalid(
                "fs_hz",
                format!(
                    "{fs} Hz is too low for the model's step of {h:e} s: {steps_per_output:.0} model \
                     steps per DAQ sample, at most {MAX_STEPS_PER_OUTPUT} (raise the rate or lower \
                     sim.steps_per_mesh)"
                ),
            ));
        }
        let a = warp.amplitude();
        let sinc_len = ((taps_per_step * steps_per_output).ceil() as usize)
            .max(min_len)
            .next_multiple_of(8);
        let oversampling =
            ((1024.0 * ratio).ceil().clamp(16.0, 256.0) as usize).next_power_of_two();
        let f_cutoff = CUTOFF / (1.0 + a);
        let params = SincInterpolationParameters::new(sinc_len, WINDOW)
            .f_cutoff(f_cutoff as f32)
            .oversampling_factor(oversampling)
            .interpolation(match phase {
                FilterPhase::Interpolated => SincInterpolationType::Linear,
                FilterPhase::Nearest => SincInterpolationType::Nearest,
            });
        let max_relative = 1.1 / (1.0 - a);
        let rs = Async::<f64>::new_sinc(
            ratio,
            max_relative,
            &params,
            CHUNK,
            n_channels,
            FixedAsync::Output,
        )
        .map_err(resampler_error)?;
        let tap_offset = sinc_len as f64 / 2.0 - 1.0 + 1.0 / oversampling as f64;
        let last_index = -(sinc_len as f64 - 1.0);
        // Whole chunks until the filter no longer reaches rubato's zero-filled start.
        let min_step = steps_per_output * (1.0 - a);
        let needed = ((sinc_len as f64 + 2.0) / min_step).ceil() as usize;
        let warmup = (needed.div_ceil(CHUNK).max(1) * CHUNK) as u64;
        let cutoff_hz = f_cutoff * 0.5 * fs.min(1.0 / h);
        let info = ResamplerInfo {
            input_rate_hz: 1.0 / h,
            output_rate_hz: fs,
            sinc_len,
            oversampling,
            cutoff_hz,
            warmup_samples: warmup as usize,
        };
        let mut me = DaqResampler {
            inbuf: vec![vec![0.0; rs.input_frames_max()]; n_channels],
            outbuf: vec![vec![0.0; CHUNK]; n_channels],
            source,
            rs,
            warp,
            h,
            fs,
            t0,
            warmup,
            grid_origin: 0,
            tap_offset,
            consumed: 0,
            last_index,
            produced: 0,
            info,
        };
        // Choose the grid origin so that rubato's first step is about one output step long.
        let u_before = me.warp.model_time(me.output_time(-1));
        me.grid_origin = (u_before / h - tap_offset + (sinc_len as f64 - 1.0)).round() as i64;
        me.source.start_at(me.grid_origin);
        Ok(me)
    }

    /// The physical time up to which the source has run the model (the warp was evaluated
    /// before it, never after): where a live warp may start to change.
    pub(super) fn horizon_s(&self) -> f64 {
        let next = self.grid_origin + self.consumed as i64;
        self.warp.physical_time(next as f64 * self.h)
    }

    /// Takes the warp away from the resampler and its source (to extend it in place).
    pub(super) fn take_warp(&mut self) -> TimeWarp {
        self.source.set_profile(None);
        std::mem::replace(&mut self.warp, TimeWarp::Identity)
    }

    /// Gives the resampler and its source the warp to follow from now on.
    pub(super) fn set_warp(&mut self, warp: TimeWarp) {
        if let TimeWarp::Profile(p) = &warp {
            self.source.set_profile(Some(p.clone()));
        }
        self.warp = warp;
    }

    /// Physical time of rubato output k (k < warmup: before t0).
    pub(super) fn output_time(&self, k: i64) -> f64 {
        self.t0 + (k - self.warmup as i64) as f64 / self.fs
    }

    /// rubato's (global) input index at which output k must be taken.
    pub(super) fn ideal_index(&self, k: i64) -> f64 {
        let u = self.warp.model_time(self.output_time(k));
        u / self.h - self.grid_origin as f64 - self.tap_offset
    }

    /// Resamples one chunk into `outbuf` (outputs `produced .. produced + CHUNK`).
    pub(super) fn process_chunk(&mut self) -> Result<(), SensorError> {
        let n = CHUNK as f64;
        let ks = self.produced as i64;
        let ke = ks + CHUNK as i64 - 1;
        let end = self.ideal_index(ke) - self.consumed as f64;
        let advance = end - self.last_index;
        let first_step = self.ideal_index(ks) - self.ideal_index(ks - 1);
        let last_step = self.ideal_index(ke) - self.ideal_index(ke - 1);
        // Steps σ_j = σ_a + j·inc, j = 1..N (rubato's ramp), following the wanted steps' slope
        // and summing exactly to the wanted advance.
        let inc = (last_step - first_step) / (n - 1.0);
        let sigma_a = (advance - inc * n * (n + 1.0) / 2.0) / n;
        let sigma_b = sigma_a + n * inc;
        let (ra, rb) = (1.0 / sigma_a, 1.0 / sigma_b);
        self.rs
            .set_resample_ratio(ra, false)
            .map_err(resampler_error)?;
        self.rs
            .set_resample_ratio(rb, true)
            .map_err(resampler_error)?;
        let n_in = self.rs.input_frames_next();
        let first = self.grid_origin + self.consumed as i64;
        self.source.fill(first, &mut self.inbuf, n_in);
        let n_ch = self.inbuf.len();
        let input = SequentialSliceOfVecs::new(&self.inbuf, n_ch, n_in).map_err(resampler_error)?;
        let mut output = SequentialSliceOfVecs::new_mut(&mut self.outbuf, n_ch, CHUNK)
            .map_err(resampler_error)?;
        let (used, made) = self
            .rs
            .process_into_buffer(&input, &mut output, None)
            .map_err(resampler_error)?;
        if used != n_in || made != CHUNK {
            return Err(SensorError::Resampler(format!(
                "expected {n_in} frames in and {CHUNK} out, got {used} and {made}"
            )));
        }
        // Mirror rubato's index arithmetic (same operations, same rounding).
        let increment = (1.0 / rb - 1.0 / ra) / n;
        let mut step = 1.0 / ra;
        let mut idx = self.last_index;
        for _ in 0..CHUNK {
            step += increment;
            idx += step;
        }
        self.last_index = idx - n_in as f64;
        self.consumed += n_in as u64;
        self.produced += CHUNK as u64;
        Ok(())
    }

    /// The next chunk of kept samples (`CHUNK` per channel, consecutive DAQ samples from t0 on).
    pub(super) fn next_chunk(&mut self) -> Result<&[Vec<f64>], SensorError> {
        while self.produced < self.warmup {
            self.process_chunk()?;
        }
        self.process_chunk()?;
        Ok(&self.outbuf)
    }
}
