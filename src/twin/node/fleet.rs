//! The node's part in a fleet (issue 12): membership through liveliness tokens, ownership of the
//! assets by [`crate::twin::fleet::assignment`], and the retained state of every asset, kept by
//! every node and continued by whoever takes an asset over.
//!
//! - Every node holds the token `<prefix>/@fleet/<node>/<capacity>` and watches the others'
//!   (a liveliness subscriber with history). A token that goes (a stop, a SIGKILL that closes the
//!   link, a link lost for the Zenoh lease) removes the member; its assets are reassigned at
//!   once on every survivor.
//! - Every node learns the assets from the frames on `<prefix>/*/vibration` and from retained
//!   states, and computes the same owner for each. Only the owner runs the asset's pipeline; the
//!   others ignore its frames and commands (counted).
//! - The owner publishes the asset's [`AssetState`] on `<prefix>/<asset>/state` at every change
//!   (alarm event, command, diagnosis); every node keeps the newest of each asset in memory and,
//!   with a state folder, on disk, and answers queries on `<prefix>/*/state` with what it keeps.
//!   A node that takes an asset continues from the newest it kept, with the epoch one above.

use std::collections::HashMap;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use zenoh::key_expr::KeyExpr;
use zenoh::sample::SampleKind;
use zenoh::Wait;

use super::{wall_ns, Job, Shared};
use crate::record::foxglove::LogLevel;
use crate::stream::keys;
use crate::stream::messages::{FleetStatus, GainedAsset, OwnershipChange, SCHEMA_VERSION};
use crate::stream::schemas;
use crate::stream::session::{json_encoding, put_json, Qos};
use crate::twin::fleet::view::{FleetView, Seen};
use crate::twin::retained::AssetState;

/// How long a starting node waits for the current members and states to answer.
pub const STARTUP_QUERY: Duration = Duration::from_secs(2);

/// The share of a core one single-channel asset takes at real rate, as `geartwin bench --twin 1`
/// measured it (3.1 %, AMD EPYC Zen 3, 2 vCPUs, 2026-12-19); the default capacity keeps a fifth
/// of the cores free.
pub const MEASURED_CORE_SHARE_PER_CHANNEL: f64 = 0.031;

/// The default capacity of a node: 80 % of its cores over the measured cost of an asset of
/// `channels` channels, at least one.
pub fn default_capacity(channels: usize) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    ((0.8 * cores as f64) / (MEASURED_CORE_SHARE_PER_CHANNEL * channels.max(1) as f64))
        .floor()
        .max(1.0) as usize
}

/// What the fleet side of a node holds.
pub(super) struct FleetState {
    pub(super) view: FleetView,
    /// The newest retained state heard of each asset.
    pub(super) kept: HashMap<String, AssetState>,
    /// The first assignment was made (later gains are handovers).
    pub(super) started: bool,
    pub(super) other_frames: u64,
    pub(super) handovers_in: u64,
    pub(super) handovers_out: u64,
    pub(super) windows_lost: u64,
}

impl FleetState {
    pub(super) fn new(node: &str, capacity: usize, max_assets: usize) -> Self {
        Self {
            view: FleetView::new(node, capacity, max_assets),
            kept: HashMap::new(),
            started: false,
            other_frames: 0,
            handovers_in: 0,
            handovers_out: 0,
            windows_lost: 0,
        }
    }

    /// Keeps `state` if it is newer than what is kept of its asset; true when kept.
    pub(super) fn keep(&mut self, state: AssetState) -> bool {
        match self.kept.get(&state.asset) {
            Some(old) if !state.is_newer_than(old) => false,
            _ => {
                self.kept.insert(state.asset.clone(), state);
                true
            }
        }
    }

    pub(super) fn status(&self, capacity: usize) -> FleetStatus {
        FleetStatus {
            capacity,
            members: self.view.members().into_iter().map(|m| m.node).collect(),
            owned: self.view.owned().len(),
            known_assets: self.view.known_assets(),
            unowned: self.view.unowned().iter().take(100).cloned().collect(),
            unowned_count: self.view.unowned().len(),
            refused_asset_names: self.view.refused(),
            frames_for_other_owners: self.other_frames,
            handovers_in: self.handovers_in,
            handovers_out: self.handovers_out,
            windows_lost_in_handovers: self.windows_lost,
        }
    }
}

