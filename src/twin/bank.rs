//! The signature banks of the operating points the node meets: interpolated in an envelope
//! from the cache folder where one covers the point; else, for a window whose operation varies,
//! interpolated in the [`lattice`](super::lattice) cell around it, and for a steady window the
//! point's own bank. Cells and point banks are built once (in parallel, in the background or on
//! the caller's thread), kept in memory and in the disk cache, shared by every asset.

use std::collections::{HashMap, HashSet};
use std::path::PathBuf;
use std::sync::{Arc, Mutex, OnceLock};

use super::envelope::{gearbox_hash, EnvelopeBank, EnvelopeError, Measurement};
use super::lattice::{is_varying, Cell};
use super::predictor::{OperatingPointSi, SteadyPeriods};
use super::signatures::{build_bank, SignatureSetup};
use crate::diagnostics::signatures::{severity_grid, BankKey, SignatureBank, SignatureError};
use crate::model::Config;

/// A bank or why there is none; both are shared by every asset that asks for the same operating
/// point, hence the [`Arc`]s.
pub type BankResult = Result<Arc<SignatureBank>, Arc<BankError>>;

/// A lattice cell's envelope or why there is none (shared like [`BankResult`]).
pub type CellResult = Result<Arc<EnvelopeBank>, Arc<BankError>>;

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
    /// Building a lattice cell's envelope failed.
    #[error(transparent)]
    Cell(#[from] EnvelopeError),
}

/// Point banks and cells being built in the background at most at once (queued on one builder
/// at a time); a window asking for another point meanwhile is told the bank is pending.
pub const MAX_QUEUED_BUILDS: usize = 4;

/// What a window gets from [`BankCache::lookup`].
#[derive(Debug, Clone)]
pub enum BankAnswer {
    /// A bank for the window's operating point (an envelope's interpolation, or a point bank).
    Ready {
        /// The bank.
        bank: Arc<SignatureBank>,
        /// The speed it is for (rpm).
        pinion_rpm: f64,
    },
    /// Not covered yet: a build is queued or running in the background.
    Pending,
    /// The point's build failed (kept: it is not built again).
    Failed(Arc<BankError>),
}

/// The banks of a node: the envelopes found in the cache folder, and lattice cells and point
/// banks built on demand (in the background, or on the caller's thread when `background` is
/// off).
#[derive(Debug)]
pub struct BankCache {
    setup: SignatureSetup,
    dir: PathBuf,
    banks: Mutex<HashMap<String, Arc<OnceLock<BankResult>>>>,
    envelopes: Mutex<Option<Arc<Vec<EnvelopeBank>>>>,
    cells: Mutex<HashMap<Cell, Arc<OnceLock<CellResult>>>>,
    background: bool,
    building: Mutex<HashSet<String>>,
    /// Shared with the sibling caches: one background build at a time for the whole node.
    build_lock: Arc<Mutex<()>>,
    steady: SteadyPeriods,
    /// The caches of the node's other monitored channels ([`BankCache::for_channel`]).
    siblings: Mutex<HashMap<String, Arc<BankCache>>>,
}

impl BankCache {
    /// Banks measured as `setup` says, cached on disk in `dir`, built on the caller's thread.
    pub fn new(setup: SignatureSetup, dir: PathBuf) -> Self {
        Self {
            setup,
            dir,
            banks: Mutex::new(HashMap::new()),
            envelopes: Mutex::new(None),
            cells: Mutex::new(HashMap::new()),
            background: false,
            building: Mutex::new(HashSet::new()),
            build_lock: Arc::new(Mutex::new(())),
            steady: SteadyPeriods::default(),
            siblings: Mutex::new(HashMap::new()),
        }
    }

    /// The channel this cache's banks are measured on (the setup's first sensor channel).
    pub fn channel(&self) -> &str {
        self.setup
            .sensor
            .channels
            .first()
            .map_or("", String::as_str)
    }

