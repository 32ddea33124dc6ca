//! The model configuration: the TOML sections and keys of `gear-model.md`, presets, file loading and
//! `--set section.key=value` overrides.
//!
//! One loader for every command. Loading goes preset → file → overrides, each layer checked against
//! [`SCHEMA`] before anything is deserialised, so an error always names the key, what was found and
//! what is allowed.

use serde::{Deserialize, Serialize};
use std::path::Path;
use toml::{Table, Value};

use super::error::ConfigError;

/// One gear of the pair (`[wheel]` or `[pinion]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GearConfig {
    /// Number of teeth Z.
    pub teeth: u32,
    /// Mass m of the gear body (kg).
    pub mass_kg: f64,
    /// Polar moment of inertia J about the shaft (kg·m²).
    pub inertia_kgm2: f64,
    /// Eccentricity ρ of the gear's centre (m).
    pub eccentricity_m: f64,
    /// Bearing stiffness along x, y and z (N/m).
    pub bearing_stiffness_npm: [f64; 3],
}

/// `[geometry]`: the cutting tool and the mounting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometryConfig {
    /// Normal module m_n (m).
    pub normal_module_m: f64,
    /// Helix angle β (degrees).
    pub helix_angle_deg: f64,
    /// Normal pressure angle α_n (degrees).
    pub normal_pressure_angle_deg: f64,
    /// Angle α of the line of centres from the x-axis (degrees).
    pub centre_line_angle_deg: f64,
    /// Face width (m); only the helical stiffness model uses it.
    pub face_width_m: f64,
}

/// Which mesh-stiffness wave k(t) is used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StiffnessModel {
    /// The article's Fourier series with N harmonics.
    Fourier,
    /// The exact rectangular wave the series approximates.
    Rectangular,
    /// The helical-gear series with the face contact ratio.
    Helical,
}

/// How the normal mesh force is projected on the coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Projection {
    /// The article: F_t = cos α_n cos β · F.
    Seed,
    /// λ = 1: the coupling derives from a potential.
    Consistent,
}

/// The transverse contact ratio: derived from the geometry, or given.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ContactRatio {
    /// A given value of ε_α.
    Value(f64),
    /// `"auto"`: derived from standard teeth.
    Auto(AutoWord),
}

/// The literal word `auto`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AutoWord {
    /// `"auto"`.
    Auto,
}

/// `[mesh]`: the gear mesh.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshConfig {
    /// Mean mesh stiffness k0 (N/m).
    pub mean_stiffness_npm: f64,
    /// Mesh damping ratio ξ.
    pub damping_ratio: f64,
    /// Stiffness wave.
    pub stiffness: StiffnessModel,
    /// Number of harmonics N of the Fourier and helical series.
    pub harmonics: u32,
    /// Transverse contact ratio ε_α.
    pub contact_ratio: ContactRatio,
    /// Half gap b (m).
    pub backlash_m: f64,
    /// Force projection.
    pub projection: Projection,
}

/// `[transmission_error]`: e(t) = e0 + Σ e_n sin(n ω_e t + ψ_n).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransmissionErrorConfig {
    /// e0 (m).
    pub mean_m: f64,
    /// e_n, n = 1, 2, … (m).
    pub amplitudes_m: Vec<f64>,
    /// ψ_n (rad), as many as amplitudes.
    pub phases_rad: Vec<f64>,
}

/// `[bearings]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BearingsConfig {
    /// Bearing damping ratio ξ_b (c_ij = 2 ξ_b √(k_ij m_i)).
    pub damping_ratio: f64,
}

/// `[load]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadConfig {
    /// Generator (pinion) torque T2 (N·m); T1 = T2 r_b1 / r_b2.
    pub pinion_torque_nm: f64,
    /// Gravity along −y (m/s²).
    pub gravity_mps2: f64,
}

/// `[operating]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatingConfig {
    /// Pinion speed n_p (rpm).
    pub pinion_rpm: f64,
}

