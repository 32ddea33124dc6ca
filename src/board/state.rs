//! The board's picture of the fleet, built from the messages on the wire and nothing else: pure
//! (no I/O, no clock but the times it is given), so every rule here is tested on messages.

use std::collections::{BTreeMap, VecDeque};

use serde::Serialize;

use crate::alarm::{AlarmConfig, AlarmEvent, AlarmState, Level, Location};
use crate::diagnostics::signatures::DefectEstimate;
use crate::stream::messages::{AssetView, DiagnosisMessage, NodeStatus, TwinState};
use crate::stream::schemas::{self, SchemaDef};

/// Diagnoses kept per asset for the trends: two hours of 10 s windows.
pub const TREND_POINTS: usize = 720;
/// Alarm events kept per asset (its alarm history), and in the fleet's alarm list.
pub const EVENTS_KEPT: usize = 200;
/// Messages kept per asset for the MCAP download (`export`), at most.
pub const HISTORY_MESSAGES: usize = 20_000;
/// Payload bytes kept per asset for the MCAP download, at most (views are the large ones).
pub const HISTORY_BYTES: usize = 64 << 20;

/// What an asset's tile says, most urgent first (the fleet page sorts by it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Condition {
    /// A danger alarm is active (unacknowledged or acknowledged).
    Danger,
    /// An alert alarm is active.
    Alert,
    /// The sensor alarm is active.
    SensorFault,
    /// Diagnosed model-free: the signature bank of the operating point is still being built.
    PendingBank,
    /// Running, nothing active.
    Normal,
    /// Stopped or below the idle speed (the damage alarms are suppressed, no operating point).
    Idle,
    /// Nothing diagnosed yet.
    NoData,
}

impl Condition {
    /// The word shown (`normal`, `alert`, `danger`, `sensor fault`, `idle`, `pending bank`).
    pub fn label(self) -> &'static str {
        match self {
            Condition::Danger => "danger",
            Condition::Alert => "alert",
            Condition::SensorFault => "sensor fault",
            Condition::PendingBank => "pending bank",
            Condition::Normal => "normal",
            Condition::Idle => "idle",
            Condition::NoData => "no data",
        }
    }
}

/// Whether `state` is an active alarm (ISA-18.2 states B and C).
pub fn is_active(state: AlarmState) -> bool {
    matches!(state, AlarmState::Unacknowledged | AlarmState::Acknowledged)
}

/// Whether an operator can acknowledge an alarm in `state` (B and D).
pub fn needs_acknowledgement(state: AlarmState) -> bool {
    matches!(
        state,
        AlarmState::Unacknowledged | AlarmState::ReturnedUnacknowledged
    )
}

/// One alarm of an asset as the board shows it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AlarmRow {
    /// Asset id.
    pub asset: String,
    /// Wheel, pinion or sensor.
    pub location: Location,
    /// Alert or danger.
    pub level: Level,
    /// Its ISA-18.2 state now.
    pub state: AlarmState,
    /// Active (unacknowledged or acknowledged).
    pub active: bool,
    /// Can be acknowledged now.
    pub needs_acknowledgement: bool,
    /// Stream time of its latest change (ns); 0 when only the status told the state.
    pub since_ns: u64,
    /// Wall time the board learnt of that change (ns since the Unix epoch).
    pub since_wall_ns: u64,
    /// Severity (or HI) at the change.
    pub severity: f64,
    /// The set limit of the level.
    pub set_limit: f64,
    /// Why it changed (the node's words).
    pub reason: String,
    /// The operator of the change, for commands.
    pub user: Option<String>,
    /// The evidence of the change: features and the signature match.
    pub evidence: Option<serde_json::Value>,
}

/// One diagnosed window on the trend charts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrendPoint {
    /// End of the window (stream time, ns).
    pub time_ns: u64,
    /// Pinion severity S (absent unless the estimate is of the pinion).
    pub pinion_severity: Option<f64>,
    /// Wheel severity S.
    pub wheel_severity: Option<f64>,
    /// The estimate's band.
    pub severity_low: Option<f64>,
    /// The estimate's band.
    pub severity_high: Option<f64>,
    /// Health indicator against the baseline (absent without one).
    pub health_indicator: Option<f64>,
    /// Pinion speed of the window (rpm).
    pub pinion_rpm: Option<f64>,
}

/// A message kept for the MCAP download.
#[derive(Debug, Clone, PartialEq)]
pub struct KeptMessage {
    /// Zenoh key (the MCAP topic).
    pub topic: String,
    /// Its schema.
    pub schema: SchemaDef,
    /// JSON payload.
    pub payload: Vec<u8>,
    /// Wall time the board received it (ns).
    pub received_ns: u64,
}

