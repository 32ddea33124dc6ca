//! The model-based layer through the command line: acquire a simulated record, build the bank,
//! diagnose with `--twin`, and read the bank back with `signatures show`.

mod common;
use common::{geartwin, temp_dir};

#[test]
fn acquire_then_diagnose_with_the_twin_locates_a_pinion_defect() {
    let dir = temp_dir("pinion");
    let record = dir.join("p40.csv.gz");
    let cache = dir.join("cache");
    let out = geartwin(&[
        "acquire",
        "--set",
        "defect.gear=pinion",
        "--set",
        "defect.severity=0.4",
        "--set",
        "operating.pinion_rpm=1100",
        "--snr-db",
        "20",
        "--seed",
        "77",
        "--duration-s",
        "3",
        "--out",
        record.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = geartwin(&[
        "diagnose",
        record.to_str().unwrap(),
        "--column",
        "acc_pinion_x_mps2",
        "--tach-column",
        "tach_pinion_v",
        "--twin",
        "--cache-dir",
        cache.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let d: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    assert_eq!(d["speed_estimated"], false, "the tach gives the speed");
    assert!((d["shaft_hz"].as_f64().unwrap() - 1100.0 / 60.0).abs() < 1e-3);
    let defect = &d["defect"];
    assert_eq!(defect["location"], "pinion", "{defect}");
    let s = defect["severity"].as_f64().unwrap();
    assert!((s - 0.4).abs() <= 0.05, "severity {s}");
    assert!(
        defect["severity_low"].as_f64().unwrap() <= s
            && s <= defect["severity_high"].as_f64().unwrap()
    );
    assert_eq!(defect["outside_bank"], false);
    assert_eq!(d["verdict"], "alert");

    // The bank was cached under its key; `show` reads it; a second run reuses it.
    let banks: Vec<_> = std::fs::read_dir(&cache).unwrap().flatten().collect();
    assert_eq!(banks.len(), 1);
    let bank = banks[0].path();
    assert!(bank
        .file_name()
        .unwrap()
        .to_str()
        .unwrap()
        .contains("1100.0rpm"));
    let out = geartwin(&["signatures", "show", bank.to_str().unwrap()]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("pinion curve") && text.contains("wheel curve"),
        "{text}"
    );
    let out = geartwin(&[
        "signatures",
        "build",
        "--set",
        "operating.pinion_rpm=1100",
        "--duration-s",
        "3",
        "--cache-dir",
        cache.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("cached bank"));
}

#[test]
fn twin_errors_name_what_is_wrong() {
    let dir = temp_dir("errors");
    let record = dir.join("h.csv");
    let out = geartwin(&[
        "acquire",
        "--duration-s",
        "1",
        "--out",
        record.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = geartwin(&[
        "diagnose",
        record.to_str().unwrap(),
        "--twin",
        "--observable",
        "torque",
        "--cache-dir",
        dir.join("c").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("acc_pinion_x_mps2"),
        "{err}"
    );
    let out = geartwin(&[
        "diagnose",
        record.to_str().unwrap(),
        "--twin",
        "--pinion-teeth",
        "32",
        "--cache-dir",
        dir.join("c").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("teeth"), "{err}");
    let out = geartwin(&[
        "acquire",
        "--channels",
        "acc_gearbox",
        "--out",
        record.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("acc_pinion_x_mps2"),
        "{err}"
    );
}
