//! The healthy model's steady state as one forcing period, played back instead of integrated.
//!
//! At a fixed operating point the healthy gear pair settles into motion that repeats with the
//! least common period of its excitations (`gear-model.md`, "Sections": one wheel revolution,
//! Z_wheel mesh periods, with eccentricity), for every regime the node meets at its loads. Its
//! model grid is then periodic: grid sample i equals grid sample i + N_f, N_f the steps of one
//! forcing period. [`PeriodicGrid::steady_state`] integrates the transient once, checks that the
//! state returns to itself after one more forcing period, and keeps that period's samples of the
//! wanted channels. A [`SensorStream`](super::SensorStream) built on it
//! ([`SensorStream::following_periodic`](super::SensorStream::following_periodic)) reads grid
//! sample i as `values[i mod N_f]`, through the same anti-alias resampler and time warp as the
//! integrating stream, so its DAQ samples equal the integrated ones to round-off while no RK4 step
//! is taken. One grid (a few hundred kB) serves every asset at that operating point.
//!
//! The time warp still maps each DAQ sample to model time from the measured speed, so the
//! playback stays locked to the shaft angle the tach measures; only the dynamics are those of
//! the grid's own point, which is why a stream on a grid may follow the speed only within the
//! grid's operating point (the node's 1-rpm, 1-N·m quantum of operating points).

use std::sync::Arc;

use super::channel::Channel;
use super::resampler::GridSource;
use super::warp::ProfileWarp;
use crate::model::{GearModel, State};

/// Relative tolerance of the periodicity check: every state component must come back to within
/// this fraction of its range over the period (or of the largest range, for a component that
/// hardly moves). 10⁻⁹ is far above the round-off of one period (≈ 10⁻¹³) and far below
/// anything the twin's RMS and mesh-line comparison can see.
pub const PERIODIC_TOLERANCE: f64 = 1e-9;

/// Forcing periods integrated after the transient, at most, waiting for the state to repeat.
pub const MAX_SETTLING_PERIODS: u64 = 40;

/// One forcing period of the model grid in steady state, for the channels of a stream.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicGrid {
    /// The channels, in the order of `values`.
    pub channels: Vec<Channel>,
    /// Grid steps in one forcing period (N_f).
    pub steps: u64,
    /// `values[c][i]`: channel c at every grid index ≡ i (mod N_f) in steady state.
    pub values: Vec<Vec<f64>>,
    /// Forcing periods integrated before the state repeated (transient included).
    pub settled_after_periods: u64,
    /// The largest relative change of a state component over the kept period.
    pub mismatch: f64,
}

impl PeriodicGrid {
    /// Integrates `model` from its initial state through at least `transient_steps` steps,
    /// then period by period (at most [`MAX_SETTLING_PERIODS`]) until the state after one
    /// forcing period matches the state before it to [`PERIODIC_TOLERANCE`]; returns that
    /// period's samples of `channels`. `None` when the motion does not repeat with the forcing
    /// period (period-n, quasi-periodic or chaotic motion, or a slow transient): the caller
    /// integrates instead.
    pub fn steady_state(
        model: &GearModel,
        channels: &[Channel],
        transient_steps: u64,
    ) -> Option<Self> {
        let n_f = model.steps_per_forcing_period();
        // Start the kept period on a multiple of N_f, so that grid index i maps to i mod N_f.
        let periods_before = transient_steps.div_ceil(n_f).max(1);
        let mut x = model.initial_state();
        let mut clock = model.clock_at_step(0);
        for _ in 0..periods_before * n_f {
            model.step(&mut x, &mut clock);
        }
        let mut values = vec![vec![0.0; n_f as usize]; channels.len()];
        for extra in 0..MAX_SETTLING_PERIODS {
            let before = x;
            let mut lo = x;
            let mut hi = x;
            for i in 0..n_f as usize {
                let obs = model.step(&mut x, &mut clock);
                let si = model.to_si(&obs);
                for (v, c) in values.iter_mut().zip(channels) {
                    v[i] = c.value(&si);
                }
                for k in 0..x.len() {
                    lo[k] = lo[k].min(x[k]);
                    hi[k] = hi[k].max(x[k]);
                }
            }
            let mismatch = relative_mismatch(&before, &x, &lo, &hi);
            if mismatch <= PERIODIC_TOLERANCE {
                return Some(Self {
                    channels: channels.to_vec(),
                    steps: n_f,
                    values,
                    settled_after_periods: periods_before + extra + 1,
                    mismatch,
                });
            }
        }
        None
    }
}