/// What a frame's asset is to this node.
pub(super) enum Ownership {
    /// This node owns it (its worker exists now).
    Mine,
    /// Another node owns it, or nobody has room.
    Elsewhere,
    /// A new name beyond what the node may know.
    Refused,
}

impl Shared {
    /// Loads the state folder into the kept states and the view (damaged files are reported).
    pub(super) fn load_retained(&self) {
        let Some(dir) = &self.state_dir else {
            return;
        };
        let (states, problems) = dir.load_all();
        for p in problems {
            tracing::error!("{p}");
            self.record_node_log(LogLevel::Error, &p.to_string());
        }
        let n = states.len();
        if let Ok(mut f) = self.fleet.lock() {
            for s in states {
                f.view.see_asset(&s.asset);
                f.keep(s);
            }
        }
        if n > 0 {
            tracing::info!(states = n, dir = %dir.path().display(), "retained asset states read back");
        }
    }

    /// The members and retained states the network has now (a starting node's first view).
    pub(super) fn query_fleet(&self) {
        let prefix = self.config.settings.prefix();
        if let Ok(replies) = self
            .session
            .liveliness()
            .get(keys::all_fleet_members(prefix))
            .timeout(STARTUP_QUERY)
            .wait()
        {
            while let Ok(reply) = replies.recv() {
                if let Ok(sample) = reply.result() {
                    self.on_member(sample.key_expr().as_str(), SampleKind::Put);
                }
            }
        }
        if let Ok(replies) = self
            .session
            .get(keys::every_asset(prefix, "state"))
            .timeout(STARTUP_QUERY)
            .wait()
        {
            while let Ok(reply) = replies.recv() {
                if let Ok(sample) = reply.result() {
                    self.on_state_payload(&sample.payload().to_bytes());
                }
            }
        }
    }

    /// A member's token appeared (`Put`) or went (`Delete`); the reason to rebalance, when the
    /// view changed.
    pub(super) fn on_member(&self, key: &str, kind: SampleKind) -> Option<String> {
        let prefix = self.config.settings.prefix();
        let Some((node, capacity)) = keys::member_of(prefix, key) else {
            tracing::warn!(%key, "malformed fleet token ignored");
            return None;
        };
        let changed = self.fleet.lock().is_ok_and(|mut f| match kind {
            SampleKind::Put => f.view.join(node, capacity),
            SampleKind::Delete => f.view.leave(node),
        });
        if !changed {
            return None;
        }
        let what = match kind {
            SampleKind::Put => "joined",
            SampleKind::Delete => "left",
        };
        tracing::info!(member = node, capacity, "fleet member {what}");
        Some(format!("member {what}: {node}"))
    }

    /// A retained state heard (published, or a reply to the start-up query), kept and stored
    /// when it is newer; the asset's name when it is new to the view (the caller rebalances).
    pub(super) fn on_state_payload(&self, payload: &[u8]) -> Option<String> {
        let state: AssetState = match serde_json::from_slice(payload) {
            Ok(s) => s,
            Err(e) => {
                tracing::warn!("retained state refused: {e}");
                return None;
            }
        };
        if state.version != crate::twin::retained::STATE_VERSION
            || !keys::is_valid_asset(&state.asset)
            || state.alarms.iter().any(|a| a.check().is_err())
        {
            tracing::warn!(asset = %state.asset, version = state.version, "retained state refused: wrong version, asset name or alarm state");
            return None;
        }
        let me = self.config.node_name.as_str();
        let Ok(mut f) = self.fleet.lock() else {
            return None;
        };
        if f.view.owned().contains(&state.asset) {
            // This node runs the asset; another's copy counts only when it is newer than what
            // the worker runs on (the previous owner's last word, or a copy this node did not
            // have when it took the asset): then the worker continues from it.
            let behind = state.node != me
                && f.kept
                    .get(&state.asset)
                    .is_none_or(|mine| state.is_newer_than(mine));
            drop(f);
            if behind {
                self.hand_to_worker(state);
            }
            return None;
        }
        let new_asset = f.view.see_asset(&state.asset) == Seen::New;
        let asset = state.asset.clone();
        let kept = f.keep(state.clone());
        drop(f);
        if kept && state.node != me {
            self.store_state(&state);
        }
        new_asset.then_some(asset)
    }

