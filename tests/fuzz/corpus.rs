//! The crash corpus: every file under `tests/fuzz-corpus/<target>/` replayed through its target
//! with the same checks as the properties, on every run.
//!
//! | folder | file | replayed as |
//! |---|---|---|
//! | `frames/` | `.json`, `.bin` | one payload: a fresh validator and a fresh pipeline |
//! | `frames/` | `.jsonl` | one payload a line, an empty line resets the validator |
//! | `frames/` | `.seq` | length-prefixed payloads (`support::seq_file`), `-` resets |
//! | `commands/` | `.json`, `.bin`, `.jsonl`, `.seq` | commands to a pipeline whose alarms exist |
//! | `config/` | `.toml` | a configuration file (as text, over both presets) |
//! | `config/` | `.set` | one `section.key=value` override a line |
//! | `mcap/` | `.mcap` | a recording |
//! | `mcap/` | `.txt` | a recipe: a source (`pinion40`, `pinion40-raw`) and mutations |

use std::path::{Path, PathBuf};

use geartwin::model::{Config, Preset};

use crate::config::{check_loaded, load_both_ways};
use crate::frames::{replay_commands, replay_pipeline, replay_validator};
use crate::mcap::{parse_recipe, read_checked, replay_recipe};
use crate::support::{self, parse_seq};

fn files(target: &str) -> Vec<PathBuf> {
    let dir = support::repo().join("tests/fuzz-corpus").join(target);
    let mut out: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.is_file() && p.file_name().is_some_and(|n| n != "README.md"))
        .collect();
    out.sort();
    assert!(!out.is_empty(), "{} is empty", dir.display());
    out
}

fn ext(p: &Path) -> &str {
    p.extension().and_then(|e| e.to_str()).unwrap_or("")
}

/// The payloads of a frame or command file (`None`: a reset).
fn payloads(p: &Path) -> Vec<Option<Vec<u8>>> {
    let bytes = std::fs::read(p).expect("read corpus file");
    match ext(p) {
        "json" | "bin" => vec![Some(bytes)],
        "jsonl" => {
            let body = bytes.strip_suffix(b"\n").unwrap_or(&bytes);
            body.split(|b| *b == b'\n')
                .map(|l| (!l.is_empty()).then(|| l.to_vec()))
                .collect()
        }
        "seq" => parse_seq(&bytes).unwrap_or_else(|e| panic!("{}: {e}", p.display())),
        other => panic!("{}: no replay for .{other} files", p.display()),
    }
}

/// Replays every file of `target`; fails listing each file that failed.
fn each(target: &str, replay: impl Fn(&Path)) {
    let mut failed = Vec::new();
    for p in files(target) {
        eprintln!("corpus {target}: {}", p.display());
        if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| replay(&p))).is_err() {
            failed.push(
                p.file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
            );
        }
    }
    assert!(
        failed.is_empty(),
        "corpus {target}: {} failed: {}",
        failed.len(),
        failed.join(", ")
    );
}

#[test]
fn corpus_frames() {
    each("frames", |p| {
        let stream = payloads(p);
        replay_validator(&stream);
        let frames: Vec<Vec<u8>> = stream.into_iter().flatten().collect();
        replay_pipeline(&frames);
    });
}

#[test]
fn corpus_commands() {
    each("commands", |p| {
        let commands: Vec<Vec<u8>> = payloads(p).into_iter().flatten().collect();
        replay_commands(&commands);
    });
}

#[test]
fn corpus_config() {
    each("config", |p| {
        let bytes = std::fs::read(p).expect("read corpus file");
        match ext(p) {
            "toml" => load_both_ways(&bytes, None),
            "set" => {
                let text = String::from_utf8(bytes).expect("an override file is text");
                let overrides: Vec<String> = text.lines().map(str::to_string).collect();
                for preset in [Preset::Paper, Preset::Rated] {
                    check_loaded(&Config::load(preset, None, &overrides), None);
                }
                for o in &overrides {
                    check_loaded(&Config::paper().with_override(o), None);
                }
            }
            other => panic!("{}: no replay for .{other} files", p.display()),
        }
    });
}

#[test]
fn corpus_mcap() {
    let scratch = support::temp_dir("corpus-mcap").join("replay.mcap");
    each("mcap", |p| match ext(p) {
        "mcap" => {
            let bytes = std::fs::read(p).expect("read corpus file");
            read_checked(&bytes, &scratch, false, u64::MAX);
        }
        "txt" => {
            let text = std::fs::read_to_string(p).expect("a recipe is text");
            let (source, muts) =
                parse_recipe(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            replay_recipe(source, &muts, &scratch);
        }
        other => panic!("{}: no replay for .{other} files", p.display()),
    });
}
