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
    assert_eq!(saved["format"], "geartwin-baseline");
    assert_eq!(saved["version"], 1);
    assert!(saved["bins"][0]["shaft_hz_min"].as_f64().unwrap() < FP);
    let v = diagnose_json(&files[2], &["--baseline", bl.to_str().unwrap()]);
    assert_keys(&v);
    let hi = v["health_indicator"]
        .as_f64()
        .expect("numeric health_indicator");
    assert!(hi.is_finite() && hi > 0.0);
    // NA4* against the frozen healthy residual variance: for a healthy record of the same
    // population (noise-dominated residual) it is near the Gaussian kurtosis 3.
    assert_eq!(
        saved["bins"][0]["residual_variance"]
            .as_array()
            .map(Vec::len),
        Some(2)
    );
    for shaft in ["pinion", "wheel"] {
        let star = v["na4_star"][shaft]
            .as_f64()
            .expect("na4_star with a baseline");
        assert!((1.5..6.0).contains(&star), "NA4* {shaft} = {star}");
    }
    let verdict = v["verdict"].as_str().unwrap();
    assert!(
        ["healthy", "alert", "danger"].contains(&verdict),
        "{verdict}"
    );
    let show = geartwin(&["baseline", "show", bl.to_str().unwrap()]);
    assert!(show.status.success());
    assert!(String::from_utf8_lossy(&show.stdout).contains("ln_mesh1"));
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
