//! The healthy baseline of a drivetrain: per operating bin (reference speed, and load where it
//! is known) the mean and spread of every drivetrain feature ([`super::drivetrain`]), the health
//! indicator of a record, and the gear it points to.
//!
//! Few healthy runs of a few seconds are what users have, so the spread is modelled rather than
//! taken from a covariance that needs thousands of windows:
//! * within a run, windows scatter with the pooled within-run SD s_w;
//! * runs of one machine at one operating point differ by more than their windows do (mounting,
//!   temperature, a slightly different speed): the between-run SD s_b from the run means where
//!   there are ≥ 2 runs, s_b² = max(0, var(run means) − s_w²/n), and in every case at least the
//!   repeatability τ of vibration line levels between runs ([`DrivetrainLearnConfig::tau_ln`],
//!   1.5 dB by default) — a baseline from one run cannot know s_b, and without τ it would alarm
//!   on the next healthy run (the PHM 2009 healthy repeats differ by up to 2.7 dB on a mesh line);
//! * a record's value of a feature is the median over its windows, so its own noise is
//!   π/2 · s_w²/m for m windows.
//!
//! z_i = (x_i − μ_i)/σ_i with σ_i² = τ_i² + τ_L² + s_b² + s_w²(π/(2m) + 1/N), where τ_i = τ for
//! a level and √2·τ for a ratio of two levels (the difference of two logs, each repeatable to
//! τ; on PHM 2009 a healthy repeat's stage-2 mesh2:mesh1 moved by 7 dB), and τ_L
//! ([`DrivetrainLearnConfig::tau_load_ln`], 6 dB) applies to the mesh lines and the overall
//! level in a bin learned without load labels, whose load is unseen: those carry the torque
//! (on the SpectraQuest rig the healthy mesh line rises 4.7 dB between 30 % and 40 % load while
//! its ratios — mesh2:mesh1, a gear's sidebands over mesh1 — move by 3 dB); a gear's sideband
//! family and a bearing's lines are a fault's own evidence and keep τ. The alarm limit accounts
//! for how many features are tested: z_lim = Φ⁻¹(1 − α/(2p)) (Bonferroni over p features, α = 1 %
//! per healthy record by default), and HI = max_i |z_i| / z_lim, so HI = 1 is the alarm level
//! whatever the number of channels, stages and bearings. healthy < 1 ≤ alert < 2 ≤ danger.
//!
//! Bins: windows are grouped by load label, then by speed (a new group where the speed exceeds
//! the group's first by > 2 %). A bin covers its speeds widened by δ on both sides, δ sized by
//! what the features do over speed: δ = τ / g, g the 90th percentile over features of
//! |Δμ_i / Δ ln f| between neighbouring bins (with one bin, g = 2: acceleration line levels of a
//! constant displacement grow as f²), clamped to 2–10 %, and never past the geometric midpoint
//! of the next bin. A record no bin covers is `unknown`.
//!
//! The suspect (when the verdict is alert or danger), a gear or a bearing with the fault's kind:
//! * a damaged tooth is a local fault that modulates the mesh once per revolution of its own
//!   gear, so the evidence for a gear is the largest rise z⁺ (positive z, any channel) of its own
//!   sideband family's level (spacing its own shaft's speed, around its own stage's mesh, at the
//!   orders no other gear on its shaft shares; not its ratio to the mesh line, which also rises
//!   where the carrier falls); a gear whose every
//!   order is shared with another gear of its shaft (the PHM 2009 idler's 96-tooth gear against
//!   its 48-tooth pinion) splits that evidence, ½·z⁺ (`fault_kind` `local_tooth`);
//! * a bearing's evidence is the largest rise of its envelope lines (cage, races, ball spin); it
//!   is named where it exceeds every gear's and no gear's evidence reaches the alarm limit (one
//!   shaft's bearing lines fall on harmonics of another's: the PHM idler's inner-race line ×3
//!   is the input shaft's) (`bearing`);
//! * mesh-carrier levels change with load, wear, eccentricity and misalignment as much as with a
//!   damaged tooth, and they tell the stage, not the gear: they decide only when neither rose
//!   (the stage whose carriers, at harmonics no other stage shares, rose most; its gear with the
//!   larger sideband deviation) (`distributed`);
//! * evidence counts from half the alarm limit; an alarm that no rise of that size explains
//!   (a fall, say) names the component of the largest deviation, so an alarm always names one.

use super::chi2::chi2_quantile;
use super::drivetrain::{
    drivetrain_windows_at, family_is_shared, DrivetrainAnalysis, DrivetrainConfig, DrivetrainInput,
    DrivetrainSpec, DrivetrainWindow, FeatureKey, FeatureRole,
};
use super::error::{DiagError, DiagResult};
use super::pipeline::Windowing;
use super::report::Verdict;
use crate::analysis::stats::median;
use serde::{Deserialize, Serialize};

/// Format tag of drivetrain baseline files.
pub const DRIVETRAIN_BASELINE_FORMAT: &str = "geartwin-drivetrain-baseline";
/// Current version of that format (2: each feature's typed [`FeatureKey`], not a name and a
/// role side by side).
pub const DRIVETRAIN_BASELINE_VERSION: u32 = 2;

/// The `format` of the one-stage baselines that geartwin wrote before every record went through
/// the drivetrain front end; refused by [`DrivetrainBaseline::from_json`] with advice.
pub const ONE_STAGE_BASELINE_FORMAT: &str = "geartwin-baseline";

/// Settings of [`DrivetrainBaseline::learn`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DrivetrainLearnConfig {
    /// Run-to-run repeatability of a log level (ln units; 0.173 = 1.5 dB).
    pub tau_ln: f64,
    /// False-alarm probability per healthy record.
    pub alpha: f64,
    /// Relative speed step that starts a new bin.
    pub speed_cluster: f64,
    /// Smallest and largest relative half-width of a bin's speed range.
    pub half_width: (f64, f64),
    /// Growth of log levels with log speed assumed with a single bin.
    pub prior_slope: f64,
    /// Fewest windows a bin may be learned from.
    pub min_windows: usize,
    /// Spread of a mesh line's level and the overall level (ln units; 0.69 = 6 dB) allowed for
    /// the operating load where the bin was learned without load labels: the load then varies
    /// unseen between runs and records, and these levels follow it (the dynamic mesh force
    /// grows with the transmitted torque, a factor of 2 between quarter and half load).
    /// Sideband families and bearing lines (a fault's own evidence) and ratios do not get it.
    #[serde(default = "default_tau_load_ln")]
    pub tau_load_ln: f64,
}

fn default_tau_load_ln() -> f64 {
    6.0 / 20.0 * std::f64::consts::LN_10
}

impl Default for DrivetrainLearnConfig {
    /// τ = 1.5 dB, α = 1 %, 2 % speed steps, half-widths 2–10 %, prior slope 2, ≥ 4 windows,
    /// 6 dB for an unseen load.
    fn default() -> Self {
        Self {
            tau_ln: 1.5 / 20.0 * std::f64::consts::LN_10,
            alpha: 0.01,
            speed_cluster: 0.02,
            half_width: (0.02, 0.10),
            prior_slope: 2.0,
            min_windows: 4,
            tau_load_ln: default_tau_load_ln(),
        }
    }
}

/// One operating bin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OperatingBin {
    /// Lowest reference speed covered (Hz).
    pub reference_hz_min: f64,
    /// Highest reference speed covered (Hz).
    pub reference_hz_max: f64,
    /// Median reference speed of its windows (Hz).
    pub reference_hz: f64,
    /// Load it was learned at (none: any).
    pub load_nm: Option<f64>,
    /// Windows learned from.
    pub n_windows: usize,
    /// Runs (records) learned from.
    pub n_runs: usize,
    /// Mean of every feature.
    pub mean: Vec<f64>,
    /// Pooled within-run SD.
    pub within_sd: Vec<f64>,
    /// Between-run SD (0 with one run).
    pub between_sd: Vec<f64>,
}

