//! `geartwin inspect FILE.mcap`: channels, counts, time range, metadata, alarm timeline and what
//! could not be read, of a recording finished or not.

use anyhow::{bail, Result};
use clap::Args;
use std::path::PathBuf;

use geartwin::record::inspect::inspect;

/// Arguments of `geartwin inspect`.
#[derive(Debug, Args)]
#[command(
    after_help = "A recording cut short (the writer was killed, the disk filled) shows what it \
holds up to the damage and lists what could not be read. The exit code is 0 when anything could \
be read, 1 when nothing could (not an MCAP file, empty, damaged from the start)."
)]
pub struct InspectArgs {
    /// The recording.
    #[arg(value_name = "FILE.mcap")]
    file: PathBuf,
    /// Write the report as JSON to stdout (and nothing else to stdout).
    #[arg(long)]
    json: bool,
}

/// Runs `geartwin inspect`.
pub fn run(args: InspectArgs) -> Result<()> {
    let report = inspect(&args.file)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.to_text());
    }
    if !report.readable {
        let why = if report.problems.is_empty() {
            "no messages, metadata or summary".to_string()
        } else {
            report.problems.join("; ")
        };
        bail!(
            "{}: nothing could be read from this recording: {why}",
            args.file.display()
        );
    }
    Ok(())
}
