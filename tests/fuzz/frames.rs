//! Target `frames`: frame decoding and validation, and the per-asset pipeline behind it.

use std::sync::Arc;

use geartwin::alarm::{AlarmCommand, CommandAction, Level, Location, ShelveRequest};
use geartwin::stream::messages::{
    FrameChannel, FrameOperatingPoint, FrameTach, VibrationFrame, SCHEMA_VERSION,
};
use geartwin::stream::schemas;
use geartwin::twin::asset::{AssetPipeline, Emitted};
use geartwin::twin::bank::BankCache;
use geartwin::twin::settings::{TwinOptions, TwinSettings};
use geartwin::twin::signatures::SignatureSetup;
use geartwin::twin::validate::{
    frame_duration_ns, Accepted, FrameLimits, FrameValidator, Rejection,
};
use proptest::prelude::*;

use crate::mutate::{apply_bytes, byte_mut, json_edit, write_edited, ByteMut, JsonEdit};
use crate::support::{self, guard, run, seq_file, tally};

/// The asset every generated frame is (mostly) for.
pub const ASSET: &str = "wt01";

// ---------------------------------------------------------------------------------------------
// The validator's contract

/// A validator and what the harness knows of its stream: the last accepted sequence number.
pub struct Checked {
    pub validator: FrameValidator,
    pub limits: FrameLimits,
    pub last: Option<u64>,
}

impl Checked {
    pub fn new() -> Self {
        let limits = FrameLimits::default();
        Self {
            validator: FrameValidator::new(ASSET, limits),
            limits,
            last: None,
        }
    }

    /// The source restarted.
    pub fn reset(&mut self) {
        self.validator.reset();
        self.last = None;
    }

    /// Feeds one payload and checks the result against the documented invariants.
    pub fn feed(&mut self, payload: &[u8]) -> Result<Accepted, Rejection> {
        let before = self.validator.clone();
        let result = self.validator.accept_payload(payload);
        match &result {
            Ok(a) => {
                check_accepted(a, self.last, &self.limits);
                let decoded: VibrationFrame =
                    serde_json::from_slice(payload).expect("an accepted payload decodes");
                let mut expected = decoded;
                expected
                    .tach
                    .as_mut()
                    .expect("v1 tach")
                    .pinion_pulse_times_ns
                    .dedup();
                expected
                    .tach
                    .as_mut()
                    .expect("v1 tach")
                    .wheel_pulse_times_ns
                    .dedup();
                assert_eq!(
                    a.frame, expected,
                    "the frame is the payload, tach de-duplicated"
                );
                self.last = Some(a.frame.sequence);
            }
            Err(r) => {
                check_rejection(r, payload.len(), &self.limits);
                assert!(
                    self.validator == before,
                    "a rejected frame must leave the stream as it was ({r})"
                );
            }
        }
        result
    }
}

/// The documented invariants of an accepted frame, given the last accepted sequence number.
pub fn check_accepted(a: &Accepted, last: Option<u64>, limits: &FrameLimits) {
    let f = &a.frame;
    assert_eq!(f.schema_version, SCHEMA_VERSION);
    assert_eq!(f.asset, ASSET);
    assert!(
        f.sample_rate_hz.is_finite() && f.sample_rate_hz > 0.0,
        "sample rate {}",
        f.sample_rate_hz
    );
    assert!(!f.channels.is_empty() && f.channels.len() <= limits.max_channels);
    let n = f.channels[0].samples.len();
    assert!(n >= 1 && n <= limits.max_samples, "{n} samples");
    for c in &f.channels {
        assert_eq!(c.samples.len(), n, "channel lengths differ");
        assert!(
            c.samples.iter().all(|v| v.is_finite()),
            "non-finite sample accepted"
        );
    }
    if let Some(op) = &f.operating_point {
        let values = [
            op.pinion_rpm,
            op.pinion_torque_nm,
            op.torque_nm,
            op.power_kw,
            op.speed_rpm,
        ];
        for v in values.into_iter().flatten() {
            assert!(v.is_finite() && v >= 0.0, "operating point {v}");
        }
    }
    let start = f.start_time_ns;
    let end = start
        .checked_add(frame_duration_ns(f))
        .expect("an accepted frame ends at a representable time");
    for train in f.tach_trains() {
        let pulses = train.pulse_times_ns;
        assert!(
            pulses.iter().all(|t| (start..end).contains(t)),
            "pulse outside [{start}, {end}): {pulses:?}"
        );
        assert!(
            pulses.windows(2).all(|w| w[0] < w[1]),
            "pulses not increasing: {pulses:?}"
        );
    }
    match last {
        None => {
            assert_eq!(a.gap, 0, "first frame with a gap");
            assert!(a.discontinuity, "the first frame starts the stream");
        }
        // A source that numbers from 0 again has restarted: a new stream, said in a warning.
        Some(last) if f.sequence == 0 && last > 0 => {
            assert_eq!(a.gap, 0, "a restart is not a gap");
            assert!(a.discontinuity, "a restart starts a new stream");
            assert!(
                a.warnings.iter().any(|w| w.contains("restarted")),
                "a restart is reported: {:?}",
                a.warnings
            );
        }
        Some(last) => {
            assert!(f.sequence > last, "sequence {} after {last}", f.sequence);
            assert_eq!(a.gap, f.sequence - last - 1, "gap accounting");
            if a.gap > 0 {
                assert!(a.discontinuity, "a gap is a discontinuity");
            }
        }
    }
    assert!(a.warnings.iter().all(|w| !w.trim().is_empty()));
}

