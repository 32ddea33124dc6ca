//! RIFF/WAVE files, read with the `hound` crate.
//!
//! * Channels are columns named `ch1`, `ch2`, … (1-based, as audio tools and DAQ front panels
//!   count them).
//! * Integer PCM samples are scaled to ±1.0 full scale: divided by 2^(bits − 1), so a 16-bit
//!   sample is `s / 32768` and a 24-bit one `s / 8388608`; 32-bit float samples are taken as
//!   they are (64-bit float WAV is not supported by `hound` and is refused).
//! * [`SignalFile::fs_hz`] is the header's sample rate.
//! * A data chunk that ends early (a truncated file) or mid-frame is an error, not a short read.

use super::{
    finish, pick, ColumnSelector, FileFormat, InputError, Offer, SignalChannel, SignalFile,
};
use hound::{SampleFormat, WavReader};
use std::fs::File;
use std::io::BufReader;
use std::path::Path;

/// The WAV reader over a buffered file.
type Wav = WavReader<BufReader<File>>;

/// Reads the selected channels of a WAV file (module docs).
pub(super) fn read(path: &Path, select: &[ColumnSelector]) -> Result<SignalFile, InputError> {
    let bad = |e: hound::Error| InputError::Format {
        path: path.to_path_buf(),
        format: FileFormat::Wav,
        reason: reason(e),
    };
    let file = File::open(path).map_err(|source| InputError::Io {
        path: path.to_path_buf(),
        what: "cannot open".into(),
        source,
    })?;
    let mut wav = WavReader::new(BufReader::new(file)).map_err(bad)?;
    let spec = wav.spec();
    let n = usize::from(spec.channels);
    let offers: Vec<Offer> = (1..=n)
        .map(|k| Offer {
            name: format!("ch{k}"),
            aliases: Vec::new(),
        })
        .collect();
    let picked = pick(path, FileFormat::Wav, &offers, &[], select)?;
    let channels = samples(&mut wav, n).map_err(bad)?;
    let columns = picked
        .into_iter()
        .map(|i| SignalChannel {
            name: offers[i].name.clone(),
            samples: channels[i].clone(),
        })
        .collect();
    finish(
        path,
        FileFormat::Wav,
        columns,
        Some(f64::from(spec.sample_rate)),
    )
}

/// A readable reason for a `hound` error (an early end of the data says "truncated").
fn reason(e: hound::Error) -> String {
    match e {
        // hound reports a short read as `Other` with this text, or as `UnexpectedEof`.
        hound::Error::IoError(io)
            if io.kind() == std::io::ErrorKind::UnexpectedEof
                || io.to_string().contains("read enough bytes") =>
        {
            format!("truncated: the data ends before the length its header states ({io})")
        }
        other => other.to_string(),
    }
}

/// All samples, de-interleaved into `n` channels and scaled (module docs).
fn samples(wav: &mut Wav, n: usize) -> Result<Vec<Vec<f64>>, hound::Error> {
    let spec = wav.spec();
    let flat: Vec<f64> = match spec.sample_format {
        SampleFormat::Float => wav
            .samples::<f32>()
            .map(|s| s.map(f64::from))
            .collect::<Result<_, _>>()?,
        SampleFormat::Int => {
            let full = 2f64.powi(i32::from(spec.bits_per_sample) - 1);
            wav.samples::<i32>()
                .map(|s| s.map(|v| f64::from(v) / full))
                .collect::<Result<_, _>>()?
        }
    };
    if n == 0 || flat.len() % n != 0 {
        return Err(hound::Error::FormatError(
            "truncated: the data ends in the middle of a frame",
        ));
    }
    Ok((0..n)
        .map(|c| flat.iter().skip(c).step_by(n).copied().collect())
        .collect())
}

#[cfg(test)]
mod tests {
    use super::super::read_signal_file;
    use super::super::test_util::{assert_quantised, fixture, named, sine, temp, truncated};
    use super::*;
    use hound::{WavSpec, WavWriter};

