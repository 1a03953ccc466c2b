//! Flags of the experiment subcommands (E1-E8) and `dfacs budget`: every
//! flag that changes the physics is a scenario edit (so the logs, hashes
//! and summaries record it), the rest a [`RunConfig`].

use std::path::PathBuf;

use anyhow::{bail, Result};
use dfacs::experiments::run::LogCompression;
use dfacs::experiments::{
    budget, crosstalk, estimator_run, jitter_requirement, opening_angle, Experiment, RunConfig,
};
use dfacs::geometry::{SchemeKind, TestMass};
use dfacs::scenario::{Override, Scenario};

use super::{cancel_token, print_done, Bars, ScenarioArgs};

/// The output folder of an experiment and its closing summary.
#[derive(clap::Args, Debug, Clone)]
pub struct OutArgs {
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// No progress bars and no closing summary.
    #[arg(long)]
    pub quiet: bool,
    /// Write into a folder that holds another experiment's results.
    #[arg(long)]
    pub overwrite: bool,
}

/// Flags of the experiments that simulate noise.
#[derive(clap::Args, Debug, Clone)]
pub struct NoiseArgs {
    /// Run length in s (an edit of the experiment's `duration_s` in the scenario).
    #[arg(long, value_name = "S")]
    pub duration_s: Option<f64>,
    /// Master seed (an edit of the scenario's simulation.seed).
    #[arg(long)]
    pub seed: Option<u64>,
}

/// Flags of the experiments that write MCAP logs.
#[derive(clap::Args, Debug, Clone)]
pub struct LogArgs {
    /// Rate of the MCAP logs, dividing the loop rate (default: 1 Hz, or the
    /// loop rate over the smallest integer that brings it to 1 Hz or below).
    #[arg(long, value_name = "HZ")]
    pub log_rate_hz: Option<f64>,
    /// How the MCAP logs' chunks are compressed: zstd (default), or none
    /// (the fastest to write, about 1.45x larger).
    #[arg(long, value_name = "zstd|none")]
    pub log_compression: Option<LogCompression>,
    /// Write no MCAP log (nor its Foxglove layout): the CSVs, figures and
    /// summary.json only.
    #[arg(long)]
    pub no_logs: bool,
}

/// `--schemes` of the experiments that compare schemes.
#[derive(clap::Args, Debug, Clone)]
pub struct SchemesArgs {
    /// Comma-separated schemes (default: the experiment's).
    #[arg(long, value_delimiter = ',', value_parser = parse_kind)]
    pub schemes: Option<Vec<SchemeKind>>,
}

/// `--scheme` of the experiments that run one scheme.
#[derive(clap::Args, Debug, Clone)]
pub struct OneSchemeArgs {
    /// The controller's scheme (default: the experiment's).
    #[arg(long, value_parser = parse_kind)]
    pub scheme: Option<SchemeKind>,
}

/// `--threads` of the experiments that run in parallel.
#[derive(clap::Args, Debug, Clone)]
pub struct ThreadArgs {
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Parses a scheme name.
pub fn parse_kind(s: &str) -> Result<SchemeKind, String> {
    s.parse()
}

/// The scenario of `scenario` with `noise`'s `--seed` and `--duration-s`
/// (as `duration_key`) and `extra` applied as scenario edits.
fn load(
    scenario: &ScenarioArgs,
    noise: Option<(&NoiseArgs, &str)>,
    extra: Vec<Override>,
) -> Result<Scenario> {
    let mut edits = Vec::new();
    if let Some((n, duration_key)) = noise {
        if let Some(seed) = n.seed {
            edits.push(Override::integer("simulation.seed", seed)?.by("--seed"));
        }
        if let Some(d) = n.duration_s {
            edits.push(Override::new(duration_key, d).by("--duration-s"));
        }
    }
    edits.extend(extra);
    scenario.load(edits)
}

/// The run configuration of an experiment's flags.
fn config(
    out: &OutArgs,
    schemes: Option<Vec<SchemeKind>>,
    threads: Option<usize>,
    logs: Option<&LogArgs>,
) -> RunConfig {
    RunConfig {
        out: Some(out.out.clone()),
        schemes,
        threads,
        log_rate_hz: logs.and_then(|l| l.log_rate_hz),
        log_compression: logs.and_then(|l| l.log_compression).unwrap_or_default(),
        cancel: cancel_token(),
        overwrite: out.overwrite,
        skip_logs: logs.is_some_and(|l| l.no_logs),
    }
}

/// Arguments of every sine-injection experiment (E1-E4).
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub out: OutArgs,
    #[command(flatten)]
    pub noise: NoiseArgs,
    #[command(flatten)]
    pub schemes: SchemesArgs,
    #[command(flatten)]
    pub threads: ThreadArgs,
    #[command(flatten)]
    pub logs: LogArgs,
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
            edits.push(Override::new(&key, a).by("--amplitude"));
        }
        if let Some(f) = &self.freq_hz {
            if f.len() != 3 {
                bail!(
                    "--freq-hz: expected three frequencies, one per axis (e.g. 0.01,0.02,0.03), got {}",
                    f.len()
                );
            }
            let key = format!("{}.freq_hz", experiment.table);
            edits.push(Override::new(&key, f.to_vec()).by("--freq-hz"));
        }
        Ok(edits)
    }
}

