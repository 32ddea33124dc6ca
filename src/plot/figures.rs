//! The figures of the model's runs and sweeps, built on the generic charts of this module.

use std::path::{Path, PathBuf};

use super::{
    grid_chart, scatter_chart, spectrum_chart, ChartSpec, Marker, Panel, PlotError, Series,
};
use crate::analysis::bifurcation::{Direction, SweepParam, SweepPoint};
use crate::analysis::poincare::SectionPoint;
use crate::analysis::simulation::Simulation;
use crate::analysis::spectrum::AmplitudeSpectrum;
use crate::model::GearModel;

/// Largest number of samples drawn in a phase portrait (thinned evenly beyond it).
const MAX_PORTRAIT_POINTS: usize = 30_000;
/// Decades shown below the highest spectral line.
const SPECTRUM_DECADES: f64 = 7.0;

fn section_series(label: &str, points: &[SectionPoint], size: u32) -> Series {
    Series::points(
        label,
        points.iter().map(|p| (p.dte_m, p.dte_vel_mps)).collect(),
        size,
    )
}

fn phase_axes(title: &str) -> ChartSpec {
    ChartSpec::new(title)
        .x_axis("DTE p", "m")
        .y_axis("DTE rate dp/dt", "m/s")
}

/// Mesh-harmonic markers (1×–`count`× f_m) inside `max_hz`.
pub fn mesh_markers(mesh_hz: f64, count: usize, max_hz: f64) -> Vec<Marker> {
    (1..=count)
        .map(|k| k as f64 * mesh_hz)
        .filter(|f| *f <= max_hz)
        .enumerate()
        .map(|(i, f)| Marker::new(f, format!("{}×f_m", i + 1)))
        .collect()
}

/// Writes `phase_portrait`, `poincare_mesh`, `poincare_forcing`, `spectrum` and `overview`
/// (PNG and SVG) into `dir`, returning the PNG paths.
pub fn simulation_figures(
    dir: &Path,
    model: &GearModel,
    sim: &Simulation,
    spectrum: &AmplitudeSpectrum,
    title: &str,
) -> Result<Vec<PathBuf>, PlotError> {
    let mut written = Vec::new();
    let portrait = portrait_series(sim);
    let regime = sim.regime(model);
    let portrait_spec = phase_axes(&format!("Phase portrait of the DTE — {title} ({regime})"));
    written.push(
        super::line_chart(
            &dir.join("phase_portrait"),
            &portrait_spec,
            std::slice::from_ref(&portrait),
        )?
        .png,
    );
    let mesh_spec = phase_axes(&format!("Poincaré section, once per mesh period — {title}"));
    let mesh = section_series("mesh section", &sim.mesh_section, 3);
    written.push(
        scatter_chart(
            &dir.join("poincare_mesh"),
            &mesh_spec,
            std::slice::from_ref(&mesh),
        )?
        .png,
    );
    // The forcing section of a periodic motion is one point repeated to round-off: drawn in the
    // frame of the mesh section so it reads as a point, not as magnified rounding noise.
    let (xr, yr) = padded_ranges(&sim.mesh_section);
    let forcing_spec = phase_axes(&format!(
        "Poincaré section, once per forcing period ({} T_m) — {title}",
        model.derived.forcing_mesh_periods
    ))
    .x_range(xr.0, xr.1)
    .y_range(yr.0, yr.1);
    let forcing = section_series("forcing section", &sim.forcing_section, 6);
    written.push(
        scatter_chart(
            &dir.join("poincare_forcing"),
            &forcing_spec,
            std::slice::from_ref(&forcing),
        )?
        .png,
    );
    let mesh_hz = model.derived.speeds.mesh_hz;
    let max_hz = (6.0 * mesh_hz).min(spectrum.max_freq());
    let spec_series = spectrum_series(spectrum, max_hz);
    let peak = spec_series
        .points
        .iter()
        .map(|p| p.1)
        .fold(0.0, f64::max)
        .max(1e-30);
    let spectrum_spec = ChartSpec::new(format!("Amplitude spectrum of the DTE (Hann) — {title}"))
        .x_axis("Frequency", "Hz")
        .y_axis("Amplitude", "m")
        .x_range(0.0, max_hz)
        .y_range(peak * 10f64.powf(-SPECTRUM_DECADES), peak * 3.0)
        .log_y(true);
    let markers = mesh_markers(mesh_hz, 6, max_hz);
    written.push(
        spectrum_chart(
            &dir.join("spectrum"),
            &spectrum_spec,
            std::slice::from_ref(&spec_series),
            &markers,
        )?
        .png,
    );
    let panels = [
        Panel::new(portrait_spec, vec![portrait]),
        Panel::new(mesh_spec, vec![mesh]),
        Panel::new(forcing_spec, vec![forcing]),
        Panel::new(spectrum_spec, vec![spec_series]).with_markers(markers),
    ];
    written.push(grid_chart(&dir.join("overview"), title, (1800, 1200), &panels)?.png);
    Ok(written)
}