/// Which gear carries the defective tooth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DefectGear {
    /// No defect.
    None,
    /// The wheel (gear 1, driving).
    Wheel,
    /// The pinion (gear 2, driven, generator side).
    Pinion,
}

impl DefectGear {
    /// The configuration word for this location.
    pub fn as_str(self) -> &'static str {
        match self {
            DefectGear::None => "none",
            DefectGear::Wheel => "wheel",
            DefectGear::Pinion => "pinion",
        }
    }
}

/// `[defect]`: one tooth with a local stiffness loss of severity S.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DefectConfig {
    /// Location.
    pub gear: DefectGear,
    /// Severity S ∈ [0, 1): k = (1 − S) k_healthy while the tooth is in mesh.
    pub severity: f64,
    /// Index of the defective tooth.
    pub tooth: u32,
}

/// `[sim]`: the integration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    /// RK4 steps per mesh period.
    pub steps_per_mesh: u32,
    /// Mesh periods discarded before recording.
    pub transient_mesh_periods: u32,
    /// Mesh periods recorded.
    pub record_mesh_periods: u32,
    /// Characteristic length b_c of the non-dimensional form (m).
    pub characteristic_length_m: f64,
}

/// The whole model configuration (`gear-model.md`, "Configuration").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The wheel (gear 1, Z = 100, driving).
    pub wheel: GearConfig,
    /// The pinion (gear 2, Z = 25, generator side).
    pub pinion: GearConfig,
    /// Tooth and mounting geometry.
    pub geometry: GeometryConfig,
    /// The mesh.
    pub mesh: MeshConfig,
    /// Static transmission error.
    pub transmission_error: TransmissionErrorConfig,
    /// Bearing damping.
    pub bearings: BearingsConfig,
    /// Load and gravity.
    pub load: LoadConfig,
    /// Operating speed.
    pub operating: OperatingConfig,
    /// Tooth defect.
    pub defect: DefectConfig,
    /// Integration.
    pub sim: SimConfig,
}

/// The named starting points of a configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Preset {
    /// The spec's defaults (the article's Table 1, light load 234 N·m).
    Paper,
    /// 1.5 MW at 1015 rpm: T2 = 14.1 kN·m.
    Rated,
}

impl Preset {
    /// All preset names, for error messages and `--help`.
    pub const NAMES: [&'static str; 2] = ["paper", "rated"];

    /// Parses a preset name.
    pub fn parse(name: &str) -> Result<Self, ConfigError> {
        match name {
            "paper" => Ok(Preset::Paper),
            "rated" => Ok(Preset::Rated),
            other => Err(ConfigError::UnknownPreset {
                name: other.to_string(),
                allowed: Preset::NAMES.join(", "),
            }),
        }
    }

    /// The configuration this preset stands for.
    pub fn config(self) -> Config {
        let mut config = Config::paper();
        if self == Preset::Rated {
            config.load.pinion_torque_nm = 14.1e3;
        }
        config
    }
}

impl Default for Config {
    fn default() -> Self {
        Config::paper()
    }
}

impl Config {
    /// The spec's defaults (preset `paper`).
    pub fn paper() -> Self {
        Config {
            wheel: GearConfig {
                teeth: 100,
                mass_kg: 573.55,
                inertia_kgm2: 36.35,
                eccentricity_m: 90e-6,
                bearing_stiffness_npm: [6e8, 9e8, 4.8e8],
            },
            pinion: GearConfig {
                teeth: 25,
                mass_kg: 121.12,
                inertia_kgm2: 0.167,
                eccentricity_m: 90e-6,
                bearing_stiffness_npm: [2e8, 3e8, 1.6e8],
            },
            geometry: GeometryConfig {
                normal_module_m: 7e-3,
                helix_angle_deg: 15.0,
                normal_pressure_angle_deg: 20.0,
                centre_line_angle_deg: 90.0,
                face_width_m: 0.1835,
            },
            mesh: MeshConfig {
                mean_stiffness_npm: 5.52e8,
                damping_ratio: 0.07,
                stiffness: StiffnessModel::Fourier,
                harmonics: 3,
                contact_ratio: ContactRatio::Auto(AutoWord::Auto),
                backlash_m: 50e-6,
                projection: Projection::Seed,
            },
            transmission_error: TransmissionErrorConfig {
                mean_m: 0.0,
                amplitudes_m: vec![10e-6],
                phases_rad: vec![0.0],
            },
            bearings: BearingsConfig {
                damping_ratio: 0.05,
            },
            load: LoadConfig {
                pinion_torque_nm: 234.0,
                gravity_mps2: 9.81,
            },
            operating: OperatingConfig { pinion_rpm: 1015.0 },
            defect: DefectConfig {
                gear: DefectGear::None,
                severity: 0.0,
                tooth: 0,
            },
            sim: SimConfig {
                steps_per_mesh: 512,
                transient_mesh_periods: 600,
                record_mesh_periods: 400,
                characteristic_length_m: 50e-6,
            },
        }
    }

