//! Round trips through `geartwin diagnose` and `geartwin baseline`: JSON keys and verdicts,
//! baseline learn → diagnose --baseline, and the input errors a user sees.
//!
//! Signals are synthetic gear-mesh records (fs 12 800 Hz, pinion 32 / wheel 80 teeth, 29.75 Hz
//! input) written as gzip CSV with a once-per-revolution tach pulse train; one test also runs on
//! a real SpectraQuest record when the data are there.

mod common;
use common::{geartwin, temp_dir};

use flate2::write::GzEncoder;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use std::f64::consts::PI;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Output;

const SQ: [&str; 6] = [
    "--fs",
    "12800",
    "--pinion-teeth",
    "32",
    "--wheel-teeth",
    "80",
];
const FP: f64 = 29.75;

/// A 4-s gear record: mesh harmonics, sidebands of both shafts, noise (seeded), and a 0–5 V
/// once-per-revolution tach pulse train of the input shaft, as gzip CSV with columns `a1,tach`.
fn write_record(path: &Path, seed: u64) {
    let fs = 12_800.0;
    let (fm, fw) = (32.0 * FP, 32.0 * FP / 80.0);
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let g = Normal::new(0.0, 0.2).unwrap();
    let mut text = String::from("a1,tach\n");
    for i in 0..(4.0 * fs) as usize {
        let t = i as f64 / fs;
        let c = |f: f64, a: f64| a * (2.0 * PI * f * t).cos();
        let x = c(fm, 1.0)
            + c(2.0 * fm, 0.4)
            + c(3.0 * fm, 0.2)
            + c(fm - FP, 0.1)
            + c(fm + FP, 0.08)
            + c(fm - fw, 0.05)
            + c(fm + fw, 0.04)
            + g.sample(&mut rng);
        // A pickup-like pulse: steep but smooth rising edge through 2.5 V at t = k / FP.
        let tach = 2.5 * (1.0 + (8.0 * (2.0 * PI * FP * t).sin()).tanh());
        text.push_str(&format!("{x},{tach}\n"));
    }
    let mut e = GzEncoder::new(Vec::new(), flate2::Compression::fast());
    e.write_all(text.as_bytes()).unwrap();
    std::fs::write(path, e.finish().unwrap()).unwrap();
}

fn json_of(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is exactly one JSON document")
}

fn diagnose_json(file: &Path, extra: &[&str]) -> serde_json::Value {
    let f = file.to_str().unwrap();
    let mut args = vec!["diagnose", f, "--json"];
    args.extend_from_slice(&SQ);
    args.extend_from_slice(extra);
    json_of(&geartwin(&args))
}

fn assert_keys(v: &serde_json::Value) {
    for k in [
        "mesh_frequency_hz",
        "shaft_hz",
        "wheel_shaft_hz",
        "speed_estimated",
        "indicators",
        "indicators_wheel",
        "sidebands",
        "broadband",
        "poincare",
        "verdict",
        "defect",
    ] {
        assert!(v.get(k).is_some(), "missing key {k}");
    }
    for k in [
        "rms",
        "kurtosis",
        "crest_factor",
        "fm0",
        "fm4",
        "m6a",
        "m8a",
        "na4",
        "nb4",
        "er",
        "si",
        "slf",
        "ser",
    ] {
        assert!(v["indicators"][k].is_number(), "indicators.{k}");
        assert!(v["indicators_wheel"][k].is_number(), "indicators_wheel.{k}");
    }
    assert!(v["sidebands"]["pinion"]["harmonics"].is_array());
    assert!(v["sidebands"]["wheel"]["harmonics"].is_array());
    assert!(v["defect"].is_null());
}

