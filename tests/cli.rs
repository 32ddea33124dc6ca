//! Round trips through the `geartwin` binary: the files it writes parse and agree with each other.

mod common;
use common::{geartwin, temp_dir};

use std::path::Path;

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    (header, rows)
}

/// `geartwin acquire --duration-s <seconds> --out <dir>/<name> <extra…>`: its output and file.
fn acquire_into(
    dir: &Path,
    name: &str,
    seconds: &str,
    extra: &[&str],
) -> (std::process::Output, std::path::PathBuf) {
    let out_file = dir.join(name);
    let mut args = vec![
        "acquire",
        "--duration-s",
        seconds,
        "--out",
        out_file.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    (geartwin(&args), out_file)
}

fn column(header: &[String], rows: &[Vec<f64>], name: &str) -> Vec<f64> {
    let i = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    rows.iter().map(|r| r[i]).collect()
}

#[test]
fn simulate_writes_consistent_summary_sections_and_series() {
    let dir = temp_dir("simulate");
    let out = geartwin(&[
        "simulate",
        "--set",
        "wheel.eccentricity_m=0",
        "--set",
        "pinion.eccentricity_m=0",
        "--set",
        "sim.record_mesh_periods=60",
        "--no-figures",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    for key in [
        "regime",
        "period",
        "lyapunov_per_s",
        "zero_one_k",
        "dte_min_m",
        "dte_max_m",
        "dte_rms_m",
        "contact_loss_fraction",
        "backside_contact_fraction",
        "mesh_frequency_hz",
        "omega_e",
    ] {
        assert!(summary.get(key).is_some(), "summary.json lacks {key}");
    }
    let regime = summary["regime"].as_str().unwrap();
    assert!(regime.starts_with("period-") || regime == "quasi-periodic" || regime == "chaotic");
    assert_eq!(
        summary["period"].as_u64(),
        Some(1),
        "no eccentricity: period-1 at 1015 rpm"
    );
    assert!((summary["mesh_frequency_hz"].as_f64().unwrap() - 422.9167).abs() < 1e-3);
    assert!((summary["omega_e"].as_f64().unwrap() - 0.5262).abs() < 1e-3);

    let (header, rows) = read_csv(&dir.join("timeseries.csv"));
    assert_eq!(
        &header[..4],
        ["t_s", "dte_m", "dte_vel_mps", "mesh_force_n"]
    );
    assert_eq!(header[4], "acc_wheel_x_mps2");
    assert_eq!(header[9], "acc_pinion_z_mps2");
    assert_eq!(rows.len(), 60 * 512);
    let dte = column(&header, &rows, "dte_m");
    let min = dte.iter().cloned().fold(f64::MAX, f64::min);
    let max = dte.iter().cloned().fold(f64::MIN, f64::max);
    assert_eq!(min, summary["dte_min_m"].as_f64().unwrap());
    assert_eq!(max, summary["dte_max_m"].as_f64().unwrap());
    let mean = dte.iter().sum::<f64>() / dte.len() as f64;
    let rms = (dte.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / dte.len() as f64).sqrt();
    assert!((rms - summary["dte_rms_m"].as_f64().unwrap()).abs() < 1e-9 * rms);
    let b = 50e-6;
    let loss = dte.iter().filter(|p| p.abs() <= b).count() as f64 / dte.len() as f64;
    assert_eq!(loss, summary["contact_loss_fraction"].as_f64().unwrap());
    // The mesh force is k(t) f(p) + c ṗ: zero force only in the gap with ṗ ≈ 0 — check sign sanity.
    let force = column(&header, &rows, "mesh_force_n");
    assert!(force
        .iter()
        .zip(&dte)
        .filter(|(_, p)| **p > b + 5e-6)
        .all(|(f, _)| *f > 0.0));

    let (sh, section) = read_csv(&dir.join("poincare_mesh.csv"));
    assert_eq!(sh, ["t_s", "dte_m", "dte_vel_mps", "P", "P_prime"]);
    assert_eq!(section.len(), 60);
    let t_mesh = 1.0 / 422.916_666_666_666_7;
    let t = column(&header, &rows, "t_s");
    for row in &section {
        let periods = row[0] / t_mesh;
        assert!(
            (periods - periods.round()).abs() < 1e-6,
            "on the mesh section"
        );
        assert!((row[3] - row[1] / 50e-6).abs() < 1e-12, "P = p / b_c");
        let i = t
            .iter()
            .position(|v| *v == row[0])
            .expect("section time is a series row");
        assert_eq!(dte[i], row[1]);
    }
    let (_, forcing) = read_csv(&dir.join("poincare_forcing.csv"));
    assert_eq!(
        forcing.len(),
        section.len(),
        "forcing period = mesh period without eccentricity"
    );

    let (fh, spectrum) = read_csv(&dir.join("spectrum.csv"));
    assert_eq!(fh, ["freq_hz", "amplitude_m"]);
    let peak = spectrum
        .iter()
        .skip(1)
        .max_by(|a, b| a[1].total_cmp(&b[1]))
        .unwrap();
    let harmonic = peak[0] / 422.9167;
    assert!(
        (harmonic - harmonic.round()).abs() < 0.01 && (1.0..=3.0).contains(&harmonic.round()),
        "strongest line at a mesh harmonic: {peak:?}"
    );
}

#[test]
fn simulate_draws_its_figures() {
    let dir = temp_dir("figures");
    let out = geartwin(&[
        "simulate",
        "--out",
        dir.to_str().unwrap(),
        "--decimate",
        "16",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for stem in [
        "phase_portrait",
        "poincare_mesh",
        "poincare_forcing",
        "spectrum",
        "overview",
    ] {
        for ext in ["png", "svg"] {
            let path = dir.join(format!("{stem}.{ext}"));
            let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert!(bytes.len() > 1000, "{} is empty", path.display());
        }
    }
    let (_, rows) = read_csv(&dir.join("timeseries.csv"));
    assert_eq!(rows.len(), 400 * 512 / 16);
}

#[test]
fn print_config_is_valid_toml_with_derived_values() {
    let out = geartwin(&[
        "simulate",
        "--print-config",
        "--preset",
        "rated",
        "--set",
        "defect.gear=wheel",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let config = geartwin::model::Config::from_toml_str(&text).expect("printed config loads back");
    assert_eq!(config.load.pinion_torque_nm, 14.1e3);
    assert_eq!(config.defect.gear, geartwin::model::DefectGear::Wheel);
    for needle in [
        "wheel base radius",
        "transverse contact ratio",
        "equivalent mass",
        "ω_n",
        "Ω_e",
        "mesh frequency",
    ] {
        assert!(text.contains(needle), "--print-config lacks {needle}");
    }
}

#[test]
fn configuration_errors_name_the_key_and_what_is_allowed() {
    let out = geartwin(&[
        "simulate",
        "--print-config",
        "--set",
        "mesh.stiffnes=fourier",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("mesh.stiffnes") && err.contains("allowed keys"),
        "{err}"
    );
    let out = geartwin(&["simulate", "--print-config", "--set", "defect.gear=left"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("none, wheel, pinion"),
        "{err}"
    );
    let dir = temp_dir("badfile");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.toml");
    std::fs::write(&file, "[operating]\npinion_rpm = \"fast\"\n").unwrap();
    let out = geartwin(&[
        "simulate",
        "--print-config",
        "--config",
        file.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("operating.pinion_rpm"),
        "{err}"
    );
}

#[test]
fn bifurcate_writes_sections_regimes_and_the_diagram() {
    let dir = temp_dir("bifurcate");
    let out = geartwin(&[
        "bifurcate",
        "--param",
        "backlash_m",
        "--from",
        "0",
        "--to",
        "1e-4",
        "--steps",
        "3",
        "--direction",
        "both",
        "--forcing-periods",
        "4",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(dir.join("regimes.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("value,direction,regime,period,lyapunov_per_s")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 6);
    assert_eq!(rows.iter().filter(|r| r[1] == "up").count(), 3);
    let values: Vec<f64> = rows.iter().map(|r| r[0].parse().unwrap()).collect();
    assert!(values.contains(&0.0) && values.contains(&5e-5) && values.contains(&1e-4));
    let sections = std::fs::read_to_string(dir.join("bifurcation.csv")).unwrap();
    assert!(sections.starts_with("value,direction,P,P_prime\n"));
    // Four forcing periods recorded per value and direction.
    assert_eq!(sections.lines().count() - 1, 6 * 4);
    assert!(dir.join("bifurcation.png").exists() && dir.join("bifurcation.svg").exists());
    let out = geartwin(&[
        "bifurcate",
        "--param",
        "mass",
        "--from",
        "0",
        "--to",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("backlash_m, pinion_rpm, severity"));
}

#[test]
fn reproduce_quick_writes_a_report_with_every_table() {
    let dir = temp_dir("reproduce");
    let out = geartwin(&["reproduce", "--quick", "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for needle in [
        "Table 2",
        "Table 3",
        "Table 4",
        "healthy",
        "wheel S = 40 %",
        "pinion S = 60 %",
    ] {
        assert!(report.contains(needle), "report lacks {needle}");
    }
    assert!(report.contains("agrees") || report.contains("disagrees"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(json.as_array().unwrap().len(), 5);
    assert!(dir.join("pinion60/overview.png").exists());
}

#[test]
fn demo_runs_the_four_scenarios() {
    let dir = temp_dir("demo");
    let out = geartwin(&["demo", "--offline", "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout);
    for s in [
        "healthy",
        "wheel S = 40 %",
        "pinion S = 40 %",
        "pinion S = 60 %",
    ] {
        assert!(table.contains(s), "{table}");
    }
    assert!(dir.join("healthy/summary.json").exists());
    // The twin's estimate column: location found for each scenario.
    let found = |scenario: &str| {
        let line = table
            .lines()
            .find(|l| l.starts_with(scenario))
            .unwrap_or_default();
        line.split('│')
            .nth(1)
            .unwrap_or_default()
            .split_whitespace()
            .next()
            .map(str::to_string)
    };
    assert_eq!(found("healthy").as_deref(), Some("none"), "{table}");
    assert_eq!(found("wheel S = 40 %").as_deref(), Some("wheel"), "{table}");
    assert_eq!(
        found("pinion S = 60 %").as_deref(),
        Some("pinion"),
        "{table}"
    );
}

#[test]
fn gearbox_file_sets_the_twin_stage_teeth_of_the_model_commands() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let article = root.join("gearboxes/article-stage.toml");
    let spur = root.join("gearboxes/phm09-spur.toml");
    let dir = temp_dir("gearbox");
    let acquire = |name: &str, extra: &[&str]| acquire_into(&dir, name, "2", extra);
    // "(P pinion and W wheel pulses)" of acquire's summary line.
    let pulses = |stdout: &[u8]| -> (f64, f64) {
        let text = String::from_utf8_lossy(stdout).to_string();
        let inner = text.split('(').nth(1).expect("pulse counts");
        let words: Vec<&str> = inner.split_whitespace().collect();
        (words[0].parse().unwrap(), words[3].parse().unwrap())
    };

    // The article stage is the paper preset: the same model, byte for byte.
    let (plain, plain_csv) = acquire("plain.csv", &[]);
    assert!(plain.status.success(), "{plain:?}");
    let (with, with_csv) = acquire("article.csv", &["--gearbox", article.to_str().unwrap()]);
    assert!(with.status.success(), "{with:?}");
    let err = String::from_utf8_lossy(&with.stderr);
    assert!(
        err.contains(&format!(
            "twin stage `helical stage`: pinion 25T (25 teeth) → wheel 100T (100 teeth) from {}",
            article.display()
        )),
        "{err}"
    );
    assert_eq!(
        std::fs::read(&plain_csv).unwrap(),
        std::fs::read(&with_csv).unwrap(),
        "the article stage must give the paper preset's model"
    );
    let (p, w) = pulses(&plain.stdout);
    assert!((w - p * 25.0 / 100.0).abs() <= 1.0, "{p} / {w}");

    // PHM09 spur: the twin stage is 32 → 96 teeth, the wheel turns at a third of the pinion.
    let (spur_out, _) = acquire("spur.csv", &["--gearbox", spur.to_str().unwrap()]);
    assert!(spur_out.status.success(), "{spur_out:?}");
    let err = String::from_utf8_lossy(&spur_out.stderr);
    assert!(
        err.contains(
            "twin stage `stage 1`: input pinion 32T (32 teeth) → idler gear 96T (96 teeth)"
        ),
        "{err}"
    );
    let (p, w) = pulses(&spur_out.stdout);
    assert!((w - p * 32.0 / 96.0).abs() <= 1.0, "{p} / {w}");

    // Explicit teeth that agree are fine; teeth that disagree are an error naming both values.
    let (agree, _) = acquire(
        "agree.csv",
        &[
            "--gearbox",
            spur.to_str().unwrap(),
            "--set",
            "wheel.teeth=96",
        ],
    );
    assert!(agree.status.success(), "{agree:?}");
    let (clash, _) = acquire(
        "clash.csv",
        &[
            "--gearbox",
            spur.to_str().unwrap(),
            "--set",
            "pinion.teeth=25",
        ],
    );
    let err = String::from_utf8_lossy(&clash.stderr);
    assert!(
        !clash.status.success()
            && err.contains("pinion.teeth=25")
            && err.contains("32 teeth")
            && err.contains("phm09-spur.toml"),
        "{err}"
    );

    // An all-planetary drivetrain has no stage the twin can model.
    let planetary = dir.join("planetary.toml");
    std::fs::write(
        &planetary,
        r#"[[shafts]]
name = "sun shaft"
[[shafts]]
name = "rotor"

[[stages]]
name = "planetary"
kind = "planetary"
sun = { name = "sun 21T", shaft = "sun shaft", teeth = 21 }
planet = { name = "planet 39T", teeth = 39 }
ring = { name = "ring 99T", teeth = 99 }
carrier = { name = "carrier", shaft = "rotor" }
planets = 3
"#,
    )
    .unwrap();
    for args in [
        vec![
            "signatures",
            "build",
            "--gearbox",
            planetary.to_str().unwrap(),
        ],
        vec![
            "rig",
            "--duration",
            "1s",
            "--gearbox",
            planetary.to_str().unwrap(),
        ],
    ] {
        let out = geartwin(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains("planetary.toml") && err.contains("parallel"),
            "{args:?}: {err}"
        );
    }
}

/// `acquire --severity-profile`: a profile that holds S = 0.3 is the configured defect of 0.3
/// sample for sample; a defect that grows from nothing leaves the healthy record untouched until
/// it starts, and its effect grows with it.
#[test]
fn acquire_follows_a_severity_profile() {
    let dir = temp_dir("severity-profile");
    let acquire = |name: &str, extra: &[&str]| -> Vec<f64> {
        let (o, out) = acquire_into(&dir, name, "3", extra);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let (header, rows) = read_csv(&out);
        column(&header, &rows, "acc_pinion_x_mps2")
    };
    let held = dir.join("held.csv");
    std::fs::write(&held, "t_s,gear,severity\n0,pinion,0.3\n2,pinion,0.3\n").unwrap();
    let configured = acquire(
        "configured.csv",
        &[
            "--set",
            "defect.gear=pinion",
            "--set",
            "defect.severity=0.3",
        ],
    );
    assert_eq!(
        acquire(
            "held_profile.csv",
            &["--severity-profile", held.to_str().unwrap()]
        ),
        configured
    );

    let growth = dir.join("growth.csv");
    std::fs::write(
        &growth,
        "# a crack from 1 s\n0,pinion,0\n1,pinion,0\n3,pinion,0.4\n",
    )
    .unwrap();
    let healthy = acquire("healthy.csv", &[]);
    let grown = acquire(
        "grown.csv",
        &["--severity-profile", growth.to_str().unwrap()],
    );
    let fs = 25_600.0;
    let onset = (0.95 * fs) as usize;
    assert_eq!(grown[..onset], healthy[..onset], "no defect before 1 s");
    let rms_diff = |a: f64, b: f64| {
        let (i, j) = ((a * fs) as usize, (b * fs) as usize);
        let n = (j - i) as f64;
        (grown[i..j]
            .iter()
            .zip(&healthy[i..j])
            .map(|(g, h)| (g - h).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    };
    let (early, late) = (rms_diff(1.2, 1.7), rms_diff(2.5, 3.0));
    assert!(
        early > 0.0 && late > 2.0 * early,
        "early {early}, late {late}"
    );

    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "0,pinion,0.1\n1,gearbox,0.2\n").unwrap();
    let out = dir.join("bad_out.csv");
    let o = geartwin(&[
        "acquire",
        "--out",
        out.to_str().unwrap(),
        "--severity-profile",
        bad.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("line 2: gear `gearbox` is not one of wheel, pinion"),
        "{err}"
    );
}
