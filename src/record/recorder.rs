//! The node's recorder: a background thread that writes every message it is handed to MCAP, so
//! the node never waits on the disk.
//!
//! - Handles ([`RecordHandle`]) queue messages on a bounded channel and never block: when the
//!   queue is full the message is counted as dropped.
//! - Every file starts with a `geartwin` metadata record (the configured metadata, the software
//!   version, the recording's start time, the file's number and opening time).
//! - Flush: a message waits at most `flush_interval` before its chunk ends and the bytes go to the
//!   operating system, so a killed process loses at most that interval; the file up to the last
//!   flush reads back with streaming readers.
//! - Rotation by size (checked at each chunk end) or by time; each rotated file is finished with
//!   its summary and index.
//! - Write errors (disk full, I/O): reported once (`tracing::warn` and [`RecorderStats::error`]);
//!   the broken file is abandoned as it is on disk (readable up to its last flush; removed if it
//!   holds no flushed message); what was written since its last flush and everything that
//!   arrives while recording is impossible is counted as dropped; every `retry_interval` the
//!   recorder opens the next rotation file, and recording resumes there once that works; the
//!   error is cleared when a message has been flushed to the new file.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime};

use serde::Serialize;

use super::error::RecordError;
use super::mcap_file::{McapRecorder, DEFAULT_CHUNK_BYTES};
use super::naming::utc_rfc3339;
pub use super::naming::RecordTarget;
use crate::stream::messages::RecorderStatus;
use crate::stream::schemas::SchemaDef;

/// The name of the metadata record at the start of every file.
pub const METADATA_NAME: &str = "geartwin";

/// Keys of the `geartwin` metadata record. The caller provides [`CONFIG`](metadata_keys::CONFIG),
/// [`CONFIG_HASH`](metadata_keys::CONFIG_HASH) and [`NODE`](metadata_keys::NODE) in [`RecorderConfig::metadata`]; the recorder adds the others (the first two only if
/// the caller did not).
pub mod metadata_keys {
    /// The software version (`CARGO_PKG_VERSION` unless given).
    pub const SOFTWARE_VERSION: &str = "software_version";
    /// The node's configuration as JSON.
    pub const CONFIG: &str = "config";
    /// The hash of that configuration.
    pub const CONFIG_HASH: &str = "config_hash";
    /// The node's name.
    pub const NODE: &str = "node";
    /// When the recording (the node) started, RFC 3339 UTC (the recorder's start unless given).
    pub const STARTED_AT: &str = "started_at";
    /// The file's number in the recording, from 0.
    pub const FILE_INDEX: &str = "file_index";
    /// When the file was opened, RFC 3339 UTC.
    pub const FILE_OPENED_AT: &str = "file_opened_at";
}

/// How the recorder writes.
#[derive(Debug, Clone, PartialEq)]
pub struct RecorderConfig {
    /// Where the files go.
    pub target: RecordTarget,
    /// The longest a written message waits for its flush (default 1 s).
    pub flush_interval: Duration,
    /// Start a new file once this many bytes are on disk (checked at each chunk end).
    pub rotate_bytes: Option<u64>,
    /// Start a new file after this long.
    pub rotate_interval: Option<Duration>,
    /// How often to try a new file while recording is impossible (default 2 s).
    pub retry_interval: Duration,
    /// The `geartwin` metadata record's entries (see [`metadata_keys`]).
    pub metadata: BTreeMap<String, String>,
    /// Messages the queue holds before handles drop them (default 4096).
    pub queue_capacity: usize,
}

impl RecorderConfig {
    /// The defaults for `target`: flush every second, no rotation, retry every 2 s, a queue of
    /// 4096 messages, no caller metadata.
    pub fn new(target: RecordTarget) -> Self {
        RecorderConfig {
            target,
            flush_interval: Duration::from_secs(1),
            rotate_bytes: None,
            rotate_interval: None,
            retry_interval: Duration::from_secs(2),
            metadata: BTreeMap::new(),
            queue_capacity: 4096,
        }
    }

