//! One alarm's state machine (ISA-18.2 §5 figure 5; OPC UA Part 9 §5.8 state model).
//!
//! The alarm has its own (active × acknowledged) state: normal, unacknowledged, acknowledged,
//! returned_unacknowledged. Three covers hide it, out of service over suppressed over shelved;
//! the own state is kept under a cover and shows again when the cover goes. While shelved the
//! condition keeps evaluating (so a one-shot shelve sees the return to normal, and an expired
//! timed shelve shows the current state); while suppressed or out of service it does not, and the
//! persistence window restarts empty when the cover goes.
//!
//! Latching (damage does not heal): a latched alarm whose condition clears while unacknowledged
//! stays `unacknowledged`; acknowledging it then returns it to `normal` (the acknowledgement is
//! the reset). An alarm acknowledged while its condition is active returns to `normal` when the
//! condition has cleared for the off-delay. A non-latching alarm goes to
//! `returned_unacknowledged` instead, and acknowledging that returns it to `normal`.

use super::command::ShelveRequest;
use super::config::LevelConfig;
use super::error::AlarmError;
use super::level::{LevelChange, LevelDetector};
use super::snapshot::{AlarmSnapshot, ShelveSnapshot};
use super::types::{AlarmKey, AlarmState};

const NS_PER_S: u64 = 1_000_000_000;

/// The alarm's own state, under the covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Own {
    Normal,
    Unacknowledged,
    Acknowledged,
    ReturnedUnacknowledged,
}

impl Own {
    fn state(self) -> AlarmState {
        match self {
            Own::Normal => AlarmState::Normal,
            Own::Unacknowledged => AlarmState::Unacknowledged,
            Own::Acknowledged => AlarmState::Acknowledged,
            Own::ReturnedUnacknowledged => AlarmState::ReturnedUnacknowledged,
        }
    }
}

/// An active shelve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Shelve {
    one_shot: bool,
    until_ns: u64,
}

/// A change of the shown state, before it becomes an [`super::AlarmEvent`].
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    /// State before.
    pub previous: AlarmState,
    /// State after.
    pub state: AlarmState,
    /// Why.
    pub reason: String,
    /// A new annunciated activation (counts for chattering and floods).
    pub activated: bool,
}

/// One alarm.
#[derive(Debug, Clone, PartialEq)]
pub struct Alarm {
    key: AlarmKey,
    config: LevelConfig,
    detector: LevelDetector,
    own: Own,
    shelve: Option<Shelve>,
    suppressed: bool,
    out_of_service: bool,
    severity: f64,
}

/// Collects what happened in one step.
#[derive(Default)]
struct Step {
    reasons: Vec<String>,
    activated: bool,
}

impl Step {
    fn note(&mut self, reason: impl Into<String>) {
        self.reasons.push(reason.into());
    }
}

impl Alarm {
    /// A normal alarm in service.
    pub fn new(key: AlarmKey, config: LevelConfig) -> Self {
        Self {
            key,
            config,
            detector: LevelDetector::new(config),
            own: Own::Normal,
            shelve: None,
            suppressed: false,
            out_of_service: false,
            severity: 0.0,
        }
    }

    /// Whether its condition holds (the level detector is active), under any cover.
    pub fn condition_active(&self) -> bool {
        self.detector.is_active()
    }

    /// Its retained state ([`super::snapshot`]).
    pub fn snapshot(&self) -> AlarmSnapshot {
        let (window, active, clear_since_ns) = self.detector.parts();
        AlarmSnapshot {
            location: self.key.location.clone(),
            level: self.key.level,
            own: self.own.state(),
            shelve: self.shelve.map(|s| ShelveSnapshot {
                one_shot: s.one_shot,
                until_ns: s.until_ns,
            }),
            suppressed: self.suppressed,
            out_of_service: self.out_of_service,
            severity: self.severity,
            active,
            window,
            clear_since_ns,
        }
    }

    /// The alarm of `snapshot` under `config`: it continues from the retained state.
    pub fn restored(snapshot: &AlarmSnapshot, config: LevelConfig) -> Result<Self, AlarmError> {
        snapshot.check()?;
        let own = match snapshot.own {
            AlarmState::Unacknowledged => Own::Unacknowledged,
            AlarmState::Acknowledged => Own::Acknowledged,
            AlarmState::ReturnedUnacknowledged => Own::ReturnedUnacknowledged,
            _ => Own::Normal,
        };
        Ok(Self {
            key: snapshot.key(),
            config,
            detector: LevelDetector::from_parts(
                config,
                &snapshot.window,
                snapshot.active,
                snapshot.clear_since_ns,
            ),
            own,
            shelve: snapshot.shelve.map(|s| Shelve {
                one_shot: s.one_shot,
                until_ns: s.until_ns,
            }),
            suppressed: snapshot.suppressed,
            out_of_service: snapshot.out_of_service,
            severity: if snapshot.severity.is_finite() {
                snapshot.severity
            } else {
                0.0
            },
        })
    }