    /// The banks of `setup`, which differs from this cache's only in its channel: this cache
    /// when the channel is its own, else a sibling cache (made on first use, then kept) in the
    /// same folder, building in the background as this one does and one build at a time with
    /// it. A multi-channel asset asks for each channel's cache from the primary's, so every
    /// asset of a node shares one cache per channel.
    pub fn for_channel(self: &Arc<Self>, setup: &SignatureSetup) -> Arc<BankCache> {
        let channel = setup.sensor.channels.first().cloned().unwrap_or_default();
        if channel == self.channel() {
            return Arc::clone(self);
        }
        let mut siblings = self
            .siblings
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        siblings
            .entry(channel)
            .or_insert_with(|| {
                let mut sibling = BankCache::new(setup.clone(), self.dir.clone());
                sibling.background = self.background;
                sibling.build_lock = Arc::clone(&self.build_lock);
                Arc::new(sibling)
            })
            .clone()
    }

    /// The healthy twin's steady periods by operating point, which the node's assets share as
    /// they share its banks ([`SteadyPeriods`]).
    pub fn steady_periods(&self) -> &SteadyPeriods {
        &self.steady
    }

    /// The same cache building missing point banks in the background, one at a time, never
    /// on the thread that asks.
    pub fn building_in_background(mut self) -> Self {
        self.background = true;
        self
    }

    /// The envelopes in the cache folder built for `base`'s gearbox with this cache's
    /// measurement (read once; unreadable files are logged and skipped), and those added since
    /// ([`BankCache::add_envelope`]).
    pub fn envelopes(&self, base: &Config) -> Arc<Vec<EnvelopeBank>> {
        let mut envelopes = self
            .envelopes
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        envelopes
            .get_or_insert_with(|| Arc::new(self.load_envelopes(base)))
            .clone()
    }

    /// Makes `envelope` (built for `base`'s gearbox, e.g. just now and stored) answer every
    /// later lookup, as if it had been in the cache folder at the start.
    pub fn add_envelope(&self, base: &Config, envelope: EnvelopeBank) {
        let mut envelopes = self
            .envelopes
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let list = envelopes.get_or_insert_with(|| Arc::new(self.load_envelopes(base)));
        let file = envelope.file_name();
        let mut grown: Vec<EnvelopeBank> = list
            .iter()
            .filter(|e| e.file_name() != file)
            .cloned()
            .collect();
        grown.push(envelope);
        *list = Arc::new(grown);
    }

    fn load_envelopes(&self, base: &Config) -> Vec<EnvelopeBank> {
        let found = EnvelopeBank::load_all(
            &self.dir,
            &gearbox_hash(base),
            &Measurement::of(&self.setup),
        );
        for e in &found {
            tracing::info!(
                speeds = ?(e.speeds_rpm.first(), e.speeds_rpm.last()),
                torques = ?(e.torques_nm.first(), e.torques_nm.last()),
                banks = e.points(),
                "signature envelope found"
            );
        }
        found
    }

    /// The bank for a window at `op` whose speed and torque spread by `spread` (rpm, N·m):
    /// interpolated from an envelope that covers the point; else, when the window's operation
    /// varies ([`is_varying`]), from the envelope of its [`Cell`]; else the point bank of
    /// `config` (the quantised point's healthy configuration). Cells and point banks come from
    /// memory or the disk cache, or are built (in the background when so configured,
    /// answering [`BankAnswer::Pending`] meanwhile).
    pub fn lookup(
        self: &Arc<Self>,
        config: &Config,
        op: OperatingPointSi,
        spread: (f64, f64),
    ) -> BankAnswer {
        if let Some(bank) = self
            .envelopes(config)
            .iter()
            .find_map(|e| e.bank_at(op, spread))
        {
            return interpolated(bank, op);
        }
        match Cell::containing(op) {
            Some(cell) if is_varying(op, spread) => self.lookup_cell(config, cell, op, spread),
            _ => self.lookup_point(config),
        }
    }