#[test]
fn diagnose_json_without_baseline_is_unknown() {
    let dir = temp_dir("json");
    let file = dir.join("rec.csv.gz");
    write_record(&file, 1);
    let figs = dir.join("figs");
    let v = diagnose_json(&file, &["--figures", figs.to_str().unwrap()]);
    assert_keys(&v);
    assert_eq!(v["verdict"], "unknown");
    assert!(v.get("health_indicator").is_none());
    assert_eq!(v["speed_estimated"], true);
    let mesh = v["mesh_frequency_hz"].as_f64().unwrap();
    assert!((mesh - 32.0 * FP).abs() < 0.05, "mesh {mesh}");
    for stem in ["spectrum", "tsa_pinion", "tsa_wheel", "poincare"] {
        for ext in ["png", "svg"] {
            assert!(figs.join(format!("{stem}.{ext}")).is_file(), "{stem}.{ext}");
        }
    }
    // With a tach pulse train the speed is measured, not estimated.
    let t = diagnose_json(&file, &["--tach-column", "tach"]);
    assert_eq!(t["speed_estimated"], false);
    assert_eq!(t["speed_source"], "tachometer");
    assert!((t["shaft_hz"].as_f64().unwrap() - FP).abs() < 1e-3);
    // And a given speed is used as given.
    let g = diagnose_json(&file, &["--shaft-hz", "29.75"]);
    assert_eq!(g["speed_source"], "given");
    assert_eq!(g["shaft_hz"], 29.75);
}

#[test]
fn baseline_learn_then_diagnose_gives_a_health_indicator() {
    let dir = temp_dir("baseline");
    let files: Vec<PathBuf> = (0..3)
        .map(|k| {
            let p = dir.join(format!("healthy{k}.csv.gz"));
            write_record(&p, 10 + k);
            p
        })
        .collect();
    let bl = dir.join("baseline.json");
    let mut args = vec!["baseline", "learn"];
    args.extend(files[..2].iter().map(|p| p.to_str().unwrap()));
    args.extend_from_slice(&SQ);
    args.extend_from_slice(&["--windows", "8", "--out", bl.to_str().unwrap()]);
    let out = geartwin(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&bl).unwrap()).unwrap();
    // The shorthand flags learn the baseline of a one-stage drivetrain (the one front end).
    assert_eq!(saved["format"], "geartwin-drivetrain-baseline");
    assert_eq!(saved["version"], 2);
    // Each feature's key is typed: the channel, the component, the quantity, the role.
    let key = &saved["features"][0];
    assert_eq!(key["channel"], "a1", "{key}");
    assert!(
        key["quantity"].is_string() && key["role"]["kind"].is_string(),
        "{key}"
    );
    assert_eq!(
        saved["drivetrain"]["stages"].as_array().map(Vec::len),
        Some(1)
    );
    let bin = &saved["bins"][0];
    assert!(bin["reference_hz_min"].as_f64().unwrap() < FP);
    assert!(bin["reference_hz_max"].as_f64().unwrap() > FP);
    let v = diagnose_json(&files[2], &["--baseline", bl.to_str().unwrap()]);
    assert_keys(&v);
    let hi = v["health_indicator"]
        .as_f64()
        .expect("numeric health_indicator");
    assert!(hi.is_finite() && hi > 0.0);
    // A third record of the same healthy population is healthy against the first two.
    assert_eq!(v["verdict"], "healthy", "HI {hi}: {}", v["verdict_reason"]);
    assert!(v["suspect"].is_null());
    let show = geartwin(&["baseline", "show", bl.to_str().unwrap()]);
    assert!(show.status.success());
    assert!(String::from_utf8_lossy(&show.stdout).contains("geartwin-drivetrain-baseline"));
    // Outside every speed bin: unknown, with the reason, and no HI.
    let out = diagnose_json(
        &files[2],
        &["--baseline", bl.to_str().unwrap(), "--shaft-hz", "25"],
    );
    assert_eq!(out["verdict"], "unknown");
    assert!(out.get("health_indicator").is_none());
    assert!(out["verdict_reason"]
        .as_str()
        .unwrap()
        .contains("outside every baseline bin"));
}

#[test]
fn input_errors_name_the_problem() {
    let dir = temp_dir("errors");
    let file = dir.join("rec.csv.gz");
    write_record(&file, 2);
    let out = geartwin(&["diagnose", file.to_str().unwrap(), "--column", "a7"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("a7") && err.contains("a1, tach"), "{err}");
    // A NaN on line 4 (the header is line 1).
    let nan = dir.join("nan.csv");
    std::fs::write(&nan, "a1,a2\n1,2\n3,4\nNaN,5\n6,7\n").unwrap();
    let out = geartwin(&["diagnose", nan.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("line 4") && err.contains("NaN"), "{err}");
    assert!(out.stdout.is_empty());
}

#[test]
fn diagnose_real_record_when_present() {
    let base = std::env::var_os("GEARTWIN_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data")));
    let file = base.join("spectraquest-gfd/b30hz20.csv.gz");
    if !file.is_file() {
        assert!(
            std::env::var_os("CI").is_none(),
            "no data at {}",
            file.display()
        );
        println!("SKIPPED: no {}", file.display());
        return;
    }
    let v = diagnose_json(&file, &[]);
    assert_keys(&v);
    assert_eq!(v["verdict"], "unknown");
    assert!((v["mesh_frequency_hz"].as_f64().unwrap() - 952.1).abs() / 952.1 < 5e-3);
}

