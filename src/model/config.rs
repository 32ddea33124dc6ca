//! The model configuration: the TOML sections and keys of `gear-model.md`, presets, file loading and
//! `--set section.key=value` overrides.
//!
//! One loader for every command. Loading goes preset → file → overrides, merged as TOML tables,
//! then deserialised once into [`Config`]. Serde is the one description of the format: the structs
//! name the sections and keys (and refuse any other), the enums spell the words, and
//! [`Config::sections`] and the error messages take both from serde. What serde cannot know, the
//! range a number may take, is declared once per key in the `allowed_keys!` list below; relations
//! between keys are [`Config::validate`]. Every error names the key (`section.key`), what was
//! found and what is allowed.

use serde::de::{self, DeserializeOwned, Visitor};
use serde::{Deserialize, Deserializer, Serialize};
use serde_path_to_error::Segment;
use std::fmt;
use std::path::Path;
use std::sync::OnceLock;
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
///
/// `expecting` replaces serde's "did not match any variant of untagged enum" with what is allowed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged, expecting = "\"auto\" or a number ≥ 1")]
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
#[cfg_attr(test, derive(schemars::JsonSchema))]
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

    /// Loads preset → optional TOML file → `section.key=value` overrides, checking the result.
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
            merge_layer(&mut table, layer)?;
        }
        for assignment in overrides {
            apply_override(&mut table, assignment)?;
        }
        Config::from_merged(table)
    }

    /// Parses a whole TOML document over the `paper` defaults (keys it does not name keep them).
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        let mut table = Config::paper().to_table()?;
        let layer: Table = toml::from_str(text).map_err(|e| ConfigError::Parse {
            origin: "TOML text".into(),
            message: e.to_string(),
        })?;
        merge_layer(&mut table, layer)?;
        Config::from_merged(table)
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
        Config::from_merged(table)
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
        fnv1a_hex(&self.to_toml_string())
    }

    /// Every section of the file format with its keys, each sorted by name (a TOML table's order).
    ///
    /// Derived from the `paper` defaults serialised to a TOML table, so it is serde's own view of
    /// the structs: a field added to a struct is a key here without another list to update (a
    /// unit test then asks for its range in `allowed_keys!`).
    pub fn sections() -> &'static [Section] {
        static SECTIONS: OnceLock<Vec<Section>> = OnceLock::new();
        SECTIONS.get_or_init(|| {
            // The defaults always serialise (a unit test says so); were they not to, every error
            // would list no allowed names rather than the loader panicking.
            let table = Config::paper().to_table().unwrap_or_default();
            table
                .iter()
                .map(|(name, body)| Section {
                    name: name.clone(),
                    keys: body
                        .as_table()
                        .map(|t| t.keys().cloned().collect())
                        .unwrap_or_default(),
                })
                .collect()
        })
    }

    /// Deserialises the merged layers once, then checks each key's range, its spelling and the
    /// relations between keys, in that order (each check may rely on the ones before it).
    fn from_merged(table: Table) -> Result<Self, ConfigError> {
        // `toml::Value` deserialises by value; the table is kept to quote what was written.
        let config: Config = serde_path_to_error::deserialize(Value::Table(table.clone()))
            .map_err(|e| deserialise_error(&table, &e))?;
        if let Some(entry) = config.entries().into_iter().find(|e| e.refused.is_some()) {
            let written = written(&table, entry.section, entry.key).map(quote);
            return Err(entry.into_error(written));
        }
        check_spelling(&table, &config)?;
        config.validate()?;
        Ok(config)
    }

    /// Checks every key against its range (the `allowed_keys!` lists), for a configuration built
    /// in code rather than loaded; the loader runs the same check.
    pub fn check_values(&self) -> Result<(), ConfigError> {
        match self.entries().into_iter().find(|e| e.refused.is_some()) {
            Some(entry) => Err(entry.into_error(None)),
            None => Ok(()),
        }
    }

    /// Checks relations between keys that one key's range cannot express.
    ///
    /// Not the ranges of single keys ([`Config::check_values`]): `GearModel::new` calls this on
    /// configurations that code has changed (a speed, a torque), and keeps accepting what it
    /// accepted before. The one range checked here is the contact ratio's, because the model
    /// relies on this check alone for it.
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
        let ratio = self.mesh.contact_ratio;
        if !AutoOrAtLeastOne.allows(&ratio) {
            return Err(ConfigError::Invalid {
                key: "mesh.contact_ratio".into(),
                value: value_text(&ratio),
                allowed: AutoOrAtLeastOne.describe(&ratio),
            });
        }
        Ok(())
    }

    /// Every key with what it allows, section by section.
    fn entries(&self) -> Vec<Entry> {
        let mut walk = Walk::default();
        // `stringify!` makes each section's name the field's, which is serde's name for it.
        macro_rules! walk_sections {
            ($($section:ident),+) => {
                $(
                    walk.section = stringify!($section);
                    self.$section.keys(&mut walk);
                )+
            };
        }
        walk_sections!(
            wheel,
            pinion,
            geometry,
            mesh,
            transmission_error,
            bearings,
            load,
            operating,
            defect,
            sim
        );
        walk.entries
    }

    /// What `section.key` allows, in words, if it is a key.
    fn describe(section: &str, key: &str) -> Option<String> {
        Config::paper()
            .entries()
            .into_iter()
            .find(|e| e.section == section && e.key == key)
            .map(|e| e.allowed)
    }
}

