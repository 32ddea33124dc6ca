//! Figures of a drivetrain diagnosis: the Hann spectrum of the first channel with every stage's
//! mesh harmonics, each gear's sideband family and the bearings' fault frequencies marked, the
//! envelope spectrum with shaft speeds and bearing fault lines marked, and the TSA of a suspect
//! gear's shaft (each as PNG and SVG).
//!
//! Marks drawn as series (one legend entry per group, vertical lines broken by NaN) are solid:
//! mesh harmonics (width 2) and shaft speeds (width 1). Sidebands are unlabelled dashed marker
//! lines in their gear's colour with a legend entry of their own; bearing fault frequencies are
//! labelled dashed marker lines (`BPFO <bearing>`).

use std::path::{Path, PathBuf};

use super::{line_chart, spectrum_chart, ChartSpec, Marker, PlotError, Series, SeriesStyle};
use crate::analysis::spectrum::AmplitudeSpectrum;
use crate::diagnostics::drivetrain::{
    BearingReport, DrivetrainAnalysis, GearReport, GearRole, ShaftReport, StageKind, StageReport,
    FAMILY_SIDEBANDS,
};
use crate::diagnostics::envelope::EnvelopeSpectrum;
use crate::diagnostics::report::Traces;

/// Decades shown below the spectrum's highest peak.
const SPECTRUM_DECADES: f64 = 5.0;
/// Mesh harmonics marked in the spectrum.
const MESH_HARMONICS: usize = 3;
/// Spectrum x range: this many times the highest mesh frequency...
const SPECTRUM_MESH_SPAN: f64 = 3.3;
/// ...or this many times the highest BPFI, whichever is larger.
const SPECTRUM_BPFI_SPAN: f64 = 1.2;
/// Envelope x range: this many times the highest BPFI...
const ENVELOPE_BPFI_SPAN: f64 = 1.3;
/// ...and at least this many times the fastest shaft.
const ENVELOPE_SHAFT_SPAN: f64 = 10.0;
/// Headroom above the envelope spectrum's highest peak (linear axis).
const ENVELOPE_HEADROOM: f64 = 1.3;
/// Palette index of the measured spectrum (blue).
const SIGNAL_COLOUR: usize = 0;
/// Palette indices of the marks: all but blue (the signal) and grey (close to unlabelled markers).
const MARK_COLOURS: [usize; 8] = [1, 2, 3, 4, 5, 6, 8, 9];

/// The `n`-th mark colour (wraps around).
fn mark_colour(n: usize) -> usize {
    MARK_COLOURS[n % MARK_COLOURS.len()]
}

/// The largest finite value, or 0.
fn largest(values: impl Iterator<Item = f64>) -> f64 {
    values.filter(|v| v.is_finite()).fold(0.0, f64::max)
}

/// Frequency of the spectrum's last bin (0 for an empty or single-bin spectrum).
fn top_hz(s: &AmplitudeSpectrum) -> f64 {
    s.amplitudes.len().saturating_sub(1) as f64 * s.resolution
}

/// The x limit: `wanted` (if positive and finite) but no further than the spectrum reaches.
fn x_limit(wanted: f64, s: &AmplitudeSpectrum) -> Result<f64, PlotError> {
    let top = top_hz(s);
    if !(top.is_finite() && top > 0.0) {
        return Err(PlotError::NoData);
    }
    Ok(if wanted.is_finite() && wanted > 0.0 {
        wanted.min(top)
    } else {
        top
    })
}

/// `(f, A)` of the bins up to `max_hz`.
fn spectrum_points(s: &AmplitudeSpectrum, max_hz: f64) -> Vec<(f64, f64)> {
    s.amplitudes
        .iter()
        .enumerate()
        .map(|(k, &a)| (k as f64 * s.resolution, a))
        .take_while(|p| p.0 <= max_hz)
        .collect()
}

/// The highest positive amplitude at or above `from_hz`; [`PlotError::NoData`] if there is none.
fn peak(pts: &[(f64, f64)], from_hz: f64) -> Result<f64, PlotError> {
    let p = largest(pts.iter().filter(|p| p.0 >= from_hz).map(|p| p.1));
    if p > 0.0 {
        Ok(p)
    } else {
        Err(PlotError::NoData)
    }
}

