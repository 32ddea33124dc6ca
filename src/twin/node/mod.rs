//! The twin node: hosts one [`AssetPipeline`] per asset on its own thread, fed from Zenoh; publishes
//! what the pipelines emit with the QoS of its kind, hands everything to the recorder, answers the
//! status queryable and holds the liveliness token (`architecture.md`, "Zenoh key expressions").
//!
//! The Zenoh callbacks only route, and never block: they copy the payload into the asset's
//! bounded queue (or count it dropped when the queue holds its frames or its byte budget, or
//! refuse it unread when it is larger than the frame limit), so a slow asset never blocks the
//! session or the others. Alarm commands share the queue, with room of their own beyond the
//! frames; one that finds no room is dropped, counted and logged as an error. Each worker drains
//! its queue in order before it stops, so nothing accepted is lost on shutdown.
//!
//! Nodes on one network share the assets (`node/fleet.rs`, [`crate::twin::fleet`]): each runs
//! only the assets it owns, and every asset's retained state outlives its node.

mod fleet;

pub use fleet::{default_capacity, MEASURED_CORE_SHARE_PER_CHANNEL};

use std::collections::{BTreeMap, HashMap};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use zenoh::key_expr::KeyExpr;
use zenoh::{Session, Wait};

use super::asset::{AssetPipeline, Emitted};
use super::assets::AssetsFile;
use super::bank::BankCache;
use super::drivetrain_asset::DrivetrainAsset;
use super::latency::LatencyWindow;
use super::monitor::AssetMonitor;
use super::retained::{AssetState, StateDir};
use super::settings::TwinSettings;
use crate::diagnostics::commissioning::CommissionStatus;
use crate::record::foxglove::{log_json, LogLevel};
use crate::stream::keys;
pub use crate::stream::messages::NodeCounters;
use crate::stream::messages::{
    AssetCounters, AssetStatus, NodeStatus, RecorderStatus, SCHEMA_VERSION,
};
use crate::stream::schemas::{self, FrameEncoding, SchemaDef};
use crate::stream::session::{frame_encoding_of, json_encoding, put_json, Qos, SessionError};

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
    /// The drivetrains of an assets file (`twin --assets`): each of its assets runs the
    /// drivetrain front end on the DAQ's own channels instead of the twin's stage pipeline.
    pub drivetrain_assets: Option<Arc<AssetsFile>>,
    /// Frames queued per asset before new ones are dropped (and counted).
    pub queue_capacity: usize,
    /// Payload bytes queued per asset before new frames are dropped (and counted in
    /// `dropped_byte_budget`); a frame is always let into an empty queue.
    pub queue_bytes: usize,
    /// Called with every emitted message.
    pub observer: Option<Observer>,
    /// The most assets this node takes from the fleet ([`default_capacity`] by default).
    pub capacity: usize,
    /// The most asset names the node knows (seen or retained); new names beyond are refused and
    /// counted, so a flood of names cannot grow its memory without bound.
    pub max_known_assets: usize,
    /// Where the assets' retained states are kept across restarts (none: in memory only).
    pub state_dir: Option<std::path::PathBuf>,
    /// How long a starting node listens to the fleet (members, retained states) before it takes
    /// its first assets: nodes restarted together then agree from the start, and each continues
    /// from the newest copy of every state. Zero for a node on its own.
    pub settle: std::time::Duration,
}

impl std::fmt::Debug for NodeConfig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NodeConfig")
            .field("node_name", &self.node_name)
            .field("assets", &self.assets)
            .field("queue_capacity", &self.queue_capacity)
            .field("queue_bytes", &self.queue_bytes)
            .field("capacity", &self.capacity)
            .field("state_dir", &self.state_dir)
            .finish()
    }
}

impl NodeConfig {
    /// A node named `node_name` with `settings`, discovering assets, queues of 1200 frames and
    /// [`DEFAULT_QUEUE_BYTES`], the [`default_capacity`] for its channels, at most
    /// [`DEFAULT_MAX_KNOWN_ASSETS`] asset names, no state folder.
    pub fn new(settings: TwinSettings, node_name: &str) -> Self {
        let capacity = default_capacity(settings.channels().len());
        Self {
            capacity,
            max_known_assets: DEFAULT_MAX_KNOWN_ASSETS.max(capacity),
            state_dir: None,
            settle: std::time::Duration::ZERO,
            settings: Arc::new(settings),
            node_name: node_name.to_string(),
            assets: Vec::new(),
            drivetrain_assets: None,
            queue_capacity: 1200,
            queue_bytes: DEFAULT_QUEUE_BYTES,
            observer: None,
        }
    }
}

/// The default bound on the asset names a node knows: a site's turbines with room to spare.
pub const DEFAULT_MAX_KNOWN_ASSETS: usize = 10_000;

