//! The alarm state machine (ISA-18.2 / IEC 62682, as OPC UA Part 9 models them): pure logic, no
//! I/O and no clock; every time is the caller's `time_ns`.
//!
//! Every asset has five alarms ([`AlarmKey::ALL`]): wheel and pinion damage at `alert` and
//! `danger`, evaluated on one scalar per location (the model-based severity S, or the normalised
//! health indicator, see [`AlarmConfig::health_indicator`]), and the sensor-fault alarm.
//!
//! - Level evaluation ([`level`]): raise on k of the last n records at or above the set limit,
//!   clear below `clear_fraction · set_limit` held for the off-delay; the deadband in between
//!   changes nothing.
//! - States ([`state`]): normal, unacknowledged, acknowledged, returned_unacknowledged, and the
//!   covers shelved, suppressed, out_of_service. Damage alarms latch by default: cleared while
//!   unacknowledged they stay `unacknowledged` until acknowledged, and that acknowledgement
//!   returns them to `normal`; acknowledged while active they return to `normal` once the
//!   condition has cleared for the off-delay.
//! - Suppression by design: a sensor fault or running out of the operating bins suppresses the
//!   damage alarms for that record; idling suppresses every alarm. A suppressed alarm does not
//!   evaluate and raises no event; when suppression ends it re-evaluates from an empty
//!   persistence window.
//! - Every change of the shown state is one [`AlarmEvent`]; invalid commands return an
//!   [`AlarmError`] and change nothing; the node measures chattering and floods ([`quality`]).

pub mod command;
pub mod config;
pub mod error;
pub mod event;
pub mod input;
pub mod level;
pub mod quality;
pub mod snapshot;
pub mod state;
pub mod types;

#[cfg(test)]
mod tests;

use std::collections::BTreeMap;

pub use command::{AlarmCommand, CommandAction, ShelveRequest};
pub use config::{AlarmConfig, LevelConfig, LocationLimits, QualityConfig};
pub use error::AlarmError;
pub use event::AlarmEvent;
pub use input::{AlarmInput, Evidence, Operating, SensorFault};
pub use quality::{QualityMonitor, QualityReport};
pub use snapshot::{AlarmSnapshot, ShelveSnapshot};
pub use state::{Alarm, Transition};
pub use types::{AlarmKey, AlarmState, ComponentKind, Level, Location};

/// The alarms of one asset, with the evidence of its latest record.
#[derive(Debug, Clone, PartialEq)]
struct AssetAlarms {
    alarms: Vec<Alarm>,
    evidence: Evidence,
}

impl AssetAlarms {
    /// The five alarms of a twin asset, or, for a drivetrain asset, alert and danger of every
    /// component and the sensor alarm.
    fn new(config: &AlarmConfig, components: &[String]) -> Self {
        let keys: Vec<AlarmKey> = if components.is_empty() {
            AlarmKey::ALL.to_vec()
        } else {
            components
                .iter()
                .flat_map(|c| {
                    [Level::Alert, Level::Danger]
                        .map(|l| AlarmKey::new(Location::Component(c.clone()), l))
                })
                .chain([AlarmKey::new(Location::Sensor, Level::Alert)])
                .collect()
        };
        let alarms = keys
            .into_iter()
            .filter_map(|k| config.level(&k).copied().map(|c| Alarm::new(k, c)))
            .collect();
        Self {
            alarms,
            evidence: Evidence::default(),
        }
    }
}

/// Why an alarm is suppressed by design in this record, if it is.
fn suppression(location: &Location, input: &AlarmInput) -> Option<String> {
    match (input.operating, input.sensor_fault) {
        (Operating::Idle, _) => Some("machine idle".into()),
        _ if *location == Location::Sensor => None,
        (Operating::OutOfBins, _) => Some("out of the operating bins".into()),
        (Operating::Commissioning, _) => {
            Some("commissioning: the operating bin is still learned online".into())
        }
        (_, Some(f)) if !input.damage_from_healthy_channels => {
            Some(format!("sensor fault ({})", f.as_str()))
        }
        (Operating::Running, _) => None,
    }
}

/// The value an alarm evaluates in this record.
fn value(location: &Location, input: &AlarmInput) -> Option<f64> {
    match location {
        Location::Wheel => input.wheel,
        Location::Pinion => input.pinion,
        Location::Component(name) => input
            .components
            .iter()
            .find(|(c, _)| c == name)
            .map(|(_, v)| *v),
        Location::Sensor => Some(if input.sensor_fault.is_some() {
            1.0
        } else {
            0.0
        }),
    }
}

