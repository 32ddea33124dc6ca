//! Diagnosis of a whole drivetrain from one or more vibration channels: the reference speed
//! (tach with any pulses per revolution, given, or the multi-stage tacholess comb), every
//! stage's TSA indicators and sideband families of both its gears, the envelope spectrum with
//! the bearings' fault-frequency levels, and the feature vector the drivetrain baseline
//! ([`super::drivetrain_baseline`]) learns and judges.
//!
//! The kinematics come as plain numbers ([`DrivetrainSpec`]: every frequency a multiple of the
//! reference shaft speed), so this module stays pure; `crate::drivetrain` turns a drivetrain file
//! into a spec.
//!
//! Per parallel stage the single-stage front end of [`super::pipeline::analyse`] runs with that
//! stage's teeth and its pinion shaft's speed (with a tach: the pinion shaft's pulses derived from
//! the reference pulses through the kinematics, so speed changes within a record are tracked);
//! a planetary stage has no shaft-synchronous TSA of its planets, so only its Hann-spectrum
//! sidebands at each member's fault frequency are measured.
//!
//! Features (natural logs of positive levels, per channel `c`), each with its typed
//! [`FeatureKey`] (channel, component, quantity, role) and named by it
//! `c/<component>/<quantity>`:
//! * `c/<stage>/mesh<h>`: carrier of mesh harmonic h = 1, 2;
//! * `c/<gear>/sidebands`: √(Σ_h Σ_{k=1..3} A(h f_m ± k f_g)²), the gear's own sideband family
//!   around the usable mesh harmonics — a damaged tooth modulates the mesh once per revolution of
//!   its own gear. Parallel stages: read at orders h·Z ± k of the TSA of the gear's own shaft
//!   (exact bins; only that shaft's synchronous content). Planetary members: the Hann spectrum
//!   at spacing f_g = their fault frequency;
//! * mesh carriers of parallel stages come from the pinion shaft's TSA (order h·Z_p);
//! * `c/<bearing>/<ftf|bpfo|bpfi|bsf>`: envelope-spectrum level at that fault frequency (±2 %);
//! * `c/rms`: the signal RMS.

use super::channel_check::check_channel;
use super::drivetrain_speed::{
    coverage_at, estimate_reference_speed, DrivetrainSpeedConfig, DrivetrainSpeedEstimate,
    StageLines,
};
use super::envelope::{envelope_spectrum, strongest_band, EnvelopeSpectrum};
use super::error::{check_finite, check_positive, DiagError, DiagResult};
use super::indicators::{IndicatorEnsembles, Indicators};
use super::pipeline::{analyse, derive_wheel_pulses, PipelineConfig, SignalInput, SpeedSource};
use super::report::{Diagnosis, Traces};
use super::sidebands::{mesh_sidebands, SidebandReport};
use super::tach::{validate_pulses, Gap, TachConfig, ValidatedTach};
use crate::analysis::spectrum::AmplitudeSpectrum;
use crate::drivetrain::{Drivetrain, Gearing};
pub use crate::drivetrain::{GearRole, StageKind};
use crate::signal::{SignalChannel, SignalsView};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Sidebands per side in a gear's family feature.
pub const FAMILY_SIDEBANDS: usize = 3;
/// Relative search half-width of a bearing fault line in the envelope spectrum.
pub const BEARING_TOLERANCE: f64 = 0.02;

/// One gear as the diagnosis needs it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GearSpec {
    /// Name, exactly as the drivetrain file names it.
    pub name: String,
    /// Its role in the stage.
    pub role: GearRole,
    /// The shaft it is on (none for planets and a fixed ring).
    pub shaft: Option<String>,
    /// Teeth.
    pub teeth: usize,
    /// Its shaft's speed / reference speed (planets: spin relative to the carrier).
    pub shaft_ratio: f64,
    /// Its local-fault frequency / reference speed: the spacing of its sideband family.
    pub fault_ratio: f64,
}

/// One stage as the diagnosis needs it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageSpec {
    /// Name, as in the drivetrain file.
    pub name: String,
    /// Parallel or planetary.
    pub kind: StageKind,
    /// Mesh frequency / reference speed.
    pub mesh_ratio: f64,
    /// Its gears (parallel: pinion then wheel).
    pub gears: Vec<GearSpec>,
}

/// One rolling bearing: its shaft and fault frequencies as multiples of the *shaft* speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BearingSpec {
    /// Name, as in the drivetrain file.
    pub name: String,
    /// Its shaft.
    pub shaft: String,
    /// Shaft speed / reference speed.
    pub shaft_ratio: f64,
    /// Fundamental train (cage) frequency / shaft speed.
    pub ftf: f64,
    /// Ball pass frequency, outer race / shaft speed.
    pub bpfo: f64,
    /// Ball pass frequency, inner race / shaft speed.
    pub bpfi: f64,
    /// Ball spin frequency / shaft speed.
    pub bsf: f64,
}

/// One shaft.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShaftSpec {
    /// Name.
    pub name: String,
    /// Speed / reference speed.
    pub ratio: f64,
}

/// The kinematics of a drivetrain, every frequency a multiple of the reference shaft speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DrivetrainSpec {
    /// The shaft the speed refers to (the tach's shaft).
    pub reference_shaft: String,
    /// All shafts.
    pub shafts: Vec<ShaftSpec>,
    /// All stages.
    pub stages: Vec<StageSpec>,
    /// All bearings.
    pub bearings: Vec<BearingSpec>,
    /// Index of the stage the single-stage report (and the twin) describes: a parallel stage
    /// (none in an all-planetary drivetrain).
    pub twin_stage: Option<usize>,
}

impl DrivetrainSpec {
    /// The kinematics of a drivetrain file as multiples of its reference shaft's speed.
    pub fn from_drivetrain(dt: &Drivetrain) -> Self {
        let stages = dt
            .stages()
            .iter()
            .zip(dt.stage_frequencies(1.0))
            .map(|(st, fr)| StageSpec {
                name: st.name.clone(),
                kind: st.kind(),
                mesh_ratio: fr.mesh_frequency_hz,
                gears: fr
                    .gears
                    .iter()
                    .map(|g| GearSpec {
                        name: g.name.clone(),
                        role: g.role,
                        shaft: g.shaft.clone(),
                        teeth: g.teeth,
                        shaft_ratio: g.shaft_hz,
                        fault_ratio: g.fault_frequency_hz,
                    })
                    .filter(|g| g.fault_ratio > 0.0)
                    .collect(),
            })
            .collect();
        let bearings = dt
            .bearing_frequencies(1.0)
            .into_iter()
            .filter(|b| b.shaft_hz > 0.0)
            .map(|b| BearingSpec {
                name: b.name,
                shaft: b.shaft,
                shaft_ratio: b.shaft_hz,
                ftf: b.ftf_hz / b.shaft_hz,
                bpfo: b.bpfo_hz / b.shaft_hz,
                bpfi: b.bpfi_hz / b.shaft_hz,
                bsf: b.bsf_hz / b.shaft_hz,
            })
            .collect();
        let twin = dt.twin_stage().map(|t| t.name.clone());
        Self {
            reference_shaft: dt.reference_shaft().to_string(),
            shafts: dt
                .shaft_speeds_hz(1.0)
                .into_iter()
                .map(|s| ShaftSpec {
                    name: s.name,
                    ratio: s.speed_hz,
                })
                .collect(),
            twin_stage: dt.stages().iter().position(|s| {
                Some(&s.name) == twin.as_ref() && matches!(s.gearing, Gearing::Parallel { .. })
            }),
            stages,
            bearings,
        }
    }

