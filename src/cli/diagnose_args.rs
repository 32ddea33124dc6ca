//! The arguments of `geartwin diagnose`, shared by the single-stage and the drivetrain paths.

use clap::Args;
use std::path::{Path, PathBuf};

use super::signal_args::SignalArgs;

/// Arguments of `geartwin diagnose`.
#[derive(Debug, Args)]
#[command(
    after_help = "INPUT is a CSV or gzip CSV with a header line, a MATLAB .mat, a WAV, an NI \
TDMS file or an MCAP recording (told apart by the first bytes; the sample rate comes from the \
file where it states one). Defaults are the wind-turbine high-speed stage (fs 25 600 Hz, pinion \
25 teeth, wheel 100 teeth). For the SpectraQuest data:\n  geartwin diagnose h30hz0.csv.gz --fs \
12800 --pinion-teeth 32 --wheel-teeth 80\n\nA whole drivetrain (every shaft, stage, gear and \
bearing; with a baseline, the suspect gear named as the file names it):\n  geartwin diagnose \
spur2_30hz_High_1.csv.gz --gearbox gearboxes/phm09-spur.toml --fs 66666.667 --column input_accel \
--column output_accel --tach-column tach --baseline spur.json\n\nWithout --shaft-hz or \
--tach-column the speed is estimated from the spectrum and the output says so (speed_estimated = \
true). Without --baseline the verdict is `unknown`."
)]
pub struct DiagnoseArgs {
    /// The record: CSV or gzip CSV with a header line, MATLAB .mat (v5/v7), WAV, NI TDMS, or
    /// an MCAP recording of VibrationFrames (the format is told from the first bytes).
    #[arg(value_name = "INPUT")]
    pub(crate) input: PathBuf,
    #[command(flatten)]
    pub(crate) signal: SignalArgs,
    /// Healthy baseline learned with `geartwin baseline learn` (gives HI and verdict; with
    /// --gearbox also the suspect gear).
    #[arg(long, value_name = "FILE")]
    pub baseline: Option<PathBuf>,
    /// Write the diagnosis as JSON to stdout (and nothing else to stdout).
    #[arg(long)]
    pub json: bool,
    /// Write figures (PNG and SVG): spectrum with sidebands, TSA of each shaft, Poincaré cloud;
    /// with --gearbox: spectrum with mesh, sideband and bearing marks, envelope spectrum, TSA of
    /// the suspect gear.
    #[arg(long, value_name = "DIR")]
    pub(crate) figures: Option<PathBuf>,
    /// Analyse only the first S seconds of the record [default: all of it]. The health
    /// indicator always uses windows of the baseline's own length inside that span.
    #[arg(long, value_name = "S")]
    pub window_s: Option<f64>,
    /// Use the model-based layer (digital twin): the signature bank of the measured operating
    /// point (speed from the tach or the spectrum; the model from --preset/--config/--set) gives
    /// the defect location and severity with a confidence band. With --gearbox the twin models
    /// the file's twin stage (its teeth set the model's); the other stages stay model-free.
    #[arg(long)]
    pub twin: bool,
    #[command(flatten)]
    pub model: super::model_args::ModelArgs,
    /// Pinion torque of the record (N·m), when known (MCAP frames may state it): a baseline
    /// learned with loads compares only within the same load bin.
    #[arg(long, value_name = "NM")]
    pub(crate) load_nm: Option<f64>,
    /// The model observable the signal measures (a `simulate` time-series column such as
    /// acc_pinion_x_mps2) [default: the column name when it is one, else acc_pinion_x_mps2].
    #[arg(long, value_name = "NAME")]
    pub observable: Option<String>,
    /// Signal-to-noise ratio assumed for the twin's simulated signatures (dB).
    #[arg(long, default_value_t = 20.0, value_name = "DB")]
    pub twin_snr_db: f64,
    /// Signature cache folder [default: $GEARTWIN_CACHE or ~/.cache/geartwin/signatures].
    #[arg(long, value_name = "DIR")]
    pub cache_dir: Option<PathBuf>,
}

/// "file [column]" for figure titles.
pub fn file_title(path: &Path, column: &str) -> String {
    let name = path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    format!("{name} [{column}]")
}
