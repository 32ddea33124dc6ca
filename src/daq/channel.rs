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
    /// Wheel-housing radial acceleration at 45° between x and y, (ẍ1 + ÿ1)/√2 (m/s²): an
    /// accelerometer mounted obliquely on the bearing housing, as gearbox CMS often are.
    AccWheelXy45,
    /// Pinion-housing radial acceleration at 45° between x and y, (ẍ2 + ÿ2)/√2 (m/s²).
    AccPinionXy45,
}

impl Channel {
    /// Every channel: the time-series columns of `geartwin simulate` in their order, then the
    /// two oblique housing accelerometers.
    pub const ALL: [Channel; 10] = [
        Channel::AccWheelX,
        Channel::AccWheelY,
        Channel::AccWheelZ,
        Channel::AccPinionX,
        Channel::AccPinionY,
        Channel::AccPinionZ,
        Channel::TransmissionError,
        Channel::Dte,
        Channel::AccWheelXy45,
        Channel::AccPinionXy45,
    ];

    /// The eight accelerometers of a turbine's high-speed stage, pinion housing first (the
    /// default monitored channel leads): x, y, z and 45° on each bearing housing. `geartwin rig
    /// --channels N` sends the first N.
    pub const ACCELEROMETERS: [Channel; 8] = [
        Channel::AccPinionX,
        Channel::AccPinionY,
        Channel::AccPinionZ,
        Channel::AccPinionXy45,
        Channel::AccWheelX,
        Channel::AccWheelY,
        Channel::AccWheelZ,
        Channel::AccWheelXy45,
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
            Channel::AccWheelXy45 => "acc_wheel_xy45_mps2",
            Channel::AccPinionXy45 => "acc_pinion_xy45_mps2",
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

    /// A list of monitored channels as the command line gives it: a count N (the first N of
    /// [`Channel::ACCELEROMETERS`], 1 … 8), or comma-separated names.
    pub fn parse_list(text: &str) -> Result<Vec<Channel>, SensorError> {
        let text = text.trim();
        if let Ok(n) = text.parse::<usize>() {
            if (1..=Channel::ACCELEROMETERS.len()).contains(&n) {
                return Ok(Channel::ACCELEROMETERS[..n].to_vec());
            }
            return Err(SensorError::InvalidSetting {
                field: "channels",
                reason: format!(
                    "{n} accelerometers: 1 to {} (or channel names, comma-separated)",
                    Channel::ACCELEROMETERS.len()
                ),
            });
        }
        text.split(',')
            .map(|name| Channel::from_name(name.trim()))
            .collect()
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
            Channel::AccWheelXy45 => {
                (obs.acceleration_mps2[0] + obs.acceleration_mps2[1])
                    * std::f64::consts::FRAC_1_SQRT_2
            }
            Channel::AccPinionXy45 => {
                (obs.acceleration_mps2[3] + obs.acceleration_mps2[4])
                    * std::f64::consts::FRAC_1_SQRT_2
            }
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
