//! Alarm identity and the states of ISA-18.2 / IEC 62682 as OPC UA Part 9 (Alarms & Conditions)
//! models them.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::model::config::DefectGear;

/// Where an alarm points: a defect location of the twin's stage, the sensor itself, or a
/// component (gear or bearing) of a drivetrain, by the name its gearbox file gives it.
///
/// On the wire a location is its name: `wheel`, `pinion`, `sensor`, or the component's name
/// (`input pinion 16T`). [`Location::named`] is the one way from a name to a location, so a
/// component a gearbox file calls `pinion` is the twin stage's pinion.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Location {
    /// Damage on the wheel (gear 1).
    Wheel,
    /// Damage on the pinion (gear 2).
    Pinion,
    /// Sensor fault (flat, noisy, missing data): its own alarm, which suppresses the others.
    Sensor,
    /// Damage on a drivetrain's component, named as its gearbox file names it.
    Component(String),
}

impl Location {
    /// The location of a name (the wire form).
    pub fn named(name: &str) -> Self {
        match name {
            "wheel" => Location::Wheel,
            "pinion" => Location::Pinion,
            "sensor" => Location::Sensor,
            other => Location::Component(other.to_string()),
        }
    }

    /// The wire word (`wheel`, `pinion`, `sensor`, or the component's name).
    pub fn as_str(&self) -> &str {
        match self {
            Location::Wheel => "wheel",
            Location::Pinion => "pinion",
            Location::Sensor => "sensor",
            Location::Component(name) => name,
        }
    }

    /// The damage alarm location of a [`DefectGear`]; `None` for [`DefectGear::None`].
    pub fn from_defect(gear: DefectGear) -> Option<Self> {
        match gear {
            DefectGear::None => None,
            DefectGear::Wheel => Some(Location::Wheel),
            DefectGear::Pinion => Some(Location::Pinion),
        }
    }

    /// True for the damage locations (wheel, pinion, components), whose alarms latch by default.
    pub fn is_damage(&self) -> bool {
        !matches!(self, Location::Sensor)
    }
}

impl Serialize for Location {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl<'de> Deserialize<'de> for Location {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        if name.is_empty() {
            return Err(serde::de::Error::custom(
                "an alarm location is `wheel`, `pinion`, `sensor` or a component's name, not empty",
            ));
        }
        Ok(Location::named(&name))
    }
}

#[cfg(test)]
impl schemars::JsonSchema for Location {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "Location".into()
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({ "type": "string" })
    }
}

/// The kind of a drivetrain component an alarm points to (the front end's own word).
pub use crate::diagnostics::drivetrain_baseline::ComponentKind;

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Alarm level (the priority of ISA-18.2 §10): `alert` is the early warning, `danger` the action limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(rename_all = "lowercase")]
pub enum Level {
    /// Early warning.
    Alert,
    /// Act now.
    Danger,
}

impl Level {
    /// The wire word (`alert`, `danger`).
    pub fn as_str(self) -> &'static str {
        match self {
            Level::Alert => "alert",
            Level::Danger => "danger",
        }
    }
}

impl fmt::Display for Level {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One alarm of an asset: a (location, level) pair. The sensor alarm has the `alert` level only.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct AlarmKey {
    /// Wheel, pinion, sensor or a component.
    pub location: Location,
    /// Alert or danger.
    pub level: Level,
}

impl AlarmKey {
    /// The five alarms of every asset: wheel and pinion at both levels, and the sensor alarm.
    pub const ALL: [AlarmKey; 5] = [
        AlarmKey::new(Location::Wheel, Level::Alert),
        AlarmKey::new(Location::Wheel, Level::Danger),
        AlarmKey::new(Location::Pinion, Level::Alert),
        AlarmKey::new(Location::Pinion, Level::Danger),
        AlarmKey::new(Location::Sensor, Level::Alert),
    ];

    /// A key.
    pub const fn new(location: Location, level: Level) -> Self {
        Self { location, level }
    }
}

impl fmt::Display for AlarmKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.location, self.level)
    }
}

/// The state an alarm shows (ISA-18.2 §5 state diagram; OPC UA Part 9 `ActiveState`, `AckedState`,
/// `ShelvingState`, `SuppressedState`, `OutOfServiceState` folded into one word).
///
/// The first four are the alarm's own (active × acknowledged) state. The last three hide it: out of
/// service over suppressed over shelved. The hidden state is kept and shows again when the cover
/// goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum AlarmState {
    /// Inactive and acknowledged.
    Normal,
    /// Active, not acknowledged (ISA-18.2 state B). A latched damage alarm stays here after the
    /// condition clears, until acknowledged.
    Unacknowledged,
    /// Active, acknowledged (ISA-18.2 state C).
    Acknowledged,
    /// Returned to normal unacknowledged (ISA-18.2 state D); non-latching alarms only.
    ReturnedUnacknowledged,
    /// Shelved by an operator (one-shot or timed, capped at the maximum shelve time).
    Shelved,
    /// Suppressed by design: machine idle, out of the operating bins, or sensor fault.
    Suppressed,
    /// Removed from service (maintenance).
    OutOfService,
}

impl AlarmState {
    /// Every state, in declaration order.
    pub const ALL: [AlarmState; 7] = [
        AlarmState::Normal,
        AlarmState::Unacknowledged,
        AlarmState::Acknowledged,
        AlarmState::ReturnedUnacknowledged,
        AlarmState::Shelved,
        AlarmState::Suppressed,
        AlarmState::OutOfService,
    ];

    /// The snake_case wire word.
    pub fn as_str(self) -> &'static str {
        match self {
            AlarmState::Normal => "normal",
            AlarmState::Unacknowledged => "unacknowledged",
            AlarmState::Acknowledged => "acknowledged",
            AlarmState::ReturnedUnacknowledged => "returned_unacknowledged",
            AlarmState::Shelved => "shelved",
            AlarmState::Suppressed => "suppressed",
            AlarmState::OutOfService => "out_of_service",
        }
    }
}

impl fmt::Display for AlarmState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wire_words_match_serde() {
        for s in AlarmState::ALL {
            let json = serde_json::to_string(&s).expect("serialise");
            assert_eq!(json, format!("\"{}\"", s.as_str()));
        }
        assert_eq!(
            Location::from_defect(DefectGear::Pinion),
            Some(Location::Pinion)
        );
        assert_eq!(Location::from_defect(DefectGear::None), None);
    }
}
