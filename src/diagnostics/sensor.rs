//! The sensor model that the twin and the simulated rig share: what a data-acquisition system
//! (DAQ) on the gearbox records from the model (`gear-model.md`, "Observables").
//!
//! # What is modelled
//! - **Channels** ([`Channel`]): the bearing-housing accelerations ẍ, ÿ, z̈ of wheel and pinion
//!   (m/s²), the measured transmission error r_b1 θ1 − r_b2 θ2 and the DTE p (m), named exactly
//!   as `geartwin simulate` names its time-series columns. The default is `acc_pinion_x_mps2`, the
//!   pinion-housing radial accelerometer along x, the transverse direction closest to the line of
//!   action.
//! - **Sampling** at a fixed DAQ rate f_s (default 25 600 Hz) independent of the model step
//!   h = T_m / steps_per_mesh (≈ 216 kHz at 1015 rpm): an anti-aliased resampling of the model
//!   output by rubato's asynchronous windowed-sinc resampler ([`rubato::Async`], Blackman-Harris²
//!   window, cutoff 0.9 of the output Nyquist frequency, about 242 model samples per DAQ sample of
//!   filter length, i.e. 2048 taps at the defaults, linear interpolation between 128 sub-sample
//!   sinc tables). Measured with the default filter (tests below): a unit tone is reproduced to
//!   within 1·10⁻⁶ (amplitude and timing together) up to 10.5 kHz (0.41 f_s); the gain is −60 dB
//!   at 12 kHz and below −180 dB from 12.9 kHz on, so everything above the output Nyquist
//!   frequency is attenuated far beyond 60 dB.
//! - **Tachometer**: once-per-revolution pulses of each shaft at the exact revolution instants.
//!   The pinion turns once every Z_pinion mesh periods, the wheel once every Z_wheel; the model's
//!   t = 0 is a revolution start of both, so (at constant speed) the pulses are at
//!   t = m · Z · T_m, m integer.
//! - **Measurement noise**: white Gaussian, added after the anti-alias filter (it stands for the
//!   DAQ's own noise), seeded and reproducible: either an absolute RMS per channel
//!   ([`SensorConfig::noise_rms`]) or an SNR in dB relative to each channel's signal power
//!   ([`SensorConfig::snr_db`]). In a stream the power of the whole record is not known ahead, so
//!   the SNR is taken relative to the variance (mean removed) of the clean DAQ signal over a
//!   calibration window at the start of the record: `snr_window_s`, by default one forcing period
//!   or one wheel revolution, whichever is longer (the steady response is periodic with the
//!   forcing period, so this is the long-run power). σ_c = √(P_c · 10^(−SNR/10)).
//! - **Speed fluctuation** ([`SpeedFluctuation`]): n(t) = n̄ (1 + a sin(2π t / T_f)), applied as a
//!   time warp of the constant-speed model output: the DAQ sample at physical time t shows the
//!   model output at model time u(t) = ∫₀ᵗ n/n̄ dt' = t + a T_f/(2π) (1 − cos(2π t / T_f)), and the
//!   tach pulse m is at u⁻¹(m Z T_m). This is the *quasi-static kinematic* approximation: the
//!   shaft angles, hence every order, follow the fluctuating speed exactly (so order tracking with
//!   the tach removes the fluctuation), but the dynamics are those at n̄ — amplitudes do not
//!   scale with speed and resonances do not move. It is sound for a slow fluctuation
//!   (T_f ≫ the response's settling time) of a few percent. The filter cutoff is lowered by
//!   1/(1 + a) so that content pushed up in frequency by the fast phases still does not alias.
//!
//! # Time base
//! All times (sample times and tach pulses) are *physical time since the model's t = 0* (without
//! fluctuation that is model time). Sample k of a stream is at t = t0 + k / f_s, where t0 is the
//! end of the skipped transient (`transient_mesh_periods` mesh periods, by default the model's
//! `[sim]` value; physical time u⁻¹(N_tr T_m) with fluctuation) or 0 when the transient is not
//! skipped. With `skip_transient = false` the model output before t = 0 is taken as its value at
//! t = 0 (the filter reaches 1024 model steps, 4.7 ms, into the past).
//!
//! # Resampler delay
//! Output k of rubato's sinc resampler is the band-limited input at input position
//! idx_k + L/2 − 1 + 1/F (L the filter length, F the oversampling of its sinc table, idx_k
//! rubato's running input index; from rubato 4.0's index and sinc-table layout, confirmed by the
//! pure-tone test to a small fraction of a model step). The stream sets the resample ratio of
//! every 64-sample chunk (start and end of a linear ramp of the step size) so that this position
//! lands on the model time of the wanted DAQ sample, chunk end exactly and within the chunk to
//! third order in the speed variation (≈ 6 ns for a 5 % fluctuation with a 0.2 s period, far
//! less for slower ones; nothing at constant speed); the filter delay is compensated exactly, no
//! offset remains. The first chunks, whose filter still reaches into rubato's zero-filled start, are
//! discarded (the model is run from further back so that the first kept sample is at t0).
//!
//! # Streaming
//! [`SensorStream`] owns the model state, its clock and the resampler state and yields
//! consecutive [`SensorBlock`]s of any size; the internal processing is in fixed chunks and the
//! noise is drawn sample by sample in channel order, so the concatenated blocks are bit-identical
//! to the one-shot [`acquire`] whatever the block sizes.

use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rubato::audioadapter_buffers::direct::SequentialSliceOfVecs;
use rubato::{
    Adjustable, Async, FixedAsync, Resampler, SincInterpolationParameters, SincInterpolationType,
    WindowFunction,
};
use serde::{Deserialize, Serialize};

use super::error::SensorError;
use crate::model::excitation::Clock;
use crate::model::{GearModel, ObservationSi, State};

/// The default DAQ sampling rate (Hz).
pub const DEFAULT_FS_HZ: f64 = 25_600.0;

/// The default channel: pinion-housing radial acceleration along x.
pub const DEFAULT_CHANNEL: &str = "acc_pinion_x_mps2";