    fn check(&self) -> Result<(), RecordError> {
        if self.queue_capacity == 0 {
            return Err(RecordError::Config(
                "queue_capacity must be at least 1".into(),
            ));
        }
        if self.rotate_bytes == Some(0) {
            return Err(RecordError::Config("rotate_bytes must be positive".into()));
        }
        if self.rotate_interval == Some(Duration::ZERO) {
            return Err(RecordError::Config(
                "rotate_interval must be positive".into(),
            ));
        }
        if self.retry_interval.is_zero() {
            return Err(RecordError::Config(
                "retry_interval must be positive".into(),
            ));
        }
        Ok(())
    }

    /// Chunks end at this many message bytes: small enough that a size-rotated file overshoots
    /// `rotate_bytes` by at most about half.
    fn chunk_bytes(&self) -> u64 {
        match self.rotate_bytes {
            Some(r) => (r / 2).clamp(1024, DEFAULT_CHUNK_BYTES),
            None => DEFAULT_CHUNK_BYTES,
        }
    }
}

/// One message to record.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordMessage {
    /// MCAP topic (the Zenoh key, e.g. `geartwin/wt07-hss/diagnosis`).
    pub topic: String,
    /// The payload's schema (its `encoding` says how the payload is written to MCAP).
    pub schema: SchemaDef,
    /// The payload: JSON, or protobuf for a frame of [`crate::stream::schemas::VIBRATION_FRAME_PROTOBUF`].
    pub payload: Vec<u8>,
    /// When the node received or produced it (ns).
    pub log_time_ns: u64,
    /// When its source published it (ns).
    pub publish_time_ns: u64,
}

impl RecordMessage {
    /// `value` as JSON on `topic`, logged and published at `time_ns`.
    pub fn json(
        topic: impl Into<String>,
        schema: SchemaDef,
        value: &impl Serialize,
        time_ns: u64,
    ) -> Result<Self, RecordError> {
        Ok(RecordMessage {
            topic: topic.into(),
            schema,
            payload: serde_json::to_vec(value).map_err(|e| RecordError::Encode(e.to_string()))?,
            log_time_ns: time_ns,
            publish_time_ns: time_ns,
        })
    }
}

/// What the recorder has done so far.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct RecorderStats {
    /// The file being written (or the last one, while recording is impossible).
    pub file: PathBuf,
    /// Every file of the recording that holds data, in order.
    pub files: Vec<PathBuf>,
    /// Messages written (those lost with a failed chunk are taken off again).
    pub written: u64,
    /// Messages lost: queue full, recording impossible, or lost with a failed chunk.
    pub dropped: u64,
    /// Messages written per topic.
    pub per_topic: BTreeMap<String, u64>,
    /// The current write error, while it lasts: from the failed write until a message has been
    /// flushed to a new file.
    pub error: Option<String>,
}

impl RecorderStats {
    /// The recorder part of a `NodeStatus`.
    pub fn status(&self) -> RecorderStatus {
        RecorderStatus {
            file: self.file.display().to_string(),
            written: self.written,
            dropped: self.dropped,
            error: self.error.clone(),
        }
    }
}

enum Command {
    Message(RecordMessage),
    Flush(mpsc::Sender<Result<(), String>>),
    Finish,
}

struct Shared {
    stats: Mutex<RecorderStats>,
    /// Dropped by handles (queue full or recorder gone).
    queue_dropped: AtomicU64,
    /// Messages handles put on the queue.
    queued: AtomicU64,
    /// Messages the thread took off the queue.
    taken: AtomicU64,
    /// The thread has ended and dropped the queue: what is still queued is lost.
    closed: AtomicBool,
}

impl Shared {
    fn stats(&self) -> MutexGuard<'_, RecorderStats> {
        // The stats stay meaningful even if a thread panicked holding the lock.
        self.stats.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Drops the thread does not see: refused by the queue, and left in it at the end.
    fn uncounted_drops(&self) -> u64 {
        let left = if self.closed.load(Ordering::Acquire) {
            self.queued
                .load(Ordering::Acquire)
                .saturating_sub(self.taken.load(Ordering::Acquire))
        } else {
            0
        };
        self.queue_dropped.load(Ordering::Relaxed) + left
    }
}

