//! The linearised gear pair as matrices in SI units and the original 8 coordinates
//! u = (x1, y1, z1, θ1, x2, y2, z2, θ2): M ü + C u̇ + K u = forcing.
//!
//! Built from the physical description directly (not from [`super::eom`]), so it is an independent
//! check of the non-dimensional equations. With b = 0 and constant k the model is exactly this
//! system: the mesh adds k0 B gᵀ to the stiffness and c_m B gᵀ to the damping, where g = ∂p/∂u and
//! B holds the generalised force per unit mesh force (B = g for the consistent projection).

use nalgebra::{Complex, DMatrix, DVector, SymmetricEigen};

use super::config::Config;
use super::error::ConfigError;
use super::params::Derived;

/// Number of coordinates of the 8-DOF model.
pub const N: usize = 8;

/// Mass, damping and stiffness of the linearised 8-DOF system, with the mesh vectors.
#[derive(Debug, Clone)]
pub struct LinearSystem {
    /// diag(m1, m1, m1, J1, m2, m2, m2, J2).
    pub mass: DMatrix<f64>,
    /// Bearing damping plus c_m B gᵀ.
    pub damping: DMatrix<f64>,
    /// Bearing stiffness plus k0 B gᵀ.
    pub stiffness: DMatrix<f64>,
    /// g = ∂p/∂u.
    pub dte_gradient: DVector<f64>,
    /// B: generalised force per unit normal mesh force (sign: force on the coordinates is −B F).
    pub force_map: DVector<f64>,
    /// k0 (N/m).
    pub mesh_stiffness_npm: f64,
    /// c_m (N·s/m).
    pub mesh_damping_nspm: f64,
}

impl LinearSystem {
    /// The linearisation with the mean stiffness k0 (contact kept, b = 0).
    pub fn new(config: &Config) -> Result<Self, ConfigError> {
        let d = Derived::from_config(config)?;
        let g = &d.geometry;
        let lambda = d.projection_factor;
        let (s, c, t) = (g.sin_line, g.cos_line, g.tan_helix);
        let (rb1, rb2) = (g.wheel_base_radius_m, g.pinion_base_radius_m);
        let dte_gradient = DVector::from_vec(vec![s, c, t, rb1, -s, -c, -t, -rb2]);
        let force_map = DVector::from_vec(vec![
            lambda * s,
            lambda * c,
            t,
            lambda * rb1,
            -lambda * s,
            -lambda * c,
            -t,
            -lambda * rb2,
        ]);
        let (w, p) = (&config.wheel, &config.pinion);
        let masses = [
            w.mass_kg,
            w.mass_kg,
            w.mass_kg,
            w.inertia_kgm2,
            p.mass_kg,
            p.mass_kg,
            p.mass_kg,
            p.inertia_kgm2,
        ];
        let mass = DMatrix::from_diagonal(&DVector::from_row_slice(&masses));
        let mut stiffness = DMatrix::zeros(N, N);
        let mut damping = DMatrix::zeros(N, N);
        let xi_b = config.bearings.damping_ratio;
        for (gear, offset) in [(w, 0), (p, 4)] {
            for axis in 0..3 {
                let k = gear.bearing_stiffness_npm[axis];
                stiffness[(offset + axis, offset + axis)] = k;
                damping[(offset + axis, offset + axis)] = 2.0 * xi_b * (k * gear.mass_kg).sqrt();
            }
        }
        let k0 = config.mesh.mean_stiffness_npm;
        let coupling = &force_map * dte_gradient.transpose();
        stiffness += &coupling * k0;
        damping += &coupling * d.mesh_damping_nspm;
        Ok(LinearSystem {
            mass,
            damping,
            stiffness,
            dte_gradient,
            force_map,
            mesh_stiffness_npm: k0,
            mesh_damping_nspm: d.mesh_damping_nspm,
        })
    }

    /// Undamped natural frequencies (Hz), ascending, from the eigenvalues of M⁻¹K. The rigid-body
    /// rotation gives one frequency near 0. M⁻¹K is similar to M^-½ K M^-½; that matrix is
    /// symmetric for the consistent projection and is symmetrised otherwise (the seed projection's
    /// asymmetry is small; use [`Self::dte_response_to_error`] for exact seed dynamics).
    pub fn natural_frequencies_hz(&self) -> Vec<f64> {
        let m_inv_sqrt = self.mass.map_diagonal(|m| 1.0 / m.sqrt());
        let m_inv_sqrt = DMatrix::from_diagonal(&m_inv_sqrt);
        let a = &m_inv_sqrt * &self.stiffness * &m_inv_sqrt;
        let a = (&a + a.transpose()) * 0.5;
        let eig = SymmetricEigen::new(a);
        let mut f: Vec<f64> = eig
            .eigenvalues
            .iter()
            .map(|l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI))
            .collect();
        f.sort_by(f64::total_cmp);
        f
    }

    /// Complex amplitude of the DTE p for a transmission error e(t) = e1 sin(ω t): the steady
    /// response of the linear system, p = gᵀu − e, with forcing B (k0 e + c_m ė).
    pub fn dte_response_to_error(&self, e1_m: f64, omega_rad_s: f64) -> Option<Complex<f64>> {
        let i = Complex::new(0.0, 1.0);
        let dynamic = self
            .mass
            .map(|m| Complex::new(-omega_rad_s * omega_rad_s * m, 0.0))
            + self.damping.map(|c| i * omega_rad_s * c)
            + self.stiffness.map(|k| Complex::new(k, 0.0));
        let drive = Complex::new(
            self.mesh_stiffness_npm,
            omega_rad_s * self.mesh_damping_nspm,
        );
        let rhs = self.force_map.map(|b| Complex::new(b, 0.0) * drive * e1_m);
        let u = dynamic.lu().solve(&rhs)?;
        let p: Complex<f64> = self
            .dte_gradient
            .iter()
            .zip(u.iter())
            .map(|(g, u)| *u * *g)
            .sum();
        Some(p - Complex::new(e1_m, 0.0))
    }
}
