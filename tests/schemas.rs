//! The JSON Schemas of `schemas/` against the messages the library really emits: frames cut from
//! a simulated record, diagnoses of simulated records (Poincaré on and off, with a healthy
//! baseline, tacholess, with a tach gap) matched against a small real signature bank, every event
//! of an alarm node driven through its states, every operator command, and constructed twin and
//! node states. Negative checks prove the schemas reject what the Rust types reject.

mod common;

use geartwin::alarm::{
    AlarmCommand, AlarmConfig, AlarmEvent, AlarmInput, AlarmNode, AlarmState, CommandAction,
    Evidence, Level, Location, Operating, SensorFault, ShelveRequest,
};
use geartwin::daq::{acquire, SensorConfig, SensorRecord};
use geartwin::diagnostics::pipeline::{diagnose, PipelineConfig, SignalInput, SpeedSource};
use geartwin::diagnostics::prognosis::PrognosisConfig;
use geartwin::diagnostics::report::{Diagnosis, Verdict};
use geartwin::diagnostics::signatures::DefectEstimate;
use geartwin::model::{Config, DefectGear, GearModel};
use geartwin::stream::messages::{
    s_to_ns, AlarmStatus, AssetCounters, AssetStatus, ChannelDiagnosis, DiagnosisMessage,
    LatestDiagnosis, NodeCounters, NodeStatus, OperatingPoint, PrognosisMessage, PrognosisStatus,
    RecorderStatus, TwinChannelState, TwinMeasured, TwinPrediction, TwinResidual, TwinState,
    SCHEMA_VERSION,
};
use geartwin::stream::schemas::{self, SchemaDef};
use geartwin::twin::assembly::frames_from_record;
use geartwin::twin::prognostics::{Prognostics, WindowTimes};
use geartwin::twin::signatures::{
    build_bank, estimate_defect, record_input, verdict_of, SignatureSetup,
};
use jsonschema::Validator;
use serde::Serialize;
use serde_json::{json, Value};

const ASSET: &str = "wt07-hss";
const S: u64 = 1_000_000_000;

fn schema_value(def: SchemaDef) -> Value {
    serde_json::from_str(def.json).unwrap_or_else(|e| panic!("{} is not JSON: {e}", def.name))
}

fn validator(def: SchemaDef) -> Validator {
    jsonschema::draft202012::new(&schema_value(def))
        .unwrap_or_else(|e| panic!("{} does not compile: {e}", def.name))
}

fn errors(v: &Validator, instance: &Value) -> Vec<String> {
    v.iter_errors(instance)
        .map(|e| format!("{e} (at '{}', schema '{}')", e.instance_path, e.schema_path))
        .collect()
}

/// Serializes `msg` and asserts it validates; returns the JSON.
fn check<T: Serialize>(v: &Validator, what: &str, msg: &T) -> Value {
    let value = serde_json::to_value(msg).expect("serialize");
    let errs = errors(v, &value);
    assert!(
        errs.is_empty(),
        "{what} does not validate: {errs:#?}\n{value:#}"
    );
    value
}

/// Asserts that `valid`, changed by `change`, fails validation.
fn rejects(v: &Validator, what: &str, valid: &Value, change: impl FnOnce(&mut Value)) {
    let mut bad = valid.clone();
    change(&mut bad);
    assert_ne!(&bad, valid, "{what}: the change changed nothing");
    assert!(!v.is_valid(&bad), "{what} validates but must not:\n{bad:#}");
}

fn obj(v: &mut Value) -> &mut serde_json::Map<String, Value> {
    v.as_object_mut().expect("an object")
}

fn record(config: &Config, duration_s: f64, channels: &[&str], seed: u64) -> SensorRecord {
    let model = GearModel::new(config).expect("model");
    let sensor = SensorConfig {
        snr_db: Some(20.0),
        channels: channels.iter().map(|c| c.to_string()).collect(),
        seed,
        ..SensorConfig::default()
    };
    acquire(&model, duration_s, &sensor).expect("acquire")
}

fn with_defect(gear: DefectGear, severity: f64) -> Config {
    let mut c = Config::paper();
    c.defect.gear = gear;
    c.defect.severity = severity;
    c
}

/// Every leaf property of `schema` has a description (the style of `VibrationFrame.json`).
fn assert_described(name: &str, path: &str, schema: &Value) {
    match schema {
        Value::Object(map) => {
            if let Some(Value::Object(props)) = map.get("properties") {
                // Containers (objects with properties, arrays with items) describe their fields.
                let leaf = |p: &Value| p.get("properties").is_none() && p.get("items").is_none();
                for (key, prop) in props.iter().filter(|(_, p)| leaf(p)) {
                    assert!(
                        prop.get("description").is_some_and(Value::is_string),
                        "{name}: property {path}/properties/{key} has no description"
                    );
                }
            }
            // Conditions ("if") name properties without defining them.
            for (key, sub) in map.iter().filter(|(k, _)| *k != "if") {
                assert_described(name, &format!("{path}/{key}"), sub);
            }
        }
        Value::Array(items) => {
            for (i, sub) in items.iter().enumerate() {
                assert_described(name, &format!("{path}/{i}"), sub);
            }
        }
        _ => {}
    }
}

