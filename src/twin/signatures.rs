//! The twin's signature bank: model runs through the sensor model and the same front end as
//! measured data (`diagnostics.md`, "Signatures and severity").
//!
//! [`simulated_features`] is the feature extractor [`SignatureBank::build`] calls: the model at
//! the operating point with one defect, acquired by [`sensor::acquire`] (anti-aliased DAQ rate,
//! noise at the configured SNR, tach pulses) and diagnosed by [`diagnose`] with the
//! pinion tach as speed source. [`estimate_defect`] runs one observation against a bank.

use crate::daq::{self as sensor, Channel, SensorConfig, SensorError};
use crate::diagnostics::error::DiagError;
use crate::diagnostics::features::feature_names;
use crate::diagnostics::pipeline::{diagnose, PipelineConfig, SignalInput, SpeedSource};
use crate::diagnostics::report::Diagnosis;
use crate::diagnostics::signatures::{DefectEstimate, SignatureBank, SignatureError};
use crate::model::{Config, ConfigError, GearModel};

/// A simulated signature run (or the accuracy study of many) that failed.
#[derive(Debug, thiserror::Error)]
pub enum SignatureRunError {
    /// The configuration does not make a model, or an operating-point override is refused.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The simulated DAQ refused its settings or failed to acquire.
    #[error(transparent)]
    Sensor(#[from] SensorError),
    /// The setup's sensor measures no channel, so there is nothing to diagnose.
    #[error("the sensor has no channel")]
    NoChannel,
    /// The front end failed on the simulated record.
    #[error(transparent)]
    Diagnosis(#[from] DiagError),
    /// A run while building a bank failed (the study builds one bank per speed).
    #[error(transparent)]
    Bank(#[from] SignatureError),
}

/// How each signature is measured and which severities the bank holds.
#[derive(Debug, Clone)]
pub struct SignatureSetup {
    /// Length of the simulated record per signature (s).
    pub duration_s: f64,
    /// The simulated DAQ (channel, rate, SNR); its seed is replaced per run.
    pub sensor: SensorConfig,
    /// The front end; Poincaré features are not part of the signature vector and are skipped.
    pub pipeline: PipelineConfig,
    /// Severity grid (a step of at most 0.1, up to 0.8 by default).
    pub severities: Vec<f64>,
    /// Noise seeds of the healthy runs whose spread sets the distance scale.
    pub noise_seeds: Vec<u64>,
}

impl Default for SignatureSetup {
    /// 10-s records of `acc_pinion_x_mps2` at 25.6 kHz with 20 dB SNR, S = 0.1 … 0.8 step 0.1,
    /// four healthy noise seeds.
    fn default() -> Self {
        SignatureSetup {
            duration_s: 10.0,
            sensor: SensorConfig {
                snr_db: Some(20.0),
                ..SensorConfig::default()
            },
            pipeline: PipelineConfig {
                poincare: None,
                ..PipelineConfig::default()
            },
            severities: (1..=8).map(|i| f64::from(i) / 10.0).collect(),
            noise_seeds: vec![101, 202, 303, 404],
        }
    }
}

impl SignatureSetup {
    /// A hash of how each signature is measured: the record length, the sensor (its seed,
    /// replaced per run, left out), the front end and the noise seeds. Banks are keyed by it,
    /// so a bank measured otherwise is never reused.
    pub fn measurement_hash(&self) -> String {
        let sensor = SensorConfig {
            seed: 0,
            ..self.sensor.clone()
        };
        let text = serde_json::json!({
            "duration_s": self.duration_s,
            "sensor": &sensor,
            "pipeline": &self.pipeline,
            "noise_seeds": &self.noise_seeds,
        })
        .to_string();
        crate::model::config::fnv1a_hex(&text)
    }

    /// The same setup measuring `channel` (a `simulate` time-series column name).
    pub fn with_channel(mut self, channel: &str) -> Self {
        self.sensor.channels = vec![channel.to_string()];
        self
    }
}

/// Simulates and diagnoses one record of `config`; the first sensor channel is diagnosed.
pub fn simulated_diagnosis(
    config: &Config,
    seed: u64,
    setup: &SignatureSetup,
) -> Result<Diagnosis, SignatureRunError> {
    let model = GearModel::new(config)?;
    let sensor = SensorConfig {
        seed,
        ..setup.sensor.clone()
    };
    let record = sensor::acquire(&model, setup.duration_s, &sensor)?;
    let input = record_input(&record, config).ok_or(SignatureRunError::NoChannel)?;
    Ok(diagnose(&input, &setup.pipeline)?)
}

/// The front end's input for the first channel of a simulated record, with the pinion tach as
/// the speed source.
pub fn record_input<'a>(
    record: &'a sensor::SensorRecord,
    config: &Config,
) -> Option<SignalInput<'a>> {
    record_channel_input(record, config, 0)
}

/// [`record_input`] of the record's channel `channel` (`None` past its channels).
pub fn record_channel_input<'a>(
    record: &'a sensor::SensorRecord,
    config: &Config,
    channel: usize,
) -> Option<SignalInput<'a>> {
    Some(SignalInput {
        samples: record.signals.channels.get(channel)?.samples.as_slice(),
        fs_hz: record.signals.fs_hz,
        t0_s: record.signals.t0_s,
        pinion_teeth: config.pinion.teeth as usize,
        wheel_teeth: config.wheel.teeth as usize,
        speed: SpeedSource::Tach(record.pinion_tach_s.clone()),
        load_nm: Some(config.load.pinion_torque_nm),
    })
}

