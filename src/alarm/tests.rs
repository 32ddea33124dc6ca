//! Scenario tests of the alarm node against the semantics of `diagnostics.md` § Alarms.

use super::*;

const S: u64 = 1_000_000_000;
const ASSET: &str = "wt01";

fn node() -> AlarmNode {
    AlarmNode::new(AlarmConfig::default()).expect("default config")
}

/// A running record with a wheel severity (pinion healthy) at `t_s` seconds.
fn wheel(t_s: u64, severity: f64) -> AlarmInput {
    AlarmInput {
        time_ns: t_s * S,
        wheel: Some(severity),
        pinion: Some(0.0),
        ..AlarmInput::default()
    }
}

fn cmd(action: CommandAction) -> AlarmCommand {
    AlarmCommand {
        asset: ASSET.into(),
        location: Location::Wheel,
        level: Level::Alert,
        user: "ana".into(),
        action,
        comment: None,
    }
}

fn wheel_alert(n: &AlarmNode) -> Option<AlarmState> {
    n.state(ASSET, &Location::Wheel, Level::Alert)
}

/// Raises the wheel alert (0.3: above alert 0.2, below danger 0.5) with three records from `t0_s`.
fn raise(n: &mut AlarmNode, t0_s: u64) -> Vec<AlarmEvent> {
    (0..3)
        .flat_map(|i| n.evaluate(ASSET, &wheel(t0_s + 10 * i, 0.3)))
        .collect()
}

/// Records below the clear limit (0.17) every 10 s over [t0_s, t1_s].
fn clear(n: &mut AlarmNode, t0_s: u64, t1_s: u64) -> Vec<AlarmEvent> {
    (t0_s..=t1_s)
        .step_by(10)
        .flat_map(|t| n.evaluate(ASSET, &wheel(t, 0.05)))
        .collect()
}

#[test]
fn two_of_five_do_not_raise_the_third_does() {
    let mut n = node();
    for (t, v) in [(0, 0.3), (10, 0.1), (20, 0.3), (30, 0.1)] {
        assert!(n.evaluate(ASSET, &wheel(t, v)).is_empty());
    }
    let events = n.evaluate(ASSET, &wheel(40, 0.3));
    assert_eq!(events.len(), 1);
    let e = &events[0];
    assert_eq!((&e.location, e.level), (&Location::Wheel, Level::Alert));
    assert_eq!(
        (e.previous_state, e.state),
        (AlarmState::Normal, AlarmState::Unacknowledged)
    );
    assert_eq!(e.reason, "k-of-n 3/5 at or above 0.20");
    assert_eq!((e.severity, e.time_ns), (0.3, 40 * S));
    assert_eq!(
        n.state(ASSET, &Location::Wheel, Level::Danger),
        Some(AlarmState::Normal)
    );
}

#[test]
fn deadband_holds_an_active_alarm_and_does_not_raise_a_normal_one() {
    let mut n = node();
    // 0.18 lies between the clear limit 0.17 and the set limit 0.20.
    for t in (0..100).step_by(10) {
        assert!(n.evaluate(ASSET, &wheel(t, 0.18)).is_empty());
    }
    assert_eq!(wheel_alert(&n), Some(AlarmState::Normal));
    raise(&mut n, 100);
    n.command(&cmd(CommandAction::Acknowledge), 130 * S)
        .expect("ack");
    for t in (130..1000).step_by(10) {
        assert!(n.evaluate(ASSET, &wheel(t, 0.18)).is_empty());
    }
    assert_eq!(wheel_alert(&n), Some(AlarmState::Acknowledged));
}