/// What every rejection must be: a non-empty reason of one of the four kinds.
pub fn check_rejection(r: &Rejection, bytes: usize, limits: &FrameLimits) {
    let text = r.to_string();
    assert!(!text.trim().is_empty(), "empty rejection");
    match r {
        Rejection::TooLarge { bytes: b, limit } => {
            assert_eq!((*b, *limit), (bytes, limits.max_payload_bytes));
            assert!(bytes > limits.max_payload_bytes);
        }
        Rejection::Decode(why) => assert!(!why.trim().is_empty(), "empty decode error"),
        Rejection::Invalid { what, .. } | Rejection::Inconsistent { what, .. } => {
            assert!(!what.trim().is_empty(), "empty reason: {text}")
        }
    }
    assert!(["too_large", "decode", "invalid", "inconsistent"].contains(&r.kind()));
}

// ---------------------------------------------------------------------------------------------
// Generators

const CHANNELS: &[(&str, &str)] = &[
    ("acc_pinion_x_mps2", "m/s^2"),
    ("acc_wheel_x_mps2", "m/s^2"),
    ("acc_pinion_y_mps2", "m/s^2"),
    ("dte_m", "m"),
    ("x", ""),
];

/// A frame before it is built: what varies, in a form that shrinks well.
#[derive(Debug, Clone)]
pub struct FrameSpec {
    pub asset_other: bool,
    pub sequence: u64,
    pub start_time_ns: u64,
    pub sample_rate_hz: f64,
    pub channels: Vec<usize>,
    pub samples: Vec<f64>,
    pub pinion: Vec<f64>,
    pub wheel: Vec<f64>,
    pub operating_point: Option<(Option<f64>, Option<f64>)>,
}

impl FrameSpec {
    /// The frame: channel `k` holds `samples` rotated by `k`; pulses at their fraction of the
    /// frame's length.
    pub fn build(&self) -> VibrationFrame {
        let n = self.samples.len();
        let channels = self
            .channels
            .iter()
            .enumerate()
            .map(|(k, c)| {
                let (name, unit) = CHANNELS[c % CHANNELS.len()];
                let mut samples = self.samples.clone();
                if n > 0 {
                    samples.rotate_left(k % n);
                }
                FrameChannel {
                    name: name.to_string(),
                    unit: unit.to_string(),
                    samples,
                }
            })
            .collect();
        let mut f = VibrationFrame {
            schema_version: SCHEMA_VERSION,
            asset: if self.asset_other { "wt02" } else { ASSET }.to_string(),
            sequence: self.sequence,
            start_time_ns: self.start_time_ns,
            sample_rate_hz: self.sample_rate_hz,
            channels,
            tach: Some(FrameTach::default()),
            tachs: Vec::new(),
            operating_point: self
                .operating_point
                .map(|(rpm, torque)| FrameOperatingPoint {
                    pinion_rpm: rpm,
                    pinion_torque_nm: torque,
                    ..FrameOperatingPoint::default()
                }),
        };
        let duration = frame_duration_ns(&f) as f64;
        let at = |fractions: &[f64]| -> Vec<u64> {
            let mut t: Vec<u64> = fractions
                .iter()
                .map(|x| self.start_time_ns.saturating_add((x * duration) as u64))
                .collect();
            t.sort_unstable();
            t
        };
        f.tach.as_mut().expect("v1 tach").pinion_pulse_times_ns = at(&self.pinion);
        f.tach.as_mut().expect("v1 tach").wheel_pulse_times_ns = at(&self.wheel);
        f
    }
}

