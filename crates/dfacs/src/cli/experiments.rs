//! Flags of the experiment subcommands (E1-E8) and `dfacs budget`: every
//! flag that changes the physics is a scenario edit (so the logs, hashes
//! and summaries record it), the rest a [`RunConfig`].

use std::path::PathBuf;

use anyhow::{bail, Result};
use dfacs::experiments::run::LogCompression;
use dfacs::experiments::{
    budget, crosstalk, estimator_run, jitter_requirement, opening_angle, Experiment, RunConfig,
};
use dfacs::geometry::SchemeKind;
use dfacs::scenario::{Override, Scenario};

use super::{cancel_token, print_done, Bars, ScenarioArgs};

/// Flags shared by every experiment.
#[derive(clap::Args, Debug, Clone)]
pub struct CommonArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Run length in s (an edit of the experiment's `duration_s` in the scenario).
    #[arg(long, value_name = "S")]
    pub duration_s: Option<f64>,
    /// Master seed (an edit of the scenario's simulation.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Comma-separated schemes (default: the experiment's).
    #[arg(long, value_delimiter = ',', value_parser = parse_kind)]
    pub schemes: Option<Vec<SchemeKind>>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Rate of the MCAP logs, dividing the loop rate (default: 1 Hz, or the
    /// loop rate over the smallest integer that brings it to 1 Hz or below).
    #[arg(long, value_name = "HZ")]
    pub log_rate_hz: Option<f64>,
    /// How the MCAP logs' chunks are compressed: zstd (default), or none
    /// (the fastest to write, about 1.45x larger).
    #[arg(long, value_name = "zstd|none")]
    pub log_compression: Option<LogCompression>,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
    /// Write into a folder that holds another experiment's results.
    #[arg(long)]
    pub overwrite: bool,
}

/// Parses a scheme name.
pub fn parse_kind(s: &str) -> Result<SchemeKind, String> {
    s.parse()
}

impl CommonArgs {
    /// The scenario with `--opening-angle-deg`, `--seed`, `--duration-s`
    /// (as `duration_key`, if the experiment has one) and `extra` applied.
    pub fn scenario(&self, duration_key: Option<&str>, extra: Vec<Override>) -> Result<Scenario> {
        let mut edits = Vec::new();
        if let Some(seed) = self.seed {
            edits.push(Override::integer("simulation.seed", seed, "--seed")?);
        }
        match (self.duration_s, duration_key) {
            (Some(d), Some(key)) => edits.push(Override::float(key, d, "--duration-s")),
            (Some(_), None) => bail!("--duration-s: this experiment has no run length"),
            (None, _) => {}
        }
        edits.extend(extra);
        self.scenario.load(edits)
    }

    /// Refuses the flags `experiment` would ignore, so none does nothing:
    /// `--seed` without noise, `--log-rate-hz` without logs.
    fn refuse_unused(&self, experiment: &str, noise: bool, logs: bool) -> Result<()> {
        if !noise && self.seed.is_some() {
            bail!(
                "--seed: {experiment} runs no noise (frequency domain), the flag would do nothing"
            );
        }
        if !logs && self.log_rate_hz.is_some() {
            bail!("--log-rate-hz: {experiment} writes no MCAP log, the flag would do nothing");
        }
        if !logs && self.log_compression.is_some() {
            bail!("--log-compression: {experiment} writes no MCAP log, the flag would do nothing");
        }
        Ok(())
    }

    /// The run configuration of these flags.
    pub fn config(&self) -> RunConfig {
        RunConfig {
            out: self.out.clone(),
            schemes: self.schemes.clone(),
            threads: self.threads,
            log_rate_hz: self.log_rate_hz,
            log_compression: self.log_compression.unwrap_or_default(),
            cancel: cancel_token(),
            overwrite: self.overwrite,
        }
    }
}

/// Arguments of every sine-injection experiment.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub common: CommonArgs,
    #[command(flatten)]
    pub injection: InjectionArgs,
}

