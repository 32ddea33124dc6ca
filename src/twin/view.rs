//! What people look at of a window ([`AssetView`]): the measured and the healthy twin's
//! amplitude spectra around the mesh harmonics, the lines to mark on them, and Poincaré
//! sections of both. Pure functions of the window's samples; the board and the Foxglove view
//! draw the result, nothing here is used for the diagnosis.

use crate::analysis::spectrum::AmplitudeSpectrum;
use crate::stream::messages::{
    AssetView, LineFamily, SectionPoints, SpectrumLine, ViewPoincare, ViewSpectrum, SCHEMA_VERSION,
};

/// The spectrum is drawn from 0 to this many mesh frequencies (the third harmonic and its
/// sidebands).
pub const VIEW_MESH_HARMONICS_SPAN: f64 = 3.5;
/// Mesh harmonics whose sideband families are marked.
pub const VIEW_HARMONICS: u32 = 3;
/// Sideband orders marked on each side of a harmonic.
pub const VIEW_SIDEBAND_ORDERS: i32 = 3;
/// At most this many spectrum points (peak-hold decimated): a screen's width, and about
/// 40 kB of JSON per array.
pub const VIEW_SPECTRUM_POINTS: usize = 1600;
/// At most this many points per Poincaré section.
pub const VIEW_SECTION_POINTS: usize = 1500;

/// What one window's view is made of.
#[derive(Debug, Clone, Copy)]
pub struct ViewInput<'a> {
    /// Asset id.
    pub asset: &'a str,
    /// The Diagnosis window index.
    pub window_index: u64,
    /// End of the window (stream time, ns).
    pub time_ns: u64,
    /// The channel drawn.
    pub channel: &'a str,
    /// The measured window.
    pub measured: &'a [f64],
    /// Its Hann amplitude spectrum (mean removed), where the diagnosis has it already.
    pub measured_spectrum: Option<&'a AmplitudeSpectrum>,
    /// The twin's prediction over as many samples, when it ran for the whole window.
    pub predicted: Option<&'a [f64]>,
    /// Sample rate (Hz).
    pub fs_hz: f64,
    /// The window's mean pinion speed (rpm).
    pub pinion_rpm: f64,
    /// Pinion teeth Z_pinion.
    pub pinion_teeth: usize,
    /// Wheel teeth Z_wheel.
    pub wheel_teeth: usize,
}

/// The view of one window: f_pinion = rpm/60, f_m = Z_pinion·f_pinion, f_wheel = f_m/Z_wheel.
/// `None` when the speed or the record cannot give a spectrum (no speed, fewer than 4 samples,
/// non-finite samples).
pub fn asset_view(input: &ViewInput<'_>) -> Option<AssetView> {
    let pinion_hz = input.pinion_rpm / 60.0;
    if !(pinion_hz.is_finite() && pinion_hz > 0.0) || input.pinion_teeth == 0 {
        return None;
    }
    let mesh_hz = pinion_hz * input.pinion_teeth as f64;
    let wheel_hz = mesh_hz / input.wheel_teeth.max(1) as f64;
    let f_max_hz = (VIEW_MESH_HARMONICS_SPAN * mesh_hz).min(0.5 * input.fs_hz);
    let predicted = input.predicted.filter(|p| p.len() == input.measured.len());
    let spectrum = match input.measured_spectrum {
        Some(m) => spectrum_view_of(m, predicted, input.fs_hz, f_max_hz),
        None => spectrum_view(input.measured, predicted, input.fs_hz, f_max_hz)?,
    };
    let quarter_mesh_s = 0.25 / mesh_hz;
    let mesh_section = |x: &[f64]| section(x, input.fs_hz, 1.0 / mesh_hz, quarter_mesh_s);
    let forcing_section = |x: &[f64]| section(x, input.fs_hz, 1.0 / wheel_hz, quarter_mesh_s);
    Some(AssetView {
        schema_version: SCHEMA_VERSION,
        asset: input.asset.to_string(),
        window_index: input.window_index,
        time_ns: input.time_ns,
        channel: input.channel.to_string(),
        mesh_frequency_hz: mesh_hz,
        pinion_shaft_hz: pinion_hz,
        wheel_shaft_hz: wheel_hz,
        spectrum,
        lines: spectrum_lines(mesh_hz, pinion_hz, wheel_hz, f_max_hz),
        poincare: ViewPoincare {
            mesh: mesh_section(input.measured),
            forcing: forcing_section(input.measured),
            healthy_mesh: predicted.map(mesh_section).unwrap_or_default(),
            healthy_forcing: predicted.map(forcing_section).unwrap_or_default(),
        },
        node: None,
        ownership_epoch: None,
    })
}

