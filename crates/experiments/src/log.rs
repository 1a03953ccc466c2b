//! The one MCAP step logger of every run (experiments and campaign
//! realisations): a stepper's selected outputs become the seven topics of
//! [`dfacs_output::mcap`], at one sample in `decimation` loop steps.
//!
//! Every step goes through a [`Decimator`] (anti-alias FIR cascade, delay
//! compensated) before it is logged, so a spectrum of a logged field is the
//! loop's spectrum below 0.3x the log rate and nothing above the log's
//! Nyquist frequency folds in; a log at the loop rate holds the raw samples.
//! Sample `q` is the filtered loop at step `q * decimation`, stamped with
//! that step's time. The filter needs the steps after a sample: a log ends
//! its delay before the run does.
//!
//! The stepper's selection must start with [`logged_outputs`] (69 outputs
//! in topic order: commands, TM1, TM2, S/C attitude, sensors, control
//! errors); the injections topic is computed from the run's sines, which
//! enter the loop as inputs, not outputs.

use std::path::{Path, PathBuf};

use crate::error::{Context, ExperimentError, Result};
use dfacs_dynamics::{ClosedLoop, ScenarioDrive};
use dfacs_geometry::{Command, SensorChannel, TmAxis};
use dfacs_noise::decimate::{PASSBAND_FRACTION, STOPBAND_FRACTION};
use dfacs_noise::Decimator;
use dfacs_output::mcap::foxglove_pb::log::Level;
use dfacs_output::mcap::{LogCompression, LogMeta, LogSampling, McapLog, StepRecord, TOPICS};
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
/// scenario's seed, name and hash, the settling and analysed durations (s)
/// and the sampling of a log at one sample in `decimation` loop steps,
/// its chunks compressed as `compression`.
pub fn log_meta(
    experiment: &str,
    scheme: &str,
    seed: u64,
    scenario: &Scenario,
    (settling_s, duration_s): (f64, f64),
    (decimation, compression): (u64, LogCompression),
) -> Result<LogMeta> {
    let dt_s = 1.0 / scenario.simulation().dfacs_rate_hz;
    Ok(LogMeta {
        experiment: experiment.to_string(),
        scheme: scheme.to_string(),
        seed,
        scenario_name: scenario.name().to_string(),
        scenario_hash: scenario.hash(),
        scenario_overrides: scenario
            .overrides()
            .iter()
            .map(ToString::to_string)
            .collect(),
        dfacs_version: env!("CARGO_PKG_VERSION").to_string(),
        settling_s,
        duration_s,
        sampling: sampling(dt_s, &log_decimator(decimation)?),
        compression,
    })
}

/// The decimator of a log at one sample in `decimation` steps, over the
/// 90 logged values of a step.
fn log_decimator(decimation: u64) -> Result<Decimator> {
    let channels = TOPICS.iter().map(|(_, _, l)| l.len()).sum();
    Decimator::new(decimation.max(1), channels).context("log decimation")
}

/// How `decimator` samples a loop of step `dt_s`.
fn sampling(dt_s: f64, decimator: &Decimator) -> LogSampling {
    let r = decimator.factor();
    if r == 1 {
        return LogSampling::raw(dt_s);
    }
    let log_rate_hz = 1.0 / (dt_s * r as f64);
    LogSampling {
        dt_s,
        log_rate_hz,
        filter: decimator.describe(),
        band_hz: Some((
            PASSBAND_FRACTION * log_rate_hz,
            STOPBAND_FRACTION * log_rate_hz,
        )),
        delay_s: decimator.delay_samples() as f64 * dt_s,
    }
}

/// Writes `dir/foxglove-layout.json`, the Foxglove layout that opens any log
/// of the folder ([`dfacs_output::foxglove`]) of a run injecting sines on
/// the inputs `injected`; once per run, before its logs (schemes run in
/// parallel).
pub fn write_layout(dir: &Path, injected: &[&str]) -> Result<()> {
    let layout = dir.join(dfacs_output::foxglove::LAYOUT_FILE);
    Ok(dfacs_output::write_whole(
        &layout,
        dfacs_output::foxglove::layout_text(injected).as_bytes(),
    )?)
}

/// The simulation time of loop step `step` of a loop of step `dt_s`,
/// integer ns (exact, and strictly increasing in `step`).
fn step_time_ns(step: u64, dt_s: f64) -> u64 {
    (step as u128 * (dt_s * 1e9).round() as u128) as u64
}

/// An open step log (column 0 of the stepper's outputs).
pub struct StepLog {
    log: McapLog,
    path: PathBuf,
    /// (slot in the injections topic, amplitude, frequency) of every sine
    /// of the run that drives an injection or guidance input, found once
    /// here rather than at every step.
    sines: Vec<(usize, f64, f64)>,
    decimator: Decimator,
    dt_s: f64,
    /// The step `record` expects next (steps come one by one from 0).
    next_step: u64,
    /// The 90 values of one step, in topic order.
    frame: Vec<f64>,
    /// Settling time, ns, and whether its event is written.
    settling: (u64, bool),
}