/// The bounding box of section points (SI), padded by 5 % (and never of zero size).
fn padded_ranges(points: &[SectionPoint]) -> ((f64, f64), (f64, f64)) {
    let range = |vals: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(v), h.max(v))
        });
        let pad = ((hi - lo) * 0.05)
            .max(hi.abs().max(lo.abs()) * 1e-3)
            .max(1e-15);
        (lo - pad, hi + pad)
    };
    (
        range(&mut points.iter().map(|p| p.dte_m)),
        range(&mut points.iter().map(|p| p.dte_vel_mps)),
    )
}

fn portrait_series(sim: &Simulation) -> Series {
    let points = match &sim.timeseries {
        Some(ts) => {
            let stride = ts.dte_m.len().div_ceil(MAX_PORTRAIT_POINTS).max(1);
            ts.dte_m
                .iter()
                .zip(&ts.dte_vel_mps)
                .step_by(stride)
                .map(|(p, v)| (*p, *v))
                .collect()
        }
        None => Vec::new(),
    };
    Series::line("trajectory", points)
}

fn spectrum_series(spectrum: &AmplitudeSpectrum, max_hz: f64) -> Series {
    Series::line(
        "DTE",
        spectrum
            .frequencies()
            .iter()
            .zip(&spectrum.amplitudes)
            .skip(1)
            .take_while(|(f, _)| **f <= max_hz)
            .map(|(f, a)| (*f, *a))
            .collect(),
    )
}

/// The bifurcation diagram: forcing-section P of every value, up and down in two colours.
pub fn bifurcation_figure(
    stem: &Path,
    param: SweepParam,
    points: &[SweepPoint],
    title: &str,
) -> Result<PathBuf, PlotError> {
    let (label, unit) = param.label();
    let spec = ChartSpec::new(title)
        .x_axis(label, unit)
        .y_axis("DTE P = p / b_c at the forcing section", "");
    let series: Vec<Series> = [Direction::Up, Direction::Down]
        .into_iter()
        .filter(|d| points.iter().any(|p| p.direction == *d))
        .enumerate()
        .map(|(i, dir)| {
            let xy = points
                .iter()
                .filter(|p| p.direction == dir)
                .flat_map(|p| p.section.iter().map(move |s| (p.value, s.0)))
                .collect();
            Series::points(format!("sweep {dir}"), xy, 2).color(i)
        })
        .collect();
    Ok(scatter_chart(stem, &spec, &series)?.png)
}

/// Signatures over speed at one torque of an envelope (README figure): for four features, the
/// healthy signature and the wheel and pinion signatures at `severity`, one point per grid
/// speed, at the grid torque nearest `torque_nm`. Writes `stem`.png and `stem`.svg.
pub fn envelope_figure(
    stem: &Path,
    envelope: &crate::twin::envelope::EnvelopeBank,
    torque_nm: f64,
    severity: f64,
) -> Result<super::FigureFiles, PlotError> {
    let j = envelope
        .torques_nm
        .iter()
        .enumerate()
        .min_by(|a, b| (a.1 - torque_nm).abs().total_cmp(&(b.1 - torque_nm).abs()))
        .map_or(0, |(j, _)| j);
    let torque = envelope.torques_nm.get(j).copied().unwrap_or(torque_nm);
    let nt = envelope.torques_nm.len();
    let names = ["ln_mesh1", "ln_mesh3", "ln_pinion_fm4", "ln_wheel_fm4"];
    let mut work = Vec::new();
    let panels: Vec<Panel> = names
        .iter()
        .filter_map(|name| {
            let first = envelope.banks.first()?;
            let k = first.feature_names.iter().position(|n| n == name)?;
            let mut healthy = Vec::new();
            let mut by_gear: Vec<(String, Vec<(f64, f64)>)> = first
                .curves
                .iter()
                .map(|c| {
                    (
                        format!("{:?} S = {severity}", c.gear).to_lowercase(),
                        Vec::new(),
                    )
                })
                .collect();
            for (i, &rpm) in envelope.speeds_rpm.iter().enumerate() {
                let bank = &envelope.banks[i * nt + j];
                healthy.push((rpm, bank.healthy[k]));
                for (c, curve) in bank.curves.iter().enumerate() {
                    work.resize(bank.healthy.len(), 0.0);
                    curve.at(severity, &mut work);
                    by_gear[c].1.push((rpm, work[k]));
                }
            }
            let mut series = vec![Series::line("healthy", healthy)];
            series.extend(by_gear.into_iter().map(|(l, p)| Series::line(l, p)));
            let spec = ChartSpec::new(*name)
                .x_axis("pinion speed", "rpm")
                .y_axis(*name, "");
            Some(Panel::new(spec, series))
        })
        .collect();
    grid_chart(
        stem,
        &format!(
            "signatures over speed at {torque:.0} N·m ({} grid speeds)",
            envelope.speeds_rpm.len()
        ),
        (1600, 1000),
        &panels,
    )
}
