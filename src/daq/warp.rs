//! Speed fluctuation as a time warp of the constant-speed model output (see [`super`],
//! "Speed fluctuation"): physical time ↔ model time.

use std::f64::consts::PI;

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::model::OperatingProfile;

use super::error::invalid;
use super::error::SensorError;

/// A slow sinusoidal fluctuation of the shaft speed, n(t) = n̄ (1 + a sin(2π t / T_f)), applied
/// as a quasi-static time warp of the constant-speed model output (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpeedFluctuation {
    /// a: the relative amplitude of the speed fluctuation, 0 ≤ a < 0.5.
    pub amplitude_fraction: f64,
    /// T_f: its period (s), > 0.
    pub period_s: f64,
}

impl SpeedFluctuation {
    /// n(t) / n̄ = 1 + a sin(2π t / T_f).
    pub fn speed_factor(&self, t_s: f64) -> f64 {
        1.0 + self.amplitude_fraction * (2.0 * PI * t_s / self.period_s).sin()
    }

    /// The model (constant-speed) time reached at physical time t:
    /// u(t) = ∫₀ᵗ n/n̄ dt' = t + a T_f/(2π) (1 − cos(2π t / T_f)).
    pub fn model_time(&self, t_s: f64) -> f64 {
        let w = 2.0 * PI / self.period_s;
        t_s + self.amplitude_fraction / w * (1.0 - (w * t_s).cos())
    }

    /// The physical time at which model time u is reached, u⁻¹ (Newton's method; u' ≥ 1 − a > 0).
    pub fn physical_time(&self, u_s: f64) -> f64 {
        let mut t = u_s;
        for _ in 0..60 {
            let dt = (self.model_time(t) - u_s) / self.speed_factor(t);
            t -= dt;
            if dt.abs() <= 1e-15 * t.abs().max(1e-3) {
                break;
            }
        }
        t
    }

    pub(super) fn validate(&self) -> Result<(), SensorError> {
        let a = self.amplitude_fraction;
        if !(a.is_finite() && (0.0..0.5).contains(&a)) {
            return Err(invalid(
                "speed_fluctuation.amplitude_fraction",
                format!("must be in [0, 0.5), got {a}"),
            ));
        }
        let p = self.period_s;
        if !(p.is_finite() && p > 0.0) {
            return Err(invalid(
                "speed_fluctuation.period_s",
                format!("must be finite and > 0, got {p}"),
            ));
        }
        Ok(())
    }
}

/// Physical time ↔ model time: the identity at constant speed, the quasi-static
/// [`SpeedFluctuation`], or an operating profile ([`ProfileWarp`]) whose speed the model's
/// dynamics follow too.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum TimeWarp {
    /// Constant speed: model time is physical time.
    Identity,
    /// The sinusoidal fluctuation, kinematic only.
    Fluctuation(SpeedFluctuation),
    /// An operating profile (speed and torque over time).
    Profile(Arc<ProfileWarp>),
}

impl TimeWarp {
    /// The fluctuation's warp, or the identity.
    pub(super) fn fluctuation(f: Option<SpeedFluctuation>) -> Self {
        f.map_or(TimeWarp::Identity, TimeWarp::Fluctuation)
    }
    pub(super) fn model_time(&self, t_s: f64) -> f64 {
        match self {
            TimeWarp::Identity => t_s,
            TimeWarp::Fluctuation(f) => f.model_time(t_s),
            TimeWarp::Profile(p) => p.model_time(t_s),
        }
    }
    pub(super) fn physical_time(&self, u_s: f64) -> f64 {
        match self {
            TimeWarp::Identity => u_s,
            TimeWarp::Fluctuation(f) => f.physical_time(u_s),
            TimeWarp::Profile(p) => p.physical_time(u_s),
        }
    }
    /// The largest |n/n̄ − 1|.
    pub(super) fn amplitude(&self) -> f64 {
        match self {
            TimeWarp::Identity => 0.0,
            TimeWarp::Fluctuation(f) => f.amplitude_fraction,
            TimeWarp::Profile(p) => p.amplitude_bound(),
        }
    }
}

/// One piece of a [`ProfileWarp`]: from physical time `t_s` on the speed ratio is
/// r(t) = 1 + dev + slope (t − t_s), the torque T(t) = torque + torque_slope (t − t_s), and
/// model time is u = t + δ(t) with δ(t) = δ_s + dev (t − t_s) + slope (t − t_s)² / 2.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Piece {
    t_s: f64,
    u_s: f64,
    delta_s: f64,
    dev: f64,
    slope: f64,
    torque_nm: f64,
    torque_slope: f64,
}

impl Piece {
    /// δ at `dt` after the piece's start. Kept as the deviation from the identity so that a
    /// constant profile at the model's own speed gives u = t exactly (δ ≡ 0).
    fn delta(&self, dt: f64) -> f64 {
        self.delta_s + self.dev * dt + 0.5 * self.slope * dt * dt
    }

