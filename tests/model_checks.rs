//! The eight checks of `gear-model.md` that any correct implementation passes.

use geartwin::analysis::clusters::{cluster_points, ClusterOptions};
use geartwin::analysis::fft::forward_real_half;
use geartwin::analysis::regime::detect_period;
use geartwin::analysis::{simulate, RunPlan};
use geartwin::model::linear::LinearSystem;
use geartwin::model::mesh::backlash;
use geartwin::model::torsional::TorsionalReduction;
use geartwin::model::{Config, Derived, GearModel, State};
use rustfft::num_complex::Complex;
use std::f64::consts::PI;

fn config(sets: &[&str]) -> Config {
    Config::paper()
        .with_overrides(sets)
        .unwrap_or_else(|e| panic!("{sets:?}: {e}"))
}

const NO_ECCENTRICITY: [&str; 2] = ["wheel.eccentricity_m=0", "pinion.eccentricity_m=0"];

/// Runs `steps` RK4 steps from `x`, starting at step 0, returning the DTE P at each step.
fn run_dte(model: &GearModel, x: &mut State, first: u64, steps: u64) -> Vec<f64> {
    let mut clock = model.clock_at_step(first);
    (0..steps)
        .map(|_| model.step(x, &mut clock).mesh.dte)
        .collect()
}

/// Check 1: b = 0, constant k, no load, ρ = 0, only e1 — the steady DTE equals the linear
/// frequency response of the same system solved with nalgebra (independently built matrices).
#[test]
fn linear_limit_matches_the_frequency_response() {
    for projection in ["seed", "consistent"] {
        for rpm in [1015.0, 2300.0] {
            let mut sets = vec![
                "mesh.backlash_m=0",
                "mesh.harmonics=0",
                "load.pinion_torque_nm=0",
            ];
            sets.extend(NO_ECCENTRICITY);
            let c = config(&sets)
                .with_override(&format!("mesh.projection={projection}"))
                .unwrap()
                .with_override(&format!("operating.pinion_rpm={rpm}"))
                .unwrap();
            let model = GearModel::new(&c).unwrap();
            let spm = model.steps_per_mesh();
            let mut x = model.initial_state();
            run_dte(&model, &mut x, 0, 600 * spm);
            let periods = 50;
            let p = run_dte(&model, &mut x, 600 * spm, periods * spm);
            // Exact DFT bin at ω_e over whole mesh periods: p = a sin(ω t) + b cos(ω t).
            let (mut a, mut b) = (0.0, 0.0);
            for (n, v) in p.iter().enumerate() {
                let phase = 2.0 * PI * (n as f64) / spm as f64;
                a += v * phase.sin();
                b += v * phase.cos();
            }
            let scale = 2.0 / p.len() as f64 * c.sim.characteristic_length_m;
            let simulated = Complex::new(a * scale, b * scale);
            let linear = LinearSystem::new(&c).unwrap();
            let omega = model.derived.speeds.mesh_rad_s;
            let expected = linear.dte_response_to_error(10e-6, omega).unwrap();
            let rel = (simulated - expected).norm() / expected.norm();
            assert!(
                rel < 1e-6,
                "{projection} {rpm} rpm: simulated {simulated}, linear {expected}, rel {rel:e}"
            );
        }
    }
}

/// Check 2: constant k, no e, ρ = 0, no gravity — p → b + T2/(λ r_b2 k0) and each translation
/// → its static deflection −(force component)/(bearing stiffness).
#[test]
fn static_equilibrium_is_reached() {
    for projection in ["seed", "consistent"] {
        let mut sets = vec![
            "mesh.harmonics=0",
            "transmission_error.amplitudes_m=[]",
            "transmission_error.phases_rad=[]",
            "load.gravity_mps2=0",
            "load.pinion_torque_nm=5000",
        ];
        sets.extend(NO_ECCENTRICITY);
        let c = config(&sets)
            .with_override(&format!("mesh.projection={projection}"))
            .unwrap();
        let model = GearModel::new(&c).unwrap();
        let mut x = model.initial_state();
        let p = run_dte(&model, &mut x, 0, 3000 * model.steps_per_mesh());
        let d = Derived::from_config(&c).unwrap();
        let g = &d.geometry;
        let (t2, lambda, k0) = (5000.0, d.projection_factor, 5.52e8);
        let bc = c.sim.characteristic_length_m;
        let expected_p = c.mesh.backlash_m + t2 / (lambda * g.pinion_base_radius_m * k0);
        let last = p.last().copied().unwrap() * bc;
        assert!(
            ((last - expected_p) / expected_p).abs() < 1e-10,
            "{last} vs {expected_p}"
        );
        let force = t2 / (lambda * g.pinion_base_radius_m); // normal mesh force F
        let comp = [
            lambda * force * g.sin_line,
            lambda * force * g.cos_line,
            force * g.tan_helix,
        ];
        for axis in 0..3 {
            let wheel = -comp[axis] / c.wheel.bearing_stiffness_npm[axis];
            let pinion = comp[axis] / c.pinion.bearing_stiffness_npm[axis];
            for (got, want) in [(x[axis] * bc, wheel), (x[3 + axis] * bc, pinion)] {
                assert!(
                    ((got - want) / want).abs() < 1e-9,
                    "axis {axis}: {got} vs {want}"
                );
            }
        }
    }
}

