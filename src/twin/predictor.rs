//! The twin proper: the healthy model run in step with stream time at the measured operating
//! point, through the same (noise-free) DAQ model as the signatures, predicting each frame of
//! the monitored channel. Frames are compared by RMS and mesh-frequency amplitude, which do not
//! depend on the mesh phase the model and the machine happen to have.
//!
//! Two ways to run the model, giving the same samples to round-off where both apply:
//! - *playback* ([`Predictor::playing`]): at a steady operating point the healthy motion repeats
//!   with the forcing period, so one period of the model grid ([`PeriodicGrid`]), computed once
//!   per point and shared by every asset there ([`SteadyPeriods`]), is played back through the
//!   resampler, locked to the measured shaft speed; no RK4 step per frame;
//! - *integration* ([`Predictor::new`]): the model integrated frame by frame, following the
//!   measured speed and torque within ±`follow_range` of its start: where the point moves, or
//!   the motion at the point is not periodic.

use std::collections::{HashMap, VecDeque};
use std::f64::consts::PI;
use std::sync::{Arc, Mutex};

use crate::daq::SensorError;
use crate::daq::{Channel, PeriodicGrid, SensorBlock, SensorConfig, SensorStream};
use crate::model::{Config, DefectGear, GearModel};
use crate::stream::messages::{TwinMeasured, TwinPrediction, TwinResidual};

/// The operating point the twin runs at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatingPointSi {
    /// Pinion speed (rpm).
    pub pinion_rpm: f64,
    /// Pinion torque (N·m).
    pub pinion_torque_nm: f64,
}

/// The healthy configuration of `base` at an operating point.
pub fn config_at(base: &Config, op: OperatingPointSi) -> Config {
    let mut c = base.clone();
    c.operating.pinion_rpm = op.pinion_rpm;
    c.load.pinion_torque_nm = op.pinion_torque_nm;
    c.defect.gear = DefectGear::None;
    c.defect.severity = 0.0;
    c
}

/// Anti-alias taps per model step of the prediction: 128 taps at 25.6 kHz from the model's
/// 216.5 kHz grid, an eighth of the measurement filter, for half the cost of the former 256.
/// What the twin compares does not see it: against the measurement-grade filter, the RMS is
/// within 10⁻⁴ dB and the mesh line within 10⁻⁶ (measured 2.3·10⁻⁵ dB and 3·10⁻⁷;
/// `the_prediction_filter_keeps_the_rms_and_the_mesh_line`), as the mesh harmonics the
/// comparison reads lie far below the cut-off.
pub const PREDICTION_TAPS_PER_STEP: f64 = 15.0;

/// The sensor set-up of the twin's prediction of `channels` at `fs_hz`: the channels and the
/// DTE (last), noise-free, with the prediction's anti-alias filter. One model run predicts them
/// all; each channel costs only its resampling.
fn prediction_sensor(channels: &[Channel], fs_hz: f64) -> SensorConfig {
    SensorConfig {
        fs_hz,
        channels: predicted_channels(channels)
            .iter()
            .map(|c| c.name().to_string())
            .collect(),
        anti_alias_taps_per_step: Some(PREDICTION_TAPS_PER_STEP),
        anti_alias_nearest_phase: true,
        ..SensorConfig::default()
    }
}

/// The channels the twin's model samples for `monitored`: each of them, then the DTE.
fn predicted_channels(monitored: &[Channel]) -> Vec<Channel> {
    monitored
        .iter()
        .copied()
        .chain(std::iter::once(Channel::Dte))
        .collect()
}

/// The twin's prediction of one monitored channel over one frame, and the measured frame
/// compared with it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelComparison {
    /// Predicted RMS about the mean (channel unit).
    pub predicted_rms: f64,
    /// Predicted amplitude at the mesh frequency (channel unit).
    pub predicted_mesh_amplitude: f64,
    /// What was measured.
    pub measured: TwinMeasured,
    /// Measured minus predicted.
    pub residual: TwinResidual,
}