    /// Loads preset → optional TOML file → `section.key=value` overrides, checking every layer.
    pub fn load(
        preset: Preset,
        file: Option<&Path>,
        overrides: &[String],
    ) -> Result<Self, ConfigError> {
        let mut table = preset.config().to_table()?;
        if let Some(path) = file {
            let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
                path: path.display().to_string(),
                source,
            })?;
            let layer: Table = toml::from_str(&text).map_err(|e| ConfigError::Parse {
                origin: path.display().to_string(),
                message: e.to_string(),
            })?;
            merge_file_layer(&mut table, layer)?;
        }
        for assignment in overrides {
            apply_override(&mut table, assignment)?;
        }
        Config::from_checked_table(table)
    }

    /// Parses a whole TOML document over the `paper` defaults (keys it does not name keep them).
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        let mut table = Config::paper().to_table()?;
        let layer: Table = toml::from_str(text).map_err(|e| ConfigError::Parse {
            origin: "TOML text".into(),
            message: e.to_string(),
        })?;
        merge_file_layer(&mut table, layer)?;
        Config::from_checked_table(table)
    }

    /// Applies one `section.key=value` override to this configuration.
    pub fn with_override(&self, assignment: &str) -> Result<Self, ConfigError> {
        self.with_overrides(&[assignment])
    }

    /// Applies several overrides at once; relations between keys are checked after the last.
    pub fn with_overrides<S: AsRef<str>>(&self, assignments: &[S]) -> Result<Self, ConfigError> {
        let mut table = self.to_table()?;
        for assignment in assignments {
            apply_override(&mut table, assignment.as_ref())?;
        }
        Config::from_checked_table(table)
    }

    /// The configuration as a TOML table (the shape of the file format).
    pub fn to_table(&self) -> Result<Table, ConfigError> {
        match Value::try_from(self) {
            Ok(Value::Table(t)) => Ok(t),
            Ok(_) | Err(_) => Err(ConfigError::Internal(
                "configuration does not serialise to a TOML table".into(),
            )),
        }
    }

    /// The configuration as TOML text, in the file format.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise: {e}\n"))
    }

    /// A stable 64-bit FNV-1a hash of the configuration's TOML text, for caches and evidence.
    pub fn hash_hex(&self) -> String {
        let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
        for byte in self.to_toml_string().bytes() {
            hash ^= u64::from(byte);
            hash = hash.wrapping_mul(0x0100_0000_01b3);
        }
        format!("{hash:016x}")
    }

    fn from_checked_table(table: Table) -> Result<Self, ConfigError> {
        let config: Config = Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| ConfigError::Internal(e.to_string()))?;
        config.validate()?;
        Ok(config)
    }

    /// Checks relations between keys that one key's range cannot express.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let te = &self.transmission_error;
        if te.amplitudes_m.len() != te.phases_rad.len() {
            return Err(ConfigError::Invalid {
                key: "transmission_error.phases_rad".into(),
                value: format!("{} phases", te.phases_rad.len()),
                allowed: format!(
                    "one phase per amplitude ({} amplitudes)",
                    te.amplitudes_m.len()
                ),
            });
        }
        let teeth = match self.defect.gear {
            DefectGear::None => u32::MAX,
            DefectGear::Wheel => self.wheel.teeth,
            DefectGear::Pinion => self.pinion.teeth,
        };
        if self.defect.tooth >= teeth {
            return Err(ConfigError::Invalid {
                key: "defect.tooth".into(),
                value: self.defect.tooth.to_string(),
                allowed: format!(
                    "0 ≤ tooth < {teeth} (teeth of the {})",
                    self.defect.gear.as_str()
                ),
            });
        }
        if let ContactRatio::Value(eps) = self.mesh.contact_ratio {
            if !(eps.is_finite() && eps >= 1.0) {
                return Err(ConfigError::Invalid {
                    key: "mesh.contact_ratio".into(),
                    value: eps.to_string(),
                    allowed: "\"auto\" or a number ≥ 1".into(),
                });
            }
        }
        Ok(())
    }
}

