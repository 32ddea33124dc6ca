//! Shaft speeds through the stages.
//!
//! Each stage is a *link* between two shafts with ω_b = k·ω_a (signed, so that a closed loop is
//! checked in magnitude; external meshes reverse the direction):
//! - parallel stage: ω_wheel = −ω_pinion·Z_pinion/Z_wheel;
//! - planetary stage: the Willis relation between its two moving members (see
//!   [`super::planetary`]); a fixed member on a shaft holds that shaft at 0.
//!
//! A breadth-first traversal from the reference shaft (ratio 1) and from the held shafts (ratio
//! 0) gives every shaft's ratio. A shaft reached a second time must agree in magnitude within a
//! relative 1e-9, else [`DrivetrainError::Inconsistent`] names both paths; a shaft never reached
//! is [`DrivetrainError::Unconnected`].

use super::{list, DrivetrainError, Gear, GearFrequencies, GearRole, Gearing, Shaft, Stage};
use super::{StageFrequencies, StageKind};
use std::collections::VecDeque;

/// Relative tolerance of [`solve`] for a shaft reached along two paths.
pub const CONSISTENCY_TOL: f64 = 1e-9;

/// ω_to = factor·ω_from through `stage`.
#[derive(Debug, Clone, PartialEq)]
struct Link<'a> {
    from: usize,
    to: usize,
    factor: f64,
    stage: &'a str,
}

/// A shaft reached: its signed ratio and the path that reached it (the last element is the shaft
/// itself unless the path is a single root label).
#[derive(Debug, Clone)]
struct Reached {
    ratio: f64,
    path: Vec<String>,
}

impl Reached {
    fn shown_path(&self) -> String {
        let keep = self.path.len().saturating_sub(1).max(1);
        self.path[..keep].join(" → ")
    }
}

/// Signed speed ratios (shaft speed / reference speed) of every shaft, in `shafts` order.
pub fn solve(
    shafts: &[Shaft],
    stages: &[Stage],
    reference: usize,
) -> Result<Vec<f64>, DrivetrainError> {
    let index = |name: &str| shafts.iter().position(|s| s.name == name);
    let (links, held) = links(stages, &index);
    let mut reached: Vec<Option<Reached>> = vec![None; shafts.len()];
    let mut queue = VecDeque::new();
    let root = Reached {
        ratio: 1.0,
        path: vec![shafts[reference].name.clone()],
    };
    visit(shafts, &mut reached, &mut queue, reference, root)?;
    for (shaft, label) in held {
        let seed = Reached {
            ratio: 0.0,
            path: vec![label, shafts[shaft].name.clone()],
        };
        visit(shafts, &mut reached, &mut queue, shaft, seed)?;
    }
    while let Some(u) = queue.pop_front() {
        let Some(from) = reached[u].clone() else {
            continue;
        };
        for link in links.iter().filter(|l| l.from == u || l.to == u) {
            let (v, ratio) = if link.from == u {
                (link.to, from.ratio * link.factor)
            } else {
                (link.from, from.ratio / link.factor)
            };
            let mut path = from.path.clone();
            path.extend([link.stage.to_string(), shafts[v].name.clone()]);
            visit(shafts, &mut reached, &mut queue, v, Reached { ratio, path })?;
        }
    }
    finish(shafts, reference, reached)
}

/// Records `candidate` for shaft `v`, or checks it against what reached `v` first.
fn visit(
    shafts: &[Shaft],
    reached: &mut [Option<Reached>],
    queue: &mut VecDeque<usize>,
    v: usize,
    candidate: Reached,
) -> Result<(), DrivetrainError> {
    let Some(first) = &reached[v] else {
        reached[v] = Some(candidate);
        queue.push_back(v);
        return Ok(());
    };
    let (a, b) = (first.ratio.abs(), candidate.ratio.abs());
    if (a - b).abs() <= CONSISTENCY_TOL * a.max(b) {
        return Ok(());
    }
    Err(DrivetrainError::Inconsistent {
        shaft: shafts[v].name.clone(),
        first_ratio: a,
        first_path: first.shown_path(),
        second_ratio: b,
        second_path: candidate.shown_path(),
    })
}