/// A cheap, cloneable handle that queues messages for the recorder from any thread.
#[derive(Clone)]
pub struct RecordHandle {
    tx: SyncSender<Command>,
    shared: Arc<Shared>,
}

impl RecordHandle {
    /// Queues `message`; never blocks. Returns `false` (and counts the message as dropped) when
    /// the queue is full or the recorder has finished.
    pub fn record(&self, message: RecordMessage) -> bool {
        match self.tx.try_send(Command::Message(message)) {
            Ok(()) => {
                self.shared.queued.fetch_add(1, Ordering::AcqRel);
                true
            }
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                self.shared.queue_dropped.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// The recorder's counters now.
    pub fn stats(&self) -> RecorderStats {
        let mut stats = self.shared.stats().clone();
        stats.dropped += self.shared.uncounted_drops();
        stats
    }
}

impl std::fmt::Debug for RecordHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RecordHandle").finish_non_exhaustive()
    }
}

/// The recorder: owns the background thread. Dropping it finishes the recording like
/// [`Recorder::finish`], ignoring errors.
pub struct Recorder {
    handle: RecordHandle,
    thread: Option<JoinHandle<Result<(), RecordError>>>,
}

impl Recorder {
    /// Opens the first file (creating a `Dir` target's folder) and starts the thread. Fails if
    /// the configuration cannot work or the first file cannot be written.
    pub fn start(config: RecorderConfig) -> Result<Recorder, RecordError> {
        config.check()?;
        if let RecordTarget::Dir(dir) = &config.target {
            std::fs::create_dir_all(dir).map_err(|e| RecordError::io(dir, e))?;
        }
        let (tx, rx) = mpsc::sync_channel(config.queue_capacity);
        let shared = Arc::new(Shared {
            stats: Mutex::new(RecorderStats::default()),
            queue_dropped: AtomicU64::new(0),
            queued: AtomicU64::new(0),
            taken: AtomicU64::new(0),
            closed: AtomicBool::new(false),
        });
        let mut worker = Worker::new(config, Arc::clone(&shared));
        let first = worker.open_next()?;
        worker.opened(first);
        let thread = std::thread::Builder::new()
            .name("geartwin-recorder".into())
            .spawn(move || worker.run(rx))
            .map_err(|e| RecordError::Thread(format!("cannot start: {e}")))?;
        Ok(Recorder {
            handle: RecordHandle { tx, shared },
            thread: Some(thread),
        })
    }

    /// A handle for queuing messages from other threads.
    pub fn handle(&self) -> RecordHandle {
        self.handle.clone()
    }

    /// The counters now.
    pub fn stats(&self) -> RecorderStats {
        self.handle.stats()
    }

    /// Writes out everything queued before this call and flushes the file; waits for it. Fails
    /// while recording is impossible, with the current error.
    pub fn flush(&self) -> Result<(), RecordError> {
        let (reply, done) = mpsc::channel();
        self.handle
            .tx
            .send(Command::Flush(reply))
            .map_err(|_| RecordError::Thread("the recorder has stopped".into()))?;
        match done.recv() {
            Ok(Ok(())) => Ok(()),
            Ok(Err(error)) => Err(RecordError::Incomplete {
                error,
                dropped: self.stats().dropped,
            }),
            Err(_) => Err(RecordError::Thread("the recorder has stopped".into())),
        }
    }

    /// Writes everything queued, finishes the file (summary and index) and stops the thread.
    /// Fails if the last file could not be finished or recording was impossible at the end; the
    /// counters stay readable through any [`RecordHandle`].
    pub fn finish(mut self) -> Result<RecorderStats, RecordError> {
        self.stop()?;
        Ok(self.handle.stats())
    }