    /// The piece that starts at `t` after this one and runs at `dev`, `slope`, `torque_nm` and
    /// `torque_slope` from there.
    fn followed_at(&self, t: f64, dev: f64, slope: f64, torque_nm: f64, torque_slope: f64) -> Self {
        let delta_s = self.delta(t - self.t_s);
        Piece {
            t_s: t,
            u_s: t + delta_s,
            delta_s,
            dev,
            slope,
            torque_nm,
            torque_slope,
        }
    }
}

/// The time warp of an [`OperatingProfile`] on a model configured at `nominal_rpm`: model time
/// is the pinion angle over the configured speed, u(t) = ∫₀ᵗ n(t')/n̄ dt', exact for the
/// piecewise-linear profile (piecewise quadratic), and inverted in closed form. The profile's
/// time 0 is physical time `origin_s` (the end of the skipped transient); before it the speed
/// is the profile's first. The torque is linear between rows as the speed.
///
/// A live warp grows: [`ProfileWarp::extend`] appends the operating point measured next
/// without changing the warp before a given horizon (what the model has already run through).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ProfileWarp {
    nominal_rpm: f64,
    origin_s: f64,
    pieces: Vec<Piece>,
    amplitude: f64,
    /// The largest |n/n̄ − 1| the warp may reach (what the resampler is set up for).
    amplitude_bound: f64,
}

/// Why a stream refused to follow a point ([`SensorStream::follow`](crate::daq::SensorStream::follow)).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FollowError {
    /// The stream was not made to follow an operating point.
    #[error("the stream has no operating profile to follow")]
    NoProfile,
    /// The speed is further from the model's configured speed than the warp was set up for.
    #[error("{pinion_rpm} rpm is more than ±{:.0} % from the model's {nominal_rpm} rpm", 100.0 * bound)]
    OutOfRange {
        /// The speed asked for.
        pinion_rpm: f64,
        /// The model's configured speed.
        nominal_rpm: f64,
        /// The relative bound.
        bound: f64,
    },
    /// A speed not finite and > 0 or a torque not finite and ≥ 0.
    #[error("not an operating point: {pinion_rpm} rpm, {pinion_torque_nm} N·m")]
    Invalid {
        /// The speed asked for.
        pinion_rpm: f64,
        /// The torque asked for.
        pinion_torque_nm: f64,
    },
}

impl ProfileWarp {
    /// The warp whose profile time 0 is reached at model time `origin_u_s` (the transient runs
    /// at the profile's first speed before it).
    pub(crate) fn new(profile: OperatingProfile, nominal_rpm: f64, origin_u_s: f64) -> Self {
        let rows = profile.rows();
        let r_first = speed_ratio(rows[0].pinion_rpm, nominal_rpm);
        let origin_s = origin_u_s / r_first;
        let mut pieces = vec![Piece {
            t_s: 0.0,
            u_s: 0.0,
            delta_s: 0.0,
            dev: r_first - 1.0,
            slope: 0.0,
            torque_nm: rows[0].pinion_torque_nm,
            torque_slope: 0.0,
        }];
        for (k, row) in rows.iter().enumerate() {
            let t = origin_s + row.t_s;
            let dev = speed_ratio(row.pinion_rpm, nominal_rpm) - 1.0;
            let (slope, torque_slope) = match rows.get(k + 1) {
                Some(next) if next.t_s > row.t_s => {
                    let dt = next.t_s - row.t_s;
                    (
                        (speed_ratio(next.pinion_rpm, nominal_rpm) - 1.0 - dev) / dt,
                        (next.pinion_torque_nm - row.pinion_torque_nm) / dt,
                    )
                }
                _ => (0.0, 0.0),
            };
            let last = *pieces.last().expect("one piece");
            pieces.push(last.followed_at(t, dev, slope, row.pinion_torque_nm, torque_slope));
        }
        let amplitude = pieces.iter().map(|p| p.dev.abs()).fold(0.0, f64::max);
        ProfileWarp {
            nominal_rpm,
            origin_s,
            pieces,
            amplitude,
            amplitude_bound: amplitude,
        }
    }

    /// Lets the warp reach |n/n̄ − 1| = `bound` (at least its profile's amplitude) when it is
    /// extended: the resampler sets its filter for it.
    pub(crate) fn with_amplitude_bound(mut self, bound: f64) -> Self {
        self.amplitude_bound = bound.max(self.amplitude);
        self
    }