/// Runs a sine-injection experiment (E1-E4) with its flags.
pub fn run_sines(experiment: &Experiment, args: &Args) -> Result<()> {
    let duration_key = format!("{}.duration_s", experiment.table);
    let scenario = load(
        &args.scenario,
        Some((&args.noise, &duration_key)),
        args.injection.edits(experiment)?,
    )?;
    let config = config(
        &args.out,
        args.schemes.schemes.clone(),
        args.threads.threads,
        Some(&args.logs),
    );
    let report = experiment.run(&scenario, &config, &Bars::new(args.out.quiet))?;
    print_done(&args.out.out, &sine_headline(&report), args.out.quiet);
    Ok(())
}

/// A claim's verdict and figures, indented under the summary's head line.
fn claim_line(c: &dfacs::reproduce::Claim) -> String {
    format!("  {}", c.line())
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
    // By name, as the summary lists them.
    let mut schemes: Vec<_> = report.schemes.iter().collect();
    schemes.sort_by_key(|(k, _)| k.name());
    for (scheme, s) in schemes {
        let mut outputs: Vec<_> = s.outputs.iter().collect();
        outputs.sort_by_key(|(o, _)| o.label());
        let best = outputs
            .into_iter()
            .map(|(_, o)| o)
            .flat_map(|o| {
                o.injections
                    .iter()
                    .map(move |l| (l.peak_to_floor, &o.output, &l.axis))
            })
            .max_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((p, output, axis)) = best {
            lines.push(format!(
                "  {:<17} largest line {p:.2}x its floor ({output} at the {axis} line)",
                scheme.name()
            ));
        }
    }
    lines
}

/// Arguments of E5 `dfacs jitter-requirement` and E7 `dfacs estimator-run`
/// (one scheme, a noise run; E7 logs it).
#[derive(clap::Args, Debug)]
pub struct OneSchemeRunArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub out: OutArgs,
    #[command(flatten)]
    pub noise: NoiseArgs,
    #[command(flatten)]
    pub scheme: OneSchemeArgs,
}

/// Arguments of E5 `dfacs jitter-requirement`.
#[derive(clap::Args, Debug)]
pub struct JitterArgs {
    #[command(flatten)]
    pub run: OneSchemeRunArgs,
    #[command(flatten)]
    pub threads: ThreadArgs,
}

/// Arguments of E7 `dfacs estimator-run`.
#[derive(clap::Args, Debug)]
pub struct EstimatorArgs {
    #[command(flatten)]
    pub run: OneSchemeRunArgs,
    #[command(flatten)]
    pub logs: LogArgs,
}

/// E5 `dfacs jitter-requirement` (`--duration-s` edits `simulation.duration_s`).
pub fn run_jitter_requirement(jitter: &JitterArgs) -> Result<()> {
    let args = &jitter.run;
    let scenario = load(
        &args.scenario,
        Some((&args.noise, "simulation.duration_s")),
        Vec::new(),
    )?;
    let config = config(
        &args.out,
        args.scheme.scheme.map(|k| vec![k]),
        jitter.threads.threads,
        None,
    );
    let report = jitter_requirement::run(&scenario, &config, &Bars::new(args.out.quiet))?;
    let head = format!("{}: {}", report.experiment, status(&report.status));
    let claim = claim_line(&dfacs::reproduce::e5(&report));
    print_done(&args.out.out, &[head, claim], args.out.quiet);
    Ok(())
}