/// Hann amplitude spectra of the mean-removed `measured` and `predicted` (same length), from 0
/// to `f_max_hz`, peak-hold decimated to at most [`VIEW_SPECTRUM_POINTS`] points on one axis;
/// the residual is 20·log10((measured + n)/(predicted + n)) point by point, n the median of the
/// measured points: the measurement's noise floor, below which the noise-free twin predicts
/// nothing to compare (without it the residual between the lines would be the noise over the
/// model's round-off, 100 dB and more).
pub fn spectrum_view(
    measured: &[f64],
    predicted: Option<&[f64]>,
    fs_hz: f64,
    f_max_hz: f64,
) -> Option<ViewSpectrum> {
    let m = amplitude_spectrum(measured, fs_hz)?;
    Some(spectrum_view_of(&m, predicted, fs_hz, f_max_hz))
}

/// [`spectrum_view`] from the measured window's spectrum `m` (the diagnosis's).
pub fn spectrum_view_of(
    m: &AmplitudeSpectrum,
    predicted: Option<&[f64]>,
    fs_hz: f64,
    f_max_hz: f64,
) -> ViewSpectrum {
    let (frequency_hz, measured) = peak_hold(m, f_max_hz, VIEW_SPECTRUM_POINTS);
    let predicted = predicted
        .and_then(|p| amplitude_spectrum(p, fs_hz))
        .map(|p| peak_hold(&p, f_max_hz, VIEW_SPECTRUM_POINTS).1)
        .unwrap_or_default();
    let floor = noise_floor(&measured);
    let residual_db = predicted
        .iter()
        .zip(&measured)
        .map(|(p, m)| 20.0 * ((m + floor) / (p + floor)).log10())
        .collect();
    ViewSpectrum {
        frequency_hz,
        measured,
        predicted,
        residual_db,
    }
}

/// The median of `points`, at least the smallest positive normal number (so a noise-free record
/// still gives finite decibels).
fn noise_floor(points: &[f64]) -> f64 {
    let mut sorted = points.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted
        .get(sorted.len() / 2)
        .copied()
        .unwrap_or(0.0)
        .max(f64::MIN_POSITIVE)
}

fn amplitude_spectrum(x: &[f64], fs_hz: f64) -> Option<AmplitudeSpectrum> {
    let mean = x.iter().sum::<f64>() / x.len().max(1) as f64;
    let centred: Vec<f64> = x.iter().map(|v| v - mean).collect();
    AmplitudeSpectrum::from_time_signal(&centred, fs_hz, 1).ok()
}

/// The bins of `s` from 0 to `f_max_hz` in at most `points` consecutive groups of equal size,
/// each given as its largest amplitude at that bin's frequency.
fn peak_hold(s: &AmplitudeSpectrum, f_max_hz: f64, points: usize) -> (Vec<f64>, Vec<f64>) {
    let bins = ((f_max_hz / s.resolution).floor() as usize + 1).min(s.amplitudes.len());
    let group = bins.div_ceil(points.max(1)).max(1);
    s.amplitudes[..bins]
        .chunks(group)
        .enumerate()
        .map(|(g, chunk)| {
            let (k, a) = chunk
                .iter()
                .enumerate()
                .fold((0, f64::NEG_INFINITY), |best, (k, &a)| {
                    if a > best.1 {
                        (k, a)
                    } else {
                        best
                    }
                });
            ((g * group + k) as f64 * s.resolution, a)
        })
        .unzip()
}

/// The mesh harmonics h·f_m (h = 1…[`VIEW_HARMONICS`]) and their sidebands h·f_m ± k·f_shaft
/// (k = 1…[`VIEW_SIDEBAND_ORDERS`]) of the pinion and of the wheel, below `f_max_hz`.
pub fn spectrum_lines(
    mesh_hz: f64,
    pinion_hz: f64,
    wheel_hz: f64,
    f_max_hz: f64,
) -> Vec<SpectrumLine> {
    let mut lines = Vec::new();
    for harmonic in 1..=VIEW_HARMONICS {
        let centre = harmonic as f64 * mesh_hz;
        lines.push(SpectrumLine {
            family: LineFamily::Mesh,
            harmonic,
            order: 0,
            frequency_hz: centre,
        });
        for (family, shaft_hz) in [
            (LineFamily::Pinion, pinion_hz),
            (LineFamily::Wheel, wheel_hz),
        ] {
            for order in (-VIEW_SIDEBAND_ORDERS..=VIEW_SIDEBAND_ORDERS).filter(|&k| k != 0) {
                lines.push(SpectrumLine {
                    family,
                    harmonic,
                    order,
                    frequency_hz: centre + order as f64 * shaft_hz,
                });
            }
        }
    }
    lines.retain(|l| l.frequency_hz > 0.0 && l.frequency_hz <= f_max_hz);
    lines
}