/// Overrides of an experiment's sines (edits of its `[experiments.*]` table).
#[derive(clap::Args, Debug, Clone)]
pub struct InjectionArgs {
    /// Amplitude of every sine (default: the scenario's `[experiments.*]` value).
    #[arg(long)]
    pub amplitude: Option<f64>,
    /// Frequencies of the three sines, comma-separated (default: the scenario's).
    #[arg(long, value_delimiter = ',', num_args = 1..=3, value_name = "HZ,HZ,HZ")]
    pub freq_hz: Option<Vec<f64>>,
}

impl InjectionArgs {
    /// The edits of `experiment`'s sines table.
    pub fn edits(&self, experiment: &Experiment) -> Result<Vec<Override>> {
        let mut edits = Vec::new();
        if let Some(a) = self.amplitude {
            let key = format!("{}.{}", experiment.table, experiment.amplitude_key);
            edits.push(Override::float(&key, a, "--amplitude"));
        }
        if let Some(f) = &self.freq_hz {
            if f.len() != 3 {
                bail!(
                    "--freq-hz: expected three frequencies, one per axis (e.g. 0.01,0.02,0.03), got {}",
                    f.len()
                );
            }
            let key = format!("{}.freq_hz", experiment.table);
            edits.push(Override::floats(&key, f, "--freq-hz"));
        }
        Ok(edits)
    }
}

/// Runs a sine-injection experiment (E1-E4) with its flags.
pub fn run_sines(experiment: &Experiment, args: &Args) -> Result<()> {
    let c = &args.common;
    let duration_key = format!("{}.duration_s", experiment.table);
    let scenario = c.scenario(Some(&duration_key), args.injection.edits(experiment)?)?;
    let report = experiment.run(&scenario, &c.config(), &Bars::new(c.quiet))?;
    print_done(&c.out, &sine_headline(&report), c.quiet);
    Ok(())
}

/// `complete` or `interrupted`.
fn status(s: &dfacs::experiments::RunStatus) -> String {
    format!("{s:?}").to_lowercase()
}

/// Per scheme, the largest injection line over its floor and where.
fn sine_headline(report: &dfacs::experiments::SineReport) -> Vec<String> {
    let mut lines = vec![format!(
        "{}: {} s analysed after {} s of settling, seed {}",
        report.experiment,
        report.duration_s,
        // Printed to the microsecond (31831 steps of 0.1 s is 3183.1 s).
        (report.settling_s * 1e6).round() / 1e6,
        report.seed
    )];
    for (scheme, s) in &report.schemes {
        let best = s
            .outputs
            .values()
            .flat_map(|o| {
                o.injections
                    .iter()
                    .map(move |l| (l.peak_to_floor, &o.output, &l.axis))
            })
            .max_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((p, output, axis)) = best {
            lines.push(format!(
                "  {scheme:<17} largest line {p:.2}x its floor ({output} at the {axis} line)"
            ));
        }
    }
    lines
}

/// Arguments of the experiments with only the common flags (E5, E7, E8).
#[derive(clap::Args, Debug)]
pub struct PlainArgs {
    #[command(flatten)]
    pub common: CommonArgs,
}

/// E5 `dfacs jitter-requirement` (`--duration-s` edits `simulation.duration_s`).
pub fn run_jitter_requirement(args: &PlainArgs) -> Result<()> {
    let c = &args.common;
    c.refuse_unused("jitter-requirement", true, false)?;
    let scenario = c.scenario(Some("simulation.duration_s"), Vec::new())?;
    let report = jitter_requirement::run(&scenario, &c.config(), &Bars::new(c.quiet))?;
    let head = format!("{}: {}", report.experiment, status(&report.status));
    print_done(&c.out, &[head], c.quiet);
    Ok(())
}

/// E7 `dfacs estimator-run` (`--duration-s` edits `experiments.estimator.duration_s`).
pub fn run_estimator(args: &PlainArgs) -> Result<()> {
    let c = &args.common;
    let scenario = c.scenario(Some("experiments.estimator.duration_s"), Vec::new())?;
    let report = estimator_run::run(&scenario, &c.config(), &Bars::new(c.quiet))?;
    let head = format!("{}: {}", report.experiment, status(&report.status));
    print_done(&c.out, &[head], c.quiet);
    Ok(())
}

