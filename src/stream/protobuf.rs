//! `VibrationFrame` as protobuf (`schemas/VibrationFrame.proto`, package `geartwin`): the binary
//! form of the one message that is large and frequent. Control messages stay JSON.
//!
//! There is no protoc in the build, so the prost structs are written here by hand, field by field
//! as the `.proto` says, and so is the FileDescriptorSet that MCAP readers (Foxglove, Python's
//! `mcap-protobuf-support`) need to decode the frames of a recording. The tests check both against
//! the `.proto`: the Python interop test compiles it with protoc and compares the descriptors.
//!
//! Decoding goes straight from the bytes into prost structs and from them into
//! [`VibrationFrame`], never through JSON. The samples are the bulk of a frame, so they take a
//! fast path: a packed `repeated double` is on the wire one length-delimited run of
//! little-endian doubles, which a `repeated bytes` field of the same number takes as a slice of
//! the payload (`Bytes`, no copy); the runs are then turned into `f64`s in one pass. prost's own
//! packed decoder reads the run a value at a time, 2–3× slower for a whole frame. Anything the fast path does not cover (samples sent unpacked,
//! which proto3 parsers must accept, or a run that is not whole doubles) is decoded again by the
//! plain structs, which also give the error.

use std::sync::OnceLock;

use prost::Message;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{
    DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet,
    OneofDescriptorProto,
};

use super::messages::{FrameChannel, FrameOperatingPoint, FrameTach, ShaftTach, VibrationFrame};

/// The protobuf package of geartwin's messages.
pub const PACKAGE: &str = "geartwin";
/// The fully qualified message name: the MCAP schema name of protobuf frames.
pub const MESSAGE_NAME: &str = "geartwin.VibrationFrame";
/// The file name the descriptor gives the `.proto` (as protoc names it with `-I schemas`).
pub const FILE_NAME: &str = "VibrationFrame.proto";

/// `geartwin.VibrationFrame` (`schemas/VibrationFrame.proto`).
#[derive(Clone, PartialEq, Message)]
pub struct ProtoVibrationFrame {
    /// 1 or 2.
    #[prost(uint32, tag = "1")]
    pub schema_version: u32,
    /// Asset id.
    #[prost(string, tag = "2")]
    pub asset: String,
    /// Frame number.
    #[prost(uint64, tag = "3")]
    pub sequence: u64,
    /// Time of the first sample (ns).
    #[prost(uint64, tag = "4")]
    pub start_time_ns: u64,
    /// Sample rate (Hz).
    #[prost(double, tag = "5")]
    pub sample_rate_hz: f64,
    /// The channels.
    #[prost(message, repeated, tag = "6")]
    pub channels: Vec<ProtoFrameChannel>,
    /// Tach pulses (absent reads as none).
    #[prost(message, optional, tag = "7")]
    pub tach: Option<ProtoFrameTach>,
    /// Speed and torque, when known.
    #[prost(message, optional, tag = "8")]
    pub operating_point: Option<ProtoOperatingPoint>,
    /// Version 2: the tach trains, one per shaft with a tach.
    #[prost(message, repeated, tag = "9")]
    pub tachs: Vec<ProtoShaftTach>,
}

/// `geartwin.ShaftTach` (version 2).
#[derive(Clone, PartialEq, Message)]
pub struct ProtoShaftTach {
    /// The shaft, as the gearbox file names it.
    #[prost(string, tag = "1")]
    pub shaft: String,
    /// Pulses per revolution.
    #[prost(uint32, tag = "2")]
    pub pulses_per_rev: u32,
    /// Pulse times (ns, packed).
    #[prost(uint64, repeated, tag = "3")]
    pub pulse_times_ns: Vec<u64>,
}