/// The alarm node: every asset's alarms and the node's alarm quality.
#[derive(Debug, Clone, PartialEq)]
pub struct AlarmNode {
    config: AlarmConfig,
    /// The components of a drivetrain node (empty: the twin's wheel and pinion).
    components: Vec<String>,
    /// Their kinds.
    component_kinds: BTreeMap<String, ComponentKind>,
    assets: BTreeMap<String, AssetAlarms>,
    quality: QualityMonitor,
}

impl AlarmNode {
    /// A node with no assets yet; they appear with their first record.
    pub fn new(config: AlarmConfig) -> Result<Self, AlarmError> {
        config.validate()?;
        Ok(Self {
            config,
            components: Vec::new(),
            component_kinds: BTreeMap::new(),
            assets: BTreeMap::new(),
            quality: QualityMonitor::new(config.quality),
        })
    }

    /// A node whose assets are drivetrains with these components (every gear and bearing of
    /// the gearbox file, by name): alert and danger of each on its health indicator, and the
    /// sensor alarm.
    pub fn for_components(
        config: AlarmConfig,
        components: Vec<(String, ComponentKind)>,
    ) -> Result<Self, AlarmError> {
        Ok(Self {
            components: components.iter().map(|c| c.0.clone()).collect(),
            component_kinds: components.into_iter().collect(),
            ..Self::new(config)?
        })
    }

    /// The configuration.
    pub fn config(&self) -> &AlarmConfig {
        &self.config
    }

    /// One record of one asset: the events of every alarm whose shown state changed.
    pub fn evaluate(&mut self, asset: &str, input: &AlarmInput) -> Vec<AlarmEvent> {
        let (config, components) = (self.config, &self.components);
        let entry = self
            .assets
            .entry(asset.to_string())
            .or_insert_with(|| AssetAlarms::new(&config, components));
        entry.evidence = input.evidence.clone();
        let mut changes = Vec::new();
        for alarm in &mut entry.alarms {
            let loc = &alarm.key().location;
            let why = suppression(loc, input);
            let v = value(loc, input);
            if let Some(t) = alarm.evaluate(v, why.as_deref(), input.time_ns) {
                changes.push((alarm.key().clone(), t));
            }
        }
        self.publish(asset, changes, input.time_ns, None)
    }

    /// A clock tick without a record: timed shelves that expire by `time_ns` end.
    pub fn tick(&mut self, time_ns: u64) -> Vec<AlarmEvent> {
        let mut events = Vec::new();
        let names: Vec<String> = self.assets.keys().cloned().collect();
        for asset in names {
            let changes = self.assets.get_mut(&asset).map_or_else(Vec::new, |a| {
                a.alarms
                    .iter_mut()
                    .filter_map(|al| al.tick(time_ns).map(|t| (al.key().clone(), t)))
                    .collect()
            });
            events.extend(self.publish(&asset, changes, time_ns, None));
        }
        events
    }

    /// One operator command at `time_ns`. An invalid one changes nothing.
    pub fn command(&mut self, cmd: &AlarmCommand, time_ns: u64) -> Result<AlarmEvent, AlarmError> {
        let max_shelve_s = self.config.max_shelve_s;
        let alarm = self.alarm_mut(&cmd.asset, &cmd.location, cmd.level)?;
        let user = cmd.user.as_str();
        let t = match cmd.action {
            CommandAction::Acknowledge => alarm.acknowledge(user),
            CommandAction::Shelve { shelve } => alarm.shelve(shelve, max_shelve_s, user, time_ns),
            CommandAction::Unshelve => alarm.unshelve(user),
            CommandAction::RemoveFromService => alarm.remove_from_service(user),
            CommandAction::ReturnToService => alarm.return_to_service(user),
        }?;
        let key = alarm.key().clone();
        let events = self.publish(&cmd.asset, vec![(key, t)], time_ns, Some(user));
        events.into_iter().next().ok_or(AlarmError::UnknownAlarm {
            asset: cmd.asset.clone(),
            location: cmd.location.clone(),
            level: cmd.level,
        })
    }

    /// The shown state of one alarm (`None`: unknown).
    pub fn state(&self, asset: &str, location: &Location, level: Level) -> Option<AlarmState> {
        self.alarm(asset, location, level).map(Alarm::state)
    }