/// E8 `dfacs opening-angle`.
pub fn run_opening_angle(args: &PlainArgs) -> Result<()> {
    let c = &args.common;
    c.refuse_unused("opening-angle", false, false)?;
    if c.scenario.opening_angle_deg.is_some() {
        bail!(
            "--opening-angle-deg: opening-angle's plants are at \
             experiments.opening_angle.plant_angles_deg and its scheme at scheme_angle_deg, \
             the flag would do nothing"
        );
    }
    let scenario = c.scenario(None, Vec::new())?;
    let report = opening_angle::run(&scenario, &c.config())?;
    let head = format!("{}: {}", report.experiment, status(&report.status));
    print_done(&c.out, &[head], c.quiet);
    Ok(())
}

/// Arguments of `dfacs crosstalk`.
#[derive(clap::Args, Debug)]
pub struct CrosstalkArgs {
    #[command(flatten)]
    pub common: CommonArgs,
    /// Points of the log-spaced frequency grid (1e-4 Hz to 0.45 fs).
    #[arg(long, default_value_t = crosstalk::POINTS)]
    pub points: usize,
}

/// E6 `dfacs crosstalk`.
pub fn run_crosstalk(args: &CrosstalkArgs) -> Result<()> {
    let c = &args.common;
    c.refuse_unused("crosstalk", false, false)?;
    let scenario = c.scenario(None, Vec::new())?;
    let report = crosstalk::run(&scenario, &c.config(), args.points)?;
    let head = format!("{}: {}", report.experiment, status(&report.status));
    print_done(&c.out, &[head], c.quiet);
    Ok(())
}

/// Arguments of `dfacs budget`.
#[derive(clap::Args, Debug)]
pub struct BudgetArgs {
    /// Closed-loop output (a sensor channel, command, `tm1_y`, `sc_Phi`, `tm1_acc_x`, ...).
    #[arg(long)]
    pub output: String,
    /// Scheme of the controller.
    #[arg(long, value_parser = parse_kind, default_value = "optimal")]
    pub scheme: SchemeKind,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// "Degraded stability" thrust noise.
    #[arg(long)]
    pub degraded: bool,
    /// Lowest frequency (default: ten times the noise low-frequency limit).
    #[arg(long, value_name = "HZ")]
    pub freq_min_hz: Option<f64>,
    /// Highest frequency (default: 0.45 times the sample rate).
    #[arg(long, value_name = "HZ")]
    pub freq_max_hz: Option<f64>,
    /// Number of log-spaced frequencies.
    #[arg(long, default_value_t = 400)]
    pub points: usize,
    /// Output directory for budget.csv, budget.svg and summary.json.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Write into a folder that holds another experiment's results.
    #[arg(long)]
    pub overwrite: bool,
    /// No closing summary on stderr.
    #[arg(long)]
    pub quiet: bool,
}

/// `dfacs budget`.
pub fn run_budget(args: &BudgetArgs) -> Result<()> {
    let scenario = args.scenario.load(Vec::new())?;
    let report = budget::run(
        &scenario,
        &budget::BudgetConfig {
            output: args.output.clone(),
            scheme: args.scheme,
            degraded: args.degraded,
            freq_min_hz: args.freq_min_hz,
            freq_max_hz: args.freq_max_hz,
            points: args.points,
            out: args.out.clone(),
            overwrite: args.overwrite,
        },
    )?;
    let mut head = vec![format!(
        "budget of {} ({} scheme{}): RMS {:.3e} {}",
        args.output,
        args.scheme.name(),
        if args.degraded {
            ", degraded thrust"
        } else {
            ""
        },
        report.rms,
        report.unit
    )];
    head.extend(report.decades.iter().map(|d| {
        format!(
            "  {}-{} Hz: RMS {:.3e} {}, {:.0} % {}",
            super::format::number(d.freq_min_hz),
            super::format::number(d.freq_max_hz),
            d.rms,
            report.unit,
            100.0 * d.fraction_of_power,
            d.dominant
        )
    }));
    print_done(&args.out, &head, args.quiet);
    Ok(())
}