/// The default byte budget of an asset's queue: 64 MiB (1200 frames of 0.1 s at 25.6 kHz, one
/// channel, are ≈ 60 MB of JSON).
pub const DEFAULT_QUEUE_BYTES: usize = 64 << 20;

/// Slots of an asset's queue that frames never take, so that operators' alarm commands find room
/// while frames back up.
pub const COMMAND_HEADROOM: usize = 64;

enum Job {
    /// A frame's payload, its encoding (from the sample's Zenoh encoding) and when it arrived.
    Frame(Vec<u8>, FrameEncoding, Instant),
    Oversize(usize),
    /// An operator command (an alarm's, or the commissioning's).
    Command(CommandKind, Vec<u8>),
    /// The node stops: finish the queue, store the state.
    Stop,
    /// The asset goes to another node: finish the queue, publish the state as released.
    Release,
    /// A newer retained state of this asset came from another node (its previous owner's last
    /// word, or a copy kept while this node ran on an older one): continue from it.
    Adopt(Box<AssetState>),
}

/// Which operator command a [`Job::Command`] carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum CommandKind {
    /// On `<prefix>/<asset>/alarm/ack`.
    Alarm,
    /// On `<prefix>/<asset>/commission/command`.
    Commission,
}

impl Job {
    /// What the job holds of the queue: (frames, bytes).
    fn held(&self) -> (usize, usize) {
        match self {
            Job::Frame(p, _, _) => (1, p.len()),
            Job::Oversize(_) => (1, 0),
            Job::Command(..) | Job::Stop | Job::Release | Job::Adopt(_) => (0, 0),
        }
    }
}

/// Why a job was not queued.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Refused {
    /// The queue holds its frames (or is full).
    Frames,
    /// The queue holds its byte budget.
    Bytes,
    /// No room for a command.
    Commands,
    /// The worker is gone.
    Closed,
}

/// What an asset's queue holds, and what it dropped that its worker has not counted yet.
#[derive(Debug, Default)]
struct QueueState {
    frames: AtomicUsize,
    bytes: AtomicUsize,
    dropped_overload: AtomicU64,
    dropped_bytes: AtomicU64,
    dropped_commands: AtomicU64,
}

impl QueueState {
    /// The worker took `job` off the queue.
    fn release(&self, job: &Job) {
        let (frames, bytes) = job.held();
        self.frames.fetch_sub(frames, Ordering::AcqRel);
        self.bytes.fetch_sub(bytes, Ordering::AcqRel);
    }
}

/// The sending side of an asset's queue: bounded in frames and in bytes, never blocking.
#[derive(Clone)]
struct AssetQueue {
    tx: SyncSender<Job>,
    state: Arc<QueueState>,
    max_frames: usize,
    max_bytes: usize,
}

impl AssetQueue {
    /// A queue of `max_frames` frames (at least 1) and `max_bytes` payload bytes, with
    /// [`COMMAND_HEADROOM`] more slots for commands.
    fn new(max_frames: usize, max_bytes: usize) -> (Self, Receiver<Job>) {
        let max_frames = max_frames.max(1);
        let (tx, rx) = sync_channel(max_frames + COMMAND_HEADROOM);
        let queue = Self {
            tx,
            state: Arc::new(QueueState::default()),
            max_frames,
            max_bytes,
        };
        (queue, rx)
    }

    /// Queues a frame (or an oversize notice) unless the queue holds its frames or its bytes;
    /// a refused frame is counted for the worker.
    fn offer_frame(&self, job: Job) -> Result<(), Refused> {
        let (_, bytes) = job.held();
        let st = &self.state;
        if st.frames.fetch_add(1, Ordering::AcqRel) >= self.max_frames {
            st.frames.fetch_sub(1, Ordering::AcqRel);
            st.dropped_overload.fetch_add(1, Ordering::Relaxed);
            return Err(Refused::Frames);
        }
        let held = st.bytes.fetch_add(bytes, Ordering::AcqRel);
        if held > 0 && held.saturating_add(bytes) > self.max_bytes {
            st.bytes.fetch_sub(bytes, Ordering::AcqRel);
            st.frames.fetch_sub(1, Ordering::AcqRel);
            st.dropped_bytes.fetch_add(1, Ordering::Relaxed);
            return Err(Refused::Bytes);
        }
        match self.tx.try_send(job) {
            Ok(()) => Ok(()),
            Err(e) => {
                st.bytes.fetch_sub(bytes, Ordering::AcqRel);
                st.frames.fetch_sub(1, Ordering::AcqRel);
                match e {
                    TrySendError::Full(_) => {
                        st.dropped_overload.fetch_add(1, Ordering::Relaxed);
                        Err(Refused::Frames)
                    }
                    TrySendError::Disconnected(_) => Err(Refused::Closed),
                }
            }
        }
    }

