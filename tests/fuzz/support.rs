//! What every target shares: case counts, input tallies, crash files, memory readings.

use std::collections::BTreeMap;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::Mutex;

use proptest::strategy::Strategy;
use proptest::test_runner::{Config as ProptestConfig, TestRunner};

/// Cases per proptest block (`GEARTWIN_FUZZ_CASES`, default 256).
pub fn cases() -> u32 {
    env_u32("GEARTWIN_FUZZ_CASES").unwrap_or(256).max(1)
}

/// Cases per MCAP block (`GEARTWIN_FUZZ_MCAP_CASES`, default an eighth of [`cases`], ≥ 8):
/// each reads a 1.9-MB recording.
pub fn mcap_cases() -> u32 {
    env_u32("GEARTWIN_FUZZ_MCAP_CASES")
        .unwrap_or_else(|| (cases() / 8).max(8))
        .max(1)
}

fn env_u32(name: &str) -> Option<u32> {
    let text = std::env::var(name).ok()?;
    match text.trim().parse() {
        Ok(n) => Some(n),
        Err(_) => panic!("{name}={text:?} is not a number of cases"),
    }
}

/// A proptest configuration of `cases` cases that writes no regression files (the corpus
/// folder is where kept failures go).
pub fn proptest_config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: None,
        max_shrink_iters: 4096,
        ..ProptestConfig::default()
    }
}

/// Runs one property: `cases` cases of `strategy` through `test` (a panic is a failure, which
/// proptest shrinks); prints the block's tally; panics with the minimal failing input.
pub fn run<S>(block: &'static str, cases: u32, strategy: S, test: impl Fn(S::Value))
where
    S: Strategy,
    S::Value: std::fmt::Debug,
{
    let started = std::time::Instant::now();
    let mut runner = TestRunner::new(proptest_config(cases));
    let result = runner.run(&strategy, |value| {
        test(value);
        Ok(())
    });
    report(block, cases, started);
    if let Err(e) = result {
        panic!("fuzz {block}: {e}");
    }
}

static TALLY: Mutex<BTreeMap<&'static str, u64>> = Mutex::new(BTreeMap::new());

/// Counts `n` inputs fed by `block` (shrinking steps included).
pub fn tally(block: &'static str, n: u64) {
    let mut t = TALLY.lock().unwrap_or_else(|e| e.into_inner());
    *t.entry(block).or_default() += n;
}

/// Inputs fed by `block` so far.
pub fn tallied(block: &str) -> u64 {
    let t = TALLY.lock().unwrap_or_else(|e| e.into_inner());
    t.get(block).copied().unwrap_or(0)
}

/// Payloads of a stream in the corpus's `.seq` format: per payload its length in decimal, a
/// newline, its bytes, a newline; a validator reset is a line `-`.
pub fn seq_file(payloads: &[Option<Vec<u8>>]) -> Vec<u8> {
    let mut out = Vec::new();
    for p in payloads {
        match p {
            Some(p) => {
                out.extend_from_slice(format!("{}\n", p.len()).as_bytes());
                out.extend_from_slice(p);
                out.push(b'\n');
            }
            None => out.extend_from_slice(b"-\n"),
        }
    }
    out
}

/// Reads a `.seq` file back (`None`: a reset).
pub fn parse_seq(mut bytes: &[u8]) -> Result<Vec<Option<Vec<u8>>>, String> {
    let mut out = Vec::new();
    while !bytes.is_empty() {
        let nl = bytes
            .iter()
            .position(|b| *b == b'\n')
            .ok_or("a length line without a newline")?;
        let head = std::str::from_utf8(&bytes[..nl]).map_err(|e| e.to_string())?;
        bytes = &bytes[nl + 1..];
        if head.trim() == "-" {
            out.push(None);
            continue;
        }
        let len: usize = head
            .trim()
            .parse()
            .map_err(|e| format!("length {head:?}: {e}"))?;
        if bytes.len() < len + 1 || bytes[len] != b'\n' {
            return Err(format!("a payload of {len} bytes is cut short"));
        }
        out.push(Some(bytes[..len].to_vec()));
        bytes = &bytes[len + 1..];
    }
    Ok(out)
}

/// Prints what one block fed (run with `--nocapture` to see it).
fn report(block: &'static str, cases: u32, started: std::time::Instant) {
    eprintln!(
        "fuzz {block}: {cases} cases, {} inputs, {:.1} s, peak RSS {} MiB",
        tallied(block),
        started.elapsed().as_secs_f64(),
        peak_rss_kib() / 1024
    );
}

/// Runs `f`; if it panics, writes `input` to `target/tmp/fuzz-crashes/<target>/<hash>.<ext>`
/// before the panic goes on to proptest (which shrinks and reports the minimal input).
pub fn guard<T>(target: &str, ext: &str, input: &[u8], f: impl FnOnce() -> T) -> T {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(v) => v,
        Err(panic) => {
            let dir = crash_dir(target);
            if std::fs::create_dir_all(&dir).is_ok() {
                let path = dir.join(format!("{:016x}.{ext}", fnv(input)));
                let _ = std::fs::write(&path, input);
                eprintln!(
                    "fuzz {target}: panicking input written to {}",
                    path.display()
                );
            }
            resume_unwind(panic)
        }
    }
}

fn crash_dir(target: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("fuzz-crashes")
        .join(target)
}

/// FNV-1a of `bytes`, for file names.
pub fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// A fresh folder under the system temp dir for this process and `name`.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("geartwin-fuzz-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Resident set size now (KiB), from `/proc/self/statm`; 0 where there is none.
pub fn rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| s.split_whitespace().nth(1)?.parse::<u64>().ok())
        .map_or(0, |pages| pages * 4)
}

/// Peak resident set size of the process (KiB), `VmHWM` of `/proc/self/status`; 0 where there
/// is none.
pub fn peak_rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))?
                .split_whitespace()
                .nth(1)?
                .parse()
                .ok()
        })
        .unwrap_or(0)
}

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}