/// One section of the file format and its keys (see [`Config::sections`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Section {
    /// The section's name, `[name]` in a file.
    pub name: String,
    /// Its keys.
    pub keys: Vec<String>,
}

// ---------------------------------------------------------------------------------------------
// What each key allows beyond its type

/// What one key accepts beyond what its type already refuses, and how to say so.
trait Allowed<T> {
    /// Whether `value` is allowed.
    fn allows(&self, value: &T) -> bool;
    /// The allowed values, in words; `value` only lends the shape of its type (an array's length).
    fn describe(&self, value: &T) -> String;
}

/// A finite number from `min` to `max`; `min_open` leaves `min` itself out.
#[derive(Debug, Clone, Copy)]
struct Number {
    min: f64,
    max: f64,
    min_open: bool,
}

impl Number {
    /// Any finite number.
    const ANY: Number = Number::closed(f64::NEG_INFINITY, f64::INFINITY);
    /// A finite number > 0 (masses, stiffnesses, speeds: zero makes the model singular).
    const POSITIVE: Number = Number {
        min: 0.0,
        max: f64::INFINITY,
        min_open: true,
    };
    /// A finite number ≥ 0.
    const NON_NEGATIVE: Number = Number::closed(0.0, f64::INFINITY);

    /// A finite number in [min, max].
    const fn closed(min: f64, max: f64) -> Number {
        Number {
            min,
            max,
            min_open: false,
        }
    }
}

impl Allowed<f64> for Number {
    fn allows(&self, f: &f64) -> bool {
        let above = if self.min_open {
            *f > self.min
        } else {
            *f >= self.min
        };
        f.is_finite() && above && *f <= self.max
    }

    fn describe(&self, _: &f64) -> String {
        let lo = if self.min_open { "(" } else { "[" };
        let hi = if self.max.is_infinite() {
            "∞)".to_string()
        } else {
            format!("{}]", self.max)
        };
        format!("a number in {lo}{}, {hi}", self.min)
    }
}

/// An integer in [min, max].
#[derive(Debug, Clone, Copy)]
struct Integer {
    min: u32,
    max: u32,
}

impl Allowed<u32> for Integer {
    fn allows(&self, i: &u32) -> bool {
        (self.min..=self.max).contains(i)
    }

    fn describe(&self, _: &u32) -> String {
        format!("an integer in [{}, {}]", self.min, self.max)
    }
}

/// An array of finite numbers, each ≥ `min`; a fixed-size array has its type's length too.
#[derive(Debug, Clone, Copy)]
struct Each {
    min: f64,
}

impl Each {
    /// Finite numbers, any number of them.
    const FINITE: Each = Each {
        min: f64::NEG_INFINITY,
    };

    fn allows_all(&self, values: &[f64]) -> bool {
        values.iter().all(|f| f.is_finite() && *f >= self.min)
    }