    /// Queues an alarm command without waiting; one that finds no room is counted.
    fn offer_command(&self, kind: CommandKind, payload: Vec<u8>) -> Result<(), Refused> {
        match self.tx.try_send(Job::Command(kind, payload)) {
            Ok(()) => Ok(()),
            Err(TrySendError::Full(_)) => {
                self.state.dropped_commands.fetch_add(1, Ordering::Relaxed);
                Err(Refused::Commands)
            }
            Err(TrySendError::Disconnected(_)) => Err(Refused::Closed),
        }
    }
}

struct Worker {
    queue: AssetQueue,
    status: Arc<Mutex<AssetStatus>>,
    thread: Option<JoinHandle<AssetCounters>>,
}

/// Registers the worker `spawn` starts for `asset` in `workers`; when it cannot start, counts
/// the failure in `failures`, logs it as an error and registers nothing.
fn register_worker<'a, W>(
    workers: &'a mut HashMap<String, W>,
    asset: &str,
    failures: &AtomicU64,
    spawn: impl FnOnce() -> std::io::Result<W>,
) -> std::io::Result<&'a W> {
    match spawn() {
        Ok(w) => Ok(workers.entry(asset.to_string()).or_insert(w)),
        Err(e) => {
            let n = failures.fetch_add(1, Ordering::Relaxed) + 1;
            if n.is_power_of_two() {
                tracing::error!(%asset, failures = n, "the asset's worker thread did not start: {e}; the asset is not monitored");
            }
            Err(e)
        }
    }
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
    spawn_failures: AtomicU64,
    serialize_failures: AtomicU64,
    started: Instant,
    latencies: Mutex<LatencyWindow>,
    fleet: Mutex<fleet::FleetState>,
    /// Serialises [`Shared::rebalance`], which callbacks of several kinds start.
    rebalancing: Mutex<()>,
    state_dir: Option<StateDir>,
    /// Counters of the workers released to other nodes.
    released: Mutex<Vec<(String, AssetCounters)>>,
}

/// A running node. Drop or [`TwinNode::shutdown`] stops it.
pub struct TwinNode {
    shared: Arc<Shared>,
    declarations: Option<Declarations>,
}

struct Declarations {
    _frames: zenoh::pubsub::Subscriber<()>,
    _commands: zenoh::pubsub::Subscriber<()>,
    _commission_commands: zenoh::pubsub::Subscriber<()>,
    _commission_status: zenoh::query::Queryable<()>,
    _status: zenoh::query::Queryable<()>,
    _node_status: zenoh::query::Queryable<()>,
    _states: zenoh::pubsub::Subscriber<()>,
    _state_queries: zenoh::query::Queryable<()>,
    _token: zenoh::liveliness::LivelinessToken,
    _members: zenoh::pubsub::Subscriber<()>,
    _member_token: zenoh::liveliness::LivelinessToken,
}

impl TwinNode {
    /// Starts the node on `session`: reads the state folder back, learns the fleet's members
    /// and retained states, declares its own token and takes its share of the assets.
    pub fn start(
        session: Session,
        config: NodeConfig,
        banks: Arc<BankCache>,
        recorder: Option<Arc<dyn RecordSink>>,
    ) -> Result<Self, SessionError> {
        let state_dir = config
            .state_dir
            .as_deref()
            .map(StateDir::open)
            .transpose()
            .map_err(|e| SessionError::Io {
                what: "state folder",
                key: config
                    .state_dir
                    .as_ref()
                    .map(|d| d.display().to_string())
                    .unwrap_or_default(),
                message: e.to_string(),
            })?;
        let fleet =
            fleet::FleetState::new(&config.node_name, config.capacity, config.max_known_assets);
        let shared = Arc::new(Shared {
            session,
            config,
            banks,
            recorder,
            workers: Mutex::new(HashMap::new()),
            unknown_frames: AtomicU64::new(0),
            unknown_commands: AtomicU64::new(0),
            spawn_failures: AtomicU64::new(0),
            serialize_failures: AtomicU64::new(0),
            started: Instant::now(),
            latencies: Mutex::new(LatencyWindow::default()),
            fleet: Mutex::new(fleet),
            rebalancing: Mutex::new(()),
            state_dir,
            released: Mutex::new(Vec::new()),
        });
        let mut node = Self {
            shared,
            declarations: None,
        };
        node.shared.load_retained();
        if let Ok(mut f) = node.shared.fleet.lock() {
            for asset in &node.shared.config.assets {
                f.view.see_asset(asset);
            }
        }
        match declare(&node.shared) {
            Ok(d) => node.declarations = Some(d),
            Err(e) => {
                node.stop();
                return Err(e);
            }
        }
        node.shared.settle();
        node.shared.rebalance("start");
        Ok(node)
    }

    /// The status of every asset now.
    pub fn status(&self) -> NodeStatus {
        self.shared.node_status(None)
    }