#[test]
fn every_schema_is_a_valid_draft_2020_12_schema() {
    for def in schemas::ALL {
        assert_eq!(schemas::by_name(def.name), Some(def));
        if def.name == schemas::FOXGLOVE_LOG.name {
            continue; // not ours to write
        }
        let schema = schema_value(def);
        if let Err(e) = jsonschema::draft202012::meta::validate(&schema) {
            panic!("{} is not a draft 2020-12 schema: {e}", def.name);
        }
        validator(def);
        assert_eq!(
            schema["$schema"], "https://json-schema.org/draft/2020-12/schema",
            "{}",
            def.name
        );
        // VibrationFrame is at version 2 (a real DAQ's frames; version 1 still read).
        let version = if def.name == schemas::VIBRATION_FRAME.name {
            2
        } else {
            1
        };
        assert_eq!(
            schema["$id"],
            format!("https://geartwin.dev/schemas/{}/{version}", def.name)
        );
        assert_eq!(schema["title"], def.name);
        let description = schema["description"].as_str().expect("a description");
        assert!(
            description.contains(&format!("Version {version}."))
                && description.contains("geartwin/"),
            "{}: the description names the key expression and the version",
            def.name
        );
        assert_described(def.name, "", &schema);
    }
}

#[test]
fn vibration_frames_validate() {
    let v = validator(schemas::VIBRATION_FRAME);
    let rec = record(
        &Config::paper(),
        1.0,
        &["acc_pinion_x_mps2", "acc_wheel_y_mps2"],
        7,
    );
    let points = [
        None,
        Some(OperatingPoint {
            pinion_rpm: Some(1015.0),
            pinion_torque_nm: Some(2500.0),
        }),
        Some(OperatingPoint {
            pinion_rpm: None,
            pinion_torque_nm: Some(2500.0),
        }),
        Some(OperatingPoint {
            pinion_rpm: None,
            pinion_torque_nm: None,
        }),
    ];
    // `frames_from_record` writes version 2; a version-1 publisher's frames of the same record
    // (`tach`, the pinion's operating point) are checked too.
    let (mut valid, mut with_op, mut v1, mut v1_op) = (None, None, None, None);
    for op in points {
        let frames = frames_from_record(&rec, ASSET, 4096, op);
        assert!(frames.len() > 5);
        for f in &frames {
            assert_eq!(f.schema_version, 2);
            let value = check(&v, &format!("frame {} ({op:?})", f.sequence), f);
            assert_eq!(value.get("operating_point").is_some(), op.is_some());
            let old = common::as_version_1(f);
            let old = check(&v, &format!("v1 frame {} ({op:?})", f.sequence), &old);
            if op.is_some_and(|p| p.pinion_rpm.is_some()) {
                with_op.get_or_insert_with(|| value.clone());
                v1_op.get_or_insert_with(|| old.clone());
            }
            valid.get_or_insert(value);
            v1.get_or_insert(old);
        }
    }
    let (valid, with_op) = (valid.unwrap(), with_op.unwrap());
    let (v1, v1_op) = (v1.unwrap(), v1_op.unwrap());
    rejects(&v, "extra operating-point field", &with_op, |f| {
        obj(&mut f["operating_point"]).insert("pinion_hz".into(), json!(16.9));
    });
    rejects(&v, "string rpm", &with_op, |f| {
        f["operating_point"]["speed_rpm"] = json!("1015")
    });
    rejects(&v, "v1 string rpm", &v1_op, |f| {
        f["operating_point"]["pinion_rpm"] = json!("1015")
    });
    rejects(&v, "extra field", &valid, |f| {
        obj(f).insert("gain".into(), json!(1.0));
    });
    rejects(&v, "extra channel field", &valid, |f| {
        obj(&mut f["channels"][0]).insert("gain".into(), json!(1.0));
    });
    rejects(&v, "extra tach-train field", &valid, |f| {
        obj(&mut f["tachs"][0]).insert("gain".into(), json!(1.0));
    });
    rejects(&v, "zero pulses per revolution", &valid, |f| {
        f["tachs"][0]["pulses_per_rev"] = json!(0)
    });
    rejects(&v, "v1 missing tach", &v1, |f| {
        obj(f).remove("tach");
    });
    rejects(&v, "v2 with a v1 tach", &valid, |f| {
        obj(f).insert("tach".into(), v1["tach"].clone());
    });
    rejects(&v, "string rate", &valid, |f| {
        f["sample_rate_hz"] = json!("25600")
    });
    rejects(&v, "schema_version 2 of a v1 frame", &v1, |f| {
        f["schema_version"] = json!(2)
    });
    rejects(&v, "schema_version 3", &valid, |f| {
        f["schema_version"] = json!(3)
    });
    rejects(&v, "negative sequence", &valid, |f| {
        f["sequence"] = json!(-1)
    });
    rejects(&v, "string sample", &valid, |f| {
        f["channels"][0]["samples"][0] = json!("1.0")
    });
}

