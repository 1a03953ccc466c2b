//! `dfacs regime`: flags onto [`RegimeConfig`]; prints where isolation pays.

use std::path::PathBuf;

use anyhow::Result;
use dfacs::experiments::regime::{self, RegimeConfig, OUTPUTS};
use dfacs::scenario::Scenario;

use super::{print_done, ScenarioArgs};

/// Arguments of `dfacs regime`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Another scenario to mark on the maps (at its own mass and drag-free
    /// crossover, with all its own properties); repeatable.
    #[arg(long, value_name = "FILE")]
    pub mark: Vec<PathBuf>,
    /// Grid points per axis (log-spaced; 2 to 200).
    #[arg(long, default_value_t = regime::DEFAULT_POINTS, value_name = "POINTS")]
    pub points: usize,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Output directory for regime.csv, summary.json and the SVG maps.
    #[arg(long, value_name = "DIR", default_value = "out/regime")]
    pub out: PathBuf,
    /// Write into a folder that holds another run's results.
    #[arg(long)]
    pub overwrite: bool,
    /// No closing summary on stderr.
    #[arg(long)]
    pub quiet: bool,
}

/// `dfacs regime`.
pub fn run(args: &Args) -> Result<()> {
    let scenario = args.scenario.load(Vec::new())?;
    let marks = args
        .mark
        .iter()
        .map(|p| Scenario::load(p))
        .collect::<Result<Vec<_>, _>>()?;
    let config = RegimeConfig {
        points: args.points,
        marks,
        threads: args.threads,
        overwrite: args.overwrite,
        ..RegimeConfig::new(args.out.clone())
    };
    let report = regime::run(&scenario, &config)?;
    let failed = report.points.iter().filter(|p| p.failure.is_some()).count();
    let pays = report
        .points
        .iter()
        .filter(|p| p.floor_ratio[0] < 0.9)
        .count();
    let mut head = vec![format!(
        "regime of `{}`: {} x {} points ({failed} failed), {:.0}-{:.0} kg x {}-{} Hz; \
         the optimal scheme lowers F_y1's 10-100 mHz floor by 10 % or more at {pays}",
        report.scenario.name,
        report.masses_kg.len(),
        report.crossovers_hz.len(),
        report.masses_kg[0],
        report.masses_kg[report.masses_kg.len() - 1],
        report.crossovers_hz[0],
        report.crossovers_hz[report.crossovers_hz.len() - 1],
    )];
    for m in &report.marks {
        let p = &m.point;
        let figures: Vec<String> = OUTPUTS
            .iter()
            .enumerate()
            .map(|(k, o)| {
                format!(
                    "{o} {:.2} (jitter {:.2})",
                    p.floor_ratio[k], p.jitter_share[k]
                )
            })
            .collect();
        head.push(format!(
            "  {} ({:.0} kg, {} Hz): optimal/simple floor {}; closed-loop cross-talk over \
             the TM acceleration requirement, simple {:.3}, optimal {:.3}",
            m.name,
            p.mass_kg,
            p.crossover_hz,
            figures.join(", "),
            p.crosstalk_over_requirement[0],
            p.crosstalk_over_requirement[1]
        ));
    }
    print_done(&args.out, &head, args.quiet);
    Ok(())
}