#[test]
fn ack_then_clear_for_the_off_delay_returns_to_normal_not_before() {
    let mut n = node();
    raise(&mut n, 0);
    let ack = n
        .command(&cmd(CommandAction::Acknowledge), 25 * S)
        .expect("ack");
    assert_eq!(ack.state, AlarmState::Acknowledged);
    assert_eq!(ack.reason, "acknowledged by ana");
    assert_eq!(ack.user.as_deref(), Some("ana"));
    // Clear from 30 s: 50 s of clear is shorter than the 60 s off-delay.
    assert!(clear(&mut n, 30, 80).is_empty());
    assert_eq!(wheel_alert(&n), Some(AlarmState::Acknowledged));
    let events = clear(&mut n, 90, 90);
    assert_eq!(events.len(), 1);
    assert_eq!(
        (events[0].previous_state, events[0].state),
        (AlarmState::Acknowledged, AlarmState::Normal)
    );
    assert!(
        events[0].reason.contains("off-delay 60 s"),
        "{}",
        events[0].reason
    );
}

#[test]
fn a_cleared_unacknowledged_damage_alarm_stays_latched_until_acknowledged() {
    let mut n = node();
    raise(&mut n, 0);
    assert!(clear(&mut n, 30, 600).is_empty(), "damage does not heal");
    assert_eq!(wheel_alert(&n), Some(AlarmState::Unacknowledged));
    // Re-raising a latched alarm is no new activation.
    assert!(raise(&mut n, 610).is_empty());
    assert!(clear(&mut n, 640, 700).is_empty());
    let e = n
        .command(&cmd(CommandAction::Acknowledge), 710 * S)
        .expect("ack");
    assert_eq!(
        (e.previous_state, e.state),
        (AlarmState::Unacknowledged, AlarmState::Normal)
    );
    assert!(e.reason.contains("latch reset"), "{}", e.reason);
    assert_eq!(n.quality(710 * S).total_activations, 1);
}

#[test]
fn non_latching_returns_unacknowledged_then_ack_gives_normal() {
    let mut config = AlarmConfig::default();
    config.wheel.alert.latching = false;
    let mut n = AlarmNode::new(config).expect("config");
    raise(&mut n, 0);
    let events = clear(&mut n, 30, 90);
    assert_eq!(events.len(), 1);
    assert_eq!(events[0].state, AlarmState::ReturnedUnacknowledged);
    let e = n
        .command(&cmd(CommandAction::Acknowledge), 95 * S)
        .expect("ack");
    assert_eq!(
        (e.previous_state, e.state),
        (AlarmState::ReturnedUnacknowledged, AlarmState::Normal)
    );
}

#[test]
fn one_shot_shelve_is_silent_and_ends_on_return_to_normal() {
    let mut n = node();
    raise(&mut n, 0);
    n.command(&cmd(CommandAction::Acknowledge), 25 * S)
        .expect("ack");
    let shelve = CommandAction::Shelve {
        shelve: ShelveRequest::OneShot,
    };
    let e = n.command(&cmd(shelve), 26 * S).expect("shelve");
    assert_eq!(
        (e.previous_state, e.state),
        (AlarmState::Acknowledged, AlarmState::Shelved)
    );
    // Danger would raise on 0.6, but the wheel alert stays silent.
    let loud: Vec<_> = (3..6)
        .flat_map(|i| n.evaluate(ASSET, &wheel(10 * i, 0.6)))
        .collect();
    assert!(loud.iter().all(|e| e.level == Level::Danger), "{loud:?}");
    assert!(clear(&mut n, 60, 110).is_empty());
    let events = clear(&mut n, 120, 120);
    let alert: Vec<_> = events.iter().filter(|e| e.level == Level::Alert).collect();
    assert_eq!(alert.len(), 1);
    assert_eq!(
        (alert[0].previous_state, alert[0].state),
        (AlarmState::Shelved, AlarmState::Normal)
    );
    assert!(
        alert[0].reason.contains("one-shot shelve ended"),
        "{}",
        alert[0].reason
    );
}

