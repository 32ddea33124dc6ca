//! Planetary (epicyclic) stages: the Willis equation and the characteristic frequencies.
//!
//! Kinematics (Willis): with the speeds ω_s (sun), ω_r (ring), ω_c (carrier),
//!
//! (ω_s − ω_c)/(ω_r − ω_c) = −Z_r/Z_s,
//!
//! and the fixed member's speed is 0. Fixed ring: ω_s = ω_c·(1 + Z_r/Z_s); fixed sun:
//! ω_r = ω_c·(1 + Z_s/Z_r); fixed carrier (star): ω_s = −ω_r·Z_r/Z_s.
//!
//! Frequencies (R. B. Randall, *Vibration-based Condition Monitoring*, Wiley 2011, §2.2.2; P. D.
//! McFadden and J. D. Smith, "An explanation for the asymmetry of the modulation sidebands about
//! the tooth meshing frequency in epicyclic gear vibration", Proc. IMechE C 199, 1985), with N
//! planets:
//! - mesh: f_mesh = Z_r·|f_r − f_c| = Z_s·|f_s − f_c|;
//! - planet spin relative to the carrier: f_mesh/Z_p;
//! - local fault on the sun: N·f_mesh/Z_s (it meets N planets per revolution relative to the
//!   carrier);
//! - local fault on a planet: f_mesh/Z_p when the fault is on one flank (it meets the sun *or* the
//!   ring once per planet revolution), 2·f_mesh/Z_p when it meets both the sun and the ring;
//! - local fault on the ring: N·f_mesh/Z_r.

use super::{Gear, GearFrequencies, GearRole, StageFrequencies, StageKind};
use serde::Serialize;

/// One of the three coaxial members of a planetary stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PlanetaryMember {
    /// The sun gear.
    Sun,
    /// The ring gear (annulus).
    Ring,
    /// The planet carrier.
    Carrier,
}

impl PlanetaryMember {
    /// The TOML spelling: `sun`, `ring`, `carrier`.
    pub fn as_str(self) -> &'static str {
        match self {
            PlanetaryMember::Sun => "sun",
            PlanetaryMember::Ring => "ring",
            PlanetaryMember::Carrier => "carrier",
        }
    }

    /// Parses the TOML spelling.
    pub fn parse(text: &str) -> Option<PlanetaryMember> {
        match text {
            "sun" => Some(PlanetaryMember::Sun),
            "ring" => Some(PlanetaryMember::Ring),
            "carrier" => Some(PlanetaryMember::Carrier),
            _ => None,
        }
    }
}

/// The planet carrier: a name and its shaft (`None` only when it is the fixed member).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Carrier {
    /// Its name.
    pub name: String,
    /// Its shaft.
    pub shaft: Option<String>,
}

/// A planetary stage: sun, `planets` identical planets on a carrier, ring, one fixed member.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanetaryStage {
    /// The sun gear.
    pub sun: Gear,
    /// One planet (no shaft of its own).
    pub planet: Gear,
    /// The ring gear (teeth > sun teeth).
    pub ring: Gear,
    /// The carrier.
    pub carrier: Carrier,
    /// Number of planets N (≥ 1).
    pub planets: usize,
    /// The member held still.
    pub fixed: PlanetaryMember,
}

/// Speeds of a planetary stage's members (Hz, signed).
#[derive(Debug, Clone, Copy, PartialEq)]
struct MemberSpeeds {
    sun_hz: f64,
    ring_hz: f64,
    carrier_hz: f64,
}

impl PlanetaryStage {
    /// The shaft of a member, `None` when it has none (only the fixed member may lack one).
    pub fn shaft_of(&self, member: PlanetaryMember) -> Option<&str> {
        match member {
            PlanetaryMember::Sun => self.sun.shaft.as_deref(),
            PlanetaryMember::Ring => self.ring.shaft.as_deref(),
            PlanetaryMember::Carrier => self.carrier.shaft.as_deref(),
        }
    }

