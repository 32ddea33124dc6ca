//! The twin node: hosts one [`AssetPipeline`] per asset on its own thread, fed from Zenoh; publishes
//! what the pipelines emit with the QoS of its kind, hands everything to the recorder, answers the
//! status queryable and holds the liveliness token (`architecture.md`, "Zenoh key expressions").
//!
//! The Zenoh callbacks only route: they copy the payload into the asset's bounded queue (or count
//! it dropped when the queue is full, or refuse it unread when it is larger than the frame limit),
//! so a slow asset never blocks the session or the others. Each worker drains its queue in order
//! before it stops, so nothing accepted is lost on shutdown.

use std::collections::{BTreeMap, HashMap};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use zenoh::key_expr::KeyExpr;
use zenoh::{Session, Wait};

use super::asset::{AssetPipeline, Emitted};
use super::bank::BankCache;
use super::settings::TwinSettings;
use crate::record::foxglove::{log_json, LogLevel};
use crate::stream::keys;
use crate::stream::messages::{
    AssetCounters, AssetStatus, NodeStatus, RecorderStatus, SCHEMA_VERSION,
};
use crate::stream::schemas::{self, SchemaDef};
use crate::stream::session::{json_encoding, put_json, Qos, SessionError};

/// Where the node's messages are recorded (the MCAP recorder implements it).
pub trait RecordSink: Send + Sync {
    /// Records one message; false when it could not be queued (counted by the sink as dropped).
    fn record(
        &self,
        topic: &str,
        schema: SchemaDef,
        payload: &[u8],
        log_time_ns: u64,
        publish_time_ns: u64,
    ) -> bool;

    /// The recorder's state for [`NodeStatus`].
    fn status(&self) -> Option<RecorderStatus> {
        None
    }
}

/// Called with every message an asset emits (the CLI prints alarm lines from it).
pub type Observer = Arc<dyn Fn(&Emitted) + Send + Sync>;

/// How the node runs.
#[derive(Clone)]
pub struct NodeConfig {
    /// The shared pipeline settings.
    pub settings: Arc<TwinSettings>,
    /// Node name (liveliness token, node status key).
    pub node_name: String,
    /// Assets to monitor; empty: every asset seen on `<prefix>/*/vibration`.
    pub assets: Vec<String>,
    /// Frames queued per asset before new ones are dropped (and counted).
    pub queue_capacity: usize,
    /// Called with every emitted message.
    pub observer: Option<Observer>,
}

impl std::fmt::Debug for NodeConfig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NodeConfig")
            .field("node_name", &self.node_name)
            .field("assets", &self.assets)
            .field("queue_capacity", &self.queue_capacity)
            .finish()
    }
}

impl NodeConfig {
    /// A node named `node_name` with `settings`, discovering assets, 1200 frames of queue.
    pub fn new(settings: TwinSettings, node_name: &str) -> Self {
        Self {
            settings: Arc::new(settings),
            node_name: node_name.to_string(),
            assets: Vec::new(),
            queue_capacity: 1200,
            observer: None,
        }
    }
}

enum Job {
    Frame(Vec<u8>, Instant),
    Oversize(usize),
    Command(Vec<u8>),
    Stop,
}

struct Worker {
    tx: SyncSender<Job>,
    dropped: Arc<AtomicU64>,
    status: Arc<Mutex<AssetStatus>>,
    thread: Option<JoinHandle<AssetCounters>>,
}

/// Node-wide counters of inputs that belong to no asset pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NodeCounters {
    /// Frames for an asset the node does not monitor, or on a malformed key.
    pub unknown_asset_frames: u64,
    /// Commands for an asset the node does not know.
    pub unknown_asset_commands: u64,
}

/// Per-asset and node counters at shutdown.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NodeReport {
    /// Counters per asset.
    pub assets: BTreeMap<String, AssetCounters>,
    /// Inputs for no asset.
    pub node: NodeCounters,
}

struct Shared {
    session: Session,
    config: NodeConfig,
    banks: Arc<BankCache>,
    recorder: Option<Arc<dyn RecordSink>>,
    workers: Mutex<HashMap<String, Worker>>,
    unknown_frames: AtomicU64,
    unknown_commands: AtomicU64,
    started: Instant,
    latencies: Mutex<Vec<f64>>,
}

/// A running node. Drop or [`TwinNode::shutdown`] stops it.
pub struct TwinNode {
    shared: Arc<Shared>,
    declarations: Option<Declarations>,
}

