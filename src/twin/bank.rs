//! The signature banks of the operating points the node meets: built once per point by the
//! model (in parallel, on the caller's thread), kept in memory and in the disk cache, shared by
//! every asset at that point.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, OnceLock};

use crate::diagnostics::model_signatures::{cached_bank, SignatureSetup};
use crate::diagnostics::signatures::SignatureBank;
use crate::model::Config;

/// A bank or why there is none.
pub type BankResult = Result<Arc<SignatureBank>, String>;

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
    /// (callers asking for the same point meanwhile wait for this one build).
    pub fn bank(&self, config: &Config) -> BankResult {
        let slot = {
            let mut banks = self
                .banks
                .lock()
                .map_err(|_| "bank cache lock poisoned".to_string())?;
            banks.entry(config.hash_hex()).or_default().clone()
        };
        slot.get_or_init(|| {
            tracing::info!(
                pinion_rpm = config.operating.pinion_rpm,
                pinion_torque_nm = config.load.pinion_torque_nm,
                "signature bank for a new operating point"
            );
            cached_bank(config, &self.setup, &self.dir, &|| {}).map(|(bank, _)| Arc::new(bank))
        })
        .clone()
    }
}
