//! The paper's injection experiments (E1-E4): a common runner and one file
//! per experiment.
//!
//! Each experiment runs the closed loop of every requested scheme (in
//! parallel, one scheme per task) driven by the scenario's noise
//! ("degraded stability" thrust noise) and sine injections, then writes in
//! the output directory:
//!
//! - `<scheme>.mcap`: commands, TM positions, S/C attitude, sensors, control
//!   errors and injections at `--log-rate-hz`;
//! - `asd.csv`: `freq_hz` then one `<scheme>__<output>` column per analysed
//!   output ([`dfacs_output::column_name`]);
//! - `summary.json`: per scheme, output and injection line the least-squares
//!   amplitude, the ASD at the line, the median ASD of the neighbouring bins
//!   (`floor_asd`), their ratio and the analytic amplitude from the
//!   frequency response; the band RMS over 1-100 mHz;
//! - one SVG per analysed output (ASD, one trace per scheme), and time
//!   series where the experiment asks for them.
//!
//! The noise streams depend only on (seed, channel): every scheme sees the
//! same noise, and the files are the same bytes for any `--threads`. The
//! loop starts at rest and the noise stationary, so each run first settles
//! for three time constants of its slowest mode (logged, not analysed;
//! `settling_s` in the summary), then runs `--duration-s`.

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::{Context, ExperimentError, Result};
use dfacs_dynamics::{ClosedLoop, OutputSink, ScenarioDrive, SinkError, Stepper};
use dfacs_geometry::{echoed, shown, SchemeKind};
use dfacs_noise::{fit_sinusoid, median, Welch, WelchConfig, Window};
use dfacs_output::plot::{asd_plot, time_plot, Trace};
use dfacs_output::write_whole;
use dfacs_scenario::Scenario;
use nalgebra::{Complex, DMatrix};

type Complex64 = Complex<f64>;
use rayon::prelude::*;
use serde::Serialize;

use crate::ids::{Axis, Output};
use crate::log::{logged_outputs, StepLog};
use crate::record::{summary_json, ScenarioRecord};
use crate::run::{check_memory, step_in_chunks, Observer, RunConfig};

/// One sine injection of an experiment.
#[derive(Clone, Debug)]
pub struct Injection {
    /// Closed-loop input (`inj_F_X`, `guidance_Phi`, ...).
    pub input: String,
    /// The axis it drives (`X`, `Theta`, ...).
    pub axis: Axis,
    /// Amplitude in the input's unit.
    pub amplitude: f64,
    /// Frequency.
    pub freq_hz: f64,
}

/// What an experiment runs and analyses.
#[derive(Clone, Debug)]
pub struct Spec {
    /// Name (the subcommand).
    pub name: &'static str,
    /// The injections, all at once.
    pub injections: Vec<Injection>,
    /// Analysed outputs (labelled in CSV/JSON/plots by [`Output::label`]).
    pub outputs: Vec<Output>,
    /// Schemes run when `--schemes` is not given.
    pub default_schemes: Vec<SchemeKind>,
    /// Default run length.
    pub duration_s: f64,
    /// Outputs also plotted as time series.
    pub time_series: Vec<Output>,
}

/// Records the analysed outputs after settling and logs every step at the
/// log rate.
struct RunSink {
    settle_steps: u64,
    /// Indices into the selection of the analysed outputs.
    analysed: Vec<usize>,
    series: Vec<Vec<f64>>,
    log: Option<StepLog>,
}

impl OutputSink for RunSink {
    fn accept(&mut self, step: u64, y: &DMatrix<f64>) -> Result<(), SinkError> {
        if step >= self.settle_steps {
            for (s, &i) in self.series.iter_mut().zip(&self.analysed) {
                s.push(y[(i, 0)]);
            }
        }
        match self.log.as_mut() {
            Some(log) => log
                .record(step, y)
                .map_err(|e| SinkError::new(crate::full_message(&e))),
            None => Ok(()),
        }
    }
}

/// Whether a run went to its end.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// Every step was run and analysed.
    Complete,
    /// Cancelled: the files hold the run so far.
    Interrupted,
}

