//! An asset's retained state (issue 12): what a restart or a handover to another node must not
//! forget. It is the alarm state of every alarm ([`crate::alarm::AlarmSnapshot`]: own state, shelve with its
//! expiry, the level detector's window), the latest diagnosis in brief, the window count and the
//! ownership (node and epoch).
//!
//! The owner publishes it on `<prefix>/<asset>/state` at every change; every node keeps the
//! newest it has heard of every asset, in memory and, with `--state-dir`, on disk
//! ([`StateDir`]), so the node that takes an asset over (after a death or a join) continues
//! from it, and a restart of every node reads it back. Nothing else is learned by a pipeline at
//! run time: signature banks are rebuilt from the disk cache, the twin's steady periods from
//! the model.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

pub use crate::stream::messages::{AssetState, STATE_VERSION};

/// A state file that could not be used.
#[derive(Debug, thiserror::Error)]
pub enum StateError {
    /// The folder or a file could not be read or written.
    #[error("state {path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// What the system said.
        source: std::io::Error,
    },
    /// A file is not a readable state (damaged, truncated, or of another version).
    #[error("state file {path} is damaged ({reason}); set aside as {set_aside}")]
    Damaged {
        /// The file.
        path: String,
        /// What was wrong.
        reason: String,
        /// Where it was moved, so it is kept for inspection and not read again.
        set_aside: String,
    },
}

/// The folder of retained states: `<dir>/<asset>.state.json`, one per asset.
#[derive(Debug, Clone)]
pub struct StateDir {
    dir: PathBuf,
}

/// Makes the temporary files of concurrent writers (threads or processes) distinct.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes `bytes` to `path` atomically: a temporary file of its own in the same folder, fsync,
/// rename over `path`, fsync of the folder. A reader sees the old file or the new one, never
/// a mix, and two writers of the same path at once leave one of the two whole files.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(
        ".{name}.{}.{}.tmp",
        std::process::id(),
        TEMP_COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let result = (|| {
        let mut file = std::fs::File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)?;
        // The rename is durable once the folder is.
        std::fs::File::open(dir)?.sync_all()
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

impl StateDir {
    /// The folder `dir`, created if missing.
    pub fn open(dir: &Path) -> Result<Self, StateError> {
        std::fs::create_dir_all(dir).map_err(|source| StateError::Io {
            path: dir.display().to_string(),
            source,
        })?;
        Ok(Self {
            dir: dir.to_path_buf(),
        })
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// The file of `asset`.
    pub fn file_of(&self, asset: &str) -> PathBuf {
        self.dir.join(format!("{asset}.state.json"))
    }

    /// Writes `state` atomically ([`write_atomically`]).
    pub fn store(&self, state: &AssetState) -> Result<PathBuf, StateError> {
        let path = self.file_of(&state.asset);
        let io = |source| StateError::Io {
            path: path.display().to_string(),
            source,
        };
        let text = serde_json::to_vec_pretty(state).map_err(|e| io(std::io::Error::other(e)))?;
        write_atomically(&path, &text).map_err(io)?;
        Ok(path)
    }

    /// Every state in the folder, and the problems: a damaged file is moved aside (renamed
    /// `<file>.damaged-<ns>`) and reported, never read again and never a crash.
    pub fn load_all(&self) -> (Vec<AssetState>, Vec<StateError>) {
        let mut states = Vec::new();
        let mut problems = Vec::new();
        let entries = match std::fs::read_dir(&self.dir) {
            Ok(e) => e,
            Err(source) => {
                problems.push(StateError::Io {
                    path: self.dir.display().to_string(),
                    source,
                });
                return (states, problems);
            }
        };
        let mut paths: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.ends_with(".state.json") && !n.starts_with('.'))
            })
            .collect();
        paths.sort();
        for path in paths {
            match read_state(&path) {
                Ok(s) => states.push(s),
                Err(reason) => problems.push(set_aside(&path, reason)),
            }
        }
        (states, problems)
    }
}

fn read_state(path: &Path) -> Result<AssetState, String> {
    let text = std::fs::read(path).map_err(|e| e.to_string())?;
    let state: AssetState = serde_json::from_slice(&text).map_err(|e| e.to_string())?;
    if state.version != STATE_VERSION {
        return Err(format!(
            "version {} (this build reads {STATE_VERSION})",
            state.version
        ));
    }
    let expected = format!("{}.state.json", state.asset);
    if path.file_name().and_then(|n| n.to_str()) != Some(expected.as_str()) {
        return Err(format!("it holds asset `{}`", state.asset));
    }
    for alarm in &state.alarms {
        alarm.check().map_err(|e| e.to_string())?;
    }
    Ok(state)
}