#[test]
fn timed_shelve_expires_at_its_time_and_shows_the_current_state() {
    let mut n = node();
    n.evaluate(ASSET, &wheel(0, 0.0));
    let shelve = CommandAction::Shelve {
        shelve: ShelveRequest::Timed { duration_s: 120 },
    };
    n.command(&cmd(shelve), 0).expect("shelve");
    assert!(
        raise(&mut n, 10).is_empty(),
        "raised under the shelve: silent"
    );
    assert!(n.tick(120 * S - 1).is_empty());
    let events = n.tick(120 * S);
    assert_eq!(events.len(), 1);
    let e = &events[0];
    assert_eq!(
        (e.previous_state, e.state),
        (AlarmState::Shelved, AlarmState::Unacknowledged)
    );
    assert_eq!((e.reason.as_str(), e.time_ns), ("shelve expired", 120 * S));
}

#[test]
fn shelve_beyond_the_maximum_or_of_zero_seconds_is_an_error() {
    let mut n = node();
    raise(&mut n, 0);
    let before = n.clone();
    let too_long = CommandAction::Shelve {
        shelve: ShelveRequest::Timed {
            duration_s: 8 * 3600 + 1,
        },
    };
    assert_eq!(
        n.command(&cmd(too_long), 30 * S),
        Err(AlarmError::ShelveTooLong {
            requested_s: 8 * 3600 + 1,
            max_s: 8 * 3600
        })
    );
    let zero = CommandAction::Shelve {
        shelve: ShelveRequest::Timed { duration_s: 0 },
    };
    assert_eq!(
        n.command(&cmd(zero), 30 * S),
        Err(AlarmError::InvalidShelveDuration)
    );
    assert_eq!(n, before);
    let max = CommandAction::Shelve {
        shelve: ShelveRequest::Timed {
            duration_s: 8 * 3600,
        },
    };
    assert!(n.command(&cmd(max), 30 * S).is_ok());
}

/// A multi-channel asset with one faulted sensor: the sensor alarm rises, and the damage alarms
/// go on from the healthy channels (they are neither suppressed nor reset).
#[test]
fn a_fault_of_some_channels_raises_the_sensor_alarm_and_keeps_the_damage_alarms() {
    let mut n = node();
    let partial = |t, s| AlarmInput {
        sensor_fault: Some(SensorFault::Flat),
        damage_from_healthy_channels: true,
        ..wheel(t, s)
    };
    let mut events = Vec::new();
    for t in (0..50).step_by(10) {
        events.extend(n.evaluate(ASSET, &partial(t, 0.9)));
    }
    assert!(events
        .iter()
        .all(|e| e.state != AlarmState::Suppressed && e.state != AlarmState::Normal));
    let raised = |loc: Location| {
        events
            .iter()
            .filter(|e| e.location == loc && e.state == AlarmState::Unacknowledged)
            .count()
    };
    assert_eq!(raised(Location::Sensor), 1);
    // Wheel alert and danger both rise, as without the fault.
    assert_eq!(raised(Location::Wheel), 2);
}

#[test]
fn sensor_fault_suppresses_damage_alarms_then_they_restart_fresh() {
    let mut n = node();
    n.evaluate(ASSET, &wheel(0, 0.3));
    n.evaluate(ASSET, &wheel(10, 0.3));
    let fault = |t| AlarmInput {
        sensor_fault: Some(SensorFault::Flat),
        ..wheel(t, 0.9)
    };
    let events = n.evaluate(ASSET, &fault(20));
    let sensor: Vec<_> = events
        .iter()
        .filter(|e| e.location == Location::Sensor)
        .collect();
    assert_eq!(sensor.len(), 1);
    assert_eq!(sensor[0].state, AlarmState::Unacknowledged);
    let damage: Vec<_> = events
        .iter()
        .filter(|e| e.location != Location::Sensor)
        .collect();
    assert_eq!(damage.len(), 4);
    assert!(damage.iter().all(|e| e.state == AlarmState::Suppressed));
    assert!(
        damage[0].reason.contains("sensor fault (flat)"),
        "{}",
        damage[0].reason
    );
    for t in (30..100).step_by(10) {
        assert!(
            n.evaluate(ASSET, &fault(t)).is_empty(),
            "no events while suppressed"
        );
    }
    let events = n.evaluate(ASSET, &wheel(100, 0.3));
    assert_eq!(events.len(), 5);
    let back: Vec<_> = events
        .iter()
        .filter(|e| e.previous_state == AlarmState::Suppressed)
        .collect();
    assert_eq!(back.len(), 4);
    assert!(back.iter().all(|e| e.state == AlarmState::Normal));
    // Fresh persistence: the two records before the fault are forgotten; 100, 110 are 2 of 5.
    assert!(n.evaluate(ASSET, &wheel(110, 0.3)).is_empty());
    let events = n.evaluate(ASSET, &wheel(120, 0.3));
    assert_eq!(events.len(), 1);
    assert_eq!(events[0].state, AlarmState::Unacknowledged);
}