/// Everything the board knows of one asset.
#[derive(Debug, Clone, Default)]
pub struct AssetBoard {
    /// Asset id.
    pub asset: String,
    /// The node that diagnoses it, and its ownership epoch.
    pub node: Option<String>,
    /// Ownership epoch.
    pub ownership_epoch: Option<u64>,
    /// The latest diagnosis.
    pub diagnosis: Option<DiagnosisMessage>,
    /// The latest twin state.
    pub twin: Option<TwinState>,
    /// The latest view.
    pub view: Option<AssetView>,
    /// Alarms by (location, level).
    pub alarms: BTreeMap<(Location, Level), AlarmRow>,
    /// The trends, oldest first.
    pub trend: VecDeque<TrendPoint>,
    /// Its alarm history, oldest first.
    pub events: VecDeque<AlarmEvent>,
    /// Recent messages, oldest first, for the download.
    pub history: VecDeque<KeptMessage>,
    history_bytes: usize,
    /// +1 at every change (the live updates send an asset when this moved).
    pub version: u64,
}

impl AssetBoard {
    /// What the tile says: the most urgent active alarm, else the diagnosis' state.
    pub fn condition(&self) -> Condition {
        let active = |loc: &dyn Fn(&Location) -> bool, level: Level| {
            self.alarms
                .values()
                .any(|a| loc(&a.location) && a.level == level && a.active)
        };
        let damage = |l: &Location| *l != Location::Sensor;
        if active(&damage, Level::Danger) {
            return Condition::Danger;
        }
        if active(&damage, Level::Alert) {
            return Condition::Alert;
        }
        if active(&|l| *l == Location::Sensor, Level::Alert)
            || active(&|l| *l == Location::Sensor, Level::Danger)
        {
            return Condition::SensorFault;
        }
        let Some(d) = &self.diagnosis else {
            return Condition::NoData;
        };
        if d.operating_point.pinion_rpm.is_none()
            || self
                .alarms
                .values()
                .filter(|a| a.location != Location::Sensor)
                .any(|a| a.state == AlarmState::Suppressed)
                && d.defect.is_none()
        {
            return Condition::Idle;
        }
        if d.model_pending {
            return Condition::PendingBank;
        }
        Condition::Normal
    }

    /// The latest defect estimate.
    pub fn defect(&self) -> Option<&DefectEstimate> {
        self.diagnosis.as_ref().and_then(|d| d.defect.as_ref())
    }

    /// The latest health indicator.
    pub fn health_indicator(&self) -> Option<f64> {
        self.diagnosis
            .as_ref()
            .and_then(|d| d.details.as_ref())
            .and_then(|d| d.health_indicator)
    }

    /// The oldest change among the active alarms (stream ns), for the alarm's age.
    pub fn oldest_active_since_wall_ns(&self) -> Option<u64> {
        self.alarms
            .values()
            .filter(|a| a.active || a.needs_acknowledgement)
            .map(|a| a.since_wall_ns)
            .min()
    }

    fn keep(&mut self, message: KeptMessage) {
        self.history_bytes += message.payload.len();
        self.history.push_back(message);
        while self.history.len() > HISTORY_MESSAGES || self.history_bytes > HISTORY_BYTES {
            match self.history.pop_front() {
                Some(m) => self.history_bytes -= m.payload.len(),
                None => break,
            }
        }
    }
}

/// Why a message was not taken.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum IngestError {
    /// The payload is not the message its key says.
    #[error("`{key}`: not a {schema} message: {reason}")]
    Malformed {
        /// Key it arrived on.
        key: String,
        /// The schema expected there.
        schema: &'static str,
        /// The decoder's words.
        reason: String,
    },
    /// The message names another asset than its key.
    #[error("`{key}` carries a message of asset `{asset}`")]
    WrongAsset {
        /// Key it arrived on.
        key: String,
        /// The asset inside.
        asset: String,
    },
}

/// The board's picture of every asset, and the fleet's recent alarm events.
#[derive(Debug, Clone, Default)]
pub struct BoardState {
    assets: BTreeMap<String, AssetBoard>,
    /// The alarm limits the node runs with (for the trend charts).
    limits: AlarmConfig,
    /// Every asset's events, newest last.
    events: VecDeque<AlarmEvent>,
    /// Messages refused, by reason.
    refused: u64,
    version: u64,
}

