//! The JSON Schemas of `schemas/`, embedded: the single source of truth for the wire (the Zenoh
//! encoding's schema name) and for MCAP (`jsonschema` schema records). `VibrationFrame` also has a
//! protobuf form (`schemas/VibrationFrame.proto`, [`super::protobuf`]): the same message in
//! another encoding, so it is the same [`SchemaDef`] with [`FrameEncoding::Protobuf`].

use super::messages::VibrationFrame;
use super::protobuf;

/// How a `VibrationFrame` is encoded on the wire and in MCAP. Every other message is JSON.
///
/// The Zenoh side of it (`application/json;VibrationFrame`, `application/protobuf;VibrationFrame`)
/// is in `stream::session`, behind the `zenoh` feature; the MCAP side (encoding words) is here.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum FrameEncoding {
    /// JSON text (`schemas/VibrationFrame.json`): what every source sent before protobuf, and
    /// what a payload without a known encoding is taken to be.
    #[default]
    Json,
    /// Protobuf `geartwin.VibrationFrame` (`schemas/VibrationFrame.proto`).
    Protobuf,
}

/// A frame payload that does not decode in its encoding.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameDecodeError {
    /// Not JSON, or JSON of another shape (serde names the field, line and column).
    #[error("{0}")]
    Json(String),
    /// Not a protobuf `geartwin.VibrationFrame`.
    #[error(transparent)]
    Protobuf(#[from] protobuf::ProtobufDecodeError),
}

/// A frame that could not be encoded. Only JSON can fail, and only in principle (serde_json
/// writes every `VibrationFrame`); callers report it rather than send an empty payload.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("VibrationFrame cannot be encoded as JSON: {0}")]
pub struct FrameEncodeError(pub String);

impl FrameEncoding {
    /// The word used on the command line and in reports: `json` or `protobuf`.
    pub fn as_str(self) -> &'static str {
        match self {
            FrameEncoding::Json => "json",
            FrameEncoding::Protobuf => "protobuf",
        }
    }

    /// The MCAP channel's message encoding (the MCAP well-known values `json`, `protobuf`).
    pub fn mcap_message_encoding(self) -> &'static str {
        self.as_str()
    }

    /// The MCAP schema encoding (`jsonschema`, `protobuf`).
    pub fn mcap_schema_encoding(self) -> &'static str {
        match self {
            FrameEncoding::Json => "jsonschema",
            FrameEncoding::Protobuf => "protobuf",
        }
    }

    /// The encoding of an MCAP channel's message encoding, if it is one of the two.
    pub fn from_mcap_message_encoding(word: &str) -> Option<Self> {
        match word {
            "json" => Some(FrameEncoding::Json),
            "protobuf" => Some(FrameEncoding::Protobuf),
            _ => None,
        }
    }

    /// Decodes one frame payload in this encoding.
    pub fn decode_frame(self, payload: &[u8]) -> Result<VibrationFrame, FrameDecodeError> {
        match self {
            FrameEncoding::Json => {
                serde_json::from_slice(payload).map_err(|e| FrameDecodeError::Json(e.to_string()))
            }
            FrameEncoding::Protobuf => Ok(protobuf::decode_frame(payload)?),
        }
    }

    /// Encodes one frame in this encoding.
    pub fn encode_frame(self, frame: &VibrationFrame) -> Result<Vec<u8>, FrameEncodeError> {
        match self {
            FrameEncoding::Json => {
                serde_json::to_vec(frame).map_err(|e| FrameEncodeError(e.to_string()))
            }
            FrameEncoding::Protobuf => Ok(protobuf::encode_frame(frame)),
        }
    }
}

impl std::fmt::Display for FrameEncoding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for FrameEncoding {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "json" => Ok(FrameEncoding::Json),
            "protobuf" => Ok(FrameEncoding::Protobuf),
            other => Err(format!(
                "unknown frame encoding `{other}` (json or protobuf)"
            )),
        }
    }
}

/// One message schema: its name (the file stem, also the Zenoh encoding schema and the MCAP schema
/// name of JSON messages), its JSON Schema text, and the encoding of the payloads it describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SchemaDef {
    /// Schema name, e.g. `VibrationFrame`.
    pub name: &'static str,
    /// The JSON Schema (draft 2020-12).
    pub json: &'static str,
    /// The payloads' encoding: [`FrameEncoding::Json`] for every schema but
    /// [`VIBRATION_FRAME_PROTOBUF`].
    pub encoding: FrameEncoding,
}

impl SchemaDef {
    /// The MCAP schema record's name: the schema name for JSON, the fully qualified message
    /// name (`geartwin.VibrationFrame`) for protobuf, as protobuf readers require.
    pub fn mcap_schema_name(&self) -> &'static str {
        match self.encoding {
            FrameEncoding::Json => self.name,
            FrameEncoding::Protobuf => protobuf::MESSAGE_NAME,
        }
    }

    /// The MCAP schema record's data: the JSON Schema text, or the encoded FileDescriptorSet.
    pub fn mcap_schema_data(&self) -> &'static [u8] {
        match self.encoding {
            FrameEncoding::Json => self.json.as_bytes(),
            FrameEncoding::Protobuf => protobuf::file_descriptor_set(),
        }
    }
}