/// The feature vector of one simulated record (the extractor of the bank).
pub fn simulated_features(
    config: &Config,
    seed: u64,
    setup: &SignatureSetup,
) -> Result<Vec<f64>, SignatureRunError> {
    simulated_diagnosis(config, seed, setup).map(|d| d.features.values)
}

/// Runs a bank integrates together ([`sensor::acquire_ensemble`]: one AVX register of lanes).
pub const ENSEMBLE_BATCH: usize = 4;

/// The feature vectors of several simulated records whose configurations differ only in the
/// defect (a bank's runs at one operating point), with their noise seeds: the models are
/// integrated together in the ensemble's SIMD lanes, each record equal bit for bit to its own
/// [`simulated_features`]' (the ensemble's contract), then diagnosed one by one. Where the
/// models cannot share an ensemble, each run is simulated on its own.
pub fn simulated_features_batch(
    runs: &[(Config, u64)],
    setup: &SignatureSetup,
) -> Vec<Result<Vec<f64>, SignatureRunError>> {
    let one_by_one = || {
        runs.iter()
            .map(|(c, seed)| simulated_features(c, *seed, setup))
            .collect()
    };
    let Ok(models) = runs
        .iter()
        .map(|(c, _)| GearModel::new(c))
        .collect::<Result<Vec<_>, _>>()
    else {
        return one_by_one();
    };
    let sensors: Vec<SensorConfig> = runs
        .iter()
        .map(|(_, seed)| SensorConfig {
            seed: *seed,
            ..setup.sensor.clone()
        })
        .collect();
    let Ok(records) = sensor::acquire_ensemble(&models, setup.duration_s, &sensors) else {
        return one_by_one();
    };
    records
        .iter()
        .zip(runs)
        .map(|(record, (config, _))| {
            let input = record_input(record, config).ok_or(SignatureRunError::NoChannel)?;
            Ok(diagnose(&input, &setup.pipeline)?.features.values)
        })
        .collect()
}

/// Builds the bank of `config`'s operating point (its defect section is ignored). A failed run's
/// [`SignatureRunError`] is the [`SignatureError`]'s source.
pub fn build_bank(
    config: &Config,
    setup: &SignatureSetup,
    progress: &(dyn Fn() + Sync),
) -> Result<SignatureBank, SignatureError> {
    let mut bank = SignatureBank::build_batched(
        config,
        &setup.severities,
        feature_names(),
        &setup.noise_seeds,
        ENSEMBLE_BATCH,
        |runs: &[(Config, u64)]| simulated_features_batch(runs, setup),
        progress,
    )?;
    bank.key.measurement = setup.measurement_hash();
    Ok(bank)
}

/// Locates and sizes the defect of a diagnosed record against a bank.
pub fn estimate_defect(bank: &SignatureBank, diagnosis: &Diagnosis) -> DefectEstimate {
    bank.estimate(&diagnosis.features.values)
}

/// The sensor channel of a `simulate` time-series column name, if it is one.
pub fn observable(name: &str) -> Option<Channel> {
    name.parse().ok()
}

/// One evaluated case of the simulated-accuracy study.
#[derive(Debug, Clone, serde::Serialize)]
pub struct EvaluationCase {
    /// Pinion speed (rpm).
    pub pinion_rpm: f64,
    /// True location.
    pub true_location: crate::model::DefectGear,
    /// True severity.
    pub true_severity: f64,
    /// Noise seed of the observation (never one of the bank's).
    pub seed: u64,
    /// What the bank says.
    pub estimate: DefectEstimate,
}

impl EvaluationCase {
    /// |estimated − true severity| (0 for a correctly healthy case).
    pub fn severity_error(&self) -> f64 {
        (self.estimate.severity - self.true_severity).abs()
    }
}