    fn stop(&mut self) -> Result<(), RecordError> {
        let Some(thread) = self.thread.take() else {
            return Ok(());
        };
        // A send error means the thread is gone already; join says why.
        let _ = self.handle.tx.send(Command::Finish);
        match thread.join() {
            Ok(result) => result,
            Err(_) => Err(RecordError::Thread("the recorder thread panicked".into())),
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        let _ = self.stop();
    }
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("stats", &self.stats())
            .finish_non_exhaustive()
    }
}

/// The file being written.
struct OpenFile {
    rec: McapRecorder,
    index: u32,
    opened: Instant,
}

enum State {
    Open(Box<OpenFile>),
    /// Recording is impossible; try a new file at `retry_at`.
    Broken {
        retry_at: Instant,
    },
    Closed,
}

/// The thread's side.
struct Worker {
    config: RecorderConfig,
    shared: Arc<Shared>,
    state: State,
    next_index: u32,
    started_at: SystemTime,
    /// Messages per topic written since the last flush: lost if the file breaks now.
    pending: BTreeMap<String, u64>,
    /// When the oldest unflushed message was written.
    first_unflushed: Option<Instant>,
}

impl Worker {
    fn new(config: RecorderConfig, shared: Arc<Shared>) -> Self {
        Worker {
            config,
            shared,
            state: State::Closed,
            next_index: 0,
            started_at: SystemTime::now(),
            pending: BTreeMap::new(),
            first_unflushed: None,
        }
    }

    fn metadata(&self, index: u32, opened_at: SystemTime) -> BTreeMap<String, String> {
        use metadata_keys::*;
        let mut m = self.config.metadata.clone();
        m.entry(SOFTWARE_VERSION.into())
            .or_insert_with(|| env!("CARGO_PKG_VERSION").into());
        m.entry(STARTED_AT.into())
            .or_insert_with(|| utc_rfc3339(self.started_at));
        m.insert(FILE_INDEX.into(), index.to_string());
        m.insert(FILE_OPENED_AT.into(), utc_rfc3339(opened_at));
        m
    }

    /// Creates file number `next_index` (or the next free name of a `Dir` target) with its
    /// metadata record, flushed. A file that cannot be written is removed again.
    fn open_next(&mut self) -> Result<OpenFile, RecordError> {
        let chunk_bytes = self.config.chunk_bytes();
        let mut index = self.next_index;
        let opened_at = SystemTime::now();
        let rec = loop {
            let path = self.config.target.file_path(index, opened_at);
            let created = match self.config.target {
                RecordTarget::File(_) => McapRecorder::create_with_chunk_bytes(&path, chunk_bytes),
                RecordTarget::Dir(_) => McapRecorder::create_new(&path, chunk_bytes),
            };
            match created {
                Err(RecordError::Io { source, .. })
                    if source.kind() == std::io::ErrorKind::AlreadyExists && index < u32::MAX =>
                {
                    index += 1;
                }
                other => break other?,
            }
        };
        let mut rec = rec;
        let metadata = self.metadata(index, opened_at);
        // The metadata record is flushed at once: the file is readable from its start.
        if let Err(e) = rec.write_metadata(METADATA_NAME, &metadata) {
            let path = rec.path().to_path_buf();
            rec.abandon();
            let _ = std::fs::remove_file(&path);
            return Err(e);
        }
        self.next_index = index.saturating_add(1);
        Ok(OpenFile {
            rec,
            index,
            opened: Instant::now(),
        })
    }

    /// Records `file` as the current file.
    fn opened(&mut self, file: OpenFile) {
        let path = file.rec.path().to_path_buf();
        {
            // The error stays until a message is written here: a file that opens on a full disk
            // (in the space its abandoned predecessor gave back) has not recovered anything yet.
            let mut stats = self.shared.stats();
            if stats.error.is_some() {
                tracing::debug!("recorder: trying {}", path.display());
            }
            stats.file = path.clone();
            stats.files.push(path);
        }
        self.state = State::Open(Box::new(file));
    }

    fn run(mut self, rx: Receiver<Command>) -> Result<(), RecordError> {
        let result = self.serve(&rx);
        // Messages still queued are lost with the queue; `uncounted_drops` counts them.
        drop(rx);
        self.shared.closed.store(true, Ordering::Release);
        result
    }

