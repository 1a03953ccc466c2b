//! The command line: flags to configurations, configurations to library
//! calls, results to the terminal. Nothing here computes physics.

pub mod asd;
pub mod estimator;
pub mod experiments;
pub mod format;
pub mod identify;
pub mod margins;
pub mod model;
pub mod montecarlo;
pub mod noise;
pub mod regime;
pub mod reproduce;
pub mod scenario;
pub mod scheme;

use std::collections::HashMap;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

use anyhow::Result;
use clap::Args;
use dfacs::experiments::{Cancel, Observer};
use dfacs::scenario::{Override, Scenario};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Scenario selection shared by the subcommands that simulate one scenario.
#[derive(Args, Clone, Debug)]
pub struct ScenarioArgs {
    /// Scenario file (TOML); the embedded nominal scenario when omitted.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Override the scenario's MOSA opening angle (deg, 50..70); housings stay put.
    #[arg(long, value_name = "DEG")]
    pub opening_angle_deg: Option<f64>,
    /// Set any scenario key for this run, `KEY=VALUE` with a TOML value
    /// (`spacecraft.mass_kg=600`, `crosstalk.enabled=true`); repeatable,
    /// applied before the other flags' edits and recorded with them.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<Override>,
}

impl ScenarioArgs {
    /// Loads the scenario and applies `--set`, `--opening-angle-deg` and
    /// `extra` as scenario edits, so the run's files record them.
    pub fn load(&self, extra: Vec<Override>) -> Result<Scenario> {
        let scenario = Scenario::load_or_nominal(self.scenario.as_deref())?;
        let mut edits = set_flags(&self.set);
        edits.extend(
            self.opening_angle_deg.map(|deg| {
                Override::new("geometry.opening_angle_deg", deg).by("--opening-angle-deg")
            }),
        );
        edits.extend(extra);
        Ok(scenario.with_overrides(&edits)?)
    }
}

/// `--set` edits, named by their flag in errors (`set by --set KEY=VALUE`).
pub fn set_flags(set: &[Override]) -> Vec<Override> {
    set.iter()
        .map(|o| {
            let assignment = o.origin.clone().unwrap_or_else(|| o.to_string());
            o.clone().by(format!("--set {assignment}"))
        })
        .collect()
}

/// The process's cancellation token, set by Ctrl-C and SIGTERM: runs stop
/// at their next chunk and finish their files marked interrupted. A second
/// signal ends the process at once (exit status 130), so work that has no
/// chunks to stop between (the frequency-domain subcommands) can still be
/// interrupted.
pub fn cancel_token() -> Cancel {
    static TOKEN: OnceLock<Cancel> = OnceLock::new();
    TOKEN
        .get_or_init(|| {
            let token = Cancel::new();
            let handler = token.clone();
            // If a handler is already installed, runs are simply not interruptible.
            let _ = ctrlc::set_handler(move || {
                if handler.is_cancelled() {
                    eprintln!("dfacs: second interrupt, exiting now");
                    std::process::exit(130);
                }
                handler.cancel();
            });
            token
        })
        .clone()
}

/// Progress bars on a terminal (one per task), nothing otherwise;
/// `notes` go to stderr unless quiet.
pub struct Bars {
    bars: MultiProgress,
    tasks: Mutex<HashMap<String, ProgressBar>>,
    quiet: bool,
    /// Testing: with the environment variable [`CANCEL_AT_START`] set, the
    /// first task that starts stepping cancels the run (as Ctrl-C would),
    /// so a test sees every check that precedes simulation without paying
    /// for the simulation.
    cancel_at_start: bool,
}

/// The environment variable of [`Bars`]' test hook.
pub const CANCEL_AT_START: &str = "DFACS_TEST_CANCEL_AT_START";

impl Bars {
    /// Bars on stderr unless `quiet` or stderr is not a terminal.
    pub fn new(quiet: bool) -> Bars {
        let target = if quiet || !std::io::stderr().is_terminal() {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        };
        Bars {
            bars: MultiProgress::with_draw_target(target),
            tasks: Mutex::new(HashMap::new()),
            quiet,
            cancel_at_start: std::env::var_os(CANCEL_AT_START).is_some(),
        }
    }
}

