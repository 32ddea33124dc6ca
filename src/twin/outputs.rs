//! The messages a pipeline hands the node, built one way for every kind of asset
//! ([`super::asset::AssetPipeline`], [`super::drivetrain_asset::DrivetrainAsset`]): a log line,
//! a JSON message (never sent empty), an alarm event with its log line.

use serde::Serialize;

use crate::alarm::AlarmEvent;
use crate::record::foxglove::{alarm_log, log_json, LogLevel};
use crate::stream::keys;
use crate::stream::schemas::{self, SchemaDef};

/// One message the pipeline produced: published on `key` (unless `publish` is false) and recorded.
#[derive(Debug, Clone, PartialEq)]
pub struct Emitted {
    /// Key expression (also the MCAP topic).
    pub key: String,
    /// Its schema.
    pub schema: SchemaDef,
    /// The payload: JSON, or protobuf for an input frame that arrived so (`schema.encoding`).
    pub payload: Vec<u8>,
    /// Stream time of the message (ns).
    pub time_ns: u64,
    /// False for what goes to the recording only (input frames, logs).
    pub publish: bool,
}

/// Where a pipeline writes: the key prefix and its asset id.
#[derive(Debug, Clone, Copy)]
pub struct Outputs<'a> {
    /// Key prefix (`geartwin`).
    pub prefix: &'a str,
    /// Asset id.
    pub asset: &'a str,
}

impl Outputs<'_> {
    /// A `foxglove.Log` line on `<prefix>/<asset>/log`, recorded, not published.
    pub fn log(&self, level: LogLevel, message: &str, time_ns: u64) -> Emitted {
        Emitted {
            key: keys::log(self.prefix, self.asset),
            schema: schemas::FOXGLOVE_LOG,
            payload: log_json(level, self.asset, message, time_ns),
            time_ns,
            publish: false,
        }
    }

    /// Pushes `value` as JSON onto `out`. A value that cannot be serialised is counted in
    /// `failures` and logged, never sent as an empty payload.
    #[allow(clippy::too_many_arguments)]
    pub fn push_json<T: Serialize>(
        &self,
        out: &mut Vec<Emitted>,
        failures: &mut u64,
        key: String,
        schema: SchemaDef,
        value: &T,
        time_ns: u64,
        publish: bool,
    ) {
        match serde_json::to_vec(value) {
            Ok(payload) => out.push(Emitted {
                key,
                schema,
                payload,
                time_ns,
                publish,
            }),
            Err(e) => {
                *failures += 1;
                tracing::error!(
                    asset = %self.asset,
                    %key,
                    schema = schema.name,
                    failures = *failures,
                    "message not sent: it cannot be serialised: {e}"
                );
                out.push(self.log(
                    LogLevel::Error,
                    &format!(
                        "{} on `{key}` not sent: it cannot be serialised: {e}",
                        schema.name
                    ),
                    time_ns,
                ));
            }
        }
    }

    /// An alarm event, stamped with the owner (node, epoch) when there is one, published on
    /// `<prefix>/<asset>/alarm`, and its log line.
    pub fn push_alarm(
        &self,
        out: &mut Vec<Emitted>,
        failures: &mut u64,
        event: &AlarmEvent,
        owner: Option<&(String, u64)>,
    ) {
        let key = keys::alarm(self.prefix, self.asset);
        let stamped;
        let event = match owner {
            Some((node, epoch)) => {
                stamped = AlarmEvent {
                    node: Some(node.clone()),
                    ownership_epoch: Some(*epoch),
                    ..event.clone()
                };
                &stamped
            }
            None => event,
        };
        self.push_json(
            out,
            failures,
            key,
            schemas::ALARM_EVENT,
            event,
            event.time_ns,
            true,
        );
        out.push(Emitted {
            key: keys::log(self.prefix, self.asset),
            schema: schemas::FOXGLOVE_LOG,
            payload: alarm_log(event),
            time_ns: event.time_ns,
            publish: false,
        });
    }

    /// An operator command as it arrived on `key`, recorded, not published.
    pub fn command(&self, key: String, schema: SchemaDef, payload: &[u8], time_ns: u64) -> Emitted {
        Emitted {
            key,
            schema,
            payload: payload.to_vec(),
            time_ns,
            publish: false,
        }
    }
}