/// The `VibrationFrame` schema of payloads in `encoding`.
pub fn vibration_frame(encoding: FrameEncoding) -> SchemaDef {
    match encoding {
        FrameEncoding::Json => VIBRATION_FRAME,
        FrameEncoding::Protobuf => VIBRATION_FRAME_PROTOBUF,
    }
}

/// `schemas/VibrationFrame.json`: frames into the node.
pub const VIBRATION_FRAME: SchemaDef = SchemaDef {
    name: super::messages::VIBRATION_FRAME_NAME,
    json: super::messages::VIBRATION_FRAME_SCHEMA,
    encoding: FrameEncoding::Json,
};
/// `schemas/VibrationFrame.proto`: frames into the node as protobuf. The same message as
/// [`VIBRATION_FRAME`] (same name, same JSON Schema for what the values mean), another encoding;
/// it is not in [`ALL`], which lists each message once.
pub const VIBRATION_FRAME_PROTOBUF: SchemaDef = SchemaDef {
    encoding: FrameEncoding::Protobuf,
    ..VIBRATION_FRAME
};
/// `schemas/TwinState.json`: the model's prediction at the measured operating point.
pub const TWIN_STATE: SchemaDef = SchemaDef {
    name: "TwinState",
    json: include_str!("../../schemas/TwinState.json"),
    encoding: FrameEncoding::Json,
};
/// `schemas/Diagnosis.json`: one diagnosed window.
pub const DIAGNOSIS: SchemaDef = SchemaDef {
    name: "Diagnosis",
    json: include_str!("../../schemas/Diagnosis.json"),
    encoding: FrameEncoding::Json,
};
/// `schemas/AlarmEvent.json`: one alarm state change.
pub const ALARM_EVENT: SchemaDef = SchemaDef {
    name: "AlarmEvent",
    json: include_str!("../../schemas/AlarmEvent.json"),
    encoding: FrameEncoding::Json,
};
/// `schemas/AlarmCommand.json`: an operator command.
pub const ALARM_COMMAND: SchemaDef = SchemaDef {
    name: "AlarmCommand",
    json: include_str!("../../schemas/AlarmCommand.json"),
    encoding: FrameEncoding::Json,
};
/// `schemas/NodeStatus.json`: the node's counters and states.
pub const NODE_STATUS: SchemaDef = SchemaDef {
    name: "NodeStatus",
    json: include_str!("../../schemas/NodeStatus.json"),
    encoding: FrameEncoding::Json,
};
/// `schemas/AssetState.json`: an asset's retained state.
pub const ASSET_STATE: SchemaDef = SchemaDef {
    name: "AssetState",
    json: include_str!("../../schemas/AssetState.json"),
    encoding: FrameEncoding::Json,
};
/// `schemas/OwnershipChange.json`: what a node took and gave up.
pub const OWNERSHIP_CHANGE: SchemaDef = SchemaDef {
    name: "OwnershipChange",
    json: include_str!("../../schemas/OwnershipChange.json"),
    encoding: FrameEncoding::Json,
};
/// `schemas/AssetView.json`: what the board and Foxglove draw of one window.
pub const ASSET_VIEW: SchemaDef = SchemaDef {
    name: "AssetView",
    json: include_str!("../../schemas/AssetView.json"),
    encoding: FrameEncoding::Json,
};
/// `schemas/CommissionStatus.json`: a drivetrain asset's online commissioning.
pub const COMMISSION_STATUS: SchemaDef = SchemaDef {
    name: "CommissionStatus",
    json: include_str!("../../schemas/CommissionStatus.json"),
    encoding: FrameEncoding::Json,
};
/// `schemas/CommissionCommand.json`: `finish` or `reset` a commissioning.
pub const COMMISSION_COMMAND: SchemaDef = SchemaDef {
    name: "CommissionCommand",
    json: include_str!("../../schemas/CommissionCommand.json"),
    encoding: FrameEncoding::Json,
};
/// `schemas/foxglove.Log.json`: Foxglove's log message, for alarm events and rejected inputs.
pub const FOXGLOVE_LOG: SchemaDef = SchemaDef {
    name: "foxglove.Log",
    json: include_str!("../../schemas/foxglove.Log.json"),
    encoding: FrameEncoding::Json,
};

/// Every schema, in the order above.
pub const ALL: [SchemaDef; 12] = [
    VIBRATION_FRAME,
    TWIN_STATE,
    DIAGNOSIS,
    ALARM_EVENT,
    ALARM_COMMAND,
    NODE_STATUS,
    ASSET_STATE,
    OWNERSHIP_CHANGE,
    ASSET_VIEW,
    COMMISSION_STATUS,
    COMMISSION_COMMAND,
    FOXGLOVE_LOG,
];

/// The schema of a name, if it is one of ours.
pub fn by_name(name: &str) -> Option<SchemaDef> {
    ALL.into_iter().find(|s| s.name == name)
}

/// The schema of an MCAP schema record (name and schema encoding), if it is one of ours: a
/// `jsonschema` schema by its name, a `protobuf` one by its fully qualified message name.
pub fn by_mcap_schema(name: &str, schema_encoding: &str) -> Option<SchemaDef> {
    match schema_encoding {
        "protobuf" => (name == protobuf::MESSAGE_NAME).then_some(VIBRATION_FRAME_PROTOBUF),
        _ => by_name(name),
    }
}