    /// Sends a newer state of an owned asset to its worker, never blocking (a full queue loses
    /// it, logged: the worker keeps running on its own).
    fn hand_to_worker(&self, state: AssetState) {
        let asset = state.asset.clone();
        let tx = self
            .workers
            .lock()
            .ok()
            .and_then(|w| w.get(&asset).map(|w| w.queue.tx.clone()));
        if let Some(tx) = tx {
            if tx.try_send(Job::Adopt(Box::new(state))).is_err() {
                tracing::warn!(%asset, "a newer retained state was not adopted: the asset's queue is full");
            }
        }
    }

    /// Continues `pipeline` from a newer retained state heard from another node.
    pub(super) fn adopt(
        &self,
        pipeline: &mut dyn crate::twin::monitor::AssetMonitor,
        state: &AssetState,
    ) {
        let asset = pipeline.asset().to_string();
        match pipeline.restore(state) {
            Ok(()) => {
                tracing::info!(%asset, from = %state.node, revision = state.revision, "continuing from a newer retained state");
                if pipeline.take_state_changed() {
                    self.retain(pipeline.retained(wall_ns()));
                }
            }
            Err(e) => tracing::error!(%asset, "a newer retained state could not be adopted: {e}"),
        }
    }

    /// A starting node listens for [`super::NodeConfig::settle`], asks for the states again
    /// (the nodes started with it answer now), and publishes the copies it holds that are
    /// newer than what the fleet answered, so their owners continue from them.
    pub(super) fn settle(&self) {
        let settle = self.config.settle;
        if settle.is_zero() {
            return;
        }
        let before: HashMap<String, (u64, u64)> = self
            .fleet
            .lock()
            .map(|f| {
                f.kept
                    .iter()
                    .map(|(a, s)| (a.clone(), (s.revision, s.saved_ns)))
                    .collect()
            })
            .unwrap_or_default();
        std::thread::sleep(settle);
        self.query_fleet();
        // What nobody answered with a newer copy of may be newer than what its owner runs on.
        let ours: Vec<AssetState> = self
            .fleet
            .lock()
            .map(|f| {
                f.kept
                    .values()
                    .filter(|s| before.get(&s.asset) == Some(&(s.revision, s.saved_ns)))
                    .cloned()
                    .collect()
            })
            .unwrap_or_default();
        let prefix = self.config.settings.prefix();
        for s in ours {
            let key = keys::asset_state(prefix, &s.asset);
            if let Ok(payload) = serde_json::to_vec(&s) {
                if let Err(e) = put_json(
                    &self.session,
                    &key,
                    schemas::ASSET_STATE,
                    payload,
                    Qos::Events,
                ) {
                    tracing::warn!("{e}");
                }
            }
        }
    }

    /// Writes `state` to the state folder, if there is one; a failure is logged, not fatal.
    pub(super) fn store_state(&self, state: &AssetState) {
        if let Some(dir) = &self.state_dir {
            if let Err(e) = dir.store(state) {
                tracing::error!("{e}");
                self.record_node_log(LogLevel::Error, &e.to_string());
            }
        }
    }

    /// Keeps, stores and publishes the owner's state of an asset.
    pub(super) fn retain(&self, state: AssetState) {
        self.store_state(&state);
        let key = keys::asset_state(self.config.settings.prefix(), &state.asset);
        self.record_and_publish(&key, schemas::ASSET_STATE, &state);
        if let Ok(mut f) = self.fleet.lock() {
            f.keep(state);
        }
    }