/// Vertical lines at `hz` spanning `y`, as one series (pieces broken by NaN) so that one legend
/// entry covers the whole group.
fn vlines(
    label: String,
    hz: impl IntoIterator<Item = f64>,
    (lo, hi): (f64, f64),
    width: u32,
    colour: usize,
) -> Series {
    let points = hz
        .into_iter()
        .filter(|f| f.is_finite())
        .flat_map(|f| [(f, lo), (f, hi), (f64::NAN, f64::NAN)])
        .collect();
    Series::line(label, points)
        .style(SeriesStyle::Line { width })
        .color(colour)
}

/// A series without points: only its legend entry is drawn.
fn legend_entry(label: String, colour: usize) -> Series {
    Series::line(label, Vec::new())
        .style(SeriesStyle::Line { width: 1 })
        .color(colour)
}

/// Labelled markers at a bearing's four fault frequencies (`colour` None: grey).
fn bearing_markers(b: &BearingReport, colour: Option<usize>) -> Vec<Marker> {
    [
        (b.ftf_hz, "FTF"),
        (b.bpfo_hz, "BPFO"),
        (b.bpfi_hz, "BPFI"),
        (b.bsf_hz, "BSF"),
    ]
    .into_iter()
    .map(|(f, what)| {
        let m = Marker::new(f, format!("{what} {}", b.name));
        match colour {
            Some(c) => m.color(c),
            None => m,
        }
    })
    .collect()
}

/// The measured spectrum as a thin line, drawn after (over) the solid marks.
fn signal(label: &str, pts: Vec<(f64, f64)>) -> Series {
    Series::line(label, pts)
        .style(SeriesStyle::Line { width: 1 })
        .color(SIGNAL_COLOUR)
}

/// `spectrum`: the Hann spectrum `s` on a log axis up to the larger of 3.3 × the highest mesh
/// frequency and 1.2 × the highest BPFI, with every stage's mesh harmonics 1..3, the ±1..3
/// sidebands of each gear around its stage's first mesh harmonic, and the bearings' fault
/// frequencies marked.
fn spectrum_figure(
    dir: &Path,
    stages: &[StageReport],
    bearings: &[BearingReport],
    s: &AmplitudeSpectrum,
    title: &str,
) -> Result<PathBuf, PlotError> {
    let max_mesh = largest(stages.iter().map(|st| st.mesh_frequency_hz));
    let max_bpfi = largest(bearings.iter().map(|b| b.bpfi_hz));
    let max_hz = x_limit(
        (SPECTRUM_MESH_SPAN * max_mesh).max(SPECTRUM_BPFI_SPAN * max_bpfi),
        s,
    )?;
    let pts = spectrum_points(s, max_hz);
    let top = peak(&pts, 0.0)?;
    let y = (top * 10f64.powf(-SPECTRUM_DECADES), top * 3.0);

    let mut series = Vec::new();
    let mut markers = Vec::new();
    let mut colour = 0;
    for st in stages {
        let fm = st.mesh_frequency_hz;
        series.push(vlines(
            format!("mesh {}", st.name),
            (1..=MESH_HARMONICS).map(|h| h as f64 * fm),
            y,
            2,
            mark_colour(colour),
        ));
        colour += 1;
    }
    for st in stages {
        let fm = st.mesh_frequency_hz;
        for g in &st.gears {
            let c = mark_colour(colour);
            colour += 1;
            series.push(legend_entry(
                format!("{} sidebands ±{FAMILY_SIDEBANDS}", g.name),
                c,
            ));
            for k in 1..=FAMILY_SIDEBANDS {
                let d = k as f64 * g.fault_frequency_hz;
                markers.push(Marker::new(fm - d, "").color(c));
                markers.push(Marker::new(fm + d, "").color(c));
            }
        }
    }
    markers.extend(bearings.iter().flat_map(|b| bearing_markers(b, None)));
    series.push(signal("signal", pts));

    let spec = ChartSpec::new(format!(
        "Amplitude spectrum (Hann) with mesh harmonics, sidebands and bearing lines — {title}"
    ))
    .x_axis("Frequency", "Hz")
    .y_axis("Amplitude", "")
    .x_range(0.0, max_hz)
    .y_range(y.0, y.1)
    .log_y(true);
    Ok(spectrum_chart(&dir.join("spectrum"), &spec, &series, &markers)?.png)
}

