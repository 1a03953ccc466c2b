//! MCAP logs of chosen realisations (`--log-realizations`): the realisation
//! is stepped again on its own (the structured stepper's lanes never
//! interact, so its states are the same bits as in its batch) with the
//! experiments' topics, at
//! `--log-rate-hz`, into `realization-<i>.mcap`.

use std::path::{Path, PathBuf};

use anyhow::Result;
use dfacs_dynamics::{ClosedLoop, OutputSink, Stepper};
use dfacs_geometry::{Command, SensorChannel, TmAxis};
use dfacs_scenario::Scenario;
use nalgebra::DMatrix;

use super::work::{batch_drive, GeneratorCache, TimeSettings};
use crate::mcap_log::{LogMeta, McapLog, StepRecord};

/// The logged outputs, topic by topic, and their indices in the selection.
fn layout() -> (Vec<String>, Vec<std::ops::Range<usize>>) {
    let mut names: Vec<String> = Vec::new();
    let mut groups = Vec::new();
    let mut take = |list: Vec<String>| {
        let start = names.len();
        names.extend(list);
        groups.push(start..names.len());
    };
    take(Command::ALL.iter().map(|c| c.label().to_string()).collect());
    for k in 1..=2 {
        take(
            TmAxis::ALL
                .iter()
                .map(|a| format!("tm{k}_{}", a.label()))
                .collect(),
        );
    }
    take(["sc_Theta", "sc_H", "sc_Phi"].map(String::from).to_vec());
    take(
        SensorChannel::ALL
            .iter()
            .map(|c| c.label().to_string())
            .collect(),
    );
    take(
        dfacs_dynamics::LOOPS
            .iter()
            .map(|(c, _)| format!("ctrl_{c}"))
            .collect(),
    );
    (names, groups)
}

struct LogSink {
    log: Option<McapLog>,
    /// (slot in the injections topic, amplitude, frequency) of each sine.
    sines: Vec<(usize, f64, f64)>,
    groups: Vec<std::ops::Range<usize>>,
    decimation: u64,
    dt_s: f64,
    scratch: Vec<Vec<f64>>,
    error: Option<anyhow::Error>,
}

impl OutputSink for LogSink {
    fn accept(&mut self, step: u64, y: &DMatrix<f64>) {
        if step % self.decimation != 0 || self.error.is_some() {
            return;
        }
        for (buf, g) in self.scratch.iter_mut().zip(&self.groups) {
            buf.clear();
            buf.extend(g.clone().map(|i| y[(i, 0)]));
        }
        let t = step as f64 * self.dt_s;
        let inj = &mut self.scratch[6];
        inj.iter_mut().for_each(|v| *v = 0.0);
        for &(k, amplitude, freq_hz) in &self.sines {
            inj[k] += amplitude * (std::f64::consts::TAU * freq_hz * t).sin();
        }
        let s = &self.scratch;
        let record = StepRecord {
            commands: &s[0],
            tm1: &s[1],
            tm2: &s[2],
            spacecraft: &s[3],
            sensors: &s[4],
            control_errors: &s[5],
            injections: &s[6],
        };
        let time_ns = (step as u128 * (self.dt_s * 1e9).round() as u128) as u64;
        if let Some(log) = self.log.as_mut() {
            if let Err(e) = log.write_step(step, time_ns, &record) {
                self.error = Some(e);
            }
        }
    }
}

/// Writes `dir/realization-<index>.mcap`: the whole noise run (settling
/// included) of one realisation.
#[allow(clippy::too_many_arguments)]
pub fn write_log(
    dir: &Path,
    index: u64,
    scenario: &Scenario,
    cl: &ClosedLoop,
    settings: &TimeSettings,
    cache: &GeneratorCache,
    log_rate_hz: f64,
) -> Result<PathBuf> {
    let fs = scenario.simulation.dfacs_rate_hz;
    let settle = settings.settle_steps(scenario);
    let applied = settings.sines(scenario);
    let (names, groups) = layout();
    let meta = LogMeta {
        experiment: format!("montecarlo realisation {index}"),
        scheme: cl.scheme.name().to_string(),
        seed: settings.seed,
        scenario_name: scenario.name.clone(),
        scenario_hash: crate::experiments::scenario_hash(&scenario.text),
        dfacs_version: env!("CARGO_PKG_VERSION").to_string(),
    };
    let path = dir.join(format!("realization-{index}.mcap"));
    let log = McapLog::create(
        &path,
        &meta,
        &format!("realization-{index}.toml"),
        &scenario.text,
    )?;
    let slots = crate::mcap_log::INJECTION_LABELS;
    let sines = applied
        .iter()
        .filter_map(|(input, a, f)| slots.iter().position(|n| n == input).map(|k| (k, *a, *f)))
        .collect();
    let mut sink = LogSink {
        log: Some(log),
        sines,
        groups,
        decimation: ((fs / log_rate_hz).round() as u64).max(1),
        dt_s: scenario.simulation.dt_s,
        scratch: vec![Vec::new(); 6],
        error: None,
    };
    sink.scratch.push(vec![0.0; slots.len()]);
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
    if let Some(e) = sink.error {
        return Err(e);
    }
    sink.log.take().expect("the log").finish()
}