/// A Diagnosis wrapped as the node publishes it.
fn message(
    index: u64,
    rec: &SensorRecord,
    details: Diagnosis,
    defect: Option<DefectEstimate>,
    sensor_fault: Option<SensorFault>,
) -> DiagnosisMessage {
    let start = s_to_ns(rec.signals.t0_s);
    DiagnosisMessage {
        schema_version: SCHEMA_VERSION,
        asset: ASSET.into(),
        window_index: index,
        window_start_ns: start,
        time_ns: start + s_to_ns(details.duration_s),
        frame_sequences: [4 * index, 4 * index + 3],
        channel: "acc_pinion_x_mps2".into(),
        model_pending: false,
        operating_point: OperatingPoint {
            pinion_rpm: Some(details.shaft_hz * 60.0),
            pinion_torque_nm: defect.as_ref().map(|_| 2500.0),
        },
        bank_pinion_rpm: defect.as_ref().map(|_| 1015.0),
        verdict: match &defect {
            Some(d) => verdict_of(d),
            None => details.verdict,
        },
        defect,
        sensor_fault,
        details: Some(details),
        channels: vec![],
        health_indicator: None,
        verdict_reason: None,
        reference_rpm: None,
        suspect: None,
        drivetrain: None,
        prognosis: None,
        node: Some("twin-2".into()),
        ownership_epoch: Some(3),
    }
}

/// The prognoses of a pinion severity that grows linearly (with a wobble) through its alert:
/// the first answer (too few points) and the last (an estimate with its curve).
fn prognoses() -> (PrognosisMessage, PrognosisMessage) {
    let mut stage = Prognostics::new(PrognosisConfig::default());
    let mut answers = Vec::new();
    for k in 0..60u64 {
        let s = 0.05 + 0.004 * k as f64 + 0.003 * (k as f64 * 2.1).sin();
        let estimate = DefectEstimate {
            location: DefectGear::Pinion,
            severity: s,
            severity_low: s - 0.01,
            severity_high: s + 0.01,
            outside_bank: false,
            distance_chi2: 3.0,
        };
        let times = WindowTimes {
            start_ns: k * 5_000_000_000,
            end_ns: k * 5_000_000_000 + 10_000_000_000,
        };
        answers.extend(stage.update(times, Some(&estimate), |g| {
            g == DefectGear::Pinion && s >= 0.2
        }));
    }
    let first = answers.first().expect("an answer after the alert").clone();
    let last = answers.last().expect("an answer").clone();
    assert_eq!(first.status, PrognosisStatus::TooFewPoints);
    assert_eq!(last.status, PrognosisStatus::Estimate);
    (first, last)
}

/// The diagnoses of the test: (what, message); also feeds the alarm test with real estimates.
struct Diagnosed {
    messages: Vec<(String, DiagnosisMessage)>,
    estimates: Vec<DefectEstimate>,
}

fn diagnosed() -> Diagnosed {
    let config = Config::paper();
    let poincare = PipelineConfig::default();
    let plain = PipelineConfig {
        poincare: None,
        ..PipelineConfig::default()
    };
    // A small real bank: 2-s records, S = 0.1 … 0.4.
    let setup = SignatureSetup {
        duration_s: 2.0,
        severities: vec![0.1, 0.2, 0.3, 0.4],
        noise_seeds: vec![101, 202],
        ..SignatureSetup::default()
    };
    let bank = build_bank(&config, &setup, &|| {}).expect("bank");

    let mut messages = Vec::new();
    let mut estimates = Vec::new();
    let healthy = record(&config, 8.0, &["acc_pinion_x_mps2"], 11);
    let input = record_input(&healthy, &config).unwrap();

    // Poincaré on and off, no baseline.
    let d = diagnose(&input, &poincare).expect("diagnose");
    assert!(d.poincare.is_some());
    let est = estimate_defect(&bank, &d);
    estimates.push(est.clone());
    messages.push((
        "poincare on".into(),
        message(0, &healthy, d, Some(est), None),
    ));
    let d = diagnose(&input, &plain).expect("diagnose");
    assert!(d.poincare.is_none());
    messages.push(("poincare off".into(), message(1, &healthy, d, None, None)));

    // As judged against a drivetrain baseline: a health indicator and a verdict.
    let mut d = diagnose(&input, &poincare).expect("diagnose");
    d.health_indicator = Some(0.42);
    d.verdict = Verdict::Healthy;
    d.verdict_reason = "every feature within the baseline's limit".into();
    messages.push(("baseline".into(), message(2, &healthy, d, None, None)));

    // Tacholess, and a tach with a missing pulse.
    let tacholess = SignalInput {
        speed: SpeedSource::Estimate,
        ..input.clone()
    };
    let d = diagnose(&tacholess, &plain).expect("diagnose");
    assert!(d.speed_estimate.is_some());
    messages.push((
        "tacholess".into(),
        message(3, &healthy, d, None, Some(SensorFault::Noisy)),
    ));
    let mut pulses = healthy.pinion_tach_s.clone();
    pulses.remove(40);
    let gappy = SignalInput {
        speed: SpeedSource::Tach(pulses),
        ..input.clone()
    };
    let d = diagnose(&gappy, &plain).expect("diagnose");
    assert!(!d.tach_gaps.is_empty());
    messages.push(("tach gap".into(), message(4, &healthy, d, None, None)));

    // Damaged gears against the bank.
    for (i, gear) in [DefectGear::Pinion, DefectGear::Wheel]
        .into_iter()
        .enumerate()
    {
        let c = with_defect(gear, 0.3);
        let rec = record(&c, 2.0, &["acc_pinion_x_mps2"], 900 + i as u64);
        let d = diagnose(&record_input(&rec, &c).unwrap(), &plain).expect("diagnose");
        let est = estimate_defect(&bank, &d);
        estimates.push(est.clone());
        messages.push((
            format!("{gear:?} 0.3"),
            message(5 + i as u64, &rec, d, Some(est), None),
        ));
    }
    // A growing pinion defect: its prognosis before a date and with one.
    let (early, dated) = prognoses();
    for (what, p) in [("prognosis pending", early), ("prognosis", dated)] {
        let (_, mut m) = messages[5].clone();
        m.prognosis = Some(p);
        messages.push((what.into(), m));
    }
    // A two-channel asset: each channel's own diagnosis, the second one flat.
    let (_, pinion) = messages[5].clone();
    let mut two = pinion.clone();
    two.channels = vec![
        ChannelDiagnosis {
            channel: "acc_pinion_x_mps2".into(),
            defect: pinion.defect.clone(),
            sensor_fault: None,
            verdict: pinion.verdict,
            combined: true,
            details: pinion.details.clone(),
        },
        ChannelDiagnosis {
            channel: "acc_wheel_xy45_mps2".into(),
            defect: None,
            sensor_fault: Some(SensorFault::Flat),
            verdict: Verdict::Unknown,
            combined: false,
            details: None,
        },
    ];
    two.sensor_fault = Some(SensorFault::Flat);
    messages.push(("two channels".into(), two));
    Diagnosed {
        messages,
        estimates,
    }
}

