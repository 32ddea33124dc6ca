//! A turbine-like operating profile: the pinion speed and torque that a wind turbine's
//! high-speed shaft would see in turbulent wind, for `geartwin rig --wind MEAN_MPS --turbulence TI`
//! (issue 11). Pure computation: no I/O; seeded and reproducible.
//!
//! # Source
//!
//! The turbine is the NREL 5-MW reference turbine: J. Jonkman, S. Butterfield, W. Musial,
//! G. Scott, *Definition of a 5-MW Reference Wind Turbine for Offshore System Development*,
//! NREL/TP-500-38060, 2009 (the numbers are in [`nrel5mw`]): rotor radius R = 63 m, air density
//! ρ = 1.225 kg/m³, cut-in / rated / cut-out wind 3 / 11.4 / 25 m/s, rated rotor speed 12.1 rpm,
//! gearbox ratio N = 97, rated generator speed 1173.7 rpm, rated generator torque 43 093.55 N·m,
//! rated mechanical power 5.296 61 MW, rotor inertia 38 759 228 kg·m², generator inertia
//! 534.116 kg·m² about the high-speed shaft, C_p,max = 0.482 at λ = 7.55, β = 0.
//!
//! # Rotor
//!
//! One rigid drivetrain at the low-speed shaft (LSS), inertia J = J_rotor + N² J_gen
//! = 43 784 725 kg·m² (the report's "drivetrain inertia cast to the LSS"):
//!
//! J dΩ/dt = T_aero − N T_gen,   T_aero = ½ ρ π R² C_p(λ, β) U³ / Ω = ½ ρ π R³ U² C_p / λ,
//! λ = Ω R / U.
//!
//! The second form has no singularity at Ω → 0 (C_p/λ stays finite). It is integrated with the
//! classical RK4 at a step of at most 0.01 s, the controller's outputs held over each step (as a
//! discrete controller's are). The rotor inertia is the low-pass between the wind and the speed:
//! the speed's relative spread is a fraction of the wind's.
//!
//! # Power coefficient
//!
//! The report tabulates C_p(λ, β) from its blade aerodynamics (FAST/AeroDyn); we use instead
//! the published analytic approximation of S. Heier (*Grid Integration of Wind Energy
//! Conversion Systems*, 1998) in the form of J. G. Slootweg et al. (IEEE Trans. Power Systems
//! 18(1), 2003):
//!
//! C_p,H(λ, β) = c1 (c2/λi − c3 β − c4) e^(−c5/λi) + c6 λ,
//! 1/λi = 1/(λ + 0.08 β) − 0.035/(β³ + 1),
//!
//! with c1..c6 = 0.5176, 116, 0.4, 5, 21, 0.0068 and β in degrees. Its maximum at β = 0 is
//! C_p,H ≈ 0.4800 at λ_H ≈ 8.100. We scale both axes so that the maximum is the NREL 5-MW's:
//! C_p(λ, β) = (0.482 / C_p,H,max) · C_p,H(λ · λ_H,opt / 7.55, β) (the scale factors are found
//! numerically, [`power_coefficient`]). With it the rated wind (rated power at rated speed and
//! β = 0) comes out at 11.35 m/s (the report: 11.4 m/s), and the steady pitch at 15 / 25 m/s at
//! 12.4° / 32.4° (the report: about 10° / 23°): the pitch sensitivity of Heier's
//! surface differs from the real blade's, which matters only through the pitch controller's
//! gains (designed against this surface, below).
//!
//! # Generator-torque controller (the report's §7.2 and its DISCON source)
//!
//! With ω the generator speed (rpm):
//!
//! - region 1, ω ≤ 670 rpm: T_gen = 0;
//! - region 1½, 670 ≤ ω < 871 rpm: a linear ramp from 0 at 670 rpm to the region-2 curve at
//!   871 rpm;
//! - region 2: T_gen = k ω², k = 0.025 576 4 N·m/rpm² (2.332 287 N·m/(rad/s)²), the law that
//!   holds λ at the optimum;
//! - region 2½: the straight line of an induction generator with 10 % slip, zero torque at the
//!   synchronous speed 1161.963/1.1 = 1056.33 rpm and rated power P_rated at 1161.963 rpm (99 %
//!   of rated speed); it starts where it crosses the region-2 curve, 1136.50 rpm (computed as
//!   the report's DISCON does). (The region-2½ line therefore *ends*, not starts, at 99 % of
//!   rated speed: that is how the report and its DISCON define it.)
//! - region 3, ω ≥ 1161.963 rpm or pitch ≥ 1°: constant power, T_gen = P_rated / ω, P_rated =
//!   5.296 61 MW (mechanical; the 94.4 % generator efficiency is not applied, the gearbox sees
//!   the mechanical torque).
//!
//! The torque is saturated at 47 402.91 N·m and its rate at 15 000 N·m/s, as in DISCON.
//!
//! # Pitch controller
//!
//! A PI controller on the rotor-speed error e = Ω − Ω_rated drives the blade pitch β (0..90°,
//! at most 8°/s, the report's limits), which acts through C_p(λ, β):
//! β = K_P e + β_I, dβ_I/dt = K_I e, with β_I clamped to 0..90° (the anti-windup: below rated
//! e < 0 holds β_I at 0 and the pitch at 0) and the command then clamped and rate-limited. The
//! integral is accumulated as K_I e dt with the gain of the moment, so that re-scheduling the gain
//! does not move the pitch by itself (DISCON multiplies the whole integral by the scheduled gain;
//! with a smooth schedule the two agree). The gains follow the report's design (§7.3: a second-order
//! speed-error response with ω_n = 0.6 rad/s, ζ = 0.7, neglecting the aerodynamic and generator
//! damping): K_P = 2 J Ω_rated ζ ω_n / (−∂P/∂β), K_I = J Ω_rated ω_n² / (−∂P/∂β). The
//! report fits −∂P/∂β linearly in β (its gain-correction factor 1/(1 + β/6.302°)); Heier's surface
//! has a different, non-monotonic sensitivity (the −0.035/(β³+1) term changes quickly near
//! β = 1°), so we tabulate −∂P/∂β of our C_p along the steady region-3 curve (rated speed, rated
//! power) every 0.25° of pitch and schedule the gains on the current pitch by interpolation.
//! With it the speed in turbulence stays within a few per cent of rated in region 3 (at
//! 15 m/s, TI 0.15, seed 1: −7 % .. +6 %, σ 1.6 %).
//!
//! # Wind
//!
//! A rotor-effective wind U(t) = U_mean + u(t): u has the standard deviation σ = TI · U_mean and
//! the IEC 61400-1 (ed. 3) Kaimal spectrum of the longitudinal component,
//! S(f) = 4 σ² (L/U) / (1 + 6 f L/U)^(5/3), L = 8.1 Λ₁ = 8.1 · 42 m = 340.2 m (hub height ≥ 60 m).
//! It is generated by an inverse FFT of the spectrum with random phases (amplitudes
//! a_k = σ √(2 S_k / Σ S_j), the discrete spectrum normalised to exactly σ²), sampled every 0.1 s
//! and linearly interpolated in between, over at least one hour (a shorter run takes the first
//! part of a one-hour record, so that its low-frequency content is that of a real 10-minute
//! window and not squeezed into the run). The phases come from `StdRng::seed_from_u64(seed)`.
//! The wind is floored at 0.1 m/s (reachable only for TI near 1).
//!
//! # Start and scaling
//!
//! The rotor starts at the steady state for U_mean ([`steady_state`]: the speed where
//! T_aero = N T_gen at β = 0, or rated speed and the pitch that gives rated power), so there is no
//! start-up transient. The profile's rows are (t, generator speed × `pinion_rpm_per_generator_rpm`,
//! generator torque × `pinion_nm_per_generator_nm`) ([`StageScaling`]); the default maps rated
//! 1173.7 rpm / 43 093.55 N·m to our stage's 1110 rpm / 7700 N·m, which puts region 2 at
//! 940 pinion rpm at 4514 N·m (the brief's ≈ 4500 N·m, checked in a test).
//!
//! # Simplifications
//!
//! Rigid drivetrain (no shaft torsion, no tower or blade dynamics); no generator-speed
//! low-pass filter in the controllers (DISCON filters at 0.25 Hz to keep off the drivetrain
//! mode, which a rigid drivetrain does not have); no pitch actuator lag (the report has none
//! either, only the rate limit); Heier's C_p surface for the blade tables; one rotor-effective
//! wind (no spatial coherence, no rotor-averaging filter: the rotor sees slightly more
//! high-frequency turbulence than a real one would, so the speed spread is if anything
//! over-estimated).

