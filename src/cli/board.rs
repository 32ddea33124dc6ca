//! `geartwin board`: the operator board as its own process, a Zenoh client of the nodes.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use std::sync::atomic::Ordering;

use super::board_args::BoardArgs;
use super::zenoh_args::{wait_until_stopped, ZenohArgs};
use geartwin::alarm::AlarmConfig;
use geartwin::board::Board;
use geartwin::record::recorder::{RecordTarget, Recorder, RecorderConfig};
use geartwin::rig::parse_duration_s;
use geartwin::stream::session::{self, Role};

/// Arguments of `geartwin board`.
#[derive(Debug, Args)]
#[command(
    after_help = "Connects to the nodes' Zenoh network (--connect ENDPOINT: a node or the \
site's router) and serves the operator board: every asset with its state, operating point, \
health indicator and severity band, sorted by urgency; the ISA-18.2 alarm list with \
Acknowledge and Shelve (reason and time), sent as AlarmCommand on <prefix>/<asset>/alarm/ack \
under the signed-in user's name; one page per asset with the severity and HI trends against \
the alarm limits, the spectrum around the mesh harmonics with both gears' sideband families, \
measured against the twin's prediction, the Poincaré sections against the healthy twin's, the \
evidence of the current alarm, its history and an MCAP download of the last minutes. \
Without --http it serves http://127.0.0.1:8080/. Without --board-config there are no users: the board serves loopback only and everyone is an \
operator. Stops on Ctrl-C or SIGTERM."
)]
pub struct BoardCommandArgs {
    #[command(flatten)]
    board: BoardArgs,
    /// Record every command sent (with its user) to this MCAP file.
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<PathBuf>,
    /// Stop after this long (default: until Ctrl-C / SIGTERM).
    #[arg(long, value_name = "DURATION")]
    duration: Option<String>,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

/// Runs `geartwin board`.
pub fn run(mut args: BoardCommandArgs) -> Result<()> {
    let duration = args.duration.as_deref().map(parse_duration_s).transpose()?;
    if args.board.http.is_none() {
        args.board.http = Some(std::net::SocketAddr::from(([127, 0, 0, 1], 8080)));
    }
    let recorder = args
        .record
        .as_ref()
        .map(|f| Recorder::start(RecorderConfig::new(RecordTarget::File(f.clone()))))
        .transpose()?;
    let options = args
        .board
        .options(
            &args.zenoh.prefix,
            AlarmConfig::default(),
            recorder.as_ref().map(Recorder::handle),
        )?
        .ok_or_else(|| anyhow::anyhow!("the board needs --http"))?;
    let session = session::open(Role::Client, &args.zenoh.options())?;
    let board = Board::start(session, options)?;
    eprintln!("board on {} (Ctrl-C to stop)", board.url());
    if let Some(f) = board.foxglove_url() {
        eprintln!("Foxglove live view on {f}");
    }
    wait_until_stopped(duration)?;
    let c = &board.shared().counters;
    println!(
        "board: {} messages taken, {} refused; {} commands sent, {} refused",
        c.messages.load(Ordering::Relaxed),
        c.refused.load(Ordering::Relaxed),
        c.commands_sent.load(Ordering::Relaxed),
        c.commands_refused.load(Ordering::Relaxed)
    );
    board.shutdown();
    if let Some(r) = recorder {
        let s = r.finish()?;
        println!("recorded {} commands to {}", s.written, s.file.display());
    }
    Ok(())
}
