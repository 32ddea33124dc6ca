//! The assets file of a node (`geartwin twin --assets FILE.toml`): which real drivetrains the
//! node monitors, from which of the DAQ's channels, against which healthy baseline, with which
//! alarm settings. Paths inside the file are relative to the file.
//!
//! ```toml
//! [[asset]]
//! name = "r07"                                  # the asset id of geartwin/<name>/vibration
//! gearbox = "gearboxes/phm09-helical.toml"      # a drivetrain file
//! channels = ["input_accel", { name = "output_accel", on = "output" }]
//! baseline = "helical.json"                     # from `geartwin baseline learn`
//! window_s = 4.0                                # default: 4 baseline windows
//! hop_s = 4.0                                   # default: window_s
//! alarm = { persistence_k = 1, persistence_n = 1, danger_hi = 2.0 }
//! twin = "off"                                  # the model-based layer (off by default)
//! failure_hi = 2.0                              # prognosis: the HI counted as failure
//! ```
//!
//! Every error names the file, the asset and the key, and says what is allowed.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Deserialize;

use crate::alarm::{AlarmConfig, LevelConfig};
use crate::diagnostics::commissioning::{CommissionConfig, DEFAULT_PERIOD_GAP_S, MIN_PERIODS};
use crate::diagnostics::drivetrain::DrivetrainSpec;
use crate::diagnostics::drivetrain_baseline::DrivetrainBaseline;
use crate::drivetrain::Drivetrain;
use crate::stream::keys;

/// The keys an `[[asset]]` entry may have.
pub const ASSET_KEYS: &[&str] = &[
    "name",
    "gearbox",
    "channels",
    "window_s",
    "hop_s",
    "baseline",
    "commission",
    "alarm",
    "twin",
    "failure_hi",
];

/// The health indicator at which a component counts as failed for its prognosis when the
/// asset does not say (`failure_hi`): twice the alert level, the default danger limit.
pub const DEFAULT_FAILURE_HI: f64 = 2.0;

/// The keys of an asset's `alarm` table.
pub const ALARM_KEYS: &[&str] = &[
    "danger_hi",
    "clear_fraction",
    "persistence_k",
    "persistence_n",
    "off_delay_s",
    "latching",
];

/// The keys of an asset's `commission` table.
pub const COMMISSION_KEYS: &[&str] = &["windows", "periods", "period_gap_s", "window_s"];

/// Baseline windows in a node window when `window_s` is not given.
pub const DEFAULT_BASELINE_WINDOWS_PER_WINDOW: f64 = 4.0;

/// A wrong assets file: where and what.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("assets file {file}: {place}: {message}")]
pub struct AssetsError {
    /// The file.
    pub file: String,
    /// `asset 2 (`r07`), key `hop_s`` or the like.
    pub place: String,
    /// What was wrong and what is allowed.
    pub message: String,
}

/// One DAQ channel of an asset.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AssetChannel {
    /// The name the DAQ gives it in its frames.
    pub name: String,
    /// The shaft or bearing housing it sits on (a name of the gearbox file), when given.
    pub on: Option<String>,
}

/// The model-based layer of an asset.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TwinMode {
    /// Model-free only (the baseline's verdict and suspect).
    Off,
}

/// One monitored drivetrain, checked.
#[derive(Debug, Clone)]
pub struct AssetSpec {
    /// Asset id.
    pub name: String,
    /// The gearbox file.
    pub gearbox_path: PathBuf,
    /// The drivetrain it describes.
    pub drivetrain: Drivetrain,
    /// The drivetrain as the front end sees it.
    pub spec: DrivetrainSpec,
    /// The DAQ channels, in the order the baseline was learned.
    pub channels: Vec<AssetChannel>,
    /// Window length (s).
    pub window_s: f64,
    /// Hop between windows (s).
    pub hop_s: f64,
    /// The healthy baseline of the file, if one is given.
    pub baseline: Option<Arc<DrivetrainBaseline>>,
    /// The baseline file.
    pub baseline_path: Option<PathBuf>,
    /// Online commissioning ([`crate::diagnostics::commissioning`]), if asked for.
    pub commission: Option<CommissionConfig>,
    /// Length of the windows the features are taken on (s): the baseline file's, else the
    /// commissioning's.
    pub analysis_window_s: f64,
    /// The alarm configuration of the asset (component limits with its overrides).
    pub alarm: AlarmConfig,
    /// The model-based layer.
    pub twin: TwinMode,
    /// The health indicator at which a component counts as failed: its prognosis is the time
    /// until its HI trend reaches it (default [`DEFAULT_FAILURE_HI`]).
    pub failure_hi: f64,
}