use std::f64::consts::{PI, TAU};

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

use crate::model::operation::{OperatingProfile, OperatingProfileError, OperatingRow};

/// The NREL 5-MW reference turbine's numbers (NREL/TP-500-38060, 2009) and the controller
/// constants of its DISCON routine.
pub mod nrel5mw {
    /// Rotor radius (m).
    pub const ROTOR_RADIUS_M: f64 = 63.0;
    /// Air density (kg/m³).
    pub const AIR_DENSITY_KG_M3: f64 = 1.225;
    /// Cut-in wind speed (m/s).
    pub const CUT_IN_MPS: f64 = 3.0;
    /// Rated wind speed (m/s).
    pub const RATED_WIND_MPS: f64 = 11.4;
    /// Cut-out wind speed (m/s).
    pub const CUT_OUT_MPS: f64 = 25.0;
    /// Rated rotor speed (rpm).
    pub const RATED_ROTOR_RPM: f64 = 12.1;
    /// Gearbox ratio (generator speed / rotor speed).
    pub const GEARBOX_RATIO: f64 = 97.0;
    /// Rated generator speed (rpm).
    pub const RATED_GENERATOR_RPM: f64 = 1173.7;
    /// Rated generator torque (N·m), P_rated / rated generator speed.
    pub const RATED_GENERATOR_TORQUE_NM: f64 = 43_093.55;
    /// Rated mechanical power (W) (DISCON's `VS_RtPwr`).
    pub const RATED_POWER_W: f64 = 5_296_610.0;
    /// Rotor inertia about the shaft (kg·m²).
    pub const ROTOR_INERTIA_KG_M2: f64 = 38_759_228.0;
    /// Generator inertia about the high-speed shaft (kg·m²).
    pub const GENERATOR_INERTIA_KG_M2: f64 = 534.116;
    /// Maximum power coefficient.
    pub const CP_MAX: f64 = 0.482;
    /// Tip speed ratio of the maximum power coefficient.
    pub const OPTIMAL_TIP_SPEED_RATIO: f64 = 7.55;
    /// Region-2 optimal-mode gain k (N·m/rpm², generator speed).
    pub const REGION2_K_NM_PER_RPM2: f64 = 0.025_576_4;
    /// End of region 1 / start of region 1½ (generator rpm).
    pub const REGION1_END_RPM: f64 = 670.0;
    /// End of region 1½ / start of region 2 (generator rpm).
    pub const REGION2_START_RPM: f64 = 871.0;
    /// Speed above which the torque controller is in region 3 (generator rpm), 99 % of rated.
    pub const REGION3_START_RPM: f64 = 1161.963;
    /// Generator slip of the region-2½ line (%).
    pub const REGION25_SLIP_PCT: f64 = 10.0;
    /// Pitch above which the torque controller is in region 3 (deg).
    pub const REGION3_MIN_PITCH_DEG: f64 = 1.0;
    /// Maximum generator torque (N·m).
    pub const MAX_GENERATOR_TORQUE_NM: f64 = 47_402.91;
    /// Maximum generator-torque rate (N·m/s).
    pub const MAX_TORQUE_RATE_NM_PER_S: f64 = 15_000.0;
    /// Maximum pitch rate (deg/s).
    pub const MAX_PITCH_RATE_DEG_PER_S: f64 = 8.0;
    /// Maximum pitch (deg).
    pub const MAX_PITCH_DEG: f64 = 90.0;
    /// Pitch controller's natural frequency (rad/s), the report's design value.
    pub const PITCH_NATURAL_FREQUENCY_RAD_S: f64 = 0.6;
    /// Pitch controller's damping ratio, the report's design value.
    pub const PITCH_DAMPING_RATIO: f64 = 0.7;

    /// Drivetrain inertia at the low-speed shaft, J_rotor + N² J_gen (kg·m²).
    pub fn drivetrain_inertia_kg_m2() -> f64 {
        ROTOR_INERTIA_KG_M2 + GEARBOX_RATIO * GEARBOX_RATIO * GENERATOR_INERTIA_KG_M2
    }
}

