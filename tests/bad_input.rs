//! Bad input (issue: reliability): each kind of bad frame or command is rejected with an error
//! that names what was wrong, counted, logged as a `foxglove.Log` record for the MCAP file, and
//! the asset's pipeline keeps running: good frames after it are still accepted and diagnosed.

mod common;

use std::sync::Arc;

use geartwin::stream::messages::VibrationFrame;
use geartwin::stream::protobuf;
use geartwin::stream::schemas::{self, FrameEncoding};
use geartwin::twin::asset::{AssetPipeline, Emitted};
use geartwin::twin::settings::TwinSettings;
use geartwin::twin::validate::{FrameLimits, FrameValidator, Rejection};

fn frames(n_s: f64) -> Vec<VibrationFrame> {
    let mut rig = common::rig("wt01", 5, n_s, vec![]);
    std::iter::from_fn(|| rig.next_frame().expect("frame")).collect()
}

/// Moves a frame (samples and pulses) in time.
fn shift(f: &mut VibrationFrame, by_ns: i64) {
    let mv = |t: &mut u64| *t = t.saturating_add_signed(by_ns);
    mv(&mut f.start_time_ns);
    if let Some(t) = f.tach.as_mut() {
        t.pinion_pulse_times_ns.iter_mut().for_each(mv);
        t.wheel_pulse_times_ns.iter_mut().for_each(mv);
    }
    for t in &mut f.tachs {
        t.pulse_times_ns.iter_mut().for_each(mv);
    }
}

fn json(f: &VibrationFrame) -> Vec<u8> {
    serde_json::to_vec(f).expect("json")
}

fn logs(out: &[Emitted]) -> Vec<String> {
    out.iter()
        .filter(|e| e.schema.name == schemas::FOXGLOVE_LOG.name)
        .map(|e| {
            let v: serde_json::Value = serde_json::from_slice(&e.payload).expect("log json");
            v["message"].as_str().unwrap_or_default().to_string()
        })
        .collect()
}

/// Feeds a bad payload after the good frames so far and asserts it is rejected, counted and
/// logged with `expect` in the message.
fn rejected(p: &mut AssetPipeline, payload: &[u8], expect: &str) {
    let before = p.counters();
    let out = p.on_frame(payload);
    let after = p.counters();
    assert_eq!(after.received, before.received + 1);
    assert_eq!(
        after.rejected,
        before.rejected + 1,
        "not rejected: {expect}"
    );
    assert_eq!(after.accepted, before.accepted);
    let l = logs(&out);
    assert!(
        l.iter().any(|m| m.contains(expect)),
        "log {l:?} lacks {expect:?}"
    );
    assert!(
        !out.iter()
            .any(|e| e.schema.name == schemas::VIBRATION_FRAME.name),
        "a rejected frame must not be recorded as accepted"
    );
}