    /// The lines each stage predicts, for the tacholess comb.
    pub fn stage_lines(&self) -> Vec<StageLines> {
        self.stages
            .iter()
            .map(|s| StageLines {
                name: s.name.clone(),
                mesh_ratio: s.mesh_ratio,
                sideband_ratios: s.gears.iter().map(|g| g.fault_ratio).collect(),
            })
            .collect()
    }

    /// Every gear with the index of its stage.
    pub fn gears(&self) -> impl Iterator<Item = (usize, &GearSpec)> {
        self.stages
            .iter()
            .enumerate()
            .flat_map(|(i, s)| s.gears.iter().map(move |g| (i, g)))
    }

    /// Structural checks: at least one stage, positive ratios, a parallel twin stage.
    pub fn check(&self) -> DiagResult<()> {
        let bad = |reason: String| DiagError::InvalidParameter {
            name: "drivetrain",
            reason,
        };
        if self.stages.is_empty() {
            return Err(bad("no stage".into()));
        }
        for s in &self.stages {
            let ratios = s.gears.iter().flat_map(|g| [g.shaft_ratio, g.fault_ratio]);
            if !(s.mesh_ratio > 0.0 && ratios.clone().all(|r| r.is_finite() && r > 0.0)) {
                return Err(bad(format!("stage `{}` has a non-positive ratio", s.name)));
            }
        }
        match self.twin_stage.map(|i| self.stages.get(i)) {
            None => Ok(()),
            Some(Some(s)) if s.kind == StageKind::Parallel && s.gears.len() == 2 => Ok(()),
            Some(_) => Err(bad("the twin stage must be a parallel stage".into())),
        }
    }
}

/// Where the reference speed comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum ReferenceSpeed {
    /// Tach pulses (s) on the reference shaft, `pulses_per_rev` per revolution.
    Tach {
        /// Pulse times (s, on the samples' clock).
        pulses_s: Vec<f64>,
        /// Pulses per revolution of the reference shaft.
        pulses_per_rev: usize,
    },
    /// A known constant reference speed (Hz).
    Given(f64),
    /// Estimated from the spectrum.
    Estimate,
    /// Estimated, searching only this reference speed range (Hz).
    EstimateInRange(f64, f64),
}

/// A record of one drivetrain: channels sampled together, and the speed source.
#[derive(Debug, Clone, PartialEq)]
pub struct DrivetrainInput<'a> {
    /// The channels (all of one length), their rate and the time of sample 0.
    pub signals: SignalsView<'a>,
    /// The speed source.
    pub speed: ReferenceSpeed,
    /// Load (N·m, or the unit the user learns baselines with), when known.
    pub load_nm: Option<f64>,
}

/// How the reference speed was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceSpeedKind {
    /// Validated tach pulses.
    Tachometer,
    /// Given by the caller.
    Given,
    /// The multi-stage spectral comb.
    SpectralComb,
}

/// The resolved speed of a record.
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedSpeed {
    /// Mean reference shaft speed (Hz).
    pub reference_hz: f64,
    /// Where it came from.
    pub kind: ReferenceSpeedKind,
    /// The tacholess estimate's evidence.
    pub estimate: Option<DrivetrainSpeedEstimate>,
    /// Once-per-revolution pulses of the reference shaft (tach only).
    pub reference_pulses: Option<ValidatedTach>,
    /// Gaps in the tach pulse train.
    pub tach_gaps: Vec<Gap>,
}

/// Settings of the drivetrain diagnosis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DrivetrainConfig {
    /// The single-stage front end (Poincaré features are not used here).
    pub pipeline: PipelineConfig,
    /// The tacholess comb.
    pub speed: DrivetrainSpeedConfig,
    /// Relative half-width of a window's speed search around its record's estimate.
    pub window_search: f64,
    /// Width of the envelope band as a share of fs.
    pub envelope_band_share: f64,
    /// Check a tach's speed against the spectrum (the tacholess comb on the record): on by
    /// default; a node checks the first window of a stream and trusts the tach after that.
    #[serde(default = "checked")]
    pub check_tach: bool,
}

fn checked() -> bool {
    true
}

impl Default for DrivetrainConfig {
    /// Default front end without Poincaré features, default comb, ±1 % window search, envelope
    /// band fs/16.
    fn default() -> Self {
        Self {
            pipeline: PipelineConfig {
                poincare: None,
                ..PipelineConfig::default()
            },
            speed: DrivetrainSpeedConfig::default(),
            window_search: 0.01,
            envelope_band_share: 1.0 / 16.0,
            check_tach: true,
        }
    }
}

fn check_channels(input: &DrivetrainInput) -> DiagResult<usize> {
    let n = input.signals.check()?;
    for c in &input.signals.channels {
        check_finite(c.samples, "signal")?;
        check_channel(&c.name, c.samples)?;
    }
    Ok(n)
}

/// Once-per-revolution pulses from a tach with `ppr` pulses per revolution: the raw train is
/// validated (gaps counted), every pulse numbered (missing ones included) and every ppr-th kept.
fn once_per_rev(pulses: &[f64], ppr: usize) -> DiagResult<(ValidatedTach, Vec<Gap>)> {
    if ppr == 0 {
        return Err(DiagError::InvalidParameter {
            name: "pulses_per_rev",
            reason: "must be at least 1".into(),
        });
    }
    let base = TachConfig::default();
    let raw_cfg = TachConfig {
        min_shaft_hz: base.min_shaft_hz * ppr as f64,
        max_shaft_hz: base.max_shaft_hz * ppr as f64,
        ..base
    };
    let raw = validate_pulses(pulses, &raw_cfg)?;
    let mut kept = Vec::new();
    let mut index = 0usize;
    for (k, &t) in raw.times_s().iter().enumerate() {
        if index % ppr == 0 {
            kept.push(t);
        }
        index += 1 + raw
            .gaps()
            .iter()
            .find(|g| g.index == k)
            .map_or(0, |g| g.missing);
    }
    let rev = validate_pulses(&kept, &base)?;
    Ok((rev, raw.gaps().to_vec()))
}