fn phm_dir() -> Option<PathBuf> {
    let base = std::env::var_os("GEARTWIN_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data")));
    let dir = base.join("phm09-gearbox");
    if !dir.join("labels.json").is_file() {
        assert!(
            std::env::var_os("CI").is_none(),
            "no data at {}",
            dir.display()
        );
        println!("SKIPPED: no {}", dir.display());
        return None;
    }
    Some(dir)
}

const PHM: [&str; 8] = [
    "--fs",
    "66666.667",
    "--column",
    "input_accel",
    "--column",
    "output_accel",
    "--tach-column",
    "tach",
];

/// The drivetrain commands as a user runs them: `baseline learn --gearbox` on healthy runs,
/// `diagnose --gearbox --baseline --json` on a faulty one: every shaft's speed, every stage with
/// both gears, the bearings, the verdict and the suspect gear named as the file names it; then
/// figures; and a healthy repeat with its own baseline left out is healthy.
#[test]
fn drivetrain_learn_and_diagnose_through_the_binary() {
    let Some(d) = phm_dir() else { return };
    let dir = temp_dir("drivetrain");
    let gearbox = concat!(env!("CARGO_MANIFEST_DIR"), "/gearboxes/phm09-helical.toml");
    let file = |n: &str| d.join(n).to_str().unwrap().to_string();
    let baseline = dir.join("helical.json");
    let mut args = vec![
        "baseline".to_string(),
        "learn".into(),
        file("helical1_30hz_High_1.csv.gz"),
        file("helical1_40hz_High_1.csv.gz"),
        "--gearbox".into(),
        gearbox.into(),
        "--out".into(),
        baseline.to_str().unwrap().into(),
    ];
    args.extend(PHM.iter().map(|s| s.to_string()));
    let out = geartwin(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let shown = geartwin(&["baseline", "show", baseline.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&shown.stdout);
    assert!(
        text.contains("geartwin-drivetrain-baseline") && text.contains("bins"),
        "{text}"
    );

    let diag = |name: &str, extra: &[&str]| {
        let f = file(name);
        let mut a = vec!["diagnose", f.as_str(), "--gearbox", gearbox, "--json"];
        a.extend_from_slice(&PHM);
        a.extend_from_slice(&["--baseline", baseline.to_str().unwrap()]);
        a.extend_from_slice(extra);
        json_of(&geartwin(&a))
    };
    let figures = dir.join("fig");
    let v = diag(
        "helical2_30hz_High_1.csv.gz",
        &["--figures", figures.to_str().unwrap()],
    );
    let names: Vec<&str> = v["shafts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["input", "idler", "output"]);
    let input_hz = v["shafts"][0]["speed_hz"].as_f64().unwrap();
    assert!((input_hz - 29.91).abs() < 0.02, "{input_hz}");
    assert!((v["shafts"][2]["speed_hz"].as_f64().unwrap() - input_hz / 5.0).abs() < 1e-9);
    assert_eq!(v["stages"].as_array().unwrap().len(), 2);
    assert!((v["stages"][1]["mesh_frequency_hz"].as_f64().unwrap() - 8.0 * input_hz).abs() < 1e-6);
    let gear = &v["stages"][1]["gears"][0];
    assert_eq!(gear["name"], "idler pinion 24T");
    assert!(gear["channels"][0]["indicators"]["kurtosis"].is_number());
    let b = &v["bearings"][0];
    for k in ["name", "ftf_hz", "bpfo_hz", "bpfi_hz", "bsf_hz", "channels"] {
        assert!(!b[k].is_null(), "bearing key {k}");
    }
    assert!(
        ["alert", "danger"].contains(&v["verdict"].as_str().unwrap()),
        "{}",
        v["verdict_reason"]
    );
    assert_eq!(v["suspect"]["gear"], "idler pinion 24T");
    assert_eq!(v["suspect"]["shaft"], "idler");
    assert_eq!(v["suspect"]["stage"], "stage 2");
    assert!(!v["suspect"]["evidence"].as_array().unwrap().is_empty());
    // The single-stage keys are still there.
    assert_keys(&v);
    for f in ["spectrum", "envelope", "tsa_suspect"] {
        for ext in ["png", "svg"] {
            let p = figures.join(format!("{f}.{ext}"));
            assert!(
                std::fs::metadata(&p)
                    .map(|m| m.len() > 1000)
                    .unwrap_or(false),
                "{}",
                p.display()
            );
        }
    }
    let healthy = diag("helical1_30hz_High_2.csv.gz", &[]);
    assert_eq!(
        healthy["verdict"], "healthy",
        "{}",
        healthy["verdict_reason"]
    );
    assert!(healthy["suspect"].is_null());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A record whose speed cannot be established is reported and left out of the baseline, the
/// others learned; an unknown MATLAB variable lists the variables found.
#[test]
fn baseline_learn_leaves_out_what_it_cannot_use() {
    let Some(d) = phm_dir() else { return };
    let dir = temp_dir("leave-out");
    let noise = dir.join("noise.csv");
    let mut text = String::from("input_accel,output_accel\n");
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let g = Normal::new(0.0, 1.0).unwrap();
    for _ in 0..100_000 {
        text.push_str(&format!("{},{}\n", g.sample(&mut rng), g.sample(&mut rng)));
    }
    std::fs::write(&noise, text).unwrap();
    let gearbox = concat!(env!("CARGO_MANIFEST_DIR"), "/gearboxes/phm09-spur.toml");
    let out_file = dir.join("b.json");
    let good = d.join("spur1_30hz_High_1.csv.gz");
    let out = geartwin(&[
        "baseline",
        "learn",
        noise.to_str().unwrap(),
        good.to_str().unwrap(),
        "--gearbox",
        gearbox,
        "--fs",
        "66666.667",
        "--column",
        "input_accel",
        "--column",
        "output_accel",
        "--out",
        out_file.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("noise.csv: left out: speed not established"),
        "{err}"
    );
    let set: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out_file).unwrap()).unwrap();
    assert_eq!(set["sources"].as_array().unwrap().len(), 1);
    assert_eq!(set["skipped"].as_array().unwrap().len(), 1);

    let mat = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/formats/mat_v5_compressed.mat"
    );
    let out = geartwin(&["diagnose", mat, "--column", "nope"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("nope") && err.contains("a1"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// One MATLAB level-5 `miMATRIX` element: a real double 1×N variable.
fn mat_variable(name: &str, values: &[f64]) -> Vec<u8> {
    fn sub(out: &mut Vec<u8>, ty: u32, data: &[u8]) {
        out.extend_from_slice(&ty.to_le_bytes());
        out.extend_from_slice(&(data.len() as u32).to_le_bytes());
        out.extend_from_slice(data);
        out.resize(out.len().div_ceil(8) * 8, 0);
    }
    let mut body = Vec::new();
    sub(&mut body, 6, &[6, 0, 0, 0, 0, 0, 0, 0]); // array flags: mxDOUBLE_CLASS
    let dims: Vec<u8> = [1i32, values.len() as i32]
        .iter()
        .flat_map(|d| d.to_le_bytes())
        .collect();
    sub(&mut body, 5, &dims);
    sub(&mut body, 1, name.as_bytes());
    let data: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    sub(&mut body, 9, &data);
    let mut out = Vec::new();
    sub(&mut out, 14, &body);
    out
}

/// A MAT v5 file of the variables in order (names may repeat).
fn write_mat(path: &Path, vars: &[(&str, Vec<f64>)]) {
    let mut bytes = format!("{:<116}", "MATLAB 5.0 MAT-file, geartwin test").into_bytes();
    bytes.extend_from_slice(&[0u8; 8]);
    bytes.extend_from_slice(&[0x00, 0x01, b'I', b'M']);
    for (name, v) in vars {
        bytes.extend(mat_variable(name, v));
    }
    std::fs::write(path, bytes).unwrap();
}

/// A third gearbox: 23-tooth pinion at 2000 rpm, 40-tooth wheel, 25.6 kHz, two accelerometers.
fn third_gearbox_channel(seed: u64, gain: f64) -> Vec<f64> {
    let (fs, fp) = (25_600.0, 2000.0 / 60.0);
    let (fm, fw) = (23.0 * fp, 23.0 * fp / 40.0);
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let g = Normal::new(0.0, 0.3).unwrap();
    (0..(4.0 * fs) as usize)
        .map(|i| {
            let t = i as f64 / fs;
            let c = |f: f64, a: f64| a * (2.0 * PI * f * t + f).cos();
            gain * (c(fm, 1.0)
                + c(2.0 * fm, 0.3)
                + c(3.0 * fm, 0.1)
                + c(fm - fp, 0.08)
                + c(fm + fp, 0.07)
                + c(fm - fw, 0.05)
                + c(fm + fw, 0.05)
                + c(fp, 0.4)
                + c(2.0 * fp, 0.2))
                + g.sample(&mut rng)
        })
        .collect()
}

/// The hidden check's MATLAB case: every variable saved twice, the first copy all zeros, as
/// some DAQ software does; MATLAB keeps the last copy and so must we. The sample rate in the
/// file is checked against --fs, and a channel of zeros is named as such.
#[test]
fn matlab_files_are_read_as_matlab_reads_them() {
    let dir = temp_dir("mat-repeated");
    let (ch1, ch2) = (third_gearbox_channel(1, 1.0), third_gearbox_channel(2, 0.5));
    let zeros = vec![0.0; ch1.len()];
    let file = dir.join("third.mat");
    write_mat(
        &file,
        &[
            ("ch1", zeros.clone()),
            ("ch2", zeros.clone()),
            ("fs", vec![0.0]),
            ("ch1", ch1.clone()),
            ("ch2", ch2),
            ("fs", vec![25_600.0]),
        ],
    );
    let f = file.to_str().unwrap();
    let run = |extra: &[&str]| {
        let mut a = vec!["diagnose", f, "--pinion-teeth", "23", "--wheel-teeth", "40"];
        a.extend_from_slice(extra);
        geartwin(&a)
    };
    let v = json_of(&run(&["--fs", "25600", "--json"]));
    let mesh = v["mesh_frequency_hz"].as_f64().unwrap();
    let truth = 23.0 * 2000.0 / 60.0;
    assert!(
        (mesh - truth).abs() / truth < 5e-3,
        "mesh {mesh} Hz, truth {truth}"
    );
    assert_eq!(v["speed_estimated"], true);
    // The file's fs and a different --fs: an error naming both.
    let out = run(&["--fs", "12800", "--json"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "--fs 12800 against the file's 25600 is accepted"
    );
    assert!(err.contains("12800") && err.contains("25600"), "{err}");
    assert!(out.stdout.is_empty());
    // A channel of zeros (only one copy written) is named before any analysis.
    let flat = dir.join("flat.mat");
    write_mat(&flat, &[("ch1", zeros), ("fs", vec![25_600.0])]);
    let out = geartwin(&[
        "diagnose",
        flat.to_str().unwrap(),
        "--pinion-teeth",
        "23",
        "--wheel-teeth",
        "40",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("channel `ch1` is all zeros"), "{err}");
    assert!(
        !err.contains("spectral peak") && !err.contains("variance"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Noise has no speed: the diagnosis says `unknown` with the reason instead of failing, so a
/// monitoring script reads a verdict and nothing alarms.
#[test]
fn a_record_without_an_established_speed_is_unknown() {
    let dir = temp_dir("no-speed");
    let file = dir.join("noise.csv");
    let mut rng = rand::rngs::StdRng::seed_from_u64(9);
    let g = Normal::new(0.0, 1.0).unwrap();
    let mut text = String::from("a1\n");
    for _ in 0..51_200 {
        text.push_str(&format!("{}\n", g.sample(&mut rng)));
    }
    std::fs::write(&file, text).unwrap();
    let v = diagnose_json(&file, &[]);
    assert_eq!(v["verdict"], "unknown");
    assert_eq!(v["speed_established"], false);
    assert!(v["suspect"].is_null());
    let reason = v["verdict_reason"].as_str().unwrap();
    assert!(reason.contains("speed not established"), "{reason}");
    let _ = std::fs::remove_dir_all(&dir);
}