    fn serve(&mut self, rx: &Receiver<Command>) -> Result<(), RecordError> {
        loop {
            let now = Instant::now();
            let command = match self.deadline() {
                Some(at) => rx.recv_timeout(at.saturating_duration_since(now)),
                None => rx.recv().map_err(|_| RecvTimeoutError::Disconnected),
            };
            match command {
                Ok(Command::Finish) | Err(RecvTimeoutError::Disconnected) => {
                    // What was queued behind the finish request is written too (a queue's
                    // worth: a producer that keeps sending cannot hold the finish up).
                    for _ in 0..self.config.queue_capacity {
                        match rx.try_recv() {
                            Ok(command) => self.handle(command),
                            Err(_) => break,
                        }
                    }
                    return self.close();
                }
                Ok(command) => self.handle(command),
                Err(RecvTimeoutError::Timeout) => {}
            }
            self.tick(Instant::now());
        }
    }

    fn handle(&mut self, command: Command) {
        match command {
            Command::Message(message) => {
                self.shared.taken.fetch_add(1, Ordering::AcqRel);
                self.write(message)
            }
            Command::Flush(reply) => {
                let result = self.flush();
                let _ = reply.send(result);
            }
            Command::Finish => {}
        }
    }

    /// The next moment something is due: a flush, a time rotation or a retry.
    fn deadline(&self) -> Option<Instant> {
        match &self.state {
            State::Open(file) => {
                let flush = self.first_unflushed.map(|t| t + self.config.flush_interval);
                let rotate = self.config.rotate_interval.map(|d| file.opened + d);
                match (flush, rotate) {
                    (Some(a), Some(b)) => Some(a.min(b)),
                    (a, b) => a.or(b),
                }
            }
            State::Broken { retry_at } => Some(*retry_at),
            State::Closed => None,
        }
    }

    fn tick(&mut self, now: Instant) {
        if let State::Broken { retry_at } = self.state {
            if now >= retry_at {
                self.retry();
            }
            return;
        }
        if self
            .first_unflushed
            .is_some_and(|t| now >= t + self.config.flush_interval)
        {
            let _ = self.flush();
        }
        // The flush may have rotated by size already: the new file's clock starts now.
        if let (State::Open(file), Some(d)) = (&self.state, self.config.rotate_interval) {
            if now >= file.opened + d {
                self.rotate();
            }
        }
    }

    fn write(&mut self, message: RecordMessage) {
        let State::Open(file) = &mut self.state else {
            self.shared.stats().dropped += 1;
            return;
        };
        let result = file.rec.write_schema_message(
            &message.topic,
            &message.schema,
            &message.payload,
            message.log_time_ns,
            message.publish_time_ns,
        );
        let flushed = file.rec.unflushed_messages() == 0;
        match result {
            Ok(()) => {
                {
                    let mut stats = self.shared.stats();
                    stats.written += 1;
                    *stats.per_topic.entry(message.topic.clone()).or_insert(0) += 1;
                }
                if flushed {
                    // The chunk filled up and went out with this message.
                    self.flushed();
                } else {
                    *self.pending.entry(message.topic).or_insert(0) += 1;
                    self.first_unflushed.get_or_insert_with(Instant::now);
                }
            }
            Err(e) => {
                self.shared.stats().dropped += 1;
                self.fail(e);
            }
        }
    }

    /// Flushes the current file if anything waits; the current error while recording is
    /// impossible.
    fn flush(&mut self) -> Result<(), String> {
        match &mut self.state {
            State::Open(file) => {
                if file.rec.unflushed_messages() == 0 {
                    return Ok(());
                }
                match file.rec.flush() {
                    Ok(()) => {
                        self.flushed();
                        Ok(())
                    }
                    Err(e) => {
                        let message = e.to_string();
                        self.fail(e);
                        Err(message)
                    }
                }
            }
            State::Broken { .. } | State::Closed => Err(self
                .shared
                .stats()
                .error
                .clone()
                .unwrap_or_else(|| "the recorder is closed".into())),
        }
    }