/// The running twin of one asset: the healthy model started at one operating point and
/// following the measured speed and torque frame by frame ([`SensorStream::follow`]) within
/// ±`follow_range` of it, with nothing rebuilt on the way; or, when played back, the steady
/// period of its start point (module docs).
pub struct Predictor {
    /// The point the model was configured at.
    start: OperatingPointSi,
    /// Played back from a steady period (then it follows only its own operating point).
    playback: bool,
    /// The point of the latest frame.
    latest: OperatingPointSi,
    follow_range: f64,
    channels: Vec<Channel>,
    /// Mesh frequency at the start point (Hz).
    mesh_hz: f64,
    stream: SensorStream,
    block: SensorBlock,
}

impl std::fmt::Debug for Predictor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Predictor")
            .field("start", &self.start)
            .field("latest", &self.latest)
            .field("channels", &self.channels)
            .finish()
    }
}

impl Predictor {
    /// Starts the healthy model of `base` at `op`, sampled at `fs_hz`, predicting `channels`,
    /// able to follow speeds within ±`follow_range` (relative, < 0.5) of `op`.
    pub fn new(
        base: &Config,
        op: OperatingPointSi,
        channels: &[Channel],
        fs_hz: f64,
        follow_range: f64,
    ) -> Result<Self, SensorError> {
        Self::start(base, op, channels, fs_hz, follow_range, None)
    }

    /// The twin at `op` played back from `grid`, the steady period of the healthy model of
    /// `base` at `op` for `channels` and the DTE ([`SteadyPeriods::grid`]). It follows the
    /// measured speed within `op`'s 1-rpm, 1-N·m quantum ([`Predictor::can_follow`]).
    pub fn playing(
        base: &Config,
        op: OperatingPointSi,
        channels: &[Channel],
        fs_hz: f64,
        follow_range: f64,
        grid: Arc<PeriodicGrid>,
    ) -> Result<Self, SensorError> {
        Self::start(base, op, channels, fs_hz, follow_range, Some(grid))
    }

    /// The twin at `op`, played back from `grid` when there is one, else integrated.
    fn start(
        base: &Config,
        op: OperatingPointSi,
        channels: &[Channel],
        fs_hz: f64,
        follow_range: f64,
        grid: Option<Arc<PeriodicGrid>>,
    ) -> Result<Self, SensorError> {
        let model = model_at(base, op)?;
        let mesh_hz = 1.0 / model.derived.speeds.mesh_period_s;
        let sensor = prediction_sensor(channels, fs_hz);
        let playback = grid.is_some();
        let stream = match grid {
            Some(grid) => SensorStream::following_periodic(model, &sensor, follow_range, grid)?,
            None => SensorStream::following(model, &sensor, follow_range)?,
        };
        Ok(Self {
            start: op,
            playback,
            latest: op,
            follow_range,
            channels: channels.to_vec(),
            mesh_hz,
            stream,
            block: SensorBlock::default(),
        })
    }

    /// Whether the model is played back from a steady period rather than integrated.
    pub fn is_playback(&self) -> bool {
        self.playback
    }

    /// The operating point the model was started at.
    pub fn start_point(&self) -> OperatingPointSi {
        self.start
    }

    /// The operating point of the latest frame predicted.
    pub fn operating_point(&self) -> OperatingPointSi {
        self.latest
    }

    /// Whether the model can follow `op`: an integrated one while the speed is within the
    /// follow range of the start; a played-back one while `op` rounds to its start point
    /// ([`quantize`]), since its dynamics are that point's.
    pub fn can_follow(&self, op: &OperatingPointSi) -> bool {
        if self.playback {
            return quantize(*op) == self.start;
        }
        (op.pinion_rpm / self.start.pinion_rpm - 1.0).abs() <= self.follow_range
    }

    /// The latest frame's prediction of monitored channel `channel` (0 the primary), as
    /// compared in [`Predictor::step_channels`]; empty before the first step.
    pub fn last_prediction(&self, channel: usize) -> &[f64] {
        self.block.signals.samples(channel)
    }

    /// Advances the model by one frame of `measured` samples at operating point `op` (the
    /// frame's mean: the model reaches it at the frame's middle, see
    /// [`SensorStream::follow`]) and compares: the first monitored channel only (see
    /// [`Predictor::step_channels`] for all).
    pub fn step(
        &mut self,
        measured: &[f64],
        op: OperatingPointSi,
    ) -> Result<(TwinPrediction, TwinMeasured, TwinResidual), SensorError> {
        let mut compared = Vec::with_capacity(1);
        let predicted = self.step_channels(&[measured], op, &mut compared)?;
        let first = compared[0];
        Ok((predicted, first.measured, first.residual))
    }