/// One injected line in one output of one scheme.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LineReport {
    /// Injected frequency, Hz.
    pub freq_hz: f64,
    /// The axis the sine drove (`X`, `Theta`, ...).
    pub axis: Axis,
    /// The closed-loop input the sine drives (`inj_F_X`).
    pub input: String,
    /// Injected amplitude, in the input's unit.
    pub injected_amplitude: f64,
    /// Least-squares amplitude of the line in the output, in its unit.
    pub amplitude: f64,
    /// `|H(f)| x injected amplitude` from the exact frequency response.
    pub analytic_amplitude: f64,
    /// The ASD at the line (largest of the three bins around it).
    pub asd_at_line: f64,
    /// Median ASD of the ten nearest bins away from every line.
    pub floor_asd: f64,
    /// `asd_at_line / floor_asd`.
    pub peak_to_floor: f64,
}

/// One analysed output of one scheme.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OutputReport {
    /// The closed-loop output (`tm1_y`, `F_y1`).
    pub output: String,
    /// Its unit (`N`, `m`, `rad`).
    pub unit: String,
    /// RMS over 1-100 mHz, lines included.
    pub band_rms_1_100_mhz: f64,
    /// RMS of the noise floor over 1-100 mHz: the bins within two of a
    /// line left out, the rest scaled to the band.
    pub floor_rms_1_100_mhz: f64,
    /// The same over 15-25 mHz.
    pub floor_rms_15_25_mhz: f64,
    /// Every injected line, in injection order.
    pub injections: Vec<LineReport>,
}

impl OutputReport {
    /// The line injected on `axis`, if any.
    pub fn line(&self, axis: Axis) -> Option<&LineReport> {
        self.injections.iter().find(|l| l.axis == axis)
    }
}

/// One scheme's analysed outputs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SchemeReport {
    /// Each output's report (keyed by its label in `summary.json`).
    pub outputs: BTreeMap<Output, OutputReport>,
}

/// The Welch estimate behind the spectra.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WelchRecord {
    /// Window name.
    pub window: String,
    /// Samples per segment.
    pub segment_len: usize,
    /// Bin width, Hz.
    pub resolution_hz: f64,
}

/// The ASDs of every (scheme, output), as `asd.csv` holds them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AsdTable {
    /// Bin frequencies, Hz.
    pub freq_hz: Vec<f64>,
    /// `(<scheme>__<label>, ASD)` columns, in the CSV's order
    /// ([`dfacs_output::column_name`]).
    pub columns: Vec<(String, Vec<f64>)>,
}

impl AsdTable {
    /// The ASD of `output` in `scheme`.
    pub fn column(&self, scheme: SchemeKind, output: Output) -> Option<&[f64]> {
        let name = dfacs_output::column_name(&[scheme.name(), output.label()]);
        self.columns
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| v.as_slice())
    }
}

/// The report of a sine-injection experiment (E1-E4): `summary.json` is
/// its serialisation; the spectra of `asd.csv` ride along in `asd`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SineReport {
    /// The experiment's name.
    pub experiment: String,
    /// Whether the run went to its end.
    pub status: RunStatus,
    /// Master seed.
    pub seed: u64,
    /// Analysed length, s.
    pub duration_s: f64,
    /// Settling before the analysis, s (logged, not analysed).
    pub settling_s: f64,
    /// Samples per analysed series.
    pub samples_analysed: usize,
    /// Outputs no run's scheme ever commands (identically zero, no plot).
    pub not_plotted_identically_zero: Vec<Output>,
    /// The scenario run.
    pub scenario: ScenarioRecord,
    /// The spectral estimate.
    pub welch: WelchRecord,
    /// Each scheme's outputs (keyed by the scheme's name in `summary.json`).
    pub schemes: BTreeMap<SchemeKind, SchemeReport>,
    /// The ASD columns of `asd.csv` (not in `summary.json`).
    #[serde(skip)]
    pub asd: AsdTable,
}

impl SineReport {
    /// The report of `output` in `scheme`, if both ran.
    ///
    /// ```no_run
    /// # use dfacs_experiments::{force_injection, Axis, Output, RunConfig, Silent};
    /// # use dfacs_geometry::SchemeKind;
    /// # let report = force_injection::EXPERIMENT.run(&dfacs_scenario::Scenario::nominal(), &RunConfig::default(), &Silent).unwrap();
    /// let line = report.output(SchemeKind::Simple, Output::F_y1).and_then(|o| o.line(Axis::Y));
    /// ```
    pub fn output(&self, scheme: SchemeKind, output: Output) -> Option<&OutputReport> {
        self.schemes.get(&scheme)?.outputs.get(&output)
    }
}