impl StepLog {
    /// Opens `path` (as `<path>.partial` until finished) with `meta` and the
    /// scenario attached as `attachment_name`; logs one sample in
    /// `decimation` steps of `cl` (filtered), whose `sines` (input index,
    /// amplitude, Hz) fill the injections topic. `meta.sampling` is set
    /// from `decimation`.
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
        let decimator = log_decimator(decimation)?;
        let meta = LogMeta {
            sampling: sampling(cl.dt_s, &decimator),
            ..meta.clone()
        };
        let mut log = McapLog::create(path, &meta, attachment_name, scenario_text)
            .with_context(|| format!("creating {}", path.display()))?;
        let s = &meta.sampling;
        log.write_event(
            0,
            Level::Info,
            &format!(
                "{} starts: scheme {}, seed {}, scenario {} ({}); loop {} Hz, logged at {} Hz, \
                 filter: {}",
                meta.experiment,
                meta.scheme,
                meta.seed,
                meta.scenario_name,
                meta.scenario_hash,
                1.0 / s.dt_s,
                s.log_rate_hz,
                s.filter
            ),
        )
        .with_context(|| format!("writing {}", path.display()))?;
        let sines = sines
            .into_iter()
            .filter_map(|(input, amplitude, freq)| {
                let slot = injection_inputs.iter().position(|&i| i == input)?;
                Some((slot, amplitude, freq))
            })
            .collect();
        Ok(StepLog {
            log,
            path: path.to_owned(),
            sines,
            frame: vec![0.0; decimator.channels()],
            decimator,
            dt_s: cl.dt_s,
            next_step: 0,
            settling: ((meta.settling_s * 1e9).round() as u64, false),
        })
    }

    /// The log of one scheme's run of `experiment` in `out`:
    /// `<out>/<scheme>.mcap`, the scenario attached, the sines of `drive`
    /// in the injections topic, one sample in `decimation` steps compressed
    /// as `compression`, `settle` and `steps` the run's settling and total
    /// step counts.
    pub fn for_run(
        out: &Path,
        experiment: &str,
        (cl, scenario): (&ClosedLoop, &Scenario),
        drive: &ScenarioDrive,
        (decimation, compression): (u64, LogCompression),
        (settle, steps): (u64, u64),
    ) -> Result<StepLog> {
        let scheme = cl.scheme.name();
        let times = (
            settle as f64 * cl.dt_s,
            steps.saturating_sub(settle) as f64 * cl.dt_s,
        );
        let meta = log_meta(
            experiment,
            scheme,
            scenario.simulation().seed,
            scenario,
            times,
            (decimation, compression),
        )?;
        let sines = drive
            .sines()
            .iter()
            .map(|s| (s.input, s.amplitude, s.freq_hz))
            .collect();
        StepLog::create(
            &out.join(format!("{scheme}.mcap")),
            &meta,
            (&scenario.attachment_name(), scenario.text()),
            cl,
            decimation,
            sines,
        )
    }

    /// Takes step `step` (steps come in order from 0); logs a sample when
    /// the filter completes one. `y`'s column 0 starts with
    /// [`logged_outputs`].
    pub fn record(&mut self, step: u64, y: &DMatrix<f64>) -> Result<()> {
        if step != self.next_step {
            return Err(ExperimentError::Analysis(format!(
                "{}: step {step} logged after step {} (steps must come in order)",
                self.path.display(),
                self.next_step.wrapping_sub(1)
            )));
        }
        self.next_step += 1;
        // The stepper's outputs fill the frame but its last topic, the
        // injections, which are the run's sines at this step.
        let inj_len = TOPICS[6].2.len();
        let logged = self.frame.len() - inj_len;
        for (i, v) in self.frame[..logged].iter_mut().enumerate() {
            *v = y[(i, 0)];
        }
        let t = step as f64 * self.dt_s;
        let inj = &mut self.frame[logged..];
        inj.fill(0.0);
        for &(slot, amplitude, freq) in &self.sines {
            inj[slot] += amplitude * (std::f64::consts::TAU * freq * t).sin();
        }
        let factor = self.decimator.factor();
        let Some(sample) = self.decimator.push(&self.frame) else {
            return Ok(());
        };
        let mut slices: [&[f64]; 7] = [&[]; 7];
        let mut start = 0;
        for (slice, (_, _, labels)) in slices.iter_mut().zip(TOPICS) {
            *slice = &sample[start..start + labels.len()];
            start += labels.len();
        }
        let record = StepRecord::from_topics(&slices);
        // Sample q is the loop at step q * decimation (delay compensated).
        let at_step = self.log.steps() * factor;
        let time_ns = step_time_ns(at_step, self.dt_s);
        if !self.settling.1 && time_ns >= self.settling.0 {
            self.settling.1 = true;
            self.log
                .write_event(
                    self.settling.0,
                    Level::Info,
                    "settling ends: the run's spectra and figures use the run from here on",
                )
                .with_context(|| format!("writing {}", self.path.display()))?;
        }
        self.log
            .write_step(time_ns, &record)
            .with_context(|| format!("writing {}", self.path.display()))
    }

    /// Finishes the log under its final name, its status `interrupted` or
    /// `complete` and `loop_steps` the steps taken; returns the path.
    pub fn finish(mut self, interrupted: bool) -> Result<PathBuf> {
        let steps = self.next_step;
        let t_ns = step_time_ns(steps.saturating_sub(1), self.dt_s);
        let (level, what) = if interrupted {
            (Level::Warning, "interrupted")
        } else {
            (Level::Info, "complete")
        };
        let message = format!(
            "run {what} after {steps} loop steps (t = {} s); {} samples logged",
            t_ns as f64 * 1e-9,
            self.log.steps()
        );
        self.log
            .write_event(t_ns, level, &message)
            .with_context(|| format!("writing {}", self.path.display()))?;
        self.log.set_metadata("loop_steps", steps.to_string());
        Ok(if interrupted {
            self.log.finish_interrupted()?
        } else {
            self.log.finish()?
        })
    }
}

