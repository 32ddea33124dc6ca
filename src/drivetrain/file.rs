//! The TOML drivetrain file (format: see the [module docs](super)) and its validation.
//!
//! The file is first read into `Raw*` structs (serde, `deny_unknown_fields`, so that an unknown
//! key is an error naming it), then checked value by value; every error names the key, the stage
//! or gear, and what is allowed.

use super::planetary::{Carrier, PlanetaryMember, PlanetaryStage};
use super::{list, Bearing, Drivetrain, DrivetrainError, Gear, Gearing, Parts, Shaft, Stage, Tach};
use serde::Deserialize;
use std::collections::HashSet;

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDrivetrain {
    twin_stage: Option<String>,
    shafts: Vec<RawShaft>,
    #[serde(default)]
    stages: Vec<RawStage>,
    #[serde(default)]
    bearings: Vec<RawBearing>,
    tach: Option<RawTach>,
}

/// `[[shafts]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawShaft {
    name: String,
}

/// `[[stages]]`: the keys of both kinds; which ones are allowed depends on `kind`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStage {
    name: String,
    kind: Option<String>,
    pinion: Option<RawGear>,
    wheel: Option<RawGear>,
    sun: Option<RawGear>,
    planet: Option<RawGear>,
    ring: Option<RawGear>,
    carrier: Option<RawGear>,
    planets: Option<i64>,
    fixed: Option<String>,
}

/// A gear (or the carrier) inline table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGear {
    name: Option<String>,
    shaft: Option<String>,
    teeth: Option<i64>,
}

/// `[[bearings]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBearing {
    name: String,
    shaft: String,
    balls: i64,
    ball_diameter_m: f64,
    pitch_diameter_m: f64,
    #[serde(default)]
    contact_angle_deg: f64,
}

/// `[tach]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTach {
    shaft: String,
    pulses_per_rev: i64,
}

const PARALLEL_KEYS: &str = "name, kind, pinion, wheel";
const PLANETARY_KEYS: &str = "name, kind, sun, planet, ring, carrier, planets, fixed";

/// Parses and validates a drivetrain file.
pub(super) fn parse(text: &str) -> Result<Drivetrain, DrivetrainError> {
    let raw: RawDrivetrain =
        toml::from_str(text).map_err(|e| DrivetrainError::Toml(e.to_string().trim().into()))?;
    let shafts = validate_shafts(&raw.shafts)?;
    let names: Vec<&str> = shafts.iter().map(|s| s.name.as_str()).collect();
    let stages = raw
        .stages
        .into_iter()
        .map(|s| validate_stage(s, &names))
        .collect::<Result<Vec<_>, _>>()?;
    check_unique("stage", stages.iter().map(|s| s.name.as_str()))?;
    let gears: Vec<_> = stages.iter().flat_map(super::stage_gears).collect();
    check_unique("gear", gears.iter().map(|g| g.name.as_str()))?;
    let bearings = raw
        .bearings
        .into_iter()
        .map(|b| validate_bearing(b, &names))
        .collect::<Result<Vec<_>, _>>()?;
    check_unique("bearing", bearings.iter().map(|b| b.name.as_str()))?;
    let tach = raw.tach.map(|t| validate_tach(t, &names)).transpose()?;
    Drivetrain::assemble(Parts {
        shafts,
        stages,
        bearings,
        tach,
        twin_stage: raw.twin_stage,
    })
}

fn invalid(context: impl Into<String>, reason: impl Into<String>) -> DrivetrainError {
    DrivetrainError::Invalid {
        context: context.into(),
        reason: reason.into(),
    }
}

fn validate_shafts(raw: &[RawShaft]) -> Result<Vec<Shaft>, DrivetrainError> {
    if raw.is_empty() {
        return Err(invalid(
            "`shafts`",
            "at least one [[shafts]] entry is needed",
        ));
    }
    if raw.iter().any(|s| s.name.trim().is_empty()) {
        return Err(invalid("`shafts.name`", "a shaft name must not be empty"));
    }
    check_unique("shaft", raw.iter().map(|s| s.name.as_str()))?;
    Ok(raw
        .iter()
        .map(|s| Shaft {
            name: s.name.clone(),
        })
        .collect())
}