    /// After a successful flush: nothing is pending; rotate if the file is big enough.
    fn flushed(&mut self) {
        self.pending.clear();
        self.first_unflushed = None;
        let State::Open(file) = &self.state else {
            return;
        };
        {
            let mut stats = self.shared.stats();
            if stats.error.take().is_some() {
                tracing::info!(
                    "recording resumes in {} ({} messages dropped so far)",
                    file.rec.path().display(),
                    stats.dropped + self.shared.uncounted_drops()
                );
            }
        }
        let Some(limit) = self.config.rotate_bytes else {
            return;
        };
        match file.rec.file_len() {
            Ok(len) if len >= limit => self.rotate(),
            Ok(_) => {}
            Err(e) => tracing::debug!("recorder: cannot size the file: {e}"),
        }
    }

    /// Finishes the current file and opens the next.
    fn rotate(&mut self) {
        let State::Open(file) = std::mem::replace(&mut self.state, State::Closed) else {
            return;
        };
        let path = file.rec.path().to_path_buf();
        if let Err(e) = file.rec.finish() {
            // The file's last chunk may be gone with its summary.
            self.lose_pending();
            self.report(e);
            self.state = State::Broken {
                retry_at: Instant::now() + self.config.retry_interval,
            };
            return;
        }
        self.pending.clear();
        self.first_unflushed = None;
        tracing::debug!("recorder: finished {}", path.display());
        self.retry();
    }

    /// Tries to open the next file; on failure waits `retry_interval`.
    fn retry(&mut self) {
        match self.open_next() {
            Ok(file) => self.opened(file),
            Err(e) => {
                self.report(e);
                self.state = State::Broken {
                    retry_at: Instant::now() + self.config.retry_interval,
                };
            }
        }
    }

    /// A write or flush failed: the file is abandoned and what it had not flushed is lost.
    fn fail(&mut self, error: RecordError) {
        self.lose_pending();
        self.report(error);
        if let State::Open(file) = std::mem::replace(
            &mut self.state,
            State::Broken {
                retry_at: Instant::now() + self.config.retry_interval,
            },
        ) {
            self.abandon(file);
        }
    }

    /// Abandons a broken file; one without a flushed message is removed and its number reused.
    fn abandon(&mut self, file: Box<OpenFile>) {
        let path = file.rec.path().to_path_buf();
        let kept = file.rec.messages() > file.rec.unflushed_messages();
        file.rec.abandon();
        if !kept && std::fs::remove_file(&path).is_ok() {
            self.next_index = file.index;
            let mut stats = self.shared.stats();
            if let Some(i) = stats.files.iter().rposition(|p| *p == path) {
                stats.files.remove(i);
            }
            if let Some(last) = stats.files.last().cloned() {
                stats.file = last;
            }
        }
    }

    /// Takes the unflushed messages off `written` and counts them as dropped.
    fn lose_pending(&mut self) {
        let pending = std::mem::take(&mut self.pending);
        self.first_unflushed = None;
        let mut stats = self.shared.stats();
        for (topic, n) in pending {
            stats.written = stats.written.saturating_sub(n);
            stats.dropped += n;
            if let Some(count) = stats.per_topic.get_mut(&topic) {
                *count = count.saturating_sub(n);
            }
        }
    }

    /// Sets the current error; warns once per outage.
    fn report(&mut self, error: RecordError) {
        let message = error.to_string();
        let mut stats = self.shared.stats();
        if stats.error.is_none() {
            tracing::warn!(
                "recording impossible, messages are dropped until a new file works (retry every {:?}): {message}",
                self.config.retry_interval
            );
        } else {
            tracing::debug!("recorder: still failing: {message}");
        }
        stats.error = Some(message);
    }

    /// Finishes the last file.
    fn close(&mut self) -> Result<(), RecordError> {
        match std::mem::replace(&mut self.state, State::Closed) {
            State::Open(file) => match file.rec.finish() {
                Ok(()) => {
                    self.pending.clear();
                    Ok(())
                }
                Err(e) => {
                    self.lose_pending();
                    self.report(e);
                    Err(self.incomplete())
                }
            },
            State::Broken { .. } => Err(self.incomplete()),
            State::Closed => Ok(()),
        }
    }