#[test]
fn a_latched_alarm_survives_suppression() {
    let mut n = node();
    raise(&mut n, 0);
    let idle = AlarmInput {
        operating: Operating::Idle,
        ..wheel(30, 0.0)
    };
    let events = n.evaluate(ASSET, &idle);
    assert_eq!(events.len(), 5, "idle suppresses the sensor alarm too");
    let events = clear(&mut n, 40, 40);
    let wheel_alert_event = events
        .iter()
        .find(|e| e.level == Level::Alert && e.location == Location::Wheel);
    assert_eq!(
        wheel_alert_event.map(|e| e.state),
        Some(AlarmState::Unacknowledged)
    );
}

#[test]
fn out_of_service_produces_no_events() {
    let mut n = node();
    n.evaluate(ASSET, &wheel(0, 0.0));
    let e = n
        .command(&cmd(CommandAction::RemoveFromService), S)
        .expect("remove");
    assert_eq!(e.state, AlarmState::OutOfService);
    let events: Vec<_> = (1..20)
        .flat_map(|i| n.evaluate(ASSET, &wheel(10 * i, 0.3)))
        .collect();
    assert!(events.is_empty());
    let e = n
        .command(&cmd(CommandAction::ReturnToService), 200 * S)
        .expect("return");
    assert_eq!(
        (e.previous_state, e.state),
        (AlarmState::OutOfService, AlarmState::Normal)
    );
    assert!(
        n.evaluate(ASSET, &wheel(210, 0.3)).is_empty(),
        "persistence restarts"
    );
}

#[test]
fn chattering_and_flood_are_measured_and_flagged() {
    let mut config = AlarmConfig::default();
    config.wheel.alert = LevelConfig {
        persistence_k: 1,
        persistence_n: 1,
        off_delay_s: 0.0,
        latching: false,
        ..LevelConfig::with_limit(0.2)
    };
    let mut n = AlarmNode::new(config).expect("config");
    let mut flags = Vec::new();
    for (i, t) in [0u64, 30, 60].into_iter().enumerate() {
        let raised = n.evaluate(ASSET, &wheel(t, 0.3));
        flags.push(raised.first().map(|e| e.chattering));
        n.evaluate(ASSET, &wheel(t + 5, 0.0));
        n.command(&cmd(CommandAction::Acknowledge), (t + 6) * S)
            .expect("ack");
        assert_eq!(n.quality(t * S).total_activations, i as u64 + 1);
    }
    assert_eq!(flags, vec![Some(false), Some(false), Some(true)]);
    let report = n.quality(60 * S);
    assert_eq!(report.chattering.len(), 1);
    assert_eq!(report.chattering_episodes, 1);
    assert!(!report.flood);

    // Eleven assets, one activation each, within ten minutes: a flood.
    let mut n = node();
    let mut last = None;
    for a in 0..11u64 {
        let asset = format!("wt{a:02}");
        for i in 0..3 {
            let events = n.evaluate(&asset, &wheel(a * 50 + i, 0.3));
            last = events.last().map(|e| e.flood).or(last);
        }
    }
    assert_eq!(last, Some(true));
    let report = n.quality(600 * S);
    assert!(report.flood);
    assert_eq!(report.flood_window_activations, 11);
}