    fn lookup_cell(
        self: &Arc<Self>,
        config: &Config,
        cell: Cell,
        op: OperatingPointSi,
        spread: (f64, f64),
    ) -> BankAnswer {
        let answer = |r: &CellResult| match r {
            Ok(envelope) => envelope.bank_at(op, spread).map_or_else(
                // The cell holds the point, so its envelope covers it; were it not to, the
                // point's own bank answers.
                || self.lookup_point(config),
                |bank| interpolated(bank, op),
            ),
            Err(e) => BankAnswer::Failed(e.clone()),
        };
        let slot = self.cell_slot(cell);
        if let Some(r) = slot.get() {
            return answer(r);
        }
        if !self.background {
            return answer(&self.cell(config, cell));
        }
        let me = Arc::clone(self);
        let base = config.clone();
        self.queue_build(format!("cell-{cell:?}"), move || {
            // The result stays in the cell's slot, where the next window finds it.
            let _ = me.cell(&base, cell);
        });
        BankAnswer::Pending
    }

    fn lookup_point(self: &Arc<Self>, config: &Config) -> BankAnswer {
        let answer = |r: &BankResult| match r {
            Ok(bank) => BankAnswer::Ready {
                bank: bank.clone(),
                pinion_rpm: config.operating.pinion_rpm,
            },
            Err(e) => BankAnswer::Failed(e.clone()),
        };
        if !self.background {
            return answer(&self.bank(config));
        }
        if let Some(r) = self.slot(config).get() {
            return answer(r);
        }
        let me = Arc::clone(self);
        let point = config.clone();
        self.queue_build(config.hash_hex(), move || {
            // The result stays in the point's slot, where the next window finds it.
            let _ = me.bank(&point);
        });
        BankAnswer::Pending
    }

