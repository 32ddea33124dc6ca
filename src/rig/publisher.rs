//! Publishing the simulated rig's frames over Zenoh at real rate (or N× or as fast as possible).
//! Each tick every asset produces one frame (in parallel); the frames are then put in asset order
//! and the loop sleeps until the next tick is due.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use rayon::prelude::*;
use zenoh::pubsub::Publisher;
use zenoh::{Session, Wait};

use super::RigAsset;
use crate::stream::keys;
use crate::stream::schemas::FrameEncoding;
use crate::stream::session::{frame_encoding, Qos, SessionError};

/// How fast the rig runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rate {
    /// `factor` × real time (1 = real time).
    Times(f64),
    /// As fast as the model and the network allow.
    Max,
}

impl std::str::FromStr for Rate {
    type Err = String;

    /// `1`, `10`, `0.5` or `max`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.eq_ignore_ascii_case("max") {
            return Ok(Rate::Max);
        }
        match s.trim_end_matches('x').parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => Ok(Rate::Times(v)),
            _ => Err(format!(
                "rate `{s}`: expected a factor > 0 (1 = real time) or `max`"
            )),
        }
    }
}

/// Frames published per asset.
pub type Published = BTreeMap<String, u64>;

/// What the rig does when the network cannot take a frame at once.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Congestion {
    /// Wait (Zenoh `Block`): one process simulating many DAQs sends a burst of frames every
    /// tick, which would overflow Zenoh's transmission queue and drop frames that separate DAQs
    /// would not; blocking spreads the burst. A rig that cannot keep up then falls behind time
    /// instead (visible in its wall time).
    #[default]
    Block,
    /// Drop (Zenoh's default for data, [`Qos::Frames`]): what a DAQ that must never stall does;
    /// the node counts every lost frame by sequence number.
    Drop,
}

/// How the rig puts its frames on the network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PublishOptions {
    /// What to do when the network cannot take a frame at once.
    pub congestion: Congestion,
    /// The frames' wire encoding (JSON by default; the Zenoh encoding names it).
    pub encoding: FrameEncoding,
}

/// Runs `assets` to their end (or until `stop`), publishing JSON on `<prefix>/<asset>/vibration`
/// with [`Congestion::Block`]; `progress(done, total)` is called after each tick.
pub fn publish_rig(
    session: &Session,
    prefix: &str,
    assets: &mut [RigAsset],
    rate: Rate,
    stop: &AtomicBool,
    progress: &dyn Fn(u64, u64),
) -> Result<Published, SessionError> {
    publish_rig_with(
        session,
        prefix,
        assets,
        rate,
        PublishOptions::default(),
        stop,
        progress,
    )
}

/// [`publish_rig`] with a chosen congestion behaviour and wire encoding.
pub fn publish_rig_with(
    session: &Session,
    prefix: &str,
    assets: &mut [RigAsset],
    rate: Rate,
    options: PublishOptions,
    stop: &AtomicBool,
    progress: &dyn Fn(u64, u64),
) -> Result<Published, SessionError> {
    let mut published: Published = assets.iter().map(|a| (a.asset().to_string(), 0)).collect();
    let total: u64 = assets.iter().map(RigAsset::total_frames).sum();
    let publishers = declare_publishers(session, prefix, assets, options)?;
    let encoding = options.encoding;
    wait_for_subscribers(&publishers, Duration::from_secs(10));
    let started = Instant::now();
    let mut done = 0;
    while !stop.load(Ordering::Relaxed) {
        let t_s = assets
            .iter()
            .map(RigAsset::next_time_s)
            .fold(f64::INFINITY, f64::min);
        let frames: Vec<Option<Vec<u8>>> = assets
            .par_iter_mut()
            .map(|a| match a.next_frame() {
                Ok(Some(f)) => match encoding.encode_frame(&f) {
                    Ok(payload) => Some(payload),
                    Err(e) => {
                        tracing::error!(asset = a.asset(), "rig: {e}");
                        None
                    }
                },
                Ok(None) => None,
                Err(e) => {
                    tracing::error!(asset = a.asset(), "rig: {e}");
                    None
                }
            })
            .collect();
        if frames.iter().all(Option::is_none) {
            break;
        }
        if let Rate::Times(factor) = rate {
            let due = Duration::from_secs_f64(t_s / factor);
            if let Some(wait) = due.checked_sub(started.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        for ((payload, publisher), asset) in frames.into_iter().zip(&publishers).zip(assets.iter())
        {
            if let Some(payload) = payload {
                publisher
                    .put(payload)
                    .wait()
                    .map_err(|e| SessionError::Io {
                        what: "put",
                        key: publisher.key_expr().to_string(),
                        message: e.to_string(),
                    })?;
                *published.entry(asset.asset().to_string()).or_default() += 1;
                done += 1;
            }
        }
        progress(done, total);
    }
    Ok(published)
}

fn declare_publishers(
    session: &Session,
    prefix: &str,
    assets: &[RigAsset],
    options: PublishOptions,
) -> Result<Vec<Publisher<'static>>, SessionError> {
    let control = match options.congestion {
        Congestion::Block => zenoh::qos::CongestionControl::Block,
        Congestion::Drop => Qos::Frames.congestion_control(),
    };
    assets
        .iter()
        .map(|a| {
            let key = keys::vibration(prefix, a.asset());
            session
                .declare_publisher(key.clone())
                .encoding(frame_encoding(options.encoding))
                .congestion_control(control)
                .priority(Qos::Frames.priority())
                .wait()
                .map_err(|e| SessionError::Io {
                    what: "publisher",
                    key,
                    message: e.to_string(),
                })
        })
        .collect()
}

/// Waits (up to `timeout`) until every publisher has a matching subscriber, so the first frames
/// are not published into the void while the sessions are still connecting.
pub fn wait_for_subscribers(publishers: &[Publisher<'_>], timeout: Duration) -> bool {
    let started = Instant::now();
    loop {
        let all = publishers.iter().all(|p| {
            p.matching_status()
                .wait()
                .map(|m| m.matching())
                .unwrap_or(false)
        });
        if all {
            return true;
        }
        if started.elapsed() >= timeout {
            tracing::warn!("no subscriber after {:?}; publishing anyway", timeout);
            return false;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}