/// `geartwin.FrameChannel`.
#[derive(Clone, PartialEq, Message)]
pub struct ProtoFrameChannel {
    /// Channel name.
    #[prost(string, tag = "1")]
    pub name: String,
    /// Unit.
    #[prost(string, tag = "2")]
    pub unit: String,
    /// Samples (packed: 8 bytes each, which is what makes the format cheap to decode).
    #[prost(double, repeated, tag = "3")]
    pub samples: Vec<f64>,
}

/// `geartwin.FrameTach`.
#[derive(Clone, PartialEq, Message)]
pub struct ProtoFrameTach {
    /// Pinion pulse times (ns, packed).
    #[prost(uint64, repeated, tag = "1")]
    pub pinion_pulse_times_ns: Vec<u64>,
    /// Wheel pulse times (ns, packed).
    #[prost(uint64, repeated, tag = "2")]
    pub wheel_pulse_times_ns: Vec<u64>,
}

/// `geartwin.OperatingPoint` (proto3 `optional` fields: absent is not 0).
#[derive(Clone, PartialEq, Message)]
pub struct ProtoOperatingPoint {
    /// v1: pinion speed (rpm).
    #[prost(double, optional, tag = "1")]
    pub pinion_rpm: Option<f64>,
    /// v1: pinion torque (N·m).
    #[prost(double, optional, tag = "2")]
    pub pinion_torque_nm: Option<f64>,
    /// v2: torque (N·m).
    #[prost(double, optional, tag = "3")]
    pub torque_nm: Option<f64>,
    /// v2: power (kW).
    #[prost(double, optional, tag = "4")]
    pub power_kw: Option<f64>,
    /// v2: speed (rpm) of `speed_shaft`.
    #[prost(double, optional, tag = "5")]
    pub speed_rpm: Option<f64>,
    /// v2: the shaft of `speed_rpm`.
    #[prost(string, optional, tag = "6")]
    pub speed_shaft: Option<String>,
}

impl From<ProtoOperatingPoint> for FrameOperatingPoint {
    fn from(op: ProtoOperatingPoint) -> Self {
        Self {
            pinion_rpm: op.pinion_rpm,
            pinion_torque_nm: op.pinion_torque_nm,
            torque_nm: op.torque_nm,
            power_kw: op.power_kw,
            speed_rpm: op.speed_rpm,
            speed_shaft: op.speed_shaft,
        }
    }
}

impl From<FrameOperatingPoint> for ProtoOperatingPoint {
    fn from(op: FrameOperatingPoint) -> Self {
        Self {
            pinion_rpm: op.pinion_rpm,
            pinion_torque_nm: op.pinion_torque_nm,
            torque_nm: op.torque_nm,
            power_kw: op.power_kw,
            speed_rpm: op.speed_rpm,
            speed_shaft: op.speed_shaft,
        }
    }
}

impl From<ProtoShaftTach> for ShaftTach {
    fn from(t: ProtoShaftTach) -> Self {
        Self {
            shaft: t.shaft,
            pulses_per_rev: t.pulses_per_rev,
            pulse_times_ns: t.pulse_times_ns,
        }
    }
}

impl From<ShaftTach> for ProtoShaftTach {
    fn from(t: ShaftTach) -> Self {
        Self {
            shaft: t.shaft,
            pulses_per_rev: t.pulses_per_rev,
            pulse_times_ns: t.pulse_times_ns,
        }
    }
}

/// The fast decode path of [`ProtoVibrationFrame`]: the same fields, the channels as
/// [`FastFrameChannel`]s.
#[derive(Clone, PartialEq, Message)]
struct FastVibrationFrame {
    #[prost(uint32, tag = "1")]
    schema_version: u32,
    #[prost(string, tag = "2")]
    asset: String,
    #[prost(uint64, tag = "3")]
    sequence: u64,
    #[prost(uint64, tag = "4")]
    start_time_ns: u64,
    #[prost(double, tag = "5")]
    sample_rate_hz: f64,
    #[prost(message, repeated, tag = "6")]
    channels: Vec<FastFrameChannel>,
    #[prost(message, optional, tag = "7")]
    tach: Option<ProtoFrameTach>,
    #[prost(message, optional, tag = "8")]
    operating_point: Option<ProtoOperatingPoint>,
    #[prost(message, repeated, tag = "9")]
    tachs: Vec<ProtoShaftTach>,
}