/// The ratios, or the list of shafts never reached.
fn finish(
    shafts: &[Shaft],
    reference: usize,
    reached: Vec<Option<Reached>>,
) -> Result<Vec<f64>, DrivetrainError> {
    let missing: Vec<&str> = shafts
        .iter()
        .zip(&reached)
        .filter(|(_, r)| r.is_none())
        .map(|(s, _)| s.name.as_str())
        .collect();
    if !missing.is_empty() {
        return Err(DrivetrainError::Unconnected {
            shafts: list(&missing),
            reference: shafts[reference].name.clone(),
        });
    }
    Ok(reached.into_iter().flatten().map(|r| r.ratio).collect())
}

/// The links between shafts and the shafts held still (with a label naming the fixed member).
fn links<'a>(
    stages: &'a [Stage],
    index: &dyn Fn(&str) -> Option<usize>,
) -> (Vec<Link<'a>>, Vec<(usize, String)>) {
    let mut links = Vec::new();
    let mut held = Vec::new();
    for stage in stages {
        let stage_name = stage.name.as_str();
        let shaft = |s: Option<&str>| s.and_then(index);
        let (a, b, factor) = match &stage.gearing {
            Gearing::Parallel { pinion, wheel } => (
                shaft(pinion.shaft.as_deref()),
                shaft(wheel.shaft.as_deref()),
                -(pinion.teeth as f64) / wheel.teeth as f64,
            ),
            Gearing::Planetary(p) => {
                if let Some(s) = shaft(p.shaft_of(p.fixed)) {
                    held.push((s, format!("fixed {} of `{stage_name}`", p.fixed.as_str())));
                }
                let (ma, mb, k) = p.moving_pair();
                (shaft(p.shaft_of(ma)), shaft(p.shaft_of(mb)), k)
            }
        };
        if let (Some(from), Some(to)) = (a, b) {
            links.push(Link {
                from,
                to,
                factor,
                stage: stage_name,
            });
        }
    }
    (links, held)
}