/// A healthy baseline of one drivetrain (module docs), saved as versioned JSON. Version 1
/// documents (a feature's name and role side by side) are read too, their keys recovered from
/// the names, so a node's retained commissioning survives the upgrade.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "BaselineDocument")]
pub struct DrivetrainBaseline {
    /// [`DRIVETRAIN_BASELINE_FORMAT`].
    pub format: String,
    /// [`DRIVETRAIN_BASELINE_VERSION`].
    pub version: u32,
    /// Sample rate (Hz).
    pub fs_hz: f64,
    /// Window length (s).
    pub window_s: f64,
    /// The kinematics it was learned with.
    pub drivetrain: DrivetrainSpec,
    /// What each feature measures, in the order of the bins' statistics (JSON `features`).
    #[serde(rename = "features")]
    pub feature_keys: Vec<FeatureKey>,
    /// Learning settings.
    pub learn: DrivetrainLearnConfig,
    /// Training records used.
    pub sources: Vec<String>,
    /// Records left out, with the reason.
    #[serde(default)]
    pub skipped: Vec<String>,
    /// The bins, by load then speed.
    pub bins: Vec<OperatingBin>,
}

/// A baseline document as read: version 2's `features`, or version 1's `feature_names` and
/// `feature_roles`.
#[derive(Deserialize)]
struct BaselineDocument {
    format: String,
    version: u32,
    fs_hz: f64,
    window_s: f64,
    drivetrain: DrivetrainSpec,
    #[serde(default)]
    features: Vec<FeatureKey>,
    #[serde(default)]
    feature_names: Vec<String>,
    #[serde(default)]
    feature_roles: Vec<FeatureRole>,
    learn: DrivetrainLearnConfig,
    sources: Vec<String>,
    #[serde(default)]
    skipped: Vec<String>,
    bins: Vec<OperatingBin>,
}

impl TryFrom<BaselineDocument> for DrivetrainBaseline {
    type Error = String;

    fn try_from(d: BaselineDocument) -> Result<Self, String> {
        let (version, features) = if d.version == 1 {
            let keys = keys_of_version_1(&d.feature_names, &d.feature_roles, &d.drivetrain)?;
            (DRIVETRAIN_BASELINE_VERSION, keys)
        } else {
            (d.version, d.features)
        };
        check_bins_hold(&d.bins, features.len())?;
        Ok(Self {
            format: d.format,
            version,
            fs_hz: d.fs_hz,
            window_s: d.window_s,
            drivetrain: d.drivetrain,
            feature_keys: features,
            learn: d.learn,
            sources: d.sources,
            skipped: d.skipped,
            bins: d.bins,
        })
    }
}

/// Where two feature lists part: their lengths, and the first position whose keys differ, with
/// both keys (name and role), for messages.
pub(crate) fn key_mismatch(learned: &[FeatureKey], given: &[FeatureKey]) -> String {
    let first = learned.iter().zip(given).position(|(a, b)| a != b);
    let at = first.map_or(String::new(), |i| {
        format!(
            "; feature {i} is `{}` ({:?}) in the baseline, `{}` ({:?}) here",
            learned[i], learned[i].role, given[i], given[i].role
        )
    });
    format!(
        "{} features learned, {} given{at}",
        learned.len(),
        given.len()
    )
}

/// A document's features and every bin's statistics agree in number (and there are features).
fn check_bins_hold(bins: &[OperatingBin], p: usize) -> Result<(), String> {
    if p == 0 {
        return Err("the document holds no features".into());
    }
    for (i, b) in bins.iter().enumerate() {
        let lens = [b.mean.len(), b.within_sd.len(), b.between_sd.len()];
        if lens.iter().any(|&n| n != p) {
            return Err(format!(
                "bin {i} holds {lens:?} statistics (mean, within_sd, between_sd) for {p} features"
            ));
        }
    }
    Ok(())
}

/// The keys of a version-1 document, whose names were `channel/component/quantity` and
/// `channel/rms` for the overall level: the component is the one the role names in the
/// document's drivetrain, the quantity follows it, and the channel is what precedes it (a
/// channel or component may itself hold a `/`).
fn keys_of_version_1(
    names: &[String],
    roles: &[FeatureRole],
    drivetrain: &DrivetrainSpec,
) -> Result<Vec<FeatureKey>, String> {
    if names.len() != roles.len() {
        return Err(format!(
            "version 1: {} feature names but {} roles",
            names.len(),
            roles.len()
        ));
    }
    names
        .iter()
        .zip(roles)
        .map(|(name, role)| {
            let component = component_of(role, drivetrain)
                .ok_or_else(|| format!("version 1: `{name}`: {role:?} is not in the drivetrain"))?;
            let split = match component {
                Some(c) => name.rsplit_once(&format!("/{c}/")),
                None => name.rsplit_once('/'),
            };
            let bad = || {
                let c = component.unwrap_or("");
                format!("version 1: feature name `{name}` is not channel/{c}/quantity")
            };
            let (channel, quantity) = split
                .filter(|(ch, q)| !ch.is_empty() && !q.is_empty())
                .ok_or_else(bad)?;
            Ok(FeatureKey::new(channel, component, quantity, *role))
        })
        .collect()
}

/// The name of the stage, gear or bearing a role describes (`Some(None)` for the overall level;
/// `None` where the drivetrain has no such part).
fn component_of<'a>(role: &FeatureRole, d: &'a DrivetrainSpec) -> Option<Option<&'a str>> {
    let stage = |s: usize| d.stages.get(s);
    let name = match *role {
        FeatureRole::Stage { stage: s, .. } | FeatureRole::StageRatio { stage: s } => {
            &stage(s)?.name
        }
        FeatureRole::Gear { stage: s, gear } | FeatureRole::GearRatio { stage: s, gear } => {
            &stage(s)?.gears.get(gear)?.name
        }
        FeatureRole::Bearing { bearing } => &d.bearings.get(bearing)?.name,
        FeatureRole::Signal => return Some(None),
    };
    Some(Some(name.as_str()))
}

/// A feature's deviation from the baseline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct FeatureDeviation {
    /// Feature name.
    pub feature: String,
    /// Change of the level against the baseline mean (dB).
    pub change_db: f64,
    /// Standardised deviation z.
    pub z: f64,
}

/// What kind of fault the evidence suggests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// A local tooth fault (crack, chip, broken tooth): the gear's own sideband family rose,
    /// the mesh modulated once per revolution of that gear.
    LocalTooth,
    /// A distributed fault (eccentricity, wear, misalignment): the stage's mesh harmonics changed
    /// with no sideband family of its own gear rising.
    Distributed,
    /// A rolling-element bearing: its envelope lines (cage, outer race, inner race, ball spin)
    /// rose above every gear's evidence.
    Bearing,
}

/// The component the evidence points to: a gear (with its stage) or a bearing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct Suspect {
    /// The gear, as the drivetrain file names it (null when a bearing is the suspect).
    pub gear: Option<String>,
    /// The bearing, as the drivetrain file names it (null when a gear is the suspect). Bearings of
    /// one type on one shaft have the same fault frequencies and cannot be told apart; the first
    /// in the file is named, the others are in `alike`.
    #[serde(default)]
    pub bearing: Option<String>,
    /// Bearings indistinguishable from `bearing` (same shaft and fault frequencies).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub alike: Vec<String>,
    /// Its shaft.
    pub shaft: Option<String>,
    /// The gear's stage (null for a bearing).
    pub stage: Option<String>,
    /// The kind of fault the evidence suggests.
    #[serde(default = "local_tooth")]
    pub fault_kind: FaultKind,
    /// The features that point to it, largest |z| first.
    pub evidence: Vec<FeatureDeviation>,
}

fn local_tooth() -> FaultKind {
    FaultKind::LocalTooth
}

/// The assessment of a record against a drivetrain baseline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DrivetrainHealth {
    /// healthy / alert / danger / unknown.
    pub verdict: Verdict,
    /// max |z| / z_lim (absent when unknown).
    pub health_indicator: Option<f64>,
    /// Why.
    pub reason: String,
    /// The alarm limit on |z|.
    pub z_limit: f64,
    /// Speed range (Hz) of the bin used.
    pub bin_reference_hz: Option<(f64, f64)>,
    /// Windows of the record judged.
    pub windows: usize,
    /// The largest deviations, largest |z| first (at most 12).
    pub deviations: Vec<FeatureDeviation>,
    /// The suspect component (none when healthy or unknown).
    pub suspect: Option<Suspect>,
    /// Every gear and bearing with its own health indicator (empty when unknown).
    #[serde(default)]
    pub components: Vec<ComponentHealth>,
}