/// Simulates observations (speed × location × severity, plus healthy ones) with noise seeds the
/// bank never saw, and estimates each against the bank of its operating point.
pub fn evaluate(
    base: &Config,
    speeds_rpm: &[f64],
    severities: &[f64],
    healthy_seeds: &[u64],
    setup: &SignatureSetup,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<EvaluationCase>, SignatureRunError> {
    use crate::model::DefectGear;
    use rayon::prelude::*;
    let mut cases = Vec::new();
    for &rpm in speeds_rpm {
        let at = base.with_override(&format!("operating.pinion_rpm={rpm}"))?;
        let bank = build_bank(&at, setup, progress)?;
        let mut jobs: Vec<(DefectGear, f64, u64)> = healthy_seeds
            .iter()
            .map(|&s| (DefectGear::None, 0.0, s))
            .collect();
        for (i, &s) in severities.iter().enumerate() {
            for gear in [DefectGear::Wheel, DefectGear::Pinion] {
                jobs.push((gear, s, 9_000 + i as u64));
            }
        }
        let found: Result<Vec<EvaluationCase>, SignatureRunError> = jobs
            .par_iter()
            .map(|&(gear, s, seed)| {
                let mut c = at.clone();
                c.defect.gear = gear;
                c.defect.severity = s;
                let d = simulated_diagnosis(&c, seed, setup)?;
                progress();
                Ok(EvaluationCase {
                    pinion_rpm: rpm,
                    true_location: gear,
                    true_severity: s,
                    seed,
                    estimate: estimate_defect(&bank, &d),
                })
            })
            .collect();
        cases.extend(found?);
    }
    Ok(cases)
}

/// Verdict of the model-based layer with the default alarm limits
/// ([`crate::alarm::config::SEVERITY_ALERT`], [`crate::alarm::config::SEVERITY_DANGER`]):
/// see [`verdict_with_limits`].
pub fn verdict_of(estimate: &DefectEstimate) -> crate::diagnostics::report::Verdict {
    use crate::alarm::config::{SEVERITY_ALERT, SEVERITY_DANGER};
    verdict_with_limits(estimate, SEVERITY_ALERT, SEVERITY_DANGER)
}

/// Verdict of the model-based layer: unknown when the observation lies outside the bank;
/// healthy with no defect located or a located one below `alert_severity` (a bank match at
/// S ≈ 0.01 is not damage a reliability engineer acts on, and the alarm would not rise);
/// danger from `danger_severity`, alert between. The limits are the alarm's set limits of the
/// located gear, so that the Diagnosis and the AlarmEvent say the same thing.
pub fn verdict_with_limits(
    estimate: &DefectEstimate,
    alert_severity: f64,
    danger_severity: f64,
) -> crate::diagnostics::report::Verdict {
    use crate::diagnostics::report::Verdict;
    if estimate.outside_bank {
        Verdict::Unknown
    } else if estimate.location == crate::model::DefectGear::None
        || estimate.severity < alert_severity
    {
        Verdict::Healthy
    } else if estimate.severity >= danger_severity {
        Verdict::Danger
    } else {
        Verdict::Alert
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnostics::signatures::BankKey;
    use crate::model::DefectGear;

    /// Banks are keyed by how they were measured: another SNR, record length or noise seeds
    /// is another key; the per-run sensor seed is not part of it.
    #[test]
    fn the_measurement_hash_follows_the_measurement() {
        let base = SignatureSetup::default();
        let h = base.measurement_hash();
        assert_eq!(h.len(), 16);
        let mut reseeded = base.clone();
        reseeded.sensor.seed = 99;
        assert_eq!(reseeded.measurement_hash(), h);
        let mut snr = base.clone();
        snr.sensor.snr_db = Some(30.0);
        let shorter = SignatureSetup {
            duration_s: 5.0,
            ..base.clone()
        };
        let seeds = SignatureSetup {
            noise_seeds: vec![1],
            ..base.clone()
        };
        for other in [snr, shorter, seeds] {
            assert_ne!(other.measurement_hash(), h);
        }
        let key = BankKey::new(&Config::paper(), &[0.0, 0.5]);
        let measured = key.clone().measured_as(h.clone());
        assert_ne!(key.file_name(), measured.file_name());
        assert!(measured.file_name().contains(&h));
    }

    #[test]
    fn a_batch_of_runs_gives_each_run_its_own_features_bit_for_bit() {
        let setup = SignatureSetup {
            duration_s: 2.0,
            ..SignatureSetup::default()
        };
        let base = Config::paper();
        let with = |gear: DefectGear, severity: f64| {
            let mut c = base.clone();
            c.defect.gear = gear;
            c.defect.severity = severity;
            c
        };
        // Five runs: one full batch of lanes and one alone, seeds and defects all different.
        let runs = [
            (with(DefectGear::None, 0.0), 101),
            (with(DefectGear::None, 0.0), 202),
            (with(DefectGear::Wheel, 0.3), 101),
            (with(DefectGear::Pinion, 0.5), 101),
            (with(DefectGear::Pinion, 0.8), 7),
        ];
        let batched: Vec<Vec<f64>> = runs
            .chunks(ENSEMBLE_BATCH)
            .flat_map(|chunk| simulated_features_batch(chunk, &setup))
            .collect::<Result<_, _>>()
            .expect("batched runs");
        for ((config, seed), features) in runs.iter().zip(&batched) {
            let alone = simulated_features(config, *seed, &setup).expect("run");
            assert_eq!(&alone, features, "{:?} seed {seed}", config.defect);
        }
        assert_ne!(batched[0], batched[1], "the noise seeds differ");
    }
}
