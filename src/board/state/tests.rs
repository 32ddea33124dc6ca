//! The board's rules on messages: conditions, urgency, refusals, late start, bounds.

use super::*;
use crate::alarm::AlarmState;
use serde_json::json;

const P: &str = "geartwin";

fn diagnosis(asset: &str, window: u64, rpm: Option<f64>, defect: Option<(&str, f64)>) -> Vec<u8> {
    let defect = defect.map(|(location, s)| {
        json!({"location": location, "severity": s, "severity_low": s - 0.02,
               "severity_high": s + 0.02, "outside_bank": false, "distance_chi2": 1.0})
    });
    serde_json::to_vec(&json!({
        "schema_version": 1, "asset": asset, "window_index": window,
        "window_start_ns": window * 10_000_000_000u64, "time_ns": (window + 1) * 10_000_000_000u64,
        "frame_sequences": [0, 99], "channel": "acc_pinion_x_mps2",
        "operating_point": {"pinion_rpm": rpm, "pinion_torque_nm": rpm.map(|_| 234.0)},
        "model_pending": false, "defect": defect, "verdict": "healthy",
        "node": "n1", "ownership_epoch": 1
    }))
    .expect("json")
}

fn event(
    asset: &str,
    location: &str,
    level: &str,
    previous: &str,
    state: &str,
    t_s: u64,
) -> Vec<u8> {
    serde_json::to_vec(&json!({
        "asset": asset, "location": location, "level": level, "state": state,
        "previous_state": previous, "severity": 0.4, "set_limit": 0.2,
        "time_ns": t_s * 1_000_000_000u64, "reason": "k-of-n 3/5 at or above 0.20",
        "evidence": {"features": {"ln_mesh1": 2.5}, "signature_match": {"severity": 0.4},
                     "config_hash": "abc", "software_version": "0.1.0"},
        "chattering": false, "flood": false, "node": "n1"
    }))
    .expect("json")
}

fn board() -> BoardState {
    BoardState::new(AlarmConfig::default())
}

fn take(b: &mut BoardState, asset: &str, leaf: &str, payload: &[u8], now_ns: u64) {
    b.ingest(P, &format!("{P}/{asset}/{leaf}"), payload, now_ns)
        .expect("taken");
}

#[test]
fn the_condition_follows_the_most_urgent_active_alarm() {
    let mut b = board();
    take(
        &mut b,
        "wt01",
        "diagnosis",
        &diagnosis("wt01", 0, Some(1015.0), None),
        1,
    );
    assert_eq!(
        b.asset("wt01").expect("seen").condition(),
        Condition::Normal
    );
    take(
        &mut b,
        "wt01",
        "alarm",
        &event("wt01", "pinion", "alert", "normal", "unacknowledged", 5),
        2,
    );
    let a = b.asset("wt01").expect("seen");
    assert_eq!(a.condition(), Condition::Alert);
    let row = &a.alarms[&(Location::Pinion, Level::Alert)];
    assert!(row.active && row.needs_acknowledgement);
    assert_eq!(row.since_wall_ns, 2);
    // Acknowledged is still active (ISA-18.2 state C).
    take(
        &mut b,
        "wt01",
        "alarm",
        &event(
            "wt01",
            "pinion",
            "alert",
            "unacknowledged",
            "acknowledged",
            6,
        ),
        3,
    );
    let a = b.asset("wt01").expect("seen");
    assert_eq!(a.condition(), Condition::Alert);
    assert!(!a.alarms[&(Location::Pinion, Level::Alert)].needs_acknowledgement);
    take(
        &mut b,
        "wt01",
        "alarm",
        &event("wt01", "pinion", "danger", "normal", "unacknowledged", 7),
        4,
    );
    assert_eq!(
        b.asset("wt01").expect("seen").condition(),
        Condition::Danger
    );
    // The sensor alarm ranks below damage, above a quiet asset.
    take(
        &mut b,
        "wt02",
        "diagnosis",
        &diagnosis("wt02", 0, Some(1015.0), None),
        5,
    );
    take(
        &mut b,
        "wt02",
        "alarm",
        &event("wt02", "sensor", "alert", "normal", "unacknowledged", 5),
        5,
    );
    assert_eq!(
        b.asset("wt02").expect("seen").condition(),
        Condition::SensorFault
    );
    // Returned unacknowledged is not active: the asset is normal again, the row still waits.
    take(
        &mut b,
        "wt02",
        "alarm",
        &event(
            "wt02",
            "sensor",
            "alert",
            "unacknowledged",
            "returned_unacknowledged",
            9,
        ),
        6,
    );
    let a = b.asset("wt02").expect("seen");
    assert_eq!(a.condition(), Condition::Normal);
    assert!(a.alarms[&(Location::Sensor, Level::Alert)].needs_acknowledgement);
    assert_eq!(b.events().len(), 5);
}

#[test]
fn idle_and_no_data_are_told_apart_from_normal() {
    let mut b = board();
    assert!(b.ingest(P, "geartwin/wt03/twin", b"{}", 1).is_err());
    assert!(
        b.asset("wt03").is_none(),
        "a malformed twin state creates nothing"
    );
    take(
        &mut b,
        "wt03",
        "diagnosis",
        &diagnosis("wt03", 0, None, None),
        1,
    );
    assert_eq!(b.asset("wt03").expect("seen").condition(), Condition::Idle);
    let mut pending: serde_json::Value =
        serde_json::from_slice(&diagnosis("wt04", 0, Some(900.0), None)).expect("json");
    pending["model_pending"] = json!(true);
    take(
        &mut b,
        "wt04",
        "diagnosis",
        &serde_json::to_vec(&pending).expect("json"),
        1,
    );
    assert_eq!(
        b.asset("wt04").expect("seen").condition(),
        Condition::PendingBank
    );
}

