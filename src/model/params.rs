//! Derived quantities: geometry, speeds, the mesh's equivalent mass and natural frequency, and the
//! coefficients of the non-dimensional equations of motion (`gear-model.md`, "Geometry",
//! "Non-dimensional form").

use serde::Serialize;
use std::f64::consts::PI;

use super::config::{Config, ContactRatio, Projection};
use super::error::ConfigError;

/// Geometry derived from the module, teeth, helix and pressure angles.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Geometry {
    /// Transverse pressure angle α_t = atan(tan α_n / cos β) (rad).
    pub transverse_pressure_angle_rad: f64,
    /// Helix angle β (rad).
    pub helix_angle_rad: f64,
    /// Pitch radius of the wheel r_1 = m_n Z_1 / (2 cos β) (m).
    pub wheel_pitch_radius_m: f64,
    /// Pitch radius of the pinion (m).
    pub pinion_pitch_radius_m: f64,
    /// Base radius of the wheel r_b1 = r_1 cos α_t (m).
    pub wheel_base_radius_m: f64,
    /// Base radius of the pinion (m).
    pub pinion_base_radius_m: f64,
    /// Centre distance a = r_1 + r_2 (m).
    pub centre_distance_m: f64,
    /// Transverse base pitch p_bt = π m_n cos α_t / cos β (m).
    pub transverse_base_pitch_m: f64,
    /// Transverse contact ratio ε_α (derived for standard teeth, or as configured).
    pub contact_ratio: f64,
    /// Face (overlap) contact ratio ε_β = width · sin β / (π m_n).
    pub face_contact_ratio: f64,
    /// s = sin(α − α_t): weight of x in the DTE.
    pub sin_line: f64,
    /// c = cos(α − α_t): weight of y in the DTE.
    pub cos_line: f64,
    /// t_β = tan β: weight of z in the DTE.
    pub tan_helix: f64,
}

impl Geometry {
    /// Derives the geometry (`gear-model.md`, "Geometry (derived)").
    pub fn from_config(config: &Config) -> Result<Self, ConfigError> {
        let g = &config.geometry;
        let mn = g.normal_module_m;
        let beta = g.helix_angle_deg.to_radians();
        let alpha_n = g.normal_pressure_angle_deg.to_radians();
        let alpha_t = (alpha_n.tan() / beta.cos()).atan();
        let r1 = mn * f64::from(config.wheel.teeth) / (2.0 * beta.cos());
        let r2 = mn * f64::from(config.pinion.teeth) / (2.0 * beta.cos());
        let (rb1, rb2) = (r1 * alpha_t.cos(), r2 * alpha_t.cos());
        let a = r1 + r2;
        let pbt = PI * mn * alpha_t.cos() / beta.cos();
        let contact_ratio = match config.mesh.contact_ratio {
            ContactRatio::Value(v) => v,
            ContactRatio::Auto(_) => {
                let (ra1, ra2) = (r1 + mn, r2 + mn);
                ((ra1 * ra1 - rb1 * rb1).sqrt() + (ra2 * ra2 - rb2 * rb2).sqrt()
                    - a * alpha_t.sin())
                    / pbt
            }
        };
        if !(contact_ratio.is_finite() && contact_ratio >= 1.0) {
            return Err(ConfigError::Impossible(format!(
                "the derived transverse contact ratio is {contact_ratio:.4} (< 1): teeth lose contact \
                 between pairs; set mesh.contact_ratio or change the geometry"
            )));
        }
        let line = g.centre_line_angle_deg.to_radians() - alpha_t;
        Ok(Geometry {
            transverse_pressure_angle_rad: alpha_t,
            helix_angle_rad: beta,
            wheel_pitch_radius_m: r1,
            pinion_pitch_radius_m: r2,
            wheel_base_radius_m: rb1,
            pinion_base_radius_m: rb2,
            centre_distance_m: a,
            transverse_base_pitch_m: pbt,
            contact_ratio,
            face_contact_ratio: g.face_width_m * beta.sin() / (PI * mn),
            sin_line: line.sin(),
            cos_line: line.cos(),
            tan_helix: beta.tan(),
        })
    }
}