/// DAQ samples per resampler call (rubato chunk, fixed output size).
const CHUNK: usize = 64;
/// Filter length in model samples per DAQ sample (2048 taps at 216.5 kHz → 25.6 kHz).
const SINC_TAPS_PER_STEP: f64 = 242.0;
/// Shortest filter.
const MIN_SINC_LEN: usize = 256;
/// Most model steps per DAQ sample. The filter and its table grow with the ratio (16 · 242
/// entries per step: 127 MB at this limit), so a DAQ rate far below the model's is refused
/// rather than allocated.
const MAX_STEPS_PER_OUTPUT: f64 = 4096.0;
/// Cutoff relative to the lower of the two Nyquist frequencies, before the fluctuation margin.
const CUTOFF: f64 = 0.9;
/// The window of the sinc.
const WINDOW: WindowFunction = WindowFunction::BlackmanHarris2;

/// One measured quantity, named as `geartwin simulate` names its time-series columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Channel {
    /// Wheel-housing acceleration ẍ1 (m/s²).
    AccWheelX,
    /// Wheel-housing acceleration ÿ1 (m/s²).
    AccWheelY,
    /// Wheel-housing acceleration z̈1 (axial, m/s²).
    AccWheelZ,
    /// Pinion-housing acceleration ẍ2 (radial, closest to the line of action; m/s²).
    AccPinionX,
    /// Pinion-housing acceleration ÿ2 (m/s²).
    AccPinionY,
    /// Pinion-housing acceleration z̈2 (axial, m/s²).
    AccPinionZ,
    /// Measured transmission error r_b1 θ1 − r_b2 θ2 (m), as encoders on both shafts give it.
    TransmissionError,
    /// Dynamic transmission error p along the line of action (m); not directly measurable.
    Dte,
}

impl Channel {
    /// Every channel, in the column order of `geartwin simulate`.
    pub const ALL: [Channel; 8] = [
        Channel::AccWheelX,
        Channel::AccWheelY,
        Channel::AccWheelZ,
        Channel::AccPinionX,
        Channel::AccPinionY,
        Channel::AccPinionZ,
        Channel::TransmissionError,
        Channel::Dte,
    ];

    /// The column name, e.g. `acc_pinion_x_mps2`.
    pub fn name(self) -> &'static str {
        match self {
            Channel::AccWheelX => "acc_wheel_x_mps2",
            Channel::AccWheelY => "acc_wheel_y_mps2",
            Channel::AccWheelZ => "acc_wheel_z_mps2",
            Channel::AccPinionX => "acc_pinion_x_mps2",
            Channel::AccPinionY => "acc_pinion_y_mps2",
            Channel::AccPinionZ => "acc_pinion_z_mps2",
            Channel::TransmissionError => "transmission_error_m",
            Channel::Dte => "dte_m",
        }
    }

    /// The unit of the samples: `m/s^2` or `m`.
    pub fn unit(self) -> &'static str {
        match self {
            Channel::TransmissionError | Channel::Dte => "m",
            _ => "m/s^2",
        }
    }

    /// The channel of a column name; [`SensorError::UnknownChannel`] lists the known names.
    pub fn from_name(name: &str) -> Result<Self, SensorError> {
        Channel::ALL
            .into_iter()
            .find(|c| c.name() == name)
            .ok_or_else(|| SensorError::UnknownChannel {
                name: name.to_string(),
                known: Channel::ALL.map(Channel::name).join(", "),
            })
    }

    /// The channel's value in one SI observation of the model.
    #[inline]
    pub fn value(self, obs: &ObservationSi) -> f64 {
        match self {
            Channel::AccWheelX => obs.acceleration_mps2[0],
            Channel::AccWheelY => obs.acceleration_mps2[1],
            Channel::AccWheelZ => obs.acceleration_mps2[2],
            Channel::AccPinionX => obs.acceleration_mps2[3],
            Channel::AccPinionY => obs.acceleration_mps2[4],
            Channel::AccPinionZ => obs.acceleration_mps2[5],
            Channel::TransmissionError => obs.transmission_error_m,
            Channel::Dte => obs.dte_m,
        }
    }
}

impl fmt::Display for Channel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Channel {
    type Err = SensorError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Channel::from_name(s)
    }
}

/// A slow sinusoidal fluctuation of the shaft speed, n(t) = n̄ (1 + a sin(2π t / T_f)), applied
/// as a quasi-static time warp of the constant-speed model output (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpeedFluctuation {
    /// a: the relative amplitude of the speed fluctuation, 0 ≤ a < 0.5.
    pub amplitude_fraction: f64,
    /// T_f: its period (s), > 0.
    pub period_s: f64,
}

impl SpeedFluctuation {
    /// n(t) / n̄ = 1 + a sin(2π t / T_f).
    pub fn speed_factor(&self, t_s: f64) -> f64 {
        1.0 + self.amplitude_fraction * (2.0 * PI * t_s / self.period_s).sin()
    }

    /// The model (constant-speed) time reached at physical time t:
    /// u(t) = ∫₀ᵗ n/n̄ dt' = t + a T_f/(2π) (1 − cos(2π t / T_f)).
    pub fn model_time(&self, t_s: f64) -> f64 {
        let w = 2.0 * PI / self.period_s;
        t_s + self.amplitude_fraction / w * (1.0 - (w * t_s).cos())
    }

    /// The physical time at which model time u is reached, u⁻¹ (Newton's method; u' ≥ 1 − a > 0).
    pub fn physical_time(&self, u_s: f64) -> f64 {
        let mut t = u_s;
        for _ in 0..60 {
            let dt = (self.model_time(t) - u_s) / self.speed_factor(t);
            t -= dt;
            if dt.abs() <= 1e-15 * t.abs().max(1e-3) {
                break;
            }
        }
        t
    }

    fn validate(&self) -> Result<(), SensorError> {
        let a = self.amplitude_fraction;
        if !(a.is_finite() && (0.0..0.5).contains(&a)) {
            return Err(invalid(
                "speed_fluctuation.amplitude_fraction",
                format!("must be in [0, 0.5), got {a}"),
            ));
        }
        let p = self.period_s;
        if !(p.is_finite() && p > 0.0) {
            return Err(invalid(
                "speed_fluctuation.period_s",
                format!("must be finite and > 0, got {p}"),
            ));
        }
        Ok(())
    }
}

/// Physical time ↔ model time, the identity without a fluctuation.
#[derive(Debug, Clone, Copy, PartialEq)]
struct TimeWarp(Option<SpeedFluctuation>);

