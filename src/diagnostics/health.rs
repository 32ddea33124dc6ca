//! A set of healthy baselines, one per shaft-speed bin, saved as versioned JSON.
//!
//! Spec ("Signatures and severity"): compare with a baseline learned in the same speed and load
//! bin, never across bins. Speed is what the front end measures, so bins are speed bins: the
//! training windows are sorted by pinion shaft speed and a new bin starts wherever a speed
//! exceeds the bin's first speed by more than `bin_width` (relative). Each bin stores its range
//! widened by `margin` on both sides, [min·(1 − margin), max·(1 + margin)]; a record whose speed
//! lies outside every range gets verdict `unknown`. Load is not measured by the front end (no
//! torque channel): windows of different loads at one speed share a bin, so the healthy spread
//! includes the load's effect.
//!
//! File format (`format = "geartwin-baseline"`, `version = 1`): the feature names
//! ([`super::features::FEATURES`]), the settings the features depend on (fs, teeth, window
//! length), and per bin its range, window count and [`HealthyBaseline`]. Loading refuses another
//! format, version or feature list.

use super::baseline::{BaselineConfig, HealthyBaseline};
use super::error::{DiagError, DiagResult};
use super::features::feature_names;
use super::report::WindowFeatures;
use serde::{Deserialize, Serialize};

/// Format tag of baseline files.
pub const BASELINE_FORMAT: &str = "geartwin-baseline";
/// Current version of the baseline file format.
pub const BASELINE_VERSION: u32 = 1;

/// Settings of [`BaselineSet::learn`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LearnConfig {
    /// Shrinkage and alarm quantile of each bin's [`HealthyBaseline`].
    pub baseline: BaselineConfig,
    /// Relative width of a speed bin (0.05 = 5 %).
    pub bin_width: f64,
    /// Relative margin added on both sides of a bin's observed speed range.
    pub margin: f64,
    /// Fewest windows a bin may be learned from.
    pub min_windows: usize,
}

impl Default for LearnConfig {
    /// Default baseline settings, 5 % bins, 1 % margin, at least 8 windows per bin.
    fn default() -> Self {
        Self {
            baseline: BaselineConfig::default(),
            bin_width: 0.05,
            margin: 0.01,
            min_windows: 8,
        }
    }
}

/// What the features were computed with (must match at diagnosis time).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BaselineSetup {
    /// Sample rate (Hz).
    pub fs_hz: f64,
    /// Pinion teeth.
    pub pinion_teeth: usize,
    /// Wheel teeth.
    pub wheel_teeth: usize,
    /// Window length (s) the features were computed on.
    pub window_s: f64,
}

/// One speed bin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpeedBin {
    /// Lowest pinion shaft speed (Hz) of the bin, margin included.
    pub shaft_hz_min: f64,
    /// Highest pinion shaft speed (Hz) of the bin, margin included.
    pub shaft_hz_max: f64,
    /// Windows learned from.
    pub n_windows: usize,
    /// The bin's healthy baseline.
    pub baseline: HealthyBaseline,
    /// The pinion torque (N·m) the bin was learned at, when the records said; a bin with a load
    /// only serves diagnoses at that load (`diagnostics.md`: never compare across load bins).
    #[serde(default)]
    pub load_nm: Option<f64>,
    /// Mean residual variance μ2(r) of the pinion and wheel TSAs over the healthy windows: the
    /// frozen denominator of NA4*.
    #[serde(default)]
    pub residual_variance: Option<[f64; 2]>,
}

/// Healthy baselines per speed bin (module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BaselineSet {
    /// [`BASELINE_FORMAT`].
    pub format: String,
    /// [`BASELINE_VERSION`].
    pub version: u32,
    /// Feature names, in order.
    pub feature_names: Vec<String>,
    /// Sample rate (Hz).
    pub fs_hz: f64,
    /// Pinion teeth.
    pub pinion_teeth: usize,
    /// Wheel teeth.
    pub wheel_teeth: usize,
    /// Window length (s).
    pub window_s: f64,
    /// Learning settings.
    pub learn: LearnConfig,
    /// Names of the training records (informative).
    pub sources: Vec<String>,
    /// The bins, by increasing speed.
    pub bins: Vec<SpeedBin>,
}

/// Loads within this share of a bin's load (at least 1 N·m) belong to that load bin.
pub const LOAD_TOLERANCE: f64 = 0.1;