/// The result of one scheme's run.
struct SchemeRun {
    kind: SchemeKind,
    series: Vec<Vec<f64>>,
    /// `H(f)` of each (output, injection), the exact frequency response:
    /// the steady-state line is `|H| A sin(2 pi f t + arg H)`, t from the
    /// start of the run.
    response: Vec<Vec<Complex64>>,
    interrupted: bool,
}

/// Steps left out of the analysis at the start of a run: the loop starts at
/// rest while the noise starts stationary, so three time constants of the
/// slowest mode (the lowest design corner of any loop,
/// [`dfacs_dynamics::slowest_design_corner_hz`]: the suspension integral
/// corner in the paper's design) are simulated and logged first.
pub fn settle_steps(scenario: &Scenario) -> u64 {
    let slowest_s = 1.0
        / (std::f64::consts::TAU * dfacs_dynamics::slowest_design_corner_hz(scenario.control()));
    (3.0 * slowest_s / scenario.simulation().dt_s).round() as u64
}

/// A sine-injection experiment: where its sines come from in the scenario
/// and what it analyses.
pub struct Experiment {
    /// Name (the subcommand).
    pub name: &'static str,
    /// The scenario table of its sines (`experiments.force_injection`).
    pub table: &'static str,
    /// The amplitude's key in that table (`amplitude_n`).
    pub amplitude_key: &'static str,
    /// The three injected inputs with their axes.
    pub inputs: [(&'static str, Axis); 3],
    /// The scenario's `[experiments.*]` table of the sines.
    pub sines: fn(&Scenario) -> &dfacs_scenario::SineInjection,
    /// Outputs analysed before the ten suspension commands.
    pub extra_outputs: &'static [Output],
    /// Schemes run when `--schemes` is not given.
    pub default_schemes: &'static [SchemeKind],
    /// Outputs also plotted as time series.
    pub time_series: &'static [Output],
}

impl Experiment {
    /// The run's spec from the scenario's `[experiments.*]` sines.
    pub fn spec(&self, scenario: &Scenario) -> Spec {
        let sines = (self.sines)(scenario);
        Spec {
            name: self.name,
            injections: self
                .inputs
                .iter()
                .zip(sines.freq_hz)
                .map(|(&(input, axis), freq_hz)| Injection {
                    input: input.to_string(),
                    axis,
                    amplitude: sines.amplitude,
                    freq_hz,
                })
                .collect(),
            outputs: self
                .extra_outputs
                .iter()
                .chain(&SUSPENSION_OUTPUTS)
                .copied()
                .collect(),
            default_schemes: self.default_schemes.to_vec(),
            duration_s: sines.duration_s,
            time_series: self.time_series.to_vec(),
        }
    }

    /// Runs the experiment on `scenario` (its sines, duration and seed),
    /// writes its files and returns its report.
    pub fn run(
        &self,
        scenario: &Scenario,
        config: &RunConfig,
        observer: &dyn Observer,
    ) -> Result<SineReport> {
        self.check(scenario)?;
        run_spec(scenario, &self.spec(scenario), config, observer)
    }

    /// Refuses, naming the key, a run too short for the analysis of its
    /// lowest line (`<table>.duration_s`, or `<table>.freq_hz` when only the
    /// lines were edited), as [`run`](Self::run) does before anything.
    pub fn check(&self, scenario: &Scenario) -> Result<()> {
        let spec = self.spec(scenario);
        let fs = scenario.simulation().dfacs_rate_hz;
        let samples = analysed_samples(scenario, spec.duration_s);
        let needed = needed_samples(&spec, fs);
        if samples as f64 >= needed {
            return Ok(());
        }
        let duration_key = format!("{}.duration_s", self.table);
        let freq_key = format!("{}.freq_hz", self.table);
        // The last edit of `key` (or of one of its elements), if any.
        let edit = |key: &str| {
            scenario
                .overrides()
                .iter()
                .rev()
                .find(|o| o.path == key || o.path.starts_with(&format!("{key}[")))
        };
        let edited = |key: &str| edit(key).is_some();
        let freq_origin = match edit(&freq_key).and_then(|o| o.origin.as_deref()) {
            Some(origin) => format!("{freq_key}, set by {}", echoed(origin)),
            None => freq_key.clone(),
        };
        let lowest = lowest_line_hz(&spec);
        let freqs: Vec<String> = (self.sines)(scenario).freq_hz.map(shown).to_vec();
        let err = if edited(&freq_key) && !edited(&duration_key) && samples >= 64 {
            scenario.refuse(
                &freq_key,
                format!("[{}]", freqs.join(", ")),
                format!(
                    "expected lines of at least {} Hz for a {} s run ({duration_key}): the \
                     analysis needs four Welch segments of two periods of the lowest line",
                    shown(2.0 * fs / (samples / 4) as f64),
                    shown(spec.duration_s)
                ),
            )
        } else {
            scenario.refuse(
                &duration_key,
                shown(spec.duration_s),
                format!(
                    "expected at least {} s: the analysis needs four Welch segments of two \
                     periods of the lowest line, {} Hz ({freq_origin}), and 64 samples",
                    shown(needed / fs),
                    shown(lowest)
                ),
            )
        };
        Err(err.into())
    }
}

/// Analysed samples of a run of `duration_s` (the settling not counted).
fn analysed_samples(scenario: &Scenario, duration_s: f64) -> usize {
    (duration_s / scenario.simulation().dt_s).round() as usize
}

/// The lowest injected line of `spec`, Hz.
fn lowest_line_hz(spec: &Spec) -> f64 {
    spec.injections
        .iter()
        .map(|i| i.freq_hz)
        .fold(f64::INFINITY, f64::min)
}

/// The fewest analysed samples the analysis of `spec` at `fs_hz` takes:
/// 64, and four segments of two periods of the lowest line ([`segment_len`]).
/// (An `f64`: a line of 1e-300 Hz needs more samples than a `usize` counts.)
fn needed_samples(spec: &Spec, fs_hz: f64) -> f64 {
    (4.0 * (2.0 * fs_hz / lowest_line_hz(spec)).ceil()).max(64.0)
}

/// The ten suspension commands.
pub const SUSPENSION_OUTPUTS: [Output; 10] = [
    Output::F_y1,
    Output::F_z1,
    Output::N_x1,
    Output::N_y1,
    Output::N_z1,
    Output::F_y2,
    Output::F_z2,
    Output::N_x2,
    Output::N_y2,
    Output::N_z2,
];

/// Runs a sine-injection spec end to end on `scenario`: every scheme's
/// loop built and checked first, then the runs in parallel, then the files.
pub fn run_spec(
    scenario: &Scenario,
    spec: &Spec,
    config: &RunConfig,
    observer: &dyn Observer,
) -> Result<SineReport> {
    let duration = spec.duration_s;
    let fs = scenario.simulation().dfacs_rate_hz;
    let decimation = config.decimation(fs)?;
    let schemes = config.schemes_or(&spec.default_schemes)?;
    let seed = scenario.simulation().seed;
    let settle_steps = settle_steps(scenario);
    let analysed_steps = (duration / scenario.simulation().dt_s).round() as u64;
    let steps = settle_steps + analysed_steps;
    check_memory(
        8.0 * analysed_steps as f64 * (spec.outputs.len() * schemes.len()) as f64,
        &format!("{}: a {duration} s run", spec.name),
    )?;
    // What the analysis would refuse, and every loop, checked before the
    // folder is opened: a refused run leaves it as it was.
    let samples = analysed_steps as usize;
    if samples < 64 {
        return Err(ExperimentError::Analysis(format!(
            "the run is too short for spectra: {samples} samples"
        )));
    }
    segment_len(samples, lowest_line_hz(spec), fs)?;
    let loops: Vec<(SchemeKind, ClosedLoop)> = schemes
        .iter()
        .map(|&k| Ok((k, ClosedLoop::new(scenario, k)?)))
        .collect::<Result<_>>()?;
    let _out = config.open_out(spec.name)?;
    if let Some(dir) = config.log_dir() {
        let injected: Vec<&str> = spec.injections.iter().map(|i| i.input.as_str()).collect();
        crate::log::write_layout(dir, &injected)?;
    }

    let pool = config.pool()?;
    let runs: Vec<SchemeRun> = pool.install(|| {
        loops
            .par_iter()
            .map(|(kind, cl)| {
                run_scheme(
                    spec,
                    scenario,
                    cl,
                    *kind,
                    (settle_steps, steps),
                    decimation,
                    config,
                    observer,
                )
            })
            .collect::<Result<Vec<_>>>()
    })?;
    let settle_s = settle_steps as f64 * scenario.simulation().dt_s;
    let written = analyse(spec, scenario, seed, (duration, settle_s), &runs).and_then(|report| {
        if let Some(dir) = &config.out {
            write_results(spec, (&report, fs), &runs, dir)?;
        }
        Ok(report)
    });
    let interrupted = runs.iter().any(|r| r.interrupted);
    let place = config.where_to();
    match written {
        Err(e) if interrupted => Err(ExperimentError::Interrupted(format!(
            "interrupted: the logs in {place} hold the run so far, marked interrupted; no \
             spectra ({e})"
        ))),
        Ok(report) if interrupted => Err(ExperimentError::Interrupted(format!(
            "interrupted after {:.0} s of the {duration} s analysed: the logs, asd.csv, the \
             plots and summary.json in {place} cover the run so far, marked interrupted",
            report.duration_s,
        ))),
        other => other,
    }
}

#[allow(clippy::too_many_arguments)]
fn run_scheme(
    spec: &Spec,
    scenario: &Scenario,
    cl: &ClosedLoop,
    kind: SchemeKind,
    (settle_steps, steps): (u64, u64),
    decimation: u64,
    config: &RunConfig,
    observer: &dyn Observer,
) -> Result<SchemeRun> {
    let seed = scenario.simulation().seed;
    let mut drive = ScenarioDrive::new(cl, scenario, seed, 0, 1, true)?;
    for inj in &spec.injections {
        drive.add_sine(cl, &inj.input, inj.amplitude, inj.freq_hz)?;
    }
    let mut names = logged_outputs();
    let mut analysed = Vec::new();
    for output in &spec.outputs {
        let output = output.closed_loop_output();
        match names.iter().position(|n| *n == output) {
            Some(i) => analysed.push(i),
            None => {
                names.push(output);
                analysed.push(names.len() - 1);
            }
        }
    }
    let log = match config.log_dir() {
        Some(dir) => Some(StepLog::for_run(
            dir,
            spec.name,
            (cl, scenario),
            &drive,
            (decimation, config.log_compression),
            (settle_steps, steps),
        )?),
        None => None,
    };
    let path = config.where_to() + &format!("/{}.mcap", kind.name());
    let mut sink = RunSink {
        settle_steps,
        analysed,
        // (`vec![v; n]` clones `v` without its capacity.)
        series: (0..spec.outputs.len())
            .map(|_| Vec::with_capacity((steps - settle_steps) as usize))
            .collect(),
        log,
    };
    let selected: Vec<&str> = names.iter().map(String::as_str).collect();
    let mut stepper = Stepper::new(cl, &selected, 1)?;
    let was_interrupted = step_in_chunks(
        &mut stepper,
        steps,
        &mut drive,
        &mut sink,
        (kind.name(), observer),
        Some(&config.cancel),
    )
    .with_context(|| format!("writing {path}"))?;
    if let Some(log) = sink.log.take() {
        log.finish(was_interrupted)?;
    }
    // Analytic line amplitudes from the frequency response.
    let inputs: Vec<usize> = spec
        .injections
        .iter()
        .map(|i| cl.input(&i.input))
        .collect::<Result<_, _>>()?;
    let outputs: Vec<usize> = spec
        .outputs
        .iter()
        .map(|o| cl.output(&o.closed_loop_output()))
        .collect::<Result<_, _>>()?;
    let response = spec
        .outputs
        .iter()
        .enumerate()
        .map(|(o, _)| {
            spec.injections
                .iter()
                .enumerate()
                .map(|(j, inj)| {
                    let h = cl.frequency_response(&[inputs[j]], &[outputs[o]], inj.freq_hz);
                    h[(0, 0)]
                })
                .collect()
        })
        .collect();
    Ok(SchemeRun {
        kind,
        series: sink.series,
        response,
        interrupted: was_interrupted,
    })
}

/// Welch segment length: the finest resolution that keeps four
/// non-overlapping segments (N/4 samples), provided a segment holds two
/// periods of the lowest line (so the line falls in its own bins). A sine's
/// peak-to-floor ratio grows as the square root of the segment length, so
/// this is the most sensitive choice with a stable floor estimate.
fn segment_len(samples: usize, lowest_freq_hz: f64, fs_hz: f64) -> Result<usize> {
    let len = samples / 4;
    let needed = 2.0 * fs_hz / lowest_freq_hz;
    if (len as f64) < needed {
        return Err(ExperimentError::Analysis(format!(
            "the run holds {samples} samples: too short to resolve the {} Hz line (four segments \
             of two periods need {:.0} s)",
            shown(lowest_freq_hz),
            4.0 * needed / fs_hz
        )));
    }
    Ok(len.max(16))
}

/// The ten bins nearest to `k` that are more than three bins (the Hann main
/// lobe) from every injected line, and not DC.
fn floor_bins(asd: &[f64], k: usize, lines: &[usize]) -> Vec<f64> {
    let free = |b: usize| b > 0 && b < asd.len() && lines.iter().all(|&l| b.abs_diff(l) > 3);
    let mut out = Vec::new();
    for d in 1..asd.len() {
        for b in [k.checked_sub(d), Some(k + d)].into_iter().flatten() {
            if free(b) && out.len() < 10 {
                out.push(asd[b]);
            }
        }
        if out.len() >= 10 {
            break;
        }
    }
    out
}

/// A spectrum for plotting: every bin up to `keep`, then power means over
/// log-spaced groups, about `groups` of them.
fn thin_spectrum(f: &[f64], asd: &[f64], keep: usize, groups: usize) -> (Vec<f64>, Vec<f64>) {
    let n = f.len();
    if n <= keep + groups {
        return (f.to_vec(), asd.to_vec());
    }
    let (mut fx, mut ax) = (f[..keep].to_vec(), asd[..keep].to_vec());
    let ratio = (n as f64 / keep as f64).powf(1.0 / groups as f64);
    let mut start = keep;
    while start < n {
        let end = ((start as f64 * ratio).ceil() as usize).clamp(start + 1, n);
        let power = asd[start..end].iter().map(|a| a * a).sum::<f64>() / (end - start) as f64;
        fx.push(f[start..end].iter().sum::<f64>() / (end - start) as f64);
        ax.push(power.sqrt());
        start = end;
    }
    (fx, ax)
}

/// One plot trace per scheme run, labelled with the scheme.
fn scheme_traces<'a>(runs: &[SchemeRun], curves: &'a [(Vec<f64>, Vec<f64>)]) -> Vec<Trace<'a>> {
    runs.iter()
        .zip(curves)
        .map(|(run, (x, y))| Trace {
            label: run.kind.name(),
            x,
            y,
        })
        .collect()
}