    fn text(&self, len: Option<usize>) -> String {
        let count = len.map_or(String::new(), |n| format!("{n} "));
        let bound = if self.min == f64::NEG_INFINITY {
            String::new()
        } else {
            format!(" ≥ {}", self.min)
        };
        format!("an array of {count}numbers{bound}")
    }
}

impl<const N: usize> Allowed<[f64; N]> for Each {
    fn allows(&self, values: &[f64; N]) -> bool {
        self.allows_all(values)
    }

    fn describe(&self, _: &[f64; N]) -> String {
        self.text(Some(N))
    }
}

impl Allowed<Vec<f64>> for Each {
    fn allows(&self, values: &Vec<f64>) -> bool {
        self.allows_all(values)
    }

    fn describe(&self, _: &Vec<f64>) -> String {
        self.text(None)
    }
}

/// One of the words of an enum, as serde spells them: deserialisation already refused any other,
/// so this only says which they are.
#[derive(Debug, Clone, Copy)]
struct Words;

impl<E: DeserializeOwned> Allowed<E> for Words {
    fn allows(&self, _: &E) -> bool {
        true
    }

    fn describe(&self, _: &E) -> String {
        format!("one of: {}", variants::<E>().join(", "))
    }
}

/// `"auto"` or a finite number ≥ 1 (a contact ratio below 1 means no continuous contact).
#[derive(Debug, Clone, Copy)]
struct AutoOrAtLeastOne;

impl Allowed<ContactRatio> for AutoOrAtLeastOne {
    fn allows(&self, ratio: &ContactRatio) -> bool {
        match ratio {
            ContactRatio::Auto(_) => true,
            ContactRatio::Value(eps) => eps.is_finite() && *eps >= 1.0,
        }
    }

    fn describe(&self, _: &ContactRatio) -> String {
        "\"auto\" or a number ≥ 1".into()
    }
}

/// One key of a section with what it allows and, if its value is refused, that value.
#[derive(Debug)]
struct Entry {
    section: &'static str,
    key: &'static str,
    allowed: String,
    refused: Option<String>,
}

impl Entry {
    /// The error for a refused value; `written` quotes it as the layers wrote it, if known.
    fn into_error(self, written: Option<String>) -> ConfigError {
        ConfigError::Invalid {
            key: format!("{}.{}", self.section, self.key),
            value: written.or(self.refused).unwrap_or_default(),
            allowed: self.allowed,
        }
    }
}

/// Collects the [`Entry`] of every key (see [`Config::entries`]).
#[derive(Debug, Default)]
struct Walk {
    section: &'static str,
    entries: Vec<Entry>,
}

impl Walk {
    fn key<T: Serialize, R: Allowed<T>>(&mut self, key: &'static str, value: &T, rule: &R) {
        self.entries.push(Entry {
            section: self.section,
            key,
            allowed: rule.describe(value),
            refused: (!rule.allows(value)).then(|| value_text(value)),
        });
    }
}

/// A section struct whose keys have rules.
trait Keys {
    /// Adds every key of the section to `walk`.
    fn keys(&self, walk: &mut Walk);
}

/// `Type { key: rule, … }`: what each key of a section allows. The key's name is the field's
/// (`stringify!`), which is also serde's name for it (no field is renamed), and the compiler
/// checks that each rule fits its field's type; a unit test checks that the keys listed are
/// exactly the keys serde writes.
macro_rules! allowed_keys {
    ($($section:ty { $($key:ident: $rule:expr),+ $(,)? })+) => {
        $(
            impl Keys for $section {
                fn keys(&self, walk: &mut Walk) {
                    $( walk.key(stringify!($key), &self.$key, &$rule); )+
                }
            }
        )+
    };
}

