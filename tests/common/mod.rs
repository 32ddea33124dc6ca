//! Helpers shared by the integration tests: the `geartwin` binary, temporary folders and ports,
//! the simulated gearbox, the twin's settings, polling, tmpfs mounts.

#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// The folder `sub` of the shared real data (holding `probe`), from `$GEARTWIN_DATA_DIR` or
/// `<crate>/../shared/data`. Without it a test fails when `CI` is set and is skipped, with a
/// message, otherwise.
pub fn shared_data(sub: &str, probe: &str) -> Option<PathBuf> {
    let candidates = [
        std::env::var_os("GEARTWIN_DATA_DIR").map(PathBuf::from),
        Some(PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../shared/data"
        ))),
    ];
    let found = candidates
        .into_iter()
        .flatten()
        .map(|p| p.join(sub))
        .find(|p| p.join(probe).is_file());
    if found.is_none() {
        let msg = format!("no {sub} data (set GEARTWIN_DATA_DIR to the folder holding it)");
        assert!(std::env::var_os("CI").is_none(), "{msg}");
        println!("SKIPPED: {msg}");
    }
    found
}

/// Installs `packages` with pip unless `python3 -c check` already succeeds (the check imports
/// what the test needs, and may assert versions).
pub fn ensure_python_packages(check: &str, packages: &[&str]) {
    let have = Command::new("python3")
        .args(["-c", check])
        .status()
        .is_ok_and(|s| s.success());
    if !have {
        let status = Command::new("python3")
            .args(["-m", "pip", "install", "-q"])
            .args(packages)
            .status()
            .expect("pip runs");
        assert!(status.success(), "pip install {packages:?} failed");
    }
}

/// Runs `tests/python/<script>` with `args` under `python3`, asserts that it exited with
/// success (its stderr and stdout in the message) and returns what it printed as JSON.
pub fn python_json<I, S>(script: &str, args: I) -> serde_json::Value
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/python/");
    let out = Command::new("python3")
        .arg(format!("{path}{script}"))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("python3 {script} does not start: {e}"));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{script}: {}\n{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(&stdout)
        .unwrap_or_else(|e| panic!("{script} printed no JSON ({e}): {stdout}"))
}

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
///
/// Taken below Linux's ephemeral range (32768–60999), not from it (port 0): a port the kernel
/// hands out there can become the source port of another test's client connection before the
/// node binds it ("Address already in use", seen in CI). Each test process starts at its own
/// offset and counts up, so parallel tests do not try the same ports.
pub fn free_port() -> u16 {
    use std::sync::atomic::{AtomicU32, Ordering};
    const FIRST: u32 = 20_000;
    const SPAN: u32 = 12_000;
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let offset = (std::process::id() % 600) * 20;
    for _ in 0..SPAN {
        let k = NEXT.fetch_add(1, Ordering::Relaxed);
        let port = (FIRST + (offset + k) % SPAN) as u16;
        if std::net::TcpListener::bind(("127.0.0.1", port)).is_ok() {
            return port;
        }
    }
    panic!("no free port in {FIRST}–{}", FIRST + SPAN - 1)
}

/// The signature cache shared by the tests of one build (banks are deterministic).
pub fn shared_cache() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("signature-cache");
    std::fs::create_dir_all(&dir).expect("cache dir");
    dir
}

// ---- the simulated gearbox and the node, as the Zenoh and pipeline tests use them -------------

use std::sync::Arc;
use std::time::{Duration, Instant};

use geartwin::daq::SensorConfig;
use geartwin::model::{Config, DefectGear};
use geartwin::rig::{DefectEvent, RigAsset, RigSpec};
use geartwin::twin::bank::BankCache;
use geartwin::twin::settings::{TwinOptions, TwinSettings};

/// A rig asset of the article's gearbox at its pinion speed (1015 rpm), 20 dB SNR, 100-ms
/// frames, 4-digit ADC resolution; change fields with `..rig_spec(…)` where a test needs to.
pub fn rig_spec(asset: &str, seed: u64, duration_s: f64, defects: Vec<DefectEvent>) -> RigSpec {
    let base = Config::paper();
    RigSpec {
        asset: asset.into(),
        profile: geartwin::model::OperatingProfile::constant(
            base.operating.pinion_rpm,
            base.load.pinion_torque_nm,
        ),
        base,
        sensor: SensorConfig {
            snr_db: Some(20.0),
            seed,
            ..SensorConfig::default()
        },
        frame_len: 2560,
        defects,
        duration_s,
        resolution_digits: Some(4),
    }
}

/// The rig asset of [`rig_spec`].
pub fn rig(asset: &str, seed: u64, duration_s: f64, defects: Vec<DefectEvent>) -> RigAsset {
    RigAsset::new(rig_spec(asset, seed, duration_s, defects)).expect("rig asset")
}

/// A pinion defect of `severity` appearing at `at_s`.
pub fn pinion_defect(severity: f64, at_s: f64) -> DefectEvent {
    DefectEvent {
        gear: DefectGear::Pinion,
        severity,
        at_s,
    }
}

/// The twin's default settings with windows every `hop_s` and the tests' shared signature cache.
pub fn twin_settings(hop_s: f64) -> TwinSettings {
    TwinSettings::new(TwinOptions {
        hop_s,
        cache_dir: shared_cache(),
        ..TwinOptions::default()
    })
    .expect("valid twin settings")
}

/// The signature banks of `settings`.
pub fn banks(settings: &TwinSettings) -> Arc<BankCache> {
    Arc::new(BankCache::new(
        settings.signatures().clone(),
        settings.cache_dir().to_path_buf(),
    ))
}

/// Polls `done` every 50 ms until it holds or `timeout` passes; its last answer.
pub fn wait_until(timeout: Duration, mut done: impl FnMut() -> bool) -> bool {
    let started = Instant::now();
    while started.elapsed() < timeout {
        if done() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    done()
}

/// A tmpfs mounted for a test; unmounted on drop.
pub struct Mount(PathBuf);

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

/// Mounts a tmpfs of `size` (as `mount -o size=` takes it) at `dir`; `Err` with the reason
/// where this machine does not allow it.
pub fn tmpfs(dir: &std::path::Path, size: &str) -> Result<Mount, String> {
    std::fs::create_dir_all(dir).expect("mount point");
    let out = Command::new("mount")
        .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
        .arg(dir)
        .output()
        .map_err(|e| format!("cannot run mount: {e}"))?;
    if out.status.success() {
        Ok(Mount(dir.to_path_buf()))
    } else {
        Err(String::from_utf8_lossy(&out.stderr).trim().to_string())
    }
}

/// `f` (a rig frame, version 2) as a version-1 publisher sends it: the pinion's and the
/// wheel's once-per-revolution trains in `tach`, the pinion's speed and torque.
pub fn as_version_1(
    f: &geartwin::stream::messages::VibrationFrame,
) -> geartwin::stream::messages::VibrationFrame {
    use geartwin::stream::messages::{FrameOperatingPoint, FrameTach};
    geartwin::stream::messages::VibrationFrame {
        schema_version: 1,
        tach: Some(FrameTach {
            pinion_pulse_times_ns: f.once_per_rev_pulses_ns("pinion").to_vec(),
            wheel_pulse_times_ns: f.once_per_rev_pulses_ns("wheel").to_vec(),
        }),
        tachs: Vec::new(),
        operating_point: f.operating_point.as_ref().map(|_| FrameOperatingPoint {
            pinion_rpm: f.stated_pinion_rpm(),
            pinion_torque_nm: f.stated_torque_nm(),
            ..FrameOperatingPoint::default()
        }),
        ..f.clone()
    }
}
