//! Flags of `dfacs montecarlo` and `dfacs merge`, mapped onto
//! [`CampaignConfig`] and [`dfacs::montecarlo::merge`].

use std::path::PathBuf;

use anyhow::Result;
use dfacs::experiments::run::LogCompression;
use dfacs::montecarlo::{parse_shard, CampaignConfig, CampaignScenario, MergeOptions};
use dfacs::scenario::{Override, Scenario};

use super::{cancel_token, Bars};

/// Arguments of `dfacs montecarlo`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario file with a `[montecarlo]` section (default: the resumed directory's copy).
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Set any key of the scenario (its `[montecarlo]` section included:
    /// `montecarlo.batch=4`), `KEY=VALUE` with a TOML value; repeatable. The
    /// campaign's `scenario.toml` is the edited file.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<Override>,
    /// Number of realisations of the whole campaign.
    #[arg(long, value_name = "N")]
    pub realizations: Option<u64>,
    /// Run only the indices i with i % M == K.
    #[arg(long, value_name = "K/M", value_parser = parse_shard)]
    pub shard: Option<(u64, u64)>,
    /// Task K of a job array of M tasks, into the array's folder --out: the
    /// first task fixes the shard count in `plan.json`, every task runs (or
    /// resumes) shard K of it in `shard-K-of-M` (K alone: the plan's count).
    #[arg(long, value_name = "K[/M]", value_parser = parse_array_task,
          conflicts_with_all = ["shard", "resume", "only"])]
    pub array: Option<(u64, Option<u64>)>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Run realisation I alone and print its CSV row (and write --out if given).
    #[arg(long, value_name = "I")]
    pub only: Option<u64>,
    /// Continue the campaign recorded in DIR (written back to DIR).
    #[arg(long, value_name = "DIR")]
    pub resume: Option<PathBuf>,
    /// Campaign seed (default: the scenario's montecarlo.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Comma-separated realisations to log as `realization-<i>.mcap` (time-domain work).
    #[arg(long, value_delimiter = ',', value_name = "LIST")]
    pub log_realizations: Vec<u64>,
    /// Rate of the MCAP logs, dividing the loop rate (default: 1 Hz, or the
    /// loop rate over the smallest integer that brings it to 1 Hz or below).
    #[arg(long, value_name = "HZ")]
    pub log_rate_hz: Option<f64>,
    /// How the MCAP logs' chunks are compressed: zstd (default), or none
    /// (the fastest to write, about 1.45x larger).
    #[arg(long, value_name = "zstd|none")]
    pub log_compression: Option<LogCompression>,
    /// Seconds between checkpoints of the files while running.
    #[arg(long, hide = true, default_value_t = 60.0, value_name = "S")]
    pub checkpoint_s: f64,
    /// Write into a folder that holds another campaign's or experiment's results.
    #[arg(long)]
    pub overwrite: bool,
    /// Testing: behave as if interrupted once this many realisations are done.
    #[arg(long, hide = true, value_name = "K")]
    pub stop_after: Option<usize>,
}

/// Arguments of `dfacs merge`.
#[derive(clap::Args, Debug)]
pub struct MergeArgs {
    /// Shard directories written by `dfacs montecarlo --shard`, or a job
    /// array's folder (`--array`: its planned shards).
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Write into a folder that holds another campaign or another
    /// experiment's results.
    #[arg(long)]
    pub overwrite: bool,
    /// Write the merged campaign marked partial when realisations are
    /// missing (without it: refused, exit status 3).
    #[arg(long)]
    pub allow_partial: bool,
}

/// Parses `K` or `K/M` (task `K` of an array of `M`).
fn parse_array_task(s: &str) -> Result<(u64, Option<u64>), String> {
    match s.split_once('/') {
        Some(_) => parse_shard(s).map(|(k, m)| (k, Some(m))),
        None => s
            .trim()
            .parse()
            .map(|k| (k, None))
            .map_err(|_| format!("`{s}`: expected K or K/M")),
    }
}

