//! Several records from one ensemble run ([`acquire_ensemble`]): the models are integrated
//! together, four per [`Ensemble`] (one per SIMD lane), into per-lane buffers of the model grid,
//! and each lane goes through its own DAQ ([`SensorStream`]: resampler, noise, tach) reading its
//! buffer instead of stepping a model of its own.
//!
//! The grid samples of a lane are bit-identical to its model's scalar run
//! ([`crate::model::ensemble`]), and the DAQ after them is the same code, so each record equals
//! [`super::acquire`] of its own model and configuration exactly. The lanes' streams advance
//! block by block together, so the buffers hold only the grid samples between the slowest and the
//! fastest lane (plus, while the streams are set up, the skipped transient).

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, PoisonError};

use super::channel::Channel;
use super::config::SensorConfig;
use super::error::{invalid, SensorError};
use super::record::{SensorBlock, SensorRecord};
use super::resampler::{GridSource, CHUNK};
use super::stream::SensorStream;
use crate::model::Operation;
use crate::model::{Ensemble, GearModel};

/// Lanes per ensemble (one AVX register of f64, 2 × SSE2).
const LANES: usize = 4;

impl<S: GridSource + ?Sized> GridSource for Box<S> {
    fn start_at(&mut self, first: i64) {
        (**self).start_at(first);
    }

    fn fill(&mut self, first: i64, buf: &mut [Vec<f64>], n: usize) {
        (**self).fill(first, buf, n);
    }

    fn set_profile(&mut self, profile: Option<std::sync::Arc<super::warp::ProfileWarp>>) {
        (**self).set_profile(profile);
    }
}

/// The model grids of the lanes of one ensemble, produced on demand.
struct Grids {
    ensemble: Ensemble<LANES>,
    /// Channels of each lane (lanes without a model have none).
    channels: Vec<Vec<Channel>>,
    /// The channels at t = 0 per lane, held for negative grid indices (as `ModelSource`).
    hold: Vec<Vec<f64>>,
    /// `buffers[lane][channel][k]` is grid sample `start + k`.
    buffers: Vec<Vec<VecDeque<f64>>>,
    start: i64,
    /// Next grid index the ensemble produces (its step count).
    next: i64,
    /// Per lane, the first grid index it may still ask for.
    needed_from: Vec<i64>,
}

impl Grids {
    fn new(models: &[GearModel], channels: Vec<Vec<Channel>>) -> Result<Self, SensorError> {
        let ensemble =
            Ensemble::<LANES>::new(models).map_err(|e| invalid("models", e.to_string()))?;
        let hold = models
            .iter()
            .zip(&channels)
            .map(|(m, chs)| {
                let x = m.initial_state();
                let obs = m.to_si(&m.observe(&x, &m.clock_at_step(0)));
                chs.iter().map(|c| c.value(&obs)).collect()
            })
            .collect();
        Ok(Grids {
            buffers: channels
                .iter()
                .map(|chs| vec![VecDeque::new(); chs.len()])
                .collect(),
            needed_from: vec![0; models.len()],
            ensemble,
            channels,
            hold,
            start: 0,
            next: 0,
        })
    }

    /// Steps the ensemble until grid sample `end − 1` is buffered.
    fn produce_until(&mut self, end: i64) {
        while self.next < end {
            let obs = self.ensemble.step();
            // The lanes share every SI scale (their configurations differ only in the defect).
            let model = self.ensemble.model();
            for ((o, chs), bufs) in obs.iter().zip(&self.channels).zip(&mut self.buffers) {
                let si = model.to_si(o);
                for (c, b) in chs.iter().zip(bufs.iter_mut()) {
                    b.push_back(c.value(&si));
                }
            }
            self.next += 1;
        }
    }

