//! Zenoh session set-up and the quality of service of each message kind (`architecture.md`,
//! "Quality of service").
//!
//! Without a user's configuration file every session is a peer on loopback with multicast
//! scouting off: the twin node listens on [`DEFAULT_NODE_ENDPOINT`]; the rig, `replay --publish`,
//! `record` and clients connect there. A file given with `--zenoh-config` (JSON5, Zenoh's own
//! format) is taken as it is, so routers, TLS, credentials and access control are the user's to
//! set; `--connect` / `--listen` then only add endpoints.

use std::path::{Path, PathBuf};

use zenoh::bytes::Encoding;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::{Config, Session, Wait};

use super::schemas::{self, FrameEncoding, SchemaDef};

/// Where the twin node listens unless told otherwise.
pub const DEFAULT_NODE_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// A session that could not be configured or opened.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// The configuration file could not be read or parsed.
    #[error("Zenoh configuration {path}: {message}")]
    ConfigFile {
        /// The file.
        path: String,
        /// What Zenoh said.
        message: String,
    },
    /// A configuration value was refused.
    #[error("Zenoh configuration key `{key}` = {value}: {message}")]
    ConfigKey {
        /// The key, e.g. `connect/endpoints`.
        key: String,
        /// The value tried.
        value: String,
        /// What Zenoh said.
        message: String,
    },
    /// The session did not open (e.g. the listen port is taken, or a connect endpoint refuses).
    #[error("opening the Zenoh session: {0}")]
    Open(String),
    /// A declaration or put failed.
    #[error("Zenoh {what} on `{key}`: {message}")]
    Io {
        /// What was tried (`put`, `subscriber`, …).
        what: &'static str,
        /// The key expression.
        key: String,
        /// What Zenoh said.
        message: String,
    },
}

/// What a session is for: the node listens, everyone else connects to it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The twin node: listens on [`DEFAULT_NODE_ENDPOINT`] by default; told to connect (to a
    /// site's router) and not where to listen, it listens nowhere, so several nodes of a fleet
    /// can run on one machine.
    Node,
    /// `geartwin router`: a Zenoh router (real routing between its clients and peers), listening
    /// on [`DEFAULT_NODE_ENDPOINT`] by default.
    Router,
    /// Rig, replay, recorder, clients: connect to [`DEFAULT_NODE_ENDPOINT`] by default.
    Client,
}

/// How to reach the other sessions.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SessionOptions {
    /// A Zenoh JSON5 configuration file, taken as it is.
    pub config_file: Option<PathBuf>,
    /// Endpoints to connect to (replace the default ones; added to a file's).
    pub connect: Vec<String>,
    /// Endpoints to listen on (replace the default ones; added to a file's).
    pub listen: Vec<String>,
}

impl SessionOptions {
    /// Options that connect to `endpoint` only.
    pub fn connect_to(endpoint: &str) -> Self {
        Self {
            connect: vec![endpoint.to_string()],
            ..Self::default()
        }
    }

    /// Options that listen on `endpoint` only.
    pub fn listen_on(endpoint: &str) -> Self {
        Self {
            listen: vec![endpoint.to_string()],
            ..Self::default()
        }
    }
}

/// The Zenoh configuration of a session in `role`.
pub fn config(role: Role, options: &SessionOptions) -> Result<Config, SessionError> {
    let mut config = match &options.config_file {
        Some(path) => from_file(path)?,
        None => loopback_peer(role, options)?,
    };
    if options.config_file.is_some() {
        add_endpoints(&mut config, "connect/endpoints", &options.connect)?;
        add_endpoints(&mut config, "listen/endpoints", &options.listen)?;
    }
    Ok(config)
}

/// Opens a session in `role`.
pub fn open(role: Role, options: &SessionOptions) -> Result<Session, SessionError> {
    let config = config(role, options)?;
    zenoh::open(config)
        .wait()
        .map_err(|e| SessionError::Open(e.to_string()))
}

