//! Drivetrain description: shafts, gear stages (parallel and planetary), rolling-element
//! bearings and a tachometer, read from a TOML file (`--gearbox FILE.toml`), with the shaft speeds
//! and the characteristic frequencies a condition-monitoring system looks for.
//!
//! # File format
//!
//! ```toml
//! twin_stage = "stage 1"          # optional: the stage the digital twin models
//!
//! [[shafts]]
//! name = "input"
//! [[shafts]]
//! name = "idler"
//! [[shafts]]
//! name = "output"
//!
//! [[stages]]
//! name = "stage 1"
//! kind = "parallel"               # optional, the default
//! pinion = { name = "input pinion 32T", shaft = "input", teeth = 32 }
//! wheel = { name = "idler gear 96T", shaft = "idler", teeth = 96 }
//!
//! [[stages]]
//! name = "stage 2"
//! pinion = { name = "idler pinion 48T", shaft = "idler", teeth = 48 }
//! wheel = { name = "output gear 80T", shaft = "output", teeth = 80 }
//!
//! [[bearings]]                    # optional, any number
//! name = "input shaft, input side"
//! shaft = "input"
//! balls = 8
//! ball_diameter_m = 0.0079375
//! pitch_diameter_m = 0.0335026
//! contact_angle_deg = 0.0         # optional, default 0
//!
//! [tach]                          # optional
//! shaft = "input"
//! pulses_per_rev = 10
//! ```
//!
//! A planetary stage (the fixed member's `shaft` may be left out; the planet has no shaft of its
//! own, it turns on the carrier; `fixed` defaults to `"ring"`):
//!
//! ```toml
//! [[stages]]
//! name = "planetary"
//! kind = "planetary"
//! sun = { name = "sun 21T", shaft = "sun shaft", teeth = 21 }
//! planet = { name = "planet 39T", teeth = 39 }
//! ring = { name = "ring 99T", teeth = 99 }
//! carrier = { name = "carrier", shaft = "rotor" }
//! planets = 3
//! fixed = "ring"                  # ring | sun | carrier
//! ```
//!
//! Rules (each violation is a [`DrivetrainError`] naming the key, the stage or gear and what is
//! allowed): unknown keys are rejected; shaft, stage, gear and bearing names are unique; every
//! gear has at least 3 teeth; a planetary ring has more teeth than its sun (ring = sun + 2·planet
//! is *not* required: profile shift exists); every shaft named by a gear, bearing or the tach is
//! declared in `[[shafts]]`; every shaft is connected to the reference shaft by some chain of
//! stages (or held still by a fixed planetary member); `pulses_per_rev ≥ 1`; bearing diameters are
//! positive with ball < pitch diameter and `0 ≤ contact_angle_deg < 90`.
//!
//! # Kinematics
//!
//! The *reference shaft* is the tach's shaft when there is a `[tach]`, else the first shaft.
//! Every shaft speed is a fixed ratio to the reference speed, found by a graph traversal from the
//! reference (see [`kinematics`]): a parallel stage gives f_wheel = f_pinion·Z_pinion/Z_wheel, a
//! planetary stage the Willis equation (see [`planetary`]). A shaft reached along two paths at
//! different speeds is an error naming both paths. Speeds are reported as magnitudes (Hz).
//!
//! # Twin stage
//!
//! The digital twin models one parallel gear pair: `twin_stage` when given (it must name a
//! parallel stage), else the parallel stage whose pinion turns fastest (the first such stage on a
//! tie). A drivetrain without parallel stages has no twin stage.

pub mod bearing;
mod file;
pub mod kinematics;
pub mod planetary;

pub use bearing::{Bearing, BearingFrequencies};
pub use planetary::{PlanetaryMember, PlanetaryStage};

use serde::{Deserialize, Serialize};
use std::path::Path;
use thiserror::Error;