struct Declarations {
    _frames: zenoh::pubsub::Subscriber<()>,
    _commands: zenoh::pubsub::Subscriber<()>,
    _status: zenoh::query::Queryable<()>,
    _node_status: zenoh::query::Queryable<()>,
    _token: zenoh::liveliness::LivelinessToken,
}

impl TwinNode {
    /// Starts the node on `session`.
    pub fn start(
        session: Session,
        config: NodeConfig,
        banks: Arc<BankCache>,
        recorder: Option<Arc<dyn RecordSink>>,
    ) -> Result<Self, SessionError> {
        let shared = Arc::new(Shared {
            session,
            config,
            banks,
            recorder,
            workers: Mutex::new(HashMap::new()),
            unknown_frames: AtomicU64::new(0),
            unknown_commands: AtomicU64::new(0),
            started: Instant::now(),
            latencies: Mutex::new(Vec::new()),
        });
        for asset in &shared.config.assets {
            shared.worker_for(asset);
        }
        let declarations = declare(&shared)?;
        Ok(Self {
            shared,
            declarations: Some(declarations),
        })
    }

    /// The status of every asset now.
    pub fn status(&self) -> NodeStatus {
        self.shared.node_status(None)
    }

    /// Seconds from the arrival of each window's last frame to its published diagnosis (the
    /// diagnosis and the signature match included), in the order they happened.
    pub fn diagnosis_latencies_s(&self) -> Vec<f64> {
        self.shared
            .latencies
            .lock()
            .map(|l| l.clone())
            .unwrap_or_default()
    }

    /// Stops listening, lets every worker drain its queue, drops the token; returns the counters.
    pub fn shutdown(mut self) -> NodeReport {
        self.stop()
    }

    fn stop(&mut self) -> NodeReport {
        // Undeclare first, so no new job arrives while the queues drain.
        self.declarations.take();
        let mut report = NodeReport::default();
        let workers: Vec<(String, Worker)> = match self.shared.workers.lock() {
            Ok(mut w) => w.drain().collect(),
            Err(_) => Vec::new(),
        };
        for (asset, mut worker) in workers {
            let _ = worker.tx.send(Job::Stop);
            if let Some(thread) = worker.thread.take() {
                match thread.join() {
                    Ok(counters) => {
                        report.assets.insert(asset, counters);
                    }
                    Err(_) => tracing::error!(%asset, "asset worker panicked"),
                }
            }
        }
        report.node = NodeCounters {
            unknown_asset_frames: self.shared.unknown_frames.load(Ordering::Relaxed),
            unknown_asset_commands: self.shared.unknown_commands.load(Ordering::Relaxed),
        };
        report
    }
}

impl Drop for TwinNode {
    fn drop(&mut self) {
        if self.declarations.is_some() {
            self.stop();
        }
    }
}

fn declare(shared: &Arc<Shared>) -> Result<Declarations, SessionError> {
    let prefix = shared.config.settings.prefix().to_string();
    let session = &shared.session;
    let io = |what: &'static str, key: &str| {
        let key = key.to_string();
        move |e: zenoh::Error| SessionError::Io {
            what,
            key,
            message: e.to_string(),
        }
    };
    let frames_key = keys::every_asset(&prefix, "vibration");
    let s = shared.clone();
    let frames = session
        .declare_subscriber(&frames_key)
        .callback(move |sample| s.route_frame(&sample))
        .wait()
        .map_err(io("subscriber", &frames_key))?;
    let ack_key = keys::every_asset(&prefix, "alarm/ack");
    let s = shared.clone();
    let commands = session
        .declare_subscriber(&ack_key)
        .callback(move |sample| s.route_command(&sample))
        .wait()
        .map_err(io("subscriber", &ack_key))?;
    let status_key = keys::every_asset(&prefix, "status");
    let s = shared.clone();
    let status = session
        .declare_queryable(&status_key)
        .callback(move |query| s.answer_status(&query))
        .wait()
        .map_err(io("queryable", &status_key))?;
    let node_key = keys::node_status(&prefix, &shared.config.node_name);
    let s = shared.clone();
    let node_status = session
        .declare_queryable(&node_key)
        .callback(move |query| s.answer_node_status(&query))
        .wait()
        .map_err(io("queryable", &node_key))?;
    let token_key = keys::liveliness(&prefix, &shared.config.node_name);
    let token = session
        .liveliness()
        .declare_token(&token_key)
        .wait()
        .map_err(io("liveliness token", &token_key))?;
    Ok(Declarations {
        _frames: frames,
        _commands: commands,
        _status: status,
        _node_status: node_status,
        _token: token,
    })
}

