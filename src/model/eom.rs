//! The equations of motion in non-dimensional form (`gear-model.md`, "Equations of motion",
//! "Non-dimensional form").
//!
//! Coordinates, all divided by b_c, time τ = ω_n t, ′ = d/dτ:
//! `[x_w, y_w, z_w, x_p, y_p, z_p, q]` then their velocities, where q = (r_b1 θ1 − r_b2 θ2) / b_c is
//! the relative torsional coordinate (an exact linear change of variables from θ1, θ2).
//! Dividing each equation by m_i b_c ω_n² gives, with Φ = F / (k0 b_c) = κ f(P) + 2ξ P′:
//!
//! - x_i″ + 2ξ_b (ω_xi/ω_n) x_i′ + (ω_xi/ω_n)² x_i = ∓ (m_e/m_i) λ s Φ + (ρ_i/b_c) Ω_i² cos Ω_i τ
//! - y_i″ + … = ∓ (m_e/m_i) λ c Φ − g/(b_c ω_n²) + (ρ_i/b_c) Ω_i² sin Ω_i τ
//! - z_i″ + … = ∓ (m_e/m_i) t_β Φ
//! - q″ = T2 / (r_b2 k0 b_c) − λ Φ  (from r_b1 θ̈1 − r_b2 θ̈2 with T1 = T2 r_b1/r_b2)
//!
//! (upper sign wheel, lower sign pinion), and
//! P = q + [(x_w + R_w cos Ω_w τ) − (x_p + R_p cos Ω_p τ)] s + (y_w − y_p) c + (z_w − z_p) t_β − E(τ).

use super::config::Config;
use super::excitation::Forcing;
use super::mesh::{backlash, backlash_slope};
use super::params::Derived;

/// Degrees of freedom of the reduced system (six translations and the relative rotation).
pub const DOF: usize = 7;
/// Length of the state vector (positions then velocities).
pub const STATE_LEN: usize = 2 * DOF;
/// The dimensionless state.
pub type State = [f64; STATE_LEN];
/// Index of q (relative rotation) in the state.
pub const Q: usize = 6;

/// Names of the six translational coordinates, in state order.
pub const TRANSLATIONS: [&str; 6] = [
    "wheel_x", "wheel_y", "wheel_z", "pinion_x", "pinion_y", "pinion_z",
];

/// The constant coefficients of the non-dimensional equations.
#[derive(Debug, Clone, PartialEq)]
pub struct Coefficients {
    /// (ω_ij/ω_n)² per translation.
    pub stiffness: [f64; 6],
    /// 2 ξ_b ω_ij/ω_n per translation.
    pub damping: [f64; 6],
    /// Acceleration per unit Φ: ∓(m_e/m_i)·(λ s, λ c, t_β).
    pub mesh_gain: [f64; 6],
    /// ∂P/∂x_i: (s, c, t_β, −s, −c, −t_β); ∂P/∂q = 1.
    pub dte_weight: [f64; 6],
    /// −λ: q″ per unit Φ.
    pub torsion_gain: f64,
    /// T2 / (r_b2 k0 b_c).
    pub load: f64,
    /// g / (b_c ω_n²).
    pub gravity: f64,
    /// 2ξ (mesh damping).
    pub two_xi: f64,
    /// D = b / b_c.
    pub backlash: f64,
    /// s = sin(α − α_t).
    pub sin_line: f64,
    /// R_w = ρ_w / b_c.
    pub ecc_wheel: f64,
    /// R_p = ρ_p / b_c.
    pub ecc_pinion: f64,
    /// Ω_w = ω1 / ω_n.
    pub omega_wheel: f64,
    /// Ω_p = ω2 / ω_n.
    pub omega_pinion: f64,
    /// n / n̄: the transmission error's rate dE/dτ is tabulated at the configured speed n̄ and
    /// scales with the speed (1 at constant speed; see [`super::operation`]).
    pub error_rate_scale: f64,
}