/// One component's health in a record: what the per-component alarms evaluate.
///
/// A gear's own HI is the largest rise of its own sideband family over z_lim, a bearing's the
/// largest rise of its envelope lines; the suspect carries the record's HI (the record's alarm
/// is its alarm). So no component of a healthy record reaches 1, and an alarmed record's
/// suspect always does. Where a gear's own evidence reaches the alarm limit, every bearing but
/// the suspect is `masked`: a damaged tooth's impacts excite the envelope band, so all bearing
/// lines rise with them (PHM 2009 helical 5, a broken idler pinion: all six bearings' lines
/// rose by more than twice the limit), and their rise is no evidence of their own.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComponentHealth {
    /// The name in the gearbox file.
    pub name: String,
    /// `gear` or `bearing`.
    pub kind: ComponentKind,
    /// Its health indicator (alert at 1).
    pub health_indicator: f64,
    /// Its evidence is explained by a gear's fault (a bearing while a gear's own evidence
    /// reaches the alarm limit): reported, not alarmed.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub masked: bool,
}

/// A component's kind, as [`ComponentHealth`] states it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(rename_all = "lowercase")]
pub enum ComponentKind {
    /// A gear.
    Gear,
    /// A bearing.
    Bearing,
}

fn sd(v: &[f64], mean: f64) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

fn group_by(
    mut wins: Vec<&DrivetrainWindow>,
    key: impl Fn(&DrivetrainWindow) -> f64,
    same: impl Fn(f64, f64) -> bool,
) -> Vec<Vec<&DrivetrainWindow>> {
    wins.sort_by(|a, b| key(a).total_cmp(&key(b)));
    let mut out: Vec<Vec<&DrivetrainWindow>> = Vec::new();
    for w in wins {
        match out.last_mut() {
            Some(g) if same(key(g[0]), key(w)) => g.push(w),
            _ => out.push(vec![w]),
        }
    }
    out
}

/// Loads within 10 % (at least 1 unit) are one load bin; unlabelled windows form their own.
pub(crate) fn same_load(a: Option<f64>, b: Option<f64>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(x), Some(y)) => (x - y).abs() <= 0.1 * x.abs().max(1.0),
        _ => false,
    }
}

fn learn_bin(group: &[&DrivetrainWindow], p: usize) -> OperatingBin {
    let mut runs: Vec<usize> = group.iter().map(|w| w.run).collect();
    runs.sort_unstable();
    runs.dedup();
    let (mut mean, mut within, mut between) = (vec![0.0; p], vec![0.0; p], vec![0.0; p]);
    for i in 0..p {
        let per_run: Vec<Vec<f64>> = runs
            .iter()
            .map(|r| {
                group
                    .iter()
                    .filter(|w| w.run == *r)
                    .map(|w| w.values[i])
                    .collect()
            })
            .collect();
        let run_means: Vec<f64> = per_run
            .iter()
            .map(|v| v.iter().sum::<f64>() / v.len() as f64)
            .collect();
        let grand = run_means.iter().sum::<f64>() / run_means.len() as f64;
        let (ss, dof) = per_run
            .iter()
            .zip(&run_means)
            .fold((0.0, 0usize), |acc, (v, m)| {
                let s: f64 = v.iter().map(|x| (x - m).powi(2)).sum();
                (acc.0 + s, acc.1 + v.len().saturating_sub(1))
            });
        let sw = if dof > 0 {
            (ss / dof as f64).sqrt()
        } else {
            0.0
        };
        let per = group.len() as f64 / runs.len() as f64;
        let sb2 = sd(&run_means, grand).powi(2) - sw * sw / per;
        mean[i] = grand;
        within[i] = sw;
        between[i] = if runs.len() >= 2 {
            sb2.max(0.0).sqrt()
        } else {
            0.0
        };
    }
    let speeds: Vec<f64> = group.iter().map(|w| w.reference_hz).collect();
    let lo = speeds.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = speeds.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    OperatingBin {
        reference_hz_min: lo,
        reference_hz_max: hi,
        reference_hz: median(&speeds),
        load_nm: group[0].load_nm,
        n_windows: group.len(),
        n_runs: runs.len(),
        mean,
        within_sd: within,
        between_sd: between,
    }
}

/// Some windows (`what` when none), each with the `p` features of the baseline.
fn check_windows(windows: &[DrivetrainWindow], p: usize, what: &'static str) -> DiagResult<()> {
    if windows.is_empty() || p == 0 {
        return Err(DiagError::Empty { what });
    }
    match windows.iter().find(|w| w.values.len() != p) {
        Some(w) => Err(DiagError::LengthMismatch {
            what: "window features",
            expected: p,
            got: w.values.len(),
        }),
        None => Ok(()),
    }
}

/// 90th percentile over features of |Δμ/Δ ln f| between two bins.
fn level_slope(a: &OperatingBin, b: &OperatingBin) -> f64 {
    let dl = (b.reference_hz / a.reference_hz).ln().abs().max(1e-6);
    let mut g: Vec<f64> = a
        .mean
        .iter()
        .zip(&b.mean)
        .map(|(x, y)| (y - x).abs() / dl)
        .collect();
    g.sort_by(f64::total_cmp);
    g[((g.len() as f64 * 0.9) as usize).min(g.len() - 1)]
}

/// Widens the bins of one load group (sorted by speed) as the module docs say.
fn size_bins(bins: &mut [OperatingBin], cfg: &DrivetrainLearnConfig) {
    let n = bins.len();
    let slopes: Vec<f64> = (0..n)
        .map(|k| {
            let near: Vec<f64> = [k.checked_sub(1), (k + 1 < n).then_some(k + 1)]
                .into_iter()
                .flatten()
                .map(|j| level_slope(&bins[k], &bins[j]))
                .collect();
            near.into_iter().fold(f64::NAN, f64::max)
        })
        .collect();
    let (lo_w, hi_w) = cfg.half_width;
    let raw: Vec<(f64, f64)> = bins
        .iter()
        .zip(&slopes)
        .map(|(b, g)| {
            let g = if g.is_finite() { *g } else { cfg.prior_slope };
            let d = (cfg.tau_ln / g.max(1e-9)).clamp(lo_w, hi_w);
            (
                b.reference_hz_min * (1.0 - d),
                b.reference_hz_max * (1.0 + d),
            )
        })
        .collect();
    for k in 0..n {
        let (mut lo, mut hi) = raw[k];
        if k > 0 {
            lo = lo.max((bins[k - 1].reference_hz_max * bins[k].reference_hz_min).sqrt());
        }
        if k + 1 < n {
            hi = hi.min((bins[k].reference_hz_max * bins[k + 1].reference_hz_min).sqrt());
        }
        bins[k].reference_hz_min = lo;
        bins[k].reference_hz_max = hi;
    }
}

impl DrivetrainBaseline {
    /// Learns the bins from healthy windows (module docs).
    #[allow(clippy::too_many_arguments)]
    pub fn learn(
        windows: &[DrivetrainWindow],
        features: Vec<FeatureKey>,
        drivetrain: DrivetrainSpec,
        fs_hz: f64,
        window_s: f64,
        sources: Vec<String>,
        skipped: Vec<String>,
        cfg: &DrivetrainLearnConfig,
    ) -> DiagResult<Self> {
        let p = features.len();
        check_windows(windows, p, "healthy windows (every record was left out)")?;
        let mut bins = Vec::new();
        let loads = group_by(
            windows.iter().collect(),
            |w| w.load_nm.unwrap_or(f64::NEG_INFINITY),
            |a, b| same_load(a.is_finite().then_some(a), b.is_finite().then_some(b)),
        );
        for group in loads {
            let speeds = group_by(
                group,
                |w| w.reference_hz,
                |first, x| x <= first * (1.0 + cfg.speed_cluster),
            );
            let mut these = Vec::new();
            for g in speeds {
                if g.len() < cfg.min_windows {
                    return Err(DiagError::TooShort {
                        what: "healthy windows in an operating bin (add records or windows)",
                        need: cfg.min_windows,
                        got: g.len(),
                    });
                }
                these.push(learn_bin(&g, p));
            }
            size_bins(&mut these, cfg);
            bins.extend(these);
        }
        Ok(Self {
            format: DRIVETRAIN_BASELINE_FORMAT.into(),
            version: DRIVETRAIN_BASELINE_VERSION,
            fs_hz,
            window_s,
            drivetrain,
            feature_keys: features,
            learn: *cfg,
            sources,
            skipped,
            bins,
        })
    }

