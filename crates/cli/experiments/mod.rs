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
//! - `asd.csv`: `freq_hz` then one `<scheme>/<output>` column per analysed output;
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

pub mod control_performance;
pub mod crosstalk;
pub mod estimator_run;
pub mod force_injection;
pub mod guidance;
pub mod jitter_requirement;
pub mod opening_angle;
pub mod torque_injection;

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use dfacs_dynamics::{ClosedLoop, OutputSink, ScenarioDrive, Stepper};
use dfacs_geometry::{Command, SchemeKind, SensorChannel, TmAxis};
use dfacs_noise::{fit_sinusoid, Welch, WelchConfig, Window};
use dfacs_scenario::Scenario;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use nalgebra::DMatrix;
use rayon::prelude::*;
use serde_json::{json, Map};

use crate::mcap_log::{LogMeta, McapLog, StepRecord};
use crate::noise::write_whole;
use crate::plot::{asd_plot, time_plot, Trace};
use crate::ScenarioArgs;

/// Flags shared by every experiment.
#[derive(clap::Args, Debug, Clone)]
pub struct CommonArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Run length (default: the experiment's `duration_s` in the scenario).
    #[arg(long, value_name = "S")]
    pub duration_s: Option<f64>,
    /// Master seed (default: the scenario's simulation.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Comma-separated schemes (default: the experiment's).
    #[arg(long, value_delimiter = ',', value_parser = parse_kind)]
    pub schemes: Option<Vec<SchemeKind>>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Rate of the MCAP logs.
    #[arg(long, default_value_t = 1.0, value_name = "HZ")]
    pub log_rate_hz: f64,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

fn parse_kind(s: &str) -> Result<SchemeKind, String> {
    s.parse()
}

/// One sine injection of an experiment.
#[derive(Clone, Debug)]
pub struct Injection {
    /// Closed-loop input (`inj_F_X`, `guidance_Phi`, ...).
    pub input: String,
    /// Axis label for the summary (`X`, `Theta`, ...).
    pub axis: &'static str,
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
    /// Analysed outputs: (label in CSV/JSON/plots, closed-loop output, unit).
    pub outputs: Vec<(&'static str, &'static str, &'static str)>,
    /// Schemes run when `--schemes` is not given.
    pub default_schemes: Vec<SchemeKind>,
    /// Default run length.
    pub duration_s: f64,
    /// Outputs also plotted as time series (labels).
    pub time_series: Vec<&'static str>,
}

/// Set by Ctrl-C; runs stop at the next chunk and finish their files as interrupted.
pub(crate) fn interrupted() -> &'static Arc<AtomicBool> {
    static FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let handler_flag = flag.clone();
        // If a handler is already installed (tests), runs are simply not interruptible.
        let _ = ctrlc::set_handler(move || handler_flag.store(true, Ordering::SeqCst));
        flag
    })
}

/// The outputs every log carries, in topic order.
struct LogLayout {
    commands: Vec<usize>,
    tm: [Vec<usize>; 2],
    spacecraft: Vec<usize>,
    sensors: Vec<usize>,
    control_errors: Vec<usize>,
    /// Input indices of the injection topic (inj_* then guidance_*).
    injection_inputs: Vec<usize>,
}

