//! `dfacs`: Monte Carlo studies of the LISA drag-free and attitude control
//! system. Each subcommand is one tool or experiment; the clap enum below is
//! the registry.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use dfacs_geometry::Geometry;
use dfacs_scenario::Scenario;

mod asd;
mod budget;
mod estimator;
mod experiments;
mod format;
mod mcap_log;
mod model;
mod montecarlo;
mod noise;
mod plot;
mod reproduce;
mod scheme;

/// Simulate and analyse the LISA DFACS closed loop from a scenario file.
#[derive(Parser)]
#[command(name = "dfacs", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Every paper experiment (E1-E8) on the embedded scenario, then report.md and report.html.
    Reproduce(reproduce::Args),
    /// Print a control scheme's 18 x 21 sensor-to-command matrix.
    Scheme(scheme::Args),
    /// E1: sines of force on the S/C along X, Y, Z; compare the schemes' suspension commands.
    ForceInjection(experiments::Args),
    /// E2: sines of torque on the S/C about X, Y, Z; compare the schemes' suspension commands.
    TorqueInjection(experiments::Args),
    /// E3: attitude-guidance sines; the suspension must still make the TMs follow.
    Guidance(experiments::Args),
    /// E4: TM-to-S/C jitter (y1, theta2, phi1) of the simple and optimal schemes.
    ControlPerformance(experiments::Args),
    /// E5: TM1-to-S/C jitter along z1 and about phi1, nominal and degraded thrust noise, against the requirement.
    JitterRequirement(experiments::jitter_requirement::Args),
    /// E6: actuation cross-talk into the TM x axes from S/C jitter, per coefficient and scheme.
    Crosstalk(experiments::crosstalk::Args),
    /// E7: the differential-acceleration estimator on a run with a 0.1 pN sine on TM1.
    EstimatorRun(experiments::estimator_run::Args),
    /// E8: the 60-deg optimal scheme on plants at other opening angles: isolation residual.
    OpeningAngle(experiments::opening_angle::Args),
    /// Print the differential-acceleration estimator's weights for TM1 and TM2.
    Estimator(estimator::Args),
    /// Export the discrete closed loop (A, B, C, D and signal names) as JSON.
    Model(model::Args),
    /// Write one scenario noise channel as a time series, or its model ASD.
    Noise(noise::Args),
    /// The ASD of any field of a dfacs MCAP log.
    Asd(asd::Args),
    /// Exact closed-loop noise budget of any output: every source's contribution.
    Budget(budget::Args),
    /// Monte Carlo campaign over the scenario's `[montecarlo]` dispersions.
    Montecarlo(montecarlo::Args),
    /// Merge `dfacs montecarlo --shard` directories into one campaign.
    Merge(montecarlo::MergeArgs),
}

/// Scenario selection shared by every subcommand.
#[derive(Args, Clone, Debug)]
pub struct ScenarioArgs {
    /// Scenario file (TOML); the embedded nominal scenario when omitted.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Override the scenario's MOSA opening angle (deg, 50..70); housings stay put.
    #[arg(long, value_name = "DEG")]
    pub opening_angle_deg: Option<f64>,
}

impl ScenarioArgs {
    /// Loads the scenario and applies the overrides.
    pub fn load(&self) -> Result<(Scenario, Geometry)> {
        let scenario = Scenario::load_or_nominal(self.scenario.as_deref())?;
        let geometry = match self.opening_angle_deg {
            None => scenario.geometry.clone(),
            Some(deg) => {
                if !(deg.is_finite() && (50.0..=70.0).contains(&deg)) {
                    anyhow::bail!("--opening-angle-deg {deg}: expected 50..70 deg");
                }
                scenario
                    .geometry
                    .with_opening_angle_deg(deg)
                    .context("--opening-angle-deg")?
            }
        };
        Ok((scenario, geometry))
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Reproduce(args) => reproduce::run(&args),
        Command::Scheme(args) => scheme::run(&args),
        Command::ForceInjection(args) => experiments::force_injection::EXPERIMENT.run(&args),
        Command::TorqueInjection(args) => experiments::torque_injection::EXPERIMENT.run(&args),
        Command::Guidance(args) => experiments::guidance::EXPERIMENT.run(&args),
        Command::ControlPerformance(args) => {
            experiments::control_performance::EXPERIMENT.run(&args)
        }
        Command::JitterRequirement(args) => experiments::jitter_requirement::run(&args),
        Command::Crosstalk(args) => experiments::crosstalk::run(&args),
        Command::EstimatorRun(args) => experiments::estimator_run::run(&args),
        Command::OpeningAngle(args) => experiments::opening_angle::run(&args),
        Command::Estimator(args) => estimator::run(&args),
        Command::Model(args) => model::run(&args),
        Command::Noise(args) => noise::run(&args),
        Command::Asd(args) => asd::run(&args),
        Command::Budget(args) => budget::run(&args),
        Command::Montecarlo(args) => montecarlo::run(&args),
        Command::Merge(args) => montecarlo::merge(&args),
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err}");
            for cause in err.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            ExitCode::FAILURE
        }
    }
}