/// The spectra, lines and floors of every scheme's run: the report.
fn analyse(
    spec: &Spec,
    scenario: &Scenario,
    seed: u64,
    (duration_s, settle_s): (f64, f64),
    runs: &[SchemeRun],
) -> Result<SineReport> {
    let fs = scenario.simulation().dfacs_rate_hz;
    let samples = runs.iter().map(|r| r.series[0].len()).min().unwrap_or(0);
    if samples < 64 {
        return Err(ExperimentError::Analysis(format!(
            "the run is too short for spectra: {samples} samples"
        )));
    }
    let lowest = spec
        .injections
        .iter()
        .map(|i| i.freq_hz)
        .fold(f64::INFINITY, f64::min);
    let welch = Welch::new(
        WelchConfig::new(Window::Hann, segment_len(samples, lowest, fs)?),
        fs,
    )?;
    let freqs = welch.freq_hz();
    let df = freqs[1] - freqs[0];
    let line_bins: Vec<usize> = spec
        .injections
        .iter()
        .map(|i| (i.freq_hz / df).round() as usize)
        .collect();

    let mut columns: Vec<Vec<f64>> = Vec::new();
    let mut schemes = BTreeMap::new();
    let mut names = Vec::new();
    for run in runs {
        let mut outputs = BTreeMap::new();
        for (o, &output) in spec.outputs.iter().enumerate() {
            let x = &run.series[o][..samples];
            let spectrum = welch.estimate(x)?;
            let asd = spectrum.asd();
            let band_rms = (freqs
                .iter()
                .zip(&spectrum.psd)
                .filter(|(f, _)| (1e-3..=0.1).contains(*f))
                .map(|(_, p)| p * df)
                .sum::<f64>())
            .sqrt();
            // The noise floor's RMS over a band: the bins within two of a
            // line (the Hann main lobe) left out, the rest scaled up to
            // the band's width.
            let floor_rms = |lo: f64, hi: f64| -> f64 {
                let in_band: Vec<(usize, f64)> = freqs
                    .iter()
                    .zip(&spectrum.psd)
                    .enumerate()
                    .filter(|(_, (f, _))| (lo..=hi).contains(*f))
                    .map(|(i, (_, p))| (i, *p))
                    .collect();
                let kept: Vec<f64> = in_band
                    .iter()
                    .filter(|(i, _)| line_bins.iter().all(|&k| i.abs_diff(k) > 2))
                    .map(|(_, p)| *p)
                    .collect();
                if kept.is_empty() {
                    return f64::NAN;
                }
                let scale = in_band.len() as f64 / kept.len() as f64;
                (kept.iter().sum::<f64>() * df * scale).sqrt()
            };
            let mut lines = Vec::new();
            for (j, inj) in spec.injections.iter().enumerate() {
                let k = line_bins[j];
                let fit = fit_sinusoid(x, fs, inj.freq_hz, true)?;
                let floor = median(floor_bins(&asd, k, &line_bins));
                // The line need not be bin-centred: its peak is the largest of
                // the three bins around it.
                let at_line = (k.saturating_sub(1)..=k + 1)
                    .filter_map(|b| asd.get(b).copied())
                    .fold(f64::NAN, f64::max);
                lines.push(LineReport {
                    freq_hz: inj.freq_hz,
                    axis: inj.axis,
                    input: inj.input.clone(),
                    injected_amplitude: inj.amplitude,
                    amplitude: fit.amplitude,
                    analytic_amplitude: run.response[o][j].norm() * inj.amplitude,
                    asd_at_line: at_line,
                    floor_asd: floor,
                    peak_to_floor: at_line / floor,
                });
            }
            outputs.insert(
                output,
                OutputReport {
                    output: output.closed_loop_output(),
                    unit: output.unit().to_string(),
                    band_rms_1_100_mhz: band_rms,
                    floor_rms_1_100_mhz: floor_rms(1e-3, 0.1),
                    floor_rms_15_25_mhz: floor_rms(0.015, 0.025),
                    injections: lines,
                },
            );
            names.push(dfacs_output::column_name(&[
                run.kind.name(),
                output.label(),
            ]));
            columns.push(asd);
        }
        schemes.insert(run.kind, SchemeReport { outputs });
    }
    // An output no run's scheme ever commands (simple's F_z1) is identically
    // zero: nothing sits on log axes, so it gets no plot (listed in the summary).
    let not_plotted: Vec<Output> = spec
        .outputs
        .iter()
        .enumerate()
        .filter(|(o, _)| runs.iter().all(|r| r.series[*o].iter().all(|v| *v == 0.0)))
        .map(|(_, output)| *output)
        .collect();
    let interrupted = runs.iter().any(|r| r.interrupted);
    let report = SineReport {
        experiment: spec.name.to_string(),
        status: if interrupted {
            RunStatus::Interrupted
        } else {
            RunStatus::Complete
        },
        seed,
        // What was analysed: the requested length, or less if cut short.
        duration_s: if interrupted {
            samples as f64 / fs
        } else {
            duration_s
        },
        settling_s: settle_s,
        samples_analysed: samples,
        not_plotted_identically_zero: not_plotted,
        scenario: ScenarioRecord::of(scenario),
        welch: WelchRecord {
            window: "hann".to_string(),
            segment_len: welch.config().segment_len,
            resolution_hz: df,
        },
        schemes,
        asd: AsdTable {
            freq_hz: freqs.to_vec(),
            columns: names.into_iter().zip(columns).collect(),
        },
    };
    Ok(report)
}