/// Peak frequencies (Hz) of a signal, by local maxima of a Hann-windowed spectrum refined by
/// parabolic interpolation of the log amplitude.
fn spectral_peaks(signal: &[f64], fs: f64, threshold: f64) -> Vec<f64> {
    let n = signal.len();
    let windowed: Vec<f64> = signal
        .iter()
        .enumerate()
        .map(|(i, v)| v * (0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos()))
        .collect();
    // The crate's cached real FFT (bins 0..=n/2); only bins below n/2 are used.
    let mut buf = Vec::new();
    forward_real_half(&windowed, &mut buf);
    let amp: Vec<f64> = buf[..n / 2].iter().map(|c| c.norm()).collect();
    let max = amp.iter().cloned().fold(0.0, f64::max);
    (2..amp.len() - 2)
        .filter(|&k| amp[k] > amp[k - 1] && amp[k] >= amp[k + 1] && amp[k] > threshold * max)
        .map(|k| {
            let (a, b, c) = (amp[k - 1].ln(), amp[k].ln(), amp[k + 1].ln());
            let delta = 0.5 * (a - c) / (a - 2.0 * b + c);
            (k as f64 + delta) * fs / n as f64
        })
        .collect()
}

/// Check 3: constant k0, consistent projection, α = 0 and 90° — the FFT peaks of a lightly
/// damped impulse response match the eigenvalues of M⁻¹K.
#[test]
fn natural_frequencies_match_the_eigenvalues() {
    for alpha in [0.0, 90.0] {
        let mut sets = vec![
            "mesh.harmonics=0",
            "mesh.backlash_m=0",
            "mesh.projection=consistent",
            "mesh.damping_ratio=0.0005",
            "bearings.damping_ratio=0.0005",
            "transmission_error.amplitudes_m=[]",
            "transmission_error.phases_rad=[]",
            "load.pinion_torque_nm=0",
            "load.gravity_mps2=0",
        ];
        sets.extend(NO_ECCENTRICITY);
        let c = config(&sets)
            .with_override(&format!("geometry.centre_line_angle_deg={alpha}"))
            .unwrap();
        let model = GearModel::new(&c).unwrap();
        let eig = LinearSystem::new(&c).unwrap().natural_frequencies_hz();
        assert!(eig[0] < 1e-3, "rigid-body rotation: {}", eig[0]);
        let modes = &eig[1..];
        // An impulse: every coordinate displaced, so every mode is excited.
        let mut x: State = [0.0; 14];
        for (i, v) in x.iter_mut().take(7).enumerate() {
            *v = 0.1 + 0.05 * i as f64;
        }
        let fs = model.derived.speeds.mesh_hz * model.steps_per_mesh() as f64;
        let n = (4.0 * fs) as u64; // 4 s: 0.25 Hz bins
        let mut clock = model.clock_at_step(0);
        let mut signal = vec![0.0; n as usize];
        for s in signal.iter_mut() {
            let obs = model.step(&mut x, &mut clock);
            *s = obs.acceleration.iter().sum::<f64>() + obs.mesh.dte;
        }
        let peaks = spectral_peaks(&signal, fs, 1e-4);
        for f in modes {
            let nearest = peaks
                .iter()
                .map(|p| (p - f).abs())
                .fold(f64::INFINITY, f64::min);
            assert!(
                nearest < 0.05,
                "α={alpha}: mode {f:.3} Hz, nearest peak {nearest:.3} Hz off; peaks {peaks:?}"
            );
        }
        let bearing: Vec<f64> = modes.iter().copied().filter(|f| *f < 500.0).collect();
        // The spec says "about 145–235 Hz"; the pinion's y bearing alone is √(3e8/121.12)/2π =
        // 250.5 Hz, and the coupled mode near it sits at 248.6 Hz.
        assert_eq!(bearing.len(), 6, "{modes:?}");
        assert!(
            bearing.iter().all(|f| (140.0..255.0).contains(f)),
            "{modes:?}"
        );
        let mesh_mode = modes.iter().copied().fold(0.0, f64::max);
        assert!((mesh_mode - 898.0).abs() < 15.0, "mesh mode {mesh_mode}");
    }
}