    /// Seconds from the arrival of each window's last frame to its published diagnosis (the
    /// diagnosis and the signature match included), in the order they happened: the latest
    /// [`super::latency::DEFAULT_LATENCY_WINDOW`] of them.
    pub fn diagnosis_latencies_s(&self) -> Vec<f64> {
        self.diagnosis_latencies().recent()
    }

    /// The diagnosis latencies: the latest ones, and the count and maximum since the start.
    pub fn diagnosis_latencies(&self) -> LatencyWindow {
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
            // The worker drains its queue, so the stop finds room; it waits here, in no callback.
            let _ = worker.queue.tx.send(Job::Stop);
            if let Some(thread) = worker.thread.take() {
                match thread.join() {
                    Ok(counters) => {
                        report.assets.insert(asset, counters);
                    }
                    Err(_) => tracing::error!(%asset, "asset worker panicked"),
                }
            }
        }
        if let Ok(released) = self.shared.released.lock() {
            for (asset, counters) in released.iter() {
                report.assets.entry(asset.clone()).or_insert(*counters);
            }
        }
        report.node = self.shared.node_counters();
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
        .callback(move |sample| s.route_command(&sample, CommandKind::Alarm))
        .wait()
        .map_err(io("subscriber", &ack_key))?;
    let commission_key = keys::every_asset(&prefix, "commission/command");
    let s = shared.clone();
    let commission_commands = session
        .declare_subscriber(&commission_key)
        .callback(move |sample| s.route_command(&sample, CommandKind::Commission))
        .wait()
        .map_err(io("subscriber", &commission_key))?;
    let commission_status_key = keys::every_asset(&prefix, "commission");
    let s = shared.clone();
    let commission_status = session
        .declare_queryable(&commission_status_key)
        .callback(move |query| s.answer_commission(&query))
        .wait()
        .map_err(io("queryable", &commission_status_key))?;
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
    let states_key = keys::every_asset(&prefix, "state");
    let s = shared.clone();
    let states = session
        .declare_subscriber(&states_key)
        .callback(move |sample| {
            if let Some(asset) = s.on_state_payload(&sample.payload().to_bytes()) {
                s.rebalance(&format!("new asset: {asset}"));
            }
        })
        .wait()
        .map_err(io("subscriber", &states_key))?;
    let s = shared.clone();
    let state_queries = session
        .declare_queryable(&states_key)
        .callback(move |query| s.answer_state(&query))
        .wait()
        .map_err(io("queryable", &states_key))?;
    // History first, then the synchronous query: a member that joins in between is seen by
    // one of the two, and seeing it twice changes nothing.
    let members_key = keys::all_fleet_members(&prefix);
    let s = shared.clone();
    let members = session
        .liveliness()
        .declare_subscriber(&members_key)
        .history(true)
        .callback(move |sample| {
            if let Some(reason) = s.on_member(sample.key_expr().as_str(), sample.kind()) {
                if s.fleet.lock().is_ok_and(|f| f.started) {
                    s.rebalance(&reason);
                }
            }
        })
        .wait()
        .map_err(io("liveliness subscriber", &members_key))?;
    shared.query_fleet();
    let member_key = keys::fleet_member(&prefix, &shared.config.node_name, shared.config.capacity);
    let member_token = session
        .liveliness()
        .declare_token(&member_key)
        .wait()
        .map_err(io("liveliness token", &member_key))?;
    Ok(Declarations {
        _frames: frames,
        _commands: commands,
        _commission_commands: commission_commands,
        _commission_status: commission_status,
        _status: status,
        _node_status: node_status,
        _states: states,
        _state_queries: state_queries,
        _token: token,
        _members: members,
        _member_token: member_token,
    })
}

impl Shared {
    fn route_frame(self: &Arc<Self>, sample: &zenoh::sample::Sample) {
        let prefix = self.config.settings.prefix();
        let key = sample.key_expr().as_str();
        let Some(asset) = super::validate::asset_of_key(prefix, key) else {
            self.unknown_frame(key, "malformed asset in the key");
            return;
        };
        let queue = match self.queue_of(asset) {
            Some(q) => q,
            None if !self.config.assets.is_empty()
                && !self.config.assets.iter().any(|a| a == asset) =>
            {
                self.unknown_frame(key, "asset not monitored by this node");
                return;
            }
            None => match self.ownership_of(asset) {
                fleet::Ownership::Mine => match self.queue_of(asset) {
                    Some(q) => q,
                    None => return,
                },
                fleet::Ownership::Elsewhere => return,
                fleet::Ownership::Refused => {
                    self.unknown_frame(
                        key,
                        &format!(
                            "the node knows its maximum of {} asset names",
                            self.config.max_known_assets
                        ),
                    );
                    return;
                }
            },
        };
        let size = sample.payload().len();
        let job = if size > self.config.settings.limits().max_payload_bytes {
            Job::Oversize(size)
        } else {
            Job::Frame(
                sample.payload().to_bytes().into_owned(),
                frame_encoding_of(sample.encoding()),
                Instant::now(),
            )
        };
        match queue.offer_frame(job) {
            Ok(()) | Err(Refused::Commands) => {}
            Err(Refused::Frames) => {
                let n = queue.state.dropped_overload.load(Ordering::Relaxed);
                if n.is_power_of_two() {
                    tracing::warn!(%asset, %key, dropped = n, "frame dropped: the asset's queue holds {} frames", queue.max_frames);
                }
            }
            Err(Refused::Bytes) => {
                let n = queue.state.dropped_bytes.load(Ordering::Relaxed);
                if n.is_power_of_two() {
                    tracing::warn!(%asset, %key, dropped = n, bytes = size, "frame dropped: the asset's queue holds its byte budget of {} bytes", queue.max_bytes);
                }
            }
            Err(Refused::Closed) => {
                tracing::error!(%asset, %key, "frame dropped: the asset's worker has stopped");
            }
        }
    }