/// What a key's value may be.
#[derive(Debug, Clone, Copy)]
pub enum KeyKind {
    /// A finite float in [min, max] (integers are accepted and widened).
    Float { min: f64, max: f64, min_open: bool },
    /// An integer in [min, max].
    Int { min: i64, max: i64 },
    /// Exactly `len` finite floats, each ≥ `min`.
    FloatArray { len: usize, min: f64 },
    /// Any number of finite floats.
    FloatList,
    /// One of the words.
    Word(&'static [&'static str]),
    /// `"auto"` or a float.
    AutoOrFloat,
}

impl KeyKind {
    /// The allowed values, in words.
    pub fn describe(&self) -> String {
        match self {
            KeyKind::Float { min, max, min_open } => {
                let lo = if *min_open { "(" } else { "[" };
                let hi = if max.is_infinite() {
                    "∞)".to_string()
                } else {
                    format!("{max}]")
                };
                format!("a number in {lo}{min}, {hi}")
            }
            KeyKind::Int { min, max } => format!("an integer in [{min}, {max}]"),
            KeyKind::FloatArray { len, min } => format!("an array of {len} numbers ≥ {min}"),
            KeyKind::FloatList => "an array of numbers".into(),
            KeyKind::Word(words) => format!("one of: {}", words.join(", ")),
            KeyKind::AutoOrFloat => "\"auto\" or a number ≥ 1".into(),
        }
    }
}

const POSITIVE: KeyKind = KeyKind::Float {
    min: 0.0,
    max: f64::INFINITY,
    min_open: true,
};
const NON_NEGATIVE: KeyKind = KeyKind::Float {
    min: 0.0,
    max: f64::INFINITY,
    min_open: false,
};
const ANY_FLOAT: KeyKind = KeyKind::Float {
    min: f64::NEG_INFINITY,
    max: f64::INFINITY,
    min_open: false,
};

const GEAR_KEYS: &[(&str, KeyKind)] = &[
    ("teeth", KeyKind::Int { min: 5, max: 1000 }),
    ("mass_kg", POSITIVE),
    ("inertia_kgm2", POSITIVE),
    ("eccentricity_m", NON_NEGATIVE),
    (
        "bearing_stiffness_npm",
        KeyKind::FloatArray { len: 3, min: 1.0 },
    ),
];

