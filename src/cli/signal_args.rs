//! Signal options shared by `diagnose` and `baseline learn`: which column, sample rate, gear
//! teeth and speed source.

use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::Path;

use geartwin::diagnostics::drivetrain::{DrivetrainInput, ReferenceSpeed};
use geartwin::diagnostics::tach::pulse_train_rising_edges;
use geartwin::drivetrain::Drivetrain;
use geartwin::input::{read_signal_file, ColumnSelector};
use geartwin::signal::Signals;

/// Signal options (defaults: the wind-turbine high-speed stage; for the SpectraQuest rig pass
/// `--fs 12800 --pinion-teeth 32 --wheel-teeth 80`).
#[derive(Debug, Clone, Args)]
pub struct SignalArgs {
    /// Column (CSV), variable (MATLAB) or channel (WAV, TDMS) with a vibration signal [default:
    /// the first]. Repeat it for several sensors of one machine in one diagnosis
    /// (`--column input_accel --column output_accel`).
    #[arg(long = "column", value_name = "NAME")]
    pub columns: Vec<String>,
    /// Drivetrain file (shafts, stages, bearings, tach; see `gearboxes/`): every stage and gear
    /// is diagnosed and the damaged gear named as the file names it. Without it
    /// --pinion-teeth/--wheel-teeth describe one stage.
    #[arg(long, value_name = "FILE.toml")]
    pub gearbox: Option<std::path::PathBuf>,
    /// Tach pulses per revolution of its shaft (overrides the drivetrain file's `[tach]`).
    #[arg(long, value_name = "N")]
    pub tach_ppr: Option<u32>,
    /// Sample rate (Hz) [default: the file's, where it states one (MAT, WAV, TDMS, MCAP), else
    /// 25 600]. Given and stated by the file, the two must agree.
    #[arg(long, value_name = "HZ")]
    pub fs: Option<f64>,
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
    /// Column with the tach as a pulse train (a voltage channel sampled like the signal, not a
    /// list of times): pulses are its rising edges through the mid-level (min + max)/2, with
    /// hysteresis, interpolated between samples. Once per revolution of the pinion shaft unless
    /// --tach-ppr or the drivetrain file's `[tach]` say otherwise.
    #[arg(long, value_name = "NAME")]
    pub tach_column: Option<String>,
}

/// A signal read from a file.
pub struct LoadedSignal {
    /// The vibration channels (--column, in order; the first column without it), at the
    /// file's sample rate, else --fs, else [`DEFAULT_FS_HZ`].
    pub signals: Signals,
    /// Tach pulse times (s, sample 0 at 0), if a tach column was given or the file carries them.
    pub tach: Option<Vec<f64>>,
    /// The pinion torque the file states (MCAP frames), N·m.
    pub load_nm: Option<f64>,
}

/// The sample rate without --fs and without a rate in the file (the wind-turbine DAQ's).
pub const DEFAULT_FS_HZ: f64 = 25_600.0;

impl LoadedSignal {
    /// The name of the first vibration channel.
    pub fn first_channel(&self) -> &str {
        self.signals.names().next().unwrap_or_default()
    }
}

/// The file's sample rate, else the given one, else [`DEFAULT_FS_HZ`]; the two disagreeing
/// (by more than 1 ppm) is an error naming both.
fn sample_rate(file: Option<f64>, given: Option<f64>) -> Result<f64> {
    match (file, given) {
        (Some(file), Some(given)) if (file - given).abs() > 1e-6 * file => bail!(
            "--fs {given} Hz disagrees with the sample rate the file states, {file} Hz; leave \
             --fs out to use the file's, or check the file"
        ),
        (Some(file), _) => Ok(file),
        (None, given) => Ok(given.unwrap_or(DEFAULT_FS_HZ)),
    }
}

impl SignalArgs {
    /// Checks the numeric options.
    pub fn check(&self) -> Result<()> {
        if let Some(fs) = self.fs.filter(|f| !(f.is_finite() && *f > 0.0)) {
            bail!("--fs must be a positive sample rate, got {fs}");
        }
        if self.pinion_teeth < 2 || self.wheel_teeth < 2 {
            bail!("--pinion-teeth and --wheel-teeth must be at least 2");
        }
        if let Some(f) = self.shaft_hz {
            let fs = self.fs.unwrap_or(DEFAULT_FS_HZ);
            if !(f.is_finite() && f > 0.0 && f < fs / 2.0) {
                bail!("--shaft-hz must be positive and below fs/2, got {f}");
            }
        }
        Ok(())
    }

