//! What every experiment shares: its run configuration, the observer that
//! hears its progress, the cancellation token, and the one stepping loop
//! that runs a loop in chunks between progress reports and cancellation
//! checks.

use std::path::PathBuf;

use crate::error::{ExperimentError, Result};
use dfacs_dynamics::{InputSource, OutputSink, Stepper};
use dfacs_geometry::{shown, SchemeKind};
pub use dfacs_output::mcap::LogCompression;

/// Steps between two progress reports and cancellation checks.
pub const CHUNK_STEPS: u64 = 10_000;

/// The cancellation token of a run (checked between chunks of steps, and
/// inside every stepper run of a [`Cancel::watch`]).
pub use dfacs_dynamics::Cancel;

/// Hears a run's progress: one task per scheme run (named by the scheme)
/// or per campaign. Called from worker threads, hence `Sync`; every method
/// defaults to doing nothing.
pub trait Observer: Sync {
    /// A task of `total` units (steps, realisations) starts.
    fn started(&self, task: &str, total: u64) {
        let _ = (task, total);
    }
    /// `done` units of `task` are done.
    fn advanced(&self, task: &str, done: u64) {
        let _ = (task, done);
    }
    /// `task` ended (completed, cancelled or failed).
    fn finished(&self, task: &str) {
        let _ = task;
    }
    /// A stage of a longer job begins (`E1 force-injection ...`).
    fn note(&self, message: &str) {
        let _ = message;
    }
}

/// An observer that ignores everything.
#[derive(Clone, Copy, Debug, Default)]
pub struct Silent;

impl Observer for Silent {}

/// How an experiment runs: where it writes (if anywhere), which schemes,
/// how many threads, the log rate. Everything physical (run length, seed,
/// sines, geometry) is the scenario's: change it with
/// [`Scenario::with_overrides`](dfacs_scenario::Scenario::with_overrides),
/// so the files record the run that happened.
#[derive(Clone, Debug, Default)]
pub struct RunConfig {
    /// Output directory (created if missing, checked writable before any
    /// simulation); `None` (the default): the experiment runs in memory,
    /// writes nothing (no log, no CSV, no figure) and returns its report.
    pub out: Option<PathBuf>,
    /// Schemes to run (default: the experiment's).
    pub schemes: Option<Vec<SchemeKind>>,
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
    /// Rate of the MCAP logs, Hz, dividing the loop rate (`None`: 1 Hz, or
    /// the loop rate over the smallest integer that brings it to 1 Hz or
    /// below).
    pub log_rate_hz: Option<f64>,
    /// How the MCAP logs' chunks are compressed (zstd by default).
    pub log_compression: LogCompression,
    /// Stops the run between chunks; the files are finished marked interrupted.
    pub cancel: Cancel,
    /// Write into a folder that holds another experiment's results.
    pub overwrite: bool,
    /// Leave out the MCAP logs and their Foxglove layout, the largest
    /// files of a run (a 100 000 s run's logs are tens of MB per scheme);
    /// the CSVs, figures and summary.json are written as always.
    pub skip_logs: bool,
}

impl RunConfig {
    /// The folder the run's MCAP logs go into: `out`, unless there is
    /// none or the logs are skipped.
    pub fn log_dir(&self) -> Option<&std::path::Path> {
        self.out.as_deref().filter(|_| !self.skip_logs)
    }

    /// The scenario's defaults, 1 Hz logs, into `out`.
    pub fn new(out: impl Into<PathBuf>) -> RunConfig {
        RunConfig {
            out: Some(out.into()),
            ..RunConfig::default()
        }
    }

    /// Locks `out` for the run `experiment` (created if missing, checked
    /// writable; a folder another run holds, or one holding another
    /// experiment's results without `overwrite`, is refused) and removes
    /// the files earlier runs wrote there; nothing without `out`.
    pub fn open_out(&self, experiment: &str) -> Result<Option<dfacs_output::RunDir>> {
        Ok(self
            .out
            .as_deref()
            .map(|dir| dfacs_output::open_run_dir(dir, experiment, self.overwrite))
            .transpose()?)
    }

    /// Where the run's files go, described for messages (`memory` without `out`).
    pub fn where_to(&self) -> String {
        self.out
            .as_deref()
            .map_or("memory (nothing written)".to_string(), |d| {
                d.display().to_string()
            })
    }

    /// The worker pool of `threads` threads (all cores by default).
    pub fn pool(&self) -> Result<rayon::ThreadPool> {
        pool(self.threads)
    }

    /// The log decimation (loop steps per logged step) at the loop rate
    /// `fs_hz` ([`log_decimation`]).
    pub fn decimation(&self, fs_hz: f64) -> Result<u64> {
        log_decimation(self.log_rate_hz, fs_hz)
    }

    /// The schemes to run: `config.schemes`, or `default`; the same scheme
    /// twice is refused (two runs would write one log).
    pub fn schemes_or(&self, default: &[SchemeKind]) -> Result<Vec<SchemeKind>> {
        let schemes = self.schemes.clone().unwrap_or_else(|| default.to_vec());
        for (i, k) in schemes.iter().enumerate() {
            if schemes[..i].contains(k) {
                return Err(ExperimentError::Setting(
                    dfacs_output::error::Setting::field(
                        "schemes",
                        format!("`{}` is listed twice", k.name()),
                    ),
                ));
            }
        }
        if schemes.is_empty() {
            return Err(ExperimentError::Setting(
                dfacs_output::error::Setting::field("schemes", "expected at least one scheme"),
            ));
        }
        Ok(schemes)
    }
}