impl LogLayout {
    /// Selected-output names (the stepper's selection) and the layout into it.
    fn new(cl: &ClosedLoop) -> Result<(Vec<String>, LogLayout)> {
        let mut names: Vec<String> = Vec::new();
        let mut take = |list: Vec<String>| -> Vec<usize> {
            let start = names.len();
            names.extend(list);
            (start..names.len()).collect()
        };
        let commands = take(Command::ALL.iter().map(|c| c.label().to_string()).collect());
        let tm1 = take(
            TmAxis::ALL
                .iter()
                .map(|a| format!("tm1_{}", a.label()))
                .collect(),
        );
        let tm2 = take(
            TmAxis::ALL
                .iter()
                .map(|a| format!("tm2_{}", a.label()))
                .collect(),
        );
        let spacecraft = take(["sc_Theta", "sc_H", "sc_Phi"].map(String::from).to_vec());
        let sensors = take(
            SensorChannel::ALL
                .iter()
                .map(|c| c.label().to_string())
                .collect(),
        );
        let control_errors = take(
            dfacs_dynamics::LOOPS
                .iter()
                .map(|(c, _)| format!("ctrl_{c}"))
                .collect(),
        );
        let mut injection_inputs = Vec::new();
        for c in Command::ALL {
            injection_inputs.push(cl.input(&format!("inj_{c}"))?);
        }
        for a in ["Theta", "H", "Phi"] {
            injection_inputs.push(cl.input(&format!("guidance_{a}"))?);
        }
        Ok((
            names,
            LogLayout {
                commands,
                tm: [tm1, tm2],
                spacecraft,
                sensors,
                control_errors,
                injection_inputs,
            },
        ))
    }
}

/// Records analysed outputs and writes the log at its rate.
struct RunSink<'a> {
    settle_steps: u64,
    analysed: Vec<usize>,
    series: Vec<Vec<f64>>,
    log: Option<McapLog>,
    layout: &'a LogLayout,
    decimation: u64,
    dt_s: f64,
    sines: Vec<(usize, f64, f64)>,
    scratch: Vec<Vec<f64>>,
    error: Option<anyhow::Error>,
}

impl OutputSink for RunSink<'_> {
    fn accept(&mut self, step: u64, y: &DMatrix<f64>) {
        if step >= self.settle_steps {
            for (s, &i) in self.series.iter_mut().zip(&self.analysed) {
                s.push(y[(i, 0)]);
            }
        }
        if step % self.decimation != 0 || self.error.is_some() {
            return;
        }
        let Some(log) = self.log.as_mut() else {
            return;
        };
        let l = self.layout;
        let groups = [
            &l.commands,
            &l.tm[0],
            &l.tm[1],
            &l.spacecraft,
            &l.sensors,
            &l.control_errors,
        ];
        for (buf, idx) in self.scratch.iter_mut().zip(groups) {
            buf.clear();
            buf.extend(idx.iter().map(|&i| y[(i, 0)]));
        }
        let t = step as f64 * self.dt_s;
        let inj = &mut self.scratch[6];
        inj.clear();
        inj.resize(l.injection_inputs.len(), 0.0);
        for &(input, amplitude, freq) in &self.sines {
            if let Some(k) = l.injection_inputs.iter().position(|&i| i == input) {
                inj[k] += amplitude * (std::f64::consts::TAU * freq * t).sin();
            }
        }
        let record = StepRecord {
            commands: &self.scratch[0],
            tm1: &self.scratch[1],
            tm2: &self.scratch[2],
            spacecraft: &self.scratch[3],
            sensors: &self.scratch[4],
            control_errors: &self.scratch[5],
            injections: &self.scratch[6],
        };
        let time_ns = (step as u128 * (self.dt_s * 1e9).round() as u128) as u64;
        if let Err(e) = log.write_step(step, time_ns, &record) {
            self.error = Some(e);
        }
    }
}

/// The result of one scheme's run.
struct SchemeRun {
    kind: SchemeKind,
    series: Vec<Vec<f64>>,
    analytic: Vec<Vec<f64>>,
    interrupted: bool,
}

/// The file name the scenario is attached to a log under.
pub fn scenario_file_name(scenario: &Scenario) -> String {
    if scenario.source == dfacs_scenario::NOMINAL_SOURCE {
        "nominal.toml".to_string()
    } else {
        Path::new(&scenario.source)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scenario.toml".into())
    }
}

