//! One simulated asset: the model through the DAQ model, cut into [`VibrationFrame`]s, with
//! defect events and speed steps applied at the first frame boundary at or after their time.
//! A change restarts the model at the new condition (its start-up transient is skipped), so the
//! mesh and tach phase jump once at the change, as after a real stop and start.

use super::schedule::{DefectEvent, SpeedProfile};
use crate::daq::SensorError;
use crate::daq::{SensorBlock, SensorConfig, SensorStream};
use crate::model::{Config, DefectGear, GearModel};
use crate::stream::messages::{
    s_to_ns, FrameChannel, FrameTach, OperatingPoint, VibrationFrame, SCHEMA_VERSION,
};

/// What one simulated asset does.
#[derive(Debug, Clone, PartialEq)]
pub struct RigSpec {
    /// Asset id.
    pub asset: String,
    /// The gearbox (its speed and defect are set by the profile and the events).
    pub base: Config,
    /// The DAQ: rate, channels, noise (`snr_db`), seed.
    pub sensor: SensorConfig,
    /// Samples per frame.
    pub frame_len: usize,
    /// Pinion speed over time.
    pub speed: SpeedProfile,
    /// Defect events, in any order.
    pub defects: Vec<DefectEvent>,
    /// Stream length (s).
    pub duration_s: f64,
    /// ADC resolution as decimal digits after the point in the channel unit (4: steps of
    /// 10⁻⁴ m/s², a 24-bit converter over ±800 m/s²); `None` keeps full f64 precision.
    pub resolution_digits: Option<u32>,
}

/// Rounds `x` to `digits` decimals so that its JSON text is as short as the ADC word: the
/// division by a power of ten yields the double nearest the short decimal.
pub fn quantize(x: f64, digits: u32) -> f64 {
    let scale = 10f64.powi(digits as i32);
    (x * scale).round() / scale
}

/// The condition in force.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Condition {
    gear: DefectGear,
    severity: f64,
    pinion_rpm: f64,
}

/// A running simulated asset.
pub struct RigAsset {
    spec: RigSpec,
    stream: SensorStream,
    condition: Condition,
    /// Rig time (s) of the current segment's first sample, and the stream's time of it.
    segment_rig_s: f64,
    segment_stream_s: f64,
    segment_index: u64,
    noise_rms: Option<Vec<f64>>,
    next_index: u64,
    sequence: u64,
    block: SensorBlock,
    last_wheel_pulse_s: Option<f64>,
}

impl std::fmt::Debug for RigAsset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RigAsset")
            .field("asset", &self.spec.asset)
            .field("sequence", &self.sequence)
            .finish()
    }
}

impl RigAsset {
    /// Starts the asset at t = 0.
    pub fn new(spec: RigSpec) -> Result<Self, SensorError> {
        let condition = condition_at(&spec, 0.0);
        let stream = start_stream(&spec, condition, None, 0)?;
        let noise_rms = Some(stream.noise_rms().to_vec()).filter(|n| n.iter().any(|v| *v > 0.0));
        Ok(Self {
            segment_stream_s: stream.next_time_s(),
            stream,
            condition,
            segment_rig_s: 0.0,
            segment_index: 0,
            noise_rms,
            next_index: 0,
            sequence: 0,
            block: SensorBlock::default(),
            last_wheel_pulse_s: None,
            spec,
        })
    }

    /// The asset id.
    pub fn asset(&self) -> &str {
        &self.spec.asset
    }

    /// Frames this asset will publish in all.
    pub fn total_frames(&self) -> u64 {
        let n = (self.spec.duration_s * self.spec.sensor.fs_hz).round() as u64;
        n.div_ceil(self.spec.frame_len.max(1) as u64)
    }

    /// Rig time (s) of the next frame's first sample.
    pub fn next_time_s(&self) -> f64 {
        self.next_index as f64 / self.spec.sensor.fs_hz
    }

    /// The next frame, or `None` once the duration is done.
    pub fn next_frame(&mut self) -> Result<Option<VibrationFrame>, SensorError> {
        let fs = self.spec.sensor.fs_hz;
        let total = (self.spec.duration_s * fs).round() as u64;
        if self.next_index >= total {
            return Ok(None);
        }
        let t_s = self.next_time_s();
        let wanted = condition_at(&self.spec, t_s);
        if wanted != self.condition {
            self.restart(wanted, t_s)?;
        }
        let n = (self.spec.frame_len as u64).min(total - self.next_index) as usize;
        self.stream.next_block_into(n, &mut self.block)?;
        let offset = self.segment_rig_s - self.segment_stream_s;
        let start_ns = s_to_ns(t_s);
        let end_ns = s_to_ns((self.next_index + n as u64) as f64 / fs);
        let to_rig = |p: &[f64]| -> Vec<u64> {
            p.iter()
                .map(|t| s_to_ns(t + offset))
                .filter(|t| *t >= start_ns && *t < end_ns)
                .collect()
        };
        let frame = VibrationFrame {
            schema_version: SCHEMA_VERSION,
            asset: self.spec.asset.clone(),
            sequence: self.sequence,
            start_time_ns: start_ns,
            sample_rate_hz: fs,
            channels: self
                .block
                .channels
                .iter()
                .zip(&self.block.samples)
                .map(|(c, s)| FrameChannel {
                    name: c.name().to_string(),
                    unit: c.unit().to_string(),
                    samples: match self.spec.resolution_digits {
                        Some(d) => s.iter().map(|x| quantize(*x, d)).collect(),
                        None => s.clone(),
                    },
                })
                .collect(),
            tach: FrameTach {
                pinion_pulse_times_ns: to_rig(&self.block.pinion_tach_s),
                wheel_pulse_times_ns: to_rig(&self.block.wheel_tach_s),
            },
            operating_point: Some(OperatingPoint {
                pinion_rpm: Some(self.condition.pinion_rpm),
                pinion_torque_nm: Some(self.spec.base.load.pinion_torque_nm),
            }),
        };
        if let Some(t) = frame.tach.wheel_pulse_times_ns.last() {
            self.last_wheel_pulse_s = Some(*t as f64 * 1e-9);
        }
        self.next_index += n as u64;
        self.sequence += 1;
        Ok(Some(frame))
    }