/// [`ProtoFrameChannel`] with its samples as the raw packed runs of field 3 (repeated, so that
/// a writer that splits the samples into several runs, which the format allows, loses none).
#[derive(Clone, PartialEq, Message)]
struct FastFrameChannel {
    #[prost(string, tag = "1")]
    name: String,
    #[prost(string, tag = "2")]
    unit: String,
    #[prost(bytes = "bytes", repeated, tag = "3")]
    sample_runs: Vec<prost::bytes::Bytes>,
}

impl FastVibrationFrame {
    /// The frame, or `None` when a run is not whole doubles (the plain decoder then reports it).
    fn into_frame(self) -> Option<VibrationFrame> {
        let mut channels = Vec::with_capacity(self.channels.len());
        for c in self.channels {
            let bytes: usize = c.sample_runs.iter().map(|r| r.len()).sum();
            if c.sample_runs.iter().any(|r| r.len() % 8 != 0) {
                return None;
            }
            let mut samples = Vec::with_capacity(bytes / 8);
            for run in &c.sample_runs {
                samples.extend(
                    run.chunks_exact(8).map(|b| {
                        f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]])
                    }),
                );
            }
            channels.push(FrameChannel {
                name: c.name,
                unit: c.unit,
                samples,
            });
        }
        let tach = v1_tach(self.schema_version, self.tach);
        Some(VibrationFrame {
            schema_version: self.schema_version,
            asset: self.asset,
            sequence: self.sequence,
            start_time_ns: self.start_time_ns,
            sample_rate_hz: self.sample_rate_hz,
            channels,
            tach,
            tachs: self.tachs.into_iter().map(ShaftTach::from).collect(),
            operating_point: self.operating_point.map(FrameOperatingPoint::from),
        })
    }
}

/// The `tach` of a decoded frame: a version-1 frame's absent tach message reads as no pulses (the
/// `.proto` says so); a version-2 frame keeps what was sent (none, or one the validator refuses).
fn v1_tach(schema_version: u32, tach: Option<ProtoFrameTach>) -> Option<FrameTach> {
    let t = if schema_version == 1 {
        Some(tach.unwrap_or_default())
    } else {
        tach
    };
    t.map(|t| FrameTach {
        pinion_pulse_times_ns: t.pinion_pulse_times_ns,
        wheel_pulse_times_ns: t.wheel_pulse_times_ns,
    })
}

/// A protobuf payload that is not a `geartwin.VibrationFrame`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("protobuf payload of {bytes} bytes does not decode as {MESSAGE_NAME}: {message}")]
pub struct ProtobufDecodeError {
    /// Payload size.
    pub bytes: usize,
    /// What prost said.
    pub message: String,
}

impl From<VibrationFrame> for ProtoVibrationFrame {
    fn from(f: VibrationFrame) -> Self {
        Self {
            schema_version: f.schema_version,
            asset: f.asset,
            sequence: f.sequence,
            start_time_ns: f.start_time_ns,
            sample_rate_hz: f.sample_rate_hz,
            channels: f
                .channels
                .into_iter()
                .map(|c| ProtoFrameChannel {
                    name: c.name,
                    unit: c.unit,
                    samples: c.samples,
                })
                .collect(),
            tach: f.tach.map(|t| ProtoFrameTach {
                pinion_pulse_times_ns: t.pinion_pulse_times_ns,
                wheel_pulse_times_ns: t.wheel_pulse_times_ns,
            }),
            operating_point: f.operating_point.map(ProtoOperatingPoint::from),
            tachs: f.tachs.into_iter().map(ProtoShaftTach::from).collect(),
        }
    }
}

