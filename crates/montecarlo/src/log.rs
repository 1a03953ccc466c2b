//! MCAP logs of chosen realisations (`--log-realizations`): the realisation
//! is stepped again on its own (the structured stepper's lanes never
//! interact, so its states are the same bits as in its batch) with the
//! experiments' topics, at
//! `--log-rate-hz`, into `realization-<i>.mcap`.

use std::path::{Path, PathBuf};

use crate::error::Result;
use dfacs_dynamics::{ClosedLoop, OutputSink, SinkError, Stepper};
use dfacs_experiments::log::{log_meta, logged_outputs, write_layout, StepLog};
use dfacs_experiments::run::LogCompression;
use dfacs_scenario::Scenario;
use nalgebra::DMatrix;

use super::work::{batch_drive, GeneratorCache, TimeSettings};

/// Logs every step at the log rate.
struct LogSink(StepLog);

impl OutputSink for LogSink {
    fn accept(&mut self, step: u64, y: &DMatrix<f64>) -> Result<(), SinkError> {
        self.0
            .record(step, y)
            .map_err(|e| SinkError::new(dfacs_experiments::full_message(&e)))
    }
}

/// Writes `dir/realization-<index>.mcap`: the whole noise run (settling
/// included) of one realisation, at `log_rate_hz` (see
/// `dfacs_experiments::run::log_decimation`), compressed as `compression`.
#[allow(clippy::too_many_arguments)]
pub fn write_log(
    dir: &Path,
    index: u64,
    scenario: &Scenario,
    cl: &ClosedLoop,
    settings: &TimeSettings,
    cache: &GeneratorCache,
    (log_rate_hz, compression): (Option<f64>, LogCompression),
) -> Result<PathBuf> {
    let fs = scenario.simulation().dfacs_rate_hz;
    let settle = settings.settle_steps(scenario);
    let applied = settings.sines(scenario);
    let names = logged_outputs();
    let decimation = dfacs_experiments::run::log_decimation(log_rate_hz, fs)?;
    let meta = log_meta(
        &format!("montecarlo realisation {index}"),
        cl.scheme.name(),
        settings.seed,
        scenario,
        (settle as f64 / fs, settings.steps as f64 / fs),
        (decimation, compression),
    )?;
    let injected: Vec<&str> = applied.iter().map(|(input, _, _)| input.as_ref()).collect();
    write_layout(dir, &injected)?;
    let path = dir.join(format!("realization-{index}.mcap"));
    let sines = applied
        .iter()
        .filter_map(|(input, a, f)| cl.input(input).ok().map(|i| (i, *a, *f)))
        .collect();
    let log = StepLog::create(
        &path,
        &meta,
        (&format!("realization-{index}.toml"), scenario.text()),
        cl,
        decimation,
        sines,
    )?;
    let mut sink = LogSink(log);
    let mut drive = batch_drive(
        cl,
        &[(index, scenario)],
        &[applied],
        settings.seed,
        settings.degraded,
        cache,
    )?;
    let selected: Vec<&str> = names.iter().map(String::as_str).collect();
    // Stepped as in the campaign, so the states are the campaign's bits.
    let mut stepper = Stepper::new(cl, &selected, 1)?;
    stepper.run(settle + settings.steps, &mut drive, &mut sink)?;
    Ok(sink.0.finish(false)?)
}