/// Mesh and local-fault frequencies of a parallel stage: f_mesh = Z_p·f_p; a local fault on a
/// gear repeats once per revolution of its shaft (Randall 2011, §2.2.1). `speed_hz(shaft)` is a
/// shaft's signed speed.
pub fn parallel_frequencies(
    name: &str,
    pinion: &Gear,
    wheel: &Gear,
    speed_hz: &dyn Fn(&str) -> f64,
) -> StageFrequencies {
    let gear = |g: &Gear, role| {
        let shaft_hz = g.shaft.as_deref().map_or(0.0, |s| speed_hz(s).abs());
        GearFrequencies {
            name: g.name.clone(),
            role,
            shaft: g.shaft.clone(),
            teeth: g.teeth,
            shaft_hz,
            fault_frequency_hz: shaft_hz,
            both_flanks_fault_frequency_hz: None,
        }
    };
    let pinion = gear(pinion, GearRole::Pinion);
    StageFrequencies {
        name: name.to_string(),
        kind: StageKind::Parallel,
        mesh_frequency_hz: pinion.teeth as f64 * pinion.shaft_hz,
        carrier_hz: None,
        planets: None,
        gears: vec![pinion, gear(wheel, GearRole::Wheel)],
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Drivetrain, DrivetrainError};

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1.0)
    }

    /// Three shafts a, b, c: stage 1 a→b (20/40), stage 2 b→c (30/60), stage 3 a→c with
    /// `closing` teeth on c (10 teeth on a).
    fn triangle(closing: usize) -> String {
        format!(
            r#"
[[shafts]]
name = "a"
[[shafts]]
name = "b"
[[shafts]]
name = "c"
[[stages]]
name = "stage 1"
pinion = {{ name = "a1", shaft = "a", teeth = 20 }}
wheel = {{ name = "b1", shaft = "b", teeth = 40 }}
[[stages]]
name = "stage 2"
pinion = {{ name = "b2", shaft = "b", teeth = 30 }}
wheel = {{ name = "c2", shaft = "c", teeth = 60 }}
[[stages]]
name = "stage 3"
pinion = {{ name = "a3", shaft = "a", teeth = 10 }}
wheel = {{ name = "c3", shaft = "c", teeth = {closing} }}
"#
        )
    }

    #[test]
    fn agreeing_cycle_is_fine() {
        // a → c: 1/2·1/2 = 1/4 both ways (10/40).
        let d = Drivetrain::from_toml_str(&triangle(40)).unwrap();
        assert!(close(d.shaft_ratio("c").unwrap(), 0.25));
    }

    #[test]
    fn disagreeing_cycle_names_both_paths() {
        let e = Drivetrain::from_toml_str(&triangle(41)).unwrap_err();
        let DrivetrainError::Inconsistent {
            shaft,
            first_path,
            second_path,
            ..
        } = &e
        else {
            panic!("expected Inconsistent, got {e}");
        };
        assert_eq!(shaft, "c");
        assert_eq!(first_path, "a → stage 3");
        assert_eq!(second_path, "a → stage 1 → b → stage 2");
        let m = e.to_string();
        assert!(m.contains("shaft `c`") && m.contains("0.25") && m.contains("via a → stage 3"));
    }

    #[test]
    fn spectraquest_two_stage() {
        // 32/80 then 48/64: intermediate 0.4×, output 0.3×, second mesh 48·0.4 = 19.2×.
        let d =
            Drivetrain::from_toml_str(include_str!("../../gearboxes/spectraquest.toml")).unwrap();
        assert!(close(d.shaft_ratio("intermediate").unwrap(), 0.4));
        assert!(close(d.shaft_ratio("output").unwrap(), 0.3));
        let f = d.stage_frequencies(1.0);
        assert!(close(f[0].mesh_frequency_hz, 32.0));
        assert!(close(f[1].mesh_frequency_hz, 19.2));
        assert!(close(f[1].gears[1].fault_frequency_hz, 0.3));
    }

    #[test]
    fn one_stage_shorthand() {
        let d = Drivetrain::one_stage(25, 100);
        assert_eq!(d.reference_shaft(), "pinion shaft");
        assert_eq!(d.shaft_ratio("wheel shaft"), Some(0.25));
        let g = d.gears();
        assert_eq!(
            (g[0].name.as_str(), g[1].name.as_str()),
            ("pinion 25T", "wheel 100T")
        );
        assert_eq!(g[1].shaft.as_deref(), Some("wheel shaft"));
        assert_eq!(d.twin_stage().map(|s| s.name.as_str()), Some("stage"));
        assert!(close(d.stage_frequencies(20.0)[0].mesh_frequency_hz, 500.0));
        // The shorthand equals the same description parsed from TOML.
        let text = r#"
[[shafts]]
name = "pinion shaft"
[[shafts]]
name = "wheel shaft"
[[stages]]
name = "stage"
pinion = { name = "pinion 25T", shaft = "pinion shaft", teeth = 25 }
wheel = { name = "wheel 100T", shaft = "wheel shaft", teeth = 100 }
"#;
        let parsed = Drivetrain::from_toml_str(text).unwrap();
        assert_eq!(parsed, d);
        assert!(Drivetrain::try_one_stage(2, 100).is_err());
    }

    #[test]
    fn with_tach_moves_the_reference() {
        let d = Drivetrain::one_stage(25, 100)
            .with_tach("wheel shaft", 1)
            .unwrap();
        assert_eq!(d.reference_shaft(), "wheel shaft");
        assert_eq!(d.shaft_ratio("pinion shaft"), Some(4.0));
        assert_eq!(d.tach().map(|t| t.pulses_per_rev), Some(1));
        let e = Drivetrain::one_stage(25, 100)
            .with_tach("nope", 1)
            .unwrap_err();
        assert!(
            e.to_string().contains("`pinion shaft`, `wheel shaft`"),
            "{e}"
        );
        assert!(Drivetrain::one_stage(25, 100)
            .with_tach("wheel shaft", 0)
            .is_err());
    }

    #[test]
    fn twin_stage_default_is_fastest_pinion() {
        // Stage 2's pinion (on b, 0.5×) is slower than stage 1's (a, 1×) and stage 3's (a).
        let d = Drivetrain::from_toml_str(&triangle(40)).unwrap();
        assert_eq!(d.twin_stage().map(|s| s.name.as_str()), Some("stage 1"));
        let text = format!("twin_stage = \"stage 2\"\n{}", triangle(40));
        let d = Drivetrain::from_toml_str(&text).unwrap();
        assert_eq!(d.twin_stage().map(|s| s.name.as_str()), Some("stage 2"));
    }
}