    /// Reads the signal (and tach) columns of `path`: a CSV / gzip CSV, or an MCAP recording of
    /// `VibrationFrame`s (channel from --column, asset from `asset`, tach from the frames).
    pub fn load(&self, path: &Path) -> Result<LoadedSignal> {
        self.check()?;
        if geartwin::record::reader::is_mcap(path) {
            return self.load_mcap(path, None);
        }
        let mut select: Vec<ColumnSelector> = if self.columns.is_empty() {
            vec![ColumnSelector::First]
        } else {
            self.columns
                .iter()
                .cloned()
                .map(ColumnSelector::Named)
                .collect()
        };
        if let Some(t) = &self.tach_column {
            select.push(ColumnSelector::Named(t.clone()));
        }
        let file = read_signal_file(path, &select)?;
        let fs = sample_rate(file.fs_hz, self.fs).with_context(|| path.display().to_string())?;
        let mut signals = file.into_signals(fs);
        let tach = match self.tach_column {
            Some(_) => {
                let t = signals.channels.pop().context("tach column missing")?;
                Some(
                    pulse_train_rising_edges(&t.samples, fs, 0.0)
                        .with_context(|| format!("{}: tach column `{}`", path.display(), t.name))?,
                )
            }
            None => None,
        };
        Ok(LoadedSignal {
            signals,
            tach,
            load_nm: None,
        })
    }

    /// Reads one asset's frames of an MCAP recording into a continuous signal.
    pub fn load_mcap(&self, path: &Path, asset: Option<&str>) -> Result<LoadedSignal> {
        let reading = geartwin::record::reader::read_frames(path)?;
        for p in &reading.problems {
            eprintln!("warning: {}: {p}", path.display());
        }
        let a = geartwin::twin::assembly::assemble(&reading.frames, asset, &self.columns)
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        for p in &a.problems {
            eprintln!("warning: {}: {p}", path.display());
        }
        let tach = (!a.pinion_tach_s.is_empty())
            .then(|| a.pinion_tach_s.iter().map(|t| t - a.signals.t0_s).collect());
        let fs = sample_rate(Some(a.signals.fs_hz), self.fs)
            .with_context(|| path.display().to_string())?;
        Ok(LoadedSignal {
            signals: Signals {
                fs_hz: fs,
                t0_s: 0.0,
                ..a.signals
            },
            tach,
            load_nm: a.load_nm,
        })
    }

    /// The drivetrain: the file's, else the one-stage shorthand; --tach-ppr overrides the
    /// file's pulses per revolution (on the file's tach shaft, else the reference shaft).
    pub fn drivetrain(&self) -> Result<Drivetrain> {
        let dt = match &self.gearbox {
            Some(p) => Drivetrain::load(p)?,
            None => Drivetrain::try_one_stage(self.pinion_teeth, self.wheel_teeth)?,
        };
        let Some(ppr) = self.tach_ppr else {
            return Ok(dt);
        };
        let shaft = dt
            .tach()
            .map_or(dt.reference_shaft().to_string(), |t| t.shaft.clone());
        Ok(dt.with_tach(&shaft, ppr)?)
    }

    /// The drivetrain input of a loaded signal (all its channels).
    pub fn drivetrain_input<'a>(
        &self,
        signal: &'a LoadedSignal,
        dt: &Drivetrain,
    ) -> Result<DrivetrainInput<'a>> {
        let speed = match (&signal.tach, self.shaft_hz) {
            (Some(t), _) => ReferenceSpeed::Tach {
                pulses_s: t.clone(),
                pulses_per_rev: dt.tach().map_or(1, |t| t.pulses_per_rev as usize),
            },
            (None, Some(f)) => ReferenceSpeed::Given(f),
            (None, None) => ReferenceSpeed::Estimate,
        };
        Ok(DrivetrainInput {
            signals: signal.signals.view(),
            speed,
            load_nm: signal.load_nm,
        })
    }
}