fn mean_speed(p: &ValidatedTach) -> f64 {
    let t = p.times_s();
    let missing: usize = p.gaps().iter().map(|g| g.missing).sum();
    (t.len() - 1 + missing) as f64 / (t[t.len() - 1] - t[0])
}

/// The tacholess estimate on every channel; the one that explains most lines wins.
fn estimate_on_channels(
    input: &DrivetrainInput,
    lines: &[StageLines],
    range: Option<(f64, f64)>,
    cfg: &DrivetrainConfig,
) -> DiagResult<DrivetrainSpeedEstimate> {
    let mut best: Option<DrivetrainSpeedEstimate> = None;
    let mut first_err = None;
    for c in &input.signals.channels {
        match estimate_reference_speed(c.samples, input.signals.fs_hz, lines, range, &cfg.speed) {
            Ok(e) if best.as_ref().is_none_or(|b| e.coverage > b.coverage) => best = Some(e),
            Ok(_) => {}
            Err(e) => first_err = first_err.or(Some(e)),
        }
    }
    best.ok_or_else(|| first_err.unwrap_or(DiagError::Empty { what: "channels" }))
}

/// A tach speed the spectrum contradicts is an error naming both speeds and the likely
/// pulses-per-revolution, never a silent wrong speed: the tacholess comb runs on the record,
/// and where it finds a speed more than 2 % away that explains more of the drivetrain's lines
/// than the tach's speed does, the tach is refused. (Coverage alone cannot tell: a tach with
/// 1/10 of its pulses per revolution gives 10× the speed, whose lines fall on shaft harmonics
/// that a real spectrum is full of.)
fn check_tach_against_spectrum(
    input: &DrivetrainInput,
    lines: &[StageLines],
    tach_hz: f64,
    ppr: usize,
    cfg: &DrivetrainConfig,
) -> DiagResult<()> {
    let Ok(e) = estimate_on_channels(input, lines, None, cfg) else {
        return Ok(());
    };
    let ratio = e.reference_hz / tach_hz;
    if (ratio - 1.0).abs() < 0.02 {
        return Ok(());
    }
    let mut cov: f64 = 0.0;
    for c in &input.signals.channels {
        cov = cov.max(coverage_at(
            c.samples,
            input.signals.fs_hz,
            lines,
            tach_hz,
            &cfg.speed,
        )?);
    }
    if cov >= e.coverage {
        return Ok(());
    }
    Err(DiagError::SpeedNotEstablished {
        reason: format!(
            "the tach ({ppr} pulse(s) per revolution) gives {tach_hz:.4} Hz, which explains \
             {:.0} % of the drivetrain's mesh and sideband lines, while the spectrum says \
             {:.4} Hz ({:.0} % of its lines): {ratio:.3} × the tach's speed, as if the tach had \
             {:.1} pulses per revolution; check pulses_per_rev and the tach's shaft",
            100.0 * cov,
            e.reference_hz,
            100.0 * e.coverage,
            ppr as f64 / ratio
        ),
    })
}

/// Resolves the reference shaft speed of a record (module docs). A tach speed is checked against
/// the spectrum (`check_tach_against_spectrum`) when `check_tach` is set: on whole records, not
/// on their short windows, whose spectra resolve too few lines to contradict a tach.
pub fn resolve_reference_speed(
    input: &DrivetrainInput,
    spec: &DrivetrainSpec,
    cfg: &DrivetrainConfig,
    check_tach: bool,
) -> DiagResult<ResolvedSpeed> {
    check_channels(input)?;
    spec.check()?;
    let lines = spec.stage_lines();
    match &input.speed {
        ReferenceSpeed::Tach {
            pulses_s,
            pulses_per_rev,
        } => {
            let n = input.signals.len();
            let end = input.signals.t0_s + n as f64 / input.signals.fs_hz;
            let inside: Vec<f64> = pulses_s
                .iter()
                .copied()
                .filter(|t| *t >= input.signals.t0_s && *t <= end)
                .collect();
            let (rev, gaps) = once_per_rev(&inside, *pulses_per_rev)?;
            let f = mean_speed(&rev);
            if check_tach {
                check_tach_against_spectrum(input, &lines, f, *pulses_per_rev, cfg)?;
            }
            Ok(ResolvedSpeed {
                reference_hz: f,
                kind: ReferenceSpeedKind::Tachometer,
                estimate: None,
                reference_pulses: Some(rev),
                tach_gaps: gaps,
            })
        }
        ReferenceSpeed::Given(f) => {
            check_positive(*f, "reference speed")?;
            Ok(ResolvedSpeed {
                reference_hz: *f,
                kind: ReferenceSpeedKind::Given,
                estimate: None,
                reference_pulses: None,
                tach_gaps: Vec::new(),
            })
        }
        ReferenceSpeed::Estimate | ReferenceSpeed::EstimateInRange(..) => {
            let range = match input.speed {
                ReferenceSpeed::EstimateInRange(a, b) => Some((a, b)),
                _ => None,
            };
            let e = estimate_on_channels(input, &lines, range, cfg)?;
            Ok(ResolvedSpeed {
                reference_hz: e.reference_hz,
                kind: ReferenceSpeedKind::SpectralComb,
                estimate: Some(e),
                reference_pulses: None,
                tach_gaps: Vec::new(),
            })
        }
    }
}

/// A shaft and its speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShaftReport {
    /// Name.
    pub name: String,
    /// Speed (Hz).
    pub speed_hz: f64,
}

/// One gear's measurements on one channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GearChannel {
    /// The channel.
    pub column: String,
    /// Indicators of its shaft's TSA (parallel stages), spec names.
    pub indicators: Option<Indicators>,
    /// Its sideband family (Hann spectrum, spacing its fault frequency).
    pub sidebands: SidebandReport,
    /// √(Σ A²) of the family's ±1..3 sidebands over the harmonics.
    pub sideband_rms: f64,
}

/// One gear of a stage report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GearReport {
    /// Name, as in the drivetrain file.
    pub name: String,
    /// Role in the stage.
    pub role: GearRole,
    /// Its shaft.
    pub shaft: Option<String>,
    /// Teeth.
    pub teeth: usize,
    /// Its shaft's speed (Hz; planets: spin relative to the carrier).
    pub shaft_hz: f64,
    /// Its local-fault frequency (Hz).
    pub fault_frequency_hz: f64,
    /// Measurements per channel.
    pub channels: Vec<GearChannel>,
}

/// Mesh-harmonic carriers of a stage on one channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageChannel {
    /// The channel.
    pub column: String,
    /// Carrier amplitude of mesh harmonics 1, 2, … (Hann spectrum).
    pub mesh_harmonics: Vec<f64>,
}