use nrel5mw::*;

/// IEC 61400-1 longitudinal integral scale for hub heights ≥ 60 m, 8.1 · 42 m (m).
pub const KAIMAL_LENGTH_SCALE_M: f64 = 8.1 * 42.0;

/// Largest run accepted (s): one day (the wind record is held in memory, 16 bytes per 0.1 s).
pub const MAX_DURATION_S: f64 = 86_400.0;

/// Most rows a profile may have.
pub const MAX_ROWS: usize = 10_000_000;

/// Largest integration step (s); a row interval is divided into equal steps no longer.
const MAX_STEP_S: f64 = 0.01;
/// Wind sampling interval (s): 5 Hz Nyquist, far above what the rotor passes.
const WIND_SAMPLE_S: f64 = 0.1;
/// Shortest wind record generated (s), see the module docs.
const MIN_WIND_RECORD_S: f64 = 3600.0;
/// Floor of the wind speed (m/s): keeps λ finite.
const MIN_WIND_MPS: f64 = 0.1;
/// Floor of the rotor speed (rad/s): keeps the profile's speeds > 0.
const MIN_ROTOR_RAD_S: f64 = 1e-3;
/// Pitch grid of the gain-scheduling table (deg).
const SCHEDULE_STEP_DEG: f64 = 0.25;
const SCHEDULE_MAX_DEG: f64 = 45.0;

/// Heier's coefficients c1..c6 (Slootweg et al. 2003).
const HEIER_C: [f64; 6] = [0.5176, 116.0, 0.4, 5.0, 21.0, 0.0068];

const RPM_TO_RAD_S: f64 = PI / 30.0;

/// How the turbine's generator shaft maps onto our gear stage's pinion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageScaling {
    /// Pinion rpm per generator rpm.
    pub pinion_rpm_per_generator_rpm: f64,
    /// Pinion N·m per generator N·m.
    pub pinion_nm_per_generator_nm: f64,
}

impl StageScaling {
    /// The scaling that maps the turbine's rated generator speed and torque onto the given
    /// pinion speed (rpm) and torque (N·m).
    pub fn from_rated(pinion_rated_rpm: f64, pinion_rated_torque_nm: f64) -> Self {
        Self {
            pinion_rpm_per_generator_rpm: pinion_rated_rpm / RATED_GENERATOR_RPM,
            pinion_nm_per_generator_nm: pinion_rated_torque_nm / RATED_GENERATOR_TORQUE_NM,
        }
    }
}

impl Default for StageScaling {
    /// Rated 1173.7 rpm → 1110 pinion rpm, 43 093.55 N·m → 7700 N·m.
    fn default() -> Self {
        Self::from_rated(1110.0, 7700.0)
    }
}

/// What to generate: the wind, the run and the scaling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindSpec {
    /// Mean hub-height wind speed (m/s), in [cut-in, cut-out] = [3, 25].
    pub mean_wind_mps: f64,
    /// Turbulence intensity σ_u / U_mean, in [0, 1).
    pub turbulence_intensity: f64,
    /// Length of the profile (s), > 0 and ≤ [`MAX_DURATION_S`].
    pub duration_s: f64,
    /// Seed of the wind's random phases.
    pub seed: u64,
    /// Time between the profile's rows (s), > 0.
    pub row_interval_s: f64,
    /// Generator → pinion scaling.
    pub scaling: StageScaling,
}

impl WindSpec {
    /// A spec with the given wind and length, seed 0, rows every 0.1 s, the default scaling.
    pub fn new(mean_wind_mps: f64, turbulence_intensity: f64, duration_s: f64) -> Self {
        Self {
            mean_wind_mps,
            turbulence_intensity,
            duration_s,
            ..Self::default()
        }
    }

    /// The same spec with another seed.
    pub fn with_seed(self, seed: u64) -> Self {
        Self { seed, ..self }
    }

    /// The same spec with another row interval (s).
    pub fn with_row_interval_s(self, row_interval_s: f64) -> Self {
        Self {
            row_interval_s,
            ..self
        }
    }
}

impl Default for WindSpec {
    /// 8 m/s (region 2), TI 0.15, 10 minutes, seed 0, rows every 0.1 s, default scaling.
    fn default() -> Self {
        Self {
            mean_wind_mps: 8.0,
            turbulence_intensity: 0.15,
            duration_s: 600.0,
            seed: 0,
            row_interval_s: 0.1,
            scaling: StageScaling::default(),
        }
    }
}

/// What is wrong with a [`WindSpec`]; the messages name the CLI arguments.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WindError {
    /// Mean wind outside [cut-in, cut-out] (or not finite).
    #[error("--wind: the mean wind must be in [{CUT_IN_MPS}, {CUT_OUT_MPS}] m/s (the NREL 5-MW's cut-in to cut-out), got {0}")]
    MeanWind(f64),
    /// Turbulence intensity outside [0, 1) (or not finite).
    #[error("--turbulence: the turbulence intensity must be in [0, 1), got {0}")]
    Turbulence(f64),
    /// Duration not finite, ≤ 0 or above [`MAX_DURATION_S`].
    #[error("--duration: the duration must be > 0 and ≤ {MAX_DURATION_S} s, got {0}")]
    Duration(f64),
    /// Row interval not finite or ≤ 0.
    #[error("row interval: must be finite and > 0 s, got {0}")]
    RowInterval(f64),
    /// A scaling factor not finite and > 0.
    #[error(
        "stage scaling: both factors must be finite and > 0, got {rpm} rpm/rpm and {nm} N·m/N·m"
    )]
    Scaling {
        /// Pinion rpm per generator rpm.
        rpm: f64,
        /// Pinion N·m per generator N·m.
        nm: f64,
    },
    /// The generated rows did not make a profile (a bug: the rows are built valid).
    #[error("the generated profile is invalid: {0}")]
    Profile(#[from] OperatingProfileError),
    /// Duration / row interval gives more than [`MAX_ROWS`] rows.
    #[error("--duration / row interval: {rows} rows, at most {MAX_ROWS} allowed")]
    TooManyRows {
        /// The rows it would take.
        rows: f64,
    },
}