fn sample_rate() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => Just(25_600.0),
        2 => Just(12_800.0),
        1 => Just(1_000.0),
        2 => 1e-3..1e7f64,
        1 => prop::sample::select(vec![
            5e-324, 1e-300, 1e-12, 1e-9, 0.1, 1.0, 7.0, 1e12, 1e18, 1e300, f64::MAX, 0.0, -1.0,
        ]),
    ]
}

fn sample_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -50.0..50.0f64,
        1 => Just(0.0),
        1 => prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL | prop::num::f64::ZERO,
    ]
}

fn time_ns() -> impl Strategy<Value = u64> {
    prop_oneof![
        6 => 0..1_000_000_000_000u64,
        1 => Just(0u64),
        1 => any::<u64>(),
        1 => (0..1_000_000_000u64).prop_map(|d| u64::MAX - d),
    ]
}

fn fractions() -> impl Strategy<Value = Vec<f64>> {
    prop_oneof![
        3 => Just(vec![]),
        3 => prop::collection::vec(0.0..1.0f64, 1..3),
        1 => prop::collection::vec(prop_oneof![0.0..1.0f64, Just(0.0), Just(0.999_999), -0.5..1.5f64], 0..6),
    ]
}

fn rpm_or_torque() -> impl Strategy<Value = Option<f64>> {
    prop::option::of(prop_oneof![
        4 => 0.0..3_000.0f64,
        1 => prop::sample::select(vec![0.0, 59.0, 60.0, 1015.0, 20_000.0, -1.0, 1e300, 5e-324]),
    ])
}

/// Any frame spec; `weird` widens every field beyond what a sane source sends.
pub fn frame_spec(max_samples: usize) -> impl Strategy<Value = FrameSpec> {
    (
        prop::bool::weighted(0.03),
        prop_oneof![8 => 0..1_000u64, 1 => any::<u64>()],
        time_ns(),
        sample_rate(),
        prop_oneof![
            8 => Just(vec![0usize]),
            3 => prop::collection::vec(0..CHANNELS.len(), 1..4),
            1 => prop::collection::vec(0..CHANNELS.len(), 0..18),
        ],
        prop::collection::vec(sample_value(), 0..max_samples),
        fractions(),
        fractions(),
        prop::option::weighted(0.2, (rpm_or_torque(), rpm_or_torque())),
    )
        .prop_map(
            |(
                asset_other,
                sequence,
                start_time_ns,
                sample_rate_hz,
                channels,
                samples,
                pinion,
                wheel,
                operating_point,
            )| {
                FrameSpec {
                    asset_other,
                    sequence,
                    start_time_ns,
                    sample_rate_hz,
                    channels,
                    samples,
                    pinion,
                    wheel,
                    operating_point,
                }
            },
        )
}

/// A frame of a well-behaved source: 1–3 channels, 1–48 samples, time in range.
pub fn sane_frame_spec() -> impl Strategy<Value = FrameSpec> {
    (
        prop::sample::select(vec![25_600.0, 12_800.0, 51_200.0, 1_000.0, 44_100.0, 100.0]),
        prop_oneof![3 => Just(vec![0usize]), 1 => Just(vec![0usize, 1]), 1 => Just(vec![0usize, 1, 3])],
        prop::collection::vec(-50.0..50.0f64, 1..48),
        0..1_000_000_000_000_000u64,
        0..1_000_000u64,
    )
        .prop_map(|(sample_rate_hz, channels, samples, start_time_ns, sequence)| FrameSpec {
            asset_other: false,
            sequence,
            start_time_ns,
            sample_rate_hz,
            channels,
            samples,
            pinion: vec![],
            wheel: vec![],
            operating_point: None,
        })
}

fn json(f: &VibrationFrame) -> Vec<u8> {
    serde_json::to_vec(f).expect("a frame serialises")
}