/// One stage of a drivetrain diagnosis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageReport {
    /// Name.
    pub name: String,
    /// Parallel or planetary.
    pub kind: StageKind,
    /// Mesh frequency (Hz).
    pub mesh_frequency_hz: f64,
    /// Mesh carriers per channel.
    pub channels: Vec<StageChannel>,
    /// Both (all) gears with their indicators and sideband families.
    pub gears: Vec<GearReport>,
}

/// Envelope levels of one bearing on one channel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BearingLevels {
    /// Envelope amplitude at FTF (±2 %).
    pub ftf: f64,
    /// … at BPFO.
    pub bpfo: f64,
    /// … at BPFI.
    pub bpfi: f64,
    /// … at BSF.
    pub bsf: f64,
}

/// Envelope levels of one bearing on one channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BearingChannel {
    /// The channel.
    pub column: String,
    /// The levels.
    pub levels: BearingLevels,
}

/// One bearing of a drivetrain diagnosis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BearingReport {
    /// Name.
    pub name: String,
    /// Its shaft.
    pub shaft: String,
    /// Its shaft's speed (Hz).
    pub shaft_hz: f64,
    /// Fundamental train frequency (Hz).
    pub ftf_hz: f64,
    /// Ball pass frequency, outer race (Hz).
    pub bpfo_hz: f64,
    /// Ball pass frequency, inner race (Hz).
    pub bpfi_hz: f64,
    /// Ball spin frequency (Hz).
    pub bsf_hz: f64,
    /// Envelope levels per channel.
    pub channels: Vec<BearingChannel>,
}

/// The demodulation band of one channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvelopeReport {
    /// The channel.
    pub column: String,
    /// Band-pass limits (Hz).
    pub band_hz: (f64, f64),
}

/// Everything measured on one record (or window) of a drivetrain.
#[derive(Debug, Clone, PartialEq)]
pub struct DrivetrainAnalysis {
    /// Reference speed and its source.
    pub speed: ResolvedSpeed,
    /// Every shaft's speed.
    pub shafts: Vec<ShaftReport>,
    /// Every stage.
    pub stages: Vec<StageReport>,
    /// Every bearing.
    pub bearings: Vec<BearingReport>,
    /// Demodulation band per channel.
    pub envelope: Vec<EnvelopeReport>,
    /// What each feature measures (module docs), in order.
    pub feature_keys: Vec<FeatureKey>,
    /// Feature values (ln of the level or ratio), in the order of `feature_keys`.
    pub features: Vec<f64>,
    /// The single-stage diagnosis of the twin stage on the first channel (none without a
    /// parallel stage).
    pub twin_stage: Option<Diagnosis>,
    /// Hann amplitude spectrum of the first channel (Hz), for figures.
    pub spectrum: AmplitudeSpectrum,
    /// Envelope spectra per channel, for figures.
    pub envelope_spectra: Vec<EnvelopeSpectrum>,
    /// Spectrum and TSAs of each parallel stage on the first channel (None: planetary), for
    /// figures (the TSA of a suspect gear).
    pub stage_traces: Vec<Option<Traces>>,
}

/// The typed key of one feature: the channel it is measured on, the component it describes
/// (a stage, gear or bearing, as the gearbox file names it; none for the channel's overall
/// level), the quantity, and its role in the evidence. Its [`FeatureKey::name`],
/// `channel/component/quantity` (`channel/rms` for the overall level), is how reports print it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FeatureKey {
    /// The channel (column) it is measured on.
    pub channel: String,
    /// The stage, gear or bearing it describes; `None` for the channel's overall level.
    pub component: Option<String>,
    /// The quantity: `mesh1`, `mesh2`, `sidebands`, `mesh2:mesh1`, `sidebands:mesh1`, `ftf`,
    /// `bpfo`, `bpfi`, `bsf` or `rms`.
    pub quantity: String,
    /// Which part of the drivetrain it is evidence for.
    pub role: FeatureRole,
}

impl FeatureKey {
    /// A key of `quantity` of `component` on `channel`.
    pub fn new(channel: &str, component: Option<&str>, quantity: &str, role: FeatureRole) -> Self {
        Self {
            channel: channel.to_string(),
            component: component.map(str::to_string),
            quantity: quantity.to_string(),
            role,
        }
    }

    /// `channel/component/quantity`, or `channel/quantity` without a component.
    pub fn name(&self) -> String {
        match &self.component {
            Some(c) => format!("{}/{c}/{}", self.channel, self.quantity),
            None => format!("{}/{}", self.channel, self.quantity),
        }
    }
}

impl std::fmt::Display for FeatureKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name())
    }
}

/// What a feature describes: the evidence behind a suspect gear.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum FeatureRole {
    /// Mesh carrier `harmonic` of stage `stage`.
    Stage {
        /// Stage index.
        stage: usize,
        /// Mesh harmonic (1-based).
        harmonic: usize,
    },
    /// The sideband family of gear `gear` of stage `stage`.
    Gear {
        /// Stage index.
        stage: usize,
        /// Gear index in the stage.
        gear: usize,
    },
    /// The second mesh harmonic of stage `stage` over its first, on one channel.
    StageRatio {
        /// Stage index.
        stage: usize,
    },
    /// The sideband family of gear `gear` of stage `stage` over the stage's first mesh
    /// harmonic, on one channel.
    GearRatio {
        /// Stage index.
        stage: usize,
        /// Gear index in the stage.
        gear: usize,
    },
    /// An envelope level of bearing `bearing`.
    Bearing {
        /// Bearing index.
        bearing: usize,
    },
    /// The overall signal level.
    Signal,
}

impl FeatureRole {
    /// Whether the feature is a level, not a ratio of levels.
    pub fn is_level(&self) -> bool {
        !matches!(
            self,
            FeatureRole::StageRatio { .. } | FeatureRole::GearRatio { .. }
        )
    }

    /// Whether the feature is a level that carries the transmitted torque itself: a mesh line
    /// (the dynamic mesh force grows with the load) or the overall level. A gear's sideband
    /// family and a bearing's envelope lines are a fault's own evidence; they do not.
    pub fn follows_load(&self) -> bool {
        matches!(self, FeatureRole::Stage { .. } | FeatureRole::Signal)
    }
}

/// The level ratios of one stage on one channel: the second mesh harmonic over the first, and
/// each gear's sideband family over the first mesh harmonic (the sideband energy ratio of
/// Hanna et al., "Sideband energy ratio", 2011). Load scales a gearbox's lines together (the
/// dynamic mesh force grows with the transmitted torque), so a ratio holds where a level moves
/// with an operating point the baseline did not see; a local tooth fault or wear changes the
/// shape of the mesh family, which a ratio sees.
fn push_ratios(
    feats: &mut Features,
    channel: &str,
    st: &StageSpec,
    carriers: &[f64],
    gears: &[GearChannel],
    stage: usize,
) -> DiagResult<()> {
    let Some(&m1) = carriers.first() else {
        return Ok(());
    };
    if let Some(&m2) = carriers.get(1) {
        let role = FeatureRole::StageRatio { stage };
        let key = FeatureKey::new(channel, Some(&st.name), "mesh2:mesh1", role);
        feats.push(key, m2 / m1)?;
    }
    for (gi, g) in gears.iter().enumerate() {
        let role = FeatureRole::GearRatio { stage, gear: gi };
        let key = FeatureKey::new(channel, Some(&st.gears[gi].name), "sidebands:mesh1", role);
        feats.push(key, g.sideband_rms / m1)?;
    }
    Ok(())
}