    fn restart(&mut self, condition: Condition, t_s: f64) -> Result<(), SensorError> {
        self.segment_index += 1;
        self.stream = start_stream(
            &self.spec,
            condition,
            self.noise_rms.clone(),
            self.segment_index,
        )?;
        self.condition = condition;
        self.align_wheel_phase(t_s)?;
        self.segment_rig_s = t_s;
        self.segment_stream_s = self.stream.next_time_s();
        Ok(())
    }

    /// Skips the new model's first samples (less than one wheel revolution) so that both shafts
    /// carry on at the angle they had: the tach stays regular across the change and the defect
    /// tooth meets the mesh where it did, as on a machine whose condition changes in service.
    fn align_wheel_phase(&mut self, t_s: f64) -> Result<(), SensorError> {
        let Some(last) = self.last_wheel_pulse_s else {
            return Ok(());
        };
        let c = &self.spec.base;
        let wheel_period_s =
            60.0 / self.condition.pinion_rpm * f64::from(c.wheel.teeth) / f64::from(c.pinion.teeth);
        let wanted = (t_s - last).rem_euclid(wheel_period_s);
        let now = self.stream.next_time_s().rem_euclid(wheel_period_s);
        let skip_s = (wanted - now).rem_euclid(wheel_period_s);
        let skip = (skip_s * self.spec.sensor.fs_hz).round() as usize;
        if skip > 0 {
            self.stream.next_block_into(skip, &mut self.block)?;
        }
        Ok(())
    }
}

fn condition_at(spec: &RigSpec, t_s: f64) -> Condition {
    let mut events: Vec<&DefectEvent> = spec.defects.iter().filter(|e| e.at_s <= t_s).collect();
    events.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    let (gear, severity) = events
        .last()
        .map_or((spec.base.defect.gear, spec.base.defect.severity), |e| {
            (e.gear, e.severity)
        });
    Condition {
        gear,
        severity: if gear == DefectGear::None {
            0.0
        } else {
            severity
        },
        pinion_rpm: spec.speed.rpm_at(t_s),
    }
}

/// The DAQ on the model in `condition`; after the first segment the noise keeps the first
/// segment's absolute level, so a defect does not change the noise floor.
fn start_stream(
    spec: &RigSpec,
    condition: Condition,
    noise_rms: Option<Vec<f64>>,
    segment: u64,
) -> Result<SensorStream, SensorError> {
    let mut config = spec.base.clone();
    config.operating.pinion_rpm = condition.pinion_rpm;
    config.defect.gear = condition.gear;
    config.defect.severity = condition.severity;
    let model = GearModel::new(&config).map_err(|e| SensorError::InvalidSetting {
        field: "rig condition",
        reason: e.to_string(),
    })?;
    let mut sensor = spec.sensor.clone();
    sensor.seed = spec
        .sensor
        .seed
        .wrapping_add(segment.wrapping_mul(0x9E37_79B9));
    if let Some(n) = noise_rms {
        sensor.snr_db = None;
        sensor.noise_rms = Some(n);
    }
    SensorStream::new(model, &sensor)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::twin::validate::{FrameLimits, FrameValidator};

    fn spec(defects: Vec<DefectEvent>) -> RigSpec {
        RigSpec {
            asset: "a1".into(),
            base: Config::paper(),
            sensor: SensorConfig {
                snr_db: Some(20.0),
                seed: 7,
                ..SensorConfig::default()
            },
            frame_len: 2560,
            speed: SpeedProfile::constant(1015.0),
            defects,
            duration_s: 1.0,
            resolution_digits: Some(4),
        }
    }

    #[test]
    fn frames_are_consecutive_and_valid_across_a_defect_onset() {
        let onset = DefectEvent {
            gear: DefectGear::Pinion,
            severity: 0.4,
            at_s: 0.5,
        };
        let mut rig = RigAsset::new(spec(vec![onset])).expect("rig");
        assert_eq!(rig.total_frames(), 10);
        let mut v = FrameValidator::new("a1", FrameLimits::default());
        let mut n = 0;
        let mut pulses = Vec::new();
        while let Some(f) = rig.next_frame().expect("frame") {
            let json = serde_json::to_vec(&f).expect("json");
            let a = v.accept_payload(&json).expect("valid");
            assert_eq!(a.gap, 0);
            assert_eq!(a.discontinuity, n == 0, "frame {n}");
            assert_eq!(f.start_time_ns, n * 100_000_000);
            pulses.extend(f.tach.pinion_pulse_times_ns.iter().copied());
            n += 1;
        }
        assert_eq!(n, 10);
        // The tach stays regular across the onset (within a sample).
        let period_ns = 60e9 / 1015.0;
        for w in pulses.windows(2) {
            let d = (w[1] - w[0]) as f64;
            assert!((d - period_ns).abs() < 1e9 / 25_600.0, "interval {d} ns");
        }
    }

    #[test]
    fn quantized_samples_print_short() {
        assert_eq!(
            serde_json::to_string(&quantize(1.234_567_89, 4)).expect("j"),
            "1.2346"
        );
        assert_eq!(
            serde_json::to_string(&quantize(-0.000_049, 4)).expect("j"),
            "-0.0"
        );
    }
}
