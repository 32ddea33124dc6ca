//! Simulated accuracy of the model-based layer (issue: "Simulated accuracy"): rig signals at
//! operating points and severities that are not on the bank's grid, both gears, SNR 20 dB, noise
//! seeds the bank never saw.

use geartwin::model::{Config, DefectGear};
use geartwin::twin::signatures::{evaluate, SignatureSetup};

#[test]
fn location_and_severity_off_the_grid() {
    let setup = SignatureSetup::default();
    let cases = evaluate(
        &Config::paper(),
        &[1100.0, 1800.0],
        &[0.15, 0.33, 0.55],
        &[7001, 7002],
        &setup,
        &|| {},
    )
    .expect("the study runs");
    assert_eq!(cases.len(), 2 * (2 + 6));
    for c in &cases {
        eprintln!(
            "{:>6} rpm  true {:>6} S={:.2}  →  {:>6} S={:.3} [{:.3}, {:.3}] χ²={:.1}{}",
            c.pinion_rpm,
            c.true_location.as_str(),
            c.true_severity,
            c.estimate.location.as_str(),
            c.estimate.severity,
            c.estimate.severity_low,
            c.estimate.severity_high,
            c.estimate.distance_chi2,
            if c.estimate.outside_bank {
                " outside"
            } else {
                ""
            }
        );
    }
    for c in &cases {
        if c.true_location == DefectGear::None {
            assert_eq!(
                c.estimate.location,
                DefectGear::None,
                "healthy flagged: {c:?}"
            );
            continue;
        }
        if c.true_severity >= 0.2 {
            assert_eq!(c.estimate.location, c.true_location, "location: {c:?}");
        }
        if c.estimate.location == c.true_location {
            assert!(
                c.severity_error() <= 0.05,
                "severity error {:.3}: {c:?}",
                c.severity_error()
            );
        }
        assert!(!c.estimate.outside_bank, "{c:?}");
    }
}
