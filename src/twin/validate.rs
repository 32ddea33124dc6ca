//! Frame validation (the manipulation layer's gate): every frame of an asset is decoded, checked
//! against the asset's stream so far, and either accepted (with any sequence gap counted) or
//! rejected with a reason that names what was wrong. Pure logic, no I/O.

use crate::diagnostics::cost::{timed, Stage};
use crate::stream::keys;
use crate::stream::messages::{VibrationFrame, FRAME_VERSIONS};
use crate::stream::schemas::FrameEncoding;

/// Limits on what a frame may be.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameLimits {
    /// Largest payload accepted (bytes); larger ones are rejected before decoding.
    pub max_payload_bytes: usize,
    /// Most samples per channel.
    pub max_samples: usize,
    /// Most channels.
    pub max_channels: usize,
    /// A start time this far past the expected one (with no sequence gap to explain it) is
    /// rejected as a timestamp jump (s).
    pub max_time_jump_s: f64,
    /// Pulses implying a shaft faster than this are implausible (rpm).
    pub max_shaft_rpm: f64,
}

impl Default for FrameLimits {
    /// 16 MiB, 262 144 samples, 16 channels, 1 s, 20 000 rpm.
    fn default() -> Self {
        Self {
            max_payload_bytes: 16 << 20,
            max_samples: 1 << 18,
            max_channels: 16,
            max_time_jump_s: 1.0,
            max_shaft_rpm: 20_000.0,
        }
    }
}

/// Why a frame was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Rejection {
    /// Larger than [`FrameLimits::max_payload_bytes`], not decoded.
    #[error("payload of {bytes} bytes exceeds the limit of {limit} bytes (not decoded)")]
    TooLarge {
        /// Payload size.
        bytes: usize,
        /// The limit.
        limit: usize,
    },
    /// Not JSON, or JSON of another shape (serde names the field, line and column); or, for a
    /// protobuf frame, bytes that are not a `geartwin.VibrationFrame` (prost says where).
    #[error("not a VibrationFrame: {0}")]
    Decode(String),
    /// Decoded, but a value is impossible.
    #[error("frame {sequence}: {what}")]
    Invalid {
        /// The frame's sequence number.
        sequence: u64,
        /// What was wrong.
        what: String,
    },
    /// The frame contradicts the asset's stream so far.
    #[error("frame {sequence}: {what}")]
    Inconsistent {
        /// The frame's sequence number.
        sequence: u64,
        /// What changed.
        what: String,
    },
}

impl Rejection {
    /// A short machine word for counting rejections by kind.
    pub fn kind(&self) -> &'static str {
        match self {
            Rejection::TooLarge { .. } => "too_large",
            Rejection::Decode(_) => "decode",
            Rejection::Invalid { .. } => "invalid",
            Rejection::Inconsistent { .. } => "inconsistent",
        }
    }
}

/// An accepted frame and what it said about the stream.
#[derive(Debug, Clone, PartialEq)]
pub struct Accepted {
    /// The frame, tach pulses de-duplicated.
    pub frame: VibrationFrame,
    /// Sequence numbers skipped just before it (frames lost).
    pub gap: u64,
    /// True when the frame does not continue the previous one (gap, restart, first frame): a
    /// consumer restarts its windows.
    pub discontinuity: bool,
    /// Problems repaired in place (e.g. duplicated tach pulses dropped).
    pub warnings: Vec<String>,
}

/// The stream of one asset as validation remembers it.
#[derive(Debug, Clone, PartialEq)]
struct StreamState {
    last_sequence: u64,
    next_start_ns: u64,
    sample_rate_hz: f64,
    channels: Vec<(String, String)>,
}

/// Validates one asset's frames in arrival order.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameValidator {
    asset: String,
    limits: FrameLimits,
    state: Option<StreamState>,
}

impl FrameValidator {
    /// A validator for `asset`'s frames.
    pub fn new(asset: &str, limits: FrameLimits) -> Self {
        Self {
            asset: asset.to_string(),
            limits,
            state: None,
        }
    }