/// Dimensionless energy of the consistent, undamped, unforced model with constant k:
/// Σ (m_i/m_e)·½(x_i′² + (ω_i/ω_n)² x_i²) + ½ q′² + ½ f(P)².
fn energy(model: &GearModel, x: &State) -> f64 {
    let c = &model.config;
    let me = model.derived.equivalent_mass_kg;
    let masses = [c.wheel.mass_kg, c.pinion.mass_kg];
    let mut e = 0.5 * x[13] * x[13];
    for i in 0..6 {
        let (gear, axis) = (i / 3, i % 3);
        let cfg = if gear == 0 { &c.wheel } else { &c.pinion };
        let k_ratio = cfg.bearing_stiffness_npm[axis] / c.mesh.mean_stiffness_npm;
        e += 0.5 * (masses[gear] / me) * x[7 + i] * x[7 + i] + 0.5 * k_ratio * x[i] * x[i];
    }
    let clock = model.clock_at_step(0);
    let p = model.observe(x, &clock).mesh.dte;
    e + 0.5 * backlash(p, model.derived.backlash_dimensionless).powi(2)
}

fn energy_drift(backlash_m: f64, steps_per_mesh: u32) -> f64 {
    let mut sets = vec![
        "mesh.harmonics=0",
        "mesh.projection=consistent",
        "mesh.damping_ratio=0",
        "bearings.damping_ratio=0",
        "transmission_error.amplitudes_m=[]",
        "transmission_error.phases_rad=[]",
        "load.pinion_torque_nm=0",
        "load.gravity_mps2=0",
    ];
    sets.extend(NO_ECCENTRICITY);
    let c = config(&sets)
        .with_override(&format!("mesh.backlash_m={backlash_m}"))
        .unwrap()
        .with_override(&format!("sim.steps_per_mesh={steps_per_mesh}"))
        .unwrap();
    let model = GearModel::new(&c).unwrap();
    let mut x: State = [0.0; 14];
    x[6] = 3.0;
    x[0] = 0.4;
    x[4] = -0.3;
    x[9] = 0.2;
    let e0 = energy(&model, &x);
    let mut clock = model.clock_at_step(0);
    let mut worst: f64 = 0.0;
    for _ in 0..(200 * u64::from(steps_per_mesh)) {
        model.step(&mut x, &mut clock);
        worst = worst.max(((energy(&model, &x) - e0) / e0).abs());
    }
    worst
}

/// Check 4: the energy of the consistent, undamped, unforced model is conserved up to the
/// integrator's error, which shrinks as h⁴ (contact kept, b = 0) and still shrinks with impacts.
#[test]
fn energy_is_conserved_up_to_the_integrator() {
    let coarse = energy_drift(0.0, 64);
    let fine = energy_drift(0.0, 128);
    // At least fourth order. On this linear system RK4's stability function has
    // |R(iy)|² = 1 − y⁶/72 + …, so the observed order is 5, one better than the bound.
    let order = (coarse / fine).log2();
    assert!(
        (3.8..5.3).contains(&order),
        "observed order {order} ({coarse:e} → {fine:e})"
    );
    let default_step = energy_drift(0.0, 512);
    assert!(
        default_step < 1e-6,
        "drift at 512 steps per mesh: {default_step:e}"
    );
    // With backlash the flanks separate and re-engage: f is only C⁰ and a fixed step straddles
    // each kink, so the order drops to about 2 (measured 6.9e-3 → 3.6e-4 for h/4). The drift
    // must still be small and shrink at least as h².
    let coarse = energy_drift(50e-6, 128);
    let fine = energy_drift(50e-6, 512);
    assert!(
        coarse < 1e-2 && fine < coarse / 12.0,
        "{coarse:e} → {fine:e}"
    );
}