#[test]
fn diagnoses_validate_and_alarm_events_of_their_estimates_too() {
    let v = validator(schemas::DIAGNOSIS);
    let Diagnosed {
        messages,
        estimates,
    } = diagnosed();
    let mut values = Vec::new();
    for (what, m) in &messages {
        values.push(check(&v, &format!("diagnosis ({what})"), m));
    }
    let valid = &values[0];
    rejects(&v, "extra field", valid, |d| {
        obj(d).insert("hi".into(), json!(1.0));
    });
    rejects(&v, "missing details.indicators", valid, |d| {
        obj(&mut d["details"]).remove("indicators");
    });
    rejects(&v, "missing details.defect", valid, |d| {
        obj(&mut d["details"]).remove("defect");
    });
    rejects(&v, "wrong verdict", valid, |d| d["verdict"] = json!("ok"));
    rejects(&v, "wrong speed source", valid, |d| {
        d["details"]["speed_source"] = json!("tach")
    });
    rejects(&v, "wrong defect location", valid, |d| {
        d["defect"]["location"] = json!("gear")
    });
    rejects(&v, "string fs", valid, |d| {
        d["details"]["fs_hz"] = json!("25600")
    });
    rejects(&v, "string kurtosis", valid, |d| {
        d["details"]["indicators_wheel"]["kurtosis"] = json!("3")
    });
    rejects(&v, "three frame sequences", valid, |d| {
        d["frame_sequences"] = json!([0, 1, 2])
    });
    rejects(&v, "one-ended band", valid, |d| {
        d["details"]["broadband"]["band_hz"] = json!([2.0])
    });
    rejects(&v, "wrong sensor fault", valid, |d| {
        obj(d).insert("sensor_fault".into(), json!("broken"));
    });
    rejects(&v, "null poincare field", valid, |d| {
        d["details"]["poincare"]["clusters"] = Value::Null
    });
    let (baseline, tacholess, gap) = (&values[2], &values[3], &values[4]);
    rejects(&v, "string health indicator", baseline, |d| {
        d["details"]["health_indicator"] = json!("0.5")
    });
    // The word before issue 14: Rust still reads it, but today's schema describes today's wire
    // (old recordings carry the schema they were written with).
    rejects(&v, "the old PascalCase estimate source", tacholess, |d| {
        d["details"]["speed_estimate"]["source"] = json!("SpectralMeshComb")
    });
    rejects(&v, "a gap of no pulse", gap, |d| {
        d["details"]["tach_gaps"][0]["missing"] = json!(0)
    });

    alarm_events_validate(&estimates);
}

/// A running record with a severity on one location (the other healthy).
fn damage(t_s: u64, location: Location, severity: f64, evidence: &Evidence) -> AlarmInput {
    let (wheel, pinion) = match location {
        Location::Wheel => (severity, 0.0),
        _ => (0.0, severity),
    };
    AlarmInput {
        time_ns: t_s * S,
        wheel: Some(wheel),
        pinion: Some(pinion),
        evidence: evidence.clone(),
        ..AlarmInput::default()
    }
}

fn command(location: Location, level: Level, action: CommandAction) -> AlarmCommand {
    AlarmCommand {
        asset: ASSET.into(),
        location,
        level,
        user: "ana".into(),
        action,
        comment: Some("checked on site".into()),
    }
}