    /// Answers a query on `<prefix>/*/state` with the kept states it matches.
    pub(super) fn answer_state(&self, query: &zenoh::query::Query) {
        let prefix = self.config.settings.prefix();
        let states: Vec<AssetState> = self
            .fleet
            .lock()
            .map(|f| f.kept.values().cloned().collect())
            .unwrap_or_default();
        for s in states {
            let key = keys::asset_state(prefix, &s.asset);
            let Ok(k) = KeyExpr::try_from(key.as_str()) else {
                continue;
            };
            if !query.key_expr().intersects(&k) {
                continue;
            }
            let Ok(payload) = serde_json::to_vec(&s) else {
                continue;
            };
            if let Err(e) = query
                .reply(&key, payload)
                .encoding(json_encoding(schemas::ASSET_STATE))
                .wait()
            {
                tracing::warn!(%key, "state reply failed: {e}");
            }
        }
    }

    /// Where `asset`'s frames go: this node (its worker is started if it takes the asset now),
    /// another, or nowhere.
    pub(super) fn ownership_of(self: &Arc<Self>, asset: &str) -> Ownership {
        let seen = match self.fleet.lock() {
            Ok(mut f) => f.view.see_asset(asset),
            Err(_) => return Ownership::Refused,
        };
        match seen {
            Seen::Refused => return Ownership::Refused,
            Seen::New => self.rebalance(&format!("new asset: {asset}")),
            Seen::Known => {}
        }
        let mine = self
            .fleet
            .lock()
            .is_ok_and(|f| f.view.owned().contains(asset));
        let running = self.workers.lock().is_ok_and(|w| w.contains_key(asset));
        if mine && running {
            Ownership::Mine
        } else {
            if let Ok(mut f) = self.fleet.lock() {
                f.other_frames += 1;
            }
            Ownership::Elsewhere
        }
    }

    /// Whether another node owns `asset` (its commands are not for this node).
    pub(super) fn owned_elsewhere(&self, asset: &str) -> bool {
        self.fleet
            .lock()
            .is_ok_and(|f| f.view.knows(asset) && !f.view.owned().contains(asset))
    }