impl From<ProtoVibrationFrame> for VibrationFrame {
    fn from(p: ProtoVibrationFrame) -> Self {
        let tach = v1_tach(p.schema_version, p.tach);
        Self {
            schema_version: p.schema_version,
            asset: p.asset,
            sequence: p.sequence,
            start_time_ns: p.start_time_ns,
            sample_rate_hz: p.sample_rate_hz,
            channels: p
                .channels
                .into_iter()
                .map(|c| FrameChannel {
                    name: c.name,
                    unit: c.unit,
                    samples: c.samples,
                })
                .collect(),
            tach,
            tachs: p.tachs.into_iter().map(ShaftTach::from).collect(),
            operating_point: p.operating_point.map(FrameOperatingPoint::from),
        }
    }
}

/// `frame` as protobuf bytes.
pub fn encode_frame(frame: &VibrationFrame) -> Vec<u8> {
    ProtoVibrationFrame::from(frame.clone()).encode_to_vec()
}

/// A protobuf payload as a frame. Only the wire is checked here (tags, lengths, UTF-8); what the
/// values mean is the validator's to judge, as for JSON.
pub fn decode_frame(payload: &[u8]) -> Result<VibrationFrame, ProtobufDecodeError> {
    if let Some(frame) = FastVibrationFrame::decode(prost::bytes::Bytes::copy_from_slice(payload))
        .ok()
        .and_then(FastVibrationFrame::into_frame)
    {
        return Ok(frame);
    }
    decode_frame_plain(payload)
}

/// [`decode_frame`] with prost's own packed decoder only (the fast path's fallback, and what
/// the tests compare it with).
pub fn decode_frame_plain(payload: &[u8]) -> Result<VibrationFrame, ProtobufDecodeError> {
    ProtoVibrationFrame::decode(payload)
        .map(VibrationFrame::from)
        .map_err(|e| ProtobufDecodeError {
            bytes: payload.len(),
            message: e.to_string(),
        })
}

/// The FileDescriptorSet of `schemas/VibrationFrame.proto`, encoded: the MCAP schema data of
/// protobuf frames. Built once, on first use.
pub fn file_descriptor_set() -> &'static [u8] {
    static ENCODED: OnceLock<Vec<u8>> = OnceLock::new();
    ENCODED.get_or_init(|| descriptor_set().encode_to_vec())
}

