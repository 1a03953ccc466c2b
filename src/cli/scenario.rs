//! `dfacs scenario`: print a scenario (as read, or edited), or check one.

use std::path::PathBuf;

use anyhow::Result;
use dfacs::scenario::{Override, Scenario};

/// Arguments of `dfacs scenario`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// What to do.
    #[command(subcommand)]
    pub action: Action,
}

/// `dfacs scenario` actions.
#[derive(clap::Subcommand, Debug)]
pub enum Action {
    /// Print a scenario's text as dfacs reads it (the embedded nominal
    /// scenario without FILE), edited by `--set`: `dfacs scenario show >
    /// mine.toml` starts a scenario of your own.
    Show {
        /// A scenario file (validated first).
        file: Option<PathBuf>,
        /// Set a key, as every run would see it: `KEY=VALUE` with a TOML
        /// value (`spacecraft.mass_kg=600`, `crosstalk.enabled=true`,
        /// `experiments.force_injection.freq_hz=[0.01,0.02,0.03]`); repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<Override>,
    },
    /// Load and validate a scenario file (and its `[montecarlo]` campaign,
    /// as `dfacs montecarlo` would); print its name and hash.
    Check {
        /// The scenario file.
        file: PathBuf,
        /// Set a key before checking, as `show --set`; repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<Override>,
    },
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    match &args.action {
        Action::Show { file, set } => {
            let scenario = match file {
                Some(path) => Scenario::load(path)?,
                None => Scenario::nominal(),
            }
            .with_overrides(&super::set_flags(set))?;
            print!("{}", scenario.text());
            let edits = if set.is_empty() {
                String::new()
            } else {
                format!(", {} key(s) set", set.len())
            };
            eprintln!(
                "scenario `{}` ({}), {}{edits}: {} lines",
                scenario.name(),
                scenario.hash(),
                file.as_ref()
                    .map_or("embedded".to_string(), |p| p.display().to_string()),
                scenario.text().lines().count()
            );
        }
        Action::Check { file, set } => {
            let scenario = Scenario::load(file)?.with_overrides(&super::set_flags(set))?;
            let plan = match scenario.montecarlo() {
                Some(_) => Some(dfacs::montecarlo::check(&scenario)?),
                None => None,
            };
            println!(
                "{}: scenario `{}` ({}) is valid",
                file.display(),
                scenario.name(),
                scenario.hash()
            );
            if let Some(plan) = plan {
                let params = if plan.params.is_empty() {
                    "none".to_string()
                } else {
                    plan.params.join(", ")
                };
                println!(
                    "  its campaign is valid: works {}, {} metrics, dispersed {params}",
                    plan.works.join(", "),
                    plan.metrics.len(),
                );
            }
        }
    }
    Ok(())
}