/// Drives real alarm nodes through every state and validates every event they emit.
fn alarm_events_validate(estimates: &[DefectEstimate]) {
    let v = validator(schemas::ALARM_EVENT);
    let evidence = Evidence {
        features: json!({"ln_signal_rms": 2.86, "ln_mesh1": 2.66}),
        signature_match: serde_json::to_value(&estimates[0]).unwrap(),
        config_hash: "3f2a9c".into(),
        software_version: env!("CARGO_PKG_VERSION").into(),
    };
    let mut events: Vec<AlarmEvent> = Vec::new();
    let mut n = AlarmNode::new(AlarmConfig::default()).expect("node");
    let wa = |n: &AlarmNode| n.state(ASSET, &Location::Wheel, Level::Alert);
    let cmd = |n: &mut AlarmNode, events: &mut Vec<AlarmEvent>, action, t_s: u64| {
        let e = n
            .command(&command(Location::Wheel, Level::Alert, action), t_s * S)
            .expect("command");
        events.push(e);
    };

    // Raise (three records of 0.3), acknowledge, shelve one-shot, unshelve, shelve timed and let
    // it expire, clear for the off-delay.
    for t in [0, 10, 20] {
        events.extend(n.evaluate(ASSET, &damage(t, Location::Wheel, 0.3, &evidence)));
    }
    assert_eq!(wa(&n), Some(AlarmState::Unacknowledged));
    cmd(&mut n, &mut events, CommandAction::Acknowledge, 25);
    cmd(
        &mut n,
        &mut events,
        CommandAction::Shelve {
            shelve: ShelveRequest::OneShot,
        },
        26,
    );
    cmd(&mut n, &mut events, CommandAction::Unshelve, 27);
    cmd(
        &mut n,
        &mut events,
        CommandAction::Shelve {
            shelve: ShelveRequest::Timed { duration_s: 120 },
        },
        28,
    );
    events.extend(n.tick(148 * S));
    assert_eq!(wa(&n), Some(AlarmState::Acknowledged));
    for t in (150..=230).step_by(10) {
        events.extend(n.evaluate(ASSET, &damage(t, Location::Wheel, 0.05, &evidence)));
    }
    assert_eq!(wa(&n), Some(AlarmState::Normal));
    // Out of service and back.
    cmd(&mut n, &mut events, CommandAction::RemoveFromService, 240);
    cmd(&mut n, &mut events, CommandAction::ReturnToService, 250);
    // The real estimates, each for three records: the located ones raise their alert.
    for (i, est) in estimates.iter().enumerate() {
        for k in 0..3 {
            let t_s = 300 + 30 * i as u64 + 10 * k;
            events.extend(n.evaluate(ASSET, &AlarmInput::from_defect(t_s * S, est)));
        }
    }
    for t in [400, 410, 420] {
        events.extend(n.evaluate(ASSET, &damage(t, Location::Pinion, 0.7, &evidence)));
    }
    // A sensor fault suppresses the active damage alarms and raises the sensor alarm; idling
    // suppresses everything; the fault going returns the sensor alarm unacknowledged.
    let fault = AlarmInput {
        sensor_fault: Some(SensorFault::Flat),
        ..damage(430, Location::Pinion, 0.7, &evidence)
    };
    events.extend(n.evaluate(ASSET, &fault));
    let idle = AlarmInput {
        operating: Operating::Idle,
        ..damage(440, Location::Pinion, 0.0, &evidence)
    };
    events.extend(n.evaluate(ASSET, &idle));
    events.extend(n.evaluate(ASSET, &damage(450, Location::Pinion, 0.0, &evidence)));
    let out_of_bins = AlarmInput {
        operating: Operating::OutOfBins,
        ..damage(460, Location::Pinion, 0.0, &evidence)
    };
    events.extend(n.evaluate(ASSET, &out_of_bins));
    // Chattering and a flood: a non-latching alarm raised and cleared again and again.
    let mut config = AlarmConfig::default();
    config.wheel.alert.latching = false;
    config.wheel.alert.persistence_k = 1;
    config.wheel.alert.persistence_n = 1;
    config.wheel.alert.off_delay_s = 0.0;
    let mut m = AlarmNode::new(config).expect("node");
    for t in 0..12 {
        events.extend(m.evaluate(ASSET, &damage(2 * t, Location::Wheel, 0.3, &evidence)));
        events.extend(m.evaluate(ASSET, &damage(2 * t + 1, Location::Wheel, 0.0, &evidence)));
    }

    let mut values = Vec::new();
    for (i, e) in events.iter().enumerate() {
        values.push(check(&v, &format!("event {i} ({})", e.reason), e));
    }
    for state in AlarmState::ALL {
        assert!(
            events.iter().any(|e| e.state == state),
            "no event into {state}"
        );
    }
    assert!(events.iter().any(|e| e.user.as_deref() == Some("ana")));
    assert!(events.iter().any(|e| e.user.is_none()));
    assert!(events.iter().any(|e| e.chattering) && events.iter().any(|e| e.flood));
    assert!(events.iter().any(|e| e.evidence.features.is_null()));
    assert!(events.iter().any(|e| e.location == Location::Sensor));
    assert!(events.iter().any(|e| e.level == Level::Danger));

    let valid = values
        .iter()
        .find(|e| e.get("user").is_some())
        .expect("an event of a command");
    rejects(&v, "missing evidence", valid, |e| {
        obj(e).remove("evidence");
    });
    rejects(&v, "missing evidence.config_hash", valid, |e| {
        obj(&mut e["evidence"]).remove("config_hash");
    });
    rejects(&v, "wrong state", valid, |e| e["state"] = json!("active"));
    rejects(&v, "wrong previous state", valid, |e| {
        e["previous_state"] = json!("Acknowledged")
    });
    // A location is a name (a drivetrain component's, or wheel, pinion, sensor), never empty.
    rejects(&v, "empty location", valid, |e| e["location"] = json!(""));
    rejects(&v, "location not a name", valid, |e| {
        e["location"] = json!(2)
    });
    rejects(&v, "wrong component kind", valid, |e| {
        e["component_kind"] = json!("shaft")
    });
    rejects(&v, "wrong level", valid, |e| e["level"] = json!("warning"));
    rejects(&v, "string severity", valid, |e| {
        e["severity"] = json!("0.3")
    });
    rejects(&v, "null user", valid, |e| e["user"] = Value::Null);
    rejects(&v, "string flood", valid, |e| e["flood"] = json!("false"));
}