/// The FileDescriptorSet of `schemas/VibrationFrame.proto`, as protoc would describe the file
/// (names, numbers, labels, types, the synthetic oneofs of proto3 `optional`).
pub fn descriptor_set() -> FileDescriptorSet {
    let message = |name: &str, field: Vec<FieldDescriptorProto>| DescriptorProto {
        name: Some(name.to_string()),
        oneof_decl: field
            .iter()
            .filter(|f| f.proto3_optional == Some(true))
            .filter_map(|f| f.name.as_ref())
            .map(|n| OneofDescriptorProto {
                name: Some(format!("_{n}")),
                options: None,
            })
            .collect(),
        field,
        ..DescriptorProto::default()
    };
    let vibration_frame = message(
        "VibrationFrame",
        vec![
            field("schema_version", 1, Label::Optional, Type::Uint32),
            field("asset", 2, Label::Optional, Type::String),
            field("sequence", 3, Label::Optional, Type::Uint64),
            field("start_time_ns", 4, Label::Optional, Type::Uint64),
            field("sample_rate_hz", 5, Label::Optional, Type::Double),
            message_field("channels", 6, Label::Repeated, "FrameChannel"),
            message_field("tach", 7, Label::Optional, "FrameTach"),
            message_field("operating_point", 8, Label::Optional, "OperatingPoint"),
            message_field("tachs", 9, Label::Repeated, "ShaftTach"),
        ],
    );
    let shaft_tach = message(
        "ShaftTach",
        vec![
            field("shaft", 1, Label::Optional, Type::String),
            field("pulses_per_rev", 2, Label::Optional, Type::Uint32),
            field("pulse_times_ns", 3, Label::Repeated, Type::Uint64),
        ],
    );
    let channel = message(
        "FrameChannel",
        vec![
            field("name", 1, Label::Optional, Type::String),
            field("unit", 2, Label::Optional, Type::String),
            field("samples", 3, Label::Repeated, Type::Double),
        ],
    );
    let tach = message(
        "FrameTach",
        vec![
            field("pinion_pulse_times_ns", 1, Label::Repeated, Type::Uint64),
            field("wheel_pulse_times_ns", 2, Label::Repeated, Type::Uint64),
        ],
    );
    let optional = [
        ("pinion_rpm", Type::Double),
        ("pinion_torque_nm", Type::Double),
        ("torque_nm", Type::Double),
        ("power_kw", Type::Double),
        ("speed_rpm", Type::Double),
        ("speed_shaft", Type::String),
    ];
    let op_fields = optional
        .into_iter()
        .zip(1..)
        .map(|((name, ty), number)| {
            let mut f = field(name, number, Label::Optional, ty);
            f.oneof_index = Some(number - 1);
            f.proto3_optional = Some(true);
            f
        })
        .collect();
    let operating_point = message("OperatingPoint", op_fields);
    FileDescriptorSet {
        file: vec![FileDescriptorProto {
            name: Some(FILE_NAME.to_string()),
            package: Some(PACKAGE.to_string()),
            message_type: vec![vibration_frame, channel, tach, operating_point, shaft_tach],
            syntax: Some("proto3".to_string()),
            ..FileDescriptorProto::default()
        }],
    }
}

fn field(name: &str, number: i32, label: Label, ty: Type) -> FieldDescriptorProto {
    FieldDescriptorProto {
        name: Some(name.to_string()),
        number: Some(number),
        label: Some(label as i32),
        r#type: Some(ty as i32),
        json_name: Some(json_name(name)),
        ..FieldDescriptorProto::default()
    }
}

fn message_field(name: &str, number: i32, label: Label, message: &str) -> FieldDescriptorProto {
    FieldDescriptorProto {
        type_name: Some(format!(".{PACKAGE}.{message}")),
        ..field(name, number, label, Type::Message)
    }
}