    fn route_command(self: &Arc<Self>, sample: &zenoh::sample::Sample, kind: CommandKind) {
        let prefix = self.config.settings.prefix();
        let key = sample.key_expr().as_str();
        let what = match kind {
            CommandKind::Alarm => "alarm command",
            CommandKind::Commission => "commissioning command",
        };
        let asset = super::validate::asset_of_key(prefix, key);
        if asset.is_some_and(|a| self.queue_of(a).is_none() && self.owned_elsewhere(a)) {
            // Its owner takes it; every node hears every command.
            return;
        }
        let found = asset.and_then(|a| self.queue_of(a));
        let (Some(asset), Some(queue)) = (asset, found) else {
            self.unknown_commands.fetch_add(1, Ordering::Relaxed);
            tracing::warn!(%key, "{what} for an unknown asset");
            self.record_node_log(
                LogLevel::Warning,
                &format!("{what} on `{key}` refused: unknown asset"),
            );
            return;
        };
        let payload = sample.payload().to_bytes().into_owned();
        let head: String = String::from_utf8_lossy(&payload[..payload.len().min(240)]).into();
        // Never block in a Zenoh callback: a command that finds no room is dropped, and said so.
        match queue.offer_command(kind, payload) {
            Ok(()) => {}
            Err(Refused::Closed) => {
                tracing::error!(%asset, %key, command = %head, "{what} dropped: the asset's worker has stopped");
                self.record_node_log(
                    LogLevel::Error,
                    &format!("{what} on `{key}` dropped, the asset's worker has stopped; send it again: {head}"),
                );
            }
            Err(_) => {
                let n = queue.state.dropped_commands.load(Ordering::Relaxed);
                tracing::error!(
                    %asset,
                    %key,
                    command = %head,
                    dropped = n,
                    "{what} dropped: the asset's queue is full; the operator must send it again"
                );
                self.record_node_log(
                    LogLevel::Error,
                    &format!("{what} on `{key}` dropped, the asset's queue is full; send it again: {head}"),
                );
            }
        }
    }

    fn unknown_frame(&self, key: &str, why: &str) {
        let n = self.unknown_frames.fetch_add(1, Ordering::Relaxed);
        if n.is_power_of_two() || n == 0 {
            tracing::warn!(%key, "frame refused: {why} ({} so far)", n + 1);
        }
        self.record_node_log(
            LogLevel::Warning,
            &format!("frame on `{key}` refused: {why}"),
        );
    }

    fn record_node_log(&self, level: LogLevel, message: &str) {
        if let Some(r) = &self.recorder {
            let now = wall_ns();
            let topic = format!(
                "{}/log",
                keys::node_status(self.config.settings.prefix(), &self.config.node_name)
                    .trim_end_matches("/status")
            );
            let payload = log_json(level, &self.config.node_name, message, now);
            if !payload.is_empty() {
                r.record(&topic, schemas::FOXGLOVE_LOG, &payload, now, now);
            }
        }
    }

    /// The queue of `asset`'s worker, if this node runs it.
    fn queue_of(&self, asset: &str) -> Option<AssetQueue> {
        self.workers
            .lock()
            .ok()?
            .get(asset)
            .map(|w| w.queue.clone())
    }

    /// Starts the worker of `asset`, continuing from `state` when one was kept, as owner of
    /// ownership `epoch`.
    fn spawn_worker(
        self: &Arc<Self>,
        asset: &str,
        state: Option<&AssetState>,
        epoch: u64,
    ) -> std::io::Result<Worker> {
        let (queue, rx) = AssetQueue::new(self.config.queue_capacity, self.config.queue_bytes);
        let mut pipeline = self.new_monitor(asset)?;
        if let Some(s) = state {
            if let Err(e) = pipeline.restore(s) {
                tracing::error!(%asset, "retained state not restored, the asset starts afresh: {e}");
                self.record_node_log(
                    LogLevel::Error,
                    &format!("retained state of `{asset}` not restored, it starts afresh: {e}"),
                );
            }
        }
        pipeline.set_owner(&self.config.node_name, epoch);
        let status = Arc::new(Mutex::new(pipeline.status()));
        let s = self.clone();
        let (qs, st) = (queue.state.clone(), status.clone());
        let thread = std::thread::Builder::new()
            .name(format!("asset-{asset}"))
            .spawn(move || s.run_worker(pipeline, &rx, &qs, &st))?;
        tracing::info!(%asset, epoch, restored = state.is_some(), "monitoring an asset");
        Ok(Worker {
            queue,
            status,
            thread: Some(thread),
        })
    }