impl Shared {
    fn route_frame(self: &Arc<Self>, sample: &zenoh::sample::Sample) {
        let prefix = &self.config.settings.prefix();
        let Some(asset) = super::validate::asset_of_key(prefix, sample.key_expr().as_str()) else {
            self.unknown_frame(sample.key_expr().as_str(), "malformed asset in the key");
            return;
        };
        let Some((tx, dropped)) = self.queue_of(asset, true) else {
            self.unknown_frame(
                sample.key_expr().as_str(),
                "asset not monitored by this node",
            );
            return;
        };
        let size = sample.payload().len();
        let job = if size > self.config.settings.limits().max_payload_bytes {
            Job::Oversize(size)
        } else {
            Job::Frame(sample.payload().to_bytes().into_owned(), Instant::now())
        };
        match tx.try_send(job) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => {
                dropped.fetch_add(1, Ordering::Relaxed);
            }
            Err(TrySendError::Disconnected(_)) => {}
        }
    }

    fn route_command(self: &Arc<Self>, sample: &zenoh::sample::Sample) {
        let prefix = &self.config.settings.prefix();
        let asset = super::validate::asset_of_key(prefix, sample.key_expr().as_str());
        let Some((tx, _)) = asset.and_then(|a| self.queue_of(a, false)) else {
            self.unknown_commands.fetch_add(1, Ordering::Relaxed);
            tracing::warn!(key = %sample.key_expr(), "alarm command for an unknown asset");
            self.record_node_log(&format!(
                "alarm command on `{}` refused: unknown asset",
                sample.key_expr()
            ));
            return;
        };
        // Commands are never dropped: they wait for room in the queue.
        let _ = tx.send(Job::Command(sample.payload().to_bytes().into_owned()));
    }

    fn unknown_frame(&self, key: &str, why: &str) {
        let n = self.unknown_frames.fetch_add(1, Ordering::Relaxed);
        if n.is_power_of_two() || n == 0 {
            tracing::warn!(%key, "frame refused: {why} ({} so far)", n + 1);
        }
        self.record_node_log(&format!("frame on `{key}` refused: {why}"));
    }

    fn record_node_log(&self, message: &str) {
        if let Some(r) = &self.recorder {
            let now = wall_ns();
            let topic = format!(
                "{}/log",
                keys::node_status(&self.config.settings.prefix(), &self.config.node_name)
                    .trim_end_matches("/status")
            );
            let payload = log_json(LogLevel::Warning, &self.config.node_name, message, now);
            r.record(&topic, schemas::FOXGLOVE_LOG, &payload, now, now);
        }
    }

    /// The queue of `asset`, creating its worker when the node discovers assets (`create`).
    fn queue_of(
        self: &Arc<Self>,
        asset: &str,
        create: bool,
    ) -> Option<(SyncSender<Job>, Arc<AtomicU64>)> {
        let mut workers = self.workers.lock().ok()?;
        if let Some(w) = workers.get(asset) {
            return Some((w.tx.clone(), w.dropped.clone()));
        }
        let discover = self.config.assets.is_empty();
        if !(create && discover) {
            return None;
        }
        let worker = self.spawn_worker(asset);
        let handles = (worker.tx.clone(), worker.dropped.clone());
        workers.insert(asset.to_string(), worker);
        Some(handles)
    }

    fn worker_for(self: &Arc<Self>, asset: &str) {
        if let Ok(mut workers) = self.workers.lock() {
            if !workers.contains_key(asset) {
                let w = self.spawn_worker(asset);
                workers.insert(asset.to_string(), w);
            }
        }
    }

    fn spawn_worker(self: &Arc<Self>, asset: &str) -> Worker {
        let (tx, rx) = sync_channel(self.config.queue_capacity.max(1));
        let dropped = Arc::new(AtomicU64::new(0));
        let pipeline = AssetPipeline::new(asset, self.config.settings.clone(), self.banks.clone());
        let status = Arc::new(Mutex::new(pipeline.status()));
        let s = self.clone();
        let (d, st) = (dropped.clone(), status.clone());
        let thread = std::thread::Builder::new()
            .name(format!("asset-{asset}"))
            .spawn(move || s.run_worker(pipeline, &rx, &d, &st))
            .ok();
        tracing::info!(%asset, "monitoring a new asset");
        Worker {
            tx,
            dropped,
            status,
            thread,
        }
    }

    fn run_worker(
        &self,
        mut pipeline: AssetPipeline,
        rx: &Receiver<Job>,
        dropped: &AtomicU64,
        status: &Mutex<AssetStatus>,
    ) -> AssetCounters {
        while let Ok(job) = rx.recv() {
            for _ in 0..dropped.swap(0, Ordering::Relaxed) {
                pipeline.count_overload_drop();
            }
            let mut arrived = None;
            let emitted = match job {
                Job::Frame(payload, at) => {
                    arrived = Some(at);
                    pipeline.on_frame(&payload)
                }
                Job::Oversize(size) => pipeline.on_oversize(size),
                Job::Command(payload) => pipeline.on_command(&payload),
                Job::Stop => break,
            };
            self.deliver(&mut pipeline, &emitted);
            if let Some(at) = arrived {
                if emitted
                    .iter()
                    .any(|e| e.schema.name == schemas::DIAGNOSIS.name)
                {
                    if let Ok(mut l) = self.latencies.lock() {
                        l.push(at.elapsed().as_secs_f64());
                    }
                }
            }
            if let Ok(mut s) = status.lock() {
                *s = pipeline.status();
            }
        }
        for _ in 0..dropped.swap(0, Ordering::Relaxed) {
            pipeline.count_overload_drop();
        }
        pipeline.counters()
    }

    fn deliver(&self, pipeline: &mut AssetPipeline, emitted: &[Emitted]) {
        let now = wall_ns();
        let mut recorded = 0;
        for e in emitted {
            if e.publish {
                if let Err(err) = put_json(
                    &self.session,
                    &e.key,
                    e.schema,
                    e.payload.clone(),
                    Qos::Events,
                ) {
                    tracing::warn!("{err}");
                }
            }
            if let Some(r) = &self.recorder {
                if r.record(&e.key, e.schema, &e.payload, now, e.time_ns) {
                    recorded += 1;
                }
            }
            if let Some(observer) = &self.config.observer {
                observer(e);
            }
        }
        pipeline.count_recorded(recorded);
    }

    fn node_status(&self, asset: Option<&str>) -> NodeStatus {
        let assets = self
            .workers
            .lock()
            .map(|w| {
                let mut v: Vec<AssetStatus> = w
                    .iter()
                    .filter(|(name, _)| asset.is_none_or(|a| a == name.as_str()))
                    .filter_map(|(_, worker)| worker.status.lock().ok().map(|s| s.clone()))
                    .collect();
                v.sort_by(|a, b| a.asset.cmp(&b.asset));
                v
            })
            .unwrap_or_default();
        NodeStatus {
            schema_version: SCHEMA_VERSION,
            node: self.config.node_name.clone(),
            software_version: crate::VERSION.to_string(),
            config_hash: self.config.settings.config_hash().to_string(),
            time_ns: wall_ns(),
            uptime_s: self.started.elapsed().as_secs_f64(),
            assets,
            recorder: self.recorder.as_ref().and_then(|r| r.status()),
        }
    }

    fn answer_status(&self, query: &zenoh::query::Query) {
        let prefix = &self.config.settings.prefix();
        let names: Vec<String> = self
            .workers
            .lock()
            .map(|w| w.keys().cloned().collect())
            .unwrap_or_default();
        for asset in names {
            let key = keys::status(prefix, &asset);
            let Ok(k) = KeyExpr::try_from(key.as_str()) else {
                continue;
            };
            if !query.key_expr().intersects(&k) {
                continue;
            }
            self.reply(query, &key, &self.node_status(Some(&asset)));
        }
    }

    fn answer_node_status(&self, query: &zenoh::query::Query) {
        let key = keys::node_status(&self.config.settings.prefix(), &self.config.node_name);
        self.reply(query, &key, &self.node_status(None));
    }

    fn reply(&self, query: &zenoh::query::Query, key: &str, status: &NodeStatus) {
        let payload = serde_json::to_vec(status).unwrap_or_default();
        if let Err(e) = query
            .reply(key, payload)
            .encoding(json_encoding(schemas::NODE_STATUS))
            .wait()
        {
            tracing::warn!(%key, "status reply failed: {e}");
        }
    }
}

/// Wall-clock time (ns since the Unix epoch).
pub fn wall_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

impl RecordSink for crate::record::recorder::RecordHandle {
    fn record(
        &self,
        topic: &str,
        schema: SchemaDef,
        payload: &[u8],
        log_time_ns: u64,
        publish_time_ns: u64,
    ) -> bool {
        crate::record::recorder::RecordHandle::record(
            self,
            crate::record::recorder::RecordMessage {
                topic: topic.to_string(),
                schema,
                payload: payload.to_vec(),
                log_time_ns,
                publish_time_ns,
            },
        )
    }

    fn status(&self) -> Option<RecorderStatus> {
        Some(self.stats().status())
    }
}
