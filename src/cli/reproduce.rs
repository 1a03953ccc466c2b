//! Flags of `dfacs reproduce`, mapped onto [`ReproduceConfig`]; prints
//! one line per claim.

use std::path::PathBuf;

use anyhow::Result;
use dfacs::reproduce::{Logs, ReproduceConfig};

use super::{cancel_token, Bars};

/// Arguments of `dfacs reproduce`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output directory: one sub-directory per experiment, the reports at
    /// the top (default: out/reproduce, or out/reproduce-<name> for a
    /// --scenario named <name>). A folder holding another scenario's report
    /// is refused without --overwrite.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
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
    /// MCAP logs of the time-domain experiments: full (default; about 490
    /// of the report's 690 MB), light (0.01 Hz) or none.
    #[arg(long, value_name = "full|light|none", value_parser = parse_logs)]
    pub logs: Option<Logs>,
}

fn parse_logs(name: &str) -> Result<Logs, String> {
    Logs::from_name(name).ok_or_else(|| format!("{name:?}: expected full, light or none"))
}

/// `dfacs reproduce`.
pub fn run(args: &Args) -> Result<()> {
    let scenario = dfacs::scenario::Scenario::load_or_nominal(args.scenario.as_deref())?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| dfacs::reproduce::default_out(&scenario));
    let config = ReproduceConfig {
        out: out.clone(),
        threads: args.threads,
        quick: args.quick,
        cancel: cancel_token(),
        scenario,
        overwrite: args.overwrite,
        logs: args.logs.unwrap_or_default(),
    };
    let claims = dfacs::reproduce::run(&config, &Bars::new(args.quiet))?;
    for c in &claims {
        println!("{}", c.line_with_premises());
    }
    let (files, bytes) = folder_size(&out);
    println!(
        "report: {} and {} ({files} files, {:.0} MB in {})",
        out.join("report.html").display(),
        out.join("report.md").display(),
        bytes as f64 / 1e6,
        out.display()
    );
    Ok(())
}

/// The number of files under `dir` (recursively) and their total size in
/// bytes.
fn folder_size(dir: &std::path::Path) -> (u64, u64) {
    let (mut files, mut bytes) = (0, 0);
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for entry in entries.flatten() {
            match entry.file_type() {
                Ok(t) if t.is_dir() => stack.push(entry.path()),
                Ok(t) if t.is_file() => {
                    files += 1;
                    bytes += entry.metadata().map_or(0, |m| m.len());
                }
                _ => {}
            }
        }
    }
    (files, bytes)
}