#[test]
fn every_event_serialises_with_the_documented_fields() {
    let mut n = node();
    let mut input = wheel(0, 0.3);
    input.evidence = Evidence {
        features: serde_json::json!({"na4": 3.2}),
        signature_match: serde_json::json!({"location": "wheel", "severity": 0.3}),
        config_hash: "abc123".into(),
        software_version: "0.1.0".into(),
    };
    n.evaluate(ASSET, &input);
    n.evaluate(
        ASSET,
        &AlarmInput {
            time_ns: 10 * S,
            ..input.clone()
        },
    );
    let mut events = n.evaluate(
        ASSET,
        &AlarmInput {
            time_ns: 20 * S,
            ..input
        },
    );
    events.push(
        n.command(&cmd(CommandAction::Acknowledge), 21 * S)
            .expect("ack"),
    );
    assert_eq!(events.len(), 2);
    for e in &events {
        let v = serde_json::to_value(e).expect("serialise");
        for field in [
            "asset",
            "location",
            "level",
            "state",
            "previous_state",
            "severity",
            "time_ns",
            "evidence",
            "reason",
        ] {
            assert!(v.get(field).is_some(), "missing {field} in {v}");
        }
        assert_eq!(v["location"], "wheel");
        assert_eq!(v["level"], "alert");
        assert_eq!(v["evidence"]["config_hash"], "abc123");
        assert_eq!(v["evidence"]["match"]["severity"], 0.3);
        let back: AlarmEvent = serde_json::from_value(v).expect("deserialise");
        assert_eq!(&back, e);
    }
    let v = serde_json::to_value(&events[0]).expect("serialise");
    assert_eq!(
        (v["state"].as_str(), v["previous_state"].as_str()),
        (Some("unacknowledged"), Some("normal"))
    );
}

#[test]
fn invalid_commands_return_errors_and_change_nothing() {
    let mut n = node();
    n.evaluate(ASSET, &wheel(0, 0.0));
    let before = n.clone();
    assert_eq!(
        n.command(&cmd(CommandAction::Acknowledge), S),
        Err(AlarmError::NotAcknowledgeable {
            state: AlarmState::Normal
        })
    );
    assert_eq!(
        n.command(&cmd(CommandAction::Unshelve), S),
        Err(AlarmError::NotShelved)
    );
    assert_eq!(
        n.command(&cmd(CommandAction::ReturnToService), S),
        Err(AlarmError::NotOutOfService)
    );
    let unknown = AlarmCommand {
        asset: "nope".into(),
        ..cmd(CommandAction::Acknowledge)
    };
    assert!(matches!(
        n.command(&unknown, S),
        Err(AlarmError::UnknownAlarm { .. })
    ));
    let sensor_danger = AlarmCommand {
        location: Location::Sensor,
        level: Level::Danger,
        ..cmd(CommandAction::Acknowledge)
    };
    assert!(matches!(
        n.command(&sensor_danger, S),
        Err(AlarmError::UnknownAlarm { .. })
    ));
    assert_eq!(n, before);

    raise(&mut n, 10);
    n.command(&cmd(CommandAction::Acknowledge), 40 * S)
        .expect("ack");
    n.command(
        &cmd(CommandAction::Shelve {
            shelve: ShelveRequest::OneShot,
        }),
        41 * S,
    )
    .expect("shelve");
    let before = n.clone();
    assert!(matches!(
        n.command(&cmd(CommandAction::Acknowledge), 42 * S),
        Err(AlarmError::NotAvailable {
            state: AlarmState::Shelved,
            ..
        })
    ));
    let again = CommandAction::Shelve {
        shelve: ShelveRequest::OneShot,
    };
    assert!(n.command(&cmd(again), 42 * S).is_err());
    assert_eq!(n, before);
}