    /// Which alarm.
    pub fn key(&self) -> &AlarmKey {
        &self.key
    }

    /// Its configuration.
    pub fn config(&self) -> &LevelConfig {
        &self.config
    }

    /// The latest evaluated value.
    pub fn severity(&self) -> f64 {
        self.severity
    }

    /// The shown state.
    pub fn state(&self) -> AlarmState {
        if self.out_of_service {
            AlarmState::OutOfService
        } else if self.suppressed {
            AlarmState::Suppressed
        } else if self.shelve.is_some() {
            AlarmState::Shelved
        } else {
            self.own.state()
        }
    }

    /// One record: shelve expiry, suppression by design (`suppress`: why, or `None`), then the
    /// level evaluation of `value` (`None`: no value this record).
    pub fn evaluate(
        &mut self,
        value: Option<f64>,
        suppress: Option<&str>,
        time_ns: u64,
    ) -> Option<Transition> {
        let previous = self.state();
        let mut step = Step::default();
        self.expire_shelve(time_ns, &mut step);
        self.set_suppression(suppress, &mut step);
        if let Some(v) = value.filter(|_| !self.out_of_service && !self.suppressed) {
            self.evaluate_level(v, time_ns, &mut step);
        }
        self.finish(previous, step)
    }

    /// Shelve expiry only (a clock tick without a record).
    pub fn tick(&mut self, time_ns: u64) -> Option<Transition> {
        let previous = self.state();
        let mut step = Step::default();
        self.expire_shelve(time_ns, &mut step);
        self.finish(previous, step)
    }

    fn finish(&self, previous: AlarmState, step: Step) -> Option<Transition> {
        let state = self.state();
        (state != previous).then(|| Transition {
            previous,
            state,
            reason: step.reasons.join("; "),
            activated: step.activated,
        })
    }

    fn expire_shelve(&mut self, time_ns: u64, step: &mut Step) {
        if let Some(s) = self.shelve.filter(|s| time_ns >= s.until_ns) {
            self.shelve = None;
            let kind = if s.one_shot {
                "one-shot shelve reached the maximum shelve time"
            } else {
                "shelve expired"
            };
            step.note(kind);
        }
    }

    fn set_suppression(&mut self, suppress: Option<&str>, step: &mut Step) {
        match (self.suppressed, suppress) {
            (false, Some(why)) => {
                self.suppressed = true;
                step.note(format!("suppressed by design: {why}"));
            }
            (true, None) => {
                self.suppressed = false;
                self.detector.restart();
                step.note("suppression ended: persistence restarts");
            }
            _ => {}
        }
    }

    fn evaluate_level(&mut self, value: f64, time_ns: u64, step: &mut Step) {
        self.severity = value;
        match self.detector.update(value, time_ns) {
            Some(LevelChange::Raised { above, n }) => self.on_raise(above, n, step),
            Some(LevelChange::Cleared { held_ns }) => self.on_clear(held_ns, step),
            None => {}
        }
    }

    fn on_raise(&mut self, above: usize, n: usize, step: &mut Step) {
        step.note(format!(
            "k-of-n {above}/{n} at or above {:.2}",
            self.config.set_limit
        ));
        if matches!(self.own, Own::Normal | Own::ReturnedUnacknowledged) {
            self.own = Own::Unacknowledged;
            step.activated = self.shelve.is_none();
        }
    }

    fn on_clear(&mut self, held_ns: u64, step: &mut Step) {
        let cleared = format!(
            "below {:.2} for {:.0} s (off-delay {:.0} s)",
            self.config.clear_limit(),
            held_ns as f64 / 1e9,
            self.config.off_delay_s
        );
        match self.own {
            Own::Unacknowledged if self.config.latching => {
                step.note(format!("{cleared}; latched until acknowledged"));
            }
            Own::Unacknowledged => {
                self.own = Own::ReturnedUnacknowledged;
                step.note(format!("returned to normal: {cleared}"));
            }
            Own::Acknowledged => {
                self.own = Own::Normal;
                step.note(format!(
                    "returned to normal after acknowledgement: {cleared}"
                ));
            }
            Own::Normal | Own::ReturnedUnacknowledged => {}
        }
        if self.shelve.is_some_and(|s| s.one_shot) {
            self.shelve = None;
            step.note("one-shot shelve ended: the condition returned to normal");
        }
    }