/// Every section, its keys and what each may hold: the single description of the file format.
pub const SCHEMA: &[(&str, &[(&str, KeyKind)])] = &[
    ("wheel", GEAR_KEYS),
    ("pinion", GEAR_KEYS),
    (
        "geometry",
        &[
            ("normal_module_m", POSITIVE),
            (
                "helix_angle_deg",
                KeyKind::Float {
                    min: 0.0,
                    max: 45.0,
                    min_open: false,
                },
            ),
            (
                "normal_pressure_angle_deg",
                KeyKind::Float {
                    min: 10.0,
                    max: 35.0,
                    min_open: false,
                },
            ),
            (
                "centre_line_angle_deg",
                KeyKind::Float {
                    min: -360.0,
                    max: 360.0,
                    min_open: false,
                },
            ),
            ("face_width_m", POSITIVE),
        ],
    ),
    (
        "mesh",
        &[
            ("mean_stiffness_npm", POSITIVE),
            (
                "damping_ratio",
                KeyKind::Float {
                    min: 0.0,
                    max: 1.0,
                    min_open: false,
                },
            ),
            (
                "stiffness",
                KeyKind::Word(&["fourier", "rectangular", "helical"]),
            ),
            (
                "harmonics",
                KeyKind::Int {
                    min: 0,
                    max: 10_000,
                },
            ),
            ("contact_ratio", KeyKind::AutoOrFloat),
            ("backlash_m", NON_NEGATIVE),
            ("projection", KeyKind::Word(&["seed", "consistent"])),
        ],
    ),
    (
        "transmission_error",
        &[
            ("mean_m", ANY_FLOAT),
            ("amplitudes_m", KeyKind::FloatList),
            ("phases_rad", KeyKind::FloatList),
        ],
    ),
    (
        "bearings",
        &[(
            "damping_ratio",
            KeyKind::Float {
                min: 0.0,
                max: 1.0,
                min_open: false,
            },
        )],
    ),
    (
        "load",
        &[
            ("pinion_torque_nm", NON_NEGATIVE),
            ("gravity_mps2", ANY_FLOAT),
        ],
    ),
    ("operating", &[("pinion_rpm", POSITIVE)]),
    (
        "defect",
        &[
            ("gear", KeyKind::Word(&["none", "wheel", "pinion"])),
            (
                "severity",
                KeyKind::Float {
                    min: 0.0,
                    max: 0.999_999,
                    min_open: false,
                },
            ),
            ("tooth", KeyKind::Int { min: 0, max: 999 }),
        ],
    ),
    (
        "sim",
        &[
            (
                "steps_per_mesh",
                KeyKind::Int {
                    min: 4,
                    max: 1 << 16,
                },
            ),
            (
                "transient_mesh_periods",
                KeyKind::Int {
                    min: 0,
                    max: 10_000_000,
                },
            ),
            (
                "record_mesh_periods",
                KeyKind::Int {
                    min: 1,
                    max: 10_000_000,
                },
            ),
            ("characteristic_length_m", POSITIVE),
        ],
    ),
];

fn section_keys(section: &str) -> Result<&'static [(&'static str, KeyKind)], ConfigError> {
    SCHEMA
        .iter()
        .find(|(name, _)| *name == section)
        .map(|(_, keys)| *keys)
        .ok_or_else(|| ConfigError::UnknownSection {
            section: section.to_string(),
            allowed: SCHEMA
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", "),
        })
}

fn key_kind(section: &str, key: &str) -> Result<KeyKind, ConfigError> {
    let keys = section_keys(section)?;
    keys.iter()
        .find(|(name, _)| *name == key)
        .map(|(_, kind)| *kind)
        .ok_or_else(|| ConfigError::UnknownKey {
            key: format!("{section}.{key}"),
            allowed: keys.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", "),
        })
}

