//! The twin proper: the healthy model integrated in step with stream time at the measured
//! operating point, through the same (noise-free) DAQ model as the signatures, predicting each
//! frame of the monitored channel. Frames are compared by RMS and mesh-frequency amplitude, which
//! do not depend on the mesh phase the model and the machine happen to have.

use std::f64::consts::PI;

use crate::daq::SensorError;
use crate::daq::{Channel, SensorBlock, SensorConfig, SensorStream};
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

/// Anti-alias taps per model step of the prediction (the 256-tap minimum at 25.6 kHz):
/// about a quarter of the measurement filter, ample for RMS and the mesh line (far below cut-off).
pub const PREDICTION_TAPS_PER_STEP: f64 = 30.0;

/// The running twin of one asset: the healthy model started at one operating point and
/// following the measured speed and torque frame by frame ([`SensorStream::follow`]) within
/// ±`follow_range` of it, with nothing rebuilt on the way.
pub struct Predictor {
    /// The point the model was configured at.
    start: OperatingPointSi,
    /// The point of the latest frame.
    latest: OperatingPointSi,
    follow_range: f64,
    channel: Channel,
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
            .field("channel", &self.channel)
            .finish()
    }
}

impl Predictor {
    /// Starts the healthy model of `base` at `op`, sampled at `fs_hz`, predicting `channel`,
    /// able to follow speeds within ±`follow_range` (relative, < 0.5) of `op`.
    pub fn new(
        base: &Config,
        op: OperatingPointSi,
        channel: Channel,
        fs_hz: f64,
        follow_range: f64,
    ) -> Result<Self, SensorError> {
        let config = config_at(base, op);
        let model = GearModel::new(&config).map_err(|e| SensorError::InvalidSetting {
            field: "operating point",
            reason: e.to_string(),
        })?;
        let mesh_hz = 1.0 / model.derived.speeds.mesh_period_s;
        let sensor = SensorConfig {
            fs_hz,
            channels: vec![channel.name().to_string(), Channel::Dte.name().to_string()],
            anti_alias_taps_per_step: Some(PREDICTION_TAPS_PER_STEP),
            ..SensorConfig::default()
        };
        Ok(Self {
            start: op,
            latest: op,
            follow_range,
            channel,
            mesh_hz,
            stream: SensorStream::following(model, &sensor, follow_range)?,
            block: SensorBlock::default(),
        })
    }

    /// The operating point the model was started at.
    pub fn start_point(&self) -> OperatingPointSi {
        self.start
    }

    /// The operating point of the latest frame predicted.
    pub fn operating_point(&self) -> OperatingPointSi {
        self.latest
    }

    /// Whether the model can follow `op` (its speed within the follow range of the start).
    pub fn can_follow(&self, op: &OperatingPointSi) -> bool {
        (op.pinion_rpm / self.start.pinion_rpm - 1.0).abs() <= self.follow_range
    }

    /// Advances the model by one frame of `measured` samples at operating point `op` (the
    /// frame's mean: the model reaches it at the frame's middle, see
    /// [`SensorStream::follow`]) and compares.
    pub fn step(
        &mut self,
        measured: &[f64],
        op: OperatingPointSi,
    ) -> Result<(TwinPrediction, TwinMeasured, TwinResidual), SensorError> {
        let fs = self.stream.fs_hz();
        let middle_s = (self.stream.samples_emitted() as f64 + 0.5 * measured.len() as f64) / fs;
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
        self.stream
            .next_block_into(measured.len(), &mut self.block)?;
        let mesh_hz = self.mesh_hz * op.pinion_rpm / self.start.pinion_rpm;
        let acc = &self.block.samples[0];
        let dte = &self.block.samples[1];
        let (dte_mean, dte_rms) = mean_rms(dte);
        let (_, acc_rms) = mean_rms(acc);
        let predicted = TwinPrediction {
            dte_mean_m: dte_mean,
            dte_rms_m: dte_rms,
            dte_min_m: dte.iter().copied().fold(f64::INFINITY, f64::min),
            dte_max_m: dte.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            acc_rms_mps2: acc_rms,
            mesh_amplitude_mps2: tone_amplitude(acc, fs, mesh_hz),
        };
        let (_, m_rms) = mean_rms(measured);
        let measured = TwinMeasured {
            acc_rms_mps2: m_rms,
            mesh_amplitude_mps2: tone_amplitude(measured, fs, mesh_hz),
        };
        let residual = TwinResidual {
            mesh_amplitude_mps2: measured.mesh_amplitude_mps2 - predicted.mesh_amplitude_mps2,
            rms_ratio_db: 20.0 * (m_rms.max(1e-300) / acc_rms.max(1e-300)).log10(),
        };
        Ok((predicted, measured, residual))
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
pub fn tone_amplitude(x: &[f64], fs_hz: f64, f_hz: f64) -> f64 {
    let n = x.len();
    if n < 2 {
        return 0.0;
    }
    let (mut re, mut im, mut wsum) = (0.0, 0.0, 0.0);
    let mean = x.iter().sum::<f64>() / n as f64;
    let omega = 2.0 * PI * f_hz / fs_hz;
    for (k, v) in x.iter().enumerate() {
        let w = 0.5 - 0.5 * (2.0 * PI * k as f64 / (n - 1) as f64).cos();
        let phase = omega * k as f64;
        re += w * (v - mean) * phase.cos();
        im -= w * (v - mean) * phase.sin();
        wsum += w;
    }
    2.0 * (re * re + im * im).sqrt() / wsum
}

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
    }

    #[test]
    fn the_healthy_twin_predicts_its_own_model() {
        let base = Config::paper();
        let op = OperatingPointSi {
            pinion_rpm: base.operating.pinion_rpm,
            pinion_torque_nm: base.load.pinion_torque_nm,
        };
        let mut twin = Predictor::new(&base, op, Channel::AccPinionX, 25_600.0, 0.2).expect("twin");
        let mut truth =
            Predictor::new(&base, op, Channel::AccPinionX, 25_600.0, 0.2).expect("truth");
        for _ in 0..3 {
            truth
                .stream
                .next_block_into(2560, &mut truth.block)
                .expect("block");
            let measured = truth.block.samples[0].clone();
            let (p, m, r) = twin.step(&measured, op).expect("step");
            assert!((p.acc_rms_mps2 - m.acc_rms_mps2).abs() <= 1e-12 * p.acc_rms_mps2);
            assert!(r.rms_ratio_db.abs() < 1e-9 && r.mesh_amplitude_mps2.abs() < 1e-9);
            assert!(p.dte_min_m <= p.dte_mean_m && p.dte_mean_m <= p.dte_max_m);
        }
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
            Predictor::new(&base, at(1000.0), Channel::AccPinionX, 25_600.0, 0.2).expect("twin");
        let followed = rms_of_last(&mut following, 50, 10, ramp);
        assert_eq!(following.start_point(), at(1000.0));
        assert_eq!(following.operating_point(), at(1100.0));
        let mut fresh =
            Predictor::new(&base, at(1100.0), Channel::AccPinionX, 25_600.0, 0.2).expect("fresh");
        let truth = rms_of_last(&mut fresh, 20, 10, |_| at(1100.0));
        let mut stuck =
            Predictor::new(&base, at(1000.0), Channel::AccPinionX, 25_600.0, 0.2).expect("stuck");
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