/// E7 `dfacs estimator-run` (`--duration-s` edits `experiments.estimator.duration_s`).
pub fn run_estimator(args: &EstimatorArgs) -> Result<()> {
    let r = &args.run;
    let scenario = load(
        &r.scenario,
        Some((&r.noise, "experiments.estimator.duration_s")),
        Vec::new(),
    )?;
    let config = config(
        &r.out,
        r.scheme.scheme.map(|k| vec![k]),
        None,
        Some(&args.logs),
    );
    let report = estimator_run::run(&scenario, &config, &Bars::new(r.out.quiet))?;
    let head = format!("{}: {}", report.experiment, status(&report.status));
    // E7's verdict is taken on a campaign's medians (`dfacs reproduce`): one
    // run gives its figures.
    let figures = format!(
        "  seed {}: amplitude ratio {:.3}, tracking limit {:.2} mHz, noise / requirement {:.1} (TM1)",
        report.seed,
        report.amplitude_ratio,
        report.tracking_limit_hz * 1e3,
        report.noise_over_requirement
    );
    print_done(&r.out.out, &[head, figures], r.out.quiet);
    Ok(())
}

/// Arguments of E8 `dfacs opening-angle` (its plant and scheme angles are
/// scenario keys: no `--opening-angle-deg`).
#[derive(clap::Args, Debug)]
pub struct OpeningAngleArgs {
    /// Scenario file (TOML); the embedded nominal scenario when omitted.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Set any scenario key for this run, `KEY=VALUE` with a TOML value
    /// (`spacecraft.mass_kg=600`, `crosstalk.enabled=true`); repeatable,
    /// applied before the other flags' edits and recorded with them.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<Override>,
    #[command(flatten)]
    pub out: OutArgs,
}

/// E8 `dfacs opening-angle`.
pub fn run_opening_angle(args: &OpeningAngleArgs) -> Result<()> {
    let scenario = Scenario::load_or_nominal(args.scenario.as_deref())?
        .with_overrides(&super::set_flags(&args.set))?;
    let report = opening_angle::run(&scenario, &config(&args.out, None, None, None))?;
    let head = format!("{}: {}", report.experiment, status(&report.status));
    let claim = claim_line(&dfacs::reproduce::e8(&report));
    print_done(&args.out.out, &[head, claim], args.out.quiet);
    Ok(())
}

/// Arguments of E6 `dfacs crosstalk` (frequency domain: no noise run, no log).
#[derive(clap::Args, Debug)]
pub struct CrosstalkArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub out: OutArgs,
    #[command(flatten)]
    pub schemes: SchemesArgs,
    #[command(flatten)]
    pub threads: ThreadArgs,
    /// Points of the log-spaced frequency grid (1e-4 Hz to 0.45 fs).
    #[arg(long, default_value_t = crosstalk::POINTS)]
    pub points: usize,
}

/// E6 `dfacs crosstalk`.
pub fn run_crosstalk(args: &CrosstalkArgs) -> Result<()> {
    let scenario = load(&args.scenario, None, Vec::new())?;
    let config = config(
        &args.out,
        args.schemes.schemes.clone(),
        args.threads.threads,
        None,
    );
    let report = crosstalk::run(&scenario, &config, args.points)?;
    let mut lines = vec![format!("{}: {}", report.experiment, status(&report.status))];
    if [SchemeKind::Simple, SchemeKind::Optimal]
        .iter()
        .all(|k| report.schemes.contains_key(k))
    {
        lines.push(claim_line(&dfacs::reproduce::e6(&report)));
    } else {
        // E6 compares the two schemes; one alone gives its totals.
        for (scheme, tms) in &report.schemes {
            let pct = |k: TestMass| {
                tms.get(&k)
                    .and_then(|t| t.total_max_ratio_10_100_mhz)
                    .map_or("-".to_string(), |r| format!("{:.1} %", 100.0 * r))
            };
            lines.push(format!(
                "  {scheme}: open-loop cross-talk, max over 10-100 mHz, tm1 {}, tm2 {} of the \
                 TM acceleration requirement",
                pct(TestMass::One),
                pct(TestMass::Two)
            ));
        }
    }
    print_done(&args.out.out, &lines, args.out.quiet);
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
    #[command(flatten)]
    pub threads: ThreadArgs,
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
    let output: dfacs::dynamics::LoopOutput = args.output.parse()?;
    let report = budget::run(
        &scenario,
        &budget::BudgetConfig {
            output,
            scheme: args.scheme,
            degraded: args.degraded,
            freq_min_hz: args.freq_min_hz,
            freq_max_hz: args.freq_max_hz,
            points: args.points,
            out: Some(args.out.clone()),
            overwrite: args.overwrite,
            threads: args.threads.threads,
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
