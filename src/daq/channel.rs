//! The measured quantities a DAQ channel can carry ([`Channel`]), named as `geartwin simulate`
//! names its time-series columns.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::error::SensorError;
use crate::model::ObservationSi;

/// One measured quantity, named as `geartwin simulate` names its time-series columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Channel {
    /// Wheel-housing acceleration ẍ1 (m/s²).
    AccWheelX,
    /// Wheel-housing acceleration ÿ1 (m/s²).
    AccWheelY,
    /// Wheel-housing acceleration z̈1 (axial, m/s²).
    AccWheelZ,
    /// Pinion-housing acceleration ẍ2 (radial, closest to the line of action; m/s²).
    AccPinionX,
    /// Pinion-housing acceleration ÿ2 (m/s²).
    AccPinionY,
    /// Pinion-housing acceleration z̈2 (axial, m/s²).
    AccPinionZ,
    /// Measured transmission error r_b1 θ1 − r_b2 θ2 (m), as encoders on both shafts give it.
    TransmissionError,
    /// Dynamic transmission error p along the line of action (m); not directly measurable.
    Dte,
}

impl Channel {
    /// Every channel, in the column order of `geartwin simulate`.
    pub const ALL: [Channel; 8] = [
        Channel::AccWheelX,
        Channel::AccWheelY,
        Channel::AccWheelZ,
        Channel::AccPinionX,
        Channel::AccPinionY,
        Channel::AccPinionZ,
        Channel::TransmissionError,
        Channel::Dte,
    ];

    /// The column name, e.g. `acc_pinion_x_mps2`.
    pub fn name(self) -> &'static str {
        match self {
            Channel::AccWheelX => "acc_wheel_x_mps2",
            Channel::AccWheelY => "acc_wheel_y_mps2",
            Channel::AccWheelZ => "acc_wheel_z_mps2",
            Channel::AccPinionX => "acc_pinion_x_mps2",
            Channel::AccPinionY => "acc_pinion_y_mps2",
            Channel::AccPinionZ => "acc_pinion_z_mps2",
            Channel::TransmissionError => "transmission_error_m",
            Channel::Dte => "dte_m",
        }
    }

    /// The unit of the samples: `m/s^2` or `m`.
    pub fn unit(self) -> &'static str {
        match self {
            Channel::TransmissionError | Channel::Dte => "m",
            _ => "m/s^2",
        }
    }

    /// The channel of a column name; [`SensorError::UnknownChannel`] lists the known names.
    pub fn from_name(name: &str) -> Result<Self, SensorError> {
        Channel::ALL
            .into_iter()
            .find(|c| c.name() == name)
            .ok_or_else(|| SensorError::UnknownChannel {
                name: name.to_string(),
                known: Channel::ALL.map(Channel::name).join(", "),
            })
    }

    /// The channel's value in one SI observation of the model.
    #[inline]
    pub fn value(self, obs: &ObservationSi) -> f64 {
        match self {
            Channel::AccWheelX => obs.acceleration_mps2[0],
            Channel::AccWheelY => obs.acceleration_mps2[1],
            Channel::AccWheelZ => obs.acceleration_mps2[2],
            Channel::AccPinionX => obs.acceleration_mps2[3],
            Channel::AccPinionY => obs.acceleration_mps2[4],
            Channel::AccPinionZ => obs.acceleration_mps2[5],
            Channel::TransmissionError => obs.transmission_error_m,
            Channel::Dte => obs.dte_m,
        }
    }
}

impl fmt::Display for Channel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Channel {
    type Err = SensorError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Channel::from_name(s)
    }
}
