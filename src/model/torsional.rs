//! The 1-DOF torsional reduction of the mesh: rigid bearings, one relative coordinate,
//! P″ + 2ξ P′ + κ(τ) f(P) = L (`gear-model.md`, check 6).
//!
//! It keeps the mesh law of the full model (the same backlash function) with any stiffness wave,
//! so parametric resonance can be studied against Mathieu's equation.

use super::mesh::backlash;
use super::rk4::rk4_step;

/// P″ + 2ξ P′ + κ(τ) f(P; D) = L in τ = ω_n t.
pub struct TorsionalReduction<K: Fn(f64) -> f64> {
    /// κ(τ) = k(τ)/k0.
    pub stiffness: K,
    /// Mesh damping ratio ξ.
    pub damping_ratio: f64,
    /// Dimensionless half gap D.
    pub backlash: f64,
    /// Dimensionless load L = T2 / (r_b2 k0 b_c).
    pub load: f64,
}

impl<K: Fn(f64) -> f64> TorsionalReduction<K> {
    /// d/dτ of (P, P′).
    pub fn derivative(&self, tau: f64, x: &[f64; 2]) -> [f64; 2] {
        let restoring = (self.stiffness)(tau) * backlash(x[0], self.backlash);
        [
            x[1],
            self.load - 2.0 * self.damping_ratio * x[1] - restoring,
        ]
    }

    /// Integrates from τ0 over `steps` RK4 steps of size h.
    pub fn integrate(&self, tau0: f64, x0: [f64; 2], h: f64, steps: usize) -> [f64; 2] {
        (0..steps).fold(x0, |x, n| {
            rk4_step(|t, y| self.derivative(t, y), tau0 + n as f64 * h, &x, h)
        })
    }

    /// The monodromy (Floquet) matrix over one period T of a linear (D = 0, L = 0) reduction:
    /// its columns are the states after T from (1, 0) and (0, 1).
    pub fn monodromy(&self, period: f64, steps: usize) -> [[f64; 2]; 2] {
        let h = period / steps as f64;
        let a = self.integrate(0.0, [1.0, 0.0], h, steps);
        let b = self.integrate(0.0, [0.0, 1.0], h, steps);
        [[a[0], b[0]], [a[1], b[1]]]
    }
}