/// A checked assets file.
#[derive(Debug, Clone)]
pub struct AssetsFile {
    /// The file.
    pub path: PathBuf,
    /// Its assets, in file order.
    pub assets: Vec<Arc<AssetSpec>>,
}

impl AssetsFile {
    /// The asset named `name`, if the file has it.
    pub fn asset(&self, name: &str) -> Option<&Arc<AssetSpec>> {
        self.assets.iter().find(|a| a.name == name)
    }

    /// The asset names.
    pub fn names(&self) -> Vec<String> {
        self.assets.iter().map(|a| a.name.clone()).collect()
    }
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum RawChannel {
    Name(String),
    Placed { name: String, on: Option<String> },
}

/// Reads and checks an assets file (module docs).
pub fn load(path: &Path) -> Result<AssetsFile, AssetsError> {
    let file = path.display().to_string();
    let err = |place: &str, message: String| AssetsError {
        file: file.clone(),
        place: place.to_string(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|e| err("reading", e.to_string()))?;
    let value: toml::Table = toml::from_str(&text).map_err(|e| err("TOML", e.to_string()))?;
    if let Some(key) = value.keys().find(|k| *k != "asset") {
        return Err(err(
            &format!("key `{key}`"),
            "unknown top-level key; the file holds `[[asset]]` entries only".into(),
        ));
    }
    let entries = match value.get("asset") {
        Some(toml::Value::Array(a)) if !a.is_empty() => a,
        _ => {
            return Err(err(
                "asset",
                "no `[[asset]]` entry; give at least one (name, gearbox, channels, baseline)"
                    .into(),
            ))
        }
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut assets = Vec::new();
    let mut names = BTreeSet::new();
    for (i, entry) in entries.iter().enumerate() {
        let spec = parse_asset(i + 1, entry, dir).map_err(|(place, message)| AssetsError {
            file: file.clone(),
            place,
            message,
        })?;
        if !names.insert(spec.name.clone()) {
            return Err(err(
                &format!("asset {} (`{}`), key `name`", i + 1, spec.name),
                "the name is given twice; every asset needs its own".into(),
            ));
        }
        assets.push(Arc::new(spec));
    }
    Ok(AssetsFile {
        path: path.to_path_buf(),
        assets,
    })
}

type Failure = (String, String);

fn parse_asset(index: usize, entry: &toml::Value, dir: &Path) -> Result<AssetSpec, Failure> {
    let table = entry
        .as_table()
        .ok_or_else(|| (format!("asset {index}"), "must be a table".to_string()))?;
    let name = match table.get("name").and_then(toml::Value::as_str) {
        Some(n) if keys::is_valid_asset(n) => n.to_string(),
        Some(n) => {
            return Err((
                format!("asset {index}, key `name`"),
                format!("`{n}` is not an asset id (1–64 of A–Z a–z 0–9 _ . -)"),
            ))
        }
        None => {
            return Err((
                format!("asset {index}, key `name`"),
                "missing (a string: the asset id the DAQ publishes under)".into(),
            ))
        }
    };
    let place = |key: &str| format!("asset {index} (`{name}`), key `{key}`");
    for key in table.keys() {
        if !ASSET_KEYS.contains(&key.as_str()) {
            return Err((
                place(key),
                format!("unknown key; allowed: {}", ASSET_KEYS.join(", ")),
            ));
        }
    }
    let path_of = |key: &str| -> Result<Option<PathBuf>, Failure> {
        match table.get(key) {
            None => Ok(None),
            Some(toml::Value::String(p)) => Ok(Some(dir.join(p))),
            Some(_) => Err((place(key), "must be a path (a string)".into())),
        }
    };
    let gearbox_path = path_of("gearbox")?
        .ok_or_else(|| (place("gearbox"), "missing (a drivetrain file)".to_string()))?;
    let drivetrain =
        Drivetrain::load(&gearbox_path).map_err(|e| (place("gearbox"), e.to_string()))?;
    let spec = DrivetrainSpec::from_drivetrain(&drivetrain);
    let channels = parse_channels(table.get("channels"), &drivetrain, &place)?;
    let baseline_path = path_of("baseline")?;
    let baseline = baseline_path
        .as_ref()
        .map(|p| load_baseline(p, &spec, &channels).map_err(|m| (place("baseline"), m)))
        .transpose()?;
    let commission = parse_commission(table.get("commission"), baseline.as_ref(), &place)?;
    if baseline.is_none() && commission.is_none() {
        return Err((
            place("baseline"),
            "missing: give `baseline` (a file from `geartwin baseline learn`), \
             `commission = { windows = N }` (learn it online), or both"
                .into(),
        ));
    }
    let window_s = match number(table, "window_s", &place)? {
        Some(w) if w > 0.0 && w.is_finite() => w,
        Some(w) => return Err((place("window_s"), format!("must be > 0 s, got {w}"))),
        None => match (&baseline, &commission) {
            (Some(b), _) => DEFAULT_BASELINE_WINDOWS_PER_WINDOW * b.window_s,
            (None, Some(c)) if c.window_s > 0.0 => DEFAULT_BASELINE_WINDOWS_PER_WINDOW * c.window_s,
            _ => {
                return Err((
                    place("window_s"),
                    "missing: without a baseline file give the node window (s), or \
                     `commission.window_s` (the baseline window; the node window is then 4 of them)"
                        .into(),
                ))
            }
        },
    };
    let commission = commission.map(|c| CommissionConfig {
        window_s: if c.window_s > 0.0 {
            c.window_s
        } else {
            window_s / DEFAULT_BASELINE_WINDOWS_PER_WINDOW
        },
        ..c
    });
    // One of the two is there (refused above otherwise).
    let analysis_window_s = baseline
        .as_ref()
        .map(|b| b.window_s)
        .or(commission.map(|c| c.window_s))
        .unwrap_or(window_s / DEFAULT_BASELINE_WINDOWS_PER_WINDOW);
    if window_s < analysis_window_s {
        return Err((
            place("window_s"),
            format!(
                "{window_s} s is shorter than the baseline's window of {analysis_window_s:.3} s; \
                 give at least that"
            ),
        ));
    }
    let hop_s = match number(table, "hop_s", &place)? {
        Some(h) if h > 0.0 && h <= window_s => h,
        Some(h) => {
            return Err((
                place("hop_s"),
                format!("must be in (0, window_s = {window_s}] s, got {h}"),
            ))
        }
        None => window_s,
    };
    let alarm = parse_alarm(table.get("alarm"), &place)?;
    let failure_hi = match table.get("failure_hi") {
        None => DEFAULT_FAILURE_HI,
        Some(toml::Value::Float(x)) if x.is_finite() && *x > 1.0 => *x,
        Some(toml::Value::Integer(x)) if *x > 1 => *x as f64,
        Some(v) => {
            return Err((
                place("failure_hi"),
                format!("must be a health indicator above the alert level 1, got {v}"),
            ))
        }
    };
    let twin = match table.get("twin") {
        None => TwinMode::Off,
        Some(toml::Value::String(s)) if s == "off" => TwinMode::Off,
        Some(other) => {
            return Err((
                place("twin"),
                format!(
                    "{other} is not available for a drivetrain asset in this build: the model \
                     is the article's gear stage, not this gearbox, so its severities would be \
                     no evidence; allowed: \"off\""
                ),
            ))
        }
    };
    Ok(AssetSpec {
        name,
        gearbox_path,
        drivetrain,
        spec,
        channels,
        window_s,
        hop_s,
        baseline: baseline.map(Arc::new),
        baseline_path,
        commission,
        analysis_window_s,
        alarm,
        twin,
        failure_hi,
    })
}

fn number(
    table: &toml::Table,
    key: &str,
    place: &dyn Fn(&str) -> String,
) -> Result<Option<f64>, Failure> {
    match table.get(key) {
        None => Ok(None),
        Some(toml::Value::Float(x)) => Ok(Some(*x)),
        Some(toml::Value::Integer(x)) => Ok(Some(*x as f64)),
        Some(v) => Err((place(key), format!("must be a number of seconds, got {v}"))),
    }
}

fn parse_channels(
    value: Option<&toml::Value>,
    dt: &Drivetrain,
    place: &dyn Fn(&str) -> String,
) -> Result<Vec<AssetChannel>, Failure> {
    let raw: Vec<RawChannel> = value
        .cloned()
        .ok_or_else(|| {
            (
                place("channels"),
                "missing (the DAQ's channel names, e.g. [\"input_accel\"])".to_string(),
            )
        })?
        .try_into()
        .map_err(|e: toml::de::Error| {
            (
                place("channels"),
                format!(
                    "must be a list of names or {{ name, on }} tables: {}",
                    e.message()
                ),
            )
        })?;
    if raw.is_empty() {
        return Err((place("channels"), "give at least one channel".into()));
    }
    let places: Vec<&str> = dt
        .shafts()
        .iter()
        .map(|s| s.name.as_str())
        .chain(dt.bearings().iter().map(|b| b.name.as_str()))
        .collect();
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    for c in raw {
        let (name, on) = match c {
            RawChannel::Name(n) => (n, None),
            RawChannel::Placed { name, on } => (name, on),
        };
        if name.is_empty() || !seen.insert(name.clone()) {
            return Err((
                place("channels"),
                format!("channel `{name}` is empty or given twice"),
            ));
        }
        if let Some(on) = &on {
            if !places.contains(&on.as_str()) {
                return Err((
                    place("channels"),
                    format!(
                        "channel `{name}`: `on = \"{on}\"` is no shaft or bearing of the gearbox; \
                         allowed: {}",
                        places.join(", ")
                    ),
                ));
            }
        }
        out.push(AssetChannel { name, on });
    }
    Ok(out)
}

fn load_baseline(
    path: &Path,
    spec: &DrivetrainSpec,
    channels: &[AssetChannel],
) -> Result<DrivetrainBaseline, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let b = DrivetrainBaseline::from_json(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    if b.drivetrain.stages != spec.stages {
        return Err(format!(
            "{} was learned on another drivetrain; learn it with this asset's gearbox file",
            path.display()
        ));
    }
    // The baseline's features are named by channel: every one must be the asset's.
    let names: BTreeSet<&str> = channels.iter().map(|c| c.name.as_str()).collect();
    let learned: BTreeSet<&str> = b.feature_keys.iter().map(|k| k.channel.as_str()).collect();
    if learned != names {
        return Err(format!(
            "{} was learned on channels [{}], the asset lists [{}]; give the same channels",
            path.display(),
            learned.into_iter().collect::<Vec<_>>().join(", "),
            channels
                .iter()
                .map(|c| c.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    Ok(b)
}

/// `commission = { windows = N, periods = 2, period_gap_s = 600, window_s = W }`; `window_s`
/// (the baseline window) is 0 here when not given and not fixed by the baseline file.
fn parse_commission(
    value: Option<&toml::Value>,
    baseline: Option<&DrivetrainBaseline>,
    place: &dyn Fn(&str) -> String,
) -> Result<Option<CommissionConfig>, Failure> {
    let Some(value) = value else {
        return Ok(None);
    };
    let table = value.as_table().ok_or_else(|| {
        (
            place("commission"),
            "must be a table, e.g. { windows = 20 }".to_string(),
        )
    })?;
    let mut config = CommissionConfig {
        windows: 0,
        periods: MIN_PERIODS,
        period_gap_s: DEFAULT_PERIOD_GAP_S,
        window_s: baseline.map_or(0.0, |b| b.window_s),
    };
    for (key, v) in table {
        let at = || place(&format!("commission.{key}"));
        let seconds = || -> Result<f64, Failure> {
            v.as_float()
                .or_else(|| v.as_integer().map(|i| i as f64))
                .filter(|x| *x > 0.0 && x.is_finite())
                .ok_or_else(|| (at(), format!("must be a number of seconds > 0, got {v}")))
        };
        let count = |least: i64| -> Result<usize, Failure> {
            v.as_integer()
                .filter(|i| *i >= least)
                .map(|i| i as usize)
                .ok_or_else(|| (at(), format!("must be a whole number ≥ {least}, got {v}")))
        };
        match key.as_str() {
            "windows" => config.windows = count(1)?,
            "periods" => config.periods = count(MIN_PERIODS as i64)?,
            "period_gap_s" => config.period_gap_s = seconds()?,
            "window_s" => {
                let w = seconds()?;
                if let Some(b) = baseline {
                    if (w - b.window_s).abs() > 1e-9 * b.window_s {
                        return Err((
                            at(),
                            format!(
                                "{w} s differs from the baseline file's window of {} s: the \
                                 commissioned bins are judged beside the file's, on the same \
                                 features; leave it out",
                                b.window_s
                            ),
                        ));
                    }
                }
                config.window_s = w;
            }
            _ => {
                return Err((
                    at(),
                    format!("unknown key; allowed: {}", COMMISSION_KEYS.join(", ")),
                ))
            }
        }
    }
    if config.windows == 0 {
        return Err((
            place("commission.windows"),
            "missing: the node windows a bin is armed from (a whole number ≥ 1)".into(),
        ));
    }
    Ok(Some(config))
}

fn parse_alarm(
    value: Option<&toml::Value>,
    place: &dyn Fn(&str) -> String,
) -> Result<AlarmConfig, Failure> {
    let mut config = AlarmConfig::health_indicator();
    let Some(value) = value else {
        return Ok(config);
    };
    let table = value.as_table().ok_or_else(|| {
        (
            place("alarm"),
            "must be a table, e.g. { persistence_k = 1, persistence_n = 1 }".to_string(),
        )
    })?;
    let mut alert = config.component.alert;
    let mut danger = config.component.danger;
    for (key, v) in table {
        let at = || place(&format!("alarm.{key}"));
        let num = || -> Result<f64, Failure> {
            v.as_float()
                .or_else(|| v.as_integer().map(|i| i as f64))
                .ok_or_else(|| (at(), format!("must be a number, got {v}")))
        };
        let count = || -> Result<usize, Failure> {
            v.as_integer()
                .filter(|i| *i >= 1)
                .map(|i| i as usize)
                .ok_or_else(|| (at(), format!("must be a whole number ≥ 1, got {v}")))
        };
        match key.as_str() {
            "danger_hi" => danger.set_limit = num()?,
            "clear_fraction" => set_both(&mut alert, &mut danger, |l| {
                l.clear_fraction = num()?;
                Ok(())
            })?,
            "persistence_k" => set_both(&mut alert, &mut danger, |l| {
                l.persistence_k = count()?;
                Ok(())
            })?,
            "persistence_n" => set_both(&mut alert, &mut danger, |l| {
                l.persistence_n = count()?;
                Ok(())
            })?,
            "off_delay_s" => set_both(&mut alert, &mut danger, |l| {
                l.off_delay_s = num()?;
                Ok(())
            })?,
            "latching" => {
                let b = v
                    .as_bool()
                    .ok_or_else(|| (at(), format!("must be true or false, got {v}")))?;
                set_both(&mut alert, &mut danger, |l| {
                    l.latching = b;
                    Ok(())
                })?
            }
            _ => {
                return Err((
                    at(),
                    format!("unknown key; allowed: {}", ALARM_KEYS.join(", ")),
                ))
            }
        }
    }
    if danger.set_limit <= alert.set_limit {
        return Err((
            place("alarm.danger_hi"),
            format!(
                "must be above the alert limit HI {}, got {}",
                alert.set_limit, danger.set_limit
            ),
        ));
    }
    config.component.alert = alert;
    config.component.danger = danger;
    config
        .validate()
        .map_err(|e| (place("alarm"), e.to_string()))?;
    Ok(config)
}

fn set_both(
    alert: &mut LevelConfig,
    danger: &mut LevelConfig,
    mut set: impl FnMut(&mut LevelConfig) -> Result<(), Failure>,
) -> Result<(), Failure> {
    set(alert)?;
    set(danger)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GEARBOX: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/gearboxes/phm09-helical.toml");

    fn load_text(text: &str) -> Result<AssetsFile, AssetsError> {
        let dir = std::env::temp_dir().join(format!("geartwin-assets-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path = dir.join(format!("assets-{n}.toml"));
        std::fs::write(&path, text).expect("write");
        load(&path)
    }

    fn entry(extra: &str) -> String {
        format!(
            "[[asset]]\nname = \"r07\"\ngearbox = \"{GEARBOX}\"\n\
             channels = [\"input_accel\", {{ name = \"output_accel\", on = \"output\" }}]\n{extra}"
        )
    }

    #[test]
    fn errors_name_the_asset_the_key_and_what_is_allowed() {
        let e = load_text(&entry("windows_s = 4\n")).expect_err("unknown key");
        assert!(e.place.contains("asset 1 (`r07`), key `windows_s`"), "{e}");
        assert!(e.message.contains("window_s"), "{e}");

        let e = load_text("[[asset]]\nname = \"bad name\"\n").expect_err("bad name");
        assert!(
            e.place.contains("key `name`") && e.message.contains("asset id"),
            "{e}"
        );

        let e = load_text(&entry("").replace("\"output\"", "\"tail\"")).expect_err("bad on");
        assert!(e.place.contains("key `channels`"), "{e}");
        assert!(e.message.contains("input, idler, output"), "{e}");

        let e = load_text(&entry("commission = { window = 8 }\n")).expect_err("commission");
        assert!(e.place.contains("key `commission.window`"), "{e}");
        assert!(e.message.contains("windows, periods, period_gap_s"), "{e}");
        let e = load_text(&entry("commission = { windows = 8, periods = 1 }\n"))
            .expect_err("one period");
        assert!(
            e.place.contains("commission.periods") && e.message.contains("≥ 2"),
            "{e}"
        );
        let e = load_text(&entry("commission = { period_gap_s = 60 }\n")).expect_err("windows");
        assert!(e.place.contains("commission.windows"), "{e}");
        let e = load_text(&entry("commission = { windows = 8 }\n")).expect_err("no window");
        assert!(e.place.contains("key `window_s`"), "{e}");

        let e = load_text(&entry("")).expect_err("no baseline");
        assert!(e.place.contains("key `baseline`"), "{e}");
        assert!(e.message.contains("commission"), "{e}");

        let e = load_text("[[assets]]\nname = \"x\"\n").expect_err("top-level key");
        assert!(e.place.contains("`assets`"), "{e}");
        assert!(e.to_string().starts_with("assets file "), "{e}");
    }

    #[test]
    fn commissioning_alone_sets_the_windows_from_either_length() {
        let file = load_text(&entry("commission = { windows = 8, window_s = 0.5 }\n"))
            .expect("commissioning asset");
        let a = &file.assets[0];
        assert!(a.baseline.is_none());
        assert_eq!((a.window_s, a.analysis_window_s), (2.0, 0.5));
        let c = a.commission.expect("commission");
        assert_eq!(
            (c.windows, c.periods, c.period_gap_s, c.window_s),
            (8, 2, 600.0, 0.5)
        );
        let file = load_text(&entry(
            "window_s = 3.0\ncommission = { windows = 3, periods = 3, period_gap_s = 60 }\n",
        ))
        .expect("commissioning asset");
        let a = &file.assets[0];
        assert_eq!((a.window_s, a.analysis_window_s), (3.0, 0.75));
        let c = a.commission.expect("commission");
        assert_eq!((c.windows, c.periods, c.period_gap_s), (3, 3, 60.0));
    }

    #[test]
    fn alarm_overrides_apply_to_every_component_alarm_and_are_checked() {
        let place = |k: &str| format!("key `{k}`");
        let v: toml::Value = toml::from_str::<toml::Table>(
            "alarm = { persistence_k = 1, persistence_n = 1, danger_hi = 3.0, latching = false }",
        )
        .expect("toml")["alarm"]
            .clone();
        let c = parse_alarm(Some(&v), &place).expect("valid");
        for l in [c.component.alert, c.component.danger] {
            assert_eq!(
                (l.persistence_k, l.persistence_n, l.latching),
                (1, 1, false)
            );
        }
        assert_eq!(
            (c.component.alert.set_limit, c.component.danger.set_limit),
            (1.0, 3.0)
        );
        let default = parse_alarm(None, &place).expect("defaults");
        assert_eq!(default.component.danger.set_limit, 2.0);

        let bad = |text: &str| {
            let v = toml::from_str::<toml::Table>(text).expect("toml")["alarm"].clone();
            parse_alarm(Some(&v), &place).expect_err(text)
        };
        let (at, why) = bad("alarm = { persistance_k = 1 }");
        assert!(
            at.contains("alarm.persistance_k") && why.contains("persistence_k"),
            "{why}"
        );
        let (at, _) = bad("alarm = { danger_hi = 0.5 }");
        assert!(at.contains("alarm.danger_hi"), "{at}");
        let (_, why) = bad("alarm = { persistence_k = 0 }");
        assert!(why.contains("≥ 1"), "{why}");
        let (_, why) = bad("alarm = { persistence_k = 4, persistence_n = 2 }");
        assert!(!why.is_empty());
    }
}