#[test]
fn alarm_commands_validate() {
    let v = validator(schemas::ALARM_COMMAND);
    let actions = [
        CommandAction::Acknowledge,
        CommandAction::Shelve {
            shelve: ShelveRequest::OneShot,
        },
        CommandAction::Shelve {
            shelve: ShelveRequest::Timed { duration_s: 600 },
        },
        CommandAction::Unshelve,
        CommandAction::RemoveFromService,
        CommandAction::ReturnToService,
    ];
    for action in actions {
        for (location, level) in [
            (Location::Wheel, Level::Alert),
            (Location::Pinion, Level::Danger),
            (Location::Sensor, Level::Alert),
        ] {
            let mut c = command(location, level, action);
            check(&v, &format!("{action:?}"), &c);
            c.comment = None;
            check(&v, &format!("{action:?} without comment"), &c);
        }
    }

    // What a Python client sends (json.dumps of a dict): each validates and parses into the
    // Rust type.
    let client = [
        r#"{"asset": "wt01", "location": "wheel", "level": "alert", "user": "bo", "action": "acknowledge"}"#,
        r#"{"asset": "wt01", "location": "pinion", "level": "danger", "user": "ana", "action": "shelve", "shelve": {"kind": "timed", "duration_s": 600}}"#,
        r#"{"asset": "wt01", "location": "pinion", "level": "danger", "user": "ana", "action": "shelve", "shelve": {"kind": "one_shot"}, "comment": "crane lift"}"#,
        r#"{"asset": "wt01", "location": "pinion", "level": "danger", "user": "ana", "action": "unshelve"}"#,
        r#"{"asset": "wt01", "location": "sensor", "level": "alert", "user": "ana", "action": "remove_from_service", "comment": "cable swap"}"#,
        r#"{"asset": "wt01", "location": "sensor", "level": "alert", "user": "ana", "action": "return_to_service"}"#,
    ];
    for text in client {
        let value: Value = serde_json::from_str(text).unwrap();
        let errs = errors(&v, &value);
        assert!(errs.is_empty(), "{text}: {errs:#?}");
        let parsed: AlarmCommand = serde_json::from_str(text).expect(text);
        assert_eq!(serde_json::to_value(&parsed).unwrap(), value, "{text}");
    }

    let ack: Value = serde_json::from_str(client[0]).unwrap();
    let timed: Value = serde_json::from_str(client[1]).unwrap();
    let one_shot: Value = serde_json::from_str(client[2]).unwrap();
    // Each of these the Rust type rejects too.
    let rust_rejects = |what: &str, bad: &Value| {
        assert!(
            serde_json::from_value::<AlarmCommand>(bad.clone()).is_err(),
            "{what}: the Rust type accepts it"
        );
    };
    let mut bad = ack.clone();
    bad["action"] = json!("shelve");
    rejects(&v, "shelve without shelve", &ack, |c| {
        c["action"] = json!("shelve")
    });
    rust_rejects("shelve without shelve", &bad);
    rejects(&v, "wrong action", &ack, |c| c["action"] = json!("ack"));
    rejects(&v, "wrong action case", &ack, |c| {
        c["action"] = json!("Acknowledge")
    });
    rejects(&v, "missing action", &ack, |c| {
        obj(c).remove("action");
    });
    rejects(&v, "missing user", &ack, |c| {
        obj(c).remove("user");
    });
    rejects(&v, "wrong level", &ack, |c| c["level"] = json!("high"));
    rejects(&v, "number asset", &ack, |c| c["asset"] = json!(1));
    rejects(&v, "acknowledge with a shelve", &ack, |c| {
        obj(c).insert("shelve".into(), json!({"kind": "one_shot"}));
    });
    rejects(&v, "timed without duration", &timed, |c| {
        obj(&mut c["shelve"]).remove("duration_s");
    });
    rejects(&v, "string duration", &timed, |c| {
        c["shelve"]["duration_s"] = json!("600")
    });
    rejects(&v, "zero duration", &timed, |c| {
        c["shelve"]["duration_s"] = json!(0)
    });
    rejects(&v, "fractional duration", &timed, |c| {
        c["shelve"]["duration_s"] = json!(1.5)
    });
    rejects(&v, "one-shot with a duration", &one_shot, |c| {
        c["shelve"]["duration_s"] = json!(60)
    });
    rejects(&v, "wrong shelve kind", &one_shot, |c| {
        c["shelve"]["kind"] = json!("oneshot")
    });
    rejects(&v, "string shelve", &one_shot, |c| {
        c["shelve"] = json!("one_shot")
    });
}

fn twin_state(pinion_rpm: f64) -> TwinState {
    TwinState {
        schema_version: SCHEMA_VERSION,
        asset: ASSET.into(),
        frame_sequence: 41,
        time_ns: 41 * 160 * 1_000_000,
        duration_s: 0.16,
        channel: "acc_pinion_x_mps2".into(),
        pinion_rpm,
        pinion_torque_nm: 2500.0,
        predicted: TwinPrediction {
            dte_mean_m: 1.2e-5,
            dte_rms_m: 2.1e-6,
            dte_min_m: -6.0e-5,
            dte_max_m: 1.9e-5,
            acc_rms_mps2: 17.4,
            mesh_amplitude_mps2: 14.3,
        },
        measured: TwinMeasured {
            acc_rms_mps2: 17.5,
            mesh_amplitude_mps2: 14.1,
        },
        residual: TwinResidual {
            mesh_amplitude_mps2: -0.2,
            rms_ratio_db: 0.05,
        },
        channels: vec![],
        node: Some("twin-2".into()),
        ownership_epoch: Some(3),
    }
}