/// Everything that can go wrong when reading or building a [`Drivetrain`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DrivetrainError {
    /// The file could not be read.
    #[error("cannot read drivetrain file `{path}`: {reason}")]
    Read {
        /// The file.
        path: String,
        /// The operating-system error.
        reason: String,
    },
    /// An error inside a named file.
    #[error("drivetrain file `{path}`: {inner}")]
    InFile {
        /// The file.
        path: String,
        /// What is wrong in it.
        inner: Box<DrivetrainError>,
    },
    /// The text is not valid TOML or does not have the expected shape (unknown key, wrong type,
    /// missing key); the message names the key.
    #[error("invalid drivetrain TOML: {0}")]
    Toml(String),
    /// A value out of its domain or an inconsistent description.
    #[error("{context}: {reason}")]
    Invalid {
        /// Where: the key, stage, gear or bearing.
        context: String,
        /// What is wrong and what is allowed.
        reason: String,
    },
    /// A shaft name that `[[shafts]]` does not declare.
    #[error("{context}: unknown shaft `{name}`; declared shafts: {declared}")]
    UnknownShaft {
        /// Where the name appears.
        context: String,
        /// The unknown name.
        name: String,
        /// The declared shafts, as a list.
        declared: String,
    },
    /// Two shafts, stages, gears or bearings with the same name.
    #[error("duplicate {what} name `{name}`: {what} names must be unique")]
    Duplicate {
        /// `shaft`, `stage`, `gear` or `bearing`.
        what: &'static str,
        /// The repeated name.
        name: String,
    },
    /// Shafts that no chain of stages connects to the reference shaft.
    #[error("shaft(s) {shafts} not connected to the reference shaft `{reference}` by any stage")]
    Unconnected {
        /// The unconnected shafts, as a list.
        shafts: String,
        /// The reference shaft.
        reference: String,
    },
    /// A shaft reached along two paths at different speeds (relative difference > 1e-9).
    #[error(
        "shaft `{shaft}`: {first_ratio} × reference speed via {first_path} \
         but {second_ratio} × via {second_path}"
    )]
    Inconsistent {
        /// The shaft.
        shaft: String,
        /// Speed ratio (magnitude) along the first path.
        first_ratio: f64,
        /// The first path.
        first_path: String,
        /// Speed ratio (magnitude) along the second path.
        second_ratio: f64,
        /// The second path.
        second_path: String,
    },
}

/// A shaft of the drivetrain.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Shaft {
    /// Its unique name.
    pub name: String,
}

/// A gear: name, number of teeth and the shaft it is fixed to (`None` for a planet, which turns on
/// the carrier, and for a fixed planetary member without a shaft).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Gear {
    /// Its unique name.
    pub name: String,
    /// Number of teeth Z (≥ 3).
    pub teeth: usize,
    /// The shaft it is keyed to.
    pub shaft: Option<String>,
}

/// The gears of a stage.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Gearing {
    /// A parallel-axis external gear pair: f_wheel = f_pinion·Z_pinion/Z_wheel.
    Parallel {
        /// The driving (or, in a speed increaser, driven) smaller gear; its shaft is set.
        pinion: Gear,
        /// The mating gear; its shaft is set.
        wheel: Gear,
    },
    /// A planetary (epicyclic) stage.
    Planetary(PlanetaryStage),
}

/// Which kind a stage is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StageKind {
    /// A parallel-axis pair.
    Parallel,
    /// A planetary stage.
    Planetary,
}

/// A gear stage.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stage {
    /// Its unique name.
    pub name: String,
    /// Its gears.
    pub gearing: Gearing,
}

impl Stage {
    /// Parallel or planetary.
    pub fn kind(&self) -> StageKind {
        match self.gearing {
            Gearing::Parallel { .. } => StageKind::Parallel,
            Gearing::Planetary(_) => StageKind::Planetary,
        }
    }

    /// `(pinion, wheel)` of a parallel stage, `None` for a planetary one.
    pub fn pair(&self) -> Option<(&Gear, &Gear)> {
        match &self.gearing {
            Gearing::Parallel { pinion, wheel } => Some((pinion, wheel)),
            Gearing::Planetary(_) => None,
        }
    }
}

/// The tachometer: the shaft it watches and its pulses per revolution (≥ 1).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Tach {
    /// The shaft it watches (the reference shaft).
    pub shaft: String,
    /// Pulses per shaft revolution.
    pub pulses_per_rev: u32,
}

/// The role a gear plays in its stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GearRole {
    /// Parallel stage, smaller gear.
    Pinion,
    /// Parallel stage, mating gear.
    Wheel,
    /// Planetary sun.
    Sun,
    /// Planetary planet (one of `planets` identical ones).
    Planet,
    /// Planetary ring (annulus).
    Ring,
}

/// One gear of the drivetrain, as [`Drivetrain::gears`] lists them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GearRef {
    /// Gear name.
    pub name: String,
    /// Number of teeth.
    pub teeth: usize,
    /// Its shaft (`None` for a planet or a fixed member without a shaft).
    pub shaft: Option<String>,
    /// The stage it belongs to.
    pub stage: String,
    /// Its role in the stage.
    pub role: GearRole,
}