    /// Drops the samples no lane will ask for again.
    fn trim(&mut self) {
        let keep_from = self.needed_from.iter().copied().min().unwrap_or(0).max(0);
        let drop = (keep_from - self.start).clamp(0, self.next - self.start);
        if drop > 0 {
            for bufs in &mut self.buffers {
                for b in bufs.iter_mut() {
                    b.drain(..drop as usize);
                }
            }
            self.start += drop;
        }
    }

    fn fill(&mut self, lane: usize, first: i64, buf: &mut [Vec<f64>], n: usize) {
        let end = first + n as i64;
        self.produce_until(end);
        for (i, idx) in (first..end).enumerate() {
            if idx < 0 {
                for (b, v) in buf.iter_mut().zip(&self.hold[lane]) {
                    b[i] = *v;
                }
            } else {
                let k = (idx - self.start) as usize;
                for (b, src) in buf.iter_mut().zip(&self.buffers[lane]) {
                    b[i] = src[k];
                }
            }
        }
        self.needed_from[lane] = end;
        self.trim();
    }
}

/// One lane's view of the shared grids, as the resampler's source.
struct LaneSource {
    grids: Arc<Mutex<Grids>>,
    lane: usize,
}

impl GridSource for LaneSource {
    fn start_at(&mut self, first: i64) {
        // Nothing to step: the grids are produced when some lane asks for them; the samples
        // before `first` are no longer needed by this lane.
        let mut g = self.grids.lock().unwrap_or_else(PoisonError::into_inner);
        g.needed_from[self.lane] = first;
        g.trim();
    }

    fn fill(&mut self, first: i64, buf: &mut [Vec<f64>], n: usize) {
        let mut g = self.grids.lock().unwrap_or_else(PoisonError::into_inner);
        g.fill(self.lane, first, buf, n);
    }
}

/// Records `duration_s` seconds of each model through its DAQ, as [`super::acquire`] does for
/// one: `records[i]` equals `acquire(&models[i], duration_s, &configs[i])` (bit for bit), but
/// the models are integrated four at a time in an [`Ensemble`]. The models must agree in
/// everything but the defect (else [`SensorError::InvalidSetting`] on `models`, with the lane
/// and what differs). `configs` has one configuration per model, or one for all.
pub fn acquire_ensemble(
    models: &[GearModel],
    duration_s: f64,
    configs: &[SensorConfig],
) -> Result<Vec<SensorRecord>, SensorError> {
    if !(duration_s.is_finite() && duration_s >= 0.0) {
        return Err(invalid(
            "duration_s",
            format!("must be finite and >= 0, got {duration_s}"),
        ));
    }
    if configs.len() != models.len() && configs.len() != 1 {
        return Err(invalid(
            "configs",
            format!(
                "one sensor configuration per model or one for all: {} models, {} configurations",
                models.len(),
                configs.len()
            ),
        ));
    }
    let config_of = |i: usize| configs.get(i).unwrap_or(&configs[0]);
    let mut records = Vec::with_capacity(models.len());
    for (group, lanes) in models.chunks(LANES).enumerate() {
        let first = group * LANES;
        let channels = (0..lanes.len())
            .map(|l| config_of(first + l).validate())
            .collect::<Result<Vec<_>, _>>()?;
        let grids = Arc::new(Mutex::new(Grids::new(lanes, channels)?));
        let mut streams = lanes
            .iter()
            .enumerate()
            .map(|(l, model)| {
                let grids = Arc::clone(&grids);
                SensorStream::with_source(
                    model,
                    config_of(first + l),
                    &Operation::default(),
                    move |_, _, _, _| Box::new(LaneSource { grids, lane: l }),
                )
            })
            .collect::<Result<Vec<_>, _>>()?;
        records.extend(acquire_lanes(&mut streams, duration_s)?);
    }
    Ok(records)
}

