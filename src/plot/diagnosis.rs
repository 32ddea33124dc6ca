//! Figures of a diagnosis: the spectrum with mesh harmonics and first-order sidebands of both
//! shafts marked, the TSA of each shaft, and the Poincaré cloud (each as PNG and SVG).

use std::path::{Path, PathBuf};

use super::{line_chart, scatter_chart, spectrum_chart, ChartSpec, Marker, PlotError, Series};
use crate::diagnostics::report::{Diagnosis, Traces};

/// Decades shown below the spectrum's highest peak.
const SPECTRUM_DECADES: f64 = 5.0;

/// Markers at the mesh harmonics and at f_m·h ± f_p (colour 1) and ± f_w (colour 2).
fn markers(d: &Diagnosis) -> Vec<Marker> {
    let mut out = Vec::new();
    for (h, hs) in d.sidebands.pinion.harmonics.iter().enumerate() {
        let fc = d.mesh_frequency_hz * hs.harmonic as f64;
        out.push(Marker::new(fc, format!("{}×f_m", h + 1)).color(0));
        for (f, name, c) in [(d.shaft_hz, "f_p", 1), (d.wheel_shaft_hz, "f_w", 2)] {
            out.push(Marker::new(fc - f, format!("−{name}")).color(c));
            out.push(Marker::new(fc + f, format!("+{name}")).color(c));
        }
    }
    out
}

fn spectrum_figure(
    dir: &Path,
    d: &Diagnosis,
    t: &Traces,
    title: &str,
) -> Result<PathBuf, PlotError> {
    let n_h = d.sidebands.pinion.harmonics.len() as f64;
    let max_hz = ((n_h + 0.5) * d.mesh_frequency_hz).min(t.spectrum.max_freq());
    let res = t.spectrum.resolution;
    let pts: Vec<(f64, f64)> = t
        .spectrum
        .amplitudes
        .iter()
        .enumerate()
        .map(|(k, &a)| (k as f64 * res, a))
        .take_while(|p| p.0 <= max_hz)
        .collect();
    let peak = pts.iter().map(|p| p.1).fold(0.0, f64::max).max(1e-300);
    let spec = ChartSpec::new(format!(
        "Amplitude spectrum (Hann) with mesh sidebands — {title}"
    ))
    .x_axis("Frequency", "Hz")
    .y_axis("Amplitude", "")
    .x_range(0.0, max_hz)
    .y_range(peak * 10f64.powf(-SPECTRUM_DECADES), peak * 3.0)
    .log_y(true);
    let series = [Series::line("signal", pts)];
    Ok(spectrum_chart(&dir.join("spectrum"), &spec, &series, &markers(d))?.png)
}

fn tsa_figure(dir: &Path, stem: &str, tsa: &[f64], title: String) -> Result<PathBuf, PlotError> {
    let n = tsa.len().max(1) as f64;
    let pts = tsa
        .iter()
        .enumerate()
        .map(|(j, &v)| (360.0 * j as f64 / n, v))
        .collect();
    let spec = ChartSpec::new(title)
        .x_axis("Shaft angle", "°")
        .y_axis("TSA", "")
        .x_range(0.0, 360.0);
    Ok(line_chart(&dir.join(stem), &spec, &[Series::line("TSA", pts)])?.png)
}

fn poincare_figure(dir: &Path, t: &Traces, title: &str) -> Result<PathBuf, PlotError> {
    let pts = t.section.iter().map(|p| (p[0], p[1])).collect();
    let spec = ChartSpec::new(format!(
        "Poincaré section once per mesh period, delay a quarter mesh period — {title}"
    ))
    .x_axis("x(θ)", "")
    .y_axis("x(θ + T_m/4)", "");
    Ok(scatter_chart(
        &dir.join("poincare"),
        &spec,
        &[Series::points("section", pts, 2)],
    )?
    .png)
}

/// Writes `spectrum`, `tsa_pinion`, `tsa_wheel` and `poincare` (PNG and SVG) into `dir`
/// (created), returning the PNG paths.
pub fn diagnosis_figures(
    dir: &Path,
    d: &Diagnosis,
    t: &Traces,
    title: &str,
) -> Result<Vec<PathBuf>, PlotError> {
    std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    Ok(vec![
        spectrum_figure(dir, d, t, title)?,
        tsa_figure(
            dir,
            "tsa_pinion",
            &t.tsa_pinion,
            format!(
                "TSA of the pinion shaft ({:.3} Hz, {} revolutions) — {title}",
                d.shaft_hz, d.tsa.pinion.revolutions
            ),
        )?,
        tsa_figure(
            dir,
            "tsa_wheel",
            &t.tsa_wheel,
            format!(
                "TSA of the wheel shaft ({:.3} Hz, {} revolutions) — {title}",
                d.wheel_shaft_hz, d.tsa.wheel.revolutions
            ),
        )?,
        poincare_figure(dir, t, title)?,
    ])
}