impl BoardState {
    /// An empty board for nodes running the alarm `limits`.
    pub fn new(limits: AlarmConfig) -> Self {
        Self {
            limits,
            ..Self::default()
        }
    }

    /// The alarm limits.
    pub fn limits(&self) -> &AlarmConfig {
        &self.limits
    }

    /// +1 at every change the fleet page shows (any message but a twin state).
    pub fn version(&self) -> u64 {
        self.version
    }

    /// Messages refused so far.
    pub fn refused(&self) -> u64 {
        self.refused
    }

    /// The assets, by name.
    pub fn assets(&self) -> &BTreeMap<String, AssetBoard> {
        &self.assets
    }

    /// One asset.
    pub fn asset(&self, name: &str) -> Option<&AssetBoard> {
        self.assets.get(name)
    }

    /// The fleet's recent alarm events, newest last.
    pub fn events(&self) -> &VecDeque<AlarmEvent> {
        &self.events
    }

    /// The assets sorted by urgency: condition, then an alarm waiting for acknowledgement,
    /// then the oldest alarm, then severity (highest first), then name.
    pub fn by_urgency(&self) -> Vec<&AssetBoard> {
        let mut v: Vec<&AssetBoard> = self.assets.values().collect();
        v.sort_by(|a, b| {
            let waiting = |x: &AssetBoard| !x.alarms.values().any(|r| r.needs_acknowledgement);
            let age = |x: &AssetBoard| x.oldest_active_since_wall_ns().unwrap_or(u64::MAX);
            let severity = |x: &AssetBoard| x.defect().map_or(0.0, |d| d.severity);
            a.condition()
                .cmp(&b.condition())
                .then(waiting(a).cmp(&waiting(b)))
                .then(age(a).cmp(&age(b)))
                .then(severity(b).total_cmp(&severity(a)))
                .then(a.asset.cmp(&b.asset))
        });
        v
    }

    /// Takes one message received on `key` at wall time `now_ns`: diagnosis, twin state, alarm
    /// event or view (by the key's last part), JSON.
    pub fn ingest(
        &mut self,
        prefix: &str,
        key: &str,
        payload: &[u8],
        now_ns: u64,
    ) -> Result<(), IngestError> {
        let r = self.ingest_inner(prefix, key, payload, now_ns);
        if r.is_err() {
            self.refused += 1;
        }
        r
    }

    fn ingest_inner(
        &mut self,
        prefix: &str,
        key: &str,
        payload: &[u8],
        now_ns: u64,
    ) -> Result<(), IngestError> {
        let Some(asset) = crate::stream::keys::asset_of(prefix, key) else {
            return Ok(());
        };
        let asset = asset.to_string();
        let leaf = key.rsplit('/').next().unwrap_or_default();
        let schema = match leaf {
            "diagnosis" => schemas::DIAGNOSIS,
            "twin" => schemas::TWIN_STATE,
            "alarm" => schemas::ALARM_EVENT,
            "view" => schemas::ASSET_VIEW,
            _ => return Ok(()),
        };
        let malformed = |e: serde_json::Error| IngestError::Malformed {
            key: key.to_string(),
            schema: schema.name,
            reason: e.to_string(),
        };
        let wrong = |inside: &str| IngestError::WrongAsset {
            key: key.to_string(),
            asset: inside.to_string(),
        };
        match leaf {
            "diagnosis" => {
                let d: DiagnosisMessage = serde_json::from_slice(payload).map_err(malformed)?;
                if d.asset != asset {
                    return Err(wrong(&d.asset));
                }
                let a = self.entry(&asset);
                a.node = d.node.clone().or(a.node.take());
                a.ownership_epoch = d.ownership_epoch.or(a.ownership_epoch);
                a.trend.push_back(trend_point(&d));
                while a.trend.len() > TREND_POINTS {
                    a.trend.pop_front();
                }
                a.diagnosis = Some(d);
            }
            "twin" => {
                let t: TwinState = serde_json::from_slice(payload).map_err(malformed)?;
                if t.asset != asset {
                    return Err(wrong(&t.asset));
                }
                self.entry(&asset).twin = Some(t);
            }
            "view" => {
                let v: AssetView = serde_json::from_slice(payload).map_err(malformed)?;
                if v.asset != asset {
                    return Err(wrong(&v.asset));
                }
                self.entry(&asset).view = Some(v);
            }
            _ => {
                let e: AlarmEvent = serde_json::from_slice(payload).map_err(malformed)?;
                if e.asset != asset {
                    return Err(wrong(&e.asset));
                }
                self.apply_event(e, now_ns);
            }
        }
        let a = self.entry(&asset);
        a.keep(KeptMessage {
            topic: key.to_string(),
            schema,
            payload: payload.to_vec(),
            received_ns: now_ns,
        });
        a.version += 1;
        // Twin states come with every frame and show on the asset page only: the fleet's
        // version moves with what the fleet page shows.
        if leaf != "twin" {
            self.version += 1;
        }
        Ok(())
    }

