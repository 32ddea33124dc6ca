//! The Zenoh options every networked command shares.

use clap::Args;
use std::path::PathBuf;

use geartwin::stream::keys::DEFAULT_PREFIX;
use geartwin::stream::session::SessionOptions;

/// `--zenoh-config`, `--connect`, `--listen`, `--prefix`.
#[derive(Debug, Clone, Args)]
pub struct ZenohArgs {
    /// A Zenoh configuration file (JSON5, Zenoh's format: mode, endpoints, TLS, credentials,
    /// access control), taken as it is. Without one: peer mode on loopback, multicast scouting
    /// off; the twin listens on tcp/127.0.0.1:7447 and everyone else connects there.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Key-expression prefix of every key.
    #[arg(long, default_value = DEFAULT_PREFIX, value_name = "PREFIX")]
    pub prefix: String,
}

impl ZenohArgs {
    /// The session options.
    pub fn options(&self) -> SessionOptions {
        SessionOptions {
            config_file: self.zenoh_config.clone(),
            connect: self.connect.clone(),
            listen: self.listen.clone(),
        }
    }
}

/// Sets `stop` on SIGINT or SIGTERM (a tokio multi-thread runtime watches the signals).
pub fn stop_on_signals(
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> anyhow::Result<tokio::runtime::Runtime> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()?;
    runtime.spawn(async move {
        use tokio::signal::unix::{signal, SignalKind};
        let (Ok(mut term), Ok(mut int)) = (
            signal(SignalKind::terminate()),
            signal(SignalKind::interrupt()),
        ) else {
            return;
        };
        tokio::select! {
            _ = term.recv() => {}
            _ = int.recv() => {}
        }
        stop.store(true, std::sync::atomic::Ordering::SeqCst);
    });
    Ok(runtime)
}

/// Blocks until SIGINT or SIGTERM, or until `duration_s` has passed when one is given.
pub fn wait_until_stopped(duration_s: Option<f64>) -> anyhow::Result<()> {
    use std::sync::atomic::{AtomicBool, Ordering};
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let _signals = stop_on_signals(stop.clone())?;
    let started = std::time::Instant::now();
    while !stop.load(Ordering::SeqCst)
        && duration_s.is_none_or(|d| started.elapsed().as_secs_f64() < d)
    {
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    Ok(())
}