/// Whether a diagnosis at `load` may use a bin learned at `bin_load`.
fn load_matches(bin_load: Option<f64>, load: Option<f64>) -> bool {
    match (bin_load, load) {
        (None, _) => true,
        (Some(b), Some(l)) => (l - b).abs() <= LOAD_TOLERANCE * b.abs().max(1.0),
        (Some(_), None) => false,
    }
}

/// Groups windows by load label (unlabelled windows form their own group).
fn group_by_load(mut wins: Vec<&WindowFeatures>) -> Vec<Vec<&WindowFeatures>> {
    wins.sort_by(|a, b| {
        a.load_nm
            .unwrap_or(f64::NEG_INFINITY)
            .total_cmp(&b.load_nm.unwrap_or(f64::NEG_INFINITY))
    });
    let mut groups: Vec<Vec<&WindowFeatures>> = Vec::new();
    for win in wins {
        match groups.last_mut() {
            Some(g)
                if g[0].load_nm.is_none() == win.load_nm.is_none()
                    && (win.load_nm.is_none() || load_matches(g[0].load_nm, win.load_nm)) =>
            {
                g.push(win)
            }
            _ => groups.push(vec![win]),
        }
    }
    groups
}

/// Groups windows (sorted by speed) into bins of relative width `w`.
fn group_by_speed(mut wins: Vec<&WindowFeatures>, w: f64) -> Vec<Vec<&WindowFeatures>> {
    wins.sort_by(|a, b| a.shaft_hz.total_cmp(&b.shaft_hz));
    let mut groups: Vec<Vec<&WindowFeatures>> = Vec::new();
    for win in wins {
        match groups.last_mut() {
            Some(g) if win.shaft_hz <= g[0].shaft_hz * (1.0 + w) => g.push(win),
            _ => groups.push(vec![win]),
        }
    }
    groups
}

fn learn_bin(group: &[&WindowFeatures], cfg: &LearnConfig) -> DiagResult<SpeedBin> {
    if group.len() < cfg.min_windows {
        return Err(DiagError::TooShort {
            what: "healthy windows in a speed bin (add records or windows, or widen the bins)",
            need: cfg.min_windows,
            got: group.len(),
        });
    }
    let rows: Vec<&[f64]> = group.iter().map(|w| w.values.as_slice()).collect();
    let baseline = HealthyBaseline::fit(&rows, &cfg.baseline)?;
    let lo = group[0].shaft_hz;
    let hi = group[group.len() - 1].shaft_hz;
    let n = group.len() as f64;
    let mean = |f: &dyn Fn(&WindowFeatures) -> f64| group.iter().map(|w| f(w)).sum::<f64>() / n;
    let variance = [
        mean(&|w| w.residual.pinion_m2),
        mean(&|w| w.residual.wheel_m2),
    ];
    let loads: Option<Vec<f64>> = group.iter().map(|w| w.load_nm).collect();
    Ok(SpeedBin {
        shaft_hz_min: lo * (1.0 - cfg.margin),
        shaft_hz_max: hi * (1.0 + cfg.margin),
        n_windows: group.len(),
        baseline,
        load_nm: loads.map(|l| l.iter().sum::<f64>() / l.len() as f64),
        residual_variance: variance.iter().all(|v| *v > 0.0).then_some(variance),
    })
}

impl BaselineSet {
    /// Learns one [`HealthyBaseline`] per speed bin from healthy window features.
    pub fn learn(
        windows: &[WindowFeatures],
        setup: &BaselineSetup,
        sources: Vec<String>,
        cfg: &LearnConfig,
    ) -> DiagResult<Self> {
        if !(cfg.bin_width > 0.0 && cfg.margin >= 0.0 && cfg.margin < 1.0) {
            return Err(DiagError::InvalidParameter {
                name: "bin_width/margin",
                reason: "need bin_width > 0 and 0 <= margin < 1".into(),
            });
        }
        if windows.is_empty() {
            return Err(DiagError::Empty {
                what: "healthy windows",
            });
        }
        let bins = group_by_load(windows.iter().collect())
            .into_iter()
            .flat_map(|g| group_by_speed(g, cfg.bin_width))
            .map(|g| learn_bin(&g, cfg))
            .collect::<DiagResult<Vec<_>>>()?;
        Ok(Self {
            format: BASELINE_FORMAT.into(),
            version: BASELINE_VERSION,
            feature_names: feature_names(),
            fs_hz: setup.fs_hz,
            pinion_teeth: setup.pinion_teeth,
            wheel_teeth: setup.wheel_teeth,
            window_s: setup.window_s,
            learn: *cfg,
            sources,
            bins,
        })
    }