/// Error on the first repeated name.
fn check_unique<'a>(
    what: &'static str,
    names: impl Iterator<Item = &'a str>,
) -> Result<(), DrivetrainError> {
    let mut seen = HashSet::new();
    for name in names {
        if !seen.insert(name) {
            return Err(DrivetrainError::Duplicate {
                what,
                name: name.to_string(),
            });
        }
    }
    Ok(())
}

/// `name` must be a declared shaft.
pub(super) fn check_shaft(
    context: &str,
    name: &str,
    shafts: &[&str],
) -> Result<(), DrivetrainError> {
    if shafts.contains(&name) {
        return Ok(());
    }
    Err(DrivetrainError::UnknownShaft {
        context: context.to_string(),
        name: name.to_string(),
        declared: list(shafts),
    })
}

/// A gear needs at least 3 teeth.
pub(super) fn check_teeth(context: &str, teeth: i64) -> Result<usize, DrivetrainError> {
    match usize::try_from(teeth) {
        Ok(z) if z >= 3 => Ok(z),
        _ => Err(invalid(
            format!("{context}: `teeth = {teeth}`"),
            "a gear needs at least 3 teeth",
        )),
    }
}

/// A tach gives at least one pulse per revolution.
pub(super) fn check_pulses(pulses: i64) -> Result<u32, DrivetrainError> {
    match u32::try_from(pulses) {
        Ok(p) if p >= 1 => Ok(p),
        _ => Err(invalid(
            format!("`tach.pulses_per_rev = {pulses}`"),
            "must be an integer from 1 to 4294967295",
        )),
    }
}

fn validate_stage(raw: RawStage, shafts: &[&str]) -> Result<Stage, DrivetrainError> {
    let name = raw.name.clone();
    let context = format!("stage `{name}`");
    let gearing = match raw.kind.as_deref().unwrap_or("parallel") {
        "parallel" => validate_parallel(raw, &context, shafts)?,
        "planetary" => Gearing::Planetary(validate_planetary(raw, &context, shafts)?),
        other => {
            return Err(invalid(
                format!("{context}: `kind = \"{other}\"`"),
                "allowed kinds: parallel, planetary",
            ))
        }
    };
    Ok(Stage { name, gearing })
}

/// Error for keys of the other stage kind.
fn reject_keys(
    context: &str,
    kind: &str,
    allowed: &str,
    keys: &[(&str, bool)],
) -> Result<(), DrivetrainError> {
    match keys.iter().find(|(_, present)| *present) {
        Some((key, _)) => Err(invalid(
            format!("{context}: `{key}`"),
            format!("not a key of a {kind} stage; allowed keys: {allowed}"),
        )),
        None => Ok(()),
    }
}

fn validate_parallel(
    raw: RawStage,
    context: &str,
    shafts: &[&str],
) -> Result<Gearing, DrivetrainError> {
    let foreign = [
        ("sun", raw.sun.is_some()),
        ("planet", raw.planet.is_some()),
        ("ring", raw.ring.is_some()),
        ("carrier", raw.carrier.is_some()),
        ("planets", raw.planets.is_some()),
        ("fixed", raw.fixed.is_some()),
    ];
    reject_keys(context, "parallel", PARALLEL_KEYS, &foreign)?;
    let pinion = mounted_gear(raw.pinion, context, "pinion", shafts)?;
    let wheel = mounted_gear(raw.wheel, context, "wheel", shafts)?;
    if pinion.shaft == wheel.shaft {
        return Err(invalid(
            context,
            format!(
                "pinion and wheel are both on shaft `{}`; they must be on different shafts",
                pinion.shaft.unwrap_or_default()
            ),
        ));
    }
    Ok(Gearing::Parallel { pinion, wheel })
}