/// A stable 64-bit FNV-1a hash of the scenario text, as hex.
pub fn scenario_hash(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.as_bytes() {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("fnv1a64:{h:016x}")
}

/// Steps left out of the analysis at the start of a run: the loop starts at
/// rest while the noise starts stationary, so three time constants of the
/// slowest (suspension integral) mode are simulated and logged first.
pub fn settle_steps(scenario: &Scenario) -> u64 {
    let slowest_s = 1.0
        / (std::f64::consts::TAU
            * dfacs_dynamics::control::INTEGRAL_FRACTION
            * scenario.control.suspension_bandwidth_hz);
    (3.0 * slowest_s / scenario.simulation.dt_s).round() as u64
}

/// Creates `dir` and checks it is writable, before any simulation.
pub fn prepare_out_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("--out {}: cannot create the directory", dir.display()))?;
    let probe = dir.join(".dfacs-write-test");
    std::fs::write(&probe, b"")
        .with_context(|| format!("--out {}: the directory is not writable", dir.display()))?;
    std::fs::remove_file(&probe).ok();
    Ok(())
}

/// Arguments of every sine-injection experiment.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub common: CommonArgs,
    #[command(flatten)]
    pub injection: InjectionArgs,
}

/// A sine-injection experiment: where its sines come from in the scenario
/// and what it analyses.
pub struct Experiment {
    /// Name (the subcommand).
    pub name: &'static str,
    /// The three injected inputs with their axis labels.
    pub inputs: [(&'static str, &'static str); 3],
    /// The scenario's `[experiments.*]` table of the sines.
    pub sines: fn(&Scenario) -> &dfacs_scenario::SineInjection,
    /// Outputs analysed before the ten suspension commands: (label,
    /// closed-loop output, unit).
    pub extra_outputs: &'static [(&'static str, &'static str, &'static str)],
    /// Schemes run when `--schemes` is not given.
    pub default_schemes: &'static [SchemeKind],
    /// Outputs also plotted as time series.
    pub time_series: &'static [&'static str],
}

impl Experiment {
    /// Runs the experiment with its flags.
    pub fn run(&self, args: &Args) -> Result<()> {
        run(&args.common, |scenario| {
            let sines = (self.sines)(scenario);
            Ok(Spec {
                name: self.name,
                injections: args.injection.injections(
                    self.inputs,
                    sines,
                    0.5 * scenario.simulation.dfacs_rate_hz,
                )?,
                outputs: self
                    .extra_outputs
                    .iter()
                    .chain(&SUSPENSION_OUTPUTS)
                    .copied()
                    .collect(),
                default_schemes: self.default_schemes.to_vec(),
                duration_s: sines.duration_s,
                time_series: self.time_series.to_vec(),
            })
        })
    }
}