/// Shaft and mesh speeds at the operating point.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Speeds {
    /// Pinion speed ω2 = 2π n_p / 60 (rad/s).
    pub pinion_rad_s: f64,
    /// Wheel speed ω1 = ω2 Z2 / Z1 (rad/s).
    pub wheel_rad_s: f64,
    /// Mesh frequency ω_e = Z2 ω2 (rad/s).
    pub mesh_rad_s: f64,
    /// Pinion rotation frequency (Hz).
    pub pinion_hz: f64,
    /// Wheel rotation frequency (Hz).
    pub wheel_hz: f64,
    /// Mesh frequency (Hz).
    pub mesh_hz: f64,
    /// Mesh period T_m = 2π / ω_e (s).
    pub mesh_period_s: f64,
}

impl Speeds {
    /// Speeds for a pinion speed in rpm and the two tooth counts.
    pub fn new(pinion_rpm: f64, wheel_teeth: u32, pinion_teeth: u32) -> Self {
        let pinion_rad_s = 2.0 * PI * pinion_rpm / 60.0;
        let wheel_rad_s = pinion_rad_s * f64::from(pinion_teeth) / f64::from(wheel_teeth);
        let mesh_rad_s = f64::from(pinion_teeth) * pinion_rad_s;
        Speeds {
            pinion_rad_s,
            wheel_rad_s,
            mesh_rad_s,
            pinion_hz: pinion_rad_s / (2.0 * PI),
            wheel_hz: wheel_rad_s / (2.0 * PI),
            mesh_hz: mesh_rad_s / (2.0 * PI),
            mesh_period_s: 2.0 * PI / mesh_rad_s,
        }
    }
}

/// Every derived number of the model, dimensional and dimensionless.
#[derive(Debug, Clone, Serialize)]
pub struct Derived {
    /// Geometry.
    pub geometry: Geometry,
    /// Speeds.
    pub speeds: Speeds,
    /// Projection factor λ (cos α_n cos β for `seed`, 1 for `consistent`).
    pub projection_factor: f64,
    /// Equivalent mass m_e = J1 J2 / (J1 r_b2² + J2 r_b1²) (kg).
    pub equivalent_mass_kg: f64,
    /// ω_n = √(k0 / m_e) (rad/s).
    pub natural_rad_s: f64,
    /// Mesh damping c_m = 2 ξ √(k0 m_e) (N·s/m).
    pub mesh_damping_nspm: f64,
    /// Wheel torque T1 = T2 r_b1 / r_b2 (N·m).
    pub wheel_torque_nm: f64,
    /// Static DTE b + T2 / (λ r_b2 k0) (m).
    pub static_dte_m: f64,
    /// Ω_e = ω_e / ω_n.
    pub omega_e: f64,
    /// D = b / b_c.
    pub backlash_dimensionless: f64,
    /// Step h = T_m / steps_per_mesh (s).
    pub step_s: f64,
    /// Step in τ = ω_n t.
    pub step_tau: f64,
    /// Mesh periods in one forcing period (the least common period of all excitations).
    pub forcing_mesh_periods: u32,
}

impl Derived {
    /// Derives everything from a checked configuration.
    pub fn from_config(config: &Config) -> Result<Self, ConfigError> {
        let geometry = Geometry::from_config(config)?;
        let speeds = Speeds::new(
            config.operating.pinion_rpm,
            config.wheel.teeth,
            config.pinion.teeth,
        );
        let projection_factor = match config.mesh.projection {
            Projection::Seed => {
                config.geometry.normal_pressure_angle_deg.to_radians().cos()
                    * geometry.helix_angle_rad.cos()
            }
            Projection::Consistent => 1.0,
        };
        let (j1, j2) = (config.wheel.inertia_kgm2, config.pinion.inertia_kgm2);
        let (rb1, rb2) = (geometry.wheel_base_radius_m, geometry.pinion_base_radius_m);
        let me = j1 * j2 / (j1 * rb2 * rb2 + j2 * rb1 * rb1);
        let k0 = config.mesh.mean_stiffness_npm;
        let natural_rad_s = (k0 / me).sqrt();
        let t2 = config.load.pinion_torque_nm;
        let step_s = speeds.mesh_period_s / f64::from(config.sim.steps_per_mesh);
        Ok(Derived {
            geometry,
            speeds,
            projection_factor,
            equivalent_mass_kg: me,
            natural_rad_s,
            mesh_damping_nspm: 2.0 * config.mesh.damping_ratio * (k0 * me).sqrt(),
            wheel_torque_nm: t2 * rb1 / rb2,
            static_dte_m: config.mesh.backlash_m + t2 / (projection_factor * rb2 * k0),
            omega_e: speeds.mesh_rad_s / natural_rad_s,
            backlash_dimensionless: config.mesh.backlash_m / config.sim.characteristic_length_m,
            step_s,
            step_tau: step_s * natural_rad_s,
            forcing_mesh_periods: forcing_mesh_periods(config),
        })
    }
}