    /// Decodes and validates one JSON payload.
    pub fn accept_payload(&mut self, payload: &[u8]) -> Result<Accepted, Rejection> {
        self.accept_encoded(payload, FrameEncoding::Json)
    }

    /// Decodes one payload in `encoding` and validates it: the checks after decoding are the
    /// same for every encoding.
    pub fn accept_encoded(
        &mut self,
        payload: &[u8],
        encoding: FrameEncoding,
    ) -> Result<Accepted, Rejection> {
        if payload.len() > self.limits.max_payload_bytes {
            return Err(Rejection::TooLarge {
                bytes: payload.len(),
                limit: self.limits.max_payload_bytes,
            });
        }
        let frame = timed(Stage::Decode, || encoding.decode_frame(payload))
            .map_err(|e| Rejection::Decode(e.to_string()))?;
        timed(Stage::Validate, || self.accept(frame))
    }

    /// Validates one decoded frame.
    pub fn accept(&mut self, mut frame: VibrationFrame) -> Result<Accepted, Rejection> {
        self.check_content(&frame)?;
        let mut warnings = clean_tach(&mut frame, self.limits.max_shaft_rpm)?;
        // A source that restarts numbers its frames from 0 again: a new stream, not a reversal.
        let restarted =
            frame.sequence == 0 && self.state.as_ref().is_some_and(|s| s.last_sequence > 0);
        if restarted {
            warnings.push(format!(
                "the source restarted (sequence 0 after {}): a new stream begins",
                self.state.as_ref().map_or(0, |s| s.last_sequence)
            ));
            self.state = None;
        }
        let (gap, discontinuity) = self.check_stream(&frame)?;
        self.remember(&frame);
        Ok(Accepted {
            frame,
            gap,
            discontinuity,
            warnings,
        })
    }

    /// Forgets the stream (the source restarted on purpose).
    pub fn reset(&mut self) {
        self.state = None;
    }

    fn check_content(&self, f: &VibrationFrame) -> Result<(), Rejection> {
        let invalid = |what: String| Rejection::Invalid {
            sequence: f.sequence,
            what,
        };
        if !FRAME_VERSIONS.contains(&f.schema_version) {
            return Err(invalid(format!(
                "schema_version {} is not one of the supported {FRAME_VERSIONS:?}",
                f.schema_version
            )));
        }
        check_version_fields(f).map_err(invalid)?;
        if f.asset != self.asset {
            return Err(invalid(format!(
                "asset `{}` does not match the key's asset `{}`",
                f.asset, self.asset
            )));
        }
        if !(f.sample_rate_hz.is_finite() && f.sample_rate_hz > 0.0) {
            return Err(invalid(format!(
                "sample_rate_hz must be finite and > 0, got {}",
                f.sample_rate_hz
            )));
        }
        if f.channels.is_empty() {
            return Err(invalid("no channels".into()));
        }
        if f.channels.len() > self.limits.max_channels {
            return Err(invalid(format!(
                "{} channels exceed the limit of {}",
                f.channels.len(),
                self.limits.max_channels
            )));
        }
        let n = f.channels[0].samples.len();
        if n == 0 {
            return Err(invalid("empty frame (no samples)".into()));
        }
        if n > self.limits.max_samples {
            return Err(invalid(format!(
                "{n} samples per channel exceed the limit of {}",
                self.limits.max_samples
            )));
        }
        for c in &f.channels {
            if c.samples.len() != n {
                return Err(invalid(format!(
                    "channel `{}` has {} samples, channel `{}` has {n}",
                    c.name,
                    c.samples.len(),
                    f.channels[0].name
                )));
            }
            if let Some(k) = c.samples.iter().position(|v| !v.is_finite()) {
                return Err(invalid(format!(
                    "channel `{}` sample {k} is {} (not finite)",
                    c.name, c.samples[k]
                )));
            }
        }
        if f.start_time_ns.checked_add(frame_duration_ns(f)).is_none() {
            return Err(invalid(format!(
                "{n} samples at {} Hz from {} ns end after the last representable time (2^64 ns)",
                f.sample_rate_hz, f.start_time_ns
            )));
        }
        if let Some(op) = &f.operating_point {
            for (name, v) in [
                ("operating_point.pinion_rpm", op.pinion_rpm),
                ("operating_point.pinion_torque_nm", op.pinion_torque_nm),
                ("operating_point.torque_nm", op.torque_nm),
                ("operating_point.power_kw", op.power_kw),
                ("operating_point.speed_rpm", op.speed_rpm),
            ] {
                if v.is_some_and(|v| !v.is_finite() || v < 0.0) {
                    return Err(invalid(format!("{name} must be finite and ≥ 0")));
                }
            }
        }
        Ok(())
    }

