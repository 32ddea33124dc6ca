//! The ensemble integrator: L runs of one model stepped together, one run per SIMD lane.
//!
//! A signature bank or a sweep over defects is hundreds of independent runs of the same gear
//! pair. Their excitation tables, coefficients and step are the same; only the state and the
//! defect differ. [`Ensemble`] holds L states in structure-of-arrays form
//! (`[[f64; L]; STATE_LEN]`: component i of every lane side by side), looks the excitations up
//! once per stage for all lanes (one shared [`Clock`]) and then evaluates the equations of motion
//! lane-wise, so every arithmetic operation is the same operation on L independent numbers —
//! what packed SIMD instructions do.
//!
//! # Per-lane defect
//! The only lane-dependent excitation is the defect window on κ: a lane's factor (1 − S)
//! applies while its gear's tooth counter ([`Clock::wheel_tooth`] or [`Clock::pinion_tooth`])
//! equals its defective tooth, and 1 otherwise. κ·1 is κ exactly, so a healthy lane's κ is the
//! scalar one bit for bit.
//!
//! # Branch-free backlash
//! The backlash function f(P) (p − b above b, 0 inside, p + b below −b, [`super::mesh::backlash`])
//! is evaluated as P − clamp(P, −D, D), the clamp written as two selects (`maxpd`/`minpd` or a
//! compare and blend), so no lane takes a branch. For every finite P this is bit-identical to the
//! branching form: above D it is P − D, below −D it is P − (−D) = P + D, inside it is P − P = +0.
//!
//! # Exactness
//! Every lane performs the scalar stepper's operations ([`GearModel::step`],
//! [`super::eom::Coefficients::derivative`]) in the same order; the terms common to all lanes
//! (eccentricity and transmission-error terms of P and P′, the unbalance forcing) are computed
//! once with the scalar code's own grouping. Rust does not contract a·b + c into a fused
//! multiply-add, so each lane is **bit-identical** to the scalar run of its own model; the tests
//! assert equality, not a tolerance.
//!
//! # Vectorisation (what the assembly shows)
//! The lane loops are plain `for l in 0..L` over fixed-size, 32-byte-aligned arrays with a
//! constant trip count, so LLVM fully unrolls them and packs them into vector instructions (no
//! `wide` types). The project builds for the baseline x86-64 target (no `target-cpu` anywhere),
//! whose vector unit is SSE2, and CI runs on other CPUs, so the step exists in two builds of the
//! same source, chosen once at construction by runtime detection
//! ([`avx_available`]; the step's AVX build is one of the crate's two `unsafe` calls, the other
//! the same pattern in `diagnostics::order`'s windowed sinc):
//!
//! - baseline (SSE2): packed double-precision code on xmm registers, two lanes per
//!   instruction, four lanes as 2 × xmm. In the release build (objdump of the 4-lane step,
//!   ≈ 2 550 instructions per step of 4 lanes, against ≈ 1 200 for one scalar step): 391 `mulpd`,
//!   384 `addpd`, 110 `subpd`, `maxpd`/`minpd` for the backlash, and ≈ 870 `movapd` register
//!   copies, the price of SSE's two-operand instructions;
//! - AVX (`#[target_feature(enable = "avx")]`): ymm registers, four lanes per instruction,
//!   three-operand VEX forms: ≈ 1 250 instructions per 4-lane step, 200 `vmulpd`, 192
//!   `vaddpd`, 58 `vsubpd` on ymm, 84 `vbroadcastsd` of the shared coefficients.
//!
//! No FMA is enabled (and Rust never fuses a·b + c by itself), so both builds give the scalar
//! stepper's bits. Measured on the development machine (AMD EPYC, Zen 3, 2 cores shared with
//! other builds; best of 25 rounds of 400 000 lane-steps, the paper configuration): scalar
//! 9.8 M steps/s, 4 lanes SSE2 2.1 ×, 4 lanes AVX 3.3 ×, 8 lanes AVX 2.9 × (more lanes spill
//! registers). `geartwin bench` reports the figure of the build in use
//! (`ensemble_lane_steps_per_s`, `ensemble_speedup`). Part of the gain is latency hidden: a
//! single run's derivative is one long dependency chain (P, then Φ, then the accelerations),
//! and independent lanes fill the pipelines.

