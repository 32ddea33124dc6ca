//! One simulated asset: the model through the DAQ model, cut into [`VibrationFrame`]s. The
//! model runs continuously: its speed and torque follow the operating profile step by step
//! (mesh-angle integration, [`crate::model::operation`]), and a defect event changes the
//! defective tooth's stiffness from the first model step at its time on, so shaft angles, tach
//! and noise run on across every change as on a machine in service.

use super::schedule::DefectEvent;
use crate::daq::SensorError;
use crate::daq::{SensorBlock, SensorConfig, SensorStream};
use crate::model::{Config, GearModel, OperatingProfile, Operation};
use crate::stream::messages::{
    s_to_ns, FrameChannel, FrameOperatingPoint, ShaftTach, VibrationFrame, FRAME_VERSIONS,
};

/// What one simulated asset does.
#[derive(Debug, Clone, PartialEq)]
pub struct RigSpec {
    /// Asset id.
    pub asset: String,
    /// The gearbox (its speed, torque and defect are set by the profile and the events).
    pub base: Config,
    /// The DAQ: rate, channels, noise (`snr_db`), seed.
    pub sensor: SensorConfig,
    /// Samples per frame.
    pub frame_len: usize,
    /// Pinion speed and torque over time.
    pub profile: OperatingProfile,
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

/// A running simulated asset.
pub struct RigAsset {
    spec: RigSpec,
    stream: SensorStream,
    next_index: u64,
    sequence: u64,
    block: SensorBlock,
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
    /// Starts the asset at t = 0: the model configured at the profile's first point (its
    /// static state), the defect of the events at 0 (else the configuration's).
    pub fn new(spec: RigSpec) -> Result<Self, SensorError> {
        let config = rig_config(&spec);
        let model = GearModel::new(&config).map_err(|e| SensorError::InvalidSetting {
            field: "rig condition",
            reason: e.to_string(),
        })?;
        let operation = Operation {
            profile: (!spec.profile.is_constant()).then(|| spec.profile.clone()),
            defect_changes: spec
                .defects
                .iter()
                .filter(|e| e.at_s > 0.0)
                .copied()
                .collect(),
        };
        let stream = SensorStream::with_operation(model, &spec.sensor, &operation)?;
        Ok(Self {
            stream,
            next_index: 0,
            sequence: 0,
            block: SensorBlock::default(),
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
        let n = (self.spec.frame_len as u64).min(total - self.next_index) as usize;
        self.stream.next_block_into(n, &mut self.block)?;
        // Rig time 0 is the stream's first sample (the end of the skipped transient).
        let offset = self.stream.t0_s();
        let start_ns = s_to_ns(t_s);
        let end_s = (self.next_index + n as u64) as f64 / fs;
        let end_ns = s_to_ns(end_s);
        let to_rig = |p: &[f64]| -> Vec<u64> {
            p.iter()
                .map(|t| s_to_ns(t - offset))
                .filter(|t| *t >= start_ns && *t < end_ns)
                .collect()
        };
        // What the turbine controller reports for the frame: its mean speed and torque.
        let op = self.spec.profile.mean_over(t_s, end_s);
        // The rig speaks the newest frame version, as a DAQ would: both shafts' tachs as named
        // trains, the controller's speed of the pinion shaft and its torque.
        let frame = VibrationFrame {
            schema_version: FRAME_VERSIONS[FRAME_VERSIONS.len() - 1],
            asset: self.spec.asset.clone(),
            sequence: self.sequence,
            start_time_ns: start_ns,
            sample_rate_hz: fs,
            channels: self
                .stream
                .channels()
                .iter()
                .zip(&self.block.signals.channels)
                .map(|(c, s)| FrameChannel {
                    name: c.name().to_string(),
                    unit: c.unit().to_string(),
                    samples: match self.spec.resolution_digits {
                        Some(d) => s.samples.iter().map(|x| quantize(*x, d)).collect(),
                        None => s.samples.clone(),
                    },
                })
                .collect(),
            tach: None,
            tachs: vec![
                ShaftTach::once_per_rev("pinion", to_rig(&self.block.pinion_tach_s)),
                ShaftTach::once_per_rev("wheel", to_rig(&self.block.wheel_tach_s)),
            ],
            operating_point: Some(FrameOperatingPoint::of_pinion(
                Some(op.pinion_rpm),
                Some(op.pinion_torque_nm),
            )),
        };
        self.next_index += n as u64;
        self.sequence += 1;
        Ok(Some(frame))
    }
}

/// The model configuration the rig starts from: the profile's first point (or, when the
/// profile strays more than 45 % from it, the geometric middle of its speeds, so that the DAQ's
/// ±50 % limit holds), with the defect of the events at t = 0.
fn rig_config(spec: &RigSpec) -> Config {
    let mut config = spec.base.clone();
    let first = spec.profile.rows()[0];
    let (lo, hi) = spec.profile.rpm_range();
    let strays = (hi / first.pinion_rpm - 1.0).max(1.0 - lo / first.pinion_rpm) > 0.45;
    config.operating.pinion_rpm = if strays {
        (lo * hi).sqrt()
    } else {
        first.pinion_rpm
    };
    config.load.pinion_torque_nm = first.pinion_torque_nm;
    let mut at_start: Vec<&DefectEvent> = spec.defects.iter().filter(|e| e.at_s <= 0.0).collect();
    at_start.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    if let Some(e) = at_start.last() {
        config.defect.gear = e.gear;
        config.defect.severity = e.severity;
    }
    config
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::DefectGear;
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
            profile: OperatingProfile::constant(1015.0, 234.0),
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
            pulses.extend(f.once_per_rev_pulses_ns("pinion").iter().copied());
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
    fn under_a_ramp_the_tach_the_timestamps_and_the_operating_points_agree() {
        let ramp = OperatingProfile::new(vec![
            crate::model::OperatingRow {
                t_s: 0.0,
                pinion_rpm: 1000.0,
                pinion_torque_nm: 4500.0,
            },
            crate::model::OperatingRow {
                t_s: 2.0,
                pinion_rpm: 1100.0,
                pinion_torque_nm: 7700.0,
            },
        ])
        .expect("ramp");
        let mut s = spec(vec![]);
        s.profile = ramp.clone();
        s.duration_s = 2.0;
        let mut rig = RigAsset::new(s).expect("rig");
        let mut v = FrameValidator::new("a1", FrameLimits::default());
        let mut pulses = Vec::new();
        while let Some(f) = rig.next_frame().expect("frame") {
            v.accept_payload(&serde_json::to_vec(&f).expect("json"))
                .expect("valid");
            let t0 = f.start_time_ns as f64 * 1e-9;
            let mid = ramp.at(t0 + 0.05);
            let rpm = f.stated_pinion_rpm().expect("rpm");
            assert!((rpm - mid.pinion_rpm).abs() < 1e-9);
            assert!((f.stated_torque_nm().expect("T") - mid.pinion_torque_nm).abs() < 1e-6);
            pulses.extend(f.once_per_rev_pulses_ns("pinion").iter().copied());
        }
        // Each revolution lasts 60 / n at its middle (to the nanosecond rounding of the
        // frame's timestamps).
        assert!(pulses.len() > 30);
        for w in pulses.windows(2) {
            let mid_s = (w[0] + w[1]) as f64 * 0.5e-9;
            let expected_ns = 60e9 / ramp.at(mid_s).pinion_rpm;
            assert!(
                ((w[1] - w[0]) as f64 - expected_ns).abs() < 2.0,
                "revolution at {mid_s} s: {} ns vs {expected_ns} ns",
                w[1] - w[0]
            );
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
