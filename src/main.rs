//! `dfacs`: Monte Carlo studies of the LISA drag-free and attitude control
//! system. Each subcommand is one tool or experiment; the clap enum below is
//! the registry, and every subcommand is a call into the `dfacs` library.
//!
//! Exit status: 0 done, 1 an error, 2 a command line refused, 3 a merge
//! that lacks realisations ([`cli::EXIT_INCOMPLETE`]), 75 stopped by
//! SIGINT or SIGTERM with its files complete ([`cli::EXIT_INTERRUPTED`]),
//! 130 a second signal (ended at once).

use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};

mod cli;

use cli::experiments as ex;
use cli::{
    asd, estimator, identify, margins, model, montecarlo, noise, regime, reproduce, scenario,
    scheme,
};
use dfacs::experiments::{control_performance, force_injection, guidance, torque_injection};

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
    /// Print the embedded scenario (or a file's), or check a scenario file.
    Scenario(scenario::Args),
    /// Print a control scheme's 18 x 21 sensor-to-command matrix.
    Scheme(scheme::Args),
    /// E1: sines of force on the S/C along X, Y, Z; compare the schemes' suspension commands.
    ForceInjection(ex::Args),
    /// E2: sines of torque on the S/C about X, Y, Z; compare the schemes' suspension commands.
    TorqueInjection(ex::Args),
    /// E3: attitude-guidance sines; the suspension must still make the TMs follow.
    Guidance(ex::Args),
    /// E4: TM-to-S/C jitter (y1, theta2, phi1) of the simple and optimal schemes.
    ControlPerformance(ex::Args),
    /// E5: TM1-to-S/C jitter along z1 and about phi1, nominal and degraded thrust noise, against the requirement.
    JitterRequirement(ex::JitterArgs),
    /// E6: actuation cross-talk into the TM x axes from S/C jitter, per coefficient and scheme.
    Crosstalk(ex::CrosstalkArgs),
    /// E7: the differential-acceleration estimator on a run with a 0.1 pN sine on TM1.
    EstimatorRun(ex::EstimatorArgs),
    /// E8: the 60-deg optimal scheme on plants at other opening angles: isolation residual.
    OpeningAngle(ex::OpeningAngleArgs),
    /// Print the differential-acceleration estimator's weights for TM1 and TM2.
    Estimator(estimator::Args),
    /// Export the discrete closed loop (A, B, C, D and signal names) as JSON.
    Model(model::Args),
    /// Every loop's design and its stability margins with the others closed.
    Margins(margins::Args),
    /// Write one scenario noise channel as a time series, or its model ASD.
    Noise(noise::Args),
    /// The ASD of any field of a dfacs MCAP log.
    Asd(asd::Args),
    /// Exact closed-loop noise budget of any output: every source's contribution.
    Budget(ex::BudgetArgs),
    /// Where isolation pays: optimal/simple floors and their premise over S/C mass and crossover.
    Regime(regime::Args),
    /// System identification: the Cramer-Rao bounds of an injection design (`--design`).
    Identify(identify::Args),
    /// Monte Carlo campaign over the scenario's `[montecarlo]` dispersions.
    Montecarlo(montecarlo::Args),
    /// Merge `dfacs montecarlo --shard` directories into one campaign.
    Merge(montecarlo::MergeArgs),
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Reproduce(args) => reproduce::run(&args),
        Command::Scenario(args) => scenario::run(&args),
        Command::Scheme(args) => scheme::run(&args),
        Command::ForceInjection(args) => ex::run_sines(&force_injection::EXPERIMENT, &args),
        Command::TorqueInjection(args) => ex::run_sines(&torque_injection::EXPERIMENT, &args),
        Command::Guidance(args) => ex::run_sines(&guidance::EXPERIMENT, &args),
        Command::ControlPerformance(args) => ex::run_sines(&control_performance::EXPERIMENT, &args),
        Command::JitterRequirement(args) => ex::run_jitter_requirement(&args),
        Command::Crosstalk(args) => ex::run_crosstalk(&args),
        Command::EstimatorRun(args) => ex::run_estimator(&args),
        Command::OpeningAngle(args) => ex::run_opening_angle(&args),
        Command::Estimator(args) => estimator::run(&args),
        Command::Model(args) => model::run(&args),
        Command::Margins(args) => margins::run(&args),
        Command::Noise(args) => noise::run(&args),
        Command::Asd(args) => asd::run(&args),
        Command::Budget(args) => ex::run_budget(&args),
        Command::Regime(args) => regime::run(&args),
        Command::Identify(args) => identify::run(&args),
        Command::Montecarlo(args) => montecarlo::run(&args),
        Command::Merge(args) => montecarlo::merge(&args),
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            // Library errors name settings by field; the command line
            // shows its flags.
            let mut chain = err.chain();
            if let Some(first) = chain.next() {
                eprintln!("error: {}", cli::describe(first));
            }
            for cause in chain {
                eprintln!("  caused by: {}", cli::describe(cause));
            }
            ExitCode::from(cli::exit_status(&err))
        }
    }
}