    /// Advances the model by one frame at `op`, as [`Predictor::step`], and compares each
    /// monitored channel with its frame (`measured[i]` is channel i's, all of one length): one
    /// comparison per channel into `compared` (cleared first). The prediction returned holds the
    /// DTE and the first channel's figures.
    pub fn step_channels(
        &mut self,
        measured: &[&[f64]],
        op: OperatingPointSi,
        compared: &mut Vec<ChannelComparison>,
    ) -> Result<TwinPrediction, SensorError> {
        if measured.len() != self.channels.len() {
            return Err(SensorError::InvalidSetting {
                field: "channels",
                reason: format!(
                    "{} measured channels for a twin predicting {}",
                    measured.len(),
                    self.channels.len()
                ),
            });
        }
        let n = measured.first().map_or(0, |m| m.len());
        let fs = self.stream.fs_hz();
        let middle_s = (self.stream.samples_emitted() as f64 + 0.5 * n as f64) / fs;
        let point = crate::model::OperatingSample {
            pinion_rpm: op.pinion_rpm,
            pinion_torque_nm: op.pinion_torque_nm,
        };
        self.stream
            .follow(middle_s, point)
            .map_err(|e| SensorError::InvalidSetting {
                field: "operating point",
                reason: e.to_string(),
            })?;
        self.latest = op;
        self.stream.next_block_into(n, &mut self.block)?;
        let mesh_hz = self.mesh_hz * op.pinion_rpm / self.start.pinion_rpm;
        compared.clear();
        for (predicted, measured) in self.block.signals.channels.iter().zip(measured) {
            compared.push(compare(&predicted.samples, measured, fs, mesh_hz));
        }
        let dte = self.block.signals.samples(self.channels.len());
        let (dte_mean, dte_rms) = mean_rms(dte);
        Ok(TwinPrediction {
            dte_mean_m: dte_mean,
            dte_rms_m: dte_rms,
            dte_min_m: dte.iter().copied().fold(f64::INFINITY, f64::min),
            dte_max_m: dte.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            acc_rms_mps2: compared[0].predicted_rms,
            mesh_amplitude_mps2: compared[0].predicted_mesh_amplitude,
        })
    }
}

/// One channel's predicted frame against its measured one: RMS and mesh-line amplitude, and
/// their residuals (the RMS ratio in dB).
fn compare(predicted: &[f64], measured: &[f64], fs_hz: f64, mesh_hz: f64) -> ChannelComparison {
    let (_, p_rms) = mean_rms(predicted);
    let p_mesh = tone_amplitude(predicted, fs_hz, mesh_hz);
    let (_, m_rms) = mean_rms(measured);
    let measured = TwinMeasured {
        acc_rms_mps2: m_rms,
        mesh_amplitude_mps2: tone_amplitude(measured, fs_hz, mesh_hz),
    };
    ChannelComparison {
        predicted_rms: p_rms,
        predicted_mesh_amplitude: p_mesh,
        residual: TwinResidual {
            mesh_amplitude_mps2: measured.mesh_amplitude_mps2 - p_mesh,
            rms_ratio_db: 20.0 * (m_rms.max(1e-300) / p_rms.max(1e-300)).log10(),
        },
        measured,
    }
}

/// The bank and twin grid: speed to 1 rpm, torque to 1 N·m, so that nearby measurements share
/// one cached bank.
pub fn quantize(op: OperatingPointSi) -> OperatingPointSi {
    OperatingPointSi {
        pinion_rpm: op.pinion_rpm.round(),
        pinion_torque_nm: op.pinion_torque_nm.round(),
    }
}

/// The healthy model of `base` at `op`.
fn model_at(base: &Config, op: OperatingPointSi) -> Result<GearModel, SensorError> {
    GearModel::new(&config_at(base, op)).map_err(|e| SensorError::InvalidSetting {
        field: "operating point",
        reason: e.to_string(),
    })
}

/// Steady periods kept at most by one [`SteadyPeriods`] (the oldest goes first): about 0.8 MB
/// each at 1015 rpm and 25.6 kHz.
pub const STEADY_PERIODS_KEPT: usize = 64;