/// A gear that must be present, named, toothed and (when `needs_shaft`) on a declared shaft.
fn gear(
    raw: Option<RawGear>,
    context: &str,
    role: &str,
    needs_shaft: bool,
    shafts: &[&str],
) -> Result<Gear, DrivetrainError> {
    let raw = raw.ok_or_else(|| {
        invalid(
            context,
            format!("missing `{role}` (a table with name, shaft, teeth)"),
        )
    })?;
    let name = raw
        .name
        .ok_or_else(|| invalid(format!("{context}, {role}"), "missing `name`"))?;
    let here = format!("{context}, {role} `{name}`");
    let teeth = raw
        .teeth
        .ok_or_else(|| invalid(&here, "missing `teeth` (at least 3)"))?;
    let teeth = check_teeth(&here, teeth)?;
    match &raw.shaft {
        Some(shaft) => check_shaft(&format!("{here}: `shaft`"), shaft, shafts)?,
        None if needs_shaft => {
            return Err(invalid(
                &here,
                format!("missing `shaft`; declared shafts: {}", list(shafts)),
            ))
        }
        None => {}
    }
    Ok(Gear {
        name,
        teeth,
        shaft: raw.shaft,
    })
}

fn mounted_gear(
    raw: Option<RawGear>,
    context: &str,
    role: &str,
    shafts: &[&str],
) -> Result<Gear, DrivetrainError> {
    gear(raw, context, role, true, shafts)
}

fn validate_planetary(
    raw: RawStage,
    context: &str,
    shafts: &[&str],
) -> Result<PlanetaryStage, DrivetrainError> {
    let foreign = [
        ("pinion", raw.pinion.is_some()),
        ("wheel", raw.wheel.is_some()),
    ];
    reject_keys(context, "planetary", PLANETARY_KEYS, &foreign)?;
    let fixed = parse_fixed(raw.fixed.as_deref(), context)?;
    let sun = gear(
        raw.sun,
        context,
        "sun",
        fixed != PlanetaryMember::Sun,
        shafts,
    )?;
    let ring = gear(
        raw.ring,
        context,
        "ring",
        fixed != PlanetaryMember::Ring,
        shafts,
    )?;
    let planet = planet_gear(raw.planet, context, shafts)?;
    let carrier = carrier(raw.carrier, context, fixed, shafts)?;
    let planets = planet_count(raw.planets, context)?;
    if ring.teeth <= sun.teeth {
        return Err(invalid(
            format!("{context}, ring `{}`", ring.name),
            format!(
                "{} teeth; a ring needs more teeth than the sun ({})",
                ring.teeth, sun.teeth
            ),
        ));
    }
    let stage = PlanetaryStage {
        sun,
        planet,
        ring,
        carrier,
        planets,
        fixed,
    };
    check_moving_shafts(&stage, context)?;
    Ok(stage)
}

fn parse_fixed(fixed: Option<&str>, context: &str) -> Result<PlanetaryMember, DrivetrainError> {
    let text = fixed.unwrap_or("ring");
    PlanetaryMember::parse(text).ok_or_else(|| {
        invalid(
            format!("{context}: `fixed = \"{text}\"`"),
            "allowed: ring, sun, carrier",
        )
    })
}

fn planet_gear(
    raw: Option<RawGear>,
    context: &str,
    shafts: &[&str],
) -> Result<Gear, DrivetrainError> {
    if let Some(RawGear {
        shaft: Some(shaft),
        name,
        ..
    }) = &raw
    {
        return Err(invalid(
            format!(
                "{context}, planet `{}`: `shaft = \"{shaft}\"`",
                name.as_deref().unwrap_or("?")
            ),
            "a planet turns on the carrier; give the carrier's shaft instead",
        ));
    }
    gear(raw, context, "planet", false, shafts)
}