fn from_file(path: &Path) -> Result<Config, SessionError> {
    Config::from_file(path).map_err(|e| SessionError::ConfigFile {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}

fn loopback_peer(role: Role, options: &SessionOptions) -> Result<Config, SessionError> {
    let mut config = Config::default();
    let routed_node =
        role == Role::Node && !options.connect.is_empty() && options.listen.is_empty();
    let mode = match role {
        Role::Router => "\"router\"",
        // A node of a fleet reaches the others through the site's routers, as a client: a
        // peer there would wait to be meshed with peers it cannot reach.
        Role::Node if routed_node => "\"client\"",
        Role::Node | Role::Client => "\"peer\"",
    };
    set(&mut config, "mode", mode)?;
    set(&mut config, "scouting/multicast/enabled", "false")?;
    let (connect, listen) = match role {
        Role::Node if routed_node => (options.connect.clone(), Vec::new()),
        Role::Node | Role::Router => (options.connect.clone(), or_default(&options.listen)),
        Role::Client => (or_default(&options.connect), options.listen.clone()),
    };
    set(&mut config, "connect/endpoints", &json_list(&connect))?;
    set(&mut config, "listen/endpoints", &json_list(&listen))?;
    Ok(config)
}

fn or_default(endpoints: &[String]) -> Vec<String> {
    if endpoints.is_empty() {
        vec![DEFAULT_NODE_ENDPOINT.to_string()]
    } else {
        endpoints.to_vec()
    }
}

fn add_endpoints(config: &mut Config, key: &str, extra: &[String]) -> Result<(), SessionError> {
    for endpoint in extra {
        config
            .try_insert_json5_array_item(key, &format!("\"{endpoint}\""))
            .map_err(|e| SessionError::ConfigKey {
                key: key.to_string(),
                value: endpoint.clone(),
                message: e.to_string(),
            })?;
    }
    Ok(())
}

fn json_list(items: &[String]) -> String {
    serde_json::to_string(items).unwrap_or_else(|_| "[]".into())
}

fn set(config: &mut Config, key: &str, value: &str) -> Result<(), SessionError> {
    config
        .insert_json5(key, value)
        .map_err(|e| SessionError::ConfigKey {
            key: key.to_string(),
            value: value.to_string(),
            message: e.to_string(),
        })
}

/// The quality of service of a message kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Qos {
    /// Raw frames: Zenoh's defaults (`Drop` under congestion, data priority); receivers count
    /// every gap by sequence number.
    Frames,
    /// Alarms, diagnoses, twin states and commands: `Block` under congestion, high priority.
    Events,
}

impl Qos {
    /// Congestion control of the kind.
    pub fn congestion_control(self) -> CongestionControl {
        match self {
            Qos::Frames => CongestionControl::Drop,
            Qos::Events => CongestionControl::Block,
        }
    }

    /// Priority of the kind.
    pub fn priority(self) -> Priority {
        match self {
            Qos::Frames => Priority::Data,
            Qos::Events => Priority::InteractiveHigh,
        }
    }
}

/// `application/json` with the schema name, as every payload is sent.
pub fn json_encoding(schema: SchemaDef) -> Encoding {
    Encoding::APPLICATION_JSON.with_schema(schema.name)
}

/// The Zenoh encoding of vibration frames in `encoding`: `application/json;VibrationFrame` or
/// `application/protobuf;VibrationFrame`.
pub fn frame_encoding(encoding: FrameEncoding) -> Encoding {
    let base = match encoding {
        FrameEncoding::Json => Encoding::APPLICATION_JSON,
        FrameEncoding::Protobuf => Encoding::APPLICATION_PROTOBUF,
    };
    base.with_schema(schemas::VIBRATION_FRAME.name)
}

/// The text of [`Encoding::APPLICATION_PROTOBUF`] (checked in the tests).
const PROTOBUF_MIME: &str = "application/protobuf";

/// How a received frame is encoded, from its Zenoh encoding: `application/protobuf` (whatever
/// the schema suffix) is protobuf; anything else, and no encoding at all (older rigs send none),
/// is taken as JSON, which the validator then rejects if it is not.
pub fn frame_encoding_of(encoding: &Encoding) -> FrameEncoding {
    // The encoding id is internal to zenoh; its text form is public and stable (`id;schema`).
    let text = encoding.to_string();
    let base = text.split_once(';').map_or(text.as_str(), |(b, _)| b);
    if base == PROTOBUF_MIME {
        FrameEncoding::Protobuf
    } else {
        FrameEncoding::Json
    }
}

/// Puts one JSON payload on `key` with the QoS of its kind.
pub fn put_json(
    session: &Session,
    key: &str,
    schema: SchemaDef,
    payload: Vec<u8>,
    qos: Qos,
) -> Result<(), SessionError> {
    session
        .put(key, payload)
        .encoding(json_encoding(schema))
        .congestion_control(qos.congestion_control())
        .priority(qos.priority())
        .wait()
        .map_err(|e| SessionError::Io {
            what: "put",
            key: key.to_string(),
            message: e.to_string(),
        })
}

/// Puts one vibration frame payload on `key` in `encoding` (its Zenoh encoding says which), with
/// the frames' QoS.
pub fn put_frame(
    session: &Session,
    key: &str,
    encoding: FrameEncoding,
    payload: Vec<u8>,
) -> Result<(), SessionError> {
    session
        .put(key, payload)
        .encoding(frame_encoding(encoding))
        .congestion_control(Qos::Frames.congestion_control())
        .priority(Qos::Frames.priority())
        .wait()
        .map_err(|e| SessionError::Io {
            what: "put",
            key: key.to_string(),
            message: e.to_string(),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_node_config_listens_on_loopback_without_multicast() {
        let c = config(Role::Node, &SessionOptions::default()).expect("config");
        let json = format!("{c}");
        assert!(json.contains("tcp/127.0.0.1:7447"), "{json}");
        let m = c.get_json("scouting/multicast/enabled").expect("key");
        assert_eq!(m, "false");
        assert_eq!(c.get_json("mode").expect("mode"), "\"peer\"");
    }

    #[test]
    fn frame_encodings_map_both_ways_and_unknown_ones_are_json() {
        for e in [FrameEncoding::Json, FrameEncoding::Protobuf] {
            assert_eq!(frame_encoding_of(&frame_encoding(e)), e);
        }
        assert_eq!(
            frame_encoding(FrameEncoding::Protobuf).to_string(),
            "application/protobuf;VibrationFrame"
        );
        assert_eq!(
            frame_encoding(FrameEncoding::Json).to_string(),
            json_encoding(schemas::VIBRATION_FRAME).to_string()
        );
        assert_eq!(Encoding::APPLICATION_PROTOBUF.to_string(), PROTOBUF_MIME);
        assert_eq!(
            frame_encoding_of(&Encoding::APPLICATION_PROTOBUF),
            FrameEncoding::Protobuf
        );
        for other in [
            Encoding::default(),
            Encoding::TEXT_PLAIN,
            Encoding::APPLICATION_JSON,
        ] {
            assert_eq!(frame_encoding_of(&other), FrameEncoding::Json, "{other}");
        }
    }

    #[test]
    fn a_router_routes_and_a_node_told_to_connect_does_not_listen() {
        let r = config(
            Role::Router,
            &SessionOptions::listen_on("tcp/127.0.0.1:7500"),
        )
        .expect("config");
        assert_eq!(r.get_json("mode").expect("mode"), "\"router\"");
        assert!(format!("{r}").contains("tcp/127.0.0.1:7500"));
        assert_eq!(
            r.get_json("scouting/multicast/enabled").expect("key"),
            "false"
        );
        let n = config(
            Role::Node,
            &SessionOptions::connect_to("tcp/127.0.0.1:7500"),
        )
        .expect("config");
        assert_eq!(n.get_json("listen/endpoints").expect("listen"), "[]");
        assert_eq!(n.get_json("mode").expect("mode"), "\"client\"");
        assert!(n
            .get_json("connect/endpoints")
            .expect("connect")
            .contains("7500"));
    }

    #[test]
    fn a_missing_config_file_names_the_file() {
        let options = SessionOptions {
            config_file: Some("/nonexistent/zenoh.json5".into()),
            ..SessionOptions::default()
        };
        let e = config(Role::Client, &options).expect_err("missing file");
        assert!(e.to_string().contains("/nonexistent/zenoh.json5"), "{e}");
    }
}
