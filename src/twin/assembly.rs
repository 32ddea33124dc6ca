//! Frame assembly and validation (the manipulation layer of `architecture.md`): frames of one
//! asset → one continuous record, with every gap, repeat and inconsistency reported.

use crate::daq::{Channel, SensorRecord};
use crate::signal::Signals;
use crate::stream::messages::{
    ns_to_s, s_to_ns, FrameChannel, FrameOperatingPoint, OperatingPoint, ShaftTach, VibrationFrame,
    FRAME_VERSIONS,
};

/// Why frames could not be assembled into a record.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AssemblyError {
    /// The asset asked for has no frames; the assets that have some are listed.
    #[error("no frames of asset `{asset}`; assets: {}", .assets.join(", "))]
    UnknownAsset {
        /// The asset asked for.
        asset: String,
        /// The assets present, sorted.
        assets: Vec<String>,
    },
    /// No asset was asked for and there are no frames at all.
    #[error("the recording holds no vibration frames")]
    NoFrames,
    /// No asset was asked for and the frames are of several.
    #[error("several assets, choose one with --asset: {}", .assets.join(", "))]
    SeveralAssets {
        /// The assets present, sorted.
        assets: Vec<String>,
    },
    /// Every frame of the asset was rejected; each rejection is listed.
    #[error("no usable frame of asset `{asset}`: {}", .problems.join("; "))]
    NoUsableFrame {
        /// The asset.
        asset: String,
        /// Why each frame was rejected (frame sequence numbers named).
        problems: Vec<String>,
    },
}

/// Cuts a sensor record into frames of `frame_len` samples (the last may be shorter), of the
/// newest frame version (the pinion's and the wheel's tach as once-per-revolution trains).
pub fn frames_from_record(
    record: &SensorRecord,
    asset: &str,
    frame_len: usize,
    operating_point: Option<OperatingPoint>,
) -> Vec<VibrationFrame> {
    let frame_len = frame_len.max(1);
    let n = record.len();
    (0..n.div_ceil(frame_len))
        .map(|i| {
            let (a, b) = (i * frame_len, ((i + 1) * frame_len).min(n));
            let (t0, t1) = (record.time_s(a), record.time_s(b));
            let inside = |p: &[f64]| -> Vec<u64> {
                p.iter()
                    .filter(|t| **t >= t0 && **t < t1)
                    .map(|t| s_to_ns(*t))
                    .collect()
            };
            VibrationFrame {
                schema_version: FRAME_VERSIONS[FRAME_VERSIONS.len() - 1],
                asset: asset.to_string(),
                sequence: i as u64,
                start_time_ns: s_to_ns(t0),
                sample_rate_hz: record.signals.fs_hz,
                channels: record
                    .signals
                    .channels
                    .iter()
                    .map(|c| FrameChannel {
                        name: c.name.clone(),
                        unit: Channel::from_name(&c.name)
                            .map_or("", Channel::unit)
                            .to_string(),
                        samples: c.samples[a..b].to_vec(),
                    })
                    .collect(),
                tach: None,
                tachs: vec![
                    ShaftTach::once_per_rev("pinion", inside(&record.pinion_tach_s)),
                    ShaftTach::once_per_rev("wheel", inside(&record.wheel_tach_s)),
                ],
                operating_point: operating_point
                    .map(|op| FrameOperatingPoint::of_pinion(op.pinion_rpm, op.pinion_torque_nm)),
            }
        })
        .collect()
}

/// The channels of one asset assembled from its frames.
#[derive(Debug, Clone, Default)]
pub struct Assembled {
    /// The samples of the longest run of consecutive frames, every selected channel; sample 0
    /// at the run's first frame's start time (s).
    pub signals: Signals,
    /// Pinion tach pulses in that run (s).
    pub pinion_tach_s: Vec<f64>,
    /// Frames used.
    pub frames_used: usize,
    /// Pinion torque (N·m) stated by the run's first frame, if any.
    pub load_nm: Option<f64>,
    /// What was wrong and skipped (frame sequence numbers named).
    pub problems: Vec<String>,
}