/// A valid frame's JSON with structure-aware edits, then byte damage.
pub fn mutated_payload(f: &VibrationFrame, edits: &[JsonEdit], bytes: &[ByteMut]) -> Vec<u8> {
    let value = serde_json::to_value(f).expect("a frame is a JSON value");
    let mut out = write_edited(&value, edits).into_bytes();
    apply_bytes(&mut out, bytes);
    out
}

/// One change a source may make between two frames.
#[derive(Debug, Clone)]
pub enum Step {
    /// The next frame, continuous.
    Next,
    /// `k` frames lost first.
    Gap(u64),
    /// The last frame again.
    Repeat,
    /// A sequence number `k` back.
    Back(u64),
    /// Continuous by sequence, start time moved by `ns`.
    Jitter(i64),
    /// Continuous by sequence, start time `ns` later.
    Jump(u64),
    /// Sequence and start time set outright.
    Set { sequence: u64, start_ns: u64 },
    /// The source changes its rate.
    Rate(f64),
    /// The source renames its first channel.
    Rename(usize),
    /// The source adds a channel.
    AddChannel(usize),
    /// The source drops its last channel.
    DropChannel,
    /// The source changes its frame length.
    Resize(usize),
    /// This frame has a pulse at `fraction` of its length (may lie outside).
    Pulse(f64),
    /// This frame's pulses are duplicated.
    DupPulses,
    /// This frame's pulses are reversed.
    ReversePulses,
    /// This frame has two pinion pulses `ns` apart.
    CloseP(u64),
    /// This frame states an operating point.
    Op(Option<f64>, Option<f64>),
    /// One sample of this frame is replaced by JSON text (`null`, `1e999`, …).
    Sample(usize, usize),
    /// The validator is reset (the source restarted on purpose).
    Reset,
}

pub fn step() -> impl Strategy<Value = Step> {
    prop_oneof![
        12 => Just(Step::Next),
        3 => prop_oneof![1..4u64, any::<u64>()].prop_map(Step::Gap),
        2 => Just(Step::Repeat),
        2 => prop_oneof![1..4u64, any::<u64>()].prop_map(Step::Back),
        2 => prop_oneof![-2_000_000i64..2_000_000, any::<i64>()].prop_map(Step::Jitter),
        2 => prop_oneof![0..3_000_000_000u64, any::<u64>()].prop_map(Step::Jump),
        1 => (any::<u64>(), time_ns()).prop_map(|(sequence, start_ns)| Step::Set { sequence, start_ns }),
        1 => sample_rate().prop_map(Step::Rate),
        1 => (0..CHANNELS.len()).prop_map(Step::Rename),
        1 => (0..CHANNELS.len()).prop_map(Step::AddChannel),
        1 => Just(Step::DropChannel),
        1 => (0..64usize).prop_map(Step::Resize),
        2 => prop_oneof![0.0..1.0f64, -1.0..2.0f64].prop_map(Step::Pulse),
        1 => Just(Step::DupPulses),
        1 => Just(Step::ReversePulses),
        1 => (0..5_000_000u64).prop_map(Step::CloseP),
        1 => (rpm_or_torque(), rpm_or_torque()).prop_map(|(r, t)| Step::Op(r, t)),
        1 => (any::<usize>(), 0..8usize).prop_map(|(i, t)| Step::Sample(i, t)),
        1 => Just(Step::Reset),
    ]
}

/// A sample value no generator makes, replaced in the text by a token.
const SENTINEL: f64 = 1.234_567_890_123_456_7e-300;

const SAMPLE_TOKENS: &[&str] = &[
    "null", "1e999", "-1e999", "\"1\"", "[]", "NaN", "1e308", "-0",
];

/// A source that follows the steps; it moves on from each frame it sends, accepted or not.
pub struct Source {
    spec: FrameSpec,
    sent: bool,
}

impl Source {
    pub fn new(spec: FrameSpec) -> Self {
        Self { spec, sent: false }
    }

