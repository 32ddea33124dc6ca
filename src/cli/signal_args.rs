//! Signal options shared by `diagnose` and `baseline learn`: which column, sample rate, gear
//! teeth and speed source.

use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::Path;

use geartwin::diagnostics::input::{read_columns, ColumnSelector};
use geartwin::diagnostics::pipeline::{SignalInput, SpeedSource};
use geartwin::diagnostics::tach::pulse_train_rising_edges;

/// Signal options (defaults: the wind-turbine high-speed stage; for the SpectraQuest rig pass
/// `--fs 12800 --pinion-teeth 32 --wheel-teeth 80`).
#[derive(Debug, Clone, Args)]
pub struct SignalArgs {
    /// Column with the vibration signal [default: the first column].
    #[arg(long, value_name = "NAME")]
    pub column: Option<String>,
    /// Sample rate (Hz).
    #[arg(long, value_name = "HZ", default_value_t = 25_600.0)]
    pub fs: f64,
    /// Teeth of the pinion: the gear on the shaft whose speed --shaft-hz / --tach-column give.
    #[arg(long, value_name = "Z", default_value_t = 25)]
    pub pinion_teeth: usize,
    /// Teeth of the wheel meshing with the pinion.
    #[arg(long, value_name = "Z", default_value_t = 100)]
    pub wheel_teeth: usize,
    /// Known constant pinion shaft speed (Hz). Without it and without --tach-column the speed
    /// is estimated from the spectrum (mesh line, harmonics, ±shaft sidebands).
    #[arg(long, value_name = "F", conflicts_with = "tach_column")]
    pub shaft_hz: Option<f64>,
    /// Column with the pinion shaft's once-per-revolution tach as a pulse train (a voltage
    /// channel sampled like the signal, not a list of times): pulses are its rising edges
    /// through the mid-level (min + max)/2, with hysteresis, interpolated between samples.
    #[arg(long, value_name = "NAME")]
    pub tach_column: Option<String>,
}

/// A signal read from a file.
pub struct LoadedSignal {
    /// The vibration samples.
    pub samples: Vec<f64>,
    /// The column they came from.
    pub column: String,
    /// Tach pulse times (s, sample 0 at 0), if a tach column was given or the file carries them.
    pub tach: Option<Vec<f64>>,
    /// The sample rate the file states (MCAP frames), overriding --fs.
    pub fs_hz: Option<f64>,
    /// The pinion torque the file states (MCAP frames), N·m.
    pub load_nm: Option<f64>,
}

impl LoadedSignal {
    /// The sample rate: the file's, else --fs.
    pub fn fs(&self, args: &SignalArgs) -> f64 {
        self.fs_hz.unwrap_or(args.fs)
    }
}

impl SignalArgs {
    /// Checks the numeric options.
    pub fn check(&self) -> Result<()> {
        if !(self.fs.is_finite() && self.fs > 0.0) {
            bail!("--fs must be a positive sample rate, got {}", self.fs);
        }
        if self.pinion_teeth < 2 || self.wheel_teeth < 2 {
            bail!("--pinion-teeth and --wheel-teeth must be at least 2");
        }
        if let Some(f) = self.shaft_hz {
            if !(f.is_finite() && f > 0.0 && f < self.fs / 2.0) {
                bail!("--shaft-hz must be positive and below fs/2, got {f}");
            }
        }
        Ok(())
    }

    /// Reads the signal (and tach) columns of `path`: a CSV / gzip CSV, or an MCAP recording of
    /// `VibrationFrame`s (channel from --column, asset from `asset`, tach from the frames).
    pub fn load(&self, path: &Path) -> Result<LoadedSignal> {
        self.check()?;
        if geartwin::record::mcap_file::is_mcap(path) {
            return self.load_mcap(path, None);
        }
        let mut select = vec![ColumnSelector::from_option(self.column.as_deref())];
        if let Some(t) = &self.tach_column {
            select.push(ColumnSelector::Named(t.clone()));
        }
        let mut cols = read_columns(path, &select)?;
        let tach = match cols.get(1) {
            Some(t) => Some(
                pulse_train_rising_edges(&t.values, self.fs, 0.0)
                    .with_context(|| format!("{}: tach column `{}`", path.display(), t.name))?,
            ),
            None => None,
        };
        let first = cols.swap_remove(0);
        Ok(LoadedSignal {
            samples: first.values,
            column: first.name,
            tach,
            fs_hz: None,
            load_nm: None,
        })
    }

    /// Reads one asset's frames of an MCAP recording into a continuous signal.
    pub fn load_mcap(&self, path: &Path, asset: Option<&str>) -> Result<LoadedSignal> {
        let reading = geartwin::record::mcap_file::read_frames(path)?;
        for p in &reading.problems {
            eprintln!("warning: {}: {p}", path.display());
        }
        let a = geartwin::twin::assembly::assemble(&reading.frames, asset, self.column.as_deref())
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        for p in &a.problems {
            eprintln!("warning: {}: {p}", path.display());
        }
        let tach = (!a.pinion_tach_s.is_empty())
            .then(|| a.pinion_tach_s.iter().map(|t| t - a.t0_s).collect());
        Ok(LoadedSignal {
            samples: a.samples,
            column: a.channel,
            tach,
            fs_hz: Some(a.fs_hz),
            load_nm: a.load_nm,
        })
    }

    /// The pipeline input for (a prefix of) a loaded signal.
    pub fn input<'a>(&self, signal: &'a LoadedSignal, samples: &'a [f64]) -> SignalInput<'a> {
        let speed = match (&signal.tach, self.shaft_hz) {
            (Some(t), _) => SpeedSource::Tach(t.clone()),
            (None, Some(f)) => SpeedSource::ShaftHz(f),
            (None, None) => SpeedSource::Estimate,
        };
        SignalInput {
            samples,
            fs_hz: signal.fs(self),
            t0_s: 0.0,
            pinion_teeth: self.pinion_teeth,
            wheel_teeth: self.wheel_teeth,
            speed,
            load_nm: signal.load_nm,
        }
    }
}