/// Assembles `channels` (none: the first channel) of `asset`'s frames (or the only asset's) into
/// the longest run of consecutive, consistent frames. A frame is rejected (and named in
/// `problems`) for a repeated or backwards sequence number, a changed sample rate, a missing
/// channel, non-finite samples, or a start time that does not follow on; a skipped sequence
/// number ends a run and is reported as a gap.
pub fn assemble(
    frames: &[VibrationFrame],
    asset: Option<&str>,
    channels: &[String],
) -> Result<Assembled, AssemblyError> {
    let assets: std::collections::BTreeSet<&str> =
        frames.iter().map(|f| f.asset.as_str()).collect();
    let asset = match asset {
        Some(a) if assets.contains(a) => a,
        Some(a) => {
            return Err(AssemblyError::UnknownAsset {
                asset: a.to_string(),
                assets: names(&assets),
            })
        }
        None if assets.len() == 1 => assets.iter().next().copied().unwrap_or_default(),
        None if assets.is_empty() => return Err(AssemblyError::NoFrames),
        None => {
            return Err(AssemblyError::SeveralAssets {
                assets: names(&assets),
            })
        }
    };
    let mine: Vec<&VibrationFrame> = frames.iter().filter(|f| f.asset == asset).collect();
    let wanted: Vec<String> = match channels {
        [] => mine[0]
            .channels
            .iter()
            .take(1)
            .map(|c| c.name.clone())
            .collect(),
        some => some.to_vec(),
    };
    let mut runs: Vec<Assembled> = Vec::new();
    let mut current: Option<(Assembled, u64, u64)> = None; // (run, last sequence, next start ns)
    let mut problems = Vec::new();
    for f in mine {
        let chs = match selected_channels(f, &wanted) {
            Ok(chs) => chs,
            Err(why) => {
                problems.push(why);
                continue;
            }
        };
        let follows = current.as_ref().is_some_and(|(run, last, next_ns)| {
            f.sequence == last + 1
                && f.sample_rate_hz == run.signals.fs_hz
                && f.start_time_ns.abs_diff(*next_ns) <= 1_000
        });
        if let Some((run, last, _)) = &current {
            if f.sequence <= *last {
                problems.push(format!(
                    "frame {}: sequence repeated or backwards (after {last})",
                    f.sequence
                ));
                continue;
            }
            if !follows {
                problems.push(format!(
                    "frame {}: does not follow frame {last} (gap of {} frames, rate {} → {} Hz)",
                    f.sequence,
                    f.sequence - last - 1,
                    run.signals.fs_hz,
                    f.sample_rate_hz
                ));
            }
        }
        if !follows {
            if let Some((run, _, _)) = current.take() {
                runs.push(run);
            }
            current = Some((
                Assembled {
                    signals: wanted.iter().fold(
                        Signals::new(f.sample_rate_hz, ns_to_s(f.start_time_ns)),
                        |s, name| s.with_channel(name.clone(), Vec::new()),
                    ),
                    load_nm: f.stated_torque_nm(),
                    ..Assembled::default()
                },
                f.sequence,
                f.start_time_ns,
            ));
        }
        if let Some((run, last, next_ns)) = current.as_mut() {
            for (held, ch) in run.signals.channels.iter_mut().zip(&chs) {
                held.samples.extend_from_slice(&ch.samples);
            }
            run.pinion_tach_s.extend(
                f.once_per_rev_pulses_ns("pinion")
                    .iter()
                    .map(|t| ns_to_s(*t)),
            );
            run.frames_used += 1;
            *last = f.sequence;
            *next_ns = f.start_time_ns
                + (chs[0].samples.len() as f64 / f.sample_rate_hz * 1e9).round() as u64;
        }
    }
    runs.extend(current.map(|(run, _, _)| run));
    let mut best = runs
        .into_iter()
        .max_by_key(|r| r.signals.len())
        .ok_or_else(|| AssemblyError::NoUsableFrame {
            asset: asset.to_string(),
            problems: problems.clone(),
        })?;
    best.problems = problems;
    Ok(best)
}

/// The `wanted` channels of frame `f`, in order, each present, of one length and finite;
/// otherwise what is wrong, naming the frame.
fn selected_channels<'f>(
    f: &'f VibrationFrame,
    wanted: &[String],
) -> Result<Vec<&'f FrameChannel>, String> {
    let mut chs = Vec::with_capacity(wanted.len());
    for name in wanted {
        let Some(ch) = f.channels.iter().find(|c| &c.name == name) else {
            let names: Vec<&str> = f.channels.iter().map(|c| c.name.as_str()).collect();
            return Err(format!(
                "frame {}: no channel `{name}` (has {})",
                f.sequence,
                names.join(", ")
            ));
        };
        if let Some(k) = ch.samples.iter().position(|v| !v.is_finite()) {
            return Err(format!(
                "frame {}: channel `{name}` sample {k} is not finite",
                f.sequence
            ));
        }
        chs.push(ch);
    }
    let n = chs.first().map_or(0, |c| c.samples.len());
    if let Some(c) = chs.iter().find(|c| c.samples.len() != n) {
        return Err(format!(
            "frame {}: channel `{}` has {} samples, `{}` {n}",
            f.sequence,
            c.name,
            c.samples.len(),
            wanted[0]
        ));
    }
    Ok(chs)
}

fn names(set: &std::collections::BTreeSet<&str>) -> Vec<String> {
    set.iter().map(|s| s.to_string()).collect()
}