impl TimeWarp {
    fn model_time(&self, t_s: f64) -> f64 {
        self.0.map_or(t_s, |f| f.model_time(t_s))
    }
    fn physical_time(&self, u_s: f64) -> f64 {
        self.0.map_or(u_s, |f| f.physical_time(u_s))
    }
    fn amplitude(&self) -> f64 {
        self.0.map_or(0.0, |f| f.amplitude_fraction)
    }
}

/// How the DAQ samples the model (see the module docs for every field's model).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorConfig {
    /// DAQ sampling rate f_s (Hz), > 0.
    pub fs_hz: f64,
    /// Channel names (see [`Channel::name`]), at least one, no repeats.
    pub channels: Vec<String>,
    /// Noise as an SNR (dB) relative to each channel's signal variance over the calibration
    /// window; exclusive with `noise_rms`.
    pub snr_db: Option<f64>,
    /// Noise as an absolute RMS per channel, in the channel's unit (one value per channel, ≥ 0);
    /// exclusive with `snr_db`.
    pub noise_rms: Option<Vec<f64>>,
    /// Length (s) of the window at the start of the record over which the signal power for
    /// `snr_db` is estimated; by default one forcing period or one wheel revolution, whichever is
    /// longer.
    pub snr_window_s: Option<f64>,
    /// Seed of the noise generator (`StdRng`); the same seed gives the same samples.
    pub seed: u64,
    /// Optional slow speed fluctuation (time warp).
    pub speed_fluctuation: Option<SpeedFluctuation>,
    /// Skip the transient before the first sample (default true).
    pub skip_transient: bool,
    /// Mesh periods of transient to skip; `None` = the model's `sim.transient_mesh_periods`.
    pub transient_mesh_periods: Option<u32>,
    /// Anti-alias filter length in taps per model step; `None` = the measurement-grade default
    /// (242, about 2000 taps at 25.6 kHz). The twin's running prediction, which only needs RMS
    /// and the mesh-frequency amplitude, uses a shorter filter (at least 256 taps).
    #[serde(default)]
    pub anti_alias_taps_per_step: Option<f64>,
}

impl Default for SensorConfig {
    /// 25.6 kHz, `acc_pinion_x_mps2`, no noise, no fluctuation, transient skipped, seed 0.
    fn default() -> Self {
        SensorConfig {
            fs_hz: DEFAULT_FS_HZ,
            channels: vec![DEFAULT_CHANNEL.to_string()],
            snr_db: None,
            noise_rms: None,
            snr_window_s: None,
            seed: 0,
            speed_fluctuation: None,
            skip_transient: true,
            transient_mesh_periods: None,
            anti_alias_taps_per_step: None,
        }
    }
}

impl SensorConfig {
    /// Checks every field and returns the parsed channels.
    pub fn validate(&self) -> Result<Vec<Channel>, SensorError> {
        if let Some(t) = self.anti_alias_taps_per_step {
            if !(t.is_finite() && t > 0.0) {
                return Err(invalid(
                    "anti_alias_taps_per_step",
                    format!("must be finite and > 0, got {t}"),
                ));
            }
        }
        if !(self.fs_hz.is_finite() && self.fs_hz > 0.0) {
            return Err(invalid(
                "fs_hz",
                format!("must be finite and > 0, got {}", self.fs_hz),
            ));
        }
        if self.channels.is_empty() {
            return Err(invalid("channels", "at least one channel is needed".into()));
        }
        let mut channels = Vec::with_capacity(self.channels.len());
        for name in &self.channels {
            let c = Channel::from_name(name)?;
            if channels.contains(&c) {
                return Err(invalid("channels", format!("`{name}` is listed twice")));
            }
            channels.push(c);
        }
        match (self.snr_db, &self.noise_rms) {
            (Some(_), Some(_)) => {
                return Err(invalid(
                    "noise_rms",
                    "set either snr_db or noise_rms, not both".into(),
                ))
            }
            (Some(snr), None) if !snr.is_finite() => {
                return Err(invalid("snr_db", format!("must be finite, got {snr}")))
            }
            (None, Some(rms)) => {
                if rms.len() != channels.len() {
                    return Err(invalid(
                        "noise_rms",
                        format!(
                            "needs one value per channel ({}), got {}",
                            channels.len(),
                            rms.len()
                        ),
                    ));
                }
                if let Some(v) = rms.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
                    return Err(invalid(
                        "noise_rms",
                        format!("must be finite and >= 0, got {v}"),
                    ));
                }
            }
            _ => {}
        }
        if let Some(w) = self.snr_window_s {
            if !(w.is_finite() && w > 0.0) {
                return Err(invalid(
                    "snr_window_s",
                    format!("must be finite and > 0, got {w}"),
                ));
            }
        }
        if let Some(f) = &self.speed_fluctuation {
            f.validate()?;
        }
        Ok(channels)
    }
}

fn invalid(field: &'static str, reason: String) -> SensorError {
    SensorError::InvalidSetting { field, reason }
}