#[test]
fn urgency_puts_danger_first_then_what_waits_for_an_operator() {
    let mut b = board();
    for (asset, rpm) in [
        ("a-idle", None),
        ("b-normal", Some(1000.0)),
        ("c-alert", Some(1000.0)),
        ("d-alert-acked", Some(1000.0)),
        ("e-danger", Some(1000.0)),
    ] {
        take(
            &mut b,
            asset,
            "diagnosis",
            &diagnosis(asset, 0, rpm, None),
            1,
        );
    }
    take(
        &mut b,
        "c-alert",
        "alarm",
        &event("c-alert", "wheel", "alert", "normal", "unacknowledged", 3),
        10,
    );
    take(
        &mut b,
        "d-alert-acked",
        "alarm",
        &event(
            "d-alert-acked",
            "wheel",
            "alert",
            "normal",
            "acknowledged",
            2,
        ),
        5,
    );
    take(
        &mut b,
        "e-danger",
        "alarm",
        &event(
            "e-danger",
            "pinion",
            "danger",
            "normal",
            "unacknowledged",
            4,
        ),
        20,
    );
    let order: Vec<&str> = b.by_urgency().iter().map(|a| a.asset.as_str()).collect();
    assert_eq!(
        order,
        ["e-danger", "c-alert", "d-alert-acked", "b-normal", "a-idle"]
    );
}

#[test]
fn malformed_and_misaddressed_messages_are_refused_counted_and_change_nothing() {
    let mut b = board();
    take(
        &mut b,
        "wt01",
        "diagnosis",
        &diagnosis("wt01", 0, Some(1015.0), None),
        1,
    );
    let before = b.version();
    let e = b
        .ingest(P, "geartwin/wt01/diagnosis", b"{\"schema_version\": 1", 2)
        .expect_err("truncated");
    assert!(
        matches!(
            e,
            IngestError::Malformed {
                schema: "Diagnosis",
                ..
            }
        ),
        "{e}"
    );
    let e = b
        .ingest(
            P,
            "geartwin/wt01/alarm",
            &event("wt09", "pinion", "alert", "normal", "unacknowledged", 1),
            2,
        )
        .expect_err("other asset");
    assert_eq!(
        e,
        IngestError::WrongAsset {
            key: "geartwin/wt01/alarm".into(),
            asset: "wt09".into()
        }
    );
    assert_eq!((b.refused(), b.version()), (2, before));
    assert!(b.asset("wt09").is_none());
    // Keys that are not the board's are ignored, not refused.
    b.ingest(P, "geartwin/wt01/vibration", b"x", 3)
        .expect("ignored");
    b.ingest(P, "other/wt01/diagnosis", b"x", 3)
        .expect("ignored");
    assert_eq!(b.refused(), 2);
}

#[test]
fn a_board_started_late_takes_the_alarm_states_from_the_status() {
    let mut b = board();
    let status: NodeStatus = serde_json::from_value(json!({
        "schema_version": 1, "node": "n1", "software_version": "0.1.0", "config_hash": "abc",
        "time_ns": 1, "uptime_s": 10.0,
        "assets": [{
            "asset": "wt07", "counters": {"received": 1, "accepted": 1, "rejected": 0,
                "lost_by_gap": 0, "dropped_overload": 0, "dropped_byte_budget": 0,
                "dropped_commands": 0, "prediction_failures": 0, "serialize_failures": 0,
                "diagnosed": 1, "recorded": 0},
            "alarms": [{"location": "pinion", "level": "alert", "state": "unacknowledged"},
                       {"location": "pinion", "level": "danger", "state": "normal"}],
            "node": "n1", "ownership_epoch": 2
        }],
        "counters": {"unknown_asset_frames": 0, "unknown_asset_commands": 0,
                     "worker_spawn_failures": 0, "serialize_failures": 0}
    }))
    .expect("NodeStatus");
    b.apply_status(&status, 42);
    let a = b.asset("wt07").expect("listed from the status");
    assert_eq!(a.condition(), Condition::Alert);
    let row = &a.alarms[&(Location::Pinion, Level::Alert)];
    assert_eq!(
        (row.state, row.since_wall_ns, row.set_limit),
        (AlarmState::Unacknowledged, 42, 0.2)
    );
    assert_eq!(
        (a.node.as_deref(), a.ownership_epoch),
        (Some("n1"), Some(2))
    );
    let v = b.version();
    b.apply_status(&status, 43);
    assert_eq!(b.version(), v, "the same status changes nothing");
}

#[test]
fn trends_and_the_kept_messages_are_bounded() {
    let mut b = board();
    for w in 0..(TREND_POINTS as u64 + 10) {
        take(
            &mut b,
            "wt01",
            "diagnosis",
            &diagnosis("wt01", w, Some(1015.0), Some(("pinion", 0.3))),
            w,
        );
    }
    let a = b.asset("wt01").expect("seen");
    assert_eq!(a.trend.len(), TREND_POINTS);
    assert_eq!(
        a.trend.front().map(|p| p.time_ns),
        Some(11 * 10_000_000_000)
    );
    assert_eq!(a.trend.back().and_then(|p| p.pinion_severity), Some(0.3));
    assert_eq!(a.trend.back().and_then(|p| p.wheel_severity), None);
    assert_eq!(
        a.history.len(),
        TREND_POINTS + 10,
        "all kept: under both bounds"
    );
}