use thiserror::Error;

use super::config::{Config, DefectGear};
use super::eom::{Coefficients, MeshTerms, State, DOF, Q, STATE_LEN};
use super::excitation::{Clock, Forcing};
use super::mesh::DefectWindow;
use super::system::{GearModel, Observation};

/// One number per lane, aligned so that SSE/AVX loads of it can be folded into the arithmetic
/// instructions (SSE memory operands must be 16-byte aligned; a plain `[f64; L]` is 8-byte
/// aligned and costs a separate unaligned load per use).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
struct Lanes<const L: usize>([f64; L]);

impl<const L: usize> Lanes<L> {
    const ZERO: Self = Lanes([0.0; L]);
}

/// The state of L lanes, component-major: `x[i].0[l]` is component i of lane l.
type LaneStates<const L: usize> = [Lanes<L>; STATE_LEN];

/// The accelerations (the derivative's velocity half; its position half is the stage state's
/// velocity) of L lanes.
type LaneAccelerations<const L: usize> = [Lanes<L>; DOF];

/// Why an ensemble cannot be built from a set of models.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EnsembleError {
    /// Too few or too many models for the lanes.
    #[error("an ensemble of {capacity} lanes takes 1 to {capacity} models, got {got}")]
    LaneCount {
        /// Lanes of the ensemble (L).
        capacity: usize,
        /// Models given.
        got: usize,
    },
    /// A lane's model would need other tables or coefficients than lane 0's.
    #[error(
        "lane {lane}'s model differs from lane 0's in {what}; the lanes of an ensemble share \
         every table and coefficient, only the defect section may differ"
    )]
    Mismatch {
        /// The offending lane.
        lane: usize,
        /// What differs (a configuration section, or the operating point).
        what: String,
    },
}

/// A lane's defect window: the factor (1 − S) while `tooth` of the wheel (`on_wheel`) or of the
/// pinion is in mesh. A healthy lane has factor 1 (and tooth `u32::MAX`, never matched).
#[derive(Debug, Clone, Copy)]
struct LaneDefects<const L: usize> {
    on_wheel: [bool; L],
    tooth: [u32; L],
    factor: [f64; L],
}

impl<const L: usize> LaneDefects<L> {
    /// κ of every lane at a stage whose healthy κ is `kappa`.
    #[inline(always)]
    fn kappa(&self, kappa: f64, clock: &Clock) -> Lanes<L> {
        let (wheel, pinion) = (clock.wheel_tooth(), clock.pinion_tooth());
        let mut out = Lanes::ZERO;
        for l in 0..L {
            let counter = if self.on_wheel[l] { wheel } else { pinion };
            let factor = if counter == self.tooth[l] {
                self.factor[l]
            } else {
                1.0
            };
            // κ·1 = κ exactly: the healthy lanes and the lanes outside their window get the
            // scalar stepper's κ bit for bit.
            out.0[l] = kappa * factor;
        }
        out
    }
}

/// The terms of one stage that are the same in every lane, grouped as
/// [`Coefficients::dte`] and [`Coefficients::derivative`] group them.
#[derive(Debug, Clone, Copy)]
struct Common {
    /// s (R_w cos Ω_w τ − R_p cos Ω_p τ) − E: added to P.
    dte: f64,
    /// s (R_p Ω_p sin Ω_p τ − R_w Ω_w sin Ω_w τ) − E′·scale: added to P′.
    dte_rate: f64,
    /// Unbalance (and gravity) forcing added to the translational accelerations 0, 1, 3, 4.
    forcing: [f64; 6],
}

impl Common {
    #[inline(always)]
    fn new(c: &Coefficients, f: &Forcing) -> Self {
        let s = c.sin_line;
        let ew = c.ecc_wheel * c.omega_wheel * c.omega_wheel;
        let ep = c.ecc_pinion * c.omega_pinion * c.omega_pinion;
        Common {
            dte: s * (c.ecc_wheel * f.cos_wheel - c.ecc_pinion * f.cos_pinion) - f.error,
            dte_rate: s
                * (c.ecc_pinion * c.omega_pinion * f.sin_pinion
                    - c.ecc_wheel * c.omega_wheel * f.sin_wheel)
                - f.error_rate * c.error_rate_scale,
            forcing: [
                ew * f.cos_wheel,
                ew * f.sin_wheel - c.gravity,
                0.0,
                ep * f.cos_pinion,
                ep * f.sin_pinion - c.gravity,
                0.0,
            ],
        }
    }
}

