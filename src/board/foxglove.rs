//! The Foxglove live view (`--foxglove ADDR`): a Foxglove WebSocket server (the `foxglove`
//! crate) with one channel per Zenoh key the board hears, `json` messages with the
//! `jsonschema` schemas of `schemas/`, exactly as the node records them, so Foxglove or
//! Lichtblick shows the same topics live as from the MCAP file. The spectra and sections of
//! `…/view` are parallel arrays a Plot panel draws (`docs/foxglove/`).

use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};

use foxglove::{
    Context, PartialMetadata, RawChannel, Schema, WebSocketServer, WebSocketServerHandle,
};

use super::error::BoardError;
use crate::stream::schemas::{self, SchemaDef};

/// The schema of the messages on a key, by its last part.
pub fn schema_of_key(key: &str) -> Option<SchemaDef> {
    match key.rsplit('/').next()? {
        "diagnosis" => Some(schemas::DIAGNOSIS),
        "twin" => Some(schemas::TWIN_STATE),
        "alarm" => Some(schemas::ALARM_EVENT),
        "view" => Some(schemas::ASSET_VIEW),
        "state" => Some(schemas::ASSET_STATE),
        "ack" => Some(schemas::ALARM_COMMAND),
        _ => None,
    }
}

/// The running server and its channels.
pub struct LiveView {
    context: Arc<Context>,
    channels: Mutex<HashMap<String, Arc<RawChannel>>>,
    // Held so the server runs as long as the board.
    _server: WebSocketServerHandle,
}

impl LiveView {
    /// Starts the server on `addr` (port 0: any free port) on the board's runtime; returns it
    /// with the address it is bound to.
    pub async fn start(
        addr: SocketAddr,
        runtime: &tokio::runtime::Handle,
    ) -> Result<(LiveView, SocketAddr), BoardError> {
        let context = Context::new();
        let server = WebSocketServer::new()
            .name(format!("geartwin {}", crate::VERSION))
            .context(&context)
            .bind(addr.ip().to_string(), addr.port())
            .tokio_runtime(runtime)
            .start()
            .await
            .map_err(|e| BoardError::start(format!("Foxglove server on {addr}"), e))?;
        let bound = SocketAddr::new(addr.ip(), server.port());
        Ok((
            LiveView {
                context,
                channels: Mutex::new(HashMap::new()),
                _server: server,
            },
            bound,
        ))
    }

    /// Logs one JSON message received on `key` at `time_ns`, on the key's channel (created with
    /// its schema at the first message).
    pub fn log(&self, key: &str, payload: &[u8], time_ns: u64) {
        let Some(schema) = schema_of_key(key) else {
            return;
        };
        let channel = {
            let mut channels = self.channels.lock().unwrap_or_else(|p| p.into_inner());
            match channels.get(key) {
                Some(c) => c.clone(),
                None => {
                    let built = self
                        .context
                        .channel_builder(key)
                        .message_encoding("json")
                        .schema(Schema::new(
                            schema.name,
                            "jsonschema",
                            schema.json.as_bytes(),
                        ))
                        .build_raw();
                    match built {
                        Ok(c) => {
                            channels.insert(key.to_string(), c.clone());
                            c
                        }
                        Err(e) => {
                            tracing::warn!(%key, "Foxglove channel not created: {e}");
                            return;
                        }
                    }
                }
            }
        };
        channel.log_with_meta(
            payload,
            PartialMetadata {
                log_time: Some(time_ns),
            },
        );
    }
}