/// The pulses of a shaft turning `ratio` × the reference, from the reference's pulses.
fn shaft_pulses(reference: &ValidatedTach, ratio: f64) -> Vec<f64> {
    derive_wheel_pulses(reference, 1.0 / ratio)
}

fn family_rms(r: &SidebandReport) -> f64 {
    r.harmonics
        .iter()
        .flat_map(|h| {
            let side = |v: &'_ [f64]| v.iter().take(FAMILY_SIDEBANDS).copied().collect::<Vec<_>>();
            side(&h.lower).into_iter().chain(side(&h.upper))
        })
        .map(|a| a * a)
        .sum::<f64>()
        .sqrt()
}

/// Accumulates the feature vector.
#[derive(Default)]
struct Features {
    keys: Vec<FeatureKey>,
    values: Vec<f64>,
}

impl Features {
    fn push(&mut self, key: FeatureKey, level: f64) -> DiagResult<()> {
        if !(level.is_finite() && level > 0.0) {
            return Err(DiagError::InvalidParameter {
                name: "feature",
                reason: format!("`{key}` is {level}, not a positive level"),
            });
        }
        self.keys.push(key);
        self.values.push(level.ln());
        Ok(())
    }
}

/// One parallel stage on one channel: the single-stage front end at its pinion shaft's speed.
fn parallel_stage(
    input: &DrivetrainInput,
    samples: &[f64],
    stage: &StageSpec,
    speed: &ResolvedSpeed,
    cfg: &DrivetrainConfig,
) -> DiagResult<(Diagnosis, Traces)> {
    let (pinion, wheel) = (&stage.gears[0], &stage.gears[1]);
    let source = match &speed.reference_pulses {
        Some(p) => SpeedSource::Tach(shaft_pulses(p, pinion.shaft_ratio)),
        None => SpeedSource::ShaftHz(speed.reference_hz * pinion.shaft_ratio),
    };
    let si = SignalInput {
        samples,
        fs_hz: input.signals.fs_hz,
        t0_s: input.signals.t0_s,
        pinion_teeth: pinion.teeth,
        wheel_teeth: wheel.teeth,
        speed: source,
        load_nm: input.load_nm,
    };
    analyse(
        &si,
        &cfg.pipeline,
        &mut IndicatorEnsembles::default(),
        &mut IndicatorEnsembles::default(),
    )
}

/// Mesh harmonics (≤ wanted) whose outermost family sideband stays below 0.45·fs.
fn usable(mesh: f64, spacing: f64, fs: f64, wanted: usize) -> usize {
    (1..=wanted)
        .take_while(|&h| h as f64 * mesh + FAMILY_SIDEBANDS as f64 * spacing < 0.45 * fs)
        .count()
}

/// The sideband family of a gear from the Hann spectrum.
fn gear_family(
    spec: &AmplitudeSpectrum,
    mesh_hz: f64,
    spacing_hz: f64,
    fs: f64,
    wanted: usize,
) -> DiagResult<SidebandReport> {
    let n_h = usable(mesh_hz, spacing_hz, fs, wanted).max(1);
    mesh_sidebands(spec, mesh_hz, spacing_hz, n_h, FAMILY_SIDEBANDS)
}

struct ChannelStage {
    carriers: Vec<f64>,
    gears: Vec<GearChannel>,
    single: Option<(Diagnosis, Traces)>,
}

/// A gear's sideband family from its own shaft's TSA order spectrum (exact bins: orders
/// h·Z ± k), reported in Hz: the TSA keeps only what is synchronous with that shaft, so a line of
/// another shaft cannot pass for this gear's sideband, and speed drift cannot smear it.
///
/// Orders shared with another gear on the same shaft (`others`: their teeth; h·Z a multiple of
/// Z') are left out: such a line belongs to both meshes and is evidence for neither (on the
/// PHM 2009 idler shaft the 96-tooth gear's mesh orders are all harmonics of the 48-tooth
/// pinion's). A gear whose every order is shared keeps them all.
fn tsa_family(
    tsa: &[f64],
    teeth: usize,
    others: &[usize],
    mesh_hz: f64,
    shaft_hz: f64,
    fs: f64,
    wanted: usize,
) -> DiagResult<SidebandReport> {
    let spec = AmplitudeSpectrum::from_tsa(tsa, 1)?;
    let max_order = spec.max_freq();
    let n_h = (1..=wanted)
        .take_while(|&h| {
            let top = (h * teeth + FAMILY_SIDEBANDS) as f64;
            top < max_order && h as f64 * mesh_hz + FAMILY_SIDEBANDS as f64 * shaft_hz < 0.45 * fs
        })
        .count()
        .max(1);
    let mut r = mesh_sidebands(&spec, teeth as f64, 1.0, n_h, FAMILY_SIDEBANDS)?;
    let unique = |h: &super::sidebands::HarmonicSidebands| {
        others.iter().all(|z| (h.harmonic * teeth) % z != 0)
    };
    if r.harmonics.iter().any(unique) {
        r.harmonics.retain(unique);
    }
    r.mesh_freq = mesh_hz;
    r.shaft_freq = shaft_hz;
    Ok(r)
}

/// Whether every mesh order of gear `g` (h·Z, h = 1..=3) is shared with another gear on its
/// shaft, so that its sideband family is evidence for that gear as much as for `g`.
pub fn family_is_shared(spec: &DrivetrainSpec, g: &GearSpec) -> bool {
    let others = same_shaft_teeth(spec, g);
    !others.is_empty() && (1..=3).all(|h| others.iter().any(|z| (h * g.teeth) % z == 0))
}

/// Teeth of the other gears on `g`'s shaft.
fn same_shaft_teeth(spec: &DrivetrainSpec, g: &GearSpec) -> Vec<usize> {
    spec.gears()
        .filter(|(_, o)| o.shaft.is_some() && o.shaft == g.shaft && o.name != g.name)
        .map(|(_, o)| o.teeth)
        .collect()
}