    /// The payload of the next frame (`None` for [`Step::Reset`]).
    pub fn payload(&mut self, step: &Step) -> Option<Vec<u8>> {
        let s = &mut self.spec;
        let duration = frame_duration_ns(&s.build());
        let advance = |s: &mut FrameSpec, frames: u64| {
            if self.sent {
                s.sequence = s.sequence.wrapping_add(frames);
                s.start_time_ns = s.start_time_ns.wrapping_add(duration.wrapping_mul(frames));
            }
        };
        let mut one_off: Option<FrameSpec> = None;
        let mut edit: Option<(usize, usize)> = None;
        let mut tach: Option<&Step> = None;
        match step {
            Step::Next => advance(s, 1),
            Step::Gap(k) => advance(s, k.wrapping_add(1)),
            Step::Repeat => {}
            Step::Back(k) => s.sequence = s.sequence.wrapping_sub(*k),
            Step::Jitter(ns) => {
                advance(s, 1);
                s.start_time_ns = s.start_time_ns.wrapping_add_signed(*ns);
            }
            Step::Jump(ns) => {
                advance(s, 1);
                s.start_time_ns = s.start_time_ns.wrapping_add(*ns);
            }
            Step::Set { sequence, start_ns } => {
                s.sequence = *sequence;
                s.start_time_ns = *start_ns;
            }
            Step::Rate(fs) => {
                advance(s, 1);
                s.sample_rate_hz = *fs;
            }
            Step::Rename(c) => {
                advance(s, 1);
                if let Some(first) = s.channels.first_mut() {
                    *first = *c;
                }
            }
            Step::AddChannel(c) => {
                advance(s, 1);
                s.channels.push(*c);
            }
            Step::DropChannel => {
                advance(s, 1);
                s.channels.pop();
            }
            Step::Resize(n) => {
                advance(s, 1);
                s.samples.resize(*n, 0.25);
            }
            Step::Op(r, t) => {
                advance(s, 1);
                let mut o = s.clone();
                o.operating_point = Some((*r, *t));
                one_off = Some(o);
            }
            Step::Sample(i, t) => {
                advance(s, 1);
                edit = Some((*i, *t));
            }
            Step::Pulse(_) | Step::DupPulses | Step::ReversePulses | Step::CloseP(_) => {
                advance(s, 1);
                tach = Some(step);
            }
            Step::Reset => return None,
        }
        self.sent = true;
        let mut frame = one_off.as_ref().unwrap_or(&self.spec).build();
        let (start, d) = (frame.start_time_ns, frame_duration_ns(&frame));
        let p = &mut frame.tach.as_mut().expect("v1 tach").pinion_pulse_times_ns;
        match tach {
            Some(Step::Pulse(x)) => p.push((start as f64 + x * d as f64) as u64),
            Some(Step::DupPulses) => {
                let copy = p.clone();
                p.extend(copy);
                p.sort_unstable();
            }
            Some(Step::ReversePulses) => {
                p.push(start.saturating_add(d / 2));
                p.push(start);
                p.reverse();
            }
            Some(Step::CloseP(ns)) => {
                p.clear();
                p.push(start);
                p.push(start.saturating_add(*ns));
            }
            _ => {}
        }
        if let Some((i, t)) = edit {
            if let Some(c) = frame.channels.first_mut().filter(|c| !c.samples.is_empty()) {
                let k = i % c.samples.len();
                c.samples[k] = SENTINEL;
                let text = String::from_utf8(json(&frame)).expect("utf8");
                let token = SAMPLE_TOKENS[t % SAMPLE_TOKENS.len()];
                return Some(text.replacen(&SENTINEL.to_string(), token, 1).into_bytes());
            }
        }
        let bytes = json(&frame);
        Some(bytes)
    }
}

// ---------------------------------------------------------------------------------------------
// The pipeline

/// Settings of a pipeline for fuzzing: the paper's gearbox, with the twin's integration made
/// cheap (64 steps per mesh, no transient) and signature banks that fail at once, so that a
/// frame which reaches the twin or a diagnosis costs microseconds rather than a bank build.
pub fn cheap_options(dir: &std::path::Path) -> TwinOptions {
    let mut s = TwinOptions {
        cache_dir: dir.to_path_buf(),
        ..TwinOptions::default()
    };
    s.base.sim.steps_per_mesh = 64;
    s.base.sim.transient_mesh_periods = 0;
    s
}

/// A pipeline for [`ASSET`] with `settings`.
pub fn pipeline(settings: TwinSettings) -> AssetPipeline {
    // Records of negative length: every bank build fails at once.
    let failing = SignatureSetup {
        duration_s: -1.0,
        ..settings.signatures().clone()
    };
    let banks = Arc::new(BankCache::new(failing, settings.cache_dir().to_path_buf()));
    AssetPipeline::new(ASSET, Arc::new(settings), banks)
}

