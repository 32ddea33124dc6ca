//! The DAQ layer: the sensor model that the twin and the simulated rig share: what a data-acquisition system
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
//!   window, cutoff 0.9 of the output Nyquist frequency, 128 model samples per DAQ sample of filter
//!   length, i.e. 1088 taps at the defaults, linear interpolation between 128 sub-sample sinc
//!   tables). Measured with the default filter (tests below): a unit tone is reproduced to
//!   within 1·10⁻⁶ (amplitude and timing together) up to 10 kHz (0.39 f_s) and 2·10⁻⁴ at
//!   10.5 kHz; the gain is −25 dB at 12 kHz (the transition band) and below −140 dB from
//!   12.9 kHz on, so everything above the output Nyquist frequency is attenuated far beyond
//!   60 dB. (Signature banks of format 2 and envelopes of format 1 were measured with 242
//!   samples per DAQ sample, 2048 taps: −180 dB from 12.9 kHz, flat to 10.5 kHz, at twice the
//!   cost. 128 keeps the band of the mesh harmonics and their sidebands as flat and makes the
//!   sensor model of a signature run cheaper than its gear model.)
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
//!
//! # Ensembles
//! [`acquire_ensemble`] records several models that differ only in their defect (a signature
//! bank's runs) from one ensemble integration ([`crate::model::Ensemble`], four models per SIMD
//! ensemble); each record equals [`acquire`] of its own model exactly.

//!
//! Layer: depends on [`crate::model`] (it drives the gear model); nothing in
//! [`crate::diagnostics`] depends on it.

mod channel;
mod config;
mod ensemble;
mod error;
mod periodic;
mod record;
mod resampler;
mod stream;
mod warp;

pub use channel::Channel;
pub use config::SensorConfig;
pub use ensemble::acquire_ensemble;
pub use error::SensorError;
pub use periodic::{PeriodicGrid, MAX_SETTLING_PERIODS, PERIODIC_TOLERANCE};
pub use record::{SensorBlock, SensorRecord};
pub use resampler::ResamplerInfo;
pub use stream::{acquire, acquire_with_operation, SensorStream};
pub use warp::{FollowError, SpeedFluctuation};

/// The default DAQ sampling rate (Hz).
pub const DEFAULT_FS_HZ: f64 = 25_600.0;

/// The default channel: pinion-housing radial acceleration along x.
pub const DEFAULT_CHANNEL: &str = "acc_pinion_x_mps2";

#[cfg(test)]
mod operation_tests;
#[cfg(test)]
mod tests;