/// A shaft's speed (magnitude).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShaftSpeed {
    /// Shaft name.
    pub name: String,
    /// Rotation frequency (Hz).
    pub speed_hz: f64,
}

/// Frequencies of one gear of a stage.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GearFrequencies {
    /// Gear name.
    pub name: String,
    /// Its role.
    pub role: GearRole,
    /// Its shaft (`None` for a planet or a fixed member without a shaft).
    pub shaft: Option<String>,
    /// Number of teeth.
    pub teeth: usize,
    /// Its shaft's speed (Hz); for a planet its spin relative to the carrier, f_mesh/Z_planet.
    pub shaft_hz: f64,
    /// Repetition frequency of a local tooth fault (Hz): the shaft speed for a parallel gear;
    /// N·f_mesh/Z_s (sun), f_mesh/Z_p (planet, a fault on one flank, meeting the sun *or* the
    /// ring), N·f_mesh/Z_r (ring) for a planetary stage (see [`planetary`]).
    pub fault_frequency_hz: f64,
    /// Planet only: 2·f_mesh/Z_p, a fault that meets both the sun and the ring (e.g. a crack
    /// through the tooth, or a flank fault seen on both meshes).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub both_flanks_fault_frequency_hz: Option<f64>,
}

/// Characteristic frequencies of one stage.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StageFrequencies {
    /// Stage name.
    pub name: String,
    /// Parallel or planetary.
    pub kind: StageKind,
    /// Gear-mesh frequency (Hz): Z_p·f_p (parallel); Z_r·|f_r − f_c| = Z_s·|f_s − f_c| (planetary).
    pub mesh_frequency_hz: f64,
    /// Carrier speed (Hz), planetary stages only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub carrier_hz: Option<f64>,
    /// Number of planets, planetary stages only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub planets: Option<usize>,
    /// Per gear (pinion, wheel or sun, planet, ring).
    pub gears: Vec<GearFrequencies>,
}

/// A validated drivetrain with its speed ratios.
#[derive(Debug, Clone, PartialEq)]
pub struct Drivetrain {
    shafts: Vec<Shaft>,
    stages: Vec<Stage>,
    bearings: Vec<Bearing>,
    tach: Option<Tach>,
    reference: usize,
    twin_stage: Option<usize>,
    /// Signed speed of every shaft divided by the reference speed (file order).
    ratios: Vec<f64>,
}

/// The parts of a drivetrain before kinematics (validated one by one).
pub(crate) struct Parts {
    pub shafts: Vec<Shaft>,
    pub stages: Vec<Stage>,
    pub bearings: Vec<Bearing>,
    pub tach: Option<Tach>,
    pub twin_stage: Option<String>,
}

impl Drivetrain {
    /// Parses and validates a drivetrain description (format: see the [module docs](self)).
    pub fn from_toml_str(text: &str) -> Result<Drivetrain, DrivetrainError> {
        file::parse(text)
    }