fn carrier(
    raw: Option<RawGear>,
    context: &str,
    fixed: PlanetaryMember,
    shafts: &[&str],
) -> Result<Carrier, DrivetrainError> {
    let is_fixed = fixed == PlanetaryMember::Carrier;
    let Some(raw) = raw else {
        if is_fixed {
            return Ok(Carrier {
                name: "carrier".into(),
                shaft: None,
            });
        }
        return Err(invalid(
            context,
            "missing `carrier` (a table with name, shaft)",
        ));
    };
    let name = raw.name.unwrap_or_else(|| "carrier".into());
    let here = format!("{context}, carrier `{name}`");
    if let Some(teeth) = raw.teeth {
        return Err(invalid(
            format!("{here}: `teeth = {teeth}`"),
            "a carrier has no teeth; allowed keys: name, shaft",
        ));
    }
    match &raw.shaft {
        Some(shaft) => check_shaft(&format!("{here}: `shaft`"), shaft, shafts)?,
        None if !is_fixed => {
            return Err(invalid(
                &here,
                format!("missing `shaft`; declared shafts: {}", list(shafts)),
            ))
        }
        None => {}
    }
    Ok(Carrier {
        name,
        shaft: raw.shaft,
    })
}

fn planet_count(planets: Option<i64>, context: &str) -> Result<usize, DrivetrainError> {
    let n =
        planets.ok_or_else(|| invalid(context, "missing `planets` (number of planets, ≥ 1)"))?;
    match usize::try_from(n) {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(invalid(
            format!("{context}: `planets = {n}`"),
            "a planetary stage needs at least 1 planet",
        )),
    }
}

/// The two moving members must be on different shafts (else the stage is locked).
fn check_moving_shafts(stage: &PlanetaryStage, context: &str) -> Result<(), DrivetrainError> {
    let (a, b, _) = stage.moving_pair();
    match (stage.shaft_of(a), stage.shaft_of(b)) {
        (Some(sa), Some(sb)) if sa == sb => Err(invalid(
            context,
            format!(
                "{} and {} are both on shaft `{sa}`; with `fixed = \"{}\"` they must be on \
                 different shafts",
                a.as_str(),
                b.as_str(),
                stage.fixed.as_str()
            ),
        )),
        _ => Ok(()),
    }
}

fn validate_bearing(raw: RawBearing, shafts: &[&str]) -> Result<Bearing, DrivetrainError> {
    let here = format!("bearing `{}`", raw.name);
    check_shaft(&format!("{here}: `shaft`"), &raw.shaft, shafts)?;
    let balls = match usize::try_from(raw.balls) {
        Ok(n) if n >= 1 => n,
        _ => {
            return Err(invalid(
                format!("{here}: `balls = {}`", raw.balls),
                "at least 1 rolling element",
            ))
        }
    };
    for (key, value) in [
        ("ball_diameter_m", raw.ball_diameter_m),
        ("pitch_diameter_m", raw.pitch_diameter_m),
    ] {
        if !(value.is_finite() && value > 0.0) {
            return Err(invalid(format!("{here}: `{key} = {value}`"), "must be > 0"));
        }
    }
    if raw.ball_diameter_m >= raw.pitch_diameter_m {
        return Err(invalid(
            format!("{here}: `ball_diameter_m = {}`", raw.ball_diameter_m),
            format!(
                "must be smaller than `pitch_diameter_m = {}`",
                raw.pitch_diameter_m
            ),
        ));
    }
    let angle = raw.contact_angle_deg;
    if !(0.0..90.0).contains(&angle) {
        return Err(invalid(
            format!("{here}: `contact_angle_deg = {angle}`"),
            "allowed: 0 ≤ contact_angle_deg < 90",
        ));
    }
    Ok(Bearing {
        name: raw.name,
        shaft: raw.shaft,
        balls,
        ball_diameter_m: raw.ball_diameter_m,
        pitch_diameter_m: raw.pitch_diameter_m,
        contact_angle_deg: angle,
    })
}

fn validate_tach(raw: RawTach, shafts: &[&str]) -> Result<Tach, DrivetrainError> {
    check_shaft("`tach.shaft`", &raw.shaft, shafts)?;
    Ok(Tach {
        shaft: raw.shaft,
        pulses_per_rev: check_pulses(raw.pulses_per_rev)?,
    })
}