/// The turbine's state at one row time (generator side, before scaling).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurbineSample {
    /// Time (s).
    pub t_s: f64,
    /// Rotor-effective wind (m/s).
    pub wind_mps: f64,
    /// Generator speed (rpm).
    pub generator_rpm: f64,
    /// Generator torque (N·m), the command held from this time on.
    pub generator_torque_nm: f64,
    /// Blade pitch (deg).
    pub pitch_deg: f64,
}

/// The steady operating point in a constant wind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteadyState {
    /// Generator speed (rpm).
    pub generator_rpm: f64,
    /// Generator torque (N·m).
    pub generator_torque_nm: f64,
    /// Blade pitch (deg).
    pub pitch_deg: f64,
    /// Tip speed ratio Ω R / U.
    pub tip_speed_ratio: f64,
    /// Aerodynamic torque at the low-speed shaft (N·m).
    pub aero_torque_nm: f64,
    /// Mechanical power at the generator, T_gen ω (W).
    pub power_w: f64,
}

/// Checks the spec and generates the pinion speed and torque profile (see the module docs).
pub fn turbine_profile(spec: &WindSpec) -> Result<OperatingProfile, WindError> {
    let samples = turbine_run(spec)?;
    let s = spec.scaling;
    let rows = samples
        .iter()
        .map(|x| OperatingRow {
            t_s: x.t_s,
            pinion_rpm: x.generator_rpm * s.pinion_rpm_per_generator_rpm,
            pinion_torque_nm: x.generator_torque_nm * s.pinion_nm_per_generator_nm,
        })
        .collect();
    // The rows are built valid (speeds floored > 0, torques ≥ 0, times increasing, the scaling
    // checked > 0); an error here would be a bug, passed on rather than hidden.
    Ok(OperatingProfile::new(rows)?)
}

/// Checks the spec and simulates the turbine, one sample per row (unscaled, generator side).
pub fn turbine_run(spec: &WindSpec) -> Result<Vec<TurbineSample>, WindError> {
    let row_times = check(spec)?;
    let turbine = Turbine::new();
    let wind = WindRecord::new(spec);
    let u0 = spec.mean_wind_mps;
    let steady = turbine.steady(u0);

    let mut omega = steady.rotor_rad_s;
    let mut ctrl = Controller {
        pitch_deg: steady.pitch_deg,
        // At the steady state the speed error is 0 (region 3) or the pitch 0 (below rated).
        integral_deg: steady.pitch_deg,
        torque_nm: steady.torque_nm,
    };
    let j = drivetrain_inertia_kg_m2();
    let mut out = Vec::with_capacity(row_times.len());
    let sample = |t_s: f64, omega: f64, ctrl: &Controller| TurbineSample {
        t_s,
        wind_mps: wind.at(t_s),
        generator_rpm: omega * GEARBOX_RATIO / RPM_TO_RAD_S,
        generator_torque_nm: ctrl.torque_nm,
        pitch_deg: ctrl.pitch_deg,
    };
    out.push(sample(row_times[0], omega, &ctrl));
    for w in row_times.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        let n = ((t1 - t0) / MAX_STEP_S).ceil().max(1.0) as usize;
        let h = (t1 - t0) / n as f64;
        for s in 0..n {
            let t = t0 + s as f64 * h;
            let (pitch, torque) = (ctrl.pitch_deg, ctrl.torque_nm);
            let accel = |t: f64, om: f64| {
                (turbine.aero_torque_nm(om, wind.at(t), pitch) - GEARBOX_RATIO * torque) / j
            };
            let k1 = accel(t, omega);
            let k2 = accel(t + 0.5 * h, omega + 0.5 * h * k1);
            let k3 = accel(t + 0.5 * h, omega + 0.5 * h * k2);
            let k4 = accel(t + h, omega + h * k3);
            omega = (omega + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)).max(MIN_ROTOR_RAD_S);
            ctrl.update(&turbine, omega, h);
        }
        out.push(sample(t1, omega, &ctrl));
    }
    Ok(out)
}

/// The steady operating point of the turbine in a constant wind `wind_mps` (> 0): the rotor
/// speed where T_aero = N T_gen at zero pitch, or, above rated, rated speed and the pitch at
/// which the rotor gives rated power.
pub fn steady_state(wind_mps: f64) -> SteadyState {
    let turbine = Turbine::new();
    let s = turbine.steady(wind_mps);
    let generator_rpm = s.rotor_rad_s * GEARBOX_RATIO / RPM_TO_RAD_S;
    SteadyState {
        generator_rpm,
        generator_torque_nm: s.torque_nm,
        pitch_deg: s.pitch_deg,
        tip_speed_ratio: s.rotor_rad_s * ROTOR_RADIUS_M / wind_mps,
        aero_torque_nm: turbine.aero_torque_nm(s.rotor_rad_s, wind_mps, s.pitch_deg),
        power_w: s.torque_nm * generator_rpm * RPM_TO_RAD_S,
    }
}

/// The scaled Heier power coefficient C_p(λ, β) (β in degrees), maximum 0.482 at λ = 7.55, β = 0.
pub fn power_coefficient(tip_speed_ratio: f64, pitch_deg: f64) -> f64 {
    CpScale::new().cp(tip_speed_ratio, pitch_deg)
}

/// The NREL 5-MW generator-torque law (N·m) at `generator_rpm` and `pitch_deg`, before the
/// rate limit (regions 1, 1½, 2, 2½, 3 as in the module docs), saturated at 47 402.91 N·m.
pub fn generator_torque_nm(generator_rpm: f64, pitch_deg: f64) -> f64 {
    let w = generator_rpm;
    let t = if w >= REGION3_START_RPM || pitch_deg >= REGION3_MIN_PITCH_DEG {
        RATED_POWER_W / (w * RPM_TO_RAD_S)
    } else if w <= REGION1_END_RPM {
        0.0
    } else if w < REGION2_START_RPM {
        let slope = REGION2_K_NM_PER_RPM2 * REGION2_START_RPM * REGION2_START_RPM
            / (REGION2_START_RPM - REGION1_END_RPM);
        slope * (w - REGION1_END_RPM)
    } else if w < region25_start_rpm() {
        REGION2_K_NM_PER_RPM2 * w * w
    } else {
        let (slope, sync) = region25_line();
        slope * (w - sync)
    };
    t.min(MAX_GENERATOR_TORQUE_NM)
}