/// The mesh terms of every lane at one stage.
#[derive(Debug, Clone, Copy)]
struct LaneMesh<const L: usize> {
    dte: Lanes<L>,
    dte_rate: Lanes<L>,
    force: Lanes<L>,
    slope: Lanes<L>,
}

/// f(P) = P − clamp(P, −D, D), the clamp as two selects: no branch per lane (module docs).
#[inline(always)]
fn backlash_lane(p: f64, d: f64) -> f64 {
    let low = if p > -d { p } else { -d };
    let clamped = if low < d { low } else { d };
    p - clamped
}

/// The accelerations of every lane ([`Coefficients::derivative`] lane-wise, same operation
/// order) and the mesh terms. The derivative's position half is the state's velocity half, used
/// from the state directly instead of copied.
#[inline(always)]
fn accelerations<const L: usize>(
    c: &Coefficients,
    common: &Common,
    kappa: &Lanes<L>,
    x: &LaneStates<L>,
) -> (LaneAccelerations<L>, LaneMesh<L>) {
    let mut p = x[Q];
    let mut v = x[DOF + Q];
    for i in 0..6 {
        let w = c.dte_weight[i];
        for l in 0..L {
            p.0[l] += w * x[i].0[l];
            v.0[l] += w * x[DOF + i].0[l];
        }
    }
    let mut force = Lanes::ZERO;
    let mut slope = Lanes::ZERO;
    for l in 0..L {
        p.0[l] += common.dte;
        v.0[l] += common.dte_rate;
        force.0[l] = kappa.0[l] * backlash_lane(p.0[l], c.backlash) + c.two_xi * v.0[l];
        let in_contact = if p.0[l].abs() > c.backlash { 1.0 } else { 0.0 };
        slope.0[l] = kappa.0[l] * in_contact;
    }
    let mut a = [Lanes::ZERO; DOF];
    for i in 0..6 {
        let (g, k, d) = (c.mesh_gain[i], c.stiffness[i], c.damping[i]);
        // The axial rows (2, 5) have no unbalance term; adding 0 would turn a −0 into +0, so
        // they are left out as in the scalar code (i is a constant after unrolling).
        let forced = i != 2 && i != 5;
        let e = common.forcing[i];
        for l in 0..L {
            let r = g * force.0[l] - k * x[i].0[l] - d * x[DOF + i].0[l];
            a[i].0[l] = if forced { r + e } else { r };
        }
    }
    for l in 0..L {
        a[Q].0[l] = c.load + c.torsion_gain * force.0[l];
    }
    let mesh = LaneMesh {
        dte: p,
        dte_rate: v,
        force,
        slope,
    };
    (a, mesh)
}

/// The stage state x + s·k of RK4, with k = (velocity of the previous stage `v`, its
/// accelerations `a`): `rk4::axpy` on the full derivative, without building it.
#[inline(always)]
fn stage<const L: usize>(
    x: &LaneStates<L>,
    s: f64,
    v: &[Lanes<L>],
    a: &LaneAccelerations<L>,
) -> LaneStates<L> {
    let mut out = *x;
    for i in 0..DOF {
        for l in 0..L {
            out[i].0[l] += s * v[i].0[l];
            out[DOF + i].0[l] += s * a[i].0[l];
        }
    }
    out
}

/// L runs of one gear model (each with its own defect) stepped together; see the module docs.
#[derive(Debug, Clone)]
pub struct Ensemble<const L: usize> {
    /// Lane 0's model: the shared tables, coefficients and step.
    model: GearModel,
    defects: LaneDefects<L>,
    /// Models given (the lanes after them repeat lane 0).
    active: usize,
    x: LaneStates<L>,
    clock: Clock,
    /// Whether [`Ensemble::step`] runs the AVX build of the step (the running CPU has AVX).
    avx: bool,
}

