//! A running board: its runtime, the Zenoh feed, the HTTP(S) server and, when asked, the
//! Foxglove live view, started and stopped together.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use zenoh::Session;

use super::auth::BoardConfig;
use super::error::BoardError;
use super::feed::Shared;
use super::foxglove::LiveView;
use crate::alarm::AlarmConfig;
use crate::record::recorder::RecordHandle;

/// How to run a board.
#[derive(Debug, Clone)]
pub struct BoardOptions {
    /// The key prefix of the nodes.
    pub prefix: String,
    /// Where to serve HTTP(S).
    pub http: SocketAddr,
    /// Users, tokens and TLS.
    pub config: BoardConfig,
    /// The alarm limits the nodes run with (drawn on the trends; shelve maximum).
    pub limits: AlarmConfig,
    /// Also serve the Foxglove WebSocket live view here.
    pub foxglove: Option<SocketAddr>,
    /// Where to record the commands sent (the board process; inside `twin` the node records
    /// the commands it receives).
    pub record: Option<RecordHandle>,
}

/// A running board: its runtime, HTTP server, subscribers and (optionally) Foxglove server.
pub struct Board {
    shared: Arc<Shared>,
    http_addr: SocketAddr,
    tls: bool,
    foxglove_addr: Option<SocketAddr>,
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    runtime: Option<tokio::runtime::Runtime>,
}

impl Board {
    /// Starts the board on `session` (the node's own, or a client session of its own).
    pub fn start(session: Session, options: BoardOptions) -> Result<Board, BoardError> {
        options.config.check_bind(options.http)?;
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .thread_name("geartwin-board")
            .enable_all()
            .build()
            .map_err(|e| BoardError::start("runtime", e))?;
        let (live, foxglove_addr) = match options.foxglove {
            Some(addr) => {
                let (live, bound) = runtime.block_on(LiveView::start(addr, runtime.handle()))?;
                (Some(live), Some(bound))
            }
            None => (None, None),
        };
        let tls = options.config.tls.is_some();
        let shared = Arc::new(Shared::new(
            session,
            &options.prefix,
            options.config,
            options.limits,
            live,
            options.record,
        ));
        let subscribers = Shared::subscribe(&shared)?;
        let http_addr = runtime.block_on(super::http::serve(shared.clone(), options.http))?;
        Ok(Board {
            shared,
            http_addr,
            tls,
            foxglove_addr,
            _subscribers: subscribers,
            runtime: Some(runtime),
        })
    }

    /// The board's address (the port chosen when 0 was asked).
    pub fn http_addr(&self) -> SocketAddr {
        self.http_addr
    }

    /// The board's URL.
    pub fn url(&self) -> String {
        let scheme = if self.tls { "https" } else { "http" };
        format!("{scheme}://{}/", self.http_addr)
    }

    /// The Foxglove WebSocket URL, when served.
    pub fn foxglove_url(&self) -> Option<String> {
        self.foxglove_addr.map(|a| format!("ws://{a}"))
    }

    /// The board's shared state (for its own process' report).
    pub fn shared(&self) -> &Arc<Shared> {
        &self.shared
    }

    /// Stops the server and the subscribers.
    pub fn shutdown(mut self) {
        self._subscribers.clear();
        if let Some(rt) = self.runtime.take() {
            rt.shutdown_timeout(Duration::from_secs(1));
        }
    }
}

impl Drop for Board {
    fn drop(&mut self) {
        if let Some(rt) = self.runtime.take() {
            rt.shutdown_background();
        }
    }
}