fn stage_on_channel(
    input: &DrivetrainInput,
    ch: &SignalChannel<&[f64]>,
    spec_hann: &AmplitudeSpectrum,
    spec_all: &DrivetrainSpec,
    stage: &StageSpec,
    speed: &ResolvedSpeed,
    cfg: &DrivetrainConfig,
) -> DiagResult<ChannelStage> {
    let f = speed.reference_hz;
    let mesh = stage.mesh_ratio * f;
    let wanted = cfg.pipeline.sideband_harmonics;
    let single = match stage.kind {
        StageKind::Parallel => Some(parallel_stage(input, ch.samples, stage, speed, cfg)?),
        StageKind::Planetary => None,
    };
    let mut gears = Vec::new();
    for (k, g) in stage.gears.iter().enumerate() {
        let (family, indicators) = match (&single, k) {
            (Some((d, t)), 0 | 1) => {
                let tsa = if k == 0 { &t.tsa_pinion } else { &t.tsa_wheel };
                let ind = if k == 0 {
                    d.indicators
                } else {
                    d.indicators_wheel
                };
                let others = same_shaft_teeth(spec_all, g);
                let fam = tsa_family(
                    tsa,
                    g.teeth,
                    &others,
                    mesh,
                    g.shaft_ratio * f,
                    input.signals.fs_hz,
                    wanted,
                )?;
                (fam, Some(ind))
            }
            _ => (
                gear_family(
                    spec_hann,
                    mesh,
                    g.fault_ratio * f,
                    input.signals.fs_hz,
                    wanted,
                )?,
                None,
            ),
        };
        gears.push(GearChannel {
            column: ch.name.clone(),
            indicators,
            sideband_rms: family_rms(&family),
            sidebands: family,
        });
    }
    let carriers = match &single {
        Some((_, t)) => {
            let sp = AmplitudeSpectrum::from_tsa(&t.tsa_pinion, 1)?;
            let z = stage.gears[0].teeth;
            (1..=wanted)
                .take_while(|h| {
                    ((h * z) as f64) < sp.max_freq()
                        && *h as f64 * mesh < 0.45 * input.signals.fs_hz
                })
                .map(|h| sp.line_amplitude((h * z) as f64).map_err(DiagError::from))
                .collect::<DiagResult<Vec<f64>>>()?
        }
        None => gears[0]
            .sidebands
            .harmonics
            .iter()
            .map(|h| h.carrier)
            .collect(),
    };
    Ok(ChannelStage {
        carriers,
        gears,
        single,
    })
}

fn bearing_levels(env: &EnvelopeSpectrum, b: &BearingSpec, f_ref: f64) -> BearingLevels {
    let fs = b.shaft_ratio * f_ref;
    let at = |m: f64| env.level_near(m * fs, BEARING_TOLERANCE);
    BearingLevels {
        ftf: at(b.ftf),
        bpfo: at(b.bpfo),
        bpfi: at(b.bpfi),
        bsf: at(b.bsf),
    }
}

/// Analyses a record whose speed is resolved: stages, bearings, envelope, features.
pub fn analyse_drivetrain(
    input: &DrivetrainInput,
    spec: &DrivetrainSpec,
    speed: ResolvedSpeed,
    cfg: &DrivetrainConfig,
) -> DiagResult<DrivetrainAnalysis> {
    check_channels(input)?;
    spec.check()?;
    let f = speed.reference_hz;
    let mut stages: Vec<StageReport> = spec
        .stages
        .iter()
        .map(|s| StageReport {
            name: s.name.clone(),
            kind: s.kind,
            mesh_frequency_hz: s.mesh_ratio * f,
            channels: Vec::new(),
            gears: s
                .gears
                .iter()
                .map(|g| GearReport {
                    name: g.name.clone(),
                    role: g.role,
                    shaft: g.shaft.clone(),
                    teeth: g.teeth,
                    shaft_hz: g.shaft_ratio * f,
                    fault_frequency_hz: g.fault_ratio * f,
                    channels: Vec::new(),
                })
                .collect(),
        })
        .collect();
    let mut bearings: Vec<BearingReport> = spec
        .bearings
        .iter()
        .map(|b| {
            let fs = b.shaft_ratio * f;
            BearingReport {
                name: b.name.clone(),
                shaft: b.shaft.clone(),
                shaft_hz: fs,
                ftf_hz: b.ftf * fs,
                bpfo_hz: b.bpfo * fs,
                bpfi_hz: b.bpfi * fs,
                bsf_hz: b.bsf * fs,
                channels: Vec::new(),
            }
        })
        .collect();
    let mut feats = Features::default();
    let mut envelope = Vec::new();
    let mut envelope_spectra = Vec::new();
    let mut twin: Option<Diagnosis> = None;
    let mut first_spectrum = None;
    let mut stage_traces = vec![None; spec.stages.len()];
    for (ci, ch) in input.signals.channels.iter().enumerate() {
        let mean = ch.samples.iter().sum::<f64>() / ch.samples.len() as f64;
        let centred: Vec<f64> = ch.samples.iter().map(|v| v - mean).collect();
        let hann = AmplitudeSpectrum::from_time_signal(&centred, input.signals.fs_hz, 1)?;
        if ci == 0 {
            first_spectrum = Some(hann.clone());
        }
        for (si, st) in spec.stages.iter().enumerate() {
            let cs = stage_on_channel(input, ch, &hann, spec, st, &speed, cfg)?;
            for (h, c) in cs.carriers.iter().take(2).enumerate() {
                let role = FeatureRole::Stage {
                    stage: si,
                    harmonic: h + 1,
                };
                let quantity = format!("mesh{}", h + 1);
                feats.push(
                    FeatureKey::new(&ch.name, Some(&st.name), &quantity, role),
                    *c,
                )?;
            }
            for (gi, g) in cs.gears.iter().enumerate() {
                let role = FeatureRole::Gear {
                    stage: si,
                    gear: gi,
                };
                let gear = Some(st.gears[gi].name.as_str());
                feats.push(
                    FeatureKey::new(&ch.name, gear, "sidebands", role),
                    g.sideband_rms,
                )?;
            }
            push_ratios(&mut feats, &ch.name, st, &cs.carriers, &cs.gears, si)?;
            stages[si].channels.push(StageChannel {
                column: ch.name.clone(),
                mesh_harmonics: cs.carriers,
            });
            for (gi, g) in cs.gears.into_iter().enumerate() {
                stages[si].gears[gi].channels.push(g);
            }
            if ci == 0 {
                stage_traces[si] = cs.single.as_ref().map(|(_, t)| t.clone());
                if Some(si) == spec.twin_stage {
                    twin = cs.single.map(|(d, _)| d);
                }
            }
        }
        let band = strongest_band(
            &centred,
            input.signals.fs_hz,
            cfg.envelope_band_share * input.signals.fs_hz,
        )?;
        let env = envelope_spectrum(&centred, input.signals.fs_hz, band)?;
        for (bi, b) in spec.bearings.iter().enumerate() {
            let levels = bearing_levels(&env, b, f);
            for (what, v) in [
                ("ftf", levels.ftf),
                ("bpfo", levels.bpfo),
                ("bpfi", levels.bpfi),
                ("bsf", levels.bsf),
            ] {
                let role = FeatureRole::Bearing { bearing: bi };
                feats.push(FeatureKey::new(&ch.name, Some(&b.name), what, role), v)?;
            }
            bearings[bi].channels.push(BearingChannel {
                column: ch.name.clone(),
                levels,
            });
        }
        let rms = (centred.iter().map(|v| v * v).sum::<f64>() / centred.len() as f64).sqrt();
        feats.push(
            FeatureKey::new(&ch.name, None, "rms", FeatureRole::Signal),
            rms,
        )?;
        envelope.push(EnvelopeReport {
            column: ch.name.clone(),
            band_hz: band,
        });
        envelope_spectra.push(env);
    }
    let spectrum = first_spectrum.ok_or(DiagError::Empty { what: "channels" })?;
    let shafts = spec
        .shafts
        .iter()
        .map(|s| ShaftReport {
            name: s.name.clone(),
            speed_hz: s.ratio * f,
        })
        .collect();
    Ok(DrivetrainAnalysis {
        speed,
        shafts,
        stages,
        bearings,
        envelope,
        feature_keys: feats.keys,
        features: feats.values,
        twin_stage: twin,
        spectrum,
        envelope_spectra,
        stage_traces,
    })
}

