//! The model options every model command shares: preset, configuration file, overrides; and
//! `--gearbox`, the drivetrain file whose twin stage gives the model's teeth.

use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;

use geartwin::drivetrain::Drivetrain;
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

/// `--gearbox FILE.toml`: the drivetrain file whose twin stage sets the model's pinion and wheel.
///
/// Flattened into the model commands (`acquire`, `twin`, `rig`, `signatures build|evaluate`);
/// not part of [`ModelArgs`] because `diagnose` flattens both `ModelArgs` and `SignalArgs`, and
/// the latter has its own `--gearbox`.
#[derive(Debug, Clone, Default, Args)]
pub struct GearboxArg {
    /// Drivetrain file (see gearboxes/): the model takes the pinion and wheel teeth of its twin
    /// stage (`twin_stage`, else the parallel stage whose pinion turns fastest). An explicit
    /// `--set pinion.teeth=…`/`wheel.teeth=…` or `--config` teeth that disagree are an error.
    #[arg(long, value_name = "FILE.toml")]
    pub gearbox: Option<PathBuf>,
}

impl GearboxArg {
    /// The effective configuration of `model` with the twin stage of `--gearbox` applied.
    pub fn load(&self, model: &ModelArgs) -> Result<Config> {
        self.apply(model, model.load()?)
    }

    /// Sets the teeth of `config` (loaded from `model`) to those of the gearbox's twin stage;
    /// without `--gearbox` returns `config` unchanged. Prints the twin stage to stderr.
    pub fn apply(&self, model: &ModelArgs, config: Config) -> Result<Config> {
        let Some(path) = &self.gearbox else {
            return Ok(config);
        };
        let file = path.display();
        let drivetrain = Drivetrain::load(path)
            .with_context(|| format!("--gearbox {file}: the drivetrain file is not usable"))?;
        let Some((stage, (pinion, wheel))) = drivetrain
            .twin_stage()
            .and_then(|s| s.pair().map(|pair| (s, pair)))
        else {
            bail!(
                "--gearbox {file}: the drivetrain has no parallel stage; the digital twin models \
                 one parallel gear pair (all its stages are planetary)"
            );
        };
        let file_layer = match &model.config {
            Some(cfg) => Some(config_file_table(cfg)?),
            None => None,
        };
        for (section, gear, effective) in [
            ("pinion", pinion, config.pinion.teeth),
            ("wheel", wheel, config.wheel.teeth),
        ] {
            let wanted = gear.teeth;
            if u64::from(effective) == wanted as u64 {
                continue;
            }
            let from_set = model
                .overrides
                .iter()
                .rev()
                .find(|a| sets_key(a, section, "teeth"));
            let in_file = file_layer
                .as_ref()
                .and_then(|t| t.get(section))
                .and_then(|s| s.get("teeth"))
                .is_some();
            let source = match (from_set, &model.config) {
                (Some(assignment), _) => format!("--set {}", assignment.trim()),
                (None, Some(cfg)) if in_file => {
                    format!("--config {} ({section}.teeth = {effective})", cfg.display())
                }
                _ => continue,
            };
            bail!(
                "{source} disagrees with --gearbox {file}: its twin stage `{}` has {section} `{}` \
                 with {wanted} teeth, not {effective}; drop one of them or make them agree",
                stage.name,
                gear.name
            );
        }
        let config = config
            .with_overrides(&[
                format!("pinion.teeth={}", pinion.teeth),
                format!("wheel.teeth={}", wheel.teeth),
            ])
            .with_context(|| {
                format!(
                    "--gearbox {file}: twin stage `{}` ({} / {} teeth) does not fit the model",
                    stage.name, pinion.teeth, wheel.teeth
                )
            })?;
        eprintln!(
            "twin stage `{}`: {} ({} teeth) → {} ({} teeth) from {file}",
            stage.name, pinion.name, pinion.teeth, wheel.name, wheel.teeth
        );
        Ok(config)
    }
}

/// Whether the `--set` assignment `section.key=value` names `section.key` (spaces allowed, as
/// the configuration reads it).
fn sets_key(assignment: &str, section: &str, key: &str) -> bool {
    assignment
        .split_once('=')
        .and_then(|(path, _)| path.split_once('.'))
        .is_some_and(|(s, k)| s.trim() == section && k.trim() == key)
}

/// The `--config` file as a TOML table (`Config::load` has already read and checked it).
fn config_file_table(path: &std::path::Path) -> Result<toml::Table> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read --config {}", path.display()))?;
    toml::from_str(&text).with_context(|| format!("--config {} is not TOML", path.display()))
}