    /// Appends the operating point (`pinion_rpm`, `pinion_torque_nm`) at profile time `t_s`,
    /// leaving the warp unchanged before physical time `horizon_s`: the last point is held to
    /// the horizon (or the last row, whichever is later) and the speed and torque move linearly
    /// from there to the new point, or step there if `t_s` is not later. Pieces that end more
    /// than `keep_s` before the horizon are forgotten, so that a warp that follows a stream for
    /// hours stays small.
    pub(crate) fn extend(
        &mut self,
        t_s: f64,
        pinion_rpm: f64,
        pinion_torque_nm: f64,
        horizon_s: f64,
        keep_s: f64,
    ) -> Result<(), FollowError> {
        let valid = pinion_rpm.is_finite()
            && pinion_rpm > 0.0
            && pinion_torque_nm.is_finite()
            && pinion_torque_nm >= 0.0;
        if !valid {
            return Err(FollowError::Invalid {
                pinion_rpm,
                pinion_torque_nm,
            });
        }
        let dev = speed_ratio(pinion_rpm, self.nominal_rpm) - 1.0;
        if dev.abs() > self.amplitude_bound {
            return Err(FollowError::OutOfRange {
                pinion_rpm,
                nominal_rpm: self.nominal_rpm,
                bound: self.amplitude_bound,
            });
        }
        let last = *self.pieces.last().expect("one piece");
        let hold = horizon_s.max(last.t_s);
        let t = self.origin_s + t_s;
        if t > hold {
            let dt = t - hold;
            let from_torque = last.torque_nm + last.torque_slope * (hold - last.t_s);
            let ramp = last.followed_at(
                hold,
                last.dev + last.slope * (hold - last.t_s),
                (dev - last.dev - last.slope * (hold - last.t_s)) / dt,
                from_torque,
                (pinion_torque_nm - from_torque) / dt,
            );
            self.pieces.push(ramp);
            self.pieces
                .push(ramp.followed_at(t, dev, 0.0, pinion_torque_nm, 0.0));
        } else {
            self.pieces
                .push(last.followed_at(hold, dev, 0.0, pinion_torque_nm, 0.0));
        }
        self.amplitude = self.amplitude.max(dev.abs());
        let forget = self
            .pieces
            .partition_point(|p| p.t_s < horizon_s - keep_s)
            .saturating_sub(1);
        self.pieces.drain(..forget);
        Ok(())
    }

    /// The pieces held (what [`ProfileWarp::extend`] keeps bounded).
    #[cfg(test)]
    pub(crate) fn piece_count(&self) -> usize {
        self.pieces.len()
    }

    fn piece_at_time(&self, t_s: f64) -> &Piece {
        let k = self.pieces.partition_point(|p| p.t_s <= t_s);
        &self.pieces[k.saturating_sub(1)]
    }

    pub(crate) fn model_time(&self, t_s: f64) -> f64 {
        let p = self.piece_at_time(t_s);
        t_s + p.delta(t_s - p.t_s)
    }

    pub(crate) fn physical_time(&self, u_s: f64) -> f64 {
        let k = self.pieces.partition_point(|p| p.u_s <= u_s);
        let p = &self.pieces[k.saturating_sub(1)];
        let w = u_s - p.u_s;
        let r0 = 1.0 + p.dev;
        // r0 Δ + slope Δ²/2 = u − u_s, the root that is continuous at slope → 0.
        let disc = (r0 * r0 + 2.0 * p.slope * w).max(0.0);
        let dt = 2.0 * w / (r0 + disc.sqrt());
        u_s - p.delta(dt)
    }

    /// The speed ratio n/n̄ and the torque (N·m) when model time `u_s` is reached: what
    /// [`ProfileWarp::operating_at`] gives at [`ProfileWarp::physical_time`]`(u_s)`, found from
    /// the piece at `*hint` on (the model steps forward, so the search is a step or two) and
    /// without the inverse where the piece holds its point.
    pub(crate) fn operating_at_model_time(&self, u_s: f64, hint: &mut usize) -> (f64, f64) {
        let pieces = &self.pieces;
        if *hint >= pieces.len() || pieces[*hint].u_s > u_s {
            *hint = pieces.partition_point(|p| p.u_s <= u_s).saturating_sub(1);
        }
        while *hint + 1 < pieces.len() && pieces[*hint + 1].u_s <= u_s {
            *hint += 1;
        }
        let p = &pieces[*hint];
        if p.slope == 0.0 && p.torque_slope == 0.0 {
            return (1.0 + p.dev, p.torque_nm);
        }
        let w = u_s - p.u_s;
        let r0 = 1.0 + p.dev;
        let disc = (r0 * r0 + 2.0 * p.slope * w).max(0.0);
        let dt = 2.0 * w / (r0 + disc.sqrt());
        (
            1.0 + p.dev + p.slope * dt,
            p.torque_nm + p.torque_slope * dt,
        )
    }

    /// The speed ratio n/n̄ and the torque (N·m) at physical time `t_s`.
    #[cfg(test)]
    pub(crate) fn operating_at(&self, t_s: f64) -> (f64, f64) {
        let p = self.piece_at_time(t_s);
        let dt = t_s - p.t_s;
        (
            1.0 + p.dev + p.slope * dt,
            p.torque_nm + p.torque_slope * dt,
        )
    }

    /// The largest |n/n̄ − 1| the warp reaches, or may reach once extended.
    pub(crate) fn amplitude_bound(&self) -> f64 {
        self.amplitude_bound
    }
}

/// n/n̄, exactly 1 at the configured speed.
fn speed_ratio(rpm: f64, nominal_rpm: f64) -> f64 {
    if rpm == nominal_rpm {
        1.0
    } else {
        rpm / nominal_rpm
    }
}