    /// Recomputes the assignment after a change of the view; starts the gained assets' workers
    /// from their kept states, releases the lost ones, and publishes what changed.
    pub(super) fn rebalance(self: &Arc<Self>, reason: &str) {
        let Ok(_serial) = self.rebalancing.lock() else {
            return;
        };
        let me = self.config.node_name.clone();
        let (r, gained, members, first) = {
            let Ok(mut f) = self.fleet.lock() else {
                return;
            };
            let r = f.view.rebalance();
            let first = !f.started;
            f.started = true;
            if r.is_empty() && !first {
                return;
            }
            let gained: Vec<(String, Option<AssetState>)> = r
                .gained
                .iter()
                .map(|a| (a.clone(), f.kept.get(a).cloned()))
                .collect();
            if !first {
                f.handovers_in += gained.iter().filter(|(_, s)| s.is_some()).count() as u64;
                // Taken from a node that did not hand it over (it died or lost its link): the
                // window it was filling is lost, at most one per asset; counted as one.
                f.windows_lost += gained
                    .iter()
                    .filter(|(_, s)| s.as_ref().is_some_and(|s| !s.released))
                    .count() as u64;
            }
            f.handovers_out += r.lost.len() as u64;
            let members: Vec<String> = f.view.members().into_iter().map(|m| m.node).collect();
            (r, gained, members, first)
        };
        let mut taken = Vec::new();
        for (asset, state) in gained {
            let epoch = state.as_ref().map_or(1, |s| s.epoch + 1);
            let previous_node = state.as_ref().map(|s| s.node.clone());
            if self.start_owned(&asset, state, epoch) {
                taken.push(GainedAsset {
                    asset,
                    epoch,
                    previous_node,
                });
            }
        }
        for asset in &r.lost {
            self.release(asset);
        }
        if !r.unowned.is_empty() {
            let n = r.unowned.len();
            tracing::warn!(
                unowned = n,
                "{n} assets have no owner: every fleet member is at capacity (first: {})",
                r.unowned[0]
            );
            self.record_node_log(
                LogLevel::Warning,
                &format!(
                    "{n} assets have no owner, every fleet member is at capacity: {}",
                    r.unowned
                        .iter()
                        .take(20)
                        .cloned()
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            );
        }
        if taken.is_empty() && r.lost.is_empty() && !first {
            return;
        }
        let change = OwnershipChange {
            schema_version: SCHEMA_VERSION,
            node: me,
            time_ns: wall_ns(),
            reason: reason.to_string(),
            members,
            gained: taken,
            lost: r.lost.clone(),
            unowned: r.unowned.clone(),
            // The released workers count theirs as they finish (in the node status).
            windows_lost: 0,
        };
        tracing::info!(
            reason,
            gained = change.gained.len(),
            lost = change.lost.len(),
            "ownership: {}",
            change
                .gained
                .iter()
                .map(|g| format!("+{}@{}", g.asset, g.epoch))
                .chain(change.lost.iter().map(|a| format!("-{a}")))
                .collect::<Vec<_>>()
                .join(" ")
        );
        self.publish_ownership(&change);
    }

    fn publish_ownership(&self, change: &OwnershipChange) {
        let key = keys::ownership(self.config.settings.prefix(), &change.node);
        self.record_and_publish(&key, schemas::OWNERSHIP_CHANGE, change);
    }

    /// Records `message` (when recording) and puts it on `key` with the events' QoS; one that
    /// cannot be serialised is counted and logged, never sent empty.
    fn record_and_publish<T: serde::Serialize>(
        &self,
        key: &str,
        schema: crate::stream::schemas::SchemaDef,
        message: &T,
    ) {
        let payload = match serde_json::to_vec(message) {
            Ok(p) => p,
            Err(e) => {
                self.serialize_failures.fetch_add(1, Ordering::Relaxed);
                tracing::error!(%key, schema = schema.name, "not published: it cannot be serialised: {e}");
                return;
            }
        };
        if let Some(r) = &self.recorder {
            let now = wall_ns();
            r.record(key, schema, &payload, now, now);
        }
        if let Err(e) = put_json(&self.session, key, schema, payload, Qos::Events) {
            tracing::warn!("{e}");
        }
    }

    /// Starts the worker of an asset this node takes; false when its thread did not start.
    fn start_owned(self: &Arc<Self>, asset: &str, state: Option<AssetState>, epoch: u64) -> bool {
        let Ok(mut workers) = self.workers.lock() else {
            return false;
        };
        if workers.contains_key(asset) {
            return true;
        }
        match super::register_worker(&mut workers, asset, &self.spawn_failures, || {
            self.spawn_worker(asset, state.as_ref(), epoch)
        }) {
            Ok(_) => true,
            Err(e) => {
                self.record_node_log(
                    LogLevel::Error,
                    &format!("asset `{asset}` not monitored: its worker thread did not start: {e}"),
                );
                false
            }
        }
    }

    /// Gives an asset up: its worker finishes what it queued, publishes its state as released
    /// and stops, on a thread of its own (never in a Zenoh callback).
    fn release(self: &Arc<Self>, asset: &str) {
        let worker = self.workers.lock().ok().and_then(|mut w| w.remove(asset));
        let Some(mut worker) = worker else {
            return;
        };
        let s = self.clone();
        let name = asset.to_string();
        let spawned = std::thread::Builder::new()
            .name(format!("release-{asset}"))
            .spawn(move || {
                let _ = worker.queue.tx.send(Job::Release);
                if let Some(t) = worker.thread.take() {
                    match t.join() {
                        Ok(c) => {
                            if let Ok(mut r) = s.released.lock() {
                                r.push((name, c));
                            }
                        }
                        Err(_) => tracing::error!(asset = %name, "asset worker panicked"),
                    }
                }
            });
        if let Err(e) = spawned {
            tracing::error!(%asset, "the released asset's worker could not be stopped: {e}");
        }
    }
}
