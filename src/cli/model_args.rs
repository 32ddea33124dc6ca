//! The model options every model command shares: preset, configuration file, overrides.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

use geartwin::model::{Config, Preset};

/// `--preset`, `--config`, `--set`.
#[derive(Debug, Clone, Args)]
pub struct ModelArgs {
    /// Starting configuration: `paper` (the article, light load 234 N·m) or `rated` (14.1 kN·m).
    #[arg(long, default_value = "paper", value_name = "NAME")]
    pub preset: String,
    /// A TOML file with any of the sections of gear-model.md; its keys override the preset.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Override one key, e.g. `--set defect.gear=pinion --set defect.severity=0.4` or
    /// `--set transmission_error.amplitudes_m=[8e-6,3e-6]`. The value is TOML; a bare word is a
    /// string. Repeatable; applied after the file.
    #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
    pub overrides: Vec<String>,
}

impl ModelArgs {
    /// The effective configuration.
    pub fn load(&self) -> Result<Config> {
        let preset = Preset::parse(&self.preset)?;
        Config::load(preset, self.config.as_deref(), &self.overrides)
            .context("the model configuration is not usable")
    }
}
