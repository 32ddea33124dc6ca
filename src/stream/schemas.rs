//! The JSON Schemas of `schemas/`, embedded: the single source of truth for the wire (the Zenoh
//! encoding's schema name) and for MCAP (`jsonschema` schema records).

/// One message schema: its name (the file stem, also the Zenoh encoding schema and the MCAP schema
/// name) and its JSON Schema text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SchemaDef {
    /// Schema name, e.g. `VibrationFrame`.
    pub name: &'static str,
    /// The JSON Schema (draft 2020-12).
    pub json: &'static str,
}

/// `schemas/VibrationFrame.json`: frames into the node.
pub const VIBRATION_FRAME: SchemaDef = SchemaDef {
    name: "VibrationFrame",
    json: include_str!("../../schemas/VibrationFrame.json"),
};
/// `schemas/TwinState.json`: the model's prediction at the measured operating point.
pub const TWIN_STATE: SchemaDef = SchemaDef {
    name: "TwinState",
    json: include_str!("../../schemas/TwinState.json"),
};
/// `schemas/Diagnosis.json`: one diagnosed window.
pub const DIAGNOSIS: SchemaDef = SchemaDef {
    name: "Diagnosis",
    json: include_str!("../../schemas/Diagnosis.json"),
};
/// `schemas/AlarmEvent.json`: one alarm state change.
pub const ALARM_EVENT: SchemaDef = SchemaDef {
    name: "AlarmEvent",
    json: include_str!("../../schemas/AlarmEvent.json"),
};
/// `schemas/AlarmCommand.json`: an operator command.
pub const ALARM_COMMAND: SchemaDef = SchemaDef {
    name: "AlarmCommand",
    json: include_str!("../../schemas/AlarmCommand.json"),
};
/// `schemas/NodeStatus.json`: the node's counters and states.
pub const NODE_STATUS: SchemaDef = SchemaDef {
    name: "NodeStatus",
    json: include_str!("../../schemas/NodeStatus.json"),
};
/// `schemas/foxglove.Log.json`: Foxglove's log message, for alarm events and rejected inputs.
pub const FOXGLOVE_LOG: SchemaDef = SchemaDef {
    name: "foxglove.Log",
    json: include_str!("../../schemas/foxglove.Log.json"),
};

/// Every schema, in the order above.
pub const ALL: [SchemaDef; 7] = [
    VIBRATION_FRAME,
    TWIN_STATE,
    DIAGNOSIS,
    ALARM_EVENT,
    ALARM_COMMAND,
    NODE_STATUS,
    FOXGLOVE_LOG,
];

/// The schema of a name, if it is one of ours.
pub fn by_name(name: &str) -> Option<SchemaDef> {
    ALL.into_iter().find(|s| s.name == name)
}
