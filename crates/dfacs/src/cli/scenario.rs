//! `dfacs scenario`: print or check a scenario file.

use std::path::PathBuf;

use anyhow::Result;
use dfacs::scenario::Scenario;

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
    /// scenario without FILE): `dfacs scenario show > mine.toml` starts a
    /// scenario of your own.
    Show {
        /// A scenario file (validated first).
        file: Option<PathBuf>,
    },
    /// Load and validate a scenario file; print its name and hash.
    Check {
        /// The scenario file.
        file: PathBuf,
    },
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    match &args.action {
        Action::Show { file } => {
            let scenario = match file {
                Some(path) => Scenario::load(path)?,
                None => Scenario::nominal(),
            };
            print!("{}", scenario.text());
            eprintln!(
                "scenario `{}` ({}), {}: {} lines",
                scenario.name(),
                scenario.hash(),
                file.as_ref()
                    .map_or("embedded".to_string(), |p| p.display().to_string()),
                scenario.text().lines().count()
            );
        }
        Action::Check { file } => {
            let scenario = Scenario::load(file)?;
            println!(
                "{}: scenario `{}` ({}) is valid",
                file.display(),
                scenario.name(),
                scenario.hash()
            );
        }
    }
    Ok(())
}