    fn check_stream(&self, f: &VibrationFrame) -> Result<(u64, bool), Rejection> {
        let Some(s) = &self.state else {
            return Ok((0, true));
        };
        let inconsistent = |what: String| Rejection::Inconsistent {
            sequence: f.sequence,
            what,
        };
        if f.sequence <= s.last_sequence {
            let how = if f.sequence == s.last_sequence {
                "repeated"
            } else {
                "going backwards"
            };
            return Err(inconsistent(format!(
                "sequence number {how} (last accepted {})",
                s.last_sequence
            )));
        }
        if f.sample_rate_hz != s.sample_rate_hz {
            return Err(inconsistent(format!(
                "sample rate changed mid-stream from {} Hz to {} Hz",
                s.sample_rate_hz, f.sample_rate_hz
            )));
        }
        let channels = channel_set(f);
        if channels != s.channels {
            return Err(inconsistent(format!(
                "channel set changed mid-stream from [{}] to [{}]",
                describe(&s.channels),
                describe(&channels)
            )));
        }
        let gap = f.sequence - s.last_sequence - 1;
        let frame_ns = frame_duration_ns(f);
        // Lost frames explain a later start; anything else must start where the last one ended.
        let expected = s.next_start_ns.saturating_add(gap.saturating_mul(frame_ns));
        let slack_ns = ((1e9 / f.sample_rate_hz).ceil() as u64).saturating_add(1_000);
        if f.start_time_ns.saturating_add(slack_ns) < s.next_start_ns {
            return Err(inconsistent(format!(
                "start time goes backwards: {} ns, the previous frame ended at {} ns",
                f.start_time_ns, s.next_start_ns
            )));
        }
        let jump_ns = (self.limits.max_time_jump_s * 1e9) as u64;
        if f.start_time_ns > expected.saturating_add(jump_ns) {
            return Err(inconsistent(format!(
                "start time {} ns is {:.3} s after the expected {} ns (timestamp in the future)",
                f.start_time_ns,
                (f.start_time_ns - expected) as f64 * 1e-9,
                expected
            )));
        }
        let continuous = gap == 0 && f.start_time_ns.abs_diff(s.next_start_ns) <= slack_ns;
        Ok((gap, !continuous))
    }

    fn remember(&mut self, f: &VibrationFrame) {
        self.state = Some(StreamState {
            last_sequence: f.sequence,
            next_start_ns: f.start_time_ns + frame_duration_ns(f),
            sample_rate_hz: f.sample_rate_hz,
            channels: channel_set(f),
        });
    }
}

/// The asset of a vibration key, if the key and the asset are well formed.
pub fn asset_of_key<'a>(prefix: &str, key: &'a str) -> Option<&'a str> {
    keys::asset_of(prefix, key).filter(|a| keys::is_valid_asset(a))
}

/// Length of a frame (ns).
pub fn frame_duration_ns(f: &VibrationFrame) -> u64 {
    let n = f.channels.first().map_or(0, |c| c.samples.len());
    (n as f64 / f.sample_rate_hz * 1e9).round() as u64
}

fn channel_set(f: &VibrationFrame) -> Vec<(String, String)> {
    f.channels
        .iter()
        .map(|c| (c.name.clone(), c.unit.clone()))
        .collect()
}