/// Whether the running CPU has AVX (runtime detection: the project builds for the baseline
/// x86-64 target, which has only SSE2, and must run on CPUs without AVX). Every AVX build of a
/// hot loop in the crate is chosen by it.
pub fn avx_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The first thing, in a readable name, in which `b`'s configuration differs from `a`'s outside
/// the defect section.
fn config_difference(a: &Config, b: &Config) -> Option<&'static str> {
    let sections = [
        ("the [wheel] section", a.wheel == b.wheel),
        ("the [pinion] section", a.pinion == b.pinion),
        ("the [geometry] section", a.geometry == b.geometry),
        ("the [mesh] section", a.mesh == b.mesh),
        (
            "the [transmission_error] section",
            a.transmission_error == b.transmission_error,
        ),
        ("the [bearings] section", a.bearings == b.bearings),
        ("the [load] section", a.load == b.load),
        ("the [operating] section", a.operating == b.operating),
        ("the [sim] section", a.sim == b.sim),
    ];
    sections
        .into_iter()
        .find_map(|(name, same)| (!same).then_some(name))
}

impl<const L: usize> Ensemble<L> {
    /// The ensemble of `models` (1 to L of them), each lane from its model's initial state at
    /// step 0. The models must agree in everything but the defect (gear, severity, tooth):
    /// configuration sections, and the operating point set by [`GearModel::set_operating`].
    /// Lanes beyond `models.len()` repeat lane 0 (their observations are to be ignored).
    pub fn new(models: &[GearModel]) -> Result<Self, EnsembleError> {
        let Some(first) = models.first().filter(|_| models.len() <= L) else {
            return Err(EnsembleError::LaneCount {
                capacity: L,
                got: models.len(),
            });
        };
        for (lane, m) in models.iter().enumerate().skip(1) {
            if let Some(what) = config_difference(&first.config, &m.config) {
                return Err(EnsembleError::Mismatch {
                    lane,
                    what: what.to_string(),
                });
            }
            if m.coefficients != first.coefficients
                || m.step_tau().to_bits() != first.step_tau().to_bits()
            {
                return Err(EnsembleError::Mismatch {
                    lane,
                    what: "the operating point (speed or torque set by set_operating)".to_string(),
                });
            }
        }
        let mut defects = LaneDefects {
            on_wheel: [false; L],
            tooth: [u32::MAX; L],
            factor: [1.0; L],
        };
        let mut x = [Lanes::ZERO; STATE_LEN];
        for l in 0..L {
            let m = models.get(l).unwrap_or(first);
            // The window exactly as the scalar model builds it (`None` for no defect or S = 0).
            if let Some(w) = DefectWindow::from_config(&m.config) {
                defects.on_wheel[l] = m.config.defect.gear == DefectGear::Wheel;
                defects.tooth[l] = w.tooth;
                defects.factor[l] = w.factor;
            }
            let state = m.initial_state();
            for (component, value) in x.iter_mut().zip(state) {
                component.0[l] = value;
            }
        }
        Ok(Ensemble {
            clock: first.clock_at_step(0),
            model: first.clone(),
            defects,
            active: models.len(),
            x,
            avx: avx_available(),
        })
    }

    /// Lanes that carry a given model (the rest repeat lane 0).
    pub fn active_lanes(&self) -> usize {
        self.active
    }

    /// Lane 0's model (the tables, coefficients and step all lanes share).
    pub fn model(&self) -> &GearModel {
        &self.model
    }

    /// The shared clock (at a step boundary between calls to [`Ensemble::step`]).
    pub fn clock(&self) -> Clock {
        self.clock
    }

    /// The state of one lane.
    ///
    /// # Panics
    /// If `lane >= L`.
    pub fn state(&self, lane: usize) -> State {
        std::array::from_fn(|i| self.x[i].0[lane])
    }

    /// Sets the state of one lane (e.g. from a scalar run's transient).
    ///
    /// # Panics
    /// If `lane >= L`.
    pub fn set_state(&mut self, lane: usize, state: &State) {
        for (component, value) in self.x.iter_mut().zip(state) {
            component.0[lane] = *value;
        }
    }

