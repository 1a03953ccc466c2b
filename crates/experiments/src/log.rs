//! The one MCAP step logger of every run (experiments and campaign
//! realisations): a stepper's selected outputs become the seven topics of
//! [`dfacs_output::mcap`], at one step in `decimation`.
//!
//! The stepper's selection must start with [`logged_outputs`] (69 outputs
//! in topic order: commands, TM1, TM2, S/C attitude, sensors, control
//! errors); the injections topic is computed from the run's sines, which
//! enter the loop as inputs, not outputs.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use dfacs_dynamics::{ClosedLoop, ScenarioDrive};
use dfacs_geometry::{Command, SensorChannel, TmAxis};
use dfacs_output::mcap::{LogMeta, McapLog, StepRecord, TOPICS};
use dfacs_scenario::Scenario;
use nalgebra::DMatrix;

/// The closed-loop outputs every log records, in topic order (the first
/// six topics of [`TOPICS`]).
pub fn logged_outputs() -> Vec<String> {
    let mut names: Vec<String> = Command::ALL.iter().map(|c| c.label().to_string()).collect();
    for k in 1..=2 {
        names.extend(TmAxis::ALL.iter().map(|a| format!("tm{k}_{}", a.label())));
    }
    names.extend(["sc_Theta", "sc_H", "sc_Phi"].map(String::from));
    names.extend(SensorChannel::ALL.iter().map(|c| c.label().to_string()));
    names.extend(
        dfacs_dynamics::LOOPS
            .iter()
            .map(|(c, _)| format!("ctrl_{c}")),
    );
    names
}

/// The `dfacs` metadata of a run's log: the experiment, scheme, the
/// scenario's seed, name and hash.
pub fn log_meta(experiment: &str, scheme: &str, seed: u64, scenario: &Scenario) -> LogMeta {
    LogMeta {
        experiment: experiment.to_string(),
        scheme: scheme.to_string(),
        seed,
        scenario_name: scenario.name.clone(),
        scenario_hash: scenario.hash(),
        scenario_overrides: scenario.overrides.clone(),
        dfacs_version: env!("CARGO_PKG_VERSION").to_string(),
    }
}

/// An open step log (column 0 of the stepper's outputs).
pub struct StepLog {
    log: McapLog,
    path: PathBuf,
    /// Input indices of the injections topic (`inj_*` then `guidance_*`).
    injection_inputs: Vec<usize>,
    /// (input index, amplitude, frequency) of every sine of the run.
    sines: Vec<(usize, f64, f64)>,
    decimation: u64,
    dt_s: f64,
    scratch: [Vec<f64>; 7],
}

impl StepLog {
    /// Opens `path` (as `<path>.partial` until finished) with `meta` and the
    /// scenario attached as `attachment_name`; logs one step in
    /// `decimation` of `cl`, whose `sines` (input index, amplitude, Hz)
    /// fill the injections topic.
    pub fn create(
        path: &Path,
        meta: &LogMeta,
        (attachment_name, scenario_text): (&str, &str),
        cl: &ClosedLoop,
        decimation: u64,
        sines: Vec<(usize, f64, f64)>,
    ) -> Result<StepLog> {
        let mut injection_inputs = Vec::new();
        for c in Command::ALL {
            injection_inputs.push(cl.input(&format!("inj_{c}"))?);
        }
        for a in ["Theta", "H", "Phi"] {
            injection_inputs.push(cl.input(&format!("guidance_{a}"))?);
        }
        let log = McapLog::create(path, meta, attachment_name, scenario_text)
            .with_context(|| format!("creating {}", path.display()))?;
        Ok(StepLog {
            log,
            path: path.to_owned(),
            injection_inputs,
            sines,
            decimation: decimation.max(1),
            dt_s: cl.dt_s,
            scratch: Default::default(),
        })
    }

    /// The log of one scheme's run of `experiment` in `out`:
    /// `<out>/<scheme>.mcap`, the scenario attached, the sines of `drive`
    /// in the injections topic, one step in `decimation`.
    pub fn for_run(
        out: &Path,
        experiment: &str,
        (cl, scenario): (&ClosedLoop, &Scenario),
        drive: &ScenarioDrive,
        decimation: u64,
    ) -> Result<StepLog> {
        let scheme = cl.scheme.name();
        let meta = log_meta(experiment, scheme, scenario.simulation.seed, scenario);
        let sines = drive
            .sines()
            .iter()
            .map(|s| (s.input, s.amplitude, s.freq_hz))
            .collect();
        StepLog::create(
            &out.join(format!("{scheme}.mcap")),
            &meta,
            (&scenario.attachment_name(), &scenario.text),
            cl,
            decimation,
            sines,
        )
    }

    /// Logs step `step` if it falls on the log rate; `y`'s column 0 starts
    /// with [`logged_outputs`].
    pub fn record(&mut self, step: u64, y: &DMatrix<f64>) -> Result<()> {
        if !step.is_multiple_of(self.decimation) {
            return Ok(());
        }
        let mut start = 0;
        for (buf, (_, _, labels)) in self.scratch.iter_mut().zip(&TOPICS[..6]) {
            buf.clear();
            buf.extend((start..start + labels.len()).map(|i| y[(i, 0)]));
            start += labels.len();
        }
        let t = step as f64 * self.dt_s;
        let inj = &mut self.scratch[6];
        inj.clear();
        inj.resize(self.injection_inputs.len(), 0.0);
        for &(input, amplitude, freq) in &self.sines {
            if let Some(k) = self.injection_inputs.iter().position(|&i| i == input) {
                inj[k] += amplitude * (std::f64::consts::TAU * freq * t).sin();
            }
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
        self.log
            .write_step(step, time_ns, &record)
            .with_context(|| format!("writing {}", self.path.display()))
    }

    /// Finishes the log under its final name, its status `interrupted` or
    /// `complete`; returns the path.
    pub fn finish(self, interrupted: bool) -> Result<PathBuf> {
        if interrupted {
            self.log.finish_interrupted()
        } else {
            self.log.finish()
        }
    }
}