/// `dfacs montecarlo`.
pub fn run(args: &Args) -> Result<()> {
    if args.log_compression.is_some() && args.log_realizations.is_empty() {
        anyhow::bail!(
            "--log-compression: the campaign logs no realisation (--log-realizations), the flag \
             would do nothing"
        );
    }
    // `--set` edits the campaign's scenario: the file, or the resumed
    // folder's copy (a resumed campaign must stay the recorded one).
    let scenario_value = if args.set.is_empty() {
        None
    } else {
        let path = match (&args.scenario, &args.resume) {
            (Some(file), _) => file.clone(),
            (None, Some(dir)) => dir.join("scenario.toml"),
            (None, None) => {
                anyhow::bail!("--set: expected --scenario FILE (or --resume DIR) to edit")
            }
        };
        Some(Scenario::load(&path)?.with_overrides(&super::set_flags(&args.set))?)
    };
    // A job array's task: its shard of the folder's plan, resumed if begun.
    let (mut shard, mut resume, mut out) = (args.shard, args.resume.clone(), args.out.clone());
    if let Some((k, m)) = args.array {
        let (Some(file), Some(n), Some(folder)) = (&args.scenario, args.realizations, &args.out)
        else {
            anyhow::bail!("--array: expected --scenario FILE, --realizations N and --out DIR");
        };
        let scenario = match &scenario_value {
            Some(s) => s.clone(),
            None => Scenario::load(file)?,
        };
        let task = dfacs::montecarlo::array::resolve(folder, &scenario, n, args.seed, k, m)?;
        if let Some(note) = &task.note {
            eprintln!("{note}");
        }
        shard = Some(task.shard);
        resume = task.resume.then(|| task.dir.clone());
        out = Some(task.dir);
    }
    let scenario = match scenario_value {
        Some(edited) => Some(CampaignScenario::Value(Box::new(edited))),
        None => args.scenario.clone().map(CampaignScenario::File),
    };
    let config = CampaignConfig {
        scenario,
        realizations: args.realizations,
        shard,
        threads: args.threads,
        only: args.only,
        resume,
        seed: args.seed,
        out,
        log_realizations: args.log_realizations.clone(),
        log_rate_hz: args.log_rate_hz,
        log_compression: args.log_compression.unwrap_or_default(),
        checkpoint_s: args.checkpoint_s,
        stop_after: args.stop_after,
        cancel: cancel_token(),
        overwrite: args.overwrite,
        marks: Vec::new(),
    };
    let outcome = dfacs::montecarlo::run(&config, &Bars::new(args.quiet))?;
    if let Some(row) = &outcome.row {
        print!("{row}");
    }
    if let (Some(dir), Some(s)) = (
        config.out.as_ref().or(config.resume.as_ref()),
        &outcome.summary,
    ) {
        let mut lines = vec![format!(
            "montecarlo: {} of {} realisations recorded, {} failed",
            s.recorded, s.n_realizations, s.failed
        )];
        lines.extend(metric_lines(s));
        super::print_done(dir, &lines, args.quiet);
    }
    Ok(())
}

/// Per metric, its median and 5-95 % range over the finite values, in its unit.
fn metric_lines(s: &dfacs::montecarlo::records::CampaignSummary) -> Vec<String> {
    s.metrics
        .iter()
        .map(|(name, q)| {
            let unit = if q.unit.is_empty() || q.unit == "1" {
                String::new()
            } else {
                format!(" {}", q.unit)
            };
            match (q.p5, q.p50, q.p95) {
                (Some(lo), Some(median), Some(hi)) => format!(
                    "  {name}: median {median:.3e}{unit} (5-95 %: {lo:.3e} to {hi:.3e}) over {} values",
                    q.count
                ),
                _ => format!("  {name}: no finite value"),
            }
        })
        .collect()
}

/// `dfacs merge`.
pub fn merge(args: &MergeArgs) -> Result<()> {
    let options = MergeOptions {
        overwrite: args.overwrite,
        allow_partial: args.allow_partial,
        marks: Vec::new(),
    };
    let merged = dfacs::montecarlo::merge(&args.dirs, &args.out, &options)?;
    for overlap in &merged.overlaps {
        eprintln!("merge: {overlap}");
    }
    let head = match &merged.missing {
        Some(missing) => format!(
            "merged {} of {} realisations (partial): missing {missing}",
            merged.recorded, merged.n_realizations
        ),
        None => format!(
            "merged {} of {} realisations",
            merged.recorded, merged.n_realizations
        ),
    };
    super::print_done(&args.out, &[head], false);
    Ok(())
}