/// `envelope`: the envelope spectrum on a linear axis up to 1.3 × the highest BPFI (at least
/// 10 × the fastest shaft), with every shaft's speed and its double, and the bearings' fault
/// frequencies marked.
fn envelope_figure(
    dir: &Path,
    shafts: &[ShaftReport],
    bearings: &[BearingReport],
    e: &EnvelopeSpectrum,
    title: &str,
) -> Result<PathBuf, PlotError> {
    let max_bpfi = largest(bearings.iter().map(|b| b.bpfi_hz));
    let max_shaft = largest(shafts.iter().map(|s| s.speed_hz));
    let max_hz = x_limit(
        (ENVELOPE_BPFI_SPAN * max_bpfi).max(ENVELOPE_SHAFT_SPAN * max_shaft),
        &e.spectrum,
    )?;
    let pts = spectrum_points(&e.spectrum, max_hz);
    // The lowest bins hold what is left of the envelope's mean: scale to the lines above them.
    let slowest = shafts
        .iter()
        .map(|s| s.speed_hz)
        .filter(|f| f.is_finite() && *f > 0.0)
        .fold(f64::INFINITY, f64::min);
    let from_hz = if slowest.is_finite() {
        0.5 * slowest
    } else {
        e.spectrum.resolution
    };
    let top = peak(&pts, from_hz).or_else(|_| peak(&pts, 0.0))?;
    let y = (0.0, ENVELOPE_HEADROOM * top);

    let mut series: Vec<Series> = shafts
        .iter()
        .enumerate()
        .map(|(i, s)| {
            vlines(
                format!("{} 1×, 2×", s.name),
                [s.speed_hz, 2.0 * s.speed_hz],
                y,
                1,
                mark_colour(bearings.len() + i),
            )
        })
        .collect();
    let markers: Vec<Marker> = bearings
        .iter()
        .enumerate()
        .flat_map(|(k, b)| bearing_markers(b, Some(mark_colour(k))))
        .collect();
    series.push(signal("envelope", pts));

    let (lo, hi) = e.band_hz;
    let spec = ChartSpec::new(format!(
        "Envelope spectrum, band {lo:.0}–{hi:.0} Hz, with shaft speeds and bearing lines — {title}"
    ))
    .x_axis("Frequency", "Hz")
    .y_axis("Amplitude", "")
    .x_range(0.0, max_hz)
    .y_range(y.0, y.1);
    Ok(spectrum_chart(&dir.join("envelope"), &spec, &series, &markers)?.png)
}

/// The stage, gear and one-revolution shaft TSA of the gear named `name`, if it is the pinion or
/// wheel of a parallel stage that has traces.
fn suspect_tsa<'a>(
    stages: &'a [StageReport],
    traces: &'a [Option<Traces>],
    name: &str,
) -> Option<(&'a StageReport, &'a GearReport, &'a [f64])> {
    stages
        .iter()
        .zip(traces)
        .filter(|(s, _)| s.kind == StageKind::Parallel)
        .find_map(|(s, t)| {
            let g = s.gears.iter().find(|g| g.name == name)?;
            let t = t.as_ref()?;
            let tsa = match g.role {
                GearRole::Pinion => &t.tsa_pinion,
                GearRole::Wheel => &t.tsa_wheel,
                _ => return None,
            };
            Some((s, g, tsa.as_slice()))
        })
}

/// `tsa_suspect`: one revolution of the TSA of the suspect gear's shaft over the shaft angle.
fn tsa_figure(
    dir: &Path,
    stage: &StageReport,
    gear: &GearReport,
    tsa: &[f64],
    title: &str,
) -> Result<PathBuf, PlotError> {
    let n = tsa.len().max(1) as f64;
    let pts = tsa
        .iter()
        .enumerate()
        .map(|(j, &v)| (360.0 * j as f64 / n, v))
        .collect();
    let shaft = gear.shaft.as_deref().unwrap_or(gear.name.as_str());
    let spec = ChartSpec::new(format!(
        "TSA of shaft {shaft} ({:.3} Hz) of suspect gear {} ({} teeth, stage {}) — {title}",
        gear.shaft_hz, gear.name, gear.teeth, stage.name
    ))
    .x_axis("Shaft angle", "°")
    .y_axis("TSA", "")
    .x_range(0.0, 360.0);
    Ok(line_chart(&dir.join("tsa_suspect"), &spec, &[Series::line("TSA", pts)])?.png)
}