/// Overrides of an experiment's injections from its own flags.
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
    /// Three injections on `inputs`, from the scenario's sines and these overrides.
    pub fn injections(
        &self,
        inputs: [(&str, &'static str); 3],
        sines: &dfacs_scenario::SineInjection,
        nyquist_hz: f64,
    ) -> Result<Vec<Injection>> {
        let amplitude = self.amplitude.unwrap_or(sines.amplitude);
        if !(amplitude.is_finite() && amplitude >= 0.0) {
            bail!("--amplitude {amplitude}: expected a non-negative amplitude");
        }
        let freqs = self
            .freq_hz
            .clone()
            .unwrap_or_else(|| sines.freq_hz.to_vec());
        if freqs.len() != 3 {
            bail!(
                "--freq-hz: expected three frequencies, one per axis (e.g. 0.01,0.02,0.03), got {}",
                freqs.len()
            );
        }
        inputs
            .iter()
            .zip(freqs)
            .map(|(&(input, axis), freq_hz)| {
                if !(freq_hz.is_finite() && freq_hz > 0.0 && freq_hz < nyquist_hz) {
                    bail!(
                        "--freq-hz {freq_hz}: expected a frequency between 0 and {nyquist_hz} Hz"
                    );
                }
                Ok(Injection {
                    input: input.to_string(),
                    axis,
                    amplitude,
                    freq_hz,
                })
            })
            .collect()
    }
}

/// The ten suspension commands, with their units.
pub const SUSPENSION_OUTPUTS: [(&str, &str, &str); 10] = [
    ("F_y1", "F_y1", "N"),
    ("F_z1", "F_z1", "N"),
    ("N_x1", "N_x1", "N m"),
    ("N_y1", "N_y1", "N m"),
    ("N_z1", "N_z1", "N m"),
    ("F_y2", "F_y2", "N"),
    ("F_z2", "F_z2", "N"),
    ("N_x2", "N_x2", "N m"),
    ("N_y2", "N_y2", "N m"),
    ("N_z2", "N_z2", "N m"),
];

/// Runs an experiment end to end; `build` makes its spec from the scenario.
pub fn run(args: &CommonArgs, build: impl FnOnce(&Scenario) -> Result<Spec>) -> Result<()> {
    let (scenario, geometry) = args.scenario.load()?;
    let scenario = Scenario {
        geometry,
        ..scenario
    };
    let spec = build(&scenario)?;
    let spec = &spec;
    let duration = args.duration_s.unwrap_or(spec.duration_s);
    if !(duration.is_finite() && duration > 0.0) {
        bail!("--duration-s {duration}: expected a positive duration in s");
    }
    if !(args.log_rate_hz.is_finite() && args.log_rate_hz > 0.0) {
        bail!(
            "--log-rate-hz {}: expected a positive rate in Hz",
            args.log_rate_hz
        );
    }
    let schemes = args
        .schemes
        .clone()
        .unwrap_or_else(|| spec.default_schemes.clone());
    let seed = args.seed.unwrap_or(scenario.simulation.seed);
    prepare_out_dir(&args.out)?;
    let settle_steps = settle_steps(&scenario);
    let analysed_steps = (duration / scenario.simulation.dt_s).round() as u64;
    let steps = settle_steps + analysed_steps;
    let fs = scenario.simulation.dfacs_rate_hz;
    let decimation = ((fs / args.log_rate_hz).round() as u64).max(1);

    // Build and check every loop before simulating anything.
    let loops: Vec<(SchemeKind, ClosedLoop)> = schemes
        .iter()
        .map(|&k| Ok((k, ClosedLoop::new(&scenario, k)?)))
        .collect::<Result<_>>()?;

    let bars = MultiProgress::with_draw_target(if args.quiet || !std::io::stderr().is_terminal() {
        ProgressDrawTarget::hidden()
    } else {
        ProgressDrawTarget::stderr()
    });
    let flag = interrupted().clone();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")?;
    let meta_for = |kind: SchemeKind| LogMeta {
        experiment: spec.name.to_string(),
        scheme: kind.name().to_string(),
        seed,
        scenario_name: scenario.name.clone(),
        scenario_hash: scenario_hash(&scenario.text),
        dfacs_version: env!("CARGO_PKG_VERSION").to_string(),
    };
    let runs: Vec<SchemeRun> = pool.install(|| {
        loops
            .par_iter()
            .map(|(kind, cl)| {
                let bar = bars.add(ProgressBar::new(steps));
                bar.set_style(
                    ProgressStyle::with_template("{prefix:>17} [{bar:40}] {percent:>3}% eta {eta}")
                        .expect("valid template")
                        .progress_chars("=> "),
                );
                bar.set_prefix(kind.name());
                let run = run_scheme(
                    spec,
                    &scenario,
                    cl,
                    *kind,
                    seed,
                    (settle_steps, steps),
                    decimation,
                    &args.out,
                    meta_for(*kind),
                    &flag,
                    &bar,
                );
                bar.finish_and_clear();
                run
            })
            .collect::<Result<Vec<_>>>()
    })?;
    let settle_s = settle_steps as f64 * scenario.simulation.dt_s;
    let written = write_results(
        spec,
        &scenario,
        seed,
        (duration, settle_s),
        &runs,
        &args.out,
    );
    match written {
        Err(e) if runs.iter().any(|r| r.interrupted) => bail!(
            "interrupted: the logs in {} hold the run so far, marked interrupted; no spectra ({e})",
            args.out.display()
        ),
        other => other,
    }
}

#[allow(clippy::too_many_arguments)]
fn run_scheme(
    spec: &Spec,
    scenario: &Scenario,
    cl: &ClosedLoop,
    kind: SchemeKind,
    seed: u64,
    (settle_steps, steps): (u64, u64),
    decimation: u64,
    out: &Path,
    meta: LogMeta,
    flag: &AtomicBool,
    bar: &ProgressBar,
) -> Result<SchemeRun> {
    let mut drive = ScenarioDrive::new(cl, scenario, seed, 0, 1, true)?;
    for inj in &spec.injections {
        drive.add_sine(cl, &inj.input, inj.amplitude, inj.freq_hz)?;
    }
    let (names, layout) = LogLayout::new(cl)?;
    let mut selected: Vec<&str> = names.iter().map(String::as_str).collect();
    let mut analysed = Vec::new();
    for (_, output, _) in &spec.outputs {
        match selected.iter().position(|n| n == output) {
            Some(i) => analysed.push(i),
            None => {
                selected.push(output);
                analysed.push(selected.len() - 1);
            }
        }
    }
    let path = out.join(format!("{}.mcap", kind.name()));
    let log = McapLog::create(&path, &meta, &scenario_file_name(scenario), &scenario.text)?;
    let mut sink = RunSink {
        settle_steps,
        analysed,
        series: vec![Vec::with_capacity((steps - settle_steps) as usize); spec.outputs.len()],
        log: Some(log),
        layout: &layout,
        decimation,
        dt_s: scenario.simulation.dt_s,
        sines: drive
            .sines()
            .iter()
            .map(|s| (s.input, s.amplitude, s.freq_hz))
            .collect(),
        scratch: vec![Vec::new(); 7],
        error: None,
    };
    let mut stepper = Stepper::new(cl, &selected, 1)?;
    let chunk = 10_000;
    let mut done = 0;
    let mut was_interrupted = false;
    while done < steps {
        if flag.load(Ordering::SeqCst) {
            was_interrupted = true;
            break;
        }
        let n = chunk.min(steps - done);
        stepper.run(n, &mut drive, &mut sink)?;
        if let Some(e) = sink.error.take() {
            return Err(e.context(format!("writing {}", path.display())));
        }
        done += n;
        bar.set_position(done);
    }
    let log = sink.log.take().expect("the log is open until here");
    if was_interrupted {
        log.finish_interrupted()?;
    } else {
        log.finish()?;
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
        .map(|(_, o, _)| cl.output(o))
        .collect::<Result<_, _>>()?;
    let analytic = spec
        .outputs
        .iter()
        .enumerate()
        .map(|(o, _)| {
            spec.injections
                .iter()
                .enumerate()
                .map(|(j, inj)| {
                    let h = cl.frequency_response(&[inputs[j]], &[outputs[o]], inj.freq_hz);
                    h[(0, 0)].norm() * inj.amplitude
                })
                .collect()
        })
        .collect();
    Ok(SchemeRun {
        kind,
        series: sink.series,
        analytic,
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
        bail!(
            "the run holds {samples} samples: too short to resolve the {lowest_freq_hz} Hz line \
             (four segments of two periods need {:.0} s)",
            4.0 * needed / fs_hz
        );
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

/// Block means of `block` samples: a low-pass (first null at 1/block) and
/// thinning for time plots.
/// Whole blocks only; the series' mean is removed.
fn thin_series(x: &[f64], y: &[f64], block: usize) -> (Vec<f64>, Vec<f64>) {
    let block = block.max(1);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let offset = mean(y);
    (
        x.chunks_exact(block).map(mean).collect(),
        y.chunks_exact(block).map(|c| mean(c) - offset).collect(),
    )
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

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn write_results(
    spec: &Spec,
    scenario: &Scenario,
    seed: u64,
    (duration_s, settle_s): (f64, f64),
    runs: &[SchemeRun],
    out: &Path,
) -> Result<()> {
    let fs = scenario.simulation.dfacs_rate_hz;
    let samples = runs.iter().map(|r| r.series[0].len()).min().unwrap_or(0);
    if samples < 64 {
        bail!("the run is too short for spectra: {samples} samples");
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

    let mut csv = String::from("freq_hz");
    let mut columns: Vec<Vec<f64>> = Vec::new();
    let mut schemes_json = Map::new();
    for run in runs {
        let mut outputs_json = Map::new();
        for (o, (label, _, unit)) in spec.outputs.iter().enumerate() {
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
                lines.push(json!({
                    "freq_hz": inj.freq_hz,
                    "axis": inj.axis,
                    "input": inj.input,
                    "injected_amplitude": inj.amplitude,
                    "amplitude": fit.amplitude,
                    "analytic_amplitude": run.analytic[o][j],
                    "asd_at_line": at_line,
                    "floor_asd": floor,
                    "peak_to_floor": at_line / floor,
                }));
            }
            outputs_json.insert(
                label.to_string(),
                json!({
                    "output": spec.outputs[o].1,
                    "unit": unit,
                    "band_rms_1_100_mhz": band_rms,
                    "floor_rms_1_100_mhz": floor_rms(1e-3, 0.1),
                    "floor_rms_15_25_mhz": floor_rms(0.015, 0.025),
                    "injections": lines,
                }),
            );
            csv.push_str(&format!(",{}/{}", run.kind.name(), label));
            columns.push(asd);
        }
        schemes_json.insert(
            run.kind.name().to_string(),
            json!({ "outputs": outputs_json }),
        );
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
    // An output no run's scheme ever commands (simple's F_z1) is identically
    // zero: nothing sits on log axes, so it gets no plot (listed in the summary).
    let mut not_plotted = Vec::new();
    for (o, (label, _, unit)) in spec.outputs.iter().enumerate() {
        if runs.iter().all(|r| r.series[o].iter().all(|v| *v == 0.0)) {
            not_plotted.push(*label);
            continue;
        }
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
        if spec.time_series.contains(label) {
            // Block means over a tenth of the fastest line's period (at most
            // 4000 points): the lines pass, the broadband noise is averaged down.
            let highest = spec
                .injections
                .iter()
                .map(|i| i.freq_hz)
                .fold(0.0, f64::max);
            let block = samples
                .div_ceil(4000)
                .max((fs / (10.0 * highest)).round() as usize);
            let t: Vec<f64> = (0..samples).map(|n| n as f64 / fs).collect();
            let thinned: Vec<(Vec<f64>, Vec<f64>)> = runs
                .iter()
                .map(|run| thin_series(&t, &run.series[o][..samples], block))
                .collect();
            let traces = scheme_traces(runs, &thinned);
            time_plot(
                &out.join(format!("time_{label}.svg")),
                &format!(
                    "{}: {label} minus its mean, means over {:.0} s (t from the end of settling)",
                    spec.name,
                    block as f64 / fs
                ),
                &format!("{label} [{unit}]"),
                &traces,
            )?;
        }
    }

    let interrupted = runs.iter().any(|r| r.interrupted);
    let summary = json!({
        "experiment": spec.name,
        "status": if interrupted { "interrupted" } else { "complete" },
        "seed": seed,
        "duration_s": duration_s,
        "settling_s": settle_s,
        "samples_analysed": samples,
        "not_plotted_identically_zero": not_plotted,
        "scenario": {
            "name": scenario.name,
            "source": scenario.source,
            "hash": scenario_hash(&scenario.text),
        },
        "welch": { "window": "hann", "segment_len": welch.config().segment_len, "resolution_hz": df },
        "schemes": schemes_json,
    });
    let text = serde_json::to_string_pretty(&summary)? + "\n";
    write_whole(&out.join("summary.json"), text.as_bytes())?;
    if interrupted {
        bail!(
            "interrupted: the files in {} hold the run so far, marked interrupted",
            out.display()
        );
    }
    Ok(())
}