#[test]
fn every_kind_of_bad_frame_is_rejected_counted_logged_and_the_pipeline_goes_on() {
    let good = frames(22.0);
    let settings = common::twin_settings(10.0);
    let banks = common::banks(&settings);
    let mut p = AssetPipeline::new("wt01", Arc::new(settings), banks);
    for f in &good[..50] {
        p.on_frame(&json(f));
    }
    let last = good[49].clone();
    let mut next = good[50].clone();

    rejected(
        &mut p,
        b"{\"schema_version\": 1, \"asset\": ",
        "not a VibrationFrame: EOF",
    );
    rejected(
        &mut p,
        br#"{"asset":"wt01","location":"pinion","level":"alert"}"#,
        "unknown field `location`",
    );
    let mut extra: serde_json::Value = serde_json::to_value(&next).expect("v");
    extra["gain_db"] = serde_json::json!(3);
    rejected(
        &mut p,
        &serde_json::to_vec(&extra).expect("j"),
        "unknown field `gain_db`",
    );
    // The rig speaks version 2; the same frame as a version-1 publisher sends it.
    let v1_next = common::as_version_1(&next);
    // A version-1 frame without its required `tach`.
    let mut missing: serde_json::Value = serde_json::to_value(&v1_next).expect("v");
    missing.as_object_mut().expect("o").remove("tach");
    rejected(
        &mut p,
        &serde_json::to_vec(&missing).expect("j"),
        "missing field `tach`",
    );
    // Version 1 and 2 fields are not mixed: each says which version it belongs to.
    let mut v1_with_tachs: serde_json::Value = serde_json::to_value(&v1_next).expect("v");
    v1_with_tachs["tachs"] = serde_json::json!([
        {"shaft": "input", "pulses_per_rev": 10, "pulse_times_ns": []}
    ]);
    rejected(
        &mut p,
        &serde_json::to_vec(&v1_with_tachs).expect("j"),
        "`tachs` is a version-2 field",
    );
    let mut v2_with_tach: serde_json::Value = serde_json::to_value(&v1_next).expect("v");
    v2_with_tach["schema_version"] = 2.into();
    rejected(
        &mut p,
        &serde_json::to_vec(&v2_with_tach).expect("j"),
        "`tach` is a version-1 field",
    );
    // JSON has no NaN: serde writes null, and a huge literal overflows.
    let mut nan = next.clone();
    nan.channels[0].samples[7] = f64::NAN;
    rejected(&mut p, &json(&nan), "invalid type: null, expected f64");
    let text = String::from_utf8(json(&next)).expect("utf8");
    let first = next.channels[0].samples[0].to_string();
    let inf = text.replacen(&first, "1e999", 1);
    rejected(&mut p, inf.as_bytes(), "not a VibrationFrame");
    let mut empty = next.clone();
    empty.channels[0].samples.clear();
    rejected(&mut p, &json(&empty), "empty frame");
    let mut no_channels = next.clone();
    no_channels.channels.clear();
    rejected(&mut p, &json(&no_channels), "no channels");
    let oversize = p.on_oversize(64 << 20);
    assert!(logs(&oversize)
        .iter()
        .any(|m| m.contains("exceeds the limit")));
    let mut rate = next.clone();
    rate.sample_rate_hz = 20_000.0;
    rejected(&mut p, &json(&rate), "sample rate changed mid-stream");
    let mut chans = next.clone();
    chans.channels[0].name = "acc_wheel_x_mps2".into();
    rejected(&mut p, &json(&chans), "channel set changed");
    rejected(&mut p, &json(&last), "sequence number repeated");
    let mut back = last.clone();
    back.sequence -= 3;
    rejected(&mut p, &json(&back), "going backwards");
    let mut future = next.clone();
    shift(&mut future, 3_600_000_000_000);
    rejected(&mut p, &json(&future), "timestamp in the future");
    let mut past = next.clone();
    shift(&mut past, -2_000_000_000);
    rejected(&mut p, &json(&past), "start time goes backwards");
    let mut fast = next.clone();
    *fast.pulses_mut("pinion").expect("a pinion tach") =
        vec![next.start_time_ns + 1_000, next.start_time_ns + 2_000];
    rejected(&mut p, &json(&fast), "implausible");
    let mut outside = next.clone();
    *outside.pulses_mut("wheel").expect("a wheel tach") = vec![next.start_time_ns + 500_000_000];
    rejected(&mut p, &json(&outside), "outside the frame");
    let mut wrong_asset = next.clone();
    wrong_asset.asset = "wt02".into();
    rejected(
        &mut p,
        &json(&wrong_asset),
        "does not match the key's asset",
    );

    // A duplicated pulse is repaired (dropped, logged), the frame accepted.
    let dup_at = next.once_per_rev_pulses_ns("pinion").first().copied();
    if let Some(t) = dup_at {
        next.pulses_mut("pinion")
            .expect("a pinion tach")
            .insert(0, t);
        let out = p.on_frame(&json(&next));
        assert!(logs(&out)
            .iter()
            .any(|m| m.contains("duplicated pinion tach pulse")));
    } else {
        p.on_frame(&json(&next));
    }
    // A skipped sequence number is accepted and counted as lost.
    let out = p.on_frame(&json(&good[53]));
    assert!(logs(&out).iter().any(|m| m.contains("2 frame(s) lost")));
    assert_eq!(p.counters().lost_by_gap, 2);
    // A restarted source (sequence 0 again, its clock from 0) begins a new stream.
    let out = p.on_frame(&json(&good[0]));
    assert!(
        logs(&out)
            .iter()
            .any(|m| m.contains("the source restarted")),
        "{:?}",
        logs(&out)
    );
    for f in &good[1..54] {
        p.on_frame(&json(f));
    }
    // The pipeline goes on: the rest is accepted and diagnosed.
    let before = p.counters();
    for f in &good[54..] {
        p.on_frame(&json(f));
    }
    let c = p.counters();
    assert_eq!(c.accepted - before.accepted, (good.len() - 54) as u64);
    assert_eq!(c.lost_by_gap, 2, "a restart is not a gap");
    assert!(c.diagnosed >= 1, "{c:?}");
    assert_eq!(c.received, c.accepted + c.rejected);
}

