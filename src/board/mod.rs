//! The operator board and the Foxglove live view (`architecture.md`: `geartwin twin --http`,
//! `geartwin board`): what the node publishes on Zenoh, shown to people.
//!
//! Data flow, one module each:
//! - [`feed`]: Zenoh subscriptions on the node's outputs (diagnoses, twin states, alarm events,
//!   views, retained states) and `…/status` queries, into the [`state`]; operator commands out
//!   on `…/alarm/ack`;
//! - [`state`]: the board's picture of the fleet, pure: one [`state::AssetBoard`] per asset
//!   with its condition, trends, alarm rows and the recent messages;
//! - [`command`]: a browser's acknowledge or shelve, validated into an
//!   [`crate::alarm::AlarmCommand`];
//! - [`auth`]: users, tokens and roles (viewer sees, operator acts), and the board's config
//!   file;
//! - [`export`]: the last minutes of an asset as an MCAP file;
//! - [`http`]: the pages, the JSON API and the live updates (server-sent events), with the page
//!   assets embedded in the binary;
//! - [`foxglove`]: the node's topics on a Foxglove WebSocket server;
//! - [`server`]: the running [`Board`], all of the above started and stopped together.
//!
//! The board runs in the node's own process (`twin --http`, sharing its Zenoh session) or on its
//! own (`board --connect`): the same code, since both only read what is on the wire.

pub mod auth;
pub mod command;
pub mod error;
pub mod export;
pub mod feed;
pub mod foxglove;
pub mod http;
pub mod server;
pub mod state;

pub use auth::{BoardConfig, Role};
pub use error::BoardError;
pub use server::{Board, BoardOptions};