fn resampler_error(e: impl fmt::Display) -> SensorError {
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
trait GridSource {
    /// Prepares to deliver grid sample `first` next (`first` may be negative).
    fn start_at(&mut self, first: i64);
    /// Writes the next `n` grid samples (indices `first`, `first + 1`, …) of every channel into
    /// `buf[c][..n]`.
    fn fill(&mut self, first: i64, buf: &mut [Vec<f64>], n: usize);
}

/// The gear model as a grid source: the state, its clock, the channels.
struct ModelSource {
    model: GearModel,
    x: State,
    clock: Clock,
    next_step: u64,
    channels: Vec<Channel>,
    /// The channels at t = 0, held for negative grid indices.
    hold: Vec<f64>,
}

impl ModelSource {
    fn new(model: GearModel, channels: Vec<Channel>) -> Self {
        let x = model.initial_state();
        let clock = model.clock_at_step(0);
        let obs = model.to_si(&model.observe(&x, &clock));
        let hold = channels.iter().map(|c| c.value(&obs)).collect();
        ModelSource {
            model,
            x,
            clock,
            next_step: 0,
            channels,
            hold,
        }
    }
}

impl GridSource for ModelSource {
    fn start_at(&mut self, first: i64) {
        let target = first.max(0) as u64;
        while self.next_step < target {
            self.model.step(&mut self.x, &mut self.clock);
            self.next_step += 1;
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
            let obs = self.model.step(&mut self.x, &mut self.clock);
            self.next_step += 1;
            let si = self.model.to_si(&obs);
            for (b, c) in buf.iter_mut().zip(&self.channels) {
                b[i] = c.value(&si);
            }
        }
    }
}

/// rubato's asynchronous sinc resampler from the model grid to DAQ times t0 + j/f_s (physical),
/// with the exact delay compensation and the time warp of the module docs.
struct DaqResampler<S: GridSource> {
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
    info: ResamplerInfo,
}

impl<S: GridSource> DaqResampler<S> {
    /// A resampler from the grid of step `h` (s) to `fs` (Hz) whose first kept output is at
    /// physical time `t0`.
    fn new(
        source: S,
        n_channels: usize,
        h: f64,
        fs: f64,
        t0: f64,
        warp: TimeWarp,
        taps_per_step: f64,
    ) -> Result<Self, SensorError> {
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
            .max(MIN_SINC_LEN)
            .next_multiple_of(8);
        let oversampling =
            ((1024.0 * ratio).ceil().clamp(16.0, 256.0) as usize).next_power_of_two();
        let f_cutoff = CUTOFF / (1.0 + a);
        let params = SincInterpolationParameters::new(sinc_len, WINDOW)
            .f_cutoff(f_cutoff as f32)
            .oversampling_factor(oversampling)
            .interpolation(SincInterpolationType::Linear);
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
        let u_before = warp.model_time(me.output_time(-1));
        me.grid_origin = (u_before / h - tap_offset + (sinc_len as f64 - 1.0)).round() as i64;
        me.source.start_at(me.grid_origin);
        Ok(me)
    }

    /// Physical time of rubato output k (k < warmup: before t0).
    fn output_time(&self, k: i64) -> f64 {
        self.t0 + (k - self.warmup as i64) as f64 / self.fs
    }

    /// rubato's (global) input index at which output k must be taken.
    fn ideal_index(&self, k: i64) -> f64 {
        let u = self.warp.model_time(self.output_time(k));
        u / self.h - self.grid_origin as f64 - self.tap_offset
    }

    /// Resamples one chunk into `outbuf` (outputs `produced .. produced + CHUNK`).
    fn process_chunk(&mut self) -> Result<(), SensorError> {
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
    fn next_chunk(&mut self) -> Result<&[Vec<f64>], SensorError> {
        while self.produced < self.warmup {
            self.process_chunk()?;
        }
        self.process_chunk()?;
        Ok(&self.outbuf)
    }
}

/// A block of consecutive DAQ samples, as the real-time rig publishes it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SensorBlock {
    /// Index of the block's first sample in its stream.
    pub first_index: u64,
    /// Time (s) of the block's first sample; sample k is at `t0_s + k / fs_hz`.
    pub t0_s: f64,
    /// Sampling rate (Hz).
    pub fs_hz: f64,
    /// The channels, in the order of `samples`.
    pub channels: Vec<Channel>,
    /// Samples per channel, in the channel's unit.
    pub samples: Vec<Vec<f64>>,
    /// Pinion tach pulses (s) with `t0_s ≤ t < t0_s + len / fs_hz`.
    pub pinion_tach_s: Vec<f64>,
    /// Wheel tach pulses (s) in the same interval.
    pub wheel_tach_s: Vec<f64>,
}

impl SensorBlock {
    /// Samples per channel.
    pub fn len(&self) -> usize {
        self.samples.first().map_or(0, Vec::len)
    }

    /// True when the block has no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Time (s) of sample k of the block.
    pub fn time_s(&self, k: usize) -> f64 {
        self.t0_s + k as f64 / self.fs_hz
    }

    /// The samples of one channel, if recorded.
    pub fn channel(&self, channel: Channel) -> Option<&[f64]> {
        let i = self.channels.iter().position(|c| *c == channel)?;
        Some(&self.samples[i])
    }
}

/// A whole acquisition (see [`acquire`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SensorRecord {
    /// Sampling rate (Hz).
    pub fs_hz: f64,
    /// Time (s) of sample 0 (since the model's t = 0); sample k is at `t0_s + k / fs_hz`.
    pub t0_s: f64,
    /// The channels, in the order of `samples`.
    pub channels: Vec<Channel>,
    /// Samples per channel, in the channel's unit.
    pub samples: Vec<Vec<f64>>,
    /// Pinion tach pulses (s) inside the record.
    pub pinion_tach_s: Vec<f64>,
    /// Wheel tach pulses (s) inside the record.
    pub wheel_tach_s: Vec<f64>,
    /// The noise RMS that was added to each channel (0 without noise).
    pub noise_rms: Vec<f64>,
    /// The resampler as built.
    pub resampler: ResamplerInfo,
}

impl SensorRecord {
    /// Samples per channel.
    pub fn len(&self) -> usize {
        self.samples.first().map_or(0, Vec::len)
    }

    /// True when the record has no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Time (s) of sample k.
    pub fn time_s(&self, k: usize) -> f64 {
        self.t0_s + k as f64 / self.fs_hz
    }

    /// The samples of one channel, if recorded.
    pub fn channel(&self, channel: Channel) -> Option<&[f64]> {
        let i = self.channels.iter().position(|c| *c == channel)?;
        Some(&self.samples[i])
    }
}

/// Next tach pulse of one shaft: pulse m is at model time m · period.
#[derive(Debug, Clone, Copy)]
struct Tach {
    period_s: f64,
    next: i64,
}