/// [`twin_state`] of a two-channel asset.
fn twin_state_of_two(pinion_rpm: f64) -> TwinState {
    let one = twin_state(pinion_rpm);
    let channel = |name: &str, scale: f64| TwinChannelState {
        channel: name.into(),
        predicted_acc_rms_mps2: one.predicted.acc_rms_mps2 * scale,
        predicted_mesh_amplitude_mps2: one.predicted.mesh_amplitude_mps2 * scale,
        measured: one.measured,
        residual: one.residual,
    };
    TwinState {
        channels: vec![
            channel("acc_pinion_x_mps2", 1.0),
            channel("acc_wheel_z_mps2", 0.3),
        ],
        ..one
    }
}

#[test]
fn twin_states_validate() {
    let v = validator(schemas::TWIN_STATE);
    let valid = check(&v, "twin state", &twin_state(1015.0));
    check(&v, "twin state at rest", &twin_state(0.0));
    let two = check(&v, "two-channel twin state", &twin_state_of_two(1015.0));
    rejects(&v, "channel without residual", &two, |t| {
        obj(&mut t["channels"][1]).remove("residual");
    });
    rejects(&v, "extra field", &valid, |t| {
        obj(t).insert("phase_rad".into(), json!(0.0));
    });
    rejects(&v, "extra predicted field", &valid, |t| {
        obj(&mut t["predicted"]).insert("dte_mean".into(), json!(0.0));
    });
    rejects(&v, "missing residual", &valid, |t| {
        obj(t).remove("residual");
    });
    rejects(&v, "missing measured.acc_rms_mps2", &valid, |t| {
        obj(&mut t["measured"]).remove("acc_rms_mps2");
    });
    rejects(&v, "string rpm", &valid, |t| {
        t["pinion_rpm"] = json!("1015")
    });
    rejects(&v, "schema_version 2", &valid, |t| {
        t["schema_version"] = json!(2)
    });
    rejects(&v, "fractional frame_sequence", &valid, |t| {
        t["frame_sequence"] = json!(4.5)
    });
}