allowed_keys! {
    GearConfig {
        teeth: Integer { min: 5, max: 1000 },
        mass_kg: Number::POSITIVE,
        inertia_kgm2: Number::POSITIVE,
        eccentricity_m: Number::NON_NEGATIVE,
        bearing_stiffness_npm: Each { min: 1.0 },
    }
    GeometryConfig {
        normal_module_m: Number::POSITIVE,
        helix_angle_deg: Number::closed(0.0, 45.0),
        normal_pressure_angle_deg: Number::closed(10.0, 35.0),
        centre_line_angle_deg: Number::closed(-360.0, 360.0),
        face_width_m: Number::POSITIVE,
    }
    MeshConfig {
        mean_stiffness_npm: Number::POSITIVE,
        damping_ratio: Number::closed(0.0, 1.0),
        stiffness: Words,
        harmonics: Integer { min: 0, max: 10_000 },
        contact_ratio: AutoOrAtLeastOne,
        backlash_m: Number::NON_NEGATIVE,
        projection: Words,
    }
    TransmissionErrorConfig {
        mean_m: Number::ANY,
        amplitudes_m: Each::FINITE,
        phases_rad: Each::FINITE,
    }
    BearingsConfig {
        damping_ratio: Number::closed(0.0, 1.0),
    }
    LoadConfig {
        pinion_torque_nm: Number::NON_NEGATIVE,
        gravity_mps2: Number::ANY,
    }
    OperatingConfig {
        pinion_rpm: Number::POSITIVE,
    }
    DefectConfig {
        gear: Words,
        severity: Number::closed(0.0, 0.999_999),
        tooth: Integer { min: 0, max: 999 },
    }
    SimConfig {
        steps_per_mesh: Integer { min: 4, max: 1 << 16 },
        transient_mesh_periods: Integer { min: 0, max: 10_000_000 },
        record_mesh_periods: Integer { min: 1, max: 10_000_000 },
        characteristic_length_m: Number::POSITIVE,
    }
}

/// A value as TOML writes it, for error messages.
fn value_text<T: Serialize>(value: &T) -> String {
    Value::try_from(value).map_or_else(|e| e.to_string(), |v| quote(&v))
}

// ---------------------------------------------------------------------------------------------
// Words of an enum, from serde

/// Why [`VariantProbe`] stopped: the variant names serde asked for, or none.
#[derive(Debug)]
struct Variants(&'static [&'static str]);

impl fmt::Display for Variants {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "variants: {}", self.0.join(", "))
    }
}

impl std::error::Error for Variants {}

impl de::Error for Variants {
    fn custom<T: fmt::Display>(_: T) -> Self {
        Variants(&[])
    }
}

/// A deserialiser with no data: a derived enum asks it for an enum and names its variants (with
/// serde's renames applied), which it hands back as its error.
struct VariantProbe;

impl<'de> Deserializer<'de> for VariantProbe {
    type Error = Variants;

    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Variants> {
        Err(Variants(&[]))
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _: &'static str,
        variants: &'static [&'static str],
        _: V,
    ) -> Result<V::Value, Variants> {
        Err(Variants(variants))
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map struct identifier
        ignored_any
    }
}

/// The words serde accepts for the enum `E` (none if `E` is not a derived enum).
fn variants<E: DeserializeOwned>() -> &'static [&'static str] {
    match E::deserialize(VariantProbe) {
        Err(Variants(words)) => words,
        Ok(_) => &[],
    }
}

// ---------------------------------------------------------------------------------------------
// Layers and errors

/// `value` as written in a file, for error messages (toml's `Display` of a bare date-time
/// shows its serde encoding, `{ "$__toml_private_datetime" = … }`).
fn quote(value: &Value) -> String {
    match value {
        Value::Datetime(d) => d.to_string(),
        other => other.to_string(),
    }
}

/// The value at `section.key` in the merged layers.
fn written<'t>(table: &'t Table, section: &str, key: &str) -> Option<&'t Value> {
    table.get(section)?.as_table()?.get(key)
}