#[cfg(test)]
mod tests {
    use super::super::{Drivetrain, DrivetrainError, GearRole, StageKind};

    /// The example of the brief, verbatim.
    const EXAMPLE: &str = r#"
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
name = "input shaft, input side"
shaft = "input"
balls = 8
ball_diameter_m = 0.0079375
pitch_diameter_m = 0.0335026
contact_angle_deg = 0.0

[tach]
shaft = "input"
pulses_per_rev = 10
"#;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1.0)
    }

    /// The error message for `EXAMPLE` with `from` replaced by `to`.
    fn error_with(from: &str, to: &str) -> String {
        assert!(
            EXAMPLE.contains(from),
            "test edit `{from}` not in the example"
        );
        match Drivetrain::from_toml_str(&EXAMPLE.replacen(from, to, 1)) {
            Ok(_) => panic!("`{to}` accepted"),
            Err(e) => e.to_string(),
        }
    }

    fn assert_mentions(message: &str, parts: &[&str]) {
        for part in parts {
            assert!(message.contains(part), "`{part}` missing from: {message}");
        }
    }

    #[test]
    fn example_parsed_exactly() {
        let d = Drivetrain::from_toml_str(EXAMPLE).unwrap();
        let names: Vec<&str> = d.shafts().iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["input", "idler", "output"]);
        assert_eq!(d.reference_shaft(), "input");
        assert_eq!(
            d.tach().map(|t| (t.shaft.as_str(), t.pulses_per_rev)),
            Some(("input", 10))
        );
        assert_eq!(d.bearings().len(), 1);
        assert_eq!(d.bearings()[0].balls, 8);
        let speeds = d.shaft_speeds_hz(29.9);
        assert_eq!(speeds[1].name, "idler");
        assert!(close(speeds[0].speed_hz, 29.9));
        assert!(close(speeds[1].speed_hz, 29.9 / 3.0));
        assert!(close(speeds[2].speed_hz, 29.9 / 5.0));
        let f = d.stage_frequencies(29.9);
        assert_eq!(f[0].kind, StageKind::Parallel);
        assert!(close(f[0].mesh_frequency_hz, 32.0 * 29.9));
        assert!(close(f[1].mesh_frequency_hz, 16.0 * 29.9));
        assert!(close(f[1].gears[0].fault_frequency_hz, 29.9 / 3.0));
        let gears = d.gears();
        assert_eq!(gears.len(), 4);
        assert_eq!(gears[2].name, "idler pinion 48T");
        assert_eq!(gears[2].role, GearRole::Pinion);
        assert_eq!(gears[2].stage, "stage 2");
        assert_eq!(gears[3].shaft.as_deref(), Some("output"));
        assert_eq!(d.twin_stage().map(|s| s.name.as_str()), Some("stage 1"));
        let b = &d.bearing_frequencies(29.9)[0];
        assert_eq!(b.shaft, "input");
        assert!(close(b.shaft_hz, 29.9));
        let json = serde_json::to_value(d.shaft_speeds_hz(1.0)).unwrap();
        assert_eq!(json[2]["name"], "output");
    }

    #[test]
    fn shipped_files_parse() {
        let cases: [(&str, &str, [f64; 2]); 3] = [
            (
                "phm09-spur",
                include_str!("../../gearboxes/phm09-spur.toml"),
                [32.0, 16.0],
            ),
            (
                "phm09-helical",
                include_str!("../../gearboxes/phm09-helical.toml"),
                [16.0, 8.0],
            ),
            (
                "spectraquest",
                include_str!("../../gearboxes/spectraquest.toml"),
                [32.0, 19.2],
            ),
        ];
        for (name, text, meshes) in cases {
            let d = Drivetrain::from_toml_str(text).unwrap_or_else(|e| panic!("{name}: {e}"));
            let f = d.stage_frequencies(1.0);
            assert!(close(f[0].mesh_frequency_hz, meshes[0]), "{name}");
            assert!(close(f[1].mesh_frequency_hz, meshes[1]), "{name}");
            assert!(close(d.shaft_ratio("output").unwrap_or(0.0), 0.2) || name == "spectraquest");
        }
        let spur = Drivetrain::from_toml_str(include_str!("../../gearboxes/phm09-spur.toml"));
        let spur = spur.unwrap();
        assert_eq!(spur.bearings().len(), 6);
        assert_eq!(spur.bearings()[1].name, "input shaft, output side");
        assert_eq!(spur.tach().map(|t| t.pulses_per_rev), Some(10));
        let article = include_str!("../../gearboxes/article-stage.toml");
        let d = Drivetrain::from_toml_str(article).unwrap();
        assert!(close(d.stage_frequencies(1.0)[0].mesh_frequency_hz, 25.0));
        assert!(close(d.shaft_ratio("wheel shaft").unwrap(), 0.25));
    }

    #[test]
    fn unknown_keys_are_named() {
        let m = error_with("pulses_per_rev = 10", "pulses_per_rev = 10\nppr = 3");
        assert_mentions(&m, &["ppr", "pulses_per_rev"]);
        let m = error_with("teeth = 32 }", "teeth = 32, helix = 1 }");
        assert_mentions(&m, &["helix", "teeth"]);
        let m = error_with("[tach]", "gearbox = 1\n[tach]");
        assert_mentions(&m, &["gearbox"]);
    }

    #[test]
    fn unknown_shaft_lists_declared() {
        let m = error_with(
            "shaft = \"idler\", teeth = 96",
            "shaft = \"idle\", teeth = 96",
        );
        assert_mentions(
            &m,
            &[
                "stage 1",
                "idler gear 96T",
                "`idle`",
                "`input`, `idler`, `output`",
            ],
        );
        let m = error_with("[tach]\nshaft = \"input\"", "[tach]\nshaft = \"motor\"");
        assert_mentions(&m, &["tach.shaft", "`motor`", "`input`, `idler`, `output`"]);
        let m = error_with("shaft = \"input\"\nballs", "shaft = \"in\"\nballs");
        assert_mentions(&m, &["input shaft, input side", "`in`", "`input`, `idler`"]);
    }

    #[test]
    fn tooth_count_errors() {
        let m = error_with("teeth = 32", "teeth = 2");
        assert_mentions(
            &m,
            &["stage 1", "input pinion 32T", "teeth = 2", "at least 3"],
        );
        let m = error_with("teeth = 80", "teeth = -5");
        assert_mentions(
            &m,
            &["stage 2", "output gear 80T", "teeth = -5", "at least 3"],
        );
        let m = error_with("shaft = \"output\", teeth = 80", "shaft = \"output\"");
        assert_mentions(&m, &["output gear 80T", "missing `teeth`"]);
    }

    #[test]
    fn duplicate_names() {
        let m = error_with("name = \"idler\"", "name = \"input\"");
        assert_mentions(&m, &["duplicate shaft", "`input`"]);
        let m = error_with("idler pinion 48T", "input pinion 32T");
        assert_mentions(&m, &["duplicate gear", "`input pinion 32T`"]);
        let m = error_with("name = \"stage 2\"", "name = \"stage 1\"");
        assert_mentions(&m, &["duplicate stage", "`stage 1`"]);
    }

    #[test]
    fn unconnected_shaft_is_named() {
        let m = error_with("[[stages]]", "[[shafts]]\nname = \"spare\"\n[[stages]]");
        assert_mentions(&m, &["`spare`", "not connected", "`input`"]);
    }

    #[test]
    fn tach_and_bearing_limits() {
        let m = error_with("pulses_per_rev = 10", "pulses_per_rev = 0");
        assert_mentions(&m, &["tach.pulses_per_rev = 0", "from 1"]);
        let m = error_with("ball_diameter_m = 0.0079375", "ball_diameter_m = 0.04");
        assert_mentions(
            &m,
            &[
                "input shaft, input side",
                "ball_diameter_m",
                "pitch_diameter_m",
            ],
        );
        let m = error_with("ball_diameter_m = 0.0079375", "ball_diameter_m = -0.001");
        assert_mentions(&m, &["ball_diameter_m = -0.001", "> 0"]);
        let m = error_with("contact_angle_deg = 0.0", "contact_angle_deg = 90.0");
        assert_mentions(
            &m,
            &["contact_angle_deg = 90", "0 ≤ contact_angle_deg < 90"],
        );
        let m = error_with("contact_angle_deg = 0.0", "contact_angle_deg = -1");
        assert_mentions(&m, &["contact_angle_deg = -1", "< 90"]);
        let m = error_with("balls = 8", "balls = 0");
        assert_mentions(&m, &["balls = 0", "at least 1"]);
        // Integers are accepted for float keys, and the contact angle is optional.
        let ok = EXAMPLE.replace("contact_angle_deg = 0.0\n", "");
        assert!(Drivetrain::from_toml_str(&ok).is_ok());
        let ok = EXAMPLE.replace("contact_angle_deg = 0.0", "contact_angle_deg = 0");
        assert!(Drivetrain::from_toml_str(&ok).is_ok());
    }

    #[test]
    fn stage_kind_and_keys() {
        let m = error_with("name = \"stage 1\"", "name = \"stage 1\"\nkind = \"bevel\"");
        assert_mentions(&m, &["stage 1", "kind = \"bevel\"", "parallel, planetary"]);
        let ok = EXAMPLE.replace(
            "name = \"stage 1\"",
            "name = \"stage 1\"\nkind = \"parallel\"",
        );
        assert!(Drivetrain::from_toml_str(&ok).is_ok());
        let m = error_with("name = \"stage 1\"", "name = \"stage 1\"\nplanets = 3");
        assert_mentions(&m, &["stage 1", "`planets`", "name, kind, pinion, wheel"]);
        let m = error_with(
            "wheel = { name = \"idler gear 96T\"",
            "gear = { name = \"idler gear 96T\"",
        );
        assert_mentions(&m, &["gear"]);
        let m = error_with(
            "shaft = \"idler\", teeth = 96",
            "shaft = \"input\", teeth = 96",
        );
        assert_mentions(&m, &["stage 1", "`input`", "different shafts"]);
    }

    #[test]
    fn twin_stage_key() {
        let ok = format!("twin_stage = \"stage 2\"\n{EXAMPLE}");
        let d = Drivetrain::from_toml_str(&ok).unwrap();
        assert_eq!(d.twin_stage().map(|s| s.name.as_str()), Some("stage 2"));
        let bad = format!("twin_stage = \"stage 9\"\n{EXAMPLE}");
        let m = Drivetrain::from_toml_str(&bad).unwrap_err().to_string();
        assert_mentions(&m, &["twin_stage", "stage 9", "`stage 1`, `stage 2`"]);
    }

    #[test]
    fn optional_sections() {
        let start = EXAMPLE.find("[[bearings]]").unwrap_or(EXAMPLE.len());
        let d = Drivetrain::from_toml_str(&EXAMPLE[..start]).unwrap();
        assert!(d.tach().is_none() && d.bearings().is_empty());
        assert_eq!(d.reference_shaft(), "input");
        let m = Drivetrain::from_toml_str("").unwrap_err().to_string();
        assert_mentions(&m, &["shafts"]);
        let m = Drivetrain::from_toml_str("shafts = []")
            .unwrap_err()
            .to_string();
        assert_mentions(&m, &["shafts", "at least one"]);
    }

    #[test]
    fn reference_is_the_tach_shaft() {
        let text = EXAMPLE.replace("[tach]\nshaft = \"input\"", "[tach]\nshaft = \"output\"");
        let d = Drivetrain::from_toml_str(&text).unwrap();
        assert_eq!(d.reference_shaft(), "output");
        assert!(close(d.shaft_ratio("input").unwrap(), 5.0));
        assert!(close(
            d.stage_frequencies(6.0)[0].mesh_frequency_hz,
            32.0 * 30.0
        ));
    }

    const PLANETARY: &str = r#"
