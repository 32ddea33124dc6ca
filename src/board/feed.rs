//! The board's Zenoh edge: subscribers on the node's outputs (`<prefix>/*/diagnosis`, `…/twin`,
//! `…/alarm`, `…/view`) feeding the [`BoardState`] and the Foxglove view, a periodic
//! `<prefix>/*/status` query that keeps the alarm states right for a board started late, and
//! the operator commands out on `<prefix>/<asset>/alarm/ack`.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use zenoh::{Session, Wait};

use super::auth::BoardConfig;
use super::error::BoardError;
use super::foxglove::LiveView;
use super::state::BoardState;
use crate::alarm::{AlarmCommand, AlarmConfig};
use crate::record::recorder::{RecordHandle, RecordMessage};
use crate::stream::keys;
use crate::stream::messages::NodeStatus;
use crate::stream::schemas;
use crate::stream::session::json_encoding;
pub use crate::twin::node::wall_ns;

/// How often the board asks the nodes for their status.
pub const STATUS_INTERVAL: Duration = Duration::from_secs(2);
/// How long a status query waits for replies.
const STATUS_TIMEOUT: Duration = Duration::from_secs(2);

/// Counters of the board.
#[derive(Debug, Default)]
pub struct BoardCounters {
    /// Messages taken into the state.
    pub messages: AtomicU64,
    /// Messages refused (malformed, wrong asset).
    pub refused: AtomicU64,
    /// Commands sent to the nodes.
    pub commands_sent: AtomicU64,
    /// Commands refused (role, validation) or not sent.
    pub commands_refused: AtomicU64,
}

/// What the HTTP handlers, the subscribers and the pollers share.
pub struct Shared {
    state: Mutex<BoardState>,
    session: Session,
    /// The key prefix.
    pub prefix: String,
    /// Users, tokens, TLS.
    pub config: BoardConfig,
    /// Counters.
    pub counters: BoardCounters,
    live: Option<LiveView>,
    record: Option<RecordHandle>,
}

impl Shared {
    /// The shared part of a board on `session`: an empty state for nodes running `limits`.
    pub fn new(
        session: Session,
        prefix: &str,
        config: BoardConfig,
        limits: AlarmConfig,
        live: Option<LiveView>,
        record: Option<RecordHandle>,
    ) -> Self {
        Shared {
            state: Mutex::new(BoardState::new(limits)),
            session,
            prefix: prefix.to_string(),
            config,
            counters: BoardCounters::default(),
            live,
            record,
        }
    }

    /// Subscribes `shared` to the nodes' outputs (diagnoses, twin states, alarm events, views)
    /// and starts the thread that asks for their status every [`STATUS_INTERVAL`] while the
    /// board lives.
    pub fn subscribe(
        shared: &Arc<Shared>,
    ) -> Result<Vec<zenoh::pubsub::Subscriber<()>>, BoardError> {
        let mut subscribers = Vec::new();
        for leaf in ["diagnosis", "twin", "alarm", "view"] {
            let key = keys::every_asset(&shared.prefix, leaf);
            let s = shared.clone();
            let sub = shared
                .session
                .declare_subscriber(&key)
                .callback(move |sample| {
                    s.on_sample(sample.key_expr().as_str(), &sample.payload().to_bytes())
                })
                .wait()
                .map_err(|e| BoardError::start(format!("subscriber on `{key}`"), e))?;
            subscribers.push(sub);
        }
        let poller = Arc::downgrade(shared);
        std::thread::Builder::new()
            .name("board-status".into())
            .spawn(move || {
                // Ends once the board is gone (nothing else holds the state).
                while let Some(s) = poller.upgrade() {
                    s.poll_status();
                    drop(s);
                    std::thread::sleep(STATUS_INTERVAL);
                }
            })
            .map_err(|e| BoardError::start("status thread", e))?;
        Ok(subscribers)
    }

    /// The state, locked (a poisoned lock is taken over: the state is rebuilt from the wire).
    pub fn state(&self) -> MutexGuard<'_, BoardState> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn on_sample(&self, key: &str, payload: &[u8]) {
        let now = wall_ns();
        let result = self.state().ingest(&self.prefix, key, payload, now);
        match result {
            Ok(()) => {
                self.counters.messages.fetch_add(1, Ordering::Relaxed);
                if let Some(live) = &self.live {
                    live.log(key, payload, now);
                }
            }
            Err(e) => {
                let n = self.counters.refused.fetch_add(1, Ordering::Relaxed) + 1;
                tracing::warn!(refused = n, "board: message refused: {e}");
            }
        }
    }

    fn poll_status(&self) {
        let key = keys::every_asset(&self.prefix, "status");
        let replies = match self.session.get(&key).timeout(STATUS_TIMEOUT).wait() {
            Ok(r) => r,
            Err(e) => {
                tracing::warn!(%key, "board: status query failed: {e}");
                return;
            }
        };
        while let Ok(reply) = replies.recv() {
            let Ok(sample) = reply.result() else {
                continue;
            };
            let bytes = sample.payload().to_bytes();
            match serde_json::from_slice::<NodeStatus>(&bytes) {
                Ok(status) => self.state().apply_status(&status, wall_ns()),
                Err(e) => {
                    self.counters.refused.fetch_add(1, Ordering::Relaxed);
                    tracing::warn!(key = %sample.key_expr(), "board: status reply refused: {e}");
                }
            }
        }
    }

    /// Sends `command` on its asset's `…/alarm/ack` (and records it with its user when the
    /// board records).
    pub fn send_command(&self, command: &AlarmCommand) -> Result<(), String> {
        let key = keys::alarm_ack(&self.prefix, &command.asset);
        let payload = serde_json::to_vec(command).map_err(|e| e.to_string())?;
        self.session
            .put(&key, payload)
            .encoding(json_encoding(schemas::ALARM_COMMAND))
            .wait()
            .map_err(|e| format!("put on `{key}`: {e}"))?;
        self.counters.commands_sent.fetch_add(1, Ordering::Relaxed);
        if let Some(record) = &self.record {
            if let Ok(m) = RecordMessage::json(&key, schemas::ALARM_COMMAND, command, wall_ns()) {
                record.record(m);
            }
        }
        tracing::info!(
            asset = %command.asset,
            user = %command.user,
            action = command.action.as_str(),
            "board: command sent on {key}"
        );
        Ok(())
    }
}