    #[test]
    fn reads_python_wave_i16_stereo() {
        let f =
            read_signal_file(&fixture("wav_i16_stereo.wav"), &named(&["ch1", "ch2"])).expect("wav");
        assert_eq!((f.format, f.fs_hz), (FileFormat::Wav, Some(8000.0)));
        assert_eq!(f.channels[0].samples.len(), 1000);
        for i in 0..1000 {
            let cos = (2.0 * std::f64::consts::PI * 120.0 * i as f64 / 8000.0).cos();
            assert_quantised(
                f.channels[0].samples[i] * 32768.0,
                16384.0 * sine(50.0, 8000.0, i),
                0,
            );
            assert_quantised(f.channels[1].samples[i] * 32768.0, -8192.0 * cos, 0);
        }
    }

    #[test]
    fn reads_scipy_f32_mono() {
        let f =
            read_signal_file(&fixture("wav_f32_mono.wav"), &[ColumnSelector::First]).expect("wav");
        assert_eq!(f.channels[0].name, "ch1");
        assert_eq!(f.fs_hz, Some(12800.0));
        for (i, v) in f.channels[0].samples.iter().enumerate() {
            assert_quantised(*v, sine(50.0, 12800.0, i), 10);
        }
    }

    fn hound_file(
        name: &str,
        spec: WavSpec,
        write: impl Fn(&mut WavWriter<std::io::BufWriter<File>>),
    ) -> std::path::PathBuf {
        let p = temp(name, b"");
        let mut w = WavWriter::create(&p, spec).expect("create");
        write(&mut w);
        w.finalize().expect("finalize");
        p
    }

    #[test]
    fn reads_hound_written_int_and_float_files() {
        let spec = |channels, bits, fmt| WavSpec {
            channels,
            sample_rate: 48_000,
            bits_per_sample: bits,
            sample_format: fmt,
        };
        let p = hound_file("h16.wav", spec(2, 16, SampleFormat::Int), |w| {
            for s in [i16::MIN, i16::MAX, 16384, -1] {
                w.write_sample(s).expect("write");
            }
        });
        let f = read_signal_file(&p, &named(&["ch2", "ch1"])).expect("16-bit");
        assert_eq!(
            f.channels[0].samples,
            vec![32767.0 / 32768.0, -1.0 / 32768.0]
        );
        assert_eq!(f.channels[1].samples, vec![-1.0, 0.5]);
        let p = hound_file("h24.wav", spec(1, 24, SampleFormat::Int), |w| {
            w.write_sample(-(1i32 << 23)).expect("write");
            w.write_sample(1i32 << 22).expect("write");
        });
        let f = read_signal_file(&p, &[ColumnSelector::First]).expect("24-bit");
        assert_eq!(f.channels[0].samples, vec![-1.0, 0.5]);
        let p = hound_file("hf.wav", spec(1, 32, SampleFormat::Float), |w| {
            w.write_sample(0.25f32).expect("write");
            w.write_sample(-1.5f32).expect("write");
        });
        let f = read_signal_file(&p, &[ColumnSelector::First]).expect("float");
        assert_eq!(
            (f.channels[0].samples.clone(), f.fs_hz),
            (vec![0.25, -1.5], Some(48_000.0))
        );
        let p = hound_file("hnan.wav", spec(1, 32, SampleFormat::Float), |w| {
            w.write_sample(0.0f32).expect("write");
            w.write_sample(f32::NAN).expect("write");
        });
        let e = read_signal_file(&p, &[ColumnSelector::First]).expect_err("nan");
        assert!(e.to_string().contains("channel `ch1`, index 1: NaN"), "{e}");
    }

    #[test]
    fn truncated_wav_and_missing_channel_are_errors() {
        for keep in [2001, 2000, 30, 12] {
            let p = truncated("wav_i16_stereo.wav", keep);
            let e = read_signal_file(&p, &[ColumnSelector::First]).expect_err("truncated");
            assert!(
                matches!(
                    e,
                    InputError::Format {
                        format: FileFormat::Wav,
                        ..
                    }
                ),
                "{keep}: {e}"
            );
        }
        let e = read_signal_file(
            &truncated("wav_i16_stereo.wav", 2000),
            &[ColumnSelector::First],
        )
        .expect_err("truncated");
        assert!(e.to_string().contains("truncated"), "{e}");
        let e =
            read_signal_file(&fixture("wav_i16_stereo.wav"), &named(&["ch0"])).expect_err("ch0");
        assert!(e.to_string().contains("no channel `ch0`"), "{e}");
        assert!(e.to_string().contains("available: ch1, ch2"), "{e}");
    }
}