fn pipeline_dir() -> &'static std::path::Path {
    static DIR: std::sync::OnceLock<std::path::PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(|| support::temp_dir("pipeline"))
}

/// A pipeline with cheap settings in this process's temp folder.
pub fn cheap_pipeline() -> AssetPipeline {
    pipeline(TwinSettings::new(cheap_options(pipeline_dir())).expect("valid settings"))
}

/// What every output of the pipeline must be: keyed, JSON where it is not the input itself.
pub fn check_emitted(out: &[Emitted], input: &[u8]) {
    for e in out {
        assert!(!e.key.is_empty());
        let raw_input = !e.publish
            && (e.schema.name == schemas::VIBRATION_FRAME.name
                || e.schema.name == schemas::ALARM_COMMAND.name);
        if raw_input {
            assert_eq!(e.payload, input, "the recorded input is the payload");
        } else {
            assert!(
                serde_json::from_slice::<serde_json::Value>(&e.payload).is_ok(),
                "{} output is not JSON",
                e.schema.name
            );
        }
    }
}

/// Feeds one payload and checks the counters still add up.
pub fn pipeline_frame(p: &mut AssetPipeline, payload: &[u8]) {
    let before = p.counters();
    let out = p.on_frame(payload);
    let c = p.counters();
    assert_eq!(c.received, before.received + 1);
    assert_eq!(
        c.received,
        c.accepted + c.rejected,
        "received = accepted + rejected: {c:?}"
    );
    assert!(c.accepted + c.rejected == before.accepted + before.rejected + 1);
    check_emitted(&out, payload);
    if c.rejected > before.rejected {
        assert!(
            out.iter()
                .any(|e| e.schema.name == schemas::FOXGLOVE_LOG.name),
            "a rejected frame is logged"
        );
    }
}

/// A pipeline whose alarms exist: one idle window of 50 samples at 1 kHz was diagnosed.
pub fn pipeline_with_alarms() -> AssetPipeline {
    let settings = TwinSettings::new(TwinOptions {
        fs_hz: 1_000.0,
        window_s: 0.05,
        hop_s: 0.05,
        ..cheap_options(pipeline_dir())
    })
    .expect("valid settings");
    let mut p = pipeline(settings);
    let spec = FrameSpec {
        asset_other: false,
        sequence: 0,
        start_time_ns: 1_000_000_000,
        sample_rate_hz: 1_000.0,
        channels: vec![0],
        samples: (0..50).map(|i| (f64::from(i) * 0.7).sin()).collect(),
        pinion: vec![],
        wheel: vec![],
        operating_point: None,
    };
    pipeline_frame(&mut p, &json(&spec.build()));
    assert_eq!(p.counters().diagnosed, 1, "the idle window was diagnosed");
    assert!(!p.status().alarms.is_empty(), "the alarms exist");
    p
}

/// Feeds one command payload and checks it was recorded and answered.
pub fn pipeline_command(p: &mut AssetPipeline, payload: &[u8]) {
    let before = p.counters();
    let out = p.on_command(payload);
    assert_eq!(p.counters(), before, "a command changes no frame counter");
    assert!(out.len() >= 2, "the command is recorded and answered");
    assert_eq!(out[0].schema.name, schemas::ALARM_COMMAND.name);
    check_emitted(&out, payload);
}

fn command_spec() -> impl Strategy<Value = AlarmCommand> {
    let action = prop_oneof![
        Just(CommandAction::Acknowledge),
        Just(CommandAction::Shelve {
            shelve: ShelveRequest::OneShot
        }),
        prop_oneof![Just(0u64), 1..100_000u64, any::<u64>()].prop_map(|duration_s| {
            CommandAction::Shelve {
                shelve: ShelveRequest::Timed { duration_s },
            }
        }),
        Just(CommandAction::Unshelve),
        Just(CommandAction::RemoveFromService),
        Just(CommandAction::ReturnToService),
    ];
    (
        prop_oneof![8 => Just(ASSET.to_string()), 1 => "[a-z0-9]{0,6}"],
        prop::sample::select(vec![Location::Wheel, Location::Pinion, Location::Sensor]),
        prop::sample::select(vec![Level::Alert, Level::Danger]),
        "[a-z]{0,8}",
        action,
        prop::option::of(".{0,40}"),
    )
        .prop_map(
            |(asset, location, level, user, action, comment)| AlarmCommand {
                asset,
                location,
                level,
                user,
                action,
                comment,
            },
        )
}