    fn apply_event(&mut self, e: AlarmEvent, now_ns: u64) {
        let evidence = serde_json::to_value(&e.evidence).ok();
        let a = self.entry(&e.asset);
        a.node = e.node.clone().or(a.node.take());
        a.alarms.insert(
            (e.location.clone(), e.level),
            AlarmRow {
                asset: e.asset.clone(),
                location: e.location.clone(),
                level: e.level,
                state: e.state,
                active: is_active(e.state),
                needs_acknowledgement: needs_acknowledgement(e.state),
                since_ns: e.time_ns,
                since_wall_ns: now_ns,
                severity: e.severity,
                set_limit: e.set_limit,
                reason: e.reason.clone(),
                user: e.user.clone(),
                evidence,
            },
        );
        a.events.push_back(e.clone());
        while a.events.len() > EVENTS_KEPT {
            a.events.pop_front();
        }
        self.events.push_back(e);
        while self.events.len() > EVENTS_KEPT {
            self.events.pop_front();
        }
    }

    /// Takes the node's answer to `<prefix>/*/status`: the alarm states as they are now (an
    /// alarm whose state differs from the board's is updated, as a board started after the
    /// change never heard its event), the owner, and assets not yet seen.
    pub fn apply_status(&mut self, status: &NodeStatus, now_ns: u64) {
        for s in &status.assets {
            let limits = self.limits;
            let a = self.entry(&s.asset);
            let mut changed = false;
            if s.node.is_some() && a.node != s.node {
                a.node = s.node.clone();
                a.ownership_epoch = s.ownership_epoch;
                changed = true;
            }
            for alarm in &s.alarms {
                let row = a
                    .alarms
                    .entry((alarm.location.clone(), alarm.level))
                    .or_insert_with(|| AlarmRow {
                        asset: s.asset.clone(),
                        location: alarm.location.clone(),
                        level: alarm.level,
                        state: AlarmState::Normal,
                        active: false,
                        needs_acknowledgement: false,
                        since_ns: 0,
                        since_wall_ns: now_ns,
                        severity: 0.0,
                        set_limit: set_limit(&limits, &alarm.location, alarm.level),
                        reason: String::new(),
                        user: None,
                        evidence: None,
                    });
                if row.state != alarm.state {
                    row.state = alarm.state;
                    row.active = is_active(alarm.state);
                    row.needs_acknowledgement = needs_acknowledgement(alarm.state);
                    row.since_wall_ns = now_ns;
                    row.reason = "state read from the node's status".into();
                    changed = true;
                }
            }
            if changed {
                a.version += 1;
                self.version += 1;
            }
        }
    }

    fn entry(&mut self, asset: &str) -> &mut AssetBoard {
        self.assets
            .entry(asset.to_string())
            .or_insert_with(|| AssetBoard {
                asset: asset.to_string(),
                ..AssetBoard::default()
            })
    }
}

/// The set limit of an alarm under `limits`.
pub fn set_limit(limits: &AlarmConfig, location: &Location, level: Level) -> f64 {
    let l = match location {
        Location::Wheel => &limits.wheel,
        Location::Pinion => &limits.pinion,
        Location::Component(_) => &limits.component,
        Location::Sensor => return limits.sensor.set_limit,
    };
    match level {
        Level::Alert => l.alert.set_limit,
        Level::Danger => l.danger.set_limit,
    }
}

fn trend_point(d: &DiagnosisMessage) -> TrendPoint {
    use crate::model::DefectGear;
    let of = |gear: DefectGear| {
        d.defect
            .as_ref()
            .filter(|e| e.location == gear)
            .map(|e| e.severity)
    };
    TrendPoint {
        time_ns: d.time_ns,
        pinion_severity: of(DefectGear::Pinion),
        wheel_severity: of(DefectGear::Wheel),
        severity_low: d.defect.as_ref().map(|e| e.severity_low),
        severity_high: d.defect.as_ref().map(|e| e.severity_high),
        health_indicator: d.details.as_ref().and_then(|x| x.health_indicator),
        pinion_rpm: d.operating_point.pinion_rpm,
    }
}

#[cfg(test)]
mod tests;