/// Mesh periods in the least common period of the active excitations (`gear-model.md`, "Sections"):
/// 1 with no eccentricity and no defect, Z2 with only pinion-rate terms, Z1 with only wheel-rate
/// terms, lcm(Z1, Z2) with both.
pub fn forcing_mesh_periods(config: &Config) -> u32 {
    use super::config::DefectGear;
    let defect_on = config.defect.severity > 0.0;
    let wheel_rate = config.wheel.eccentricity_m != 0.0
        || (defect_on && config.defect.gear == DefectGear::Wheel);
    let pinion_rate = config.pinion.eccentricity_m != 0.0
        || (defect_on && config.defect.gear == DefectGear::Pinion);
    let (z1, z2) = (config.wheel.teeth, config.pinion.teeth);
    match (wheel_rate, pinion_rate) {
        (false, false) => 1,
        (false, true) => z2,
        (true, false) => z1,
        (true, true) => lcm(z1, z2),
    }
}

fn lcm(a: u32, b: u32) -> u32 {
    let (mut x, mut y) = (a, b);
    while y != 0 {
        (x, y) = (y, x % y);
    }
    a / x * b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geometry_matches_the_spec_values() {
        let d = Derived::from_config(&Config::paper()).unwrap();
        let g = d.geometry;
        assert!((g.transverse_pressure_angle_rad.to_degrees() - 20.647).abs() < 5e-4);
        assert!((g.wheel_base_radius_m - 0.33907).abs() < 5e-6);
        assert!((g.pinion_base_radius_m - 0.08477).abs() < 5e-6);
        assert!(
            (g.contact_ratio - 1.647).abs() < 1e-3,
            "{}",
            g.contact_ratio
        );
        assert!((g.sin_line - 0.9358).abs() < 1e-4 && (g.cos_line - 0.3526).abs() < 1e-4);
        assert!(
            (d.equivalent_mass_kg - 21.65).abs() < 0.01,
            "{}",
            d.equivalent_mass_kg
        );
        assert!(
            (d.natural_rad_s - 5049.5).abs() < 0.5,
            "{}",
            d.natural_rad_s
        );
        assert!((d.omega_e - 0.526).abs() < 1e-3);
        assert!((d.speeds.mesh_hz - 422.92).abs() < 5e-3);
        assert!((d.speeds.pinion_hz - 16.917).abs() < 1e-3);
        assert!((d.speeds.wheel_hz - 4.229).abs() < 1e-3);
        assert_eq!(d.forcing_mesh_periods, 100);
    }

    #[test]
    fn forcing_period_follows_the_active_excitations() {
        let base = Config::paper()
            .with_override("wheel.eccentricity_m=0")
            .unwrap()
            .with_override("pinion.eccentricity_m=0")
            .unwrap();
        assert_eq!(forcing_mesh_periods(&base), 1);
        let pinion = base.with_override("defect.gear=pinion").unwrap();
        assert_eq!(forcing_mesh_periods(&pinion), 1, "severity 0 is no defect");
        let pinion = pinion.with_override("defect.severity=0.4").unwrap();
        assert_eq!(forcing_mesh_periods(&pinion), 25);
        let wheel = base
            .with_override("defect.gear=wheel")
            .unwrap()
            .with_override("defect.severity=0.4")
            .unwrap();
        assert_eq!(forcing_mesh_periods(&wheel), 100);
        assert_eq!(lcm(100, 30), 300);
    }
}