// ---------------------------------------------------------------------------------------------
// The properties

fn some(payloads: &[Vec<u8>]) -> Vec<Option<Vec<u8>>> {
    payloads.iter().cloned().map(Some).collect()
}

/// Arbitrary bytes, also after a good frame.
#[test]
fn validator_on_arbitrary_bytes() {
    let strategy = (
        prop_oneof![
            prop::collection::vec(any::<u8>(), 0..256),
            "\\PC{0,200}".prop_map(String::into_bytes),
        ],
        any::<bool>(),
        sane_frame_spec(),
    );
    run(
        "frames.bytes",
        support::cases(),
        strategy,
        |(bytes, after_good, good)| {
            guard("frames", "bin", &bytes, || {
                let mut v = Checked::new();
                if after_good {
                    v.feed(&json(&good.build()))
                        .expect("a sane first frame is accepted");
                }
                let _ = v.feed(&bytes);
            });
            tally("frames.bytes", 1 + u64::from(after_good));
        },
    );
}

/// A valid frame with fields deleted, duplicated, added or retyped, numbers made huge or
/// non-finite, nesting deepened, and bytes damaged; fed fresh or as the next frame.
#[test]
fn validator_on_mutated_frames() {
    let strategy = (
        sane_frame_spec(),
        frame_spec(40),
        prop::collection::vec(json_edit(), 0..4),
        prop::collection::vec(byte_mut(), 0..4),
        any::<bool>(),
    );
    run(
        "frames.mutated",
        support::cases(),
        strategy,
        |(first, mut spec, edits, damage, as_next)| {
            if as_next {
                spec.sequence = first.sequence.wrapping_add(1);
                spec.start_time_ns = first
                    .start_time_ns
                    .wrapping_add(frame_duration_ns(&first.build()));
            }
            let first = json(&first.build());
            let payload = mutated_payload(&spec.build(), &edits, &damage);
            let file = seq_file(&if as_next {
                vec![Some(first.clone()), Some(payload.clone())]
            } else {
                vec![Some(payload.clone())]
            });
            guard("frames", "seq", &file, || {
                let mut v = Checked::new();
                if as_next {
                    v.feed(&first).expect("a sane first frame is accepted");
                }
                let _ = v.feed(&payload);
            });
            tally("frames.mutated", 1 + u64::from(as_next));
        },
    );
}

/// Streams of structurally valid frames with random sequence, time, rate, channel, length and
/// tach changes: every answer keeps the invariants and the gap accounting.
#[test]
fn validator_on_streams() {
    let strategy = (frame_spec(32), prop::collection::vec(step(), 1..24));
    run(
        "frames.streams",
        support::cases(),
        strategy,
        |(start, steps)| {
            let mut source = Source::new(start);
            let payloads: Vec<Option<Vec<u8>>> = steps.iter().map(|s| source.payload(s)).collect();
            guard("frames", "seq", &seq_file(&payloads), || {
                replay_validator(&payloads)
            });
            tally("frames.streams", payloads.len() as u64);
        },
    );
}

/// Feeds a stream to one validator (`None`: reset), checking every answer.
pub fn replay_validator(payloads: &[Option<Vec<u8>>]) {
    let mut v = Checked::new();
    for p in payloads {
        match p {
            Some(p) => {
                let _ = v.feed(p);
            }
            None => v.reset(),
        }
    }
}