#[test]
fn bad_commands_are_refused_with_the_reason_and_change_nothing() {
    let settings = common::twin_settings(TwinSettings::default().hop_s());
    let banks = common::banks(&settings);
    let mut p = AssetPipeline::new("wt01", Arc::new(settings), banks);
    let before = p.status();
    for (payload, expect) in [
        (&b"not json"[..], "not an AlarmCommand"),
        (br#"{"asset":"wt01","location":"gearbox","level":"alert","user":"a","action":"acknowledge"}"#, "unknown alarm wt01/gearbox/alert"),
        (br#"{"asset":"wt09","location":"wheel","level":"alert","user":"a","action":"acknowledge"}"#, "command for asset `wt09`"),
        (br#"{"asset":"wt01","location":"wheel","level":"alert","user":"a","action":"acknowledge"}"#, "wheel"),
    ] {
        let out = p.on_command(payload);
        let l = logs(&out);
        assert!(l.iter().any(|m| m.contains("refused") && m.contains(expect)), "{l:?} lacks {expect}");
        assert!(out.iter().any(|e| e.schema.name == schemas::ALARM_COMMAND.name), "input recorded");
    }
    assert_eq!(p.status(), before);
}

#[test]
fn limits_reject_oversized_frames_before_decoding() {
    let limits = FrameLimits {
        max_payload_bytes: 1000,
        ..FrameLimits::default()
    };
    let mut v = FrameValidator::new("wt01", limits);
    let f = &frames(0.1)[0];
    let e = v.accept_payload(&json(f)).expect_err("too large");
    assert!(matches!(e, Rejection::TooLarge { .. }), "{e}");
    let limits = FrameLimits {
        max_samples: 100,
        ..FrameLimits::default()
    };
    let mut v = FrameValidator::new("wt01", limits);
    let e = v.accept_payload(&json(f)).expect_err("too many samples");
    assert!(e.to_string().contains("exceed the limit of 100"), "{e}");
}

/// Feeds a bad protobuf payload and asserts it is rejected as `kind`, counted and logged with
/// `expect` in the message.
fn rejected_protobuf(p: &mut AssetPipeline, payload: &[u8], kind: &str, expect: &str) {
    let before = p.counters();
    let out = p.on_frame_encoded(payload, FrameEncoding::Protobuf);
    let after = p.counters();
    assert_eq!(after.received, before.received + 1);
    assert_eq!(
        after.rejected,
        before.rejected + 1,
        "not rejected: {expect}"
    );
    assert_eq!(after.accepted, before.accepted);
    let l = logs(&out);
    assert!(
        l.iter()
            .any(|m| m.contains(&format!("rejected ({kind})")) && m.contains(expect)),
        "log {l:?} lacks {kind}: {expect:?}"
    );
    assert!(
        !out.iter()
            .any(|e| e.schema.name == schemas::VIBRATION_FRAME.name),
        "a rejected frame must not be recorded as accepted"
    );
}

#[test]
fn protobuf_frames_that_do_not_decode_are_rejected_counted_and_the_pipeline_goes_on() {
    let good = frames(12.0);
    let settings = common::twin_settings(10.0);
    let banks = common::banks(&settings);
    let mut p = AssetPipeline::new("wt01", Arc::new(settings), banks);
    let pb = |f: &VibrationFrame| protobuf::encode_frame(f);
    // Good frames, the encoding switching on the way (a rig restarted with --encoding): every
    // one accepted and recorded in its own encoding.
    for (i, f) in good[..40].iter().enumerate() {
        let out = if i % 2 == 0 {
            p.on_frame_encoded(&pb(f), FrameEncoding::Protobuf)
        } else {
            p.on_frame(&json(f))
        };
        let recorded: Vec<_> = out
            .iter()
            .filter(|e| e.schema.name == schemas::VIBRATION_FRAME.name)
            .collect();
        assert_eq!(recorded.len(), 1, "frame {i}");
        let expected = if i % 2 == 0 {
            FrameEncoding::Protobuf
        } else {
            FrameEncoding::Json
        };
        assert_eq!(recorded[0].schema.encoding, expected, "frame {i}");
    }
    assert_eq!(p.counters().accepted, 40);
    let next = good[40].clone();
    let bytes = pb(&next);

    let half = &bytes[..bytes.len() / 2];
    rejected_protobuf(
        &mut p,
        half,
        "decode",
        "does not decode as geartwin.VibrationFrame",
    );
    rejected_protobuf(
        &mut p,
        &[0xff; 64],
        "decode",
        "protobuf payload of 64 bytes",
    );
    // A JSON frame sent with the protobuf encoding is not a protobuf frame.
    rejected_protobuf(&mut p, &json(&next), "decode", "geartwin.VibrationFrame");
    // Protobuf carries NaN (JSON cannot): decoded, then refused by the validator.
    let mut nan = next.clone();
    nan.channels[0].samples[3] = f64::NAN;
    rejected_protobuf(&mut p, &pb(&nan), "invalid", "not finite");
    let mut wrong_asset = next.clone();
    wrong_asset.asset = "wt02".into();
    rejected_protobuf(&mut p, &pb(&wrong_asset), "invalid", "does not match");
    // An empty payload is a frame with every field at its default: no channels.
    rejected_protobuf(&mut p, &[], "invalid", "schema_version 0");

    // The pipeline goes on, protobuf only now: accepted, no gap, diagnosed.
    for f in &good[40..] {
        p.on_frame_encoded(&pb(f), FrameEncoding::Protobuf);
    }
    let c = p.counters();
    assert_eq!(c.accepted, good.len() as u64);
    assert_eq!(c.rejected, 6);
    assert_eq!(c.lost_by_gap, 0);
    assert!(c.diagnosed >= 1, "{c:?}");
    assert_eq!(c.received, c.accepted + c.rejected);
}
