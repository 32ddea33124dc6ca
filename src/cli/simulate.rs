//! `geartwin simulate`: one run of the model and everything it shows.

use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};

use super::csv::write_numbers;
use super::model_args::ModelArgs;
use geartwin::analysis::poincare::SectionPoint;
use geartwin::analysis::spectrum::{AmplitudeSpectrum, SpectrumAnalyzer, SpectrumOptions};
use geartwin::analysis::summary::Summary;
use geartwin::analysis::{simulate, RunPlan, Simulation};
use geartwin::model::{Config, Derived, GearModel};
use geartwin::plot::figures::simulation_figures;

/// Highest frequency written to `spectrum.csv`, in mesh harmonics.
const SPECTRUM_MESH_HARMONICS: f64 = 10.0;

/// Arguments of `geartwin simulate`.
#[derive(Debug, Args)]
#[command(
    after_help = "Writes into DIR: summary.json (regime, period, lyapunov_per_s, zero_one_k, \
dte_min_m, dte_max_m, dte_rms_m, contact_loss_fraction, ...), poincare_mesh.csv and \
poincare_forcing.csv (t_s,dte_m,dte_vel_mps,P,P_prime), timeseries.csv (t_s,dte_m,dte_vel_mps,\
mesh_force_n, acc_wheel_x_mps2 … acc_pinion_z_mps2, transmission_error_m), spectrum.csv \
(freq_hz,amplitude_m), spectrum_acceleration.csv and figures (PNG and SVG).\n\n\
Example: geartwin simulate --set defect.gear=pinion --set defect.severity=0.4 --out out/pinion40"
)]
pub struct SimulateArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Output folder (created).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Keep every N-th recorded step in timeseries.csv.
    #[arg(long, default_value_t = 1, value_name = "N")]
    decimate: u64,
    /// Print the effective configuration with derived values (valid TOML) and exit.
    #[arg(long)]
    print_config: bool,
    /// Skip the figures.
    #[arg(long)]
    no_figures: bool,
}

/// Runs `geartwin simulate`.
pub fn run(args: SimulateArgs) -> Result<()> {
    let config = args.model.load()?;
    if args.print_config {
        print!("{}", effective_config_text(&config)?);
        return Ok(());
    }
    let Some(out) = args.out else {
        bail!("--out DIR is required (or use --print-config)");
    };
    if args.decimate == 0 {
        bail!("--decimate must be at least 1");
    }
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let model = GearModel::new(&config)?;
    let mut plan = RunPlan::from_model(&model);
    plan.decimate = args.decimate;
    let sim = simulate(&model, &plan, None);
    let summary = Summary::new(&model, &sim);
    let spectrum = dte_spectrum(&model, &sim)?;
    write_outputs(&out, &model, &sim, &summary, &spectrum)?;
    if !args.no_figures {
        simulation_figures(&out, &model, &sim, &spectrum, &scenario_title(&config))?;
    }
    println!(
        "{}: regime {}, λ1 = {} 1/s, DTE {:.3}…{:.3} µm, contact loss {:.1} % → {}",
        scenario_title(&config),
        summary.regime,
        summary
            .lyapunov_per_s
            .map_or("n/a".into(), |l| format!("{l:.2}")),
        summary.dte_min_m * 1e6,
        summary.dte_max_m * 1e6,
        summary.contact_loss_fraction * 100.0,
        out.display()
    );
    Ok(())
}

/// A short name of the scenario: defect location and severity, speed and backlash.
pub fn scenario_title(config: &Config) -> String {
    let defect = match config.defect.gear {
        geartwin::model::DefectGear::None => "healthy".to_string(),
        g => format!("{} S = {:.0} %", g.as_str(), config.defect.severity * 100.0),
    };
    format!(
        "{defect}, {} rpm, b = {} µm",
        config.operating.pinion_rpm,
        config.mesh.backlash_m * 1e6
    )
}

/// The configuration as TOML followed by the derived values as comments (still valid TOML).
pub fn effective_config_text(config: &Config) -> Result<String> {
    let d = Derived::from_config(config)?;
    let g = &d.geometry;
    let mut text = config.to_toml_string();
    let derived = [
        (
            "transverse pressure angle α_t (deg)",
            g.transverse_pressure_angle_rad.to_degrees(),
        ),
        ("wheel pitch radius (m)", g.wheel_pitch_radius_m),
        ("pinion pitch radius (m)", g.pinion_pitch_radius_m),
        ("wheel base radius r_b1 (m)", g.wheel_base_radius_m),
        ("pinion base radius r_b2 (m)", g.pinion_base_radius_m),
        ("centre distance (m)", g.centre_distance_m),
        ("transverse contact ratio ε_α", g.contact_ratio),
        ("face contact ratio ε_β", g.face_contact_ratio),
        ("s = sin(α − α_t)", g.sin_line),
        ("c = cos(α − α_t)", g.cos_line),
        ("projection factor λ", d.projection_factor),
        ("equivalent mass m_e (kg)", d.equivalent_mass_kg),
        ("mesh damping c_m (N·s/m)", d.mesh_damping_nspm),
        ("ω_n (rad/s)", d.natural_rad_s),
        ("pinion frequency (Hz)", d.speeds.pinion_hz),
        ("wheel frequency (Hz)", d.speeds.wheel_hz),
        ("mesh frequency (Hz)", d.speeds.mesh_hz),
        ("Ω_e = ω_e/ω_n", d.omega_e),
        ("D = b/b_c", d.backlash_dimensionless),
        ("wheel torque T1 (N·m)", d.wheel_torque_nm),
        ("static DTE b + T2/(λ r_b2 k0) (m)", d.static_dte_m),
        ("step h (s)", d.step_s),
        (
            "mesh periods per forcing period",
            f64::from(d.forcing_mesh_periods),
        ),
    ];
    text.push_str("\n# derived (read-only)\n");
    for (name, value) in derived {
        text.push_str(&format!("# {name:<36} = {value}\n"));
    }
    Ok(text)
}