/// Resolves the speed and analyses the record.
pub fn diagnose_drivetrain(
    input: &DrivetrainInput,
    spec: &DrivetrainSpec,
    cfg: &DrivetrainConfig,
) -> DiagResult<DrivetrainAnalysis> {
    let speed = resolve_reference_speed(input, spec, cfg, cfg.check_tach)?;
    analyse_drivetrain(input, spec, speed, cfg)
}

/// The feature vector of one window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DrivetrainWindow {
    /// Which record (run) it came from (index in the caller's list).
    pub run: usize,
    /// Start (s).
    pub start_s: f64,
    /// Reference shaft speed of the window (Hz).
    pub reference_hz: f64,
    /// Load label of the record.
    pub load_nm: Option<f64>,
    /// Feature values (keys: [`DrivetrainAnalysis::feature_keys`]).
    pub values: Vec<f64>,
}

/// Cuts the record into `count` windows of equal length (or windows of `length` samples) and
/// analyses each on its own, in parallel; a tacholess window searches ±`window_search` around the record's
/// speed. Returns the windows and the keys of their features.
pub fn drivetrain_windows(
    input: &DrivetrainInput,
    spec: &DrivetrainSpec,
    cfg: &DrivetrainConfig,
    run: usize,
    window: super::pipeline::Windowing,
) -> DiagResult<(Vec<DrivetrainWindow>, Vec<FeatureKey>)> {
    let record = resolve_reference_speed(input, spec, cfg, cfg.check_tach)?;
    drivetrain_windows_at(input, spec, cfg, run, window, &record)
}

/// [`drivetrain_windows`] at a record speed already resolved (by [`diagnose_drivetrain`] of the
/// same record, whose `speed` it is): the record's speed is not established twice.
pub fn drivetrain_windows_at(
    input: &DrivetrainInput,
    spec: &DrivetrainSpec,
    cfg: &DrivetrainConfig,
    run: usize,
    window: super::pipeline::Windowing,
    record: &ResolvedSpeed,
) -> DiagResult<(Vec<DrivetrainWindow>, Vec<FeatureKey>)> {
    let analysed = drivetrain_window_analyses(input, spec, cfg, window, record)?;
    Ok(windows_of_analyses(analysed, run, input.load_nm))
}

/// The feature windows of analysed windows (start time, analysis), with the keys of their
/// features (those of the last).
pub fn windows_of_analyses(
    analysed: Vec<(f64, DrivetrainAnalysis)>,
    run: usize,
    load_nm: Option<f64>,
) -> (Vec<DrivetrainWindow>, Vec<FeatureKey>) {
    let mut out = Vec::new();
    let mut keys = Vec::new();
    for (start_s, a) in analysed {
        out.push(DrivetrainWindow {
            run,
            start_s,
            reference_hz: a.speed.reference_hz,
            load_nm,
            values: a.features,
        });
        keys = a.feature_keys;
    }
    (out, keys)
}