    /// The two moving members `(a, b)` and the factor k of ω_b = k·ω_a (Willis equation with the
    /// fixed member at rest; see the [module docs](self)).
    pub fn moving_pair(&self) -> (PlanetaryMember, PlanetaryMember, f64) {
        let (zs, zr) = (self.sun.teeth as f64, self.ring.teeth as f64);
        match self.fixed {
            PlanetaryMember::Ring => (
                PlanetaryMember::Carrier,
                PlanetaryMember::Sun,
                1.0 + zr / zs,
            ),
            PlanetaryMember::Sun => (
                PlanetaryMember::Carrier,
                PlanetaryMember::Ring,
                1.0 + zs / zr,
            ),
            PlanetaryMember::Carrier => (PlanetaryMember::Ring, PlanetaryMember::Sun, -zr / zs),
        }
    }

    /// Member speeds from the shaft speeds (`speed_hz(shaft)`, signed); the fixed member is 0.
    fn member_speeds(&self, speed_hz: &dyn Fn(&str) -> f64) -> MemberSpeeds {
        let of = |m: PlanetaryMember| match (m == self.fixed, self.shaft_of(m)) {
            (false, Some(shaft)) => speed_hz(shaft),
            _ => 0.0,
        };
        MemberSpeeds {
            sun_hz: of(PlanetaryMember::Sun),
            ring_hz: of(PlanetaryMember::Ring),
            carrier_hz: of(PlanetaryMember::Carrier),
        }
    }