impl Observer for Bars {
    fn started(&self, task: &str, total: u64) {
        if self.cancel_at_start {
            cancel_token().cancel();
        }
        let bar = self.bars.add(ProgressBar::new(total));
        bar.set_style(
            ProgressStyle::with_template("{prefix:>17} [{bar:40}] {pos}/{len} eta {eta}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        bar.set_prefix(task.to_string());
        self.tasks
            .lock()
            .expect("progress lock")
            .insert(task.to_string(), bar);
    }

    fn advanced(&self, task: &str, done: u64) {
        if let Some(bar) = self.tasks.lock().expect("progress lock").get(task) {
            bar.set_position(done);
        }
    }

    fn finished(&self, task: &str) {
        if let Some(bar) = self.tasks.lock().expect("progress lock").remove(task) {
            bar.finish_and_clear();
        }
    }

    fn note(&self, message: &str) {
        if !self.quiet {
            eprintln!("{}", flags_in(message));
        }
    }
}

/// The closing summary of a run on stderr (unless `quiet`, and whether or
/// not stderr is a terminal): `headline` lines, then the files in `out`
/// with their total size.
pub fn print_done(out: &std::path::Path, headline: &[String], quiet: bool) {
    if quiet {
        return;
    }
    for line in headline {
        eprintln!("{line}");
    }
    let mut files: Vec<(String, u64)> = std::fs::read_dir(out)
        .map(|dir| {
            dir.filter_map(|e| e.ok())
                .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
                .map(|e| {
                    let size = e.metadata().map_or(0, |m| m.len());
                    (e.file_name().to_string_lossy().into_owned(), size)
                })
                .filter(|(name, _)| !name.starts_with('.'))
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    let total: u64 = files.iter().map(|f| f.1).sum();
    let names: Vec<&str> = files.iter().map(|f| f.0.as_str()).collect();
    eprintln!(
        "{}: {} files, {:.1} MB: {}",
        out.display(),
        files.len(),
        total as f64 / 1e6,
        names.join(", ")
    );
}

/// `--field-name` of a config field.
fn flag(field: &str) -> String {
    format!("--{}", field.replace('_', "-"))
}

/// A library message with the settings it names (in backticks:
/// `` `overwrite` ``) as their flags (`` `--overwrite` ``).
pub fn flags_in(message: &str) -> String {
    let mut out = String::new();
    let mut parts = message.split('`');
    if let Some(first) = parts.next() {
        out.push_str(first);
    }
    for (k, part) in parts.enumerate() {
        out.push('`');
        // The settings the library's messages name (a scheme's name,
        // `simple`, stays as it is).
        const FIELDS: [&str; 14] = [
            "allow_partial",
            "array",
            "freq_max_hz",
            "freq_min_hz",
            "include_settling",
            "log_realizations",
            "log_rate_hz",
            "only",
            "out",
            "overwrite",
            "points",
            "realizations",
            "resume",
            "shard",
        ];
        let is_field = k % 2 == 0 && FIELDS.contains(&part);
        out.push_str(&if is_field {
            flag(part)
        } else {
            part.to_string()
        });
    }
    out
}

/// A library error as the command line reports it: a refused setting
/// names its flag (`--points 1: ...` for the `points` field), the output
/// folder is `--out`; every other error reads as the library says it.
pub fn describe(err: &(dyn std::error::Error + 'static)) -> String {
    use dfacs::experiments::ExperimentError;
    use dfacs::montecarlo::MonteCarloError;
    use dfacs::output::OutputError;
    use dfacs::reproduce::ClaimsError;

    fn setting(field: &str, value: &Option<String>, message: &str) -> String {
        let value = value.as_ref().map(|v| format!(" {v}")).unwrap_or_default();
        format!("{}{value}: {}", flag(field), flags_in(message))
    }
    fn output(e: &OutputError) -> Option<String> {
        Some(match e {
            OutputError::Folder { dir, what, .. } => format!("--out {}: {what}", dir.display()),
            OutputError::Locked { dir, owner } => format!(
                "--out {}: another dfacs run ({owner}) is writing there: wait for it or choose \
                 another folder",
                dir.display()
            ),
            OutputError::Foreign {
                dir,
                holder: Some(o),
                kind,
            } => format!(
                "--out {}: the folder holds the results of `{o}`: expected an empty folder or \
                 one of `{kind}` (pass --overwrite to replace them: the files dfacs wrote there \
                 are removed first)",
                dir.display()
            ),
            OutputError::Foreign {
                dir,
                holder: None,
                kind,
            } => format!(
                "--out {}: the folder holds a summary.json that is not an experiment's: \
                 expected an empty folder or one of `{kind}` (pass --overwrite to write over it)",
                dir.display()
            ),
            _ => return None,
        })
    }
    fn experiment(e: &ExperimentError) -> Option<String> {
        match e {
            ExperimentError::Setting(s) => Some(setting(s.field, &s.value, &s.message)),
            ExperimentError::Output(o) => output(o),
            _ => None,
        }
    }
    fn campaign(e: &MonteCarloError) -> Option<String> {
        match e {
            MonteCarloError::Setting(s) => Some(setting(s.field, &s.value, &s.message)),
            MonteCarloError::Experiment(x) => experiment(x),
            MonteCarloError::Output(o) => output(o),
            MonteCarloError::Incomplete(m) | MonteCarloError::Interrupted(m) => Some(flags_in(m)),
            _ => None,
        }
    }
    let cli = if let Some(s) = err.downcast_ref::<dfacs::output::error::Setting>() {
        Some(setting(s.field, &s.value, &s.message))
    } else if let Some(e) = err.downcast_ref::<ExperimentError>() {
        experiment(e)
    } else if let Some(e) = err.downcast_ref::<MonteCarloError>() {
        campaign(e)
    } else if let Some(e) = err.downcast_ref::<OutputError>() {
        output(e)
    } else if let Some(e) = err.downcast_ref::<ClaimsError>() {
        match e {
            ClaimsError::Experiment(x) => experiment(x),
            ClaimsError::MonteCarlo(x) => campaign(x),
            ClaimsError::Output(o) => output(o),
            ClaimsError::Setting(s) => Some(setting(s.field, &s.value, &s.message)),
            _ => None,
        }
    } else {
        None
    };
    cli.unwrap_or_else(|| err.to_string())
}

/// Exit status of a command that failed with `err`: [`EXIT_INCOMPLETE`]
/// for a merge that lacks realisations, [`EXIT_INTERRUPTED`] for a run
/// stopped by SIGINT or SIGTERM (its files complete and marked so), 1 for
/// every other error.
pub fn exit_status(err: &anyhow::Error) -> u8 {
    use dfacs::experiments::ExperimentError;
    use dfacs::montecarlo::MonteCarloError;
    use dfacs::reproduce::ClaimsError;

    fn campaign(e: &MonteCarloError) -> Option<u8> {
        match e {
            MonteCarloError::Interrupted(_) => Some(EXIT_INTERRUPTED),
            MonteCarloError::Incomplete(_) => Some(EXIT_INCOMPLETE),
            MonteCarloError::Experiment(x) if x.is_interrupted() => Some(EXIT_INTERRUPTED),
            _ => None,
        }
    }
    // Wrapped errors are transparent: each layer is looked into by type.
    let of = |e: &(dyn std::error::Error + 'static)| -> Option<u8> {
        if let Some(x) = e.downcast_ref::<ExperimentError>() {
            return x.is_interrupted().then_some(EXIT_INTERRUPTED);
        }
        if let Some(m) = e.downcast_ref::<MonteCarloError>() {
            return campaign(m);
        }
        match e.downcast_ref::<ClaimsError>()? {
            ClaimsError::Experiment(x) => x.is_interrupted().then_some(EXIT_INTERRUPTED),
            ClaimsError::MonteCarlo(m) => campaign(m),
            _ => None,
        }
    };
    err.chain().find_map(of).unwrap_or(1)
}

/// Exit status of `dfacs merge` when realisations are missing (nothing
/// written without `--allow-partial`).
pub const EXIT_INCOMPLETE: u8 = 3;

/// Exit status of a run stopped by SIGINT or SIGTERM: what it wrote is
/// complete and marked partial or interrupted (`--resume` continues a
/// campaign). 75 is `EX_TEMPFAIL` of sysexits.h: try again later.
pub const EXIT_INTERRUPTED: u8 = 75;
