//! The time-varying excitations tabulated on the RK4 half-step grid.
//!
//! With h = T_m / steps_per_mesh every RK4 stage time is t = j h/2 for an integer j, and every
//! excitation is periodic in j: mesh-rate terms with period 2·steps_per_mesh, wheel-rate terms with
//! Z1 times that, pinion-rate terms with Z2 times that. Tabulating them once removes every
//! transcendental function from the inner loop, and the phases come from exact integer arithmetic
//! instead of sin(ω t) at a large, rounded t.

use std::f64::consts::PI;

use super::config::Config;
use super::mesh::{DefectWindow, StiffnessWave, TransmissionError};
use super::params::Derived;

/// Where the integration is on the half-step grid, in integers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Clock {
    /// j = 2n + 2c: half steps since t = 0.
    pub half_steps: u64,
    /// j mod (2 · steps_per_mesh): position inside the current mesh period.
    mesh_index: u32,
    /// ⌊m⌋ mod Z_wheel.
    wheel_mesh: u32,
    /// ⌊m⌋ mod Z_pinion.
    pinion_mesh: u32,
}

impl Clock {
    /// Full RK4 steps n since t = 0 (valid at step boundaries).
    pub fn step(&self) -> u64 {
        self.half_steps / 2
    }

    /// ⌊m⌋ mod Z_wheel: the wheel tooth in mesh (the defect window's counter on the wheel).
    #[inline(always)]
    pub fn wheel_tooth(&self) -> u32 {
        self.wheel_mesh
    }

    /// ⌊m⌋ mod Z_pinion: the pinion tooth in mesh (the defect window's counter on the pinion).
    #[inline(always)]
    pub fn pinion_tooth(&self) -> u32 {
        self.pinion_mesh
    }
}

/// The excitation values at one stage time, all dimensionless.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Forcing {
    /// κ = k(t)/k0, the defect window included.
    pub kappa: f64,
    /// E = e / b_c.
    pub error: f64,
    /// dE/dτ.
    pub error_rate: f64,
    /// cos ω1 t.
    pub cos_wheel: f64,
    /// sin ω1 t.
    pub sin_wheel: f64,
    /// cos ω2 t.
    pub cos_pinion: f64,
    /// sin ω2 t.
    pub sin_pinion: f64,
}

/// Tables of every excitation over one period of each rate.
#[derive(Debug, Clone)]
pub struct Excitation {
    half_steps_per_mesh: u32,
    wheel_teeth: u32,
    pinion_teeth: u32,
    /// (κ_healthy, E, dE/dτ) per half step of one mesh period.
    mesh: Vec<[f64; 3]>,
    /// (cos, sin) of the wheel angle per half step of one wheel revolution.
    wheel: Vec<[f64; 2]>,
    /// (cos, sin) of the pinion angle per half step of one pinion revolution.
    pinion: Vec<[f64; 2]>,
    defect: Option<(DefectGearCounter, DefectWindow)>,
}

#[derive(Debug, Clone, Copy)]
enum DefectGearCounter {
    Wheel,
    Pinion,
}

impl Excitation {
    /// Tabulates the configured excitations.
    pub fn new(config: &Config, derived: &Derived) -> Self {
        let hpm = 2 * config.sim.steps_per_mesh;
        let geometry = &derived.geometry;
        let wave = StiffnessWave::new(
            config.mesh.stiffness,
            config.mesh.harmonics,
            geometry.contact_ratio,
            geometry.face_contact_ratio,
        );
        let te = TransmissionError::from_config(config);
        let bc = config.sim.characteristic_length_m;
        let mesh = (0..hpm)
            .map(|j| {
                let phase = f64::from(j) / f64::from(hpm);
                [
                    wave.at(phase),
                    te.at(phase) / bc,
                    te.slope_at(phase) * derived.omega_e / bc,
                ]
            })
            .collect();
        let defect = defect_of(config);
        Excitation {
            half_steps_per_mesh: hpm,
            wheel_teeth: config.wheel.teeth,
            pinion_teeth: config.pinion.teeth,
            mesh,
            wheel: rotation_table(hpm, config.wheel.teeth),
            pinion: rotation_table(hpm, config.pinion.teeth),
            defect,
        }
    }

    /// Replaces the defect window by `config`'s (the tables of the healthy mesh stay).
    pub fn set_defect(&mut self, config: &Config) {
        self.defect = defect_of(config);
    }