/// The records of streams that share one ensemble, taken block by block in turn (as
/// [`super::acquire`] takes one stream's) so that the lanes advance together.
fn acquire_lanes(
    streams: &mut [SensorStream],
    duration_s: f64,
) -> Result<Vec<SensorRecord>, SensorError> {
    let mut records: Vec<SensorRecord> = streams
        .iter()
        .map(|s| s.empty_record((duration_s * s.fs_hz()).round() as usize))
        .collect();
    let mut left: Vec<usize> = streams
        .iter()
        .map(|s| (duration_s * s.fs_hz()).round() as usize)
        .collect();
    let mut block = SensorBlock::default();
    while left.iter().any(|&n| n > 0) {
        for ((stream, record), left) in streams.iter_mut().zip(&mut records).zip(&mut left) {
            if *left == 0 {
                continue;
            }
            let n = (*left).min(16 * CHUNK);
            stream.next_block_into(n, &mut block)?;
            record.append(&block);
            *left -= n;
        }
    }
    Ok(records)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daq::acquire;
    use crate::model::Config;

    fn model(overrides: &[&str]) -> GearModel {
        let mut c = Config::paper();
        for o in overrides {
            c = c.with_override(o).expect("override");
        }
        GearModel::new(&c).expect("model")
    }

    #[test]
    fn each_record_equals_acquire_of_its_own_model() {
        // Five models: one full ensemble and one with a single active lane.
        let models = [
            model(&[]),
            model(&["defect.gear=wheel", "defect.severity=0.3"]),
            model(&["defect.gear=pinion", "defect.severity=0.5"]),
            model(&[
                "defect.gear=pinion",
                "defect.severity=0.8",
                "defect.tooth=4",
            ]),
            model(&["defect.gear=wheel", "defect.severity=0.6", "defect.tooth=9"]),
        ];
        let plain = SensorConfig::default();
        let noisy = SensorConfig {
            snr_db: Some(20.0),
            seed: 7,
            channels: vec!["acc_pinion_x_mps2".into(), "dte_m".into()],
            ..SensorConfig::default()
        };
        let short = SensorConfig {
            transient_mesh_periods: Some(10),
            fs_hz: 20_000.0,
            ..SensorConfig::default()
        };
        let configs = [plain.clone(), noisy, short, plain.clone(), plain];
        let duration = 0.05;
        let records = acquire_ensemble(&models, duration, &configs).expect("ensemble records");
        assert_eq!(records.len(), models.len());
        for (i, ((m, c), r)) in models.iter().zip(&configs).zip(&records).enumerate() {
            let expected = acquire(m, duration, c).expect("record");
            assert!(!expected.is_empty());
            assert_eq!(*r, expected, "record {i}");
        }
    }

    #[test]
    #[ignore = "timing, run by hand"]
    fn ensemble_timing() {
        use std::time::Instant;
        let models: Vec<GearModel> = [0.0, 0.3, 0.5, 0.8]
            .iter()
            .map(|s| model(&["defect.gear=pinion", &format!("defect.severity={s}")]))
            .collect();
        let config = [SensorConfig::default()];
        let t = Instant::now();
        for m in &models {
            acquire(m, 1.0, &config[0]).expect("record");
        }
        let scalar = t.elapsed().as_secs_f64();
        let t = Instant::now();
        acquire_ensemble(&models, 1.0, &config).expect("records");
        let ensemble = t.elapsed().as_secs_f64();
        eprintln!("4 records of 1 s: acquire {scalar:.3} s, acquire_ensemble {ensemble:.3} s");
    }

    #[test]
    fn mismatched_models_and_configs_are_refused() {
        let models = [model(&[]), model(&["load.pinion_torque_nm=6000"])];
        let err = acquire_ensemble(&models, 0.01, &[SensorConfig::default()])
            .expect_err("different torque");
        assert!(err.to_string().contains("lane 1"), "{err}");
        let err = acquire_ensemble(&models[..1], 0.01, &[]).expect_err("no configuration");
        assert!(err.to_string().contains("configs"), "{err}");
        assert!(acquire_ensemble(&models[..1], f64::NAN, &[SensorConfig::default()]).is_err());
    }
}