impl Coefficients {
    /// The coefficients for a configuration and its derived quantities.
    pub fn new(config: &Config, derived: &Derived) -> Self {
        let wn = derived.natural_rad_s;
        let me = derived.equivalent_mass_kg;
        let bc = config.sim.characteristic_length_m;
        let g = &derived.geometry;
        let lambda = derived.projection_factor;
        let xi_b = config.bearings.damping_ratio;
        let mut stiffness = [0.0; 6];
        let mut damping = [0.0; 6];
        let mut mesh_gain = [0.0; 6];
        let weights = [g.sin_line, g.cos_line, g.tan_helix];
        let projected = [lambda * g.sin_line, lambda * g.cos_line, g.tan_helix];
        for (gear, sign, offset) in [(&config.wheel, -1.0, 0), (&config.pinion, 1.0, 3)] {
            for axis in 0..3 {
                let w = (gear.bearing_stiffness_npm[axis] / gear.mass_kg).sqrt() / wn;
                stiffness[offset + axis] = w * w;
                damping[offset + axis] = 2.0 * xi_b * w;
                mesh_gain[offset + axis] = sign * me / gear.mass_kg * projected[axis];
            }
        }
        let dte_weight = [
            weights[0],
            weights[1],
            weights[2],
            -weights[0],
            -weights[1],
            -weights[2],
        ];
        Coefficients {
            stiffness,
            damping,
            mesh_gain,
            dte_weight,
            torsion_gain: -lambda,
            load: config.load.pinion_torque_nm
                / (g.pinion_base_radius_m * config.mesh.mean_stiffness_npm * bc),
            gravity: config.load.gravity_mps2 / (bc * wn * wn),
            two_xi: 2.0 * config.mesh.damping_ratio,
            backlash: derived.backlash_dimensionless,
            sin_line: g.sin_line,
            ecc_wheel: config.wheel.eccentricity_m / bc,
            ecc_pinion: config.pinion.eccentricity_m / bc,
            omega_wheel: derived.speeds.wheel_rad_s / wn,
            omega_pinion: derived.speeds.pinion_rad_s / wn,
            error_rate_scale: 1.0,
        }
    }

    /// The DTE P and its rate P′ at a state and stage.
    #[inline(always)]
    pub fn dte(&self, x: &State, f: &Forcing) -> (f64, f64) {
        let mut p = x[Q];
        let mut v = x[DOF + Q];
        for i in 0..6 {
            p += self.dte_weight[i] * x[i];
            v += self.dte_weight[i] * x[DOF + i];
        }
        let s = self.sin_line;
        p += s * (self.ecc_wheel * f.cos_wheel - self.ecc_pinion * f.cos_pinion) - f.error;
        v += s
            * (self.ecc_pinion * self.omega_pinion * f.sin_pinion
                - self.ecc_wheel * self.omega_wheel * f.sin_wheel)
            - f.error_rate * self.error_rate_scale;
        (p, v)
    }

    /// The state derivative dX/dτ and the mesh quantities at that stage.
    #[inline(always)]
    pub fn derivative(&self, x: &State, f: &Forcing) -> (State, MeshTerms) {
        let (p, p_rate) = self.dte(x, f);
        let phi = f.kappa * backlash(p, self.backlash) + self.two_xi * p_rate;
        let mut dx = [0.0; STATE_LEN];
        dx[..DOF].copy_from_slice(&x[DOF..]);
        for i in 0..6 {
            dx[DOF + i] =
                self.mesh_gain[i] * phi - self.stiffness[i] * x[i] - self.damping[i] * x[DOF + i];
        }
        let ew = self.ecc_wheel * self.omega_wheel * self.omega_wheel;
        let ep = self.ecc_pinion * self.omega_pinion * self.omega_pinion;
        dx[DOF] += ew * f.cos_wheel;
        dx[DOF + 1] += ew * f.sin_wheel - self.gravity;
        dx[DOF + 3] += ep * f.cos_pinion;
        dx[DOF + 4] += ep * f.sin_pinion - self.gravity;
        dx[DOF + Q] = self.load + self.torsion_gain * phi;
        let terms = MeshTerms {
            dte: p,
            dte_rate: p_rate,
            force: phi,
            stiffness_slope: f.kappa * backlash_slope(p, self.backlash),
        };
        (dx, terms)
    }

    /// The tangent (variational) derivative J·v, with J the Jacobian at a stage whose
    /// κ f′(P) is `stiffness_slope`. Exact: f is continuous and piecewise linear.
    #[inline(always)]
    pub fn tangent_derivative(&self, v: &State, stiffness_slope: f64) -> State {
        let mut dp = v[Q];
        let mut dv = v[DOF + Q];
        for i in 0..6 {
            dp += self.dte_weight[i] * v[i];
            dv += self.dte_weight[i] * v[DOF + i];
        }
        let dphi = stiffness_slope * dp + self.two_xi * dv;
        let mut dx = [0.0; STATE_LEN];
        dx[..DOF].copy_from_slice(&v[DOF..]);
        for i in 0..6 {
            dx[DOF + i] =
                self.mesh_gain[i] * dphi - self.stiffness[i] * v[i] - self.damping[i] * v[DOF + i];
        }
        dx[DOF + Q] = self.torsion_gain * dphi;
        dx
    }
}

/// Mesh quantities at one stage, dimensionless.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MeshTerms {
    /// P = p / b_c.
    pub dte: f64,
    /// P′ = ṗ / (b_c ω_n).
    pub dte_rate: f64,
    /// Φ = F / (k0 b_c).
    pub force: f64,
    /// κ f′(P): the mesh's contribution to the Jacobian.
    pub stiffness_slope: f64,
}