/// max_k |b_k − a_k| / range_k, with each component's range over the period floored at 10⁻⁶ of
/// the largest one (a component that barely moves is judged against the motion as a whole).
fn relative_mismatch(a: &State, b: &State, lo: &State, hi: &State) -> f64 {
    let widest = (0..a.len()).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    let floor = (widest * 1e-6).max(f64::MIN_POSITIVE);
    (0..a.len())
        .map(|k| (b[k] - a[k]).abs() / (hi[k] - lo[k]).max(floor))
        .fold(0.0, f64::max)
}

/// A [`PeriodicGrid`] as the resampler's grid source.
pub(super) struct PeriodicSource {
    grid: Arc<PeriodicGrid>,
}

impl PeriodicSource {
    /// Plays `grid` back; its channels must be the stream's, in order (checked by the caller).
    pub(super) fn new(grid: Arc<PeriodicGrid>) -> Self {
        Self { grid }
    }
}

impl GridSource for PeriodicSource {
    fn start_at(&mut self, _first: i64) {}

    /// Grid samples `first .. first + n` as runs of the period copied whole (the samples are
    /// `values[c][i mod N_f]`, so a run ends only where the period wraps).
    fn fill(&mut self, first: i64, buf: &mut [Vec<f64>], n: usize) {
        let steps = self.grid.steps as usize;
        let start = first.rem_euclid(steps as i64) as usize;
        for (b, v) in buf.iter_mut().zip(&self.grid.values) {
            let (mut at, mut done) = (start, 0);
            while done < n {
                let run = (steps - at).min(n - done);
                b[done..done + run].copy_from_slice(&v[at..at + run]);
                done += run;
                at = 0;
            }
        }
    }

    /// The dynamics are the grid's: a profile only moves the time warp (the resampler's), not
    /// the played-back motion.
    fn set_profile(&mut self, _profile: Option<Arc<ProfileWarp>>) {}
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daq::{SensorConfig, SensorStream};
    use crate::model::{Config, OperatingSample};

    fn twin_sensor(transient_mesh_periods: Option<u32>) -> SensorConfig {
        SensorConfig {
            channels: vec![
                Channel::AccPinionX.name().to_string(),
                Channel::Dte.name().to_string(),
            ],
            anti_alias_taps_per_step: Some(30.0),
            anti_alias_nearest_phase: true,
            transient_mesh_periods,
            ..SensorConfig::default()
        }
    }