/// The healthy twin's steady forcing periods by operating point, shared by every asset of a
/// node: computed once per point (the transient and one period: 358 400 RK4 steps at the
/// defaults), kept for the
/// next asset at the same point; `None` kept where the motion is not periodic, so that it is
/// not tried again.
#[derive(Debug, Default)]
pub struct SteadyPeriods {
    grids: Mutex<SteadyMap>,
}

/// Grids by key, and the keys oldest first.
type SteadyMap = (
    HashMap<SteadyKey, Option<Arc<PeriodicGrid>>>,
    VecDeque<SteadyKey>,
);

/// (rpm bits, N·m bits, monitored channels).
type SteadyKey = (u64, u64, Vec<Channel>);

impl SteadyPeriods {
    /// The steady period of the healthy model of `base` at `op` for `channels` and the DTE
    /// (computed on first use, on the caller's thread); `None` when the motion does not repeat
    /// with the forcing period or the model cannot be built.
    pub fn grid(
        &self,
        base: &Config,
        op: OperatingPointSi,
        channels: &[Channel],
    ) -> Option<Arc<PeriodicGrid>> {
        let key = (
            op.pinion_rpm.to_bits(),
            op.pinion_torque_nm.to_bits(),
            channels.to_vec(),
        );
        // Held while building: assets at one point wait for one build rather than each doing it.
        let mut guard = self.grids.lock().unwrap_or_else(|p| p.into_inner());
        let (grids, order) = &mut *guard;
        if let Some(g) = grids.get(&key) {
            return g.clone();
        }
        let key_kept = key.clone();
        let grid = model_at(base, op).ok().and_then(|model| {
            let transient =
                u64::from(model.config.sim.transient_mesh_periods) * model.steps_per_mesh();
            PeriodicGrid::steady_state(&model, &predicted_channels(channels), transient)
                .map(Arc::new)
        });
        if order.len() >= STEADY_PERIODS_KEPT {
            if let Some(old) = order.pop_front() {
                grids.remove(&old);
            }
        }
        grids.insert(key, grid.clone());
        order.push_back(key_kept);
        grid
    }

    /// Steady periods held (periodic or not).
    pub fn len(&self) -> usize {
        self.grids.lock().map_or(0, |g| g.0.len())
    }