/// The region-2½ line: (slope N·m/rpm, synchronous speed rpm), as in DISCON.
fn region25_line() -> (f64, f64) {
    let sync_rpm = REGION3_START_RPM / (1.0 + 0.01 * REGION25_SLIP_PCT);
    let torque_at_end_nm = RATED_POWER_W / (REGION3_START_RPM * RPM_TO_RAD_S);
    (torque_at_end_nm / (REGION3_START_RPM - sync_rpm), sync_rpm)
}

/// Where the region-2½ line crosses k ω² (the lower root), DISCON's `VS_TrGnSp` (rpm).
pub fn region25_start_rpm() -> f64 {
    let (s, sync) = region25_line();
    let k = REGION2_K_NM_PER_RPM2;
    (s - (s * (s - 4.0 * k * sync)).sqrt()) / (2.0 * k)
}

fn rated_rotor_rad_s() -> f64 {
    RATED_GENERATOR_RPM * RPM_TO_RAD_S / GEARBOX_RATIO
}

fn check(spec: &WindSpec) -> Result<Vec<f64>, WindError> {
    let u = spec.mean_wind_mps;
    if !(u.is_finite() && (CUT_IN_MPS..=CUT_OUT_MPS).contains(&u)) {
        return Err(WindError::MeanWind(u));
    }
    let ti = spec.turbulence_intensity;
    if !(ti.is_finite() && (0.0..1.0).contains(&ti)) {
        return Err(WindError::Turbulence(ti));
    }
    let d = spec.duration_s;
    if !(d.is_finite() && d > 0.0 && d <= MAX_DURATION_S) {
        return Err(WindError::Duration(d));
    }
    let ri = spec.row_interval_s;
    if !(ri.is_finite() && ri > 0.0) {
        return Err(WindError::RowInterval(ri));
    }
    let sc = spec.scaling;
    let (rpm, nm) = (
        sc.pinion_rpm_per_generator_rpm,
        sc.pinion_nm_per_generator_nm,
    );
    if !(rpm.is_finite() && rpm > 0.0 && nm.is_finite() && nm > 0.0) {
        return Err(WindError::Scaling { rpm, nm });
    }
    let rows = (d / ri).ceil() + 1.0;
    if rows > MAX_ROWS as f64 {
        return Err(WindError::TooManyRows { rows });
    }
    // Rows every row interval, and one at the end if the duration is not a multiple of it.
    let n = rows as usize;
    let mut times: Vec<f64> = (0..n).map(|i| (i as f64 * ri).min(d)).collect();
    times.dedup_by(|a, b| *a - *b < 1e-9 * ri);
    Ok(times)
}

/// Heier's surface rescaled to the NREL 5-MW's maximum.
#[derive(Debug, Clone, Copy)]
struct CpScale {
    /// λ_H,opt / 7.55.
    lambda: f64,
    /// 0.482 / C_p,H,max.
    cp: f64,
}

impl CpScale {
    fn new() -> Self {
        // Golden-section search for Heier's maximum at β = 0 (unimodal on [4, 14]).
        let f = |l: f64| heier_cp(l, 0.0);
        let (mut a, mut b) = (4.0, 14.0);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
        while b - a > 1e-10 {
            if f(c) > f(d) {
                b = d;
            } else {
                a = c;
            }
            c = b - g * (b - a);
            d = a + g * (b - a);
        }
        let lopt = 0.5 * (a + b);
        Self {
            lambda: lopt / OPTIMAL_TIP_SPEED_RATIO,
            cp: CP_MAX / f(lopt),
        }
    }

    fn cp(&self, tip_speed_ratio: f64, pitch_deg: f64) -> f64 {
        self.cp * heier_cp(tip_speed_ratio * self.lambda, pitch_deg)
    }
}

fn heier_cp(lambda: f64, beta_deg: f64) -> f64 {
    let [c1, c2, c3, c4, c5, c6] = HEIER_C;
    let inv_li = 1.0 / (lambda + 0.08 * beta_deg) - 0.035 / (beta_deg.powi(3) + 1.0);
    c1 * (c2 * inv_li - c3 * beta_deg - c4) * (-c5 * inv_li).exp() + c6 * lambda
}

/// The rotor, its C_p and the pitch controller's gain schedule.
struct Turbine {
    cp: CpScale,
    /// −∂P/∂β (W/rad) along the steady region-3 curve, every `SCHEDULE_STEP_DEG` from 0.
    sensitivity_w_per_rad: Vec<f64>,
}

struct Steady {
    rotor_rad_s: f64,
    pitch_deg: f64,
    torque_nm: f64,
}

impl Turbine {
    fn new() -> Self {
        let mut t = Self {
            cp: CpScale::new(),
            sensitivity_w_per_rad: Vec::new(),
        };
        let om = rated_rotor_rad_s();
        let n = (SCHEDULE_MAX_DEG / SCHEDULE_STEP_DEG).round() as usize;
        for i in 0..=n {
            let beta = i as f64 * SCHEDULE_STEP_DEG;
            // The wind at which this pitch gives rated power at rated speed.
            let excess = |u: f64| t.aero_power_w(om, u, beta) - RATED_POWER_W;
            let Some(u) = bisect(excess, 5.0, 80.0) else {
                break;
            };
            let db = 1e-3;
            let dp_ddeg =
                (t.aero_power_w(om, u, beta + db) - t.aero_power_w(om, u, beta - db)) / (2.0 * db);
            let s = -dp_ddeg * 180.0 / PI;
            if !(s.is_finite() && s > 0.0) {
                break;
            }
            t.sensitivity_w_per_rad.push(s);
        }
        t
    }

    fn aero_torque_nm(&self, rotor_rad_s: f64, wind_mps: f64, pitch_deg: f64) -> f64 {
        let u = wind_mps.max(MIN_WIND_MPS);
        let lambda = rotor_rad_s * ROTOR_RADIUS_M / u;
        0.5 * AIR_DENSITY_KG_M3
            * PI
            * ROTOR_RADIUS_M.powi(3)
            * u
            * u
            * self.cp.cp(lambda, pitch_deg)
            / lambda
    }

    fn aero_power_w(&self, rotor_rad_s: f64, wind_mps: f64, pitch_deg: f64) -> f64 {
        self.aero_torque_nm(rotor_rad_s, wind_mps, pitch_deg) * rotor_rad_s
    }