/// Check 5: while p never goes below −b, p − b does not depend on b.
#[test]
fn dte_minus_backlash_does_not_depend_on_backlash() {
    let run = |b: f64| {
        let c = geartwin::model::Preset::Rated
            .config()
            .with_override(&format!("mesh.backlash_m={b}"))
            .unwrap();
        let model = GearModel::new(&c).unwrap();
        let mut x = model.initial_state();
        let p = run_dte(&model, &mut x, 0, 200 * model.steps_per_mesh());
        let d = model.derived.backlash_dimensionless;
        let min = p.iter().cloned().fold(f64::MAX, f64::min);
        assert!(min > -d, "back-side contact: min P {min}, D {d}");
        p.into_iter().map(|v| v - d).collect::<Vec<_>>()
    };
    let (a, b) = (run(200e-6), run(450e-6));
    let span =
        a.iter().cloned().fold(f64::MIN, f64::max) - a.iter().cloned().fold(f64::MAX, f64::min);
    let worst = a
        .iter()
        .zip(&b)
        .map(|(u, v)| (u - v).abs())
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-10 * (1.0 + span),
        "differs by {worst:e}, span {span}"
    );
}

/// Check 6: the torsional reduction with k = k0(1 + ε cos Ωτ) is unstable inside
/// Ω ∈ (2 − ε/2, 2 + ε/2) and stable outside (Floquet multipliers of the monodromy matrix).
#[test]
fn mathieu_tongue_of_the_torsional_reduction() {
    let eps = 0.1;
    let trace = |omega: f64| {
        let r = TorsionalReduction {
            stiffness: |tau: f64| 1.0 + eps * (omega * tau).cos(),
            damping_ratio: 0.0,
            backlash: 0.0,
            load: 0.0,
        };
        let m = r.monodromy(2.0 * PI / omega, 4000);
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        assert!((det - 1.0).abs() < 1e-8, "undamped: det = 1, got {det}");
        (m[0][0] + m[1][1]).abs()
    };
    for omega in [1.96, 1.98, 2.0, 2.02, 2.04] {
        assert!(
            trace(omega) > 2.0,
            "Ω = {omega} should be unstable: |tr| = {}",
            trace(omega)
        );
    }
    for omega in [1.8, 1.9, 1.94, 2.06, 2.1, 2.2] {
        assert!(
            trace(omega) < 2.0,
            "Ω = {omega} should be stable: |tr| = {}",
            trace(omega)
        );
    }
}

/// Check 8: with ρ = 90 µm and period-1 motion, the forcing section is one point and the mesh
/// section a loop of Z1 distinct points (one per mesh period of a wheel revolution).
#[test]
fn forcing_section_is_a_point_and_mesh_section_a_loop() {
    let c = Config::paper();
    let model = GearModel::new(&c).unwrap();
    let sim = simulate(&model, &RunPlan::from_model(&model), None);
    assert_eq!(sim.regime(&model).to_string(), "period-1");
    let (span, _) = sim.span();
    let first = sim.forcing_section[0];
    assert!(sim.forcing_section.len() >= 3);
    for p in &sim.forcing_section {
        assert!(
            (p.p - first.p).abs() < 1e-6 * span && (p.p_prime - first.p_prime).abs() < 1e-6 * span
        );
    }
    let mesh: Vec<(f64, f64)> = sim.mesh_section.iter().map(|p| p.xy()).collect();
    // The mesh section repeats only after a whole wheel revolution (Z1 mesh periods): a loop.
    let z1 = c.wheel.teeth;
    assert_eq!(detect_period(&mesh, sim.span(), z1 as usize - 1), None);
    assert_eq!(detect_period(&mesh, sim.span(), z1 as usize), Some(z1));
    let points: Vec<[f64; 2]> = mesh[..z1 as usize].iter().map(|p| [p.0, p.1]).collect();
    let report = cluster_points(
        &points,
        &ClusterOptions {
            rel_tol: 1e-3,
            abs_tol: 0.0,
        },
    )
    .unwrap();
    assert!(
        report.distinct_points > 50,
        "a loop, not a few points: {report:?}"
    );
}