/// A well-behaved source is accepted whole: no gap, continuous after the first frame.
#[test]
fn a_clean_stream_is_accepted_whole() {
    let strategy = (
        sane_frame_spec(),
        1..40u64,
        prop::option::of(3_000_000u64..200_000_000),
    );
    run(
        "frames.clean",
        support::cases(),
        strategy,
        |(start, frames, pulse_every)| {
            let first = start.build();
            let n = first.channels[0].samples.len() as f64;
            let t0 = first.start_time_ns;
            let payloads: Vec<Vec<u8>> = (0..frames)
                .map(|k| {
                    let mut f = first.clone();
                    f.sequence += k;
                    // Times from the sample index, as a DAQ stamps them.
                    f.start_time_ns = t0 + (k as f64 * n / f.sample_rate_hz * 1e9).round() as u64;
                    if let Some(period) = pulse_every {
                        let end = f.start_time_ns + frame_duration_ns(&f);
                        let first_pulse = f.start_time_ns.div_ceil(period) * period;
                        f.tach.as_mut().expect("v1 tach").pinion_pulse_times_ns =
                            (first_pulse..end).step_by(period as usize).collect();
                    }
                    json(&f)
                })
                .collect();
            guard("frames", "seq", &seq_file(&some(&payloads)), || {
                let mut v = Checked::new();
                for (k, p) in payloads.iter().enumerate() {
                    let a = v
                        .feed(p)
                        .unwrap_or_else(|r| panic!("frame {k} of a clean stream rejected: {r}"));
                    assert_eq!(a.gap, 0);
                    assert_eq!(a.discontinuity, k == 0, "frame {k}");
                    assert!(a.warnings.is_empty());
                }
            });
            tally("frames.clean", frames);
        },
    );
}

#[derive(Debug, Clone)]
enum PipelineItem {
    Step(Step),
    Damaged(Vec<JsonEdit>, Vec<ByteMut>),
    Garbage(Vec<u8>),
}

/// The whole pipeline on a mix of garbage, damaged and good frames: it never panics and every
/// frame is counted once.
#[test]
fn pipeline_on_mixed_frames() {
    let item = prop_oneof![
        4 => step().prop_map(PipelineItem::Step),
        1 => (prop::collection::vec(json_edit(), 0..3), prop::collection::vec(byte_mut(), 0..3))
            .prop_map(|(e, b)| PipelineItem::Damaged(e, b)),
        1 => prop::collection::vec(any::<u8>(), 0..64).prop_map(PipelineItem::Garbage),
    ];
    let strategy = (frame_spec(32), prop::collection::vec(item, 1..16));
    run(
        "frames.pipeline",
        support::cases(),
        strategy,
        |(start, items)| {
            let mut source = Source::new(start.clone());
            let payloads: Vec<Vec<u8>> = items
                .iter()
                .filter_map(|item| match item {
                    PipelineItem::Step(s) => source.payload(s),
                    PipelineItem::Damaged(e, b) => Some(mutated_payload(&start.build(), e, b)),
                    PipelineItem::Garbage(g) => Some(g.clone()),
                })
                .collect();
            guard("frames", "seq", &seq_file(&some(&payloads)), || {
                replay_pipeline(&payloads)
            });
            tally("frames.pipeline", payloads.len() as u64);
        },
    );
}

/// Feeds payloads to one fresh pipeline, checking the counters after each.
pub fn replay_pipeline(payloads: &[Vec<u8>]) {
    let mut p = cheap_pipeline();
    for payload in payloads {
        pipeline_frame(&mut p, payload);
    }
}

/// Operator commands, well formed, damaged and garbage, in any order, on an asset whose alarms
/// exist: each is recorded and either applied or refused with a log.
#[test]
fn pipeline_on_commands() {
    let strategy = (
        prop::collection::vec(
            (
                command_spec(),
                prop::collection::vec(json_edit(), 0..3),
                prop::collection::vec(byte_mut(), 0..2),
            ),
            1..8,
        ),
        prop::option::of(prop::collection::vec(any::<u8>(), 0..64)),
    );
    run(
        "frames.commands",
        support::cases(),
        strategy,
        |(commands, garbage)| {
            let mut payloads: Vec<Vec<u8>> = commands
                .iter()
                .map(|(c, e, b)| {
                    let value = serde_json::to_value(c).expect("command value");
                    let mut out = write_edited(&value, e).into_bytes();
                    apply_bytes(&mut out, b);
                    out
                })
                .collect();
            payloads.extend(garbage);
            guard("commands", "seq", &seq_file(&some(&payloads)), || {
                replay_commands(&payloads)
            });
            tally("frames.commands", payloads.len() as u64);
        },
    );
}

/// Feeds command payloads to one pipeline whose alarms exist.
pub fn replay_commands(payloads: &[Vec<u8>]) {
    let mut p = pipeline_with_alarms();
    for payload in payloads {
        pipeline_command(&mut p, payload);
    }
}
