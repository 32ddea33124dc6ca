//! Helpers shared by the integration tests that drive the `geartwin` binary.

#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs the built `geartwin` binary with `args`.
pub fn geartwin(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_geartwin"))
        .args(args)
        .output()
        .expect("the geartwin binary runs")
}

/// A fresh, empty folder under the system temp dir, unique to this test process and `name`.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("geartwin-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// A TCP port on 127.0.0.1 that was free a moment ago (for a test's Zenoh node endpoint).
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

/// The signature cache shared by the tests of one build (banks are deterministic).
pub fn shared_cache() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("signature-cache");
    std::fs::create_dir_all(&dir).expect("cache dir");
    dir
}