    /// (K_P s, K_I) in rad of pitch per rad/s of rotor-speed error, scheduled on the pitch.
    fn gains(&self, pitch_deg: f64) -> (f64, f64) {
        let tab = &self.sensitivity_w_per_rad;
        let x = (pitch_deg / SCHEDULE_STEP_DEG).max(0.0);
        let i = (x.floor() as usize).min(tab.len().saturating_sub(2));
        let s = match (tab.get(i), tab.get(i + 1)) {
            (Some(a), Some(b)) => a + (b - a) * (x - i as f64).min(1.0),
            (Some(a), None) => *a,
            // An empty table cannot happen (β = 0 always has a solution); no pitch action then.
            _ => f64::INFINITY,
        };
        let j_om = drivetrain_inertia_kg_m2() * rated_rotor_rad_s();
        let wn = PITCH_NATURAL_FREQUENCY_RAD_S;
        (
            2.0 * j_om * PITCH_DAMPING_RATIO * wn / s,
            j_om * wn * wn / s,
        )
    }

    fn steady(&self, wind_mps: f64) -> Steady {
        let net = |om: f64, beta: f64| {
            self.aero_torque_nm(om, wind_mps, beta)
                - GEARBOX_RATIO * generator_torque_nm(om * GEARBOX_RATIO / RPM_TO_RAD_S, beta)
        };
        let om_rated = rated_rotor_rad_s();
        let (om, beta) = if net(om_rated, 0.0) > 0.0 {
            // Above rated: the pitch that balances rated torque at rated speed.
            (
                om_rated,
                bisect(|b| net(om_rated, b), 0.0, 60.0).unwrap_or(0.0),
            )
        } else {
            (
                bisect(|om| net(om, 0.0), 0.01, om_rated).unwrap_or(om_rated),
                0.0,
            )
        };
        Steady {
            rotor_rad_s: om,
            pitch_deg: beta,
            torque_nm: generator_torque_nm(om * GEARBOX_RATIO / RPM_TO_RAD_S, beta),
        }
    }
}

/// The root of `f` in [a, b] by bisection, if f changes sign there (f(a) > 0 > f(b) or the
/// reverse).
fn bisect(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> Option<f64> {
    let (fa, fb) = (f(a), f(b));
    if !(fa.is_finite() && fb.is_finite()) || fa.signum() == fb.signum() {
        return None;
    }
    let a_positive = fa > 0.0;
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if (f(m) > 0.0) == a_positive {
            a = m;
        } else {
            b = m;
        }
        if b - a <= 1e-13 * b.abs().max(1.0) {
            break;
        }
    }
    Some(0.5 * (a + b))
}

/// The discrete torque and pitch controllers' state.
struct Controller {
    /// The pitch command (deg).
    pitch_deg: f64,
    /// The PI controller's integral part (deg).
    integral_deg: f64,
    /// The generator-torque command (N·m).
    torque_nm: f64,
}

impl Controller {
    /// One controller step after `dt_s` at rotor speed `rotor_rad_s`.
    fn update(&mut self, turbine: &Turbine, rotor_rad_s: f64, dt_s: f64) {
        // Torque first, on the previous pitch (as DISCON orders them).
        let gen_rpm = rotor_rad_s * GEARBOX_RATIO / RPM_TO_RAD_S;
        let wanted = generator_torque_nm(gen_rpm, self.pitch_deg);
        let max_step = MAX_TORQUE_RATE_NM_PER_S * dt_s;
        self.torque_nm += (wanted - self.torque_nm).clamp(-max_step, max_step);
        self.torque_nm = self.torque_nm.max(0.0);

        let error = rotor_rad_s - rated_rotor_rad_s();
        let (kp, ki) = turbine.gains(self.pitch_deg);
        let to_deg = 180.0 / PI;
        self.integral_deg =
            (self.integral_deg + ki * error * dt_s * to_deg).clamp(0.0, MAX_PITCH_DEG);
        let wanted_deg = (kp * error * to_deg + self.integral_deg).clamp(0.0, MAX_PITCH_DEG);
        let max_pitch_step = MAX_PITCH_RATE_DEG_PER_S * dt_s;
        self.pitch_deg += (wanted_deg - self.pitch_deg).clamp(-max_pitch_step, max_pitch_step);
    }
}

/// The rotor-effective wind, sampled every `WIND_SAMPLE_S`.
struct WindRecord {
    mean_mps: f64,
    fluctuation_mps: Vec<f64>,
}

impl WindRecord {
    fn new(spec: &WindSpec) -> Self {
        let mean = spec.mean_wind_mps;
        let sigma = spec.turbulence_intensity * mean;
        if sigma == 0.0 {
            return Self {
                mean_mps: mean,
                fluctuation_mps: Vec::new(),
            };
        }
        let record_s = spec.duration_s.max(MIN_WIND_RECORD_S);
        let n = (record_s / WIND_SAMPLE_S).ceil() as usize + 2;
        // Positive frequencies below Nyquist: f_k = k / (n dt), k = 1 .. (n−1)/2.
        let m = (n - 1) / 2;
        let df = 1.0 / (n as f64 * WIND_SAMPLE_S);
        let l_over_u = KAIMAL_LENGTH_SCALE_M / mean;
        let kaimal: Vec<f64> = (1..=m)
            .map(|k| 4.0 * l_over_u / (1.0 + 6.0 * k as f64 * df * l_over_u).powf(5.0 / 3.0))
            .collect();
        let total: f64 = kaimal.iter().sum();
        let mut rng = StdRng::seed_from_u64(spec.seed);
        let mut buf = vec![Complex::new(0.0, 0.0); n];
        for (k, s) in kaimal.iter().enumerate() {
            // Σ a_k² / 2 = σ²: the record's variance is exactly σ².
            let a = sigma * (2.0 * s / total).sqrt();
            let phase = rng.gen::<f64>() * TAU;
            buf[k + 1] = Complex::from_polar(a, phase);
        }
        // Unnormalised inverse: x_j = Σ_k a_k e^{i(2π k j / n + φ_k)}; its real part is the sum
        // of cosines.
        FftPlanner::<f64>::new()
            .plan_fft_inverse(n)
            .process(&mut buf);
        Self {
            mean_mps: mean,
            fluctuation_mps: buf.iter().map(|c| c.re).collect(),
        }
    }