    /// Reads [`Drivetrain::from_toml_str`] from a file; every error names the file.
    pub fn load(path: &Path) -> Result<Drivetrain, DrivetrainError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| DrivetrainError::Read {
            path: shown.clone(),
            reason: e.to_string(),
        })?;
        Self::from_toml_str(&text).map_err(|e| DrivetrainError::InFile {
            path: shown,
            inner: Box::new(e),
        })
    }

    /// The command-line shorthand: one parallel stage `stage` with gears `pinion {Z}T` on shaft
    /// `pinion shaft` (the reference) and `wheel {Z}T` on `wheel shaft`, no bearings, no tach.
    /// Tooth counts are not checked (0 teeth give a non-finite ratio); see
    /// [`Drivetrain::try_one_stage`].
    pub fn one_stage(pinion_teeth: usize, wheel_teeth: usize) -> Drivetrain {
        let gear = |role: &str, teeth: usize| Gear {
            name: format!("{role} {teeth}T"),
            teeth,
            shaft: Some(format!("{role} shaft")),
        };
        let stage = Stage {
            name: "stage".to_string(),
            gearing: Gearing::Parallel {
                pinion: gear("pinion", pinion_teeth),
                wheel: gear("wheel", wheel_teeth),
            },
        };
        let shaft = |name: &str| Shaft {
            name: name.to_string(),
        };
        Drivetrain {
            shafts: vec![shaft("pinion shaft"), shaft("wheel shaft")],
            stages: vec![stage],
            bearings: Vec::new(),
            tach: None,
            reference: 0,
            twin_stage: Some(0),
            // Signed like `kinematics::solve`: an external mesh reverses the direction.
            ratios: vec![1.0, -(pinion_teeth as f64) / wheel_teeth as f64],
        }
    }

    /// [`Drivetrain::one_stage`] with the tooth counts validated (each ≥ 3).
    pub fn try_one_stage(
        pinion_teeth: usize,
        wheel_teeth: usize,
    ) -> Result<Drivetrain, DrivetrainError> {
        for (role, teeth) in [("pinion", pinion_teeth), ("wheel", wheel_teeth)] {
            file::check_teeth(
                &format!("stage `stage`, {role} `{role} {teeth}T`"),
                teeth as i64,
            )?;
        }
        Ok(Self::one_stage(pinion_teeth, wheel_teeth))
    }

    /// Sets (or replaces) the tach, which makes `shaft` the reference shaft.
    pub fn with_tach(
        self,
        shaft: &str,
        pulses_per_rev: u32,
    ) -> Result<Drivetrain, DrivetrainError> {
        let names = self.shaft_names();
        file::check_shaft("tach.shaft", shaft, &names)?;
        file::check_pulses(i64::from(pulses_per_rev))?;
        Self::assemble(Parts {
            tach: Some(Tach {
                shaft: shaft.to_string(),
                pulses_per_rev,
            }),
            twin_stage: self.twin_stage.map(|i| self.stages[i].name.clone()),
            shafts: self.shafts,
            stages: self.stages,
            bearings: self.bearings,
        })
    }

    /// Computes the speed ratios and resolves the twin stage of validated parts.
    pub(crate) fn assemble(parts: Parts) -> Result<Drivetrain, DrivetrainError> {
        let reference = match &parts.tach {
            Some(t) => parts.shafts.iter().position(|s| s.name == t.shaft),
            None => Some(0),
        }
        .filter(|&i| i < parts.shafts.len())
        .ok_or_else(|| DrivetrainError::Invalid {
            context: "`shafts`".to_string(),
            reason: "at least one shaft is needed (and the tach shaft must be one)".to_string(),
        })?;
        let ratios = kinematics::solve(&parts.shafts, &parts.stages, reference)?;
        let mut drivetrain = Drivetrain {
            shafts: parts.shafts,
            stages: parts.stages,
            bearings: parts.bearings,
            tach: parts.tach,
            reference,
            twin_stage: None,
            ratios,
        };
        drivetrain.twin_stage = drivetrain.resolve_twin_stage(parts.twin_stage.as_deref())?;
        Ok(drivetrain)
    }

    /// The named parallel stage, or the parallel stage whose pinion turns fastest.
    fn resolve_twin_stage(&self, name: Option<&str>) -> Result<Option<usize>, DrivetrainError> {
        let Some(name) = name else {
            return Ok(self.fastest_parallel_stage());
        };
        let parallel: Vec<&str> = self
            .stages
            .iter()
            .filter(|s| s.kind() == StageKind::Parallel)
            .map(|s| s.name.as_str())
            .collect();
        let found = self.stages.iter().position(|s| s.name == name);
        match found {
            Some(i) if self.stages[i].kind() == StageKind::Parallel => Ok(Some(i)),
            _ => Err(DrivetrainError::Invalid {
                context: format!("`twin_stage = \"{name}\"`"),
                reason: format!(
                    "the twin models a parallel stage; parallel stages: {}",
                    list(&parallel)
                ),
            }),
        }
    }

    fn fastest_parallel_stage(&self) -> Option<usize> {
        let mut best: Option<(usize, f64)> = None;
        for (i, stage) in self.stages.iter().enumerate() {
            let Some((pinion, _)) = stage.pair() else {
                continue;
            };
            let speed = self.gear_ratio(pinion);
            if best.is_none_or(|(_, b)| speed > b) {
                best = Some((i, speed));
            }
        }
        best.map(|(i, _)| i)
    }

    /// The shafts, in file order.
    pub fn shafts(&self) -> &[Shaft] {
        &self.shafts
    }

    /// The stages, in file order.
    pub fn stages(&self) -> &[Stage] {
        &self.stages
    }

    /// The bearings, in file order.
    pub fn bearings(&self) -> &[Bearing] {
        &self.bearings
    }

    /// The tach, if any.
    pub fn tach(&self) -> Option<&Tach> {
        self.tach.as_ref()
    }

    /// The reference shaft: the tach's shaft, else the first shaft.
    pub fn reference_shaft(&self) -> &str {
        &self.shafts[self.reference].name
    }

    /// The stage the twin models (see the [module docs](self)); `None` without parallel stages.
    pub fn twin_stage(&self) -> Option<&Stage> {
        self.twin_stage.map(|i| &self.stages[i])
    }

    /// Every gear, stage by stage in file order (pinion, wheel; or sun, planet, ring).
    pub fn gears(&self) -> Vec<GearRef> {
        self.stages.iter().flat_map(stage_gears).collect()
    }

    /// Speed of shaft `name` divided by the reference speed (magnitude); `None` for an unknown
    /// shaft.
    pub fn shaft_ratio(&self, name: &str) -> Option<f64> {
        let i = self.shafts.iter().position(|s| s.name == name)?;
        Some(self.ratios[i].abs())
    }

    /// Every shaft's speed (Hz, magnitude) when the reference shaft turns at `reference_hz`, in
    /// file order.
    pub fn shaft_speeds_hz(&self, reference_hz: f64) -> Vec<ShaftSpeed> {
        self.shafts
            .iter()
            .zip(&self.ratios)
            .map(|(s, r)| ShaftSpeed {
                name: s.name.clone(),
                speed_hz: (r * reference_hz).abs(),
            })
            .collect()
    }

    /// Mesh and local-fault frequencies of every stage at reference speed `reference_hz`.
    pub fn stage_frequencies(&self, reference_hz: f64) -> Vec<StageFrequencies> {
        let speed = |shaft: &str| self.signed_speed_hz(shaft, reference_hz);
        self.stages
            .iter()
            .map(|stage| match &stage.gearing {
                Gearing::Parallel { pinion, wheel } => {
                    kinematics::parallel_frequencies(&stage.name, pinion, wheel, &speed)
                }
                Gearing::Planetary(p) => p.frequencies(&stage.name, &speed),
            })
            .collect()
    }

    /// Bearing defect frequencies (FTF, BPFO, BPFI, BSF) of every bearing at reference speed
    /// `reference_hz` (see [`Bearing::frequencies`]).
    pub fn bearing_frequencies(&self, reference_hz: f64) -> Vec<BearingFrequencies> {
        self.bearings
            .iter()
            .map(|b| b.frequencies(self.signed_speed_hz(&b.shaft, reference_hz).abs()))
            .collect()
    }

    /// Signed speed (Hz) of a shaft; 0 for an unknown shaft or none.
    fn signed_speed_hz(&self, shaft: &str, reference_hz: f64) -> f64 {
        let i = self.shafts.iter().position(|s| s.name == shaft);
        i.map_or(0.0, |i| self.ratios[i] * reference_hz)
    }

    fn gear_ratio(&self, gear: &Gear) -> f64 {
        gear.shaft
            .as_deref()
            .and_then(|s| self.shaft_ratio(s))
            .unwrap_or(0.0)
    }

    fn shaft_names(&self) -> Vec<&str> {
        self.shafts.iter().map(|s| s.name.as_str()).collect()
    }
}

/// The gears of one stage as [`GearRef`]s.
fn stage_gears(stage: &Stage) -> Vec<GearRef> {
    let make = |gear: &Gear, role: GearRole| GearRef {
        name: gear.name.clone(),
        teeth: gear.teeth,
        shaft: gear.shaft.clone(),
        stage: stage.name.clone(),
        role,
    };
    match &stage.gearing {
        Gearing::Parallel { pinion, wheel } => {
            vec![make(pinion, GearRole::Pinion), make(wheel, GearRole::Wheel)]
        }
        Gearing::Planetary(p) => vec![
            make(&p.sun, GearRole::Sun),
            make(&p.planet, GearRole::Planet),
            make(&p.ring, GearRole::Ring),
        ],
    }
}

/// `` `a`, `b`, `c` `` (or `(none)`), for error messages.
pub(crate) fn list(names: &[&str]) -> String {
    if names.is_empty() {
        return "(none)".to_string();
    }
    let quoted: Vec<String> = names.iter().map(|n| format!("`{n}`")).collect();
    quoted.join(", ")
}
