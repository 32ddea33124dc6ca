//! The board's arguments, shared by `twin --http` and `geartwin board`.

use anyhow::{Context, Result};
use clap::Args;
use std::net::SocketAddr;
use std::path::PathBuf;

use geartwin::alarm::AlarmConfig;
use geartwin::board::{BoardConfig, BoardOptions};
use geartwin::record::recorder::RecordHandle;

/// Where and how the operator board and the Foxglove view are served.
#[derive(Debug, Args)]
pub struct BoardArgs {
    /// Serve the operator board here (e.g. 127.0.0.1:8080): the fleet page, one page per asset,
    /// acknowledge and shelve buttons, live updates. Beyond loopback it needs --board-config
    /// with users and TLS.
    #[arg(long, value_name = "ADDR")]
    pub http: Option<SocketAddr>,
    /// The board's users, tokens and TLS files (TOML; docs/production/board.toml).
    #[arg(long, value_name = "FILE.toml")]
    pub board_config: Option<PathBuf>,
    /// Serve the Foxglove WebSocket live view here (e.g. 127.0.0.1:8765): the node's topics
    /// with their JSON Schemas, as recorded; open it in Foxglove or Lichtblick with the layout
    /// of docs/foxglove/.
    #[arg(long, value_name = "ADDR")]
    pub foxglove: Option<SocketAddr>,
}

impl BoardArgs {
    /// The board's options, if --http or --foxglove asks for one (the Foxglove view alone
    /// runs the board on a free loopback port).
    pub fn options(
        &self,
        prefix: &str,
        limits: AlarmConfig,
        record: Option<RecordHandle>,
    ) -> Result<Option<BoardOptions>> {
        if self.http.is_none() && self.foxglove.is_none() {
            anyhow::ensure!(
                self.board_config.is_none(),
                "--board-config needs --http (the board's address)"
            );
            return Ok(None);
        }
        let config = match &self.board_config {
            Some(path) => BoardConfig::load(path).context("--board-config")?,
            None => BoardConfig::default(),
        };
        let http = self
            .http
            .unwrap_or_else(|| SocketAddr::from(([127, 0, 0, 1], 0)));
        config.check_bind(http)?;
        Ok(Some(BoardOptions {
            prefix: prefix.to_string(),
            http,
            config,
            limits,
            foxglove: self.foxglove,
            record,
        }))
    }
}
