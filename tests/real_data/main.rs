//! The diagnostics pipeline on real SpectraQuest records (healthy and broken tooth, loads 0–40 %,
//! channel a1, fs 12 800 Hz, input pinion 32 teeth, wheel 80 teeth; see
//! `shared/data/spectraquest-gfd/README.md`).
//!
//! The data are read from `$GEARTWIN_DATA_DIR/spectraquest-gfd/` or
//! `<crate>/../shared/data/spectraquest-gfd/`. Without them the tests fail when `CI` is set and
//! are skipped with a message otherwise.

use geartwin::diagnostics::pipeline::{diagnose, PipelineConfig, SignalInput, SpeedSource};
use geartwin::input::read_column;
use std::path::PathBuf;

#[path = "../common/mod.rs"]
mod common;
mod drivetrains;

const FS: f64 = 12_800.0;
const LOADS: [u32; 5] = [0, 10, 20, 30, 40];

fn data_dir() -> Option<PathBuf> {
    common::shared_data("spectraquest-gfd", "h30hz0.csv.gz")
}

fn samples(dir: &std::path::Path, class: &str, load: u32) -> Vec<f64> {
    let path = dir.join(format!("{class}30hz{load}.csv.gz"));
    read_column(&path, Some("a1"))
        .unwrap_or_else(|e| panic!("{e}"))
        .samples
}

fn input(x: &[f64]) -> SignalInput<'_> {
    SignalInput {
        samples: x,
        fs_hz: FS,
        t0_s: 0.0,
        pinion_teeth: 32,
        wheel_teeth: 80,
        speed: SpeedSource::Estimate,
        load_nm: None,
    }
}

fn cfg() -> PipelineConfig {
    PipelineConfig {
        poincare: None,
        ..PipelineConfig::default()
    }
}

/// (a) Tacholess speed on every record: mesh = 32 × input shaft, 952.1 Hz at 0 % load within
/// 0.1 %, and the shaft speed falls with load.
#[test]
fn mesh_frequency_and_speed_on_every_record() {
    let Some(dir) = data_dir() else { return };
    println!("class load  shaft_hz   mesh_hz   wheel_hz");
    for class in ["h", "b"] {
        let mut speeds = Vec::new();
        for load in LOADS {
            let x = samples(&dir, class, load);
            let d = diagnose(&input(&x), &cfg()).unwrap();
            println!(
                "{class}     {load:>3}  {:.5}  {:.3}  {:.4}",
                d.shaft_hz, d.mesh_frequency_hz, d.wheel_shaft_hz
            );
            assert!(d.speed_estimated);
            assert!((d.mesh_frequency_hz - 32.0 * d.shaft_hz).abs() < 1e-9 * d.mesh_frequency_hz);
            assert!(
                (d.wheel_shaft_hz - d.mesh_frequency_hz / 80.0).abs() < 1e-12 * d.mesh_frequency_hz
            );
            let tol = if load == 0 { 1e-3 } else { 5e-3 };
            assert!(
                (d.mesh_frequency_hz - 952.1).abs() / 952.1 < tol,
                "{class}30hz{load}: mesh {} Hz",
                d.mesh_frequency_hz
            );
            speeds.push(d.shaft_hz);
        }
        // Falls with load: never rises by more than the record-to-record scatter at one load
        // (healthy vs broken differ by up to 1.6e-4 at 30 %), and 40 % is clearly below 0 %.
        for (i, w) in speeds.windows(2).enumerate() {
            assert!(
                w[1] <= w[0] * (1.0 + 2e-4),
                "{class}: speed rises from {} % to {} % load: {speeds:?}",
                LOADS[i],
                LOADS[i + 1]
            );
        }
        assert!(speeds[4] < speeds[0] * (1.0 - 1e-3), "{class}: {speeds:?}");
    }
}

// Leave-one-load-out of the healthy baseline on these records is
// `drivetrains::spectraquest_one_stage_leave_one_load_out_every_load`: the one front end's
// baseline, whose level ratios hold across loads, at every held-out load.
