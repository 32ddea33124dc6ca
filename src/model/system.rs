//! The gear pair as one integrable system: configuration, derived quantities, coefficients and
//! excitation tables, with the RK4 step and its tangent twin.

use super::config::Config;
use super::eom::{Coefficients, MeshTerms, State, DOF, Q, STATE_LEN};
use super::error::ConfigError;
use super::excitation::{Clock, Excitation};
use super::params::Derived;
use super::rk4::{axpy, combine};

/// What the sensors could see at one step, dimensionless (see [`GearModel::to_si`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Observation {
    /// Mesh terms (P, P′, Φ) at the step.
    pub mesh: MeshTerms,
    /// Translational accelerations x_i″ (wheel x, y, z, pinion x, y, z).
    pub acceleration: [f64; 6],
    /// Measured transmission error q = (r_b1 θ1 − r_b2 θ2) / b_c.
    pub transmission_error: f64,
}

/// An [`Observation`] in SI units.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ObservationSi {
    /// DTE p (m).
    pub dte_m: f64,
    /// ṗ (m/s).
    pub dte_rate_mps: f64,
    /// Mesh force F (N).
    pub mesh_force_n: f64,
    /// Bearing-housing accelerations (m/s²), wheel x, y, z, pinion x, y, z.
    pub acceleration_mps2: [f64; 6],
    /// r_b1 θ1 − r_b2 θ2 (m).
    pub transmission_error_m: f64,
}

/// The helical gear pair ready to integrate.
#[derive(Debug, Clone)]
pub struct GearModel {
    /// The configuration it was built from.
    pub config: Config,
    /// Derived quantities.
    pub derived: Derived,
    /// Coefficients of the non-dimensional equations.
    pub coefficients: Coefficients,
    excitation: Excitation,
    /// The RK4 step h_τ at the current speed (the configured one until
    /// [`GearModel::set_operating`]).
    step_tau: f64,
    /// The speed-dependent coefficients at the configured operating point.
    nominal: Nominal,
}

/// The coefficients that [`GearModel::set_operating`] scales, at the configured point.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Nominal {
    step_tau: f64,
    omega_wheel: f64,
    omega_pinion: f64,
    load: f64,
    pinion_torque_nm: f64,
}

impl GearModel {
    /// Builds the model of a checked configuration.
    pub fn new(config: &Config) -> Result<Self, ConfigError> {
        config.validate()?;
        let derived = Derived::from_config(config)?;
        let coefficients = Coefficients::new(config, &derived);
        let nominal = Nominal {
            step_tau: derived.step_tau,
            omega_wheel: coefficients.omega_wheel,
            omega_pinion: coefficients.omega_pinion,
            load: coefficients.load,
            pinion_torque_nm: config.load.pinion_torque_nm,
        };
        Ok(GearModel {
            excitation: Excitation::new(config, &derived),
            coefficients,
            step_tau: derived.step_tau,
            nominal,
            derived,
            config: config.clone(),
        })
    }

    /// Moves the operating point (varying operation, [`super::operation`]): the pinion speed
    /// becomes `speed_ratio` times the configured one and the pinion torque `pinion_torque_nm`.
    /// The excitation tables stay indexed by mesh angle, so the step h_τ follows the speed
    /// (h̄_τ / ratio), as do Ω_w, Ω_p and the transmission error's rate; the load term follows
    /// the torque. At ratio 1 and the configured torque every coefficient is the configured one
    /// bit for bit.
    pub fn set_operating(&mut self, speed_ratio: f64, pinion_torque_nm: f64) {
        let n = &self.nominal;
        let torque_ratio = if n.pinion_torque_nm == pinion_torque_nm {
            1.0
        } else if n.pinion_torque_nm > 0.0 {
            pinion_torque_nm / n.pinion_torque_nm
        } else {
            f64::NAN
        };
        let c = &mut self.coefficients;
        c.omega_wheel = n.omega_wheel * speed_ratio;
        c.omega_pinion = n.omega_pinion * speed_ratio;
        c.error_rate_scale = speed_ratio;
        c.load = if torque_ratio.is_nan() {
            // A model configured at zero torque: the load term from its definition.
            pinion_torque_nm
                / (self.derived.geometry.pinion_base_radius_m
                    * self.config.mesh.mean_stiffness_npm
                    * self.config.sim.characteristic_length_m)
        } else {
            n.load * torque_ratio
        };
        self.step_tau = n.step_tau / speed_ratio;
    }

    /// The current RK4 step h_τ (dimensionless).
    pub fn step_tau(&self) -> f64 {
        self.step_tau
    }

    /// Gives the configured defect gear a defect of `severity` from the next step on (`none`
    /// or severity 0 heals it); the tooth is the configured one. The rig uses it for a defect
    /// that appears in service.
    pub fn set_defect(&mut self, gear: super::config::DefectGear, severity: f64) {
        self.config.defect.gear = gear;
        self.config.defect.severity = severity;
        self.excitation.set_defect(&self.config);
    }

    /// The excitation tables (shared by the lanes of an ensemble, [`super::ensemble`]).
    pub(super) fn excitation(&self) -> &Excitation {
        &self.excitation
    }