/// Every window of the record analysed on its own, in parallel, at a record speed already
/// resolved: (start time (s), analysis), in time order.
pub fn drivetrain_window_analyses(
    input: &DrivetrainInput,
    spec: &DrivetrainSpec,
    cfg: &DrivetrainConfig,
    window: super::pipeline::Windowing,
    record: &ResolvedSpeed,
) -> DiagResult<Vec<(f64, DrivetrainAnalysis)>> {
    let n = check_channels(input)?;
    let ranges = super::pipeline::windows(n, window)?;
    // The record established the speed; a short window's spectrum resolves too few lines for
    // the coverage test, so a window only refines it within ±window_search.
    let wcfg = DrivetrainConfig {
        speed: DrivetrainSpeedConfig {
            min_coverage: 0.0,
            ..cfg.speed
        },
        ..*cfg
    };
    let analysed = ranges
        .into_par_iter()
        .map(|r| {
            let speed = match &input.speed {
                ReferenceSpeed::Estimate | ReferenceSpeed::EstimateInRange(..) => {
                    let f = record.reference_hz;
                    let s = cfg.window_search;
                    ReferenceSpeed::EstimateInRange(f * (1.0 - s), f * (1.0 + s))
                }
                other => other.clone(),
            };
            let wi = DrivetrainInput {
                signals: input.signals.slice(r),
                speed,
                ..input.clone()
            };
            let ws = resolve_reference_speed(&wi, spec, &wcfg, false)?;
            Ok((wi.signals.t0_s, analyse_drivetrain(&wi, spec, ws, &wcfg)?))
        })
        .collect::<DiagResult<Vec<_>>>()?;
    Ok(analysed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::{SignalError, Signals};
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    use std::f64::consts::PI;

    const FS: f64 = 20_000.0;
    const F_IN: f64 = 29.9;

    fn spec() -> DrivetrainSpec {
        let toml = r#"
            [[shafts]]
            name = "input"
            [[shafts]]
            name = "idler"
            [[shafts]]
            name = "output"
            [[stages]]
            name = "stage 1"
            pinion = { name = "input pinion 32T", shaft = "input", teeth = 32 }
            wheel = { name = "idler gear 96T", shaft = "idler", teeth = 96 }
            [[stages]]
            name = "stage 2"
            pinion = { name = "idler pinion 48T", shaft = "idler", teeth = 48 }
            wheel = { name = "output gear 80T", shaft = "output", teeth = 80 }
            [[bearings]]
            name = "input bearing"
            shaft = "input"
            balls = 8
            ball_diameter_m = 0.0079375
            pitch_diameter_m = 0.0335026
            [tach]
            shaft = "input"
            pulses_per_rev = 10
        "#;
        DrivetrainSpec::from_drivetrain(&Drivetrain::from_toml_str(toml).unwrap())
    }

    /// Both meshes (harmonics 1..3) and a sideband family ±1..3 × f_in of amplitude `a` around
    /// every stage-1 harmonic (a damaged input pinion), 1 % noise; tach pulses 10 per rev.
    fn signal(a: f64, secs: f64) -> (Vec<f64>, Vec<f64>) {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let g = Normal::new(0.0, 0.01).unwrap();
        let (m1, m2) = (32.0 * F_IN, 16.0 * F_IN);
        let x = (0..(secs * FS) as usize)
            .map(|i| {
                let t = i as f64 / FS;
                let c = |f: f64, amp: f64| amp * (2.0 * PI * f * t + 0.3 * f).cos();
                let mut v = 0.0;
                for h in 1..=3 {
                    let hf = h as f64;
                    v += c(hf * m1, 1.0 / hf) + c(hf * m2, 0.5 / hf);
                    for k in 1..=3 {
                        let kf = k as f64 * F_IN;
                        v += c(hf * m1 - kf, a) + c(hf * m1 + kf, a);
                    }
                }
                v + g.sample(&mut rng)
            })
            .collect();
        let pulses = (0..(secs * F_IN * 10.0) as usize)
            .map(|k| k as f64 / (10.0 * F_IN))
            .collect();
        (x, pulses)
    }

    fn input<'a>(x: &'a [f64], pulses: &[f64]) -> DrivetrainInput<'a> {
        DrivetrainInput {
            signals: Signals {
                fs_hz: FS,
                t0_s: 0.0,
                channels: vec![SignalChannel {
                    name: "acc".into(),
                    samples: x,
                }],
            },
            speed: ReferenceSpeed::Tach {
                pulses_s: pulses.to_vec(),
                pulses_per_rev: 10,
            },
            load_nm: None,
        }
    }

    /// The damaged pinion's own family reads its sideband amplitude exactly (TSA order bins:
    /// √(2 sides × 3 sidebands × 3 harmonics) · a); the idler gear's family (ratio 3) reads only
    /// the pinion's first sidebands, which fall on its own third ones (h·96 ± 3 idler orders =
    /// h·32 ± 1 input orders: √(2 × 3) · a, the limit of attribution at an integer ratio); the
    /// stage-2 gears read nothing; the shafts' speeds follow the kinematics from a 10-pulse tach.
    #[test]
    fn a_gear_family_is_read_from_its_own_shaft() {
        let (x, p) = signal(0.05, 4.0);
        let a = diagnose_drivetrain(&input(&x, &p), &spec(), &DrivetrainConfig::default()).unwrap();
        assert!((a.shafts[1].speed_hz - F_IN / 3.0).abs() < 1e-6);
        assert!((a.shafts[2].speed_hz - F_IN / 5.0).abs() < 1e-6);
        let fam = |s: usize, g: usize| a.stages[s].gears[g].channels[0].sideband_rms;
        let want = 0.05 * (18.0f64).sqrt();
        assert!(
            (fam(0, 0) - want).abs() < 0.02 * want,
            "{} vs {want}",
            fam(0, 0)
        );
        let idler = 0.05 * 6f64.sqrt();
        assert!(
            (fam(0, 1) - idler).abs() < 0.02 * idler,
            "{} vs {idler}",
            fam(0, 1)
        );
        for (s, g) in [(1, 0), (1, 1)] {
            assert!(fam(s, g) < 0.1 * want, "stage {s} gear {g}: {}", fam(s, g));
        }
        // Mesh carriers from the pinion TSA: the first is stage 2's second harmonic too, in
        // phase (0.5/2 + 1); the second is stage 1's own.
        let c = &a.stages[0].channels[0].mesh_harmonics;
        assert!(
            (c[0] - 1.25).abs() < 0.01 && (c[1] - 0.5).abs() < 0.01,
            "{c:?}"
        );
        let names: Vec<String> = a.feature_keys.iter().map(FeatureKey::name).collect();
        assert!(names.iter().any(|n| n == "acc/input pinion 32T/sidebands"));
        assert!(names.iter().any(|n| n == "acc/input bearing/bpfo"));
        assert!(names.iter().any(|n| n == "acc/rms"));
        let bpfo = a
            .feature_keys
            .iter()
            .find(|k| k.quantity == "bpfo")
            .unwrap();
        assert_eq!(
            (bpfo.channel.as_str(), bpfo.component.as_deref()),
            ("acc", Some("input bearing"))
        );
        assert_eq!(a.features.len(), a.feature_keys.len());
    }

    /// The 96-tooth idler gear shares every mesh order with the 48-tooth pinion on its shaft;
    /// the pinion keeps only its odd harmonics (48, 144), which are its own.
    #[test]
    fn shared_orders_are_left_out_of_a_family() {
        let s = spec();
        let gear = |n: &str| s.gears().find(|(_, g)| g.name == n).unwrap().1.clone();
        assert!(family_is_shared(&s, &gear("idler gear 96T")));
        assert!(!family_is_shared(&s, &gear("idler pinion 48T")));
        assert!(!family_is_shared(&s, &gear("input pinion 32T")));
        let (x, p) = signal(0.0, 2.0);
        let a = diagnose_drivetrain(&input(&x, &p), &s, &DrivetrainConfig::default()).unwrap();
        let h: Vec<usize> = a.stages[1].gears[0].channels[0]
            .sidebands
            .harmonics
            .iter()
            .map(|h| h.harmonic)
            .collect();
        assert_eq!(h, vec![1, 3]);
    }

    /// Windows: the requested count, each with the full feature vector and the record's run.
    #[test]
    fn windows_carry_every_feature() {
        let (x, p) = signal(0.02, 2.0);
        let (w, keys) = drivetrain_windows(
            &input(&x, &p),
            &spec(),
            &DrivetrainConfig::default(),
            3,
            super::super::pipeline::Windowing::Count(4),
        )
        .unwrap();
        assert_eq!(w.len(), 4);
        assert!(w.iter().all(|w| w.run == 3 && w.values.len() == keys.len()));
        // Every key is of the record's one channel, and only the overall level has no component.
        assert!(keys.iter().all(|k| k.channel == "acc"));
        assert!(keys
            .iter()
            .all(|k| k.component.is_none() == (k.role == FeatureRole::Signal)));
        assert!(w.iter().all(|w| (w.reference_hz - F_IN).abs() < 1e-3));
    }

    #[test]
    fn channels_of_different_lengths_are_an_error() {
        let (x, p) = signal(0.0, 1.0);
        let mut i = input(&x, &p);
        i.signals.channels.push(SignalChannel {
            name: "short".into(),
            samples: &x[..100],
        });
        let e = diagnose_drivetrain(&i, &spec(), &DrivetrainConfig::default()).unwrap_err();
        assert!(
            matches!(e, DiagError::Signals(SignalError::Lengths { len: 100, .. })),
            "{e}"
        );
    }
}