    /// One RK4 step of every lane ([`GearModel::step`] lane-wise); returns each lane's
    /// observation at the step's start. Allocates nothing. Runs the AVX build of the step
    /// where the CPU has AVX, else the baseline (SSE2) one; both give the same bits.
    #[inline]
    pub fn step(&mut self) -> [Observation; L] {
        #[cfg(target_arch = "x86_64")]
        if self.avx {
            // SAFETY: `avx` is set only where `is_x86_feature_detected!("avx")` said the running
            // CPU has AVX, the one requirement of `step_avx`.
            return unsafe { self.step_avx() };
        }
        self.step_lanes()
    }

    /// Whether [`Ensemble::step`] runs the AVX build (decided once, at construction).
    pub fn uses_avx(&self) -> bool {
        self.avx
    }

    /// Makes [`Ensemble::step`] run the baseline build even where AVX is available (to compare
    /// the two).
    pub fn without_avx(mut self) -> Self {
        self.avx = false;
        self
    }

    /// [`Ensemble::step_lanes`] compiled with AVX enabled: the same source, 4 lanes per ymm
    /// register and three-operand instructions (no register copies before each operation).
    /// No FMA is enabled, and Rust would not fuse a·b + c anyway, so the results are the
    /// baseline build's bit for bit.
    ///
    /// # Safety
    /// The running CPU must have AVX.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn step_avx(&mut self) -> [Observation; L] {
        self.step_lanes()
    }

    /// The step itself, inlined into both builds.
    #[inline(always)]
    fn step_lanes(&mut self) -> [Observation; L] {
        let model = &self.model;
        let c = &model.coefficients;
        let exc = model.excitation();
        let h = model.step_tau();
        let x = &mut self.x;
        let clock = &mut self.clock;

        // k_i = (velocity of stage i, accelerations of stage i); x_1 = x.
        let f0 = exc.healthy_at(clock);
        let kappa = self.defects.kappa(f0.kappa, clock);
        let (a1, mesh) = accelerations(c, &Common::new(c, &f0), &kappa, x);
        exc.advance_half(clock);
        let fh = exc.healthy_at(clock);
        let common_h = Common::new(c, &fh);
        let kappa_h = self.defects.kappa(fh.kappa, clock);
        let x2 = stage(x, 0.5 * h, &x[DOF..], &a1);
        let (a2, _) = accelerations(c, &common_h, &kappa_h, &x2);
        let x3 = stage(x, 0.5 * h, &x2[DOF..], &a2);
        let (a3, _) = accelerations(c, &common_h, &kappa_h, &x3);
        exc.advance_half(clock);
        let f1 = exc.healthy_at(clock);
        let kappa = self.defects.kappa(f1.kappa, clock);
        let x4 = stage(x, h, &x3[DOF..], &a3);
        let (a4, _) = accelerations(c, &Common::new(c, &f1), &kappa, &x4);

        let obs = std::array::from_fn(|l| Observation {
            mesh: MeshTerms {
                dte: mesh.dte.0[l],
                dte_rate: mesh.dte_rate.0[l],
                force: mesh.force.0[l],
                stiffness_slope: mesh.slope.0[l],
            },
            acceleration: std::array::from_fn(|i| a1[i].0[l]),
            transmission_error: x[Q].0[l],
        });
        // x + h/6 (k1 + 2 (k2 + k3) + k4), as `rk4::combine`.
        let w = h / 6.0;
        for i in 0..DOF {
            for l in 0..L {
                let (v1, v2, v3, v4) = (
                    x[DOF + i].0[l],
                    x2[DOF + i].0[l],
                    x3[DOF + i].0[l],
                    x4[DOF + i].0[l],
                );
                x[i].0[l] += w * (v1 + 2.0 * (v2 + v3) + v4);
                x[DOF + i].0[l] += w * (a1[i].0[l] + 2.0 * (a2[i].0[l] + a3[i].0[l]) + a4[i].0[l]);
            }
        }
        obs
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(config: &Config, overrides: &[&str]) -> GearModel {
        let mut c = config.clone();
        for o in overrides {
            c = c.with_override(o).expect("override");
        }
        GearModel::new(&c).expect("model")
    }

    /// The four defects of the issue (none, wheel 0.3, pinion 0.5, pinion 0.8), with defective
    /// teeth that come into mesh within the run.
    fn defect_lanes(base: &Config) -> Vec<GearModel> {
        vec![
            with(base, &[]),
            with(
                base,
                &["defect.gear=wheel", "defect.severity=0.3", "defect.tooth=2"],
            ),
            with(
                base,
                &[
                    "defect.gear=pinion",
                    "defect.severity=0.5",
                    "defect.tooth=1",
                ],
            ),
            with(
                base,
                &[
                    "defect.gear=pinion",
                    "defect.severity=0.8",
                    "defect.tooth=3",
                ],
            ),
        ]
    }

    /// Runs the ensemble and each lane's scalar model side by side; every observation and the
    /// final states must be bit-identical. Returns, per lane, the steps with contact loss.
    fn assert_lanes_equal_scalar<const L: usize>(models: &[GearModel], steps: u64) -> Vec<u64> {
        let built = Ensemble::<L>::new(models).expect("ensemble");
        // Both builds of the step: the baseline one, then (where the CPU has it) AVX.
        let baseline = assert_ensemble_equals_scalar(built.clone().without_avx(), models, steps);
        if built.uses_avx() {
            assert_eq!(
                assert_ensemble_equals_scalar(built, models, steps),
                baseline
            );
        }
        baseline
    }

    fn assert_ensemble_equals_scalar<const L: usize>(
        mut ensemble: Ensemble<L>,
        models: &[GearModel],
        steps: u64,
    ) -> Vec<u64> {
        let mut scalar: Vec<(State, Clock)> = models
            .iter()
            .map(|m| (m.initial_state(), m.clock_at_step(0)))
            .collect();
        let mut separated = vec![0; models.len()];
        for n in 0..steps {
            let lanes = ensemble.step();
            for (l, (m, (x, clock))) in models.iter().zip(scalar.iter_mut()).enumerate() {
                let expected = m.step(x, clock);
                assert_eq!(lanes[l], expected, "lane {l}, step {n}");
                if expected.mesh.dte.abs() <= m.coefficients.backlash {
                    separated[l] += 1;
                }
            }
        }
        for (l, (x, clock)) in scalar.iter().enumerate() {
            assert_eq!(ensemble.state(l), *x, "final state of lane {l}");
            assert_eq!(ensemble.clock(), *clock);
        }
        separated
    }

    #[test]
    fn every_lane_is_bit_identical_to_its_scalar_run() {
        let models = defect_lanes(&Config::paper());
        assert_lanes_equal_scalar::<4>(&models, 20_000);
    }

    #[test]
    fn heavy_torque_lanes_are_bit_identical_with_contact_loss() {
        let base = Config::paper()
            .with_override("load.pinion_torque_nm=6000")
            .expect("override");
        let models = defect_lanes(&base);
        let separated = assert_lanes_equal_scalar::<4>(&models, 20_000);
        // The lanes take different branches of f(P) at different steps: the case where a
        // branching per-lane implementation would diverge.
        // The lanes lose contact at different steps (3199, 3173, 3096 and 2888 of 20 000 when
        // written): each lane takes its own branch of f(P), which a per-lane branch would not
        // vectorise and a wrong blend would get wrong.
        assert!(separated.iter().all(|&s| s > 0), "{separated:?}");
        assert!(separated.windows(2).any(|w| w[0] != w[1]), "{separated:?}");
    }

    #[test]
    fn eight_lanes_and_idle_lanes_match_too() {
        let mut models = defect_lanes(&Config::paper());
        models.extend(defect_lanes(
            &Config::paper()
                .with_override("defect.tooth=0")
                .expect("override"),
        ));
        assert_lanes_equal_scalar::<8>(&models, 5_000);
        // Three models in four lanes: the fourth repeats lane 0.
        assert_lanes_equal_scalar::<4>(&models[..3], 5_000);
        let ensemble = Ensemble::<4>::new(&models[..3]).expect("ensemble");
        assert_eq!(ensemble.active_lanes(), 3);
        assert_eq!(ensemble.state(3), ensemble.state(0));
    }

    #[test]
    fn set_operating_lanes_match_when_all_share_it() {
        let mut models = defect_lanes(&Config::paper());
        for m in &mut models {
            m.set_operating(1.2, 800.0);
        }
        assert_lanes_equal_scalar::<4>(&models, 5_000);
    }

    #[test]
    fn mismatched_lanes_are_refused() {
        let paper = Config::paper();
        let models = [
            with(&paper, &[]),
            with(&paper, &["load.pinion_torque_nm=6000"]),
        ];
        let err = Ensemble::<4>::new(&models).expect_err("different torque");
        assert_eq!(
            err,
            EnsembleError::Mismatch {
                lane: 1,
                what: "the [load] section".into()
            }
        );
        assert!(err
            .to_string()
            .contains("only the defect section may differ"));

        let models = [with(&paper, &[]), with(&paper, &["sim.steps_per_mesh=256"])];
        let err = Ensemble::<4>::new(&models).expect_err("different step");
        assert!(err.to_string().contains("[sim]"), "{err}");

        let mut moved = with(&paper, &[]);
        moved.set_operating(1.1, paper.load.pinion_torque_nm);
        let models = [with(&paper, &["defect.gear=wheel"]), moved];
        let err = Ensemble::<4>::new(&models).expect_err("different operating point");
        assert!(err.to_string().contains("operating point"), "{err}");

        let five: Vec<GearModel> = (0..5).map(|_| with(&paper, &[])).collect();
        assert_eq!(
            Ensemble::<4>::new(&five).expect_err("too many").to_string(),
            "an ensemble of 4 lanes takes 1 to 4 models, got 5"
        );
        assert!(Ensemble::<4>::new(&[]).is_err());
    }

    #[test]
    #[ignore = "timing, run by hand"]
    fn timing() {
        use std::time::Instant;
        let models = defect_lanes(&Config::paper());
        let mut models8 = models.clone();
        models8.extend(models.clone());
        let steps = 400_000u64;
        let (mut best_s, mut best4, mut best8, mut best4s) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        let mut sink = 0.0;
        for _ in 0..25 {
            let m = &models[0];
            let (mut x, mut clock) = (m.initial_state(), m.clock_at_step(0));
            let t = Instant::now();
            for _ in 0..steps {
                sink += m.step(&mut x, &mut clock).mesh.dte;
            }
            best_s = best_s.max(steps as f64 / t.elapsed().as_secs_f64());
            let mut e = Ensemble::<4>::new(&models).unwrap();
            let t = Instant::now();
            for _ in 0..steps / 4 {
                sink += e.step()[1].mesh.dte;
            }
            best4 = best4.max(steps as f64 / t.elapsed().as_secs_f64());
            let mut e = Ensemble::<4>::new(&models).unwrap().without_avx();
            let t = Instant::now();
            for _ in 0..steps / 4 {
                sink += e.step()[1].mesh.dte;
            }
            best4s = best4s.max(steps as f64 / t.elapsed().as_secs_f64());
            let mut e = Ensemble::<8>::new(&models8).unwrap();
            let t = Instant::now();
            for _ in 0..steps / 8 {
                sink += e.step()[1].mesh.dte;
            }
            best8 = best8.max(steps as f64 / t.elapsed().as_secs_f64());
        }
        std::hint::black_box(sink);
        eprintln!(
            "best: scalar {:.2} M/s, ens4 sse2 {:.2}x, ens4 {:.2} M/s ({:.2}x), ens8 {:.2} M/s ({:.2}x)",
            best_s / 1e6,
            best4s / best_s,
            best4 / 1e6,
            best4 / best_s,
            best8 / 1e6,
            best8 / best_s
        );
    }

    #[test]
    fn branch_free_backlash_is_the_branching_one() {
        use crate::model::mesh::backlash;
        let d = 0.7;
        for p in [
            -3.0, -0.7, -0.69, -0.0, 0.0, 0.3, 0.7, 0.70001, 5.0, 1e-300, -1e300,
        ] {
            assert_eq!(
                backlash_lane(p, d).to_bits(),
                backlash(p, d).to_bits(),
                "{p}"
            );
        }
        assert_eq!(backlash_lane(-2.0, 0.0), backlash(-2.0, 0.0));
    }
}