/// Most worker threads (`--threads`): a thread per core is what pays; far
/// more only costs memory and start-up.
pub const MAX_THREADS: usize = 1024;

/// `--threads`: at most [`MAX_THREADS`]; the count to give rayon (0: one
/// per core, also for `None`).
pub fn check_threads(threads: Option<usize>) -> Result<usize> {
    let n = threads.unwrap_or(0);
    if n > MAX_THREADS {
        return Err(ExperimentError::setting(
            "threads",
            n,
            format!("expected at most {MAX_THREADS} (0 or none: one per core)"),
        ));
    }
    Ok(n)
}

/// A worker pool of `threads` threads (`None` or 0: one per core), at most
/// [`MAX_THREADS`].
pub fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(check_threads(threads)?)
        .build()
        .map_err(ExperimentError::from)
}

pub use dfacs_scenario::MAX_FREQUENCY_POINTS;

/// Lowest frequency of a frequency-domain grid, Hz (an 11.6-day period:
/// four decades below the LISA band).
pub const MIN_GRID_FREQ_HZ: f64 = 1e-6;

/// `n` log-spaced frequencies from `lo` to `hi`, both included:
/// `lo (hi/lo)^(k/(n-1))`, the grid of every exact budget and response
/// (one point: their geometric mean).
pub fn log_grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![(lo * hi).sqrt()];
    }
    (0..n)
        .map(|k| lo * (hi / lo).powf(k as f64 / (n - 1) as f64))
        .collect()
}

/// `--points`: at least 2, at most [`MAX_FREQUENCY_POINTS`].
pub fn check_points(points: usize) -> Result<()> {
    if !(2..=MAX_FREQUENCY_POINTS).contains(&points) {
        return Err(ExperimentError::setting(
            "points",
            points,
            format!("expected between 2 and {MAX_FREQUENCY_POINTS}"),
        ));
    }
    Ok(())
}

/// Loop steps per logged step for a log at `log_rate_hz` of a loop at
/// `fs_hz`: the log rate must divide the loop rate (a log cannot be faster
/// than the loop, nor keep every 2.5th step) and be at least 1e-6 Hz.
/// `None`: 1 Hz, or the loop rate over the smallest integer that brings it
/// to 1 Hz or below.
pub fn log_decimation(log_rate_hz: Option<f64>, fs_hz: f64) -> Result<u64> {
    let Some(rate) = log_rate_hz else {
        return Ok(fs_hz.ceil().max(1.0) as u64);
    };
    let ratio = fs_hz / rate;
    // Below 1e-6 Hz (a message every 11.6 days) a log is empty.
    if !(rate.is_finite() && rate >= 1e-6 && ratio >= 1.0 - 1e-9) {
        return Err(ExperimentError::setting(
            "log_rate_hz",
            shown(rate),
            format!(
                "expected a rate of at least 1e-6 Hz and at most the loop rate, {} Hz",
                shown(fs_hz)
            ),
        ));
    }
    if (ratio - ratio.round()).abs() > 1e-9 * ratio {
        return Err(ExperimentError::setting(
            "log_rate_hz",
            shown(rate),
            format!(
                "expected a rate that divides the loop rate {0} Hz (e.g. {0}, {1}, {2} Hz)",
                shown(fs_hz),
                shown(fs_hz / 10.0),
                shown(fs_hz / 100.0)
            ),
        ));
    }
    Ok(ratio.round().max(1.0) as u64)
}

/// Refuses a run whose series would need more than the memory available
/// (`MemAvailable` of /proc/meminfo, 16 GiB where it cannot be read),
/// before anything is allocated: `bytes` of `what`.
pub fn check_memory(bytes: f64, what: &str) -> Result<()> {
    let available = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|m| {
            m.lines()
                .find(|l| l.starts_with("MemAvailable:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<f64>().ok())
        })
        .map_or(16.0 * (1u64 << 30) as f64, |kb| kb * 1024.0);
    if !(bytes.is_finite() && bytes <= available) {
        return Err(ExperimentError::Memory {
            what: what.to_string(),
            needed_bytes: bytes,
            available_bytes: available,
        });
    }
    Ok(())
}

/// Runs `steps` steps in chunks of [`CHUNK_STEPS`], reporting progress of
/// `task` to `observer` after each and checking `cancel` (when given)
/// before each. Returns whether the run was cancelled; a sink's error or a
/// non-finite output stops it with an error.
pub fn step_in_chunks(
    stepper: &mut Stepper,
    steps: u64,
    source: &mut impl InputSource,
    sink: &mut impl OutputSink,
    (task, observer): (&str, &dyn Observer),
    cancel: Option<&Cancel>,
) -> Result<bool> {
    observer.started(task, steps);
    let mut done = 0;
    let mut cancelled = false;
    let result = loop {
        if done >= steps {
            break Ok(());
        }
        if cancel.is_some_and(Cancel::is_cancelled) {
            cancelled = true;
            break Ok(());
        }
        let n = CHUNK_STEPS.min(steps - done);
        if let Err(e) = stepper.run(n, source, sink) {
            break Err(e);
        }
        done += n;
        observer.advanced(task, done);
    };
    observer.finished(task);
    result?;
    Ok(cancelled)
}