#[test]
fn node_statuses_validate() {
    let v = validator(schemas::NODE_STATUS);
    let mut alarms = AlarmNode::new(AlarmConfig::default()).expect("node");
    for t in [0, 10, 20] {
        alarms.evaluate(
            ASSET,
            &damage(t, Location::Pinion, 0.7, &Evidence::default()),
        );
    }
    let states: Vec<AlarmStatus> = alarms
        .states(ASSET)
        .into_iter()
        .map(|(k, state)| AlarmStatus {
            location: k.location,
            level: k.level,
            state,
        })
        .collect();
    assert_eq!(states.len(), 5);
    let counters = AssetCounters {
        received: 120,
        accepted: 118,
        rejected: 2,
        lost_by_gap: 1,
        dropped_overload: 0,
        dropped_byte_budget: 3,
        dropped_commands: 1,
        prediction_failures: 4,
        serialize_failures: 0,
        diagnosed: 11,
        recorded: 150,
    };
    let defect = DefectEstimate {
        location: DefectGear::Pinion,
        severity: 0.62,
        severity_low: 0.55,
        severity_high: 0.7,
        outside_bank: false,
        distance_chi2: 18.3,
    };
    let full = NodeStatus {
        schema_version: SCHEMA_VERSION,
        node: "node-a".into(),
        software_version: env!("CARGO_PKG_VERSION").into(),
        config_hash: "3f2a9c".into(),
        time_ns: 1_765_000_000 * S,
        uptime_s: 3600.5,
        assets: vec![
            AssetStatus {
                asset: ASSET.into(),
                counters,
                latest: Some(LatestDiagnosis {
                    time_ns: 20 * S,
                    verdict: Verdict::Danger,
                    defect: Some(defect),
                }),
                alarms: states.clone(),
                prediction_error: Some("twin model at 1015 rpm, 2500 N·m: invalid setting".into()),
                node: Some("node-a".into()),
                ownership_epoch: Some(2),
                commission: None,
            },
            AssetStatus {
                asset: "wt08".into(),
                counters: AssetCounters::default(),
                latest: Some(LatestDiagnosis {
                    time_ns: 20 * S,
                    verdict: Verdict::Unknown,
                    defect: None,
                }),
                alarms: Vec::new(),
                prediction_error: None,
                node: None,
                ownership_epoch: None,
                commission: None,
            },
            AssetStatus {
                asset: "wt09".into(),
                counters: AssetCounters::default(),
                latest: None,
                alarms: states,
                prediction_error: None,
                node: Some("node-a".into()),
                ownership_epoch: Some(1),
                commission: None,
            },
        ],
        recorder: Some(RecorderStatus {
            file: "/var/lib/geartwin/rec-0001.mcap".into(),
            written: 150,
            dropped: 3,
            error: Some("No space left on device (os error 28)".into()),
        }),
        counters: NodeCounters {
            unknown_asset_frames: 7,
            unknown_asset_commands: 1,
            worker_spawn_failures: 2,
            serialize_failures: 0,
        },
        fleet: Some(geartwin::stream::messages::FleetStatus {
            capacity: 45,
            members: vec!["node-a".into(), "node-b".into()],
            owned: 2,
            known_assets: 5,
            unowned: vec!["wt11".into()],
            unowned_count: 1,
            refused_asset_names: 0,
            frames_for_other_owners: 120,
            handovers_in: 1,
            handovers_out: 0,
            windows_lost_in_handovers: 1,
        }),
    };
    let valid = check(&v, "full status", &full);
    let mut quiet = full.clone();
    quiet.recorder.as_mut().unwrap().error = None;
    check(&v, "recorder without error", &quiet);
    quiet.recorder = None;
    quiet.assets.clear();
    check(&v, "no recorder, no assets", &quiet);

    rejects(&v, "extra field", &valid, |s| {
        obj(s).insert("pid".into(), json!(1));
    });
    rejects(&v, "extra counter", &valid, |s| {
        obj(&mut s["assets"][0]["counters"]).insert("late".into(), json!(0));
    });
    rejects(&v, "fleet without capacity", &valid, |s| {
        obj(&mut s["fleet"]).remove("capacity");
    });
    rejects(&v, "epoch zero", &valid, |s| {
        s["assets"][0]["ownership_epoch"] = json!(0);
    });
    rejects(&v, "extra recorder field", &valid, |s| {
        obj(&mut s["recorder"]).insert("bytes".into(), json!(0));
    });
    rejects(&v, "missing counter", &valid, |s| {
        obj(&mut s["assets"][0]["counters"]).remove("rejected");
    });
    for counter in [
        "dropped_byte_budget",
        "dropped_commands",
        "prediction_failures",
        "serialize_failures",
    ] {
        rejects(&v, counter, &valid, |s| {
            obj(&mut s["assets"][0]["counters"]).remove(counter);
        });
    }
    rejects(&v, "missing node counters", &valid, |s| {
        obj(s).remove("counters");
    });
    rejects(&v, "missing worker_spawn_failures", &valid, |s| {
        obj(&mut s["counters"]).remove("worker_spawn_failures");
    });
    rejects(&v, "extra node counter", &valid, |s| {
        obj(&mut s["counters"]).insert("late".into(), json!(0));
    });
    rejects(&v, "number prediction_error", &valid, |s| {
        s["assets"][0]["prediction_error"] = json!(1)
    });
    rejects(&v, "missing assets", &valid, |s| {
        obj(s).remove("assets");
    });
    rejects(&v, "wrong verdict", &valid, |s| {
        s["assets"][0]["latest"]["verdict"] = json!("Danger")
    });
    rejects(&v, "wrong alarm state", &valid, |s| {
        s["assets"][0]["alarms"][0]["state"] = json!("active")
    });
    rejects(&v, "wrong defect location", &valid, |s| {
        s["assets"][0]["latest"]["defect"]["location"] = json!("both")
    });
    rejects(&v, "string uptime", &valid, |s| {
        s["uptime_s"] = json!("3600")
    });
    rejects(&v, "negative counter", &valid, |s| {
        s["assets"][0]["counters"]["received"] = json!(-1)
    });
    rejects(&v, "null recorder", &valid, |s| s["recorder"] = Value::Null);
}

/// Everything the node's per-asset pipeline emits, from real rig frames with a defect onset,
/// through a real signature bank, validates against the schema it is sent with.
#[test]
fn everything_the_asset_pipeline_emits_validates() {
    use geartwin::twin::asset::AssetPipeline;
    use std::collections::BTreeMap;
    use std::sync::Arc;

    let settings = common::twin_settings(5.0);
    let banks = common::banks(&settings);
    let mut pipeline = AssetPipeline::new("wt01", Arc::new(settings), banks);
    let mut rig = common::rig("wt01", 3, 30.0, vec![common::pinion_defect(0.5, 5.0)]);
    let mut validators: BTreeMap<&str, Validator> = BTreeMap::new();
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    let mut emitted = Vec::new();
    while let Some(frame) = rig.next_frame().expect("frame") {
        emitted.extend(pipeline.on_frame(&serde_json::to_vec(&frame).expect("json")));
    }
    // A malformed frame and a refused command add log records.
    emitted.extend(pipeline.on_frame(b"{not json"));
    emitted.extend(pipeline.on_command(
        br#"{"asset":"wt01","location":"wheel","level":"alert","user":"x","action":"unshelve"}"#,
    ));
    for e in &emitted {
        let v = validators
            .entry(e.schema.name)
            .or_insert_with(|| validator(e.schema));
        let value: Value = serde_json::from_slice(&e.payload).expect("emitted JSON parses");
        let errs = errors(v, &value);
        assert!(errs.is_empty(), "{} on {}: {errs:?}", e.schema.name, e.key);
        *counts.entry(e.schema.name).or_default() += 1;
    }
    for name in [
        "VibrationFrame",
        "TwinState",
        "Diagnosis",
        "AlarmEvent",
        "AlarmCommand",
        "foxglove.Log",
    ] {
        assert!(
            counts.get(name).copied().unwrap_or(0) > 0,
            "no {name} emitted: {counts:?}"
        );
    }
    assert_eq!(counts["TwinState"], 300);
    assert_eq!(counts["Diagnosis"], 5);
}