[[shafts]]
name = "rotor"
[[shafts]]
name = "sun shaft"
[[stages]]
name = "planetary"
kind = "planetary"
sun = { name = "sun 21T", shaft = "sun shaft", teeth = 21 }
planet = { name = "planet 39T", teeth = 39 }
ring = { name = "ring 99T", teeth = 99 }
carrier = { name = "carrier", shaft = "rotor" }
planets = 3
fixed = "ring"
"#;

    fn planetary_error(from: &str, to: &str) -> String {
        assert!(
            PLANETARY.contains(from),
            "test edit `{from}` not in the planetary example"
        );
        match Drivetrain::from_toml_str(&PLANETARY.replacen(from, to, 1)) {
            Ok(_) => panic!("`{to}` accepted"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn planetary_validation() {
        assert!(Drivetrain::from_toml_str(PLANETARY).is_ok());
        let m = planetary_error("fixed = \"ring\"", "fixed = \"x\"");
        assert_mentions(&m, &["planetary", "fixed = \"x\"", "ring, sun, carrier"]);
        let m = planetary_error("teeth = 99", "teeth = 21");
        assert_mentions(&m, &["planetary", "ring 99T", "more teeth than the sun"]);
        let m = planetary_error("teeth = 39", "teeth = 1");
        assert_mentions(&m, &["planet 39T", "teeth = 1", "at least 3"]);
        let m = planetary_error("planets = 3", "planets = 0");
        assert_mentions(&m, &["planetary", "planets = 0", "at least 1"]);
        let m = planetary_error("planets = 3\n", "");
        assert_mentions(&m, &["planetary", "missing `planets`"]);
        let m = planetary_error("\"planet 39T\",", "\"planet 39T\", shaft = \"rotor\",");
        assert_mentions(&m, &["planet 39T", "carrier"]);
        let m = planetary_error("shaft = \"rotor\" }", "teeth = 5 }");
        assert_mentions(&m, &["carrier", "no teeth"]);
        let m = planetary_error("shaft = \"rotor\" }", "shaft = \"hub\" }");
        assert_mentions(&m, &["carrier", "`hub`", "`rotor`, `sun shaft`"]);
        let m = planetary_error("fixed = \"ring\"", "fixed = \"carrier\"");
        assert_mentions(&m, &["ring 99T", "missing `shaft`"]);
        let m = planetary_error("name = \"planetary\"", "name = \"planetary\"\npinion = {}");
        assert_mentions(
            &m,
            &["`pinion`", "sun, planet, ring, carrier, planets, fixed"],
        );
        // `fixed` defaults to the ring.
        let d = Drivetrain::from_toml_str(&PLANETARY.replace("fixed = \"ring\"\n", "")).unwrap();
        assert!(close(d.shaft_ratio("sun shaft").unwrap(), 120.0 / 21.0));
        let m = Drivetrain::from_toml_str(&format!("twin_stage = \"planetary\"\n{PLANETARY}"));
        assert_mentions(&m.unwrap_err().to_string(), &["parallel stage", "(none)"]);
    }

    #[test]
    fn load_names_the_file() {
        let dir = std::env::temp_dir().join(format!("drivetrain-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.toml");
        std::fs::write(&path, EXAMPLE.replace("teeth = 32", "teeth = 1")).unwrap();
        let e = Drivetrain::load(&path).unwrap_err();
        assert!(matches!(e, DrivetrainError::InFile { .. }));
        assert_mentions(&e.to_string(), &["bad.toml", "teeth = 1"]);
        std::fs::write(&path, EXAMPLE).unwrap();
        assert!(Drivetrain::load(&path).is_ok());
        let missing = Drivetrain::load(&dir.join("none.toml")).unwrap_err();
        assert_mentions(&missing.to_string(), &["none.toml", "cannot read"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