/// Amplitude spectrum (Hann, amplitude-correct) of the recorded DTE.
pub fn dte_spectrum(model: &GearModel, sim: &Simulation) -> Result<AmplitudeSpectrum> {
    let fs = 1.0 / model.derived.step_s;
    SpectrumAnalyzer::new()
        .amplitude_spectrum(&sim.dte_full_m, fs, &SpectrumOptions::default())
        .context("spectrum of the DTE")
}

fn write_outputs(
    dir: &Path,
    model: &GearModel,
    sim: &Simulation,
    summary: &Summary,
    spectrum: &AmplitudeSpectrum,
) -> Result<()> {
    let json = serde_json::to_string_pretty(summary)?;
    std::fs::write(dir.join("summary.json"), json + "\n")
        .with_context(|| format!("writing {}", dir.join("summary.json").display()))?;
    write_section(&dir.join("poincare_mesh.csv"), &sim.mesh_section)?;
    write_section(&dir.join("poincare_forcing.csv"), &sim.forcing_section)?;
    write_timeseries(&dir.join("timeseries.csv"), sim)?;
    let max_hz = SPECTRUM_MESH_HARMONICS * model.derived.speeds.mesh_hz;
    let rows: Vec<[f64; 2]> = spectrum
        .frequencies()
        .iter()
        .zip(&spectrum.amplitudes)
        .take_while(|(f, _)| **f <= max_hz)
        .map(|(f, a)| [*f, *a])
        .collect();
    write_numbers(
        &dir.join("spectrum.csv"),
        "freq_hz,amplitude_m",
        rows.iter().map(|r| r.as_slice()),
    )?;
    write_acceleration_spectrum(&dir.join("spectrum_acceleration.csv"), model, sim, max_hz)?;
    std::fs::write(
        dir.join("config.toml"),
        effective_config_text(&model.config)?,
    )?;
    Ok(())
}

fn write_section(path: &Path, points: &[SectionPoint]) -> Result<()> {
    let rows: Vec<[f64; 5]> = points
        .iter()
        .map(|p| [p.t_s, p.dte_m, p.dte_vel_mps, p.p, p.p_prime])
        .collect();
    write_numbers(
        path,
        "t_s,dte_m,dte_vel_mps,P,P_prime",
        rows.iter().map(|r| r.as_slice()),
    )
}

const TIMESERIES_HEADER: &str = "t_s,dte_m,dte_vel_mps,mesh_force_n,acc_wheel_x_mps2,\
acc_wheel_y_mps2,acc_wheel_z_mps2,acc_pinion_x_mps2,acc_pinion_y_mps2,acc_pinion_z_mps2,\
transmission_error_m";

fn write_timeseries(path: &Path, sim: &Simulation) -> Result<()> {
    let Some(ts) = &sim.timeseries else {
        return Ok(());
    };
    let mut out = super::csv::create(path)?;
    use std::io::Write;
    writeln!(out, "{TIMESERIES_HEADER}")?;
    for i in 0..ts.t_s.len() {
        let a = &ts.acceleration_mps2;
        let row = [
            ts.t_s[i],
            ts.dte_m[i],
            ts.dte_vel_mps[i],
            ts.mesh_force_n[i],
            a[0][i],
            a[1][i],
            a[2][i],
            a[3][i],
            a[4][i],
            a[5][i],
            ts.transmission_error_m[i],
        ];
        super::csv::write_row(&mut out, &row)?;
    }
    out.flush()?;
    Ok(())
}

fn write_acceleration_spectrum(
    path: &Path,
    model: &GearModel,
    sim: &Simulation,
    max_hz: f64,
) -> Result<()> {
    let Some(ts) = &sim.timeseries else {
        return Ok(());
    };
    let fs = 1.0 / (model.derived.step_s * sim_decimation(ts.t_s.as_slice(), model));
    let mut analyzer = SpectrumAnalyzer::new();
    let spectra = ts
        .acceleration_mps2
        .iter()
        .map(|ch| analyzer.amplitude_spectrum(ch, fs, &SpectrumOptions::default()))
        .collect::<Result<Vec<_>, _>>()
        .context("spectra of the accelerations")?;
    let freqs = spectra[0].frequencies();
    let rows: Vec<Vec<f64>> = (0..freqs.len())
        .take_while(|&k| freqs[k] <= max_hz)
        .map(|k| {
            std::iter::once(freqs[k])
                .chain(spectra.iter().map(|s| s.amplitudes[k]))
                .collect()
        })
        .collect();
    write_numbers(
        path,
        "freq_hz,acc_wheel_x_mps2,acc_wheel_y_mps2,acc_wheel_z_mps2,acc_pinion_x_mps2,\
acc_pinion_y_mps2,acc_pinion_z_mps2",
        rows.iter().map(|r| r.as_slice()),
    )
}

/// Steps between kept time-series rows, from the time column.
fn sim_decimation(t_s: &[f64], model: &GearModel) -> f64 {
    match t_s {
        [a, b, ..] => ((b - a) / model.derived.step_s).round().max(1.0),
        _ => 1.0,
    }
}
