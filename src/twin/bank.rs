//! The signature banks of the operating points the node meets: built once per point by the
//! model (in parallel, on the caller's thread), kept in memory and in the disk cache, shared by
//! every asset at that point.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, OnceLock};

use super::signatures::{build_bank, SignatureSetup};
use crate::diagnostics::signatures::{severity_grid, BankKey, SignatureBank, SignatureError};
use crate::model::Config;

/// A bank or why there is none; both are shared by every asset that asks for the same operating
/// point, hence the [`Arc`]s.
pub type BankResult = Result<Arc<SignatureBank>, Arc<BankError>>;

/// Why there is no signature bank for an operating point.
#[derive(Debug, thiserror::Error)]
pub enum BankError {
    /// The cached bank could not be read, or the new bank could not be stored.
    #[error(transparent)]
    Cache(#[from] BankCacheError),
    /// Building the bank failed: one of its simulated runs (named, with the run's error as the
    /// source).
    #[error(transparent)]
    Build(#[from] SignatureError),
}

/// The banks of a node.
#[derive(Debug)]
pub struct BankCache {
    setup: SignatureSetup,
    dir: PathBuf,
    banks: Mutex<HashMap<String, Arc<OnceLock<BankResult>>>>,
}

impl BankCache {
    /// Banks measured as `setup` says, cached on disk in `dir`.
    pub fn new(setup: SignatureSetup, dir: PathBuf) -> Self {
        Self {
            setup,
            dir,
            banks: Mutex::new(HashMap::new()),
        }
    }

    /// How the banks are measured.
    pub fn setup(&self) -> &SignatureSetup {
        &self.setup
    }

    /// The bank of `config`'s operating point: from memory, from the disk cache, or built now
    /// (callers asking for the same point meanwhile wait for this one build). A failure is kept
    /// too: the point is not built again.
    pub fn bank(&self, config: &Config) -> BankResult {
        let slot = {
            // The map only ever gains empty slots, so a panic elsewhere cannot leave it
            // inconsistent: a poisoned lock is taken over.
            let mut banks = self
                .banks
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            banks.entry(config.hash_hex()).or_default().clone()
        };
        slot.get_or_init(|| {
            tracing::info!(
                pinion_rpm = config.operating.pinion_rpm,
                pinion_torque_nm = config.load.pinion_torque_nm,
                "signature bank for a new operating point"
            );
            cached_bank(config, &self.setup, &self.dir, &|| {})
                .map(|(bank, _)| Arc::new(bank))
                .map_err(Arc::new)
        })
        .clone()
    }
}

/// Reading or writing a cached bank failed.
#[derive(Debug, thiserror::Error)]
pub enum BankCacheError {
    /// The file system refused: reading the file (other than its absence), creating the folder,
    /// writing the temporary file or renaming it.
    #[error("signature cache {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// The cached file is not JSON of a bank of this version.
    #[error(
        "signature cache {path} is not a version-{} bank: {source}",
        SignatureBank::VERSION
    )]
    Format {
        /// The file.
        path: String,
        /// What the parser said.
        source: serde_json::Error,
    },
    /// The bank could not be encoded as JSON for storing.
    #[error("signature cache {path}: cannot encode the bank: {source}")]
    Encode {
        /// The file it was to be stored in.
        path: String,
        /// What the encoder said.
        source: serde_json::Error,
    },
}

/// The disk cache of banks: one JSON file per [`BankKey`], in the folder the twin names.
impl SignatureBank {
    /// The cached bank for `key` in `dir`, if one exists with exactly that key.
    pub fn load_cached(
        dir: &std::path::Path,
        key: &BankKey,
    ) -> Result<Option<SignatureBank>, BankCacheError> {
        let path = dir.join(key.file_name());
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => {
                return Err(BankCacheError::Io {
                    path: path.display().to_string(),
                    source,
                })
            }
        };
        let bank: SignatureBank =
            serde_json::from_str(&text).map_err(|source| BankCacheError::Format {
                path: path.display().to_string(),
                source,
            })?;
        Ok((bank.version == Self::VERSION && bank.key == *key).then_some(bank))
    }

    /// Writes the bank into `dir` under its key's file name (atomically: temp file, then rename).
    pub fn store(&self, dir: &std::path::Path) -> Result<std::path::PathBuf, BankCacheError> {
        let path = dir.join(self.key.file_name());
        let io = |source| BankCacheError::Io {
            path: path.display().to_string(),
            source,
        };
        std::fs::create_dir_all(dir).map_err(io)?;
        let tmp = path.with_extension("json.tmp");
        let text = serde_json::to_string_pretty(self).map_err(|source| BankCacheError::Encode {
            path: path.display().to_string(),
            source,
        })?;
        std::fs::write(&tmp, text).map_err(io)?;
        std::fs::rename(&tmp, &path).map_err(io)?;
        Ok(path)
    }
}

/// The bank for `config` from `cache_dir` if one with the same key is there, else built and
/// stored. Returns the bank and whether it came from the cache.
pub fn cached_bank(
    config: &Config,
    setup: &SignatureSetup,
    cache_dir: &std::path::Path,
    progress: &(dyn Fn() + Sync),
) -> Result<(SignatureBank, bool), BankError> {
    let key = BankKey::new(config, &severity_grid(&setup.severities));
    if let Some(bank) = SignatureBank::load_cached(cache_dir, &key)? {
        return Ok((bank, true));
    }
    let bank = build_bank(config, setup, progress)?;
    bank.store(cache_dir)?;
    Ok((bank, false))
}

/// The default signature cache: `$GEARTWIN_CACHE`, else `$XDG_CACHE_HOME/geartwin/signatures`,
/// else `$HOME/.cache/geartwin/signatures`, else `.geartwin-cache` in the working folder.
pub fn default_cache_dir() -> std::path::PathBuf {
    use std::path::PathBuf;
    if let Some(dir) = std::env::var_os("GEARTWIN_CACHE") {
        return PathBuf::from(dir);
    }
    if let Some(dir) = std::env::var_os("XDG_CACHE_HOME") {
        return PathBuf::from(dir).join("geartwin/signatures");
    }
    if let Some(home) = std::env::var_os("HOME") {
        return PathBuf::from(home).join(".cache/geartwin/signatures");
    }
    PathBuf::from(".geartwin-cache")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cache_returns_the_bank_only_for_its_key() {
        let dir = std::env::temp_dir().join(format!("geartwin-bank-{}", std::process::id()));
        let bank = crate::diagnostics::signatures::tests::bank();
        bank.store(&dir).unwrap();
        let back = SignatureBank::load_cached(&dir, &bank.key)
            .unwrap()
            .unwrap();
        assert_eq!(back.healthy, bank.healthy);
        let other = BankKey::new(
            &Config::paper()
                .with_override("load.pinion_torque_nm=500")
                .unwrap(),
            &bank.key.severities,
        );
        assert!(SignatureBank::load_cached(&dir, &other).unwrap().is_none());
        std::fs::write(dir.join(bank.key.file_name()), "{").unwrap();
        assert!(matches!(
            SignatureBank::load_cached(&dir, &bank.key),
            Err(BankCacheError::Format { .. })
        ));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