    /// A baseline with no bin yet, to be filled by [`Self::arm_bin`] (online commissioning,
    /// [`super::commissioning`]).
    #[allow(clippy::too_many_arguments)]
    pub fn without_bins(
        features: Vec<FeatureKey>,
        drivetrain: DrivetrainSpec,
        fs_hz: f64,
        window_s: f64,
        sources: Vec<String>,
        cfg: &DrivetrainLearnConfig,
    ) -> Self {
        Self {
            format: DRIVETRAIN_BASELINE_FORMAT.into(),
            version: DRIVETRAIN_BASELINE_VERSION,
            fs_hz,
            window_s,
            drivetrain,
            feature_keys: features,
            learn: *cfg,
            sources,
            skipped: Vec::new(),
            bins: Vec::new(),
        }
    }

    /// Learns one more bin from `windows` (all of one operating point; `run` tells the
    /// periods apart) exactly as [`Self::learn`] learns a bin that has no neighbour, then
    /// narrows it so that it does not reach into a bin of the same load already in `others`
    /// or in `self` (those are kept as they are: a bin in use does not move).
    pub fn arm_bin(
        &mut self,
        windows: &[DrivetrainWindow],
        others: &[OperatingBin],
    ) -> DiagResult<&OperatingBin> {
        let p = self.feature_keys.len();
        check_windows(windows, p, "windows of the bin to arm")?;
        let group: Vec<&DrivetrainWindow> = windows.iter().collect();
        let mut bin = [learn_bin(&group, p)];
        size_bins(&mut bin, &self.learn);
        let [mut bin] = bin;
        for other in others.iter().chain(&self.bins) {
            if !same_load(other.load_nm, bin.load_nm) {
                continue;
            }
            if other.reference_hz < bin.reference_hz {
                bin.reference_hz_min = bin.reference_hz_min.max(other.reference_hz_max);
            } else {
                bin.reference_hz_max = bin.reference_hz_max.min(other.reference_hz_min);
            }
        }
        self.bins.push(bin);
        Ok(&self.bins[self.bins.len() - 1])
    }

