//! The feature vector of one stage's diagnosis (`Diagnosis::features`), which the twin's
//! defect-severity signature banks are built from and matched against
//! ([`super::signatures`]) — defined here and nowhere else. (The drivetrain baseline has its
//! own typed features, [`super::drivetrain::FeatureKey`].)
//!
//! Choice (from the SpectraQuest data, `shared/data/spectraquest-gfd/README.md`): ratio
//! indicators barely separate healthy from broken-tooth records, while the *absolute* level of
//! the first mesh line and of its ±input and ±intermediate shaft sidebands is 1.6–2.4× higher on
//! broken records and the 2× and 3× mesh lines are lower. So the vector holds the natural logs of
//! the signal RMS, of the three mesh-harmonic amplitudes and of the four first-order sidebands of
//! the first mesh harmonic (pinion and wheel shaft), alongside the logs of the TSA ratio
//! indicators of both shafts. Logs make multiplicative changes additive and the moment ratios
//! closer to Gaussian, which the bank's χ² match assumes.
//!
//! Line amplitudes come from the Hann amplitude spectrum of the record (`Diagnosis::sidebands`,
//! Hz); ratio indicators from each shaft's TSA (`Diagnosis::indicators`, `indicators_wheel`).
//! NA4 and NB4 enter as computed by the pipeline for one window with a fresh ensemble (M = 1),
//! so a feature never depends on the order in which windows were processed. Poincaré features are
//! left out: on measured, noise-dominated records they carry no class information and add
//! variance.

use super::error::{DiagError, DiagResult};
use super::report::Diagnosis;
use super::sidebands::SidebandReport;

/// One feature: its name and how it is read from a [`Diagnosis`] (before the logarithm).
pub struct FeatureDef {
    /// Name, as stored in baselines and printed in reports.
    pub name: &'static str,
    /// The positive quantity whose natural log is the feature.
    pub get: fn(&Diagnosis) -> f64,
}

fn carrier(d: &Diagnosis, h: usize) -> f64 {
    d.sidebands
        .pinion
        .harmonics
        .get(h)
        .map_or(f64::NAN, |x| x.carrier)
}

/// First-order sideband of the first mesh harmonic (NaN if absent, which the caller rejects).
fn first_sideband(r: &SidebandReport, upper: bool) -> f64 {
    let h = r.harmonics.first();
    let side = h.map(|h| if upper { &h.upper } else { &h.lower });
    side.and_then(|s| s.first()).copied().unwrap_or(f64::NAN)
}

/// The feature vector definition, in order.
pub const FEATURES: [FeatureDef; 21] = [
    FeatureDef {
        name: "ln_signal_rms",
        get: |d| d.signal_rms,
    },
    FeatureDef {
        name: "ln_mesh1",
        get: |d| carrier(d, 0),
    },
    FeatureDef {
        name: "ln_mesh2",
        get: |d| carrier(d, 1),
    },
    FeatureDef {
        name: "ln_mesh3",
        get: |d| carrier(d, 2),
    },
    FeatureDef {
        name: "ln_mesh1_pinion_lower1",
        get: |d| first_sideband(&d.sidebands.pinion, false),
    },
    FeatureDef {
        name: "ln_mesh1_pinion_upper1",
        get: |d| first_sideband(&d.sidebands.pinion, true),
    },
    FeatureDef {
        name: "ln_mesh1_wheel_lower1",
        get: |d| first_sideband(&d.sidebands.wheel, false),
    },
    FeatureDef {
        name: "ln_mesh1_wheel_upper1",
        get: |d| first_sideband(&d.sidebands.wheel, true),
    },
    FeatureDef {
        name: "ln_pinion_kurtosis",
        get: |d| d.indicators.kurtosis,
    },
    FeatureDef {
        name: "ln_pinion_crest_factor",
        get: |d| d.indicators.crest_factor,
    },
    FeatureDef {
        name: "ln_pinion_fm0",
        get: |d| d.indicators.fm0,
    },
    FeatureDef {
        name: "ln_pinion_fm4",
        get: |d| d.indicators.fm4,
    },
    FeatureDef {
        name: "ln_pinion_na4",
        get: |d| d.indicators.na4,
    },
    FeatureDef {
        name: "ln_pinion_nb4",
        get: |d| d.indicators.nb4,
    },
    FeatureDef {
        name: "ln_pinion_er",
        get: |d| d.indicators.er,
    },
    FeatureDef {
        name: "ln_pinion_ser",
        get: |d| d.indicators.ser,
    },
    FeatureDef {
        name: "ln_wheel_fm4",
        get: |d| d.indicators_wheel.fm4,
    },
    FeatureDef {
        name: "ln_wheel_na4",
        get: |d| d.indicators_wheel.na4,
    },
    FeatureDef {
        name: "ln_wheel_nb4",
        get: |d| d.indicators_wheel.nb4,
    },
    FeatureDef {
        name: "ln_wheel_er",
        get: |d| d.indicators_wheel.er,
    },
    FeatureDef {
        name: "ln_wheel_ser",
        get: |d| d.indicators_wheel.ser,
    },
];

/// The feature names, in order.
pub fn feature_names() -> Vec<String> {
    FEATURES.iter().map(|f| f.name.to_string()).collect()
}

/// The feature vector of a diagnosis: ln of each [`FEATURES`] quantity. A quantity that is not
/// finite and positive (a line of exactly zero amplitude) is an error, never a −∞ feature.
pub fn feature_vector(d: &Diagnosis) -> DiagResult<Vec<f64>> {
    FEATURES
        .iter()
        .map(|f| {
            let v = (f.get)(d);
            if v.is_finite() && v > 0.0 {
                Ok(v.ln())
            } else {
                Err(DiagError::InvalidParameter {
                    name: "feature",
                    reason: format!("{}: quantity {v} is not finite and positive", f.name),
                })
            }
        })
        .collect()
}