    fn at(&self, t_s: f64) -> f64 {
        let u = &self.fluctuation_mps;
        let fluct = if u.is_empty() {
            0.0
        } else {
            let x = (t_s / WIND_SAMPLE_S).max(0.0);
            let i = (x.floor() as usize).min(u.len() - 2);
            let w = (x - i as f64).min(1.0);
            u[i] + w * (u[i + 1] - u[i])
        };
        (self.mean_mps + fluct).max(MIN_WIND_MPS)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn std_of(x: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
        let n = x.clone().count() as f64;
        let mean = x.clone().sum::<f64>() / n;
        let var = x.map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
        (mean, var.sqrt())
    }

    #[test]
    fn power_coefficient_is_scaled_to_the_nrel_maximum() {
        assert!((power_coefficient(7.55, 0.0) - 0.482).abs() < 1e-9);
        for l in [7.0, 7.4, 7.7, 8.1] {
            assert!(power_coefficient(l, 0.0) < 0.482, "λ = {l}");
        }
        // Pitch reduces C_p at the region-3 tip speed ratios.
        assert!(power_coefficient(5.3, 10.0) < power_coefficient(5.3, 0.0));
    }

    #[test]
    fn torque_law_matches_the_report() {
        // DISCON's VS_TrGnSp for these inputs (rad/s 119.0) is 1136.5 rpm.
        assert!(
            (region25_start_rpm() - 1136.50).abs() < 0.05,
            "{}",
            region25_start_rpm()
        );
        assert_eq!(generator_torque_nm(600.0, 0.0), 0.0);
        let k = REGION2_K_NM_PER_RPM2;
        assert!((generator_torque_nm(1000.0, 0.0) - k * 1e6).abs() < 1e-9);
        // Continuous at 871 rpm, at the region-2½ start and at the region-3 start.
        for w in [REGION2_START_RPM, region25_start_rpm(), REGION3_START_RPM] {
            let (a, b) = (
                generator_torque_nm(w - 1e-7, 0.0),
                generator_torque_nm(w + 1e-7, 0.0),
            );
            assert!((a - b).abs() < 1e-2, "{w}: {a} {b}");
        }
        // Rated: P / ω = 43 093.55 N·m at 1173.7 rpm.
        assert!((generator_torque_nm(1173.7, 0.0) - RATED_GENERATOR_TORQUE_NM).abs() < 1.0);
        // The drivetrain inertia of the report.
        assert!((drivetrain_inertia_kg_m2() - 43_784_725.0).abs() < 10.0);
    }

    #[test]
    fn steady_region2_holds_the_optimal_tip_speed_ratio() {
        let s = steady_state(8.0);
        let w = s.generator_rpm;
        assert!(w > REGION2_START_RPM && w < region25_start_rpm(), "{w}");
        let k_law = REGION2_K_NM_PER_RPM2 * w * w;
        assert!((s.generator_torque_nm - k_law).abs() < 1e-6 * k_law);
        // T_aero = 97 k ω² (the balance).
        assert!((s.aero_torque_nm - GEARBOX_RATIO * k_law).abs() < 1e-6 * s.aero_torque_nm);
        assert!(
            (s.tip_speed_ratio - 7.55).abs() < 0.03 * 7.55,
            "λ = {}",
            s.tip_speed_ratio
        );
        assert_eq!(s.pitch_deg, 0.0);
    }

    #[test]
    fn steady_region3_holds_rated_speed_and_power() {
        let s = steady_state(15.0);
        assert!((s.generator_rpm / RATED_GENERATOR_RPM - 1.0).abs() < 0.01);
        assert!(
            (s.power_w / RATED_POWER_W - 1.0).abs() < 0.01,
            "{}",
            s.power_w
        );
        assert!((s.power_w - 5.296e6).abs() < 0.01 * 5.296e6);
        assert!(s.pitch_deg > 5.0 && s.pitch_deg < 20.0, "{}", s.pitch_deg);
        // And the run without turbulence stays there.
        let run = turbine_run(&WindSpec::new(15.0, 0.0, 60.0)).expect("valid spec");
        for x in &run {
            assert!((x.generator_rpm / RATED_GENERATOR_RPM - 1.0).abs() < 1e-6);
            let p = x.generator_torque_nm * x.generator_rpm * RPM_TO_RAD_S;
            assert!((p / RATED_POWER_W - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn scaling_puts_region2_at_940_rpm_near_4500_nm() {
        let s = StageScaling::default();
        let gen_rpm = 940.0 / s.pinion_rpm_per_generator_rpm;
        let gen_nm = generator_torque_nm(gen_rpm, 0.0);
        let pinion_nm = gen_nm * s.pinion_nm_per_generator_nm;
        assert!(gen_rpm > REGION2_START_RPM && gen_rpm < region25_start_rpm());
        assert!((pinion_nm - 4500.0).abs() < 100.0, "{pinion_nm}");
        // Rated maps onto rated.
        assert!((RATED_GENERATOR_RPM * s.pinion_rpm_per_generator_rpm - 1110.0).abs() < 1e-9);
        assert!((RATED_GENERATOR_TORQUE_NM * s.pinion_nm_per_generator_nm - 7700.0).abs() < 1e-9);
    }

    #[test]
    fn steady_profile_without_turbulence_is_constant_at_8_mps() {
        let p = turbine_profile(&WindSpec::new(8.0, 0.0, 30.0)).expect("valid spec");
        let s = steady_state(8.0);
        let (lo, hi) = p.rpm_range();
        assert!(hi - lo < 1e-6, "{lo} {hi}");
        assert!((lo - s.generator_rpm * 1110.0 / 1173.7).abs() < 1e-6);
        assert_eq!(p.rows().len(), 301);
    }

    #[test]
    fn turbulence_has_the_asked_std_and_is_seeded() {
        let spec = WindSpec::new(10.0, 0.12, 7200.0).with_row_interval_s(2.0);
        let a = turbine_run(&spec).expect("valid spec");
        let (mean, std) = std_of(a.iter().map(|x| x.wind_mps));
        assert!((mean - 10.0).abs() < 0.3, "mean {mean}");
        assert!((std / 1.2 - 1.0).abs() < 0.15, "σ = {std}");
        let again = turbine_run(&spec).expect("valid spec");
        assert_eq!(a, again);
        let other = turbine_run(&spec.with_seed(1)).expect("valid spec");
        assert!(a
            .iter()
            .zip(&other)
            .skip(1)
            .all(|(x, y)| x.wind_mps != y.wind_mps));
        // The rotor inertia smooths: the speed varies relatively less than the wind.
        let (m_rpm, s_rpm) = std_of(a.iter().map(|x| x.generator_rpm));
        assert!(
            s_rpm / m_rpm < std / mean,
            "{} vs {}",
            s_rpm / m_rpm,
            std / mean
        );
    }

    #[test]
    fn region2_turbulence_stays_in_a_plausible_band() {
        let spec = WindSpec::new(8.0, 0.15, 600.0).with_seed(1);
        let run = turbine_run(&spec).expect("valid spec");
        let p = turbine_profile(&spec).expect("valid spec");
        let (lo, hi) = p.rpm_range();
        let (tlo, thi) = p.torque_range();
        println!("8 m/s TI 0.15, 10 min: pinion {lo:.0}..{hi:.0} rpm, {tlo:.0}..{thi:.0} N·m");
        // Above the region-1 end (670 generator rpm = 634 pinion rpm), below rated (1110).
        assert!(lo > 634.0 && hi < 1110.0, "{lo}..{hi}");
        assert!(
            hi - lo > 100.0,
            "turbulence should move the speed: {lo}..{hi}"
        );
        let (_, s_wind) = std_of(run.iter().map(|x| x.wind_mps));
        let (m, s_rpm) = std_of(run.iter().map(|x| x.generator_rpm));
        assert!(s_rpm / m < s_wind / 8.0);
        // In region 2 the torque is k ω² (the rate limit never bites there).
        let mut in_region2 = 0;
        for x in &run {
            let w = x.generator_rpm;
            if w > REGION2_START_RPM && w < region25_start_rpm() {
                in_region2 += 1;
                let law = REGION2_K_NM_PER_RPM2 * w * w;
                assert!(
                    (x.generator_torque_nm / law - 1.0).abs() < 0.01,
                    "{w} {x:?}"
                );
            }
            assert_eq!(x.pitch_deg, 0.0);
        }
        assert!(in_region2 > run.len() / 2, "{in_region2} of {}", run.len());
        for (r, x) in p.rows().iter().zip(&run) {
            assert!((r.pinion_rpm - x.generator_rpm * 1110.0 / 1173.7).abs() < 1e-9);
        }
    }

    #[test]
    fn region3_turbulence_holds_speed_near_rated() {
        let spec = WindSpec::new(15.0, 0.15, 600.0).with_seed(1);
        let run = turbine_run(&spec).expect("valid spec");
        let (lo, hi) = run.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), x| {
            (lo.min(x.generator_rpm), hi.max(x.generator_rpm))
        });
        println!("15 m/s TI 0.15, 10 min: generator {lo:.0}..{hi:.0} rpm");
        assert!(lo > 0.93 * RATED_GENERATOR_RPM && hi < 1.07 * RATED_GENERATOR_RPM);
        assert!(run.iter().any(|x| x.pitch_deg > 15.0));
    }

    #[test]
    fn bad_arguments_are_named() {
        let e = turbine_profile(&WindSpec::new(2.0, 0.1, 10.0)).unwrap_err();
        assert_eq!(e, WindError::MeanWind(2.0));
        assert!(
            e.to_string().contains("--wind") && e.to_string().contains("[3, 25]"),
            "{e}"
        );
        assert!(turbine_profile(&WindSpec::new(25.5, 0.1, 10.0)).is_err());
        assert!(turbine_profile(&WindSpec::new(f64::NAN, 0.1, 10.0)).is_err());
        let e = turbine_profile(&WindSpec::new(8.0, 1.0, 10.0)).unwrap_err();
        assert!(e.to_string().contains("--turbulence") && e.to_string().contains("[0, 1)"));
        assert_eq!(
            turbine_profile(&WindSpec::new(8.0, -0.1, 10.0)),
            Err(WindError::Turbulence(-0.1))
        );
        for d in [0.0, -1.0, f64::INFINITY, 1e6] {
            assert!(matches!(
                turbine_profile(&WindSpec::new(8.0, 0.1, d)),
                Err(WindError::Duration(_))
            ));
        }
        let e =
            turbine_profile(&WindSpec::new(8.0, 0.1, 10.0).with_row_interval_s(0.0)).unwrap_err();
        assert_eq!(e, WindError::RowInterval(0.0));
        assert!(matches!(
            turbine_profile(&WindSpec::new(8.0, 0.1, 80_000.0).with_row_interval_s(1e-3)),
            Err(WindError::TooManyRows { .. })
        ));
    }

    #[test]
    fn rows_end_at_the_duration() {
        let p = turbine_profile(&WindSpec::new(8.0, 0.1, 1.05)).expect("valid spec");
        let t: Vec<f64> = p.rows().iter().map(|r| r.t_s).collect();
        assert_eq!(t.len(), 12);
        assert!((t[11] - 1.05).abs() < 1e-12 && (t[10] - 1.0).abs() < 1e-12);
    }

    /// The table of docs/wind-profile.md:
    /// `cargo test --lib --no-default-features --release wind_table -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn wind_table() {
        println!("| mean wind (m/s) | TI | pinion rpm (min..max) | pinion N·m (min..max) | generator rpm σ/mean | pitch max (°) |");
        println!("|---|---|---|---|---|---|");
        for (u, ti) in [
            (6.0, 0.20),
            (8.0, 0.15),
            (11.4, 0.15),
            (15.0, 0.15),
            (22.0, 0.12),
        ] {
            let spec = WindSpec::new(u, ti, 600.0).with_seed(1);
            let run = turbine_run(&spec).expect("valid spec");
            let p = turbine_profile(&spec).expect("valid spec");
            let (lo, hi) = p.rpm_range();
            let (tlo, thi) = p.torque_range();
            let (m, s) = std_of(run.iter().map(|x| x.generator_rpm));
            let pmax = run.iter().map(|x| x.pitch_deg).fold(0.0, f64::max);
            println!(
                "| {u} | {ti} | {lo:.0} .. {hi:.0} | {tlo:.0} .. {thi:.0} | {:.3} | {pmax:.1} |",
                s / m
            );
        }
    }
}