    /// Reads a baseline file's text, refusing another format or version.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let format = serde_json::from_str::<serde_json::Value>(text)
            .ok()
            .and_then(|v| v.get("format")?.as_str().map(str::to_string));
        if format.as_deref() == Some(ONE_STAGE_BASELINE_FORMAT) {
            return Err(format!(
                "format {ONE_STAGE_BASELINE_FORMAT} is the one-stage baseline of an earlier \
                 geartwin, which no longer reads it; learn it again with `geartwin baseline \
                 learn` and the same options (it writes {DRIVETRAIN_BASELINE_FORMAT})"
            ));
        }
        let b: Self =
            serde_json::from_str(text).map_err(|e| format!("not a drivetrain baseline: {e}"))?;
        if b.format != DRIVETRAIN_BASELINE_FORMAT || b.version != DRIVETRAIN_BASELINE_VERSION {
            return Err(format!(
                "format {} v{}, expected {DRIVETRAIN_BASELINE_FORMAT} v{DRIVETRAIN_BASELINE_VERSION}",
                b.format, b.version
            ));
        }
        Ok(b)
    }

    /// The bins, described for messages.
    pub fn describe_bins(&self) -> String {
        self.bins
            .iter()
            .map(|b| {
                let load = b.load_nm.map_or(String::new(), |l| format!(" at load {l}"));
                format!(
                    "{:.3}–{:.3} Hz{load} ({} runs)",
                    b.reference_hz_min, b.reference_hz_max, b.n_runs
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The bin covering a reference speed and load, if any.
    pub fn bin_for(&self, reference_hz: f64, load: Option<f64>) -> Option<&OperatingBin> {
        self.bins.iter().find(|b| {
            reference_hz >= b.reference_hz_min
                && reference_hz <= b.reference_hz_max
                && (b.load_nm.is_none() || same_load(b.load_nm, load))
        })
    }

    /// Each feature's role, in order.
    fn roles(&self) -> impl Iterator<Item = &FeatureRole> {
        self.feature_keys.iter().map(|k| &k.role)
    }

    /// The alarm limit on |z| for this baseline's number of features.
    pub fn z_limit(&self) -> DiagResult<f64> {
        let p = self.feature_keys.len().max(1) as f64;
        Ok(chi2_quantile(1, 1.0 - self.learn.alpha / p)?.sqrt())
    }

    /// Judges the windows of one record (module docs).
    pub fn assess(
        &self,
        windows: &[DrivetrainWindow],
        features: &[FeatureKey],
    ) -> DiagResult<DrivetrainHealth> {
        let z_limit = self.z_limit()?;
        if features != self.feature_keys.as_slice() {
            return Err(DiagError::InvalidParameter {
                name: "baseline",
                reason: format!(
                    "the record's features differ from the baseline's (channels, drivetrain or \
                     bearings changed?): {}",
                    key_mismatch(&self.feature_keys, features)
                ),
            });
        }
        let speed = median(&windows.iter().map(|w| w.reference_hz).collect::<Vec<_>>());
        let load = windows.first().and_then(|w| w.load_nm);
        let unknown = |reason: String| DrivetrainHealth {
            verdict: Verdict::Unknown,
            health_indicator: None,
            reason,
            z_limit,
            bin_reference_hz: None,
            windows: windows.len(),
            deviations: Vec::new(),
            suspect: None,
            components: Vec::new(),
        };
        let Some(bin) = self.bin_for(speed, load) else {
            let l = load.map_or(" (load not given)".to_string(), |l| format!(" at load {l}"));
            return Ok(unknown(format!(
                "reference speed {speed:.4} Hz{l} is outside every baseline bin: {}",
                self.describe_bins()
            )));
        };
        let m = windows.len().max(1) as f64;
        let tau = self.learn.tau_ln;
        let load_unseen = bin.load_nm.is_none();
        let devs: Vec<FeatureDeviation> = (0..self.feature_keys.len())
            .map(|i| {
                let x = median(&windows.iter().map(|w| w.values[i]).collect::<Vec<_>>());
                let sw = bin.within_sd[i];
                let level = self.feature_keys[i].role.is_level();
                // A ratio is the difference of two log levels, each repeatable to τ.
                let tau_i = if level {
                    tau
                } else {
                    std::f64::consts::SQRT_2 * tau
                };
                let tau_load = if load_unseen && self.feature_keys[i].role.follows_load() {
                    self.learn.tau_load_ln
                } else {
                    0.0
                };
                let var = tau_i * tau_i
                    + tau_load * tau_load
                    + bin.between_sd[i].powi(2)
                    + sw * sw * (std::f64::consts::FRAC_PI_2 / m + 1.0 / bin.n_windows as f64);
                let d = x - bin.mean[i];
                FeatureDeviation {
                    feature: self.feature_keys[i].name(),
                    change_db: d * 20.0 / std::f64::consts::LN_10,
                    z: d / var.sqrt(),
                }
            })
            .collect();
        let hi = devs.iter().map(|d| d.z.abs()).fold(0.0, f64::max) / z_limit;
        let verdict = Verdict::from_hi(hi);
        let suspect = if verdict == Verdict::Healthy {
            None
        } else {
            self.suspect(&devs, 0.5 * z_limit)
        };
        let components = self.component_health(&devs, z_limit, hi, suspect.as_ref());
        let mut sorted = devs.clone();
        sorted.sort_by(|a, b| b.z.abs().total_cmp(&a.z.abs()));
        sorted.truncate(12);
        let top = &sorted[0];
        let load_text = bin
            .load_nm
            .map_or(String::new(), |l| format!(" at load {l}"));
        Ok(DrivetrainHealth {
            verdict,
            health_indicator: Some(hi),
            reason: format!(
                "HI {hi:.2} = max |z| / {z_limit:.2} over {} features, {} window(s), against the \
                 healthy bin {:.3}–{:.3} Hz{load_text} ({} runs, {} windows); largest: {} \
                 ({:+.1} dB, z {:+.1})",
                devs.len(),
                windows.len(),
                bin.reference_hz_min,
                bin.reference_hz_max,
                bin.n_runs,
                bin.n_windows,
                top.feature,
                top.change_db,
                top.z
            ),
            z_limit,
            bin_reference_hz: Some((bin.reference_hz_min, bin.reference_hz_max)),
            windows: windows.len(),
            deviations: sorted,
            suspect,
            components,
        })
    }

    /// Judges a whole record (or a node's window) that `analysis` (its [`super::drivetrain::diagnose_drivetrain`])
    /// describes: cuts it into windows of the baseline's length at the analysis' speed and
    /// assesses them, after checking that the record is of this baseline's drivetrain,
    /// channels and sample rate.
    pub fn assess_record(
        &self,
        input: &DrivetrainInput,
        spec: &DrivetrainSpec,
        cfg: &DrivetrainConfig,
        analysis: &DrivetrainAnalysis,
    ) -> DiagResult<DrivetrainHealth> {
        let w = self.check_record(input, spec, analysis.feature_keys.len())?;
        let (windows, keys) =
            drivetrain_windows_at(input, spec, cfg, 0, Windowing::Length(w), &analysis.speed)?;
        self.assess(&windows, &keys)
    }

    /// Checks that a record is of this baseline (sample rate, length, drivetrain, the number of
    /// features its channels give) and returns the baseline's window length in samples.
    pub fn check_record(
        &self,
        input: &DrivetrainInput,
        spec: &DrivetrainSpec,
        features: usize,
    ) -> DiagResult<usize> {
        let invalid = |reason: String| DiagError::InvalidParameter {
            name: "baseline",
            reason,
        };
        if (self.fs_hz - input.signals.fs_hz).abs() > 1e-6 * self.fs_hz {
            return Err(invalid(format!(
                "the baseline was learned at fs {} Hz, this record is at {} Hz",
                self.fs_hz, input.signals.fs_hz
            )));
        }
        let len = input.signals.len();
        let w = (self.window_s * input.signals.fs_hz).round() as usize;
        if w == 0 || w > len {
            return Err(invalid(format!(
                "record ({:.3} s) shorter than the baseline window ({:.3} s)",
                len as f64 / input.signals.fs_hz,
                self.window_s
            )));
        }
        if self.feature_keys.len() != features || self.drivetrain.stages != spec.stages {
            return Err(invalid(format!(
                "the baseline was learned on another drivetrain or other channels (baseline: {} \
                 features from {}; this record: {} features from channels {}); learn it with \
                 the same gearbox and channels",
                self.feature_keys.len(),
                self.sources.join(", "),
                features,
                input.signals.names().collect::<Vec<_>>().join(", ")
            )));
        }
        Ok(w)
    }

    /// Every gear's and bearing's own health indicator ([`ComponentHealth`]).
    fn component_health(
        &self,
        devs: &[FeatureDeviation],
        z_limit: f64,
        hi: f64,
        suspect: Option<&Suspect>,
    ) -> Vec<ComponentHealth> {
        let rises = |keep: &dyn Fn(&FeatureRole) -> bool| {
            self.roles()
                .zip(devs)
                .filter(|(r, _)| keep(r))
                .map(|(_, d)| d.z.max(0.0))
                .fold(0.0, f64::max)
                / z_limit
        };
        let suspect_name = suspect.and_then(|s| s.gear.as_ref().or(s.bearing.as_ref()));
        let mut out = Vec::new();
        let spec = &self.drivetrain;
        let mut gear_evidence: f64 = 0.0;
        for (s, st) in spec.stages.iter().enumerate() {
            for (g, gear) in st.gears.iter().enumerate() {
                let own = rises(&|r| *r == FeatureRole::Gear { stage: s, gear: g });
                // As the suspect weighs it: a family shared with another gear counts half.
                let share = if family_is_shared(spec, gear) {
                    0.5
                } else {
                    1.0
                };
                gear_evidence = gear_evidence.max(share * own);
                out.push((gear.name.clone(), ComponentKind::Gear, own));
            }
        }
        for (b, bearing) in spec.bearings.iter().enumerate() {
            let own = rises(&|r| *r == FeatureRole::Bearing { bearing: b });
            out.push((bearing.name.clone(), ComponentKind::Bearing, own));
        }
        out.into_iter()
            .map(|(name, kind, own)| {
                let is_suspect = suspect_name == Some(&name);
                ComponentHealth {
                    health_indicator: if is_suspect { own.max(hi) } else { own.min(hi) },
                    masked: !is_suspect && kind == ComponentKind::Bearing && gear_evidence >= 1.0,
                    name,
                    kind,
                }
            })
            .collect()
    }

    /// The suspect component of an alarmed record (module docs): a gear on the rise of its own
    /// sideband family's level, a bearing on the rise of its envelope
    /// lines where that is larger and no gear's evidence reaches the alarm limit, else the stage whose own mesh lines rose most, else the component of the
    /// largest deviation of any sign. An alarm always names a component.
    fn suspect(&self, devs: &[FeatureDeviation], min_evidence: f64) -> Option<Suspect> {
        let spec = &self.drivetrain;
        let rises = |keep: &dyn Fn(&FeatureRole) -> bool| {
            self.roles()
                .zip(devs)
                .filter(|(r, _)| keep(r))
                .map(|(_, d)| d.z.max(0.0))
                .fold(0.0, f64::max)
        };
        let pick = |c: Vec<(Component, f64)>| {
            c.into_iter()
                .filter(|x| x.1 >= min_evidence)
                .max_by(|a, b| a.1.total_cmp(&b.1))
        };
        let mut gears = Vec::new();
        for (s, st) in spec.stages.iter().enumerate() {
            for (g, gear) in st.gears.iter().enumerate() {
                // The family's level, not its ratio to the mesh line: a ratio also rises where
                // the carrier falls (PHM helical 5: stage 1's mesh line −12 dB, the input
                // pinion's ratio +13 dB, its family unchanged).
                let own = rises(&|r| *r == FeatureRole::Gear { stage: s, gear: g });
                let share = if family_is_shared(spec, gear) {
                    0.5
                } else {
                    1.0
                };
                gears.push((Component::Gear(s, g), share * own));
            }
        }
        let bearings: Vec<(Component, f64)> = (0..spec.bearings.len())
            .map(|b| {
                let own = rises(&|r| *r == FeatureRole::Bearing { bearing: b });
                (Component::Bearing(b), own)
            })
            .collect();
        let best_gear = pick(gears);
        let best_bearing = pick(bearings);
        // A gear whose own evidence reaches the alarm limit is named whatever a bearing shows
        // (the envelope lines of one shaft's bearings fall on harmonics of another's, so a
        // bearing's rise is the weaker evidence); below it, the larger evidence decides.
        let chosen = match (best_gear, best_bearing) {
            (Some(g), Some(b)) if b.1 > g.1 && g.1 < 2.0 * min_evidence => {
                Some((b.0, FaultKind::Bearing))
            }
            (Some(g), _) => Some((g.0, FaultKind::LocalTooth)),
            (None, Some(b)) => Some((b.0, FaultKind::Bearing)),
            (None, None) => pick(self.by_carrier(devs)).map(|c| (c.0, FaultKind::Distributed)),
        };
        let (component, kind) = chosen.or_else(|| self.largest_deviation(devs))?;
        Some(self.describe(component, kind, devs))
    }

    /// Candidates when no gear's sidebands and no bearing's lines rose: every gear of the stage
    /// whose own mesh carriers (at harmonics no other stage shares) rose most, ranked by the
    /// gear's sideband deviation.
    fn by_carrier(&self, devs: &[FeatureDeviation]) -> Vec<(Component, f64)> {
        let spec = &self.drivetrain;
        let mut c = Vec::new();
        for (s, st) in spec.stages.iter().enumerate() {
            let carrier = self
                .roles()
                .zip(devs)
                .filter(|(r, _)| match r {
                    FeatureRole::Stage { stage, harmonic } => {
                        *stage == s && unique_mesh_line(spec, s, *harmonic)
                    }
                    _ => false,
                })
                .map(|(_, d)| d.z.max(0.0))
                .fold(0.0, f64::max);
            for g in 0..st.gears.len() {
                let own = self
                    .roles()
                    .zip(devs)
                    .filter(|(r, _)| **r == FeatureRole::Gear { stage: s, gear: g })
                    .map(|(_, d)| d.z)
                    .fold(f64::NEG_INFINITY, f64::max);
                c.push((Component::Gear(s, g), carrier + 1e-3 * own.tanh()));
            }
        }
        c
    }

    /// The component owning the largest |z| of all (rises and falls), for an alarm no rise
    /// explains: a gear by its family or its stage's lines (a stage's line names the gear of
    /// the stage with the larger own deviation), a bearing by its lines.
    fn largest_deviation(&self, devs: &[FeatureDeviation]) -> Option<(Component, FaultKind)> {
        let (role, _) = self
            .roles()
            .zip(devs)
            .filter(|(r, _)| **r != FeatureRole::Signal)
            .max_by(|a, b| a.1.z.abs().total_cmp(&b.1.z.abs()))?;
        let gear_dev = |s: usize, g: usize| {
            self.roles()
                .zip(devs)
                .filter(|(r, _)| own_family(r, s, g))
                .map(|(_, d)| d.z.abs())
                .fold(0.0, f64::max)
        };
        let of_stage = |s: usize| {
            let n = self.drivetrain.stages[s].gears.len();
            let g = (0..n)
                .max_by(|a, b| gear_dev(s, *a).total_cmp(&gear_dev(s, *b)))
                .unwrap_or(0);
            (Component::Gear(s, g), FaultKind::Distributed)
        };
        Some(match *role {
            FeatureRole::Gear { stage, gear } | FeatureRole::GearRatio { stage, gear } => {
                (Component::Gear(stage, gear), FaultKind::LocalTooth)
            }
            FeatureRole::Stage { stage, .. } | FeatureRole::StageRatio { stage } => of_stage(stage),
            FeatureRole::Bearing { bearing } => (Component::Bearing(bearing), FaultKind::Bearing),
            FeatureRole::Signal => return None,
        })
    }

    /// The suspect's report: its names and the features that point to it.
    fn describe(&self, c: Component, fault_kind: FaultKind, devs: &[FeatureDeviation]) -> Suspect {
        let spec = &self.drivetrain;
        let keep = |r: &FeatureRole| match (c, r) {
            (Component::Gear(s, g), _) if own_family(r, s, g) => true,
            (Component::Gear(s, _), FeatureRole::Stage { stage, .. })
            | (Component::Gear(s, _), FeatureRole::StageRatio { stage }) => *stage == s,
            (Component::Bearing(b), FeatureRole::Bearing { bearing }) => *bearing == b,
            _ => false,
        };
        let mut evidence: Vec<FeatureDeviation> = self
            .roles()
            .zip(devs)
            .filter(|(r, _)| keep(r))
            .map(|(_, d)| d.clone())
            .collect();
        evidence.sort_by(|a, b| b.z.abs().total_cmp(&a.z.abs()));
        match c {
            Component::Gear(s, g) => {
                let gear = &spec.stages[s].gears[g];
                Suspect {
                    gear: Some(gear.name.clone()),
                    bearing: None,
                    alike: Vec::new(),
                    shaft: gear.shaft.clone(),
                    stage: Some(spec.stages[s].name.clone()),
                    fault_kind,
                    evidence,
                }
            }
            Component::Bearing(b) => {
                let bearing = &spec.bearings[b];
                let alike = spec
                    .bearings
                    .iter()
                    .enumerate()
                    .filter(|(i, o)| *i != b && same_bearing_lines(o, bearing))
                    .map(|(_, o)| o.name.clone())
                    .collect();
                Suspect {
                    gear: None,
                    bearing: Some(bearing.name.clone()),
                    alike,
                    shaft: Some(bearing.shaft.clone()),
                    stage: None,
                    fault_kind,
                    evidence,
                }
            }
        }
    }
}

/// A gear or a bearing of the drivetrain (indices into its stages' gears or its bearings).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Component {
    /// Stage index, gear index in the stage.
    Gear(usize, usize),
    /// Bearing index.
    Bearing(usize),
}

/// Whether `r` is gear `g` of stage `s`'s own sideband family, as a level or over the mesh line.
fn own_family(r: &FeatureRole, s: usize, g: usize) -> bool {
    matches!(r, FeatureRole::Gear { stage, gear } | FeatureRole::GearRatio { stage, gear }
        if (*stage, *gear) == (s, g))
}

/// Two bearings with the same lines: on one shaft, with the same fault frequencies.
fn same_bearing_lines(
    a: &super::drivetrain::BearingSpec,
    b: &super::drivetrain::BearingSpec,
) -> bool {
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * x.abs().max(1.0);
    a.shaft == b.shaft
        && close(a.ftf, b.ftf)
        && close(a.bpfo, b.bpfo)
        && close(a.bpfi, b.bpfi)
        && close(a.bsf, b.bsf)
}

/// Whether mesh harmonic `h` of stage `s` is a line of that stage alone: not within 0.5 % of a
/// harmonic (1..=6) of another stage's mesh, where it would be evidence for neither.
fn unique_mesh_line(spec: &DrivetrainSpec, s: usize, h: usize) -> bool {
    let f = h as f64 * spec.stages[s].mesh_ratio;
    spec.stages.iter().enumerate().all(|(t, other)| {
        t == s || (1..=6).all(|k| (k as f64 * other.mesh_ratio - f).abs() > 0.005 * f)
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::diagnostics::drivetrain::{BearingSpec, DrivetrainSpec, GearSpec, StageSpec};
    use crate::drivetrain::{GearRole, StageKind};
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    fn gear(name: &str, shaft: &str, teeth: usize, ratio: f64, role: GearRole) -> GearSpec {
        GearSpec {
            name: name.into(),
            role,
            shaft: Some(shaft.into()),
            teeth,
            shaft_ratio: ratio,
            fault_ratio: ratio,
        }
    }

    /// One stage 20/50: features mesh1, pinion sidebands, wheel sidebands (also the
    /// commissioning's tests' drivetrain).
    pub(crate) fn spec() -> DrivetrainSpec {
        DrivetrainSpec {
            reference_shaft: "in".into(),
            shafts: Vec::new(),
            stages: vec![StageSpec {
                name: "s".into(),
                kind: StageKind::Parallel,
                mesh_ratio: 20.0,
                gears: vec![
                    gear("pinion 20T", "in", 20, 1.0, GearRole::Pinion),
                    gear("wheel 50T", "out", 50, 0.4, GearRole::Wheel),
                ],
            }],
            bearings: Vec::new(),
            twin_stage: Some(0),
        }
    }

    /// A bearing on the input shaft (its fault orders those of a small deep-groove bearing).
    fn bearing(name: &str) -> BearingSpec {
        BearingSpec {
            name: name.into(),
            shaft: "in".into(),
            shaft_ratio: 1.0,
            ftf: 0.4,
            bpfo: 3.1,
            bpfi: 4.9,
            bsf: 2.0,
        }
    }

    pub(crate) fn roles() -> Vec<FeatureRole> {
        vec![
            FeatureRole::Stage {
                stage: 0,
                harmonic: 1,
            },
            FeatureRole::Gear { stage: 0, gear: 0 },
            FeatureRole::Gear { stage: 0, gear: 1 },
        ]
    }

    /// A test feature `quantity` on channel `acc` (no component): named `acc/<quantity>`.
    fn key(quantity: &str, role: FeatureRole) -> FeatureKey {
        FeatureKey::new("acc", None, quantity, role)
    }

    /// The features of [`spec`]: its mesh line and both gears' families.
    pub(crate) fn keys() -> Vec<FeatureKey> {
        with_roles(&["mesh1", "pinion", "wheel"], roles())
    }

    fn with_roles(quantities: &[&str], roles: Vec<FeatureRole>) -> Vec<FeatureKey> {
        quantities
            .iter()
            .zip(roles)
            .map(|(q, r)| key(q, r))
            .collect()
    }

    /// `n` windows of run `run` at `hz`: level `offset` + N(0, 0.05) on each feature.
    fn run(run: usize, hz: f64, offset: [f64; 3], n: usize, seed: u64) -> Vec<DrivetrainWindow> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let g = Normal::new(0.0, 0.05).unwrap();
        (0..n)
            .map(|k| DrivetrainWindow {
                run,
                start_s: k as f64,
                reference_hz: hz,
                load_nm: None,
                values: offset.iter().map(|o| o + g.sample(&mut rng)).collect(),
            })
            .collect()
    }

    /// The windows labelled with one load (100 N·m), so that no unseen-load spread applies.
    fn at_load(mut w: Vec<DrivetrainWindow>) -> Vec<DrivetrainWindow> {
        w.iter_mut().for_each(|x| x.load_nm = Some(100.0));
        w
    }

    fn learn(w: &[DrivetrainWindow]) -> DrivetrainBaseline {
        DrivetrainBaseline::learn(
            w,
            keys(),
            spec(),
            1000.0,
            1.0,
            Vec::new(),
            Vec::new(),
            &DrivetrainLearnConfig::default(),
        )
        .unwrap()
    }

    /// A second run 1 dB off (within the repeatability τ) is healthy; one whose pinion family
    /// rose 12 dB is an alarm with the pinion named and its evidence first.
    #[test]
    fn a_healthy_repeat_passes_and_a_rise_names_its_gear() {
        let b = learn(&at_load(run(0, 30.0, [0.0; 3], 8, 1)));
        let db = |d: f64| d / 20.0 * std::f64::consts::LN_10;
        let repeat = at_load(run(1, 30.1, [db(1.0), db(-1.0), db(1.0)], 8, 2));
        let h = b.assess(&repeat, &keys()).unwrap();
        assert_eq!(h.verdict, Verdict::Healthy, "{}", h.reason);
        assert!(h.suspect.is_none());
        let damaged = at_load(run(2, 30.0, [db(2.0), db(12.0), db(1.0)], 8, 3));
        let h = b.assess(&damaged, &keys()).unwrap();
        assert!(
            matches!(h.verdict, Verdict::Alert | Verdict::Danger),
            "{}",
            h.reason
        );
        let s = h.suspect.unwrap();
        assert_eq!(s.gear.as_deref(), Some("pinion 20T"));
        assert_eq!(s.fault_kind, FaultKind::LocalTooth);
        assert!(s.bearing.is_none());
        assert_eq!(s.evidence[0].feature, "acc/pinion");
        assert!(
            (s.evidence[0].change_db - 12.0).abs() < 1.0,
            "{:?}",
            s.evidence
        );
    }

    /// z uses τ, the between-run and the within-run spread: with σ_w = 0.05, one window per
    /// record and 8 baseline windows, σ² = τ² + σ_w²(π/2 + 1/8) (σ_b = 0 with one run).
    #[test]
    fn z_follows_the_documented_spread() {
        let w = at_load(run(0, 30.0, [0.0; 3], 8, 4));
        let b = learn(&w);
        let sw = b.bins[0].within_sd[1];
        let test = vec![DrivetrainWindow {
            values: vec![0.0, b.bins[0].mean[1] + 1.0, 0.0],
            ..w[0].clone()
        }];
        let h = b.assess(&test, &keys()).unwrap();
        let tau = b.learn.tau_ln;
        let want = 1.0 / (tau * tau + sw * sw * (std::f64::consts::FRAC_PI_2 + 0.125)).sqrt();
        let got = h
            .deviations
            .iter()
            .find(|d| d.feature == "acc/pinion")
            .unwrap()
            .z;
        assert!((got - want).abs() < 1e-9 * want, "{got} vs {want}");
        // Bonferroni over 3 features at α = 1 %: z_lim = Φ⁻¹(1 − 0.01/6) = 2.935.
        assert!((h.z_limit - 2.935).abs() < 2e-3, "{}", h.z_limit);
    }

    /// The suspect's kind: a bearing whose envelope line rose above every gear's evidence is
    /// named (with the bearing of the same type on its shaft as `alike`); a mesh line that rose
    /// with no family rising is a distributed fault of its stage; an alarm on a fall alone still
    /// names the component it belongs to.
    #[test]
    fn the_suspect_may_be_a_bearing_or_a_distributed_fault() {
        let mut spec = spec();
        spec.bearings = vec![bearing("in, drive end"), bearing("in, free end")];
        let mut roles = roles();
        roles.push(FeatureRole::Bearing { bearing: 0 });
        roles.push(FeatureRole::Bearing { bearing: 1 });
        let keys = with_roles(&["mesh1", "pinion", "wheel", "b0/bpfo", "b1/bpfo"], roles);
        let windows = |offset: [f64; 5], seed: u64| {
            let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
            let g = Normal::new(0.0, 0.05).unwrap();
            (0..8)
                .map(|k| DrivetrainWindow {
                    run: seed as usize,
                    start_s: k as f64,
                    reference_hz: 30.0,
                    load_nm: Some(100.0),
                    values: offset.iter().map(|o| o + g.sample(&mut rng)).collect(),
                })
                .collect::<Vec<_>>()
        };
        let b = DrivetrainBaseline::learn(
            &windows([0.0; 5], 1),
            keys.clone(),
            spec,
            1000.0,
            1.0,
            Vec::new(),
            Vec::new(),
            &DrivetrainLearnConfig::default(),
        )
        .unwrap();
        let db = |d: f64| d / 20.0 * std::f64::consts::LN_10;
        let suspect = |offset: [f64; 5]| {
            let h = b.assess(&windows(offset, 2), &keys).unwrap();
            assert!(
                matches!(h.verdict, Verdict::Alert | Verdict::Danger),
                "{}",
                h.reason
            );
            h.suspect.expect("an alarm names a component")
        };
        let s = suspect([0.0, db(4.0), 0.0, db(15.0), db(15.0)]);
        assert_eq!(s.bearing.as_deref(), Some("in, drive end"));
        assert_eq!(s.alike, ["in, free end"]);
        assert!(s.gear.is_none() && s.stage.is_none());
        assert_eq!(s.fault_kind, FaultKind::Bearing);
        assert_eq!(s.evidence[0].feature, "acc/b0/bpfo");
        let s = suspect([db(12.0), 0.0, db(-1.0), 0.0, 0.0]);
        assert_eq!(s.fault_kind, FaultKind::Distributed);
        assert_eq!(
            s.gear.as_deref(),
            Some("pinion 20T"),
            "the larger own deviation"
        );
        let s = suspect([0.0, 0.0, db(-12.0), 0.0, 0.0]);
        assert_eq!(s.gear.as_deref(), Some("wheel 50T"));
        assert_eq!(s.fault_kind, FaultKind::LocalTooth);
    }

    /// Learned without load labels, a mesh line's level gets the unseen-load spread τ_L on top
    /// of τ; a gear's sideband family keeps τ and a ratio of levels gets √2·τ: z = Δ / √(τ² +
    /// τ_L² + …) for the mesh line, Δ / √(τ² + …) for the family, Δ / √(2τ² + …) for the ratio,
    /// so a 12-dB rise of the mesh line alone is no alarm, and of the family or the ratio is one.
    #[test]
    fn an_unseen_load_widens_the_mesh_lines_only() {
        let mut roles = roles();
        roles[2] = FeatureRole::GearRatio { stage: 0, gear: 1 };
        let w = run(0, 30.0, [0.0; 3], 8, 11);
        let keys = with_roles(&["mesh1", "pinion", "wheel"], roles);
        let b = DrivetrainBaseline::learn(
            &w,
            keys.clone(),
            spec(),
            1000.0,
            1.0,
            Vec::new(),
            Vec::new(),
            &DrivetrainLearnConfig::default(),
        )
        .unwrap();
        let db = |d: f64| d / 20.0 * std::f64::consts::LN_10;
        let (tau, tau_l) = (b.learn.tau_ln, b.learn.tau_load_ln);
        let bin = &b.bins[0];
        let check = |i: usize, name: &str, var_tau: f64, alarm: bool| {
            let mut offset = [0.0; 3];
            offset[i] = db(12.0);
            let test = run(1 + i, 30.0, offset, 1, 12 + i as u64);
            let h = b.assess(&test, &keys).unwrap();
            let sw = bin.within_sd[i];
            let var = var_tau + sw * sw * (std::f64::consts::FRAC_PI_2 + 0.125);
            let want = (test[0].values[i] - bin.mean[i]) / var.sqrt();
            let got = h.deviations.iter().find(|d| d.feature == name).unwrap().z;
            assert!((got - want).abs() < 1e-9, "{name}: {got} vs {want}");
            let alarmed = matches!(h.verdict, Verdict::Alert | Verdict::Danger);
            assert_eq!(alarmed, alarm, "{name}: {}", h.reason);
        };
        check(0, "acc/mesh1", tau * tau + tau_l * tau_l, false);
        check(1, "acc/pinion", tau * tau, true);
        check(2, "acc/wheel", 2.0 * tau * tau, true);
    }

    /// Bins: one bin gets the prior slope (±8.6 %); two bins 30 % apart are sized by their
    /// level slope and never overlap; a speed between them, or a load no bin holds, is unknown.
    #[test]
    fn bins_cover_what_the_features_allow() {
        let one = learn(&run(0, 30.0, [0.0; 3], 8, 5));
        let d = one.learn.tau_ln / one.learn.prior_slope;
        assert!((one.bins[0].reference_hz_min - 30.0 * (1.0 - d)).abs() < 1e-9);
        assert!(one.bin_for(29.4, None).is_some() && one.bin_for(27.0, None).is_none());
        let mut w = run(0, 30.0, [0.0; 3], 8, 6);
        w.extend(run(1, 40.0, [1.0; 3], 8, 7));
        let two = learn(&w);
        assert_eq!(two.bins.len(), 2);
        assert!(two.bins[0].reference_hz_max <= two.bins[1].reference_hz_min);
        let h = two.assess(&run(2, 35.0, [0.5; 3], 4, 8), &keys()).unwrap();
        assert_eq!(h.verdict, Verdict::Unknown);
        assert!(
            h.reason.contains("outside every baseline bin"),
            "{}",
            h.reason
        );
        let mut loaded = run(0, 30.0, [0.0; 3], 8, 9);
        loaded.iter_mut().for_each(|w| w.load_nm = Some(100.0));
        let b = learn(&loaded);
        let mut other = run(1, 30.0, [0.0; 3], 4, 10);
        other.iter_mut().for_each(|w| w.load_nm = Some(150.0));
        assert_eq!(b.assess(&other, &keys()).unwrap().verdict, Verdict::Unknown);
    }

    /// Two runs that differ more than their windows scatter give a between-run spread, so a
    /// third run like them passes where a one-run baseline would be stricter.
    #[test]
    fn between_run_spread_is_learned_from_several_runs() {
        let mut w = run(0, 30.0, [0.0; 3], 8, 11);
        w.extend(run(1, 30.0, [0.6; 3], 8, 12));
        let b = learn(&w);
        assert!(b.bins[0].between_sd[1] > 0.3, "{:?}", b.bins[0].between_sd);
        assert_eq!(b.bins[0].n_runs, 2);
        let h = b.assess(&run(2, 30.0, [0.9; 3], 8, 13), &keys()).unwrap();
        assert_eq!(h.verdict, Verdict::Healthy, "{}", h.reason);
    }

    #[test]
    fn another_feature_list_is_an_error() {
        let b = learn(&run(0, 30.0, [0.0; 3], 8, 14));
        let w = run(1, 30.0, [0.0; 3], 4, 15);
        assert!(b.assess(&w, &[key("x", FeatureRole::Signal)]).is_err());
        let text = serde_json::to_string(&b).unwrap();
        assert_eq!(DrivetrainBaseline::from_json(&text).unwrap(), b);
        assert!(DrivetrainBaseline::from_json("{\"format\": \"x\"}").is_err());
    }

    /// A version-1 document (names and roles side by side) reads as the same baseline with
    /// typed keys: a node's retained commissioning survives the upgrade.
    #[test]
    fn a_version_1_document_reads_with_its_keys_recovered() {
        let mut b = learn(&run(0, 30.0, [0.0; 3], 8, 21));
        b.drivetrain.bearings = vec![bearing("in, drive end")];
        // A channel named with a `/`, as a TDMS group/channel column is.
        b.feature_keys = vec![
            FeatureKey::new(
                "g/acc",
                Some("s"),
                "mesh2:mesh1",
                FeatureRole::StageRatio { stage: 0 },
            ),
            FeatureKey::new(
                "g/acc",
                Some("in, drive end"),
                "bpfo",
                FeatureRole::Bearing { bearing: 0 },
            ),
            FeatureKey::new("g/acc", None, "rms", FeatureRole::Signal),
        ];
        let mut v = serde_json::to_value(&b).unwrap();
        let doc = v.as_object_mut().unwrap();
        let keys = doc.remove("features").unwrap();
        let names: Vec<String> = b.feature_keys.iter().map(FeatureKey::name).collect();
        assert_eq!(names[1], "g/acc/in, drive end/bpfo");
        let roles: Vec<serde_json::Value> = keys
            .as_array()
            .unwrap()
            .iter()
            .map(|k| k["role"].clone())
            .collect();
        doc.insert("feature_names".into(), serde_json::json!(names));
        doc.insert("feature_roles".into(), serde_json::json!(roles));
        doc.insert("version".into(), serde_json::json!(1));
        let back = DrivetrainBaseline::from_json(&v.to_string()).unwrap();
        assert_eq!(back, b);
        let mut bad = v.clone();
        bad["feature_names"][0] = serde_json::json!("mesh2:mesh1");
        let e = DrivetrainBaseline::from_json(&bad.to_string()).unwrap_err();
        assert!(e.contains("`mesh2:mesh1` is not channel/s/quantity"), "{e}");
        let mut bad = v;
        bad["feature_names"].as_array_mut().unwrap().pop();
        let e = DrivetrainBaseline::from_json(&bad.to_string()).unwrap_err();
        assert!(e.contains("2 feature names but 3 roles"), "{e}");
    }

    /// A document whose bins do not hold one statistic per feature is refused on reading, not
    /// left to fail (or index out of range) when a window is judged.
    #[test]
    fn a_document_whose_bins_do_not_fit_its_features_is_refused() {
        let b = learn(&run(0, 30.0, [0.0; 3], 8, 22));
        let mut v = serde_json::to_value(&b).unwrap();
        v["bins"][0]["mean"].as_array_mut().unwrap().pop();
        let e = DrivetrainBaseline::from_json(&v.to_string()).unwrap_err();
        assert!(e.contains("bin 0 holds [2, 3, 3] statistics"), "{e}");
        v["features"] = serde_json::json!([]);
        let e = DrivetrainBaseline::from_json(&v.to_string()).unwrap_err();
        assert!(e.contains("holds no features"), "{e}");
    }

    /// A one-stage baseline of an earlier geartwin is refused with what to do, not with a
    /// missing-field message.
    #[test]
    fn an_earlier_one_stage_baseline_is_refused_with_advice() {
        let old = r#"{"format": "geartwin-baseline", "version": 3, "fs_hz": 12800.0, "bins": []}"#;
        let e = DrivetrainBaseline::from_json(old).unwrap_err();
        assert!(
            e.contains("one-stage baseline of an earlier geartwin"),
            "{e}"
        );
        assert!(e.contains("geartwin baseline learn"), "{e}");
    }
}