fn describe(channels: &[(String, String)]) -> String {
    channels
        .iter()
        .map(|(n, u)| format!("{n} ({u})"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Checks the tach pulses of both shafts: inside the frame, increasing, not faster than
/// `max_rpm`. Exact duplicates are dropped with a warning; anything else rejects the frame.
fn clean_tach(f: &mut VibrationFrame, max_rpm: f64) -> Result<Vec<String>, Rejection> {
    let start = f.start_time_ns;
    let end = start + frame_duration_ns(f);
    let sequence = f.sequence;
    let mut warnings = Vec::new();
    let mut trains: Vec<(String, u32, &mut Vec<u64>)> = Vec::new();
    if let Some(t) = f.tach.as_mut() {
        trains.push(("pinion".into(), 1, &mut t.pinion_pulse_times_ns));
        trains.push(("wheel".into(), 1, &mut t.wheel_pulse_times_ns));
    }
    trains.extend(
        f.tachs
            .iter_mut()
            .map(|t| (t.shaft.clone(), t.pulses_per_rev, &mut t.pulse_times_ns)),
    );
    for (shaft, ppr, pulses) in trains {
        let invalid = |what: String| Rejection::Invalid { sequence, what };
        if ppr == 0 {
            return Err(invalid(format!(
                "tach of shaft `{shaft}`: pulses_per_rev must be ≥ 1"
            )));
        }
        let min_period_ns = (60e9 / (max_rpm * f64::from(ppr))) as u64;
        let before = pulses.len();
        pulses.dedup();
        if pulses.len() < before {
            warnings.push(format!(
                "frame {sequence}: {} duplicated {shaft} tach pulse(s) dropped",
                before - pulses.len()
            ));
        }
        if let Some(t) = pulses.iter().find(|t| **t < start || **t >= end) {
            return Err(invalid(format!(
                "{shaft} tach pulse at {t} ns lies outside the frame [{start}, {end}) ns"
            )));
        }
        for w in pulses.windows(2) {
            if w[1] < w[0] {
                return Err(invalid(format!(
                    "{shaft} tach pulses not in time order ({} ns after {} ns)",
                    w[1], w[0]
                )));
            }
            if w[1] - w[0] < min_period_ns {
                return Err(invalid(format!(
                    "{shaft} tach pulses {} ns apart imply more than {max_rpm} rpm at {ppr} \
                     pulse(s) per revolution (implausible)",
                    w[1] - w[0]
                )));
            }
        }
    }
    Ok(warnings)
}

/// Version 1 frames carry `tach` and the pinion's operating point; version 2 frames `tachs`
/// and a DAQ's (one shaft named once).
fn check_version_fields(f: &VibrationFrame) -> Result<(), String> {
    let op = f.operating_point.clone().unwrap_or_default();
    let v2_op = op.torque_nm.is_some()
        || op.power_kw.is_some()
        || op.speed_rpm.is_some()
        || op.speed_shaft.is_some();
    let v1_op = op.pinion_rpm.is_some() || op.pinion_torque_nm.is_some();
    match f.schema_version {
        1 if f.tach.is_none() => Err("missing field `tach` (required in a version-1 frame; a version-2 frame has `tachs`)".into()),
        1 if !f.tachs.is_empty() => Err("`tachs` is a version-2 field (this frame says version 1; use `tach`)".into()),
        1 if v2_op => Err("operating_point of a version-1 frame has pinion_rpm and pinion_torque_nm only".into()),
        2 if f.tach.is_some() => Err("`tach` is a version-1 field (this frame says version 2; use `tachs`)".into()),
        2 if v1_op => Err("operating_point of a version-2 frame has torque_nm, power_kw, speed_rpm and speed_shaft".into()),
        2 if op.speed_rpm.is_some() != op.speed_shaft.is_some() => {
            Err("operating_point.speed_rpm needs speed_shaft (and the reverse)".into())
        }
        _ => {
            let mut seen = std::collections::BTreeSet::new();
            match f.tachs.iter().find(|t| !seen.insert(t.shaft.as_str())) {
                Some(t) => Err(format!("two tach trains for shaft `{}`", t.shaft)),
                None => Ok(()),
            }
        }
    }
}
