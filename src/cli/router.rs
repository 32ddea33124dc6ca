//! `geartwin router`: a Zenoh router for a site, so that a site needs no other binary.

use anyhow::Result;
use clap::Args;

use super::zenoh_args::{wait_until_stopped, ZenohArgs};
use geartwin::rig::parse_duration_s;
use geartwin::stream::session::{self, Role};

/// Arguments of `geartwin router`.
#[derive(Debug, Args)]
#[command(
    after_help = "Runs the zenoh crate in router mode: real routing between the nodes, \
rigs, DAQs and clients that connect to it (every twin node of a fleet connects with \
--connect ENDPOINT and then listens nowhere). Without --listen it listens on \
tcp/127.0.0.1:7447; multicast scouting is off. A Zenoh configuration file (--zenoh-config: \
TLS, credentials, access control, as for the other commands; see docs/production/router.json5) \
is taken as it is, with --listen/--connect added. A site runs two routers connected to each \
other for redundancy; see docs/production/README.md. Stops on Ctrl-C or SIGTERM."
)]
pub struct RouterArgs {
    /// Stop after this long (default: until Ctrl-C / SIGTERM).
    #[arg(long, value_name = "DURATION")]
    duration: Option<String>,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

/// Runs `geartwin router`.
pub fn run(args: RouterArgs) -> Result<()> {
    let duration = args.duration.as_deref().map(parse_duration_s).transpose()?;
    let session = session::open(Role::Router, &args.zenoh.options())?;
    let listen = if args.zenoh.listen.is_empty() && args.zenoh.zenoh_config.is_none() {
        vec![session::DEFAULT_NODE_ENDPOINT.to_string()]
    } else {
        args.zenoh.listen.clone()
    };
    eprintln!(
        "zenoh router {} listening on {} (Ctrl-C to stop)",
        session.zid(),
        listen.join(", ")
    );
    wait_until_stopped(duration)?;
    drop(session);
    eprintln!("router stopped");
    Ok(())
}
