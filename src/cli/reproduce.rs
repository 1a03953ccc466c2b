//! Flags of `dfacs reproduce`, mapped onto [`ReproduceConfig`]; prints
//! one line per claim.

use std::path::PathBuf;

use anyhow::Result;
use dfacs::reproduce::ReproduceConfig;

use super::{cancel_token, Bars};

/// Arguments of `dfacs reproduce`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output directory: one sub-directory per experiment, the reports at the top.
    #[arg(long, value_name = "DIR", default_value = "out/reproduce")]
    pub out: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Short runs (a tenth of the durations or less): a smoke test, not the paper's figures.
    #[arg(long)]
    pub quick: bool,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
    /// Scenario file (TOML, without a [montecarlo] section); the embedded
    /// nominal scenario when omitted. The report names it.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Write into a folder that holds another run's results (the files dfacs
    /// wrote there are removed first).
    #[arg(long)]
    pub overwrite: bool,
}

/// `dfacs reproduce`.
pub fn run(args: &Args) -> Result<()> {
    let config = ReproduceConfig {
        out: args.out.clone(),
        threads: args.threads,
        quick: args.quick,
        cancel: cancel_token(),
        scenario: dfacs::scenario::Scenario::load_or_nominal(args.scenario.as_deref())?,
        overwrite: args.overwrite,
    };
    let claims = dfacs::reproduce::run(&config, &Bars::new(args.quiet))?;
    for c in &claims {
        println!("{}", c.line());
    }
    println!("report: {}", args.out.join("report.html").display());
    Ok(())
}