/// Writes `spectrum`, `envelope` and `tsa_suspect` (PNG and SVG) into `dir` (created), returning
/// the PNG paths in that order.
///
/// * `spectrum`: the Hann spectrum of the first channel (`a.spectrum`), log amplitude, with
///   every stage's mesh harmonics 1..3, each gear's ±1..3 sidebands around its stage's first
///   mesh harmonic and the bearings' FTF/BPFO/BPFI/BSF marked;
/// * `envelope`: the envelope spectrum of the first channel with every shaft's speed (1×, 2×)
///   and the bearings' fault frequencies marked; left out when `a` has no envelope spectrum;
/// * `tsa_suspect`: one revolution of the TSA of the shaft of `suspect_gear`; only when it names
///   the pinion or wheel of a parallel stage with traces (otherwise no figure and no error).
///
/// `title` ends every figure's title. Errors: [`PlotError::NoData`] when a spectrum or the TSA
/// has nothing drawable, and the I/O and drawing errors of [`super::spectrum_chart`].
pub fn drivetrain_figures(
    dir: &Path,
    a: &DrivetrainAnalysis,
    suspect_gear: Option<&str>,
    title: &str,
) -> Result<Vec<PathBuf>, PlotError> {
    std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut out = vec![spectrum_figure(
        dir,
        &a.stages,
        &a.bearings,
        &a.spectrum,
        title,
    )?];
    if let Some(e) = a.envelope_spectra.first() {
        out.push(envelope_figure(dir, &a.shafts, &a.bearings, e, title)?);
    }
    let suspect = suspect_gear.and_then(|name| suspect_tsa(&a.stages, &a.stage_traces, name));
    if let Some((stage, gear, tsa)) = suspect {
        out.push(tsa_figure(dir, stage, gear, tsa, title)?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::spectrum::Window;

    /// A fresh folder under the system temp dir, unique per test and process, removed on drop
    /// unless `GEARTWIN_KEEP_PLOTS` is set.
    struct TempDir(PathBuf);

    impl Drop for TempDir {
        fn drop(&mut self) {
            if std::env::var_os("GEARTWIN_KEEP_PLOTS").is_none() {
                let _ = std::fs::remove_dir_all(&self.0);
            }
        }
    }

    fn temp_dir(name: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!(
            "geartwin-plot-drivetrain-{}-{name}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create temp dir");
        TempDir(dir)
    }

    fn gear(name: &str, role: GearRole, shaft_hz: f64) -> GearReport {
        GearReport {
            name: name.into(),
            role,
            shaft: Some(format!("{name}_shaft")),
            teeth: 20,
            shaft_hz,
            fault_frequency_hz: shaft_hz,
            channels: Vec::new(),
        }
    }

    fn stages() -> Vec<StageReport> {
        vec![
            StageReport {
                name: "S1".into(),
                kind: StageKind::Parallel,
                mesh_frequency_hz: 500.0,
                channels: Vec::new(),
                gears: vec![
                    gear("p1", GearRole::Pinion, 25.0),
                    gear("w1", GearRole::Wheel, 10.0),
                ],
            },
            StageReport {
                name: "S2".into(),
                kind: StageKind::Planetary,
                mesh_frequency_hz: 180.0,
                channels: Vec::new(),
                gears: vec![gear("sun", GearRole::Sun, 4.0)],
            },
        ]
    }

    fn bearings() -> Vec<BearingReport> {
        vec![BearingReport {
            name: "B1".into(),
            shaft: "p1_shaft".into(),
            shaft_hz: 25.0,
            ftf_hz: 10.0,
            bpfo_hz: 90.0,
            bpfi_hz: 135.0,
            bsf_hz: 60.0,
            channels: Vec::new(),
        }]
    }

    fn shafts() -> Vec<ShaftReport> {
        vec![
            ShaftReport {
                name: "p1_shaft".into(),
                speed_hz: 25.0,
            },
            ShaftReport {
                name: "w1_shaft".into(),
                speed_hz: 10.0,
            },
        ]
    }

    /// Peaks at `lines` (Hz) on a floor, 0.5 Hz bins up to `top` Hz.
    fn spectrum(lines: &[f64], top: f64) -> AmplitudeSpectrum {
        let res = 0.5;
        let amplitudes = (0..=(top / res) as usize)
            .map(|k| {
                let f = k as f64 * res;
                1e-4 + lines
                    .iter()
                    .map(|c| (-((f - c) / 1.5).powi(2)).exp())
                    .sum::<f64>()
            })
            .collect();
        AmplitudeSpectrum {
            amplitudes,
            resolution: res,
            window: Window::Hann,
            oversample: 1,
        }
    }

    fn traces() -> Traces {
        let tsa = |f: f64| -> Vec<f64> {
            (0..256)
                .map(|j| (std::f64::consts::TAU * f * j as f64 / 256.0).sin())
                .collect()
        };
        Traces {
            spectrum: spectrum(&[500.0], 2000.0),
            spectrum_of_samples: true,
            tsa_pinion: tsa(20.0),
            tsa_wheel: tsa(30.0),
            section: Vec::new(),
        }
    }

    fn assert_written(png: &Path, needles: &[&str]) {
        let bytes = std::fs::read(png).expect("read png");
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{png:?} is no PNG");
        let svg = std::fs::read_to_string(png.with_extension("svg")).expect("read svg");
        assert!(svg.contains("<svg"), "no <svg> tag");
        for n in needles {
            assert!(svg.contains(n), "SVG lacks {n:?}");
        }
    }

    #[test]
    fn spectrum_envelope_and_tsa_figures_are_written() {
        let dir = temp_dir("all");
        let (stages, bearings) = (stages(), bearings());
        let s = spectrum(&[500.0, 475.0, 525.0, 1000.0, 180.0], 4000.0);
        let png = spectrum_figure(&dir.0, &stages, &bearings, &s, "synthetic").unwrap();
        assert_eq!(png, dir.0.join("spectrum.png"));
        assert_written(
            &png,
            &[
                "mesh S1",
                "mesh S2",
                "p1 sidebands",
                "sun sidebands",
                "BPFI B1",
            ],
        );

        let e = EnvelopeSpectrum {
            band_hz: (2000.0, 4000.0),
            spectrum: spectrum(&[90.0, 180.0], 500.0),
        };
        let png = envelope_figure(&dir.0, &shafts(), &bearings, &e, "synthetic").unwrap();
        assert_written(&png, &["2000–4000 Hz", "p1_shaft 1×, 2×", "BPFO B1"]);

        let traces = vec![Some(traces()), None];
        let (st, g, tsa) = suspect_tsa(&stages, &traces, "w1").unwrap();
        assert_eq!((st.name.as_str(), g.name.as_str()), ("S1", "w1"));
        assert_eq!(tsa, traces[0].as_ref().unwrap().tsa_wheel.as_slice());
        let png = tsa_figure(&dir.0, st, g, tsa, "synthetic").unwrap();
        assert_written(&png, &["Shaft angle [°]", "suspect gear w1"]);
    }

    #[test]
    fn suspect_must_be_a_parallel_gear_with_traces() {
        let stages = stages();
        let traces = vec![Some(traces()), None];
        assert!(suspect_tsa(&stages, &traces, "p1").is_some());
        assert!(suspect_tsa(&stages, &traces, "sun").is_none());
        assert!(suspect_tsa(&stages, &traces, "nope").is_none());
        assert!(suspect_tsa(&stages, &[None, None], "p1").is_none());
    }

    #[test]
    fn empty_spectrum_is_no_data() {
        let dir = temp_dir("empty");
        let s = AmplitudeSpectrum {
            amplitudes: Vec::new(),
            resolution: 1.0,
            window: Window::Hann,
            oversample: 1,
        };
        let err = spectrum_figure(&dir.0, &stages(), &bearings(), &s, "t").unwrap_err();
        assert!(matches!(err, PlotError::NoData), "{err}");
        let zeros = AmplitudeSpectrum {
            amplitudes: vec![0.0; 100],
            ..s
        };
        let err = spectrum_figure(&dir.0, &stages(), &[], &zeros, "t").unwrap_err();
        assert!(matches!(err, PlotError::NoData), "{err}");
        assert!(!dir.0.join("spectrum.png").exists());
    }
}