    /// Mesh, carrier, planet-spin and local-fault frequencies (see the [module docs](self)) given
    /// the signed shaft speeds `speed_hz(shaft)`.
    pub fn frequencies(&self, name: &str, speed_hz: &dyn Fn(&str) -> f64) -> StageFrequencies {
        let w = self.member_speeds(speed_hz);
        let mesh_hz = self.ring.teeth as f64 * (w.ring_hz - w.carrier_hz).abs();
        let n = self.planets as f64;
        let planet_spin_hz = mesh_hz / self.planet.teeth as f64;
        let gear = |g: &Gear, role, shaft_hz: f64, fault_hz, both| GearFrequencies {
            name: g.name.clone(),
            role,
            shaft: g.shaft.clone(),
            teeth: g.teeth,
            shaft_hz: shaft_hz.abs(),
            fault_frequency_hz: fault_hz,
            both_flanks_fault_frequency_hz: both,
        };
        let sun_fault_hz = n * mesh_hz / self.sun.teeth as f64;
        let ring_fault_hz = n * mesh_hz / self.ring.teeth as f64;
        StageFrequencies {
            name: name.to_string(),
            kind: StageKind::Planetary,
            mesh_frequency_hz: mesh_hz,
            carrier_hz: Some(w.carrier_hz.abs()),
            planets: Some(self.planets),
            gears: vec![
                gear(&self.sun, GearRole::Sun, w.sun_hz, sun_fault_hz, None),
                gear(
                    &self.planet,
                    GearRole::Planet,
                    planet_spin_hz,
                    planet_spin_hz,
                    Some(2.0 * planet_spin_hz),
                ),
                gear(&self.ring, GearRole::Ring, w.ring_hz, ring_fault_hz, None),
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Drivetrain, DrivetrainError, StageFrequencies};

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-9 * b.abs().max(1.0)
    }

    fn planetary_file(fixed: &str, sun: &str, ring: &str, carrier: &str, tach: &str) -> String {
        format!(
            r#"
[[shafts]]
name = "rotor"
[[shafts]]
name = "sun shaft"
[[shafts]]
name = "ring shaft"

[[stages]]
name = "planetary"
kind = "planetary"
sun = {{ name = "sun 21T", {sun} teeth = 21 }}
planet = {{ name = "planet 39T", teeth = 39 }}
ring = {{ name = "ring 99T", {ring} teeth = 99 }}
carrier = {{ name = "carrier", {carrier} }}
planets = 3
fixed = "{fixed}"

[tach]
shaft = "{tach}"
pulses_per_rev = 1
"#
        )
    }

    fn only(d: &Drivetrain, reference_hz: f64) -> StageFrequencies {
        d.stage_frequencies(reference_hz).remove(0)
    }

    /// Fixed ring, Z_s = 21, Z_p = 39, Z_r = 99, N = 3, carrier at f_c = 0.25 Hz, by hand:
    /// f_s = f_c·(1 + 99/21) = 0.25·120/21 = 10/7 = 1.428571… Hz;
    /// f_mesh = Z_r·f_c = 99·0.25 = 24.75 Hz (check: Z_s·(f_s − f_c) = 21·33/28 = 24.75);
    /// sun fault = 3·24.75/21 = 3.535714… Hz; planet spin = planet fault (one flank)
    /// = 24.75/39 = 0.634615… Hz, both flanks 1.269231… Hz; ring fault = 3·24.75/99 = 0.75 Hz.
    #[test]
    fn ring_fixed_hand_worked() {
        // The third shaft holds the (fixed) ring: it stands still and is not an error.
        let text = planetary_file(
            "ring",
            r#"shaft = "sun shaft","#,
            r#"shaft = "ring shaft","#,
            r#"shaft = "rotor""#,
            "rotor",
        );
        let d = Drivetrain::from_toml_str(&text).unwrap();
        assert!(close(d.shaft_ratio("sun shaft").unwrap(), 120.0 / 21.0));
        assert_eq!(d.shaft_ratio("ring shaft"), Some(0.0));
        let f = only(&d, 0.25);
        assert!(close(f.mesh_frequency_hz, 24.75));
        assert!(close(f.carrier_hz.unwrap(), 0.25));
        assert_eq!(f.planets, Some(3));
        let [sun, planet, ring] = &f.gears[..] else {
            panic!("three gears expected");
        };
        assert!(close(sun.shaft_hz, 10.0 / 7.0));
        assert!(close(sun.fault_frequency_hz, 3.0 * 24.75 / 21.0));
        assert!(close(planet.shaft_hz, 24.75 / 39.0));
        assert!(close(planet.fault_frequency_hz, 24.75 / 39.0));
        assert!(close(
            planet.both_flanks_fault_frequency_hz.unwrap(),
            2.0 * 24.75 / 39.0
        ));
        assert_eq!(planet.shaft, None);
        assert!(close(ring.shaft_hz, 0.0));
        assert!(close(ring.fault_frequency_hz, 0.75));
        // A drivetrain with no parallel stage has no twin stage.
        assert!(d.twin_stage().is_none());
    }

    /// Fixed carrier (star), sun at 10 Hz: f_r = 10·21/99 = 2.1212… Hz, f_mesh = 21·10 = 210 Hz
    /// (= 99·2.1212…), sun fault 3·210/21 = 30 Hz, planet 210/39 = 5.3846… Hz, ring fault
    /// 3·210/99 = 6.3636… Hz.
    #[test]
    fn carrier_fixed_star() {
        let text = planetary_file(
            "carrier",
            r#"shaft = "sun shaft","#,
            r#"shaft = "ring shaft","#,
            r#"shaft = "rotor""#,
            "sun shaft",
        );
        let d = Drivetrain::from_toml_str(&text).unwrap();
        assert_eq!(d.reference_shaft(), "sun shaft");
        assert!(close(d.shaft_ratio("ring shaft").unwrap(), 21.0 / 99.0));
        assert_eq!(d.shaft_ratio("rotor"), Some(0.0));
        let f = only(&d, 10.0);
        assert!(close(f.mesh_frequency_hz, 210.0));
        assert!(close(f.carrier_hz.unwrap(), 0.0));
        assert!(close(f.gears[0].fault_frequency_hz, 30.0));
        assert!(close(f.gears[1].fault_frequency_hz, 210.0 / 39.0));
        assert!(close(f.gears[2].shaft_hz, 210.0 / 99.0));
        assert!(close(f.gears[2].fault_frequency_hz, 3.0 * 210.0 / 99.0));
    }

    /// Fixed sun, carrier at 1 Hz: f_r = 1 + 21/99 = 1.2121… Hz, f_mesh = Z_s·f_c = 21 Hz.
    #[test]
    fn sun_fixed_without_shaft() {
        let text = planetary_file(
            "sun",
            "",
            r#"shaft = "ring shaft","#,
            r#"shaft = "rotor""#,
            "rotor",
        )
        .replace("[[shafts]]\nname = \"sun shaft\"\n", "");
        let d = Drivetrain::from_toml_str(&text).unwrap();
        assert!(close(d.shaft_ratio("ring shaft").unwrap(), 120.0 / 99.0));
        let f = only(&d, 1.0);
        assert!(close(f.mesh_frequency_hz, 21.0));
        assert_eq!(f.gears[0].shaft, None);
        assert!(close(f.gears[0].shaft_hz, 0.0));
    }

    /// Wind-turbine-like: ring-fixed planetary (rotor 0.25 Hz → sun shaft 10/7 Hz), then a
    /// parallel stage wheel 100T on the sun shaft → pinion 25T on the high-speed shaft:
    /// f_hss = 10/7·100/25 = 40/7 Hz, f_mesh = 25·40/7 = 1000/7 Hz; tach on the HSS.
    #[test]
    fn planetary_then_parallel() {
        let text = r#"
[[shafts]]
name = "rotor"
[[shafts]]
name = "sun shaft"
[[shafts]]
name = "hss"

[[stages]]
name = "planetary"
kind = "planetary"
sun = { name = "sun 21T", shaft = "sun shaft", teeth = 21 }
planet = { name = "planet 39T", teeth = 39 }
ring = { name = "ring 99T", teeth = 99 }
carrier = { name = "carrier", shaft = "rotor" }
planets = 3
fixed = "ring"

[[stages]]
name = "high-speed stage"
pinion = { name = "hss pinion 25T", shaft = "hss", teeth = 25 }
wheel = { name = "wheel 100T", shaft = "sun shaft", teeth = 100 }

[tach]
shaft = "hss"
pulses_per_rev = 1
"#;
        let d = Drivetrain::from_toml_str(text).unwrap();
        let hss_hz = 40.0 / 7.0;
        let speeds = d.shaft_speeds_hz(hss_hz);
        assert!(close(speeds[0].speed_hz, 0.25));
        assert!(close(speeds[1].speed_hz, 10.0 / 7.0));
        let f = d.stage_frequencies(hss_hz);
        assert!(close(f[0].mesh_frequency_hz, 24.75));
        assert!(close(f[1].mesh_frequency_hz, 1000.0 / 7.0));
        assert_eq!(
            d.twin_stage().map(|s| s.name.as_str()),
            Some("high-speed stage")
        );
        assert_eq!(d.gears()[2].shaft, None); // the fixed ring has no shaft
        let json = serde_json::to_string(&f).unwrap();
        assert!(json.contains("\"kind\":\"planetary\"") && json.contains("\"carrier_hz\""));
    }

    #[test]
    fn moving_members_on_one_shaft_rejected() {
        let text = planetary_file(
            "ring",
            r#"shaft = "rotor","#,
            r#"shaft = "ring shaft","#,
            r#"shaft = "rotor""#,
            "rotor",
        );
        let e = Drivetrain::from_toml_str(&text).unwrap_err();
        assert!(matches!(e, DrivetrainError::Invalid { .. }), "{e}");
        let m = e.to_string();
        assert!(m.contains("planetary") && m.contains("rotor"), "{m}");
    }
}
