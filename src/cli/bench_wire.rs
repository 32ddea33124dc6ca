//! `geartwin bench --wire` (and the `wire` part of `geartwin bench`): what a vibration frame
//! costs on the wire in JSON and in protobuf: bytes per frame and the median time to decode one,
//! for real rig frames (2560 samples at 25.6 kHz, 3-digit ADC resolution, as the load bench's
//! DAQs make them).

use anyhow::{Context, Result};
use std::time::Instant;

use geartwin::model::OperatingProfile;
use geartwin::stream::messages::VibrationFrame;
use geartwin::stream::schemas::FrameEncoding;

/// Frames of the rig measured (a 1.2-s stream: the pinion turns about 20 times).
const FRAMES: usize = 12;

/// The figures of one encoding.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct EncodingFigures {
    /// Median payload size (bytes).
    pub bytes_per_frame: f64,
    /// Median time to decode one payload into a `VibrationFrame` (µs).
    pub decode_us: f64,
    /// Median time to encode one frame (µs): what the DAQ pays.
    pub encode_us: f64,
    /// Bytes per frame in an MCAP recording (zstd chunks, as the recorder writes them): the
    /// growth of the file per frame, so schema and summary are not counted.
    pub mcap_bytes_per_frame: f64,
}

/// JSON against protobuf.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct WireFigures {
    /// Samples per frame.
    pub samples_per_frame: usize,
    /// JSON.
    pub json: EncodingFigures,
    /// Protobuf.
    pub protobuf: EncodingFigures,
    /// JSON bytes / protobuf bytes.
    pub bytes_ratio: f64,
    /// JSON decode time / protobuf decode time.
    pub decode_ratio: f64,
}

/// Measures both encodings on the same frames, each decode repeated `repeat` times per frame;
/// JSON and protobuf alternate frame by frame so that both see the same machine load.
pub fn measure(repeat: usize) -> Result<WireFigures> {
    let profile = OperatingProfile::constant(
        geartwin::model::Config::paper().operating.pinion_rpm,
        geartwin::model::Config::paper().load.pinion_torque_nm,
    );
    let mut rig = super::bench_twin::daq_rig(
        "wt01",
        1,
        (FRAMES as f64 * 0.1, profile),
        vec![],
        &[geartwin::daq::Channel::AccPinionX],
    )?;
    let mut frames = Vec::new();
    while let Some(f) = rig.next_frame()? {
        frames.push(f);
    }
    anyhow::ensure!(!frames.is_empty(), "the rig made no frame");
    let samples = frames[0].channels.first().map_or(0, |c| c.samples.len());
    let repeat = repeat.max(1);
    let mut acc = [Acc::default(), Acc::default()];
    for frame in &frames {
        for (i, encoding) in [FrameEncoding::Json, FrameEncoding::Protobuf]
            .into_iter()
            .enumerate()
        {
            measure_frame(frame, encoding, repeat, &mut acc[i])?;
        }
    }
    let [mut json, mut protobuf] = acc.map(|a| a.figures());
    json.mcap_bytes_per_frame = mcap_bytes_per_frame(&frames, FrameEncoding::Json)?;
    protobuf.mcap_bytes_per_frame = mcap_bytes_per_frame(&frames, FrameEncoding::Protobuf)?;
    Ok(WireFigures {
        samples_per_frame: samples,
        json,
        protobuf,
        bytes_ratio: json.bytes_per_frame / protobuf.bytes_per_frame,
        decode_ratio: json.decode_us / protobuf.decode_us,
    })
}

#[derive(Default)]
struct Acc {
    bytes: Vec<f64>,
    decode_s: Vec<f64>,
    encode_s: Vec<f64>,
}

impl Acc {
    fn figures(&self) -> EncodingFigures {
        let med = |v: &[f64]| geartwin::analysis::stats::median(v);
        EncodingFigures {
            bytes_per_frame: med(&self.bytes),
            decode_us: med(&self.decode_s) * 1e6,
            encode_us: med(&self.encode_s) * 1e6,
            mcap_bytes_per_frame: f64::NAN,
        }
    }
}

/// (size of a recording of every frame − size of one of the first frame) / (frames − 1).
fn mcap_bytes_per_frame(frames: &[VibrationFrame], encoding: FrameEncoding) -> Result<f64> {
    use geartwin::record::mcap_file::McapRecorder;
    let path = std::env::temp_dir().join(format!(
        "geartwin-bench-wire-{}-{encoding}.mcap",
        std::process::id()
    ));
    let size = |frames: &[VibrationFrame]| -> Result<u64> {
        let mut rec = McapRecorder::create(&path)?;
        for f in frames {
            rec.write_frame_encoded(f, encoding)?;
        }
        rec.finish()?;
        Ok(std::fs::metadata(&path)?.len())
    };
    let all = size(frames);
    let one = size(&frames[..1]);
    let _ = std::fs::remove_file(&path);
    let (all, one) = (all?, one?);
    Ok((all as f64 - one as f64) / (frames.len().max(2) - 1) as f64)
}

fn measure_frame(
    frame: &VibrationFrame,
    encoding: FrameEncoding,
    repeat: usize,
    acc: &mut Acc,
) -> Result<()> {
    let mut payload = Vec::new();
    for _ in 0..repeat {
        let t = Instant::now();
        payload = encoding.encode_frame(frame)?;
        acc.encode_s.push(t.elapsed().as_secs_f64());
    }
    acc.bytes.push(payload.len() as f64);
    for _ in 0..repeat {
        let t = Instant::now();
        let decoded = encoding
            .decode_frame(std::hint::black_box(&payload))
            .with_context(|| format!("decoding the {encoding} frame"))?;
        acc.decode_s.push(t.elapsed().as_secs_f64());
        // Checked outside the timing: both encodings carry the frame exactly.
        anyhow::ensure!(&decoded == frame, "the {encoding} frame did not round-trip");
    }
    Ok(())
}

/// Prints the figures.
pub fn print(w: &WireFigures) {
    println!(
        "  wire, one {}-sample rig frame (3-digit resolution), median:",
        w.samples_per_frame
    );
    for (name, e) in [("JSON", &w.json), ("protobuf", &w.protobuf)] {
        println!(
            "    {name:<9} {:>8.0} bytes ({:>6.0} in MCAP, zstd) · decode {:>7.1} µs · encode {:>7.1} µs",
            e.bytes_per_frame, e.mcap_bytes_per_frame, e.decode_us, e.encode_us
        );
    }
    println!(
        "    JSON / protobuf: {:.2} × the bytes, {:.1} × the decode time",
        w.bytes_ratio, w.decode_ratio
    );
}