    fn require_available(&self, action: &'static str) -> Result<(), AlarmError> {
        let state = self.state();
        match state {
            AlarmState::OutOfService | AlarmState::Suppressed | AlarmState::Shelved => {
                Err(AlarmError::NotAvailable { action, state })
            }
            _ => Ok(()),
        }
    }

    /// Acknowledge (ISA-18.2 §5.4): unacknowledged with the condition active → acknowledged;
    /// unacknowledged with the condition cleared (latched) or returned_unacknowledged → normal.
    pub fn acknowledge(&mut self, user: &str) -> Result<Transition, AlarmError> {
        self.require_available("acknowledge")?;
        let previous = self.state();
        let reason = match self.own {
            Own::Unacknowledged if self.detector.is_active() => {
                self.own = Own::Acknowledged;
                format!("acknowledged by {user}")
            }
            Own::Unacknowledged => {
                self.own = Own::Normal;
                format!("acknowledged by {user} after the condition cleared: latch reset")
            }
            Own::ReturnedUnacknowledged => {
                self.own = Own::Normal;
                format!("acknowledged by {user}")
            }
            Own::Normal | Own::Acknowledged => {
                return Err(AlarmError::NotAcknowledgeable { state: previous })
            }
        };
        Ok(self.changed(previous, reason))
    }

    /// Shelve (ISA-18.2 §5.6; OPC UA Part 9 `OneShotShelve` / `TimedShelve`). A one-shot shelve
    /// also ends at the maximum shelve time.
    pub fn shelve(
        &mut self,
        request: ShelveRequest,
        max_shelve_s: u64,
        user: &str,
        time_ns: u64,
    ) -> Result<Transition, AlarmError> {
        self.require_available("shelve")?;
        let (one_shot, duration_s) = match request {
            ShelveRequest::OneShot => (true, max_shelve_s),
            ShelveRequest::Timed { duration_s: 0 } => {
                return Err(AlarmError::InvalidShelveDuration)
            }
            ShelveRequest::Timed { duration_s } if duration_s > max_shelve_s => {
                return Err(AlarmError::ShelveTooLong {
                    requested_s: duration_s,
                    max_s: max_shelve_s,
                })
            }
            ShelveRequest::Timed { duration_s } => (false, duration_s),
        };
        let previous = self.state();
        let until_ns = time_ns.saturating_add(duration_s.saturating_mul(NS_PER_S));
        self.shelve = Some(Shelve { one_shot, until_ns });
        let kind = if one_shot {
            "one-shot".to_string()
        } else {
            format!("timed {duration_s} s")
        };
        Ok(self.changed(previous, format!("shelved ({kind}) by {user}")))
    }

    /// Unshelve by an operator.
    pub fn unshelve(&mut self, user: &str) -> Result<Transition, AlarmError> {
        if self.state() != AlarmState::Shelved {
            return Err(AlarmError::NotShelved);
        }
        let previous = self.state();
        self.shelve = None;
        Ok(self.changed(previous, format!("unshelved by {user}")))
    }

    /// Remove from service (ISA-18.2 §5.7; OPC UA Part 9 `RemoveFromService`). Any shelve ends.
    pub fn remove_from_service(&mut self, user: &str) -> Result<Transition, AlarmError> {
        if self.out_of_service {
            return Err(AlarmError::NotAvailable {
                action: "remove from service",
                state: AlarmState::OutOfService,
            });
        }
        let previous = self.state();
        self.out_of_service = true;
        self.shelve = None;
        Ok(self.changed(previous, format!("removed from service by {user}")))
    }

    /// Return to service: the own state shows again, persistence restarts.
    pub fn return_to_service(&mut self, user: &str) -> Result<Transition, AlarmError> {
        if !self.out_of_service {
            return Err(AlarmError::NotOutOfService);
        }
        let previous = self.state();
        self.out_of_service = false;
        self.detector.restart();
        Ok(self.changed(previous, format!("returned to service by {user}")))
    }

    fn changed(&self, previous: AlarmState, reason: String) -> Transition {
        Transition {
            previous,
            state: self.state(),
            reason,
            activated: false,
        }
    }
}