    /// Steps per mesh period.
    pub fn steps_per_mesh(&self) -> u64 {
        u64::from(self.config.sim.steps_per_mesh)
    }

    /// Steps per forcing period (the least common period of all excitations).
    pub fn steps_per_forcing_period(&self) -> u64 {
        self.steps_per_mesh() * u64::from(self.derived.forcing_mesh_periods)
    }

    /// The spec's initial state: at rest, translations 0, θ1 = 0, and θ2 such that
    /// p(0) = b + T2 / (λ r_b2 k0).
    pub fn initial_state(&self) -> State {
        let clock = self.excitation.clock_at_step(0);
        let f = self.excitation.at(&clock);
        let mut x = [0.0; STATE_LEN];
        let target = self.derived.static_dte_m / self.config.sim.characteristic_length_m;
        let (p_with_q_zero, _) = self.coefficients.dte(&x, &f);
        x[Q] = target - p_with_q_zero;
        x
    }

    /// The clock at step n.
    pub fn clock_at_step(&self, step: u64) -> Clock {
        self.excitation.clock_at_step(step)
    }

    /// The observation at the clock's time without stepping.
    pub fn observe(&self, x: &State, clock: &Clock) -> Observation {
        let f = self.excitation.at(clock);
        let (dx, mesh) = self.coefficients.derivative(x, &f);
        observation(x, &dx, mesh)
    }

    /// One RK4 step of h = T_m / steps_per_mesh; returns the observation at the step's start.
    #[inline]
    pub fn step(&self, x: &mut State, clock: &mut Clock) -> Observation {
        let h = self.step_tau;
        let c = &self.coefficients;
        let f0 = self.excitation.at(clock);
        let (k1, mesh) = c.derivative(x, &f0);
        self.excitation.advance_half(clock);
        let fh = self.excitation.at(clock);
        let (k2, _) = c.derivative(&axpy(x, 0.5 * h, &k1), &fh);
        let (k3, _) = c.derivative(&axpy(x, 0.5 * h, &k2), &fh);
        self.excitation.advance_half(clock);
        let f1 = self.excitation.at(clock);
        let (k4, _) = c.derivative(&axpy(x, h, &k3), &f1);
        let obs = observation(x, &k1, mesh);
        combine(x, h, &k1, &k2, &k3, &k4);
        obs
    }

    /// One RK4 step of the state and of K tangent vectors, each obeying v′ = J(x(τ)) v with J
    /// evaluated at the same stage states: the exact derivative of the RK4 map.
    #[inline]
    pub fn step_with_tangents<const K: usize>(
        &self,
        x: &mut State,
        tangents: &mut [State; K],
        clock: &mut Clock,
    ) -> Observation {
        let h = self.step_tau;
        let c = &self.coefficients;
        let f0 = self.excitation.at(clock);
        let (k1, m1) = c.derivative(x, &f0);
        self.excitation.advance_half(clock);
        let fh = self.excitation.at(clock);
        let (k2, m2) = c.derivative(&axpy(x, 0.5 * h, &k1), &fh);
        let (k3, m3) = c.derivative(&axpy(x, 0.5 * h, &k2), &fh);
        self.excitation.advance_half(clock);
        let f1 = self.excitation.at(clock);
        let (k4, m4) = c.derivative(&axpy(x, h, &k3), &f1);
        for v in tangents.iter_mut() {
            let l1 = c.tangent_derivative(v, m1.stiffness_slope);
            let l2 = c.tangent_derivative(&axpy(v, 0.5 * h, &l1), m2.stiffness_slope);
            let l3 = c.tangent_derivative(&axpy(v, 0.5 * h, &l2), m3.stiffness_slope);
            let l4 = c.tangent_derivative(&axpy(v, h, &l3), m4.stiffness_slope);
            combine(v, h, &l1, &l2, &l3, &l4);
        }
        let obs = observation(x, &k1, m1);
        combine(x, h, &k1, &k2, &k3, &k4);
        obs
    }

    /// Converts an observation to SI units.
    pub fn to_si(&self, obs: &Observation) -> ObservationSi {
        let bc = self.config.sim.characteristic_length_m;
        let wn = self.derived.natural_rad_s;
        let mut acceleration_mps2 = [0.0; 6];
        for (out, a) in acceleration_mps2.iter_mut().zip(obs.acceleration) {
            *out = a * bc * wn * wn;
        }
        ObservationSi {
            dte_m: obs.mesh.dte * bc,
            dte_rate_mps: obs.mesh.dte_rate * bc * wn,
            mesh_force_n: obs.mesh.force * self.config.mesh.mean_stiffness_npm * bc,
            acceleration_mps2,
            transmission_error_m: obs.transmission_error * bc,
        }
    }

    /// Time in seconds of step n.
    pub fn time_s(&self, step: u64) -> f64 {
        step as f64 * self.derived.step_s
    }
}

fn observation(x: &State, dx: &State, mesh: MeshTerms) -> Observation {
    let mut acceleration = [0.0; 6];
    acceleration.copy_from_slice(&dx[DOF..DOF + 6]);
    Observation {
        mesh,
        acceleration,
        transmission_error: x[Q],
    }
}