    fn incomplete(&self) -> RecordError {
        let stats = self.shared.stats();
        RecordError::Incomplete {
            error: stats.error.clone().unwrap_or_default(),
            dropped: stats.dropped + self.shared.uncounted_drops(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stream::schemas::FOXGLOVE_LOG;

    fn temp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("geartwin-recorder-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        dir.join(name)
    }

    fn log_message(i: u64) -> RecordMessage {
        RecordMessage {
            topic: "t/log".into(),
            schema: FOXGLOVE_LOG,
            payload: crate::record::foxglove::log_json(
                crate::record::foxglove::LogLevel::Info,
                "n",
                "m",
                i,
            ),
            log_time_ns: i,
            publish_time_ns: i,
        }
    }

    #[test]
    fn configurations_that_cannot_work_are_refused() {
        let base = RecorderConfig::new(RecordTarget::File(temp("never.mcap")));
        type Change = fn(&mut RecorderConfig);
        let cases: [(&str, Change); 4] = [
            ("queue_capacity", |c| c.queue_capacity = 0),
            ("rotate_bytes", |c| c.rotate_bytes = Some(0)),
            ("rotate_interval", |c| {
                c.rotate_interval = Some(Duration::ZERO)
            }),
            ("retry_interval", |c| c.retry_interval = Duration::ZERO),
        ];
        for (what, change) in cases {
            let mut c = base.clone();
            change(&mut c);
            let e = Recorder::start(c).unwrap_err();
            assert!(e.to_string().contains(what), "{e}");
        }
        assert!(!temp("never.mcap").exists());
        let missing = RecordTarget::File(temp("no/such/dir/x.mcap"));
        assert!(matches!(
            Recorder::start(RecorderConfig::new(missing)),
            Err(RecordError::Io { .. })
        ));
    }

    #[test]
    fn handles_go_to_any_thread() {
        fn shareable<T: Clone + Send + Sync + 'static>() {}
        fn movable<T: Send + 'static>() {}
        shareable::<RecordHandle>();
        movable::<Recorder>();
        movable::<RecordMessage>();
    }

    #[test]
    fn chunks_are_small_enough_for_size_rotation() {
        let mut c = RecorderConfig::new(RecordTarget::File(temp("c.mcap")));
        assert_eq!(c.chunk_bytes(), DEFAULT_CHUNK_BYTES);
        c.rotate_bytes = Some(64 * 1024);
        assert_eq!(c.chunk_bytes(), 32 * 1024);
        c.rotate_bytes = Some(100);
        assert_eq!(c.chunk_bytes(), 1024);
        c.rotate_bytes = Some(1 << 40);
        assert_eq!(c.chunk_bytes(), DEFAULT_CHUNK_BYTES);
    }

    #[test]
    fn dropping_the_recorder_finishes_the_file() {
        let path = temp("dropped.mcap");
        {
            let recorder = Recorder::start(RecorderConfig::new(RecordTarget::File(path.clone())))
                .expect("starts");
            let handle = recorder.handle();
            for i in 0..10 {
                assert!(handle.record(log_message(i)));
            }
        }
        let r = crate::record::reader::read_recording(&path).expect("reads");
        assert!(r.finished, "{:?}", r.problems);
        assert_eq!(r.message_count, 10);
    }

    #[test]
    fn handles_outliving_the_recorder_count_their_messages_as_dropped() {
        let path = temp("outlived.mcap");
        let recorder =
            Recorder::start(RecorderConfig::new(RecordTarget::File(path))).expect("starts");
        let handle = recorder.handle();
        assert!(handle.record(log_message(1)));
        let stats = recorder.finish().expect("finishes");
        assert_eq!((stats.written, stats.dropped), (1, 0));
        assert!(!handle.record(log_message(2)));
        let after = handle.stats();
        assert_eq!((after.written, after.dropped), (1, 1));
        assert_eq!(after.status().dropped, 1);
    }
}