    /// Moves the clock on by one half step (h/2).
    #[inline(always)]
    pub fn advance_half(&self, clock: &mut Clock) {
        clock.half_steps += 1;
        clock.mesh_index += 1;
        if clock.mesh_index == self.half_steps_per_mesh {
            clock.mesh_index = 0;
            clock.wheel_mesh += 1;
            if clock.wheel_mesh == self.wheel_teeth {
                clock.wheel_mesh = 0;
            }
            clock.pinion_mesh += 1;
            if clock.pinion_mesh == self.pinion_teeth {
                clock.pinion_mesh = 0;
            }
        }
    }

    /// The clock at step n (t = n h).
    pub fn clock_at_step(&self, step: u64) -> Clock {
        let half_steps = 2 * step;
        let hpm = u64::from(self.half_steps_per_mesh);
        let mesh_count = half_steps / hpm;
        Clock {
            half_steps,
            mesh_index: (half_steps % hpm) as u32,
            wheel_mesh: (mesh_count % u64::from(self.wheel_teeth)) as u32,
            pinion_mesh: (mesh_count % u64::from(self.pinion_teeth)) as u32,
        }
    }

    /// Every excitation of the healthy mesh at the clock's stage time: [`Excitation::at`]
    /// without the defect window, for the ensemble stepper ([`super::ensemble`]), whose lanes
    /// share these tables but each have their own defect.
    #[inline(always)]
    pub fn healthy_at(&self, clock: &Clock) -> Forcing {
        let i = clock.mesh_index as usize;
        let hpm = self.half_steps_per_mesh as usize;
        let [kappa, error, error_rate] = self.mesh[i];
        let [cos_wheel, sin_wheel] = self.wheel[clock.wheel_mesh as usize * hpm + i];
        let [cos_pinion, sin_pinion] = self.pinion[clock.pinion_mesh as usize * hpm + i];
        Forcing {
            kappa,
            error,
            error_rate,
            cos_wheel,
            sin_wheel,
            cos_pinion,
            sin_pinion,
        }
    }

    /// Every excitation at the clock's stage time.
    #[inline(always)]
    pub fn at(&self, clock: &Clock) -> Forcing {
        let mut f = self.healthy_at(clock);
        match &self.defect {
            Some((DefectGearCounter::Wheel, w)) if clock.wheel_mesh == w.tooth => {
                f.kappa *= w.factor
            }
            Some((DefectGearCounter::Pinion, w)) if clock.pinion_mesh == w.tooth => {
                f.kappa *= w.factor
            }
            _ => {}
        }
        f
    }
}

fn defect_of(config: &Config) -> Option<(DefectGearCounter, DefectWindow)> {
    DefectWindow::from_config(config).map(|w| {
        let counter = match config.defect.gear {
            super::config::DefectGear::Wheel => DefectGearCounter::Wheel,
            _ => DefectGearCounter::Pinion,
        };
        (counter, w)
    })
}

/// cos and sin of a gear's angle ω t = 2π j / (2 spm Z) over one revolution.
fn rotation_table(half_steps_per_mesh: u32, teeth: u32) -> Vec<[f64; 2]> {
    let len = u64::from(half_steps_per_mesh) * u64::from(teeth);
    (0..len)
        .map(|j| {
            let angle = 2.0 * PI * (j as f64) / (len as f64);
            [angle.cos(), angle.sin()]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::mesh::mesh_count_at;

    #[test]
    fn clock_counters_agree_with_integer_division() {
        let config = Config::paper()
            .with_override("sim.steps_per_mesh=8")
            .unwrap()
            .with_override("defect.gear=pinion")
            .unwrap()
            .with_override("defect.severity=0.5")
            .unwrap()
            .with_override("defect.tooth=7")
            .unwrap();
        let derived = Derived::from_config(&config).unwrap();
        let exc = Excitation::new(&config, &derived);
        let mut clock = exc.clock_at_step(0);
        for j in 0..(2 * 8 * 100 * 3) {
            assert_eq!(clock.half_steps, j);
            let m = mesh_count_at(j, 8);
            let f = exc.at(&clock);
            let in_mesh = m % 25 == 7;
            let healthy = exc.mesh[(j % 16) as usize][0];
            assert_eq!(
                f.kappa,
                if in_mesh { 0.5 * healthy } else { healthy },
                "j={j}"
            );
            let angle = 2.0 * PI * (j as f64) / (16.0 * 100.0);
            assert!((f.cos_wheel - angle.cos()).abs() < 1e-12);
            let angle = 2.0 * PI * (j as f64) / (16.0 * 25.0);
            assert!((f.sin_pinion - angle.sin()).abs() < 1e-12);
            if j % 2 == 0 {
                assert_eq!(exc.clock_at_step(j / 2), clock);
            }
            exc.advance_half(&mut clock);
        }
    }
}