    /// Whether one alarm's condition holds (its limit met k of n times), whatever covers it
    /// (shelved, acknowledged or not): the prognosis starts at a component's first alert
    /// condition, not at its annunciation.
    pub fn condition_active(&self, asset: &str, location: &Location, level: Level) -> bool {
        self.alarm(asset, location, level)
            .is_some_and(Alarm::condition_active)
    }

    /// Every alarm of an asset with its shown state, for the status queryable.
    pub fn states(&self, asset: &str) -> Vec<(AlarmKey, AlarmState)> {
        self.assets.get(asset).map_or_else(Vec::new, |a| {
            a.alarms
                .iter()
                .map(|al| (al.key().clone(), al.state()))
                .collect()
        })
    }

    /// The retained state of every alarm of `asset` (empty before its first record).
    pub fn snapshot(&self, asset: &str) -> Vec<AlarmSnapshot> {
        self.assets
            .get(asset)
            .map_or_else(Vec::new, |a| a.alarms.iter().map(Alarm::snapshot).collect())
    }

    /// Restores the alarms of `asset` from `snapshots`, under this node's configuration. An alarm
    /// the configuration has and the snapshots lack starts normal; a snapshot of an alarm the
    /// configuration no longer has is skipped; a snapshot that cannot be restored is an error
    /// and changes nothing.
    pub fn restore(&mut self, asset: &str, snapshots: &[AlarmSnapshot]) -> Result<(), AlarmError> {
        let mut alarms = AssetAlarms::new(&self.config, &self.components);
        for alarm in &mut alarms.alarms {
            if let Some(s) = snapshots.iter().find(|s| s.key() == *alarm.key()) {
                *alarm = Alarm::restored(s, *alarm.config())?;
            }
        }
        self.assets.insert(asset.to_string(), alarms);
        Ok(())
    }

    /// The node's alarm quality at `time_ns`.
    pub fn quality(&self, time_ns: u64) -> QualityReport {
        self.quality.report(time_ns)
    }

    fn alarm(&self, asset: &str, location: &Location, level: Level) -> Option<&Alarm> {
        self.assets.get(asset).and_then(|a| {
            a.alarms
                .iter()
                .find(|al| al.key().location == *location && al.key().level == level)
        })
    }

    fn alarm_mut(
        &mut self,
        asset: &str,
        location: &Location,
        level: Level,
    ) -> Result<&mut Alarm, AlarmError> {
        self.assets
            .get_mut(asset)
            .and_then(|a| {
                a.alarms
                    .iter_mut()
                    .find(|al| al.key().location == *location && al.key().level == level)
            })
            .ok_or_else(|| AlarmError::UnknownAlarm {
                asset: asset.to_string(),
                location: location.clone(),
                level,
            })
    }

    fn publish(
        &mut self,
        asset: &str,
        changes: Vec<(AlarmKey, Transition)>,
        time_ns: u64,
        user: Option<&str>,
    ) -> Vec<AlarmEvent> {
        changes
            .into_iter()
            .map(|(key, t)| self.event(asset, key, t, time_ns, user))
            .collect()
    }

    fn event(
        &mut self,
        asset: &str,
        key: AlarmKey,
        t: Transition,
        time_ns: u64,
        user: Option<&str>,
    ) -> AlarmEvent {
        let node_alarm = (asset.to_string(), key.clone());
        let key_name = key.location.as_str().to_string();
        if t.activated {
            self.quality.record_activation(&node_alarm, time_ns);
        }
        let (severity, set_limit) = self
            .alarm(asset, &key.location, key.level)
            .map_or((0.0, 0.0), |a| (a.severity(), a.config().set_limit));
        let evidence = self
            .assets
            .get(asset)
            .map(|a| a.evidence.clone())
            .unwrap_or_default();
        AlarmEvent {
            asset: asset.to_string(),
            location: key.location,
            component_kind: self.component_kinds.get(&key_name).copied(),
            level: key.level,
            state: t.state,
            previous_state: t.previous,
            severity,
            set_limit,
            time_ns,
            reason: t.reason,
            user: user.map(str::to_string),
            evidence,
            chattering: self.quality.is_chattering(&node_alarm, time_ns),
            flood: self.quality.is_flood(time_ns),
            node: None,
            ownership_epoch: None,
        }
    }
}