/// Bins kept each side of a line in the time figures' band-pass: the
/// line's leakage (it need not fit a whole number of periods) stays, the
/// noise of all but a few bins goes.
const TIME_FIGURE_HALF_BAND_BINS: f64 = 3.0;

/// The time figure of analysed output `o`: per scheme the series
/// band-passed to the injected lines ([`dfacs_noise::band_pass`],
/// +-[`TIME_FIGURE_HALF_BAND_BINS`] bins around each), so a line far below
/// the broadband noise shows by eye, and dashed over it the exact
/// steady-state response `sum |H| A sin(2 pi f t + arg H)` the frequency
/// response predicts.
fn time_figure(
    spec: &Spec,
    (report, fs): (&SineReport, f64),
    runs: &[SchemeRun],
    o: usize,
    path: &Path,
) -> Result<()> {
    let output = spec.outputs[o];
    let (label, unit) = (output.label(), output.unit());
    let samples = report.samples_analysed;
    if samples == 0 {
        return Ok(());
    }
    let bin_hz = fs / samples as f64;
    let half = TIME_FIGURE_HALF_BAND_BINS * bin_hz;
    let bands: Vec<(f64, f64)> = spec
        .injections
        .iter()
        .map(|i| ((i.freq_hz - half).max(0.0), i.freq_hz + half))
        .collect();
    // Band-limited: every step-th sample draws it (at most 4000 points).
    let step = samples.div_ceil(4000).max(1);
    let t: Vec<f64> = (0..samples).step_by(step).map(|n| n as f64 / fs).collect();
    let settle_s = report.settling_s;
    let mut curves: Vec<(String, Vec<f64>)> = Vec::new();
    // Schemes whose exact responses agree to a thousandth of the largest
    // share one trace, drawn dashed over the band-passed series.
    let mut exact_curves: Vec<(Vec<&str>, Vec<f64>)> = Vec::new();
    for run in runs {
        let kept = dfacs_noise::band_pass(&run.series[o][..samples], fs, &bands)?;
        curves.push((
            format!("{}, band-passed", run.kind.name()),
            kept.into_iter().step_by(step).collect(),
        ));
        let exact: Vec<f64> = t
            .iter()
            .map(|&tn| {
                spec.injections
                    .iter()
                    .zip(&run.response[o])
                    .map(|(inj, h)| {
                        let phase = std::f64::consts::TAU * inj.freq_hz * (tn + settle_s);
                        h.norm() * inj.amplitude * (phase + h.arg()).sin()
                    })
                    .sum()
            })
            .collect();
        let peak = |v: &[f64]| v.iter().fold(0.0, |m: f64, x| m.max(x.abs()));
        let same = exact_curves.iter_mut().find(|(_, e)| {
            let tolerance = 1e-3 * peak(e).max(peak(&exact));
            e.iter()
                .zip(&exact)
                .all(|(a, b)| (a - b).abs() <= tolerance)
        });
        match same {
            Some((names, _)) => names.push(run.kind.name()),
            None => exact_curves.push((vec![run.kind.name()], exact)),
        }
    }
    for (names, exact) in exact_curves {
        curves.push((format!("exact response ({})", names.join(", ")), exact));
    }
    let traces: Vec<Trace> = curves
        .iter()
        .map(|(label, y)| Trace { label, x: &t, y })
        .collect();
    let lines: Vec<String> = spec
        .injections
        .iter()
        .map(|i| format!("{}", i.freq_hz * 1e3))
        .collect();
    time_plot(
        path,
        &format!(
            "{}: {label} within {:.0} bins of the {} mHz lines (t from the end of settling)",
            spec.name,
            2.0 * TIME_FIGURE_HALF_BAND_BINS + 1.0,
            lines.join(", ")
        ),
        &format!("{label} [{unit}]"),
        &traces,
    )?;
    Ok(())
}