/// Turns serde's error into the loader's: the path says which section and key (the first two
/// names of it; deeper names, such as an array element, belong to that key), the section list
/// says whether they exist, and the key's rule says what it allows.
///
/// Unknown names are recognised by the path, not by parsing serde's message: a name serde
/// stopped at that [`Config::sections`] does not have is the unknown one.
fn deserialise_error(
    table: &Table,
    e: &serde_path_to_error::Error<toml::de::Error>,
) -> ConfigError {
    let names: Vec<&str> = e
        .path()
        .iter()
        .map_while(|segment| match segment {
            Segment::Map { key } => Some(key.as_str()),
            _ => None,
        })
        .collect();
    let serde_says = || {
        let message = e.inner().to_string();
        message.lines().next().unwrap_or_default().to_string()
    };
    let sections = Config::sections();
    let Some(&section) = names.first() else {
        return ConfigError::Internal(format!("the configuration as a whole: {}", serde_says()));
    };
    let Some(known) = sections.iter().find(|s| s.name == section) else {
        return ConfigError::UnknownSection {
            section: section.to_string(),
            allowed: join(sections.iter().map(|s| s.name.as_str())),
        };
    };
    let Some(&key) = names.get(1) else {
        return ConfigError::Invalid {
            key: section.to_string(),
            value: table.get(section).map(quote).unwrap_or_default(),
            allowed: format!("a table [{section}]"),
        };
    };
    if !known.keys.iter().any(|k| k == key) {
        return ConfigError::UnknownKey {
            key: format!("{section}.{key}"),
            allowed: join(known.keys.iter().map(String::as_str)),
        };
    }
    ConfigError::Invalid {
        key: format!("{section}.{key}"),
        value: written(table, section, key).map(quote).unwrap_or_default(),
        allowed: Config::describe(section, key).unwrap_or_else(serde_says),
    }
}

fn join<'a>(names: impl Iterator<Item = &'a str>) -> String {
    names.collect::<Vec<_>>().join(", ")
}

/// Refuses a value that serde accepts in a spelling the file format does not have (an enum word
/// written as a table, `stiffness = { fourier = {} }`, which the TOML deserialiser takes as that
/// word): every key must read as the configuration writes it back. Integers where numbers are
/// expected are the one difference allowed.
fn check_spelling(table: &Table, config: &Config) -> Result<(), ConfigError> {
    let canonical = config.to_table()?;
    for (section, body) in &canonical {
        for (key, value) in body.as_table().into_iter().flatten() {
            let Some(raw) = written(table, section, key) else {
                continue;
            };
            if !same_value(raw, value) {
                return Err(ConfigError::Invalid {
                    key: format!("{section}.{key}"),
                    value: quote(raw),
                    allowed: Config::describe(section, key)
                        .unwrap_or_else(|| format!("a value written as {value}")),
                });
            }
        }
    }
    Ok(())
}

/// Whether `raw` (as written) and `canonical` (as serialised) are the same value.
fn same_value(raw: &Value, canonical: &Value) -> bool {
    match (raw, canonical) {
        (Value::Integer(i), Value::Float(f)) => *i as f64 == *f,
        (Value::Float(a), Value::Float(b)) => a == b || (a.is_nan() && b.is_nan()),
        (Value::Array(a), Value::Array(b)) => {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| same_value(x, y))
        }
        (a, b) => a == b,
    }
}