#[test]
fn from_defect_feeds_the_located_gear() {
    use crate::diagnostics::signatures::DefectEstimate;
    use crate::model::config::DefectGear;
    let estimate = DefectEstimate {
        location: DefectGear::Pinion,
        severity: 0.6,
        severity_low: 0.5,
        severity_high: 0.7,
        outside_bank: false,
        distance_chi2: 1.0,
    };
    let input = AlarmInput::from_defect(0, &estimate);
    assert_eq!((input.wheel, input.pinion), (Some(0.0), Some(0.6)));
    assert_eq!(input.evidence.signature_match["location"], "pinion");
}

/// The states and reasons of a stream of events (the alarm-quality flags are the node's own and
/// are not retained).
fn transitions(events: &[AlarmEvent]) -> Vec<(Location, Level, AlarmState, AlarmState, String)> {
    events
        .iter()
        .map(|e| {
            (
                e.location.clone(),
                e.level,
                e.previous_state,
                e.state,
                e.reason.clone(),
            )
        })
        .collect()
}

/// A node restored from a snapshot (through JSON, as the state file and the fleet carry it)
/// continues exactly as the node it was taken from: raised alarms are not raised again, an
/// acknowledgement and a timed shelve stay (the shelve ends when it would have), a half-full
/// k-of-n window and a running off-delay go on.
#[test]
fn a_restored_node_continues_as_the_original_would() {
    type Setup = fn(&mut AlarmNode);
    let scenarios: [(&str, Setup); 5] = [
        ("raised, unacknowledged", |n| {
            raise(n, 0);
        }),
        ("acknowledged while active", |n| {
            raise(n, 0);
            n.command(&cmd(CommandAction::Acknowledge), 25 * S)
                .expect("ack");
        }),
        ("shelved for 60 s", |n| {
            raise(n, 0);
            let shelve = CommandAction::Shelve {
                shelve: ShelveRequest::Timed { duration_s: 60 },
            };
            n.command(&cmd(shelve), 25 * S).expect("shelve");
        }),
        ("two of five in the window", |n| {
            n.evaluate(ASSET, &wheel(0, 0.3));
            n.evaluate(ASSET, &wheel(10, 0.1));
            n.evaluate(ASSET, &wheel(20, 0.3));
        }),
        ("off-delay running", |n| {
            raise(n, 0);
            n.command(&cmd(CommandAction::Acknowledge), 25 * S)
                .expect("ack");
            n.evaluate(ASSET, &wheel(30, 0.05));
        }),
    ];
    for (name, setup) in scenarios {
        let mut original = node();
        setup(&mut original);
        let json = serde_json::to_string(&original.snapshot(ASSET)).expect("serialise");
        let snapshots: Vec<AlarmSnapshot> = serde_json::from_str(&json).expect("parse");
        let mut restored = node();
        restored.restore(ASSET, &snapshots).expect("restore");
        assert_eq!(restored.states(ASSET), original.states(ASSET), "{name}");
        for t in (40..400).step_by(10) {
            let v = if t < 200 { 0.3 } else { 0.05 };
            let a = original.evaluate(ASSET, &wheel(t, v));
            let b = restored.evaluate(ASSET, &wheel(t, v));
            assert_eq!(transitions(&a), transitions(&b), "{name} at {t} s");
            assert_eq!(restored.states(ASSET), original.states(ASSET), "{name}");
        }
        let a = original.command(&cmd(CommandAction::Acknowledge), 400 * S);
        let b = restored.command(&cmd(CommandAction::Acknowledge), 400 * S);
        assert_eq!(
            a.map(|e| transitions(&[e])),
            b.map(|e| transitions(&[e])),
            "{name}"
        );
    }
}

#[test]
fn a_snapshot_whose_own_state_is_a_cover_is_refused_and_changes_nothing() {
    let mut n = node();
    raise(&mut n, 0);
    let before = n.clone();
    let mut snapshots = n.snapshot(ASSET);
    assert!(!snapshots.is_empty());
    snapshots[0].own = AlarmState::Shelved;
    let e = n.restore(ASSET, &snapshots).expect_err("refused");
    assert!(e.to_string().contains("cover"), "{e}");
    assert_eq!(n, before);
}