/// protoc's JSON name of a field: lowerCamelCase of the snake_case name.
fn json_name(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    let mut upper = false;
    for c in name.chars() {
        if c == '_' {
            upper = true;
        } else if upper {
            out.extend(c.to_uppercase());
            upper = false;
        } else {
            out.push(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn frame_strategy() -> impl Strategy<Value = VibrationFrame> {
        let channel = (
            "[a-z_]{1,12}",
            "[a-z/^0-9]{0,6}",
            prop::collection::vec(-1e6f64..1e6, 0..64),
        )
            .prop_map(|(name, unit, samples)| FrameChannel {
                name,
                unit,
                samples,
            });
        let op = (
            prop::option::of(0.0f64..5000.0),
            prop::option::of(0.0f64..1e5),
            prop::option::of("[a-z]{1,8}"),
        )
            .prop_map(|(rpm, torque, shaft)| match shaft {
                // A version-2 point: speed of a named shaft, torque, power.
                Some(s) => FrameOperatingPoint {
                    torque_nm: torque,
                    power_kw: rpm.map(|r| r * 0.5),
                    speed_rpm: rpm,
                    speed_shaft: Some(s),
                    ..FrameOperatingPoint::default()
                },
                None => FrameOperatingPoint {
                    pinion_rpm: rpm,
                    pinion_torque_nm: torque,
                    ..FrameOperatingPoint::default()
                },
            });
        let tachs = prop::collection::vec(
            (
                "[a-z]{1,8}",
                1u32..64,
                prop::collection::vec(any::<u64>(), 0..8),
            )
                .prop_map(|(shaft, pulses_per_rev, pulse_times_ns)| ShaftTach {
                    shaft,
                    pulses_per_rev,
                    pulse_times_ns,
                }),
            0..3,
        );
        (
            any::<u64>(),
            any::<u64>(),
            1.0f64..1e6,
            prop::collection::vec(channel, 0..4),
            prop::collection::vec(any::<u64>(), 0..8),
            prop::collection::vec(any::<u64>(), 0..8),
            prop::option::of(op),
            "[A-Za-z0-9_.-]{1,16}",
            tachs,
        )
            .prop_map(
                |(sequence, start, fs, channels, pinion, wheel, operating_point, asset, tachs)| {
                    VibrationFrame {
                        schema_version: if tachs.is_empty() { 1 } else { 2 },
                        asset,
                        sequence,
                        start_time_ns: start,
                        sample_rate_hz: fs,
                        channels,
                        // Version 2 carries `tachs` and no `tach`.
                        tach: tachs.is_empty().then_some(FrameTach {
                            pinion_pulse_times_ns: pinion,
                            wheel_pulse_times_ns: wheel,
                        }),
                        tachs,
                        operating_point,
                    }
                },
            )
    }

    proptest! {
        /// JSON → frame → protobuf → frame → JSON gives back the same frame and the same JSON.
        #[test]
        fn json_and_protobuf_carry_the_same_frame(frame in frame_strategy()) {
            let json = serde_json::to_vec(&frame).expect("json");
            let from_json: VibrationFrame = serde_json::from_slice(&json).expect("from json");
            let proto = encode_frame(&from_json);
            let back = decode_frame(&proto).expect("decode");
            prop_assert_eq!(&back, &frame);
            prop_assert_eq!(serde_json::to_vec(&back).expect("json again"), json);
        }
    }

    #[test]
    fn the_descriptor_set_decodes_and_names_the_message() {
        let set = FileDescriptorSet::decode(file_descriptor_set()).expect("decodes");
        assert_eq!(set.file.len(), 1);
        let file = &set.file[0];
        assert_eq!(file.package(), PACKAGE);
        assert_eq!(file.syntax(), "proto3");
        let names: Vec<&str> = file.message_type.iter().map(|m| m.name()).collect();
        assert_eq!(
            names,
            [
                "VibrationFrame",
                "FrameChannel",
                "FrameTach",
                "OperatingPoint",
                "ShaftTach"
            ]
        );
        assert_eq!(
            format!("{}.{}", file.package(), file.message_type[0].name()),
            MESSAGE_NAME
        );
        let samples = &file.message_type[1].field[2];
        assert_eq!(samples.name(), "samples");
        assert_eq!(samples.r#type(), Type::Double);
        assert_eq!(samples.label(), Label::Repeated);
        let op = &file.message_type[3];
        assert_eq!(op.oneof_decl.len(), 6);
        assert_eq!(op.oneof_decl[0].name(), "_pinion_rpm");
        assert_eq!(json_name("start_time_ns"), "startTimeNs");
    }

    #[test]
    fn the_descriptor_matches_the_proto_file() {
        // Every `<type> <name> = <number>;` line of the .proto is a field of the descriptor with
        // that name, number and type, and the descriptor has no other fields.
        let proto = include_str!("../../schemas/VibrationFrame.proto");
        let set = descriptor_set();
        let mut described: Vec<(String, String, i32)> = Vec::new();
        for m in &set.file[0].message_type {
            for f in &m.field {
                let ty = match f.r#type() {
                    Type::Message => f.type_name().trim_start_matches(".geartwin.").to_string(),
                    t => t.as_str_name().trim_start_matches("TYPE_").to_lowercase(),
                };
                described.push((format!("{}.{}", m.name(), f.name()), ty, f.number()));
            }
        }
        let mut written = Vec::new();
        let mut message = "";
        for line in proto.lines().map(str::trim) {
            if let Some(rest) = line.strip_prefix("message ") {
                message = rest.trim_end_matches(" {");
                continue;
            }
            if line.starts_with("//") {
                continue;
            }
            let Some((decl, number)) = line.trim_end_matches(';').split_once(" = ") else {
                continue;
            };
            let words: Vec<&str> = decl.split_whitespace().collect();
            if words.len() < 2 {
                continue; // `syntax = "proto3"`
            }
            let (ty, name) = (words[words.len() - 2], words[words.len() - 1]);
            written.push((
                format!("{message}.{name}"),
                ty.to_string(),
                number.parse().expect("number"),
            ));
        }
        assert_eq!(described, written);
    }

    /// A channel as a writer that does not pack its doubles sends it (legal in proto3).
    #[derive(Clone, PartialEq, Message)]
    struct UnpackedChannel {
        #[prost(string, tag = "1")]
        name: String,
        #[prost(double, repeated, packed = "false", tag = "3")]
        samples: Vec<f64>,
    }

    #[derive(Clone, PartialEq, Message)]
    struct UnpackedFrame {
        #[prost(uint32, tag = "1")]
        schema_version: u32,
        #[prost(message, repeated, tag = "6")]
        channels: Vec<UnpackedChannel>,
    }

    proptest! {
        /// The fast path gives what prost's own decoder gives, packed or not.
        #[test]
        fn the_fast_path_agrees_with_the_plain_decoder(frame in frame_strategy()) {
            let packed = encode_frame(&frame);
            prop_assert_eq!(decode_frame(&packed).expect("fast"), decode_frame_plain(&packed).expect("plain"));
            let unpacked = UnpackedFrame {
                schema_version: 1,
                channels: frame
                    .channels
                    .iter()
                    .map(|c| UnpackedChannel { name: c.name.clone(), samples: c.samples.clone() })
                    .collect(),
            }
            .encode_to_vec();
            let back = decode_frame(&unpacked).expect("unpacked decodes");
            prop_assert_eq!(back.channels.len(), frame.channels.len());
            for (b, f) in back.channels.iter().zip(&frame.channels) {
                prop_assert_eq!(&b.samples, &f.samples);
            }
        }
    }

    #[test]
    fn samples_split_into_several_packed_runs_are_all_kept() {
        // Two runs of field 3 in one channel: [1, 2] then [3].
        let mut channel = ProtoFrameChannel {
            name: "a".into(),
            unit: "u".into(),
            samples: vec![1.0, 2.0],
        }
        .encode_to_vec();
        channel.extend(
            ProtoFrameChannel {
                name: String::new(),
                unit: String::new(),
                samples: vec![3.0],
            }
            .encode_to_vec(),
        );
        let mut frame = Vec::new();
        prost::encoding::encode_key(6, prost::encoding::WireType::LengthDelimited, &mut frame);
        prost::encoding::encode_varint(channel.len() as u64, &mut frame);
        frame.extend(channel);
        let decoded = decode_frame(&frame).expect("decodes");
        assert_eq!(decoded.channels[0].samples, [1.0, 2.0, 3.0]);
        assert_eq!(decoded, decode_frame_plain(&frame).expect("plain"));
    }

    #[test]
    fn a_run_of_broken_doubles_is_an_error() {
        // Field 3 of a channel with 7 bytes: not whole doubles.
        let channel = [0x1a, 7, 0, 0, 0, 0, 0, 0, 0];
        let frame = [&[0x32, channel.len() as u8][..], &channel].concat();
        assert!(decode_frame(&frame).is_err());
    }

    #[test]
    fn garbage_is_a_decode_error_not_a_panic() {
        let e = decode_frame(&[0x0a, 0xff, 0xff, 0xff]).expect_err("garbage");
        assert!(e.to_string().contains(MESSAGE_NAME), "{e}");
        assert_eq!(e.bytes, 4);
    }
}