    /// Parses and checks a baseline file's JSON text (format, version, feature list).
    pub fn from_json(text: &str) -> Result<Self, String> {
        let v: serde_json::Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
        let format = v.get("format").and_then(|f| f.as_str()).unwrap_or("");
        let version = v.get("version").and_then(|f| f.as_u64()).unwrap_or(0);
        if format != BASELINE_FORMAT || version != u64::from(BASELINE_VERSION) {
            return Err(format!(
                "not a {BASELINE_FORMAT} version {BASELINE_VERSION} file \
                 (format `{format}`, version {version})"
            ));
        }
        let set: Self = serde_json::from_value(v).map_err(|e| e.to_string())?;
        if set.feature_names != feature_names() {
            return Err(format!(
                "the baseline's features ({}) differ from this build's ({}); learn it again",
                set.feature_names.join(", "),
                feature_names().join(", ")
            ));
        }
        Ok(set)
    }

    /// The bin whose speed range holds `shaft_hz` and whose load (if it has one) is `load_nm`.
    pub fn bin_for(&self, shaft_hz: f64, load_nm: Option<f64>) -> Option<&SpeedBin> {
        self.bins.iter().find(|b| {
            (b.shaft_hz_min..=b.shaft_hz_max).contains(&shaft_hz)
                && load_matches(b.load_nm, load_nm)
        })
    }

    /// The bins' ranges as text, e.g. "29.36–30.05 Hz at 120 N·m".
    pub fn describe_bins(&self) -> String {
        self.bins
            .iter()
            .map(|b| {
                let load = b.load_nm.map_or(String::new(), |l| format!(" at {l} N·m"));
                format!("{:.3}–{:.3} Hz{load}", b.shaft_hz_min, b.shaft_hz_max)
            })
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Errors unless the signal's fs and teeth are those the baseline was learned with.
    pub fn check_compatible(
        &self,
        fs_hz: f64,
        pinion_teeth: usize,
        wheel_teeth: usize,
    ) -> DiagResult<()> {
        let same_fs = (fs_hz - self.fs_hz).abs() <= 1e-9 * self.fs_hz;
        if same_fs && pinion_teeth == self.pinion_teeth && wheel_teeth == self.wheel_teeth {
            return Ok(());
        }
        Err(DiagError::InvalidParameter {
            name: "baseline",
            reason: format!(
                "learned with fs {} Hz, pinion {} / wheel {} teeth; this signal has fs {} Hz, \
                 pinion {} / wheel {} teeth",
                self.fs_hz, self.pinion_teeth, self.wheel_teeth, fs_hz, pinion_teeth, wheel_teeth
            ),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loads_make_their_own_bins_and_are_never_compared_across() {
        let win = |shaft_hz: f64, load: Option<f64>, k: usize| WindowFeatures {
            start_s: k as f64,
            shaft_hz,
            values: (0..feature_names().len())
                .map(|i| ((i * 7 + k * 13) % 11) as f64 * 0.01 + (i as f64) * 0.1)
                .collect(),
            residual: Default::default(),
            load_nm: load,
        };
        let windows: Vec<WindowFeatures> = (0..12)
            .map(|k| win(29.7, Some(100.0), k))
            .chain((0..12).map(|k| win(29.6, Some(400.0), k)))
            .collect();
        let setup = BaselineSetup {
            fs_hz: 12_800.0,
            pinion_teeth: 32,
            wheel_teeth: 80,
            window_s: 1.0,
        };
        let set =
            BaselineSet::learn(&windows, &setup, Vec::new(), &LearnConfig::default()).unwrap();
        assert_eq!(set.bins.len(), 2, "{}", set.describe_bins());
        assert_eq!(
            set.bin_for(29.65, Some(105.0)).and_then(|b| b.load_nm),
            Some(100.0)
        );
        assert_eq!(
            set.bin_for(29.65, Some(390.0)).and_then(|b| b.load_nm),
            Some(400.0)
        );
        assert!(
            set.bin_for(29.65, Some(250.0)).is_none(),
            "no bin between loads"
        );
        assert!(
            set.bin_for(29.65, None).is_none(),
            "a load-binned baseline needs the load"
        );
        assert!(set.describe_bins().contains("at 400 N·m"));
        // Unlabelled windows make an unlabelled bin that serves any load.
        let plain: Vec<WindowFeatures> = (0..12).map(|k| win(29.7, None, k)).collect();
        let set = BaselineSet::learn(&plain, &setup, Vec::new(), &LearnConfig::default()).unwrap();
        assert!(set.bin_for(29.7, Some(250.0)).is_some() && set.bin_for(29.7, None).is_some());
    }
}