    /// The pipeline of `asset`: a drivetrain of the assets file, else the twin's stage.
    fn new_monitor(&self, asset: &str) -> std::io::Result<Box<dyn AssetMonitor>> {
        let spec = self
            .config
            .drivetrain_assets
            .as_ref()
            .and_then(|f| f.asset(asset).cloned());
        Ok(match spec {
            Some(spec) => Box::new(
                DrivetrainAsset::new(
                    spec,
                    self.config.settings.prefix(),
                    self.config.settings.limits(),
                )
                .map_err(|e| std::io::Error::other(e.to_string()))?,
            ),
            None => Box::new(AssetPipeline::new(
                asset,
                self.config.settings.clone(),
                self.banks.clone(),
            )),
        })
    }

    fn run_worker(
        &self,
        mut pipeline: Box<dyn AssetMonitor>,
        rx: &Receiver<Job>,
        queue: &QueueState,
        status: &Mutex<AssetStatus>,
    ) -> AssetCounters {
        let mut released = false;
        // The state as taken over, published and stored at once: every node learns the epoch.
        if pipeline.take_state_changed() {
            self.retain(pipeline.retained(wall_ns()));
        }
        while let Ok(job) = rx.recv() {
            queue.release(&job);
            if count_drops(pipeline.as_mut(), queue) {
                if let Ok(mut s) = status.lock() {
                    *s = pipeline.status();
                }
            }
            let mut arrived = None;
            let emitted = match job {
                Job::Frame(payload, encoding, at) => {
                    arrived = Some(at);
                    pipeline.on_frame_encoded(&payload, encoding)
                }
                Job::Oversize(size) => pipeline.on_oversize(size),
                Job::Command(CommandKind::Alarm, payload) => pipeline.on_command(&payload),
                Job::Command(CommandKind::Commission, payload) => {
                    pipeline.on_commission_command(&payload)
                }
                Job::Stop => break,
                Job::Release => {
                    released = true;
                    break;
                }
                Job::Adopt(state) => {
                    self.adopt(pipeline.as_mut(), &state);
                    Vec::new()
                }
            };
            self.deliver(pipeline.as_mut(), &emitted);
            if pipeline.take_state_changed() {
                self.retain(pipeline.retained(wall_ns()));
            }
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
        count_drops(pipeline.as_mut(), queue);
        let mut last = pipeline.retained(wall_ns());
        last.released = released;
        if released && pipeline.has_partial_window() {
            if let Ok(mut f) = self.fleet.lock() {
                f.windows_lost += 1;
            }
            tracing::info!(
                asset = pipeline.asset(),
                "handed over with a partly filled window, which is lost"
            );
        }
        self.retain(last);
        pipeline.counters()
    }

    fn deliver(&self, pipeline: &mut dyn AssetMonitor, emitted: &[Emitted]) {
        let now = wall_ns();
        let mut recorded = 0;
        for e in emitted {
            if e.payload.is_empty() {
                // Nothing is ever sent empty (a message that could not be serialised).
                pipeline.count_serialize_failure();
                tracing::error!(asset = pipeline.asset(), key = %e.key, schema = e.schema.name, "empty payload not sent");
                continue;
            }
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

    fn node_counters(&self) -> NodeCounters {
        NodeCounters {
            unknown_asset_frames: self.unknown_frames.load(Ordering::Relaxed),
            unknown_asset_commands: self.unknown_commands.load(Ordering::Relaxed),
            worker_spawn_failures: self.spawn_failures.load(Ordering::Relaxed),
            serialize_failures: self.serialize_failures.load(Ordering::Relaxed),
        }
    }

    fn node_status(&self, asset: Option<&str>) -> NodeStatus {
        let assets = self
            .workers
            .lock()
            .map(|w| {
                let mut v: Vec<AssetStatus> = w
                    .iter()
                    .filter(|(name, _)| asset.is_none_or(|a| a == name.as_str()))
                    .filter_map(|(_, worker)| {
                        let mut s = worker.status.lock().ok()?.clone();
                        pending_drops(&mut s.counters, &worker.queue.state);
                        Some(s)
                    })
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
            counters: self.node_counters(),
            fleet: self
                .fleet
                .lock()
                .ok()
                .map(|f| f.status(self.config.capacity)),
        }
    }

    fn answer_status(&self, query: &zenoh::query::Query) {
        let prefix = self.config.settings.prefix();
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
        let key = keys::node_status(self.config.settings.prefix(), &self.config.node_name);
        self.reply(query, &key, &self.node_status(None));
    }

    /// Answers `<prefix>/<asset>/commission` for every asset this node runs with commissioning.
    fn answer_commission(&self, query: &zenoh::query::Query) {
        let prefix = self.config.settings.prefix();
        let answers: Vec<CommissionStatus> = self
            .workers
            .lock()
            .map(|w| {
                w.values()
                    .filter_map(|worker| worker.status.lock().ok()?.commission.clone())
                    .collect()
            })
            .unwrap_or_default();
        for status in answers {
            let key = keys::commission(prefix, &status.asset);
            let Ok(k) = KeyExpr::try_from(key.as_str()) else {
                continue;
            };
            if query.key_expr().intersects(&k) {
                self.reply_json(query, &key, &status, schemas::COMMISSION_STATUS);
            }
        }
    }

    fn reply(&self, query: &zenoh::query::Query, key: &str, status: &NodeStatus) {
        self.reply_json(query, key, status, schemas::NODE_STATUS);
    }

    fn reply_json<T: serde::Serialize>(
        &self,
        query: &zenoh::query::Query,
        key: &str,
        status: &T,
        schema: schemas::SchemaDef,
    ) {
        let payload = match json_payload(status, &self.serialize_failures, key) {
            Ok(p) => p,
            Err(e) => {
                // The querier hears why instead of waiting for its timeout.
                if let Err(e) = query
                    .reply_err(format!("status on `{key}` could not be serialised: {e}"))
                    .wait()
                {
                    tracing::warn!(%key, "status error reply failed: {e}");
                }
                return;
            }
        };
        if let Err(e) = query
            .reply(key, payload)
            .encoding(json_encoding(schema))
            .wait()
        {
            tracing::warn!(%key, "status reply failed: {e}");
        }
    }
}

/// Counts into `pipeline` the drops the callbacks made since the last call; true if any.
fn count_drops(pipeline: &mut dyn AssetMonitor, queue: &QueueState) -> bool {
    let overload = queue.dropped_overload.swap(0, Ordering::AcqRel);
    let bytes = queue.dropped_bytes.swap(0, Ordering::AcqRel);
    let commands = queue.dropped_commands.swap(0, Ordering::AcqRel);
    for _ in 0..overload {
        pipeline.count_overload_drop();
    }
    for _ in 0..bytes {
        pipeline.count_byte_budget_drop();
    }
    for _ in 0..commands {
        pipeline.count_command_drop();
    }
    overload + bytes + commands > 0
}

/// Adds to `c` the drops the callbacks made that the worker has not counted yet.
fn pending_drops(c: &mut AssetCounters, queue: &QueueState) {
    let overload = queue.dropped_overload.load(Ordering::Acquire);
    let bytes = queue.dropped_bytes.load(Ordering::Acquire);
    c.received += overload + bytes;
    c.rejected += overload + bytes;
    c.dropped_overload += overload;
    c.dropped_byte_budget += bytes;
    c.dropped_commands += queue.dropped_commands.load(Ordering::Acquire);
}

/// `value` as JSON; a failure is counted in `failures` and logged with `key`, never sent empty.
fn json_payload<T: serde::Serialize>(
    value: &T,
    failures: &AtomicU64,
    key: &str,
) -> Result<Vec<u8>, serde_json::Error> {
    serde_json::to_vec(value).inspect_err(|e| {
        let n = failures.fetch_add(1, Ordering::Relaxed) + 1;
        tracing::error!(%key, failures = n, "message not sent: it cannot be serialised: {e}");
    })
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

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(bytes: usize) -> Job {
        Job::Frame(vec![b'x'; bytes], FrameEncoding::Json, Instant::now())
    }

    #[test]
    fn a_command_on_a_full_queue_is_dropped_and_counted_without_blocking() {
        let (queue, rx) = AssetQueue::new(2, usize::MAX);
        // Frames fill their share, commands the headroom; nobody drains the queue.
        assert_eq!(queue.offer_frame(frame(10)), Ok(()));
        assert_eq!(queue.offer_frame(frame(10)), Ok(()));
        assert_eq!(queue.offer_frame(frame(10)), Err(Refused::Frames));
        for _ in 0..COMMAND_HEADROOM {
            assert_eq!(
                queue.offer_command(CommandKind::Alarm, b"{}".to_vec()),
                Ok(()),
                "commands have room"
            );
        }
        let started = Instant::now();
        assert_eq!(
            queue.offer_command(CommandKind::Alarm, b"{}".to_vec()),
            Err(Refused::Commands)
        );
        assert!(started.elapsed() < std::time::Duration::from_millis(100));
        assert_eq!(queue.state.dropped_commands.load(Ordering::Relaxed), 1);
        assert_eq!(queue.state.dropped_overload.load(Ordering::Relaxed), 1);
        // Once the worker takes a job, the next command finds room.
        let job = rx.recv().expect("job");
        queue.state.release(&job);
        assert_eq!(
            queue.offer_command(CommandKind::Alarm, b"{}".to_vec()),
            Ok(())
        );
        drop(rx);
        assert_eq!(
            queue.offer_command(CommandKind::Alarm, b"{}".to_vec()),
            Err(Refused::Closed)
        );
    }

    #[test]
    fn frames_are_bounded_in_bytes_and_the_byte_drops_counted() {
        let (queue, rx) = AssetQueue::new(1000, 1000);
        assert_eq!(queue.offer_frame(frame(400)), Ok(()));
        assert_eq!(queue.offer_frame(frame(400)), Ok(()));
        // 800 held: 300 more would exceed the budget, 200 fit.
        assert_eq!(queue.offer_frame(frame(300)), Err(Refused::Bytes));
        assert_eq!(queue.offer_frame(frame(200)), Ok(()));
        assert_eq!(
            queue.offer_frame(Job::Oversize(1 << 30)),
            Ok(()),
            "a notice holds no bytes"
        );
        assert_eq!(queue.state.bytes.load(Ordering::Relaxed), 1000);
        assert_eq!(queue.state.frames.load(Ordering::Relaxed), 4);
        assert_eq!(queue.state.dropped_bytes.load(Ordering::Relaxed), 1);
        assert_eq!(queue.state.dropped_overload.load(Ordering::Relaxed), 0);
        for job in rx.try_iter() {
            queue.state.release(&job);
        }
        assert_eq!(queue.state.bytes.load(Ordering::Relaxed), 0);
        assert_eq!(queue.state.frames.load(Ordering::Relaxed), 0);
        // An empty queue always takes a frame, however large, so the asset moves on.
        assert_eq!(queue.offer_frame(frame(5000)), Ok(()));
        assert_eq!(queue.offer_frame(frame(1)), Err(Refused::Bytes));
        assert_eq!(queue.state.dropped_bytes.load(Ordering::Relaxed), 2);
    }

    #[test]
    fn the_drops_reach_the_asset_counters() {
        let settings = Arc::new(TwinSettings::default());
        let banks = Arc::new(BankCache::new(
            settings.signatures().clone(),
            std::env::temp_dir(),
        ));
        let mut pipeline = AssetPipeline::new("wt01", settings, banks);
        let q = QueueState::default();
        q.dropped_overload.store(2, Ordering::Relaxed);
        q.dropped_bytes.store(3, Ordering::Relaxed);
        q.dropped_commands.store(1, Ordering::Relaxed);
        let mut pending = pipeline.counters();
        pending_drops(&mut pending, &q);
        assert!(count_drops(&mut pipeline, &q));
        let c = pipeline.counters();
        assert_eq!(
            pending, c,
            "the status shows the drops before the worker counts them"
        );
        assert_eq!(
            (
                c.received,
                c.rejected,
                c.dropped_overload,
                c.dropped_byte_budget,
                c.dropped_commands
            ),
            (5, 5, 2, 3, 1)
        );
        assert!(!count_drops(&mut pipeline, &q), "counted once");
    }

    #[test]
    fn an_asset_whose_worker_does_not_start_is_not_registered() {
        let mut workers: HashMap<String, u32> = HashMap::new();
        let failures = AtomicU64::new(0);
        let r = register_worker(&mut workers, "wt01", &failures, || {
            Err(std::io::Error::other("no threads left"))
        });
        assert_eq!(r.expect_err("fails").to_string(), "no threads left");
        assert!(workers.is_empty());
        assert_eq!(failures.load(Ordering::Relaxed), 1);
        let r = register_worker(&mut workers, "wt01", &failures, || Ok(7));
        assert_eq!(r.ok(), Some(&7));
        assert_eq!(workers.get("wt01"), Some(&7));
        assert_eq!(failures.load(Ordering::Relaxed), 1);
    }

    struct Unserialisable;

    impl serde::Serialize for Unserialisable {
        fn serialize<S: serde::Serializer>(&self, _: S) -> Result<S::Ok, S::Error> {
            Err(serde::ser::Error::custom("refuses"))
        }
    }

    #[test]
    fn a_payload_that_cannot_be_serialised_is_counted_not_sent_empty() {
        let failures = AtomicU64::new(0);
        assert!(json_payload(&Unserialisable, &failures, "geartwin/wt01/status").is_err());
        assert_eq!(failures.load(Ordering::Relaxed), 1);
        let p = json_payload(&NodeCounters::default(), &failures, "k").expect("serialises");
        assert!(!p.is_empty());
        assert_eq!(failures.load(Ordering::Relaxed), 1);
    }
}