    /// Whether none is held.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// (mean, RMS about the mean).
pub fn mean_rms(x: &[f64]) -> (f64, f64) {
    if x.is_empty() {
        return (0.0, 0.0);
    }
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    (mean, var.sqrt())
}

/// Amplitude of the tone at `f_hz` in `x`: the Hann-windowed single-bin DFT,
/// A = 2 |Σ w_k x_k e^{−iωk/f_s}| / Σ w_k (amplitude-correct for a tone on the bin).
/// The window's cosine and the phasor turn by complex rotation, re-anchored on exact values
/// every 64 samples (within 10⁻¹² of the direct sum, tested), instead of three libm calls per
/// sample.
pub fn tone_amplitude(x: &[f64], fs_hz: f64, f_hz: f64) -> f64 {
    use rustfft::num_complex::Complex;
    let n = x.len();
    if n < 2 {
        return 0.0;
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let omega = 2.0 * PI * f_hz / fs_hz;
    let window_step = 2.0 * PI / (n - 1) as f64;
    let (tone_turn, window_turn) = (
        Complex::from_polar(1.0, -omega),
        Complex::from_polar(1.0, window_step),
    );
    let (mut tone, mut window) = (Complex::new(1.0, 0.0), Complex::new(1.0, 0.0));
    let (mut sum, mut wsum) = (Complex::new(0.0, 0.0), 0.0);
    for (k, v) in x.iter().enumerate() {
        if k % ROTATION_ANCHOR == 0 {
            tone = Complex::from_polar(1.0, -omega * k as f64);
            window = Complex::from_polar(1.0, window_step * k as f64);
        }
        let w = 0.5 - 0.5 * window.re;
        sum += tone * (w * (v - mean));
        wsum += w;
        tone *= tone_turn;
        window *= window_turn;
    }
    2.0 * sum.norm() / wsum
}

/// Samples of [`tone_amplitude`]'s rotations between exact phasors.
const ROTATION_ANCHOR: usize = 64;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tone_amplitude_reads_a_pure_tone() {
        let fs = 25_600.0;
        let x: Vec<f64> = (0..2560)
            .map(|k| 3.0 * (2.0 * PI * 500.0 * k as f64 / fs + 0.3).sin() + 1.0)
            .collect();
        let a = tone_amplitude(&x, fs, 500.0);
        assert!((a - 3.0).abs() < 0.01, "{a}");
        assert!(tone_amplitude(&x, fs, 2_000.0) < 0.01);
        // The rotations give the direct sum to round-off.
        let direct = |f_hz: f64| {
            let n = x.len();
            let mean = x.iter().sum::<f64>() / n as f64;
            let omega = 2.0 * PI * f_hz / fs;
            let (mut re, mut im, mut wsum) = (0.0, 0.0, 0.0);
            for (k, v) in x.iter().enumerate() {
                let w = 0.5 - 0.5 * (2.0 * PI * k as f64 / (n - 1) as f64).cos();
                re += w * (v - mean) * (omega * k as f64).cos();
                im -= w * (v - mean) * (omega * k as f64).sin();
                wsum += w;
            }
            2.0 * (re * re + im * im).sqrt() / wsum
        };
        for f in [500.0, 422.9, 2_000.0] {
            assert!((tone_amplitude(&x, fs, f) - direct(f)).abs() < 1e-12, "{f}");
        }
    }

    /// The article's configuration and its operating point.
    fn paper_point() -> (Config, OperatingPointSi) {
        let base = Config::paper();
        let op = OperatingPointSi {
            pinion_rpm: base.operating.pinion_rpm,
            pinion_torque_nm: base.load.pinion_torque_nm,
        };
        (base, op)
    }

    #[test]
    fn the_healthy_twin_predicts_its_own_model() {
        let (base, op) = paper_point();
        let mut twin =
            Predictor::new(&base, op, &[Channel::AccPinionX], 25_600.0, 0.2).expect("twin");
        let mut truth =
            Predictor::new(&base, op, &[Channel::AccPinionX], 25_600.0, 0.2).expect("truth");
        for _ in 0..3 {
            truth
                .stream
                .next_block_into(2560, &mut truth.block)
                .expect("block");
            let measured = truth.block.signals.samples(0).to_vec();
            let (p, m, r) = twin.step(&measured, op).expect("step");
            assert!((p.acc_rms_mps2 - m.acc_rms_mps2).abs() <= 1e-12 * p.acc_rms_mps2);
            assert!(r.rms_ratio_db.abs() < 1e-9 && r.mesh_amplitude_mps2.abs() < 1e-9);
            assert!(p.dte_min_m <= p.dte_mean_m && p.dte_mean_m <= p.dte_max_m);
        }
    }

    /// The prediction's short anti-alias filter against the measurement-grade one on the same
    /// noise-free model: the figures the twin compares (RMS, mesh line) agree.
    #[test]
    fn the_prediction_filter_keeps_the_rms_and_the_mesh_line() {
        let (base, op) = paper_point();
        let model = model_at(&base, op).expect("model");
        let fs = 25_600.0;
        let mesh_hz = 1.0 / model.derived.speeds.mesh_period_s;
        let monitored = [Channel::AccPinionX];
        let measurement = SensorConfig {
            fs_hz: fs,
            channels: predicted_channels(&monitored)
                .iter()
                .map(|c| c.name().to_string())
                .collect(),
            ..SensorConfig::default()
        };
        let long = crate::daq::acquire(&model, 1.0, &measurement).expect("measurement filter");
        let short = crate::daq::acquire(&model, 1.0, &prediction_sensor(&monitored, fs))
            .expect("prediction filter");
        assert_eq!(short.signals.channels.len(), 2);
        for (a, b) in (0..2).map(|i| (long.signals.samples(i), short.signals.samples(i))) {
            let (ra, rb) = (mean_rms(a).1, mean_rms(b).1);
            let (ta, tb) = (
                tone_amplitude(a, fs, mesh_hz),
                tone_amplitude(b, fs, mesh_hz),
            );
            assert!(
                (20.0 * (rb / ra).log10()).abs() < 1e-4,
                "rms {ra} against {rb}"
            );
            assert!((tb / ta - 1.0).abs() < 1e-6, "mesh line {ta} against {tb}");
        }
    }

    /// The node's twin played back from the shared steady period predicts what the integrated
    /// twin predicts, frame by frame, to round-off (measured 4·10⁻¹⁵), and the period is
    /// computed once for two assets at one point.
    #[test]
    fn the_played_back_twin_predicts_as_the_integrated_one() {
        let (base, op) = paper_point();
        let periods = SteadyPeriods::default();
        let grid = periods
            .grid(&base, op, &[Channel::AccPinionX])
            .expect("periodic");
        let again = periods
            .grid(&base, op, &[Channel::AccPinionX])
            .expect("periodic");
        assert!(Arc::ptr_eq(&grid, &again) && periods.len() == 1);
        let mut played = Predictor::playing(&base, op, &[Channel::AccPinionX], 25_600.0, 0.2, grid)
            .expect("twin");
        let mut integrated =
            Predictor::new(&base, op, &[Channel::AccPinionX], 25_600.0, 0.2).expect("twin");
        assert!(played.is_playback() && !integrated.is_playback());
        let zeros = vec![0.0; 2560];
        let mut worst = 0.0_f64;
        for _ in 0..30 {
            let (a, _, _) = integrated.step(&zeros, op).expect("step");
            let (b, _, _) = played.step(&zeros, op).expect("step");
            for (x, y) in [
                (a.acc_rms_mps2, b.acc_rms_mps2),
                (a.mesh_amplitude_mps2, b.mesh_amplitude_mps2),
                (a.dte_rms_m, b.dte_rms_m),
                (a.dte_mean_m, b.dte_mean_m),
                (a.dte_max_m, b.dte_max_m),
            ] {
                worst = worst.max((x - y).abs() / x.abs());
            }
        }
        println!("played back vs integrated twin: {worst:e}");
        assert!(worst < 1e-12, "{worst:e}");
        // A point in another 1-rpm quantum is not the grid's: the node restarts the twin there.
        let next = OperatingPointSi {
            pinion_rpm: op.pinion_rpm + 0.6,
            ..op
        };
        assert!(played.can_follow(&op) && !played.can_follow(&next));
        assert!(integrated.can_follow(&next));
    }

    /// Twin predictions of the acceleration RMS over the last `last` of `frames` 100-ms frames
    /// at the operating points `op_of(frame)`.
    fn rms_of_last(
        twin: &mut Predictor,
        frames: usize,
        last: usize,
        op_of: impl Fn(usize) -> OperatingPointSi,
    ) -> f64 {
        let zeros = vec![0.0; 2560];
        let mut sum = 0.0;
        for k in 0..frames {
            let (p, _, _) = twin.step(&zeros, op_of(k)).expect("step");
            if k + last >= frames {
                sum += p.acc_rms_mps2;
            }
        }
        sum / last as f64
    }

    #[test]
    fn the_twin_follows_a_speed_ramp_without_a_restart() {
        let base = Config::paper();
        let at = |rpm: f64| OperatingPointSi {
            pinion_rpm: rpm,
            pinion_torque_nm: base.load.pinion_torque_nm,
        };
        // 1000 → 1100 rpm in 3 s, then 2 s at 1100 rpm.
        let ramp = |k: usize| at(1000.0 + 100.0 * (k as f64 / 30.0).min(1.0));
        let mut following =
            Predictor::new(&base, at(1000.0), &[Channel::AccPinionX], 25_600.0, 0.2).expect("twin");
        let followed = rms_of_last(&mut following, 50, 10, ramp);
        assert_eq!(following.start_point(), at(1000.0));
        assert_eq!(following.operating_point(), at(1100.0));
        let mut fresh = Predictor::new(&base, at(1100.0), &[Channel::AccPinionX], 25_600.0, 0.2)
            .expect("fresh");
        let truth = rms_of_last(&mut fresh, 20, 10, |_| at(1100.0));
        let mut stuck = Predictor::new(&base, at(1000.0), &[Channel::AccPinionX], 25_600.0, 0.2)
            .expect("stuck");
        let unmoved = rms_of_last(&mut stuck, 20, 10, |_| at(1000.0));
        // Measured: 0.05 % from the fresh model, 18 % between the two speeds.
        assert!(
            (followed / truth - 1.0).abs() < 0.005,
            "{followed} vs {truth}"
        );
        assert!((unmoved / truth - 1.0).abs() > 0.05, "{unmoved} vs {truth}");
        assert!(following.can_follow(&at(1190.0)) && !following.can_follow(&at(1210.0)));
    }
}