fn set_aside(path: &Path, reason: String) -> StateError {
    let stamp = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let aside = PathBuf::from(format!("{}.damaged-{stamp}", path.display()));
    let set_aside = match std::fs::rename(path, &aside) {
        Ok(()) => aside.display().to_string(),
        Err(e) => format!("(not moved: {e})"),
    };
    StateError::Damaged {
        path: path.display().to_string(),
        reason,
        set_aside,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::alarm::{AlarmSnapshot, AlarmState, Level, Location, ShelveSnapshot};

    fn temp(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("geartwin-state-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    fn state(asset: &str, epoch: u64) -> AssetState {
        AssetState {
            version: STATE_VERSION,
            asset: asset.into(),
            node: "n1".into(),
            epoch,
            revision: epoch * 10,
            saved_ns: 5,
            released: false,
            window_index: 7,
            latest: None,
            alarms: vec![AlarmSnapshot {
                location: Location::Pinion,
                level: Level::Alert,
                own: AlarmState::Unacknowledged,
                shelve: Some(ShelveSnapshot {
                    one_shot: false,
                    until_ns: 99,
                }),
                suppressed: false,
                out_of_service: false,
                severity: 0.4,
                active: true,
                window: vec![true, false, true],
                clear_since_ns: None,
            }],
            commission: None,
            prognosis: None,
            damage: Default::default(),
        }
    }

    #[test]
    fn states_round_trip_and_damaged_files_are_set_aside_and_reported() {
        let dir = temp("roundtrip");
        let sd = StateDir::open(&dir).expect("open");
        sd.store(&state("wt01", 3)).expect("store");
        sd.store(&state("wt02", 1)).expect("store");
        std::fs::write(sd.file_of("wt03"), b"{\"version\": 1, \"asset\": \"wt0").expect("write");
        let mut other = state("wt04", 1);
        other.version = 99;
        std::fs::write(
            sd.file_of("wt04"),
            serde_json::to_vec(&other).expect("json"),
        )
        .expect("write");
        let (states, problems) = sd.load_all();
        assert_eq!(states, vec![state("wt01", 3), state("wt02", 1)]);
        assert_eq!(problems.len(), 2, "{problems:?}");
        let text = problems
            .iter()
            .map(|p| p.to_string())
            .collect::<Vec<_>>()
            .join("\n");
        assert!(
            text.contains("wt03.state.json") && text.contains("EOF"),
            "{text}"
        );
        assert!(text.contains("version 99"), "{text}");
        // Set aside, so a second start reads the good ones and reports nothing.
        let (again, none) = sd.load_all();
        assert_eq!(again.len(), 2);
        assert!(none.is_empty(), "{none:?}");
        let aside = std::fs::read_dir(&dir)
            .expect("dir")
            .filter(|e| {
                e.as_ref()
                    .is_ok_and(|e| e.file_name().to_string_lossy().contains(".damaged-"))
            })
            .count();
        assert_eq!(aside, 2);
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Eight writers of one file at once, each many times: every read in between and the end
    /// find one writer's whole file, never a mix or a torn one, and no temporary file is left.
    #[test]
    fn concurrent_writers_of_one_file_never_tear_it() {
        let dir = temp("concurrent");
        let path = dir.join("bank.json");
        std::thread::scope(|s| {
            for w in 0..8u8 {
                let path = &path;
                s.spawn(move || {
                    let body = vec![b'a' + w; 200_000];
                    for _ in 0..20 {
                        write_atomically(path, &body).expect("write");
                    }
                });
            }
            s.spawn(|| {
                for _ in 0..200 {
                    if let Ok(b) = std::fs::read(&path) {
                        assert_eq!(b.len(), 200_000);
                        assert!(b.iter().all(|&c| c == b[0]), "torn file");
                    }
                }
            });
        });
        let b = std::fs::read(&path).expect("read");
        assert!(b.len() == 200_000 && b.iter().all(|&c| c == b[0]));
        let left = std::fs::read_dir(&dir).expect("dir").count();
        assert_eq!(left, 1, "temporary files left");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn newer_means_more_changes_then_a_later_time_whatever_the_epoch() {
        let a = state("x", 2);
        let mut b = state("x", 2);
        b.saved_ns = 6;
        assert!(b.is_newer_than(&a) && !a.is_newer_than(&b));
        assert!(state("x", 3).is_newer_than(&b));
        // An old copy taken over at a higher epoch is still old.
        let mut stale = state("x", 9);
        stale.revision = 3;
        assert!(a.is_newer_than(&stale));
    }
}