    /// Runs `build` on a background thread, one build at a time, unless a build of `key` is
    /// already queued or [`MAX_QUEUED_BUILDS`] are.
    fn queue_build(self: &Arc<Self>, key: String, build: impl FnOnce() + Send + 'static) {
        {
            let mut building = self
                .building
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            if building.contains(&key) || building.len() >= MAX_QUEUED_BUILDS {
                return;
            }
            building.insert(key.clone());
        }
        let me = Arc::clone(self);
        let done = key.clone();
        let spawned = std::thread::Builder::new()
            .name("bank-build".into())
            .spawn(move || {
                {
                    let _one_at_a_time = me
                        .build_lock
                        .lock()
                        .unwrap_or_else(std::sync::PoisonError::into_inner);
                    build();
                }
                me.building
                    .lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner)
                    .remove(&done);
            });
        if let Err(e) = spawned {
            tracing::error!("cannot start a background bank build: {e}");
            self.building
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .remove(&key);
        }
    }

    fn slot(&self, config: &Config) -> Arc<OnceLock<BankResult>> {
        // The map only ever gains empty slots, so a panic elsewhere cannot leave it
        // inconsistent: a poisoned lock is taken over.
        let mut banks = self
            .banks
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        banks.entry(config.hash_hex()).or_default().clone()
    }

    fn cell_slot(&self, cell: Cell) -> Arc<OnceLock<CellResult>> {
        // As in `slot`: the map only gains empty slots.
        let mut cells = self
            .cells
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        cells.entry(cell).or_default().clone()
    }

    /// The envelope of `cell` for `base`'s gearbox: from memory, from the disk cache, or built
    /// now and stored (a failure to store is logged; the cell is kept in memory).
    pub fn cell(&self, base: &Config, cell: Cell) -> CellResult {
        self.cell_slot(cell)
            .get_or_init(|| {
                let hash = gearbox_hash(base);
                let path = self.dir.join(cell.file_name(&hash));
                let measurement = Measurement::of(&self.setup);
                match EnvelopeBank::load_file(&path, &measurement) {
                    Ok(Some(found)) => return Ok(Arc::new(found)),
                    Ok(None) => {}
                    Err(why) => tracing::warn!(
                        "lattice cell {} unreadable, built again: {why}",
                        path.display()
                    ),
                }
                let (speeds, torques) = (cell.speeds_rpm(), cell.torques_nm());
                tracing::info!(
                    ?speeds,
                    ?torques,
                    "signature envelope of a lattice cell, for a varying operating point"
                );
                let built = EnvelopeBank::build(base, &self.setup, &cell.spec(), &|| {})
                    .map_err(|e| Arc::new(BankError::from(e)))?;
                if let Err(e) = built.store_as(&self.dir, &cell.file_name(&hash)) {
                    tracing::warn!("lattice cell kept in memory only: {e}");
                }
                Ok(Arc::new(built))
            })
            .clone()
    }

    /// How the banks are measured.
    pub fn setup(&self) -> &SignatureSetup {
        &self.setup
    }

    /// The bank of `config`'s operating point: from memory, from the disk cache, or built now
    /// (callers asking for the same point meanwhile wait for this one build). A failure is kept
    /// too: the point is not built again.
    pub fn bank(&self, config: &Config) -> BankResult {
        self.slot(config)
            .get_or_init(|| {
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

/// An envelope's interpolated bank as an answer.
fn interpolated(bank: SignatureBank, op: OperatingPointSi) -> BankAnswer {
    BankAnswer::Ready {
        bank: Arc::new(bank),
        pinion_rpm: op.pinion_rpm,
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

    /// Writes the bank into `dir` under its key's file name (atomically, with a temporary file of
    /// this writer's own: two nodes building the same bank at once leave one whole file).
    pub fn store(&self, dir: &std::path::Path) -> Result<std::path::PathBuf, BankCacheError> {
        let path = dir.join(self.key.file_name());
        let io = |source| BankCacheError::Io {
            path: path.display().to_string(),
            source,
        };
        let text = serde_json::to_string_pretty(self).map_err(|source| BankCacheError::Encode {
            path: path.display().to_string(),
            source,
        })?;
        super::retained::write_atomically(&path, text.as_bytes()).map_err(io)?;
        Ok(path)
    }
}

/// The disk cache of envelopes: one JSON file per envelope, beside the point banks.
impl EnvelopeBank {
    /// Writes the envelope into `dir` (atomically: temp file, fsync, rename).
    pub fn store(&self, dir: &std::path::Path) -> Result<std::path::PathBuf, BankCacheError> {
        self.store_as(dir, &self.file_name())
    }

    /// Writes the envelope into `dir` as `name` (atomically, as [`EnvelopeBank::store`]).
    pub fn store_as(
        &self,
        dir: &std::path::Path,
        name: &str,
    ) -> Result<std::path::PathBuf, BankCacheError> {
        let path = dir.join(name);
        let io = |source| BankCacheError::Io {
            path: path.display().to_string(),
            source,
        };
        let text = serde_json::to_string(self).map_err(|source| BankCacheError::Encode {
            path: path.display().to_string(),
            source,
        })?;
        super::retained::write_atomically(&path, text.as_bytes()).map_err(io)?;
        Ok(path)
    }

    /// Every envelope in `dir` for the gearbox `hash` measured as `measurement`; a file that
    /// cannot be read or parsed is logged and skipped (the node then builds point banks).
    pub fn load_all(dir: &std::path::Path, hash: &str, measurement: &Measurement) -> Vec<Self> {
        let prefix = format!("envelope-{hash}-");
        let Ok(entries) = std::fs::read_dir(dir) else {
            return Vec::new();
        };
        let mut found: Vec<Self> = entries
            .flatten()
            .filter(|e| {
                let name = e.file_name().to_string_lossy().into_owned();
                name.starts_with(&prefix) && name.ends_with(".json")
            })
            .filter_map(|e| {
                let path = e.path();
                EnvelopeBank::load_file(&path, measurement).unwrap_or_else(|why| {
                    tracing::warn!("signature envelope {} skipped: {why}", path.display());
                    None
                })
            })
            .collect();
        found.sort_by_key(EnvelopeBank::file_name);
        found
    }

    /// The envelope in `path` if it is of this version and measured as `measurement`
    /// (`None` for another version or measurement, or no file); why it cannot be read.
    pub fn load_file(
        path: &std::path::Path,
        measurement: &Measurement,
    ) -> Result<Option<Self>, String> {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(e.to_string()),
        };
        let env = serde_json::from_str::<Self>(&text).map_err(|e| e.to_string())?;
        Ok((env.version == Self::VERSION && env.measurement == *measurement).then_some(env))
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
    let key = BankKey::new(config, &severity_grid(&setup.severities))
        .measured_as(setup.measurement_hash());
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

    /// Outside every envelope a steady window gets its point's bank, a varying one the
    /// envelope of its lattice cell (interpolated at the window's point, stored in the cache
    /// folder), which a node started later finds among the envelopes, and a cache opened
    /// earlier answers from once it is added.
    #[test]
    fn a_varying_window_outside_the_envelopes_gets_its_lattice_cell() {
        let dir = std::env::temp_dir().join(format!("geartwin-cell-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let setup = SignatureSetup {
            duration_s: 1.0,
            severities: vec![0.4, 0.8],
            noise_seeds: vec![1, 2],
            ..SignatureSetup::default()
        };
        let base = Config::paper();
        let op = OperatingPointSi {
            pinion_rpm: 1003.4,
            pinion_torque_nm: 6012.0,
        };
        // As an asset asks: the quantised point's configuration.
        let point = super::super::predictor::config_at(&base, super::super::asset::quantize(op));
        assert_ne!(point.operating.pinion_rpm, op.pinion_rpm);
        let cache = Arc::new(BankCache::new(setup.clone(), dir.clone()));
        let early = Arc::new(BankCache::new(setup.clone(), dir.clone()));
        assert!(early.envelopes(&base).is_empty());
        let BankAnswer::Ready { pinion_rpm, .. } = cache.lookup(&point, op, (0.0, 0.0)) else {
            panic!("a steady window gets its point bank");
        };
        assert_eq!(pinion_rpm, point.operating.pinion_rpm);
        let cell = Cell::containing(op).expect("in the lattice");
        let file = dir.join(cell.file_name(&gearbox_hash(&base)));
        assert!(!file.exists(), "no cell for a steady window");

        let spread = (5.0, 60.0);
        let BankAnswer::Ready { bank, pinion_rpm } = cache.lookup(&point, op, spread) else {
            panic!("a varying window gets its cell");
        };
        assert_eq!(pinion_rpm, op.pinion_rpm);
        assert_eq!(bank.key.pinion_rpm, op.pinion_rpm);
        assert_eq!(bank.key.pinion_torque_nm, op.pinion_torque_nm);
        assert!(file.exists(), "the cell is stored");
        let envelope = cache.cell(&base, cell).expect("built");
        assert_eq!(envelope.points(), 4);
        assert_eq!(
            (envelope.speeds_rpm[0], envelope.speeds_rpm[1]),
            cell.speeds_rpm()
        );
        assert_eq!(
            envelope.bank_at(op, spread).expect("inside").healthy,
            bank.healthy
        );

        // A cache that read the folder before the cell was stored is given it.
        early.add_envelope(&base, (*envelope).clone());
        let BankAnswer::Ready { pinion_rpm, .. } = early.lookup(&point, op, (0.0, 0.0)) else {
            panic!("the added envelope answers");
        };
        assert_eq!(
            pinion_rpm, op.pinion_rpm,
            "interpolated, not the point bank"
        );

        let later = Arc::new(BankCache::new(setup, dir.clone()));
        assert_eq!(later.envelopes(&base).len(), 1, "the cell is an envelope");
        let BankAnswer::Ready { bank: again, .. } = later.lookup(&point, op, spread) else {
            panic!("the stored cell answers");
        };
        assert_eq!(again.healthy, bank.healthy);
        let _ = std::fs::remove_dir_all(&dir);
    }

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