/// The delay section (x(t_k), x(t_k + delay)) at t_k = k·period of the signal `x` sampled at
/// `fs_hz`, linearly interpolated, at most [`VIEW_SECTION_POINTS`] points.
pub fn section(x: &[f64], fs_hz: f64, period_s: f64, delay_s: f64) -> SectionPoints {
    let mut out = SectionPoints::default();
    if x.len() < 2 || !(period_s > 0.0 && fs_hz > 0.0) {
        return out;
    }
    let at = |t_s: f64| -> Option<f64> {
        let pos = t_s * fs_hz;
        let i = pos.floor() as usize;
        let frac = pos - i as f64;
        (i + 1 < x.len()).then(|| x[i] + frac * (x[i + 1] - x[i]))
    };
    for k in 0..VIEW_SECTION_POINTS {
        let t = k as f64 * period_s;
        let (Some(a), Some(b)) = (at(t), at(t + delay_s)) else {
            break;
        };
        out.x.push(a);
        out.y.push(b);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const FS: f64 = 10_240.0;

    fn tone(f_hz: f64, amplitude: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| amplitude * (2.0 * PI * f_hz * i as f64 / FS).sin())
            .collect()
    }

    #[test]
    fn a_bin_centred_tone_keeps_its_amplitude_and_frequency_through_the_peak_hold() {
        // 10 s at 10.24 kHz: 0.1 Hz bins; 400 Hz is a bin centre, so Hann gives the amplitude
        // exactly (`analysis::spectrum` is amplitude-correct).
        let x = tone(400.0, 2.5, 102_400);
        let s = spectrum_view(&x, None, FS, 1000.0).expect("spectrum");
        assert!(s.frequency_hz.len() <= VIEW_SPECTRUM_POINTS);
        let (k, a) = s
            .measured
            .iter()
            .enumerate()
            .fold((0, 0.0), |b, (k, &a)| if a > b.1 { (k, a) } else { b });
        assert!((a - 2.5).abs() < 1e-9, "amplitude {a}");
        assert!(
            (s.frequency_hz[k] - 400.0).abs() < 1e-9,
            "at {}",
            s.frequency_hz[k]
        );
        assert!(s.predicted.is_empty() && s.residual_db.is_empty());
    }

    #[test]
    fn the_residual_is_the_level_difference_in_decibels() {
        let measured = tone(400.0, 2.0, 102_400);
        let predicted = tone(400.0, 1.0, 102_400);
        let s = spectrum_view(&measured, Some(&predicted), FS, 1000.0).expect("spectrum");
        let k = s
            .frequency_hz
            .iter()
            .position(|&f| (f - 400.0).abs() < 1e-9)
            .expect("the tone's point");
        // Pure tones: the floor (the median point) is round-off, so the line's residual is the
        // 6.02 dB of a factor 2.
        assert!((s.residual_db[k] - 20.0 * 2f64.log10()).abs() < 1e-6);
        assert_eq!(s.predicted.len(), s.measured.len());
    }

    #[test]
    fn below_the_noise_floor_the_residual_is_near_zero() {
        // Measured: a tone in white noise; predicted: the tone alone, noise-free.
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let tone = tone(400.0, 1.0, 102_400);
        let noisy: Vec<f64> = tone
            .iter()
            .map(|v| v + 0.05 * rng.gen_range(-1.0..1.0))
            .collect();
        let s = spectrum_view(&noisy, Some(&tone), FS, 1000.0).expect("spectrum");
        let k = s
            .frequency_hz
            .iter()
            .position(|&f| (f - 400.0).abs() < 1e-9)
            .expect("the tone's point");
        assert!(
            s.residual_db[k].abs() < 0.5,
            "at the line {}",
            s.residual_db[k]
        );
        let mut r: Vec<f64> = s.residual_db.clone();
        r.sort_by(f64::total_cmp);
        // Between the lines the predicted spectrum is ~0: (m + n)/n with m ~ n, ~6 dB, never
        // the 100 dB of noise over round-off.
        assert!(
            r[r.len() / 2] > 3.0 && r[r.len() / 2] < 9.0,
            "median {}",
            r[r.len() / 2]
        );
        assert!(r.iter().all(|v| v.abs() < 30.0));
    }

    #[test]
    fn lines_are_the_harmonics_and_both_families_below_the_span() {
        let lines = spectrum_lines(500.0, 20.0, 8.0, 3.5 * 500.0);
        let mesh: Vec<f64> = lines
            .iter()
            .filter(|l| l.family == LineFamily::Mesh)
            .map(|l| l.frequency_hz)
            .collect();
        assert_eq!(mesh, vec![500.0, 1000.0, 1500.0]);
        // 3 harmonics × 2 families × 6 orders, all inside the span here.
        assert_eq!(lines.len(), 3 + 36);
        assert!(lines.iter().any(|l| l.family == LineFamily::Pinion
            && l.harmonic == 2
            && l.order == -3
            && (l.frequency_hz - 940.0).abs() < 1e-12));
        assert!(lines.iter().all(|l| l.frequency_hz <= 1750.0));
    }

    #[test]
    fn a_signal_periodic_in_the_section_period_gives_one_point() {
        // A pure mesh tone sampled once per mesh period is the same point every time.
        let x = tone(400.0, 1.0, 20_480);
        let p = section(&x, FS, 1.0 / 400.0, 0.25 / 400.0);
        // t_k = k/400 s with its quarter-period partner inside 2 s: k = 0 … 799.
        assert_eq!(p.x.len(), 800);
        // Linear interpolation between samples 1/25.6 of a period apart is off by at most
        // (Δφ)²/8 = (2π/25.6)²/8 = 0.0075 of the amplitude.
        let bound = (2.0 * PI / 25.6f64).powi(2) / 8.0;
        let worst_x = p.x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let worst_y = p.y.iter().fold(0.0f64, |m, v| m.max((v - 1.0).abs()));
        assert!(worst_x <= bound, "x = sin(2πk) = 0: off by {worst_x}");
        assert!(worst_y <= bound, "y = sin(π/2) = 1: off by {worst_y}");
    }

    #[test]
    fn the_view_follows_the_kinematics() {
        let x = tone(600.0, 1.0, 102_400);
        let v = asset_view(&ViewInput {
            asset: "wt-1",
            window_index: 3,
            time_ns: 10,
            channel: "acc_pinion_x_mps2",
            measured: &x,
            measured_spectrum: None,
            predicted: Some(&x[..10]),
            fs_hz: FS,
            pinion_rpm: 1200.0,
            pinion_teeth: 30,
            wheel_teeth: 75,
        })
        .expect("view");
        assert_eq!(v.mesh_frequency_hz, 600.0);
        assert_eq!(v.pinion_shaft_hz, 20.0);
        assert_eq!(v.wheel_shaft_hz, 8.0);
        // A prediction of another length is not compared.
        assert!(v.spectrum.predicted.is_empty() && v.poincare.healthy_mesh.x.is_empty());
        assert!(!v.poincare.forcing.x.is_empty());
        assert!(*v.spectrum.frequency_hz.last().expect("points") <= 2100.0);
    }

    /// The view drawn from the diagnosis's spectrum of the window is the view that computes
    /// it, bit for bit (both take the Hann spectrum of the mean-removed samples).
    #[test]
    fn the_view_from_the_diagnosis_spectrum_is_the_same() {
        use crate::diagnostics::pipeline::{
            diagnose_with_traces, PipelineConfig, SignalInput, SpeedSource,
        };
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(2);
        let x: Vec<f64> = tone(600.0, 1.0, 102_400)
            .iter()
            .zip(tone(620.0, 0.1, 102_400))
            .map(|(a, b)| a + b + 0.3 + 0.05 * (rng.gen::<f64>() - 0.5))
            .collect();
        let predicted = tone(600.0, 0.9, 102_400);
        let diagnosis_input = SignalInput {
            samples: &x,
            fs_hz: FS,
            t0_s: 0.0,
            pinion_teeth: 30,
            wheel_teeth: 75,
            speed: SpeedSource::ShaftHz(20.0),
            load_nm: None,
        };
        let (_, traces) =
            diagnose_with_traces(&diagnosis_input, &PipelineConfig::default()).expect("diagnosis");
        assert!(traces.spectrum_of_samples);
        let view = |measured_spectrum| {
            asset_view(&ViewInput {
                asset: "wt-1",
                window_index: 0,
                time_ns: 0,
                channel: "acc_pinion_x_mps2",
                measured: &x,
                measured_spectrum,
                predicted: Some(&predicted),
                fs_hz: FS,
                pinion_rpm: 1200.0,
                pinion_teeth: 30,
                wheel_teeth: 75,
            })
            .expect("view")
        };
        assert_eq!(view(Some(&traces.spectrum)), view(None));
    }
}