/// Spectral estimators of [`field_asd`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AsdMethod {
    /// Welch, Hann window, segments of 1/8 of the series (a power of two).
    Welch,
    /// LPSD (log-spaced frequencies, Troebs and Heinzel 2006), Hann window.
    Lpsd,
}

/// The ASD of one logged field ([`field_asd`]).
#[derive(Clone, Debug, PartialEq)]
pub struct FieldAsd {
    /// Frequencies, Hz (the zero bin left out).
    pub freq_hz: Vec<f64>,
    /// One-sided ASD, the field's unit per sqrt(Hz).
    pub asd: Vec<f64>,
    /// Samples analysed.
    pub samples: usize,
    /// Their rate, Hz.
    pub rate_hz: f64,
    /// Simulation time of the first analysed sample, s.
    pub start_s: f64,
    /// The settling time skipped, s (`None`: the whole log was used).
    pub settling_skipped_s: Option<f64>,
    /// The log's `status` (`complete`, `interrupted`, or `unknown`).
    pub status: String,
}

/// The ASD of `field` on `topic` of the dfacs MCAP log at `path`, every
/// CRC checked first. Unless `include_settling`, the samples before the
/// log's `settling_s` (the start transient, from its metadata) are left
/// out, as the run's own spectra leave them out.
pub fn field_asd(
    path: &Path,
    (topic, field): (&str, &str),
    method: AsdMethod,
    include_settling: bool,
) -> Result<FieldAsd> {
    use dfacs_noise::{lpsd, LpsdConfig, Welch, WelchConfig, Window};
    use dfacs_output::mcap::{read_field, read_metadata, verify};

    verify(path)?;
    let (times_ns, mut values) = read_field(path, topic, field)?;
    let metadata = read_metadata(path)?;
    let status = metadata
        .get("status")
        .cloned()
        .unwrap_or_else(|| "unknown".to_string());
    let settling_s = match metadata.get("settling_s") {
        Some(text) if !include_settling => Some(text.parse::<f64>().map_err(|_| {
            ExperimentError::Analysis(format!(
                "{}: metadata settling_s = {text:?}: expected a number",
                path.display()
            ))
        })?),
        _ => None,
    };
    let first = settling_s.map_or(0, |s| times_ns.partition_point(|&t| (t as f64) < s * 1e9));
    values.drain(..first);
    let times_ns = &times_ns[first..];
    if values.len() < 64 {
        return Err(ExperimentError::Analysis(format!(
            "{}: {field} on {topic} has {} samples{}: too few for a spectrum",
            path.display(),
            values.len(),
            if settling_s.is_some() {
                " after settling (`include_settling` keeps the transient)"
            } else {
                ""
            }
        )));
    }
    let mut steps: Vec<u64> = times_ns.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_unstable();
    let dt_s = steps[steps.len() / 2] as f64 * 1e-9;
    if dt_s <= 0.0 {
        return Err(ExperimentError::Analysis(format!(
            "{}: the log times do not advance",
            path.display()
        )));
    }
    let fs = 1.0 / dt_s;
    let (freq_hz, asd) = match method {
        AsdMethod::Welch => {
            let segment = (values.len() / 8).max(16).next_power_of_two() / 2;
            let s = Welch::new(WelchConfig::new(Window::Hann, segment.max(16)), fs)?
                .estimate(&values)?;
            let asd = s.asd();
            (s.freq_hz, asd)
        }
        AsdMethod::Lpsd => {
            let s = lpsd(&values, fs, &LpsdConfig::new(Window::Hann))?;
            let asd = s.asd();
            (s.freq_hz, asd)
        }
    };
    Ok(FieldAsd {
        freq_hz: freq_hz[1..].to_vec(),
        asd: asd[1..].to_vec(),
        samples: values.len(),
        rate_hz: fs,
        start_s: times_ns[0] as f64 * 1e-9,
        settling_skipped_s: settling_s,
        status,
    })
}