    /// The largest difference, relative to each channel's peak, between the DAQ samples of a
    /// stream integrated through `transient` mesh periods and one played back from the steady
    /// period, over 20 frames of 100 ms while both follow a speed wandering by `wander`
    /// (relative) about the configured one, as the tach's measured speed does.
    fn playback_difference(model: &GearModel, grid: &Arc<PeriodicGrid>, wander: f64) -> f64 {
        let sensor = twin_sensor(Some(TRANSIENT_MESH_PERIODS));
        let mut integrated =
            SensorStream::following(model.clone(), &sensor, 0.2).expect("integrated");
        let mut played =
            SensorStream::following_periodic(model.clone(), &sensor, 0.2, grid.clone())
                .expect("played");
        let (rpm0, torque) = (
            model.config.operating.pinion_rpm,
            model.config.load.pinion_torque_nm,
        );
        let (mut worst, mut scale) = (0.0_f64, [0.0_f64; 2]);
        for frame in 0..20 {
            let point = OperatingSample {
                pinion_rpm: rpm0 * (1.0 + wander * (frame as f64 * 0.7).sin()),
                pinion_torque_nm: torque,
            };
            let t = (frame as f64 + 0.5) * 0.1;
            integrated.follow(t, point).expect("follow");
            played.follow(t, point).expect("follow");
            let a = integrated.next_block(2560).expect("block");
            let b = played.next_block(2560).expect("block");
            let pairs = a.signals.channels.iter().zip(&b.signals.channels);
            for (peak, (xs, ys)) in scale.iter_mut().zip(pairs) {
                *peak = xs.samples.iter().fold(*peak, |m, x| m.max(x.abs()));
                for (x, y) in xs.samples.iter().zip(&ys.samples) {
                    worst = worst.max((x - y).abs() / peak.max(f64::MIN_POSITIVE));
                }
            }
            assert_eq!(a.pinion_tach_s, b.pinion_tach_s);
        }
        worst
    }

    /// A long transient, so that the integrated stream is as settled as the grid.
    const TRANSIENT_MESH_PERIODS: u32 = 3000;

    /// The paper's healthy gearbox repeats after one wheel revolution, and a stream played back
    /// from that period gives the integrated stream's DAQ samples to round-off at a constant
    /// speed. Where the measured speed wanders within the point's quantum the playback keeps
    /// the point's dynamics (the integrated model follows the speed): the difference is then
    /// of the order of the wander's effect on the response, not round-off.
    #[test]
    fn playback_equals_integration_in_the_periodic_case() {
        let model = GearModel::new(&Config::paper()).expect("model");
        let steps = u64::from(TRANSIENT_MESH_PERIODS) * model.steps_per_mesh();
        let grid = PeriodicGrid::steady_state(&model, &[Channel::AccPinionX, Channel::Dte], steps)
            .expect("periodic");
        assert_eq!(grid.steps, 100 * 512, "one wheel revolution");
        assert!(grid.mismatch <= PERIODIC_TOLERANCE, "{}", grid.mismatch);
        let grid = Arc::new(grid);
        let exact = playback_difference(&model, &grid, 0.0);
        let wandering = playback_difference(&model, &grid, 3e-6);
        println!("playback vs integration: {exact:e} at constant speed, {wandering:e} with 3 ppm");
        assert!(
            exact < 1e-10,
            "playback differs from integration by {exact:e}"
        );
        assert!(wandering < 1e-4, "{wandering:e}");
    }

    /// The model started at rest has not repeated after its first forcing period, so a grid
    /// is taken only once it has: one built with no transient at all comes out as the grid
    /// after a long transient.
    #[test]
    fn an_unsettled_state_is_not_taken_for_periodic() {
        let model = GearModel::new(&Config::paper()).expect("model");
        let x0 = model.initial_state();
        let mut x = x0;
        let mut clock = model.clock_at_step(0);
        let (mut lo, mut hi) = (x0, x0);
        for _ in 0..model.steps_per_forcing_period() {
            model.step(&mut x, &mut clock);
            for k in 0..x.len() {
                lo[k] = lo[k].min(x[k]);
                hi[k] = hi[k].max(x[k]);
            }
        }
        assert!(relative_mismatch(&x0, &x, &lo, &hi) > 1e-3);
        let settled = PeriodicGrid::steady_state(&model, &[Channel::Dte], 0).expect("settles");
        let long = u64::from(TRANSIENT_MESH_PERIODS) * model.steps_per_mesh();
        let reference = PeriodicGrid::steady_state(&model, &[Channel::Dte], long).expect("settles");
        assert!(settled.settled_after_periods > 1);
        let span = reference.values[0]
            .iter()
            .fold(0.0_f64, |m, v| m.max(v.abs()));
        for (a, b) in settled.values[0].iter().zip(&reference.values[0]) {
            assert!((a - b).abs() <= 1e-8 * span, "{a} vs {b}");
        }
    }
}