/// Merges one layer (a file, or one override) over `table`, key by key within each section.
///
/// Names are not checked here: an unknown one is kept, and deserialisation names it. What is
/// checked is the one thing serde would let through: a known section given as something other
/// than a table (derived structs also deserialise from an array of their values, in order).
fn merge_layer(table: &mut Table, layer: Table) -> Result<(), ConfigError> {
    for (section, body) in layer {
        match (table.get_mut(&section), body) {
            (Some(Value::Table(base)), Value::Table(body)) => base.extend(body),
            (Some(_), body) => {
                return Err(ConfigError::Invalid {
                    allowed: format!("a table [{section}]"),
                    key: section,
                    value: quote(&body),
                })
            }
            (None, body) => {
                table.insert(section, body);
            }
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
    let body = Table::from_iter([(key.trim().to_string(), value)]);
    merge_layer(
        table,
        Table::from_iter([(section.trim().to_string(), Value::Table(body))]),
    )
}

fn parse_override_value(raw: &str) -> Value {
    match toml::from_str::<Table>(&format!("v = {raw}")) {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or_else(|| Value::String(raw.to_string())),
        Err(_) => Value::String(raw.to_string()),
    }
}

/// The 64-bit FNV-1a hash of `text` as 16 hex digits: stable across runs and platforms, for
/// cache keys (not for security).
pub fn fnv1a_hex(text: &str) -> String {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in text.bytes() {
        hash ^= u64::from(byte);
        hash = hash.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{hash:016x}")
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

    /// The message of the error that loading `overrides` over `paper` gives.
    fn refusal(overrides: &[&str]) -> ConfigError {
        let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        Config::load(Preset::Paper, None, &overrides).unwrap_err()
    }

    #[test]
    fn sections_are_serdes_view_of_the_structs() {
        let sections = Config::sections();
        assert_eq!(sections.len(), 10);
        let mesh = sections.iter().find(|s| s.name == "mesh").unwrap();
        assert_eq!(
            mesh.keys,
            [
                "backlash_m",
                "contact_ratio",
                "damping_ratio",
                "harmonics",
                "mean_stiffness_npm",
                "projection",
                "stiffness"
            ]
        );
    }

    #[test]
    fn every_key_serde_knows_has_a_rule_and_no_other() {
        let mut ruled: Vec<String> = Config::paper()
            .entries()
            .iter()
            .map(|e| format!("{}.{}", e.section, e.key))
            .collect();
        let mut known: Vec<String> = Config::sections()
            .iter()
            .flat_map(|s| s.keys.iter().map(move |k| format!("{}.{k}", s.name)))
            .collect();
        ruled.sort();
        known.sort();
        assert_eq!(ruled, known);
        Config::paper().check_values().unwrap();
        Preset::Rated.config().check_values().unwrap();
    }

    #[test]
    fn enum_words_come_from_serde() {
        assert_eq!(
            variants::<StiffnessModel>(),
            ["fourier", "rectangular", "helical"]
        );
        assert_eq!(variants::<Projection>(), ["seed", "consistent"]);
        assert_eq!(variants::<DefectGear>(), ["none", "wheel", "pinion"]);
        assert!(variants::<f64>().is_empty());
    }

    #[test]
    fn an_unknown_key_lists_the_keys_of_its_section() {
        match refusal(&["sim.stepz=3"]) {
            ConfigError::UnknownKey { key, allowed } => {
                assert_eq!(key, "sim.stepz");
                assert_eq!(
                    allowed,
                    "characteristic_length_m, record_mesh_periods, steps_per_mesh, \
                     transient_mesh_periods"
                );
            }
            other => panic!("{other}"),
        }
        match Config::from_toml_str("[wheel]\nteeth = 90\nmas_kg = 1.0\n").unwrap_err() {
            ConfigError::UnknownKey { key, allowed } => {
                assert_eq!(key, "wheel.mas_kg");
                assert!(allowed.contains("mass_kg") && allowed.contains("teeth"));
            }
            other => panic!("{other}"),
        }
    }

    #[test]
    fn an_unknown_section_lists_the_sections() {
        for e in [
            refusal(&["meshh.stiffness=fourier"]),
            Config::from_toml_str("[meshh]\nstiffness = \"fourier\"\n").unwrap_err(),
            Config::from_toml_str("meshh = 1\n").unwrap_err(),
        ] {
            match e {
                ConfigError::UnknownSection { section, allowed } => {
                    assert_eq!(section, "meshh");
                    assert!(allowed.contains("mesh") && allowed.contains("transmission_error"));
                }
                other => panic!("{other}"),
            }
        }
    }

    #[test]
    fn a_wrong_word_lists_the_words() {
        for set in [
            "mesh.projection=exact",
            "mesh.projection=3",
            "mesh.projection=[]",
        ] {
            assert_eq!(
                refusal(&[set]).to_string(),
                format!(
                    "invalid value for `mesh.projection`: {}; allowed: one of: seed, consistent",
                    parse_override_value(set.split_once('=').unwrap().1)
                ),
                "{set}"
            );
        }
    }

    #[test]
    fn an_out_of_range_value_names_the_key_and_the_range() {
        let cases = [
            (
                "geometry.helix_angle_deg=50",
                "invalid value for `geometry.helix_angle_deg`: 50; allowed: a number in [0, 45]",
            ),
            (
                "wheel.mass_kg=0",
                "invalid value for `wheel.mass_kg`: 0; allowed: a number in (0, ∞)",
            ),
            (
                "pinion.teeth=4",
                "invalid value for `pinion.teeth`: 4; allowed: an integer in [5, 1000]",
            ),
            (
                "pinion.bearing_stiffness_npm=[1e8, 0.5, 1e8]",
                "invalid value for `pinion.bearing_stiffness_npm`: [100000000.0, 0.5, 100000000.0]; \
                 allowed: an array of 3 numbers ≥ 1",
            ),
            (
                "transmission_error.mean_m=nan",
                "invalid value for `transmission_error.mean_m`: nan; allowed: a number in [-inf, ∞)",
            ),
            (
                "load.gravity_mps2=inf",
                "invalid value for `load.gravity_mps2`: inf; allowed: a number in [-inf, ∞)",
            ),
            (
                "mesh.contact_ratio=0.5",
                "invalid value for `mesh.contact_ratio`: 0.5; allowed: \"auto\" or a number ≥ 1",
            ),
        ];
        for (set, expect) in cases {
            assert_eq!(refusal(&[set]).to_string(), expect, "{set}");
        }
    }

    #[test]
    fn a_wrong_type_names_the_key_what_was_found_and_what_is_allowed() {
        let cases = [
            (
                "operating.pinion_rpm=fast",
                "invalid value for `operating.pinion_rpm`: \"fast\"; allowed: a number in (0, ∞)",
            ),
            (
                "sim.steps_per_mesh=4294967296",
                "invalid value for `sim.steps_per_mesh`: 4294967296; allowed: an integer in [4, 65536]",
            ),
            (
                "defect.tooth=-1",
                "invalid value for `defect.tooth`: -1; allowed: an integer in [0, 999]",
            ),
            (
                "transmission_error.phases_rad=0",
                "invalid value for `transmission_error.phases_rad`: 0; allowed: an array of numbers",
            ),
            (
                "mesh.contact_ratio=true",
                "invalid value for `mesh.contact_ratio`: true; allowed: \"auto\" or a number ≥ 1",
            ),
        ];
        for (set, expect) in cases {
            assert_eq!(refusal(&[set]).to_string(), expect, "{set}");
        }
        let e = Config::from_toml_str("[mesh]\nharmonics = 1979-05-27\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid value for `mesh.harmonics`: 1979-05-27; allowed: an integer in [0, 10000]"
        );
    }

    #[test]
    fn an_error_deep_in_a_value_names_its_key() {
        let e = refusal(&["wheel.bearing_stiffness_npm=[1e8, \"a\", 1e8]"]);
        assert_eq!(
            e.to_string(),
            "invalid value for `wheel.bearing_stiffness_npm`: [100000000.0, \"a\", 100000000.0]; \
             allowed: an array of 3 numbers ≥ 1"
        );
        let e = Config::from_toml_str("[transmission_error]\namplitudes_m = [1e-6, [2e-6]]\n")
            .unwrap_err();
        assert!(
            e.to_string()
                .starts_with("invalid value for `transmission_error.amplitudes_m`"),
            "{e}"
        );
        let e = Config::from_toml_str("[mesh.sub]\nx = 1\n").unwrap_err();
        assert!(
            matches!(&e, ConfigError::UnknownKey { key, .. } if key == "mesh.sub"),
            "{e}"
        );
        let e = refusal(&["mesh.sub.x=1"]);
        assert!(
            matches!(&e, ConfigError::UnknownKey { key, .. } if key == "mesh.sub.x"),
            "{e}"
        );
    }

    #[test]
    fn only_the_file_formats_spellings_are_accepted() {
        let e = Config::from_toml_str("[mesh]\nstiffness = { fourier = {} }\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid value for `mesh.stiffness`: { fourier = {} }; \
             allowed: one of: fourier, rectangular, helical"
        );
        let e = Config::from_toml_str(
            "mesh = [5.52e8, 0.07, \"fourier\", 3, \"auto\", 5e-5, \"seed\"]\n",
        )
        .unwrap_err();
        assert!(e.to_string().contains("a table [mesh]"), "{e}");
        let c = Config::from_toml_str("[operating]\npinion_rpm = 1200\n").unwrap();
        assert_eq!(c.operating.pinion_rpm, 1200.0);
    }

    #[test]
    fn hash_changes_with_the_configuration() {
        let a = Config::paper();
        let b = a.with_override("defect.severity=0.1").unwrap();
        assert_ne!(a.hash_hex(), b.hash_hex());
        assert_eq!(a.hash_hex(), Config::paper().hash_hex());
    }
}