/// Writes a run's files into `out`: `asd.csv`, one ASD figure per output
/// (and time series where the spec asks), `summary.json` last.
fn write_results(
    spec: &Spec,
    (report, fs): (&SineReport, f64),
    runs: &[SchemeRun],
    out: &Path,
) -> Result<()> {
    let freqs = &report.asd.freq_hz;
    let columns: Vec<&Vec<f64>> = report.asd.columns.iter().map(|(_, c)| c).collect();
    let mut csv = String::from("freq_hz");
    for (name, _) in &report.asd.columns {
        csv.push_str(&format!(",{name}"));
    }
    csv.push('\n');
    for (k, f) in freqs.iter().enumerate() {
        csv.push_str(&format!("{f:e}"));
        for c in &columns {
            csv.push_str(&format!(",{:e}", c[k]));
        }
        csv.push('\n');
    }
    write_whole(&out.join("asd.csv"), csv.as_bytes())?;

    // Plots: one ASD per output, traces per scheme; time series if asked.
    // Spectra keep every bin up to 2000 then log-spaced power means.
    let n_out = spec.outputs.len();
    for (o, output) in spec.outputs.iter().enumerate() {
        if report.not_plotted_identically_zero.contains(output) {
            continue;
        }
        let (label, unit) = (output.label(), output.unit());
        let thinned: Vec<(Vec<f64>, Vec<f64>)> = (0..runs.len())
            .map(|r| thin_spectrum(&freqs[1..], &columns[r * n_out + o][1..], 2000, 1000))
            .collect();
        let traces = scheme_traces(runs, &thinned);
        asd_plot(
            &out.join(format!("asd_{label}.svg")),
            &format!("{}: {label}", spec.name),
            &format!("ASD of {label} [{unit}/sqrt(Hz)]"),
            &traces,
        )?;
        if spec.time_series.contains(output) {
            time_figure(
                spec,
                (report, fs),
                runs,
                o,
                &out.join(format!("time_{label}.svg")),
            )?;
        }
    }

    Ok(write_whole(
        &out.join("summary.json"),
        &summary_json(report)?,
    )?)
}