/// Checks `value` against the key's kind and returns it in canonical form (integers widened to
/// floats where floats are expected).
fn check_value(section: &str, key: &str, value: Value) -> Result<Value, ConfigError> {
    let kind = key_kind(section, key)?;
    let invalid = |value: &Value| ConfigError::Invalid {
        key: format!("{section}.{key}"),
        value: value.to_string(),
        allowed: kind.describe(),
    };
    let as_float = |v: &Value| match v {
        Value::Float(f) => Some(*f),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    let floats = |v: &Value| -> Option<Vec<f64>> {
        v.as_array()?
            .iter()
            .map(as_float)
            .collect::<Option<Vec<_>>>()
    };
    match kind {
        KeyKind::Float { min, max, min_open } => {
            let f = as_float(&value).ok_or_else(|| invalid(&value))?;
            let above = if min_open { f > min } else { f >= min };
            if f.is_finite() && above && f <= max {
                Ok(Value::Float(f))
            } else {
                Err(invalid(&value))
            }
        }
        KeyKind::Int { min, max } => match value {
            Value::Integer(i) if (min..=max).contains(&i) => Ok(value),
            _ => Err(invalid(&value)),
        },
        KeyKind::FloatArray { len, min } => match floats(&value) {
            Some(v) if v.len() == len && v.iter().all(|f| f.is_finite() && *f >= min) => {
                Ok(Value::Array(v.into_iter().map(Value::Float).collect()))
            }
            _ => Err(invalid(&value)),
        },
        KeyKind::FloatList => match floats(&value) {
            Some(v) if v.iter().all(|f| f.is_finite()) => {
                Ok(Value::Array(v.into_iter().map(Value::Float).collect()))
            }
            _ => Err(invalid(&value)),
        },
        KeyKind::Word(words) => match &value {
            Value::String(s) if words.contains(&s.as_str()) => Ok(value),
            _ => Err(invalid(&value)),
        },
        KeyKind::AutoOrFloat => match &value {
            Value::String(s) if s == "auto" => Ok(value),
            _ => match as_float(&value) {
                Some(f) if f.is_finite() && f >= 1.0 => Ok(Value::Float(f)),
                _ => Err(invalid(&value)),
            },
        },
    }
}

fn set_checked(
    table: &mut Table,
    section: &str,
    key: &str,
    value: Value,
) -> Result<(), ConfigError> {
    let value = check_value(section, key, value)?;
    match table.get_mut(section) {
        Some(Value::Table(inner)) => {
            inner.insert(key.to_string(), value);
            Ok(())
        }
        _ => Err(ConfigError::Internal(format!(
            "defaults lack section [{section}]"
        ))),
    }
}

fn merge_file_layer(table: &mut Table, layer: Table) -> Result<(), ConfigError> {
    for (section, body) in layer {
        section_keys(&section)?;
        let Value::Table(body) = body else {
            return Err(ConfigError::Invalid {
                key: section.clone(),
                value: body.to_string(),
                allowed: format!("a table [{section}]"),
            });
        };
        for (key, value) in body {
            set_checked(table, &section, &key, value)?;
        }
    }
    Ok(())
}

/// Parses `section.key=value`; the value is TOML, and a bare word is taken as a string.
fn apply_override(table: &mut Table, assignment: &str) -> Result<(), ConfigError> {
    let malformed = || ConfigError::MalformedOverride {
        text: assignment.to_string(),
    };
    let (path, raw) = assignment.split_once('=').ok_or_else(malformed)?;
    let (section, key) = path.trim().split_once('.').ok_or_else(malformed)?;
    let value = parse_override_value(raw.trim());
    set_checked(table, section.trim(), key.trim(), value)
}

fn parse_override_value(raw: &str) -> Value {
    match toml::from_str::<Table>(&format!("v = {raw}")) {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or_else(|| Value::String(raw.to_string())),
        Err(_) => Value::String(raw.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_through_toml() {
        let text = Config::paper().to_toml_string();
        assert_eq!(Config::from_toml_str(&text).unwrap(), Config::paper());
    }

    #[test]
    fn overrides_take_toml_values_and_bare_words() {
        let c = Config::load(
            Preset::Paper,
            None,
            &[
                "defect.gear=pinion".into(),
                "defect.severity=0.4".into(),
                "transmission_error.amplitudes_m=[8e-6,3e-6]".into(),
                "transmission_error.phases_rad=[0,1]".into(),
                "mesh.contact_ratio=1.5".into(),
                "operating.pinion_rpm=1200".into(),
            ],
        )
        .unwrap();
        assert_eq!(c.defect.gear, DefectGear::Pinion);
        assert_eq!(c.defect.severity, 0.4);
        assert_eq!(c.transmission_error.amplitudes_m, vec![8e-6, 3e-6]);
        assert_eq!(c.transmission_error.phases_rad, vec![0.0, 1.0]);
        assert_eq!(c.mesh.contact_ratio, ContactRatio::Value(1.5));
        assert_eq!(c.operating.pinion_rpm, 1200.0);
    }

    #[test]
    fn rated_preset_sets_the_rated_torque() {
        assert_eq!(Preset::Rated.config().load.pinion_torque_nm, 14.1e3);
        assert!(Preset::parse("nope")
            .unwrap_err()
            .to_string()
            .contains("paper, rated"));
    }

    #[test]
    fn unknown_key_names_the_key_and_the_allowed_ones() {
        let e = Config::load(Preset::Paper, None, &["mesh.stifness=fourier".into()]).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("mesh.stifness"), "{text}");
        assert!(
            text.contains("stiffness") && text.contains("backlash_m"),
            "{text}"
        );
        let e = Config::load(Preset::Paper, None, &["meshh.k=1".into()]).unwrap_err();
        assert!(e.to_string().contains("meshh") && e.to_string().contains("operating"));
    }

    #[test]
    fn bad_values_name_the_key_and_the_allowed_values() {
        let cases = [
            ("mesh.stiffness=square", "fourier, rectangular, helical"),
            ("defect.gear=both", "none, wheel, pinion"),
            ("defect.severity=1.0", "defect.severity"),
            ("operating.pinion_rpm=-5", "operating.pinion_rpm"),
            ("sim.steps_per_mesh=1.5", "an integer"),
            ("wheel.bearing_stiffness_npm=[1e8,2e8]", "array of 3"),
            ("mesh.contact_ratio=fast", "\"auto\" or a number"),
            ("mesh.backlash_m", "section.key=value"),
        ];
        for (set, expect) in cases {
            let text = Config::load(Preset::Paper, None, &[set.into()])
                .unwrap_err()
                .to_string();
            assert!(text.contains(expect), "{set}: {text}");
        }
    }

    #[test]
    fn relations_between_keys_are_checked() {
        let e = Config::load(
            Preset::Paper,
            None,
            &["transmission_error.amplitudes_m=[1e-6,2e-6]".into()],
        )
        .unwrap_err();
        assert!(e.to_string().contains("transmission_error.phases_rad"));
        let e = Config::load(
            Preset::Paper,
            None,
            &["defect.gear=pinion".into(), "defect.tooth=25".into()],
        )
        .unwrap_err();
        assert!(e.to_string().contains("defect.tooth"));
    }

    #[test]
    fn file_layers_are_checked_like_overrides() {
        let e = Config::from_toml_str("[load]\npinion_torque = 5.0\n").unwrap_err();
        assert!(e.to_string().contains("load.pinion_torque"));
        let e = Config::from_toml_str("[mesh]\nharmonics = \"three\"\n").unwrap_err();
        assert!(e.to_string().contains("mesh.harmonics"));
        let e = Config::from_toml_str("[mesh\n").unwrap_err();
        assert!(matches!(e, ConfigError::Parse { .. }));
        let c = Config::from_toml_str("[mesh]\nbacklash_m = 0\n").unwrap();
        assert_eq!(c.mesh.backlash_m, 0.0);
    }

    #[test]
    fn hash_changes_with_the_configuration() {
        let a = Config::paper();
        let b = a.with_override("defect.severity=0.1").unwrap();
        assert_ne!(a.hash_hex(), b.hash_hex());
        assert_eq!(a.hash_hex(), Config::paper().hash_hex());
    }
}