impl Tach {
    /// The first pulse at or after physical time t0.
    fn new(period_s: f64, t0: f64, warp: &TimeWarp) -> Self {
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

    fn time(&self, m: i64, warp: &TimeWarp) -> f64 {
        warp.physical_time(m as f64 * self.period_s)
    }

    /// Appends the pulses before `end` to `out`.
    fn collect_before(&mut self, end: f64, warp: &TimeWarp, out: &mut Vec<f64>) {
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
    stage: DaqResampler<ModelSource>,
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
        let channels = config.validate()?;
        let warp = TimeWarp(config.speed_fluctuation);
        let spm = model.steps_per_mesh();
        let h = model.derived.step_s;
        let mesh_period = model.derived.speeds.mesh_period_s;
        let transient = u64::from(
            config
                .transient_mesh_periods
                .unwrap_or(model.config.sim.transient_mesh_periods),
        );
        let t0 = if config.skip_transient {
            warp.physical_time(model.time_s(transient * spm))
        } else {
            0.0
        };
        let pinion_period = f64::from(model.config.pinion.teeth) * mesh_period;
        let wheel_period = f64::from(model.config.wheel.teeth) * mesh_period;
        let calibration_s = config.snr_window_s.unwrap_or_else(|| {
            let forcing = f64::from(model.derived.forcing_mesh_periods) * mesh_period;
            forcing.max(wheel_period)
        });
        let source = ModelSource::new(model, channels.clone());
        let taps = config
            .anti_alias_taps_per_step
            .unwrap_or(SINC_TAPS_PER_STEP);
        let stage = DaqResampler::new(source, channels.len(), h, config.fs_hz, t0, warp, taps)?;
        let n_ch = channels.len();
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
            pinion: Tach::new(pinion_period, t0, &warp),
            wheel: Tach::new(wheel_period, t0, &warp),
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
        let n_ch = self.channels.len();
        block.first_index = self.emitted;
        block.t0_s = self.next_time_s();
        block.fs_hz = self.fs;
        block.channels.clear();
        block.channels.extend_from_slice(&self.channels);
        block.samples.resize_with(n_ch, Vec::new);
        for (out, q) in block.samples.iter_mut().zip(&self.queue) {
            out.clear();
            out.extend_from_slice(&q[self.head..self.head + n]);
        }
        if self.noisy {
            for j in 0..n {
                for (out, rms) in block.samples.iter_mut().zip(&self.noise_rms) {
                    let z: f64 = self.rng.sample(StandardNormal);
                    out[j] += rms * z;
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
    fn fill_queue(&mut self, n: usize) -> Result<(), SensorError> {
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

/// Variance (mean removed, 1/N) by two passes.
fn variance(x: &[f64]) -> f64 {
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
    if !(duration_s.is_finite() && duration_s >= 0.0) {
        return Err(invalid(
            "duration_s",
            format!("must be finite and >= 0, got {duration_s}"),
        ));
    }
    let mut stream = SensorStream::new(model.clone(), config)?;
    let total = (duration_s * stream.fs).round() as usize;
    let n_ch = stream.channels.len();
    let mut record = SensorRecord {
        fs_hz: stream.fs,
        t0_s: stream.t0,
        channels: stream.channels.clone(),
        samples: vec![Vec::with_capacity(total); n_ch],
        pinion_tach_s: Vec::new(),
        wheel_tach_s: Vec::new(),
        noise_rms: stream.noise_rms.clone(),
        resampler: stream.stage.info,
    };
    let mut block = SensorBlock::default();
    let mut left = total;
    while left > 0 {
        let n = left.min(16 * CHUNK);
        stream.next_block_into(n, &mut block)?;
        for (r, b) in record.samples.iter_mut().zip(&block.samples) {
            r.extend_from_slice(b);
        }
        record.pinion_tach_s.extend_from_slice(&block.pinion_tach_s);
        record.wheel_tach_s.extend_from_slice(&block.wheel_tach_s);
        left -= n;
    }
    Ok(record)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::spectrum::{amplitude_spectrum, SpectrumOptions};
    use crate::model::Config;

    /// A pure tone on the model grid (in model time).
    struct Tone {
        h: f64,
        f: f64,
    }

    impl GridSource for Tone {
        fn start_at(&mut self, _first: i64) {}
        fn fill(&mut self, first: i64, buf: &mut [Vec<f64>], n: usize) {
            for (i, v) in buf[0][..n].iter_mut().enumerate() {
                *v = (2.0 * PI * self.f * (first + i as i64) as f64 * self.h).sin();
            }
        }
    }

    const H: f64 = 60.0 / (1015.0 * 25.0 * 512.0);

    /// Max |y_j − sin(2π f u(t_j))| and RMS of y over `chunks` chunks of a tone at `f`.
    fn tone_through_resampler(f: f64, warp: TimeWarp, chunks: usize) -> (f64, f64) {
        let t0 = 0.05;
        let mut r = DaqResampler::new(
            Tone { h: H, f },
            1,
            H,
            DEFAULT_FS_HZ,
            t0,
            warp,
            SINC_TAPS_PER_STEP,
        )
        .unwrap();
        let (mut max_err, mut sum_sq, mut n) = (0.0f64, 0.0, 0usize);
        for _ in 0..chunks {
            let out = r.next_chunk().unwrap()[0].clone();
            for y in out {
                let t = t0 + n as f64 / DEFAULT_FS_HZ;
                let exact = (2.0 * PI * f * warp.model_time(t)).sin();
                max_err = max_err.max((y - exact).abs());
                sum_sq += y * y;
                n += 1;
            }
        }
        (max_err, (sum_sq / n as f64).sqrt())
    }

    #[test]
    fn pass_band_tone_keeps_amplitude_and_timing() {
        let mut worst = 0.0f64;
        for f in [50.0, 422.916_666, 1000.0, 3000.0, 6000.0, 9000.0, 10_000.0] {
            let (err, _) = tone_through_resampler(f, TimeWarp(None), 40);
            eprintln!("pass band {f:>9.3} Hz: max |error| = {err:.3e} of unit amplitude");
            // An amplitude error ε or a timing error δ shows as ε or 2πfδ: 0.5 % covers both.
            assert!(err < 5e-3, "{f} Hz: {err}");
            worst = worst.max(err);
        }
        // Far better than asked: the pass band is flat and the delay compensation exact.
        assert!(worst < 1e-4, "{worst}");
        let (err, _) = tone_through_resampler(10_500.0, TimeWarp(None), 40);
        eprintln!("pass band edge 10500 Hz: max |error| = {err:.3e}");
    }

    #[test]
    fn tones_above_the_output_nyquist_are_attenuated_60_db() {
        for f in [
            12_900.0, 13_500.0, 15_000.0, 20_000.0, 25_000.0, 51_200.0, 100_000.0,
        ] {
            let (_, rms) = tone_through_resampler(f, TimeWarp(None), 40);
            let att_db = 20.0 * (rms * 2f64.sqrt()).log10();
            eprintln!("stop band {f:>8.0} Hz: {att_db:.1} dB");
            assert!(att_db < -60.0, "{f} Hz: {att_db} dB");
        }
    }

    #[test]
    fn warped_tone_lands_on_the_warped_times() {
        let warp = TimeWarp(Some(SpeedFluctuation {
            amplitude_fraction: 0.05,
            period_s: 0.2,
        }));
        for f in [422.916_666, 2000.0, 8000.0] {
            let (err, _) = tone_through_resampler(f, warp, 60);
            let timing_ns = err / (2.0 * PI * f) * 1e9;
            eprintln!("warped tone {f:>9.3} Hz: max |error| = {err:.3e} (≈ {timing_ns:.1} ns)");
            // A 5 % fluctuation over 0.2 s (fast): the steered positions stay within 20 ns of
            // u(t) (a 1/230 of a model step).
            assert!(timing_ns < 20.0, "{f} Hz: {err}");
        }
    }

    fn paper_model(overrides: &[&str]) -> GearModel {
        GearModel::new(&Config::paper().with_overrides(overrides).unwrap()).unwrap()
    }

    /// Exact DFT amplitude 2|X_k|/N at bin k.
    fn dft_amplitude(x: &[f64], k: usize) -> f64 {
        let n = x.len() as f64;
        let (mut re, mut im) = (0.0, 0.0);
        for (i, v) in x.iter().enumerate() {
            let ph = 2.0 * PI * (k as f64) * (i as f64) / n;
            re += v * ph.cos();
            im -= v * ph.sin();
        }
        2.0 * (re * re + im * im).sqrt() / n
    }

    #[test]
    fn pinion_acceleration_peaks_at_mesh_harmonics_with_the_model_amplitude() {
        let model = paper_model(&[]);
        let fm = model.derived.speeds.mesh_hz;
        assert!((fm - 422.92).abs() < 0.01);
        let n = 1 << 16;
        let rec = acquire(&model, n as f64 / DEFAULT_FS_HZ, &SensorConfig::default()).unwrap();
        assert_eq!(rec.len(), n);
        let x = rec.channel(Channel::AccPinionX).unwrap();
        let spec = amplitude_spectrum(x, rec.fs_hz, &SpectrumOptions::default()).unwrap();
        let df = spec.bin_width();
        // The largest line (above 50 Hz) is a mesh harmonic, and every harmonic's peak is
        // within one bin of h·f_m.
        let (kmax, _) = spec
            .amplitudes
            .iter()
            .enumerate()
            .skip((50.0 / df) as usize)
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap();
        let h_of_max = (kmax as f64 * df / fm).round();
        assert!(
            (kmax as f64 - h_of_max * fm / df).abs() <= 1.0,
            "largest line at {} Hz",
            kmax as f64 * df
        );
        for h in 1..=5 {
            let peak = spec.peak_near(h as f64 * fm, 3).unwrap();
            let expected_bin = h as f64 * fm / df;
            eprintln!(
                "mesh harmonic {h}: peak bin {} (expected {expected_bin:.2}), {:.4} m/s²",
                peak.bin, peak.interpolated_amplitude
            );
            assert!((peak.bin as f64 - expected_bin).abs() <= 1.0);
        }
        // The mesh line's amplitude against an exact DFT of the model output over whole
        // forcing periods (1000 mesh periods) of the same steady state.
        let spm = model.steps_per_mesh();
        let mut x_state = model.initial_state();
        let mut clock = model.clock_at_step(0);
        let transient = u64::from(model.config.sim.transient_mesh_periods) * spm;
        for _ in 0..transient {
            model.step(&mut x_state, &mut clock);
        }
        let periods = 1000;
        let model_rate: Vec<f64> = (0..periods * spm)
            .map(|_| {
                let obs = model.step(&mut x_state, &mut clock);
                model.to_si(&obs).acceleration_mps2[3]
            })
            .collect();
        let exact = dft_amplitude(&model_rate, periods as usize);
        let daq = spec.peak_near(fm, 2).unwrap().interpolated_amplitude;
        let rel = (daq - exact).abs() / exact;
        eprintln!(
            "mesh line: DAQ {daq:.6} m/s², model-rate exact DFT {exact:.6} m/s², rel {rel:.2e}"
        );
        assert!(rel < 0.01, "{daq} vs {exact}");
    }

    #[test]
    fn tach_intervals_are_the_shaft_periods() {
        let model = paper_model(&[]);
        let tm = model.derived.speeds.mesh_period_s;
        let rec = acquire(&model, 2.0, &SensorConfig::default()).unwrap();
        let (p, w) = (25.0 * tm, 100.0 * tm);
        assert!(rec.pinion_tach_s.len() >= 33 && rec.wheel_tach_s.len() >= 8);
        for (pulses, period) in [(&rec.pinion_tach_s, p), (&rec.wheel_tach_s, w)] {
            for d in pulses.windows(2) {
                assert!(
                    (d[1] - d[0] - period).abs() < 1e-9,
                    "{} vs {period}",
                    d[1] - d[0]
                );
            }
            // At the exact revolution instants m·Z·T_m, and inside the record.
            for t in pulses.iter() {
                let m = t / period;
                assert!((m - m.round()).abs() * period < 1e-9);
                assert!(*t >= rec.t0_s && *t < rec.time_s(rec.len()));
            }
        }
        // Samples start at the end of the transient, in model time.
        assert!((rec.t0_s - 600.0 * tm).abs() < 1e-12);
    }

    #[test]
    fn transient_setting_moves_the_first_sample() {
        let model = paper_model(&[]);
        let tm = model.derived.speeds.mesh_period_s;
        let from_start = SensorConfig {
            skip_transient: false,
            channels: vec!["dte_m".into()],
            ..SensorConfig::default()
        };
        let rec = acquire(&model, 0.1, &from_start).unwrap();
        assert_eq!(rec.t0_s, 0.0);
        assert_eq!(rec.pinion_tach_s[0], 0.0, "t = 0 is a revolution start");
        assert_eq!(rec.wheel_tach_s[0], 0.0);
        // Before the model starts the DTE is held at its initial (static) value.
        let static_dte = model.derived.static_dte_m;
        assert!(
            (rec.samples[0][0] / static_dte - 1.0).abs() < 0.05,
            "{}",
            rec.samples[0][0]
        );
        let short = SensorConfig {
            transient_mesh_periods: Some(100),
            ..SensorConfig::default()
        };
        let rec = acquire(&model, 0.1, &short).unwrap();
        assert!((rec.t0_s - 100.0 * tm).abs() < 1e-12);
        assert!(rec.samples[0].iter().all(|v| v.is_finite()));
    }

    #[test]
    fn tach_follows_the_speed_fluctuation() {
        let model = paper_model(&[]);
        let (a, tf) = (0.05, 0.4);
        let cfg = SensorConfig {
            speed_fluctuation: Some(SpeedFluctuation {
                amplitude_fraction: a,
                period_s: tf,
            }),
            ..SensorConfig::default()
        };
        let rec = acquire(&model, 2.0, &cfg).unwrap();
        let rpm = 1015.0;
        let mut worst = 0.0f64;
        for d in rec.pinion_tach_s.windows(2) {
            let measured = 60.0 / (d[1] - d[0]);
            let mid = 0.5 * (d[0] + d[1]);
            let expected = rpm * (1.0 + a * (2.0 * PI * mid / tf).sin());
            worst = worst.max((measured / expected - 1.0).abs());
        }
        eprintln!("tach speed vs n̄(1 + a sin): worst relative deviation {worst:.2e}");
        assert!(worst < 0.005, "{worst}");
    }

    #[test]
    fn order_tracking_with_the_tach_removes_the_fluctuation() {
        use crate::diagnostics::order::{order_track, OrderTrackConfig};
        use crate::diagnostics::sidebands::AmplitudeSpectrum as LineSpectrum;
        use crate::diagnostics::tach::{validate_pulses, TachConfig};
        use crate::diagnostics::tsa::tsa_of;
        let model = paper_model(&[]);
        let mesh_order_amplitude = |cfg: &SensorConfig| {
            let rec = acquire(&model, 3.0, cfg).unwrap();
            let tach = validate_pulses(&rec.pinion_tach_s, &TachConfig::default()).unwrap();
            let x = rec.channel(Channel::AccPinionX).unwrap();
            let angle =
                order_track(x, rec.fs_hz, rec.t0_s, &tach, &OrderTrackConfig::default()).unwrap();
            let tsa = tsa_of(&angle, None).unwrap();
            let spec = LineSpectrum::from_tsa(&tsa.signal, 1).unwrap();
            (spec.amplitudes[25], rec)
        };
        let (steady, _) = mesh_order_amplitude(&SensorConfig::default());
        let fluct = SensorConfig {
            speed_fluctuation: Some(SpeedFluctuation {
                amplitude_fraction: 0.05,
                period_s: 0.5,
            }),
            ..SensorConfig::default()
        };
        let (tracked, rec) = mesh_order_amplitude(&fluct);
        let fm = model.derived.speeds.mesh_hz;
        let spec = amplitude_spectrum(
            rec.channel(Channel::AccPinionX).unwrap(),
            rec.fs_hz,
            &SpectrumOptions::default(),
        )
        .unwrap();
        let smeared = spec.peak_near(fm, 2).unwrap().interpolated_amplitude;
        eprintln!(
            "mesh order 25: steady {steady:.5}, fluctuating + order tracked {tracked:.5}; \
             plain spectrum at f_m with fluctuation {smeared:.5}"
        );
        assert!(
            (tracked / steady - 1.0).abs() < 0.01,
            "{tracked} vs {steady}"
        );
        assert!(
            smeared < 0.5 * steady,
            "the fluctuation should smear the plain spectrum"
        );
    }

    #[test]
    fn noise_has_the_requested_snr_and_is_reproducible() {
        let model = paper_model(&[]);
        let clean_cfg = SensorConfig {
            channels: vec!["acc_pinion_x_mps2".into(), "transmission_error_m".into()],
            ..SensorConfig::default()
        };
        let duration = 4.0;
        let clean = acquire(&model, duration, &clean_cfg).unwrap();
        for snr_db in [20.0, 0.0] {
            let cfg = SensorConfig {
                snr_db: Some(snr_db),
                seed: 7,
                ..clean_cfg.clone()
            };
            let noisy = acquire(&model, duration, &cfg).unwrap();
            for c in 0..2 {
                let noise: Vec<f64> = noisy.samples[c]
                    .iter()
                    .zip(&clean.samples[c])
                    .map(|(a, b)| a - b)
                    .collect();
                let measured = 10.0 * (variance(&clean.samples[c]) / variance(&noise)).log10();
                eprintln!(
                    "{}: requested SNR {snr_db} dB, measured {measured:.3} dB",
                    clean.channels[c]
                );
                assert!((measured - snr_db).abs() < 0.3, "{measured} vs {snr_db}");
                let mean = noise.iter().sum::<f64>() / noise.len() as f64;
                assert!(mean.abs() < 0.05 * noisy.noise_rms[c]);
            }
            let again = acquire(&model, duration, &cfg).unwrap();
            assert_eq!(again.samples, noisy.samples, "same seed, same samples");
            let other = acquire(&model, duration, &SensorConfig { seed: 8, ..cfg }).unwrap();
            assert_ne!(
                other.samples[0], noisy.samples[0],
                "other seed, other noise"
            );
        }
        // Absolute noise RMS.
        let cfg = SensorConfig {
            noise_rms: Some(vec![0.5, 1e-7]),
            seed: 3,
            ..clean_cfg.clone()
        };
        let noisy = acquire(&model, duration, &cfg).unwrap();
        for (c, want) in [0.5, 1e-7].into_iter().enumerate() {
            let noise: Vec<f64> = noisy.samples[c]
                .iter()
                .zip(&clean.samples[c])
                .map(|(a, b)| a - b)
                .collect();
            let rms = variance(&noise).sqrt();
            assert!((rms / want - 1.0).abs() < 0.01, "{rms} vs {want}");
        }
    }

    #[test]
    fn blocks_of_any_size_concatenate_to_the_one_shot_record() {
        let model = paper_model(&[]);
        let cfg = SensorConfig {
            channels: vec![
                "acc_pinion_x_mps2".into(),
                "acc_wheel_z_mps2".into(),
                "dte_m".into(),
            ],
            snr_db: Some(30.0),
            seed: 11,
            speed_fluctuation: Some(SpeedFluctuation {
                amplitude_fraction: 0.03,
                period_s: 0.3,
            }),
            ..SensorConfig::default()
        };
        let total = 20_000;
        let one_shot = acquire(&model, total as f64 / cfg.fs_hz, &cfg).unwrap();
        let mut stream = SensorStream::new(model.clone(), &cfg).unwrap();
        let sizes = [1usize, 7, 256, 1000, 3, 4097, 255, 513];
        let mut samples = vec![Vec::new(); 3];
        let (mut pinion, mut wheel) = (Vec::new(), Vec::new());
        let mut got = 0;
        let mut i = 0;
        while got < total {
            let n = sizes[i % sizes.len()].min(total - got);
            let b = stream.next_block(n).unwrap();
            assert_eq!(b.first_index, got as u64);
            assert_eq!(b.t0_s, one_shot.time_s(got));
            for t in b.pinion_tach_s.iter().chain(&b.wheel_tach_s) {
                assert!(*t >= b.t0_s && *t < b.time_s(n));
            }
            for (s, bs) in samples.iter_mut().zip(&b.samples) {
                s.extend_from_slice(bs);
            }
            pinion.extend_from_slice(&b.pinion_tach_s);
            wheel.extend_from_slice(&b.wheel_tach_s);
            got += n;
            i += 1;
        }
        assert_eq!(samples, one_shot.samples, "bit-exact");
        assert_eq!(pinion, one_shot.pinion_tach_s);
        assert_eq!(wheel, one_shot.wheel_tach_s);
    }

    #[test]
    fn bad_settings_are_clear_errors() {
        let model = paper_model(&[]);
        let field_of = |r: Result<SensorRecord, SensorError>| match r {
            Err(SensorError::InvalidSetting { field, .. }) => field.to_string(),
            Err(SensorError::UnknownChannel { name, .. }) => format!("channel {name}"),
            other => panic!("expected an error, got {other:?}"),
        };
        // 1 Hz and below: far more model steps per sample than the filter may span (the
        // filter would need gigabytes), refused before anything is allocated.
        for fs in [0.0, -1.0, f64::NAN, 1.0, 1e-3, 5e-324] {
            let cfg = SensorConfig {
                fs_hz: fs,
                ..SensorConfig::default()
            };
            assert_eq!(field_of(acquire(&model, 0.1, &cfg)), "fs_hz", "{fs}");
        }
        let cfg = SensorConfig {
            channels: vec!["acc_pinion_w_mps2".into()],
            ..SensorConfig::default()
        };
        let err = acquire(&model, 0.1, &cfg).unwrap_err();
        assert!(err.to_string().contains("acc_pinion_w_mps2"), "{err}");
        assert!(
            err.to_string().contains("acc_pinion_x_mps2"),
            "lists the known names: {err}"
        );
        assert_eq!(field_of(Err(err)), "channel acc_pinion_w_mps2");
        let err = acquire(&model, -1.0, &SensorConfig::default()).unwrap_err();
        assert!(err.to_string().contains("duration_s"), "{err}");
        let both = SensorConfig {
            snr_db: Some(10.0),
            noise_rms: Some(vec![1.0]),
            ..SensorConfig::default()
        };
        assert_eq!(field_of(acquire(&model, 0.1, &both)), "noise_rms");
        let wrong_len = SensorConfig {
            noise_rms: Some(vec![1.0, 2.0]),
            ..SensorConfig::default()
        };
        assert_eq!(field_of(acquire(&model, 0.1, &wrong_len)), "noise_rms");
        let fluct = SensorConfig {
            speed_fluctuation: Some(SpeedFluctuation {
                amplitude_fraction: 0.7,
                period_s: 1.0,
            }),
            ..SensorConfig::default()
        };
        assert_eq!(
            field_of(acquire(&model, 0.1, &fluct)),
            "speed_fluctuation.amplitude_fraction"
        );
        let twice = SensorConfig {
            channels: vec!["dte_m".into(), "dte_m".into()],
            ..SensorConfig::default()
        };
        assert_eq!(field_of(acquire(&model, 0.1, &twice)), "channels");
        assert!(acquire(&model, 0.0, &SensorConfig::default())
            .unwrap()
            .is_empty());
    }

    #[test]
    fn channel_names_and_units_round_trip() {
        for c in Channel::ALL {
            assert_eq!(c.name().parse::<Channel>().unwrap(), c);
            assert_eq!(
                c.unit(),
                if c.name().ends_with("_m") {
                    "m"
                } else {
                    "m/s^2"
                }
            );
        }
        assert_eq!(
            SensorConfig::default().validate().unwrap(),
            vec![Channel::AccPinionX]
        );
    }

    #[test]
    fn speed_fluctuation_warp_inverts() {
        let f = SpeedFluctuation {
            amplitude_fraction: 0.1,
            period_s: 0.7,
        };
        for t in [0.0, 0.01, 0.3, 1.234, 10.0] {
            let u = f.model_time(t);
            assert!((f.physical_time(u) - t).abs() < 1e-12);
            // u' = speed factor.
            let d = 1e-6;
            let du = (f.model_time(t + d) - f.model_time(t - d)) / (2.0 * d);
            assert!((du - f.speed_factor(t)).abs() < 1e-8);
        }
    }

    /// DAQ samples generated per second of one core (run with `--ignored --nocapture`).
    #[test]
    #[ignore]
    fn throughput() {
        let model = paper_model(&[]);
        for channels in [
            vec![DEFAULT_CHANNEL.to_string()],
            Channel::ALL.map(|c| c.name().to_string()).to_vec(),
        ] {
            let cfg = SensorConfig {
                channels,
                snr_db: Some(20.0),
                ..SensorConfig::default()
            };
            let mut stream = SensorStream::new(model.clone(), &cfg).unwrap();
            let n = 25_600 * 10;
            let start = std::time::Instant::now();
            let mut block = SensorBlock::default();
            for _ in 0..n / 2560 {
                stream.next_block_into(2560, &mut block).unwrap();
            }
            let s = start.elapsed().as_secs_f64();
            eprintln!(
                "{} channel(s): {:.0} DAQ samples/s ({:.2}x real time at 25.6 kHz)",
                cfg.channels.len(),
                n as f64 / s,
                n as f64 / s / 25_600.0
            );
        }
    }
}
